//! Two custom candle operations that make the inception network fast to train on a CPU:
//! `im2col` (so every convolution is one well-shaped matrix multiplication, whose backward candle
//! already does with fast GEMMs) and a 3 × 3, stride-1 max-pool (which candle cannot
//! differentiate unless kernel = stride). Both work on channel-last (NHWC) `f32` tensors, both
//! carry their own backward pass.

use candle_core::{bail, CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

fn contiguous<'a>(storage: &'a CpuStorage, layout: &Layout, op: &str) -> Result<&'a [f32]> {
    let CpuStorage::F32(data) = storage else {
        bail!("{op}: only f32 tensors are supported");
    };
    match layout.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => bail!("{op}: input must be contiguous"),
    }
}

fn nhwc(layout: &Layout, op: &str) -> Result<(usize, usize, usize, usize)> {
    match layout.dims() {
        &[n, h, w, c] => Ok((n, h, w, c)),
        d => bail!("{op}: expected an NHWC tensor, got shape {d:?}"),
    }
}

/// `[N, H, W, C]` → `[N·H·W, k·k·C]`: each row holds the k × k neighbourhood (zero-padded,
/// "same" output size, stride 1) of one pixel, laid out (dy, dx, c).
#[derive(Debug, Clone, Copy)]
pub struct Im2Col {
    /// Kernel side (odd).
    pub k: usize,
}

impl Im2Col {
    /// Calls `tap(row_offset, pixel_offset)` for every in-image tap of every output row: the
    /// tap's place in the im2col matrix and the flat index of the source pixel's first channel.
    /// Forward copies along these pairs, backward scatter-adds along them.
    fn for_each_tap(
        &self,
        (n, h, w, c): (usize, usize, usize, usize),
        mut tap: impl FnMut(usize, usize),
    ) {
        let k = self.k;
        let r = k / 2;
        let row = k * k * c;
        for b in 0..n {
            for y in 0..h {
                for xx in 0..w {
                    let row_start = ((b * h + y) * w + xx) * row;
                    for dy in 0..k {
                        let Some(sy) = (y + dy).checked_sub(r).filter(|&sy| sy < h) else {
                            continue;
                        };
                        for dx in 0..k {
                            let Some(sx) = (xx + dx).checked_sub(r).filter(|&sx| sx < w) else {
                                continue;
                            };
                            tap(row_start + (dy * k + dx) * c, ((b * h + sy) * w + sx) * c);
                        }
                    }
                }
            }
        }
    }

    fn forward(&self, x: &[f32], dims: (usize, usize, usize, usize)) -> Vec<f32> {
        let (n, h, w, c) = dims;
        let mut out = vec![0.0f32; n * h * w * self.k * self.k * c];
        self.for_each_tap(dims, |dst, src| {
            out[dst..dst + c].copy_from_slice(&x[src..src + c]);
        });
        out
    }

    /// The adjoint: scatter-add the rows back onto the image.
    fn backward(&self, g: &[f32], dims: (usize, usize, usize, usize)) -> Vec<f32> {
        let (n, h, w, c) = dims;
        let mut out = vec![0.0f32; n * h * w * c];
        self.for_each_tap(dims, |src, dst| {
            for (d, s) in out[dst..dst + c].iter_mut().zip(&g[src..src + c]) {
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
        if self.k % 2 == 0 {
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
        let g = grad_res.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let out = self.backward(&g, (n, h, w, c));
        Ok(Some(Tensor::from_vec(out, (n, h, w, c), arg.device())?))
    }
}

/// 3 × 3 max-pool with stride 1 and "same" output size on `[N, H, W, C]` (the border takes the
/// maximum over the neighbours that exist). The backward pass routes each gradient to the
/// position that won the maximum (the first one in scan order on ties).
#[derive(Debug, Clone, Copy)]
pub struct MaxPool3;

impl MaxPool3 {
    /// The pooled values only: branch-free, so the channel loop vectorises.
    fn max(x: &[f32], (n, h, w, c): (usize, usize, usize, usize)) -> Vec<f32> {
        let mut out = vec![f32::NEG_INFINITY; n * h * w * c];
        for b in 0..n {
            for y in 0..h {
                for xx in 0..w {
                    let o = ((b * h + y) * w + xx) * c;
                    let dst = &mut out[o..o + c];
                    for sy in y.saturating_sub(1)..(y + 2).min(h) {
                        for sx in xx.saturating_sub(1)..(xx + 2).min(w) {
                            let s = ((b * h + sy) * w + sx) * c;
                            for (d, &v) in dst.iter_mut().zip(&x[s..s + c]) {
                                *d = if v > *d { v } else { *d };
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// The pooled values and, per output, the flat index of the winning input.
    fn argmax(x: &[f32], (n, h, w, c): (usize, usize, usize, usize)) -> (Vec<f32>, Vec<u32>) {
        let mut out = vec![f32::NEG_INFINITY; n * h * w * c];
        let mut arg = vec![0u32; n * h * w * c];
        for b in 0..n {
            for y in 0..h {
                for xx in 0..w {
                    let o = ((b * h + y) * w + xx) * c;
                    for sy in y.saturating_sub(1)..(y + 2).min(h) {
                        for sx in xx.saturating_sub(1)..(xx + 2).min(w) {
                            let s = ((b * h + sy) * w + sx) * c;
                            for ch in 0..c {
                                if x[s + ch] > out[o + ch] {
                                    out[o + ch] = x[s + ch];
                                    arg[o + ch] = (s + ch) as u32;
                                }
                            }
                        }
                    }
                }
            }
        }
        (out, arg)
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

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let dims = arg.dims4()?;
        let x = arg.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let g = grad_res.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let (_, winners) = Self::argmax(&x, dims);
        let mut out = vec![0.0f32; x.len()];
        for (gi, &wi) in g.iter().zip(&winners) {
            out[wi as usize] += gi;
        }
        Ok(Some(Tensor::from_vec(
            out,
            arg.shape().clone(),
            arg.device(),
        )?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn numeric_grad(
        f: impl Fn(&Tensor) -> f32,
        x: &[f32],
        shape: (usize, usize, usize, usize),
    ) -> Vec<f32> {
        let eps = 1e-2f32;
        (0..x.len())
            .map(|i| {
                let mut p = x.to_vec();
                p[i] += eps;
                let mut m = x.to_vec();
                m[i] -= eps;
                let tp = Tensor::from_vec(p, shape, &Device::Cpu).unwrap();
                let tm = Tensor::from_vec(m, shape, &Device::Cpu).unwrap();
                (f(&tp) - f(&tm)) / (2.0 * eps)
            })
            .collect()
    }

    #[test]
    fn im2col_matmul_equals_candle_conv2d_and_gradients_check() {
        let dev = Device::Cpu;
        let (n, h, w, c, o, k) = (2, 4, 5, 3, 2, 3);
        let x: Vec<f32> = (0..n * h * w * c)
            .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
            .collect();
        let wt: Vec<f32> = (0..o * c * k * k)
            .map(|i| ((i * 13 % 17) as f32 - 8.0) / 9.0)
            .collect();
        // candle's own conv2d in NCHW with weight [O, C, k, k] as the reference.
        let xt = Tensor::from_vec(x.clone(), (n, h, w, c), &dev).unwrap();
        let wr = Tensor::from_vec(wt.clone(), (o, c, k, k), &dev).unwrap();
        let reference = xt
            .permute((0, 3, 1, 2))
            .unwrap()
            .contiguous()
            .unwrap()
            .conv2d(&wr, 1, 1, 1, 1)
            .unwrap()
            .permute((0, 2, 3, 1))
            .unwrap()
            .contiguous()
            .unwrap();
        // Ours: im2col rows (dy, dx, c) times the weight laid out [(dy, dx, c), O].
        let wm = wr
            .permute((2, 3, 1, 0))
            .unwrap()
            .contiguous()
            .unwrap()
            .reshape((k * k * c, o))
            .unwrap();
        let ours = xt
            .apply_op1(Im2Col { k })
            .unwrap()
            .matmul(&wm)
            .unwrap()
            .reshape((n, h, w, o))
            .unwrap();
        let diff = (reference - &ours)
            .unwrap()
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!(diff < 1e-5, "conv mismatch {diff}");
        // Gradient of sum(im2col(x)·m)² against finite differences.
        let loss = |t: &Tensor| -> f32 {
            t.apply_op1(Im2Col { k })
                .unwrap()
                .matmul(&wm)
                .unwrap()
                .sqr()
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar()
                .unwrap()
        };
        let var = Var::from_tensor(&xt).unwrap();
        let l = var
            .as_tensor()
            .apply_op1(Im2Col { k })
            .unwrap()
            .matmul(&wm)
            .unwrap()
            .sqr()
            .unwrap()
            .sum_all()
            .unwrap();
        let grads = l.backward().unwrap();
        let g = grads
            .get(var.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let num = numeric_grad(loss, &x, (n, h, w, c));
        for (a, b) in g.iter().zip(&num) {
            assert!((a - b).abs() < 2e-2 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn maxpool_forward_and_gradient() {
        let dev = Device::Cpu;
        let (n, h, w, c) = (1, 3, 4, 2);
        let x: Vec<f32> = (0..n * h * w * c)
            .map(|i| ((i * 29 % 31) as f32) / 5.0)
            .collect();
        let xt = Tensor::from_vec(x.clone(), (n, h, w, c), &dev).unwrap();
        let y = xt
            .apply_op1(MaxPool3)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        // Pixel (1, 1), channel 0: the maximum of its 3×3 neighbourhood.
        let at = |yy: usize, xx: usize, ch: usize| x[(yy * w + xx) * c + ch];
        let expect = (0..3)
            .flat_map(|yy| (0..3).map(move |xx| (yy, xx)))
            .map(|(yy, xx)| at(yy, xx, 0))
            .fold(f32::MIN, f32::max);
        assert_eq!(y[(w + 1) * c], expect);
        let var = Var::from_tensor(&xt).unwrap();
        let l = var
            .as_tensor()
            .apply_op1(MaxPool3)
            .unwrap()
            .sqr()
            .unwrap()
            .sum_all()
            .unwrap();
        let g = l
            .backward()
            .unwrap()
            .get(var.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let loss = |t: &Tensor| -> f32 {
            t.apply_op1(MaxPool3)
                .unwrap()
                .sqr()
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar()
                .unwrap()
        };
        let num = numeric_grad(loss, &x, (n, h, w, c));
        for (a, b) in g.iter().zip(&num) {
            assert!((a - b).abs() < 2e-2 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
}
