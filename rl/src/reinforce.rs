//! REINFORCE (Williams 1992, "Simple statistical gradient-following
//! algorithms for connectionist reinforcement learning"), the Monte-Carlo
//! policy gradient with reward-to-go and a choice of baseline.
//!
//! After every `episodes_per_update` episodes of one env, with
//! Gₜ = Σₖ γᵏ rₜ₊ₖ to the episode's end ([`crate::returns::returns_to_go`]),
//! one gradient step on
//!
//!   L = −mean_t((Gₜ − bₜ)·log π_θ(aₜ|sₜ)) − c_ent·mean H[π_θ(·|sₜ)]
//!       (+ c_v·mean (Gₜ − V_φ(sₜ))² with a learned baseline),
//!
//! where the baseline bₜ is (exercise 16.2 compares them):
//! * `none`: 0;
//! * `mean`: a running mean of past returns-to-go (an exponential average
//!   of each update's mean G with decay `baseline_decay`);
//! * `value`: a learned V_φ(sₜ) (held constant in the policy term, fitted
//!   by the squared error).
//!
//! An episode cut by the time limit has its last reward bootstrapped with
//! γ·V_φ(s_final) under the learned baseline; otherwise it is cut off with
//! 0. Policies are categorical (discrete actions) or diagonal Gaussian with
//! a state-independent log-std (box actions, clipped at the env). Adam.

use crate::agent::{load_checkpoint, save_checkpoint, Agent, PolicyAction};
use crate::config::{out_of_range, Hyperparameter, Hyperparameters};
use crate::error::Result;
use crate::report::Reporter;
use crate::returns::{bootstrap_truncated, normalize, returns_to_go};
use crate::rollout::{check_finite, Acting, ActionSpec, ActorCritic, NetSpec};
use drl_autograd::Tape;
use drl_envs::{Action, Env};
use drl_nn::init::Rng;
use drl_nn::{clip_grad_norm, Activation, Adam, Bound, Optimizer};
use std::path::Path;

crate::config_struct! {
    /// Hyperparameters of REINFORCE.
    pub struct ReinforceConfig {
        /// Adam's step size (policy and value network).
        learning_rate: f64 = 3e-3,
        /// Discount factor γ.
        gamma: f64 = 0.99,
        /// The baseline: "none", "mean" (running mean of returns) or "value" (learned V).
        baseline: String = "value".to_string(),
        /// Decay of the running-mean baseline's exponential average.
        baseline_decay: f64 = 0.9,
        /// Episodes per gradient step.
        episodes_per_update: usize = 2,
        /// Normalise Gₜ − bₜ over each update (unbiased std).
        normalize_advantage: bool = false,
        /// Entropy bonus coefficient.
        ent_coef: f64 = 0.0,
        /// Value loss coefficient (learned baseline).
        vf_coef: f64 = 0.5,
        /// Global gradient-norm clip (L2; 0: none).
        max_grad_norm: f64 = 0.0,
        /// Hidden widths of the policy (and value) network (tanh).
        net_arch: Vec<usize> = vec![64, 64],
        /// Initial log-std of a Gaussian policy (continuous actions).
        log_std_init: f64 = 0.0,
    }
}

impl ReinforceConfig {
    fn check(&self) -> Result<()> {
        for (key, v) in [
            ("learning_rate", self.learning_rate),
            ("episodes_per_update", self.episodes_per_update as f64),
        ] {
            if v <= 0.0 {
                return Err(out_of_range(key, format!("must be positive, got {v}")));
            }
        }
        for (key, v) in [
            ("gamma", self.gamma),
            ("baseline_decay", self.baseline_decay),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(out_of_range(key, format!("must be in [0, 1], got {v}")));
            }
        }
        for (key, v) in [
            ("ent_coef", self.ent_coef),
            ("vf_coef", self.vf_coef),
            ("max_grad_norm", self.max_grad_norm),
        ] {
            if v < 0.0 {
                return Err(out_of_range(key, format!("must be ≥ 0, got {v}")));
            }
        }
        if !matches!(self.baseline.as_str(), "none" | "mean" | "value") {
            return Err(out_of_range(
                "baseline",
                format!("`{}` is not none, mean or value", self.baseline),
            ));
        }
        Ok(())
    }
}

/// A REINFORCE agent on one env.
pub struct Reinforce {
    config: ReinforceConfig,
    env_id: String,
    env: Box<dyn Env>,
    seed: u64,
    net: ActorCritic,
    optimizer: Adam<f32>,
    rng: Rng,
    global_step: u64,
    episodes: u64,
    started: bool,
    running_mean: Option<f64>,
    // The episodes since the last update.
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    ends: Vec<f32>,
    pending: usize,
    current: Vec<f32>,
    episode_return: f64,
    episode_length: usize,
    // Reused buffers.
    env_action: Vec<f32>,
    returns: Vec<f32>,
    advantages: Vec<f32>,
    final_value: Vec<f32>,
    acting: Acting,
    greedy: Acting,
    tape: Tape<f32>,
    bound: Bound,
    index: Vec<usize>,
}

impl Reinforce {
    /// A fresh agent for `env_id` (discrete or box actions, flat observations).
    pub fn new(config: ReinforceConfig, env_id: &str, seed: u64) -> Result<Reinforce> {
        config.check()?;
        let env = drl_envs::make(env_id)?;
        let spec = ActionSpec::from_space("reinforce", env_id, env.action_space())?;
        let obs_dim = env.obs_dim();
        let mut rng = drl_nn::init::rng(seed);
        let net = ActorCritic::new(
            crate::networks::ObsShape::of(env.observation_space()),
            spec,
            &NetSpec {
                hidden: config.net_arch.clone(),
                activation: Activation::Tanh,
                orthogonal: true,
                critic: config.baseline == "value",
                log_std_init: config.log_std_init,
            },
            &mut rng,
        )?;
        Ok(Reinforce {
            optimizer: Adam::new(config.learning_rate),
            env_id: env_id.to_string(),
            env,
            seed,
            net,
            rng,
            global_step: 0,
            episodes: 0,
            started: false,
            running_mean: None,
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            ends: Vec::new(),
            pending: 0,
            current: vec![0.0; obs_dim],
            episode_return: 0.0,
            episode_length: 0,
            env_action: Vec::new(),
            returns: Vec::new(),
            advantages: Vec::new(),
            final_value: Vec::new(),
            acting: Acting::new(),
            greedy: Acting::new(),
            tape: Tape::new(),
            bound: Bound::new(),
            index: Vec::new(),
            config,
        })
    }

    /// One gradient step on the stored episodes.
    fn update(&mut self, reporter: &mut dyn Reporter) -> Result<()> {
        let m = self.rewards.len();
        let gamma = self.config.gamma as f32;
        self.returns.resize(m, 0.0);
        returns_to_go(&self.rewards, &self.ends, gamma, &mut self.returns)?;
        let mean_g = self.returns.iter().map(|&g| f64::from(g)).sum::<f64>() / m.max(1) as f64;

        let tape = &mut self.tape;
        tape.reset();
        self.net.store.bind_into(tape, &mut self.bound);
        let d = self.net.obs_dim;
        let obs = tape.leaf(&[m, d], &self.obs, false)?;
        let f = self.net.forward(tape, &self.bound, obs)?;
        let (lp, ent) =
            ActorCritic::log_prob_entropy(tape, &f.dist, &self.actions, &mut self.index)?;
        // The baseline, constant in the policy term.
        self.advantages.clear();
        match (self.config.baseline.as_str(), f.value) {
            ("value", Some(v)) => {
                let v = tape.value(v)?.data();
                self.advantages
                    .extend(self.returns.iter().zip(v).map(|(g, v)| g - v));
            }
            ("mean", _) => {
                let b = self.running_mean.unwrap_or(0.0) as f32;
                self.advantages.extend(self.returns.iter().map(|g| g - b));
            }
            _ => self.advantages.extend_from_slice(&self.returns),
        }
        if self.config.normalize_advantage {
            normalize(&mut self.advantages);
        }
        let adv = tape.leaf(&[m], &self.advantages, false)?;
        let weighted = tape.mul(lp, adv)?;
        let pg = tape.mean_all(weighted)?;
        let pg_loss = tape.neg(pg)?;
        let entropy = tape.mean_all(ent)?;
        let e_term = tape.mul_scalar(entropy, -self.config.ent_coef as f32)?;
        let mut loss = tape.add(pg_loss, e_term)?;
        let mut v_loss_value = 0.0;
        if let Some(v) = f.value {
            let g = tape.leaf(&[m], &self.returns, false)?;
            let v_loss = tape.mse_loss(v, g)?;
            v_loss_value = f64::from(tape.value(v_loss)?.data()[0]);
            let v_term = tape.mul_scalar(v_loss, self.config.vf_coef as f32)?;
            loss = tape.add(loss, v_term)?;
        }
        let loss_value = f64::from(tape.value(loss)?.data()[0]);
        check_finite(loss_value, "reinforce loss", self.global_step)?;
        tape.backward(loss)?;
        self.net.store.take_grads(tape, &self.bound)?;
        if self.config.max_grad_norm > 0.0 {
            clip_grad_norm(&mut self.net.store, self.config.max_grad_norm)?;
        }
        self.optimizer.step(&mut self.net.store)?;
        self.acting.invalidate();
        self.greedy.invalidate();
        let decay = self.config.baseline_decay;
        self.running_mean = Some(match self.running_mean {
            Some(b) => decay * b + (1.0 - decay) * mean_g,
            None => mean_g,
        });
        reporter.update(
            self.global_step,
            &[
                ("loss", loss_value),
                ("policy_loss", f64::from(tape.value(pg_loss)?.data()[0])),
                ("value_loss", v_loss_value),
                ("entropy", f64::from(tape.value(entropy)?.data()[0])),
                ("mean_return_to_go", mean_g),
            ],
        );
        for v in [
            &mut self.obs,
            &mut self.actions,
            &mut self.rewards,
            &mut self.ends,
        ] {
            v.clear();
        }
        self.pending = 0;
        Ok(())
    }
}

impl Agent for Reinforce {
    fn algo(&self) -> &'static str {
        "reinforce"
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
            self.env.reset(Some(self.seed), &mut self.current)?;
            self.started = true;
        }
        while self.global_step < until_step && !reporter.should_stop() {
            self.acting
                .act(&self.net, &self.current, Some(&mut self.rng))?;
            self.obs.extend_from_slice(&self.current);
            self.actions.extend_from_slice(&self.acting.actions);
            let step = match &self.net.spec {
                ActionSpec::Discrete(_) => self
                    .env
                    .step(Action::Discrete(self.acting.discrete[0]), &mut self.current)?,
                ActionSpec::Continuous { .. } => {
                    self.env_action.clear();
                    self.env_action.extend_from_slice(&self.acting.continuous);
                    self.net.spec.clip(&mut self.env_action);
                    self.env
                        .step(Action::Continuous(&self.env_action), &mut self.current)?
                }
            };
            self.global_step += 1;
            self.episode_return += step.reward;
            self.episode_length += 1;
            let mut reward = step.reward as f32;
            if step.truncated && !step.terminated && self.net.critic.is_some() {
                // `current` holds the final observation until the reset.
                let last = std::mem::take(&mut self.current);
                self.acting
                    .values_of(&self.net, &last, &mut self.final_value)?;
                self.current = last;
                reward = bootstrap_truncated(reward, self.config.gamma as f32, self.final_value[0]);
            }
            self.rewards.push(reward);
            self.ends.push(f32::from(u8::from(step.done())));
            if step.done() {
                reporter.episode(self.global_step, self.episode_return, self.episode_length);
                self.episodes += 1;
                self.episode_return = 0.0;
                self.episode_length = 0;
                self.env.reset(None, &mut self.current)?;
                self.pending += 1;
                if self.pending >= self.config.episodes_per_update {
                    self.update(reporter)?;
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
        crate::ppo::greedy_action(&mut self.greedy, &self.net, obs)
    }

    fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint(
            path,
            &self.net.store,
            Some(&self.optimizer),
            self.global_step,
            self.episodes,
        )
    }

    /// Restores the networks, optimizer and step count; the episode in
    /// progress is dropped.
    fn load(&mut self, path: &Path) -> Result<()> {
        let (step, episodes) =
            load_checkpoint(path, &mut self.net.store, Some(&mut self.optimizer))?;
        self.global_step = step;
        self.episodes = episodes;
        self.acting.invalidate();
        self.greedy.invalidate();
        Ok(())
    }
}

/// Builds a REINFORCE agent (for the registry).
pub fn make(env_id: &str, seed: u64, overrides: &[(String, String)]) -> Result<Box<dyn Agent>> {
    let mut config = ReinforceConfig::default();
    config.apply(overrides)?;
    Ok(Box::new(Reinforce::new(config, env_id, seed)?))
}
