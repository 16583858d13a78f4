//! Action distributions of stochastic policies, differentiable on the tape.
//!
//! * [`Categorical`] over `A` actions from unnormalised logits `[B, A]`
//!   (`torch.distributions.Categorical(logits=...)`):
//!   log π(a|s) = log_softmax(logits)[a], H = −Σₐ π(a) log π(a).
//! * [`DiagGaussian`], a diagonal Normal with mean `[B, D]` and log-std
//!   either state-dependent (`[B, D]`, a network output) or
//!   state-independent (`[1, D]`, one parameter broadcast over the batch as
//!   CleanRL's `actor_logstd`):
//!   log π(x|s) = Σ_d −(x − μ)²/(2σ²) − log σ − ½ log 2π,
//!   H = Σ_d ½ + ½ log 2π + log σ.
//!
//! * [`gsde`]: a [`DiagGaussian`] whose σ̂(s) comes from the policy's
//!   features and a learned `[H, D]` matrix, with noise held over several
//!   steps (Raffin et al. 2022's state-dependent exploration).
//! * [`TanhGaussian`], SAC's squashed policy (Haarnoja et al. 2018,
//!   "Soft Actor-Critic", appendix C): u ~ N(μ, σ²) drawn by
//!   reparameterisation u = μ + σ·ε, the action a = s·tanh(u) + b (scale s
//!   and bias b map [−1, 1] onto the bounds; s = 1, b = 0 for an agent that
//!   acts in [−1, 1]), and, as CleanRL's `sac_continuous_action.py`,
//!   log π(a|s) = Σ_d [log N(u_d; μ_d, σ_d) − log(s_d·(1 − tanh²u_d) + 10⁻⁶)].
//!   [`TanhGaussian::sac_head`] bounds a raw network output into
//!   log σ ∈ [−5, 2] as CleanRL's actor does:
//!   log σ = −5 + ½·7·(tanh(raw) + 1).
//!
//! `log_prob` and `entropy` are recorded on the tape, so losses built from
//! them backpropagate into the network outputs (and the log-std parameter).
//! Sampling reads the recorded values and draws from a seeded generator; it
//! is not part of the graph (the policy-gradient estimators here need the
//! score function, not a reparameterised sample) — except for
//! [`TanhGaussian::rsample`], whose noise comes in as a tape input so the
//! sample stays differentiable in μ and σ.
//!
//! Both are generic over [`Scalar`]: `f32` in training, `f64` in the fixture
//! tests against PyTorch (`distributions.json`).
mod categorical;
mod gaussian;
pub mod gsde;
mod tanh_gaussian;

pub use categorical::Categorical;
pub use gaussian::DiagGaussian;
pub use gsde::{gsde_log_std, ExplorationNoise};
pub use tanh_gaussian::{sac_log_std, Squash, TanhGaussian, SAC_LOG_STD_MAX, SAC_LOG_STD_MIN};

/// ½·log(2π).
const HALF_LOG_2PI: f64 = 0.918_938_533_204_672_8;

/// Either distribution, as a policy head produces it.
#[derive(Clone, Copy, Debug)]
pub enum ActionDist {
    /// Discrete actions.
    Categorical(Categorical),
    /// K independent discrete components per row: a categorical over the
    /// `[B·K]` (row, component) pairs, row-major; a row's log-probability
    /// and entropy are the sums over its K.
    MultiCategorical(Categorical, usize),
    /// Continuous actions.
    Gaussian(DiagGaussian),
}

#[cfg(test)]
mod tests {
    use super::*;
    use drl_autograd::Tape;
    use drl_autograd::Tensor;

    #[test]
    fn categorical_sampling_follows_the_probabilities() {
        let mut tape = Tape::<f64>::inference();
        let logits = tape.input(&Tensor::from_vec(&[1, 3], vec![0.0, 1.0, 2.0]).unwrap());
        let dist = Categorical::new(&mut tape, logits).unwrap();
        let mut rng = drl_nn::init::rng(3);
        let mut counts = [0usize; 3];
        let mut out = Vec::new();
        for _ in 0..20_000 {
            dist.sample(&tape, &mut rng, &mut out).unwrap();
            counts[out[0]] += 1;
        }
        let z: f64 = [0.0f64, 1.0, 2.0].iter().map(|v| v.exp()).sum();
        for (a, &c) in counts.iter().enumerate() {
            let p = (a as f64).exp() / z;
            assert!((c as f64 / 20_000.0 - p).abs() < 0.015, "action {a}");
        }
    }

    #[test]
    fn gaussian_samples_have_the_mean_and_std() {
        let mut tape = Tape::<f64>::inference();
        let mean = tape.input(&Tensor::from_vec(&[1, 2], vec![1.0, -2.0]).unwrap());
        let log_std = tape.input(&Tensor::from_vec(&[1, 2], vec![0.0, (0.5f64).ln()]).unwrap());
        let dist = DiagGaussian::new(&mut tape, mean, log_std).unwrap();
        let mut rng = drl_nn::init::rng(4);
        let mut out = Vec::new();
        let (mut s, mut s2) = ([0.0; 2], [0.0; 2]);
        let n = 20_000;
        for _ in 0..n {
            dist.sample(&tape, &mut rng, &mut out).unwrap();
            for d in 0..2 {
                s[d] += f64::from(out[d]);
                s2[d] += f64::from(out[d]).powi(2);
            }
        }
        for (d, (m, sd)) in [(1.0, 1.0), (-2.0, 0.5)].iter().enumerate() {
            let mean = s[d] / n as f64;
            let var = s2[d] / n as f64 - mean * mean;
            assert!((mean - m).abs() < 0.03, "mean {d}");
            assert!(
                (var.sqrt() - sd).abs() < 0.03,
                "std {d}: {} vs {sd}",
                var.sqrt()
            );
        }
    }

    /// The squashed density integrates to one over (−1, 1): the tanh
    /// correction is the change of variables (up to its 1e-6 guard).
    #[test]
    fn tanh_gaussian_density_integrates_to_one() {
        let n = 20_000;
        let ys: Vec<f64> = (0..n)
            .map(|i| -1.0 + (i as f64 + 0.5) * 2.0 / n as f64)
            .collect();
        let us: Vec<f64> = ys.iter().map(|y| y.atanh()).collect();
        let mut tape = Tape::<f64>::inference();
        let mean = tape.input(&Tensor::full(&[n, 1], 0.3).unwrap());
        let log_std = tape.input(&Tensor::full(&[n, 1], (0.8f64).ln()).unwrap());
        let dist = TanhGaussian::new(&mut tape, mean, log_std).unwrap();
        let u = tape.input(&Tensor::from_vec(&[n, 1], us).unwrap());
        let lp = dist.log_prob(&mut tape, u, None).unwrap();
        let mass: f64 = tape
            .value(lp)
            .unwrap()
            .data()
            .iter()
            .map(|l| l.exp())
            .sum::<f64>()
            * 2.0
            / n as f64;
        assert!((mass - 1.0).abs() < 2e-3, "{mass}");
    }

    #[test]
    fn sac_log_std_spans_its_bounds() {
        assert!((sac_log_std(-50.0) - SAC_LOG_STD_MIN).abs() < 1e-12);
        assert!((sac_log_std(50.0) - SAC_LOG_STD_MAX).abs() < 1e-12);
        assert!((sac_log_std(0.0) + 1.5).abs() < 1e-12);
    }

    #[test]
    fn bad_shapes_are_errors() {
        let mut tape = Tape::<f64>::inference();
        let v = tape.input(&Tensor::zeros(&[3]).unwrap());
        assert!(Categorical::new(&mut tape, v).is_err());
        let m = tape.input(&Tensor::zeros(&[2, 3]).unwrap());
        let l = tape.input(&Tensor::zeros(&[2, 2]).unwrap());
        assert!(DiagGaussian::new(&mut tape, m, l).is_err());
    }
}
