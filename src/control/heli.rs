//! Gestures and forearm attitude → helicopter setpoints (the paper's Fig. 7).
//!
//! Gesture mode: waveOut / waveIn step the travel setpoint right / left, open / pinch step the
//! elevation setpoint up / down; the helicopter's cascade (travel → pitch) is on. Fist toggles
//! IMU mode: the forearm's pitch (relative to the neutral pose taken at calibration) sets the
//! elevation and its roll sets the helicopter's pitch directly (cascade off), each beyond a dead
//! band: with the user's calibrated range, the reach on each side maps onto the setpoint's
//! limit on that side; without one, a fixed gain per degree applies; travel then follows the
//! measured travel — its rest point at the current rate, [`hold_travel_deg`], when the caller
//! knows the rate — so returning to gesture mode holds where the helicopter can stop. If that
//! point reaches the travel limit, the mapper returns to gesture mode by itself (the travel
//! fence). Every setpoint leaving here is clamped to [`HeliLimits`].

use super::attitude::{Attitude, ImuCalibration};
use crate::gesture::Gesture;
use serde::{Deserialize, Serialize};

/// Which loops the helicopter's board closes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HeliMode {
    /// Cascade on: travel and elevation are controlled; the travel loop sets the pitch reference.
    #[default]
    Gesture,
    /// Cascade off: elevation and pitch are controlled directly from the forearm.
    Imu,
}

impl HeliMode {
    /// Short display name.
    pub fn label(self) -> &'static str {
        match self {
            HeliMode::Gesture => "gesture",
            HeliMode::Imu => "IMU",
        }
    }
}

/// What the console asks of the helicopter, in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct HeliSetpoint {
    /// Which loops are closed.
    pub mode: HeliMode,
    /// Travel reference (gesture mode), degrees.
    pub travel_deg: f64,
    /// Elevation reference, degrees (0 = arm level).
    pub elevation_deg: f64,
    /// Pitch reference (IMU mode only; in gesture mode the travel loop sets it), degrees.
    pub pitch_deg: f64,
}

/// Bounds every helicopter setpoint is clamped to, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeliLimits {
    /// |travel setpoint| ≤ this.
    pub travel_deg: f64,
    /// Lowest elevation setpoint.
    pub elevation_min_deg: f64,
    /// Highest elevation setpoint.
    pub elevation_max_deg: f64,
    /// |pitch setpoint| ≤ this.
    pub pitch_deg: f64,
    /// The elevation the safe command holds.
    pub safe_elevation_deg: f64,
}

impl Default for HeliLimits {
    fn default() -> Self {
        // Inside the Quanser rig's mechanical stops (elevation ±27.5°, pitch ±45.8°).
        HeliLimits {
            travel_deg: 180.0,
            elevation_min_deg: -20.0,
            elevation_max_deg: 20.0,
            pitch_deg: 30.0,
            safe_elevation_deg: 0.0,
        }
    }
}

impl HeliSetpoint {
    /// This setpoint clamped to `limits`; a non-finite value becomes the safe value for its axis
    /// (travel 0, elevation the safe elevation, pitch 0).
    pub fn clamped(&self, limits: &HeliLimits) -> HeliSetpoint {
        let c = |v: f64, lo: f64, hi: f64, safe: f64| {
            if v.is_finite() {
                v.clamp(lo, hi)
            } else {
                safe
            }
        };
        HeliSetpoint {
            mode: self.mode,
            travel_deg: c(self.travel_deg, -limits.travel_deg, limits.travel_deg, 0.0),
            elevation_deg: c(
                self.elevation_deg,
                limits.elevation_min_deg,
                limits.elevation_max_deg,
                limits
                    .safe_elevation_deg
                    .clamp(limits.elevation_min_deg, limits.elevation_max_deg),
            ),
            pitch_deg: c(self.pitch_deg, -limits.pitch_deg, limits.pitch_deg, 0.0),
        }
    }

    /// The safe command from this setpoint: hold the travel where it is asked to be, level
    /// pitch, the safe elevation, cascade on.
    pub fn safe(&self, limits: &HeliLimits) -> HeliSetpoint {
        HeliSetpoint {
            mode: HeliMode::Gesture,
            travel_deg: self.travel_deg,
            elevation_deg: limits.safe_elevation_deg,
            pitch_deg: 0.0,
        }
        .clamped(limits)
    }
}

/// Step sizes and IMU-mode gains (a profile's `[heli]` table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeliMapping {
    /// Travel change per waveOut (+) / waveIn (−), degrees.
    pub travel_step_deg: f64,
    /// Elevation change per open (+) / pinch (−), degrees.
    pub elevation_step_deg: f64,
    /// Forearm angles within ± this of neutral are ignored, degrees.
    pub imu_dead_band_deg: f64,
    /// Elevation setpoint per degree of forearm pitch beyond the dead band.
    pub imu_elevation_gain: f64,
    /// Helicopter pitch setpoint per degree of forearm roll beyond the dead band.
    pub imu_pitch_gain: f64,
}

impl Default for HeliMapping {
    fn default() -> Self {
        HeliMapping {
            travel_step_deg: 30.0,
            elevation_step_deg: 5.0,
            imu_dead_band_deg: 5.0,
            imu_elevation_gain: 0.5,
            imu_pitch_gain: 0.5,
        }
    }
}

impl HeliMapping {
    /// Check the values are finite and in sensible ranges (a profile is hand-editable).
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            ("travel_step_deg", self.travel_step_deg, 0.0, 90.0),
            ("elevation_step_deg", self.elevation_step_deg, 0.0, 20.0),
            ("imu_dead_band_deg", self.imu_dead_band_deg, 0.0, 45.0),
            ("imu_elevation_gain", self.imu_elevation_gain, 0.0, 5.0),
            ("imu_pitch_gain", self.imu_pitch_gain, 0.0, 5.0),
        ];
        for (name, v, lo, hi) in checks {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(format!("{name} = {v} is outside {lo}..{hi}"));
            }
        }
        Ok(())
    }
}

/// Where to hold the travel of a body turning at `travel_rate_dps` (°/s) now at `travel_deg`
/// (°) so that the board's travel loop, braking at `braking_dps2` (°/s²), can stop it there:
/// the travel plus the stopping distance, λ + λ̇·|λ̇|/(2·a), degrees (not clamped).
///
/// Holding a spinning body at its instantaneous travel asks the cascade to stop it where it
/// already is: it cannot, and swings past by the stopping distance (31° at 32 °/s on the
/// default rig) before coming back. Every travel hold — leaving IMU mode, the watchdog's safe
/// command, the board's own hold — should use this point. `a` for a rig:
/// [`ControllerConfig::travel_braking_dps2`](crate::platform::heli::ControllerConfig::travel_braking_dps2)
/// (or [`HeliSim::hold_travel_deg`](crate::platform::heli::HeliSim::hold_travel_deg), which
/// applies both to the simulated rig's state). A non-finite rate or a braking that is not a
/// positive number gives the travel itself.
pub fn hold_travel_deg(travel_deg: f64, travel_rate_dps: f64, braking_dps2: f64) -> f64 {
    if !(travel_rate_dps.is_finite() && braking_dps2.is_finite() && braking_dps2 > 0.0) {
        return travel_deg;
    }
    travel_deg + travel_rate_dps * travel_rate_dps.abs() / (2.0 * braking_dps2)
}

fn beyond_dead_band(v: f64, band: f64) -> f64 {
    if v > band {
        v - band
    } else if v < -band {
        v + band
    } else {
        0.0
    }
}

/// The helicopter's command mapping: holds the current setpoint and changes it on gestures and
/// forearm attitude.
#[derive(Debug, Clone, PartialEq)]
pub struct HeliMapper {
    /// Step sizes and gains.
    pub mapping: HeliMapping,
    /// Clamps.
    pub limits: HeliLimits,
    /// The forearm's neutral pose when there is no calibration: the first attitude seen.
    pub neutral: Option<Attitude>,
    /// The user's neutral pose and range from calibration (the profile's `[imu]`); when set,
    /// IMU mode measures from its neutral and scales each side's reach onto the limits instead
    /// of using the gains.
    pub calibration: Option<ImuCalibration>,
    setpoint: HeliSetpoint,
}

impl HeliMapper {
    /// A mapper starting in gesture mode at travel 0 and the safe elevation.
    pub fn new(mapping: HeliMapping, limits: HeliLimits) -> HeliMapper {
        let setpoint = HeliSetpoint::default().safe(&limits);
        HeliMapper {
            mapping,
            limits,
            neutral: None,
            calibration: None,
            setpoint,
        }
    }

    /// The current (clamped) setpoint.
    pub fn setpoint(&self) -> HeliSetpoint {
        self.setpoint
    }

    /// Replace the setpoint (the watchdog's safe command becomes the new hold), clamped.
    pub fn set(&mut self, setpoint: HeliSetpoint) {
        self.setpoint = setpoint.clamped(&self.limits);
    }

    /// Apply one recognised gesture; returns the new setpoint. noGesture changes nothing.
    pub fn on_gesture(&mut self, gesture: Gesture) -> HeliSetpoint {
        let m = self.mapping;
        let mut s = self.setpoint;
        match (gesture, s.mode) {
            (Gesture::Fist, HeliMode::Gesture) => {
                s.mode = HeliMode::Imu;
                s.pitch_deg = 0.0;
            }
            (Gesture::Fist, HeliMode::Imu) => {
                s.mode = HeliMode::Gesture;
                s.pitch_deg = 0.0;
            }
            (Gesture::WaveOut, HeliMode::Gesture) => s.travel_deg += m.travel_step_deg,
            (Gesture::WaveIn, HeliMode::Gesture) => s.travel_deg -= m.travel_step_deg,
            (Gesture::Open, HeliMode::Gesture) => s.elevation_deg += m.elevation_step_deg,
            (Gesture::Pinch, HeliMode::Gesture) => s.elevation_deg -= m.elevation_step_deg,
            _ => {}
        }
        self.set(s);
        self.setpoint
    }

    /// Apply the forearm's attitude (IMU mode only) and the measured travel (which the travel
    /// setpoint follows in IMU mode); returns the new setpoint.
    ///
    /// `measured_travel_deg` should be the travel's rest point, [`hold_travel_deg`], where the
    /// caller knows the travel rate: the travel then held on leaving IMU mode is one the body
    /// can stop at. When it reaches the travel limit (the travel fence), the mapper leaves IMU
    /// mode by itself and the cascade holds the body on the limit: with the travel loop off,
    /// a body spinning past the limit would otherwise be pulled back by the clamp from wherever
    /// it got to (96° past −180° in the demo flight before this fence).
    pub fn on_attitude(&mut self, attitude: Attitude, measured_travel_deg: f64) -> HeliSetpoint {
        let neutral = match &self.calibration {
            Some(c) => c.neutral,
            None => *self.neutral.get_or_insert(attitude),
        };
        if self.setpoint.mode != HeliMode::Imu {
            return self.setpoint;
        }
        let rel = attitude.relative_to(&neutral);
        let m = self.mapping;
        let l = self.limits;
        let mut s = self.setpoint;
        match &self.calibration {
            Some(c) => {
                s.elevation_deg = ImuCalibration::scale(
                    rel.pitch_deg,
                    m.imu_dead_band_deg,
                    c.pitch_range_deg,
                    [l.elevation_min_deg, l.elevation_max_deg],
                );
                s.pitch_deg = ImuCalibration::scale(
                    rel.roll_deg,
                    m.imu_dead_band_deg,
                    c.roll_range_deg,
                    [-l.pitch_deg, l.pitch_deg],
                );
            }
            None => {
                s.elevation_deg =
                    m.imu_elevation_gain * beyond_dead_band(rel.pitch_deg, m.imu_dead_band_deg);
                s.pitch_deg =
                    m.imu_pitch_gain * beyond_dead_band(rel.roll_deg, m.imu_dead_band_deg);
            }
        }
        if measured_travel_deg.is_finite() {
            s.travel_deg = measured_travel_deg;
            if measured_travel_deg.abs() >= l.travel_deg {
                // The travel fence: the cascade is off in IMU mode, so nothing stops the body
                // leaving the travel range; once it would come to rest outside it, the board's
                // travel loop takes over and holds it on the limit.
                s.mode = HeliMode::Gesture;
                s.pitch_deg = 0.0;
            }
        }
        self.set(s);
        self.setpoint
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gestures_step_the_setpoints_as_fig_7() {
        let mut m = HeliMapper::new(HeliMapping::default(), HeliLimits::default());
        assert_eq!(m.on_gesture(Gesture::WaveOut).travel_deg, 30.0);
        assert_eq!(m.on_gesture(Gesture::WaveIn).travel_deg, 0.0);
        assert_eq!(m.on_gesture(Gesture::WaveIn).travel_deg, -30.0);
        assert_eq!(m.on_gesture(Gesture::Open).elevation_deg, 5.0);
        assert_eq!(m.on_gesture(Gesture::Pinch).elevation_deg, 0.0);
        assert_eq!(m.on_gesture(Gesture::NoGesture), m.setpoint());
        assert_eq!(m.on_gesture(Gesture::Fist).mode, HeliMode::Imu);
        // In IMU mode the step gestures do nothing.
        assert_eq!(m.on_gesture(Gesture::WaveOut).travel_deg, -30.0);
        assert_eq!(m.on_gesture(Gesture::Fist).mode, HeliMode::Gesture);
    }

    #[test]
    fn mapping_settings_are_checked() {
        assert!(HeliMapping::default().validate().is_ok());
        let bad = HeliMapping {
            travel_step_deg: f64::NAN,
            ..HeliMapping::default()
        };
        assert!(bad.validate().unwrap_err().contains("travel_step_deg"));
        let bad = HeliMapping {
            imu_pitch_gain: -1.0,
            ..HeliMapping::default()
        };
        assert!(bad.validate().unwrap_err().contains("imu_pitch_gain"));
    }

    #[test]
    fn steps_are_clamped_at_the_limits() {
        let mut m = HeliMapper::new(HeliMapping::default(), HeliLimits::default());
        for _ in 0..20 {
            m.on_gesture(Gesture::Open);
            m.on_gesture(Gesture::WaveOut);
        }
        assert_eq!(m.setpoint().elevation_deg, 20.0);
        assert_eq!(m.setpoint().travel_deg, 180.0);
        let wild = HeliSetpoint {
            mode: HeliMode::Imu,
            travel_deg: f64::NAN,
            elevation_deg: f64::INFINITY,
            pitch_deg: -1e9,
        }
        .clamped(&HeliLimits::default());
        assert_eq!(
            (wild.travel_deg, wild.elevation_deg, wild.pitch_deg),
            (0.0, 0.0, -30.0)
        );
    }

    #[test]
    fn imu_mode_maps_forearm_pitch_and_roll_with_dead_band_and_clamp() {
        let mut m = HeliMapper::new(HeliMapping::default(), HeliLimits::default());
        let neutral = Attitude {
            roll_deg: 10.0,
            pitch_deg: -5.0,
            yaw_deg: 90.0,
        };
        m.neutral = Some(neutral);
        // Gesture mode ignores the forearm.
        assert_eq!(m.on_attitude(neutral, 12.0).travel_deg, 0.0);
        m.on_gesture(Gesture::Fist);
        // Poses reached from the neutral by a rotation in its own frame.
        let from_neutral = |roll_deg, pitch_deg, yaw_deg| {
            let d = Attitude {
                roll_deg,
                pitch_deg,
                yaw_deg,
            };
            Attitude::from_rotation(&(neutral.rotation() * d.rotation()))
        };
        let inside = from_neutral(4.0, 4.0, -90.0);
        let s = m.on_attitude(inside, 12.0);
        assert_eq!(
            (s.elevation_deg, s.pitch_deg, s.travel_deg),
            (0.0, 0.0, 12.0)
        );
        let raised = from_neutral(-25.0, 25.0, -90.0);
        let s = m.on_attitude(raised, 13.0);
        assert!((s.elevation_deg - 10.0).abs() < 1e-9 && (s.pitch_deg + 10.0).abs() < 1e-9);
        let extreme = from_neutral(160.0, 80.0, -90.0);
        let s = m.on_attitude(extreme, 13.0);
        assert_eq!((s.elevation_deg, s.pitch_deg), (20.0, 30.0));
    }

    #[test]
    fn a_hold_leads_the_travel_by_the_stopping_distance() {
        // v²/(2a): 32 °/s braking at 16 °/s² stops 32° further, in the direction of motion.
        assert_eq!(hold_travel_deg(-245.0, -32.0, 16.0), -277.0);
        assert_eq!(hold_travel_deg(10.0, 8.0, 16.0), 12.0);
        assert_eq!(hold_travel_deg(10.0, 0.0, 16.0), 10.0);
        assert_eq!(hold_travel_deg(10.0, f64::NAN, 16.0), 10.0);
        assert_eq!(hold_travel_deg(10.0, 8.0, 0.0), 10.0);
        assert_eq!(hold_travel_deg(10.0, 8.0, f64::INFINITY), 10.0);
    }

    #[test]
    fn the_travel_fence_leaves_imu_mode_at_the_limit() {
        let mut m = HeliMapper::new(HeliMapping::default(), HeliLimits::default());
        m.on_gesture(Gesture::Fist);
        let tilted = Attitude {
            roll_deg: -20.0,
            pitch_deg: 20.0,
            yaw_deg: 0.0,
        };
        m.neutral = Some(Attitude::default());
        let s = m.on_attitude(tilted, -179.0);
        assert_eq!((s.mode, s.travel_deg), (HeliMode::Imu, -179.0));
        assert!(s.pitch_deg < 0.0);
        // The rest point reaches the limit: the cascade holds on it, pitch level, the
        // elevation kept.
        let s = m.on_attitude(tilted, -183.0);
        assert_eq!(
            (s.mode, s.travel_deg, s.pitch_deg),
            (HeliMode::Gesture, -180.0, 0.0)
        );
        assert!((s.elevation_deg - 7.5).abs() < 1e-9, "{s:?}");
        // The forearm no longer moves it; fist enters IMU mode again.
        assert_eq!(m.on_attitude(tilted, -200.0), s);
        assert_eq!(m.on_gesture(Gesture::Fist).mode, HeliMode::Imu);
    }

    #[test]
    fn a_calibrated_range_spans_the_limits_from_its_own_neutral() {
        let mut m = HeliMapper::new(HeliMapping::default(), HeliLimits::default());
        m.calibration = Some(ImuCalibration {
            neutral: Attitude {
                roll_deg: 20.0,
                pitch_deg: -10.0,
                yaw_deg: 0.0,
            },
            pitch_range_deg: [-15.0, 45.0],
            roll_range_deg: [-35.0, 25.0],
            yaw_range_deg: [-30.0, 30.0],
        });
        m.on_gesture(Gesture::Fist);
        // The first attitude is not taken as neutral: the calibration's is. `at` is the pose
        // whose roll and pitch from that neutral, in its own frame, are roll − 20 and pitch + 10.
        let neutral = m.calibration.map(|c| c.neutral).unwrap_or_default();
        let at = |roll: f64, pitch: f64| {
            let d = Attitude {
                roll_deg: roll - 20.0,
                pitch_deg: pitch + 10.0,
                yaw_deg: 0.0,
            };
            Attitude::from_rotation(&(neutral.rotation() * d.rotation()))
        };
        let s = m.on_attitude(at(20.0, -10.0), 0.0);
        assert_eq!((s.elevation_deg, s.pitch_deg), (0.0, 0.0));
        assert_eq!(m.neutral, None);
        // Full reach up (45° above neutral) = the highest elevation; half-way beyond the dead
        // band = half of it. Full reach down (15°) = the lowest.
        let s = m.on_attitude(at(20.0, 35.0), 0.0);
        assert!((s.elevation_deg - 20.0).abs() < 1e-9, "{s:?}");
        let s = m.on_attitude(at(20.0, -10.0 + 25.0), 0.0);
        assert!((s.elevation_deg - 10.0).abs() < 1e-9, "{s:?}");
        let s = m.on_attitude(at(20.0, -25.0), 0.0);
        assert!((s.elevation_deg + 20.0).abs() < 1e-9, "{s:?}");
        // Roll: 25° outwards = +30° pitch, 35° inwards = −30°, beyond stays at the limit.
        let s = m.on_attitude(at(45.0, -10.0), 0.0);
        assert!((s.pitch_deg - 30.0).abs() < 1e-9, "{s:?}");
        let s = m.on_attitude(at(-60.0, -10.0), 0.0);
        assert!((s.pitch_deg + 30.0).abs() < 1e-9, "{s:?}");
    }
}
