//! gSDE, generalized state-dependent exploration (Raffin, Kober & Stulp
//! 2022, "Smooth Exploration for Robotic Reinforcement Learning"), as SB3's
//! `StateDependentNoiseDistribution` with `full_std = True`,
//! `learn_features = False` and no `expln`.
//!
//! The noise is a function of the state instead of a fresh draw per step:
//!
//!   a = μ(s) + θ_εᵀ z(s),   θ_ε ∈ ℝ^{H×D},  θ_ε,ij ~ N(0, σ_ij²),
//!
//! where z(s) ∈ ℝᴴ are the policy's last hidden features (detached: the
//! noise does not train them) and σ = exp(log σ) is a learned `[H, D]`
//! matrix. One θ_ε per env is drawn at the start of every rollout and again
//! every `sde_sample_freq` steps, so nearby states get nearby perturbations
//! and the exploration is smooth in time. For a given s the action is
//! Gaussian, independent across components, with
//!
//!   σ̂_j(s)² = Σ_i z_i(s)² σ_ij² (+ 10⁻⁶),
//!
//! so log π(a|s) and the entropy are those of a [`super::DiagGaussian`]
//! with the per-row log-std log σ̂ = ½·log(z² σ² + 10⁻⁶) from
//! [`gsde_log_std`]; the gradient reaches log σ through it. Drawing θ_ε
//! afresh every step gives that same Gaussian's independent samples.

use drl_autograd::{Result, Tape, Var};
use drl_nn::init::{standard_normal, Rng};

/// Added to σ̂² (SB3's `epsilon`), so a state whose features vanish keeps a
/// finite log-density.
const VARIANCE_FLOOR: f32 = 1e-6;

/// log σ̂ `[B, D]` = ½·log(z² σ² + 10⁻⁶) of features `z` `[B, H]` (taken
/// as constants) and the log-std matrix `log_std` `[H, D]`.
pub fn gsde_log_std(tape: &mut Tape<f32>, features: Var, log_std: Var) -> Result<Var> {
    let z = tape.detach(features)?;
    let z2 = tape.square(z)?;
    let std = tape.exp(log_std)?;
    let var = tape.square(std)?;
    let spread = tape.matmul(z2, var)?;
    let floored = tape.add_scalar(spread, VARIANCE_FLOOR)?;
    let log_var = tape.log(floored)?;
    tape.mul_scalar(log_var, 0.5)
}

/// The exploration matrices θ_ε of `envs` envs, each `[latent, dim]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExplorationNoise {
    latent: usize,
    dim: usize,
    matrices: Vec<f32>,
}

impl ExplorationNoise {
    /// Zero matrices (no noise until [`ExplorationNoise::resample`]) for
    /// `envs` envs, features of width `latent` and `dim` action components.
    pub fn new(envs: usize, latent: usize, dim: usize) -> ExplorationNoise {
        ExplorationNoise {
            latent,
            dim,
            matrices: vec![0.0; envs * latent * dim],
        }
    }

    /// Draws every env's θ_ε,ij ~ N(0, exp(log_std_ij)²); `log_std` is the
    /// `[latent, dim]` matrix, row-major.
    pub fn resample(&mut self, log_std: &[f32], rng: &mut Rng) {
        let block = self.latent * self.dim;
        for matrix in self.matrices.chunks_exact_mut(block) {
            for (theta, &ls) in matrix.iter_mut().zip(log_std) {
                *theta = (f64::from(ls.exp()) * standard_normal(rng)) as f32;
            }
        }
    }

    /// Adds θ_εᵀ z of its env to each row of `actions` (`[envs, dim]`),
    /// with `features` `[envs, latent]`.
    pub fn perturb(&self, features: &[f32], actions: &mut [f32]) {
        let block = self.latent * self.dim;
        let rows = features
            .chunks_exact(self.latent)
            .zip(actions.chunks_exact_mut(self.dim))
            .zip(self.matrices.chunks_exact(block));
        for ((z, action), theta) in rows {
            for (i, &zi) in z.iter().enumerate() {
                let row = &theta[i * self.dim..(i + 1) * self.dim];
                for (a, &t) in action.iter_mut().zip(row) {
                    *a += zi * t;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use drl_autograd::Tensor;

    /// With θ_ε drawn afresh for every sample, the perturbation of a fixed
    /// state has the per-component variance Σ_i z_i² σ_ij² that the
    /// log-density uses.
    #[test]
    fn the_noise_has_the_variance_the_density_assumes() {
        let (latent, dim) = (3, 2);
        let log_std = [0.0f32, -1.0, 0.5, 0.2, -0.3, 0.0];
        let z = [0.5f32, -1.0, 0.25];
        let mut noise = ExplorationNoise::new(1, latent, dim);
        let mut rng = drl_nn::init::rng(7);
        let n = 40_000;
        let mut sums = [0.0f64; 2];
        for _ in 0..n {
            noise.resample(&log_std, &mut rng);
            let mut a = [0.0f32; 2];
            noise.perturb(&z, &mut a);
            for j in 0..dim {
                sums[j] += f64::from(a[j]).powi(2);
            }
        }
        let mut tape = Tape::<f32>::inference();
        let f = tape.input(&Tensor::from_vec(&[1, latent], z.to_vec()).unwrap());
        let l = tape.input(&Tensor::from_vec(&[latent, dim], log_std.to_vec()).unwrap());
        let ls = gsde_log_std(&mut tape, f, l).unwrap();
        let expected = tape.value(ls).unwrap().data().to_vec();
        for j in 0..dim {
            let std = (sums[j] / n as f64).sqrt();
            let want = f64::from(expected[j].exp());
            assert!(
                (std - want).abs() < 0.02 * want,
                "component {j}: {std} vs {want}"
            );
        }
    }

    /// Held matrices make the perturbation a fixed linear map of the
    /// features: the same state gets the same noise, and the noise scales
    /// with the features.
    #[test]
    fn held_noise_is_a_linear_function_of_the_features() {
        let mut noise = ExplorationNoise::new(2, 2, 1);
        noise.resample(&[0.0, 0.0], &mut drl_nn::init::rng(1));
        let (mut a, mut b) = ([0.0f32; 2], [0.0f32; 2]);
        noise.perturb(&[1.0, 2.0, 1.0, 2.0], &mut a);
        noise.perturb(&[2.0, 4.0, 1.0, 2.0], &mut b);
        assert!((b[0] - 2.0 * a[0]).abs() < 1e-5);
        assert_eq!(a[1], b[1]);
        assert_ne!(a[0], a[1], "each env has its own matrix");
    }
}
