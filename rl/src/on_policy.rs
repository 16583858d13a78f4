//! The learner A2C and PPO share on the loop: their actor-critic, optimizer
//! and [`Rollout`] — sample N·T steps, store them, compute GAE(λ) — around
//! a [`RolloutUpdate`], which is only an algorithm's update of a whole
//! rollout. (The off-policy counterpart is [`crate::offpolicy`].)

use crate::agent::PolicyAction;
use crate::error::Result;
use crate::learner::{
    ActionBatch, Context, Learner, LoopShape, Metrics, Normalization, PolicyQuery, StepBatch,
};
use crate::persist::Persist;
use crate::policy::{ActorCritic, PolicyActing};
use crate::rollout::{Rollout, RolloutBuffer};
use drl_nn::init::Rng;
use drl_nn::Optimizer;

/// The shape of an on-policy algorithm's rollouts, from its config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutSettings {
    /// Parallel envs N.
    pub num_envs: usize,
    /// Steps per env per rollout T.
    pub num_steps: usize,
    /// The discount γ.
    pub gamma: f64,
    /// GAE's λ.
    pub gae_lambda: f64,
    /// Normalisation inside the loop.
    pub normalization: Normalization,
    /// With gSDE: steps between draws of the exploration matrices (0: once
    /// per rollout, SB3's −1; they are also drawn at each rollout's start).
    pub sde_sample_freq: usize,
}

impl RolloutSettings {
    /// Rollouts of `num_envs` × `num_steps` with discount `gamma` and GAE's
    /// `gae_lambda`, normalising observations and rewards as asked (by the
    /// same γ).
    pub fn new(
        (num_envs, num_steps): (usize, usize),
        (gamma, gae_lambda): (f64, f64),
        (normalize_obs, normalize_reward): (bool, bool),
    ) -> RolloutSettings {
        RolloutSettings {
            num_envs,
            num_steps,
            gamma,
            gae_lambda,
            normalization: Normalization {
                obs: normalize_obs,
                reward: normalize_reward,
                gamma,
            },
            sde_sample_freq: 0,
        }
    }

    /// With gSDE, the exploration matrices are drawn every `steps` steps
    /// (0: once per rollout).
    pub fn sde_sample_freq(self, steps: usize) -> RolloutSettings {
        RolloutSettings {
            sde_sample_freq: steps,
            ..self
        }
    }
}

/// What an on-policy algorithm adds to [`OnPolicy`]: its config and its
/// update of a whole rollout.
pub trait RolloutUpdate {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;
    /// Its config, serialized.
    fn config(&self) -> Result<toml::Table>;
    /// The shape of its rollouts.
    fn settings(&self) -> RolloutSettings;
    /// Learns from the rollout (advantages and returns computed), updating
    /// `policy`; writes its metrics.
    fn update(&mut self, policy: &mut PolicyModel, rollout: Finished<'_>) -> Result<()>;
}

/// A whole rollout, handed to [`RolloutUpdate::update`].
pub struct Finished<'a> {
    /// Its transitions, advantages and returns.
    pub buffer: &'a mut RolloutBuffer,
    /// The loop's counters after its last step.
    pub ctx: &'a Context<'a>,
    /// Where the update writes its metrics.
    pub metrics: &'a mut Metrics,
}

/// The networks, optimizer and generator an on-policy update works on.
pub struct PolicyModel {
    /// Actor and critic.
    pub net: ActorCritic,
    /// The optimizer of every parameter of `net`.
    pub optimizer: Box<dyn Optimizer<f32>>,
    /// The generator of sampling and shuffling.
    pub rng: Rng,
}

/// A2C's and PPO's learner on the shared loop: sample, store a rollout of
/// N·T steps, then the algorithm's update of it.
pub struct OnPolicy<U> {
    update: U,
    settings: RolloutSettings,
    policy: PolicyModel,
    rollout: Rollout,
    greedy: PolicyActing,
}

impl<U: RolloutUpdate> OnPolicy<U> {
    /// `update` on `policy`'s networks.
    pub fn new(update: U, policy: PolicyModel) -> Result<OnPolicy<U>> {
        let settings = update.settings();
        let row = 2 * policy.net.obs_dim + policy.net.spec.width() + 8;
        let bytes = crate::memory::floats(&[settings.num_envs, settings.num_steps, row]);
        crate::memory::check("rollout buffer", "num_steps", bytes)?;
        Ok(OnPolicy {
            rollout: Rollout::new(&policy.net, settings.num_steps, settings.num_envs)
                .sde_sample_freq(settings.sde_sample_freq),
            update,
            settings,
            policy,
            greedy: PolicyActing::new(),
        })
    }

    /// The networks (for inspection).
    pub fn net(&self) -> &ActorCritic {
        &self.policy.net
    }
}

impl<U: RolloutUpdate> Learner for OnPolicy<U> {
    fn algo(&self) -> &'static str {
        self.update.algo()
    }
    fn config(&self) -> Result<toml::Table> {
        self.update.config()
    }
    fn shape(&self) -> LoopShape {
        let s = self.settings;
        LoopShape {
            num_envs: s.num_envs,
            steps_per_cycle: (s.num_envs * s.num_steps) as u64,
            normalization: s.normalization,
            takes_masks: matches!(self.policy.net.spec, crate::policy::ActionSpec::Discrete(_)),
        }
    }

    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let p = &mut self.policy;
        self.rollout
            .act(&p.net, obs, &mut p.rng, ctx.masks, actions)
    }

    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        self.rollout
            .observe(&self.policy.net, step, self.settings.gamma)
    }

    /// After each whole rollout: GAE(λ), then the algorithm's update.
    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        if !self.rollout.full() {
            return Ok(());
        }
        let s = self.settings;
        self.rollout
            .finish(&self.policy.net, s.gamma, s.gae_lambda)?;
        let finished = Finished {
            buffer: &mut self.rollout.buffer,
            ctx,
            metrics,
        };
        self.update.update(&mut self.policy, finished)?;
        self.rollout.acting.invalidate();
        self.greedy.invalidate();
        Ok(())
    }

    /// The most probable action (the Gaussian mean, clipped), or one
    /// drawn from π(·|s) (the Gaussian clipped).
    fn predict(&mut self, query: &PolicyQuery<'_>, rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let algo = self.update.algo();
        self.greedy.predict(&self.policy.net, algo, query, rng)
    }

    fn persist(&mut self) -> Persist<'_> {
        let p = &mut self.policy;
        Persist::new()
            .network("", &mut p.net.store, Some(p.optimizer.as_mut()))
            .states([&mut p.rng, &mut self.rollout, &mut p.net.value_norm])
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.rollout.restart();
        self.greedy.invalidate();
        Ok(())
    }
}
