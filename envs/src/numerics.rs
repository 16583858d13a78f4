//! The few numeric primitives where Python and numpy differ from the obvious
//! Rust spelling.
//!
//! * `x ** 2` on a float64 is C's `pow(x, 2.0)`, and on a numpy float32
//!   scalar `powf(x, 2.0f)`; glibc's versions are not correctly rounded, so
//!   about 0.08% of inputs differ from `x * x` by one ulp. LLVM folds
//!   `powf(2.0)` with a constant exponent into `x * x`, so the exponent goes
//!   through [`std::hint::black_box`] to keep the libm call.
//! * Python's and numpy's float `%` take the sign of the divisor
//!   (`fmod`, then `+ b` when the signs differ), unlike Rust's `%`.

use std::hint::black_box;

/// `x ** 2` for a float64, as CPython/numpy compute it (libm `pow`).
#[inline]
pub(crate) fn pow2(x: f64) -> f64 {
    x.powf(black_box(2.0))
}

/// `x ** 2` for a numpy float32 scalar (libm `powf`).
#[inline]
pub(crate) fn pow2_f32(x: f32) -> f32 {
    x.powf(black_box(2.0))
}

/// Python's float `a % b`: the remainder with the sign of `b`.
#[inline]
pub(crate) fn python_mod(a: f64, b: f64) -> f64 {
    let remainder = a % b;
    if remainder == 0.0 {
        0.0f64.copysign(b)
    } else if (b < 0.0) != (remainder < 0.0) {
        remainder + b
    } else {
        remainder
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_mod_takes_the_sign_of_the_divisor() {
        assert_eq!(python_mod(-1.0, 3.0), 2.0);
        assert_eq!(python_mod(7.0, 3.0), 1.0);
        assert_eq!(python_mod(1.0, -3.0), -2.0);
        assert!(python_mod(-3.0, 3.0).is_sign_positive());
    }

    #[test]
    fn pow2_is_the_square_up_to_an_ulp() {
        for x in [0.5f64, 1.1, -3.7, 1e-3] {
            assert!((pow2(x) - x * x).abs() <= f64::EPSILON * x * x);
        }
        assert_eq!(pow2_f32(3.0), 9.0);
    }
}
