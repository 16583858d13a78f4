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
//! value head); continuous actions use a Gaussian with a state-independent
//! log-std, clipped to the action bounds at the env.
//!
//! The names are CleanRL's. The defaults are rl-zoo's tuned CartPole-v1
//! settings for SB3's PPO (8 envs × 32 steps, one minibatch of 256, 20
//! epochs, lr 1e-3 annealed, γ 0.98, λ 0.8, no entropy bonus; its clip-range
//! annealing is left out), with which `drl train ppo` reaches a return of
//! 500 on CartPole-v1 within its default 100,000 steps on every seed tried
//! (1–5), in about 4 s. [`PpoConfig::cleanrl`] gives CleanRL `ppo.py`'s
//! defaults exactly (4 envs × 128 steps, 4 minibatches, 4 epochs, lr 2.5e-4,
//! γ 0.99, λ 0.95, ent_coef 0.01), each also noted on its field; with them
//! CartPole-v1 reaches greedy returns of 460–485 at 100,000 steps (seeds 1–5).
//!
//! On image observations actor and critic are each the MinAtar CNN (conv 16
//! 3×3, ReLU, `net_arch`; [`crate::networks`]) and [`make`] starts from
//! [`PpoConfig::minatar`], CleanRL `ppo_atari.py`'s settings.

use crate::agent::{load_checkpoint, save_checkpoint, Agent, PolicyAction};
use crate::config::{out_of_range, Hyperparameter, Hyperparameters};
use crate::error::{Result, RlError};
use crate::report::Reporter;
use crate::returns::normalize;
use crate::rollout::{
    check_finite, permutation, Acting, ActionSpec, ActorCritic, Collector, Minibatch, NetSpec,
    RolloutBuffer,
};
use drl_autograd::{Scalar, Tape, Var};
use drl_nn::init::Rng;
use drl_nn::{clip_grad_norm, Activation, Adam, Bound, Optimizer};
use std::path::Path;

crate::config_struct! {
    /// Hyperparameters of PPO (CleanRL `ppo.py`'s names; rl-zoo's CartPole-v1 defaults).
    pub struct PpoConfig {
        /// Env steps of the whole run, over which the learning rate anneals (`drl train --steps` sets it).
        total_timesteps: u64 = 100_000,
        /// Adam's initial step size (CleanRL: 2.5e-4).
        learning_rate: f64 = 1e-3,
        /// Parallel envs N (CleanRL: 4).
        num_envs: usize = 8,
        /// Steps per env per rollout T (CleanRL: 128).
        num_steps: usize = 32,
        /// Anneal the learning rate linearly to 0 over total_timesteps.
        anneal_lr: bool = true,
        /// Discount factor γ (CleanRL: 0.99).
        gamma: f64 = 0.98,
        /// GAE λ (CleanRL: 0.95).
        gae_lambda: f64 = 0.8,
        /// Minibatches per epoch, each N·T / num_minibatches transitions (CleanRL: 4).
        num_minibatches: usize = 1,
        /// Passes over each rollout (CleanRL: 4).
        update_epochs: usize = 20,
        /// Normalise advantages per minibatch.
        norm_adv: bool = true,
        /// The surrogate clipping ε.
        clip_coef: f64 = 0.2,
        /// Clip the value loss around the old values (by clip_coef).
        clip_vloss: bool = true,
        /// Entropy bonus coefficient (CleanRL: 0.01).
        ent_coef: f64 = 0.0,
        /// Value loss coefficient.
        vf_coef: f64 = 0.5,
        /// Global gradient-norm clip (L2).
        max_grad_norm: f64 = 0.5,
        /// Stop the epochs once the approximate KL exceeds this (0: never).
        target_kl: f64 = 0.0,
        /// Hidden widths of the actor and of the critic (tanh).
        net_arch: Vec<usize> = vec![64, 64],
        /// Initial log-std of a Gaussian policy (continuous actions).
        log_std_init: f64 = 0.0,
        /// Adam's ε.
        adam_eps: f64 = 1e-5,
    }
}

impl PpoConfig {
    fn check(&self) -> Result<()> {
        for (key, v) in [
            ("learning_rate", self.learning_rate),
            ("num_envs", self.num_envs as f64),
            ("num_steps", self.num_steps as f64),
            ("num_minibatches", self.num_minibatches as f64),
            ("update_epochs", self.update_epochs as f64),
            ("max_grad_norm", self.max_grad_norm),
            ("adam_eps", self.adam_eps),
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
        for (key, v) in [
            ("clip_coef", self.clip_coef),
            ("ent_coef", self.ent_coef),
            ("vf_coef", self.vf_coef),
            ("target_kl", self.target_kl),
        ] {
            if v < 0.0 {
                return Err(out_of_range(key, format!("must be ≥ 0, got {v}")));
            }
        }
        if self.num_minibatches > self.num_envs * self.num_steps {
            return Err(out_of_range(
                "num_minibatches",
                format!(
                    "{} minibatches cannot split a rollout of {} transitions",
                    self.num_minibatches,
                    self.num_envs * self.num_steps
                ),
            ));
        }
        Ok(())
    }

    /// CleanRL `ppo.py`'s defaults (for a run of `total_timesteps`
    /// 100,000 here; CleanRL's own is 500,000).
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
            ..PpoConfig::default()
        }
    }

    /// CleanRL `ppo_atari.py`'s settings (8 envs × 128 steps, 4 minibatches,
    /// 4 epochs, Adam 2.5e-4 annealed, clip 0.1, `ent_coef` 0.01, γ 0.99,
    /// λ 0.95) with the MinAtar CNN's 128-unit hidden layer, for the MinAtar
    /// games.
    pub fn minatar() -> PpoConfig {
        PpoConfig {
            total_timesteps: 5_000_000,
            learning_rate: 2.5e-4,
            num_envs: 8,
            num_steps: 128,
            anneal_lr: true,
            gamma: 0.99,
            gae_lambda: 0.95,
            num_minibatches: 4,
            update_epochs: 4,
            clip_coef: 0.1,
            ent_coef: 0.01,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            net_arch: vec![128],
            ..PpoConfig::default()
        }
    }

    /// Transitions per rollout, N·T.
    pub fn batch_size(&self) -> usize {
        self.num_envs * self.num_steps
    }
}

/// The coefficients and switches of [`ppo_loss`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpoLossConfig {
    /// Surrogate (and value) clipping ε.
    pub clip_coef: f64,
    /// Entropy coefficient.
    pub ent_coef: f64,
    /// Value loss coefficient.
    pub vf_coef: f64,
    /// Normalise the advantages (unbiased std + 1e-8).
    pub norm_adv: bool,
    /// Clip the value loss.
    pub clip_vloss: bool,
}

/// The constants of one PPO minibatch (each of length M).
#[derive(Debug, Clone, Copy)]
pub struct PpoBatch<'a, S> {
    /// log π_old(a|s).
    pub old_log_probs: &'a [S],
    /// Raw advantages Â (normalised by [`ppo_loss`] when asked).
    pub advantages: &'a [S],
    /// V_old(s).
    pub old_values: &'a [S],
    /// The returns R.
    pub returns: &'a [S],
}

/// The recorded PPO loss and its diagnostics.
#[derive(Debug, Clone, Copy)]
pub struct PpoLoss {
    /// L = L_pg − c_ent·L_ent + c_v·L_v (0-d).
    pub loss: Var,
    /// The clipped surrogate L_pg.
    pub pg_loss: Var,
    /// The value loss L_v (with its ½).
    pub v_loss: Var,
    /// The mean entropy.
    pub entropy_loss: Var,
    /// mean(−log ρ).
    pub old_approx_kl: f64,
    /// mean((ρ − 1) − log ρ).
    pub approx_kl: f64,
    /// The fraction of |ρ − 1| > ε.
    pub clipfrac: f64,
}

/// Records CleanRL's PPO minibatch loss (see the module doc) from the new
/// log-probabilities, values and entropies (`[M]` vars) and the batch's
/// constants. `scratch` holds the advantages used.
pub fn ppo_loss<S: Scalar>(
    tape: &mut Tape<S>,
    new_log_probs: Var,
    new_values: Var,
    entropy: Var,
    batch: &PpoBatch<'_, S>,
    config: &PpoLossConfig,
    scratch: &mut Vec<S>,
) -> Result<PpoLoss> {
    let m = batch.advantages.len();
    scratch.clear();
    scratch.extend_from_slice(batch.advantages);
    if config.norm_adv {
        normalize(scratch);
    }
    let eps = S::from_f64(config.clip_coef);
    let old_lp = tape.leaf(&[m], batch.old_log_probs, false)?;
    let adv = tape.leaf(&[m], scratch, false)?;
    let log_ratio = tape.sub(new_log_probs, old_lp)?;
    let ratio = tape.exp(log_ratio)?;
    // Diagnostics from the values.
    let (mut old_kl, mut kl, mut clipped) = (0.0, 0.0, 0usize);
    {
        let lr = tape.value(log_ratio)?.data();
        let r = tape.value(ratio)?.data();
        for (&l, &r) in lr.iter().zip(r) {
            let (l, r) = (l.to_f64(), r.to_f64());
            old_kl -= l;
            kl += (r - 1.0) - l;
            clipped += usize::from((r - 1.0).abs() > config.clip_coef);
        }
    }
    let mf = m.max(1) as f64;
    // Clipped surrogate.
    let neg_adv = tape.neg(adv)?;
    let pg1 = tape.mul(neg_adv, ratio)?;
    let clipped_ratio = tape.clamp(ratio, Some(S::ONE - eps), Some(S::ONE + eps))?;
    let pg2 = tape.mul(neg_adv, clipped_ratio)?;
    let pg_max = tape.maximum(pg1, pg2)?;
    let pg_loss = tape.mean_all(pg_max)?;
    // Value loss.
    let returns = tape.leaf(&[m], batch.returns, false)?;
    let diff = tape.sub(new_values, returns)?;
    let unclipped = tape.square(diff)?;
    let per_sample = if config.clip_vloss {
        let old_v = tape.leaf(&[m], batch.old_values, false)?;
        let dv = tape.sub(new_values, old_v)?;
        let dv = tape.clamp(dv, Some(-eps), Some(eps))?;
        let v_clipped = tape.add(old_v, dv)?;
        let dc = tape.sub(v_clipped, returns)?;
        let sq = tape.square(dc)?;
        tape.maximum(unclipped, sq)?
    } else {
        unclipped
    };
    let v_mean = tape.mean_all(per_sample)?;
    let v_loss = tape.mul_scalar(v_mean, S::from_f64(0.5))?;
    let entropy_loss = tape.mean_all(entropy)?;
    let ent_term = tape.mul_scalar(entropy_loss, S::from_f64(config.ent_coef))?;
    let v_term = tape.mul_scalar(v_loss, S::from_f64(config.vf_coef))?;
    let loss = tape.sub(pg_loss, ent_term)?;
    let loss = tape.add(loss, v_term)?;
    Ok(PpoLoss {
        loss,
        pg_loss,
        v_loss,
        entropy_loss,
        old_approx_kl: old_kl / mf,
        approx_kl: kl / mf,
        clipfrac: clipped as f64 / mf,
    })
}

/// A PPO agent on N copies of one env.
pub struct Ppo {
    config: PpoConfig,
    env_id: String,
    net: ActorCritic,
    optimizer: Adam<f32>,
    collector: Collector,
    buffer: RolloutBuffer,
    rng: Rng,
    global_step: u64,
    iteration: u64,
    // Reused buffers.
    tape: Tape<f32>,
    bound: Bound,
    order: Vec<usize>,
    minibatch: Minibatch,
    index: Vec<usize>,
    scratch: Vec<f32>,
    next_value: Vec<f32>,
    greedy: Acting,
}

impl Ppo {
    /// A fresh agent for `env_id` (discrete or box actions, flat observations).
    pub fn new(config: PpoConfig, env_id: &str, seed: u64) -> Result<Ppo> {
        config.check()?;
        let collector = Collector::new(env_id, config.num_envs, seed)?;
        let spec = ActionSpec::from_space("ppo", env_id, collector.envs.single_action_space())?;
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
        let buffer =
            RolloutBuffer::new(config.num_steps, config.num_envs, obs_dim, net.spec.width());
        Ok(Ppo {
            optimizer: Adam::new(config.learning_rate).eps(config.adam_eps),
            env_id: env_id.to_string(),
            net,
            collector,
            buffer,
            rng,
            global_step: 0,
            iteration: 0,
            tape: Tape::new(),
            bound: Bound::new(),
            order: Vec::new(),
            minibatch: Minibatch::default(),
            index: Vec::new(),
            scratch: Vec::new(),
            next_value: Vec::new(),
            greedy: Acting::new(),
            config,
        })
    }

    /// The networks (for inspection).
    pub fn net(&self) -> &ActorCritic {
        &self.net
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

    /// One Adam step on one minibatch; returns (loss, pg, v, entropy, approx_kl, clipfrac).
    fn minibatch_step(&mut self) -> Result<[f64; 6]> {
        let loss_config = self.loss_config();
        let tape = &mut self.tape;
        tape.reset();
        self.net.store.bind_into(tape, &mut self.bound);
        let mb = &self.minibatch;
        let obs = tape.leaf(&[mb.len, self.net.obs_dim], &mb.obs, false)?;
        let f = self.net.forward(tape, &self.bound, obs)?;
        let (lp, ent) = ActorCritic::log_prob_entropy(tape, &f.dist, &mb.actions, &mut self.index)?;
        let value = f.value.ok_or(RlError::Config {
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
        let out = [
            scalar(parts.loss)?,
            scalar(parts.pg_loss)?,
            scalar(parts.v_loss)?,
            scalar(parts.entropy_loss)?,
            parts.approx_kl,
            parts.clipfrac,
        ];
        check_finite(out[0], "ppo loss", self.global_step)?;
        tape.backward(parts.loss)?;
        self.net.store.take_grads(tape, &self.bound)?;
        clip_grad_norm(&mut self.net.store, self.config.max_grad_norm)?;
        self.optimizer.step(&mut self.net.store)?;
        Ok(out)
    }

    /// One iteration: collect a rollout, compute GAE, run the epochs.
    fn iterate(&mut self, reporter: &mut dyn Reporter) -> Result<()> {
        let c = &self.config;
        self.iteration += 1;
        if c.anneal_lr {
            let iterations = (c.total_timesteps / c.batch_size() as u64).max(1);
            let frac = 1.0 - (self.iteration - 1) as f64 / iterations as f64;
            self.optimizer.set_lr(frac.max(0.0) * c.learning_rate)?;
        }
        // Rollout with π_old.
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

        // Epochs of minibatch steps.
        let batch = self.buffer.len();
        let mb_size = batch / self.config.num_minibatches;
        let mut sums = [0.0; 6];
        let mut count = 0usize;
        'epochs: for _ in 0..self.config.update_epochs {
            permutation(batch, &mut self.rng, &mut self.order);
            let mut approx_kl = 0.0;
            for k in 0..self.config.num_minibatches {
                let idx = &self.order[k * mb_size..(k + 1) * mb_size];
                self.buffer.gather(idx, &mut self.minibatch);
                let out = self.minibatch_step()?;
                for (s, v) in sums.iter_mut().zip(out) {
                    *s += v;
                }
                count += 1;
                approx_kl = out[4];
            }
            if self.config.target_kl > 0.0 && approx_kl > self.config.target_kl {
                break 'epochs;
            }
        }
        self.collector.acting.invalidate();
        self.greedy.invalidate();
        let n = count.max(1) as f64;
        let ev = crate::returns::explained_variance(&self.buffer.values, &self.buffer.returns);
        reporter.update(
            self.global_step,
            &[
                ("loss", sums[0] / n),
                ("policy_loss", sums[1] / n),
                ("value_loss", sums[2] / n),
                ("entropy", sums[3] / n),
                ("approx_kl", sums[4] / n),
                ("clipfrac", sums[5] / n),
                ("explained_variance", ev),
                ("learning_rate", self.optimizer.lr()),
            ],
        );
        Ok(())
    }
}

impl Agent for Ppo {
    fn algo(&self) -> &'static str {
        "ppo"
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
            self.iterate(reporter)?;
        }
        reporter.progress(self.global_step);
        Ok(())
    }

    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        greedy_action(&mut self.greedy, &self.net, obs)
    }

    fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint(
            path,
            &self.net.store,
            Some(&self.optimizer),
            self.global_step,
            self.collector.episodes,
        )
    }

    /// Restores the networks, optimizer and step count; the envs restart
    /// from fresh episodes.
    fn load(&mut self, path: &Path) -> Result<()> {
        let (step, episodes) =
            load_checkpoint(path, &mut self.net.store, Some(&mut self.optimizer))?;
        self.global_step = step;
        self.iteration = step / self.config.batch_size() as u64;
        self.collector.episodes = episodes;
        self.collector.acting.invalidate();
        self.greedy.invalidate();
        Ok(())
    }
}

/// The greedy action of an [`ActorCritic`] for one observation: the most
/// probable action, or the Gaussian mean clipped to the bounds.
pub(crate) fn greedy_action(
    acting: &mut Acting,
    net: &ActorCritic,
    obs: &[f32],
) -> Result<PolicyAction> {
    if obs.len() != net.obs_dim {
        return Err(RlError::Env(drl_envs::EnvError::WrongObservationLength {
            expected: net.obs_dim,
            got: obs.len(),
        }));
    }
    acting.act(net, obs, None)?;
    Ok(match &net.spec {
        ActionSpec::Discrete(_) => PolicyAction::Discrete(acting.discrete[0]),
        ActionSpec::Continuous { .. } => {
            let mut a = acting.continuous.clone();
            net.spec.clip(&mut a);
            PolicyAction::Continuous(a)
        }
    })
}

/// Builds a PPO agent (for the registry): from [`PpoConfig::minatar`] on
/// image observations, from the defaults otherwise, then the overrides.
pub fn make(env_id: &str, seed: u64, overrides: &[(String, String)]) -> Result<Box<dyn Agent>> {
    let mut config = if crate::networks::observes_images(env_id)? {
        PpoConfig::minatar()
    } else {
        PpoConfig::default()
    };
    config.apply(overrides)?;
    Ok(Box::new(Ppo::new(config, env_id, seed)?))
}
