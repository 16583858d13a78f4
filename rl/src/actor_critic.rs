//! One-step actor-critic (Sutton & Barto 2018, "Reinforcement Learning: An
//! Introduction", §13.5; the chapter's §16.4 as it intends it): the TD error
//! drives both heads, one update per env step.
//!
//! For the transition (s, a, r, s′) of each of N envs,
//!
//!   δ = r + γ·(1 − terminated)·V_φ(s′) − V_φ(s)        (s′ the final
//!       observation when the episode ended, so a truncation bootstraps),
//!   L = −mean(sg(δ)·log π_θ(a|s)) + c_v·½·mean δ² − c_ent·mean H[π_θ(·|s)],
//!
//! where sg stops the gradient (the actor's loss is −δ·log π, not a squared
//! difference) and V_φ(s′) is a constant of the update (semi-gradient TD(0)).
//! The I = γᵗ factor of the book's pseudocode is left out, as in practice.
//! Separate tanh MLPs for the actor and the critic, Adam, optional gradient
//! clipping; categorical or Gaussian policies.

use crate::agent::{load_checkpoint, save_checkpoint, Agent, PolicyAction};
use crate::config::{out_of_range, Hyperparameter, Hyperparameters};
use crate::distributions::ActionDist;
use crate::error::{Result, RlError};
use crate::report::Reporter;
use crate::rollout::{check_finite, Acting, ActionSpec, ActorCritic, NetSpec};
use drl_autograd::Tape;
use drl_envs::{VecAction, VecEnv};
use drl_nn::init::Rng;
use drl_nn::{clip_grad_norm, Activation, Adam, Bound, Optimizer};
use std::path::Path;

crate::config_struct! {
    /// Hyperparameters of the one-step actor-critic.
    pub struct ActorCriticConfig {
        /// Adam's step size (both networks).
        learning_rate: f64 = 1e-3,
        /// Parallel envs N (each step updates on N transitions).
        num_envs: usize = 4,
        /// Discount factor γ.
        gamma: f64 = 0.99,
        /// Entropy bonus coefficient.
        ent_coef: f64 = 0.01,
        /// Value loss coefficient.
        vf_coef: f64 = 1.0,
        /// Global gradient-norm clip (L2; 0: none).
        max_grad_norm: f64 = 0.5,
        /// Hidden widths of the actor and of the critic (tanh).
        net_arch: Vec<usize> = vec![64, 64],
        /// Initial log-std of a Gaussian policy (continuous actions).
        log_std_init: f64 = 0.0,
    }
}

impl ActorCriticConfig {
    fn check(&self) -> Result<()> {
        for (key, v) in [
            ("learning_rate", self.learning_rate),
            ("num_envs", self.num_envs as f64),
        ] {
            if v <= 0.0 {
                return Err(out_of_range(key, format!("must be positive, got {v}")));
            }
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(out_of_range(
                "gamma",
                format!("must be in [0, 1], got {}", self.gamma),
            ));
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
        Ok(())
    }
}

/// A one-step actor-critic agent on N copies of one env.
pub struct OneStepActorCritic {
    config: ActorCriticConfig,
    env_id: String,
    envs: VecEnv,
    seed: u64,
    net: ActorCritic,
    optimizer: Adam<f32>,
    rng: Rng,
    global_step: u64,
    episodes: u64,
    started: bool,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    not_terminal: Vec<f32>,
    rewards: Vec<f32>,
    discrete: Vec<usize>,
    continuous: Vec<f32>,
    env_actions: Vec<f32>,
    actions: Vec<f32>,
    tape: Tape<f32>,
    bound: Bound,
    index: Vec<usize>,
    greedy: Acting,
}

impl OneStepActorCritic {
    /// A fresh agent for `env_id` (discrete or box actions, flat observations).
    pub fn new(config: ActorCriticConfig, env_id: &str, seed: u64) -> Result<OneStepActorCritic> {
        config.check()?;
        let envs = VecEnv::make(env_id, config.num_envs)?;
        let spec = ActionSpec::from_space("actor-critic", env_id, envs.single_action_space())?;
        let obs_dim = envs.obs_dim();
        let mut rng = drl_nn::init::rng(seed);
        let net = ActorCritic::new(
            crate::networks::ObsShape::of(envs.single_observation_space()),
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
        let n = config.num_envs;
        Ok(OneStepActorCritic {
            optimizer: Adam::new(config.learning_rate),
            env_id: env_id.to_string(),
            envs,
            seed,
            net,
            rng,
            global_step: 0,
            episodes: 0,
            started: false,
            obs: vec![0.0; n * obs_dim],
            next_obs: vec![0.0; n * obs_dim],
            not_terminal: vec![0.0; n],
            rewards: vec![0.0; n],
            discrete: Vec::new(),
            continuous: Vec::new(),
            env_actions: Vec::new(),
            actions: Vec::new(),
            tape: Tape::new(),
            bound: Bound::new(),
            index: Vec::new(),
            greedy: Acting::new(),
            config,
        })
    }

    /// One env step of every copy and one update on its transitions.
    fn step(&mut self, reporter: &mut dyn Reporter) -> Result<f64> {
        let (n, d) = (self.config.num_envs, self.net.obs_dim);
        let tape = &mut self.tape;
        tape.reset();
        self.net.store.bind_into(tape, &mut self.bound);
        let x = tape.leaf(&[n, d], &self.obs, false)?;
        let f = self.net.forward(tape, &self.bound, x)?;
        // Act from π(·|s) recorded on the training tape.
        self.actions.clear();
        match &f.dist {
            ActionDist::Categorical(c) => {
                c.sample(tape, &mut self.rng, &mut self.discrete)?;
                self.actions.extend(self.discrete.iter().map(|&a| a as f32));
                self.envs.step(VecAction::Discrete(&self.discrete))?;
            }
            ActionDist::Gaussian(g) => {
                g.sample(tape, &mut self.rng, &mut self.continuous)?;
                self.actions.extend_from_slice(&self.continuous);
                self.env_actions.clear();
                self.env_actions.extend_from_slice(&self.continuous);
                self.net.spec.clip(&mut self.env_actions);
                self.envs.step(VecAction::Continuous(&self.env_actions))?;
            }
        }
        self.global_step += n as u64;
        // s′: the final observation of a finished episode, else the next one.
        self.next_obs.copy_from_slice(self.envs.observations());
        for e in 0..n {
            self.rewards[e] = self.envs.rewards()[e] as f32;
            self.not_terminal[e] = f32::from(u8::from(!self.envs.terminated()[e]));
            if let Some(last) = self.envs.final_observation(e) {
                self.next_obs[e * d..(e + 1) * d].copy_from_slice(last);
            }
            if let Some(ep) = self.envs.finished_episode(e) {
                self.episodes += 1;
                reporter.episode(self.global_step, ep.episode_return, ep.length);
            }
        }
        let v = f.value.ok_or(RlError::Config {
            key: "critic".into(),
            message: "actor-critic needs a value network".into(),
        })?;
        let (lp, ent) =
            ActorCritic::log_prob_entropy(tape, &f.dist, &self.actions, &mut self.index)?;
        // δ = r + γ(1 − term)·V(s′) − V(s), V(s′) constant.
        let xn = tape.leaf(&[n, d], &self.next_obs, false)?;
        let vn = self
            .net
            .value(tape, &self.bound, xn)?
            .ok_or(RlError::NonFinite {
                what: "value",
                step: self.global_step,
            })?;
        let vn = tape.detach(vn)?;
        let mask = tape.leaf(&[n], &self.not_terminal, false)?;
        let boot = tape.mul(vn, mask)?;
        let boot = tape.mul_scalar(boot, self.config.gamma as f32)?;
        let r = tape.leaf(&[n], &self.rewards, false)?;
        let target = tape.add(r, boot)?;
        let delta = tape.sub(target, v)?;
        let delta_const = tape.detach(delta)?;
        let weighted = tape.mul(delta_const, lp)?;
        let pg = tape.mean_all(weighted)?;
        let actor_loss = tape.neg(pg)?;
        let d2 = tape.square(delta)?;
        let critic = tape.mean_all(d2)?;
        let critic = tape.mul_scalar(critic, 0.5 * self.config.vf_coef as f32)?;
        let entropy = tape.mean_all(ent)?;
        let e_term = tape.mul_scalar(entropy, -self.config.ent_coef as f32)?;
        let loss = tape.add(actor_loss, critic)?;
        let loss = tape.add(loss, e_term)?;
        let loss_value = f64::from(tape.value(loss)?.data()[0]);
        check_finite(loss_value, "actor-critic loss", self.global_step)?;
        tape.backward(loss)?;
        self.net.store.take_grads(tape, &self.bound)?;
        if self.config.max_grad_norm > 0.0 {
            clip_grad_norm(&mut self.net.store, self.config.max_grad_norm)?;
        }
        self.optimizer.step(&mut self.net.store)?;
        self.greedy.invalidate();
        self.obs.copy_from_slice(self.envs.observations());
        Ok(loss_value)
    }
}

impl Agent for OneStepActorCritic {
    fn algo(&self) -> &'static str {
        "actor-critic"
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
            let obs = self.envs.reset(Some(self.seed))?;
            self.obs.copy_from_slice(obs);
            self.started = true;
        }
        let mut updates = 0u64;
        while self.global_step < until_step && !reporter.should_stop() {
            let loss = self.step(reporter)?;
            updates += 1;
            if updates % 500 == 0 {
                reporter.update(self.global_step, &[("loss", loss)]);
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

    /// Restores the networks, optimizer and step count; the envs restart
    /// from fresh episodes.
    fn load(&mut self, path: &Path) -> Result<()> {
        let (step, episodes) =
            load_checkpoint(path, &mut self.net.store, Some(&mut self.optimizer))?;
        self.global_step = step;
        self.episodes = episodes;
        self.greedy.invalidate();
        Ok(())
    }
}

/// Builds a one-step actor-critic agent (for the registry).
pub fn make(env_id: &str, seed: u64, overrides: &[(String, String)]) -> Result<Box<dyn Agent>> {
    let mut config = ActorCriticConfig::default();
    config.apply(overrides)?;
    Ok(Box::new(OneStepActorCritic::new(config, env_id, seed)?))
}
