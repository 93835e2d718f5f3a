//! Windows into the network's input tensor: the log transform and the training augmentation.

use super::*;

/// The observation transform in front of the network: ln(1 + 100·p) of each power p. Powers span
/// six decades (rest EMG ~1e-3, a strong contraction ~1e2, the quaternion's DC ~1e2); the log
/// keeps them in a range plain SGD handles.
pub fn transform_observation(data: &[f32], out: &mut Vec<f32>) {
    out.extend(data.iter().map(|&p| (1.0 + 100.0 * p.max(0.0)).ln()));
}

/// Observations → a `[N, C, bins, frames]` tensor (transformed).
pub fn batch_tensor(obs: &[&crate::signal::Observation]) -> candle_core::Result<Tensor> {
    batch_tensor_augmented(obs, &Augmentation::default())
}

/// What a training batch's windows are transformed by: a pod shift and a power gain per EMG
/// channel for each window (missing entries: no shift, gain 1).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Augmentation {
    /// Pod shift of window i (channel c takes pod (c + shift) mod 8).
    pub shifts: Vec<i32>,
    /// Power gain of window i's EMG channel c, after the shift (the amplitude gain squared).
    pub power_gains: Vec<[f32; crate::signal::EMG_CHANNELS]>,
}

impl Augmentation {
    /// Random shifts in [−max_shift, max_shift] and log-normal amplitude gains of σ = `gain_sigma`
    /// for `n` windows (empty parts when off).
    pub fn random(n: usize, max_shift: usize, gain_sigma: f64, rng: &mut Rng) -> Augmentation {
        let shifts = random_shifts(n, max_shift, rng);
        let power_gains = if gain_sigma > 0.0 {
            (0..n)
                .map(|_| std::array::from_fn(|_| (2.0 * gain_sigma * rng.normal()).exp() as f32))
                .collect()
        } else {
            Vec::new()
        };
        Augmentation {
            shifts,
            power_gains,
        }
    }
}

/// Like [`batch_tensor`], with each window shifted and its EMG powers scaled by `aug`.
pub fn batch_tensor_augmented(
    obs: &[&crate::signal::Observation],
    aug: &Augmentation,
) -> candle_core::Result<Tensor> {
    let first = obs
        .first()
        .ok_or_else(|| candle_core::Error::Msg("empty batch".into()))?;
    let (c, b, f) = (first.channels, first.bins, first.frames);
    let plane = b * f;
    let emg = crate::signal::EMG_CHANNELS as i32;
    let mut data = Vec::with_capacity(obs.len() * c * plane);
    let mut scaled = vec![0.0f32; plane];
    for (i, o) in obs.iter().enumerate() {
        let shift = aug.shifts.get(i).copied().unwrap_or(0);
        for ch in 0..c {
            let src = if (ch as i32) < emg {
                (ch as i32 + shift).rem_euclid(emg) as usize
            } else {
                ch
            };
            let powers = &o.data[src * plane..(src + 1) * plane];
            match aug.power_gains.get(i).and_then(|g| g.get(ch)) {
                Some(&gain) => {
                    for (d, &p) in scaled.iter_mut().zip(powers) {
                        *d = p * gain;
                    }
                    transform_observation(&scaled, &mut data);
                }
                None => transform_observation(powers, &mut data),
            }
        }
    }
    Tensor::from_vec(data, (obs.len(), c, b, f), &Device::Cpu)
}

pub(super) fn random_shifts(n: usize, max: usize, rng: &mut Rng) -> Vec<i32> {
    if max == 0 {
        return Vec::new();
    }
    let max = max as i32;
    (0..n).map(|_| rng.random_range(-max..=max)).collect()
}
