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
//! MLPs with orthogonal init (SB3's `ortho_init`). The defaults are SB3's
//! `A2C` except `num_envs` 16 (the chapter), `ent_coef` 0.01 (the paper's
//! entropy bonus; SB3's default is 0) and `learning_rate` 1e-3. On image
//! observations both nets are the MinAtar CNN ([`crate::networks`]) and
//! [`make`] starts from [`A2cConfig::minatar`].

use crate::agent::{load_checkpoint, save_checkpoint, Agent, PolicyAction};
use crate::config::{out_of_range, Hyperparameter, Hyperparameters};
use crate::error::{Result, RlError};
use crate::report::Reporter;
use crate::returns::normalize;
use crate::rollout::{
    check_finite, Acting, ActionSpec, ActorCritic, Collector, NetSpec, RolloutBuffer,
};
use drl_autograd::Tape;
use drl_nn::init::Rng;
use drl_nn::{clip_grad_norm, Activation, Adam, Bound, Optimizer, RmsProp};
use std::path::Path;

crate::config_struct! {
    /// Hyperparameters of A2C (SB3's names).
    pub struct A2cConfig {
        /// Env steps of the whole run (`drl train --steps` sets it; the learning rate anneals over it when asked).
        total_timesteps: u64 = 200_000,
        /// The optimizer's step size.
        learning_rate: f64 = 1e-3,
        /// Anneal the learning rate linearly to 0 over total_timesteps.
        anneal_lr: bool = false,
        /// Parallel envs N.
        num_envs: usize = 16,
        /// Steps per env per update T.
        n_steps: usize = 5,
        /// Discount factor γ.
        gamma: f64 = 0.99,
        /// GAE λ (1: n-step returns).
        gae_lambda: f64 = 1.0,
        /// Entropy bonus coefficient.
        ent_coef: f64 = 0.01,
        /// Value loss coefficient.
        vf_coef: f64 = 0.5,
        /// Global gradient-norm clip (L2).
        max_grad_norm: f64 = 0.5,
        /// "rmsprop" (α 0.99, ε = rms_prop_eps) or "adam".
        optimizer: String = "rmsprop".to_string(),
        /// RMSprop's ε (added outside the square root).
        rms_prop_eps: f64 = 1e-5,
        /// Normalise the advantages of each update.
        normalize_advantage: bool = false,
        /// Hidden widths of the actor and of the critic (tanh).
        net_arch: Vec<usize> = vec![64, 64],
        /// Initial log-std of a Gaussian policy (continuous actions).
        log_std_init: f64 = 0.0,
    }
}

impl A2cConfig {
    fn check(&self) -> Result<()> {
        for (key, v) in [
            ("learning_rate", self.learning_rate),
            ("num_envs", self.num_envs as f64),
            ("n_steps", self.n_steps as f64),
            ("max_grad_norm", self.max_grad_norm),
            ("rms_prop_eps", self.rms_prop_eps),
        ] {
            if v <= 0.0 {
                return Err(out_of_range(key, format!("must be positive, got {v}")));
            }
        }
        for (key, v) in [("gamma", self.gamma), ("gae_lambda", self.gae_lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(out_of_range(key, format!("must be in [0, 1], got {v}")));
            }
        }
        for (key, v) in [("ent_coef", self.ent_coef), ("vf_coef", self.vf_coef)] {
            if v < 0.0 {
                return Err(out_of_range(key, format!("must be ≥ 0, got {v}")));
            }
        }
        if self.optimizer != "rmsprop" && self.optimizer != "adam" {
            return Err(out_of_range(
                "optimizer",
                format!("`{}` is not rmsprop or adam", self.optimizer),
            ));
        }
        Ok(())
    }
}

impl A2cConfig {
    /// rl-zoo's Atari settings for SB3's A2C (16 envs × 5 steps, RMSprop
    /// lr 7e-4 with ε 1e-5, `ent_coef` 0.01, `vf_coef` 0.25, gradient clip
    /// 0.5, γ 0.99) with the MinAtar CNN's 128-unit hidden layer, for the
    /// MinAtar games.
    pub fn minatar() -> A2cConfig {
        A2cConfig {
            total_timesteps: 5_000_000,
            learning_rate: 7e-4,
            num_envs: 16,
            n_steps: 5,
            gamma: 0.99,
            gae_lambda: 1.0,
            ent_coef: 0.01,
            vf_coef: 0.25,
            max_grad_norm: 0.5,
            optimizer: "rmsprop".to_string(),
            rms_prop_eps: 1e-5,
            net_arch: vec![128],
            ..A2cConfig::default()
        }
    }
}

/// An A2C agent on N copies of one env.
pub struct A2c {
    config: A2cConfig,
    env_id: String,
    net: ActorCritic,
    optimizer: Box<dyn Optimizer<f32>>,
    collector: Collector,
    buffer: RolloutBuffer,
    rng: Rng,
    global_step: u64,
    tape: Tape<f32>,
    bound: Bound,
    index: Vec<usize>,
    next_value: Vec<f32>,
    greedy: Acting,
}

impl A2c {
    /// A fresh agent for `env_id` (discrete or box actions, flat observations).
    pub fn new(config: A2cConfig, env_id: &str, seed: u64) -> Result<A2c> {
        config.check()?;
        let collector = Collector::new(env_id, config.num_envs, seed)?;
        let spec = ActionSpec::from_space("a2c", env_id, collector.envs.single_action_space())?;
        let obs_dim = collector.envs.obs_dim();
        let mut rng = drl_nn::init::rng(seed);
        let net = ActorCritic::new(
            crate::networks::ObsShape::of(collector.envs.single_observation_space()),
            spec,
            &NetSpec {
                hidden: config.net_arch.clone(),
                activation: Activation::Tanh,
                orthogonal: true,
                critic: true,
                log_std_init: config.log_std_init,
            },
            &mut rng,
        )?;
        let optimizer: Box<dyn Optimizer<f32>> = if config.optimizer == "adam" {
            Box::new(Adam::new(config.learning_rate))
        } else {
            Box::new(
                RmsProp::new(config.learning_rate)
                    .alpha(0.99)
                    .eps(config.rms_prop_eps),
            )
        };
        let buffer = RolloutBuffer::new(config.n_steps, config.num_envs, obs_dim, net.spec.width());
        Ok(A2c {
            env_id: env_id.to_string(),
            net,
            optimizer,
            collector,
            buffer,
            rng,
            global_step: 0,
            tape: Tape::new(),
            bound: Bound::new(),
            index: Vec::new(),
            next_value: Vec::new(),
            greedy: Acting::new(),
            config,
        })
    }

    /// One update: collect n_steps from every env, one gradient step.
    fn update(&mut self, reporter: &mut dyn Reporter) -> Result<()> {
        let c = &self.config;
        if c.anneal_lr {
            let frac = 1.0 - self.global_step as f64 / c.total_timesteps.max(1) as f64;
            self.optimizer.set_lr(frac.max(0.0) * c.learning_rate)?;
        }
        self.collector.collect(
            &self.net,
            &mut self.buffer,
            c.gamma,
            &mut self.rng,
            &mut self.global_step,
            reporter,
        )?;
        self.collector
            .next_values(&self.net, &mut self.next_value)?;
        let next_done = self.collector.next_done.clone();
        let (gamma, lambda) = (self.config.gamma, self.config.gae_lambda);
        self.buffer
            .compute_gae(&self.next_value, &next_done, gamma, lambda)?;
        if self.config.normalize_advantage {
            normalize(&mut self.buffer.advantages);
        }

        // L = −mean(Â·log π) − c_ent·mean H + c_v·mean (R − V)².
        let b = &self.buffer;
        let m = b.len();
        let tape = &mut self.tape;
        tape.reset();
        self.net.store.bind_into(tape, &mut self.bound);
        let obs = tape.leaf(&[m, b.obs_dim], &b.obs, false)?;
        let f = self.net.forward(tape, &self.bound, obs)?;
        let (lp, ent) = ActorCritic::log_prob_entropy(tape, &f.dist, &b.actions, &mut self.index)?;
        let value = f.value.ok_or(RlError::Config {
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
        let e_term = tape.mul_scalar(entropy, -self.config.ent_coef as f32)?;
        let v_term = tape.mul_scalar(v_loss, self.config.vf_coef as f32)?;
        let loss = tape.add(pg_loss, e_term)?;
        let loss = tape.add(loss, v_term)?;
        let scalar = |v| -> Result<f64> { Ok(f64::from(tape.value(v)?.data()[0])) };
        let metrics = [
            ("loss", scalar(loss)?),
            ("policy_loss", scalar(pg_loss)?),
            ("value_loss", scalar(v_loss)?),
            ("entropy", scalar(entropy)?),
        ];
        check_finite(metrics[0].1, "a2c loss", self.global_step)?;
        tape.backward(loss)?;
        self.net.store.take_grads(tape, &self.bound)?;
        clip_grad_norm(&mut self.net.store, self.config.max_grad_norm)?;
        self.optimizer.step(&mut self.net.store)?;
        self.collector.acting.invalidate();
        self.greedy.invalidate();
        if self.optimizer.steps() % 100 == 0 {
            reporter.update(self.global_step, &metrics);
        }
        Ok(())
    }
}

impl Agent for A2c {
    fn algo(&self) -> &'static str {
        "a2c"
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
        while self.global_step < until_step && !reporter.should_stop() {
            self.update(reporter)?;
        }
        reporter.progress(self.global_step);
        Ok(())
    }

    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        crate::ppo::greedy_action(&mut self.greedy, &self.net, obs)
    }

    fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint(
            path,
            &self.net.store,
            Some(self.optimizer.as_ref()),
            self.global_step,
            self.collector.episodes,
        )
    }

    /// Restores the networks, optimizer and step count; the envs restart
    /// from fresh episodes.
    fn load(&mut self, path: &Path) -> Result<()> {
        let (step, episodes) =
            load_checkpoint(path, &mut self.net.store, Some(self.optimizer.as_mut()))?;
        self.global_step = step;
        self.collector.episodes = episodes;
        self.collector.acting.invalidate();
        self.greedy.invalidate();
        Ok(())
    }
}

/// Builds an A2C agent (for the registry): from [`A2cConfig::minatar`] on
/// image observations, from the defaults otherwise, then the overrides.
pub fn make(env_id: &str, seed: u64, overrides: &[(String, String)]) -> Result<Box<dyn Agent>> {
    let mut config = if crate::networks::observes_images(env_id)? {
        A2cConfig::minatar()
    } else {
        A2cConfig::default()
    };
    config.apply(overrides)?;
    Ok(Box::new(A2c::new(config, env_id, seed)?))
}
