//! The direct k × k convolution: its AVX2 + FMA and portable kernels, forward and backward.

use super::portable_kernels_forced;
use super::{contiguous, nhwc, with_values};
use candle_core::{bail, CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};

/// A k × k convolution ("same" padding, stride 1) of an NHWC image `[N, H, W, C]` with a weight
/// `[O, k·k·C]` whose rows are laid out (dy, dx, c) like [`super::Im2Col`]'s columns: `[N·H·W, O]` out,
/// the same values as `im2col(x) · weightᵀ`, computed directly: no k·k-times-larger column
/// matrix to allocate, zero and fill (16 MB for a 64-window batch at F = 8). Backward is the
/// same kernel on the output gradient with the kernel flipped, and a weight gradient summed per
/// tap over all pixels: again no column matrix.
#[derive(Debug, Clone, Copy)]
pub struct ConvNhwc {
    /// Kernel side (odd).
    pub k: usize,
}

/// Pixels of a row whose outputs [`ConvNhwc`]'s kernel builds at once: eight independent
/// accumulator chains cover the multiply-add's latency on two pipes.
const PIXEL_BLOCK: usize = 8;

/// `acc[i] += v · w[i]` for the first eight `w` (nothing if `w` is shorter: never here).
#[inline(always)]
fn fma8<const FMA: bool>(acc: &mut [f32; 8], v: f32, w: &[f32]) {
    if let Some(w8) = w.first_chunk::<8>() {
        for i in 0..8 {
            acc[i] = if FMA {
                v.mul_add(w8[i], acc[i])
            } else {
                acc[i] + v * w8[i]
            };
        }
    }
}

/// The output pixels [`ConvNhwc`]'s weight-gradient kernel sums a tap over: the tap `(dy, dx)`
/// and the ranges of output rows and columns whose tap lies inside the image.
struct TapSpan {
    tap: (usize, usize),
    rows: (usize, usize),
    cols: (usize, usize),
}

/// Writes a group's sums (`G` channel rows of eight outputs) into the transposed gradient from
/// `row0` on, rows `o8` apart.
#[inline(always)]
fn store<const G: usize>(gt: &mut [f32], row0: usize, o8: usize, sums: [[f32; 8]; G]) {
    for (u, a) in sums.iter().enumerate() {
        let row = row0 + u * o8;
        gt[row..row + 8].copy_from_slice(a);
    }
}

/// One window row of [`ConvNhwc`]'s [`PIXEL_BLOCK`] pixels: `xs` from the first pixel's window
/// start (pixel m's window is m·C values further on), `ws` the row's weights `[len, O8]`, the
/// input channels taken `G` at a time (C a multiple of G, so no group straddles two taps).
#[inline(always)]
fn block_rows<const FMA: bool, const G: usize>(
    acc: &mut [[f32; 8]; PIXEL_BLOCK],
    xs: &[f32],
    ws: &[f32],
    c: usize,
    o8: usize,
    ob: usize,
) {
    let zero = [0.0f32; G];
    for (jg, wgroup) in ws.chunks_exact(G * o8).enumerate() {
        let groups: [&[f32; G]; PIXEL_BLOCK] =
            std::array::from_fn(|m| xs[m * c + jg * G..].first_chunk::<G>().unwrap_or(&zero));
        for (ci, wrow) in wgroup.chunks_exact(o8).enumerate() {
            let wv = &wrow[ob..];
            for (a, g) in acc.iter_mut().zip(&groups) {
                fma8::<FMA>(a, g[ci % G], wv);
            }
        }
    }
}

/// Which of [`ConvNhwc`]'s two kernels a dispatch runs.
#[derive(Debug, Clone, Copy)]
enum Pass {
    /// The convolution's output (also the input gradient, with the kernel flipped).
    Output,
    /// The weight's gradient, summed per tap, for the taps `[start, end)` (`out` holds those
    /// taps' rows only).
    WeightGradient(usize, usize),
}

impl ConvNhwc {
    /// `out[p, o] = Σ x[tap, c] · wt[(tap, c), o]` over every in-image tap of every pixel, `wt`
    /// being the weight transposed to `[k·k·C, O8]` with O padded to a multiple of 8: outputs
    /// are built eight at a time in register-sized accumulators, for [`PIXEL_BLOCK`] pixels of a
    /// row at once where their whole window lies in the image (one load of each weight row
    /// serves them all, and their sums are independent chains), one pixel at a time at the
    /// borders and in rows too short for a block.
    #[inline(always)]
    fn kernel<const FMA: bool>(
        &self,
        x: &[f32],
        wt: &[f32],
        out: &mut [f32],
        dims: (usize, usize, usize, usize),
        o: usize,
    ) {
        let (n, h, w, _) = dims;
        let r = self.k / 2;
        for b in 0..n {
            for y in 0..h {
                if w < 2 * r + PIXEL_BLOCK {
                    for xx in 0..w {
                        self.pixel::<FMA>(x, wt, out, dims, o, (b, y, xx));
                    }
                    continue;
                }
                for xx in (0..r).chain(w - r..w) {
                    self.pixel::<FMA>(x, wt, out, dims, o, (b, y, xx));
                }
                // The interior in blocks; the last one overlaps the one before rather than
                // leaving a few pixels to the slow path (an overlapped pixel is computed twice
                // the same way, to the same bits).
                let mut xx = r;
                while xx < w - r {
                    let start = xx.min(w - r - PIXEL_BLOCK);
                    self.pixel_block::<FMA>(x, wt, out, dims, o, (b, y, start));
                    xx = start + PIXEL_BLOCK;
                }
            }
        }
    }

    /// [`ConvNhwc::kernel`] for the [`PIXEL_BLOCK`] pixels from `(b, y, x0)` on, whose windows
    /// lie wholly in the image.
    #[inline(always)]
    fn pixel_block<const FMA: bool>(
        &self,
        x: &[f32],
        wt: &[f32],
        out: &mut [f32],
        (_, h, w, c): (usize, usize, usize, usize),
        o: usize,
        (b, y, x0): (usize, usize, usize),
    ) {
        let k = self.k;
        let r = k / 2;
        let o8 = o.div_ceil(8) * 8;
        let len = k * c;
        let span = len + (PIXEL_BLOCK - 1) * c;
        let p0 = (b * h + y) * w + x0;
        for ob in (0..o8).step_by(8) {
            let mut acc = [[0.0f32; 8]; PIXEL_BLOCK];
            for dy in 0..k {
                let Some(sy) = (y + dy).checked_sub(r).filter(|&sy| sy < h) else {
                    continue;
                };
                let src = ((b * h + sy) * w + x0 - r) * c;
                let xs = &x[src..src + span];
                let ws = &wt[dy * len * o8..(dy + 1) * len * o8];
                // Channels in fixed-size groups (of eight at F = 8 and 4F, of four for the
                // 12-channel observation), so the loops unroll and the indices need no checks.
                if c.is_multiple_of(8) {
                    block_rows::<FMA, 8>(&mut acc, xs, ws, c, o8, ob);
                } else if c.is_multiple_of(4) {
                    block_rows::<FMA, 4>(&mut acc, xs, ws, c, o8, ob);
                } else {
                    block_rows::<FMA, 1>(&mut acc, xs, ws, c, o8, ob);
                }
            }
            let end = (ob + 8).min(o);
            for (m, a) in acc.iter().enumerate() {
                let p = (p0 + m) * o;
                out[p + ob..p + end].copy_from_slice(&a[..end - ob]);
            }
        }
    }

    /// [`ConvNhwc::kernel`] for the one pixel `(b, y, xx)`, its window cut by the image's border
    /// where it must be: four accumulators, so consecutive multiply-adds do not wait on each
    /// other's result.
    #[inline(always)]
    fn pixel<const FMA: bool>(
        &self,
        x: &[f32],
        wt: &[f32],
        out: &mut [f32],
        (_, h, w, c): (usize, usize, usize, usize),
        o: usize,
        (b, y, xx): (usize, usize, usize),
    ) {
        let k = self.k;
        let r = k / 2;
        let o8 = o.div_ceil(8) * 8;
        let p = (b * h + y) * w + xx;
        let dx0 = r.saturating_sub(xx);
        let dx1 = k.min(w + r - xx);
        let len = dx1.saturating_sub(dx0) * c;
        let sx0 = (xx + dx0).saturating_sub(r);
        for ob in (0..o8).step_by(8) {
            let mut acc = [[0.0f32; 8]; 4];
            for dy in 0..k {
                let Some(sy) = (y + dy).checked_sub(r).filter(|&sy| sy < h) else {
                    continue;
                };
                let src = ((b * h + sy) * w + sx0) * c;
                let w0 = (dy * k + dx0) * c;
                let xs = &x[src..src + len];
                let ws = &wt[w0 * o8..(w0 + len) * o8];
                let x4 = xs.chunks_exact(4);
                let (xr, wr) = (x4.remainder(), &ws[(len - len % 4) * o8..]);
                for (xq, wq) in x4.zip(ws.chunks_exact(4 * o8)) {
                    for u in 0..4 {
                        fma8::<FMA>(&mut acc[u], xq[u], &wq[u * o8 + ob..]);
                    }
                }
                for (&v, wrow) in xr.iter().zip(wr.chunks_exact(o8)) {
                    fma8::<FMA>(&mut acc[0], v, &wrow[ob..]);
                }
            }
            let end = (ob + 8).min(o);
            for (i, dst) in out[p * o + ob..p * o + end].iter_mut().enumerate() {
                *dst = (acc[0][i] + acc[1][i]) + (acc[2][i] + acc[3][i]);
            }
        }
    }

    /// `gt[(tap, c), o] = Σ_p x[tap of p, c] · g[p, o]` into the transposed gradient
    /// `[k·k·C, O8]`, `g8` being the output gradient padded to `[N·H·W, O8]`: for each tap and
    /// each group of eight input channels, the sum runs over every pixel the tap reads inside
    /// the image, in eight register-sized accumulators of eight outputs (one per channel of a
    /// group of eight: independent chains).
    #[inline(always)]
    fn weight_kernel<const FMA: bool>(
        &self,
        x: &[f32],
        g8: &[f32],
        gt: &mut [f32],
        (n, h, w, c): (usize, usize, usize, usize),
        o8: usize,
        (tap0, tap1): (usize, usize),
    ) {
        let k = self.k;
        let r = k / 2;
        for tap in tap0..tap1 {
            let (dy, dx) = (tap / k, tap % k);
            // Output rows y whose tap row y + dy − r lies inside the image.
            let (y0, y1) = (r.saturating_sub(dy), h.min((h + r).saturating_sub(dy)));
            let (x0, x1) = (r.saturating_sub(dx), w.min((w + r).saturating_sub(dx)));
            let span = TapSpan {
                tap: (dy, dx),
                rows: (y0, y1),
                cols: (x0, x1),
            };
            // Channels in groups of eight, then four, then one: each group's sums are
            // independent chains of a fixed count, which the compiler keeps in registers.
            let mut cb = 0;
            while cb < c {
                let group = match c - cb {
                    8.. => 8,
                    4..=7 => 4,
                    _ => 1,
                };
                for ob in (0..o8).step_by(8) {
                    let row0 = ((tap - tap0) * c + cb) * o8 + ob;
                    match group {
                        8 => store(
                            gt,
                            row0,
                            o8,
                            self.tap_sums::<FMA, 8>(x, g8, (n, h, w, c), o8, &span, cb, ob),
                        ),
                        4 => store(
                            gt,
                            row0,
                            o8,
                            self.tap_sums::<FMA, 4>(x, g8, (n, h, w, c), o8, &span, cb, ob),
                        ),
                        _ => store(
                            gt,
                            row0,
                            o8,
                            self.tap_sums::<FMA, 1>(x, g8, (n, h, w, c), o8, &span, cb, ob),
                        ),
                    }
                }
                cb += group;
            }
        }
    }

    /// One tap's weight-gradient sums for input channels `cb..cb + G` and outputs
    /// `ob..ob + 8`, over every pixel the tap reads inside the image.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn tap_sums<const FMA: bool, const G: usize>(
        &self,
        x: &[f32],
        g8: &[f32],
        (n, h, w, c): (usize, usize, usize, usize),
        o8: usize,
        span: &TapSpan,
        cb: usize,
        ob: usize,
    ) -> [[f32; 8]; G] {
        let r = self.k / 2;
        let (dy, dx) = span.tap;
        let mut acc = [[0.0f32; 8]; G];
        for b in 0..n {
            for y in span.rows.0..span.rows.1 {
                let sy = y + dy - r;
                for xx in span.cols.0..span.cols.1 {
                    let p = (b * h + y) * w + xx;
                    let s = ((b * h + sy) * w + (xx + dx - r)) * c + cb;
                    let gp = &g8[p * o8 + ob..];
                    if let Some(xg) = x[s..].first_chunk::<G>() {
                        for (a, &v) in acc.iter_mut().zip(xg) {
                            fma8::<FMA>(a, v, gp);
                        }
                    }
                }
            }
        }
        acc
    }

    /// Runs one of the two kernels: with AVX2 + FMA when the CPU has them (and `portable` is
    /// false), else the portable build. `a` is the transposed weight (`Pass::Output`) or the
    /// padded output gradient (`Pass::WeightGradient`); `width` is O or O8 as that kernel takes.
    #[allow(clippy::too_many_arguments)]
    fn dispatch(
        &self,
        pass: Pass,
        portable: bool,
        x: &[f32],
        a: &[f32],
        out: &mut [f32],
        dims: (usize, usize, usize, usize),
        width: usize,
    ) {
        #[cfg(target_arch = "x86_64")]
        if !portable && crate::signal::has_avx2_fma() {
            // SAFETY: the CPU was just checked to have AVX2 and FMA.
            unsafe { self.run_avx2_fma(pass, x, a, out, dims, width) };
            return;
        }
        let _ = portable;
        self.run::<false>(pass, x, a, out, dims, width);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn run_avx2_fma(
        &self,
        pass: Pass,
        x: &[f32],
        a: &[f32],
        out: &mut [f32],
        dims: (usize, usize, usize, usize),
        width: usize,
    ) {
        self.run::<true>(pass, x, a, out, dims, width);
    }

    #[inline(always)]
    fn run<const FMA: bool>(
        &self,
        pass: Pass,
        x: &[f32],
        a: &[f32],
        out: &mut [f32],
        dims: (usize, usize, usize, usize),
        width: usize,
    ) {
        match pass {
            Pass::Output => self.kernel::<FMA>(x, a, out, dims, width),
            Pass::WeightGradient(t0, t1) => {
                self.weight_kernel::<FMA>(x, a, out, dims, width, (t0, t1))
            }
        }
    }

    /// The weight's gradient `[O, k·k·C]` from the input `x` and the output gradient `g`
    /// (`[N·H·W, O]`).
    pub(in crate::hgr) fn weight_gradient(
        &self,
        x: &[f32],
        g: &[f32],
        dims: (usize, usize, usize, usize),
        o: usize,
        portable: bool,
    ) -> Vec<f32> {
        let taps = self.k * self.k * dims.3;
        let o8 = o.div_ceil(8) * 8;
        let pixels = dims.0 * dims.1 * dims.2;
        // The gradient as it is when O is a multiple of 8 (F = 8: no copy on the training path).
        let g8: std::borrow::Cow<[f32]> = if o8 == o {
            std::borrow::Cow::Borrowed(g)
        } else {
            let mut g8 = vec![0.0f32; pixels * o8];
            for (dst, src) in g8.chunks_exact_mut(o8).zip(g.chunks_exact(o.max(1))) {
                dst[..o].copy_from_slice(src);
            }
            std::borrow::Cow::Owned(g8)
        };
        let mut gt = vec![0.0f32; taps * o8];
        // Each kernel tap's rows are summed apart from the others: one share of the taps per
        // thread of the pool the training runs in, the same sums in the same order however many.
        let rows = dims.3 * o8;
        let taps_k = self.k * self.k;
        let share = taps_k.div_ceil(rayon::current_num_threads().min(taps_k).max(1));
        let part = |(i, gt_part): (usize, &mut [f32])| {
            let t0 = i * share;
            let t1 = (t0 + share).min(taps_k);
            self.dispatch(
                Pass::WeightGradient(t0, t1),
                portable,
                x,
                &g8,
                gt_part,
                dims,
                o8,
            );
        };
        if share >= taps_k || rows == 0 {
            part((0, &mut gt));
        } else {
            use rayon::prelude::*;
            gt.par_chunks_mut(share * rows).enumerate().for_each(part);
        }
        let mut gw = vec![0.0f32; o * taps];
        for t in 0..taps {
            for oo in 0..o {
                gw[oo * taps + t] = gt[t * o8 + oo];
            }
        }
        gw
    }

    /// The convolution; `portable` forces the plain kernel (the tests compare both).
    pub(in crate::hgr) fn forward(
        &self,
        x: &[f32],
        weight: &[f32],
        dims: (usize, usize, usize, usize),
        o: usize,
        portable: bool,
    ) -> Vec<f32> {
        let (n, h, w, _) = dims;
        let taps = weight.len() / o.max(1);
        let o8 = o.div_ceil(8) * 8;
        let mut wt = vec![0.0f32; taps * o8];
        for oo in 0..o {
            for t in 0..taps {
                wt[t * o8 + oo] = weight[oo * taps + t];
            }
        }
        let mut out = vec![0.0f32; n * h * w * o];
        // Images apart: one share of the batch per thread of the pool the training runs in.
        let c = dims.3;
        let share = n.div_ceil(rayon::current_num_threads().min(n).max(1));
        let part = |(i, out_part): (usize, &mut [f32])| {
            let (b0, b1) = (i * share, ((i + 1) * share).min(n));
            let xs = &x[b0 * h * w * c..b1 * h * w * c];
            let d = (b1 - b0, h, w, c);
            self.dispatch(Pass::Output, portable, xs, &wt, out_part, d, o);
        };
        if share >= n || h * w * o == 0 {
            part((0, &mut out));
        } else {
            use rayon::prelude::*;
            out.par_chunks_mut(share * h * w * o)
                .enumerate()
                .for_each(part);
        }
        out
    }

    /// The input and weight gradients (`[N·H·W·C]`, `[O, k·k·C]`) from the input `x`, the weight
    /// and the output gradient `g`; `portable` forces the plain kernels (the tests compare both).
    pub(in crate::hgr) fn backward(
        &self,
        x: &[f32],
        wv: &[f32],
        g: &[f32],
        dims: (usize, usize, usize, usize),
        o: usize,
        portable: bool,
    ) -> (Vec<f32>, Vec<f32>) {
        let (n, h, w, c) = dims;
        let k = self.k;
        let taps = k * k * c;
        // The adjoint of a "same" stride-1 convolution is the convolution of the output
        // gradient with the kernel flipped in both axes and its channel roles swapped: the same
        // fast kernel, no column matrix.
        let mut flipped = vec![0.0f32; c * k * k * o];
        for oo in 0..o {
            for dy in 0..k {
                for dx in 0..k {
                    for cc in 0..c {
                        let from = oo * taps + ((k - 1 - dy) * k + (k - 1 - dx)) * c + cc;
                        flipped[cc * (k * k * o) + (dy * k + dx) * o + oo] = wv[from];
                    }
                }
            }
        }
        let gx = self.forward(g, &flipped, (n, h, w, o), c, portable);
        (gx, self.weight_gradient(x, g, dims, o, portable))
    }
}

impl CustomOp2 for ConvNhwc {
    fn name(&self) -> &'static str {
        "conv-nhwc"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let dims = nhwc(l1, self.name())?;
        if self.k.is_multiple_of(2) {
            bail!("conv-nhwc: kernel side must be odd, got {}", self.k);
        }
        let (n, h, w, c) = dims;
        let o = match l2.dims() {
            &[o, t] if t == self.k * self.k * c => o,
            d => bail!(
                "conv-nhwc: weight must be [O, {}], got {d:?}",
                self.k * self.k * c
            ),
        };
        let x = contiguous(s1, l1, self.name())?;
        let weight = contiguous(s2, l2, self.name())?;
        let out = self.forward(x, weight, dims, o, portable_kernels_forced());
        Ok((CpuStorage::F32(out), Shape::from((n * h * w, o))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let dims = x.dims4()?;
        let (o, taps) = weight.dims2()?;
        let portable = portable_kernels_forced();
        let (gx, gw) = with_values(x, self.name(), |xv| {
            with_values(grad_res, self.name(), |g| {
                with_values(weight, self.name(), |wv| {
                    self.backward(xv, wv, g, dims, o, portable)
                })
            })
        })???;
        let grad_x = Tensor::from_vec(gx, x.shape().clone(), x.device())?;
        let grad_w = Tensor::from_vec(gw, (o, taps), x.device())?;
        Ok((Some(grad_x), Some(grad_w)))
    }
}
