//! Per-channel power spectrogram |STFT|² of one window, as MATLAB's
//! `spectrogram(x, 24, 12, 0:12, 200)` computes it in EPN's code.
//!
//! A 24-point symmetric Hamming window (0.54 − 0.46·cos(2πn/23), MATLAB's `hamming(24)`) slides
//! with a 12-point hop; each segment's DFT is evaluated at 0, 1, …, 12 Hz, which at 200 Hz are
//! bins 0..=12 of a 200-point zero-padded FFT. No detrending, no scaling: the power is
//! re² + im² of the raw transform.
//!
//! [`SpectrogramPlan`] evaluates the 13 bins directly with a precomputed windowed DFT matrix
//! (13 bins × 24 points), which is about ten times cheaper than 24 zero-padded 200-point FFTs;
//! [`power_spectrogram_fft`] is the FFT route (rustfft), kept as the reference the fast path is
//! tested against.

use super::SignalError;
use rustfft::{num_complex::Complex64, FftPlanner};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

/// Geometry of the spectrogram: segment length, hop, FFT length, bins kept, sampling rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrogramConfig {
    /// Points per STFT segment (the Hamming window's length): 24.
    pub segment: usize,
    /// Hop between segments in points: 12.
    pub hop: usize,
    /// FFT length the segment is zero-padded to: 200, so bin k is k Hz at 200 Hz.
    pub nfft: usize,
    /// Bins 0..bins are kept: 13 (0..=12 Hz).
    pub bins: usize,
}

impl Default for SpectrogramConfig {
    fn default() -> Self {
        SpectrogramConfig {
            segment: 24,
            hop: 12,
            nfft: 200,
            bins: 13,
        }
    }
}

impl SpectrogramConfig {
    /// Number of segments (time frames) for a window of `len` points: `(len − segment)/hop + 1`.
    pub fn frames(&self, len: usize) -> usize {
        if len < self.segment || self.hop == 0 {
            0
        } else {
            (len - self.segment) / self.hop + 1
        }
    }

    fn validate(&self, len: usize) -> Result<(), SignalError> {
        if self.segment < 2 || self.hop == 0 || self.bins == 0 {
            return Err(SignalError::InvalidWindow(format!(
                "segment {} and hop {} must be ≥ 2 and ≥ 1, bins {} ≥ 1",
                self.segment, self.hop, self.bins
            )));
        }
        if self.nfft < self.segment || self.bins > self.nfft / 2 + 1 {
            return Err(SignalError::InvalidWindow(format!(
                "FFT length {} must be ≥ segment {} and give ≥ {} one-sided bins",
                self.nfft, self.segment, self.bins
            )));
        }
        if len < self.segment {
            return Err(SignalError::InvalidWindow(format!(
                "window of {len} points is shorter than one {}-point segment",
                self.segment
            )));
        }
        Ok(())
    }
}

/// The symmetric Hamming window of `n` points: 0.54 − 0.46·cos(2πk/(n−1)).
pub fn hamming_symmetric(n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![1.0];
    }
    (0..n)
        .map(|k| 0.54 - 0.46 * (2.0 * PI * k as f64 / (n - 1) as f64).cos())
        .collect()
}

/// Lanes the bin axis is padded to, so the inner loop runs over whole SIMD vectors.
const LANES: usize = 16;
/// One row of the windowed DFT table: LANES cosine terms, then LANES sine terms.
const ROW: usize = 2 * LANES;

/// A precomputed windowed DFT for one window length: turns `len` points into `bins × frames`
/// powers. Build once, reuse for every window and channel.
#[derive(Debug, Clone)]
pub struct SpectrogramPlan {
    config: SpectrogramConfig,
    len: usize,
    frames: usize,
    /// `table[n * ROW + k] = w[n]·cos(2πkn/nfft)` and `table[n * ROW + LANES + k] =
    /// w[n]·sin(2πkn/nfft)` for k < bins, zero for the padding lanes.
    table: Vec<f64>,
    /// Whether this CPU runs the AVX2 + FMA kernel (checked once, at planning).
    avx2_fma: bool,
}

impl SpectrogramPlan {
    /// Plans the spectrogram of windows of `len` points.
    pub fn new(config: SpectrogramConfig, len: usize) -> Result<SpectrogramPlan, SignalError> {
        config.validate(len)?;
        if config.bins > LANES {
            return Err(SignalError::InvalidWindow(format!(
                "at most {LANES} bins are supported, {} asked",
                config.bins
            )));
        }
        let w = hamming_symmetric(config.segment);
        let mut table = vec![0.0; config.segment * ROW];
        for (n, wn) in w.iter().enumerate() {
            for k in 0..config.bins {
                // Reduce k·n modulo nfft first so the angle stays exact for large products.
                let phase = 2.0 * PI * ((k * n) % config.nfft) as f64 / config.nfft as f64;
                table[n * ROW + k] = wn * phase.cos();
                table[n * ROW + LANES + k] = wn * phase.sin();
            }
        }
        Ok(SpectrogramPlan {
            config,
            len,
            frames: config.frames(len),
            table,
            avx2_fma: has_avx2_fma(),
        })
    }

    /// The geometry this plan computes.
    pub fn config(&self) -> SpectrogramConfig {
        self.config
    }

    /// Time frames per window.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Frequency bins per frame.
    pub fn bins(&self) -> usize {
        self.config.bins
    }

    /// Writes the power spectrogram of `x` (exactly `len` points) into `out`, laid out
    /// frequency-major: `out[k * frames + t]` is the power of bin k in segment t.
    ///
    /// Panics only on a caller bug (wrong slice lengths), never on data values.
    pub fn power_into(&self, x: &[f64], out: &mut [f32]) {
        assert_eq!(x.len(), self.len, "window length");
        assert_eq!(out.len(), self.config.bins * self.frames, "output length");
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: the CPU was checked for AVX2 and FMA when this plan was made.
            unsafe { self.power_avx2_fma(x, out) };
            return;
        }
        self.power_kernel::<false>(x, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn power_avx2_fma(&self, x: &[f64], out: &mut [f32]) {
        self.power_kernel::<true>(x, out);
    }

    /// The windowed DFT of every segment at the kept bins: for each point, one multiply-add
    /// across all 2 × LANES accumulators, which the compiler turns into whole SIMD vectors.
    #[inline(always)]
    fn power_kernel<const FMA: bool>(&self, x: &[f64], out: &mut [f32]) {
        let seg = self.config.segment;
        let hop = self.config.hop;
        for t in 0..self.frames {
            let mut acc = [0.0f64; ROW];
            for (n, &xn) in x[t * hop..t * hop + seg].iter().enumerate() {
                let row = &self.table[n * ROW..(n + 1) * ROW];
                for k in 0..ROW {
                    acc[k] = if FMA {
                        row[k].mul_add(xn, acc[k])
                    } else {
                        acc[k] + row[k] * xn
                    };
                }
            }
            for k in 0..self.config.bins {
                let (re, im) = (acc[k], acc[LANES + k]);
                out[k * self.frames + t] = (re * re + im * im) as f32;
            }
        }
    }
}

/// Set by [`force_portable_kernels`].
static FORCE_PORTABLE: AtomicBool = AtomicBool::new(false);

/// The environment variable that forces the portable kernels when set to `1`.
pub const PORTABLE_KERNELS_ENV: &str = "MYOPILOT_PORTABLE_KERNELS";

/// Makes every hand-written kernel in this process (the network's `hgr::ConvNhwc`, forward and
/// backward, and the spectrogram plans made after the call) run its portable code (plain
/// multiply, then add) instead of the AVX2 + FMA one: a fused multiply-add rounds once where
/// the portable kernel rounds twice, so a trained model's last digits depend on the kernel.
/// Tests that compare a trained model's digits call this first, so they give the same digits on
/// any x86-64 or aarch64 CPU. `MYOPILOT_PORTABLE_KERNELS=1` forces it too (this call cannot
/// undo that). Costs speed only.
pub fn force_portable_kernels(on: bool) {
    FORCE_PORTABLE.store(on, Ordering::Relaxed);
}

/// Whether the portable kernels are forced (by [`force_portable_kernels`] or
/// `MYOPILOT_PORTABLE_KERNELS=1`, read once).
pub fn portable_kernels_forced() -> bool {
    static FROM_ENV: OnceLock<bool> = OnceLock::new();
    FORCE_PORTABLE.load(Ordering::Relaxed)
        || *FROM_ENV
            .get_or_init(|| std::env::var_os(PORTABLE_KERNELS_ENV).is_some_and(|v| v == "1"))
}

/// Whether the AVX2 + FMA kernels run: this CPU has them and the portable kernels are not
/// forced (checked once per call; the standard library caches the detection).
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2_fma() -> bool {
    !portable_kernels_forced()
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
}

/// Whether this CPU runs the AVX2 + FMA kernels: never off x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn has_avx2_fma() -> bool {
    false
}

/// The power spectrogram of one channel's window, frequency-major (`[bin][frame]`), in `f64`.
///
/// Convenience over [`SpectrogramPlan`] for one-off use.
pub fn power_spectrogram(x: &[f64], config: SpectrogramConfig) -> Result<Vec<f64>, SignalError> {
    config.validate(x.len())?;
    let frames = config.frames(x.len());
    let w = hamming_symmetric(config.segment);
    let mut out = vec![0.0; config.bins * frames];
    for t in 0..frames {
        let seg = &x[t * config.hop..t * config.hop + config.segment];
        for k in 0..config.bins {
            let (mut re, mut im) = (0.0, 0.0);
            for (n, (&xn, &wn)) in seg.iter().zip(&w).enumerate() {
                let phase = 2.0 * PI * ((k * n) % config.nfft) as f64 / config.nfft as f64;
                re += wn * xn * phase.cos();
                im -= wn * xn * phase.sin();
            }
            out[k * frames + t] = re * re + im * im;
        }
    }
    Ok(out)
}

/// The same spectrogram by zero-padded FFTs (rustfft), the reference route.
pub fn power_spectrogram_fft(
    x: &[f64],
    config: SpectrogramConfig,
) -> Result<Vec<f64>, SignalError> {
    config.validate(x.len())?;
    let frames = config.frames(x.len());
    let w = hamming_symmetric(config.segment);
    let fft = FftPlanner::<f64>::new().plan_fft_forward(config.nfft);
    let mut buf = vec![Complex64::new(0.0, 0.0); config.nfft];
    let mut out = vec![0.0; config.bins * frames];
    for t in 0..frames {
        buf.iter_mut().for_each(|c| *c = Complex64::new(0.0, 0.0));
        let seg = &x[t * config.hop..t * config.hop + config.segment];
        for (b, (&xn, &wn)) in buf.iter_mut().zip(seg.iter().zip(&w)) {
            *b = Complex64::new(xn * wn, 0.0);
        }
        fft.process(&mut buf);
        for k in 0..config.bins {
            out[k * frames + t] = buf[k].norm_sqr();
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hamming_24_matches_matlab_formula() {
        let w = hamming_symmetric(24);
        assert_eq!(w.len(), 24);
        assert!((w[0] - 0.08).abs() < 1e-15);
        assert!((w[23] - 0.08).abs() < 1e-15);
        for n in 0..12 {
            assert!((w[n] - w[23 - n]).abs() < 1e-15, "symmetric");
        }
    }

    #[test]
    fn three_routes_agree_on_a_300_point_window() {
        let x: Vec<f64> = (0..300)
            .map(|i| (i as f64 * 0.21).sin().abs() + 0.1 * (i as f64 * 1.7).cos())
            .collect();
        let cfg = SpectrogramConfig::default();
        assert_eq!(cfg.frames(300), 24);
        let direct = power_spectrogram(&x, cfg).unwrap();
        let fft = power_spectrogram_fft(&x, cfg).unwrap();
        let plan = SpectrogramPlan::new(cfg, 300).unwrap();
        let mut fast = vec![0.0f32; 13 * 24];
        plan.power_into(&x, &mut fast);
        for i in 0..direct.len() {
            let scale = direct[i].abs().max(1e-12);
            assert!((direct[i] - fft[i]).abs() / scale < 1e-9, "fft at {i}");
            assert!(
                (direct[i] - f64::from(fast[i])).abs() / scale < 1e-6,
                "plan at {i}"
            );
        }
    }

    #[test]
    fn portable_and_simd_kernels_agree() {
        let x: Vec<f64> = (0..300)
            .map(|i| ((i * 7919) % 613) as f64 / 613.0)
            .collect();
        let plan = SpectrogramPlan::new(SpectrogramConfig::default(), 300).unwrap();
        let mut a = vec![0.0f32; 13 * 24];
        let mut b = vec![0.0f32; 13 * 24];
        plan.power_into(&x, &mut a);
        plan.power_kernel::<false>(&x, &mut b);
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() <= 1e-6 * p.abs().max(1e-9), "{p} vs {q}");
        }
    }

    #[test]
    fn dc_of_a_constant_is_the_window_sum_squared() {
        let x = vec![1.0; 24];
        let p = power_spectrogram(&x, SpectrogramConfig::default()).unwrap();
        let s: f64 = hamming_symmetric(24).iter().sum();
        assert!((p[0] - s * s).abs() < 1e-9);
    }

    #[test]
    fn short_windows_and_bad_geometry_are_errors() {
        assert!(power_spectrogram(&[0.0; 10], SpectrogramConfig::default()).is_err());
        let bad = SpectrogramConfig {
            bins: 200,
            ..SpectrogramConfig::default()
        };
        assert!(SpectrogramPlan::new(bad, 300).is_err());
    }
}
