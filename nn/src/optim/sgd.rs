//! Stochastic gradient descent with momentum.

use super::{check_lr, check_nonneg, take_buffers, Optimizer, OptimizerState, Slots};
use crate::error::{invalid, Result};
use crate::params::ParamStore;
use drl_autograd::Scalar;

/// SGD with optional momentum (Polyak 1964; in PyTorch's form from Sutskever
/// et al. 2013, "On the importance of initialization and momentum in deep
/// learning"), Nesterov momentum, dampening and L2 weight decay, as
/// `torch.optim.SGD` (`maximize=False`, `foreach=False`).
///
/// For each parameter p with gradient g:
///
/// * g ← g + λ·p (weight decay λ, if any)
/// * with momentum μ > 0: b ← g at the first step, otherwise
///   b ← μ·b + (1 − dampening)·g (`momentum_buffer`); then g ← g + μ·b
///   with Nesterov, else g ← b
/// * p ← p − lr·g
///
/// Defaults are PyTorch's: momentum 0, dampening 0, weight decay 0, no Nesterov.
#[derive(Clone, Debug)]
pub struct Sgd<S> {
    lr: f64,
    momentum: f64,
    dampening: f64,
    weight_decay: f64,
    nesterov: bool,
    step: u64,
    momentum_buffer: Slots<S>,
}

impl<S: Scalar> Sgd<S> {
    /// Plain SGD with learning rate `lr`.
    pub fn new(lr: f64) -> Sgd<S> {
        Sgd {
            lr,
            momentum: 0.0,
            dampening: 0.0,
            weight_decay: 0.0,
            nesterov: false,
            step: 0,
            momentum_buffer: Slots::default(),
        }
    }
    /// Sets the momentum μ.
    pub fn momentum(mut self, momentum: f64) -> Self {
        self.momentum = momentum;
        self
    }
    /// Sets the dampening of the momentum buffer's gradient term.
    pub fn dampening(mut self, dampening: f64) -> Self {
        self.dampening = dampening;
        self
    }
    /// Sets the L2 weight decay λ.
    pub fn weight_decay(mut self, weight_decay: f64) -> Self {
        self.weight_decay = weight_decay;
        self
    }
    /// Uses Nesterov momentum (needs momentum > 0 and dampening 0).
    pub fn nesterov(mut self, nesterov: bool) -> Self {
        self.nesterov = nesterov;
        self
    }

    fn validate(&self) -> Result<()> {
        let what = "Sgd";
        check_lr(what, self.lr)?;
        check_nonneg(what, "momentum", self.momentum)?;
        check_nonneg(what, "weight_decay", self.weight_decay)?;
        if !self.dampening.is_finite() {
            return Err(invalid(
                what,
                format!("dampening must be finite, got {}", self.dampening),
            ));
        }
        if self.nesterov && (self.momentum <= 0.0 || self.dampening != 0.0) {
            return Err(invalid(
                what,
                "Nesterov momentum requires a momentum and zero dampening",
            ));
        }
        Ok(())
    }
}

impl<S: Scalar> Optimizer<S> for Sgd<S> {
    fn step(&mut self, store: &mut ParamStore<S>) -> Result<()> {
        self.validate()?;
        let (lr, mu, wd) = (
            S::from_f64(self.lr),
            S::from_f64(self.momentum),
            S::from_f64(self.weight_decay),
        );
        let damp = S::from_f64(1.0 - self.dampening);
        let has_wd = self.weight_decay != 0.0;
        self.step += 1;
        if self.momentum == 0.0 {
            for p in store.iter_mut() {
                let (value, grad) = p.value_and_grad_mut();
                for (x, &g) in value.iter_mut().zip(grad) {
                    let g = if has_wd { g + wd * *x } else { g };
                    *x += -lr * g;
                }
            }
            return Ok(());
        }
        let fresh = self.momentum_buffer.ensure(store, "Sgd::step")?;
        for (p, buf) in store.iter_mut().zip(&mut self.momentum_buffer.data) {
            let (value, grad) = p.value_and_grad_mut();
            for ((x, &g), b) in value.iter_mut().zip(grad).zip(buf.iter_mut()) {
                let g = if has_wd { g + wd * *x } else { g };
                *b = if fresh { g } else { *b * mu + damp * g };
                let d = if self.nesterov { g + mu * *b } else { *b };
                *x += -lr * d;
            }
        }
        Ok(())
    }

    fn lr(&self) -> f64 {
        self.lr
    }

    fn set_lr(&mut self, lr: f64) -> Result<()> {
        check_lr("Sgd::set_lr", lr)?;
        self.lr = lr;
        Ok(())
    }

    fn name(&self) -> &'static str {
        "sgd"
    }

    fn steps(&self) -> u64 {
        self.step
    }

    fn state(&self) -> OptimizerState<S> {
        let buffers = if self.momentum_buffer.data.is_empty() {
            Vec::new()
        } else {
            vec![(
                "momentum_buffer".to_string(),
                self.momentum_buffer.data.clone(),
            )]
        };
        OptimizerState {
            step: self.step,
            buffers,
        }
    }

    fn load_state(&mut self, state: OptimizerState<S>) -> Result<()> {
        let names: &[&str] = if self.momentum != 0.0 {
            &["momentum_buffer"]
        } else {
            &[]
        };
        let (step, mut bufs) = take_buffers(state, names)?;
        self.momentum_buffer.data = bufs.pop().unwrap_or_default();
        self.step = step;
        Ok(())
    }
}
