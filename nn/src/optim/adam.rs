//! Adam and AdamW.

use super::{check_lr, check_nonneg, check_range, take_buffers, Optimizer, OptimizerState, Slots};
use crate::error::Result;
use crate::params::ParamStore;
use drl_autograd::Scalar;

/// Adam (Kingma & Ba 2015, "Adam: A Method for Stochastic Optimization")
/// and, with [`Adam::adamw`], AdamW (Loshchilov & Hutter 2019, "Decoupled
/// Weight Decay Regularization"), as `torch.optim.Adam` / `torch.optim.AdamW`
/// (`amsgrad=False`, `maximize=False`, `foreach=False`).
///
/// At step t (from 1), for each parameter p with gradient g:
///
/// * Adam with weight decay λ: g ← g + λ·p. AdamW instead first decays the
///   parameter itself: p ← p·(1 − lr·λ).
/// * m ← m + (1 − β₁)(g − m)  (`exp_avg.lerp_(g, 1 − β₁)`)
/// * v ← β₂·v + (1 − β₂)·g²  (`exp_avg_sq`)
/// * p ← p − (lr / (1 − β₁ᵗ)) · m / (√v / √(1 − β₂ᵗ) + ε), computed as
///   p − (lr·√(1 − β₂ᵗ) / (1 − β₁ᵗ)) · m / (√v + ε·√(1 − β₂ᵗ)) (the same
///   value, within rounding, with one division per element instead of two)
///
/// These are PyTorch's update rules, not its bits: PyTorch's CPU kernels
/// compute the lerp and `addcmul` with fused multiply-adds, so no plain
/// rounding of the formulas above reproduces its last bits (checked against
/// torch 2.15). The float64 trajectories of `tests/data/fixtures/optim.json`
/// are matched to 1e-8 relative over 15 steps.
///
/// Defaults are PyTorch's: lr 1e-3, β = (0.9, 0.999), ε = 1e-8, λ = 0 for
/// Adam and 0.01 for AdamW. CleanRL's PPO uses `Adam::new(2.5e-4).eps(1e-5)`.
///
/// One deliberate difference: m and v values that fall below the smallest
/// normal number of `S` (1.2e-38 in f32) are set to zero. The second moment
/// of a parameter whose gradient has become 0 (a dead ReLU unit) otherwise
/// decays through the subnormal range for thousands of steps, where x86
/// arithmetic is 10–100× slower; such a state moves its parameter by less
/// than lr·1.2e-38/ε, which rounds away.
#[derive(Clone, Debug)]
pub struct Adam<S> {
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    weight_decay: f64,
    decoupled: bool,
    step: u64,
    exp_avg: Slots<S>,
    exp_avg_sq: Slots<S>,
}

impl<S: Scalar> Adam<S> {
    /// Adam with learning rate `lr` and PyTorch's other defaults.
    pub fn new(lr: f64) -> Adam<S> {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            decoupled: false,
            step: 0,
            exp_avg: Slots::default(),
            exp_avg_sq: Slots::default(),
        }
    }

    /// AdamW with learning rate `lr` and PyTorch's other defaults
    /// (weight decay 0.01, decoupled).
    pub fn adamw(lr: f64) -> Adam<S> {
        Adam {
            weight_decay: 0.01,
            decoupled: true,
            ..Adam::new(lr)
        }
    }

    /// Sets (β₁, β₂), each in [0, 1).
    pub fn betas(mut self, beta1: f64, beta2: f64) -> Self {
        self.beta1 = beta1;
        self.beta2 = beta2;
        self
    }

    /// Sets ε, added to the denominator.
    pub fn eps(mut self, eps: f64) -> Self {
        self.eps = eps;
        self
    }

    /// Sets the weight decay λ (L2 for Adam, decoupled for AdamW).
    pub fn weight_decay(mut self, weight_decay: f64) -> Self {
        self.weight_decay = weight_decay;
        self
    }

    fn validate(&self) -> Result<()> {
        let what = "Adam";
        check_lr(what, self.lr)?;
        check_range(what, "beta1", self.beta1, 0.0, 1.0)?;
        check_range(what, "beta2", self.beta2, 0.0, 1.0)?;
        check_nonneg(what, "eps", self.eps)?;
        check_nonneg(what, "weight_decay", self.weight_decay)
    }
}

impl<S: Scalar> Optimizer<S> for Adam<S> {
    fn step(&mut self, store: &mut ParamStore<S>) -> Result<()> {
        self.validate()?;
        self.exp_avg.ensure(store, "Adam::step")?;
        self.exp_avg_sq.ensure(store, "Adam::step")?;
        self.step += 1;
        let t = self.step as f64;
        let bias_correction1 = 1.0 - self.beta1.powf(t);
        let bias_correction2 = 1.0 - self.beta2.powf(t);
        // m/(√v/√bc₂ + ε) = √bc₂·m/(√v + ε·√bc₂): one division per element
        // instead of two (the divider bounds this loop).
        let bc2_sqrt = bias_correction2.sqrt();
        let step_size = S::from_f64(self.lr / bias_correction1 * bc2_sqrt);
        let eps = S::from_f64(self.eps * bc2_sqrt);
        let (b1w, b2, b2w) = (
            S::from_f64(1.0 - self.beta1),
            S::from_f64(self.beta2),
            S::from_f64(1.0 - self.beta2),
        );
        let c = Consts {
            b1w,
            b2,
            b2w,
            eps,
            wd: S::from_f64(self.weight_decay),
            step_size,
            tiny: super::smallest_normal::<S>(),
        };
        let decay = S::from_f64(1.0 - self.lr * self.weight_decay);
        let coupled = !self.decoupled && self.weight_decay != 0.0;
        // lerp's two forms (see `optim::lerp`), chosen once per step.
        let low_weight = 1.0 - self.beta1 < 0.5;
        for ((p, m), v) in store
            .iter_mut()
            .zip(&mut self.exp_avg.data)
            .zip(&mut self.exp_avg_sq.data)
        {
            let (value, grad) = p.value_and_grad_mut();
            if self.decoupled && self.weight_decay != 0.0 {
                for x in value.iter_mut() {
                    *x *= decay;
                }
            }
            match (coupled, low_weight) {
                (false, true) => dispatch::<S, false, true>(value, grad, m, v, &c),
                (false, false) => dispatch::<S, false, false>(value, grad, m, v, &c),
                (true, true) => dispatch::<S, true, true>(value, grad, m, v, &c),
                (true, false) => dispatch::<S, true, false>(value, grad, m, v, &c),
            }
        }
        Ok(())
    }

    fn lr(&self) -> f64 {
        self.lr
    }

    fn set_lr(&mut self, lr: f64) -> Result<()> {
        check_lr("Adam::set_lr", lr)?;
        self.lr = lr;
        Ok(())
    }

    fn name(&self) -> &'static str {
        if self.decoupled {
            "adamw"
        } else {
            "adam"
        }
    }

    fn steps(&self) -> u64 {
        self.step
    }

    fn state(&self) -> OptimizerState<S> {
        let buffers = if self.exp_avg.data.is_empty() {
            Vec::new()
        } else {
            vec![
                ("exp_avg".to_string(), self.exp_avg.data.clone()),
                ("exp_avg_sq".to_string(), self.exp_avg_sq.data.clone()),
            ]
        };
        OptimizerState {
            step: self.step,
            buffers,
        }
    }

    fn load_state(&mut self, state: OptimizerState<S>) -> Result<()> {
        let (step, mut bufs) = take_buffers(state, &["exp_avg", "exp_avg_sq"])?;
        self.exp_avg_sq.data = bufs.pop().unwrap_or_default();
        self.exp_avg.data = bufs.pop().unwrap_or_default();
        self.step = step;
        Ok(())
    }
}

/// The per-step constants of the Adam update, with the second moment's
/// bias correction folded into the step size and ε.
struct Consts<S> {
    b1w: S,
    b2: S,
    b2w: S,
    /// ε·√(1 − β₂ᵗ).
    eps: S,
    wd: S,
    /// lr·√(1 − β₂ᵗ)/(1 − β₁ᵗ).
    step_size: S,
    tiny: S,
}

/// [`update`], compiled with AVX2 where the CPU has it (x86-64 builds
/// otherwise target SSE2 only). The kernel is plain IEEE arithmetic without
/// fused multiply-adds, so both versions give the same bits.
#[inline]
fn dispatch<S: Scalar, const COUPLED: bool, const LOW_WEIGHT: bool>(
    value: &mut [S],
    grad: &[S],
    m: &mut [S],
    v: &mut [S],
    c: &Consts<S>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, as checked on the line above.
        unsafe { update_avx2::<S, COUPLED, LOW_WEIGHT>(value, grad, m, v, c) };
        return;
    }
    update::<S, COUPLED, LOW_WEIGHT>(value, grad, m, v, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn update_avx2<S: Scalar, const COUPLED: bool, const LOW_WEIGHT: bool>(
    value: &mut [S],
    grad: &[S],
    m: &mut [S],
    v: &mut [S],
    c: &Consts<S>,
) {
    update::<S, COUPLED, LOW_WEIGHT>(value, grad, m, v, c)
}

/// The Adam update of one parameter, element by element, with the branches
/// (L2 weight decay; which form of lerp) fixed at compile time so that the
/// loop vectorizes.
#[inline(always)]
fn update<S: Scalar, const COUPLED: bool, const LOW_WEIGHT: bool>(
    value: &mut [S],
    grad: &[S],
    m: &mut [S],
    v: &mut [S],
    c: &Consts<S>,
) {
    let n = value.len();
    let (grad, m, v) = (&grad[..n], &mut m[..n], &mut v[..n]);
    for i in 0..n {
        let x = value[i];
        let g = if COUPLED { grad[i] + c.wd * x } else { grad[i] };
        let mi = m[i];
        // exp_avg.lerp_(g, 1 − β₁), in PyTorch's two-branch form.
        let mi = if LOW_WEIGHT {
            mi + c.b1w * (g - mi)
        } else {
            g - (g - mi) * (S::ONE - c.b1w)
        };
        let vi = v[i] * c.b2 + c.b2w * g * g;
        // Flush subnormal state to zero (see the type's docs).
        let mi = if mi.abs() < c.tiny { S::ZERO } else { mi };
        let vi = if vi < c.tiny { S::ZERO } else { vi };
        m[i] = mi;
        v[i] = vi;
        value[i] = x - c.step_size * (mi / (vi.sqrt() + c.eps));
    }
}
