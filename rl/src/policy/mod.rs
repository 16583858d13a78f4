//! The networks of the policy-gradient agents and how they act.
//!
//! * [`ActorCritic`]: a policy network (a categorical head for discrete
//!   actions, a diagonal Gaussian mean with a state-independent log-std
//!   parameter `actor_logstd` `[1, D]` for continuous ones, or gSDE's
//!   `[H, D]` matrix over the policy's last hidden features,
//!   [`crate::distributions::gsde`]) and optionally a
//!   separate value network, as CleanRL's PPO `Agent` (`actor.*`,
//!   `critic.*`, orthogonal init with gains √2 / 0.01 / 1). Each is an MLP,
//!   or on image observations the MinAtar CNN ([`crate::networks`]). With
//!   a shared trunk ([`NetSpec::shared_trunk`]) the critic is one linear
//!   layer on the actor's last hidden features instead, as the A3C paper's
//!   and Baselines' Atari nets: the value loss then trains the trunk too.
//! * [`PolicyActing`]: the inference path, through the one
//!   [`crate::acting::ActingCache`]: actions, log-probabilities and values per batch of
//!   observations, and the greedy action.

use crate::distributions::{gsde_log_std, ActionDist, Categorical, DiagGaussian};
use crate::env_source::EnvSpaces;
use crate::error::{Result, RlError};
use crate::networks::{Network, NetworkSpec, ObsShape};
use crate::value_norm::ValueNorm;
use drl_autograd::{Tape, Tensor, Var};
use drl_nn::init::Rng;
use drl_nn::{Activation, Bound, LayerInit, ParamId, ParamStore};
use std::ops::Range;

mod acting;
pub use acting::PolicyActing;
mod action_spec;
pub use action_spec::ActionSpec;
mod shape;
pub use shape::{HiddenActivation, NetArch, PolicyShape};

/// How to build an [`ActorCritic`].
#[derive(Debug, Clone, PartialEq)]
pub struct NetSpec {
    /// Hidden widths of the actor, and of the critic unless
    /// `critic_hidden` says otherwise (after the convolution on image
    /// observations).
    pub hidden: Vec<usize>,
    /// The critic's own hidden widths (`None`: the actor's).
    pub critic_hidden: Option<Vec<usize>>,
    /// The hidden activation of an MLP (a CNN uses ReLU).
    pub activation: Activation,
    /// CleanRL's orthogonal init (gains √2 hidden, 0.01 policy head, 1
    /// value head, zero biases) instead of PyTorch's default.
    pub orthogonal: bool,
    /// Whether to build the value network.
    pub critic: bool,
    /// The initial log-std of a Gaussian policy.
    pub log_std_init: f64,
    /// A Gaussian policy's noise is state-dependent (gSDE): its log-std is
    /// an `[H, D]` matrix over the actor's last hidden features.
    pub gsde: bool,
    /// The critic is a linear value head on the actor's last hidden
    /// features instead of a network of its own (needs `critic`, and both
    /// reading the same observation columns).
    pub shared_trunk: bool,
}

impl NetSpec {
    /// CleanRL's networks: tanh MLPs of `hidden` widths (after the MinAtar
    /// convolution on image observations) with orthogonal init, a Gaussian
    /// policy's log-std starting at `log_std_init` with noise independent
    /// of the state, a value network when `critic`.
    pub fn cleanrl(hidden: &[usize], log_std_init: f64, critic: bool) -> NetSpec {
        NetSpec {
            hidden: hidden.to_vec(),
            critic_hidden: None,
            activation: Activation::Tanh,
            orthogonal: true,
            critic,
            log_std_init,
            gsde: false,
            shared_trunk: false,
        }
    }
}

/// A policy network and an optional separate value network in one store.
pub struct ActorCritic {
    /// The action space.
    pub spec: ActionSpec,
    /// obs → logits `[B, A]` or Gaussian mean `[B, D]`.
    pub actor: Network,
    /// obs → V(s) `[B, 1]`, when built; with a shared trunk, the actor's
    /// last hidden features → V(s).
    pub critic: Option<Network>,
    /// Whether the critic is a head on the actor's trunk.
    pub shared_trunk: bool,
    /// The log-std of a Gaussian policy: `[1, D]`, or with gSDE `[H, D]`.
    pub log_std: Option<ParamId>,
    /// Whether the Gaussian's noise is state-dependent (gSDE).
    pub gsde: bool,
    /// Every parameter: `actor.*`, `critic.*`, `actor_logstd`.
    pub store: ParamStore<f32>,
    /// Observation width.
    pub obs_dim: usize,
    /// The observation columns the actor reads (all, but for a
    /// centralised critic's input layout).
    pub actor_input: Range<usize>,
    /// The observation columns the critic reads (all, but for MAPPO's
    /// critic, which reads the global state).
    pub critic_input: Range<usize>,
    /// When the critic learns normalised returns ([`ValueNorm`]): their
    /// statistics, by which its outputs are denormalised when acting.
    pub value_norm: Option<ValueNorm>,
}

/// What one forward pass of an [`ActorCritic`] gives.
#[derive(Clone, Copy, Debug)]
pub struct Forward {
    /// The action distribution of each row.
    pub dist: ActionDist,
    /// V(s) of each row, `[B]`, when there is a critic.
    pub value: Option<Var>,
    /// The actor's last hidden features `[B, H]`, with gSDE.
    pub features: Option<Var>,
}

impl ActorCritic {
    /// Builds the networks for `obs` observations and `spec` actions.
    pub fn new(
        obs: ObsShape,
        spec: ActionSpec,
        net: &NetSpec,
        rng: &mut Rng,
    ) -> Result<ActorCritic> {
        let all = 0..obs.flat_dim();
        ActorCritic::build(obs, (all.clone(), all), spec, net, rng)
    }

    /// Builds the networks for flat observations of `obs_dim` values of
    /// which the actor reads the columns `actor_input` and the critic the
    /// columns `critic_input` (MAPPO: the agent's own observation for the
    /// actor, the global state for the critic).
    pub fn with_inputs(
        obs_dim: usize,
        (actor_input, critic_input): (Range<usize>, Range<usize>),
        spec: ActionSpec,
        net: &NetSpec,
        rng: &mut Rng,
    ) -> Result<ActorCritic> {
        for range in [&actor_input, &critic_input] {
            if range.is_empty() || range.end > obs_dim {
                return Err(RlError::Config {
                    key: "network inputs".into(),
                    message: format!(
                        "columns {range:?} do not fit observations of {obs_dim} values"
                    ),
                });
            }
        }
        ActorCritic::build(
            ObsShape::Flat(obs_dim),
            (actor_input, critic_input),
            spec,
            net,
            rng,
        )
    }

    fn build<'a>(
        obs: ObsShape,
        (actor_input, critic_input): (Range<usize>, Range<usize>),
        spec: ActionSpec,
        net: &'a NetSpec,
        rng: &mut Rng,
    ) -> Result<ActorCritic> {
        let obs_dim = obs.flat_dim();
        let input_shape = |range: &Range<usize>| match obs {
            ObsShape::Flat(_) => ObsShape::Flat(range.len()),
            image => image,
        };
        let outputs = spec.outputs();
        let network =
            |obs: ObsShape,
             hidden: &'a [usize],
             outputs: usize,
             (hidden_init, head_init): (LayerInit, LayerInit)| NetworkSpec {
                obs,
                hidden,
                outputs,
                activation: net.activation,
                hidden_init,
                head_init,
            };
        let inits = |head_gain: f64| {
            if net.orthogonal {
                (
                    LayerInit::orthogonal(std::f64::consts::SQRT_2, 0.0),
                    LayerInit::orthogonal(head_gain, 0.0),
                )
            } else {
                (LayerInit::pytorch(), LayerInit::pytorch())
            }
        };
        let shared_trunk = net.shared_trunk;
        if shared_trunk && (!net.critic || actor_input != critic_input) {
            return Err(RlError::Config {
                key: "shared_trunk".into(),
                message: "a shared trunk needs a critic that reads what the actor reads".into(),
            });
        }
        let critic_hidden = net.critic_hidden.as_deref().unwrap_or(&net.hidden);
        if shared_trunk && critic_hidden != net.hidden.as_slice() {
            return Err(RlError::Config {
                key: "shared_trunk".into(),
                message: "a shared trunk needs one net_arch for the actor and the critic".into(),
            });
        }
        let own_critic = net.critic && !shared_trunk;
        let actor_spec = network(input_shape(&actor_input), &net.hidden, outputs, inits(0.01));
        let critic_spec = network(input_shape(&critic_input), critic_hidden, 1, inits(1.0));
        // Both networks are checked together before either is allocated.
        let both = if own_critic {
            actor_spec
                .bytes()
                .zip(critic_spec.bytes())
                .and_then(|(a, c)| a.checked_add(c))
        } else {
            actor_spec.bytes()
        };
        crate::memory::check_ahead("actor and critic", "net_arch", both)?;
        let mut store = ParamStore::new();
        let mut critic = if own_critic {
            Some(Network::build(&critic_spec, &mut store, "critic.", rng)?)
        } else {
            None
        };
        let actor = Network::build(&actor_spec, &mut store, "actor.", rng)?;
        if shared_trunk {
            let (hidden_init, head_init) = inits(1.0);
            let head = NetworkSpec {
                obs: ObsShape::Flat(actor.latent_width()),
                hidden: &[],
                outputs: 1,
                activation: net.activation,
                hidden_init,
                head_init,
            };
            critic = Some(Network::build(&head, &mut store, "critic.", rng)?);
        }
        let gsde = net.gsde;
        if gsde && !matches!(spec, ActionSpec::Continuous { .. }) {
            return Err(RlError::Config {
                key: "use_sde".into(),
                message: "state-dependent exploration (gSDE) needs continuous (box) actions".into(),
            });
        }
        let log_std = match &spec {
            ActionSpec::Continuous { low, .. } => {
                let rows = if gsde { actor.latent_width() } else { 1 };
                Some(store.add(
                    "actor_logstd",
                    Tensor::full(&[rows, low.len()], net.log_std_init as f32)?,
                )?)
            }
            ActionSpec::Discrete(_) | ActionSpec::MultiDiscrete(_) => None,
        };
        Ok(ActorCritic {
            spec,
            actor,
            critic,
            log_std,
            gsde,
            shared_trunk,
            store,
            obs_dim,
            actor_input,
            critic_input,
            value_norm: None,
        })
    }

    /// The columns `range` of `obs` `[B, obs_dim]`, or `obs` itself when
    /// that is all of them.
    fn columns(&self, tape: &mut Tape<f32>, obs: Var, range: &Range<usize>) -> Result<Var> {
        if range.start == 0 && range.end == self.obs_dim {
            return Ok(obs);
        }
        Ok(tape.narrow(obs, 1, range.start, range.len())?)
    }

    /// The networks of `algo` for an env's spaces (see [`NetSpec::cleanrl`]).
    /// An action space other than discrete or a box is an
    /// [`RlError::UnsupportedSpace`].
    pub fn for_spaces(
        algo: &'static str,
        spaces: &EnvSpaces<'_>,
        net: &NetSpec,
        rng: &mut Rng,
    ) -> Result<ActorCritic> {
        ActorCritic::new(
            ObsShape::of(spaces.observation),
            ActionSpec::from_space(algo, spaces.id, spaces.action)?,
            net,
            rng,
        )
    }

    /// The policy (and value, if any) of a batch of observations `[B, obs_dim]`.
    pub fn forward(&self, tape: &mut Tape<f32>, bound: &Bound, obs: Var) -> Result<Forward> {
        self.forward_masked(tape, bound, obs, None)
    }

    /// [`ActorCritic::forward`] with each row's legal actions (`[B, A]`,
    /// for a discrete policy; see [`Categorical::masked`]).
    pub fn forward_masked(
        &self,
        tape: &mut Tape<f32>,
        bound: &Bound,
        obs: Var,
        mask: Option<&[bool]>,
    ) -> Result<Forward> {
        let actor_obs = self.columns(tape, obs, &self.actor_input.clone())?;
        let (features, head) = if self.gsde || self.shared_trunk {
            let (z, head) = self.actor.forward_with_features(tape, bound, actor_obs)?;
            (Some(z), head)
        } else {
            (None, self.actor.forward(tape, bound, actor_obs)?)
        };
        let dist = match (self.log_std, &self.spec) {
            (None, ActionSpec::MultiDiscrete(nvec)) => {
                if mask.is_some() {
                    return Err(RlError::Invalid(
                        "action masks are for one discrete action, not a multi-discrete one".into(),
                    ));
                }
                // One categorical per (row, component): [B, K·max] as
                // [B·K, max], the padding masked out.
                let rows = tape.shape(head)?.dims()[0];
                let widest = nvec.iter().copied().max().unwrap_or(0) as isize;
                let per_component = tape.reshape(head, &[-1, widest])?;
                let padding = ActionSpec::component_mask(nvec, rows);
                let c = Categorical::masked(tape, per_component, Some(&padding))?;
                ActionDist::MultiCategorical(c, nvec.len())
            }
            (None, _) => ActionDist::Categorical(Categorical::masked(tape, head, mask)?),
            (Some(id), _) => {
                let log_std = match features {
                    Some(z) => gsde_log_std(tape, z, bound.var(id)?)?,
                    None => bound.var(id)?,
                };
                ActionDist::Gaussian(DiagGaussian::new(tape, head, log_std)?)
            }
        };
        let value = match (&self.critic, features) {
            (Some(head), Some(z)) if self.shared_trunk => {
                let v = head.forward(tape, bound, z)?;
                Some(tape.reshape(v, &[-1])?)
            }
            _ => self.value(tape, bound, obs)?,
        };
        Ok(Forward {
            dist,
            value,
            features: features.filter(|_| self.gsde),
        })
    }

    /// V(s) `[B]` of a batch of observations, when there is a critic.
    pub fn value(&self, tape: &mut Tape<f32>, bound: &Bound, obs: Var) -> Result<Option<Var>> {
        let Some(critic) = &self.critic else {
            return Ok(None);
        };
        let obs = self.columns(tape, obs, &self.critic_input.clone())?;
        let input = if self.shared_trunk {
            self.actor.features(tape, bound, obs)?
        } else {
            obs
        };
        let v = critic.forward(tape, bound, input)?;
        Ok(Some(tape.reshape(v, &[-1])?))
    }

    /// log π(a|s) `[B]` and the entropy `[B]` of stored actions (`[B·width]`
    /// as f32; discrete ones are indices). `index` is scratch.
    pub fn log_prob_entropy(
        tape: &mut Tape<f32>,
        dist: &ActionDist,
        actions: &[f32],
        index: &mut Vec<usize>,
    ) -> Result<(Var, Var)> {
        match dist {
            ActionDist::Categorical(c) => {
                index.clear();
                index.extend(actions.iter().map(|&a| a as usize));
                let lp = c.log_prob(tape, index)?;
                Ok((lp, c.entropy(tape)?))
            }
            ActionDist::MultiCategorical(c, components) => {
                index.clear();
                index.extend(actions.iter().map(|&a| a as usize));
                // Per (row, component), then Σ over the K components.
                let k = *components as isize;
                let lp = c.log_prob(tape, index)?;
                let lp = tape.reshape(lp, &[-1, k])?;
                let entropy = c.entropy(tape)?;
                let entropy = tape.reshape(entropy, &[-1, k])?;
                Ok((
                    tape.sum(lp, Some(1), false)?,
                    tape.sum(entropy, Some(1), false)?,
                ))
            }
            ActionDist::Gaussian(g) => {
                let x = tape.leaf(&[g.batch(), g.dim()], actions, false)?;
                let lp = g.log_prob(tape, x)?;
                Ok((lp, g.entropy(tape)?))
            }
        }
    }
}

#[cfg(test)]
mod tests;
