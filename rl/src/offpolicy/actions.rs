//! Actions between an algorithm and the env: the algorithm's rows (an
//! index as f32, or a point of [−1, 1]ᴰ) mapped onto the env's space, with
//! the legal actions of an env that masks them.

use crate::agent::PolicyAction;
use crate::error::{Result, RlError};
use crate::learner::{ActionBatch, Context};
use drl_envs::Space;
use drl_nn::init::{uniform01, Rng};
use rand::Rng as _;

/// The legal actions of one observation, for discrete actions on an env
/// that masks them (`None`: every action is legal).
pub type Mask<'a> = Option<&'a [bool]>;

/// What an algorithm chooses an action on: one observation, its legal
/// actions, and the loop's counters (the defaults outside training).
#[derive(Debug, Clone, Copy)]
pub struct ActOn<'a> {
    /// The observation.
    pub obs: &'a [f32],
    /// Its legal actions, where the env masks them.
    pub mask: Mask<'a>,
    /// The loop's counters at this step.
    pub ctx: Context<'a>,
}

/// The affine map from [−1, 1]ᴰ onto a box's bounds, in the arithmetic of
/// Gymnasium's `RescaleAction` (drl's [`drl_envs::wrappers::RescaleAction`]).
#[derive(Debug, Clone, PartialEq)]
pub struct UnitBox {
    low: Vec<f32>,
    high: Vec<f32>,
    gradient: Vec<f32>,
    intercept: Vec<f32>,
}

impl UnitBox {
    /// The map onto `space`, or an error naming `algo` when it is not a
    /// box with finite bounds.
    pub fn of(algo: &'static str, env_id: &str, space: &Space) -> Result<UnitBox> {
        match space {
            Space::Box { low, high, .. }
                if !low.is_empty()
                    && low.iter().chain(high).all(|v| v.is_finite())
                    && low.iter().zip(high).all(|(l, h)| l < h) =>
            {
                let gradient: Vec<f32> = low
                    .iter()
                    .zip(high)
                    .map(|(&l, &h)| (2.0 / (f64::from(h) - f64::from(l))) as f32)
                    .collect();
                let intercept = low
                    .iter()
                    .zip(&gradient)
                    .map(|(&l, &g)| (f64::from(g * -l) - 1.0) as f32)
                    .collect();
                Ok(UnitBox {
                    low: low.clone(),
                    high: high.clone(),
                    gradient,
                    intercept,
                })
            }
            other => Err(RlError::UnsupportedSpace {
                algo,
                env: env_id.to_string(),
                space: format!("its action space is {}", other.describe()),
            }),
        }
    }

    /// Components per action.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// The env's action for `unit` ∈ [−1, 1]ᴰ, within its bounds.
    pub fn to_env(&self, unit: &[f32], out: &mut [f32]) {
        for (k, (o, &u)) in out.iter_mut().zip(unit).enumerate() {
            *o = ((u - self.intercept[k]) / self.gradient[k]).clamp(self.low[k], self.high[k]);
        }
    }
}

/// One of `n` actions drawn uniformly, among the legal ones of `mask` (all
/// where it has none legal, or there is no mask).
pub fn uniform_legal(n: usize, mask: Mask<'_>, rng: &mut Rng) -> usize {
    match mask {
        Some(mask) if mask.iter().any(|&legal| legal) => {
            let legal = mask.iter().filter(|&&l| l).count();
            let pick = rng.random_range(0..legal);
            mask.iter()
                .enumerate()
                .filter(|&(_, &l)| l)
                .nth(pick)
                .map_or(0, |(a, _)| a)
        }
        _ => rng.random_range(0..n),
    }
}

/// The env actions an algorithm's rows stand for.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum ActionAdapter {
    /// Indices `0..n`.
    Discrete(usize),
    /// [−1, 1]ᴰ onto the box.
    Unit(UnitBox),
}

impl ActionAdapter {
    pub(super) fn width(&self) -> usize {
        match self {
            ActionAdapter::Discrete(_) => 1,
            ActionAdapter::Unit(unit) => unit.dim(),
        }
    }

    /// A uniformly random row (among the legal actions `mask`).
    pub(super) fn sample(&self, rng: &mut Rng, mask: Mask<'_>, out: &mut [f32]) {
        match self {
            ActionAdapter::Discrete(n) => out[0] = uniform_legal(*n, mask, rng) as f32,
            ActionAdapter::Unit(_) => {
                for a in out.iter_mut() {
                    *a = (2.0 * uniform01(rng) - 1.0) as f32;
                }
            }
        }
    }

    /// The env's actions for the rows `chosen`.
    pub(super) fn to_env(&self, chosen: &[f32], actions: &mut ActionBatch) {
        match self {
            ActionAdapter::Discrete(_) => {
                actions.discrete.clear();
                actions.discrete.extend(chosen.iter().map(|&a| a as usize));
            }
            ActionAdapter::Unit(unit) => {
                actions.continuous.resize(chosen.len(), 0.0);
                for (row, out) in chosen
                    .chunks_exact(unit.dim())
                    .zip(actions.continuous.chunks_exact_mut(unit.dim()))
                {
                    unit.to_env(row, out);
                }
            }
        }
    }

    /// The policy action for one row.
    pub(super) fn policy_action(&self, row: &[f32]) -> PolicyAction {
        match self {
            ActionAdapter::Discrete(_) => PolicyAction::Discrete(row[0] as usize),
            ActionAdapter::Unit(unit) => {
                let mut action = vec![0.0; unit.dim()];
                unit.to_env(row, &mut action);
                PolicyAction::Continuous(action)
            }
        }
    }
}
