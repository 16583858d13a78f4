//! Reductions over one dim (or all elements) and the softmax family.
//!
//! Every kernel sees its input as `[outer, dim, inner]` around the reduced
//! dim, so one loop serves any dim of any rank.

use super::Op;
use crate::error::Result;
use crate::scalar::Scalar;
use crate::shape::{Axes, Shape};
use crate::tape::{GradContext, Tape, Var};

#[inline]
fn at(a: Axes, o: usize, j: usize, i: usize) -> usize {
    (o * a.dim + j) * a.inner + i
}

/// The sum of a contiguous slice in eight interleaved partial sums, which
/// the compiler vectorizes (a single running sum cannot be, since float
/// addition is not associative); the order of additions is therefore not
/// left to right.
pub(crate) fn sum_contiguous<S: Scalar>(x: &[S]) -> S {
    let mut lanes = [S::ZERO; 8];
    let chunks = x.chunks_exact(8);
    let tail = chunks.remainder();
    for c in chunks {
        for (l, &v) in lanes.iter_mut().zip(c) {
            *l += v;
        }
    }
    let mut total = ((lanes[0] + lanes[4]) + (lanes[1] + lanes[5]))
        + ((lanes[2] + lanes[6]) + (lanes[3] + lanes[7]));
    for &v in tail {
        total += v;
    }
    total
}

/// The index along the dim of each maximum, ties to the first.
pub(crate) fn argmax<S: Scalar>(x: &[S], a: Axes, out: &mut Vec<usize>) {
    out.clear();
    for o in 0..a.outer {
        for i in 0..a.inner {
            let mut best = 0;
            for j in 1..a.dim {
                if x[at(a, o, j, i)] > x[at(a, o, best, i)] {
                    best = j;
                }
            }
            out.push(best);
        }
    }
}

/// y = Σ_j x_j (times `scale`, 1/n for the mean): dx_j += scale·dy.
pub(crate) fn sum_backward<S: Scalar>(
    x: usize,
    a: Axes,
    scale: S,
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) && a.inner == 1 {
        // Reduced dim last (or all elements): each row gets one value.
        for (row, &g) in ctx.grad(x).chunks_exact_mut(a.dim.max(1)).zip(gy) {
            let g = scale * g;
            row.iter_mut().for_each(|v| *v += g);
        }
    } else if ctx.wants(x) {
        let gx = ctx.grad(x);
        for o in 0..a.outer {
            for j in 0..a.dim {
                for i in 0..a.inner {
                    gx[at(a, o, j, i)] += scale * gy[o * a.inner + i];
                }
            }
        }
    }
}

/// y = max_j x_j: the gradient goes to the saved argmax only.
pub(crate) fn max_backward<S: Scalar>(
    x: usize,
    a: Axes,
    arg: &[usize],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let gx = ctx.grad(x);
        for o in 0..a.outer {
            for i in 0..a.inner {
                let r = o * a.inner + i;
                gx[at(a, o, arg[r], i)] += gy[r];
            }
        }
    }
}

/// y = ln Σ_j e^(x_j): dx_j += dy·e^(x_j − y) = dy·softmax(x)_j.
pub(crate) fn logsumexp_backward<S: Scalar>(
    x: usize,
    a: Axes,
    y: &[S],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let nodes = ctx.nodes;
        let xv = nodes[x].value.data();
        let gx = ctx.grad(x);
        for o in 0..a.outer {
            for i in 0..a.inner {
                let r = o * a.inner + i;
                for j in 0..a.dim {
                    let k = at(a, o, j, i);
                    gx[k] += gy[r] * (xv[k] - y[r]).exp();
                }
            }
        }
    }
}

/// y = softmax(x): dx_j += y_j·(dy_j − Σ_k dy_k·y_k).
pub(crate) fn softmax_backward<S: Scalar>(
    x: usize,
    a: Axes,
    y: &[S],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let gx = ctx.grad(x);
        for o in 0..a.outer {
            for i in 0..a.inner {
                let dot: S = (0..a.dim)
                    .map(|j| gy[at(a, o, j, i)] * y[at(a, o, j, i)])
                    .sum();
                for j in 0..a.dim {
                    let k = at(a, o, j, i);
                    gx[k] += y[k] * (gy[k] - dot);
                }
            }
        }
    }
}

/// y = x − logsumexp(x): dx_j += dy_j − e^(y_j)·Σ_k dy_k.
pub(crate) fn log_softmax_backward<S: Scalar>(
    x: usize,
    a: Axes,
    y: &[S],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let gx = ctx.grad(x);
        for o in 0..a.outer {
            for i in 0..a.inner {
                let total: S = (0..a.dim).map(|j| gy[at(a, o, j, i)]).sum();
                for j in 0..a.dim {
                    let k = at(a, o, j, i);
                    gx[k] += gy[k] - y[k].exp() * total;
                }
            }
        }
    }
}

/// ln Σ_j e^(x_j) for one row, stably (subtracting the max first).
#[inline]
fn row_logsumexp<S: Scalar>(x: &[S], a: Axes, o: usize, i: usize) -> S {
    let mut m = x[at(a, o, 0, i)];
    for j in 1..a.dim {
        m = m.max(x[at(a, o, j, i)]);
    }
    let s: S = (0..a.dim).map(|j| (x[at(a, o, j, i)] - m).exp()).sum();
    m + s.ln()
}

/// Which reduction a `reduce` call performs.
#[derive(Clone, Copy)]
enum Reduction {
    Sum,
    Mean,
    Max,
    LogSumExp,
}

impl<S: Scalar> Tape<S> {
    /// Resolves `dim` (None: all elements) into the `[outer, dim, inner]`
    /// split and the output shape.
    fn reduced(
        &self,
        op: &'static str,
        x: Var,
        dim: Option<isize>,
        keepdim: bool,
    ) -> Result<(Axes, Shape)> {
        let s = self.shape(x)?;
        match dim {
            None => Ok((
                Axes {
                    outer: 1,
                    dim: s.numel(),
                    inner: 1,
                },
                Shape::scalar(),
            )),
            Some(d) => {
                let d = s.resolve_dim(op, d)?;
                let out = if keepdim {
                    s.with_dim(d, 1)
                } else {
                    s.without_dim(d)
                };
                Ok((s.around(d), out))
            }
        }
    }

    fn reduce(
        &mut self,
        x: Var,
        dim: Option<isize>,
        keepdim: bool,
        kind: Reduction,
    ) -> Result<Var> {
        let name = match kind {
            Reduction::Sum => "sum",
            Reduction::Mean => "mean",
            Reduction::Max => "max",
            Reduction::LogSumExp => "logsumexp",
        };
        let i = self.index(x)?;
        let (a, shape) = self.reduced(name, x, dim, keepdim)?;
        if a.dim == 0 && !matches!(kind, Reduction::Sum) {
            return Err(crate::error::invalid(name, "cannot reduce an empty dim"));
        }
        let op = match kind {
            Reduction::Sum => Op::Sum { x: i, axes: a },
            Reduction::Mean => Op::Mean { x: i, axes: a },
            Reduction::Max => Op::Max { x: i, axes: a },
            Reduction::LogSumExp => Op::LogSumExp { x: i, axes: a },
        };
        Ok(self.record(op, shape, &[i], |inp, out| {
            let xv = inp.value(i);
            match kind {
                Reduction::Sum | Reduction::Mean => {
                    let scale = match kind {
                        Reduction::Mean => S::ONE / S::from_f64(a.dim as f64),
                        _ => S::ONE,
                    };
                    for o in 0..a.outer {
                        for i in 0..a.inner {
                            let s = if a.inner == 1 {
                                sum_contiguous(&xv[o * a.dim..(o + 1) * a.dim])
                            } else {
                                (0..a.dim).map(|j| xv[at(a, o, j, i)]).sum()
                            };
                            out.value[o * a.inner + i] = s * scale;
                        }
                    }
                }
                Reduction::Max => {
                    argmax(xv, a, out.saved_indices);
                    for o in 0..a.outer {
                        for i in 0..a.inner {
                            let r = o * a.inner + i;
                            out.value[r] = xv[at(a, o, out.saved_indices[r], i)];
                        }
                    }
                }
                Reduction::LogSumExp => {
                    for o in 0..a.outer {
                        for i in 0..a.inner {
                            out.value[o * a.inner + i] = row_logsumexp(xv, a, o, i);
                        }
                    }
                }
            }
        }))
    }

    /// The sum over `dim` (None: over all elements, giving a 0-d tensor),
    /// keeping the dim as size 1 if `keepdim`. d/dx_j = 1.
    pub fn sum(&mut self, x: Var, dim: Option<isize>, keepdim: bool) -> Result<Var> {
        self.reduce(x, dim, keepdim, Reduction::Sum)
    }

    /// The mean over `dim` (None: over all elements). d/dx_j = 1/n.
    pub fn mean(&mut self, x: Var, dim: Option<isize>, keepdim: bool) -> Result<Var> {
        self.reduce(x, dim, keepdim, Reduction::Mean)
    }

    /// The sum of all elements, as a 0-d tensor.
    pub fn sum_all(&mut self, x: Var) -> Result<Var> {
        self.sum(x, None, false)
    }

    /// The mean of all elements, as a 0-d tensor.
    pub fn mean_all(&mut self, x: Var) -> Result<Var> {
        self.mean(x, None, false)
    }

    /// The maximum over `dim` (`torch.max(x, dim).values`). The derivative is
    /// 1 at the (first) argmax and 0 elsewhere.
    pub fn max(&mut self, x: Var, dim: isize, keepdim: bool) -> Result<Var> {
        self.reduce(x, Some(dim), keepdim, Reduction::Max)
    }

    /// ln Σ_j e^(x_j) over `dim`, computed stably; d/dx_j = softmax(x)_j.
    pub fn logsumexp(&mut self, x: Var, dim: isize, keepdim: bool) -> Result<Var> {
        self.reduce(x, Some(dim), keepdim, Reduction::LogSumExp)
    }

    /// Writes the argmax over `dim` of a recorded value into `out` (no
    /// gradient: for greedy actions and Double-DQN's action selection).
    pub fn argmax_into(&self, x: Var, dim: isize, out: &mut Vec<usize>) -> Result<()> {
        self.value(x)?.argmax_into(dim, out)
    }

    fn softmax_like(&mut self, x: Var, dim: isize, log: bool) -> Result<Var> {
        let name = if log { "log_softmax" } else { "softmax" };
        let i = self.index(x)?;
        let s = self.shape(x)?;
        let a = s.around(s.resolve_dim(name, dim)?);
        let op = if log {
            Op::LogSoftmax { x: i, axes: a }
        } else {
            Op::Softmax { x: i, axes: a }
        };
        Ok(self.record(op, s, &[i], |inp, out| {
            let xv = inp.value(i);
            for o in 0..a.outer {
                for i in 0..a.inner {
                    let lse = row_logsumexp(xv, a, o, i);
                    for j in 0..a.dim {
                        let k = at(a, o, j, i);
                        out.value[k] = if log {
                            xv[k] - lse
                        } else {
                            (xv[k] - lse).exp()
                        };
                    }
                }
            }
        }))
    }

    /// softmax(x)_j = e^(x_j − logsumexp(x)) over `dim`;
    /// ∂y_j/∂x_k = y_j(δ_jk − y_k).
    pub fn softmax(&mut self, x: Var, dim: isize) -> Result<Var> {
        self.softmax_like(x, dim, false)
    }

    /// log_softmax(x)_j = x_j − logsumexp(x) over `dim`;
    /// ∂y_j/∂x_k = δ_jk − softmax(x)_k.
    pub fn log_softmax(&mut self, x: Var, dim: isize) -> Result<Var> {
        self.softmax_like(x, dim, true)
    }
}
