//! Global-norm gradient clipping.

use crate::error::{invalid, Result};
use crate::params::ParamStore;
use drl_autograd::Scalar;

/// `torch.nn.utils.clip_grad_norm_(params, max_norm, norm_type=2)`: with
/// the global norm ‖g‖ = √(Σ over every gradient element of g²) (computed as
/// the norm of the per-parameter norms, accumulated in f64), every gradient
/// is multiplied by min(1, max_norm / (‖g‖ + 1e-6)). Returns ‖g‖ before
/// clipping. `max_norm` must be ≥ 0; a non-finite norm is returned as is
/// (PyTorch's `error_if_nonfinite=False`), scaling the gradients by NaN as
/// PyTorch does.
pub fn clip_grad_norm<S: Scalar>(store: &mut ParamStore<S>, max_norm: f64) -> Result<S> {
    if max_norm.is_nan() || max_norm < 0.0 {
        return Err(invalid(
            "clip_grad_norm",
            format!("max_norm must be ≥ 0, got {max_norm}"),
        ));
    }
    let mut total_sq = 0.0f64;
    for p in store.iter() {
        let sq: f64 = p
            .grad()
            .iter()
            .map(|&g| {
                let g = g.to_f64();
                g * g
            })
            .sum();
        let norm = S::from_f64(sq.sqrt()).to_f64();
        total_sq += norm * norm;
    }
    let total = S::from_f64(total_sq.sqrt());
    let coef = max_norm / (total.to_f64() + 1e-6);
    if coef.is_nan() || coef < 1.0 {
        let c = S::from_f64(coef);
        for p in store.iter_mut() {
            for g in p.grad_mut() {
                *g *= c;
            }
        }
    }
    Ok(total)
}
