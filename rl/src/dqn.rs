//! DQN (Mnih et al. 2015, "Human-level control through deep reinforcement
//! learning"), with the Double-DQN target (van Hasselt, Guez & Silver 2016),
//! proportional prioritized replay (Schaul et al. 2016) and n-step returns
//! as switches.
//!
//! The online net Q_θ learns from minibatches of replayed transitions
//! toward the target
//!
//!   y = r + γᵏ·(1 − terminated)·maxₐ′ Q_θ⁻(s′, a′)                (DQN)
//!   y = r + γᵏ·(1 − terminated)·Q_θ⁻(s′, argmaxₐ′ Q_θ(s′, a′))    (Double DQN)
//!
//! (k = 1, or the n of n-step returns), minimising the Huber loss of
//! δ = Q_θ(s, a) − y (weighted by importance weights under prioritized
//! replay). The target net θ⁻ follows θ every `target_update_interval` env
//! steps, fully (τ = 1) or by Polyak averaging θ⁻ ← τθ + (1 − τ)θ⁻.
//! Actions are ε-greedy with ε decayed linearly over the first
//! `exploration_fraction` of training (or over the first
//! `exploration_steps` env steps). The defaults are rl-zoo's tuned
//! CartPole-v1 settings for SB3's DQN (the names are SB3's) with one
//! addition: the learning rate falls linearly to 0 over the run
//! (`anneal_lr`, as PPO's). With rl-zoo's constant rate most CartPole runs
//! reach 500 and then oscillate, so the final policy depends on where the
//! run stops (1 of 5 seeds ≥ 475 at 100k steps); annealed, all 5 end at
//! 500 (docs/benchmarks.md). `anneal_lr=false` restores rl-zoo's settings.
//!
//! The network comes from [`crate::networks`]: an MLP with `net_arch`
//! hidden layers on flat observations, the MinAtar CNN (conv 16 3×3, then
//! `net_arch`) on image observations `[C, H, W]`. On image observations
//! [`make`] starts from [`DqnConfig::minatar`], the settings of the MinAtar
//! paper (Young & Tian 2019, `examples/dqn.py`): batch 32, replay 100k,
//! replay start 5,000, one update per frame, target copy every 1,000
//! frames, centered RMSprop (lr 2.5e-4, α 0.95, ε 0.01), Huber loss, ε
//! from 1 to 0.1 over 100k frames, γ 0.99, no gradient clipping.

use crate::agent::{load_checkpoint, save_checkpoint, Agent, PolicyAction};
use crate::buffers::{
    annealed_beta, Batch, PrioritizedReplayBuffer, PrioritySettings, ReplayBuffer,
};
use crate::config::{out_of_range, Hyperparameter, Hyperparameters};
use crate::error::{Result, RlError};
use crate::exploration::{argmax, LinearSchedule};
use crate::networks::{Network, NetworkSpec, ObsShape};
use crate::report::Reporter;
use crate::targets::{double_dqn_targets, dqn_targets, NStepTransition, NStepWindow};
use drl_autograd::{Tape, TapeMark, Tensor, Var};
use drl_envs::{Action, Env, Space};
use drl_nn::init::{uniform01, Rng};
use drl_nn::{clip_grad_norm, Activation, Adam, Bound, LayerInit, Optimizer, ParamStore, RmsProp};
use rand::Rng as _;
use std::path::Path;

crate::config_struct! {
    /// Hyperparameters of DQN (rl-zoo's CartPole-v1 settings; SB3's names).
    pub struct DqnConfig {
        /// Env steps the exploration and β schedules span (`drl train --steps` sets it).
        total_timesteps: u64 = 50_000,
        /// The optimizer's step size.
        learning_rate: f64 = 2.3e-3,
        /// Anneal the learning rate linearly to 0 over total_timesteps (an addition to rl-zoo's settings).
        anneal_lr: bool = true,
        /// "adam" or "rmsprop".
        optimizer: String = "adam".to_string(),
        /// The optimizer's ε (Adam: inside the bias-corrected denominator; RMSprop: added to √v).
        optimizer_eps: f64 = 1e-8,
        /// RMSprop's smoothing constant α.
        rmsprop_alpha: f64 = 0.99,
        /// Centered RMSprop (divides by the gradient's running standard deviation).
        rmsprop_centered: bool = false,
        /// Transitions the replay buffer holds.
        buffer_size: usize = 100_000,
        /// Env steps of pure exploration before the first update.
        learning_starts: u64 = 1000,
        /// Transitions per gradient step.
        batch_size: usize = 64,
        /// Discount factor γ.
        gamma: f64 = 0.99,
        /// Target update coefficient: 1 copies θ into θ⁻, less averages.
        tau: f64 = 1.0,
        /// Env steps between target-net updates.
        target_update_interval: u64 = 10,
        /// Env steps between training rounds.
        train_freq: u64 = 256,
        /// Gradient steps per training round.
        gradient_steps: usize = 128,
        /// Fraction of total_timesteps over which ε falls to its final value.
        exploration_fraction: f64 = 0.16,
        /// Env steps over which ε falls to its final value (0: use exploration_fraction).
        exploration_steps: u64 = 0,
        /// ε at the start.
        exploration_initial_eps: f64 = 1.0,
        /// ε after the decay.
        exploration_final_eps: f64 = 0.04,
        /// Global gradient-norm clip (L2; 0: no clipping).
        max_grad_norm: f64 = 10.0,
        /// Hidden layer widths of the Q network (ReLU between them; after the conv on image observations).
        net_arch: Vec<usize> = vec![256, 256],
        /// Use the Double-DQN target.
        double_q: bool = false,
        /// Sample by priority (proportional PER) instead of uniformly.
        prioritized_replay: bool = false,
        /// PER priority exponent α.
        per_alpha: f64 = 0.6,
        /// PER importance-weight exponent β at the start (annealed to 1).
        per_beta: f64 = 0.4,
        /// PER ε added to |δ|.
        per_eps: f64 = 1e-6,
        /// Steps per bootstrapped return (1: the one-step target).
        n_step: usize = 1,
        /// The regression loss on δ: "huber" (smooth L1, as SB3) or "mse" (as CleanRL).
        loss: String = "huber".to_string(),
    }
}

impl DqnConfig {
    fn check(&self) -> Result<()> {
        let positive = [
            ("learning_rate", self.learning_rate),
            ("batch_size", self.batch_size as f64),
            ("buffer_size", self.buffer_size as f64),
            ("train_freq", self.train_freq as f64),
            ("target_update_interval", self.target_update_interval as f64),
            ("n_step", self.n_step as f64),
        ];
        for (key, v) in positive {
            if v <= 0.0 {
                return Err(out_of_range(key, format!("must be positive, got {v}")));
            }
        }
        for (key, v) in [
            ("gamma", self.gamma),
            ("tau", self.tau),
            ("exploration_fraction", self.exploration_fraction),
            ("exploration_initial_eps", self.exploration_initial_eps),
            ("exploration_final_eps", self.exploration_final_eps),
            ("per_beta", self.per_beta),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(out_of_range(key, format!("must be in [0, 1], got {v}")));
            }
        }
        for (key, v) in [
            ("max_grad_norm", self.max_grad_norm),
            ("optimizer_eps", self.optimizer_eps),
            ("rmsprop_alpha", self.rmsprop_alpha),
        ] {
            if v < 0.0 {
                return Err(out_of_range(key, format!("must be ≥ 0, got {v}")));
            }
        }
        if self.optimizer != "adam" && self.optimizer != "rmsprop" {
            return Err(out_of_range(
                "optimizer",
                format!("`{}` is not adam or rmsprop", self.optimizer),
            ));
        }
        if self.loss != "huber" && self.loss != "mse" {
            return Err(out_of_range(
                "loss",
                format!("`{}` is not huber or mse", self.loss),
            ));
        }
        Ok(())
    }
}

impl DqnConfig {
    /// The MinAtar paper's DQN settings (Young & Tian 2019, the `minatar`
    /// package's `examples/dqn.py`: `BATCH_SIZE` 32, `REPLAY_BUFFER_SIZE`
    /// 100,000, `TARGET_NETWORK_UPDATE_FREQ` 1,000, `TRAINING_FREQ` 1,
    /// `FIRST_N_FRAMES` 100,000, `REPLAY_START_SIZE` 5,000, `END_EPSILON`
    /// 0.1, `STEP_SIZE` 2.5e-4, `SQUARED_GRAD_MOMENTUM` 0.95,
    /// `MIN_SQUARED_GRAD` 0.01, `GAMMA` 0.99, centered RMSprop, smooth-L1
    /// loss, the 128-unit hidden layer). The paper decays ε over the 100k
    /// frames after the replay start; here the decay starts at frame 0.
    pub fn minatar() -> DqnConfig {
        DqnConfig {
            total_timesteps: 5_000_000,
            learning_rate: 2.5e-4,
            anneal_lr: false,
            optimizer: "rmsprop".to_string(),
            optimizer_eps: 0.01,
            rmsprop_alpha: 0.95,
            rmsprop_centered: true,
            buffer_size: 100_000,
            learning_starts: 5_000,
            batch_size: 32,
            gamma: 0.99,
            tau: 1.0,
            target_update_interval: 1_000,
            train_freq: 1,
            gradient_steps: 1,
            exploration_steps: 100_000,
            exploration_initial_eps: 1.0,
            exploration_final_eps: 0.1,
            max_grad_norm: 0.0,
            net_arch: vec![128],
            loss: "huber".to_string(),
            ..DqnConfig::default()
        }
    }

    fn optimizer(&self) -> Box<dyn Optimizer<f32>> {
        if self.optimizer == "rmsprop" {
            Box::new(
                RmsProp::new(self.learning_rate)
                    .alpha(self.rmsprop_alpha)
                    .eps(self.optimizer_eps)
                    .centered(self.rmsprop_centered),
            )
        } else {
            Box::new(Adam::new(self.learning_rate).eps(self.optimizer_eps))
        }
    }
}

/// Either replay buffer behind one interface.
enum Replay {
    Uniform(ReplayBuffer),
    Prioritized(PrioritizedReplayBuffer),
}

impl Replay {
    fn len(&self) -> usize {
        match self {
            Replay::Uniform(b) => b.len(),
            Replay::Prioritized(b) => b.len(),
        }
    }
    fn push(&mut self, t: &NStepTransition) {
        let args = (
            &t.obs[..],
            &t.action[..],
            t.reward as f32,
            &t.next_obs[..],
            t.terminated,
            t.truncated,
            t.discount as f32,
        );
        match self {
            Replay::Uniform(b) => b.push(args.0, args.1, args.2, args.3, args.4, args.5, args.6),
            Replay::Prioritized(b) => {
                b.push(args.0, args.1, args.2, args.3, args.4, args.5, args.6)
            }
        };
    }
}

/// A DQN agent on one env.
pub struct Dqn {
    config: DqnConfig,
    env_id: String,
    env: Box<dyn Env>,
    seed: u64,
    num_actions: usize,
    obs_dim: usize,
    net: Network,
    online: ParamStore<f32>,
    target: ParamStore<f32>,
    optimizer: Box<dyn Optimizer<f32>>,
    replay: Replay,
    window: NStepWindow,
    rng: Rng,
    global_step: u64,
    episodes: u64,
    // Episode in progress.
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    started: bool,
    episode_return: f64,
    episode_length: usize,
    // Reused buffers: tapes, batch, targets.
    act_tape: Tape<f32>,
    /// The online parameters stay bound on `act_tape` up to this mark until
    /// they change, so acting does not copy them for every step.
    act_mark: Option<TapeMark>,
    act_bound: Bound,
    target_tape: Tape<f32>,
    train_tape: Tape<f32>,
    bound: Bound,
    obs_tensor: Tensor<f32>,
    batch: Batch,
    action_index: Vec<usize>,
    targets: Tensor<f32>,
    q_next_target: Vec<f32>,
    q_next_online: Vec<f32>,
    td_errors: Vec<f32>,
    completed: Vec<NStepTransition>,
}

impl Dqn {
    /// A fresh agent for `env_id` (discrete actions; flat or image observations).
    pub fn new(config: DqnConfig, env_id: &str, seed: u64) -> Result<Dqn> {
        Self::with_env(config, drl_envs::make(env_id)?, env_id, seed)
    }

    /// A fresh agent on an env built by the caller (`env_id` names it in
    /// reports and for evaluation).
    pub fn with_env(config: DqnConfig, env: Box<dyn Env>, env_id: &str, seed: u64) -> Result<Dqn> {
        config.check()?;
        let num_actions = match env.action_space() {
            Space::Discrete { n } => *n,
            other => {
                return Err(RlError::UnsupportedSpace {
                    algo: "dqn",
                    env: env_id.to_string(),
                    space: other.describe(),
                })
            }
        };
        let obs_dim = env.obs_dim();
        let mut rng = drl_nn::init::rng(seed);
        let spec = NetworkSpec {
            obs: ObsShape::of(env.observation_space()),
            hidden: &config.net_arch,
            outputs: num_actions,
            activation: Activation::Relu,
            hidden_init: LayerInit::pytorch(),
            head_init: LayerInit::pytorch(),
        };
        let mut online = ParamStore::new();
        let net = Network::build(&spec, &mut online, "", &mut rng)?;
        let mut target = ParamStore::new();
        Network::build(&spec, &mut target, "", &mut drl_nn::init::rng(seed))?;
        target.copy_from(&online)?;
        let replay = if config.prioritized_replay {
            let settings = PrioritySettings {
                alpha: config.per_alpha,
                beta_start: config.per_beta,
                epsilon: config.per_eps,
            };
            Replay::Prioritized(PrioritizedReplayBuffer::new(
                config.buffer_size,
                obs_dim,
                1,
                settings,
            ))
        } else {
            Replay::Uniform(ReplayBuffer::new(config.buffer_size, obs_dim, 1))
        };
        Ok(Dqn {
            window: NStepWindow::new(config.n_step, config.gamma, obs_dim, 1),
            optimizer: config.optimizer(),
            targets: Tensor::zeros(&[config.batch_size, 1])?,
            obs_tensor: Tensor::zeros(&[1, obs_dim])?,
            config,
            env_id: env_id.to_string(),
            env,
            seed,
            num_actions,
            obs_dim,
            net,
            online,
            target,
            replay,
            rng,
            global_step: 0,
            episodes: 0,
            obs: vec![0.0; obs_dim],
            next_obs: vec![0.0; obs_dim],
            started: false,
            episode_return: 0.0,
            episode_length: 0,
            act_tape: Tape::inference(),
            act_mark: None,
            act_bound: Bound::new(),
            target_tape: Tape::inference(),
            train_tape: Tape::new(),
            bound: Bound::new(),
            batch: Batch::default(),
            action_index: Vec::new(),
            q_next_target: Vec::new(),
            q_next_online: Vec::new(),
            td_errors: Vec::new(),
            completed: Vec::new(),
        })
    }

    /// Q_θ(s, ·) for one observation, on the inference tape.
    fn q_values(&mut self, obs: &[f32]) -> Result<&[f32]> {
        let tape = &mut self.act_tape;
        match self.act_mark {
            Some(mark) => tape.rewind(mark),
            None => {
                tape.reset();
                self.online.bind_into(tape, &mut self.act_bound);
                self.act_mark = Some(tape.mark());
            }
        }
        self.obs_tensor.data_mut().copy_from_slice(obs);
        let x = tape.input(&self.obs_tensor);
        let q = self.net.forward(tape, &self.act_bound, x)?;
        Ok(tape.value(q)?.data())
    }

    /// Q values of the batch's next observations under one net, into
    /// `q_next_online` or `q_next_target`.
    fn batch_q(&mut self, which: Net) -> Result<()> {
        let tape = &mut self.target_tape;
        tape.reset();
        let (store, out) = match which {
            Net::Online => (&self.online, &mut self.q_next_online),
            Net::Target => (&self.target, &mut self.q_next_target),
        };
        store.bind_into(tape, &mut self.bound);
        let x = tape.input(&self.batch.next_obs);
        let q = self.net.forward(tape, &self.bound, x)?;
        out.clear();
        out.extend_from_slice(tape.value(q)?.data());
        Ok(())
    }

    /// One gradient step on a replayed minibatch; returns (loss, mean Q(s, a)).
    fn gradient_step(&mut self) -> Result<(f64, f64)> {
        let c = &self.config;
        let (batch_size, double_q, huber) = (c.batch_size, c.double_q, c.loss == "huber");
        match &self.replay {
            Replay::Uniform(b) => b.sample(batch_size, &mut self.rng, &mut self.batch),
            Replay::Prioritized(b) => {
                let beta = annealed_beta(c.per_beta, self.global_step, c.total_timesteps);
                b.sample(batch_size, beta, &mut self.rng, &mut self.batch)
            }
        }
        // The target y, a constant of the update: computed without a graph.
        self.batch_q(Net::Target)?;
        if double_q {
            self.batch_q(Net::Online)?;
        }
        let b = &self.batch;
        let y = self.targets.data_mut();
        if double_q {
            double_dqn_targets(
                b.rewards.data(),
                b.terminated.data(),
                b.discounts.data(),
                &self.q_next_target,
                &self.q_next_online,
                y,
            );
        } else {
            dqn_targets(
                b.rewards.data(),
                b.terminated.data(),
                b.discounts.data(),
                &self.q_next_target,
                y,
            );
        }
        self.batch.discrete_actions(&mut self.action_index);

        // The loss on the tape: δ = Q_θ(s, a) − y.
        let tape = &mut self.train_tape;
        tape.reset();
        self.online.bind_into(tape, &mut self.bound);
        let x = tape.input(&self.batch.obs);
        let q = self.net.forward(tape, &self.bound, x)?;
        let q_taken = tape.gather(q, 1, &self.action_index)?;
        let y = tape.input(&self.targets);
        let loss = match &self.replay {
            Replay::Uniform(_) if huber => tape.smooth_l1_loss(q_taken, y, 1.0)?,
            Replay::Uniform(_) => tape.mse_loss(q_taken, y)?,
            Replay::Prioritized(_) => {
                let weights = tape.leaf(&[batch_size, 1], self.batch.weights.data(), false)?;
                let delta = tape.sub(q_taken, y)?;
                let per_sample = if huber {
                    huber_terms(tape, delta)?
                } else {
                    tape.square(delta)?
                };
                let weighted = tape.mul(per_sample, weights)?;
                tape.mean_all(weighted)?
            }
        };
        let loss_value = f64::from(tape.value(loss)?.data()[0]);
        if !loss_value.is_finite() {
            return Err(RlError::NonFinite {
                what: "td loss",
                step: self.global_step,
            });
        }
        tape.backward(loss)?;
        self.online.take_grads(tape, &self.bound)?;
        if self.config.max_grad_norm > 0.0 {
            clip_grad_norm(&mut self.online, self.config.max_grad_norm)?;
        }
        self.optimizer.step(&mut self.online)?;
        self.act_mark = None;

        let q_taken = tape.value(q_taken)?.data();
        let mean_q = q_taken.iter().map(|&v| f64::from(v)).sum::<f64>() / batch_size as f64;
        if let Replay::Prioritized(buffer) = &mut self.replay {
            self.td_errors.clear();
            self.td_errors
                .extend(q_taken.iter().zip(self.targets.data()).map(|(q, y)| q - y));
            buffer.update_priorities(&self.batch.indices, &self.td_errors);
        }
        Ok((loss_value, mean_q))
    }

    /// The mean of maxₐ Q_θ(s, a) over `observations` (row-major `[n, obs_dim]`).
    pub fn mean_max_q(&mut self, observations: &[f32]) -> Result<f64> {
        let mut total = 0.0;
        let rows = observations.len() / self.obs_dim.max(1);
        for row in observations.chunks_exact(self.obs_dim) {
            total += f64::from(
                self.q_values(row)?
                    .iter()
                    .copied()
                    .fold(f32::NEG_INFINITY, f32::max),
            );
        }
        Ok(total / rows.max(1) as f64)
    }

    fn epsilon(&self) -> f64 {
        let c = &self.config;
        LinearSchedule {
            start: c.exploration_initial_eps,
            end: c.exploration_final_eps,
            duration: if c.exploration_steps > 0 {
                c.exploration_steps as f64
            } else {
                c.exploration_fraction * c.total_timesteps as f64
            },
        }
        .value(self.global_step)
    }
}

#[derive(Clone, Copy)]
enum Net {
    Online,
    Target,
}

/// The Huber terms of δ (δ = 1) per element, from differentiable ops:
/// with m = min(|δ|, 1), h = m²/2 + (|δ| − m), which is δ²/2 inside and
/// |δ| − 1/2 outside.
fn huber_terms(tape: &mut Tape<f32>, delta: Var) -> drl_autograd::Result<Var> {
    let abs = tape.abs(delta)?;
    let m = tape.clamp(abs, None, Some(1.0))?;
    let quadratic = tape.square(m)?;
    let quadratic = tape.mul_scalar(quadratic, 0.5)?;
    let linear = tape.sub(abs, m)?;
    tape.add(quadratic, linear)
}

impl Agent for Dqn {
    fn algo(&self) -> &'static str {
        "dqn"
    }
    fn env_id(&self) -> &str {
        &self.env_id
    }
    fn hyperparameters(&self) -> Vec<Hyperparameter> {
        self.config.hyperparameters()
    }
    fn global_step(&self) -> u64 {
        self.global_step
    }

    fn train(&mut self, until_step: u64, reporter: &mut dyn Reporter) -> Result<()> {
        if !self.started {
            self.env.reset(Some(self.seed), &mut self.obs)?;
            self.started = true;
        }
        while self.global_step < until_step && !reporter.should_stop() {
            // Act ε-greedily.
            let epsilon = self.epsilon();
            let action = if uniform01(&mut self.rng) < epsilon {
                self.rng.random_range(0..self.num_actions)
            } else {
                let obs = std::mem::take(&mut self.obs);
                let a = argmax(self.q_values(&obs)?);
                self.obs = obs;
                a
            };
            let step = self
                .env
                .step(Action::Discrete(action), &mut self.next_obs)?;
            self.global_step += 1;
            self.episode_return += step.reward;
            self.episode_length += 1;

            // Store the transition with its true next observation.
            self.completed.clear();
            self.window.push(
                &self.obs,
                &[action as f32],
                step.reward,
                &self.next_obs,
                step.terminated,
                step.truncated,
                &mut self.completed,
            );
            for t in &self.completed {
                self.replay.push(t);
            }
            if step.done() {
                reporter.episode(self.global_step, self.episode_return, self.episode_length);
                self.episodes += 1;
                self.episode_return = 0.0;
                self.episode_length = 0;
                self.env.reset(None, &mut self.obs)?;
            } else {
                self.obs.copy_from_slice(&self.next_obs);
            }

            // Learn.
            let c = &self.config;
            let ready = self.global_step > c.learning_starts && self.replay.len() >= c.batch_size;
            if ready && self.global_step % c.train_freq == 0 {
                if c.anneal_lr {
                    let remaining = 1.0 - self.global_step as f64 / c.total_timesteps.max(1) as f64;
                    self.optimizer
                        .set_lr(remaining.max(0.0) * c.learning_rate)?;
                }
                let (mut loss_sum, mut q_sum) = (0.0, 0.0);
                for _ in 0..self.config.gradient_steps {
                    let (loss, q) = self.gradient_step()?;
                    loss_sum += loss;
                    q_sum += q;
                }
                let n = self.config.gradient_steps.max(1) as f64;
                reporter.update(
                    self.global_step,
                    &[
                        ("td_loss", loss_sum / n),
                        ("q_values", q_sum / n),
                        ("epsilon", epsilon),
                    ],
                );
            }
            if self.global_step % self.config.target_update_interval == 0 {
                if self.config.tau >= 1.0 {
                    self.target.copy_from(&self.online)?;
                } else {
                    self.target.polyak(&self.online, self.config.tau)?;
                }
            }
            if self.global_step % 1000 == 0 {
                reporter.progress(self.global_step);
            }
        }
        reporter.progress(self.global_step);
        Ok(())
    }

    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        if obs.len() != self.obs_dim {
            return Err(RlError::Env(drl_envs::EnvError::WrongObservationLength {
                expected: self.obs_dim,
                got: obs.len(),
            }));
        }
        Ok(PolicyAction::Discrete(argmax(self.q_values(obs)?)))
    }

    fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint(
            path,
            &self.online,
            Some(self.optimizer.as_ref()),
            self.global_step,
            self.episodes,
        )
    }

    /// Restores the online net and optimizer; the target net restarts as a
    /// copy of the online one and the replay buffer refills from scratch.
    fn load(&mut self, path: &Path) -> Result<()> {
        let (step, episodes) =
            load_checkpoint(path, &mut self.online, Some(self.optimizer.as_mut()))?;
        self.target.copy_from(&self.online)?;
        self.act_mark = None;

        self.global_step = step;
        self.episodes = episodes;
        Ok(())
    }
}

/// Builds a DQN agent (for the registry): from [`DqnConfig::minatar`] on
/// image observations, from the defaults otherwise, then the overrides.
pub fn make(env_id: &str, seed: u64, overrides: &[(String, String)]) -> Result<Box<dyn Agent>> {
    let env = drl_envs::make(env_id)?;
    let mut config = match ObsShape::of(env.observation_space()) {
        ObsShape::Image(_) => DqnConfig::minatar(),
        ObsShape::Flat(_) => DqnConfig::default(),
    };
    config.apply(overrides)?;
    Ok(Box::new(Dqn::with_env(config, env, env_id, seed)?))
}
