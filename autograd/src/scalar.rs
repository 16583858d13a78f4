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
    /// The hyperbolic tangent. For `f32` this is a vectorizable rational
    /// approximation ([`tanh_f32`]) within 5e-7 of the exact value; for `f64`
    /// it is the C library's `tanh`.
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
    fn gemm(dst: MatMut<'_, Self>, lhs: MatRef<'_, Self>, rhs: MatRef<'_, Self>, accumulate: bool) {
        Self::gemm_on(dst, lhs, rhs, accumulate, Threads::Pool);
    }
    /// [`Scalar::gemm`] on the threads `threads` allows.
    fn gemm_on(
        dst: MatMut<'_, Self>,
        lhs: MatRef<'_, Self>,
        rhs: MatRef<'_, Self>,
        accumulate: bool,
        threads: Threads,
    );
}

/// The threads one matrix product may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Threads {
    /// The current rayon pool's, for products of at least
    /// [`PARALLEL_MIN_FLOPS`] multiply-adds; one below that.
    Pool,
    /// The calling thread only: for a product that runs beside another.
    One,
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
    /// Elements between the starts of consecutive stored rows: `cols` for a
    /// matrix of its own, more for a block of columns of a wider matrix.
    pub row_stride: usize,
    /// Read it transposed.
    pub transposed: bool,
}

impl<'a, S> MatRef<'a, S> {
    /// The row-major `rows × cols` matrix in `data`, read transposed when
    /// `transposed`.
    pub fn new(data: &'a [S], rows: usize, cols: usize, transposed: bool) -> Self {
        MatRef {
            data,
            rows,
            cols,
            row_stride: cols,
            transposed,
        }
    }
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
pub const PARALLEL_MIN_FLOPS: usize = 256 * 256 * 256;

/// tanh for f32 as the ratio of an odd degree-13 and an even degree-6
/// polynomial, on inputs clamped to ±7.905 (where tanh rounds to ±1 in
/// f32): the minimax approximation Eigen uses for its vectorized float tanh.
/// Unlike the C library's branchy `tanhf` it compiles to straight-line code
/// that LLVM vectorizes, which matters on the tanh MLPs of RL; measured
/// error ≤ 4.4e-7 absolute over [−12, 12] (tested in this module).
#[inline]
pub(crate) fn tanh_f32(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = -2.760_768_5e-16f32;
    p = p * x2 + 2.000_188e-13;
    p = p * x2 - 8.604_672e-11;
    p = p * x2 + 5.122_297e-8;
    p = p * x2 + 1.485_722_4e-5;
    p = p * x2 + 6.372_619e-4;
    p = p * x2 + 4.893_524_6e-3;
    let mut q = 1.198_258_4e-6f32;
    q = q * x2 + 1.185_347e-4;
    q = q * x2 + 2.268_434_6e-3;
    q = q * x2 + 4.893_525e-3;
    x * p / q
}

macro_rules! impl_scalar {
    ($t:ty, $name:literal, $tanh:expr) => {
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
                $tanh(self)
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
            fn gemm_on(
                dst: MatMut<'_, Self>,
                lhs: MatRef<'_, Self>,
                rhs: MatRef<'_, Self>,
                accumulate: bool,
                threads: Threads,
            ) {
                fn view(m: MatRef<'_, $t>) -> faer::MatRef<'_, $t> {
                    let v = faer::MatRef::from_row_major_slice_with_stride(
                        m.data,
                        m.rows,
                        m.cols,
                        m.row_stride,
                    );
                    if m.transposed {
                        v.transpose()
                    } else {
                        v
                    }
                }
                let (l, r) = (view(lhs), view(rhs));
                let flops = l.nrows() * l.ncols() * r.ncols();
                let mut out = faer::MatMut::from_row_major_slice_mut(dst.data, dst.rows, dst.cols);
                let par = if threads == Threads::Pool && flops >= PARALLEL_MIN_FLOPS {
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
                clear_upper_vector_state();
            }
        }
    };
}

/// Ends a stretch of AVX-512 code with `vzeroupper`. faer's matmul
/// kernels can return with the upper halves of the vector registers
/// dirty; until they are cleared, every legacy-SSE instruction after them
/// pays a state-transition penalty, and glibc's `exp`, `log1p`, `atan2` …
/// (SSE code) ran 15–20× slower after a product than before it (an f64
/// `exp` took about 150 ns instead of 8; measured on this machine's
/// Xeon, 2026-12-18). Clearing costs a cycle.
#[inline(always)]
fn clear_upper_vector_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX, as checked on the line above.
        unsafe { std::arch::x86_64::_mm256_zeroupper() };
    }
}

impl_scalar!(f32, "f32", tanh_f32);
impl_scalar!(f64, "f64", f64::tanh);

#[cfg(test)]
mod tests {
    use super::tanh_f32;

    #[test]
    fn f32_tanh_is_within_5e_7_of_the_exact_value() {
        let n = 200_000;
        let worst = (0..=n)
            .map(|i| -12.0 + 24.0 * i as f32 / n as f32)
            .map(|x| (tanh_f32(x) as f64 - (x as f64).tanh()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 5e-7, "max error {worst:e}");
        assert_eq!(tanh_f32(0.0), 0.0);
        assert!(tanh_f32(1e-6) > 0.0 && tanh_f32(-1e-6) < 0.0);
        assert!(tanh_f32(30.0) <= 1.0 && tanh_f32(-30.0) >= -1.0);
    }
}
