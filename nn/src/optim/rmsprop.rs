//! RMSprop, plain and centered.

use super::{check_lr, check_nonneg, lerp, take_buffers, Optimizer, OptimizerState, Slots};
use crate::error::Result;
use crate::params::ParamStore;
use drl_autograd::Scalar;

/// RMSprop (Tieleman & Hinton 2012, Lecture 6.5 of "Neural Networks for
/// Machine Learning"; centered form from Graves 2013, "Generating Sequences
/// With Recurrent Neural Networks"), as `torch.optim.RMSprop`
/// (`maximize=False`, `foreach=False`).
///
/// For each parameter p with gradient g:
///
/// * g ← g + λ·p (weight decay λ, if any)
/// * v ← α·v + (1 − α)·g²  (`square_avg`)
/// * centered: ḡ ← ḡ + (1 − α)(g − ḡ) (`grad_avg`) and d ← √(v − ḡ²) + ε;
///   otherwise d ← √v + ε (ε outside the root)
/// * with momentum μ > 0: b ← μ·b + g/d (`momentum_buffer`), p ← p − lr·b;
///   otherwise p ← p − lr·g/d
///
/// Defaults are PyTorch's: α = 0.99, ε = 1e-8, no weight decay, no momentum,
/// not centered. MinAtar's DQN (Young & Tian 2019) uses
/// `RmsProp::new(2.5e-4).alpha(0.95).eps(0.01).centered(true)`.
#[derive(Clone, Debug)]
pub struct RmsProp<S> {
    lr: f64,
    alpha: f64,
    eps: f64,
    weight_decay: f64,
    momentum: f64,
    centered: bool,
    step: u64,
    square_avg: Slots<S>,
    grad_avg: Slots<S>,
    momentum_buffer: Slots<S>,
}

impl<S: Scalar> RmsProp<S> {
    /// RMSprop with learning rate `lr` and PyTorch's other defaults.
    pub fn new(lr: f64) -> RmsProp<S> {
        RmsProp {
            lr,
            alpha: 0.99,
            eps: 1e-8,
            weight_decay: 0.0,
            momentum: 0.0,
            centered: false,
            step: 0,
            square_avg: Slots::default(),
            grad_avg: Slots::default(),
            momentum_buffer: Slots::default(),
        }
    }
    /// Sets the smoothing constant α.
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }
    /// Sets ε, added outside the square root.
    pub fn eps(mut self, eps: f64) -> Self {
        self.eps = eps;
        self
    }
    /// Sets the L2 weight decay λ.
    pub fn weight_decay(mut self, weight_decay: f64) -> Self {
        self.weight_decay = weight_decay;
        self
    }
    /// Sets the momentum μ.
    pub fn momentum(mut self, momentum: f64) -> Self {
        self.momentum = momentum;
        self
    }
    /// Normalises by the estimated variance instead of the second moment.
    pub fn centered(mut self, centered: bool) -> Self {
        self.centered = centered;
        self
    }

    fn validate(&self) -> Result<()> {
        let what = "RmsProp";
        check_lr(what, self.lr)?;
        check_nonneg(what, "alpha", self.alpha)?;
        check_nonneg(what, "eps", self.eps)?;
        check_nonneg(what, "weight_decay", self.weight_decay)?;
        check_nonneg(what, "momentum", self.momentum)
    }

    fn buffer_names(&self) -> Vec<&'static str> {
        let mut names = vec!["square_avg"];
        if self.momentum > 0.0 {
            names.push("momentum_buffer");
        }
        if self.centered {
            names.push("grad_avg");
        }
        names
    }
}

impl<S: Scalar> Optimizer<S> for RmsProp<S> {
    fn step(&mut self, store: &mut ParamStore<S>) -> Result<()> {
        self.validate()?;
        self.square_avg.ensure(store, "RmsProp::step")?;
        if self.centered {
            self.grad_avg.ensure(store, "RmsProp::step")?;
        }
        if self.momentum > 0.0 {
            self.momentum_buffer.ensure(store, "RmsProp::step")?;
        }
        self.step += 1;
        let (lr, alpha, aw) = (
            S::from_f64(self.lr),
            S::from_f64(self.alpha),
            S::from_f64(1.0 - self.alpha),
        );
        let (eps, wd, mu) = (
            S::from_f64(self.eps),
            S::from_f64(self.weight_decay),
            S::from_f64(self.momentum),
        );
        let half = S::from_f64(0.5);
        let has_wd = self.weight_decay != 0.0;
        let (centered, has_momentum) = (self.centered, self.momentum > 0.0);
        for (i, p) in store.iter_mut().enumerate() {
            let (value, grad) = p.value_and_grad_mut();
            let sq = &mut self.square_avg.data[i];
            let mut ga = self.grad_avg.data.get_mut(i);
            let mut mb = self.momentum_buffer.data.get_mut(i);
            for (j, (x, &g)) in value.iter_mut().zip(grad).enumerate() {
                let g = if has_wd { g + wd * *x } else { g };
                let v = sq[j] * alpha + aw * g * g;
                sq[j] = v;
                let d = match (centered, ga.as_deref_mut()) {
                    (true, Some(ga)) => {
                        let m = lerp(ga[j], g, aw, half);
                        ga[j] = m;
                        (v - m * m).sqrt() + eps
                    }
                    _ => v.sqrt() + eps,
                };
                match (has_momentum, mb.as_deref_mut()) {
                    (true, Some(mb)) => {
                        let b = mb[j] * mu + g / d;
                        mb[j] = b;
                        *x += -lr * b;
                    }
                    _ => *x += -lr * (g / d),
                }
            }
        }
        Ok(())
    }

    fn lr(&self) -> f64 {
        self.lr
    }

    fn set_lr(&mut self, lr: f64) -> Result<()> {
        check_lr("RmsProp::set_lr", lr)?;
        self.lr = lr;
        Ok(())
    }

    fn name(&self) -> &'static str {
        "rmsprop"
    }

    fn steps(&self) -> u64 {
        self.step
    }

    fn state(&self) -> OptimizerState<S> {
        let mut buffers = Vec::new();
        if !self.square_avg.data.is_empty() {
            buffers.push(("square_avg".to_string(), self.square_avg.data.clone()));
            if self.momentum > 0.0 {
                buffers.push((
                    "momentum_buffer".to_string(),
                    self.momentum_buffer.data.clone(),
                ));
            }
            if self.centered {
                buffers.push(("grad_avg".to_string(), self.grad_avg.data.clone()));
            }
        }
        OptimizerState {
            step: self.step,
            buffers,
        }
    }

    fn load_state(&mut self, state: OptimizerState<S>) -> Result<()> {
        let names = self.buffer_names();
        let (step, bufs) = take_buffers(state, &names)?;
        let mut bufs = bufs.into_iter();
        self.square_avg.data = bufs.next().unwrap_or_default();
        self.momentum_buffer.data = if self.momentum > 0.0 {
            bufs.next().unwrap_or_default()
        } else {
            Vec::new()
        };
        self.grad_avg.data = if self.centered {
            bufs.next().unwrap_or_default()
        } else {
            Vec::new()
        };
        self.step = step;
        Ok(())
    }
}
