//! 2-D convolution (as im2col + one matrix product for the whole batch) and
//! max pooling, both NCHW.
//!
//! conv2d is PyTorch's cross-correlation:
//! out[n, o, i, j] = b[o] + Σ_{c,u,v} w[o, c, u, v] · xpad[n, c, i·sh + u, j·sw + v].
//! im2col lays the receptive fields of every image out as the columns of a
//! `[C·kh·kw, N·Ho·Wo]` matrix `cols` (column n·Ho·Wo + p is output position
//! p of image n), so that one product Y = W·cols, with W seen as
//! `[O, C·kh·kw]`, gives every output as `[O, N·Ho·Wo]`, which is then laid
//! out NCHW. Backward, with dY the output gradient laid out the same way:
//! dW += dY·colsᵀ, db += Σ dY over its columns, and dcols = Wᵀ·dY folded
//! back into dx (col2im, adding overlaps). One product of N·Ho·Wo columns
//! instead of N of Ho·Wo each keeps the small convolutions of RL nets
//! (MinAtar's 16 filters on 8×8 outputs) out of the matrix library's
//! per-call overhead.
//!
//! A strided convolution (Atari's Nature CNN: stride 4, then 2) reads its
//! input every `sw`-th value along a row, a scalar gather. It first lays
//! each input row out by phase instead (`x[0], x[sw], …, x[1], x[1 + sw],
//! …`, [`ConvGeometry::split_rows`]), one pass over the input, after which
//! every receptive-field run is contiguous again. Backward adds into the
//! same layout and folds it back once. The layout changes are pure moves,
//! so the outputs are the bits that gathering with the stride gives, and so
//! is the input's gradient unless it adds to one from another op (then the
//! convolution's part is summed before it is added).

use super::Op;
use crate::error::{invalid, Error, Result};
use crate::parallel::worth_a_thread;
use crate::scalar::{MatMut, MatRef, Scalar, Threads, PARALLEL_MIN_FLOPS};
use crate::shape::Shape;
use crate::tape::{GradContext, Tape, Var};

/// The sizes of one conv2d: input `[n, c, h, w]`, `o` filters of `kh × kw`,
/// stride, zero padding and the output's `ho × wo`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ConvGeometry {
    n: usize,
    c: usize,
    h: usize,
    w: usize,
    o: usize,
    kh: usize,
    kw: usize,
    stride: [usize; 2],
    padding: [usize; 2],
    ho: usize,
    wo: usize,
}

impl ConvGeometry {
    fn patch(&self) -> usize {
        self.c * self.kh * self.kw
    }
    fn positions(&self) -> usize {
        self.ho * self.wo
    }

    /// The number of columns of `cols`: every output position of every image.
    fn columns(&self) -> usize {
        self.n * self.positions()
    }

    /// Whether the input is read through rows laid out by phase (a
    /// horizontal stride above 1).
    fn split(&self) -> bool {
        self.stride[1] > 1
    }

    /// The values of one input, `n·c·h·w`.
    fn input_len(&self) -> usize {
        self.n * self.c * self.h * self.w
    }

    /// Where column `x` of a row lies once the row is laid out by phase:
    /// phase p = x mod sw holds x = p, p + sw, …, after the phases before it.
    fn phase_position(&self, x: usize) -> usize {
        let sw = self.stride[1];
        let (phase, k) = (x % sw, x / sw);
        (0..phase).map(|q| (self.w - q).div_ceil(sw)).sum::<usize>() + k
    }

    /// Lays every row of `x` (`[.., w]`) out by phase into `split`.
    fn split_rows<S: Scalar>(&self, x: &[S], split: &mut [S]) {
        let sw = self.stride[1];
        for (row, out) in x.chunks_exact(self.w).zip(split.chunks_exact_mut(self.w)) {
            let mut at = 0;
            for phase in 0..sw.min(self.w) {
                for &v in row[phase..].iter().step_by(sw) {
                    out[at] = v;
                    at += 1;
                }
            }
        }
    }

    /// The inverse of [`ConvGeometry::split_rows`]: writes (or, with
    /// `add`, adds) the rows of `split` back in their natural order.
    fn merge_rows<S: Scalar>(&self, split: &[S], x: &mut [S], add: bool) {
        let sw = self.stride[1];
        for (row, out) in split.chunks_exact(self.w).zip(x.chunks_exact_mut(self.w)) {
            let mut at = 0;
            for phase in 0..sw.min(self.w) {
                for v in out[phase..].iter_mut().step_by(sw) {
                    *v = if add { *v + row[at] } else { row[at] };
                    at += 1;
                }
            }
        }
    }

    /// Calls `f` once per row of `cols` (one tap (c, u, v) of the kernel)
    /// with the runs of that row that fall inside the (unpadded) input; the
    /// entries outside are padding, zero. With a horizontal stride the runs
    /// address the input laid out by phase ([`ConvGeometry::split_rows`]),
    /// where they are contiguous.
    #[inline]
    fn for_each_tap(&self, mut f: impl FnMut(Runs)) {
        let [sh, sw] = self.stride;
        let [ph, pw] = self.padding;
        let columns = self.columns();
        for c in 0..self.c {
            for u in 0..self.kh {
                // Output rows i whose tap y = i·sh + u − ph lies in 0..h.
                let i0 = ph.saturating_sub(u).div_ceil(sh);
                let i1 = if self.h + ph > u {
                    (self.h + ph - u).div_ceil(sh).min(self.ho)
                } else {
                    0
                };
                for v in 0..self.kw {
                    let row = (c * self.kh + u) * self.kw + v;
                    // Output columns j whose tap x = j·sw + v − pw lies in 0..w.
                    let j0 = pw.saturating_sub(v).div_ceil(sw);
                    let j1 = if self.w + pw > v {
                        (self.w + pw - v).div_ceil(sw).min(self.wo)
                    } else {
                        0
                    };
                    if i0 >= i1 || j0 >= j1 {
                        continue;
                    }
                    let (y0, x0) = (i0 * sh + u - ph, j0 * sw + v - pw);
                    let (x0, step) = if self.split() {
                        (self.phase_position(x0), 1)
                    } else {
                        (x0, sw)
                    };
                    f(Runs {
                        cols: row * columns + i0 * self.wo + j0,
                        input: (c * self.h + y0) * self.w + x0,
                        count: j1 - j0,
                        step,
                        runs: i1 - i0,
                        cols_stride: self.wo,
                        input_stride: sh * self.w,
                        images: self.n,
                        cols_image_stride: self.positions(),
                        image_len: self.c * self.h * self.w,
                    });
                }
            }
        }
    }
}

/// Evenly spaced runs of receptive-field entries: for image m, run r,
/// entry k is `cols[cols + m·cols_image_stride + r·cols_stride + k]` and
/// `x[input + m·image_len + r·input_stride + k·step]`.
#[derive(Clone, Copy)]
struct Runs {
    cols: usize,
    input: usize,
    count: usize,
    step: usize,
    runs: usize,
    cols_stride: usize,
    input_stride: usize,
    images: usize,
    cols_image_stride: usize,
    image_len: usize,
}

impl Runs {
    /// Copies the runs from the input `x` into `cols` (im2col of one tap).
    /// Compiled with AVX2 where the CPU has it (x86-64 builds otherwise
    /// target SSE2), which halves the moves of these short copies.
    fn gather<S: Scalar>(&self, cols: &mut [S], x: &[S]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, as checked on the line above.
            unsafe { self.gather_avx2(cols, x) };
            return;
        }
        self.gather_runs(cols, x)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn gather_avx2<S: Scalar>(&self, cols: &mut [S], x: &[S]) {
        self.gather_runs(cols, x)
    }

    #[inline(always)]
    fn gather_runs<S: Scalar>(&self, cols: &mut [S], x: &[S]) {
        let count = self.count;
        for m in 0..self.images {
            let (cols_m, x_m) = (
                self.cols + m * self.cols_image_stride,
                self.input + m * self.image_len,
            );
            for r in 0..self.runs {
                let (d, s) = (cols_m + r * self.cols_stride, x_m + r * self.input_stride);
                let dst = &mut cols[d..d + count];
                if self.step == 1 {
                    copy_run(dst, &x[s..s + count]);
                } else {
                    for (k, d) in dst.iter_mut().enumerate() {
                        *d = x[s + k * self.step];
                    }
                }
            }
        }
    }

    /// Adds the runs of `cols` into `x` (col2im of one tap).
    fn scatter_add<S: Scalar>(&self, cols: &[S], x: &mut [S]) {
        let count = self.count;
        for m in 0..self.images {
            let src = cols[self.cols + m * self.cols_image_stride..].chunks(self.cols_stride);
            let dst = x[self.input + m * self.image_len..].chunks_mut(self.input_stride);
            for (s, d) in src.zip(dst).take(self.runs) {
                if self.step == 1 {
                    for (d, &v) in d[..count].iter_mut().zip(&s[..count]) {
                        *d += v;
                    }
                } else {
                    for (k, &v) in s[..count].iter().enumerate() {
                        d[k * self.step] += v;
                    }
                }
            }
        }
    }
}

/// `dst.copy_from_slice(src)` for the short runs of im2col (a row of a
/// receptive field, often under ten elements), in fixed-size pieces that
/// compile to a few vector moves instead of a call to `memcpy` each: a
/// length that is not a multiple of the piece ends with a piece that
/// overlaps the one before it, which copies some values twice.
#[inline(always)]
fn copy_run<S: Scalar>(dst: &mut [S], src: &[S]) {
    // Through arrays, whose copies have a size known at compile time (a
    // slice's `copy_from_slice` becomes a call to `memcpy` even at 8).
    fn piece<S: Copy, const K: usize>(dst: &mut [S], src: &[S]) {
        let (d, s): (&mut [S; K], &[S; K]) = (dst.try_into().unwrap(), src.try_into().unwrap());
        *d = *s;
    }
    let n = dst.len();
    let src = &src[..n];
    if n >= 8 {
        let mut k = 0;
        while k + 8 <= n {
            piece::<S, 8>(&mut dst[k..k + 8], &src[k..k + 8]);
            k += 8;
        }
        if k < n {
            piece::<S, 8>(&mut dst[n - 8..], &src[n - 8..]);
        }
    } else if n >= 4 {
        piece::<S, 4>(&mut dst[..4], &src[..4]);
        piece::<S, 4>(&mut dst[n - 4..], &src[n - 4..]);
    } else {
        for (d, &s) in dst.iter_mut().zip(src) {
            *d = s;
        }
    }
}

/// Lays the `[N, O, P]` planes of `nchw` (one per image and filter) out
/// as the rows of the `[O, N·P]` matrix `by_filter`.
fn planes_by_filter<S: Scalar>(nchw: &[S], by_filter: &mut [S], g: &ConvGeometry) {
    let pos = g.positions();
    for (k, plane) in nchw.chunks_exact(pos).enumerate() {
        let at = ((k % g.o) * g.n + k / g.o) * pos;
        by_filter[at..at + pos].copy_from_slice(plane);
    }
}

fn dw_mat<S>(data: &mut [S], rows: usize, cols: usize) -> MatMut<'_, S> {
    MatMut { data, rows, cols }
}

pub(crate) fn conv2d_backward<S: Scalar>(
    x: usize,
    w: usize,
    b: Option<usize>,
    g: &ConvGeometry,
    saved: &[S],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    let nodes = ctx.nodes;
    let (patch, pos, columns) = (g.patch(), g.positions(), g.columns());
    let cols = &saved[..patch * columns];
    // One dW product over the whole batch where it is large enough for
    // faer's threads; below that, one per image runs faster (measured on
    // MinAtar's 16×36 filters).
    let batched_dw = g.o * patch * columns >= PARALLEL_MIN_FLOPS;
    let want_dx = ctx.wants(x);
    // dY as [O, N·P] and, for dx, dcols = Wᵀ·dY [C·kh·kw, N·P], in scratch memory.
    let mut scratch = std::mem::take(ctx.scratch);
    let prepared = want_dx || (batched_dw && ctx.wants(w));
    // dx is gathered in the phase layout first when the input was read so.
    let split_len = if want_dx && g.split() {
        g.input_len()
    } else {
        0
    };
    if prepared {
        let len = g.o * columns + if want_dx { patch * columns } else { 0 } + split_len;
        scratch.truncate(len);
        scratch.resize(len, S::ZERO);
        planes_by_filter(gy, &mut scratch[..g.o * columns], g);
    }
    let (dy_by_filter, rest) = scratch.split_at_mut(if prepared { g.o * columns } else { 0 });
    let (dcols, dx_split) = rest.split_at_mut(rest.len() - split_len);
    let weights = nodes[w].value.data();
    // dW = Σ_n dY_n·cols_nᵀ, written when `add` is false.
    let weight_gradient = |dw: &mut [S], add: bool, threads: Threads| {
        if batched_dw {
            S::gemm_on(
                dw_mat(dw, g.o, patch),
                MatRef::new(&dy_by_filter[..], g.o, columns, false),
                MatRef::new(cols, patch, columns, true),
                add,
                threads,
            );
        } else {
            // One product per image (cols_n is image n's block of
            // columns); the first image's is written when dW is fresh.
            if g.n == 0 && !add {
                dw.fill(S::ZERO);
            }
            for n in 0..g.n {
                let dy_n = MatRef::new(&gy[n * g.o * pos..(n + 1) * g.o * pos], g.o, pos, false);
                let cols_n = MatRef {
                    data: &cols[n * pos..],
                    rows: patch,
                    cols: pos,
                    row_stride: columns,
                    transposed: true,
                };
                S::gemm_on(
                    dw_mat(&mut dw[..], g.o, patch),
                    dy_n,
                    cols_n,
                    add || n > 0,
                    threads,
                );
            }
        }
    };
    // dx: dcols = Wᵀ·dY [C·kh·kw, N·P], scattered back onto the image.
    let mut input_gradient = |gx: &mut [S], add: bool, threads: Threads| {
        S::gemm_on(
            MatMut {
                data: &mut dcols[..],
                rows: patch,
                cols: columns,
            },
            MatRef::new(weights, g.o, patch, true),
            MatRef::new(&dy_by_filter[..], g.o, columns, false),
            false,
            threads,
        );
        if g.split() {
            dx_split.fill(S::ZERO);
            g.for_each_tap(|t| t.scatter_add(dcols, dx_split));
            g.merge_rows(dx_split, gx, add);
        } else {
            if !add {
                gx.fill(S::ZERO);
            }
            g.for_each_tap(|t| t.scatter_add(dcols, gx));
        }
    };
    let macs = g.o * patch * columns;
    let wants_w = ctx.wants(w);
    // (No pair when one var is both the input and the weight.)
    let pair = if wants_w && want_dx && worth_a_thread(macs) {
        ctx.grad_write_pair(w, x)
    } else {
        None
    };
    if let Some(((dw, add_w), (gx, add_x))) = pair {
        rayon::join(
            || weight_gradient(dw, add_w, Threads::One),
            || input_gradient(gx, add_x, Threads::One),
        );
    } else {
        if wants_w {
            let (dw, add) = ctx.grad_write(w);
            weight_gradient(dw, add, Threads::Pool);
        }
        if want_dx {
            let (gx, add) = ctx.grad_write(x);
            input_gradient(gx, add, Threads::Pool);
        }
    }
    if let Some(b) = b.filter(|&b| ctx.wants(b)) {
        let gb = ctx.grad(b);
        for (k, plane) in gy.chunks_exact(pos).enumerate() {
            gb[k % g.o] += super::reduce::sum_contiguous(plane);
        }
    }
    *ctx.scratch = scratch;
}

/// The sizes of one max_pool2d (no padding, floor mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct PoolGeometry {
    kernel: [usize; 2],
    stride: [usize; 2],
}

/// out = max over each window: the gradient goes to the saved argmax.
pub(crate) fn max_pool2d_backward<S: Scalar>(
    x: usize,
    _g: &PoolGeometry,
    arg: &[usize],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let gx = ctx.grad(x);
        for (&at, &g) in arg.iter().zip(gy) {
            gx[at] += g;
        }
    }
}

fn out_size(
    op: &'static str,
    input: usize,
    kernel: usize,
    stride: usize,
    pad: usize,
) -> Result<usize> {
    if stride == 0 || kernel == 0 {
        return Err(invalid(op, "kernel and stride must be positive"));
    }
    if input + 2 * pad < kernel {
        return Err(invalid(
            op,
            format!("a kernel of {kernel} does not fit an input of {input} with padding {pad}"),
        ));
    }
    Ok((input + 2 * pad - kernel) / stride + 1)
}

impl<S: Scalar> Tape<S> {
    /// `F.conv2d` with dilation 1 and one group: `x` `[N, C, H, W]`, `weight`
    /// `[O, C, kh, kw]`, optional `bias` `[O]`, giving `[N, O, Ho, Wo]` with
    /// Ho = ⌊(H + 2ph − kh)/sh⌋ + 1. Gradients: dW = Σ_n dout_n·cols_nᵀ,
    /// db = Σ dout, dx = col2im(Wᵀ·dout_n).
    pub fn conv2d(
        &mut self,
        x: Var,
        weight: Var,
        bias: Option<Var>,
        stride: [usize; 2],
        padding: [usize; 2],
    ) -> Result<Var> {
        let (ix, iw) = (self.index(x)?, self.index(weight)?);
        let (sx, sw) = (self.shape(x)?, self.shape(weight)?);
        let (&[n, c, h, w], &[o, cw, kh, kw]) = (sx.dims(), sw.dims()) else {
            return Err(Error::ShapeMismatch {
                op: "conv2d",
                lhs: sx,
                rhs: sw,
                reason: "input must be [N, C, H, W] and weight [O, C, kh, kw]",
            });
        };
        if c != cw {
            return Err(Error::ShapeMismatch {
                op: "conv2d",
                lhs: sx,
                rhs: sw,
                reason: "the weight's input channels must equal the input's channels",
            });
        }
        let ib = self.bias_index("conv2d", bias, sw, o)?;
        let ho = out_size("conv2d", h, kh, stride[0], padding[0])?;
        let wo = out_size("conv2d", w, kw, stride[1], padding[1])?;
        let g = ConvGeometry {
            n,
            c,
            h,
            w,
            o,
            kh,
            kw,
            stride,
            padding,
            ho,
            wo,
        };
        let shape = Shape::new(&[n, o, ho, wo])?;
        let deps = [ix, iw, ib.unwrap_or(ix)];
        Ok(self.record(
            Op::Conv2d {
                x: ix,
                w: iw,
                b: ib,
                g,
            },
            shape,
            &deps,
            |inp, out| {
                let (xv, wv) = (inp.value(ix), inp.value(iw));
                let (patch, pos, columns) = (g.patch(), g.positions(), g.columns());
                // Saved: cols, then Y = W·cols ([O, N·P]) until it is laid
                // out NCHW; the same space first holds the input laid out by
                // phase for a strided gather, which it may outgrow.
                let after_cols = (o * columns).max(if g.split() { g.input_len() } else { 0 });
                let saved = &mut *out.saved_values;
                saved.truncate(patch * columns + after_cols);
                saved.resize(patch * columns + after_cols, S::ZERO);
                let (cols, y) = saved.split_at_mut(patch * columns);
                // The runs cover every entry but the padding taps, which stay 0.
                if g.padding != [0, 0] {
                    cols.fill(S::ZERO);
                }
                if g.split() {
                    let split = &mut y[..g.input_len()];
                    g.split_rows(xv, split);
                    g.for_each_tap(|t| t.gather(cols, split));
                } else {
                    g.for_each_tap(|t| t.gather(cols, xv));
                }
                let y = &mut y[..o * columns];
                S::gemm(
                    MatMut {
                        data: &mut y[..],
                        rows: o,
                        cols: columns,
                    },
                    MatRef::new(wv, o, patch, false),
                    MatRef::new(cols, patch, columns, false),
                    false,
                );
                for (k, plane) in out.value.chunks_exact_mut(pos).enumerate() {
                    let (img, filter) = (k / o, k % o);
                    let at = (filter * n + img) * pos;
                    let row = &y[at..at + pos];
                    match ib {
                        Some(ib) => {
                            let bias = inp.value(ib)[filter];
                            for (out, &y) in plane.iter_mut().zip(row) {
                                *out = y + bias;
                            }
                        }
                        None => plane.copy_from_slice(row),
                    }
                }
            },
        ))
    }

    /// `F.max_pool2d` with no padding, floor mode: the max of each
    /// `kernel` window taken every `stride`. The derivative is 1 at each
    /// window's (first) maximum, 0 elsewhere.
    pub fn max_pool2d(&mut self, x: Var, kernel: [usize; 2], stride: [usize; 2]) -> Result<Var> {
        let ix = self.index(x)?;
        let sx = self.shape(x)?;
        let &[n, c, h, w] = sx.dims() else {
            return Err(invalid(
                "max_pool2d",
                format!("input must be [N, C, H, W], got {sx}"),
            ));
        };
        let ho = out_size("max_pool2d", h, kernel[0], stride[0], 0)?;
        let wo = out_size("max_pool2d", w, kernel[1], stride[1], 0)?;
        let g = PoolGeometry { kernel, stride };
        let shape = Shape::new(&[n, c, ho, wo])?;
        Ok(
            self.record(Op::MaxPool2d { x: ix, g }, shape, &[ix], |inp, out| {
                let xv = inp.value(ix);
                let mut r = 0;
                for plane in 0..n * c {
                    for i in 0..ho {
                        for j in 0..wo {
                            let mut best = plane * h * w + (i * stride[0]) * w + j * stride[1];
                            for u in 0..kernel[0] {
                                for v in 0..kernel[1] {
                                    let at =
                                        plane * h * w + (i * stride[0] + u) * w + j * stride[1] + v;
                                    if xv[at] > xv[best] {
                                        best = at;
                                    }
                                }
                            }
                            out.value[r] = xv[best];
                            out.saved_indices.push(best);
                            r += 1;
                        }
                    }
                }
            }),
        )
    }
}
