//! The column matrix of a k × k neighbourhood: the plain convolution the direct one is tested against.

use super::{contiguous, nhwc, with_values};
use candle_core::{bail, CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

/// `[N, H, W, C]` → `[N·H·W, k·k·C]`: each row holds the k × k neighbourhood (zero-padded,
/// "same" output size, stride 1) of one pixel, laid out (dy, dx, c).
#[derive(Debug, Clone, Copy)]
pub struct Im2Col {
    /// Kernel side (odd).
    pub k: usize,
}

impl Im2Col {
    /// Calls `run(row_offset, pixel_offset, len)` for every contiguous run of in-image taps:
    /// for one output pixel and one kernel row dy, the taps dx that fall inside the image read
    /// neighbouring pixels, which lie next to each other in NHWC memory, so each run is one
    /// slice of `len` values at `row_offset` of the im2col matrix and `pixel_offset` of the
    /// image. Forward copies along these runs, backward adds along them.
    fn for_each_run(
        &self,
        (n, h, w, c): (usize, usize, usize, usize),
        mut run: impl FnMut(usize, usize, usize),
    ) {
        let k = self.k;
        let r = k / 2;
        let row = k * k * c;
        for b in 0..n {
            for y in 0..h {
                for xx in 0..w {
                    let row_start = ((b * h + y) * w + xx) * row;
                    // Taps dx with 0 ≤ xx + dx − r < w.
                    let dx0 = r.saturating_sub(xx);
                    let dx1 = k.min(w + r - xx);
                    if dx1 <= dx0 {
                        continue;
                    }
                    let len = (dx1 - dx0) * c;
                    let sx0 = xx + dx0 - r;
                    for dy in 0..k {
                        let Some(sy) = (y + dy).checked_sub(r).filter(|&sy| sy < h) else {
                            continue;
                        };
                        run(
                            row_start + (dy * k + dx0) * c,
                            ((b * h + sy) * w + sx0) * c,
                            len,
                        );
                    }
                }
            }
        }
    }

    fn forward(&self, x: &[f32], dims: (usize, usize, usize, usize)) -> Vec<f32> {
        let (n, h, w, c) = dims;
        let mut out = vec![0.0f32; n * h * w * self.k * self.k * c];
        self.for_each_run(dims, |dst, src, len| {
            out[dst..dst + len].copy_from_slice(&x[src..src + len]);
        });
        out
    }

    /// The adjoint: scatter-add the rows back onto the image.
    fn backward(&self, g: &[f32], dims: (usize, usize, usize, usize)) -> Vec<f32> {
        let (n, h, w, c) = dims;
        let mut out = vec![0.0f32; n * h * w * c];
        self.for_each_run(dims, |src, dst, len| {
            for (d, s) in out[dst..dst + len].iter_mut().zip(&g[src..src + len]) {
                *d += s;
            }
        });
        out
    }
}

impl CustomOp1 for Im2Col {
    fn name(&self) -> &'static str {
        "im2col-nhwc"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let dims = nhwc(layout, self.name())?;
        if self.k.is_multiple_of(2) {
            bail!("im2col: kernel side must be odd, got {}", self.k);
        }
        let x = contiguous(storage, layout, self.name())?;
        let (n, h, w, c) = dims;
        let out = self.forward(x, dims);
        Ok((
            CpuStorage::F32(out),
            Shape::from((n * h * w, self.k * self.k * c)),
        ))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let (n, h, w, c) = arg.dims4()?;
        let out = with_values(grad_res, self.name(), |g| self.backward(g, (n, h, w, c)))?;
        Ok(Some(Tensor::from_vec(out, (n, h, w, c), arg.device())?))
    }
}
