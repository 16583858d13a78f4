//! What an algorithm supplies to the one training loop ([`crate::Trainer`]):
//! how it acts, what it stores, when and how it updates, and what its
//! checkpoint holds. Everything every algorithm shares — the envs, seeding,
//! the step and episode counters, episode statistics, the reporting
//! cadence, stop requests, the non-finite check, normalisation and the
//! checkpoint's counters — stays in the trainer.
//!
//! The trainer calls, for every vector step of its N envs:
//!
//! 1. [`Learner::act`] on the current observations `[N, obs_dim]`,
//! 2. steps the envs with the actions it wrote,
//! 3. [`Learner::observe`] with the step's rewards, flags and next
//!    observations (the true last observation where an episode ended),
//! 4. [`Learner::update`], which learns when it is due and writes its
//!    metrics.

use crate::agent::{GridPolicy, PolicyAction};
use crate::error::Result;
use crate::persist::Persist;
use drl_envs::{Space, VecAction};
use drl_nn::init::Rng;

/// What the trainer tells a learner at each call.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Context<'a> {
    /// Env steps so far, over all envs (before the step in
    /// [`Learner::act`], after it in [`Learner::observe`] and
    /// [`Learner::update`]).
    pub global_step: u64,
    /// The run's length in env steps: what a [`crate::config::Horizon`] of
    /// `auto` spans.
    pub run_length: u64,
    /// Episodes finished so far, over all envs.
    pub episodes: u64,
    /// In [`Learner::act`], the legal actions of each observation, `[N, n]`,
    /// when the env masks its actions (`None`: all are legal).
    pub masks: Option<&'a [bool]>,
}

impl Context<'_> {
    /// The span of a schedule in env steps (the one run-length rule).
    pub fn horizon(&self, horizon: crate::config::Horizon) -> u64 {
        horizon.resolve(self.run_length).max(1)
    }
}

/// Whether a periodic event with period `every` fell between env steps
/// `before` (exclusive) and `after` (inclusive): `after % every == 0` when
/// one step is taken at a time, and the same cadence for N envs at once.
pub fn crossed(before: u64, after: u64, every: u64) -> bool {
    every > 0 && after / every > before / every
}

/// Why a learner with an episode budget of `budget` stops (its
/// [`Learner::budget_spent`]), once `ctx` has counted that many episodes.
pub fn episode_budget_spent(ctx: &Context, budget: u64) -> Option<String> {
    (ctx.episodes >= budget).then(|| {
        format!(
            "its episode budget is spent ({} of episodes = {budget}; raise it with --set episodes=N)",
            ctx.episodes
        )
    })
}

/// The number of actions of a discrete action space, or the error that
/// `algo` cannot act in the env.
pub fn discrete_actions(algo: &'static str, spaces: &crate::EnvSpaces<'_>) -> Result<usize> {
    match spaces.action {
        Space::Discrete { n } if *n > 0 => Ok(*n),
        other => Err(crate::RlError::UnsupportedSpace {
            algo,
            env: spaces.id.to_string(),
            space: format!("its action space is {}", other.describe()),
        }),
    }
}

/// The number of states of a one-hot observation space (a flat box of
/// zeros and ones), or the error that `algo` needs one.
pub fn one_hot_states(algo: &'static str, spaces: &crate::EnvSpaces<'_>) -> Result<usize> {
    let space = spaces.observation;
    match space {
        Space::Box { low, high, shape }
            if shape.len() == 1
                && shape[0] > 0
                && low.iter().all(|&v| v == 0.0)
                && high.iter().all(|&v| v == 1.0) =>
        {
            Ok(space.flat_dim())
        }
        other => Err(crate::RlError::UnsupportedSpace {
            algo,
            env: spaces.id.to_string(),
            space: format!(
                "its observations are {} (it needs one-hot states)",
                other.describe()
            ),
        }),
    }
}

/// The actions of one vector step, written by [`Learner::act`] in the env's
/// own space (discrete indices, or continuous values within its bounds).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ActionBatch {
    /// One index per env, for a discrete action space.
    pub discrete: Vec<usize>,
    /// `[N, action_dim]` row-major, for a box action space.
    pub continuous: Vec<f32>,
}

impl ActionBatch {
    /// The actions as the vector env takes them, for an env of `space`.
    pub fn as_vec_action(&self, space: &Space) -> VecAction<'_> {
        match space {
            Space::Discrete { .. } => VecAction::Discrete(&self.discrete),
            Space::MultiDiscrete { .. } => VecAction::MultiDiscrete(&self.discrete),
            Space::Box { .. } => VecAction::Continuous(&self.continuous),
        }
    }
}

/// One vector step of N envs, as the learner sees it.
#[derive(Debug, Clone, Copy)]
pub struct StepBatch<'a> {
    /// The observations the actions were chosen on, `[N, obs_dim]`.
    pub obs: &'a [f32],
    /// The rewards (normalised when the run normalises rewards), `[N]`.
    pub rewards: &'a [f64],
    /// Whether each env reached a terminal state.
    pub terminated: &'a [bool],
    /// Whether each env was cut short (a time limit).
    pub truncated: &'a [bool],
    /// The observation each action led to, `[N, obs_dim]`: where an episode
    /// ended, its last observation (CleanRL's `real_next_obs`), for
    /// bootstrapping.
    pub real_next_obs: &'a [f32],
    /// The observations the next actions will be chosen on, `[N, obs_dim]`:
    /// where an episode ended, the first of the next one.
    pub next_obs: &'a [f32],
    /// For a multi-agent env ([`drl_envs::JointEnv`]): each agent's own
    /// reward, `[N, K]` (never normalised); empty otherwise.
    pub agent_rewards: &'a [f64],
    /// For a learner that takes masks, on an env that masks its actions:
    /// the legal actions in each `real_next_obs`, `[N, A]` (all legal where
    /// the episode ended: a terminal state is not bootstrapped, and a
    /// truncated one's mask went with the reset).
    pub next_masks: Option<&'a [bool]>,
}

impl StepBatch<'_> {
    /// The number of envs.
    pub fn num_envs(&self) -> usize {
        self.rewards.len()
    }

    /// Whether env `e`'s episode ended at this step.
    pub fn done(&self, e: usize) -> bool {
        self.terminated[e] || self.truncated[e]
    }
}

/// Named scalars of one update (losses, Q values, ε, …), written by
/// [`Learner::update`]; the trainer checks them, averages them over its
/// reporting interval and reports them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metrics {
    entries: Vec<(&'static str, f64)>,
}

impl Metrics {
    /// Records one metric of this update.
    pub fn push(&mut self, name: &'static str, value: f64) {
        self.entries.push((name, value));
    }

    /// The metrics recorded, in order.
    pub fn entries(&self) -> &[(&'static str, f64)] {
        &self.entries
    }

    /// Whether none were recorded (no update ran).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Forgets them, keeping the allocation.
    pub fn clear(&mut self) {
        self.entries.clear();
    }
}

/// Observation and reward normalisation inside the loop (SB3's
/// `VecNormalize`), as an algorithm's config asks for it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Normalization {
    /// Normalise observations by running mean and variance.
    pub obs: bool,
    /// Scale rewards by the running std of the discounted return.
    pub reward: bool,
    /// The discount of that return.
    pub gamma: f64,
}

/// How the loop runs a learner: its envs, its update cycle and the
/// normalisation its config asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopShape {
    /// The envs it steps at once (its `num_envs`).
    pub num_envs: usize,
    /// Env steps per update cycle: a run is rounded up to a multiple of
    /// it, so that the last rollout is learned from (N·T for rollouts, N
    /// otherwise).
    pub steps_per_cycle: u64,
    /// The normalisation its config asks the loop for.
    pub normalization: Normalization,
    /// Whether it takes action masks ([`Context::masks`]): an env that
    /// masks its actions is refused by a learner that does not, before it
    /// could take an illegal action.
    pub takes_masks: bool,
}

impl LoopShape {
    /// `num_envs` envs, one vector step per cycle, no normalisation, no
    /// masks.
    pub fn envs(num_envs: usize) -> LoopShape {
        LoopShape {
            num_envs,
            steps_per_cycle: num_envs as u64,
            normalization: Normalization::default(),
            takes_masks: false,
        }
    }
}

impl Default for LoopShape {
    fn default() -> LoopShape {
        LoopShape::envs(1)
    }
}

/// What a policy is asked outside training (evaluation, deployment,
/// Python's `predict`): a batch of observations and, per row, whether it
/// starts an episode. New inputs (action masks now, recurrent states
/// later) are fields here, so that the trait does not change for them.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct PolicyQuery<'a> {
    /// The observations, `[B, obs_dim]` row-major.
    pub obs: &'a [f32],
    /// Whether each row is the first observation of an episode, `[B]`:
    /// policies that keep something across an episode's steps (a plan, a
    /// current option or goal) start afresh there.
    pub episode_start: &'a [bool],
    /// The legal actions per row, `[B, num_actions]`, when the env masks
    /// its actions; `None`: every action is legal.
    pub masks: Option<&'a [bool]>,
    /// The greedy action (true), or one drawn from the policy as it
    /// explores, without changing what training would do next (false).
    pub deterministic: bool,
}

impl<'a> PolicyQuery<'a> {
    /// The greedy actions for `obs` (`[B, obs_dim]`), with the episode
    /// starts `episode_start` (`[B]`).
    pub fn greedy(obs: &'a [f32], episode_start: &'a [bool]) -> PolicyQuery<'a> {
        PolicyQuery {
            obs,
            episode_start,
            masks: None,
            deterministic: true,
        }
    }

    /// The same query with each row's legal actions.
    pub fn with_masks(self, masks: &'a [bool]) -> PolicyQuery<'a> {
        PolicyQuery {
            masks: Some(masks),
            ..self
        }
    }

    /// The same query, asking for actions drawn from the policy.
    pub fn stochastic(self) -> PolicyQuery<'a> {
        PolicyQuery {
            deterministic: false,
            ..self
        }
    }

    /// The rows (observation, episode start) of observations of `obs_dim`
    /// values, or the error for what `algo` cannot answer: masks, a
    /// drawn action where it acts greedily only, rows that do not fit.
    pub fn rows(
        &self,
        algo: &'static str,
        obs_dim: usize,
        samples: bool,
    ) -> Result<impl Iterator<Item = (&'a [f32], bool)> + 'a> {
        if self.masks.is_some() {
            return Err(refusal(format!("{algo} does not take action masks")));
        }
        Ok(self
            .masked_rows(algo, obs_dim, 0, samples)?
            .map(|(obs, start, _)| (obs, start)))
    }

    /// The rows with each row's legal actions among `num_actions` (`None`
    /// where the query has no masks), for the policies that take masks.
    pub fn masked_rows(
        &self,
        algo: &'static str,
        obs_dim: usize,
        num_actions: usize,
        samples: bool,
    ) -> Result<impl Iterator<Item = QueryRow<'a>> + 'a> {
        if !self.deterministic && !samples {
            return Err(refusal(format!(
                "{algo} acts greedily outside training (ask for deterministic actions)"
            )));
        }
        let rows = self.episode_start.len();
        if obs_dim == 0 || self.obs.len() != rows * obs_dim {
            return Err(refusal(format!(
                "{} observation values for {rows} rows of {obs_dim}",
                self.obs.len()
            )));
        }
        if let Some(masks) = self.masks {
            if num_actions == 0 || masks.len() != rows * num_actions {
                return Err(refusal(format!(
                    "{} mask flags for {rows} rows of {num_actions} actions",
                    masks.len()
                )));
            }
        }
        let masks = self.masks.map(|m| m.chunks_exact(num_actions.max(1)));
        let mut masks = masks.into_iter().flatten();
        Ok(self
            .obs
            .chunks_exact(obs_dim)
            .zip(self.episode_start.iter().copied())
            .map(move |(obs, start)| (obs, start, masks.next())))
    }

    /// The one row of a query to a policy that carries something across an
    /// episode's steps inside itself (a plan, a current goal or option):
    /// it follows one episode at a time.
    pub fn single(
        &self,
        algo: &'static str,
        obs_dim: usize,
        samples: bool,
    ) -> Result<(&'a [f32], bool)> {
        let mut rows = self.rows(algo, obs_dim, samples)?;
        match (rows.next(), rows.next()) {
            (Some(row), None) => Ok(row),
            _ => Err(crate::RlError::Config {
                key: "predict".into(),
                message: format!(
                    "{algo} follows one episode at a time: ask for one observation per call, not {}",
                    self.episode_start.len()
                ),
            }),
        }
    }
}

/// One row of a [`PolicyQuery`]: the observation, whether it starts an
/// episode, and its legal actions (when the query has masks).
pub type QueryRow<'a> = (&'a [f32], bool, Option<&'a [bool]>);

/// A query a policy cannot answer, as an error naming `predict`.
fn refusal(message: String) -> crate::RlError {
    crate::RlError::Config {
        key: "predict".into(),
        message,
    }
}

/// An algorithm on the shared loop.
pub trait Learner {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;

    /// Its config, serialized (what a run's config.toml records).
    fn config(&self) -> Result<toml::Table>;

    /// How the loop runs it (one env, no normalisation unless it says).
    fn shape(&self) -> LoopShape {
        LoopShape::default()
    }

    /// Exploring actions for the observations `obs` (`[N, obs_dim]`), into
    /// `actions` in the env's space.
    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()>;

    /// The outcome of the actions [`Learner::act`] chose last.
    fn observe(&mut self, step: &StepBatch<'_>, ctx: &Context) -> Result<()>;

    /// Learns if an update is due; writes its metrics (nothing when none ran).
    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()>;

    /// The policy's actions for `query`, one per row; drawn actions draw
    /// from `rng`. Training is unaffected: the run's generators and buffers
    /// are not touched.
    fn predict(&mut self, query: &PolicyQuery<'_>, rng: &mut Rng) -> Result<Vec<PolicyAction>>;

    /// Why it will not train further (a spent episode budget), if so.
    fn budget_spent(&self, ctx: &Context) -> Option<String> {
        let _ = ctx;
        None
    }

    /// What its checkpoint holds: networks, tables, run state, replay
    /// buffers ([`crate::persist`]). The trainer writes and reads them.
    fn persist(&mut self) -> Persist<'_>;

    /// Everything [`Learner::persist`] lists was replaced by a load (`ctx`
    /// holds the restored counters): drop what was derived from it.
    fn loaded(&mut self, ctx: &Context) -> Result<()> {
        let _ = ctx;
        Ok(())
    }

    /// The greedy policy as a grid, for tabular agents on a grid world.
    fn grid_policy(&self) -> Option<GridPolicy> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::crossed;

    #[test]
    fn crossed_is_the_modulo_rule_for_one_env_and_its_cadence_for_many() {
        let one: Vec<u64> = (0..20).filter(|&s| crossed(s, s + 1, 4)).collect();
        assert_eq!(one, vec![3, 7, 11, 15, 19]);
        // Eight envs, an event every 10 steps: once per 10 steps on average.
        let many = (0..100u64)
            .filter(|&k| crossed(8 * k, 8 * (k + 1), 10))
            .count();
        assert_eq!(many, 80);
        assert!(!crossed(0, 100, 0));
    }
}
