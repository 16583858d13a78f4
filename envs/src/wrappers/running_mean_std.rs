//! Running mean and variance, as Gymnasium's `wrappers.utils.RunningMeanStd`.
//!
//! Chan et al.'s parallel update with a batch of one sample `x` (batch mean
//! `x`, batch variance 0, batch count 1):
//!
//! ```text
//! δ = x − mean;  n' = n + 1
//! mean' = mean + δ·1/n'
//! var'  = (var·n + 0·1 + δ²·n·1/n') / n'
//! ```
//!
//! starting from mean 0, variance 1 and count `1e-4`. The arrays have the
//! dtype Gymnasium gives them (float32 for observations, float64 for
//! returns) while the count stays a Python float, so `T` is `f32` or `f64`
//! and each operation rounds as numpy's does.

use std::ops::{Add, Div, Mul, Sub};

/// The element type of a [`RunningMeanStd`]: `f32` or `f64`.
pub trait StatFloat:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// The value `x` rounded to `Self` (how numpy mixes a Python float in).
    fn from_f64(x: f64) -> Self;
}

impl StatFloat for f32 {
    fn from_f64(x: f64) -> f32 {
        x as f32
    }
}

impl StatFloat for f64 {
    fn from_f64(x: f64) -> f64 {
        x
    }
}

/// Per-component running mean and variance of a stream of vectors.
#[derive(Debug, Clone, PartialEq)]
pub struct RunningMeanStd<T> {
    mean: Vec<T>,
    var: Vec<T>,
    count: f64,
}

impl<T: StatFloat> RunningMeanStd<T> {
    /// Mean 0, variance 1, count `1e-4`, for vectors of `dim` components.
    pub fn new(dim: usize) -> RunningMeanStd<T> {
        RunningMeanStd {
            mean: vec![T::from_f64(0.0); dim],
            var: vec![T::from_f64(1.0); dim],
            count: 1e-4,
        }
    }

    /// Statistics as restored from a snapshot; the lengths are the
    /// caller's to check.
    pub(crate) fn from_parts(mean: Vec<T>, var: Vec<T>, count: f64) -> RunningMeanStd<T> {
        debug_assert_eq!(mean.len(), var.len());
        RunningMeanStd { mean, var, count }
    }

    /// Adds one sample.
    pub fn update(&mut self, sample: &[T]) {
        let count = T::from_f64(self.count);
        let total = self.count + 1.0;
        let total_t = T::from_f64(total);
        let one = T::from_f64(1.0);
        let zero = T::from_f64(0.0);
        for ((mean, var), &x) in self.mean.iter_mut().zip(&mut self.var).zip(sample) {
            let delta = x - *mean;
            *mean = *mean + delta * one / total_t;
            let m2 = *var * count + zero * one + delta * delta * count * one / total_t;
            *var = m2 / total_t;
        }
        self.count = total;
    }

    /// The running means.
    pub fn mean(&self) -> &[T] {
        &self.mean
    }

    /// The running (population) variances.
    pub fn var(&self) -> &[T] {
        &self.var
    }

    /// The number of samples seen plus the initial `1e-4`.
    pub fn count(&self) -> f64 {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approaches_the_sample_mean_and_population_variance() {
        let mut stats = RunningMeanStd::<f64>::new(1);
        for x in [1.0, 2.0, 3.0, 4.0] {
            stats.update(&[x]);
        }
        assert!((stats.mean()[0] - 2.5).abs() < 1e-3);
        assert!((stats.var()[0] - 1.25).abs() < 1e-3);
        assert!((stats.count() - 4.0001).abs() < 1e-12);
    }
}
