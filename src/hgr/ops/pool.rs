//! The 3 × 3, stride-1 max-pool and its backward pass.

use super::{contiguous, nhwc, with_values};
use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

/// 3 × 3 max-pool with stride 1 and "same" output size on `[N, H, W, C]` (the border takes the
/// maximum over the neighbours that exist). The backward pass routes each gradient to the
/// position that won the maximum (the first one in scan order on ties).
#[derive(Debug, Clone, Copy)]
pub struct MaxPool3;

impl MaxPool3 {
    /// The pooled values only, separably (the maximum over the row's three neighbours, then
    /// over the column's three of those: the same values as the 3 × 3 window, in 6 instead of 9
    /// comparisons), branch-free over whole pixel rows so the loops vectorise.
    pub(in crate::hgr) fn max(x: &[f32], (n, h, w, c): (usize, usize, usize, usize)) -> Vec<f32> {
        let wc = w * c;
        let vmax = |d: &mut [f32], s: &[f32]| {
            for (d, &v) in d.iter_mut().zip(s) {
                *d = if v > *d { v } else { *d };
            }
        };
        // Horizontal: each pixel takes the maximum of itself and its left and right neighbours.
        let mut across = x.to_vec();
        for row in 0..n * h {
            let base = row * wc;
            let src = &x[base..base + wc];
            let dst = &mut across[base..base + wc];
            if w > 1 {
                vmax(&mut dst[..wc - c], &src[c..]);
                vmax(&mut dst[c..], &src[..wc - c]);
            }
        }
        // Vertical: each row takes the maximum of itself and the rows above and below.
        let mut out = across.clone();
        for b in 0..n {
            for y in 0..h {
                let o = (b * h + y) * wc;
                if y > 0 {
                    let above = o - wc;
                    vmax(&mut out[o..o + wc], &across[above..above + wc]);
                }
                if y + 1 < h {
                    let below = o + wc;
                    vmax(&mut out[o..o + wc], &across[below..below + wc]);
                }
            }
        }
        out
    }

    /// The pooled values and, per output, the flat index of the winning input (the first in
    /// scan order on ties): the plain definition, which the tests hold the fast paths to.
    #[cfg(test)]
    pub(super) fn argmax(
        x: &[f32],
        (n, h, w, c): (usize, usize, usize, usize),
    ) -> (Vec<f32>, Vec<u32>) {
        let mut out = vec![f32::NEG_INFINITY; n * h * w * c];
        let mut arg = vec![0u32; n * h * w * c];
        let lanes: Vec<u32> = (0..c as u32).collect();
        for b in 0..n {
            for y in 0..h {
                for xx in 0..w {
                    let o = ((b * h + y) * w + xx) * c;
                    let best = &mut out[o..o + c];
                    let win = &mut arg[o..o + c];
                    for sy in y.saturating_sub(1)..(y + 2).min(h) {
                        for sx in xx.saturating_sub(1)..(xx + 2).min(w) {
                            let s = ((b * h + sy) * w + sx) * c;
                            let base = s as u32;
                            for (((bv, wv), &v), &lane) in best
                                .iter_mut()
                                .zip(win.iter_mut())
                                .zip(&x[s..s + c])
                                .zip(&lanes)
                            {
                                let better = v > *bv;
                                *bv = if better { v } else { *bv };
                                *wv = if better { base + lane } else { *wv };
                            }
                        }
                    }
                }
            }
        }
        (out, arg)
    }
}

impl MaxPool3 {
    /// The backward pass: each output's gradient goes to the first input of its 3 × 3 window,
    /// in scan order, that equals the pooled value (the window's first maximum, as
    /// [`MaxPool3::argmax`] picks it), with branch-free masks over each pixel's channels. With
    /// AVX2 where the CPU has it (the same bits: only selects and the same additions in the
    /// same order).
    pub(in crate::hgr) fn route(
        x: &[f32],
        pooled: &[f32],
        g: &[f32],
        dims: (usize, usize, usize, usize),
    ) -> Vec<f32> {
        #[cfg(target_arch = "x86_64")]
        if crate::signal::has_avx2_fma() {
            // SAFETY: the CPU was just checked to have AVX2.
            return unsafe { Self::route_avx2(x, pooled, g, dims) };
        }
        Self::route_in(x, pooled, g, dims)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn route_avx2(
        x: &[f32],
        pooled: &[f32],
        g: &[f32],
        dims: (usize, usize, usize, usize),
    ) -> Vec<f32> {
        Self::route_in(x, pooled, g, dims)
    }

    /// [`MaxPool3::route`]'s work: per output pixel (in scan order, so each input's sum comes
    /// in the same order as the plain definition's), its window's flat offsets on the stack,
    /// the same nine for every pixel whose window lies in the image.
    #[inline(always)]
    pub(super) fn route_in(
        x: &[f32],
        pooled: &[f32],
        g: &[f32],
        (n, h, w, c): (usize, usize, usize, usize),
    ) -> Vec<f32> {
        let mut out = vec![0.0f32; x.len()];
        // Per channel, the scan position (0..9) of the window's first input equal to the
        // pooled value: the positions are visited last to first, so the first one writes last.
        let mut first = vec![0.0f32; c];
        let mut window = [0usize; 9];
        for b in 0..n {
            for y in 0..h {
                for xx in 0..w {
                    let o = ((b * h + y) * w + xx) * c;
                    let mut len = 0;
                    for sy in y.saturating_sub(1)..(y + 2).min(h) {
                        for sx in xx.saturating_sub(1)..(xx + 2).min(w) {
                            window[len] = ((b * h + sy) * w + sx) * c;
                            len += 1;
                        }
                    }
                    let (p, gp) = (&pooled[o..o + c], &g[o..o + c]);
                    route_pixel(&mut out, x, p, gp, &window[..len], &mut first);
                }
            }
        }
        out
    }
}

/// One output pixel's routing: `window` its inputs' flat offsets in scan order, `p` and `gp`
/// its pooled values and gradients (C each), `first` scratch of C.
#[inline(always)]
fn route_pixel(
    out: &mut [f32],
    x: &[f32],
    p: &[f32],
    gp: &[f32],
    window: &[usize],
    first: &mut [f32],
) {
    let c = p.len();
    first.fill(f32::NAN);
    for (k, &s) in window.iter().enumerate().rev() {
        mark_equal(first, &x[s..s + c], p, k as f32);
    }
    for (k, &s) in window.iter().enumerate() {
        add_where(&mut out[s..s + c], first, gp, k as f32);
    }
}

/// `mark[i] = k` where `x[i] == target[i]` (one select per lane: vectorises).
#[inline(always)]
fn mark_equal(mark: &mut [f32], x: &[f32], target: &[f32], k: f32) {
    for ((m, &v), &t) in mark.iter_mut().zip(x).zip(target) {
        *m = if v == t { k } else { *m };
    }
}

/// `out[i] += g[i]` where `mark[i] == k` (one select and add per lane: vectorises).
#[inline(always)]
fn add_where(out: &mut [f32], mark: &[f32], g: &[f32], k: f32) {
    for ((o, &m), &gv) in out.iter_mut().zip(mark).zip(g) {
        *o += if m == k { gv } else { 0.0 };
    }
}

impl CustomOp1 for MaxPool3 {
    fn name(&self) -> &'static str {
        "maxpool3-nhwc"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let dims = nhwc(layout, self.name())?;
        let x = contiguous(storage, layout, self.name())?;
        Ok((CpuStorage::F32(Self::max(x, dims)), layout.shape().clone()))
    }

    fn bwd(&self, arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let dims = arg.dims4()?;
        let out = with_values(arg, self.name(), |x| {
            with_values(res, self.name(), |pooled| {
                with_values(grad_res, self.name(), |g| Self::route(x, pooled, g, dims))
            })
        })???;
        Ok(Some(Tensor::from_vec(
            out,
            arg.shape().clone(),
            arg.device(),
        )?))
    }
}
