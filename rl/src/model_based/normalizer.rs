//! Per-column standardisation of a model's inputs and targets, fit on the
//! data the model is trained on: x̂ = (x − mean)/std, and back.
//!
//! A dynamics model sees states and actions of very different scales (a
//! pendulum's cos θ within [−1, 1], its θ̇ within [−8, 8], a torque within
//! [−2, 2]) and predicts changes of state smaller still; standardised
//! columns let one learning rate and one initialisation fit them all
//! (PETS and mbrl-lib do the same). A column that never varies keeps std 1,
//! so it maps to zero rather than to a division by zero.

use crate::error::{Result, RlError};

/// Columns with a smaller standard deviation are treated as constant.
const MIN_STD: f64 = 1e-6;

/// The mean and standard deviation of each column of some rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Standardizer {
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl Standardizer {
    /// The identity on `dim` columns (mean 0, std 1): what a model uses
    /// before it has seen data.
    pub fn identity(dim: usize) -> Standardizer {
        Standardizer {
            mean: vec![0.0; dim],
            std: vec![1.0; dim],
        }
    }

    /// The column statistics of `rows` (`[n, dim]` row-major, n ≥ 1), the
    /// population std (divisor n), accumulated in f64.
    pub fn fit(rows: &[f32], dim: usize) -> Result<Standardizer> {
        if dim == 0 || rows.is_empty() || !rows.len().is_multiple_of(dim) {
            return Err(RlError::Invalid(format!(
                "cannot standardise {} values as rows of {dim}",
                rows.len()
            )));
        }
        let n = (rows.len() / dim) as f64;
        let mut sum = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for (s, &v) in sum.iter_mut().zip(row) {
                *s += f64::from(v);
            }
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let mut squares = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for ((s, &v), m) in squares.iter_mut().zip(row).zip(&mean) {
                *s += (f64::from(v) - m).powi(2);
            }
        }
        let std = squares
            .iter()
            .map(|s| {
                let std = (s / n).sqrt();
                if std < MIN_STD {
                    1.0
                } else {
                    std as f32
                }
            })
            .collect();
        Ok(Standardizer {
            mean: mean.iter().map(|&m| m as f32).collect(),
            std,
        })
    }

    /// Rebuilds one from its columns (a checkpoint's), checked to agree in
    /// length and to hold finite means and positive stds.
    pub fn from_parts(mean: &[f32], std: &[f32]) -> Result<Standardizer> {
        let valid = mean.len() == std.len()
            && mean.iter().all(|m| m.is_finite())
            && std.iter().all(|s| s.is_finite() && *s > 0.0);
        if !valid {
            return Err(RlError::Invalid(format!(
                "a standardizer needs as many finite means as positive stds (got {} and {})",
                mean.len(),
                std.len()
            )));
        }
        Ok(Standardizer {
            mean: mean.to_vec(),
            std: std.to_vec(),
        })
    }

    /// Columns per row.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The column means.
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    /// The column standard deviations (1 for a constant column).
    pub fn std(&self) -> &[f32] {
        &self.std
    }

    /// x̂ = (x − mean)/std, in place, for every row of `rows`.
    pub fn normalize(&self, rows: &mut [f32]) {
        for row in rows.chunks_exact_mut(self.dim()) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = (*v - m) / s;
            }
        }
    }

    /// x = x̂·std + mean, in place: the inverse of
    /// [`Standardizer::normalize`].
    pub fn denormalize(&self, rows: &mut [f32]) {
        for row in rows.chunks_exact_mut(self.dim()) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = *v * s + m;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn fitted_columns_have_mean_zero_and_std_one() {
        let rows = [1.0, 10.0, 5.0, 3.0, 30.0, 5.0, 5.0, 20.0, 5.0];
        let s = Standardizer::fit(&rows, 3).unwrap();
        assert_eq!(s.mean(), &[3.0, 20.0, 5.0]);
        // Population std of (1, 3, 5) is √(8/3); the constant column keeps 1.
        assert!((s.std()[0] - (8.0f32 / 3.0).sqrt()).abs() < 1e-6);
        assert_eq!(s.std()[2], 1.0);
        let mut normalized = rows;
        s.normalize(&mut normalized);
        for c in 0..3 {
            let column: Vec<f32> = normalized.iter().skip(c).step_by(3).copied().collect();
            let mean = column.iter().sum::<f32>() / 3.0;
            assert!(mean.abs() < 1e-6, "column {c} has mean {mean}");
        }
        assert_eq!(normalized[2], 0.0);
    }

    #[test]
    fn bad_shapes_and_parts_are_errors() {
        assert!(Standardizer::fit(&[1.0, 2.0, 3.0], 2).is_err());
        assert!(Standardizer::fit(&[], 2).is_err());
        assert!(Standardizer::from_parts(&[0.0], &[0.0]).is_err());
        assert!(Standardizer::from_parts(&[0.0, 1.0], &[1.0]).is_err());
        assert!(Standardizer::from_parts(&[f32::NAN], &[1.0]).is_err());
    }

    proptest! {
        #[test]
        fn normalize_then_denormalize_is_the_identity(
            rows in proptest::collection::vec(-1e3f32..1e3, 2..40),
        ) {
            let dim = 2;
            let rows = &rows[..rows.len() / dim * dim];
            let s = Standardizer::fit(rows, dim).unwrap();
            let mut round_trip = rows.to_vec();
            s.normalize(&mut round_trip);
            s.denormalize(&mut round_trip);
            for (a, b) in round_trip.iter().zip(rows) {
                prop_assert!((a - b).abs() <= 1e-3 * (1.0 + b.abs()), "{a} vs {b}");
            }
            let back = Standardizer::from_parts(s.mean(), s.std()).unwrap();
            prop_assert_eq!(back, s);
        }
    }
}
