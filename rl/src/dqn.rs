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
//! (exercise 16.1's comparison). The names are SB3's. The defaults are
//! general settings for an env no one tuned for: SB3's `DQN` (a training
//! round every 4 steps, ε from 1 to 0.05, [64, 64], Huber loss, gradient
//! norm 10) with a faster learner than SB3's Atari-minded values, measured
//! better on three envs without a preset (docs/benchmarks.md, "Defaults on
//! envs without a preset"): lr 1e-3 (SB3: 1e-4), the target copied every
//! 500 steps (10,000), a 100k buffer (1M), 1,000 warm-up steps (100),
//! batch 64 (32), ε decayed over the first 20 % (10 %). On the envs
//! rl-baselines3-zoo tunes a run starts from its settings
//! ([`crate::presets`]), on CartPole-v1 with one addition: the learning rate
//! falls linearly to 0 over the run (`anneal_lr`, as PPO's). With rl-zoo's
//! constant rate CartPole runs reach 500 and then oscillate, so the final
//! policy depends on where the run stops; annealed over rl-zoo's 50k steps,
//! 4 of 5 seeds end at 500 and the fifth at 456 (constant: 4 of 5, one at
//! 94). Over 100k steps neither settles (docs/benchmarks.md).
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
use crate::buffers::{annealed_beta, Batch, PrioritySettings};
use crate::config::{config_struct, named_config, Horizon, OptimizerKind};
use crate::error::Result;
pub use crate::exploration::Exploration;
use crate::exploration::{boltzmann, masked_argmax};
use crate::learner::{crossed, discrete_actions, Context, Metrics};
use crate::losses::td_loss;
pub use crate::losses::Loss;
use crate::networks::Network;
use crate::offpolicy::{
    uniform_legal, ActOn, ActionKind, Mask, OffPolicy, OffPolicySettings, ReplaySpec, ReplayUpdate,
    StepReport, WarmUp,
};
use crate::persist::Persist;
use crate::schedule::annealed_rate;
use crate::targets::QTargets;
use crate::trainer::{EnvSource, EnvSpaces, Trainer};
use drl_autograd::{side_by_side, Tape};
use drl_nn::init::{uniform01, Rng};
use drl_nn::{clip_grad_norm, Bound, Optimizer, ParamStore};

config_struct! {
    /// Hyperparameters of DQN (SB3's names; general defaults, see the module doc).
    pub struct DqnConfig {
        /// Env steps the exploration, β and learning-rate schedules span ("auto": the run's length).
        total_timesteps: Horizon = Horizon::Auto,
        /// Parallel envs, each step one transition of each (CleanRL: 1).
        num_envs: usize = 1 => count(crate::config::MAX_ENVS),
        /// The optimizer's step size.
        learning_rate: f64 = 1e-3 => positive,
        /// Anneal the learning rate linearly to 0 over total_timesteps.
        anneal_lr: bool = false,
        /// "adam" or "rmsprop".
        optimizer: OptimizerKind = OptimizerKind::Adam,
        /// The optimizer's ε (Adam: inside the bias-corrected denominator; RMSprop: added to √v).
        optimizer_eps: f64 = 1e-8 => non_negative,
        /// RMSprop's smoothing constant α.
        rmsprop_alpha: f64 = 0.99 => non_negative,
        /// Centered RMSprop (divides by the gradient's running standard deviation).
        rmsprop_centered: bool = false,
        /// Env steps between target-net updates.
        target_update_interval: u64 = 500 => positive,
        /// Fraction of total_timesteps over which ε falls to its final value.
        exploration_fraction: f64 = 0.2 => unit_interval,
        /// Env steps over which ε falls to its final value (0: use exploration_fraction).
        exploration_steps: u64 = 0,
        /// ε at the start.
        exploration_initial_eps: f64 = 1.0 => unit_interval,
        /// ε after the decay.
        exploration_final_eps: f64 = 0.05 => unit_interval,
        /// The exploring policy: "epsilon-linear", "epsilon-exponential" or "boltzmann".
        exploration: Exploration = Exploration::EpsilonLinear,
        /// Boltzmann's temperature T, in units of Q (only for exploration = "boltzmann").
        exploration_temperature: f64 = 1.0 => positive,
        /// Global gradient-norm clip (L2; 0: no clipping).
        max_grad_norm: f64 = 10.0 => non_negative,
        /// Hidden layer widths of the Q network (ReLU between them; after the conv on image observations).
        net_arch: Vec<usize> = vec![64, 64] => positive,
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
        train_freq: 4,
        gradient_steps: 1,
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

/// A DQN agent: the off-policy shell around [`DqnUpdate`] on the shared loop.
pub type Dqn = Trainer<OffPolicy<DqnUpdate>>;

impl Dqn {
    /// A fresh agent on `env` (discrete actions; flat or image observations).
    pub fn new(config: DqnConfig, env: EnvSource, seed: u64) -> Result<Dqn> {
        Trainer::build(env, seed, |spaces| DqnUpdate::learner(config, spaces, seed))
    }
}

/// DQN's networks and update, run by the off-policy shell.
pub struct DqnUpdate {
    config: DqnConfig,
    num_actions: usize,
    net: Network,
    online: ParamStore<f32>,
    target: ParamStore<f32>,
    optimizer: Box<dyn Optimizer<f32>>,
    /// ε at the last exploring step.
    epsilon: f64,
    acting: ActingCache,
    targets: QTargets,
    tape: Tape<f32>,
    bound: Bound,
    action_index: Vec<usize>,
}

impl DqnUpdate {
    /// DQN's learner for observations and discrete actions of `spaces`:
    /// its update in the off-policy shell, on the generator that
    /// initialised its networks (CleanRL's single stream).
    pub fn learner(
        config: DqnConfig,
        spaces: &EnvSpaces<'_>,
        seed: u64,
    ) -> Result<OffPolicy<DqnUpdate>> {
        crate::config::AlgoConfig::validate(&config)?;
        let num_actions = discrete_actions("dqn", spaces)?;
        let obs_dim = spaces.observation.flat_dim();
        crate::offpolicy::check_replay(config.replay.buffer_size, obs_dim, 1)?;
        let mut rng = drl_nn::init::rng(seed);
        let (net, online, target) =
            Network::q_pair(spaces.observation, &config.net_arch, num_actions, &mut rng)?;
        let update = DqnUpdate {
            optimizer: config.optimizer(),
            targets: QTargets::new(config.replay.batch_size)?,
            config,
            num_actions,
            net,
            online,
            target,
            epsilon: 1.0,
            acting: ActingCache::new(),
            tape: Tape::new(),
            bound: Bound::new(),
            action_index: Vec::new(),
        };
        OffPolicy::new(update, spaces, rng)
    }

    /// Q_θ(s, ·) of one observation.
    pub fn q_values(&mut self, obs: &[f32]) -> Result<&[f32]> {
        let (tape, bound) = self.acting.begin(&self.online);
        let x = tape.leaf(&[1, obs.len()], obs, false)?;
        let q = self.net.forward(tape, bound, x)?;
        Ok(self.acting.tape().value(q)?.data())
    }

    /// ε-greedy (or Boltzmann) at the current ε, on `rng`, among the
    /// legal actions of `mask`.
    fn choose(&mut self, obs: &[f32], mask: Mask<'_>, rng: &mut Rng) -> Result<usize> {
        if self.config.exploration == Exploration::Boltzmann {
            let temperature = self.config.exploration_temperature;
            let mut q = self.q_values(obs)?.to_vec();
            if let Some(mask) = mask {
                for (v, &legal) in q.iter_mut().zip(mask) {
                    if !legal {
                        *v = f32::NEG_INFINITY;
                    }
                }
            }
            return Ok(boltzmann(&q, temperature, rng));
        }
        if uniform01(rng) < self.epsilon {
            return Ok(uniform_legal(self.num_actions, mask, rng));
        }
        Ok(masked_argmax(self.q_values(obs)?, mask))
    }
}

impl ReplayUpdate for DqnUpdate {
    named_config!("dqn", config);

    fn spec(&self) -> ReplaySpec {
        let c = &self.config;
        ReplaySpec {
            settings: c.replay.clone(),
            actions: ActionKind::Discrete,
            num_envs: c.num_envs,
            n_step: c.n_step,
            priorities: c.prioritized_replay.then_some(PrioritySettings {
                alpha: c.per_alpha,
                beta_start: c.per_beta,
                epsilon: c.per_eps,
            }),
            warm_up: WarmUp::Explore,
            metric_names: &["td_loss", "q_values"],
        }
    }

    /// argmaxₐ Q_θ(s, a) over the legal actions, as an index.
    fn greedy(&mut self, on: ActOn<'_>, out: &mut [f32]) -> Result<()> {
        out[0] = masked_argmax(self.q_values(on.obs)?, on.mask) as f32;
        Ok(())
    }

    /// ε-greedy on Q_θ with ε at this step (or Boltzmann), among the legal
    /// actions.
    fn explore(&mut self, on: ActOn<'_>, rng: &mut Rng, out: &mut [f32]) -> Result<()> {
        let horizon = on.ctx.horizon(self.config.total_timesteps);
        self.epsilon = self.config.epsilon(on.ctx.global_step, horizon);
        out[0] = self.choose(on.obs, on.mask, rng)? as f32;
        Ok(())
    }

    /// ε-greedy at the current ε (SB3's `predict(deterministic=False)`).
    fn drawn(&mut self, on: ActOn<'_>, rng: &mut Rng, out: &mut [f32]) -> Result<()> {
        out[0] = self.choose(on.obs, on.mask, rng)? as f32;
        Ok(())
    }

    /// The annealed learning rate; PER's annealed β.
    fn begin_round(&mut self, ctx: &Context) -> Result<f64> {
        let c = &self.config;
        let horizon = ctx.horizon(c.total_timesteps);
        if c.anneal_lr {
            self.optimizer
                .set_lr(annealed_rate(c.learning_rate, ctx.global_step, horizon))?;
        }
        Ok(annealed_beta(c.per_beta, ctx.global_step, horizon))
    }

    /// One gradient step on the Huber (or squared) loss of δ = Q_θ(s, a) − y.
    fn update(&mut self, batch: &Batch, _rng: &mut Rng, report: &mut StepReport) -> Result<()> {
        let c = &self.config;
        batch.discrete_actions(&mut self.action_index);

        // The targets (on their own inference tape) and the online forward
        // pass only read the parameters, so on a network whose forward pass
        // is worth a thread they run side by side; the numbers are the same.
        let (net, online, target) = (&self.net, &self.online, &self.target);
        let (targets, tape, bound) = (&mut self.targets, &mut self.tape, &mut self.bound);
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
        let tape = &mut self.tape;
        let q_taken = tape.gather(q, 1, &self.action_index)?;
        let y = tape.input(y);
        let weights = c.prioritized_replay.then_some(&batch.weights);
        let loss = td_loss(tape, q_taken, y, c.loss, weights)?;
        let loss_value = f64::from(tape.value(loss)?.data()[0]);
        tape.backward(loss)?;
        self.online.take_grads(tape, &self.bound)?;
        if c.max_grad_norm > 0.0 {
            clip_grad_norm(&mut self.online, c.max_grad_norm)?;
        }
        self.optimizer.step(&mut self.online)?;
        self.acting.invalidate();

        let q_taken = tape.value(q_taken)?.data();
        let mean_q = q_taken.iter().map(|&v| f64::from(v)).sum::<f64>() / q_taken.len() as f64;
        if c.prioritized_replay {
            let y = self.targets.y.data();
            report
                .td_errors
                .extend(q_taken.iter().zip(y).map(|(q, y)| q - y));
        }
        report.metrics.copy_from_slice(&[loss_value, mean_q]);
        Ok(())
    }

    fn round_metrics(&self, metrics: &mut Metrics) {
        metrics.push("epsilon", self.epsilon);
    }

    /// The target net follows every `target_update_interval` env steps.
    fn after_step(&mut self, before: u64, ctx: &Context) -> Result<()> {
        if crossed(before, ctx.global_step, self.config.target_update_interval) {
            if self.config.replay.tau >= 1.0 {
                self.target.copy_from(&self.online)?;
            } else {
                self.target.polyak(&self.online, self.config.replay.tau)?;
            }
        }
        Ok(())
    }

    fn persist(&mut self) -> Persist<'_> {
        let optimizer = self.optimizer.as_mut();
        Persist::new()
            .network("q_network.", &mut self.online, Some(optimizer))
            .network("target_network.", &mut self.target, None)
            .state(&mut self.epsilon)
    }

    fn parameters_changed(&mut self) {
        self.acting.invalidate();
    }
}
