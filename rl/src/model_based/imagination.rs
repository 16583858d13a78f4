//! The learned ensemble as a [`PlanningModel`]: trajectory sampling over
//! its members, the task's reward and termination rules where they are
//! known, and the action coding between the planner's [−1, 1]ᴰ and the
//! env's own actions.
//!
//! Trajectory sampling (Chua et al. 2018, §5): each particle's next state
//! is a draw from one member's prediction (the member's mean for a
//! deterministic one), s′ = s + Δ̂. Which member:
//!
//! * **TS1**: a member drawn uniformly afresh at every step of every
//!   particle;
//! * **TS∞**: one member per particle for the whole horizon, particle p of
//!   every candidate on member p mod E (stratified: every candidate sees
//!   the members equally when P is a multiple of E).
//!
//! The reward of an imagined step is the task's rule r(s, a, s′)
//! ([`drl_envs::task`]) where it is known, else the ensemble's predicted
//! reward (an extra target column); a particle whose state the task calls
//! terminal stops earning.

use super::ensemble::DynamicsEnsemble;
use super::planner::{ImaginedStep, PlanningModel};
use crate::error::{Result, RlError};
use crate::offpolicy::UnitBox;
use drl_envs::task::TaskRules;
use drl_envs::Space;
use drl_nn::init::Rng;
use rand::Rng as _;

crate::config::config_enum! {
    /// How particles are assigned to ensemble members (see the module doc).
    pub enum Propagation {
        /// A fresh member at every step.
        Ts1 = "ts1",
        /// One member per particle for the whole horizon.
        TsInf = "tsinf",
    }
}

/// Between the planner's actions in [−1, 1]ᴰ and the env's: a box is
/// rescaled onto its bounds; a discrete space of n actions has D = 1 and
/// takes bin ⌊(u + 1)/2·n⌋ of u. The model reads a box action as its
/// [−1, 1] values and a discrete one as one-hot.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionCoding {
    /// A bounded box.
    Box(UnitBox),
    /// n discrete actions.
    Discrete(usize),
}

impl ActionCoding {
    /// The coding of `space` for `algo`, or an error for a space it cannot
    /// plan in (an unbounded box, a multi-discrete one).
    pub fn of(algo: &'static str, env_id: &str, space: &Space) -> Result<ActionCoding> {
        match space {
            Space::Discrete { n } if *n > 0 => Ok(ActionCoding::Discrete(*n)),
            other => UnitBox::of(algo, env_id, other).map(ActionCoding::Box),
        }
    }

    /// D: components of the planner's action.
    pub fn unit_dim(&self) -> usize {
        match self {
            ActionCoding::Box(unit) => unit.dim(),
            ActionCoding::Discrete(_) => 1,
        }
    }

    /// Columns of the action's features in the model's input.
    pub fn feature_dim(&self) -> usize {
        match self {
            ActionCoding::Box(unit) => unit.dim(),
            ActionCoding::Discrete(n) => *n,
        }
    }

    /// The discrete action of `u` ∈ [−1, 1].
    pub fn bin(n: usize, u: f32) -> usize {
        let k = ((f64::from(u) + 1.0) / 2.0 * n as f64).floor();
        (k.max(0.0) as usize).min(n - 1)
    }

    /// The model's features of the planner's action `unit`, into `out`.
    pub fn features(&self, unit: &[f32], out: &mut [f32]) {
        match self {
            ActionCoding::Box(_) => out.copy_from_slice(unit),
            ActionCoding::Discrete(n) => {
                out.fill(0.0);
                out[Self::bin(*n, unit[0])] = 1.0;
            }
        }
    }

    /// The env's action of `unit`, one value per component (a discrete
    /// action as its index), into `out` (`[D]`).
    pub fn env_values(&self, unit: &[f32], out: &mut [f32]) {
        match self {
            ActionCoding::Box(b) => b.to_env(unit, out),
            ActionCoding::Discrete(n) => out[0] = Self::bin(*n, unit[0]) as f32,
        }
    }
}

/// What an imagined step needs besides the ensemble, kept between actions
/// so that planning allocates nothing once warm.
#[derive(Debug, Clone, Default)]
pub struct ImaginationBuffers {
    members: Vec<usize>,
    particles: usize,
    inputs: Vec<f32>,
    outputs: Vec<f32>,
    env_action: Vec<f32>,
}

/// The ensemble, the task and the coding, seen by the planner as one
/// model.
pub struct Imagination<'a> {
    /// The learned dynamics.
    pub ensemble: &'a mut DynamicsEnsemble,
    /// The task's rules, or `None` when the reward is learned.
    pub rules: Option<TaskRules>,
    /// The action coding.
    pub coding: &'a ActionCoding,
    /// TS1 or TS∞.
    pub propagation: Propagation,
    /// Observation values.
    pub obs_dim: usize,
    /// Reused buffers.
    pub buffers: &'a mut ImaginationBuffers,
}

impl PlanningModel for Imagination<'_> {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    fn begin(&mut self, rows: usize, particles: usize, _rng: &mut Rng) {
        let members = self.ensemble.spec().members;
        let b = &mut *self.buffers;
        b.particles = particles.max(1);
        b.members.clear();
        b.members
            .extend((0..rows).map(|r| (r % b.particles) % members));
    }

    fn step(&mut self, step: ImaginedStep<'_>, rng: &mut Rng) -> Result<()> {
        let ImaginedStep {
            obs,
            actions,
            next_obs,
            rewards,
            terminal,
        } = step;
        let (o, d, f) = (
            self.obs_dim,
            self.coding.unit_dim(),
            self.coding.feature_dim(),
        );
        let rows = rewards.len();
        let members = self.ensemble.spec().members;
        let targets = self.ensemble.spec().targets;
        let b = &mut *self.buffers;
        if b.members.len() != rows {
            return Err(RlError::Invalid(format!(
                "an imagined step of {rows} rows after a begin of {}",
                b.members.len()
            )));
        }
        if self.propagation == Propagation::Ts1 {
            for m in b.members.iter_mut() {
                *m = rng.random_range(0..members);
            }
        }
        b.inputs.resize(rows * (o + f), 0.0);
        for ((input, s), a) in b
            .inputs
            .chunks_exact_mut(o + f)
            .zip(obs.chunks_exact(o))
            .zip(actions.chunks_exact(d))
        {
            input[..o].copy_from_slice(s);
            self.coding.features(a, &mut input[o..]);
        }
        b.outputs.resize(rows * targets, 0.0);
        self.ensemble
            .predict(&b.inputs, &b.members, rng, &mut b.outputs)?;
        b.env_action.resize(d, 0.0);
        for r in 0..rows {
            let delta = &b.outputs[r * targets..(r + 1) * targets];
            let (s, next) = (&obs[r * o..(r + 1) * o], &mut next_obs[r * o..(r + 1) * o]);
            for ((n, &x), &dx) in next.iter_mut().zip(s).zip(delta) {
                *n = x + dx;
            }
            match self.rules {
                Some(rules) => {
                    self.coding
                        .env_values(&actions[r * d..(r + 1) * d], &mut b.env_action);
                    rewards[r] = (rules.reward)(s, &b.env_action, next);
                    terminal[r] = rules.terminated.is_some_and(|t| t(next));
                }
                None => {
                    rewards[r] = f64::from(delta[o]);
                    terminal[r] = false;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_bins_split_the_unit_interval_evenly() {
        let bins: Vec<usize> = [-1.0, -0.34, -0.33, 0.0, 0.33, 0.34, 1.0]
            .iter()
            .map(|&u| ActionCoding::bin(3, u))
            .collect();
        assert_eq!(bins, vec![0, 0, 1, 1, 1, 2, 2]);
        let coding = ActionCoding::Discrete(3);
        let mut features = [9.0; 3];
        coding.features(&[0.9], &mut features);
        assert_eq!(features, [0.0, 0.0, 1.0]);
    }
}
