//! What the continuous-control off-policy agents — [`crate::ddpg`],
//! [`crate::td3`] and [`crate::sac`] — share, one place each.
//!
//! * Action rescaling ([`UnitBox`]). The policies act in [−1, 1]ᴰ (a tanh
//!   output), mapped onto the env's own bounds by Gymnasium's
//!   `RescaleAction` arithmetic, so the replay buffer holds actions in
//!   [−1, 1] (as SB3 stores them). An action space without finite bounds is
//!   an [`RlError::UnsupportedSpace`].
//! * The learner on the shared loop, [`OffPolicy`]: uniform random actions
//!   in [−1, 1]ᴰ for the first `learning_starts` steps, the algorithm's
//!   exploring action after them; every transition, with its true next
//!   observation and `terminated` kept apart from `truncated`, into the
//!   uniform [`Replay`] buffer; every `train_freq` steps, `gradient_steps`
//!   updates on minibatches drawn uniformly. The bootstrap targets of all
//!   three are y = r + γ·(1 − terminated)·V(s′), so a time-limit cut
//!   (Pendulum's 200 steps) still bootstraps (Pardo et al. 2018).
//! * Their networks live in [`crate::networks`]: the critics
//!   ([`Critics`]) and the deterministic tanh actor of DDPG and TD3.
//!
//! An algorithm is a [`ReplayUpdate`]: its networks, optimizers and
//! update; [`OffPolicy`] runs it as a [`Learner`].

use crate::agent::PolicyAction;
use crate::buffers::{Batch, Replay};
use crate::config::config_struct;
use crate::error::{Result, RlError};
use crate::learner::{crossed, ActionBatch, Context, Learner, Metrics, StepBatch};
pub use crate::networks::{deterministic_actor, Critics};
use crate::run_state::{decode_rng, encode_rng};
use crate::trainer::{EnvSource, Trainer};
use drl_envs::snapshot::{Decoder, Encoder};
use drl_envs::Space;
use drl_nn::checkpoint::{Part, PartMut};
use drl_nn::init::{uniform01, Rng};

config_struct! {
    /// What every replay-based algorithm sets (SB3's `OffPolicyAlgorithm`):
    /// the buffer, when and how often to learn, the discount and the target
    /// update coefficient. DQN, DDPG, TD3 and SAC embed it in their configs;
    /// its defaults are SB3's SAC's (rl-zoo's Pendulum-v1 settings for SAC).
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
    /// rl-zoo's Pendulum-v1 settings for SB3's DDPG and TD3: a 200k buffer,
    /// 10k warm-up steps, batch 256, γ 0.98, τ 0.005, one gradient step per
    /// env step.
    pub fn rl_zoo_pendulum() -> OffPolicySettings {
        OffPolicySettings {
            buffer_size: 200_000,
            learning_starts: 10_000,
            gamma: 0.98,
            ..OffPolicySettings::default()
        }
    }

    fn batch_fits_buffer(&self) -> Result<()> {
        crate::config::batch_fits(self.batch_size, self.buffer_size)
    }
}

/// An off-policy continuous-control algorithm: its networks, optimizers and
/// update, run by [`OffPolicy`]. Actions are in [−1, 1]ᴰ.
pub trait ReplayUpdate {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;
    /// Its config, serialized.
    fn config(&self) -> Result<toml::Table>;
    /// The settings of the shared learner.
    fn settings(&self) -> OffPolicySettings;
    /// The names of the metrics [`ReplayUpdate::update`] writes, in order.
    fn metric_names(&self) -> &'static [&'static str];
    /// The greedy action for one observation, into `out` (`[D]`).
    fn greedy(&mut self, obs: &[f32], out: &mut [f32]) -> Result<()>;
    /// The exploring action for one observation, into `out` (`[D]`, within
    /// [−1, 1]).
    fn explore(&mut self, obs: &[f32], rng: &mut Rng, out: &mut [f32]) -> Result<()>;
    /// A new episode begins (resets temporally correlated noise).
    fn episode_start(&mut self) {}
    /// One gradient step on `batch`; writes each metric of
    /// [`ReplayUpdate::metric_names`] into `metrics`.
    fn update(&mut self, batch: &Batch, rng: &mut Rng, metrics: &mut [f64]) -> Result<()>;
    /// The stores and optimizers a checkpoint holds, each under its prefix.
    fn parts(&self) -> Vec<Part<'_, f32>>;
    /// The same parts, to load into.
    fn parts_mut(&mut self) -> Vec<PartMut<'_, f32>>;
    /// The parameters were replaced (by a load): drop what was derived from them.
    fn parameters_changed(&mut self);
    /// Appends the state beside the parameters (exploration noise, the
    /// last metrics of a delayed update).
    fn save_state(&self, out: &mut Encoder) {
        let _ = out;
    }
    /// Restores what [`ReplayUpdate::save_state`] wrote.
    fn load_state(&mut self, input: &mut Decoder<'_>) -> Result<()> {
        let _ = input;
        Ok(())
    }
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

/// A continuous-control algorithm on the shared loop (see the module doc).
pub struct OffPolicy<L> {
    learner: L,
    settings: OffPolicySettings,
    unit: UnitBox,
    obs_dim: usize,
    replay: Replay,
    batch: Batch,
    rng: Rng,
    /// The last actions in [−1, 1]ᴰ, `[N, D]`, as the buffer stores them.
    chosen: Vec<f32>,
    step_metrics: Vec<f64>,
    sums: Vec<f64>,
}

impl<L: ReplayUpdate> OffPolicy<L> {
    /// Runs `learner` on observations of `obs_dim` values and actions of
    /// `space`; `seed` seeds its generator (exploration, replay sampling,
    /// target noise).
    pub fn new(
        learner: L,
        obs_dim: usize,
        space: &Space,
        env_id: &str,
        seed: u64,
    ) -> Result<OffPolicy<L>> {
        let settings = learner.settings();
        let unit = UnitBox::of(learner.algo(), env_id, space)?;
        let n_metrics = learner.metric_names().len();
        Ok(OffPolicy {
            replay: Replay::new(settings.buffer_size, obs_dim, unit.dim(), None),
            // A stream apart from the one that initialised the networks.
            rng: drl_nn::init::rng(seed ^ 0x05ee_d0ff_901c),
            learner,
            settings,
            unit,
            obs_dim,
            batch: Batch::default(),
            chosen: Vec::new(),
            step_metrics: vec![0.0; n_metrics],
            sums: vec![0.0; n_metrics],
        })
    }

    /// The algorithm (networks and optimizers), for inspection.
    pub fn algorithm(&self) -> &L {
        &self.learner
    }

    /// Transitions in the replay buffer.
    pub fn replay_len(&self) -> usize {
        self.replay.len()
    }
}

/// The learner `build(obs_dim, action_dim)` makes, on envs from `env` (a
/// bounded box action space) in the shared loop; the replay buffer of
/// `settings` is checked to fit in memory before anything is built.
pub fn agent<L: ReplayUpdate>(
    settings: &OffPolicySettings,
    build: impl FnOnce(usize, usize) -> Result<L>,
    env: EnvSource,
    seed: u64,
) -> Result<Trainer<OffPolicy<L>>> {
    let (obs_space, action_space) = env.spaces()?;
    let obs_dim = obs_space.flat_dim();
    let row = 2 * obs_dim + action_space.flat_dim() + 4;
    let bytes = crate::memory::floats(&[settings.buffer_size, row]);
    crate::memory::check("replay buffer", "buffer_size", bytes)?;
    let learner = build(obs_dim, action_space.flat_dim())?;
    let learner = OffPolicy::new(learner, obs_dim, &action_space, env.id(), seed)?;
    Trainer::with_learner(learner, env, seed)
}

impl<L: ReplayUpdate> Learner for OffPolicy<L> {
    fn algo(&self) -> &'static str {
        self.learner.algo()
    }
    fn config(&self) -> Result<toml::Table> {
        self.learner.config()
    }

    /// Uniformly at first, then by the algorithm's exploration.
    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let d = self.unit.dim();
        let n = obs.len() / self.obs_dim.max(1);
        self.chosen.resize(n * d, 0.0);
        actions.continuous.resize(n * d, 0.0);
        for (row, unit) in obs
            .chunks_exact(self.obs_dim)
            .zip(self.chosen.chunks_exact_mut(d))
        {
            if ctx.global_step < self.settings.learning_starts {
                for a in unit.iter_mut() {
                    *a = (2.0 * uniform01(&mut self.rng) - 1.0) as f32;
                }
            } else {
                self.learner.explore(row, &mut self.rng, unit)?;
            }
        }
        for (unit, out) in self
            .chosen
            .chunks_exact(d)
            .zip(actions.continuous.chunks_exact_mut(d))
        {
            self.unit.to_env(unit, out);
        }
        Ok(())
    }

    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let (d, a) = (self.obs_dim, self.unit.dim());
        for e in 0..step.num_envs() {
            self.replay.push_one(
                &step.obs[e * d..(e + 1) * d],
                &self.chosen[e * a..(e + 1) * a],
                step.rewards[e] as f32,
                &step.real_next_obs[e * d..(e + 1) * d],
                (step.terminated[e], step.truncated[e]),
                self.settings.gamma as f32,
            );
            if step.done(e) {
                self.learner.episode_start();
            }
        }
        Ok(())
    }

    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let s = self.settings.clone();
        let before = ctx.global_step.saturating_sub(1);
        let ready = ctx.global_step > s.learning_starts && self.replay.len() >= s.batch_size;
        if !(ready && crossed(before, ctx.global_step, s.train_freq)) || s.gradient_steps == 0 {
            return Ok(());
        }
        self.sums.fill(0.0);
        for _ in 0..s.gradient_steps {
            crate::interrupt::check()?;
            self.replay
                .sample(s.batch_size, 1.0, &mut self.rng, &mut self.batch);
            self.learner
                .update(&self.batch, &mut self.rng, &mut self.step_metrics)?;
            for (sum, v) in self.sums.iter_mut().zip(&self.step_metrics) {
                *sum += v;
            }
        }
        for (name, sum) in self.learner.metric_names().iter().zip(&self.sums) {
            metrics.push(name, sum / s.gradient_steps as f64);
        }
        Ok(())
    }

    /// The greedy action in the env's own bounds.
    fn greedy(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        let mut unit = vec![0.0; self.unit.dim()];
        self.learner.greedy(obs, &mut unit)?;
        let mut action = vec![0.0; unit.len()];
        self.unit.to_env(&unit, &mut action);
        Ok(PolicyAction::Continuous(action))
    }

    fn parts(&self) -> Vec<Part<'_, f32>> {
        self.learner.parts()
    }
    fn parts_mut(&mut self) -> Vec<PartMut<'_, f32>> {
        self.learner.parts_mut()
    }
    fn loaded(&mut self, _ctx: &Context) {
        self.learner.parameters_changed();
    }

    fn save_state(&self, out: &mut Encoder) {
        encode_rng(&self.rng, out);
        out.f32s(&self.chosen);
        self.learner.save_state(out);
    }

    fn load_state(&mut self, input: &mut Decoder<'_>) -> Result<()> {
        self.rng = decode_rng(input)?;
        self.chosen = input.f32s(None, "actions")?;
        self.learner.load_state(input)
    }

    fn replay(&self) -> Option<&Replay> {
        Some(&self.replay)
    }

    fn replay_mut(&mut self) -> Option<&mut Replay> {
        Some(&mut self.replay)
    }
}
