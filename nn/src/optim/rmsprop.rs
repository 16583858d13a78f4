//! RMSprop, plain and centered.

use super::{check_lr, check_nonneg, take_buffers, Optimizer, OptimizerState, Slots};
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
///
/// As in [`Adam`](super::Adam), `square_avg` and `grad_avg` values below the
/// smallest normal number of `S` are set to zero, so that parameters with
/// vanished gradients do not slow every step with subnormal arithmetic.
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
        let c = Consts {
            lr: S::from_f64(self.lr),
            alpha: S::from_f64(self.alpha),
            aw: S::from_f64(1.0 - self.alpha),
            eps: S::from_f64(self.eps),
            wd: S::from_f64(self.weight_decay),
            mu: S::from_f64(self.momentum),
            tiny: super::smallest_normal::<S>(),
        };
        let has_wd = self.weight_decay != 0.0;
        let low_weight = 1.0 - self.alpha < 0.5;
        let (centered, has_momentum) = (self.centered, self.momentum > 0.0);
        let mut empty_ga: [S; 0] = [];
        let mut empty_mb: [S; 0] = [];
        for (i, p) in store.iter_mut().enumerate() {
            let (value, grad) = p.value_and_grad_mut();
            let sq = &mut self.square_avg.data[i];
            let ga = match self.grad_avg.data.get_mut(i) {
                Some(b) if centered => b.as_mut_slice(),
                _ => &mut empty_ga[..],
            };
            let mb = match self.momentum_buffer.data.get_mut(i) {
                Some(b) if has_momentum => b.as_mut_slice(),
                _ => &mut empty_mb[..],
            };
            let bufs = Buffers { sq, ga, mb };
            match (has_wd, centered, has_momentum, low_weight) {
                (false, false, false, _) => {
                    dispatch::<S, false, false, false, true>(value, grad, bufs, &c)
                }
                (false, true, false, true) => {
                    dispatch::<S, false, true, false, true>(value, grad, bufs, &c)
                }
                (false, true, true, true) => {
                    dispatch::<S, false, true, true, true>(value, grad, bufs, &c)
                }
                (false, false, true, _) => {
                    dispatch::<S, false, false, true, true>(value, grad, bufs, &c)
                }
                (wd, centered, momentum, lw) => {
                    generic(value, grad, bufs, &c, [wd, centered, momentum, lw])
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

/// The per-step constants of the RMSprop update.
struct Consts<S> {
    lr: S,
    alpha: S,
    aw: S,
    eps: S,
    wd: S,
    mu: S,
    tiny: S,
}

/// One parameter's buffers; `ga` and `mb` are empty when unused.
struct Buffers<'a, S> {
    sq: &'a mut [S],
    ga: &'a mut [S],
    mb: &'a mut [S],
}

/// One element of the RMSprop update (see [`RmsProp`] for the equations).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn element<S: Scalar>(
    x: &mut S,
    g: S,
    sq: &mut S,
    ga: Option<&mut S>,
    mb: Option<&mut S>,
    c: &Consts<S>,
    wd: bool,
    low_weight: bool,
) {
    let g = if wd { g + c.wd * *x } else { g };
    let v = *sq * c.alpha + c.aw * g * g;
    let v = if v < c.tiny { S::ZERO } else { v };
    *sq = v;
    let d = match ga {
        Some(ga) => {
            // grad_avg.lerp_(g, 1 − α), in PyTorch's two-branch form.
            let m = if low_weight {
                *ga + c.aw * (g - *ga)
            } else {
                g - (g - *ga) * (S::ONE - c.aw)
            };
            let m = if m.abs() < c.tiny { S::ZERO } else { m };
            *ga = m;
            (v - m * m).sqrt() + c.eps
        }
        None => v.sqrt() + c.eps,
    };
    match mb {
        Some(b) => {
            *b = *b * c.mu + g / d;
            *x += -c.lr * *b;
        }
        None => *x += -c.lr * (g / d),
    }
}

/// [`update`], compiled with AVX2 where the CPU has it (x86-64 builds
/// otherwise target SSE2 only); plain IEEE arithmetic without fused
/// multiply-adds, so both versions give the same bits.
#[inline]
fn dispatch<
    S: Scalar,
    const WD: bool,
    const CENTERED: bool,
    const MOMENTUM: bool,
    const LOW_WEIGHT: bool,
>(
    value: &mut [S],
    grad: &[S],
    b: Buffers<'_, S>,
    c: &Consts<S>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, as checked on the line above.
        unsafe { update_avx2::<S, WD, CENTERED, MOMENTUM, LOW_WEIGHT>(value, grad, b, c) };
        return;
    }
    update::<S, WD, CENTERED, MOMENTUM, LOW_WEIGHT>(value, grad, b, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn update_avx2<
    S: Scalar,
    const WD: bool,
    const CENTERED: bool,
    const MOMENTUM: bool,
    const LOW_WEIGHT: bool,
>(
    value: &mut [S],
    grad: &[S],
    b: Buffers<'_, S>,
    c: &Consts<S>,
) {
    update::<S, WD, CENTERED, MOMENTUM, LOW_WEIGHT>(value, grad, b, c)
}

/// The update with its branches fixed at compile time, so that the loop vectorizes.
#[inline(always)]
fn update<
    S: Scalar,
    const WD: bool,
    const CENTERED: bool,
    const MOMENTUM: bool,
    const LOW_WEIGHT: bool,
>(
    value: &mut [S],
    grad: &[S],
    b: Buffers<'_, S>,
    c: &Consts<S>,
) {
    let n = value.len();
    let (grad, sq) = (&grad[..n], &mut b.sq[..n]);
    let ga = if CENTERED {
        &mut b.ga[..n]
    } else {
        &mut b.ga[..0]
    };
    let mb = if MOMENTUM {
        &mut b.mb[..n]
    } else {
        &mut b.mb[..0]
    };
    for i in 0..n {
        let gai = if CENTERED { Some(&mut ga[i]) } else { None };
        let mbi = if MOMENTUM { Some(&mut mb[i]) } else { None };
        element(
            &mut value[i],
            grad[i],
            &mut sq[i],
            gai,
            mbi,
            c,
            WD,
            LOW_WEIGHT,
        );
    }
}

/// Any combination of settings, with run-time branches.
fn generic<S: Scalar>(
    value: &mut [S],
    grad: &[S],
    b: Buffers<'_, S>,
    c: &Consts<S>,
    flags: [bool; 4],
) {
    let [wd, centered, momentum, low_weight] = flags;
    for (i, (x, &g)) in value.iter_mut().zip(grad).enumerate() {
        let gai = if centered { b.ga.get_mut(i) } else { None };
        let mbi = if momentum { b.mb.get_mut(i) } else { None };
        element(x, g, &mut b.sq[i], gai, mbi, c, wd, low_weight);
    }
}
