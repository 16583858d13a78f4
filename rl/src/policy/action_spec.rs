//! [`ActionSpec`]: the action space of a policy-gradient agent as its
//! policy head sees it — discrete, multi-discrete or a box — with the
//! head's width and the clipping of continuous actions.

use crate::error::{Result, RlError};
use drl_envs::Space;

/// The action space of an on-policy agent.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionSpec {
    /// `n` discrete actions.
    Discrete(usize),
    /// One of `nvec[k]` actions for each component k (Gymnasium's
    /// `MultiDiscrete`): independent categoricals, whose log-probabilities
    /// and entropies add up (SB3's `MultiCategoricalDistribution`).
    MultiDiscrete(Vec<usize>),
    /// A box of `low.len()` components; actions are clipped to it before
    /// they reach the env (CleanRL's `ClipAction`), stored unclipped.
    Continuous {
        /// Lower bounds.
        low: Vec<f32>,
        /// Upper bounds.
        high: Vec<f32>,
    },
}

impl ActionSpec {
    /// The spec of an env's action space, or an error naming the algorithm.
    pub fn from_space(algo: &'static str, env_id: &str, space: &Space) -> Result<ActionSpec> {
        match space {
            Space::Discrete { n } if *n > 0 => Ok(ActionSpec::Discrete(*n)),
            Space::MultiDiscrete { nvec } if !nvec.is_empty() && nvec.iter().all(|&n| n > 0) => {
                Ok(ActionSpec::MultiDiscrete(nvec.clone()))
            }
            Space::Box { low, high, .. } if !low.is_empty() => Ok(ActionSpec::Continuous {
                low: low.clone(),
                high: high.clone(),
            }),
            other => Err(RlError::UnsupportedSpace {
                algo,
                env: env_id.to_string(),
                space: format!("its action space is {}", other.describe()),
            }),
        }
    }

    /// Values per action in a flat buffer (1 for discrete, K for K
    /// components, D for continuous).
    pub fn width(&self) -> usize {
        match self {
            ActionSpec::Discrete(_) => 1,
            ActionSpec::MultiDiscrete(nvec) => nvec.len(),
            ActionSpec::Continuous { low, .. } => low.len(),
        }
    }

    /// The policy head's outputs: logits per action, K·max(nvec) logits
    /// for K components (a component with fewer actions has the rest
    /// masked out), or the D means.
    pub fn outputs(&self) -> usize {
        match self {
            ActionSpec::Discrete(n) => *n,
            ActionSpec::MultiDiscrete(nvec) => nvec.len() * nvec.iter().copied().max().unwrap_or(0),
            ActionSpec::Continuous { low, .. } => low.len(),
        }
    }

    /// For K components: which of each row's K·max(nvec) logits are
    /// actions, for `rows` rows.
    pub(super) fn component_mask(nvec: &[usize], rows: usize) -> Vec<bool> {
        let widest = nvec.iter().copied().max().unwrap_or(0);
        let row: Vec<bool> = nvec
            .iter()
            .flat_map(|&n| (0..widest).map(move |a| a < n))
            .collect();
        row.repeat(rows)
    }

    /// Clips continuous actions (`[B, D]` row-major) to the bounds in place.
    pub fn clip(&self, actions: &mut [f32]) {
        if let ActionSpec::Continuous { low, high } = self {
            for row in actions.chunks_exact_mut(low.len()) {
                for ((a, &lo), &hi) in row.iter_mut().zip(low).zip(high) {
                    *a = a.max(lo).min(hi);
                }
            }
        }
    }
}
