//! The one off-policy shell (SB3's `OffPolicyAlgorithm`): what DQN, DDPG,
//! TD3 and SAC share, written once.
//!
//! * Actions through an adapter: a discrete index (DQN), or a point of
//!   [−1, 1]ᴰ (a tanh output) mapped onto the env's own bounds by
//!   Gymnasium's `RescaleAction` arithmetic ([`UnitBox`]), so the replay
//!   buffer holds actions in [−1, 1] (as SB3 stores them). A box without
//!   finite bounds is an [`RlError::UnsupportedSpace`].
//! * The warm-up: uniform random actions for the first `learning_starts`
//!   steps (DDPG, TD3, SAC), or the algorithm's own exploration from the
//!   first step (DQN's ε-greedy, which starts at ε = 1).
//! * Storage: every transition, with its true next observation and
//!   `terminated` kept apart from `truncated`, through each env's n-step
//!   window ([`NStepWindow`], n = 1 for all but DQN's `n_step`) into the
//!   [`Replay`] buffer, uniform or prioritized.
//! * The update cadence, the one rule: once more than `learning_starts`
//!   steps are taken and a batch fits, every `train_freq` env steps,
//!   `gradient_steps` updates on sampled minibatches (prioritized replay's
//!   priorities set from each update's TD errors). The bootstrap targets
//!   are y = r + γᵏ·(1 − terminated)·V(s′), so a time-limit cut (Pendulum's
//!   200 steps) still bootstraps (Pardo et al. 2018).
//!
//! An algorithm is a [`ReplayUpdate`]: its networks, optimizers, action
//! choice and update; [`OffPolicy`] runs it as a [`Learner`]. Their
//! networks live in [`crate::networks`].

use crate::agent::PolicyAction;
use crate::buffers::{Batch, PrioritySettings, Replay, Transition};
use crate::config::config_struct;
use crate::error::{Result, RlError};
use crate::learner::{
    crossed, discrete_actions, ActionBatch, Context, Learner, LoopShape, Metrics, PolicyQuery,
    StepBatch,
};
use crate::persist::Persist;
use crate::targets::{NStepTransition, NStepWindow};
use crate::trainer::{EnvSource, EnvSpaces, Trainer};
use drl_envs::Space;
use drl_nn::init::{uniform01, Rng};
use rand::Rng as _;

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
enum ActionAdapter {
    /// Indices `0..n`.
    Discrete(usize),
    /// [−1, 1]ᴰ onto the box.
    Unit(UnitBox),
}

impl ActionAdapter {
    fn width(&self) -> usize {
        match self {
            ActionAdapter::Discrete(_) => 1,
            ActionAdapter::Unit(unit) => unit.dim(),
        }
    }

    /// A uniformly random row (among the legal actions `mask`).
    fn sample(&self, rng: &mut Rng, mask: Mask<'_>, out: &mut [f32]) {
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
    fn to_env(&self, chosen: &[f32], actions: &mut ActionBatch) {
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
    fn policy_action(&self, row: &[f32]) -> PolicyAction {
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

/// An off-policy algorithm on the shared loop (see the module doc).
pub struct OffPolicy<L> {
    learner: L,
    spec: ReplaySpec,
    actions: ActionAdapter,
    obs_dim: usize,
    replay: Replay,
    /// Each env's n-step window (only for n > 1).
    windows: Vec<NStepWindow>,
    rng: Rng,
    /// The last actions, `[N, width]`, as the buffer stores them.
    chosen: Vec<f32>,
    batch: Batch,
    report: StepReport,
    sums: Vec<f64>,
    completed: Vec<NStepTransition>,
}

impl<L: ReplayUpdate> OffPolicy<L> {
    /// Runs `learner` on the observations and actions of `spaces`; `rng`
    /// is its generator (exploration, replay sampling, target noise).
    pub fn new(learner: L, spaces: &EnvSpaces<'_>, rng: Rng) -> Result<OffPolicy<L>> {
        let spec = learner.spec();
        let actions = match spec.actions {
            ActionKind::Discrete => {
                ActionAdapter::Discrete(discrete_actions(learner.algo(), spaces)?)
            }
            ActionKind::Continuous => {
                ActionAdapter::Unit(UnitBox::of(learner.algo(), spaces.id, spaces.action)?)
            }
        };
        let obs_dim = spaces.observation.flat_dim();
        let width = actions.width();
        let s = &spec.settings;
        let windows = if spec.n_step > 1 {
            (0..spec.num_envs)
                .map(|_| NStepWindow::new(spec.n_step, s.gamma, obs_dim, width))
                .collect()
        } else {
            Vec::new()
        };
        Ok(OffPolicy {
            replay: Replay::new(s.buffer_size, obs_dim, width, spec.priorities),
            windows,
            rng,
            learner,
            report: StepReport {
                metrics: vec![0.0; spec.metric_names.len()],
                td_errors: Vec::new(),
            },
            sums: vec![0.0; spec.metric_names.len()],
            spec,
            actions,
            obs_dim,
            batch: Batch::default(),
            chosen: Vec::new(),
            completed: Vec::new(),
        })
    }

    /// The algorithm (networks and optimizers), for inspection.
    pub fn algorithm(&self) -> &L {
        &self.learner
    }

    /// The algorithm, to query (its Q values, say).
    pub fn algorithm_mut(&mut self) -> &mut L {
        &mut self.learner
    }

    /// Transitions in the replay buffer.
    pub fn replay_len(&self) -> usize {
        self.replay.len()
    }
}

/// The memory check of a replay buffer of `buffer_size` transitions of
/// `obs_dim` observations and `action_width` actions (before it is built).
pub fn check_replay(buffer_size: usize, obs_dim: usize, action_width: usize) -> Result<()> {
    let row = 2 * obs_dim + action_width + 4;
    let bytes = crate::memory::floats(&[buffer_size, row]);
    crate::memory::check("replay buffer", "buffer_size", bytes)
}

/// The continuous-control learner `build(obs_dim, action_dim)` makes, on
/// envs from `env` (a bounded box action space) in the shared loop; the
/// replay buffer of `settings` is checked to fit in memory before
/// anything is built.
pub fn agent<L: ReplayUpdate>(
    settings: &OffPolicySettings,
    build: impl FnOnce(usize, usize) -> Result<L>,
    env: EnvSource,
    seed: u64,
) -> Result<Trainer<OffPolicy<L>>> {
    Trainer::build(env, seed, |spaces| {
        let (obs_dim, action_dim) = (spaces.observation.flat_dim(), spaces.action.flat_dim());
        check_replay(settings.buffer_size, obs_dim, action_dim)?;
        let learner = build(obs_dim, action_dim)?;
        // A stream apart from the one that initialised the networks.
        OffPolicy::new(learner, spaces, drl_nn::init::rng(seed ^ 0x05ee_d0ff_901c))
    })
}

impl<L: ReplayUpdate> Learner for OffPolicy<L> {
    fn algo(&self) -> &'static str {
        self.learner.algo()
    }
    fn config(&self) -> Result<toml::Table> {
        self.learner.config()
    }
    /// Discrete actions take masks (DQN's masked choice and targets).
    fn shape(&self) -> LoopShape {
        LoopShape {
            takes_masks: self.spec.actions == ActionKind::Discrete,
            ..LoopShape::envs(self.spec.num_envs)
        }
    }

    /// As the warm-up says at first, then by the algorithm's exploration.
    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let w = self.actions.width();
        let n = obs.len() / self.obs_dim.max(1);
        self.chosen.resize(n * w, 0.0);
        let warming = self.spec.warm_up == WarmUp::Uniform
            && ctx.global_step < self.spec.settings.learning_starts;
        let a = ctx.masks.map_or(0, |m| m.len() / n.max(1));
        for (e, (row, chosen)) in obs
            .chunks_exact(self.obs_dim)
            .zip(self.chosen.chunks_exact_mut(w))
            .enumerate()
        {
            let mask = ctx.masks.map(|m| &m[e * a..(e + 1) * a]);
            if warming {
                self.actions.sample(&mut self.rng, mask, chosen);
            } else {
                self.learner.explore(
                    ActOn {
                        obs: row,
                        mask,
                        ctx: *ctx,
                    },
                    &mut self.rng,
                    chosen,
                )?;
            }
        }
        self.actions.to_env(&self.chosen, actions);
        Ok(())
    }

    /// Every transition, with its true next observation, into the buffer
    /// (through its env's n-step window when n > 1).
    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let (d, w) = (self.obs_dim, self.actions.width());
        let gamma = self.spec.settings.gamma;
        for e in 0..step.num_envs() {
            let obs = &step.obs[e * d..(e + 1) * d];
            let action = &self.chosen[e * w..(e + 1) * w];
            let next = &step.real_next_obs[e * d..(e + 1) * d];
            let (terminated, truncated) = (step.terminated[e], step.truncated[e]);
            let next_mask = step.next_masks.map(|m| {
                let a = m.len() / step.num_envs();
                &m[e * a..(e + 1) * a]
            });
            match self.windows.get_mut(e) {
                Some(window) => {
                    self.completed.clear();
                    let reward = step.rewards[e];
                    window.push(
                        obs,
                        action,
                        reward,
                        next,
                        terminated,
                        truncated,
                        &mut self.completed,
                    );
                    // Each completed transition ends at this step's next
                    // observation, whose mask this is.
                    for t in &self.completed {
                        self.replay.push(Transition {
                            next_mask,
                            ..t.as_stored()
                        });
                    }
                }
                None => self.replay.push(Transition {
                    obs,
                    action,
                    reward: step.rewards[e] as f32,
                    next_obs: next,
                    terminated,
                    truncated,
                    discount: gamma as f32,
                    next_mask,
                }),
            }
            if step.done(e) {
                self.learner.episode_start();
            }
        }
        Ok(())
    }

    /// The cadence rule (see the module doc), then the algorithm's
    /// after-step work.
    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let s = &self.spec.settings;
        let step = ctx.global_step;
        let before = step.saturating_sub(self.spec.num_envs as u64);
        let ready = step > s.learning_starts && self.replay.len() >= s.batch_size;
        if ready && crossed(before, step, s.train_freq) && s.gradient_steps > 0 {
            let (batch_size, steps) = (s.batch_size, s.gradient_steps);
            let beta = self.learner.begin_round(ctx)?;
            self.sums.fill(0.0);
            for _ in 0..steps {
                crate::interrupt::check()?;
                self.replay
                    .sample(batch_size, beta, &mut self.rng, &mut self.batch);
                self.report.td_errors.clear();
                self.learner
                    .update(&self.batch, &mut self.rng, &mut self.report)?;
                if let Replay::Prioritized(buffer) = &mut self.replay {
                    if !self.report.td_errors.is_empty() {
                        buffer.update_priorities(&self.batch.indices, &self.report.td_errors);
                    }
                }
                for (sum, v) in self.sums.iter_mut().zip(&self.report.metrics) {
                    *sum += v;
                }
            }
            for (name, sum) in self.spec.metric_names.iter().zip(&self.sums) {
                metrics.push(name, sum / steps as f64);
            }
            self.learner.round_metrics(metrics);
        }
        self.learner.after_step(before, ctx)
    }

    /// The greedy action in the env's own space (or the drawn one).
    fn predict(&mut self, query: &PolicyQuery<'_>, rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let mut out = Vec::new();
        let mut row = vec![0.0; self.actions.width()];
        let n = match self.actions {
            ActionAdapter::Discrete(n) => n,
            ActionAdapter::Unit(_) => 0,
        };
        let algo = self.learner.algo();
        for (obs, _, mask) in query.masked_rows(algo, self.obs_dim, n, true)? {
            let on = ActOn {
                obs,
                mask,
                ctx: Context::default(),
            };
            if query.deterministic {
                self.learner.greedy(on, &mut row)?;
            } else {
                self.learner.drawn(on, rng, &mut row)?;
            }
            out.push(self.actions.policy_action(&row));
        }
        Ok(out)
    }

    fn persist(&mut self) -> Persist<'_> {
        Persist::new()
            .with(self.learner.persist())
            .states([&mut self.rng, &mut self.chosen, &mut self.windows])
            .replay(&mut self.replay)
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.learner.parameters_changed();
        Ok(())
    }
}
