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
use drl_envs::snapshot::{Decoder, Encoder};
use drl_envs::{Space, VecAction};
use drl_nn::checkpoint::{Part, PartMut};
use std::path::Path;

/// What the trainer tells a learner at each call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Context {
    /// Env steps so far, over all envs (before the step in
    /// [`Learner::act`], after it in [`Learner::observe`] and
    /// [`Learner::update`]).
    pub global_step: u64,
    /// The run's length in env steps: what a [`crate::config::Horizon`] of
    /// `auto` spans.
    pub run_length: u64,
    /// Episodes finished so far, over all envs.
    pub episodes: u64,
}

impl Context {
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

/// An algorithm on the shared loop.
pub trait Learner {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;

    /// Its config, serialized (what a run's config.toml records).
    fn config(&self) -> Result<toml::Table>;

    /// The envs it steps at once (its `num_envs`, else 1).
    fn num_envs(&self) -> usize {
        1
    }

    /// The normalisation its config asks the loop for.
    fn normalization(&self) -> Normalization {
        Normalization::default()
    }

    /// Env steps per update cycle: a run is rounded up to a multiple of
    /// it, so that the last rollout is learned from (N·T for rollouts, N
    /// otherwise).
    fn steps_per_cycle(&self) -> u64 {
        self.num_envs() as u64
    }

    /// Exploring actions for the observations `obs` (`[N, obs_dim]`), into
    /// `actions` in the env's space.
    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()>;

    /// The outcome of the actions [`Learner::act`] chose last.
    fn observe(&mut self, step: &StepBatch<'_>, ctx: &Context) -> Result<()>;

    /// Learns if an update is due; writes its metrics (nothing when none ran).
    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()>;

    /// The greedy action for one observation.
    fn greedy(&mut self, obs: &[f32]) -> Result<PolicyAction>;

    /// A new episode begins for [`Learner::greedy`] (see
    /// [`crate::Agent::begin_episode`]).
    fn begin_episode(&mut self) {}

    /// Why it will not train further (a spent episode budget), if so.
    fn budget_spent(&self, ctx: &Context) -> Option<String> {
        let _ = ctx;
        None
    }

    /// The stores and optimizers a checkpoint holds, each under its prefix.
    fn parts(&self) -> Vec<Part<'_, f32>>;

    /// The same parts, to load into.
    fn parts_mut(&mut self) -> Vec<PartMut<'_, f32>>;

    /// The parameters were replaced by a load (`ctx` holds the restored
    /// counters): drop what was derived from them.
    fn loaded(&mut self, ctx: &Context);

    /// Appends the run state beside the parameters: generators, partial
    /// rollouts, n-step windows, the episode in progress — what a resumed
    /// run needs to continue as if it had not stopped ([`crate::run_state`]).
    fn save_state(&self, out: &mut Encoder) {
        let _ = out;
    }

    /// Restores what [`Learner::save_state`] wrote (after [`Learner::loaded`]).
    fn load_state(&mut self, input: &mut Decoder<'_>) -> Result<()> {
        let _ = input;
        Ok(())
    }

    /// The replay buffer, for the learners that keep one.
    fn replay(&self) -> Option<&crate::buffers::Replay> {
        None
    }

    /// The replay buffer, to restore into.
    fn replay_mut(&mut self) -> Option<&mut crate::buffers::Replay> {
        None
    }

    /// Writes the checkpoint: [`Learner::parts`] and the trainer's
    /// `metadata`, in one atomic file. Learners that keep something other
    /// than f32 networks (a Q table) write their own.
    fn save(&self, path: &Path, metadata: &[(&str, String)]) -> Result<()> {
        drl_nn::checkpoint::save_parts(path, &self.parts(), metadata)?;
        Ok(())
    }

    /// Reads what [`Learner::save`] wrote; nothing changes unless the whole
    /// file checks out.
    fn load(&mut self, path: &Path) -> Result<()> {
        drl_nn::checkpoint::load_parts(path, &mut self.parts_mut())?;
        Ok(())
    }

    /// The greedy policy as a grid, for tabular agents on a grid world.
    fn grid_policy(&self) -> Option<GridPolicy> {
        None
    }
}

/// Writes a learner's [`Learner::parts`] and [`Learner::parts_mut`] from
/// one list: `"prefix." => store_field, optimizer_field;` (the optimizer a
/// `Box<dyn Optimizer<f32>>`, or left out for a target network).
macro_rules! checkpoint_parts {
    ($($prefix:literal => $($store:ident).+ $(, $($opt:ident).+)?;)*) => {
        fn parts(&self) -> Vec<drl_nn::checkpoint::Part<'_, f32>> {
            vec![$(drl_nn::checkpoint::Part {
                prefix: $prefix,
                store: &self.$($store).+,
                optimizer: None $(.or(Some(self.$($opt).+.as_ref())))?,
            }),*]
        }

        fn parts_mut(&mut self) -> Vec<drl_nn::checkpoint::PartMut<'_, f32>> {
            vec![$(drl_nn::checkpoint::PartMut {
                prefix: $prefix,
                store: &mut self.$($store).+,
                optimizer: None $(.or(Some(self.$($opt).+.as_mut())))?,
            }),*]
        }
    };
}
pub(crate) use checkpoint_parts;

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
