//! Seeded synthetic recordings, for unit tests only.
//!
//! Every accuracy figure the project reports is measured on the real data in `../shared/data`;
//! this generator exists so tests can train tiny models and exercise the pipeline quickly and
//! repeatably. Each gesture activates a gesture-specific set of pods (a Gaussian bump around a
//! centre pod, fist activating all), with a noise-like EMG carrier under a smooth envelope
//! between a random onset and offset, and, when asked, IMU motion: a rotation about a
//! gesture-specific axis during the gesture.

use crate::gesture::Gesture;
use crate::session::{EpnSample, EpnUser, Split};
use crate::signal::{ImuSample, EMG_CHANNELS};
use std::path::PathBuf;

/// The seeded generator the synthetic sources draw from (the crate's own, re-exported so the
/// generators' callers need one import).
pub use crate::rng::Rng;

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthConfig {
    /// Seed; the same seed gives the same recordings.
    pub seed: u64,
    /// Samples of each of the six gestures per split.
    pub per_gesture: usize,
    /// Points (200 Hz) per sample.
    pub points: usize,
    /// Whether to generate IMU (quaternion, gyroscope, accelerometer at 50 Hz).
    pub imu: bool,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            seed: 7,
            per_gesture: 2,
            points: 1000,
            imu: true,
        }
    }
}

/// An 8-pod activity pattern peaking at pod `peak` and falling off with the distance round the
/// ring by `falloff[d]` (d = 0..4 pods away): the shape of a waveOut take, for tests of the sync
/// rotation and the canonical frame.
pub fn ring_pattern(peak: usize, falloff: [f32; 5]) -> [f32; EMG_CHANNELS] {
    std::array::from_fn(|c| {
        let d = (c as i32 - peak as i32)
            .rem_euclid(8)
            .min((peak as i32 - c as i32).rem_euclid(8));
        falloff[d as usize]
    })
}

/// Per-pod activation amplitude of a gesture in this synthetic model (raw/128 units): each
/// gesture lights a different arc of pods (fist all of them), so a model can tell them apart.
pub fn activation(g: Gesture) -> [f64; EMG_CHANNELS] {
    let centre = match g {
        Gesture::NoGesture => return [0.0; EMG_CHANNELS],
        Gesture::Fist => return [0.35; EMG_CHANNELS],
        Gesture::WaveIn => 1.0,
        Gesture::WaveOut => 5.0,
        Gesture::Open => 3.0,
        Gesture::Pinch => 7.0,
    };
    std::array::from_fn(|c| {
        let d = (c as f64 - centre).abs();
        let d = d.min(EMG_CHANNELS as f64 - d);
        0.6 * (-d * d / 2.0).exp()
    })
}

fn rotation_axis(g: Gesture) -> [f64; 3] {
    match g {
        Gesture::NoGesture => [0.0, 0.0, 1.0],
        Gesture::WaveIn => [0.0, 0.0, 1.0],
        Gesture::WaveOut => [0.0, 0.0, -1.0],
        Gesture::Fist => [1.0, 0.0, 0.0],
        Gesture::Open => [0.0, 1.0, 0.0],
        Gesture::Pinch => [0.0, -1.0, 0.0],
    }
}

/// One synthetic sample of `gesture`.
pub fn synthetic_sample(
    rng: &mut Rng,
    gesture: Gesture,
    split: Split,
    id: String,
    points: usize,
    imu: bool,
) -> EpnSample {
    let amp = activation(gesture);
    let onset = rng.range(points * 15 / 100, points * 40 / 100);
    let len = rng.range(points * 25 / 100, points * 50 / 100);
    let offset = (onset + len).min(points);
    let gain = 0.8 + 0.4 * rng.uniform();
    let envelope = |i: usize| -> f64 {
        if i < onset || i >= offset {
            return 0.0;
        }
        let x = (i - onset) as f64 / (offset - onset) as f64;
        (std::f64::consts::PI * x).sin().powf(0.5)
    };
    let quantise = |v: f64| -> f32 { ((v * 128.0).round().clamp(-128.0, 127.0) / 128.0) as f32 };
    let emg = (0..points)
        .map(|i| {
            let e = envelope(i) * gain;
            std::array::from_fn(|c| quantise(0.012 * rng.normal() + e * amp[c] * rng.normal()))
        })
        .collect();
    let imu_samples = if imu {
        let axis = rotation_axis(gesture);
        let max_angle = if gesture == Gesture::NoGesture {
            0.0
        } else {
            0.6
        };
        let n = points / 4;
        let mut prev_angle = 0.0;
        (0..n)
            .map(|j| {
                let angle = max_angle * envelope(j * 4) + 0.01 * rng.normal();
                let h = angle / 2.0;
                let (s, c) = h.sin_cos();
                let quat = [c, axis[0] * s, axis[1] * s, axis[2] * s];
                let rate_dps = (angle - prev_angle) * 50.0 * 180.0 / std::f64::consts::PI;
                prev_angle = angle;
                ImuSample {
                    quat,
                    accel_g: [angle.sin() * axis[1], -angle.sin() * axis[0], angle.cos()],
                    gyro_dps: [axis[0] * rate_dps, axis[1] * rate_dps, axis[2] * rate_dps],
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let (ground_truth, ground_truth_index, start_point) = if gesture == Gesture::NoGesture {
        (None, None, None)
    } else {
        (
            Some((0..points).map(|i| i >= onset && i < offset).collect()),
            Some([onset + 1, offset]),
            Some(onset + 1),
        )
    };
    EpnSample {
        id,
        split,
        gesture: Some(gesture),
        emg,
        imu: imu_samples,
        ground_truth,
        ground_truth_index,
        start_point,
    }
}

/// A synthetic user with `per_gesture` samples of every gesture in both training and testing,
/// gestures interleaved (noGesture, waveIn, …, pinch, noGesture, …).
pub fn synthetic_user(config: SynthConfig) -> EpnUser {
    let mut rng = Rng::new(config.seed);
    let mut samples = Vec::new();
    for split in [Split::Training, Split::Testing] {
        let mut idx = 1;
        for _ in 0..config.per_gesture {
            for g in Gesture::ALL {
                samples.push(synthetic_sample(
                    &mut rng,
                    g,
                    split,
                    format!("idx_{idx}"),
                    config.points,
                    config.imu,
                ));
                idx += 1;
            }
        }
    }
    EpnUser {
        path: PathBuf::from("synthetic.json"),
        name: format!("synthetic-{}", config.seed),
        general_info: serde_json::json!({"source": "myopilot synthetic generator (tests only)"}),
        user_info: serde_json::json!({"name": format!("synthetic-{}", config.seed)}),
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_data_and_labels_match_activity() {
        let a = synthetic_user(SynthConfig::default());
        let b = synthetic_user(SynthConfig::default());
        assert_eq!(a, b);
        assert_eq!(a.samples.len(), 24);
        for s in &a.samples {
            assert_eq!(s.emg.len(), 1000);
            assert_eq!(s.imu.len(), 250);
            let energy = |inside: bool| -> f64 {
                let gt = s.ground_truth.as_ref();
                let pts: Vec<&[f32; 8]> = s
                    .emg
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| gt.map(|g| g[*i]).unwrap_or(false) == inside)
                    .map(|(_, e)| e)
                    .collect();
                pts.iter()
                    .flat_map(|e| e.iter())
                    .map(|v| f64::from(v.abs()))
                    .sum::<f64>()
                    / pts.len().max(1) as f64
            };
            if s.gesture != Some(Gesture::NoGesture) {
                assert!(energy(true) > 3.0 * energy(false), "{:?}", s.gesture);
            }
        }
        let c = synthetic_user(SynthConfig {
            seed: 8,
            ..SynthConfig::default()
        });
        assert_ne!(a.samples[1].emg, c.samples[1].emg);
    }
}
