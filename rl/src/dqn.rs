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
//! `exploration_steps` env steps); `exploration = "epsilon-exponential"`
//! decays it as ε_f + (ε_0 − ε_f)·e^(−t/τ) with τ = that span / ln 100 (so
//! it is within 1 % of the way at the same step), and `"boltzmann"` samples
//! a ∝ exp(Q(s, a)/T) at the constant temperature `exploration_temperature`
//! (exercise 16.1's comparison). The defaults are rl-zoo's tuned
//! CartPole-v1 settings for SB3's DQN (the names are SB3's) with one
//! addition: the learning rate falls linearly to 0 over the run
//! (`anneal_lr`, as PPO's). With rl-zoo's constant rate CartPole runs reach
//! 500 and then oscillate, so the final policy depends on where the run
//! stops; annealed over rl-zoo's 50k steps, 4 of 5 seeds end at 500 and the
//! fifth at 456 (constant: 4 of 5, one at 94). Over 100k steps neither
//! settles (docs/benchmarks.md). `anneal_lr=false` restores rl-zoo's rate.
//!
//! The network comes from [`crate::networks`]: an MLP with `net_arch`
//! hidden layers on flat observations, the MinAtar CNN (conv 16 3×3, then
//! `net_arch`) on image observations `[C, H, W]`. On image observations
//! the registry starts from the settings of the MinAtar ([`crate::presets`])
//! paper (Young & Tian 2019, `examples/dqn.py`): batch 32, replay 100k,
//! replay start 5,000, one update per frame, target copy every 1,000
//! frames, centered RMSprop (lr 2.5e-4, α 0.95, ε 0.01), Huber loss, ε
//! from 1 to 0.1 over 100k frames, γ 0.99, no gradient clipping.

use crate::acting::ActingCache;
use crate::agent::PolicyAction;
use crate::buffers::{annealed_beta, Batch, PrioritySettings, Replay};
use crate::config::{config_struct, named_config, Horizon, OptimizerKind};
use crate::error::Result;
pub use crate::exploration::Exploration;
use crate::exploration::{argmax, boltzmann};
use crate::learner::{
    checkpoint_parts, crossed, discrete_actions, ActionBatch, Context, Learner, Metrics, StepBatch,
};
use crate::losses::td_loss;
pub use crate::losses::Loss;
use crate::networks::Network;
use crate::offpolicy::OffPolicySettings;
use crate::run_state::{decode_rng, encode_rng};
use crate::schedule::annealed_rate;
use crate::targets::{NStepTransition, NStepWindow, QTargets};
use crate::trainer::{EnvSource, EnvSpaces, Trainer};
use drl_autograd::{side_by_side, Tape};
use drl_envs::snapshot::{Decoder, Encoder};
use drl_nn::init::{uniform01, Rng};
use drl_nn::{clip_grad_norm, Bound, Optimizer, ParamStore};
use rand::Rng as _;

config_struct! {
    /// Hyperparameters of DQN (rl-zoo's CartPole-v1 settings; SB3's names).
    pub struct DqnConfig {
        /// Env steps the exploration, β and learning-rate schedules span ("auto": the run's length).
        total_timesteps: Horizon = Horizon::Auto,
        /// Parallel envs, each step one transition of each (CleanRL: 1).
        num_envs: usize = 1 => count(crate::config::MAX_ENVS),
        /// The optimizer's step size.
        learning_rate: f64 = 2.3e-3 => positive,
        /// Anneal the learning rate linearly to 0 over total_timesteps (an addition to rl-zoo's settings).
        anneal_lr: bool = true,
        /// "adam" or "rmsprop".
        optimizer: OptimizerKind = OptimizerKind::Adam,
        /// The optimizer's ε (Adam: inside the bias-corrected denominator; RMSprop: added to √v).
        optimizer_eps: f64 = 1e-8 => non_negative,
        /// RMSprop's smoothing constant α.
        rmsprop_alpha: f64 = 0.99 => non_negative,
        /// Centered RMSprop (divides by the gradient's running standard deviation).
        rmsprop_centered: bool = false,
        /// Env steps between target-net updates.
        target_update_interval: u64 = 10 => positive,
        /// Fraction of total_timesteps over which ε falls to its final value.
        exploration_fraction: f64 = 0.16 => unit_interval,
        /// Env steps over which ε falls to its final value (0: use exploration_fraction).
        exploration_steps: u64 = 0,
        /// ε at the start.
        exploration_initial_eps: f64 = 1.0 => unit_interval,
        /// ε after the decay.
        exploration_final_eps: f64 = 0.04 => unit_interval,
        /// The exploring policy: "epsilon-linear", "epsilon-exponential" or "boltzmann".
        exploration: Exploration = Exploration::EpsilonLinear,
        /// Boltzmann's temperature T, in units of Q (only for exploration = "boltzmann").
        exploration_temperature: f64 = 1.0 => positive,
        /// Global gradient-norm clip (L2; 0: no clipping).
        max_grad_norm: f64 = 10.0 => non_negative,
        /// Hidden layer widths of the Q network (ReLU between them; after the conv on image observations).
        net_arch: Vec<usize> = vec![256, 256] => positive,
        /// Use the Double-DQN target.
        double_q: bool = false,
        /// Sample by priority (proportional PER) instead of uniformly.
        prioritized_replay: bool = false,
        /// PER priority exponent α.
        per_alpha: f64 = 0.6 => non_negative,
        /// PER importance-weight exponent β at the start (annealed to 1).
        per_beta: f64 = 0.4 => unit_interval,
        /// PER ε added to |δ|.
        per_eps: f64 = 1e-6 => positive,
        /// Steps per bootstrapped return (1: the one-step target).
        n_step: usize = 1 => count(crate::config::MAX_ITEMS),
        /// The regression loss on δ: "huber" (smooth L1, as SB3) or "mse" (as CleanRL).
        loss: Loss = Loss::Huber,
    }
    flatten replay: OffPolicySettings = OffPolicySettings {
        buffer_size: 100_000,
        learning_starts: 1000,
        batch_size: 64,
        gamma: 0.99,
        tau: 1.0,
        train_freq: 256,
        gradient_steps: 128,
    };
}

impl DqnConfig {
    fn optimizer(&self) -> Box<dyn Optimizer<f32>> {
        let (lr, eps) = (self.learning_rate, self.optimizer_eps);
        self.optimizer
            .build(lr, eps, self.rmsprop_alpha, self.rmsprop_centered)
    }

    /// ε at `step` of a run whose schedules span `horizon` steps (0 under
    /// Boltzmann exploration).
    fn epsilon(&self, step: u64, horizon: u64) -> f64 {
        let duration = if self.exploration_steps > 0 {
            self.exploration_steps as f64
        } else {
            self.exploration_fraction * horizon as f64
        };
        self.exploration.epsilon(
            self.exploration_initial_eps,
            self.exploration_final_eps,
            duration,
            step,
        )
    }
}

/// A DQN agent: the shared loop around [`DqnLearner`].
pub type Dqn = Trainer<DqnLearner>;

impl Dqn {
    /// A fresh agent on `env` (discrete actions; flat or image observations).
    pub fn new(config: DqnConfig, env: EnvSource, seed: u64) -> Result<Dqn> {
        Trainer::build(env, seed, |spaces| DqnLearner::new(config, spaces, seed))
    }
}

/// The networks, replay and update of DQN.
pub struct DqnLearner {
    config: DqnConfig,
    num_actions: usize,
    obs_dim: usize,
    net: Network,
    online: ParamStore<f32>,
    target: ParamStore<f32>,
    optimizer: Box<dyn Optimizer<f32>>,
    replay: Replay,
    windows: Vec<NStepWindow>,
    rng: Rng,
    chosen: Vec<usize>,
    epsilon: f64,
    acting: ActingCache,
    targets: QTargets,
    scratch: Scratch,
}

/// The buffers an update reuses.
#[derive(Default)]
struct Scratch {
    tape: Tape<f32>,
    bound: Bound,
    batch: Batch,
    action_index: Vec<usize>,
    td_errors: Vec<f32>,
    completed: Vec<NStepTransition>,
}

impl DqnLearner {
    /// The networks and buffers for observations of `obs_space` and the
    /// discrete `action_space` of the env `env_id`.
    pub fn new(config: DqnConfig, spaces: &EnvSpaces<'_>, seed: u64) -> Result<DqnLearner> {
        crate::config::AlgoConfig::validate(&config)?;
        let num_actions = discrete_actions("dqn", spaces)?;
        let obs_dim = spaces.observation.flat_dim();
        let mut rng = drl_nn::init::rng(seed);
        let (net, online, target) =
            Network::q_pair(spaces.observation, &config.net_arch, num_actions, &mut rng)?;
        let priorities = config.prioritized_replay.then_some(PrioritySettings {
            alpha: config.per_alpha,
            beta_start: config.per_beta,
            epsilon: config.per_eps,
        });
        let row = 2 * obs_dim + 6;
        let bytes = crate::memory::floats(&[config.replay.buffer_size, row]);
        crate::memory::check("replay buffer", "buffer_size", bytes)?;
        let replay = Replay::new(config.replay.buffer_size, obs_dim, 1, priorities);
        Ok(DqnLearner {
            windows: (0..config.num_envs)
                .map(|_| NStepWindow::new(config.n_step, config.replay.gamma, obs_dim, 1))
                .collect(),
            optimizer: config.optimizer(),
            targets: QTargets::new(config.replay.batch_size)?,
            config,
            num_actions,
            obs_dim,
            net,
            online,
            target,
            replay,
            rng,
            chosen: Vec::new(),
            epsilon: 1.0,
            acting: ActingCache::new(),
            scratch: Scratch::default(),
        })
    }

    /// Q_θ(s, ·) for one observation, on the inference tape.
    fn q_values(&mut self, obs: &[f32]) -> Result<&[f32]> {
        let (tape, bound) = self.acting.begin(&self.online);
        let x = tape.leaf(&[1, obs.len()], obs, false)?;
        let q = self.net.forward(tape, bound, x)?;
        Ok(self.acting.tape().value(q)?.data())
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

    /// One gradient step on a replayed minibatch; returns (loss, mean Q(s, a)).
    fn gradient_step(&mut self, step: u64, horizon: u64) -> Result<(f64, f64)> {
        let (c, w) = (&self.config, &mut self.scratch);
        let beta = annealed_beta(c.per_beta, step, horizon);
        self.replay
            .sample(c.replay.batch_size, beta, &mut self.rng, &mut w.batch);
        w.batch.discrete_actions(&mut w.action_index);

        // The targets (on their own inference tape) and the online forward
        // pass only read the parameters, so on a network whose forward pass
        // is worth a thread they run side by side; the numbers are the same.
        let (net, online, target) = (&self.net, &self.online, &self.target);
        let (targets, batch, tape, bound) =
            (&mut self.targets, &w.batch, &mut w.tape, &mut w.bound);
        let compute_targets = move || {
            let targets = targets; // moved in: the targets outlive the closure
            targets.compute(net, online, target, batch, c.double_q)
        };
        let forward = move || {
            tape.reset();
            online.bind_into(tape, bound);
            let x = tape.input(&batch.obs);
            net.forward(tape, bound, x)
        };
        let forward_macs = online.num_elements().saturating_mul(c.replay.batch_size);
        let (y, q) = side_by_side(forward_macs, compute_targets, forward);
        let (y, q) = (y?, q?);

        // The loss on the tape: δ = Q_θ(s, a) − y.
        let tape = &mut w.tape;
        let q_taken = tape.gather(q, 1, &w.action_index)?;
        let y = tape.input(y);
        let weights = matches!(self.replay, Replay::Prioritized(_)).then_some(&w.batch.weights);
        let loss = td_loss(tape, q_taken, y, c.loss, weights)?;
        let loss_value = f64::from(tape.value(loss)?.data()[0]);
        tape.backward(loss)?;
        self.online.take_grads(tape, &w.bound)?;
        if c.max_grad_norm > 0.0 {
            clip_grad_norm(&mut self.online, c.max_grad_norm)?;
        }
        self.optimizer.step(&mut self.online)?;
        self.acting.invalidate();

        let q_taken = tape.value(q_taken)?.data();
        let mean_q = q_taken.iter().map(|&v| f64::from(v)).sum::<f64>() / q_taken.len() as f64;
        if let Replay::Prioritized(buffer) = &mut self.replay {
            let y = self.targets.y.data();
            w.td_errors.clear();
            w.td_errors
                .extend(q_taken.iter().zip(y).map(|(q, y)| q - y));
            buffer.update_priorities(&w.batch.indices, &w.td_errors);
        }
        Ok((loss_value, mean_q))
    }
}

impl Learner for DqnLearner {
    named_config!("dqn", config);
    fn num_envs(&self) -> usize {
        self.config.num_envs
    }

    /// ε-greedy on Q_θ, one draw per env.
    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        self.epsilon = self
            .config
            .epsilon(ctx.global_step, ctx.horizon(self.config.total_timesteps));
        actions.discrete.clear();
        let temperature = self.config.exploration_temperature;
        for row in obs.chunks_exact(self.obs_dim) {
            let action = if self.config.exploration == Exploration::Boltzmann {
                // q_values' body, so that Q (on the acting tape) and the
                // generator are borrowed apart.
                let (tape, bound) = self.acting.begin(&self.online);
                let x = tape.leaf(&[1, row.len()], row, false)?;
                let q = self.net.forward(tape, bound, x)?;
                boltzmann(tape.value(q)?.data(), temperature, &mut self.rng)
            } else if uniform01(&mut self.rng) < self.epsilon {
                self.rng.random_range(0..self.num_actions)
            } else {
                argmax(self.q_values(row)?)
            };
            actions.discrete.push(action);
        }
        self.chosen.clone_from(&actions.discrete);
        Ok(())
    }

    /// Every transition, with its true next observation, through its env's
    /// n-step window into the replay buffer.
    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let d = self.obs_dim;
        let completed = &mut self.scratch.completed;
        for (e, window) in self.windows.iter_mut().enumerate() {
            completed.clear();
            window.push(
                &step.obs[e * d..(e + 1) * d],
                &[self.chosen[e] as f32],
                step.rewards[e],
                &step.real_next_obs[e * d..(e + 1) * d],
                step.terminated[e],
                step.truncated[e],
                completed,
            );
            for t in completed.iter() {
                self.replay.push(t);
            }
        }
        Ok(())
    }

    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let c = &self.config;
        let step = ctx.global_step;
        let before = step.saturating_sub(c.num_envs as u64);
        let horizon = ctx.horizon(c.total_timesteps);
        let ready = step > c.replay.learning_starts && self.replay.len() >= c.replay.batch_size;
        if ready && crossed(before, step, c.replay.train_freq) {
            if c.anneal_lr {
                self.optimizer
                    .set_lr(annealed_rate(c.learning_rate, step, horizon))?;
            }
            let steps = self.config.replay.gradient_steps;
            let (mut loss, mut q) = (0.0, 0.0);
            for _ in 0..steps {
                crate::interrupt::check()?;
                let (l, v) = self.gradient_step(step, horizon)?;
                (loss, q) = (loss + l / steps as f64, q + v / steps as f64);
            }
            metrics.push("td_loss", loss);
            metrics.push("q_values", q);
            metrics.push("epsilon", self.epsilon);
        }
        if crossed(before, step, self.config.target_update_interval) {
            if self.config.replay.tau >= 1.0 {
                self.target.copy_from(&self.online)?;
            } else {
                self.target.polyak(&self.online, self.config.replay.tau)?;
            }
        }
        Ok(())
    }

    fn greedy(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        Ok(PolicyAction::Discrete(argmax(self.q_values(obs)?)))
    }

    checkpoint_parts! {
        "q_network." => online, optimizer;
        "target_network." => target;
    }

    fn loaded(&mut self, _ctx: &Context) {
        self.acting.invalidate();
    }

    fn save_state(&self, out: &mut Encoder) {
        encode_rng(&self.rng, out);
        let chosen: Vec<f64> = self.chosen.iter().map(|&a| a as f64).collect();
        out.f64(self.epsilon).f64s(&chosen);
        self.windows.iter().for_each(|w| w.encode(out));
    }

    fn load_state(&mut self, input: &mut Decoder<'_>) -> Result<()> {
        self.rng = decode_rng(input)?;
        self.epsilon = input.f64("epsilon")?;
        let chosen = input.f64s(None, "actions")?;
        self.chosen = chosen.into_iter().map(|a| a as usize).collect();
        for w in &mut self.windows {
            w.decode(input)?;
        }
        Ok(())
    }

    fn replay(&self) -> Option<&Replay> {
        Some(&self.replay)
    }

    fn replay_mut(&mut self) -> Option<&mut Replay> {
        Some(&mut self.replay)
    }
}
