//! Matrix products on faer, over the tape's own memory.

use super::Op;
use crate::error::{Error, Result};
use crate::parallel::worth_a_thread;
use crate::scalar::{MatMut, MatRef, Scalar, Threads};
use crate::shape::Shape;
use crate::tape::{GradContext, Tape, Var};

fn mat<S>(data: &[S], rows: usize, cols: usize, transposed: bool) -> MatRef<'_, S> {
    MatRef::new(data, rows, cols, transposed)
}

fn mat_mut<S>(data: &mut [S], rows: usize, cols: usize) -> MatMut<'_, S> {
    MatMut { data, rows, cols }
}

fn matrix_dims(op: &'static str, a: Shape, b: Shape) -> Result<(usize, usize)> {
    match a.dims() {
        [r, c] => Ok((*r, *c)),
        _ => Err(Error::ShapeMismatch {
            op,
            lhs: a,
            rhs: b,
            reason: "the left operand must be a 2-D matrix",
        }),
    }
}

/// One product of a backward rule, `lhs · rhs`, to be written or added
/// into an input's `rows × cols` gradient.
struct Product<'a, S> {
    lhs: MatRef<'a, S>,
    rhs: MatRef<'a, S>,
    rows: usize,
    cols: usize,
}

impl<S: Scalar> Product<'_, S> {
    fn macs(&self) -> usize {
        let inner = if self.lhs.transposed {
            self.lhs.rows
        } else {
            self.lhs.cols
        };
        self.rows * self.cols * inner
    }

    fn run(&self, grad: &mut [S], accumulate: bool, threads: Threads) {
        S::gemm_on(
            mat_mut(grad, self.rows, self.cols),
            self.lhs,
            self.rhs,
            accumulate,
            threads,
        );
    }
}

/// Writes (or adds) `first` into input `a`'s gradient and `second` into
/// input `b`'s, for the inputs that want one: side by side on the rayon
/// pool when both do and each product is worth a thread.
fn input_gradients<S: Scalar>(
    ctx: &mut GradContext<'_, S>,
    (a, first): (usize, Product<'_, S>),
    (b, second): (usize, Product<'_, S>),
) {
    let (wants_a, wants_b) = (ctx.wants(a), ctx.wants(b));
    if wants_a && wants_b && worth_a_thread(first.macs().min(second.macs())) {
        if let Some(((ga, add_a), (gb, add_b))) = ctx.grad_write_pair(a, b) {
            rayon::join(
                || first.run(ga, add_a, Threads::One),
                || second.run(gb, add_b, Threads::One),
            );
            return;
        }
    }
    if wants_a {
        let (g, add) = ctx.grad_write(a);
        first.run(g, add, Threads::Pool);
    }
    if wants_b {
        let (g, add) = ctx.grad_write(b);
        second.run(g, add, Threads::Pool);
    }
}

/// C = A·B: dA += dC·Bᵀ, dB += Aᵀ·dC.
pub(crate) fn matmul_backward<S: Scalar>(
    a: usize,
    b: usize,
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    let nodes = ctx.nodes;
    let (av, bv) = (&nodes[a].value, &nodes[b].value);
    let (m, k, n) = (av.dims()[0], av.dims()[1], bv.dims()[1]);
    input_gradients(
        ctx,
        (
            a,
            Product {
                lhs: mat(gy, m, n, false),
                rhs: mat(bv.data(), k, n, true),
                rows: m,
                cols: k,
            },
        ),
        (
            b,
            Product {
                lhs: mat(av.data(), m, k, true),
                rhs: mat(gy, m, n, false),
                rows: k,
                cols: n,
            },
        ),
    );
}

/// Y = X·Wᵀ + b: dX += dY·W, dW += dYᵀ·X, db += Σ_rows dY.
pub(crate) fn linear_backward<S: Scalar>(
    x: usize,
    w: usize,
    b: Option<usize>,
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    let nodes = ctx.nodes;
    let (xv, wv) = (&nodes[x].value, &nodes[w].value);
    let (rows, fan_in, fan_out) = (xv.dims()[0], xv.dims()[1], wv.dims()[0]);
    input_gradients(
        ctx,
        (
            x,
            Product {
                lhs: mat(gy, rows, fan_out, false),
                rhs: mat(wv.data(), fan_out, fan_in, false),
                rows,
                cols: fan_in,
            },
        ),
        (
            w,
            Product {
                lhs: mat(gy, rows, fan_out, true),
                rhs: mat(xv.data(), rows, fan_in, false),
                rows: fan_out,
                cols: fan_in,
            },
        ),
    );
    if let Some(b) = b.filter(|&b| ctx.wants(b)) {
        let gb = ctx.grad(b);
        for row in gy.chunks_exact(fan_out) {
            super::add_into(gb, row);
        }
    }
}

impl<S: Scalar> Tape<S> {
    /// The arena index of an optional bias, checked to be `[outputs]` (the
    /// weight's shape names the layer in the error).
    pub(crate) fn bias_index(
        &self,
        op: &'static str,
        bias: Option<Var>,
        weight: Shape,
        outputs: usize,
    ) -> Result<Option<usize>> {
        let Some(b) = bias else { return Ok(None) };
        let sb = self.shape(b)?;
        if sb.dims() != [outputs] {
            return Err(Error::ShapeMismatch {
                op,
                lhs: weight,
                rhs: sb,
                reason: "the bias must have one entry per output (channel)",
            });
        }
        Ok(Some(self.index(b)?))
    }

    /// The matrix product of `a` `[M, K]` and `b` `[K, N]`, giving `[M, N]`.
    /// Gradients: dA = dC·Bᵀ, dB = Aᵀ·dC.
    pub fn matmul(&mut self, a: Var, b: Var) -> Result<Var> {
        let (ia, ib) = (self.index(a)?, self.index(b)?);
        let (sa, sb) = (self.shape(a)?, self.shape(b)?);
        let (m, k) = matrix_dims("matmul", sa, sb)?;
        let n = match sb.dims() {
            [kb, n] if *kb == k => *n,
            _ => {
                return Err(Error::ShapeMismatch {
                    op: "matmul",
                    lhs: sa,
                    rhs: sb,
                    reason: "the right operand must be a 2-D matrix with as many rows as the left has columns",
                })
            }
        };
        let shape = Shape::new(&[m, n])?;
        Ok(
            self.record(Op::Matmul { a: ia, b: ib }, shape, &[ia, ib], |inp, out| {
                S::gemm(
                    mat_mut(out.value, m, n),
                    mat(inp.value(ia), m, k, false),
                    mat(inp.value(ib), k, n, false),
                    false,
                )
            }),
        )
    }

    /// PyTorch's `F.linear`: `x` `[B, in]`, `weight` `[out, in]`, optional
    /// `bias` `[out]`, giving y = x·Wᵀ + b of shape `[B, out]` in one node.
    /// Gradients: dx = dy·W, dW = dyᵀ·x, db = Σ over the batch of dy.
    pub fn linear(&mut self, x: Var, weight: Var, bias: Option<Var>) -> Result<Var> {
        let (ix, iw) = (self.index(x)?, self.index(weight)?);
        let (sx, sw) = (self.shape(x)?, self.shape(weight)?);
        let (rows, fan_in) = matrix_dims("linear", sx, sw)?;
        let fan_out = match sw.dims() {
            [o, i] if *i == fan_in => *o,
            _ => {
                return Err(Error::ShapeMismatch {
                    op: "linear",
                    lhs: sx,
                    rhs: sw,
                    reason: "the weight must be [out, in] with `in` equal to the input's columns",
                })
            }
        };
        let ib = self.bias_index("linear", bias, sw, fan_out)?;
        let shape = Shape::new(&[rows, fan_out])?;
        let deps = [ix, iw, ib.unwrap_or(ix)];
        Ok(self.record(
            Op::Linear {
                x: ix,
                w: iw,
                b: ib,
            },
            shape,
            &deps,
            |inp, out| {
                if let Some(ib) = ib {
                    for row in out.value.chunks_exact_mut(fan_out) {
                        row.copy_from_slice(inp.value(ib));
                    }
                }
                S::gemm(
                    mat_mut(out.value, rows, fan_out),
                    mat(inp.value(ix), rows, fan_in, false),
                    mat(inp.value(iw), fan_out, fan_in, true),
                    ib.is_some(),
                )
            },
        ))
    }
}
