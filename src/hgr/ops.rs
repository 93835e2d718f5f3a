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

use candle_core::{bail, CpuStorage, CustomOp1, CustomOp2, Layout, Result, Shape, Storage, Tensor};

pub use crate::signal::{force_portable_kernels, portable_kernels_forced, PORTABLE_KERNELS_ENV};

pub(super) fn contiguous<'a>(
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
pub(super) fn with_values<R>(t: &Tensor, op: &str, f: impl FnOnce(&[f32]) -> R) -> Result<R> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    match &*storage {
        Storage::Cpu(cpu) => Ok(f(contiguous(cpu, layout, op)?)),
        _ => bail!("{op}: only CPU tensors are supported"),
    }
}

pub(super) fn nhwc(layout: &Layout, op: &str) -> Result<(usize, usize, usize, usize)> {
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

/// 3 × 3 max-pool with stride 1 and "same" output size on `[N, H, W, C]` (the border takes the
/// maximum over the neighbours that exist). The backward pass routes each gradient to the
/// position that won the maximum (the first one in scan order on ties).
#[derive(Debug, Clone, Copy)]
pub struct MaxPool3;

impl MaxPool3 {
    /// The pooled values only, separably (the maximum over the row's three neighbours, then
    /// over the column's three of those: the same values as the 3 × 3 window, in 6 instead of 9
    /// comparisons), branch-free over whole pixel rows so the loops vectorise.
    pub(super) fn max(x: &[f32], (n, h, w, c): (usize, usize, usize, usize)) -> Vec<f32> {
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
    fn argmax(x: &[f32], (n, h, w, c): (usize, usize, usize, usize)) -> (Vec<f32>, Vec<u32>) {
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
    /// [`MaxPool3::argmax`] picks it), with branch-free masks over each pixel's channels.
    pub(super) fn route(
        x: &[f32],
        pooled: &[f32],
        g: &[f32],
        (n, h, w, c): (usize, usize, usize, usize),
    ) -> Vec<f32> {
        let mut out = vec![0.0f32; x.len()];
        // Per channel, the scan position (0..9) of the window's first input equal to the
        // pooled value: the positions are visited last to first, so the first one writes last.
        let mut first = vec![0.0f32; c];
        let mut window: Vec<usize> = Vec::with_capacity(9);
        for b in 0..n {
            for y in 0..h {
                for xx in 0..w {
                    let o = ((b * h + y) * w + xx) * c;
                    let (p, gp) = (&pooled[o..o + c], &g[o..o + c]);
                    window.clear();
                    for sy in y.saturating_sub(1)..(y + 2).min(h) {
                        for sx in xx.saturating_sub(1)..(xx + 2).min(w) {
                            window.push(((b * h + sy) * w + sx) * c);
                        }
                    }
                    first.fill(f32::NAN);
                    for (k, &s) in window.iter().enumerate().rev() {
                        mark_equal(&mut first, &x[s..s + c], p, k as f32);
                    }
                    for (k, &s) in window.iter().enumerate() {
                        add_where(&mut out[s..s + c], &first, gp, k as f32);
                    }
                }
            }
        }
        out
    }
}

/// `mark[i] = k` where `x[i] == target[i]` (one select per lane: vectorises).
fn mark_equal(mark: &mut [f32], x: &[f32], target: &[f32], k: f32) {
    for ((m, &v), &t) in mark.iter_mut().zip(x).zip(target) {
        *m = if v == t { k } else { *m };
    }
}

/// `out[i] += g[i]` where `mark[i] == k` (one select and add per lane: vectorises).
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

/// A k × k convolution ("same" padding, stride 1) of an NHWC image `[N, H, W, C]` with a weight
/// `[O, k·k·C]` whose rows are laid out (dy, dx, c) like [`Im2Col`]'s columns: `[N·H·W, O]` out,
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
    pub(super) fn weight_gradient(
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
    pub(super) fn forward(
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
    pub(super) fn backward(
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

/// `v ← max(v + bias, 0)` over rows of `bias.len()` values.
pub(super) fn bias_relu(v: &mut [f32], bias: &[f32]) {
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
pub(super) fn relu_grad(g: &mut [f32], out: &[f32], width: usize) -> Vec<f32> {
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
        let diff = max_abs_diff(&reference, &ours);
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

    #[test]
    fn separable_maxpool_equals_the_3x3_window_on_every_shape() {
        let dev = Device::Cpu;
        for (n, h, w, c) in [
            (2, 5, 7, 3),
            (1, 1, 4, 2),
            (1, 3, 1, 1),
            (1, 1, 1, 5),
            (3, 13, 24, 8),
        ] {
            let x: Vec<f32> = (0..n * h * w * c)
                .map(|i| ((i * 7919 % 101) as f32 - 50.0) / 9.0)
                .collect();
            let y = Tensor::from_vec(x.clone(), (n, h, w, c), &dev)
                .unwrap()
                .apply_op1(MaxPool3)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let (brute, winners) = MaxPool3::argmax(&x, (n, h, w, c));
            assert_eq!(y, brute, "{n}x{h}x{w}x{c}");
            // The backward routing on ReLU-like input (many tied zeros) equals routing each
            // gradient to the argmax's winner.
            let relu: Vec<f32> = x.iter().map(|v| v.max(0.0).floor()).collect();
            let (pooled, winners_relu) = MaxPool3::argmax(&relu, (n, h, w, c));
            let g: Vec<f32> = (0..x.len()).map(|i| 1.0 + (i % 7) as f32).collect();
            let mut expect = vec![0.0f32; x.len()];
            for (gi, &wi) in g.iter().zip(&winners_relu) {
                expect[wi as usize] += gi;
            }
            assert_eq!(MaxPool3::route(&relu, &pooled, &g, (n, h, w, c)), expect);
            let _ = winners;
        }
    }

    #[test]
    fn bias_relu_forward_and_gradients() {
        let dev = Device::Cpu;
        let (m, c) = (5, 3);
        let x: Vec<f32> = (0..m * c)
            .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
            .collect();
        let b = vec![0.3f32, -0.7, 0.1];
        let xt = Tensor::from_vec(x.clone(), (m, c), &dev).unwrap();
        let bt = Tensor::from_vec(b.clone(), c, &dev).unwrap();
        let ours = xt.apply_op2(&bt, BiasRelu).unwrap();
        let reference = xt.broadcast_add(&bt).unwrap().relu().unwrap();
        assert_eq!(
            ours.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            reference.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        );
        // Gradients of sum(out · k) against candle's own ops.
        let k = Tensor::from_vec(
            (0..m * c).map(|i| i as f32 - 4.0).collect::<Vec<_>>(),
            (m, c),
            &dev,
        )
        .unwrap();
        let (vx, vb) = (
            Var::from_tensor(&xt).unwrap(),
            Var::from_tensor(&bt).unwrap(),
        );
        let grads = |fused: bool| {
            let y = if fused {
                vx.as_tensor().apply_op2(vb.as_tensor(), BiasRelu).unwrap()
            } else {
                vx.as_tensor()
                    .broadcast_add(vb.as_tensor())
                    .unwrap()
                    .relu()
                    .unwrap()
            };
            let g = (y * &k).unwrap().sum_all().unwrap().backward().unwrap();
            let v = |t: &Tensor| {
                g.get(t)
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap()
            };
            (v(vx.as_tensor()), v(vb.as_tensor()))
        };
        assert_eq!(grads(true), grads(false));
    }

    #[test]
    fn the_convolution_gives_the_same_bits_on_any_number_of_threads() {
        // The images (forward) and the kernel taps (weight gradient) are split over the pool's
        // threads; each sum is the same sequence whatever the split.
        for (n, h, w, c, o, k) in [(5, 13, 24, 8, 8, 5), (3, 4, 11, 3, 12, 3)] {
            let x: Vec<f32> = (0..n * h * w * c)
                .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
                .collect();
            let wv: Vec<f32> = (0..o * k * k * c)
                .map(|i| ((i * 13 % 17) as f32 - 8.0) / 9.0)
                .collect();
            let g: Vec<f32> = (0..n * h * w * o)
                .map(|i| ((i * 29 % 19) as f32 - 9.0) / 5.0)
                .collect();
            let op = ConvNhwc { k };
            let dims = (n, h, w, c);
            let run = |threads: usize, portable: bool| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let y = op.forward(&x, &wv, dims, o, portable);
                    let (gx, gw) = op.backward(&x, &wv, &g, dims, o, portable);
                    (y, gx, gw)
                })
            };
            for portable in [false, true] {
                let one = run(1, portable);
                for threads in [2, 3, 7] {
                    assert!(run(threads, portable) == one, "{threads} threads, {k}×{k}");
                }
            }
        }
    }

    #[test]
    fn direct_convolution_equals_im2col_matmul_both_kernels_and_gradients() {
        let dev = Device::Cpu;
        for (n, h, w, c, o, k) in [
            (2, 4, 5, 3, 2, 3),
            (1, 13, 24, 8, 8, 5),
            (3, 2, 1, 2, 5, 5),
            (2, 3, 20, 5, 12, 3),
            (1, 2, 17, 4, 6, 1),
        ] {
            let x: Vec<f32> = (0..n * h * w * c)
                .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
                .collect();
            let wv: Vec<f32> = (0..o * k * k * c)
                .map(|i| ((i * 13 % 17) as f32 - 8.0) / 9.0)
                .collect();
            let xt = Tensor::from_vec(x.clone(), (n, h, w, c), &dev).unwrap();
            let wt = Tensor::from_vec(wv.clone(), (o, k * k * c), &dev).unwrap();
            let reference = xt
                .apply_op1(Im2Col { k })
                .unwrap()
                .matmul(&wt.t().unwrap())
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let op = ConvNhwc { k };
            let fast = xt
                .apply_op2(&wt, op)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let dims = (n, h, w, c);
            let portable = op.forward(&x, &wv, dims, o, true);
            for ((a, b), p) in reference.iter().zip(&fast).zip(&portable) {
                assert!((a - b).abs() < 1e-4 && (a - p).abs() < 1e-4, "{a} {b} {p}");
            }
            // Both backward kernels (on x86 with AVX2 + FMA the first is the fused one).
            let g: Vec<f32> = (0..n * h * w * o)
                .map(|i| ((i * 29 % 19) as f32 - 9.0) / 5.0)
                .collect();
            let (gx_f, gw_f) = op.backward(&x, &wv, &g, dims, o, false);
            let (gx_p, gw_p) = op.backward(&x, &wv, &g, dims, o, true);
            assert_eq!((gx_f.len(), gw_f.len()), (x.len(), wv.len()));
            for (a, b) in gx_f.iter().zip(&gx_p).chain(gw_f.iter().zip(&gw_p)) {
                assert!((a - b).abs() < 1e-4 * b.abs().max(1.0), "{a} vs {b}");
            }
            // Gradients against the im2col + matmul graph.
            let (vx, vw) = (
                Var::from_tensor(&xt).unwrap(),
                Var::from_tensor(&wt).unwrap(),
            );
            let grads = |direct: bool| {
                let y = if direct {
                    vx.as_tensor().apply_op2(vw.as_tensor(), op).unwrap()
                } else {
                    vx.as_tensor()
                        .apply_op1(Im2Col { k })
                        .unwrap()
                        .matmul(&vw.as_tensor().t().unwrap())
                        .unwrap()
                };
                let g = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
                let v = |t: &Tensor| {
                    g.get(t)
                        .unwrap()
                        .flatten_all()
                        .unwrap()
                        .to_vec1::<f32>()
                        .unwrap()
                };
                (v(vx.as_tensor()), v(vw.as_tensor()))
            };
            let (gx_d, gw_d) = grads(true);
            let (gx_r, gw_r) = grads(false);
            for (a, b) in gx_d.iter().zip(&gx_r).chain(gw_d.iter().zip(&gw_r)) {
                assert!((a - b).abs() < 1e-3 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
    }
}
