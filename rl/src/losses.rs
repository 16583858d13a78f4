//! The losses of the agents, each recorded on the tape from the values it
//! needs, so a test can check it against PyTorch without an agent.
//!
//! * [`ppo_loss`]: PPO's clipped surrogate, clipped value loss and entropy
//!   bonus (the equations are in [`crate::ppo`]'s module doc).
//! * [`td_loss`]: DQN's regression of Q(s, a) on its targets, Huber or
//!   squared, weighted per sample under prioritized replay ([`huber_terms`]).
//! * [`bounded_log_variance`] and [`gaussian_nll`]: the probabilistic
//!   dynamics model's soft-bounded log-variance and its negative
//!   log-likelihood ([`crate::model_based`]).

use crate::error::Result;
use crate::returns::normalize;
use drl_autograd::{Scalar, Tape, Tensor, Var};

/// The coefficients and switches of [`ppo_loss`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpoLossConfig {
    /// Surrogate (and value) clipping ε.
    pub clip_coef: f64,
    /// Entropy coefficient.
    pub ent_coef: f64,
    /// Value loss coefficient.
    pub vf_coef: f64,
    /// Normalise the advantages (unbiased std + 1e-8).
    pub norm_adv: bool,
    /// Clip the value loss.
    pub clip_vloss: bool,
}

/// The constants of one PPO minibatch (each of length M).
#[derive(Debug, Clone, Copy)]
pub struct PpoBatch<'a, S> {
    /// log π_old(a|s).
    pub old_log_probs: &'a [S],
    /// Raw advantages Â (normalised by [`ppo_loss`] when asked).
    pub advantages: &'a [S],
    /// V_old(s).
    pub old_values: &'a [S],
    /// The returns R.
    pub returns: &'a [S],
}

/// The recorded PPO loss and its diagnostics.
#[derive(Debug, Clone, Copy)]
pub struct PpoLoss {
    /// L = L_pg − c_ent·L_ent + c_v·L_v (0-d).
    pub loss: Var,
    /// The clipped surrogate L_pg.
    pub pg_loss: Var,
    /// The value loss L_v (with its ½).
    pub v_loss: Var,
    /// The mean entropy.
    pub entropy_loss: Var,
    /// mean(−log ρ).
    pub old_approx_kl: f64,
    /// mean((ρ − 1) − log ρ).
    pub approx_kl: f64,
    /// The fraction of |ρ − 1| > ε.
    pub clipfrac: f64,
}

/// Records CleanRL's PPO minibatch loss (see the module doc) from the new
/// log-probabilities, values and entropies (`[M]` vars) and the batch's
/// constants. `scratch` holds the advantages used.
pub fn ppo_loss<S: Scalar>(
    tape: &mut Tape<S>,
    new_log_probs: Var,
    new_values: Var,
    entropy: Var,
    batch: &PpoBatch<'_, S>,
    config: &PpoLossConfig,
    scratch: &mut Vec<S>,
) -> Result<PpoLoss> {
    let m = batch.advantages.len();
    scratch.clear();
    scratch.extend_from_slice(batch.advantages);
    if config.norm_adv {
        normalize(scratch);
    }
    let eps = S::from_f64(config.clip_coef);
    let old_lp = tape.leaf(&[m], batch.old_log_probs, false)?;
    let adv = tape.leaf(&[m], scratch, false)?;
    let log_ratio = tape.sub(new_log_probs, old_lp)?;
    let ratio = tape.exp(log_ratio)?;
    // Diagnostics from the values.
    let (mut old_kl, mut kl, mut clipped) = (0.0, 0.0, 0usize);
    {
        let lr = tape.value(log_ratio)?.data();
        let r = tape.value(ratio)?.data();
        for (&l, &r) in lr.iter().zip(r) {
            let (l, r) = (l.to_f64(), r.to_f64());
            old_kl -= l;
            kl += (r - 1.0) - l;
            clipped += usize::from((r - 1.0).abs() > config.clip_coef);
        }
    }
    let mf = m.max(1) as f64;
    // Clipped surrogate.
    let neg_adv = tape.neg(adv)?;
    let pg1 = tape.mul(neg_adv, ratio)?;
    let clipped_ratio = tape.clamp(ratio, Some(S::ONE - eps), Some(S::ONE + eps))?;
    let pg2 = tape.mul(neg_adv, clipped_ratio)?;
    let pg_max = tape.maximum(pg1, pg2)?;
    let pg_loss = tape.mean_all(pg_max)?;
    // Value loss.
    let returns = tape.leaf(&[m], batch.returns, false)?;
    let diff = tape.sub(new_values, returns)?;
    let unclipped = tape.square(diff)?;
    let per_sample = if config.clip_vloss {
        let old_v = tape.leaf(&[m], batch.old_values, false)?;
        let dv = tape.sub(new_values, old_v)?;
        let dv = tape.clamp(dv, Some(-eps), Some(eps))?;
        let v_clipped = tape.add(old_v, dv)?;
        let dc = tape.sub(v_clipped, returns)?;
        let sq = tape.square(dc)?;
        tape.maximum(unclipped, sq)?
    } else {
        unclipped
    };
    let v_mean = tape.mean_all(per_sample)?;
    let v_loss = tape.mul_scalar(v_mean, S::from_f64(0.5))?;
    let entropy_loss = tape.mean_all(entropy)?;
    let ent_term = tape.mul_scalar(entropy_loss, S::from_f64(config.ent_coef))?;
    let v_term = tape.mul_scalar(v_loss, S::from_f64(config.vf_coef))?;
    let loss = tape.sub(pg_loss, ent_term)?;
    let loss = tape.add(loss, v_term)?;
    Ok(PpoLoss {
        loss,
        pg_loss,
        v_loss,
        entropy_loss,
        old_approx_kl: old_kl / mf,
        approx_kl: kl / mf,
        clipfrac: clipped as f64 / mf,
    })
}

/// The Huber terms of δ (δ = 1) per element, from differentiable ops:
/// with m = min(|δ|, 1), h = m²/2 + (|δ| − m), which is δ²/2 inside and
/// |δ| − 1/2 outside.
pub fn huber_terms(tape: &mut Tape<f32>, delta: Var) -> drl_autograd::Result<Var> {
    let abs = tape.abs(delta)?;
    let m = tape.clamp(abs, None, Some(1.0))?;
    let quadratic = tape.square(m)?;
    let quadratic = tape.mul_scalar(quadratic, 0.5)?;
    let linear = tape.sub(abs, m)?;
    tape.add(quadratic, linear)
}

crate::config::config_enum! {
    /// The regression loss on the TD error δ.
    pub enum Loss {
        /// Smooth L1 with threshold 1 (SB3).
        Huber = "huber",
        /// δ² (CleanRL).
        Mse = "mse",
    }
}

/// mean ℓ(δ) of δ = Q(s, a) − y (`q_taken`, `y`: `[B, 1]`), each term
/// weighted by the importance weights `weights` `[B, 1]` when given
/// (prioritized replay). ℓ is the Huber term (δ = 1; its derivative is
/// δ inside and sign(δ) outside) or δ²/2·2 = δ² (derivative 2δ).
pub fn td_loss(
    tape: &mut Tape<f32>,
    q_taken: Var,
    y: Var,
    loss: Loss,
    weights: Option<&Tensor<f32>>,
) -> Result<Var> {
    Ok(match (loss, weights) {
        (Loss::Huber, None) => tape.smooth_l1_loss(q_taken, y, 1.0)?,
        (Loss::Mse, None) => tape.mse_loss(q_taken, y)?,
        (loss, Some(w)) => {
            let w = tape.input(w);
            let delta = tape.sub(q_taken, y)?;
            let per_sample = match loss {
                Loss::Huber => huber_terms(tape, delta)?,
                Loss::Mse => tape.square(delta)?,
            };
            let weighted = tape.mul(per_sample, w)?;
            tape.mean_all(weighted)?
        }
    })
}

/// The soft bounds of a probabilistic model's log-variance (Chua et al.
/// 2018, appendix A.1): from the network's raw output r and the learned
/// bounds `max_logvar` and `min_logvar` (`[1, T]`, broadcast over rows),
///
/// lv = max − softplus(max − r), then lv ← min + softplus(lv − min),
///
/// smooth, within (min, max) and ≈ r between them. Its derivative is
/// ∂lv/∂r = σ(max − r)·σ(lv₁ − min) (σ the logistic function, lv₁ the
/// first line's value), and the bounds get the rest of the chain rule.
pub fn bounded_log_variance<S: Scalar>(
    tape: &mut Tape<S>,
    raw: Var,
    max_logvar: Var,
    min_logvar: Var,
) -> drl_autograd::Result<Var> {
    let below_max = tape.sub(max_logvar, raw)?;
    let below_max = tape.softplus(below_max, S::ONE, S::from_f64(20.0))?;
    let upper = tape.sub(max_logvar, below_max)?;
    let above_min = tape.sub(upper, min_logvar)?;
    let above_min = tape.softplus(above_min, S::ONE, S::from_f64(20.0))?;
    tape.add(min_logvar, above_min)
}

/// [`bounded_log_variance`] of one value, in f64, for inference. Planning
/// reads millions of them, and a raw output far below the lower bound
/// (common for a target the model fits well) sends libm's `exp` and
/// `log1p` into their underflow paths, a hundred times slower; so below
/// −40, where softplus(x) < 10⁻¹⁷ no longer moves the sum, it is 0.
pub fn bounded_log_variance_of(raw: f32, max_logvar: f32, min_logvar: f32) -> f64 {
    let softplus = |x: f64| {
        if x > 20.0 {
            x
        } else if x < -40.0 {
            0.0
        } else {
            x.exp().ln_1p()
        }
    };
    let (max, min) = (f64::from(max_logvar), f64::from(min_logvar));
    let upper = max - softplus(max - f64::from(raw));
    min + softplus(upper - min)
}

/// The Gaussian negative log-likelihood of targets y under N(μ, e^lv),
/// without its constant and factor ½, averaged over rows and dims (mbrl-lib's
/// `gaussian_nll` as its ensemble averages it):
///
/// L = mean (μ − y)²·e^(−lv) + lv,
///
/// with ∂L/∂μ = 2(μ − y)e^(−lv)/n and ∂L/∂lv = (1 − (μ − y)²e^(−lv))/n.
pub fn gaussian_nll<S: Scalar>(
    tape: &mut Tape<S>,
    mean: Var,
    log_var: Var,
    target: Var,
) -> drl_autograd::Result<Var> {
    let error = tape.sub(mean, target)?;
    let squared = tape.square(error)?;
    let neg_log_var = tape.neg(log_var)?;
    let precision = tape.exp(neg_log_var)?;
    let weighted = tape.mul(squared, precision)?;
    let terms = tape.add(weighted, log_var)?;
    tape.mean_all(terms)
}
