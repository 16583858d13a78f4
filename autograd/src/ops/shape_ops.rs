//! Ops that move elements without arithmetic: reshape, flatten, transpose,
//! narrow, concat and detach. Each backward rule sends every gradient element
//! back to the position its value came from.

use super::{add_into, Op};
use crate::copy::copy_values;
use crate::error::{invalid, Error, Result};
use crate::scalar::Scalar;
use crate::shape::{Axes, Shape, MAX_DIMS};
use crate::tape::{GradContext, Tape, Var};

/// For every output element of a transpose, where it lives in the input:
/// the output dims padded to four and, per output dim, its input stride.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TransposeMap {
    dims: [usize; MAX_DIMS],
    strides: [usize; MAX_DIMS],
}

impl TransposeMap {
    /// Calls `f(input index, output index)` in output order.
    #[inline]
    fn for_each(&self, mut f: impl FnMut(usize, usize)) {
        let [d0, d1, d2, d3] = self.dims;
        let [s0, s1, s2, s3] = self.strides;
        let mut o = 0;
        for i0 in 0..d0 {
            for i1 in 0..d1 {
                for i2 in 0..d2 {
                    let base = i0 * s0 + i1 * s1 + i2 * s2;
                    for i3 in 0..d3 {
                        f(base + i3 * s3, o);
                        o += 1;
                    }
                }
            }
        }
    }
}

pub(crate) fn reshape_backward<S: Scalar>(x: usize, gy: &[S], ctx: &mut GradContext<'_, S>) {
    if ctx.wants(x) {
        match ctx.grad_write(x) {
            (gx, true) => add_into(gx, gy),
            (gx, false) => copy_values(gx, gy),
        }
    }
}

pub(crate) fn transpose_backward<S: Scalar>(
    x: usize,
    tr: &TransposeMap,
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let gx = ctx.grad(x);
        tr.for_each(|i, o| gx[i] += gy[o]);
    }
}

pub(crate) fn narrow_backward<S: Scalar>(
    x: usize,
    axes: Axes,
    start: usize,
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let len = gy.len() / (axes.outer * axes.inner).max(1);
        let block = len * axes.inner;
        let gx = ctx.grad(x);
        for o in 0..axes.outer {
            let src = &gy[o * block..(o + 1) * block];
            let at = (o * axes.dim + start) * axes.inner;
            add_into(&mut gx[at..at + block], src);
        }
    }
}

pub(crate) fn concat_backward<S: Scalar>(
    inputs: std::ops::Range<usize>,
    outer: usize,
    inner: usize,
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    let nodes = ctx.nodes;
    let total = gy.len() / (outer * inner).max(1);
    let mut offset = 0;
    for k in inputs {
        let x = ctx.lists[k];
        let part = nodes[x].value.numel() / (outer * inner).max(1);
        if ctx.wants(x) {
            let gx = ctx.grad(x);
            for o in 0..outer {
                let src = (o * total + offset) * inner;
                add_into(
                    &mut gx[o * part * inner..(o + 1) * part * inner],
                    &gy[src..src + part * inner],
                );
            }
        }
        offset += part;
    }
}

impl<S: Scalar> Tape<S> {
    /// The same elements under a new shape; one entry may be −1 (inferred).
    /// The gradient is the upstream gradient under the input's shape.
    pub fn reshape(&mut self, x: Var, shape: &[isize]) -> Result<Var> {
        let i = self.index(x)?;
        let from = self.shape(x)?;
        let n = from.numel();
        let mut dims = [0usize; MAX_DIMS];
        if shape.len() > MAX_DIMS {
            return Err(invalid(
                "reshape",
                format!("{shape:?} has more than {MAX_DIMS} dims"),
            ));
        }
        let mut inferred = None;
        let mut known = 1usize;
        for (k, &d) in shape.iter().enumerate() {
            match d {
                -1 if inferred.is_none() => inferred = Some(k),
                d if d >= 0 => {
                    dims[k] = d as usize;
                    known *= d as usize;
                }
                _ => return Err(invalid("reshape", format!("bad target shape {shape:?}"))),
            }
        }
        if let Some(k) = inferred {
            if known == 0 || n % known != 0 {
                return Err(invalid(
                    "reshape",
                    format!("cannot infer -1 in {shape:?} for {n} elements"),
                ));
            }
            dims[k] = n / known;
        }
        let to = Shape::new(&dims[..shape.len()])?;
        if to.numel() != n {
            return Err(invalid(
                "reshape",
                format!("cannot reshape {from} ({n} elements) to {shape:?}"),
            ));
        }
        Ok(self.record(Op::Reshape { x: i }, to, &[i], |inp, out| {
            copy_values(out.value, inp.value(i))
        }))
    }

    /// Merges dims `start_dim..=end_dim` (negative counts from the end) into
    /// one, as `torch.flatten`. The gradient is reshaped back.
    pub fn flatten(&mut self, x: Var, start_dim: isize, end_dim: isize) -> Result<Var> {
        let from = self.shape(x)?;
        if from.ndim() == 0 {
            return self.reshape(x, &[1]);
        }
        let s = from.resolve_dim("flatten", start_dim)?;
        let e = from.resolve_dim("flatten", end_dim)?;
        if s > e {
            return Err(invalid(
                "flatten",
                format!("start_dim {start_dim} is after end_dim {end_dim}"),
            ));
        }
        // The target shape on the stack: flattening runs every step of a CNN.
        let d = from.dims();
        let mut target = [0isize; MAX_DIMS];
        let mut n = 0;
        for (k, &size) in d.iter().enumerate() {
            if k <= s || k > e {
                target[n] = size as isize;
                n += 1;
            } else {
                target[n - 1] *= size as isize;
            }
        }
        self.reshape(x, &target[..n])
    }

    /// Swaps two dims (`torch.transpose`); the output is stored row-major.
    /// The gradient is transposed back.
    pub fn transpose(&mut self, x: Var, dim0: isize, dim1: isize) -> Result<Var> {
        let i = self.index(x)?;
        let from = self.shape(x)?;
        let (d0, d1) = (
            from.resolve_dim("transpose", dim0)?,
            from.resolve_dim("transpose", dim1)?,
        );
        let nd = from.ndim();
        let mut dims: Vec<usize> = from.dims().to_vec();
        let mut in_strides = vec![0; nd];
        let mut acc = 1;
        for k in (0..nd).rev() {
            in_strides[k] = acc;
            acc *= dims[k];
        }
        dims.swap(d0, d1);
        in_strides.swap(d0, d1);
        let to = Shape::new(&dims)?;
        let mut tr = TransposeMap {
            dims: [1; MAX_DIMS],
            strides: [0; MAX_DIMS],
        };
        tr.dims[MAX_DIMS - nd..].copy_from_slice(&dims);
        tr.strides[MAX_DIMS - nd..].copy_from_slice(&in_strides);
        Ok(
            self.record(Op::Transpose { x: i, tr }, to, &[i], |inp, out| {
                let xv = inp.value(i);
                tr.for_each(|src, o| out.value[o] = xv[src]);
            }),
        )
    }

    /// The slice `start..start + length` of dim `dim` (`torch.narrow`). The
    /// gradient is the upstream gradient placed back into that slice.
    pub fn narrow(&mut self, x: Var, dim: isize, start: usize, length: usize) -> Result<Var> {
        let i = self.index(x)?;
        let from = self.shape(x)?;
        let d = from.resolve_dim("narrow", dim)?;
        let axes = from.around(d);
        if start + length > axes.dim {
            return Err(invalid(
                "narrow",
                format!(
                    "slice {start}..{} is outside dim {d} of size {} (shape {from})",
                    start + length,
                    axes.dim
                ),
            ));
        }
        let to = from.with_dim(d, length);
        Ok(
            self.record(Op::Narrow { x: i, axes, start }, to, &[i], |inp, out| {
                let xv = inp.value(i);
                let block = length * axes.inner;
                for o in 0..axes.outer {
                    let at = (o * axes.dim + start) * axes.inner;
                    copy_values(
                        &mut out.value[o * block..(o + 1) * block],
                        &xv[at..at + block],
                    );
                }
            }),
        )
    }

    /// Joins tensors along `dim` (`torch.cat`); all other dims must agree.
    /// Each input's gradient is its slice of the upstream gradient.
    pub fn concat(&mut self, inputs: &[Var], dim: isize) -> Result<Var> {
        let first = *inputs
            .first()
            .ok_or_else(|| invalid("concat", "no inputs given"))?;
        let base = self.shape(first)?;
        let d = base.resolve_dim("concat", dim)?;
        let axes = base.around(d);
        let mut total = 0;
        let mut indices = [0usize; 16];
        if inputs.len() > indices.len() {
            return Err(invalid(
                "concat",
                format!("at most {} inputs, got {}", indices.len(), inputs.len()),
            ));
        }
        for (k, &v) in inputs.iter().enumerate() {
            let s = self.shape(v)?;
            if s.ndim() != base.ndim() || s.with_dim(d, 1) != base.with_dim(d, 1) {
                return Err(Error::ShapeMismatch {
                    op: "concat",
                    lhs: base,
                    rhs: s,
                    reason: "all dims but the joined one must agree",
                });
            }
            total += s.dims()[d];
            indices[k] = self.index(v)?;
        }
        let indices = &indices[..inputs.len()];
        let range = self.push_list(indices);
        let to = base.with_dim(d, total);
        let (outer, inner) = (axes.outer, axes.inner);
        let op = Op::Concat {
            inputs: range.clone(),
            outer,
            inner,
        };
        Ok(self.record(op, to, indices, |inp, out| {
            let mut offset = 0;
            for k in range {
                let xv = inp.value(inp.lists[k]);
                let part = xv.len() / (outer * inner).max(1);
                for o in 0..outer {
                    let at = (o * total + offset) * inner;
                    out.value[at..at + part * inner]
                        .copy_from_slice(&xv[o * part * inner..(o + 1) * part * inner]);
                }
                offset += part;
            }
        }))
    }

    /// The same values, cut off from the graph: no gradient flows through
    /// (a stop-gradient, for targets).
    pub fn detach(&mut self, x: Var) -> Result<Var> {
        let i = self.index(x)?;
        let shape = self.shape(x)?;
        Ok(self.record(Op::Leaf, shape, &[], |inp, out| {
            copy_values(out.value, inp.value(i))
        }))
    }
}
