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

mod actions;
mod algorithm;

pub use actions::{uniform_legal, ActOn, Mask, UnitBox};
pub use algorithm::{ActionKind, OffPolicySettings, ReplaySpec, ReplayUpdate, StepReport, WarmUp};

use crate::agent::PolicyAction;
use crate::buffers::{Batch, Replay, Transition};
use crate::error::Result;
use crate::learner::{
    crossed, discrete_actions, ActionBatch, Context, Learner, LoopShape, Metrics, PolicyQuery,
    StepBatch,
};
use crate::persist::Persist;
use crate::targets::{NStepTransition, NStepWindow};
use crate::trainer::{EnvSource, EnvSpaces, Trainer};
use actions::ActionAdapter;
use drl_nn::init::Rng;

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

/// The continuous-control learner `build((obs_dim, action_dim))` makes, on
/// envs from `env` (a bounded box action space) in the shared loop; the
/// replay buffer of `settings` is checked to fit in memory before
/// anything is built.
pub fn agent<L: ReplayUpdate>(
    settings: &OffPolicySettings,
    env: EnvSource,
    seed: u64,
    build: impl FnOnce((usize, usize)) -> Result<L>,
) -> Result<Trainer<OffPolicy<L>>> {
    Trainer::build(env, seed, |spaces| {
        let (obs_dim, action_dim) = (spaces.observation.flat_dim(), spaces.action.flat_dim());
        check_replay(settings.buffer_size, obs_dim, action_dim)?;
        let learner = build((obs_dim, action_dim))?;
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
