//! The element types a tensor can hold: `f32` for training, `f64` for
//! gradient checks and reference comparisons.

use std::fmt::{Debug, Display};
use std::iter::Sum;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real floating-point element type. Implemented for `f32` and `f64`.
pub trait Scalar:
    Copy
    + Send
    + Sync
    + Debug
    + Display
    + Default
    + PartialOrd
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Sum
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The name of the type, for messages and checkpoints ("f32", "f64").
    const NAME: &'static str;
    /// Converts from f64, rounding to nearest.
    fn from_f64(v: f64) -> Self;
    /// Converts to f64 (exact).
    fn to_f64(self) -> f64;
    /// e^self.
    fn exp(self) -> Self;
    /// The natural logarithm.
    fn ln(self) -> Self;
    /// ln(1 + self), accurate near 0.
    fn ln_1p(self) -> Self;
    /// The square root.
    fn sqrt(self) -> Self;
    /// self^p.
    fn powf(self, p: Self) -> Self;
    /// |self|.
    fn abs(self) -> Self;
    /// The hyperbolic tangent.
    fn tanh(self) -> Self;
    /// The larger of the two (NaN-ignoring, as `f64::max`).
    fn max(self, other: Self) -> Self;
    /// The smaller of the two (NaN-ignoring, as `f64::min`).
    fn min(self, other: Self) -> Self;
    /// Whether the value is neither infinite nor NaN.
    fn is_finite(self) -> bool;
    /// `dst = lhs · rhs` (or `dst += lhs · rhs` when `accumulate`), where each
    /// operand is a row-major `rows × cols` matrix, optionally read transposed.
    /// Runs on faer over the caller's memory, without copies.
    fn gemm(dst: MatMut<'_, Self>, lhs: MatRef<'_, Self>, rhs: MatRef<'_, Self>, accumulate: bool);
}

/// A read-only row-major matrix over a slice, possibly read transposed.
#[derive(Clone, Copy)]
pub struct MatRef<'a, S> {
    /// The row-major storage of the matrix as stored (before transposing).
    pub data: &'a [S],
    /// Rows of the stored matrix.
    pub rows: usize,
    /// Columns of the stored matrix.
    pub cols: usize,
    /// Read it transposed.
    pub transposed: bool,
}

/// A writable row-major `rows × cols` matrix over a slice.
pub struct MatMut<'a, S> {
    /// The row-major storage.
    pub data: &'a mut [S],
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
}

/// Below this many multiply-adds a product runs on one thread: thread
/// hand-off costs more than it saves on the small matrices RL networks use
/// (see `benches/autograd.rs`, group `matmul_parallel_threshold`).
pub const PARALLEL_MIN_FLOPS: usize = 192 * 192 * 192;

macro_rules! impl_scalar {
    ($t:ty, $name:literal) => {
        impl Scalar for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const NAME: &'static str = $name;
            #[inline]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline]
            fn ln(self) -> Self {
                <$t>::ln(self)
            }
            #[inline]
            fn ln_1p(self) -> Self {
                <$t>::ln_1p(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn powf(self, p: Self) -> Self {
                <$t>::powf(self, p)
            }
            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn tanh(self) -> Self {
                <$t>::tanh(self)
            }
            #[inline]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            fn gemm(
                dst: MatMut<'_, Self>,
                lhs: MatRef<'_, Self>,
                rhs: MatRef<'_, Self>,
                accumulate: bool,
            ) {
                fn view(m: MatRef<'_, $t>) -> faer::MatRef<'_, $t> {
                    let v = faer::MatRef::from_row_major_slice(m.data, m.rows, m.cols);
                    if m.transposed {
                        v.transpose()
                    } else {
                        v
                    }
                }
                let (l, r) = (view(lhs), view(rhs));
                let flops = l.nrows() * l.ncols() * r.ncols();
                let mut out = faer::MatMut::from_row_major_slice_mut(dst.data, dst.rows, dst.cols);
                let par = if flops >= PARALLEL_MIN_FLOPS {
                    faer::Par::rayon(0)
                } else {
                    faer::Par::Seq
                };
                let accum = if accumulate {
                    faer::Accum::Add
                } else {
                    faer::Accum::Replace
                };
                faer::linalg::matmul::matmul(&mut out, accum, l, r, 1.0, par);
            }
        }
    };
}

impl_scalar!(f32, "f32");
impl_scalar!(f64, "f64");
