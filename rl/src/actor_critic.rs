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
//! Separate tanh MLPs for the actor and the critic (or, with `shared_trunk`,
//! one MLP with a value head beside the policy head), Adam (its rate annealed
//! to 0 over the run with `anneal_lr`), optional gradient clipping;
//! categorical or Gaussian policies.
//!
//! The defaults (16 envs, lr 1e-3 annealed, over the registry's 200,000
//! steps) reach 500 on CartPole-v1 on every seed tried that was not used to
//! choose them (901–905: 500, 500, 500, 500, 497; docs/benchmarks.md).
//! With 4 envs and a constant rate, the first defaults, a run's last policy
//! was often one that had collapsed (9 to 500 over five seeds): the TD error
//! of 4 transitions is a noisy step, and a constant rate keeps taking it.

use crate::agent::PolicyAction;
use crate::config::{config_struct, named_config, Horizon};
use crate::distributions::ActionDist;
use crate::error::{Result, RlError};
use crate::learner::{ActionBatch, Context, Learner, LoopShape, Metrics, PolicyQuery, StepBatch};
use crate::persist::Persist;
use crate::policy::{ActorCritic, Forward, PolicyActing, PolicyShape};
use crate::schedule::annealed_rate;
use crate::trainer::{EnvSource, EnvSpaces, Trainer};
use drl_autograd::Tape;
use drl_nn::init::Rng;
use drl_nn::{clip_grad_norm, Adam, Bound, Optimizer};

config_struct! {
    /// Hyperparameters of the one-step actor-critic.
    pub struct ActorCriticConfig {
        /// Env steps the learning rate anneals over ("auto": the run's length).
        total_timesteps: Horizon = Horizon::Auto,
        /// Adam's step size (both networks).
        learning_rate: f64 = 1e-3 => positive,
        /// Anneal the learning rate linearly to 0 over total_timesteps.
        anneal_lr: bool = true,
        /// Parallel envs N (each step updates on N transitions).
        num_envs: usize = 16 => count(crate::config::MAX_ENVS),
        /// Discount factor γ.
        gamma: f64 = 0.99 => unit_interval,
        /// Entropy bonus coefficient.
        ent_coef: f64 = 0.01 => non_negative,
        /// Value loss coefficient.
        vf_coef: f64 = 1.0 => non_negative,
        /// Global gradient-norm clip (L2; 0: none).
        max_grad_norm: f64 = 0.5 => non_negative,
    }
    flatten policy: PolicyShape = PolicyShape::default();
}

/// A one-step actor-critic agent: the shared loop around [`ActorCriticLearner`].
pub type OneStepActorCritic = Trainer<ActorCriticLearner>;

impl OneStepActorCritic {
    /// A fresh agent on `env` (discrete or box actions; flat or image observations).
    pub fn new(config: ActorCriticConfig, env: EnvSource, seed: u64) -> Result<OneStepActorCritic> {
        Trainer::build(env, seed, |spaces| {
            ActorCriticLearner::new(config, spaces, seed)
        })
    }
}

/// The networks and the per-step update of the one-step actor-critic.
pub struct ActorCriticLearner {
    config: ActorCriticConfig,
    net: ActorCritic,
    optimizer: Box<dyn Optimizer<f32>>,
    rng: Rng,
    /// π(·|s) and V(s) of the last act, recorded on the training tape.
    forward: Option<Forward>,
    loss: Option<f64>,
    not_terminal: Vec<f32>,
    rewards: Vec<f32>,
    discrete: Vec<usize>,
    continuous: Vec<f32>,
    actions: Vec<f32>,
    tape: Tape<f32>,
    bound: Bound,
    index: Vec<usize>,
    greedy: PolicyActing,
}

impl ActorCriticLearner {
    /// The actor and critic for `obs_space` and `action_space` of the env `env_id`.
    pub fn new(
        config: ActorCriticConfig,
        spaces: &EnvSpaces<'_>,
        seed: u64,
    ) -> Result<ActorCriticLearner> {
        crate::config::AlgoConfig::validate(&config)?;
        let mut rng = drl_nn::init::rng(seed);
        let net_arch = config.policy.net_spec(true);
        let net = ActorCritic::for_spaces("actor-critic", spaces, &net_arch, &mut rng)?;
        let n = config.num_envs;
        Ok(ActorCriticLearner {
            optimizer: Box::new(Adam::new(config.learning_rate)),
            net,
            rng,
            forward: None,
            loss: None,
            not_terminal: vec![0.0; n],
            rewards: vec![0.0; n],
            discrete: Vec::new(),
            continuous: Vec::new(),
            actions: Vec::new(),
            tape: Tape::new(),
            bound: Bound::new(),
            index: Vec::new(),
            greedy: PolicyActing::new(),
            config,
        })
    }
}

impl Learner for ActorCriticLearner {
    named_config!("actor-critic", config);
    fn shape(&self) -> LoopShape {
        LoopShape::envs(self.config.num_envs)
    }

    /// Samples from π(·|s) recorded on the training tape, which the update
    /// then continues.
    fn act(&mut self, obs: &[f32], _ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let rows = obs.len() / self.net.obs_dim.max(1);
        let tape = &mut self.tape;
        tape.reset();
        self.net.store.bind_into(tape, &mut self.bound);
        let x = tape.leaf(&[rows, self.net.obs_dim], obs, false)?;
        let f = self.net.forward(tape, &self.bound, x)?;
        self.actions.clear();
        actions.discrete.clear();
        actions.continuous.clear();
        match &f.dist {
            ActionDist::Categorical(c) | ActionDist::MultiCategorical(c, _) => {
                c.sample(tape, &mut self.rng, &mut self.discrete)?;
                self.actions.extend(self.discrete.iter().map(|&a| a as f32));
                actions.discrete.extend_from_slice(&self.discrete);
            }
            ActionDist::Gaussian(g) => {
                g.sample(tape, &mut self.rng, &mut self.continuous)?;
                self.actions.extend_from_slice(&self.continuous);
                actions.continuous.extend_from_slice(&self.continuous);
                self.net.spec.clip(&mut actions.continuous);
            }
        }
        self.forward = Some(f);
        Ok(())
    }

    /// δ = r + γ(1 − terminated)·V(s′) − V(s) and one gradient step.
    fn observe(&mut self, step: &StepBatch<'_>, ctx: &Context) -> Result<()> {
        let Some(f) = self.forward.take() else {
            return Ok(());
        };
        let (n, d) = (step.num_envs(), self.net.obs_dim);
        if self.config.anneal_lr {
            let start = ctx.global_step.saturating_sub(n as u64);
            let horizon = ctx.horizon(self.config.total_timesteps);
            self.optimizer
                .set_lr(annealed_rate(self.config.learning_rate, start, horizon))?;
        }
        for e in 0..n {
            self.rewards[e] = step.rewards[e] as f32;
            self.not_terminal[e] = f32::from(u8::from(!step.terminated[e]));
        }
        let tape = &mut self.tape;
        let v = f.value.ok_or_else(|| RlError::Config {
            key: "critic".into(),
            message: "actor-critic needs a value network".into(),
        })?;
        let (lp, ent) =
            ActorCritic::log_prob_entropy(tape, &f.dist, &self.actions, &mut self.index)?;
        // V(s′) is a constant of the update (semi-gradient TD(0)).
        let xn = tape.leaf(&[n, d], step.real_next_obs, false)?;
        let vn = self.net.value(tape, &self.bound, xn)?.unwrap_or(v);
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
        self.loss = Some(f64::from(tape.value(loss)?.data()[0]));
        tape.backward(loss)?;
        self.net.store.take_grads(tape, &self.bound)?;
        if self.config.max_grad_norm > 0.0 {
            clip_grad_norm(&mut self.net.store, self.config.max_grad_norm)?;
        }
        self.optimizer.step(&mut self.net.store)?;
        self.greedy.invalidate();
        Ok(())
    }

    fn update(&mut self, _ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        if let Some(loss) = self.loss.take() {
            metrics.push("loss", loss);
        }
        Ok(())
    }

    fn predict(&mut self, query: &PolicyQuery<'_>, rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        self.greedy.predict(&self.net, "actor-critic", query, rng)
    }

    /// The generator: between vector steps nothing else is pending.
    fn persist(&mut self) -> Persist<'_> {
        Persist::new()
            .network("", &mut self.net.store, Some(self.optimizer.as_mut()))
            .state(&mut self.rng)
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.forward = None;
        self.greedy.invalidate();
        Ok(())
    }
}
