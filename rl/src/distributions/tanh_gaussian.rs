//! SAC's tanh-squashed Gaussian.

use super::DiagGaussian;
use drl_autograd::{Result, Scalar, Tape, Var};

/// The smallest log σ of [`TanhGaussian::sac_head`] (CleanRL's `LOG_STD_MIN`).
pub const SAC_LOG_STD_MIN: f64 = -5.0;
/// The largest log σ of [`TanhGaussian::sac_head`] (CleanRL's `LOG_STD_MAX`).
pub const SAC_LOG_STD_MAX: f64 = 2.0;
/// Added inside the log of the tanh correction (CleanRL's and SB3's 1e-6).
const TANH_EPS: f64 = 1e-6;

/// log σ from a raw head output, as [`TanhGaussian::sac_head`] records it:
/// −5 + ½·7·(tanh(raw) + 1), for acting without a tape.
pub fn sac_log_std(raw: f64) -> f64 {
    SAC_LOG_STD_MIN + 0.5 * (SAC_LOG_STD_MAX - SAC_LOG_STD_MIN) * (raw.tanh() + 1.0)
}

/// An affine map from tanh's [−1, 1] onto action bounds: a = scale·y + bias,
/// per component (`[D]` each).
#[derive(Clone, Copy, Debug)]
pub struct Squash<'a, S> {
    /// (high − low)/2 per component.
    pub scale: &'a [S],
    /// (high + low)/2 per component.
    pub bias: &'a [S],
}

/// A tanh-squashed diagonal Gaussian per row: the pre-squash Normal has mean
/// `[B, D]` and log-std `[B, D]` (see the module doc for the log-density).
#[derive(Clone, Copy, Debug)]
pub struct TanhGaussian {
    /// The Normal of the pre-squash variable u.
    pub normal: DiagGaussian,
}

impl TanhGaussian {
    /// The distribution with this pre-squash mean and log-std (`[B, D]`).
    pub fn new<S: Scalar>(tape: &mut Tape<S>, mean: Var, log_std: Var) -> Result<TanhGaussian> {
        Ok(TanhGaussian {
            normal: DiagGaussian::new(tape, mean, log_std)?,
        })
    }

    /// CleanRL's SAC actor head: the log-std squashed from a raw output into
    /// [−5, 2], log σ = −5 + ½·7·(tanh(raw) + 1) (see [`sac_log_std`]).
    pub fn sac_head<S: Scalar>(
        tape: &mut Tape<S>,
        mean: Var,
        log_std_raw: Var,
    ) -> Result<TanhGaussian> {
        let t = tape.tanh(log_std_raw)?;
        let half_range = 0.5 * (SAC_LOG_STD_MAX - SAC_LOG_STD_MIN);
        let log_std = tape.affine(
            t,
            S::from_f64(half_range),
            S::from_f64(SAC_LOG_STD_MIN + half_range),
        )?;
        Self::new(tape, mean, log_std)
    }

    /// The batch size B.
    pub fn batch(&self) -> usize {
        self.normal.batch()
    }

    /// The action dimension D.
    pub fn dim(&self) -> usize {
        self.normal.dim()
    }

    /// The reparameterised pre-squash sample u = μ + σ·ε for standard-normal
    /// noise `eps` (`[B, D]`, a tape input), differentiable in μ and σ.
    pub fn rsample<S: Scalar>(&self, tape: &mut Tape<S>, eps: Var) -> Result<Var> {
        let scaled = tape.mul(self.normal.std, eps)?;
        tape.add(self.normal.mean, scaled)
    }

    /// The action s·tanh(u) + b of a pre-squash value u (`[B, D]`); without
    /// `squash`, tanh(u) itself.
    pub fn action<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        u: Var,
        squash: Option<Squash<'_, S>>,
    ) -> Result<Var> {
        let y = tape.tanh(u)?;
        match squash {
            None => Ok(y),
            Some(sq) => {
                let (scale, bias) = self.squash_leaves(tape, sq)?;
                let scaled = tape.mul(y, scale)?;
                tape.add(scaled, bias)
            }
        }
    }

    /// The greedy action s·tanh(μ) + b (`[B, D]`).
    pub fn mode<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        squash: Option<Squash<'_, S>>,
    ) -> Result<Var> {
        self.action(tape, self.normal.mean, squash)
    }

    /// log π(a|s) of the action squashed from u (`[B, D]`), summed over the
    /// D components, `[B]`: the Normal's log-density of u minus
    /// Σ_d log(s_d·(1 − tanh²u_d) + 10⁻⁶) (s = 1 without `squash`).
    pub fn log_prob<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        u: Var,
        squash: Option<Squash<'_, S>>,
    ) -> Result<Var> {
        let normal = self.normal.log_prob(tape, u)?;
        let y = tape.tanh(u)?;
        let y2 = tape.square(y)?;
        let mut jac = tape.rsub_scalar(y2, S::ONE)?;
        if let Some(sq) = squash {
            let (scale, _) = self.squash_leaves(tape, sq)?;
            jac = tape.mul(jac, scale)?;
        }
        let jac = tape.add_scalar(jac, S::from_f64(TANH_EPS))?;
        let log_jac = tape.log(jac)?;
        let correction = tape.sum(log_jac, Some(1), false)?;
        tape.sub(normal, correction)
    }

    fn squash_leaves<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        sq: Squash<'_, S>,
    ) -> Result<(Var, Var)> {
        let d = self.dim();
        if sq.scale.len() != d || sq.bias.len() != d {
            return Err(drl_autograd::Error::InvalidArgument {
                op: "TanhGaussian::squash",
                message: format!(
                    "scale and bias need {d} components, got {} and {}",
                    sq.scale.len(),
                    sq.bias.len()
                ),
            });
        }
        let scale = tape.leaf(&[1, d], sq.scale, false)?;
        let bias = tape.leaf(&[1, d], sq.bias, false)?;
        Ok((scale, bias))
    }
}
