//! The floating-point work of the Q-network's training, and the machine's peak to hold it
//! against: what the training benchmark (`benches/training.rs`) divides its times by, so
//! `docs/results.md` can say how far training runs from what the cores can do.
//!
//! FLOPs count each multiply-add as 2, and only the work the model needs: the convolutions'
//! and linear layers' products, the time mean as additions, Adam's arithmetic per value. Work an
//! implementation adds (a mean computed as a matrix product, a gradient of the observation
//! nobody reads) makes it slower against the count, as it should.

use super::net::{Head, NetConfig};
use crate::gesture::GESTURE_COUNT;

/// The floating-point work of one training window and one optimiser step (FLOPs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NetFlops {
    /// One window's forward pass.
    pub forward: u64,
    /// One window's backward pass: every weight's gradient, and every activation's gradient
    /// but the observation's.
    pub backward: u64,
    /// One Adam step over every trainable value (about 12 FLOPs each: the two moments, their
    /// bias corrections, the square root and the update).
    pub optimizer: u64,
}

impl NetFlops {
    /// One training step on a minibatch of `batch` windows: forward, backward, Adam.
    pub fn step(&self, batch: u64) -> u64 {
        batch * (self.forward + self.backward) + self.optimizer
    }
}

/// Counts [`NetFlops`] for the network of `config` (six inception blocks, the head).
pub fn training_flops(config: NetConfig) -> NetFlops {
    let pixels = (config.bins * config.frames) as u64;
    let f = config.filters as u64;
    let width = 4 * f;
    // (k, in, out, reads the observation) of every convolution.
    let mut convs = Vec::new();
    for block in 0..6 {
        let inp = if block == 0 {
            config.in_channels as u64
        } else {
            width
        };
        let first = block == 0;
        convs.push((1u64, inp, 3 * f, first)); // the fused 1×1 reduce
        convs.push((3, f, f, false));
        convs.push((5, f, f, false));
        convs.push((1, inp, f, first)); // after the max-pool
    }
    let mut forward = 0u64;
    let mut backward = 0u64;
    let mut values = 0u64;
    for &(k, inp, out, reads_observation) in &convs {
        let macs = pixels * k * k * inp * out;
        forward += 2 * macs;
        backward += 2 * macs; // weight gradient
        if !reads_observation {
            backward += 2 * macs; // input gradient
        }
        values += k * k * inp * out + out;
    }
    let features = match config.head {
        Head::Dense => pixels * width,
        Head::TimePooled => {
            let means = pixels * width; // one addition per activation, then a scale
            forward += means;
            backward += means;
            config.bins as u64 * width
        }
    };
    let classes = GESTURE_COUNT as u64;
    forward += 2 * features * classes;
    backward += 4 * features * classes;
    values += features * classes + classes;
    NetFlops {
        forward,
        backward,
        optimizer: 12 * values,
    }
}

/// FMA instructions one [`fma_peak`] call issues; its FLOPs are this × lanes × 2.
pub const FMA_PEAK_OPS: u64 = PEAK_ROUNDS * PEAK_CHAINS;

const PEAK_ROUNDS: u64 = 20_000;
/// Independent accumulators: enough to cover the FMA latency (4–5 cycles) on two pipes.
const PEAK_CHAINS: u64 = 12;

/// The FMA peak kernels this CPU runs, by name, with their lanes (f32 per instruction).
pub fn fma_kernels() -> Vec<(&'static str, usize)> {
    let mut kernels = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            kernels.push(("fma avx-512 (16 lanes)", 16));
        }
        if crate::signal::has_avx2_fma() {
            kernels.push(("fma avx2 (8 lanes)", 8));
        }
    }
    kernels.push(("scalar multiply-add (1 lane)", 1));
    kernels
}

/// Runs the named kernel of [`fma_kernels`] ([`FMA_PEAK_OPS`] multiply-adds on independent
/// chains) and returns a sum of its accumulators, so the work cannot be optimised away;
/// `NaN` for a name this CPU has no kernel for.
pub fn fma_peak(name: &str, x: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        if name.starts_with("fma avx-512") && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU was just checked to have AVX-512F.
            return unsafe { peak_avx512(x) };
        }
        if name.starts_with("fma avx2") && crate::signal::has_avx2_fma() {
            // SAFETY: the CPU was just checked to have AVX2 and FMA.
            return unsafe { peak_avx2(x) };
        }
    }
    if name.starts_with("scalar") {
        return peak_scalar(x);
    }
    f32::NAN
}

/// `acc ← acc · b + x` on every chain: the values settle near x / (1 − b), no overflow or
/// subnormals.
const PEAK_B: f32 = 0.999;

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn peak_avx512(x: f32) -> f32 {
    use std::arch::x86_64::*;
    let a = _mm512_set1_ps(x);
    let b = _mm512_set1_ps(PEAK_B);
    let mut acc = [_mm512_setzero_ps(); PEAK_CHAINS as usize];
    for _ in 0..PEAK_ROUNDS {
        for v in acc.iter_mut() {
            *v = _mm512_fmadd_ps(*v, b, a);
        }
    }
    acc.iter().map(|&v| _mm512_reduce_add_ps(v)).sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn peak_avx2(x: f32) -> f32 {
    use std::arch::x86_64::*;
    let a = _mm256_set1_ps(x);
    let b = _mm256_set1_ps(PEAK_B);
    let mut acc = [_mm256_setzero_ps(); PEAK_CHAINS as usize];
    for _ in 0..PEAK_ROUNDS {
        for v in acc.iter_mut() {
            *v = _mm256_fmadd_ps(*v, b, a);
        }
    }
    let mut lanes = [0.0f32; 8];
    let mut total = 0.0;
    for v in acc {
        // SAFETY: `lanes` holds exactly one 256-bit vector.
        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), v) };
        total += lanes.iter().sum::<f32>();
    }
    total
}

fn peak_scalar(x: f32) -> f32 {
    let mut acc = [0.0f32; PEAK_CHAINS as usize];
    for _ in 0..PEAK_ROUNDS {
        for v in acc.iter_mut() {
            *v = v.mul_add(PEAK_B, x);
        }
    }
    acc.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_count_of_the_first_block_by_hand() {
        // One block alone is not a network, so check the whole count's pieces: at F = 8 and
        // 12 channels, block 1's forward is 2·312·(12·24 + 9·64 + 25·64 + 12·8) multiply-adds.
        let cfg = NetConfig {
            in_channels: 12,
            filters: 8,
            head: Head::Dense,
            ..NetConfig::default()
        };
        let block1 = 2 * 312 * (12 * 24 + 9 * 64 + 25 * 64 + 12 * 8);
        let block = 2 * 312 * (32 * 24 + 9 * 64 + 25 * 64 + 32 * 8);
        let head = 2 * 312 * 32 * 6;
        let f = training_flops(cfg);
        assert_eq!(f.forward, block1 + 5 * block + head);
        // Backward: twice the forward, less the observation's gradient in block 1's two 1×1s.
        let observation_grad = 2 * 312 * (12 * 24 + 12 * 8);
        assert_eq!(f.backward, 2 * f.forward - observation_grad);
        assert_eq!(f.step(2), 2 * (f.forward + f.backward) + f.optimizer);
    }

    #[test]
    fn the_time_pooled_head_counts_its_mean_and_a_smaller_linear_layer() {
        let dense = training_flops(NetConfig {
            head: Head::Dense,
            ..NetConfig::default()
        });
        let pooled = training_flops(NetConfig {
            head: Head::TimePooled,
            ..NetConfig::default()
        });
        let linear = |features: u64| 2 * features * 6;
        assert_eq!(
            pooled.forward - (dense.forward - linear(312 * 32)),
            312 * 32 + linear(13 * 32)
        );
        assert!(pooled.optimizer < dense.optimizer);
    }

    #[test]
    fn every_peak_kernel_gives_the_same_sum() {
        let kernels = fma_kernels();
        assert!(kernels.iter().any(|(n, _)| n.starts_with("scalar")));
        for (name, lanes) in kernels {
            // Each lane of each chain settles at x / (1 − b).
            let want = PEAK_CHAINS as f32 * lanes as f32 * 0.5 / (1.0 - PEAK_B);
            let got = fma_peak(name, 0.5);
            assert!(
                (got - want).abs() < 1e-3 * want,
                "{name}: {got} against {want}"
            );
        }
        assert!(fma_peak("no such kernel", 0.5).is_nan());
    }
}
