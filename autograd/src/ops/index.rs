//! Indexing: gather (pick one entry per row, as Q(s, a)) and index_select
//! (pick whole slices, as a minibatch). Gradients scatter-add back, so
//! repeated indices accumulate.

use super::Op;
use crate::error::{invalid, Error, Result};
use crate::scalar::Scalar;
use crate::shape::Axes;
use crate::tape::{GradContext, Tape, Var};

/// out[o, j, i] = x[o, index[o, j, i], i]: dx[o, index[o, j, i], i] += dout[o, j, i].
pub(crate) fn gather_backward<S: Scalar>(
    x: usize,
    a: Axes,
    k: usize,
    index: &[usize],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let gx = ctx.grad(x);
        for o in 0..a.outer {
            for j in 0..k {
                for i in 0..a.inner {
                    let r = (o * k + j) * a.inner + i;
                    gx[(o * a.dim + index[r]) * a.inner + i] += gy[r];
                }
            }
        }
    }
}

/// out[o, j, i] = x[o, index[j], i]: dx[o, index[j], i] += dout[o, j, i].
pub(crate) fn index_select_backward<S: Scalar>(
    x: usize,
    a: Axes,
    index: &[usize],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let gx = ctx.grad(x);
        let k = index.len();
        for o in 0..a.outer {
            for (j, &src) in index.iter().enumerate() {
                let to = (o * a.dim + src) * a.inner;
                let from = (o * k + j) * a.inner;
                super::add_into(&mut gx[to..to + a.inner], &gy[from..from + a.inner]);
            }
        }
    }
}

fn check_indices(op: &'static str, index: &[usize], size: usize) -> Result<()> {
    match index.iter().find(|&&v| v >= size) {
        Some(&bad) => Err(Error::IndexOutOfRange {
            op,
            index: bad,
            size,
        }),
        None => Ok(()),
    }
}

impl<S: Scalar> Tape<S> {
    /// `torch.gather(x, dim, index)` where `index` has x's shape except `k`
    /// entries along `dim` (given row-major, k inferred from its length):
    /// out[.., j, ..] = x[.., index[.., j, ..], ..]. The gradient scatter-adds
    /// into x.
    pub fn gather(&mut self, x: Var, dim: isize, index: &[usize]) -> Result<Var> {
        let i = self.index(x)?;
        let s = self.shape(x)?;
        let d = s.resolve_dim("gather", dim)?;
        let a = s.around(d);
        let rows = a.outer * a.inner;
        if rows == 0 || !index.len().is_multiple_of(rows) {
            return Err(invalid(
                "gather",
                format!(
                    "{} indices do not fill whole rows of x of shape {s} along dim {d}",
                    index.len()
                ),
            ));
        }
        let k = index.len() / rows;
        check_indices("gather", index, a.dim)?;
        let to = s.with_dim(d, k);
        Ok(
            self.record(Op::Gather { x: i, axes: a, k }, to, &[i], |inp, out| {
                let xv = inp.value(i);
                out.saved_indices.extend_from_slice(index);
                for o in 0..a.outer {
                    for j in 0..k {
                        for ii in 0..a.inner {
                            let r = (o * k + j) * a.inner + ii;
                            out.value[r] = xv[(o * a.dim + index[r]) * a.inner + ii];
                        }
                    }
                }
            }),
        )
    }

    /// `torch.index_select(x, dim, index)`: the slices of x at `index` along
    /// `dim`, in that order. The gradient scatter-adds into x.
    pub fn index_select(&mut self, x: Var, dim: isize, index: &[usize]) -> Result<Var> {
        let i = self.index(x)?;
        let s = self.shape(x)?;
        let d = s.resolve_dim("index_select", dim)?;
        let a = s.around(d);
        check_indices("index_select", index, a.dim)?;
        let to = s.with_dim(d, index.len());
        Ok(
            self.record(Op::IndexSelect { x: i, axes: a }, to, &[i], |inp, out| {
                let xv = inp.value(i);
                out.saved_indices.extend_from_slice(index);
                let k = index.len();
                for o in 0..a.outer {
                    for (j, &src) in index.iter().enumerate() {
                        let from = (o * a.dim + src) * a.inner;
                        let to = (o * k + j) * a.inner;
                        out.value[to..to + a.inner].copy_from_slice(&xv[from..from + a.inner]);
                    }
                }
            }),
        )
    }
}
