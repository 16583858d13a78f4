//! TD3 (Fujimoto, van Hoof & Meger 2018, "Addressing Function Approximation
//! Error in Actor-Critic Methods"): DDPG with three changes against the
//! overestimation of Q, as CleanRL's `td3_continuous_action.py` and SB3's
//! `TD3`.
//!
//! A deterministic actor μ_φ(s) ∈ [−1, 1]ᴰ, twin critics Q_θ₁, Q_θ₂ and
//! their target copies φ′, θ′₁, θ′₂. Each gradient step on a replayed
//! minibatch:
//!
//! 1. Target policy smoothing: ã′ = clip(μ_φ′(s′) + clip(ε, −c, c), −1, 1),
//!    ε ~ N(0, σ̃²) (σ̃ = `policy_noise` 0.2, c = `noise_clip` 0.5).
//! 2. Clipped double-Q target: y = r + γ(1 − terminated)·minᵢ Q_θ′ᵢ(s′, ã′)
//!    (bootstrapped on truncation).
//! 3. Critic loss L(θ) = mean (Q_θ₁(s, a) − y)² + mean (Q_θ₂(s, a) − y)²,
//!    one Adam step on both critics.
//! 4. Every `policy_frequency` (2) critic steps, a delayed actor step on
//!    J(φ) = −mean Q_θ₁(s, μ_φ(s)), then Polyak updates of all three
//!    targets: θ′ ← τθ + (1 − τ)θ′ (τ 0.005).
//!
//! Acting: μ_φ(s) plus exploration noise (Gaussian σ = `exploration_noise`
//! 0.1, or Ornstein–Uhlenbeck), clipped to [−1, 1], after
//! `learning_starts` steps of uniform random actions; actions are mapped
//! onto the env's bounds by [`crate::offpolicy`].
//!
//! The names are CleanRL's (SB3's `train_freq` and `gradient_steps` added).
//! The defaults are SB3's TD3 (lr 1e-3, γ 0.99, 1M buffer, 100 warm-up
//! steps, batch 256, τ 0.005, one gradient step per env step, policy delay
//! 2, smoothing noise 0.2 clipped at 0.5) with CleanRL's Gaussian
//! exploration noise 0.1 (SB3 adds none unless asked) and CleanRL's 256-256
//! networks (rl-zoo: 400-300, `--set net_arch=[400,300]`). On the envs
//! rl-baselines3-zoo tunes (Pendulum-v1: γ 0.98, 200k buffer, 10k warm-up
//! steps) a run starts from its settings ([`crate::presets`]).
//! [`crate::ddpg`] is this update with one critic, no smoothing and no delay.

use crate::acting::ActingCache;
use crate::buffers::Batch;
use crate::config::{config_struct, to_table};
use crate::error::Result;
use crate::exploration::{ActionNoise, NoiseType};
use crate::networks::scalar;
use crate::networks::{deterministic_actor, Critics};
use crate::offpolicy::{ActOn, OffPolicy, OffPolicySettings, ReplaySpec, ReplayUpdate, StepReport};
use crate::persist::Persist;
use crate::targets::batch_targets;
use crate::trainer::{EnvSource, Trainer};
use drl_autograd::{Tape, Tensor};
use drl_nn::init::{standard_normal, Rng};
use drl_nn::{Adam, Bound, Optimizer, ParamStore, Sequential};

config_struct! {
    /// Hyperparameters of TD3 (CleanRL's names; SB3's defaults, CleanRL's noise).
    pub struct Td3Config {
        /// Adam's step size for the actor and the critics (CleanRL: 3e-4).
        learning_rate: f64 = 1e-3 => positive,
        /// σ̃ of the target policy smoothing noise, in [−1, 1] action units.
        policy_noise: f64 = 0.2 => non_negative,
        /// Clip c of the target policy smoothing noise.
        noise_clip: f64 = 0.5 => non_negative,
        /// σ of the exploration noise, in [−1, 1] action units.
        exploration_noise: f64 = 0.1 => non_negative,
        /// The exploration noise: "normal" or "ornstein-uhlenbeck" (SB3's rl-zoo names).
        noise_type: NoiseType = NoiseType::Normal,
        /// Critic steps per (delayed) actor and target update.
        policy_frequency: u64 = 2 => positive,
        /// Hidden widths of the actor and of each critic (ReLU; rl-zoo Pendulum: [400, 300]).
        net_arch: Vec<usize> = vec![256, 256] => positive,
    }
    flatten replay: OffPolicySettings = OffPolicySettings::default();
}

/// The switches that make the update TD3's or DDPG's.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DeterministicSettings {
    pub algo: &'static str,
    pub config: toml::Table,
    pub loop_settings: OffPolicySettings,
    pub learning_rate: f64,
    pub tau: f64,
    /// 2 critics with the min target (TD3) or 1 (DDPG).
    pub n_critics: usize,
    /// Target policy smoothing σ̃ and clip c (0: none).
    pub policy_noise: f64,
    pub noise_clip: f64,
    pub exploration_noise: f64,
    pub noise_type: NoiseType,
    pub policy_frequency: u64,
    pub net_arch: Vec<usize>,
}

/// TD3 (and DDPG) on the off-policy loop: build one with [`Td3::new`]
/// (or [`crate::ddpg::Ddpg::new`]).
pub type Td3 = Trainer<OffPolicy<Td3Update>>;

/// A deterministic actor with one or two critics: TD3, and DDPG as its
/// special case.
pub struct Td3Update {
    s: DeterministicSettings,
    action_dim: usize,
    actor_net: Sequential,
    actor: ParamStore<f32>,
    actor_target: ParamStore<f32>,
    critics: Critics,
    critics_target: Critics,
    actor_optimizer: Box<dyn Optimizer<f32>>,
    q_optimizer: Box<dyn Optimizer<f32>>,
    noise: ActionNoise,
    critic_steps: u64,
    actor_loss: f64,
    // Reused buffers.
    acting: ActingCache,
    target_tape: Tape<f32>,
    // One tape per graph: a tape shared by the critic and the actor steps
    // resizes (and zero-fills) its buffers twice an update.
    critic_tape: Tape<f32>,
    actor_tape: Tape<f32>,
    actor_bound: Bound,
    critic_bound: Bound,
    next_actions: Tensor<f32>,
    next_values: Vec<f32>,
    targets: Tensor<f32>,
}

impl Td3 {
    /// A TD3 agent on `env` (a bounded box action space).
    pub fn new(config: Td3Config, env: EnvSource, seed: u64) -> Result<Td3> {
        crate::config::AlgoConfig::validate(&config)?;
        let settings = DeterministicSettings {
            algo: "td3",
            config: to_table(&config)?,
            loop_settings: config.replay.clone(),
            learning_rate: config.learning_rate,
            tau: config.replay.tau,
            n_critics: 2,
            policy_noise: config.policy_noise,
            noise_clip: config.noise_clip,
            exploration_noise: config.exploration_noise,
            noise_type: config.noise_type,
            policy_frequency: config.policy_frequency,
            net_arch: config.net_arch.clone(),
        };
        Self::with_settings(settings, env, seed)
    }

    pub(crate) fn with_settings(
        s: DeterministicSettings,
        env: EnvSource,
        seed: u64,
    ) -> Result<Td3> {
        let replay = s.loop_settings.clone();
        crate::offpolicy::agent(&replay, env, seed, |dims| Td3Update::new(s, dims, seed))
    }
}

impl Td3Update {
    /// The networks and optimizers for observations of `obs_dim` floats
    /// and actions of `action_dim`.
    fn new(
        s: DeterministicSettings,
        (obs_dim, action_dim): (usize, usize),
        seed: u64,
    ) -> Result<Self> {
        let mut rng = drl_nn::init::rng(seed);
        let mut actor = ParamStore::new();
        let actor_net =
            deterministic_actor(obs_dim, action_dim, &s.net_arch, &mut actor, &mut rng)?;
        let critics = Critics::new(obs_dim, action_dim, &s.net_arch, s.n_critics, &mut rng)?;
        let noise = ActionNoise::new(s.noise_type, s.exploration_noise, action_dim);
        let batch = s.loop_settings.batch_size;
        Ok(Td3Update {
            action_dim,
            actor_net,
            actor_target: actor.clone(),
            actor,
            critics_target: critics.clone(),
            critics,
            actor_optimizer: Box::new(Adam::new(s.learning_rate)),
            q_optimizer: Box::new(Adam::new(s.learning_rate)),
            noise,
            critic_steps: 0,
            actor_loss: 0.0,
            acting: ActingCache::new(),
            target_tape: Tape::inference(),
            critic_tape: Tape::new(),
            actor_tape: Tape::new(),
            actor_bound: Bound::new(),
            critic_bound: Bound::new(),
            next_actions: Tensor::zeros(&[batch, action_dim])?,
            next_values: Vec::with_capacity(batch),
            targets: Tensor::zeros(&[batch])?,
            s,
        })
    }

    /// The critic-side target y for the batch, into `self.targets`.
    fn compute_targets(&mut self, batch: &Batch, rng: &mut Rng) -> Result<()> {
        let tape = &mut self.target_tape;
        tape.reset();
        self.actor_target.bind_into(tape, &mut self.actor_bound);
        let next_obs = tape.input(&batch.next_obs);
        let mu = self.actor_net.forward(tape, &self.actor_bound, next_obs)?;
        // ã′ = clip(μ′(s′) + clip(ε, −c, c), −1, 1).
        let (sigma, clip) = (self.s.policy_noise, self.s.noise_clip);
        for (out, &m) in self
            .next_actions
            .data_mut()
            .iter_mut()
            .zip(tape.value(mu)?.data())
        {
            let eps = if sigma > 0.0 {
                (sigma * standard_normal(rng)).clamp(-clip, clip) as f32
            } else {
                0.0
            };
            *out = (m + eps).clamp(-1.0, 1.0);
        }
        self.critics_target
            .store
            .bind_into(tape, &mut self.critic_bound);
        let next_actions = tape.input(&self.next_actions);
        let q = self
            .critics_target
            .min_q(tape, &self.critic_bound, next_obs, next_actions)?;
        self.next_values.clear();
        self.next_values.extend_from_slice(tape.value(q)?.data());
        batch_targets(batch, &self.next_values, &mut self.targets);
        Ok(())
    }

    /// One actor step on J(φ) = −mean Q₁(s, μ_φ(s)); the critics are
    /// constants of it (bound without gradients).
    fn actor_step(&mut self, batch: &Batch) -> Result<f64> {
        let tape = &mut self.actor_tape;
        tape.reset();
        tape.set_grad_enabled(false);
        self.critics.store.bind_into(tape, &mut self.critic_bound);
        tape.set_grad_enabled(true);
        self.actor.bind_into(tape, &mut self.actor_bound);
        let obs = tape.input(&batch.obs);
        let mu = self.actor_net.forward(tape, &self.actor_bound, obs)?;
        let q1 = self.critics.q1(tape, &self.critic_bound, obs, mu)?;
        let mean_q = tape.mean_all(q1)?;
        let loss = tape.neg(mean_q)?;
        let value = scalar(tape, loss)?;
        tape.backward(loss)?;
        self.actor.take_grads(tape, &self.actor_bound)?;
        self.actor_optimizer.step(&mut self.actor)?;
        self.acting.invalidate();
        Ok(value)
    }
}

impl ReplayUpdate for Td3Update {
    fn algo(&self) -> &'static str {
        self.s.algo
    }
    fn config(&self) -> Result<toml::Table> {
        Ok(self.s.config.clone())
    }
    fn spec(&self) -> ReplaySpec {
        let names = &["qf_loss", "qf1_values", "actor_loss"];
        ReplaySpec::continuous(self.s.loop_settings.clone(), names)
    }

    fn greedy(&mut self, on: ActOn<'_>, out: &mut [f32]) -> Result<()> {
        let (tape, bound) = self.acting.begin(&self.actor);
        let x = tape.leaf(&[1, on.obs.len()], on.obs, false)?;
        let mu = self.actor_net.forward(tape, bound, x)?;
        out.copy_from_slice(&tape.value(mu)?.data()[..self.action_dim]);
        Ok(())
    }

    fn explore(&mut self, on: ActOn<'_>, rng: &mut Rng, out: &mut [f32]) -> Result<()> {
        self.greedy(on, out)?;
        self.noise.add(rng, out);
        for a in out.iter_mut() {
            *a = a.clamp(-1.0, 1.0);
        }
        Ok(())
    }

    fn episode_start(&mut self) {
        self.noise.reset();
    }

    fn update(&mut self, batch: &Batch, rng: &mut Rng, report: &mut StepReport) -> Result<()> {
        self.compute_targets(batch, rng)?;
        let (qf_loss, q1) = self.critics.regress(
            &mut self.critic_tape,
            &mut self.critic_bound,
            batch,
            &self.targets,
            self.q_optimizer.as_mut(),
        )?;
        self.critic_steps += 1;
        if self.critic_steps.is_multiple_of(self.s.policy_frequency) {
            self.actor_loss = self.actor_step(batch)?;
            self.actor_target.polyak(&self.actor, self.s.tau)?;
            self.critics_target
                .store
                .polyak(&self.critics.store, self.s.tau)?;
        }
        report
            .metrics
            .copy_from_slice(&[qf_loss, q1, self.actor_loss]);
        Ok(())
    }

    /// The actor, the twin critics and both targets; the exploration
    /// noise's process and the last actor loss (reported between delayed
    /// actor steps).
    fn persist(&mut self) -> Persist<'_> {
        let (actor, critics) = (self.actor_optimizer.as_mut(), self.q_optimizer.as_mut());
        Persist::new()
            .network("actor.", &mut self.actor, Some(actor))
            .network("critic.", &mut self.critics.store, Some(critics))
            .network("target_actor.", &mut self.actor_target, None)
            .network("target_critic.", &mut self.critics_target.store, None)
            .states([&mut self.noise, &mut self.actor_loss])
    }

    fn parameters_changed(&mut self) {
        self.acting.invalidate();
        self.critic_steps = self.q_optimizer.steps();
    }
}
