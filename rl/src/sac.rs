//! SAC (Haarnoja, Zhou, Abbeel & Levine 2018, "Soft Actor-Critic:
//! Off-Policy Maximum Entropy Deep Reinforcement Learning with a Stochastic
//! Actor"), with the automatic entropy tuning of Haarnoja, Zhou, Hartikainen
//! et al. 2018, "Soft Actor-Critic Algorithms and Applications", as SB3's
//! `SAC` and CleanRL's `sac_continuous_action.py`.
//!
//! A tanh-squashed Gaussian policy π_φ ([`TanhGaussian`]: one MLP whose
//! 2D outputs are the mean and the raw log-std, bounded into [−5, 2] as
//! CleanRL's head), twin critics Q_θ₁, Q_θ₂ with target copies θ′, and the
//! entropy coefficient α = exp(log α). Each gradient step on a replayed
//! minibatch, in SB3's order:
//!
//! 1. Sample ã = tanh(μ_φ(s) + σ_φ(s)·ε), ε ~ N(0, I) (reparameterised),
//!    with log π_φ(ã|s) including the tanh correction.
//! 2. Entropy tuning (`autotune`): one Adam step on
//!    L(log α) = −mean log α·(log π_φ(ã|s) + H̄) (the log-probability a
//!    constant), target entropy H̄ = −D; the α of this step is the one
//!    before it.
//! 3. Soft target, with a′ ~ π_φ(·|s′):
//!    y = r + γ(1 − terminated)·(minᵢ Q_θ′ᵢ(s′, a′) − α·log π_φ(a′|s′)),
//!    bootstrapped on truncation.
//! 4. Critic loss L(θ) = mean (Q_θ₁(s, a) − y)² + mean (Q_θ₂(s, a) − y)²,
//!    one Adam step on both.
//! 5. Every `policy_frequency` critic steps, an actor step on
//!    J(φ) = mean (α·log π_φ(ã|s) − minᵢ Q_θᵢ(s, ã)) through the updated
//!    critics (constants of it).
//! 6. Every `target_network_frequency` steps, θ′ ← τθ + (1 − τ)θ′ (τ 0.005).
//!
//! Acting samples from π_φ after `learning_starts` uniform steps; the greedy
//! action is tanh(μ_φ(s)). Actions live in [−1, 1]ᴰ, mapped onto the env's
//! bounds by [`crate::offpolicy`] (SB3's convention, so the log-probability
//! has no action-scale term and H̄ = −D is in those units).
//!
//! The names are CleanRL's (SB3's `train_freq`, `gradient_steps`). The
//! defaults are rl-zoo's Pendulum-v1 settings, which are SB3's defaults
//! with lr 1e-3 (1M buffer, batch 256, 100 warm-up steps, γ 0.99, τ 0.005,
//! α learned from 1, 256-256 networks, every step an update).

use crate::acting::ActingCache;
use crate::buffers::Batch;
use crate::config::{config_struct, named_config};
use crate::distributions::{sac_log_std, TanhGaussian};
use crate::error::Result;
use crate::networks::Critics;
use crate::networks::{mean_of, scalar};
use crate::offpolicy::{ActOn, OffPolicy, OffPolicySettings, ReplaySpec, ReplayUpdate, StepReport};
use crate::persist::Persist;
use crate::targets::batch_targets;
use crate::trainer::{EnvSource, Trainer};
use drl_autograd::{Tape, Tensor, Var};
use drl_nn::init::{standard_normal, Rng};
use drl_nn::{Activation, Adam, Bound, Mlp, Optimizer, ParamStore, Sequential};

config_struct! {
    /// Hyperparameters of SAC (CleanRL's names; rl-zoo's Pendulum-v1 defaults).
    pub struct SacConfig {
        /// Adam's step size for the policy (CleanRL: 3e-4).
        policy_lr: f64 = 1e-3 => positive,
        /// Adam's step size for the critics and for log α.
        q_lr: f64 = 1e-3 => positive,
        /// Critic steps per actor step (CleanRL: 2).
        policy_frequency: u64 = 1 => positive,
        /// Critic steps per target update.
        target_network_frequency: u64 = 1 => positive,
        /// The entropy coefficient α when it is not tuned (its start is 1 when it is).
        alpha: f64 = 0.2 => positive,
        /// Tune α toward the target entropy −D.
        autotune: bool = true,
        /// Hidden widths of the policy and of each critic (ReLU).
        net_arch: Vec<usize> = vec![256, 256] => positive,
    }
    flatten replay: OffPolicySettings = OffPolicySettings::default();
}

/// SAC on the off-policy loop: build one with [`Sac::new`].
pub type Sac = Trainer<OffPolicy<SacUpdate>>;

/// The networks, optimizers and update of SAC.
pub struct SacUpdate {
    config: SacConfig,
    action_dim: usize,
    target_entropy: f64,
    /// The actor's parameters.
    actor: ParamStore<f32>,
    policy: SquashedPolicy,
    critics: Critics,
    critics_target: Critics,
    /// log α, one value.
    log_alpha: ParamStore<f32>,
    actor_optimizer: Box<dyn Optimizer<f32>>,
    q_optimizer: Box<dyn Optimizer<f32>>,
    alpha_optimizer: Box<dyn Optimizer<f32>>,
    critic_steps: u64,
    last: [f64; 3],
    // Reused buffers.
    acting: ActingCache,
    actor_tape: Tape<f32>,
    critic_tape: Tape<f32>,
    target_tape: Tape<f32>,
    critic_bound: Bound,
    next_values: Vec<f32>,
    targets: Tensor<f32>,
}

/// SAC's actor on a training tape: the network, where its parameters are
/// bound, and the noise ε of the last reparameterised sample.
struct SquashedPolicy {
    net: Sequential,
    bound: Bound,
    noise: Tensor<f32>,
}

/// What [`SquashedPolicy::sample`] records.
struct PolicySample {
    /// The observations' var.
    obs: Var,
    /// ã = tanh(u), `[B, D]`.
    action: Var,
    /// log π(ã|s), `[B]`.
    log_prob: Var,
}

impl SquashedPolicy {
    /// Resets `tape`, binds the actor's parameters `params` and records
    /// ã = tanh(u), u = μ + σ·ε, and log π(ã|s) `[B]` for `obs` `[B, O]`,
    /// ε drawn from `rng`.
    fn sample(
        &mut self,
        tape: &mut Tape<f32>,
        params: &ParamStore<f32>,
        obs: &Tensor<f32>,
        rng: &mut Rng,
    ) -> Result<PolicySample> {
        tape.reset();
        params.bind_into(tape, &mut self.bound);
        let obs = tape.input(obs);
        let out = self.net.forward(tape, &self.bound, obs)?;
        let d = self.noise.dims()[1];
        let mean = tape.narrow(out, 1, 0, d)?;
        let raw = tape.narrow(out, 1, d, d)?;
        let dist = TanhGaussian::sac_head(tape, mean, raw)?;
        for e in self.noise.data_mut() {
            *e = standard_normal(rng) as f32;
        }
        let eps = tape.input(&self.noise);
        let u = dist.rsample(tape, eps)?;
        let action = dist.action(tape, u, None)?;
        let log_prob = dist.log_prob(tape, u, None)?;
        Ok(PolicySample {
            obs,
            action,
            log_prob,
        })
    }
}

impl Sac {
    /// A SAC agent on `env` (a bounded box action space).
    pub fn new(config: SacConfig, env: EnvSource, seed: u64) -> Result<Sac> {
        crate::config::AlgoConfig::validate(&config)?;
        let replay = config.replay.clone();
        crate::offpolicy::agent(&replay, env, seed, |dims| {
            SacUpdate::new(config, dims, seed)
        })
    }
}

impl SacUpdate {
    /// The networks and optimizers for observations of `obs_dim` floats
    /// and actions of `action_dim`.
    fn new(config: SacConfig, (obs_dim, action_dim): (usize, usize), seed: u64) -> Result<Self> {
        let mut rng = drl_nn::init::rng(seed);
        let mut sizes = vec![obs_dim];
        sizes.extend(&config.net_arch);
        sizes.push(2 * action_dim);
        let mut actor = ParamStore::new();
        let bytes = crate::memory::mlp_params(&sizes).and_then(|p| p.checked_mul(20));
        crate::memory::check("actor", "net_arch", bytes)?;
        let actor_net = Mlp::new(&sizes, Activation::Relu).build(&mut actor, "", &mut rng)?;
        let critics = Critics::new(obs_dim, action_dim, &config.net_arch, 2, &mut rng)?;
        let mut log_alpha = ParamStore::new();
        let start = if config.autotune {
            0.0
        } else {
            config.alpha.ln() as f32
        };
        log_alpha.add("log_alpha", Tensor::full(&[1], start)?)?;
        let batch = config.replay.batch_size;
        Ok(SacUpdate {
            action_dim,
            target_entropy: -(action_dim as f64),
            policy: SquashedPolicy {
                net: actor_net,
                bound: Bound::new(),
                noise: Tensor::zeros(&[batch, action_dim])?,
            },
            actor,
            critics_target: critics.clone(),
            critics,
            log_alpha,
            actor_optimizer: Box::new(Adam::new(config.policy_lr)),
            q_optimizer: Box::new(Adam::new(config.q_lr)),
            alpha_optimizer: Box::new(Adam::new(config.q_lr)),
            critic_steps: 0,
            last: [0.0; 3],
            acting: ActingCache::new(),
            actor_tape: Tape::new(),
            critic_tape: Tape::new(),
            target_tape: Tape::inference(),
            critic_bound: Bound::new(),
            next_values: Vec::with_capacity(batch),
            targets: Tensor::zeros(&[batch])?,
            config,
        })
    }

    /// α = exp(log α).
    pub fn alpha(&self) -> f64 {
        f64::from(
            self.log_alpha
                .iter()
                .next()
                .map_or(0.0, |p| p.value().data()[0]),
        )
        .exp()
    }

    /// The actor's output `[2D]` (means, raw log-stds) for one observation.
    fn actor_head(&mut self, obs: &[f32]) -> Result<&[f32]> {
        let (tape, bound) = self.acting.begin(&self.actor);
        let x = tape.leaf(&[1, obs.len()], obs, false)?;
        let out = self.policy.net.forward(tape, bound, x)?;
        Ok(self.acting.tape().value(out)?.data())
    }

    /// The soft target y for the batch, into `self.targets`.
    fn compute_targets(&mut self, batch: &Batch, alpha: f64, rng: &mut Rng) -> Result<()> {
        let tape = &mut self.target_tape;
        let next = self
            .policy
            .sample(tape, &self.actor, &batch.next_obs, rng)?;
        self.critics_target
            .store
            .bind_into(tape, &mut self.critic_bound);
        let q = self
            .critics_target
            .min_q(tape, &self.critic_bound, next.obs, next.action)?;
        self.next_values.clear();
        let (q, lp) = (tape.value(q)?.data(), tape.value(next.log_prob)?.data());
        self.next_values
            .extend(q.iter().zip(lp).map(|(&q, &lp)| q - alpha as f32 * lp));
        batch_targets(batch, &self.next_values, &mut self.targets);
        Ok(())
    }
}

impl ReplayUpdate for SacUpdate {
    named_config!("sac", config);
    fn spec(&self) -> ReplaySpec {
        let names = &[
            "qf_loss",
            "qf1_values",
            "actor_loss",
            "alpha",
            "alpha_loss",
            "entropy",
        ];
        ReplaySpec::continuous(self.config.replay.clone(), names)
    }

    /// tanh(μ_φ(s)).
    fn greedy(&mut self, on: ActOn<'_>, out: &mut [f32]) -> Result<()> {
        let d = self.action_dim;
        let head = self.actor_head(on.obs)?;
        for (a, &m) in out.iter_mut().zip(&head[..d]) {
            *a = m.tanh();
        }
        Ok(())
    }

    /// tanh(μ + σ·ε), ε ~ N(0, I).
    fn explore(&mut self, on: ActOn<'_>, rng: &mut Rng, out: &mut [f32]) -> Result<()> {
        let d = self.action_dim;
        let head = self.actor_head(on.obs)?;
        for (k, a) in out.iter_mut().enumerate() {
            let std = sac_log_std(f64::from(head[d + k])).exp();
            *a = (f64::from(head[k]) + std * standard_normal(rng)).tanh() as f32;
        }
        Ok(())
    }

    fn update(&mut self, batch: &Batch, rng: &mut Rng, report: &mut StepReport) -> Result<()> {
        let alpha = self.alpha();
        let actor_turn = (self.critic_steps + 1).is_multiple_of(self.config.policy_frequency);
        // 1–2: the policy's sample on s and the entropy step.
        let mut sample = None;
        let (mut alpha_loss, mut entropy) = (self.last[1], self.last[2]);
        if actor_turn {
            let tape = &mut self.actor_tape;
            let s = self.policy.sample(tape, &self.actor, &batch.obs, rng)?;
            let mean_log_prob = mean_of(tape, s.log_prob)?;
            entropy = -mean_log_prob;
            let log_alpha = alpha.ln();
            alpha_loss = -log_alpha * (mean_log_prob + self.target_entropy);
            if self.config.autotune {
                // ∂L/∂log α = −mean(log π + H̄).
                let grad = -(mean_log_prob + self.target_entropy);
                for p in self.log_alpha.iter_mut() {
                    p.grad_mut()[0] = grad as f32;
                }
                self.alpha_optimizer.step(&mut self.log_alpha)?;
            }
            sample = Some(s);
        }
        // 3–4: the soft target and the critic step.
        self.compute_targets(batch, alpha, rng)?;
        let (qf_loss, q1) = self.critics.regress(
            &mut self.critic_tape,
            &mut self.critic_bound,
            batch,
            &self.targets,
            self.q_optimizer.as_mut(),
        )?;
        self.critic_steps += 1;
        // 5: the actor step through the updated critics.
        let mut actor_loss = self.last[0];
        if let Some(s) = sample {
            let tape = &mut self.actor_tape;
            tape.set_grad_enabled(false);
            self.critics.store.bind_into(tape, &mut self.critic_bound);
            tape.set_grad_enabled(true);
            let min_q = self
                .critics
                .min_q(tape, &self.critic_bound, s.obs, s.action)?;
            let scaled = tape.mul_scalar(s.log_prob, alpha as f32)?;
            let diff = tape.sub(scaled, min_q)?;
            let loss = tape.mean_all(diff)?;
            actor_loss = scalar(tape, loss)?;
            tape.backward(loss)?;
            self.actor.take_grads(tape, &self.policy.bound)?;
            self.actor_optimizer.step(&mut self.actor)?;
            self.acting.invalidate();
        }
        // 6: the targets.
        if self
            .critic_steps
            .is_multiple_of(self.config.target_network_frequency)
        {
            self.critics_target
                .store
                .polyak(&self.critics.store, self.config.replay.tau)?;
        }
        self.last = [actor_loss, alpha_loss, entropy];
        report
            .metrics
            .copy_from_slice(&[qf_loss, q1, actor_loss, alpha, alpha_loss, entropy]);
        Ok(())
    }

    /// The actor, the twin critics and their target, log α, each with its
    /// optimizer; the metrics of the last actor step, reported until the
    /// next one.
    fn persist(&mut self) -> Persist<'_> {
        let (actor, critics) = (self.actor_optimizer.as_mut(), self.q_optimizer.as_mut());
        let alpha = self.alpha_optimizer.as_mut();
        Persist::new()
            .network("actor.", &mut self.actor, Some(actor))
            .network("critic.", &mut self.critics.store, Some(critics))
            .network("target_critic.", &mut self.critics_target.store, None)
            .network("entropy.", &mut self.log_alpha, Some(alpha))
            .state(&mut self.last)
    }

    fn parameters_changed(&mut self) {
        self.acting.invalidate();
        self.critic_steps = self.q_optimizer.steps();
    }

    /// tanh(μ + σ·ε), as it explores.
    fn drawn(&mut self, on: ActOn<'_>, rng: &mut Rng, out: &mut [f32]) -> Result<()> {
        self.explore(on, rng, out)
    }
}
