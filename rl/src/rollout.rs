//! On-policy storage and collection on the shared loop, for A2C and PPO.
//!
//! * [`RolloutBuffer`]: time-major `[T, N]` storage of observations,
//!   actions, log π, V, rewards and episode starts, GAE over it
//!   ([`crate::returns::gae`]), and shuffled minibatches.
//! * [`Rollout`]: fills the buffer one vector step at a time from
//!   [`Learner::act`] and [`Learner::observe`]. When an env is truncated
//!   (not terminated) the value of its final observation is bootstrapped
//!   into the step's reward (rₜ += γ·V(s_final), as SB3).
//!
//! [`crate::on_policy`] runs them as the learner A2C and PPO share.

use crate::distributions::ExplorationNoise;
use crate::error::Result;
use crate::learner::{ActionBatch, StepBatch};
use crate::policy::{ActionSpec, ActorCritic, PolicyActing};
use crate::returns::{bootstrap_truncated, gae, GaeInput};
use drl_nn::init::Rng;

/// Time-major `[T, N]` on-policy storage with GAE and minibatches.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RolloutBuffer {
    /// Steps T per rollout.
    pub num_steps: usize,
    /// Envs N.
    pub num_envs: usize,
    /// Observation width.
    pub obs_dim: usize,
    /// Action width (1 for discrete).
    pub act_width: usize,
    /// Observations `[T, N, obs_dim]`.
    pub obs: Vec<f32>,
    /// Actions `[T, N, act_width]` (indices as f32 for discrete).
    pub actions: Vec<f32>,
    /// log π(aₜ|sₜ) under the acting policy, `[T, N]`.
    pub log_probs: Vec<f32>,
    /// V(sₜ), `[T, N]`.
    pub values: Vec<f32>,
    /// Rewards, truncation bootstraps included, `[T, N]`.
    pub rewards: Vec<f32>,
    /// 1 where obs[t] starts a new episode (CleanRL's `dones`), `[T, N]`.
    pub dones: Vec<f32>,
    /// GAE advantages, `[T, N]` (after [`RolloutBuffer::compute_gae`]).
    pub advantages: Vec<f32>,
    /// Advantages + values, `[T, N]`.
    pub returns: Vec<f32>,
    /// The legal actions at each step, `[T, N, A]`, when the env masks its
    /// actions (empty otherwise): the update scores actions under the
    /// masked policy that chose them.
    #[serde(default)]
    pub masks: Vec<bool>,
}

/// One minibatch gathered from a [`RolloutBuffer`].
#[derive(Debug, Clone, Default)]
pub struct Minibatch {
    /// Rows in it.
    pub len: usize,
    /// Observations `[len, obs_dim]`.
    pub obs: Vec<f32>,
    /// Actions `[len, act_width]`.
    pub actions: Vec<f32>,
    /// Old log-probabilities.
    pub log_probs: Vec<f32>,
    /// Old values.
    pub values: Vec<f32>,
    /// Advantages.
    pub advantages: Vec<f32>,
    /// Returns.
    pub returns: Vec<f32>,
    /// Legal actions `[len, A]` (empty without masks).
    pub masks: Vec<bool>,
}

impl RolloutBuffer {
    /// Zeroed storage for `num_steps × num_envs` transitions.
    pub fn new(
        num_steps: usize,
        num_envs: usize,
        obs_dim: usize,
        act_width: usize,
    ) -> RolloutBuffer {
        let n = num_steps * num_envs;
        RolloutBuffer {
            num_steps,
            num_envs,
            obs_dim,
            act_width,
            obs: vec![0.0; n * obs_dim],
            actions: vec![0.0; n * act_width],
            log_probs: vec![0.0; n],
            values: vec![0.0; n],
            rewards: vec![0.0; n],
            dones: vec![0.0; n],
            advantages: vec![0.0; n],
            returns: vec![0.0; n],
            masks: Vec::new(),
        }
    }

    /// Transitions it holds (T·N).
    pub fn len(&self) -> usize {
        self.num_steps * self.num_envs
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// GAE(λ) advantages and returns given V and the done flag of the
    /// observation after the last step.
    pub fn compute_gae(
        &mut self,
        next_value: &[f32],
        next_done: &[f32],
        gamma: f64,
        lambda: f64,
    ) -> Result<()> {
        gae(
            &GaeInput {
                rewards: &self.rewards,
                values: &self.values,
                dones: &self.dones,
                next_value,
                next_done,
                num_envs: self.num_envs,
                gamma: gamma as f32,
                lambda: lambda as f32,
            },
            &mut self.advantages,
            &mut self.returns,
        )
    }

    /// Copies the rows at `indices` (flat `t·N + e`) into `out`.
    pub fn gather(&self, indices: &[usize], out: &mut Minibatch) {
        let (d, w) = (self.obs_dim, self.act_width);
        out.len = indices.len();
        for v in [
            &mut out.obs,
            &mut out.actions,
            &mut out.log_probs,
            &mut out.values,
            &mut out.advantages,
            &mut out.returns,
        ] {
            v.clear();
        }
        for &i in indices {
            out.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            out.actions
                .extend_from_slice(&self.actions[i * w..(i + 1) * w]);
            out.log_probs.push(self.log_probs[i]);
            out.values.push(self.values[i]);
            out.advantages.push(self.advantages[i]);
            out.returns.push(self.returns[i]);
        }
        out.masks.clear();
        if !self.masks.is_empty() {
            let a = self.masks.len() / self.len().max(1);
            for &i in indices {
                out.masks.extend_from_slice(&self.masks[i * a..(i + 1) * a]);
            }
        }
    }

    /// The legal actions of all T·N transitions, `[T·N, A]`, if masked.
    pub fn all_masks(&self) -> Option<&[bool]> {
        (!self.masks.is_empty()).then_some(self.masks.as_slice())
    }
}

/// Shuffles `0..n` into `out` (Fisher–Yates from `rng`).
pub fn permutation(n: usize, rng: &mut Rng, out: &mut Vec<usize>) {
    use rand::Rng as _;
    out.clear();
    out.extend(0..n);
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        out.swap(i, j);
    }
}

/// A [`RolloutBuffer`] being filled, one vector step per call pair. The
/// rollout in progress is part of the run state (the acting path's caches
/// and scratch are not).
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Rollout {
    /// The storage.
    pub buffer: RolloutBuffer,
    /// The acting path (its log-probabilities and values are stored).
    #[serde(skip)]
    pub acting: PolicyActing,
    /// Steps stored in the current rollout.
    t: usize,
    /// 1 where the current observation starts a new episode.
    next_done: Vec<f32>,
    /// The current observations, for the bootstrap after the last step.
    next_obs: Vec<f32>,
    #[serde(skip)]
    next_value: Vec<f32>,
    #[serde(skip)]
    final_rows: Vec<f32>,
    #[serde(skip)]
    final_index: Vec<usize>,
    #[serde(skip)]
    final_values: Vec<f32>,
    /// gSDE's exploration matrices, one per env, when the policy has them.
    noise: Option<ExplorationNoise>,
    sde_sample_freq: usize,
}

impl Rollout {
    /// Storage for `num_steps` steps of `num_envs` envs of the net's spaces.
    pub fn new(net: &ActorCritic, num_steps: usize, num_envs: usize) -> Rollout {
        Rollout {
            buffer: RolloutBuffer::new(num_steps, num_envs, net.obs_dim, net.spec.width()),
            acting: PolicyActing::new(),
            t: 0,
            next_done: vec![0.0; num_envs],
            next_obs: vec![0.0; num_envs * net.obs_dim],
            next_value: Vec::new(),
            final_rows: Vec::new(),
            final_index: Vec::new(),
            final_values: Vec::new(),
            noise: match (&net.spec, net.gsde) {
                (ActionSpec::Continuous { low, .. }, true) => Some(ExplorationNoise::new(
                    num_envs,
                    net.actor.latent_width(),
                    low.len(),
                )),
                _ => None,
            },
            sde_sample_freq: 0,
        }
    }

    /// With gSDE, draws the exploration matrices every `steps` steps of a
    /// rollout (0: only at its start).
    pub fn sde_sample_freq(self, steps: usize) -> Rollout {
        Rollout {
            sde_sample_freq: steps,
            ..self
        }
    }

    /// Samples actions for `obs` (among each env's legal actions `mask`,
    /// `[N, A]`, when the env masks them) and stores them at the current
    /// step.
    pub fn act(
        &mut self,
        net: &ActorCritic,
        obs: &[f32],
        rng: &mut Rng,
        mask: Option<&[bool]>,
        actions: &mut ActionBatch,
    ) -> Result<()> {
        let b = &mut self.buffer;
        let (n, d, w) = (b.num_envs, b.obs_dim, b.act_width);
        let row = self.t * n;
        b.obs[row * d..(row + n) * d].copy_from_slice(obs);
        b.dones[row..row + n].copy_from_slice(&self.next_done);
        if let Some(mask) = mask {
            let a = mask.len() / n.max(1);
            b.masks.resize(b.len() * a, true);
            b.masks[row * a..(row + n) * a].copy_from_slice(mask);
        }
        match &mut self.noise {
            Some(noise) => {
                // At each rollout's start, and every `sde_sample_freq`
                // steps after (x.is_multiple_of(0) is x == 0).
                if self.t.is_multiple_of(self.sde_sample_freq) {
                    if let Some(id) = net.log_std {
                        noise.resample(net.store.value(id)?.data(), rng);
                    }
                }
                self.acting.act_with_noise(net, obs, noise)?;
            }
            None => self.acting.act_masked(net, obs, Some(rng), mask)?,
        }
        b.actions[row * w..(row + n) * w].copy_from_slice(&self.acting.actions);
        b.log_probs[row..row + n].copy_from_slice(&self.acting.log_probs);
        if self.acting.values.len() == n {
            b.values[row..row + n].copy_from_slice(&self.acting.values);
        }
        net.spec.to_env(&self.acting, actions);
        Ok(())
    }

    /// Stores the step's rewards (truncations bootstrapped) and advances.
    pub fn observe(&mut self, net: &ActorCritic, step: &StepBatch<'_>, gamma: f64) -> Result<()> {
        let (n, d) = (self.buffer.num_envs, self.buffer.obs_dim);
        let row = self.t * n;
        self.final_rows.clear();
        self.final_index.clear();
        for e in 0..n {
            self.buffer.rewards[row + e] = step.rewards[e] as f32;
            self.next_done[e] = f32::from(u8::from(step.done(e)));
            if step.truncated[e] && !step.terminated[e] {
                self.final_rows
                    .extend_from_slice(&step.real_next_obs[e * d..(e + 1) * d]);
                self.final_index.push(e);
            }
        }
        if !self.final_index.is_empty() && net.critic.is_some() {
            self.acting
                .values_of(net, &self.final_rows, &mut self.final_values)?;
            for (k, &e) in self.final_index.iter().enumerate() {
                let r = &mut self.buffer.rewards[row + e];
                *r = bootstrap_truncated(*r, gamma as f32, self.final_values[k]);
            }
        }
        self.next_obs.copy_from_slice(step.next_obs);
        self.t += 1;
        Ok(())
    }

    /// Whether the buffer holds a whole rollout.
    pub fn full(&self) -> bool {
        self.t == self.buffer.num_steps
    }

    /// GAE(λ) over the whole rollout, bootstrapped with V of the current
    /// observations; the next [`Rollout::act`] starts a new rollout.
    pub fn finish(&mut self, net: &ActorCritic, gamma: f64, lambda: f64) -> Result<()> {
        self.acting
            .values_of(net, &self.next_obs, &mut self.next_value)?;
        self.buffer
            .compute_gae(&self.next_value, &self.next_done, gamma, lambda)?;
        self.t = 0;
        Ok(())
    }

    /// Forgets a rollout in progress (after a load) and the bound parameters.
    pub fn restart(&mut self) {
        self.t = 0;
        self.next_done.fill(0.0);
        self.acting.invalidate();
    }
}
