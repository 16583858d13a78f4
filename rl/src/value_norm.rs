//! Value normalisation (MAPPO's `ValueNorm`, Yu et al. 2022, after van
//! Hasselt et al. 2016's PopArt without the output rescaling): the critic
//! learns returns in standard units, `(R − μ)/σ`, where μ and σ² are
//! debiased exponential running moments of every return seen,
//!
//! ```text
//! m ← β·m + (1 − β)·mean R,   q ← β·q + (1 − β)·mean R²,   d ← β·d + (1 − β)
//! μ = m / max(d, ε),          σ² = max(q / max(d, ε) − μ², 10⁻²)
//! ```
//!
//! with β = 0.99999 and ε = 10⁻⁵, as MAPPO's code. Its outputs are turned
//! back into returns, `V = σ·v + μ`, wherever they meet rewards (GAE, the
//! bootstrap of truncated episodes).

/// MAPPO's running return statistics (see the module doc).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ValueNorm {
    mean: f64,
    mean_sq: f64,
    debias: f64,
}

/// The moments' decay β.
const BETA: f64 = 0.99999;
/// The debiasing floor ε.
const EPSILON: f64 = 1e-5;
/// The variance floor.
const MIN_VAR: f64 = 1e-2;

impl Default for ValueNorm {
    fn default() -> Self {
        ValueNorm::new()
    }
}

impl ValueNorm {
    /// No returns seen: μ = 0, σ = 0.1 (the variance floor).
    pub fn new() -> ValueNorm {
        ValueNorm {
            mean: 0.0,
            mean_sq: 0.0,
            debias: 0.0,
        }
    }

    /// Folds a batch of returns into the moments.
    pub fn update(&mut self, returns: &[f32]) {
        if returns.is_empty() {
            return;
        }
        let n = returns.len() as f64;
        let mean = returns.iter().map(|&r| f64::from(r)).sum::<f64>() / n;
        let mean_sq = returns.iter().map(|&r| f64::from(r).powi(2)).sum::<f64>() / n;
        self.mean = BETA * self.mean + (1.0 - BETA) * mean;
        self.mean_sq = BETA * self.mean_sq + (1.0 - BETA) * mean_sq;
        self.debias = BETA * self.debias + (1.0 - BETA);
    }

    /// (μ, σ) of the returns seen.
    pub fn stats(&self) -> (f64, f64) {
        let d = self.debias.max(EPSILON);
        let mean = self.mean / d;
        let var = (self.mean_sq / d - mean * mean).max(MIN_VAR);
        (mean, var.sqrt())
    }

    /// Returns into the critic's units, in place: (R − μ)/σ.
    pub fn normalize(&self, values: &mut [f32]) {
        let (mean, std) = self.stats();
        for v in values {
            *v = ((f64::from(*v) - mean) / std) as f32;
        }
    }

    /// The critic's outputs into returns, in place: σ·v + μ.
    pub fn denormalize(&self, values: &mut [f32]) {
        let (mean, std) = self.stats();
        for v in values {
            *v = (f64::from(*v) * std + mean) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_are_the_debiased_moments() {
        let mut norm = ValueNorm::new();
        assert_eq!(norm.stats(), (0.0, 0.1));
        norm.update(&[-20.0, -30.0]);
        // One batch: the debiased moments are the batch's own.
        let (mean, std) = norm.stats();
        assert!((mean + 25.0).abs() < 1e-6, "{mean}");
        assert!((std - 5.0).abs() < 1e-4, "{std}");
        let mut v = [-20.0f32, -25.0];
        norm.normalize(&mut v);
        assert!((v[0] - 1.0).abs() < 1e-4 && v[1].abs() < 1e-4, "{v:?}");
        norm.denormalize(&mut v);
        assert!((v[0] + 20.0).abs() < 1e-3 && (v[1] + 25.0).abs() < 1e-3);
        // A second batch weighs as much as the first (β ≈ 1).
        norm.update(&[0.0, 0.0]);
        assert!((norm.stats().0 + 12.5).abs() < 1e-3);
    }
}
