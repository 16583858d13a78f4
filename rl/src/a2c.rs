//! A2C, the synchronous advantage actor-critic (Mnih et al. 2016,
//! "Asynchronous Methods for Deep Reinforcement Learning"; synchronous form
//! as OpenAI Baselines and SB3).
//!
//! Each update collects T = `n_steps` steps from N = `num_envs` envs
//! (16 × 5 as the chapter), computes returns and advantages with GAE(λ)
//! ([`crate::returns::gae`]; λ = 1, the default, gives the n-step return
//! bootstrapped with V at the rollout's end, truncations bootstrapped with
//! the final observation's value), and takes one gradient step on
//!
//!   L = −mean(Â·log π_θ(a|s)) − c_ent·mean H[π_θ] + c_v·mean (R − V_θ(s))²
//!
//! with the global gradient norm clipped to `max_grad_norm`, by RMSprop
//! (α 0.99, ε 1e-5, as SB3) or Adam. Actor and critic are separate tanh
//! MLPs with orthogonal init (SB3's `ortho_init`), or with `shared_trunk`
//! one MLP with a value head beside the policy head; a Gaussian policy's
//! noise is state-independent, or with `use_sde` gSDE's
//! ([`crate::distributions::gsde`]). The defaults are SB3's
//! `A2C` except `num_envs` 16 (the chapter), `ent_coef` 0.01 (the paper's
//! entropy bonus; SB3's default is 0) and `learning_rate` 1e-3. On image
//! observations both nets are the MinAtar CNN ([`crate::networks`]) and
//! the registry starts from the MinAtar preset ([`crate::presets`]).

use crate::config::{config_struct, named_config, Horizon, OptimizerKind};
use crate::error::{Result, RlError};
use crate::on_policy::{Finished, OnPolicy, PolicyModel, RolloutSettings, RolloutUpdate};
use crate::policy::{ActorCritic, NetSpec, PolicyShape};
use crate::returns::normalize;
use crate::schedule::annealed_rate;
use crate::trainer::{EnvSource, Trainer};
use drl_autograd::Tape;
use drl_nn::{clip_grad_norm, Bound};

config_struct! {
    /// Hyperparameters of A2C (SB3's names).
    pub struct A2cConfig {
        /// Env steps the learning rate anneals over, when asked ("auto": the run's length).
        total_timesteps: Horizon = Horizon::Auto,
        /// The optimizer's step size.
        learning_rate: f64 = 1e-3 => positive,
        /// Anneal the learning rate linearly to 0 over total_timesteps.
        anneal_lr: bool = false,
        /// Parallel envs N.
        num_envs: usize = 16 => count(crate::config::MAX_ENVS),
        /// Steps per env per update T.
        n_steps: usize = 5 => count(crate::config::MAX_ITEMS),
        /// Discount factor γ.
        gamma: f64 = 0.99 => unit_interval,
        /// GAE λ (1: n-step returns).
        gae_lambda: f64 = 1.0 => unit_interval,
        /// Entropy bonus coefficient.
        ent_coef: f64 = 0.01 => non_negative,
        /// Value loss coefficient.
        vf_coef: f64 = 0.5 => non_negative,
        /// Global gradient-norm clip (L2).
        max_grad_norm: f64 = 0.5 => positive,
        /// "rmsprop" (α 0.99, ε = rms_prop_eps) or "adam".
        optimizer: OptimizerKind = OptimizerKind::RmsProp,
        /// RMSprop's ε (added outside the square root).
        rms_prop_eps: f64 = 1e-5 => positive,
        /// Normalise the advantages of each update.
        normalize_advantage: bool = false,
        /// State-dependent exploration (gSDE, Raffin et al. 2022) for a Gaussian policy: log-std becomes an [H, D] matrix over the actor's last hidden features, noise held over several steps.
        use_sde: bool = false,
        /// With use_sde: env steps between draws of the exploration matrices (0: once per rollout, SB3's -1).
        sde_sample_freq: usize = 0 => up_to(crate::config::MAX_ITEMS),
        /// Normalise observations by running statistics (SB3's VecNormalize).
        normalize_obs: bool = false,
        /// Scale rewards by the running std of the discounted return (SB3's VecNormalize).
        normalize_reward: bool = false,
    }
    flatten policy: PolicyShape = PolicyShape::default();
}

/// An A2C agent: the shared loop around the on-policy learner with A2C's update.
pub type A2c = Trainer<OnPolicy<A2cUpdate>>;

impl A2c {
    /// A fresh agent on `env` (discrete or box actions; flat or image observations).
    pub fn new(config: A2cConfig, env: EnvSource, seed: u64) -> Result<A2c> {
        crate::config::AlgoConfig::validate(&config)?;
        Trainer::build(env, seed, |spaces| {
            let mut rng = drl_nn::init::rng(seed);
            let net_arch = NetSpec {
                gsde: config.use_sde,
                ..config.policy.net_spec(true)
            };
            let net = ActorCritic::for_spaces("a2c", spaces, &net_arch, &mut rng)?;
            // RMSprop's ε is the config's (SB3: 1e-5), Adam's PyTorch's 1e-8.
            let eps = match config.optimizer {
                OptimizerKind::Adam => 1e-8,
                OptimizerKind::RmsProp => config.rms_prop_eps,
            };
            let lr = config.learning_rate;
            let optimizer = config.optimizer.build(lr, eps, 0.99, false);
            let update = A2cUpdate {
                config,
                tape: Tape::new(),
                bound: Bound::new(),
                index: Vec::new(),
            };
            OnPolicy::new(
                update,
                PolicyModel {
                    net,
                    optimizer,
                    rng,
                },
            )
        })
    }
}

/// A2C's update of a rollout: one gradient step on all of it.
pub struct A2cUpdate {
    config: A2cConfig,
    tape: Tape<f32>,
    bound: Bound,
    index: Vec<usize>,
}

impl RolloutUpdate for A2cUpdate {
    named_config!("a2c", config);
    fn settings(&self) -> RolloutSettings {
        let c = &self.config;
        RolloutSettings::new(
            (c.num_envs, c.n_steps),
            (c.gamma, c.gae_lambda),
            (c.normalize_obs, c.normalize_reward),
        )
        .sde_sample_freq(c.sde_sample_freq)
    }

    /// L = −mean(Â·log π) − c_ent·mean H + c_v·mean (R − V)², one step.
    fn update(&mut self, policy: &mut PolicyModel, rollout: Finished<'_>) -> Result<()> {
        let Finished {
            buffer: b,
            ctx,
            metrics,
        } = rollout;
        let c = &self.config;
        if c.anneal_lr {
            // The fraction left at the start of this rollout.
            let start = ctx.global_step - b.len() as u64;
            let horizon = ctx.horizon(c.total_timesteps);
            policy
                .optimizer
                .set_lr(annealed_rate(c.learning_rate, start, horizon))?;
        }
        if c.normalize_advantage {
            normalize(&mut b.advantages);
        }
        let net = &mut policy.net;
        let m = b.len();
        let tape = &mut self.tape;
        tape.reset();
        net.store.bind_into(tape, &mut self.bound);
        let obs = tape.leaf(&[m, b.obs_dim], &b.obs, false)?;
        let f = net.forward_masked(tape, &self.bound, obs, b.all_masks())?;
        let (lp, ent) = ActorCritic::log_prob_entropy(tape, &f.dist, &b.actions, &mut self.index)?;
        let value = f.value.ok_or_else(|| RlError::Config {
            key: "critic".into(),
            message: "A2C needs a value network".into(),
        })?;
        let adv = tape.leaf(&[m], &b.advantages, false)?;
        let weighted = tape.mul(lp, adv)?;
        let pg = tape.mean_all(weighted)?;
        let pg_loss = tape.neg(pg)?;
        let returns = tape.leaf(&[m], &b.returns, false)?;
        let v_loss = tape.mse_loss(value, returns)?;
        let entropy = tape.mean_all(ent)?;
        let e_term = tape.mul_scalar(entropy, -c.ent_coef as f32)?;
        let v_term = tape.mul_scalar(v_loss, c.vf_coef as f32)?;
        let loss = tape.add(pg_loss, e_term)?;
        let loss = tape.add(loss, v_term)?;
        let scalar = |v| -> Result<f64> { Ok(f64::from(tape.value(v)?.data()[0])) };
        metrics.push("loss", scalar(loss)?);
        metrics.push("policy_loss", scalar(pg_loss)?);
        metrics.push("value_loss", scalar(v_loss)?);
        metrics.push("entropy", scalar(entropy)?);
        // SB3's count: one update per rollout.
        let rollout = (c.num_envs * c.n_steps) as u64;
        metrics.push("n_updates", (ctx.global_step / rollout) as f64);
        tape.backward(loss)?;
        net.store.take_grads(tape, &self.bound)?;
        clip_grad_norm(&mut net.store, c.max_grad_norm)?;
        policy.optimizer.step(&mut net.store)?;
        Ok(())
    }
}
