//! Elementwise functions of one tensor, and the affine map `scale·x + shift`
//! behind the scalar ops.

use super::Op;
use crate::error::{invalid, Result};
use crate::scalar::Scalar;
use crate::shape::Shape;
use crate::tape::{GradContext, Tape, Var};

/// An elementwise function y = f(x). Each variant's doc gives f and its
/// derivative f′, which the backward rule multiplies into the upstream gradient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Unary<S> {
    /// y = −x; f′ = −1.
    Neg,
    /// y = eˣ; f′ = y.
    Exp,
    /// y = ln x; f′ = 1/x.
    Log,
    /// y = √x; f′ = 1/(2y).
    Sqrt,
    /// y = xᵖ; f′ = p·xᵖ⁻¹.
    Pow(S),
    /// y = x²; f′ = 2x.
    Square,
    /// y = |x|; f′ = sign(x) (0 at 0).
    Abs,
    /// y = tanh x; f′ = 1 − y².
    Tanh,
    /// y = 1/(1 + e⁻ˣ); f′ = y(1 − y).
    Sigmoid,
    /// y = max(x, 0); f′ = 1 for x > 0, else 0.
    Relu,
    /// y = x for x > 0, else slope·x; f′ = 1 or slope.
    LeakyRelu(S),
    /// y = x for x > 0, else α(eˣ − 1); f′ = 1 or y + α.
    Elu(S),
    /// y = ln(1 + e^(βx))/β, or x where βx > threshold; f′ = sigmoid(βx), or 1.
    Softplus {
        /// β.
        beta: S,
        /// Above this value of βx the function is the identity.
        threshold: S,
    },
    /// y = min(max(x, lo), hi), either bound optional; f′ = 1 for lo ≤ x ≤ hi, else 0.
    Clamp {
        /// Lower bound.
        min: Option<S>,
        /// Upper bound.
        max: Option<S>,
    },
}

#[inline]
fn sigmoid<S: Scalar>(x: S) -> S {
    if x >= S::ZERO {
        S::ONE / (S::ONE + (-x).exp())
    } else {
        let e = x.exp();
        e / (S::ONE + e)
    }
}

/// y = f(x), elementwise. This loop and [`accumulate`]'s are compiled a
/// second time with AVX2, chosen at run time where the CPU has it (x86-64
/// builds otherwise target SSE2): 8 floats per instruction instead of 4, and
/// the same results, since no fused multiply-adds are enabled.
#[inline]
fn map<S: Scalar, F: Fn(S) -> S>(x: &[S], y: &mut [S], f: F) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, as checked on the line above.
        unsafe { map_avx2(x, y, f) };
        return;
    }
    map_loop(x, y, f)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn map_avx2<S: Scalar, F: Fn(S) -> S>(x: &[S], y: &mut [S], f: F) {
    map_loop(x, y, f)
}

#[inline(always)]
fn map_loop<S: Scalar, F: Fn(S) -> S>(x: &[S], y: &mut [S], f: F) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y = f(x);
    }
}

/// gx (+)= gy · df(x, y): added when `ADD`, else written (AVX2 as [`map`]).
#[inline]
fn accumulate<S: Scalar, const ADD: bool, F: Fn(S, S) -> S>(
    x: &[S],
    y: &[S],
    gy: &[S],
    gx: &mut [S],
    df: F,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, as checked on the line above.
        unsafe { accumulate_avx2::<S, ADD, F>(x, y, gy, gx, df) };
        return;
    }
    accumulate_loop::<S, ADD, F>(x, y, gy, gx, df)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_avx2<S: Scalar, const ADD: bool, F: Fn(S, S) -> S>(
    x: &[S],
    y: &[S],
    gy: &[S],
    gx: &mut [S],
    df: F,
) {
    accumulate_loop::<S, ADD, F>(x, y, gy, gx, df)
}

#[inline(always)]
fn accumulate_loop<S: Scalar, const ADD: bool, F: Fn(S, S) -> S>(
    x: &[S],
    y: &[S],
    gy: &[S],
    gx: &mut [S],
    df: F,
) {
    for (((gx, &gy), &x), &y) in gx.iter_mut().zip(gy).zip(x).zip(y) {
        let d = gy * df(x, y);
        *gx = if ADD { *gx + d } else { d };
    }
}

impl<S: Scalar> Unary<S> {
    /// y = f(x), elementwise.
    pub(crate) fn forward(self, x: &[S], y: &mut [S]) {
        match self {
            Unary::Neg => map(x, y, |x| -x),
            Unary::Exp => map(x, y, |x| x.exp()),
            Unary::Log => map(x, y, |x| x.ln()),
            Unary::Sqrt => map(x, y, |x| x.sqrt()),
            Unary::Pow(p) => map(x, y, |x| x.powf(p)),
            Unary::Square => map(x, y, |x| x * x),
            Unary::Abs => map(x, y, |x| x.abs()),
            Unary::Tanh => map(x, y, |x| x.tanh()),
            Unary::Sigmoid => map(x, y, sigmoid),
            Unary::Relu => map(x, y, |x| if x > S::ZERO { x } else { S::ZERO }),
            Unary::LeakyRelu(slope) => map(x, y, |x| if x > S::ZERO { x } else { slope * x }),
            Unary::Elu(alpha) => map(x, y, |x| {
                if x > S::ZERO {
                    x
                } else {
                    alpha * (x.exp() - S::ONE)
                }
            }),
            Unary::Softplus { beta, threshold } => map(x, y, |x| {
                if beta * x > threshold {
                    x
                } else {
                    (beta * x).exp().ln_1p() / beta
                }
            }),
            Unary::Clamp { min, max } => map(x, y, |x| {
                let x = min.map_or(x, |lo| if x < lo { lo } else { x });
                max.map_or(x, |hi| if x > hi { hi } else { x })
            }),
        }
    }

    /// gx += gy · f′(x) (or gx = gy · f′(x) when not `ADD`), elementwise,
    /// where y = f(x) is the saved output.
    pub(crate) fn backward<const ADD: bool>(self, x: &[S], y: &[S], gy: &[S], gx: &mut [S]) {
        let one = S::ONE;
        let zero = S::ZERO;
        match self {
            Unary::Neg => accumulate::<S, ADD, _>(x, y, gy, gx, |_, _| -one),
            Unary::Exp => accumulate::<S, ADD, _>(x, y, gy, gx, |_, y| y),
            Unary::Log => accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| one / x),
            Unary::Sqrt => accumulate::<S, ADD, _>(x, y, gy, gx, |_, y| one / (y + y)),
            Unary::Pow(p) => accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| p * x.powf(p - one)),
            Unary::Square => accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| x + x),
            Unary::Abs => accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| {
                if x > zero {
                    one
                } else if x < zero {
                    -one
                } else {
                    zero
                }
            }),
            Unary::Tanh => accumulate::<S, ADD, _>(x, y, gy, gx, |_, y| one - y * y),
            Unary::Sigmoid => accumulate::<S, ADD, _>(x, y, gy, gx, |_, y| y * (one - y)),
            Unary::Relu => {
                accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| if x > zero { one } else { zero })
            }
            Unary::LeakyRelu(slope) => {
                accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| if x > zero { one } else { slope })
            }
            Unary::Elu(alpha) => {
                accumulate::<S, ADD, _>(x, y, gy, gx, |x, y| if x > zero { one } else { y + alpha })
            }
            Unary::Softplus { beta, threshold } => accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| {
                if beta * x > threshold {
                    one
                } else {
                    sigmoid(beta * x)
                }
            }),
            Unary::Clamp { min, max } => accumulate::<S, ADD, _>(x, y, gy, gx, |x, _| {
                let above = min.is_none_or(|lo| x >= lo);
                let below = max.is_none_or(|hi| x <= hi);
                if above && below {
                    one
                } else {
                    zero
                }
            }),
        }
    }
}

pub(crate) fn backward<S: Scalar>(
    f: Unary<S>,
    x: usize,
    y: &[S],
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        let nodes = ctx.nodes;
        let xv = nodes[x].value.data();
        match ctx.grad_write(x) {
            (gx, true) => f.backward::<true>(xv, y, gy, gx),
            (gx, false) => f.backward::<false>(xv, y, gy, gx),
        }
    }
}

pub(crate) fn affine_backward<S: Scalar>(
    x: usize,
    scale: S,
    gy: &[S],
    ctx: &mut GradContext<'_, S>,
) {
    if ctx.wants(x) {
        for (gx, &g) in ctx.grad(x).iter_mut().zip(gy) {
            *gx += scale * g;
        }
    }
}

impl<S: Scalar> Unary<S> {
    /// An error when the function's parameters make no sense: a softplus
    /// β ≤ 0, a clamp whose lower bound is above its upper one.
    fn check(&self) -> Result<()> {
        match *self {
            Unary::Softplus { beta, .. } if beta <= S::ZERO => Err(invalid(
                "softplus",
                format!("beta must be positive, got {beta}"),
            )),
            Unary::Clamp {
                min: Some(lo),
                max: Some(hi),
            } if lo > hi => Err(invalid("clamp", format!("min {lo} is above max {hi}"))),
            _ => Ok(()),
        }
    }
}

impl<S: Scalar> Tape<S> {
    /// Applies an elementwise function (see [`Unary`] for each one's
    /// derivative). Parameters that make no sense (a softplus β ≤ 0, a
    /// clamp's min above its max) are an error.
    pub fn unary(&mut self, x: Var, f: Unary<S>) -> Result<Var> {
        f.check()?;
        let i = self.index(x)?;
        let shape = self.shape(x)?;
        Ok(self.record(Op::Unary { x: i, f }, shape, &[i], |inp, out| {
            f.forward(inp.value(i), out.value)
        }))
    }

    /// [`Tape::unary`] with its output laid out as `dims` (as many elements
    /// as `x`): an elementwise function then a reshape, in one node and
    /// without the reshape's copy of the values forward and of the
    /// gradient backward. The derivative is the function's, elementwise.
    pub fn unary_reshaped(&mut self, x: Var, f: Unary<S>, dims: &[usize]) -> Result<Var> {
        f.check()?;
        let i = self.index(x)?;
        let from = self.shape(x)?;
        let shape = Shape::new(dims)?;
        if shape.numel() != from.numel() {
            return Err(invalid(
                "unary_reshaped",
                format!(
                    "cannot lay out the {} elements of {from} as {shape}",
                    from.numel()
                ),
            ));
        }
        Ok(self.record(Op::Unary { x: i, f }, shape, &[i], |inp, out| {
            f.forward(inp.value(i), out.value)
        }))
    }

    /// y = scale·x + shift, elementwise; dy/dx = scale.
    pub fn affine(&mut self, x: Var, scale: S, shift: S) -> Result<Var> {
        let i = self.index(x)?;
        let shape = self.shape(x)?;
        Ok(
            self.record(Op::Affine { x: i, scale }, shape, &[i], |inp, out| {
                for (y, &x) in out.value.iter_mut().zip(inp.value(i)) {
                    *y = scale * x + shift;
                }
            }),
        )
    }

    /// −x; d/dx = −1.
    pub fn neg(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Neg)
    }
    /// eˣ; d/dx = eˣ.
    pub fn exp(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Exp)
    }
    /// ln x; d/dx = 1/x.
    pub fn log(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Log)
    }
    /// √x; d/dx = 1/(2√x).
    pub fn sqrt(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Sqrt)
    }
    /// xᵖ for a constant p; d/dx = p·xᵖ⁻¹.
    pub fn pow(&mut self, x: Var, p: S) -> Result<Var> {
        self.unary(x, Unary::Pow(p))
    }
    /// x²; d/dx = 2x.
    pub fn square(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Square)
    }
    /// |x|; d/dx = sign(x).
    pub fn abs(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Abs)
    }
    /// tanh x; d/dx = 1 − tanh²x.
    pub fn tanh(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Tanh)
    }
    /// σ(x) = 1/(1 + e⁻ˣ); d/dx = σ(x)(1 − σ(x)).
    pub fn sigmoid(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Sigmoid)
    }
    /// max(x, 0); d/dx = 1 for x > 0, else 0.
    pub fn relu(&mut self, x: Var) -> Result<Var> {
        self.unary(x, Unary::Relu)
    }
    /// x for x > 0, else slope·x; d/dx = 1 or slope.
    pub fn leaky_relu(&mut self, x: Var, negative_slope: S) -> Result<Var> {
        self.unary(x, Unary::LeakyRelu(negative_slope))
    }
    /// x for x > 0, else α(eˣ − 1); d/dx = 1 or αeˣ.
    pub fn elu(&mut self, x: Var, alpha: S) -> Result<Var> {
        self.unary(x, Unary::Elu(alpha))
    }
    /// PyTorch's softplus: ln(1 + e^(βx))/β, or x where βx > threshold;
    /// d/dx = σ(βx), or 1 above the threshold.
    pub fn softplus(&mut self, x: Var, beta: S, threshold: S) -> Result<Var> {
        self.unary(x, Unary::Softplus { beta, threshold })
    }
    /// min(max(x, lo), hi) with either bound optional; d/dx = 1 inside the
    /// bounds, 0 outside.
    pub fn clamp(&mut self, x: Var, min: Option<S>, max: Option<S>) -> Result<Var> {
        self.unary(x, Unary::Clamp { min, max })
    }
    /// x + c; d/dx = 1.
    pub fn add_scalar(&mut self, x: Var, c: S) -> Result<Var> {
        self.affine(x, S::ONE, c)
    }
    /// x − c; d/dx = 1.
    pub fn sub_scalar(&mut self, x: Var, c: S) -> Result<Var> {
        self.affine(x, S::ONE, -c)
    }
    /// c − x (as in `1 − dones`); d/dx = −1.
    pub fn rsub_scalar(&mut self, x: Var, c: S) -> Result<Var> {
        self.affine(x, -S::ONE, c)
    }
    /// c·x; d/dx = c.
    pub fn mul_scalar(&mut self, x: Var, c: S) -> Result<Var> {
        self.affine(x, c, S::ZERO)
    }
    /// x / c; d/dx = 1/c.
    pub fn div_scalar(&mut self, x: Var, c: S) -> Result<Var> {
        if c == S::ZERO {
            return Err(invalid("div_scalar", "division by zero"));
        }
        self.affine(x, S::ONE / c, S::ZERO)
    }
}
