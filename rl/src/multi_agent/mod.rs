//! Multi-agent RL on the one training loop.
//!
//! A multi-agent env reaches the loop as a [`JointEnv`](drl_envs::JointEnv):
//! one env whose observation holds every agent's row (own observation |
//! one-hot id | global state) and whose action is every agent's action, so
//! the trainer, its envs, checkpoints, resume, evaluation and pictures are
//! those of every other algorithm. The learners here see the agents apart:
//!
//! * **IPPO** (de Witt et al. 2020, "Is Independent Learning All You Need
//!   in the StarCraft Multi-Agent Challenge?"): PPO ([`crate::ppo`]) for
//!   every agent on its own observation and reward,
//!   `L = L_clip(θ) − c_ent·H + c_v·(V_φ(oᵢ) − Rᵢ)²` per agent row;
//! * **MAPPO** (Yu et al. 2022, "The Surprising Effectiveness of PPO in
//!   Cooperative Multi-Agent Games"): the same decentralised actors
//!   πθ(aᵢ|oᵢ), with a centralised critic V_φ(s) on the global state
//!   (plus the agent id when shared), whose GAE advantages drive each
//!   agent's clipped surrogate;
//! * **independent DQN** (Tan 1993's independent Q-learners, with DQN):
//!   [`crate::dqn`] for every agent, `Qᵢ(oᵢ, ·)` regressed on
//!   `rᵢ + γ·max Qᵢ'(oᵢ', ·)`;
//! * **MADDPG** ([`maddpg`]).
//!
//! The first three are [`Independent`] learners around the single-agent
//! ones, with parameter sharing (one network, the agent id among its
//! inputs) or one network per agent (`parameter_sharing = false`).

mod agent_view;
mod evaluate;
mod independent;
pub mod maddpg;

pub use evaluate::{evaluate_agents, AgentEvaluation};
pub use independent::{layout_of, AgentSpaces, Independent, Inputs};
pub use maddpg::{Maddpg, MaddpgConfig, MaddpgLearner};

use crate::config::{config_struct, to_table};
use crate::dqn::{DqnConfig, DqnUpdate};
use crate::error::Result;
use crate::offpolicy::OffPolicy;
use crate::offpolicy::OffPolicySettings;
use crate::on_policy::{OnPolicy, PolicyModel};
use crate::policy::{ActionSpec, ActorCritic, NetSpec};
use crate::ppo::{PpoConfig, PpoUpdate};
use crate::trainer::{EnvSource, Trainer};
use crate::value_norm::ValueNorm;
use crate::EnvSpaces;
use drl_envs::Space;
use drl_nn::Adam;

/// PPO's settings for MPE's 25-step episodes, after MAPPO's (Yu et al.
/// 2022, MPE): lr 7e-4, γ 0.99, λ 0.95, 10 epochs over one minibatch,
/// entropy 0.01, gradient-norm clip 10, value normalisation, 64-64 tanh
/// networks; here 16 envs
/// × 50 steps (two episodes each) per rollout instead of the paper's 128
/// rollout threads.
pub fn ppo_for_mpe() -> PpoConfig {
    PpoConfig {
        learning_rate: 7e-4,
        num_envs: 16,
        num_steps: 50,
        anneal_lr: false,
        gamma: 0.99,
        gae_lambda: 0.95,
        num_minibatches: 1,
        update_epochs: 10,
        ent_coef: 0.01,
        max_grad_norm: 10.0,
        value_norm: true,
        clip_vloss: true,
        ..PpoConfig::default()
    }
}

config_struct! {
    /// IPPO: PPO per agent, each critic on the agent's own observation.
    pub struct IppoConfig {
        /// One actor-critic for all agents (the one-hot agent id among its inputs) instead of one per agent.
        parameter_sharing: bool = true,
    }
    flatten ppo: PpoConfig = ppo_for_mpe();
}

config_struct! {
    /// MAPPO: decentralised PPO actors, a centralised critic on the global state.
    pub struct MappoConfig {
        /// One actor-critic for all agents (the one-hot agent id among its inputs) instead of one per agent.
        parameter_sharing: bool = true,
    }
    flatten ppo: PpoConfig = ppo_for_mpe();
}

/// DQN's settings for MPE: 64-64 ReLU Q network, lr 5e-4, replay of 100k
/// agent transitions, ε from 1 to 0.05 over the first 30 % of the run, a
/// target update every 1,000 steps, training every 8 steps.
pub fn dqn_for_mpe() -> DqnConfig {
    DqnConfig {
        num_envs: 8,
        learning_rate: 5e-4,
        anneal_lr: false,
        target_update_interval: 1000,
        exploration_fraction: 0.3,
        exploration_final_eps: 0.05,
        net_arch: vec![64, 64],
        replay: OffPolicySettings {
            buffer_size: 100_000,
            learning_starts: 5_000,
            batch_size: 128,
            gamma: 0.99,
            tau: 1.0,
            train_freq: 8,
            gradient_steps: 1,
        },
        ..DqnConfig::default()
    }
}

config_struct! {
    /// Independent DQN: a Q network per agent (or one shared), each on the agent's own observation and reward.
    pub struct IdqnConfig {
        /// One Q network for all agents (the one-hot agent id among its inputs) instead of one per agent.
        parameter_sharing: bool = true,
    }
    flatten dqn: DqnConfig = dqn_for_mpe();
}

/// IPPO or MAPPO on the shared loop: independent PPO learners.
pub type MultiPpo = Trainer<Independent<OnPolicy<PpoUpdate>>>;

/// Independent DQN on the shared loop.
pub type Idqn = Trainer<Independent<OffPolicy<DqnUpdate>>>;

/// IPPO (`drl train ippo`): [`Ippo::new`].
pub struct Ippo;

/// MAPPO (`drl train mappo`): [`Mappo::new`].
pub struct Mappo;

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl Ippo {
    /// A fresh IPPO agent on the multi-agent env `env`.
    pub fn new(config: IppoConfig, env: EnvSource, seed: u64) -> Result<MultiPpo> {
        crate::config::AlgoConfig::validate(&config)?;
        let table = to_table(&config)?;
        multi_ppo(
            ("ippo", table),
            config.ppo,
            config.parameter_sharing,
            false,
            env,
            seed,
        )
    }
}

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl Mappo {
    /// A fresh MAPPO agent on the multi-agent env `env`.
    pub fn new(config: MappoConfig, env: EnvSource, seed: u64) -> Result<MultiPpo> {
        crate::config::AlgoConfig::validate(&config)?;
        let table = to_table(&config)?;
        multi_ppo(
            ("mappo", table),
            config.ppo,
            config.parameter_sharing,
            true,
            env,
            seed,
        )
    }
}

/// PPO learners for every agent: shared or one each; the critic on the
/// agent's own inputs, or (`centralised`) on the global state.
fn multi_ppo(
    (algo, table): (&'static str, toml::Table),
    ppo: PpoConfig,
    sharing: bool,
    centralised: bool,
    env: EnvSource,
    seed: u64,
) -> Result<MultiPpo> {
    if ppo.normalize_reward {
        // The loop normalises the team reward; each agent learns from its own.
        return Err(crate::RlError::Config {
            key: "normalize_reward".into(),
            message: format!("{algo} learns from each agent's own reward, which is not normalised"),
        });
    }
    Trainer::build(env, seed, |spaces| {
        let layout = layout_of(algo, spaces)?;
        let k = layout.num_agents;
        let inputs = Inputs {
            agent_id: sharing,
            state: centralised,
        };
        let columns = inputs.columns(layout);
        let actor_width = layout.local_width + if sharing { k } else { 0 };
        // Row order own | id | state: the critic reads the id and the state.
        let critic = if centralised {
            layout.local_width..columns.len()
        } else {
            0..actor_width
        };
        let agent = AgentSpaces::new(spaces, layout, columns.len());
        let view = agent.view(spaces.id);
        let count = if sharing { 1 } else { k };
        let inner = PpoConfig {
            num_envs: ppo.num_envs * if sharing { k } else { 1 },
            ..ppo.clone()
        };
        let learners = (0..count)
            .map(|j| {
                let mut rng = drl_nn::init::rng(seed.wrapping_add(j as u64));
                let mut net = ActorCritic::with_inputs(
                    columns.len(),
                    (0..actor_width, critic.clone()),
                    ActionSpec::from_space(algo, spaces.id, view.action)?,
                    &NetSpec {
                        gsde: ppo.use_sde,
                        ..ppo.policy.net_spec(true)
                    },
                    &mut rng,
                )?;
                net.value_norm = ppo.value_norm.then(ValueNorm::new);
                let optimizer = Box::new(Adam::new(ppo.learning_rate).eps(ppo.adam_eps));
                OnPolicy::new(
                    PpoUpdate::new(inner.clone()),
                    PolicyModel {
                        net,
                        optimizer,
                        rng,
                    },
                )
            })
            .collect::<Result<Vec<_>>>()?;
        Independent::new(
            (algo, table),
            layout,
            ppo.num_envs,
            columns,
            learners,
            is_discrete(spaces),
        )
    })
}

impl Idqn {
    /// A fresh independent-DQN agent on the multi-agent env `env`.
    pub fn new(config: IdqnConfig, env: EnvSource, seed: u64) -> Result<Idqn> {
        crate::config::AlgoConfig::validate(&config)?;
        let table = to_table(&config)?;
        Trainer::build(env, seed, |spaces| {
            let layout = layout_of("idqn", spaces)?;
            if !is_discrete(spaces) {
                return Err(crate::RlError::UnsupportedSpace {
                    algo: "idqn",
                    env: spaces.id.to_string(),
                    space: format!("its action space is {}", spaces.action.describe()),
                });
            }
            let sharing = config.parameter_sharing;
            let k = layout.num_agents;
            let columns = Inputs {
                agent_id: sharing,
                state: false,
            }
            .columns(layout);
            let agent = AgentSpaces::new(spaces, layout, columns.len());
            let count = if sharing { 1 } else { k };
            let inner = DqnConfig {
                num_envs: config.dqn.num_envs * if sharing { k } else { 1 },
                ..config.dqn.clone()
            };
            let learners = (0..count)
                .map(|j| {
                    DqnUpdate::learner(
                        inner.clone(),
                        &agent.view(spaces.id),
                        seed.wrapping_add(j as u64),
                    )
                })
                .collect::<Result<Vec<_>>>()?;
            Independent::new(
                ("idqn", table),
                layout,
                config.dqn.num_envs,
                columns,
                learners,
                is_discrete(spaces),
            )
        })
    }
}

/// Whether the joint env's agents take discrete actions.
fn is_discrete(spaces: &EnvSpaces<'_>) -> bool {
    matches!(
        spaces.action,
        Space::MultiDiscrete { .. } | Space::Discrete { .. }
    )
}
