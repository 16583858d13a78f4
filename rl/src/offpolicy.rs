//! What the continuous-control off-policy agents — [`crate::ddpg`],
//! [`crate::td3`] and [`crate::sac`] — share, one place each.
//!
//! * Action rescaling. The policies act in [−1, 1]ᴰ (a tanh output); the
//!   env is wrapped in [`RescaleAction`] onto its own bounds, so the replay
//!   buffer holds actions in [−1, 1] (as SB3 stores them) and the greedy
//!   action handed out by [`Agent::act`] is mapped by the same wrapper's
//!   [`RescaleAction::to_inner`]. An action space without finite bounds is
//!   an [`RlError::UnsupportedSpace`].
//! * The loop, [`OffPolicyAgent`]: uniform random actions in [−1, 1]ᴰ for
//!   the first `learning_starts` steps, the learner's exploring action after
//!   them; every transition, with its true next observation and
//!   `terminated` kept apart from `truncated`, into the uniform
//!   [`ReplayBuffer`]; every `train_freq` steps, `gradient_steps` updates on
//!   minibatches drawn uniformly. The bootstrap targets of all three are
//!   y = r + γ·(1 − terminated)·V(s′), so a time-limit cut (Pendulum's 200
//!   steps) still bootstraps (Pardo et al. 2018).
//! * The networks: [`Critics`], one Q(s, a) network or the twin pair of TD3
//!   and SAC in one store (so one optimizer steps both, as CleanRL's
//!   `q_optimizer`), each an MLP on the concatenation [s, a]; the
//!   deterministic tanh actor of DDPG and TD3 ([`deterministic_actor`]);
//!   and the inference path for acting ([`ActingTape`]: parameters bound
//!   once per update, then a tape rewind per action).
//!
//! An algorithm is a [`ContinuousLearner`]: its networks, optimizers and
//! update; [`OffPolicyAgent`] runs it as an [`Agent`].

use crate::agent::{load_checkpoint_parts, save_checkpoint_parts, Agent, PolicyAction};
use crate::buffers::{Batch, ReplayBuffer};
use crate::config::{out_of_range, Hyperparameter};
use crate::error::{Result, RlError};
use crate::report::Reporter;
use drl_autograd::{Tape, TapeMark, Tensor, Var};
use drl_envs::wrappers::RescaleAction;
use drl_envs::{Action, Env, Space};
use drl_nn::checkpoint::{Part, PartMut};
use drl_nn::init::{uniform01, Rng};
use drl_nn::{Activation, Bound, Mlp, Optimizer, ParamStore, Sequential};
use std::path::Path;

/// The settings of the shared loop, from an algorithm's config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSettings {
    /// Transitions the replay buffer holds.
    pub buffer_size: usize,
    /// Env steps of uniform random actions before the first update.
    pub learning_starts: u64,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Env steps between training rounds.
    pub train_freq: u64,
    /// Gradient steps per training round.
    pub gradient_steps: usize,
    /// The discount γ stored with each transition.
    pub gamma: f64,
}

impl LoopSettings {
    /// Checks the ranges every off-policy config shares.
    pub fn check(&self, tau: f64) -> Result<()> {
        for (key, v) in [
            ("buffer_size", self.buffer_size as f64),
            ("batch_size", self.batch_size as f64),
            ("train_freq", self.train_freq as f64),
        ] {
            if v <= 0.0 {
                return Err(out_of_range(key, format!("must be positive, got {v}")));
            }
        }
        if self.batch_size > self.buffer_size {
            return Err(out_of_range(
                "batch_size",
                format!(
                    "{} is more than the buffer holds (buffer_size {})",
                    self.batch_size, self.buffer_size
                ),
            ));
        }
        for (key, v) in [("gamma", self.gamma), ("tau", tau)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(out_of_range(key, format!("must be in [0, 1], got {v}")));
            }
        }
        Ok(())
    }
}

/// An off-policy continuous-control algorithm: its networks, optimizers and
/// update, driven by [`OffPolicyAgent`]. Actions are in [−1, 1]ᴰ.
pub trait ContinuousLearner {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;
    /// Its fully resolved hyperparameters.
    fn hyperparameters(&self) -> Vec<Hyperparameter>;
    /// The settings of the shared loop.
    fn settings(&self) -> LoopSettings;
    /// The names of the metrics [`ContinuousLearner::update`] writes, in order.
    fn metric_names(&self) -> &'static [&'static str];
    /// The greedy action for one observation, into `out` (`[D]`).
    fn greedy(&mut self, obs: &[f32], out: &mut [f32]) -> Result<()>;
    /// The exploring action for one observation, into `out` (`[D]`, within
    /// [−1, 1]).
    fn explore(&mut self, obs: &[f32], rng: &mut Rng, out: &mut [f32]) -> Result<()>;
    /// A new episode begins (resets temporally correlated noise).
    fn episode_start(&mut self) {}
    /// One gradient step on `batch`; writes each metric of
    /// [`ContinuousLearner::metric_names`] into `metrics`. Errors with
    /// [`RlError::NonFinite`] when a loss diverges (`step` says when).
    fn update(
        &mut self,
        batch: &Batch,
        rng: &mut Rng,
        step: u64,
        metrics: &mut [f64],
    ) -> Result<()>;
    /// The stores and optimizers a checkpoint holds, each under its prefix.
    fn parts(&self) -> Vec<Part<'_, f32>>;
    /// The same parts, to load into.
    fn parts_mut(&mut self) -> Vec<PartMut<'_, f32>>;
    /// The parameters were replaced (by a load): drop what was derived from them.
    fn parameters_changed(&mut self);
}

/// Builds the env of `env_id` wrapped so that the agent acts in [−1, 1]ᴰ,
/// or an error naming `algo` when its action space is not a bounded box.
pub fn unit_box_env(algo: &'static str, env_id: &str) -> Result<RescaleAction<Box<dyn Env>>> {
    let env = drl_envs::make(env_id)?;
    let unsupported = |space: &Space| RlError::UnsupportedSpace {
        algo,
        env: env_id.to_string(),
        space: space.describe(),
    };
    match env.action_space() {
        Space::Box { low, high, .. }
            if !low.is_empty() && low.iter().chain(high).all(|v| v.is_finite()) => {}
        other => return Err(unsupported(other)),
    }
    let space = env.action_space().clone();
    RescaleAction::new(env, -1.0, 1.0).map_err(|_| unsupported(&space))
}

/// An off-policy agent on one env: the shared loop around a learner.
pub struct OffPolicyAgent<L> {
    learner: L,
    settings: LoopSettings,
    env_id: String,
    env: RescaleAction<Box<dyn Env>>,
    low: Vec<f32>,
    high: Vec<f32>,
    seed: u64,
    obs_dim: usize,
    replay: ReplayBuffer,
    batch: Batch,
    rng: Rng,
    global_step: u64,
    episodes: u64,
    // Episode in progress.
    started: bool,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    action: Vec<f32>,
    episode_return: f64,
    episode_length: usize,
    // Metrics since the last report.
    metrics: Vec<f64>,
    metric_sums: Vec<f64>,
    metric_count: usize,
    report: Vec<(&'static str, f64)>,
}

/// Env steps between two rows of update metrics.
const REPORT_EVERY: u64 = 100;

impl<L: ContinuousLearner> OffPolicyAgent<L> {
    /// Runs `learner` on `env` (built by [`unit_box_env`]); `seed` seeds the
    /// first reset and the agent's generator (exploration, replay sampling,
    /// target noise).
    pub fn new(
        learner: L,
        env: RescaleAction<Box<dyn Env>>,
        env_id: &str,
        seed: u64,
    ) -> Result<OffPolicyAgent<L>> {
        let settings = learner.settings();
        let (low, high) = match env.inner().action_space() {
            Space::Box { low, high, .. } => (low.clone(), high.clone()),
            other => {
                return Err(RlError::UnsupportedSpace {
                    algo: learner.algo(),
                    env: env_id.to_string(),
                    space: other.describe(),
                })
            }
        };
        let obs_dim = env.obs_dim();
        let action_dim = low.len();
        let n_metrics = learner.metric_names().len();
        Ok(OffPolicyAgent {
            replay: ReplayBuffer::new(settings.buffer_size, obs_dim, action_dim),
            // A stream apart from the one that initialised the networks.
            rng: drl_nn::init::rng(seed ^ 0x05ee_d0ff_901c),
            learner,
            settings,
            env_id: env_id.to_string(),
            env,
            low,
            high,
            seed,
            obs_dim,
            batch: Batch::default(),
            global_step: 0,
            episodes: 0,
            started: false,
            obs: vec![0.0; obs_dim],
            next_obs: vec![0.0; obs_dim],
            action: vec![0.0; action_dim],
            episode_return: 0.0,
            episode_length: 0,
            metrics: vec![0.0; n_metrics],
            metric_sums: vec![0.0; n_metrics],
            metric_count: 0,
            report: Vec::with_capacity(n_metrics),
        })
    }

    /// The learner (networks and optimizers), for inspection.
    pub fn learner(&self) -> &L {
        &self.learner
    }

    /// Transitions in the replay buffer.
    pub fn replay_len(&self) -> usize {
        self.replay.len()
    }

    fn report_metrics(&mut self, reporter: &mut dyn Reporter) {
        if self.metric_count == 0 {
            return;
        }
        let n = self.metric_count as f64;
        self.report.clear();
        for (name, sum) in self.learner.metric_names().iter().zip(&self.metric_sums) {
            self.report.push((name, sum / n));
        }
        reporter.update(self.global_step, &self.report);
        self.metric_sums.fill(0.0);
        self.metric_count = 0;
    }
}

impl<L: ContinuousLearner> Agent for OffPolicyAgent<L> {
    fn algo(&self) -> &'static str {
        self.learner.algo()
    }
    fn env_id(&self) -> &str {
        &self.env_id
    }
    fn hyperparameters(&self) -> Vec<Hyperparameter> {
        self.learner.hyperparameters()
    }
    fn global_step(&self) -> u64 {
        self.global_step
    }

    fn train(&mut self, until_step: u64, reporter: &mut dyn Reporter) -> Result<()> {
        if !self.started {
            self.env.reset(Some(self.seed), &mut self.obs)?;
            self.learner.episode_start();
            self.started = true;
        }
        let s = self.settings;
        while self.global_step < until_step && !reporter.should_stop() {
            // Act: uniformly at first, then by the learner's exploration.
            if self.global_step < s.learning_starts {
                for a in &mut self.action {
                    *a = (2.0 * uniform01(&mut self.rng) - 1.0) as f32;
                }
            } else {
                self.learner
                    .explore(&self.obs, &mut self.rng, &mut self.action)?;
            }
            let step = self
                .env
                .step(Action::Continuous(&self.action), &mut self.next_obs)?;
            self.global_step += 1;
            self.episode_return += step.reward;
            self.episode_length += 1;
            self.replay.push(
                &self.obs,
                &self.action,
                step.reward as f32,
                &self.next_obs,
                step.terminated,
                step.truncated,
                s.gamma as f32,
            );
            if step.done() {
                reporter.episode(self.global_step, self.episode_return, self.episode_length);
                self.episodes += 1;
                self.episode_return = 0.0;
                self.episode_length = 0;
                self.env.reset(None, &mut self.obs)?;
                self.learner.episode_start();
            } else {
                self.obs.copy_from_slice(&self.next_obs);
            }

            // Learn.
            let ready = self.global_step > s.learning_starts && self.replay.len() >= s.batch_size;
            if ready && self.global_step % s.train_freq == 0 {
                for _ in 0..s.gradient_steps {
                    self.replay
                        .sample(s.batch_size, &mut self.rng, &mut self.batch);
                    self.learner.update(
                        &self.batch,
                        &mut self.rng,
                        self.global_step,
                        &mut self.metrics,
                    )?;
                    for (sum, v) in self.metric_sums.iter_mut().zip(&self.metrics) {
                        *sum += v;
                    }
                    self.metric_count += 1;
                }
            }
            if self.global_step % REPORT_EVERY == 0 {
                self.report_metrics(reporter);
            }
            if self.global_step % 1000 == 0 {
                reporter.progress(self.global_step);
            }
        }
        self.report_metrics(reporter);
        reporter.progress(self.global_step);
        Ok(())
    }

    /// The greedy action in the env's own bounds.
    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        if obs.len() != self.obs_dim {
            return Err(RlError::Env(drl_envs::EnvError::WrongObservationLength {
                expected: self.obs_dim,
                got: obs.len(),
            }));
        }
        let mut unit = vec![0.0; self.low.len()];
        self.learner.greedy(obs, &mut unit)?;
        let mut action = vec![0.0; unit.len()];
        self.env.to_inner(&unit, &mut action);
        for ((a, &lo), &hi) in action.iter_mut().zip(&self.low).zip(&self.high) {
            *a = a.clamp(lo, hi);
        }
        Ok(PolicyAction::Continuous(action))
    }

    fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint_parts(path, &self.learner.parts(), self.global_step, self.episodes)
    }

    /// Restores every network (targets included) and optimizer and the
    /// counters; the replay buffer refills from scratch and the env starts a
    /// fresh episode.
    fn load(&mut self, path: &Path) -> Result<()> {
        let (step, episodes) = load_checkpoint_parts(path, &mut self.learner.parts_mut())?;
        self.learner.parameters_changed();
        self.global_step = step;
        self.episodes = episodes;
        Ok(())
    }
}

/// The deterministic actor of DDPG and TD3: an MLP from observations to
/// D actions, ReLU between hidden layers and tanh on the output, so actions
/// are in [−1, 1] (CleanRL's `Actor` before its rescaling).
pub fn deterministic_actor(
    obs_dim: usize,
    action_dim: usize,
    hidden: &[usize],
    store: &mut ParamStore<f32>,
    rng: &mut Rng,
) -> Result<Sequential> {
    let mut sizes = vec![obs_dim];
    sizes.extend(hidden);
    sizes.push(action_dim);
    Ok(Mlp::new(&sizes, Activation::Relu)
        .output_activation(Activation::Tanh)
        .build(store, "", rng)?)
}

/// One Q(s, a) network, or the twin pair, in one store (`qf1.*`, `qf2.*`).
#[derive(Clone)]
pub struct Critics {
    /// The parameters of every critic.
    pub store: ParamStore<f32>,
    qf1: Sequential,
    qf2: Option<Sequential>,
}

impl Critics {
    /// `n` critics (1 or 2), MLPs [obs_dim + action_dim, hidden…, 1] with ReLU.
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        hidden: &[usize],
        n: usize,
        rng: &mut Rng,
    ) -> Result<Critics> {
        if !(1..=2).contains(&n) {
            return Err(out_of_range(
                "n_critics",
                format!("must be 1 or 2, got {n}"),
            ));
        }
        let mut sizes = vec![obs_dim + action_dim];
        sizes.extend(hidden);
        sizes.push(1);
        let mut store = ParamStore::new();
        let qf1 = Mlp::new(&sizes, Activation::Relu).build(&mut store, "qf1.", rng)?;
        let qf2 = if n == 2 {
            Some(Mlp::new(&sizes, Activation::Relu).build(&mut store, "qf2.", rng)?)
        } else {
            None
        };
        Ok(Critics { store, qf1, qf2 })
    }

    /// Whether there are two critics.
    pub fn twin(&self) -> bool {
        self.qf2.is_some()
    }

    /// Q₁(s, a) and, for a twin pair, Q₂(s, a), each `[B]`, for `obs`
    /// `[B, obs_dim]` and `action` `[B, D]`.
    pub fn forward(
        &self,
        tape: &mut Tape<f32>,
        bound: &Bound,
        obs: Var,
        action: Var,
    ) -> Result<(Var, Option<Var>)> {
        let x = tape.concat(&[obs, action], 1)?;
        let q1 = self.qf1.forward(tape, bound, x)?;
        let q1 = tape.reshape(q1, &[-1])?;
        let q2 = match &self.qf2 {
            Some(net) => {
                let q = net.forward(tape, bound, x)?;
                Some(tape.reshape(q, &[-1])?)
            }
            None => None,
        };
        Ok((q1, q2))
    }

    /// One regression step of every critic toward the targets `y` `[B]` of a
    /// replayed batch: minimises Σᵢ mean_B (Qᵢ(s, a) − y)² and steps
    /// `optimizer`. Returns (loss, mean Q₁(s, a)).
    pub(crate) fn regress(
        &mut self,
        tape: &mut Tape<f32>,
        bound: &mut Bound,
        batch: &Batch,
        targets: &Tensor<f32>,
        optimizer: &mut dyn Optimizer<f32>,
        step: u64,
    ) -> Result<(f64, f64)> {
        tape.reset();
        self.store.bind_into(tape, bound);
        let obs = tape.input(&batch.obs);
        let actions = tape.input(&batch.actions);
        let y = tape.input(targets);
        let (q1, q2) = self.forward(tape, bound, obs, actions)?;
        let mut loss = tape.mse_loss(q1, y)?;
        if let Some(q2) = q2 {
            let l2 = tape.mse_loss(q2, y)?;
            loss = tape.add(loss, l2)?;
        }
        let value = finite_loss(tape, loss, "critic loss", step)?;
        let mean_q = mean_of(tape, q1)?;
        tape.backward(loss)?;
        self.store.take_grads(tape, bound)?;
        optimizer.step(&mut self.store)?;
        Ok((value, mean_q))
    }

    /// min(Q₁, Q₂) of a twin pair (the clipped double-Q estimate of TD3 and
    /// SAC), or Q₁ alone.
    pub fn min_q(&self, tape: &mut Tape<f32>, bound: &Bound, obs: Var, action: Var) -> Result<Var> {
        match self.forward(tape, bound, obs, action)? {
            (q1, Some(q2)) => Ok(tape.minimum(q1, q2)?),
            (q1, None) => Ok(q1),
        }
    }
}

/// The inference path of a network for one observation at a time: the
/// parameters stay bound on an inference tape up to a mark until they
/// change, so acting copies no weights per step.
pub struct ActingTape {
    tape: Tape<f32>,
    mark: Option<TapeMark>,
    bound: Bound,
    input: Tensor<f32>,
}

impl ActingTape {
    /// For observations of `obs_dim` values.
    pub fn new(obs_dim: usize) -> Result<ActingTape> {
        Ok(ActingTape {
            tape: Tape::inference(),
            mark: None,
            bound: Bound::new(),
            input: Tensor::zeros(&[1, obs_dim])?,
        })
    }

    /// The parameters changed: bind them again at the next call.
    pub fn invalidate(&mut self) {
        self.mark = None;
    }

    /// `net`'s output `[1, out]` for one observation, with the parameters of `store`.
    pub fn forward(
        &mut self,
        store: &ParamStore<f32>,
        net: &Sequential,
        obs: &[f32],
    ) -> Result<&[f32]> {
        let tape = &mut self.tape;
        match self.mark {
            Some(mark) => tape.rewind(mark),
            None => {
                tape.reset();
                store.bind_into(tape, &mut self.bound);
                self.mark = Some(tape.mark());
            }
        }
        self.input.data_mut().copy_from_slice(obs);
        let x = tape.input(&self.input);
        let y = net.forward(tape, &self.bound, x)?;
        Ok(tape.value(y)?.data())
    }
}

/// The mean of a `[B]` var's values.
pub(crate) fn mean_of(tape: &Tape<f32>, v: Var) -> Result<f64> {
    let data = tape.value(v)?.data();
    Ok(data.iter().map(|&x| f64::from(x)).sum::<f64>() / data.len().max(1) as f64)
}

/// The value of a 0-d loss, or [`RlError::NonFinite`] naming it.
pub(crate) fn finite_loss(
    tape: &Tape<f32>,
    loss: Var,
    what: &'static str,
    step: u64,
) -> Result<f64> {
    let v = f64::from(tape.value(loss)?.data()[0]);
    if v.is_finite() {
        Ok(v)
    } else {
        Err(RlError::NonFinite { what, step })
    }
}
