//! Optimizers with PyTorch's exact update rules and defaults, and gradient
//! clipping.
//!
//! Every optimizer reads the gradients accumulated in a
//! [`ParamStore`] and updates its values in place, following the
//! single-tensor (`foreach=False`) code path of `torch.optim` operation by
//! operation, so that trajectories agree with PyTorch's to rounding. State
//! buffers are allocated at the first step and reused afterwards: a step
//! allocates nothing after the first.
//!
//! | optimizer | PyTorch |
//! |---|---|
//! | [`Sgd`] | `torch.optim.SGD(lr, momentum=0, dampening=0, weight_decay=0, nesterov=False)` |
//! | [`Adam`] | `torch.optim.Adam(lr=1e-3, betas=(0.9, 0.999), eps=1e-8, weight_decay=0)` |
//! | [`Adam::adamw`] | `torch.optim.AdamW(lr=1e-3, betas=(0.9, 0.999), eps=1e-8, weight_decay=1e-2)` |
//! | [`RmsProp`] | `torch.optim.RMSprop(lr=1e-2, alpha=0.99, eps=1e-8, weight_decay=0, momentum=0, centered=False)` |
//! | [`clip_grad_norm`] | `torch.nn.utils.clip_grad_norm_(params, max_norm, norm_type=2)` |

mod adam;
mod clip;
mod rmsprop;
mod sgd;

pub use adam::Adam;
pub use clip::clip_grad_norm;
pub use rmsprop::RmsProp;
pub use sgd::Sgd;

use crate::error::{invalid, Error, Result};
use crate::params::ParamStore;
use drl_autograd::Scalar;

/// What every optimizer offers: a step over a store, a learning rate that
/// schedules can change, and its state for checkpoints.
pub trait Optimizer<S: Scalar> {
    /// Updates every parameter of `store` from its accumulated gradient.
    /// The store must keep the same parameters (count and sizes) from step
    /// to step.
    fn step(&mut self, store: &mut ParamStore<S>) -> Result<()>;
    /// The current learning rate.
    fn lr(&self) -> f64;
    /// Sets the learning rate for the following steps (for schedules, as
    /// assigning `param_group["lr"]`). An error if it is negative or not finite.
    fn set_lr(&mut self, lr: f64) -> Result<()>;
    /// A short name of the algorithm ("sgd", "adam", "adamw", "rmsprop").
    fn name(&self) -> &'static str;
    /// The steps taken so far.
    fn steps(&self) -> u64;
    /// A copy of the state: the step count and each per-parameter buffer.
    fn state(&self) -> OptimizerState<S>;
    /// Restores a state from [`Optimizer::state`] (or a checkpoint). The
    /// buffers must be the ones this optimizer keeps with its settings.
    fn load_state(&mut self, state: OptimizerState<S>) -> Result<()>;
}

/// An optimizer's state: its step count and, for each buffer kind (as
/// PyTorch names them: `exp_avg`, `exp_avg_sq`, `momentum_buffer`,
/// `square_avg`, `grad_avg`), one buffer per parameter in the store's order.
/// Before the first step there are no buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct OptimizerState<S> {
    /// Steps taken.
    pub step: u64,
    /// `(buffer name, one buffer per parameter)`.
    pub buffers: Vec<(String, Vec<Vec<S>>)>,
}

/// Per-parameter buffers of one kind, allocated at the first step.
#[derive(Clone, Debug, Default)]
pub(crate) struct Slots<S> {
    pub data: Vec<Vec<S>>,
}

impl<S: Scalar> Slots<S> {
    /// Allocates zeroed buffers matching `store` if there are none; checks
    /// that the sizes still match otherwise. Returns whether it allocated.
    pub fn ensure(&mut self, store: &ParamStore<S>, what: &'static str) -> Result<bool> {
        if self.data.is_empty() && !store.is_empty() {
            self.data = store
                .iter()
                .map(|p| vec![S::ZERO; p.value().numel()])
                .collect();
            return Ok(true);
        }
        if self.data.len() != store.len()
            || self
                .data
                .iter()
                .zip(store.iter())
                .any(|(b, p)| b.len() != p.value().numel())
        {
            return Err(invalid(
                what,
                format!(
                    "the store's parameters changed since the optimizer's state was made ({} buffers for {} parameters)",
                    self.data.len(),
                    store.len()
                ),
            ));
        }
        Ok(false)
    }
}

/// The smallest positive normal number of `S`: optimizer state below it is
/// flushed to zero, because arithmetic on subnormal numbers runs 10–100×
/// slower on x86 and a parameter whose gradient has become 0 (a dead ReLU
/// unit) would otherwise keep its second moment subnormal for thousands of
/// steps. A state of such magnitude moves its parameter by less than
/// lr·1.2e-38/ε, which rounds away.
pub(crate) fn smallest_normal<S: Scalar>() -> S {
    if S::NAME == "f32" {
        S::from_f64(f32::MIN_POSITIVE as f64)
    } else {
        S::from_f64(f64::MIN_POSITIVE)
    }
}

pub(crate) fn check_lr(what: &'static str, lr: f64) -> Result<()> {
    if lr.is_finite() && lr >= 0.0 {
        Ok(())
    } else {
        Err(invalid(
            what,
            format!("the learning rate must be finite and ≥ 0, got {lr}"),
        ))
    }
}

pub(crate) fn check_range(
    what: &'static str,
    name: &str,
    v: f64,
    lo: f64,
    hi_exclusive: f64,
) -> Result<()> {
    if v >= lo && v < hi_exclusive {
        Ok(())
    } else {
        Err(invalid(
            what,
            format!("{name} must be in [{lo}, {hi_exclusive}), got {v}"),
        ))
    }
}

pub(crate) fn check_nonneg(what: &'static str, name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(
            what,
            format!("{name} must be finite and ≥ 0, got {v}"),
        ))
    }
}

/// Takes the named buffers out of `state` in `names` order, checking that
/// there are exactly those (or none at all before the first step).
pub(crate) fn take_buffers<S: Scalar>(
    state: OptimizerState<S>,
    names: &[&str],
) -> Result<(u64, Vec<Vec<Vec<S>>>)> {
    let OptimizerState { step, mut buffers } = state;
    if buffers.is_empty() {
        return Ok((step, names.iter().map(|_| Vec::new()).collect()));
    }
    let mut out = Vec::with_capacity(names.len());
    for &n in names {
        match buffers.iter().position(|(b, _)| b == n) {
            Some(i) => out.push(buffers.swap_remove(i).1),
            None => {
                return Err(Error::NameMismatch {
                    missing: vec![format!("optim/*/{n}")],
                    unexpected: buffers
                        .iter()
                        .map(|(b, _)| format!("optim/*/{b}"))
                        .collect(),
                })
            }
        }
    }
    if !buffers.is_empty() {
        return Err(Error::NameMismatch {
            missing: Vec::new(),
            unexpected: buffers
                .iter()
                .map(|(b, _)| format!("optim/*/{b}"))
                .collect(),
        });
    }
    Ok((step, out))
}
