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
//! `log_prob` and `entropy` are recorded on the tape, so losses built from
//! them backpropagate into the network outputs (and the log-std parameter).
//! Sampling reads the recorded values and draws from a seeded generator; it
//! is not part of the graph (the policy-gradient estimators here need the
//! score function, not a reparameterised sample).
//!
//! Both are generic over [`Scalar`]: `f32` in training, `f64` in the fixture
//! tests against PyTorch (`distributions.json`).

use drl_autograd::{Result, Scalar, Tape, Var};
use drl_nn::init::{standard_normal, uniform01, Rng};

/// ½·log(2π).
const HALF_LOG_2PI: f64 = 0.918_938_533_204_672_8;

/// A categorical distribution per row of a logits matrix `[B, A]`.
#[derive(Clone, Copy, Debug)]
pub struct Categorical {
    /// The normalised log-probabilities, `log_softmax(logits)`, `[B, A]`.
    pub log_probs: Var,
    batch: usize,
    actions: usize,
}

impl Categorical {
    /// The distribution with these logits (`[B, A]`), normalised on the tape.
    pub fn new<S: Scalar>(tape: &mut Tape<S>, logits: Var) -> Result<Categorical> {
        let shape = tape.shape(logits)?;
        let dims = shape.dims();
        if dims.len() != 2 || dims[1] == 0 {
            return Err(drl_autograd::Error::InvalidArgument {
                op: "Categorical::new",
                message: format!("logits must be [B, A] with A ≥ 1, got {shape}"),
            });
        }
        let (batch, actions) = (dims[0], dims[1]);
        let log_probs = tape.log_softmax(logits, -1)?;
        Ok(Categorical {
            log_probs,
            batch,
            actions,
        })
    }

    /// The batch size B.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The number of actions A.
    pub fn num_actions(&self) -> usize {
        self.actions
    }

    /// log π(aᵦ) for one action per row, `[B]`.
    pub fn log_prob<S: Scalar>(&self, tape: &mut Tape<S>, actions: &[usize]) -> Result<Var> {
        let picked = tape.gather(self.log_probs, 1, actions)?;
        tape.reshape(picked, &[-1])
    }

    /// The entropy of each row, −Σₐ π(a) log π(a), `[B]`.
    pub fn entropy<S: Scalar>(&self, tape: &mut Tape<S>) -> Result<Var> {
        let p = tape.exp(self.log_probs)?;
        let plogp = tape.mul(p, self.log_probs)?;
        let sum = tape.sum(plogp, Some(1), false)?;
        tape.neg(sum)
    }

    /// The probabilities π(a) of each row, `[B, A]` (on the tape).
    pub fn probs<S: Scalar>(&self, tape: &mut Tape<S>) -> Result<Var> {
        tape.exp(self.log_probs)
    }

    /// Draws one action per row into `out` (by inverting the CDF of the
    /// recorded probabilities with one uniform draw per row).
    pub fn sample<S: Scalar>(
        &self,
        tape: &Tape<S>,
        rng: &mut Rng,
        out: &mut Vec<usize>,
    ) -> Result<()> {
        let lp = tape.value(self.log_probs)?.data();
        out.clear();
        for row in lp.chunks_exact(self.actions) {
            let u = uniform01(rng);
            let mut acc = 0.0;
            let mut chosen = self.actions - 1;
            for (a, &l) in row.iter().enumerate() {
                acc += l.to_f64().exp();
                if u < acc {
                    chosen = a;
                    break;
                }
            }
            out.push(chosen);
        }
        Ok(())
    }

    /// The most probable action of each row into `out` (the greedy action).
    pub fn mode<S: Scalar>(&self, tape: &Tape<S>, out: &mut Vec<usize>) -> Result<()> {
        tape.argmax_into(self.log_probs, 1, out)
    }
}

/// A diagonal Gaussian per row: mean `[B, D]`, log-std `[B, D]` or `[1, D]`.
#[derive(Clone, Copy, Debug)]
pub struct DiagGaussian {
    /// The mean μ, `[B, D]`.
    pub mean: Var,
    /// The log standard deviation, `[B, D]` or `[1, D]`.
    pub log_std: Var,
    /// σ = exp(log_std), in log_std's shape.
    pub std: Var,
    batch: usize,
    dim: usize,
}

impl DiagGaussian {
    /// The distribution with this mean (`[B, D]`) and log-std (`[B, D]`, or
    /// `[1, D]` shared by every row).
    pub fn new<S: Scalar>(tape: &mut Tape<S>, mean: Var, log_std: Var) -> Result<DiagGaussian> {
        let ms = tape.shape(mean)?;
        let ls = tape.shape(log_std)?;
        let (m, l) = (ms.dims(), ls.dims());
        let ok = m.len() == 2 && l.len() == 2 && l[1] == m[1] && (l[0] == m[0] || l[0] == 1);
        if !ok {
            return Err(drl_autograd::Error::InvalidArgument {
                op: "DiagGaussian::new",
                message: format!(
                    "mean must be [B, D] and log_std [B, D] or [1, D]; got {ms} and {ls}"
                ),
            });
        }
        let (batch, dim) = (m[0], m[1]);
        let std = tape.exp(log_std)?;
        Ok(DiagGaussian {
            mean,
            log_std,
            std,
            batch,
            dim,
        })
    }

    /// The batch size B.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The action dimension D.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// log π(xᵦ) summed over the D components, `[B]`; `x` is `[B, D]`.
    pub fn log_prob<S: Scalar>(&self, tape: &mut Tape<S>, x: Var) -> Result<Var> {
        let diff = tape.sub(x, self.mean)?;
        let z = tape.div(diff, self.std)?;
        let z2 = tape.square(z)?;
        let half = tape.mul_scalar(z2, S::from_f64(-0.5))?;
        let t = tape.sub(half, self.log_std)?;
        let s = tape.sum(t, Some(1), false)?;
        tape.add_scalar(s, S::from_f64(-HALF_LOG_2PI * self.dim as f64))
    }

    /// The entropy of each row, Σ_d ½ + ½ log 2π + log σ, `[B]`.
    pub fn entropy<S: Scalar>(&self, tape: &mut Tape<S>) -> Result<Var> {
        // Broadcast a shared [1, D] log-std over the batch with a constant
        // zero [B, D] (the mean, detached, times 0).
        let log_std = if tape.shape(self.log_std)?.dims()[0] == self.batch {
            self.log_std
        } else {
            let m = tape.detach(self.mean)?;
            let zeros = tape.mul_scalar(m, S::ZERO)?;
            tape.add(zeros, self.log_std)?
        };
        let s = tape.sum(log_std, Some(1), false)?;
        tape.add_scalar(s, S::from_f64((0.5 + HALF_LOG_2PI) * self.dim as f64))
    }

    /// Draws x = μ + σ·ε, ε ~ N(0, I), into `out` (`[B, D]` row-major).
    pub fn sample<S: Scalar>(
        &self,
        tape: &Tape<S>,
        rng: &mut Rng,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let mean = tape.value(self.mean)?.data();
        let std = tape.value(self.std)?.data();
        let shared = std.len() != mean.len();
        out.clear();
        for (i, &m) in mean.iter().enumerate() {
            let s = if shared { std[i % self.dim] } else { std[i] };
            out.push((m.to_f64() + s.to_f64() * standard_normal(rng)) as f32);
        }
        Ok(())
    }

    /// The mean as the greedy action, into `out` (`[B, D]` row-major).
    pub fn mode<S: Scalar>(&self, tape: &Tape<S>, out: &mut Vec<f32>) -> Result<()> {
        out.clear();
        out.extend(
            tape.value(self.mean)?
                .data()
                .iter()
                .map(|m| m.to_f64() as f32),
        );
        Ok(())
    }
}

/// Either distribution, as a policy head produces it.
#[derive(Clone, Copy, Debug)]
pub enum ActionDist {
    /// Discrete actions.
    Categorical(Categorical),
    /// Continuous actions.
    Gaussian(DiagGaussian),
}

#[cfg(test)]
mod tests {
    use super::*;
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
