//! The inference path of an [`ActorCritic`]: actions, log-probabilities
//! and values per batch of observations through the one [`ActingCache`],
//! sampled (independently, or with gSDE's held noise) or greedy.

use super::{ActionSpec, ActorCritic};
use crate::acting::ActingCache;
use crate::agent::PolicyAction;
use crate::distributions::{ActionDist, ExplorationNoise};
use crate::error::Result;
use drl_nn::init::Rng;

/// The inference path of an [`ActorCritic`]: results of the last call.
#[derive(Default)]
pub struct PolicyActing {
    cache: ActingCache,
    index: Vec<usize>,
    /// Discrete actions chosen, one per row.
    pub discrete: Vec<usize>,
    /// Continuous actions chosen (unclipped), `[B, D]`.
    pub continuous: Vec<f32>,
    /// The actions as f32 `[B·width]` (indices for discrete), for storage.
    pub actions: Vec<f32>,
    /// log π(a|s) of the chosen actions.
    pub log_probs: Vec<f32>,
    /// V(s) per row (empty without a critic).
    pub values: Vec<f32>,
    /// gSDE's features per row (empty without gSDE).
    pub features: Vec<f32>,
}

/// How [`PolicyActing`] picks an action from the policy.
enum Sampling<'a> {
    /// The mode.
    Greedy,
    /// A fresh draw per row (for gSDE: a fresh θ_ε per row).
    Independent(&'a mut Rng),
    /// The mean plus the held gSDE noise of each row's env.
    Held(&'a ExplorationNoise),
}

impl PolicyActing {
    /// Fresh buffers on an inference tape.
    pub fn new() -> PolicyActing {
        PolicyActing::default()
    }

    /// Forgets the bound parameters: call after every parameter update.
    pub fn invalidate(&mut self) {
        self.cache.invalidate();
    }

    /// Acts on `obs` (`[rows, obs_dim]`): samples with `rng`, or takes the
    /// mode (greedy) without one. Fills the action, log-prob and value fields.
    pub fn act(&mut self, net: &ActorCritic, obs: &[f32], rng: Option<&mut Rng>) -> Result<()> {
        self.act_masked(net, obs, rng, None)
    }

    /// [`PolicyActing::act`] among each row's legal actions (`mask`,
    /// `[rows, A]`, for a discrete policy): a masked action is never
    /// chosen, and the log-probabilities are the masked distribution's.
    pub fn act_masked(
        &mut self,
        net: &ActorCritic,
        obs: &[f32],
        rng: Option<&mut Rng>,
        mask: Option<&[bool]>,
    ) -> Result<()> {
        let sampling = match rng {
            Some(rng) => Sampling::Independent(rng),
            None => Sampling::Greedy,
        };
        self.act_by(net, obs, sampling, mask)
    }

    /// Acts on `obs` (one row per env) with gSDE's held noise: the mean
    /// plus θ_εᵀ z(s) of each row's env.
    pub fn act_with_noise(
        &mut self,
        net: &ActorCritic,
        obs: &[f32],
        noise: &ExplorationNoise,
    ) -> Result<()> {
        self.act_by(net, obs, Sampling::Held(noise), None)
    }

    fn act_by(
        &mut self,
        net: &ActorCritic,
        obs: &[f32],
        sampling: Sampling<'_>,
        mask: Option<&[bool]>,
    ) -> Result<()> {
        let rows = obs.len() / net.obs_dim.max(1);
        let (tape, bound) = self.cache.begin(&net.store);
        let x = tape.leaf(&[rows, net.obs_dim], obs, false)?;
        let f = net.forward_masked(tape, bound, x, mask)?;
        self.features.clear();
        if let Some(z) = f.features {
            self.features.extend_from_slice(tape.value(z)?.data());
        }
        match (&f.dist, sampling) {
            (
                ActionDist::Categorical(c) | ActionDist::MultiCategorical(c, _),
                Sampling::Independent(rng),
            ) => c.sample(tape, rng, &mut self.discrete)?,
            (ActionDist::Categorical(c) | ActionDist::MultiCategorical(c, _), _) => {
                c.mode(tape, &mut self.discrete)?
            }
            (ActionDist::Gaussian(g), Sampling::Independent(rng)) => {
                g.sample(tape, rng, &mut self.continuous)?
            }
            (ActionDist::Gaussian(g), Sampling::Greedy) => g.mode(tape, &mut self.continuous)?,
            (ActionDist::Gaussian(g), Sampling::Held(noise)) => {
                g.mode(tape, &mut self.continuous)?;
                noise.perturb(&self.features, &mut self.continuous);
            }
        }
        self.actions.clear();
        match &f.dist {
            ActionDist::Categorical(_) | ActionDist::MultiCategorical(..) => {
                self.actions.extend(self.discrete.iter().map(|&a| a as f32))
            }
            ActionDist::Gaussian(_) => self.actions.extend_from_slice(&self.continuous),
        }
        let (lp, _) = ActorCritic::log_prob_entropy(tape, &f.dist, &self.actions, &mut self.index)?;
        self.log_probs.clear();
        self.log_probs.extend_from_slice(tape.value(lp)?.data());
        self.values.clear();
        if let Some(v) = f.value {
            self.values.extend_from_slice(tape.value(v)?.data());
        }
        if let Some(norm) = &net.value_norm {
            norm.denormalize(&mut self.values);
        }
        Ok(())
    }

    /// V(s) of `obs` (`[rows, obs_dim]`) into `out`; zeros without a critic.
    pub fn values_of(&mut self, net: &ActorCritic, obs: &[f32], out: &mut Vec<f32>) -> Result<()> {
        let rows = obs.len() / net.obs_dim.max(1);
        out.clear();
        let (tape, bound) = self.cache.begin(&net.store);
        let x = tape.leaf(&[rows, net.obs_dim], obs, false)?;
        match net.value(tape, bound, x)? {
            Some(v) => out.extend_from_slice(tape.value(v)?.data()),
            None => out.resize(rows, 0.0),
        }
        if let Some(norm) = &net.value_norm {
            norm.denormalize(out);
        }
        Ok(())
    }

    /// The action for one observation: greedy without `rng` (the most
    /// probable action, or the Gaussian mean clipped to the bounds), drawn
    /// from π(·|s) with it (a Gaussian sample clipped to the bounds).
    pub fn action(
        &mut self,
        net: &ActorCritic,
        obs: &[f32],
        rng: Option<&mut Rng>,
        mask: Option<&[bool]>,
    ) -> Result<PolicyAction> {
        self.act_masked(net, obs, rng, mask)?;
        Ok(match &net.spec {
            ActionSpec::Discrete(_) => PolicyAction::Discrete(self.discrete[0]),
            ActionSpec::MultiDiscrete(_) => PolicyAction::MultiDiscrete(self.discrete.clone()),
            ActionSpec::Continuous { .. } => {
                let mut a = self.continuous.clone();
                net.spec.clip(&mut a);
                PolicyAction::Continuous(a)
            }
        })
    }
}

impl PolicyActing {
    /// [`Learner::predict`](crate::Learner::predict) of a learner of
    /// `algo` whose policy is `net`: greedy or drawn actions, row by row,
    /// among each row's legal actions when the query has masks (a discrete
    /// policy's).
    pub fn predict(
        &mut self,
        net: &ActorCritic,
        algo: &'static str,
        query: &crate::PolicyQuery<'_>,
        rng: &mut Rng,
    ) -> Result<Vec<PolicyAction>> {
        let actions = match net.spec {
            ActionSpec::Discrete(n) => n,
            ActionSpec::MultiDiscrete(_) | ActionSpec::Continuous { .. } => 0,
        };
        query
            .masked_rows(algo, net.obs_dim, actions, true)?
            .map(|(obs, _, mask)| {
                let sample = (!query.deterministic).then_some(&mut *rng);
                self.action(net, obs, sample, mask)
            })
            .collect()
    }
}

impl ActionSpec {
    /// The actions the env receives for what `acting` chose: indices as
    /// they are, Gaussian samples clipped to the bounds (CleanRL's
    /// `ClipAction`; the unclipped sample is what is stored and scored).
    pub fn to_env(&self, acting: &PolicyActing, out: &mut crate::learner::ActionBatch) {
        match self {
            ActionSpec::Discrete(_) | ActionSpec::MultiDiscrete(_) => {
                out.discrete.clone_from(&acting.discrete)
            }
            ActionSpec::Continuous { .. } => {
                out.continuous.clone_from(&acting.continuous);
                self.clip(&mut out.continuous);
            }
        }
    }
}
