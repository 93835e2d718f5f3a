//! One inception block of the Q-network as one candle operation, forward and backward: the
//! fused 1×1 reduce, the 3×3 and 5×5 branches, the max-pool branch and the concatenation, with
//! every bias + ReLU, over plain slices.
//!
//! Why: as a graph of candle operations a block is about twenty tensors a step (the reduce's
//! three channel slices and their copies, the concatenation, each gradient padded back to the
//! reduce's width with zeros and summed), and training spent as long allocating, copying and
//! adding those as in the convolutions themselves. As one operation the block allocates its
//! activations once, keeps what its backward needs, and writes each gradient where it belongs.
//! The values are the graph's (`tests` holds the two together), the weights stay the same
//! variables (they are concatenated into the operation's one parameter vector, whose gradient
//! candle splits back onto them), so profiles load as before.

use super::ops::{
    bias_relu, contiguous, nhwc, portable_kernels_forced, relu_grad, with_values, ConvNhwc,
    MaxPool3,
};
use candle_core::{bail, CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};
use std::sync::Mutex;

/// The block: input channels and filters per branch F; output `[N, H, W, 4F]` as
/// `[branch 1 | 3×3 | 5×5 | pool]`. Its second operand is [`InceptionOp::parameters`]'s
/// vector. One value per forward pass: it keeps that pass's activations for its backward.
#[derive(Debug)]
pub struct InceptionOp {
    /// Channels of the block's input.
    pub inp: usize,
    /// Filters per branch F.
    pub filters: usize,
    /// Whether the input's gradient is wanted (not for the first block, which reads the
    /// observation: nothing learns from its gradient, so it is not computed).
    pub input_gradient: bool,
    saved: Mutex<Option<Saved>>,
}

/// What the backward pass reads of its forward pass.
#[derive(Debug)]
pub(super) struct Saved {
    /// The reduce's output after ReLU, `[P, 3F]`.
    reduced: Vec<f32>,
    /// Its 3×3 and 5×5 branch inputs, `[P, F]` each.
    in3: Vec<f32>,
    in5: Vec<f32>,
    /// The branches' outputs after ReLU, `[P, F]` each.
    out3: Vec<f32>,
    out5: Vec<f32>,
    out_pool: Vec<f32>,
    /// The max-pooled input, `[P, inp]`.
    pooled: Vec<f32>,
}

/// The lengths of the parameter vector's eight parts, in order: reduce weight `[3F, inp]` and
/// bias, 3×3 weight `[F, 9F]` and bias, 5×5 weight `[F, 25F]` and bias, pool projection weight
/// `[F, inp]` and bias.
fn part_lengths(inp: usize, f: usize) -> [usize; 8] {
    [3 * f * inp, 3 * f, 9 * f * f, f, 25 * f * f, f, f * inp, f]
}

/// The parameter vector cut into its eight parts.
fn split(p: &[f32], inp: usize, f: usize) -> [&[f32]; 8] {
    let mut rest = p;
    part_lengths(inp, f).map(|n| {
        let (a, b) = rest.split_at(n.min(rest.len()));
        rest = b;
        a
    })
}

/// Channels `[from, from + n)` of rows `width` wide, as rows of `n`.
fn channels(v: &[f32], width: usize, from: usize, n: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(v.len() / width.max(1) * n);
    for row in v.chunks_exact(width.max(1)) {
        push_run(&mut out, &row[from..from + n]);
    }
    out
}

/// Rows joined side by side: `parts` of `(values, width)` with equal row counts.
fn join(parts: &[(&[f32], usize)], rows: usize) -> Vec<f32> {
    let width: usize = parts.iter().map(|p| p.1).sum();
    let mut out = Vec::with_capacity(rows * width);
    for r in 0..rows {
        for &(v, w) in parts {
            push_run(&mut out, &v[r * w..(r + 1) * w]);
        }
    }
    out
}

/// Appends `run` to `out`: runs of eight (a branch's F = 8 channels of a pixel, the copies a
/// block makes most) as one fixed-size move, not a call to the library's copy per pixel.
#[inline(always)]
fn push_run(out: &mut Vec<f32>, run: &[f32]) {
    match <&[f32; 8]>::try_from(run) {
        Ok(eight) => out.extend_from_slice(eight),
        Err(_) => out.extend_from_slice(run),
    }
}

impl InceptionOp {
    /// A block operation for `inp` input channels and `filters` per branch, with its input's
    /// gradient or without.
    pub fn new(inp: usize, filters: usize, input_gradient: bool) -> InceptionOp {
        InceptionOp {
            inp,
            filters,
            input_gradient,
            saved: Mutex::new(None),
        }
    }

    /// The parameter vector of a block from its variables, in [`part_lengths`]'s order
    /// (weights flattened): the operation's second operand. Differentiable: candle's backward
    /// of the concatenation hands each variable its part of the vector's gradient.
    pub fn parameters(parts: [&Tensor; 8]) -> Result<Tensor> {
        let flat: Vec<Tensor> = parts
            .iter()
            .map(|t| t.flatten_all())
            .collect::<Result<_>>()?;
        Tensor::cat(&flat, 0)
    }

    /// The block's output `[P, 4F]` and what its backward needs.
    pub(super) fn compute(
        &self,
        x: &[f32],
        p: &[f32],
        dims: (usize, usize, usize, usize),
        portable: bool,
    ) -> (Vec<f32>, Saved) {
        let (n, h, w, c) = dims;
        let f = self.filters;
        let pixels = n * h * w;
        let [wr, br, w3, b3, w5, b5, wp, bp] = split(p, c, f);
        let one = ConvNhwc { k: 1 };
        let mut reduced = one.forward(x, wr, dims, 3 * f, portable);
        bias_relu(&mut reduced, br);
        let in3 = channels(&reduced, 3 * f, f, f);
        let in5 = channels(&reduced, 3 * f, 2 * f, f);
        let branch = (n, h, w, f);
        let mut out3 = ConvNhwc { k: 3 }.forward(&in3, w3, branch, f, portable);
        bias_relu(&mut out3, b3);
        let mut out5 = ConvNhwc { k: 5 }.forward(&in5, w5, branch, f, portable);
        bias_relu(&mut out5, b5);
        let pooled = MaxPool3::max(x, dims);
        let mut out_pool = one.forward(&pooled, wp, dims, f, portable);
        bias_relu(&mut out_pool, bp);
        let out = join(
            &[
                (&channels(&reduced, 3 * f, 0, f), f),
                (&out3, f),
                (&out5, f),
                (&out_pool, f),
            ],
            pixels,
        );
        let saved = Saved {
            reduced,
            in3,
            in5,
            out3,
            out5,
            out_pool,
            pooled,
        };
        (out, saved)
    }

    /// The input's gradient (when [`InceptionOp::input_gradient`]) and the parameter vector's,
    /// from the output's `g` (`[P, 4F]`).
    pub(super) fn gradients(
        &self,
        x: &[f32],
        p: &[f32],
        g: &[f32],
        s: &Saved,
        dims: (usize, usize, usize, usize),
        portable: bool,
    ) -> (Option<Vec<f32>>, Vec<f32>) {
        let (n, h, w, c) = dims;
        let f = self.filters;
        let pixels = n * h * w;
        let [wr, _, w3, _, w5, _, wp, _] = split(p, c, f);
        let one = ConvNhwc { k: 1 };
        let branch = (n, h, w, f);
        let mut g3 = channels(g, 4 * f, f, f);
        let gb3 = relu_grad(&mut g3, &s.out3, f);
        let (gx3, gw3) = ConvNhwc { k: 3 }.backward(&s.in3, w3, &g3, branch, f, portable);
        let mut g5 = channels(g, 4 * f, 2 * f, f);
        let gb5 = relu_grad(&mut g5, &s.out5, f);
        let (gx5, gw5) = ConvNhwc { k: 5 }.backward(&s.in5, w5, &g5, branch, f, portable);
        let mut gp = channels(g, 4 * f, 3 * f, f);
        let gbp = relu_grad(&mut gp, &s.out_pool, f);
        let g1 = channels(g, 4 * f, 0, f);
        let mut gr = join(&[(&g1, f), (&gx3, f), (&gx5, f)], pixels);
        let gbr = relu_grad(&mut gr, &s.reduced, 3 * f);
        let (gx, gwr, gwp) = if self.input_gradient {
            let (g_pooled, gwp) = one.backward(&s.pooled, wp, &gp, dims, f, portable);
            let gx_pool = MaxPool3::route(x, &s.pooled, &g_pooled, dims);
            let (mut gx, gwr) = one.backward(x, wr, &gr, dims, 3 * f, portable);
            for (a, b) in gx.iter_mut().zip(&gx_pool) {
                *a += b;
            }
            (Some(gx), gwr, gwp)
        } else {
            let gwp = one.weight_gradient(&s.pooled, &gp, dims, f, portable);
            (
                None,
                one.weight_gradient(x, &gr, dims, 3 * f, portable),
                gwp,
            )
        };
        let gparams: Vec<f32> = [&gwr, &gbr, &gw3, &gb3, &gw5, &gb5, &gwp, &gbp]
            .iter()
            .flat_map(|v| v.iter().copied())
            .collect();
        (gx, gparams)
    }
}

impl CustomOp2 for InceptionOp {
    fn name(&self) -> &'static str {
        "inception-block"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let dims = nhwc(l1, self.name())?;
        let (n, h, w, c) = dims;
        if c != self.inp {
            bail!(
                "inception-block: input has {c} channels, the block takes {}",
                self.inp
            );
        }
        let want: usize = part_lengths(self.inp, self.filters).iter().sum();
        if l2.dims() != [want] {
            bail!(
                "inception-block: parameters must be [{want}], got {:?}",
                l2.dims()
            );
        }
        let x = contiguous(s1, l1, self.name())?;
        let p = contiguous(s2, l2, self.name())?;
        let (out, saved) = self.compute(x, p, dims, portable_kernels_forced());
        if let Ok(mut slot) = self.saved.lock() {
            *slot = Some(saved);
        }
        Ok((
            CpuStorage::F32(out),
            Shape::from((n, h, w, 4 * self.filters)),
        ))
    }

    fn bwd(
        &self,
        x: &Tensor,
        params: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let dims = x.dims4()?;
        let portable = portable_kernels_forced();
        // The forward pass's activations; recomputed if they are gone (a second backward).
        let kept = self.saved.lock().ok().and_then(|mut s| s.take());
        let (gx, gp) = with_values(x, self.name(), |xv| {
            with_values(params, self.name(), |pv| {
                with_values(grad_res, self.name(), |g| {
                    let saved = match kept {
                        Some(s) => s,
                        None => self.compute(xv, pv, dims, portable).1,
                    };
                    self.gradients(xv, pv, g, &saved, dims, portable)
                })
            })
        })???;
        let gx = match gx {
            Some(gx) => Some(Tensor::from_vec(gx, x.shape().clone(), x.device())?),
            None => None,
        };
        Ok((
            gx,
            Some(Tensor::from_vec(gp, params.shape().clone(), x.device())?),
        ))
    }
}
