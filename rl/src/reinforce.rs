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
//! With `measure_grad_variance`, each update also reports `grad_variance`,
//! the variance of the single-episode estimate of the policy gradient:
//! with ĝₖ = −∇θ mean_{t∈k}((Gₜ − bₜ)·log π_θ(aₜ|sₜ)) for each of the K
//! episodes of the update and ḡ their mean, Σₖ ‖ĝₖ − ḡ‖² / (K − 1), the
//! trace of the estimate's covariance (one more backward pass per episode;
//! it needs K ≥ 2). This is what a baseline is for: it leaves the expected
//! gradient unchanged and lowers this number.
//!
//! An episode cut by the time limit has its last reward bootstrapped with
//! γ·V_φ(s_final) under the learned baseline; otherwise it is cut off with
//! 0. Policies are categorical (discrete actions) or diagonal Gaussian with
//! a state-independent log-std (box actions, clipped at the env). Adam.

use crate::agent::PolicyAction;
use crate::config::{config_enum, config_struct, named_config};
use crate::error::Result;
use crate::learner::{ActionBatch, Context, Learner, LoopShape, Metrics, PolicyQuery, StepBatch};
use crate::persist::Persist;
use crate::policy::{ActorCritic, PolicyActing, PolicyShape};
use crate::returns::{bootstrap_truncated, normalize, returns_to_go};
use crate::trainer::{EnvSource, EnvSpaces, Trainer};
use drl_autograd::Tape;
use drl_nn::init::Rng;
use drl_nn::{clip_grad_norm, Adam, Bound, Optimizer};

config_struct! {
    /// Hyperparameters of REINFORCE.
    pub struct ReinforceConfig {
        /// Adam's step size (policy and value network).
        learning_rate: f64 = 3e-3 => positive,
        /// Discount factor γ.
        gamma: f64 = 0.99 => unit_interval,
        /// The baseline: "none", "mean" (running mean of returns) or "value" (learned V).
        baseline: Baseline = Baseline::Value,
        /// Decay of the running-mean baseline's exponential average.
        baseline_decay: f64 = 0.9 => unit_interval,
        /// Episodes per gradient step.
        episodes_per_update: usize = 2 => count(crate::config::MAX_ITEMS),
        /// Normalise Gₜ − bₜ over each update (unbiased std).
        normalize_advantage: bool = false,
        /// Entropy bonus coefficient.
        ent_coef: f64 = 0.0 => non_negative,
        /// Value loss coefficient (learned baseline).
        vf_coef: f64 = 0.5 => non_negative,
        /// Global gradient-norm clip (L2; 0: none).
        max_grad_norm: f64 = 0.0 => non_negative,
        /// Report grad_variance, the variance of the single-episode policy-gradient estimate across each update's episodes (one more backward pass per episode).
        measure_grad_variance: bool = false,
    }
    flatten policy: PolicyShape = PolicyShape::default();
}

config_enum! {
    /// The baseline bₜ subtracted from the return-to-go.
    pub enum Baseline {
        /// bₜ = 0.
        None = "none",
        /// A running mean of past returns-to-go.
        Mean = "mean",
        /// A learned V_φ(sₜ).
        Value = "value",
    }
}

/// A REINFORCE agent: the shared loop around [`ReinforceLearner`] (one env).
pub type Reinforce = Trainer<ReinforceLearner>;

impl Reinforce {
    /// A fresh agent on `env` (discrete or box actions; flat or image observations).
    pub fn new(config: ReinforceConfig, env: EnvSource, seed: u64) -> Result<Reinforce> {
        Trainer::build(env, seed, |spaces| {
            ReinforceLearner::new(config, spaces, seed)
        })
    }
}

/// The policy, the stored episodes and the update of REINFORCE.
pub struct ReinforceLearner {
    config: ReinforceConfig,
    net: ActorCritic,
    optimizer: Box<dyn Optimizer<f32>>,
    rng: Rng,
    running_mean: Option<f64>,
    // The episodes since the last update.
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    ends: Vec<f32>,
    /// The legal actions at each stored step, when the env masks them.
    masks: Vec<bool>,
    pending: usize,
    // Reused buffers.
    returns: Vec<f32>,
    advantages: Vec<f32>,
    final_value: Vec<f32>,
    acting: PolicyActing,
    greedy: PolicyActing,
    tape: Tape<f32>,
    bound: Bound,
    index: Vec<usize>,
    /// The per-episode gradients of `measure_grad_variance`, flattened.
    episode_grads: Vec<Vec<f32>>,
}

impl ReinforceLearner {
    /// The policy (and value network, with the learned baseline) for
    /// `obs_space` and `action_space` of the env `env_id`.
    pub fn new(
        config: ReinforceConfig,
        spaces: &EnvSpaces<'_>,
        seed: u64,
    ) -> Result<ReinforceLearner> {
        crate::config::AlgoConfig::validate(&config)?;
        let mut rng = drl_nn::init::rng(seed);
        let critic = config.baseline == Baseline::Value;
        let net_arch = config.policy.net_spec(critic);
        let net = ActorCritic::for_spaces("reinforce", spaces, &net_arch, &mut rng)?;
        Ok(ReinforceLearner {
            optimizer: Box::new(Adam::new(config.learning_rate)),
            net,
            rng,
            running_mean: None,
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            ends: Vec::new(),
            masks: Vec::new(),
            pending: 0,
            returns: Vec::new(),
            advantages: Vec::new(),
            final_value: Vec::new(),
            acting: PolicyActing::new(),
            greedy: PolicyActing::new(),
            tape: Tape::new(),
            bound: Bound::new(),
            index: Vec::new(),
            episode_grads: Vec::new(),
            config,
        })
    }

    /// One gradient step on the stored episodes.
    fn gradient_step(&mut self, metrics: &mut Metrics) -> Result<()> {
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
        let masks = (!self.masks.is_empty()).then_some(self.masks.as_slice());
        let f = self.net.forward_masked(tape, &self.bound, obs, masks)?;
        let (lp, ent) =
            ActorCritic::log_prob_entropy(tape, &f.dist, &self.actions, &mut self.index)?;
        // The baseline, constant in the policy term.
        self.advantages.clear();
        match (self.config.baseline, f.value) {
            (Baseline::Value, Some(v)) => {
                let v = tape.value(v)?.data();
                self.advantages
                    .extend(self.returns.iter().zip(v).map(|(g, v)| g - v));
            }
            (Baseline::Mean, _) => {
                let b = self.running_mean.unwrap_or(0.0) as f32;
                self.advantages.extend(self.returns.iter().map(|g| g - b));
            }
            _ => self.advantages.extend_from_slice(&self.returns),
        }
        if self.config.normalize_advantage {
            normalize(&mut self.advantages);
        }
        if self.config.measure_grad_variance {
            if let Some(variance) = self.episode_gradient_variance()? {
                metrics.push("grad_variance", variance);
            }
        }
        let tape = &mut self.tape;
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
        metrics.push("loss", loss_value);
        metrics.push("policy_loss", f64::from(tape.value(pg_loss)?.data()[0]));
        metrics.push("value_loss", v_loss_value);
        metrics.push("entropy", f64::from(tape.value(entropy)?.data()[0]));
        metrics.push("mean_return_to_go", mean_g);
        self.forget_episodes();
        Ok(())
    }
}

impl ReinforceLearner {
    /// Σₖ ‖ĝₖ − ḡ‖² / (K − 1) over the stored episodes' policy gradients
    /// (with the advantages already computed); `None` for fewer than two
    /// episodes. Runs on its own tape and leaves the parameters unchanged
    /// (the store's gradients are overwritten by the step that follows).
    fn episode_gradient_variance(&mut self) -> Result<Option<f64>> {
        let d = self.net.obs_dim;
        let width = self.net.spec.width();
        let mut tape = Tape::new();
        let mut bound = Bound::new();
        let mut start = 0;
        let mut count = 0;
        for (t, &end) in self.ends.iter().enumerate() {
            if end < 0.5 {
                continue;
            }
            let rows = start..t + 1;
            start = t + 1;
            tape.reset();
            self.net.store.bind_into(&mut tape, &mut bound);
            let n = rows.len();
            let obs = tape.leaf(&[n, d], &self.obs[rows.start * d..rows.end * d], false)?;
            let a = self.masks.len() / self.rewards.len().max(1);
            let masks = (a > 0).then(|| &self.masks[rows.start * a..rows.end * a]);
            let f = self.net.forward_masked(&mut tape, &bound, obs, masks)?;
            let actions = &self.actions[rows.start * width..rows.end * width];
            let (lp, _) =
                ActorCritic::log_prob_entropy(&mut tape, &f.dist, actions, &mut self.index)?;
            let adv = tape.leaf(&[n], &self.advantages[rows], false)?;
            let weighted = tape.mul(lp, adv)?;
            let pg = tape.mean_all(weighted)?;
            let pg_loss = tape.neg(pg)?;
            tape.backward(pg_loss)?;
            self.net.store.take_grads(&mut tape, &bound)?;
            if self.episode_grads.len() <= count {
                self.episode_grads.push(Vec::new());
            }
            let g = &mut self.episode_grads[count];
            g.clear();
            for p in self.net.store.iter() {
                g.extend_from_slice(p.grad());
            }
            count += 1;
        }
        if count < 2 {
            return Ok(None);
        }
        let grads = &self.episode_grads[..count];
        let mut mean = vec![0.0f64; grads[0].len()];
        for g in grads {
            for (m, &x) in mean.iter_mut().zip(g) {
                *m += f64::from(x) / count as f64;
            }
        }
        let spread: f64 = grads
            .iter()
            .map(|g| {
                g.iter()
                    .zip(&mean)
                    .map(|(&x, m)| (f64::from(x) - m).powi(2))
                    .sum::<f64>()
            })
            .sum();
        Ok(Some(spread / (count - 1) as f64))
    }

    /// Drops the stored episodes.
    fn forget_episodes(&mut self) {
        for v in [
            &mut self.obs,
            &mut self.actions,
            &mut self.rewards,
            &mut self.ends,
        ] {
            v.clear();
        }
        self.masks.clear();
        self.pending = 0;
    }
}

impl Learner for ReinforceLearner {
    named_config!("reinforce", config);
    fn shape(&self) -> LoopShape {
        let discrete = matches!(self.net.spec, crate::policy::ActionSpec::Discrete(_));
        LoopShape {
            takes_masks: discrete,
            ..LoopShape::default()
        }
    }

    /// Samples from π(·|s), among the legal actions when the env masks them.
    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        self.acting
            .act_masked(&self.net, obs, Some(&mut self.rng), ctx.masks)?;
        self.masks.extend_from_slice(ctx.masks.unwrap_or(&[]));
        self.obs.extend_from_slice(obs);
        self.actions.extend_from_slice(&self.acting.actions);
        self.net.spec.to_env(&self.acting, actions);
        Ok(())
    }

    /// Stores the reward (a truncation bootstrapped under the learned
    /// baseline) and counts finished episodes.
    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let mut reward = step.rewards[0] as f32;
        if step.truncated[0] && !step.terminated[0] && self.net.critic.is_some() {
            self.acting
                .values_of(&self.net, step.real_next_obs, &mut self.final_value)?;
            reward = bootstrap_truncated(reward, self.config.gamma as f32, self.final_value[0]);
        }
        self.rewards.push(reward);
        self.ends.push(f32::from(u8::from(step.done(0))));
        if step.done(0) {
            self.pending += 1;
        }
        Ok(())
    }

    fn update(&mut self, _ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        if self.pending >= self.config.episodes_per_update {
            self.gradient_step(metrics)?;
        }
        Ok(())
    }

    fn predict(&mut self, query: &PolicyQuery<'_>, rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        self.greedy.predict(&self.net, "reinforce", query, rng)
    }

    fn persist(&mut self) -> Persist<'_> {
        Persist::new()
            .network("", &mut self.net.store, Some(self.optimizer.as_mut()))
            .states([
                &mut self.rng,
                &mut self.running_mean,
                &mut self.obs,
                &mut self.actions,
                &mut self.rewards,
                &mut self.ends,
                &mut self.masks,
                &mut self.pending,
            ])
    }

    /// The episodes in progress are dropped (the run state brings them back).
    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.forget_episodes();
        self.acting.invalidate();
        self.greedy.invalidate();
        Ok(())
    }
}
