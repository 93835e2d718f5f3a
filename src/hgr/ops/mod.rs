//! Custom candle operations that make the inception network fast to train and run on a CPU,
//! all on channel-last (NHWC) `f32` tensors and all with their own backward pass:
//! - [`ConvNhwc`]: a k × k "same" convolution computed directly (AVX2 + FMA when the CPU has
//!   them), with no column matrix forward or backward;
//! - [`BiasRelu`]: bias + ReLU in one pass (candle's broadcast add takes a slow strided path for
//!   a bias row): what the block as a graph of operations, the fused block's reference, uses;
//! - [`MaxPool3`]: a 3 × 3, stride-1 max-pool (candle cannot differentiate one unless
//!   kernel = stride);
//! - [`Im2Col`]: the column matrix of a k × k neighbourhood, so a convolution is one GEMM: the
//!   plain formulation the direct convolution is tested against.

use candle_core::{bail, CpuStorage, CustomOp2, Layout, Result, Shape, Storage, Tensor};

pub use crate::signal::{force_portable_kernels, portable_kernels_forced, PORTABLE_KERNELS_ENV};

pub(in crate::hgr) fn contiguous<'a>(
    storage: &'a CpuStorage,
    layout: &Layout,
    op: &str,
) -> Result<&'a [f32]> {
    let CpuStorage::F32(data) = storage else {
        bail!("{op}: only f32 tensors are supported");
    };
    match layout.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => bail!("{op}: input must be contiguous"),
    }
}

/// Runs `f` on a tensor's values as one contiguous `f32` slice, copying only when it is strided
/// (the backward passes read large gradients: no copy for the usual contiguous ones).
pub(in crate::hgr) fn with_values<R>(
    t: &Tensor,
    op: &str,
    f: impl FnOnce(&[f32]) -> R,
) -> Result<R> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    match &*storage {
        Storage::Cpu(cpu) => Ok(f(contiguous(cpu, layout, op)?)),
        _ => bail!("{op}: only CPU tensors are supported"),
    }
}

pub(in crate::hgr) fn nhwc(layout: &Layout, op: &str) -> Result<(usize, usize, usize, usize)> {
    match layout.dims() {
        &[n, h, w, c] => Ok((n, h, w, c)),
        d => bail!("{op}: expected an NHWC tensor, got shape {d:?}"),
    }
}

mod conv;
mod im2col;
mod pool;

pub use conv::ConvNhwc;
pub use im2col::Im2Col;
pub use pool::MaxPool3;

/// `v ← max(v + bias, 0)` over rows of `bias.len()` values.
pub(in crate::hgr) fn bias_relu(v: &mut [f32], bias: &[f32]) {
    if bias.is_empty() {
        return;
    }
    for row in v.chunks_exact_mut(bias.len()) {
        for (x, &b) in row.iter_mut().zip(bias) {
            let s = *x + b;
            *x = if s > 0.0 { s } else { 0.0 };
        }
    }
}

/// The gradient through a ReLU (zero where its output was not positive), in place, and the
/// bias's gradient (the column sums of what passes).
pub(in crate::hgr) fn relu_grad(g: &mut [f32], out: &[f32], width: usize) -> Vec<f32> {
    let mut gb = vec![0.0f32; width];
    if width == 0 {
        return gb;
    }
    for (gr, or) in g.chunks_exact_mut(width).zip(out.chunks_exact(width)) {
        for ((gv, &ov), acc) in gr.iter_mut().zip(or).zip(gb.iter_mut()) {
            *gv = if ov > 0.0 { *gv } else { 0.0 };
            *acc += *gv;
        }
    }
    gb
}

/// `relu(x + bias)` for `x: [M, C]` and `bias: [C]`, in one pass: what every convolution of the
/// inception blocks ends in. Backward: the gradient passes where the output is positive; the
/// bias gets its column sums.
#[derive(Debug, Clone, Copy)]
pub struct BiasRelu;

impl CustomOp2 for BiasRelu {
    fn name(&self) -> &'static str {
        "bias-relu"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let x = contiguous(s1, l1, self.name())?;
        let b = contiguous(s2, l2, self.name())?;
        let c = match (l1.dims(), l2.dims()) {
            (&[_, c], &[cb]) if c == cb => c,
            (a, b) => bail!("bias-relu: expected [M, C] and [C], got {a:?} and {b:?}"),
        };
        let mut out = x.to_vec();
        bias_relu(&mut out, &b[..c]);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        _x: &Tensor,
        bias: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let c = bias.elem_count();
        let mut g = with_values(grad_res, self.name(), |g| g.to_vec())?;
        let gb = with_values(res, self.name(), |out| relu_grad(&mut g, out, c))?;
        let gx = Tensor::from_vec(g, res.shape().clone(), res.device())?;
        let gb = Tensor::from_vec(gb, bias.shape().clone(), bias.device())?;
        Ok((Some(gx), Some(gb)))
    }
}

/// Largest |a − b| over two tensors of one shape (tests of the ops and the network).
#[cfg(test)]
pub(crate) fn max_abs_diff(a: &Tensor, b: &Tensor) -> f32 {
    (a - b)
        .and_then(|d| d.abs())
        .and_then(|d| d.max_all())
        .and_then(|d| d.to_scalar::<f32>())
        .unwrap_or(f32::INFINITY)
}

/// Asserts |a − b| ≤ `tolerance` · max(|b|, `floor`) everywhere, naming `what` (tests of the
/// network and its training).
#[cfg(test)]
pub(crate) fn assert_close_to_scale(
    a: &Tensor,
    b: &Tensor,
    tolerance: f32,
    floor: f32,
    what: &str,
) {
    let scale = b
        .abs()
        .and_then(|t| t.max_all())
        .and_then(|t| t.to_scalar::<f32>())
        .unwrap_or(f32::NAN);
    let d = max_abs_diff(a, b);
    assert!(
        d <= tolerance * scale.max(floor),
        "{what}: {d} (scale {scale})"
    );
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
