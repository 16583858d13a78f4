//! The diagonal Gaussian of continuous policies.

use super::HALF_LOG_2PI;
use drl_autograd::{Result, Scalar, Tape, Var};
use drl_nn::init::{standard_normal, Rng};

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
