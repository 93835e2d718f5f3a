//! The forearm's attitude from the armband's orientation quaternion.

use serde::{Deserialize, Serialize};

/// Roll, pitch and yaw of the armband in degrees (Z-Y-X Tait–Bryan angles of the Myo's
/// orientation quaternion): roll about the forearm's axis, pitch raising or lowering the
/// forearm, yaw swinging it left/right.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Attitude {
    /// Rotation about the forearm (x) axis, degrees, −180..180.
    pub roll_deg: f64,
    /// Rotation about the lateral (y) axis, degrees, −90..90.
    pub pitch_deg: f64,
    /// Rotation about the vertical (z) axis, degrees, −180..180.
    pub yaw_deg: f64,
}

impl Attitude {
    /// From a unit quaternion (w, x, y, z); a zero or non-finite quaternion (no IMU) gives the
    /// neutral attitude. The quaternion is normalised first.
    pub fn from_quaternion(q: [f64; 4]) -> Attitude {
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 1e-9) {
            return Attitude::default();
        }
        let [w, x, y, z] = q.map(|v| v / n);
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        Attitude {
            roll_deg: roll.to_degrees(),
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
        }
    }

    /// This attitude relative to a neutral pose, each angle wrapped to −180..180.
    pub fn relative_to(&self, neutral: &Attitude) -> Attitude {
        Attitude {
            roll_deg: wrap_deg(self.roll_deg - neutral.roll_deg),
            pitch_deg: wrap_deg(self.pitch_deg - neutral.pitch_deg),
            yaw_deg: wrap_deg(self.yaw_deg - neutral.yaw_deg),
        }
    }
}

/// An angle in degrees wrapped to −180..180.
pub fn wrap_deg(a: f64) -> f64 {
    let w = (a + 180.0).rem_euclid(360.0) - 180.0;
    if w.is_finite() {
        w
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quat_axis(axis: [f64; 3], deg: f64) -> [f64; 4] {
        let h = deg.to_radians() / 2.0;
        [
            h.cos(),
            axis[0] * h.sin(),
            axis[1] * h.sin(),
            axis[2] * h.sin(),
        ]
    }

    #[test]
    fn single_axis_rotations_come_back_on_their_own_angle() {
        let r = Attitude::from_quaternion(quat_axis([1.0, 0.0, 0.0], 30.0));
        assert!((r.roll_deg - 30.0).abs() < 1e-9 && r.pitch_deg.abs() < 1e-9);
        let p = Attitude::from_quaternion(quat_axis([0.0, 1.0, 0.0], -20.0));
        assert!((p.pitch_deg + 20.0).abs() < 1e-9 && p.yaw_deg.abs() < 1e-9);
        let y = Attitude::from_quaternion(quat_axis([0.0, 0.0, 1.0], 170.0));
        assert!((y.yaw_deg - 170.0).abs() < 1e-9);
        assert_eq!(Attitude::from_quaternion([0.0; 4]), Attitude::default());
        assert_eq!(
            Attitude::from_quaternion([f64::NAN, 0.0, 0.0, 0.0]),
            Attitude::default()
        );
    }

    #[test]
    fn relative_angles_wrap() {
        let a = Attitude {
            yaw_deg: 170.0,
            ..Default::default()
        };
        let n = Attitude {
            yaw_deg: -170.0,
            ..Default::default()
        };
        assert!((a.relative_to(&n).yaw_deg + 20.0).abs() < 1e-9);
        assert_eq!(wrap_deg(f64::INFINITY), 0.0);
    }
}
