//! The forearm's attitude from the armband's orientation quaternion.

use nalgebra::UnitQuaternion;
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
        // The closed form of the same Z-Y-X angles nalgebra's `UnitQuaternion::euler_angles`
        // gives (tested against it): straight from the quaternion, where nalgebra goes
        // through the rotation matrix (other rounding) and, at pitch ±90°, puts the whole turn
        // into roll. Kept so recorded attitudes keep their bits.
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        Attitude {
            roll_deg: roll.to_degrees(),
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
        }
    }

    /// The unit quaternion (w, x, y, z) of this attitude (Z-Y-X, the inverse of
    /// [`Attitude::from_quaternion`]); for synthetic IMU streams.
    pub fn to_quaternion(&self) -> [f64; 4] {
        // nalgebra's `from_euler_angles` is this Z-Y-X product, term for term.
        let q = self.rotation();
        [q.w, q.i, q.j, q.k]
    }

    /// This attitude's rotation (Z-Y-X: roll, then pitch, then yaw).
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(
            self.roll_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.yaw_deg.to_radians(),
        )
    }

    /// The roll, pitch and yaw of a rotation (the inverse of [`Attitude::rotation`]).
    pub fn from_rotation(q: &UnitQuaternion<f64>) -> Attitude {
        let (roll, pitch, yaw) = q.euler_angles();
        Attitude {
            roll_deg: roll.to_degrees(),
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
        }
    }

    /// This attitude relative to a neutral pose: the roll, pitch and yaw of q_n⁻¹·q, the
    /// rotation from the neutral to this pose in the neutral's own frame. Subtracting the
    /// angles instead is wrong as soon as the neutral is far from level (a pitch from a rolled
    /// neutral would read as part roll, part yaw).
    pub fn relative_to(&self, neutral: &Attitude) -> Attitude {
        Attitude::from_rotation(&(neutral.rotation().inverse() * self.rotation()))
    }

    /// Each angle minus the neutral's, wrapped to −180..180: the relative attitude to first
    /// order, used only to average a steady hold (offsets of a few degrees, where it is exact
    /// enough and a mean of angles is well defined).
    fn euler_offset(&self, neutral: &Attitude) -> Attitude {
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

/// The forearm's neutral pose and comfortable range, measured at calibration (a profile's
/// `[imu]` table): the IMU modes measure the forearm from this neutral and map its reach onto
/// the platform's range, so every user reaches the full setpoint range with the motion that is
/// comfortable for them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuCalibration {
    /// The pose held as neutral (mean of the neutral hold), degrees.
    pub neutral: Attitude,
    /// Forearm pitch reached below / above neutral, degrees ([negative, positive]).
    pub pitch_range_deg: [f64; 2],
    /// Roll reached either way from neutral, degrees ([negative, positive]).
    pub roll_range_deg: [f64; 2],
    /// Yaw reached either way from neutral, degrees ([negative, positive]).
    pub yaw_range_deg: [f64; 2],
}

/// Why a neutral hold and a sweep gave no calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImuCalibrationError {
    /// Too few attitude samples arrived (the source has no IMU, or the link failed).
    #[error("only {got} IMU samples in the {step} (need {need}): is the armband's IMU streaming?")]
    TooFewSamples {
        /// "neutral hold" or "range sweep".
        step: &'static str,
        /// Samples that arrived.
        got: usize,
        /// Samples needed.
        need: usize,
    },
}

/// Fewest attitude samples in a neutral hold or a sweep (1 s at the Myo's 50 Hz).
pub const MIN_POSE_SAMPLES: usize = 50;
/// Standard deviation of a neutral hold above which it is not steady, degrees.
pub const STEADY_DEG: f64 = 3.0;

/// Quantile `q` (0..1) of `v` (sorted in place), 0 for an empty slice.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    v[i]
}

impl ImuCalibration {
    /// The calibration from a neutral hold and a sweep through the comfortable range, with plain
    /// advice when the hold was not steady or an axis was hardly moved. `min_reach_deg` is the
    /// least reach either way that the IMU modes can use (beyond their dead band). The neutral
    /// is the mean of the hold (angles averaged as offsets from its first sample, so a yaw near
    /// ±180° does not average to 0); the range is the 2nd and 98th percentile of the sweep
    /// relative to it, so one glitch does not set it.
    pub fn from_poses(
        hold: &[Attitude],
        sweep: &[Attitude],
        min_reach_deg: f64,
    ) -> Result<(ImuCalibration, Vec<String>), ImuCalibrationError> {
        for (step, got) in [("neutral hold", hold.len()), ("range sweep", sweep.len())] {
            if got < MIN_POSE_SAMPLES {
                return Err(ImuCalibrationError::TooFewSamples {
                    step,
                    got,
                    need: MIN_POSE_SAMPLES,
                });
            }
        }
        let first = hold[0];
        let offsets: Vec<Attitude> = hold.iter().map(|a| a.euler_offset(&first)).collect();
        let n = offsets.len() as f64;
        let mean = |f: fn(&Attitude) -> f64| offsets.iter().map(f).sum::<f64>() / n;
        let mean_off = Attitude {
            roll_deg: mean(|a| a.roll_deg),
            pitch_deg: mean(|a| a.pitch_deg),
            yaw_deg: mean(|a| a.yaw_deg),
        };
        let neutral = Attitude {
            roll_deg: wrap_deg(first.roll_deg + mean_off.roll_deg),
            pitch_deg: (first.pitch_deg + mean_off.pitch_deg).clamp(-90.0, 90.0),
            yaw_deg: wrap_deg(first.yaw_deg + mean_off.yaw_deg),
        };
        let mut advice = Vec::new();
        let spread = |f: fn(&Attitude) -> f64, m: f64| {
            (offsets.iter().map(|a| (f(a) - m).powi(2)).sum::<f64>() / n).sqrt()
        };
        let unsteady = [
            ("roll", spread(|a| a.roll_deg, mean_off.roll_deg)),
            ("pitch", spread(|a| a.pitch_deg, mean_off.pitch_deg)),
            ("yaw", spread(|a| a.yaw_deg, mean_off.yaw_deg)),
        ];
        for (axis, sd) in unsteady {
            if sd > STEADY_DEG {
                advice.push(format!(
                    "the neutral hold was not steady ({axis} moved {sd:.1}° rms): redo it, resting the forearm"
                ));
            }
        }
        let rel: Vec<Attitude> = sweep.iter().map(|a| a.relative_to(&neutral)).collect();
        let range = |f: fn(&Attitude) -> f64| {
            let mut v: Vec<f64> = rel.iter().map(f).collect();
            [
                quantile(&mut v, 0.02).min(0.0),
                quantile(&mut v, 0.98).max(0.0),
            ]
        };
        let cal = ImuCalibration {
            neutral,
            pitch_range_deg: range(|a| a.pitch_deg),
            roll_range_deg: range(|a| a.roll_deg),
            yaw_range_deg: range(|a| a.yaw_deg),
        };
        let sides = [
            ("lower the forearm", -cal.pitch_range_deg[0]),
            ("raise the forearm", cal.pitch_range_deg[1]),
            ("roll the wrist inwards", -cal.roll_range_deg[0]),
            ("roll the wrist outwards", cal.roll_range_deg[1]),
        ];
        for (what, reach) in sides {
            if reach < min_reach_deg {
                advice.push(format!(
                    "{what} further in the sweep (reached {reach:.0}°, the IMU modes need {min_reach_deg:.0}°)"
                ));
            }
        }
        Ok((cal, advice))
    }

    /// Check a hand-editable `[imu]` table: finite angles, the neutral inside the attitude's
    /// ranges, each range [≤ 0, ≥ 0] and within ±180°.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.neutral;
        let angles = [
            ("neutral.roll_deg", n.roll_deg, 180.0),
            ("neutral.pitch_deg", n.pitch_deg, 90.0),
            ("neutral.yaw_deg", n.yaw_deg, 180.0),
        ];
        for (name, v, lim) in angles {
            if !(v.is_finite() && v.abs() <= lim) {
                return Err(format!("{name} = {v} is outside -{lim}..{lim}"));
            }
        }
        let ranges = [
            ("pitch_range_deg", self.pitch_range_deg),
            ("roll_range_deg", self.roll_range_deg),
            ("yaw_range_deg", self.yaw_range_deg),
        ];
        for (name, [lo, hi]) in ranges {
            if !(lo.is_finite()
                && hi.is_finite()
                && (-180.0..=0.0).contains(&lo)
                && (0.0..=180.0).contains(&hi))
            {
                return Err(format!(
                    "{name} = [{lo}, {hi}] must be [-180..0, 0..180] (below and above neutral)"
                ));
            }
        }
        Ok(())
    }

    /// Map one axis's angle from neutral onto a setpoint range: inside ± `dead_band_deg` gives
    /// 0; beyond it, the reach on that side (`range_deg`) maps linearly onto `limit` (the
    /// setpoint at full reach), and farther than the reach gives `limit`. A side the sweep did
    /// not reach past the dead band gives 0 (nothing to scale).
    pub fn scale(rel_deg: f64, dead_band_deg: f64, range_deg: [f64; 2], limits: [f64; 2]) -> f64 {
        let (reach, limit, over) = if rel_deg > dead_band_deg {
            (range_deg[1], limits[1], rel_deg - dead_band_deg)
        } else if rel_deg < -dead_band_deg {
            (-range_deg[0], limits[0], -rel_deg - dead_band_deg)
        } else {
            return 0.0;
        };
        let span = reach - dead_band_deg;
        if !(span > 1e-9 && over.is_finite()) {
            return 0.0;
        }
        limit * (over / span).min(1.0)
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
    fn the_closed_form_angles_are_nalgebras_and_the_quaternion_its_own() {
        let mut rng = crate::rng::Rng::new(7);
        for _ in 0..2000 {
            let q: [f64; 4] = std::array::from_fn(|_| 2.0 * rng.uniform() - 1.0);
            let a = Attitude::from_quaternion(q);
            if a.pitch_deg.abs() > 89.0 {
                continue; // nalgebra's gimbal-lock branch: another split of the same turn
            }
            let unit =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
            let b = Attitude::from_rotation(&unit);
            for (x, y) in [
                (a.roll_deg, b.roll_deg),
                (a.pitch_deg, b.pitch_deg),
                (a.yaw_deg, b.yaw_deg),
            ] {
                assert!(wrap_deg(x - y).abs() < 1e-9, "{a:?} {b:?}");
            }
            // The hand-written product the quaternion was built with, bit for bit.
            let h = |d: f64| (d.to_radians() / 2.0).sin_cos();
            let (sr, cr) = h(a.roll_deg);
            let (sp, cp) = h(a.pitch_deg);
            let (sy, cy) = h(a.yaw_deg);
            let hand = [
                cr * cp * cy + sr * sp * sy,
                sr * cp * cy - cr * sp * sy,
                cr * sp * cy + sr * cp * sy,
                cr * cp * sy - sr * sp * cy,
            ];
            assert_eq!(a.to_quaternion(), hand);
        }
    }

    #[test]
    fn to_quaternion_inverts_from_quaternion() {
        for (r, p, y) in [
            (10.0, -20.0, 30.0),
            (-170.0, 80.0, 179.0),
            (0.0, 0.0, -90.0),
        ] {
            let a = Attitude {
                roll_deg: r,
                pitch_deg: p,
                yaw_deg: y,
            };
            let b = Attitude::from_quaternion(a.to_quaternion());
            let d = b.relative_to(&a);
            assert!(
                d.roll_deg.abs() < 1e-9 && d.pitch_deg.abs() < 1e-9 && d.yaw_deg.abs() < 1e-9,
                "{a:?} -> {b:?}"
            );
        }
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

    #[test]
    fn relative_attitude_is_the_rotation_from_neutral_not_the_angle_difference() {
        // A neutral far from level in two axes and near the ±180° yaw wrap, and a move from it
        // of 10° roll, 25° pitch and 15° yaw in the neutral's own frame.
        let neutral = pose(50.0, 30.0, 170.0);
        let step = pose(10.0, 25.0, 15.0);
        let q = neutral.rotation() * step.rotation();
        let moved = Attitude::from_quaternion([q.w, q.i, q.j, q.k]);
        let rel = moved.relative_to(&neutral);
        for (got, want) in [
            (rel.roll_deg, step.roll_deg),
            (rel.pitch_deg, step.pitch_deg),
            (rel.yaw_deg, step.yaw_deg),
        ] {
            assert!((got - want).abs() < 1e-9, "{rel:?}");
        }
        // What subtracting the angles gives is off by degrees.
        let naive = moved.euler_offset(&neutral);
        assert!(
            (naive.roll_deg - step.roll_deg).abs() > 5.0
                || (naive.pitch_deg - step.pitch_deg).abs() > 5.0,
            "{naive:?}"
        );
        // The rotation agrees with the hand-written quaternion.
        let p = pose(-20.0, 40.0, -120.0);
        let (a, b) = (p.rotation(), p.to_quaternion());
        let same = [a.w, a.i, a.j, a.k]
            .iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(same, "{a:?} {b:?}");
    }

    fn pose(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Attitude {
        Attitude {
            roll_deg,
            pitch_deg,
            yaw_deg,
        }
    }

    #[test]
    fn a_steady_hold_and_a_full_sweep_give_neutral_and_range() {
        // Neutral near yaw ±180°: the mean must not fall to 0.
        let hold: Vec<Attitude> = (0..150)
            .map(|i| {
                let d = if i % 2 == 0 { 1.0 } else { -1.0 };
                pose(10.0 + d, -5.0 - d, wrap_deg(179.0 + 2.0 * d))
            })
            .collect();
        let sweep: Vec<Attitude> = (0..400)
            .map(|i| {
                let ph = i as f64 / 400.0 * std::f64::consts::TAU;
                pose(
                    10.0 + 40.0 * ph.sin(),
                    -5.0 + 30.0 * (2.0 * ph).sin(),
                    179.0,
                )
            })
            .collect();
        let (cal, advice) = ImuCalibration::from_poses(&hold, &sweep, 10.0).unwrap();
        assert!(advice.is_empty(), "{advice:?}");
        assert!((cal.neutral.roll_deg - 10.0).abs() < 1e-6);
        assert!((cal.neutral.pitch_deg + 5.0).abs() < 1e-6);
        assert!(
            (cal.neutral.yaw_deg.abs() - 179.0).abs() < 1e-6,
            "{:?}",
            cal.neutral
        );
        assert!(
            (cal.roll_range_deg[0] + 40.0).abs() < 1.0
                && (cal.roll_range_deg[1] - 40.0).abs() < 1.0
        );
        assert!(
            (cal.pitch_range_deg[0] + 30.0).abs() < 1.0
                && (cal.pitch_range_deg[1] - 30.0).abs() < 1.0
        );
        assert!(cal.validate().is_ok());
    }

    #[test]
    fn an_unsteady_hold_and_a_small_sweep_get_advice_and_too_few_samples_an_error() {
        let hold: Vec<Attitude> = (0..100)
            .map(|i| pose(0.0, if i % 2 == 0 { 8.0 } else { -8.0 }, 0.0))
            .collect();
        let sweep: Vec<Attitude> = (0..100).map(|i| pose(0.0, (i % 20) as f64, 0.0)).collect();
        let (_, advice) = ImuCalibration::from_poses(&hold, &sweep, 10.0).unwrap();
        assert!(
            advice.iter().any(|a| a.contains("pitch moved")),
            "{advice:?}"
        );
        assert!(
            advice.iter().any(|a| a.contains("lower the forearm")),
            "{advice:?}"
        );
        assert!(
            advice.iter().any(|a| a.contains("roll the wrist outwards")),
            "{advice:?}"
        );
        assert!(
            !advice.iter().any(|a| a.contains("raise the forearm")),
            "{advice:?}"
        );
        let e = ImuCalibration::from_poses(&hold[..10], &sweep, 10.0).unwrap_err();
        assert!(
            e.to_string()
                .contains("only 10 IMU samples in the neutral hold"),
            "{e}"
        );
    }

    #[test]
    fn scale_maps_each_side_reach_onto_its_limit() {
        let r = [-20.0, 40.0];
        let l = [-20.0, 20.0];
        assert_eq!(ImuCalibration::scale(4.0, 5.0, r, l), 0.0);
        assert!((ImuCalibration::scale(22.5, 5.0, r, l) - 10.0).abs() < 1e-9);
        assert!((ImuCalibration::scale(40.0, 5.0, r, l) - 20.0).abs() < 1e-9);
        assert!((ImuCalibration::scale(90.0, 5.0, r, l) - 20.0).abs() < 1e-9);
        assert!((ImuCalibration::scale(-12.5, 5.0, r, l) + 10.0).abs() < 1e-9);
        assert_eq!(ImuCalibration::scale(-30.0, 5.0, [-3.0, 40.0], l), 0.0);
        assert_eq!(ImuCalibration::scale(f64::NAN, 5.0, r, l), 0.0);
        let bad = ImuCalibration {
            neutral: pose(0.0, 95.0, 0.0),
            pitch_range_deg: [-1.0, 1.0],
            roll_range_deg: [-1.0, 1.0],
            yaw_range_deg: [-1.0, 1.0],
        };
        assert!(bad.validate().unwrap_err().contains("neutral.pitch_deg"));
        let bad = ImuCalibration {
            neutral: pose(0.0, 0.0, 0.0),
            roll_range_deg: [5.0, 1.0],
            ..bad
        };
        assert!(bad.validate().unwrap_err().contains("roll_range_deg"));
    }
}
