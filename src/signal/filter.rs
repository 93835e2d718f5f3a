//! Butterworth low-pass design as cascaded second-order sections, and a streaming SOS filter.
//!
//! The design follows the textbook route that scipy's `butter(..., output="sos")` also takes:
//! analog prototype poles, frequency pre-warping, the bilinear transform, conjugate poles paired
//! into sections ordered from the pole pair farthest from the unit circle to the nearest, and the
//! overall gain put into the first section. The tests compare coefficients and filtered real EMG
//! with fixtures written by scipy (`tools/gen_fixtures.py`).

use super::SignalError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What low-pass to build: order, cut-off and sampling rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FilterSpec {
    /// Filter order (number of poles), 1..=12.
    pub order: usize,
    /// −3 dB cut-off frequency in Hz, below Nyquist.
    pub cutoff_hz: f64,
    /// Sampling rate in Hz.
    pub fs_hz: f64,
}

impl FilterSpec {
    /// The paper's filter: 4th order at 15 Hz on the 200 Hz EMG clock.
    pub const PAPER: FilterSpec = FilterSpec {
        order: 4,
        cutoff_hz: 15.0,
        fs_hz: 200.0,
    };
}

impl Default for FilterSpec {
    fn default() -> Self {
        FilterSpec::PAPER
    }
}

/// One second-order section: `b` numerator, `a` denominator with `a[0] == 1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Biquad {
    /// Numerator coefficients b0, b1, b2.
    pub b: [f64; 3],
    /// Denominator coefficients 1, a1, a2.
    pub a: [f64; 3],
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Complex {
    re: f64,
    im: f64,
}

impl Complex {
    fn div(self, o: Complex) -> Complex {
        let d = o.re * o.re + o.im * o.im;
        Complex {
            re: (self.re * o.re + self.im * o.im) / d,
            im: (self.im * o.re - self.re * o.im) / d,
        }
    }
    fn mul(self, o: Complex) -> Complex {
        Complex {
            re: self.re * o.re - self.im * o.im,
            im: self.re * o.im + self.im * o.re,
        }
    }
    fn norm(self) -> f64 {
        self.re.hypot(self.im)
    }
}

/// Designs a digital Butterworth low-pass as second-order sections.
///
/// Returns `ceil(order / 2)` sections; an odd order's real pole sits in a first-order section
/// (`b2 = a2 = 0`). Errors when the order is 0 or above 12, or the cut-off is not inside
/// (0, fs/2).
pub fn butterworth_lowpass_sos(spec: FilterSpec) -> Result<Vec<Biquad>, SignalError> {
    let FilterSpec {
        order,
        cutoff_hz,
        fs_hz,
    } = spec;
    if order == 0 || order > 12 {
        return Err(SignalError::InvalidFilter(format!(
            "order {order} is outside 1..=12"
        )));
    }
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(SignalError::InvalidFilter(format!(
            "sampling rate {fs_hz} Hz is not positive"
        )));
    }
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < fs_hz / 2.0) {
        return Err(SignalError::InvalidFilter(format!(
            "cut-off {cutoff_hz} Hz is not inside (0, {} Hz)",
            fs_hz / 2.0
        )));
    }
    let n = order as i64;
    // Pre-warped analog cut-off (rad/s) and the bilinear transform's 2·fs.
    let fs2 = 2.0 * fs_hz;
    let warped = fs2 * (PI * cutoff_hz / fs_hz).tan();
    // Analog prototype poles -exp(iπm/2N), m = -N+1, -N+3, …, N-1, scaled to the cut-off,
    // mapped to z by the bilinear transform.
    let mut digital = Vec::with_capacity(order);
    let mut gain_den = Complex { re: 1.0, im: 0.0 };
    let mut m = -n + 1;
    while m < n {
        let theta = PI * m as f64 / (2.0 * n as f64);
        let p = Complex {
            re: -warped * theta.cos(),
            im: -warped * theta.sin(),
        };
        let num = Complex {
            re: fs2 + p.re,
            im: p.im,
        };
        let den = Complex {
            re: fs2 - p.re,
            im: -p.im,
        };
        gain_den = gain_den.mul(den);
        digital.push(num.div(den));
        m += 2;
    }
    let gain = warped.powi(order as i32) / gain_den.re;
    // One representative per conjugate pair (im > 0) plus the real pole of an odd order.
    let mut sections: Vec<(f64, Biquad)> = Vec::new();
    for p in &digital {
        if p.im > 1e-300 {
            sections.push((
                p.norm(),
                Biquad {
                    b: [1.0, 2.0, 1.0],
                    a: [1.0, -2.0 * p.re, p.re * p.re + p.im * p.im],
                },
            ));
        } else if p.im.abs() <= 1e-300 {
            sections.push((
                p.re.abs(),
                Biquad {
                    b: [1.0, 1.0, 0.0],
                    a: [1.0, -p.re, 0.0],
                },
            ));
        }
    }
    // Farthest from the unit circle first, nearest last (as scipy's zpk2sos orders them).
    sections.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Biquad> = sections.into_iter().map(|(_, s)| s).collect();
    if let Some(first) = out.first_mut() {
        for b in &mut first.b {
            *b *= gain;
        }
    }
    Ok(out)
}

/// A causal, streaming cascade of second-order sections for one channel.
///
/// Direct form II transposed, `f64` state carried across calls, so one long stream and the same
/// stream pushed in chunks give identical output. Starts from rest (zero state).
#[derive(Debug, Clone)]
pub struct SosFilter {
    sections: Vec<Biquad>,
    state: Vec<[f64; 2]>,
}

impl SosFilter {
    /// A filter at rest over the given sections.
    pub fn new(sections: Vec<Biquad>) -> SosFilter {
        let state = vec![[0.0; 2]; sections.len()];
        SosFilter { sections, state }
    }

    /// The paper's low-pass (see [`FilterSpec::PAPER`]) at rest.
    pub fn from_spec(spec: FilterSpec) -> Result<SosFilter, SignalError> {
        Ok(SosFilter::new(butterworth_lowpass_sos(spec)?))
    }

    /// The sections this filter runs.
    pub fn sections(&self) -> &[Biquad] {
        &self.sections
    }

    /// Filters one sample, advancing the state.
    #[inline]
    pub fn push(&mut self, x: f64) -> f64 {
        let mut v = x;
        for (s, z) in self.sections.iter().zip(self.state.iter_mut()) {
            let y = s.b[0] * v + z[0];
            z[0] = s.b[1] * v - s.a[1] * y + z[1];
            z[1] = s.b[2] * v - s.a[2] * y;
            v = y;
        }
        v
    }

    /// Back to rest, as at construction.
    pub fn reset(&mut self) {
        for z in &mut self.state {
            *z = [0.0; 2];
        }
    }
}

/// The same cascade run over several channels at once, one shared set of coefficients and a
/// state per channel: the per-channel loop is innermost, so it runs as SIMD across channels.
/// Output is identical, bit for bit, to one [`SosFilter`] per channel.
#[derive(Debug, Clone)]
pub struct SosBank {
    sections: Vec<Biquad>,
    channels: usize,
    /// `state[(s * 2 + i) * channels + c]`: state i of section s for channel c.
    state: Vec<f64>,
}

impl SosBank {
    /// A bank of `channels` filters at rest.
    pub fn new(sections: Vec<Biquad>, channels: usize) -> SosBank {
        let state = vec![0.0; sections.len() * 2 * channels];
        SosBank {
            sections,
            channels,
            state,
        }
    }

    /// Channels in the bank.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Filters one sample per channel in place: `x[c]` in, filtered `x[c]` out.
    #[inline]
    pub fn push(&mut self, x: &mut [f64]) {
        let n = self.channels;
        assert_eq!(x.len(), n, "one value per channel");
        for (s, st) in self.sections.iter().zip(self.state.chunks_exact_mut(2 * n)) {
            // Coefficients in locals and slices of one known length: the loop below has no
            // bounds checks and no reloads, so it vectorises across channels.
            let [b0, b1, b2] = s.b;
            let [_, a1, a2] = s.a;
            let (z0, z1) = st.split_at_mut(n);
            let x = &mut x[..n];
            let z1 = &mut z1[..n];
            for c in 0..n {
                let v = x[c];
                let y = b0 * v + z0[c];
                z0[c] = b1 * v - a1 * y + z1[c];
                z1[c] = b2 * v - a2 * y;
                x[c] = y;
            }
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.state.iter_mut().for_each(|v| *v = 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_filter_has_unit_dc_gain_and_two_sections() {
        let sos = butterworth_lowpass_sos(FilterSpec::PAPER).unwrap();
        assert_eq!(sos.len(), 2);
        let dc: f64 = sos
            .iter()
            .map(|s| s.b.iter().sum::<f64>() / s.a.iter().sum::<f64>())
            .product();
        assert!((dc - 1.0).abs() < 1e-12, "dc gain {dc}");
        // Stable: every section's poles inside the unit circle (|a2| < 1 for a pair).
        for s in &sos {
            assert!(s.a[2].abs() < 1.0);
        }
    }

    #[test]
    fn odd_order_has_a_first_order_section() {
        let sos = butterworth_lowpass_sos(FilterSpec {
            order: 5,
            cutoff_hz: 10.0,
            fs_hz: 200.0,
        })
        .unwrap();
        assert_eq!(sos.len(), 3);
        assert_eq!(sos.iter().filter(|s| s.a[2] == 0.0).count(), 1);
    }

    #[test]
    fn bad_specs_are_errors() {
        for (order, fc) in [(0, 15.0), (13, 15.0), (4, 0.0), (4, 100.0), (4, f64::NAN)] {
            let r = butterworth_lowpass_sos(FilterSpec {
                order,
                cutoff_hz: fc,
                fs_hz: 200.0,
            });
            assert!(r.is_err(), "order {order} fc {fc}");
        }
    }

    #[test]
    fn streaming_in_chunks_equals_one_stream() {
        let xs: Vec<f64> = (0..500)
            .map(|i| ((i * 37 % 101) as f64 / 50.0) - 1.0)
            .collect();
        let mut one = SosFilter::from_spec(FilterSpec::PAPER).unwrap();
        let whole: Vec<f64> = xs.iter().map(|&x| one.push(x)).collect();
        let mut chunked = SosFilter::from_spec(FilterSpec::PAPER).unwrap();
        let mut parts = Vec::new();
        for chunk in xs.chunks(7) {
            parts.extend(chunk.iter().map(|&x| chunked.push(x)));
        }
        assert_eq!(whole, parts);
    }

    #[test]
    fn a_bank_equals_one_filter_per_channel_bit_for_bit() {
        let sos = butterworth_lowpass_sos(FilterSpec::PAPER).unwrap();
        let mut bank = SosBank::new(sos.clone(), 3);
        let mut singles: Vec<SosFilter> = (0..3).map(|_| SosFilter::new(sos.clone())).collect();
        for i in 0..300 {
            let mut x: Vec<f64> = (0..3).map(|c| ((i * (c + 2)) % 11) as f64 / 7.0).collect();
            let expected: Vec<f64> = x
                .iter()
                .zip(&mut singles)
                .map(|(v, f)| f.push(*v))
                .collect();
            bank.push(&mut x);
            assert_eq!(x, expected);
        }
    }
}
