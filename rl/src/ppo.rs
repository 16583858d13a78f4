//! PPO (Schulman, Wolski, Dhariwal, Radford & Klimov 2017, "Proximal Policy
//! Optimization Algorithms"), clipped-surrogate variant, as CleanRL's
//! `ppo.py` / `ppo_continuous_action.py` (Huang et al. 2022, "The 37
//! Implementation Details of Proximal Policy Optimization").
//!
//! Each iteration collects T steps from N envs with π_old, computes GAE(λ)
//! advantages Â and returns R = Â + V_old ([`crate::returns::gae`]; on
//! truncation the final observation's value is bootstrapped), then runs
//! `update_epochs` passes over the N·T transitions in `num_minibatches`
//! shuffled minibatches, each one Adam step (ε = 1e-5, gradient norm
//! clipped to `max_grad_norm`) on
//!
//!   ρ = exp(log π_θ(a|s) − log π_old(a|s)),
//!   A = (Â − mean Â)/(std Â + 1e-8) per minibatch (norm_adv),
//!   L_pg = mean max(−A·ρ, −A·clip(ρ, 1 − ε, 1 + ε)),
//!   L_v = ½·mean max((V_θ − R)², (V_old + clip(V_θ − V_old, −ε, ε) − R)²)
//!         (clip_vloss; else ½·mean (V_θ − R)²),
//!   L = L_pg − c_ent·mean H[π_θ] + c_v·L_v.
//!
//! The learning rate falls linearly to 0 over `total_timesteps`
//! (anneal_lr); with `target_kl > 0` the epochs stop once the approximate
//! KL mean((ρ − 1) − log ρ) exceeds it. Actor and critic are separate
//! 64-64 tanh MLPs with orthogonal init (gains √2, 0.01 policy head, 1
//! value head), or with `shared_trunk` one MLP with both heads; continuous actions use a Gaussian with a state-independent
//! log-std, or with `use_sde` gSDE's state-dependent noise held for
//! `sde_sample_freq` steps ([`crate::distributions::gsde`]), clipped to the
//! action bounds at the env.
//!
//! The names are CleanRL's. The defaults are SB3's `PPO` (one env × 2,048
//! steps, 32 minibatches of 64, 10 epochs, lr 3e-4 constant, γ 0.99, λ 0.95,
//! no entropy bonus, no value clipping): general settings for an env no one
//! tuned for (measured on three such envs in docs/benchmarks.md, "Defaults
//! on envs without a preset"). On the envs rl-baselines3-zoo tunes a run
//! starts from its settings instead ([`crate::presets`]): on CartPole-v1 (8
//! envs × 32 steps, one minibatch of 256, 20 epochs, lr 1e-3 annealed, γ
//! 0.98, λ 0.8) `drl train ppo` reaches a return of 500 within its 100,000
//! steps on every seed tried (1–5), in about 4 s. [`PpoConfig::cleanrl`] gives CleanRL `ppo.py`'s
//! defaults exactly (4 envs × 128 steps, 4 minibatches, 4 epochs, lr 2.5e-4,
//! γ 0.99, λ 0.95, ent_coef 0.01, annealed, value clipping), each also noted on its field; with them
//! CartPole-v1 reaches greedy returns of 460–485 at 100,000 steps (seeds 1–5).
//!
//! On image observations actor and critic are each the MinAtar CNN (conv 16
//! 3×3, ReLU, `net_arch`; [`crate::networks`]) and the registry starts
//! from CleanRL `ppo_atari.py`'s settings; on the
//! envs rl-baselines3-zoo tunes, from its settings ([`crate::presets`]).

use crate::config::{config_struct, named_config, out_of_range, Horizon};
use crate::error::{Result, RlError};
pub use crate::losses::{ppo_loss, PpoBatch, PpoLoss, PpoLossConfig};
use crate::on_policy::{Finished, OnPolicy, PolicyModel, RolloutSettings, RolloutUpdate};
use crate::policy::{ActorCritic, NetSpec, PolicyShape};
use crate::returns::explained_variance;
use crate::rollout::{permutation, Minibatch};
use crate::schedule::annealed_rate;
use crate::trainer::{EnvSource, Trainer};
use crate::value_norm::ValueNorm;
use drl_autograd::{Tape, Var};
use drl_nn::{clip_grad_norm, Adam, Bound};

config_struct! {
    /// Hyperparameters of PPO (CleanRL `ppo.py`'s names; SB3's defaults).
    pub struct PpoConfig {
        /// Env steps the learning rate anneals over ("auto": the run's length).
        total_timesteps: Horizon = Horizon::Auto,
        /// Adam's initial step size (CleanRL: 2.5e-4).
        learning_rate: f64 = 3e-4 => positive,
        /// Parallel envs N (CleanRL: 4).
        num_envs: usize = 1 => count(crate::config::MAX_ENVS),
        /// Steps per env per rollout T (SB3's n_steps; CleanRL: 128).
        num_steps: usize = 2048 => count(crate::config::MAX_ITEMS),
        /// Anneal the learning rate linearly to 0 over total_timesteps (CleanRL: true).
        anneal_lr: bool = false,
        /// Discount factor γ.
        gamma: f64 = 0.99 => unit_interval,
        /// GAE λ.
        gae_lambda: f64 = 0.95 => unit_interval,
        /// Minibatches per epoch, each N·T / num_minibatches transitions (SB3: batch_size 64 of 2048; CleanRL: 4).
        num_minibatches: usize = 32 => count(crate::config::MAX_ITEMS),
        /// Passes over each rollout (SB3's n_epochs; CleanRL: 4).
        update_epochs: usize = 10 => count(crate::config::MAX_REPEATS),
        /// Normalise advantages per minibatch.
        norm_adv: bool = true,
        /// The surrogate clipping ε.
        clip_coef: f64 = 0.2 => non_negative,
        /// Clip the value loss around the old values (by clip_coef; CleanRL: true, SB3: off).
        clip_vloss: bool = false,
        /// Entropy bonus coefficient (CleanRL: 0.01).
        ent_coef: f64 = 0.0 => non_negative,
        /// Value loss coefficient.
        vf_coef: f64 = 0.5 => non_negative,
        /// Global gradient-norm clip (L2).
        max_grad_norm: f64 = 0.5 => positive,
        /// Stop the epochs once the approximate KL exceeds this (0: never).
        target_kl: f64 = 0.0 => non_negative,
        /// State-dependent exploration (gSDE, Raffin et al. 2022) for a Gaussian policy: log-std becomes an [H, D] matrix over the actor's last hidden features, noise held over several steps.
        use_sde: bool = false,
        /// With use_sde: env steps between draws of the exploration matrices (0: once per rollout, SB3's -1).
        sde_sample_freq: usize = 0 => up_to(crate::config::MAX_ITEMS),
        /// Adam's ε.
        adam_eps: f64 = 1e-5 => positive,
        /// Let the critic learn normalised returns (MAPPO's ValueNorm; its outputs are denormalised for GAE).
        value_norm: bool = false,
        /// Normalise observations by running statistics (SB3's VecNormalize).
        normalize_obs: bool = false,
        /// Scale rewards by the running std of the discounted return (SB3's VecNormalize).
        normalize_reward: bool = false,
    }
    flatten policy: PolicyShape = PolicyShape::default();
    also check_more;
}

impl PpoConfig {
    fn check_more(&self) -> Result<()> {
        if self.num_minibatches > self.batch_size() {
            return Err(out_of_range(
                "num_minibatches",
                format!(
                    "{} minibatches cannot split a rollout of {} transitions",
                    self.num_minibatches,
                    self.batch_size()
                ),
            ));
        }
        Ok(())
    }

    /// CleanRL `ppo.py`'s defaults.
    pub fn cleanrl() -> PpoConfig {
        PpoConfig {
            learning_rate: 2.5e-4,
            num_envs: 4,
            num_steps: 128,
            gamma: 0.99,
            gae_lambda: 0.95,
            num_minibatches: 4,
            update_epochs: 4,
            ent_coef: 0.01,
            anneal_lr: true,
            clip_vloss: true,
            ..PpoConfig::default()
        }
    }

    /// Transitions per rollout, N·T.
    pub fn batch_size(&self) -> usize {
        self.num_envs * self.num_steps
    }
}

/// A PPO agent: the shared loop around the on-policy learner with PPO's update.
pub type Ppo = Trainer<OnPolicy<PpoUpdate>>;

impl Ppo {
    /// A fresh agent on `env` (discrete or box actions; flat or image observations).
    pub fn new(config: PpoConfig, env: EnvSource, seed: u64) -> Result<Ppo> {
        crate::config::AlgoConfig::validate(&config)?;
        Trainer::build(env, seed, |spaces| {
            let mut rng = drl_nn::init::rng(seed);
            let net_arch = NetSpec {
                gsde: config.use_sde,
                ..config.policy.net_spec(true)
            };
            let mut net = ActorCritic::for_spaces("ppo", spaces, &net_arch, &mut rng)?;
            net.value_norm = config.value_norm.then(ValueNorm::new);
            let optimizer = Box::new(Adam::new(config.learning_rate).eps(config.adam_eps));
            OnPolicy::new(
                PpoUpdate::new(config),
                PolicyModel {
                    net,
                    optimizer,
                    rng,
                },
            )
        })
    }
}

/// PPO's update of a rollout: epochs of clipped-surrogate minibatch steps.
pub struct PpoUpdate {
    config: PpoConfig,
    tape: Tape<f32>,
    bound: Bound,
    order: Vec<usize>,
    minibatch: Minibatch,
    index: Vec<usize>,
    scratch: Vec<f32>,
}

impl PpoUpdate {
    pub(crate) fn new(config: PpoConfig) -> PpoUpdate {
        PpoUpdate {
            config,
            tape: Tape::new(),
            bound: Bound::new(),
            order: Vec::new(),
            minibatch: Minibatch::default(),
            index: Vec::new(),
            scratch: Vec::new(),
        }
    }

    fn loss_config(&self) -> PpoLossConfig {
        let c = &self.config;
        PpoLossConfig {
            clip_coef: c.clip_coef,
            ent_coef: c.ent_coef,
            vf_coef: c.vf_coef,
            norm_adv: c.norm_adv,
            clip_vloss: c.clip_vloss,
        }
    }

    /// One Adam step on the gathered minibatch; returns its loss terms.
    fn minibatch_step(&mut self, policy: &mut PolicyModel) -> Result<MinibatchLoss> {
        let loss_config = self.loss_config();
        let net = &mut policy.net;
        let tape = &mut self.tape;
        tape.reset();
        net.store.bind_into(tape, &mut self.bound);
        let mb = &self.minibatch;
        let obs = tape.leaf(&[mb.len, net.obs_dim], &mb.obs, false)?;
        let mask = (!mb.masks.is_empty()).then_some(mb.masks.as_slice());
        let f = net.forward_masked(tape, &self.bound, obs, mask)?;
        let (lp, ent) = ActorCritic::log_prob_entropy(tape, &f.dist, &mb.actions, &mut self.index)?;
        let value = f.value.ok_or_else(|| RlError::Config {
            key: "critic".into(),
            message: "PPO needs a value network".into(),
        })?;
        let parts = ppo_loss(
            tape,
            lp,
            value,
            ent,
            &PpoBatch {
                old_log_probs: &mb.log_probs,
                advantages: &mb.advantages,
                old_values: &mb.values,
                returns: &mb.returns,
            },
            &loss_config,
            &mut self.scratch,
        )?;
        let scalar = |v: Var| -> Result<f64> { Ok(f64::from(tape.value(v)?.data()[0])) };
        let out = MinibatchLoss {
            loss: scalar(parts.loss)?,
            policy_loss: scalar(parts.pg_loss)?,
            value_loss: scalar(parts.v_loss)?,
            entropy: scalar(parts.entropy_loss)?,
            approx_kl: parts.approx_kl,
            clipfrac: parts.clipfrac,
        };
        tape.backward(parts.loss)?;
        net.store.take_grads(tape, &self.bound)?;
        clip_grad_norm(&mut net.store, self.config.max_grad_norm)?;
        policy.optimizer.step(&mut net.store)?;
        Ok(out)
    }
}

/// The loss terms of one minibatch step, averaged over an update.
#[derive(Debug, Clone, Copy, Default)]
struct MinibatchLoss {
    loss: f64,
    policy_loss: f64,
    value_loss: f64,
    entropy: f64,
    approx_kl: f64,
    clipfrac: f64,
}

impl MinibatchLoss {
    fn add(&mut self, other: &MinibatchLoss) {
        self.loss += other.loss;
        self.policy_loss += other.policy_loss;
        self.value_loss += other.value_loss;
        self.entropy += other.entropy;
        self.approx_kl += other.approx_kl;
        self.clipfrac += other.clipfrac;
    }
}

impl RolloutUpdate for PpoUpdate {
    named_config!("ppo", config);
    fn settings(&self) -> RolloutSettings {
        let c = &self.config;
        RolloutSettings::new(
            (c.num_envs, c.num_steps),
            (c.gamma, c.gae_lambda),
            (c.normalize_obs, c.normalize_reward),
        )
        .sde_sample_freq(c.sde_sample_freq)
    }

    /// The learning rate of this iteration, then `update_epochs` passes of
    /// `num_minibatches` shuffled minibatch steps (stopped early past
    /// `target_kl`).
    fn update(&mut self, policy: &mut PolicyModel, rollout: Finished<'_>) -> Result<()> {
        let Finished {
            buffer,
            ctx,
            metrics,
        } = rollout;
        let c = &self.config;
        if c.anneal_lr {
            let batch = c.batch_size() as u64;
            let iterations = (ctx.horizon(c.total_timesteps) / batch).max(1);
            let iteration = ctx.global_step / batch; // 1 for the first rollout
                                                     // The rate of this rollout's start, on whole rollouts.
            let rate = annealed_rate(
                c.learning_rate,
                iteration.saturating_sub(1) * batch,
                iterations * batch,
            );
            policy.optimizer.set_lr(rate)?;
        }
        if let Some(norm) = &mut policy.net.value_norm {
            // The stored values back to the critic's outputs (the
            // statistics have not moved since they were denormalised),
            // then the returns into the updated units.
            norm.normalize(&mut buffer.values);
            norm.update(&buffer.returns);
            norm.normalize(&mut buffer.returns);
        }
        let batch = buffer.len();
        let mb_size = batch / self.config.num_minibatches;
        let mut sums = MinibatchLoss::default();
        let mut count = 0usize;
        for _ in 0..self.config.update_epochs {
            crate::interrupt::check()?;
            permutation(batch, &mut policy.rng, &mut self.order);
            let mut approx_kl = 0.0;
            for k in 0..self.config.num_minibatches {
                let idx = &self.order[k * mb_size..(k + 1) * mb_size];
                buffer.gather(idx, &mut self.minibatch);
                let out = self.minibatch_step(policy)?;
                sums.add(&out);
                count += 1;
                approx_kl = out.approx_kl;
            }
            if self.config.target_kl > 0.0 && approx_kl > self.config.target_kl {
                break;
            }
        }
        let n = count.max(1) as f64;
        metrics.push("loss", sums.loss / n);
        metrics.push("policy_loss", sums.policy_loss / n);
        metrics.push("value_loss", sums.value_loss / n);
        metrics.push("entropy", sums.entropy / n);
        metrics.push("approx_kl", sums.approx_kl / n);
        metrics.push("clipfrac", sums.clipfrac / n);
        metrics.push(
            "explained_variance",
            explained_variance(&buffer.values, &buffer.returns),
        );
        metrics.push("learning_rate", policy.optimizer.lr());
        metrics.push("clip_range", self.config.clip_coef);
        // SB3's count: every epoch of every rollout, early-stopped or not.
        let rollout = (self.config.num_envs * self.config.num_steps) as u64;
        metrics.push(
            "n_updates",
            ((ctx.global_step / rollout) * self.config.update_epochs as u64) as f64,
        );
        Ok(())
    }
}
