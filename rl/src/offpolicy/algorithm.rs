//! What an off-policy algorithm supplies to the shell: its settings (the
//! buffer, the cadence, γ, τ), what the shell needs of it
//! ([`ReplaySpec`]), and its action choice and update ([`ReplayUpdate`]).

use super::ActOn;
use crate::buffers::{Batch, PrioritySettings};
use crate::config::config_struct;
use crate::error::Result;
use crate::learner::{Context, Metrics};
use crate::persist::Persist;
use drl_nn::init::Rng;

config_struct! {
    /// What every replay-based algorithm sets (SB3's `OffPolicyAlgorithm`):
    /// the buffer, when and how often to learn, the discount and the target
    /// update coefficient. DQN, DDPG, TD3 and SAC embed it in their configs;
    /// its defaults are SB3's SAC's, TD3's and DDPG's.
    /// A config literal starts from the algorithm's own group
    /// (`..DqnConfig::default().replay`), not from these.
    pub struct OffPolicySettings {
        /// Transitions the replay buffer holds.
        buffer_size: usize = 1_000_000 => positive,
        /// Env steps before the first update (uniform random actions for DDPG, TD3 and SAC).
        learning_starts: u64 = 100,
        /// Transitions per gradient step.
        batch_size: usize = 256 => count(crate::config::MAX_ITEMS),
        /// Discount factor γ.
        gamma: f64 = 0.99 => unit_interval,
        /// Target update coefficient τ: θ⁻ ← τθ + (1 − τ)θ⁻ (1: a copy).
        tau: f64 = 0.005 => unit_interval,
        /// Env steps between training rounds.
        train_freq: u64 = 1 => positive,
        /// Gradient steps per training round.
        gradient_steps: usize = 1 => up_to(crate::config::MAX_REPEATS),
    }
    also batch_fits_buffer;
}

impl OffPolicySettings {
    fn batch_fits_buffer(&self) -> Result<()> {
        crate::config::batch_fits(self.batch_size, self.buffer_size)
    }
}

/// How an algorithm acts: on discrete indices, or on [−1, 1]ᴰ mapped onto
/// a bounded box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionKind {
    /// One index of a discrete space (stored as one f32).
    Discrete,
    /// A point of [−1, 1]ᴰ for a box with finite bounds.
    Continuous,
}

/// What the shell's first `learning_starts` steps do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WarmUp {
    /// Uniform random actions (SB3's DDPG, TD3, SAC).
    Uniform,
    /// The algorithm's own exploration (CleanRL's DQN: ε-greedy from ε = 1).
    Explore,
}

/// What the shell needs of an algorithm, fixed when it is built.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplaySpec {
    /// The buffer, the cadence, γ and τ.
    pub settings: OffPolicySettings,
    /// How it acts.
    pub actions: ActionKind,
    /// Parallel envs.
    pub num_envs: usize,
    /// Steps n of the stored returns (1: one-step transitions).
    pub n_step: usize,
    /// Prioritized replay's settings (`None`: uniform sampling).
    pub priorities: Option<PrioritySettings>,
    /// The warm-up.
    pub warm_up: WarmUp,
    /// The names of the metrics [`ReplayUpdate::update`] writes, in order.
    pub metric_names: &'static [&'static str],
}

impl ReplaySpec {
    /// Continuous actions on one env, one-step uniform replay, a uniform
    /// warm-up: DDPG's, TD3's and SAC's.
    pub fn continuous(settings: OffPolicySettings, metric_names: &'static [&'static str]) -> Self {
        ReplaySpec {
            settings,
            actions: ActionKind::Continuous,
            num_envs: 1,
            n_step: 1,
            priorities: None,
            warm_up: WarmUp::Uniform,
            metric_names,
        }
    }
}

/// What one gradient step reports to the shell.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepReport {
    /// Each metric of [`ReplaySpec::metric_names`].
    pub metrics: Vec<f64>,
    /// The batch's TD errors, for prioritized replay (empty: none).
    pub td_errors: Vec<f32>,
}

/// An off-policy algorithm: its networks, optimizers, action choice and
/// update, run by [`OffPolicy`]. An action is one row of
/// [`ReplaySpec::actions`]'s width: an index as f32, or a point of
/// [−1, 1]ᴰ.
pub trait ReplayUpdate {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;
    /// Its config, serialized.
    fn config(&self) -> Result<toml::Table>;
    /// What the shell needs of it.
    fn spec(&self) -> ReplaySpec;
    /// The greedy action for one observation, into `out`.
    fn greedy(&mut self, on: ActOn<'_>, out: &mut [f32]) -> Result<()>;
    /// The exploring action for one observation, into `out`.
    fn explore(&mut self, on: ActOn<'_>, rng: &mut Rng, out: &mut [f32]) -> Result<()>;
    /// An action drawn from the policy for one observation, outside
    /// training (`predict(deterministic=False)`). A deterministic actor's
    /// is its greedy action, as in SB3; a stochastic policy samples.
    fn drawn(&mut self, on: ActOn<'_>, rng: &mut Rng, out: &mut [f32]) -> Result<()> {
        let _ = rng;
        self.greedy(on, out)
    }
    /// A new episode begins (resets temporally correlated noise).
    fn episode_start(&mut self) {}
    /// A round of gradient steps begins at `ctx` (an annealed learning
    /// rate); returns prioritized replay's β for its samples (1 without).
    fn begin_round(&mut self, ctx: &Context) -> Result<f64> {
        let _ = ctx;
        Ok(1.0)
    }
    /// One gradient step on `batch`, reported into `report`.
    fn update(&mut self, batch: &Batch, rng: &mut Rng, report: &mut StepReport) -> Result<()>;
    /// The metrics of a whole round, after its steps' means (ε).
    fn round_metrics(&self, metrics: &mut Metrics) {
        let _ = metrics;
    }
    /// After every vector step (env steps `before` to `ctx.global_step`),
    /// whether or not a round ran: periodic target copies.
    fn after_step(&mut self, before: u64, ctx: &Context) -> Result<()> {
        let _ = (before, ctx);
        Ok(())
    }
    /// What its checkpoint holds (networks, optimizers, exploration
    /// noise, the last metrics of a delayed update).
    fn persist(&mut self) -> Persist<'_>;
    /// The parameters were replaced (by a load): drop what was derived from them.
    fn parameters_changed(&mut self);
}
