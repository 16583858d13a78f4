//! Algorithms by name, as `drl train NAME` takes them, and how a run's
//! config is resolved: the algorithm's defaults, then the env's preset
//! ([`crate::presets`]), then any further layers (a config file, `--set`),
//! merged once onto the typed config struct ([`crate::config::merge`]).

use crate::agent::Agent;
use crate::config::{merge, to_table, AlgoConfig, FieldDoc, Layer};
use crate::error::{Result, RlError};
use crate::presets::Preset;
use crate::trainer::EnvSource;

/// Builds an agent from a resolved config table.
type Build = fn(config: &toml::Table, env: EnvSource, seed: u64) -> Result<Box<dyn Agent>>;

/// Resolves layers onto an algorithm's defaults; returns the typed struct
/// serialized.
type Resolve = fn(layers: &[Layer<'_>]) -> Result<toml::Table>;

/// One registered algorithm.
#[derive(Clone, Copy)]
pub struct AlgoSpec {
    /// The name `drl train` takes (`dqn`, `q-learning`, ...).
    pub name: &'static str,
    /// One line saying what it is, with its paper.
    pub description: &'static str,
    /// The env it trains on when none is given.
    pub default_env: &'static str,
    /// The env-step budget when neither `--steps` nor a preset gives one.
    pub default_steps: u64,
    /// The action spaces it handles, described ("discrete", "continuous").
    pub action_spaces: &'static str,
    resolve: Resolve,
    docs: fn() -> &'static [FieldDoc],
    build: Build,
}

impl AlgoSpec {
    /// The preset this algorithm starts from on `env`, if one applies.
    pub fn preset(&self, env: &EnvSource) -> Result<Option<Preset>> {
        let (obs_space, _) = env.spaces()?;
        crate::presets::preset(self.name, env.id(), &obs_space)
    }

    /// The config of a run: the defaults, then `preset`, then `layers` in
    /// order, validated; the typed struct serialized.
    pub fn resolve(&self, preset: Option<&Preset>, layers: &[Layer<'_>]) -> Result<toml::Table> {
        let mut all = Vec::with_capacity(layers.len() + 1);
        if let Some(p) = preset {
            all.push(Layer {
                source: "the preset",
                table: &p.table,
            });
        }
        all.extend_from_slice(layers);
        (self.resolve)(&all)
    }

    /// Whether it trains the agents of a multi-agent env (its action
    /// spaces then read "multi-agent, …").
    pub fn multi_agent(&self) -> bool {
        self.action_spaces.starts_with("multi-agent")
    }

    /// The default config (no preset), the typed struct serialized.
    pub fn defaults(&self) -> Result<toml::Table> {
        (self.resolve)(&[])
    }

    /// Each config field's doc line.
    pub fn docs(&self) -> &'static [FieldDoc] {
        (self.docs)()
    }

    /// Builds the agent on `env` from a config that [`AlgoSpec::resolve`]
    /// gave (or any table of its keys), seeded by `seed`.
    pub fn build(&self, config: &toml::Table, env: EnvSource, seed: u64) -> Result<Box<dyn Agent>> {
        (self.build)(config, env, seed)
    }

    /// Builds the agent for the registered env `env_id` from the env's
    /// preset with `overrides` (`key`, `value` text pairs) on top.
    pub fn make(
        &self,
        env_id: &str,
        seed: u64,
        overrides: &[(String, String)],
    ) -> Result<Box<dyn Agent>> {
        let env = EnvSource::registered(env_id)?;
        let preset = self.preset(&env)?;
        let set = crate::config::overrides_table(overrides);
        let config = self.resolve(
            preset.as_ref(),
            &[Layer {
                source: "--set",
                table: &set,
            }],
        )?;
        self.build(&config, env, seed)
    }
}

impl std::fmt::Debug for AlgoSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AlgoSpec")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

fn resolve<C: AlgoConfig>(layers: &[Layer<'_>]) -> Result<toml::Table> {
    to_table(&merge(&C::default(), layers)?)
}

/// The typed config of a resolved table.
fn typed<C: AlgoConfig>(table: &toml::Table) -> Result<C> {
    merge(
        &C::default(),
        &[Layer {
            source: "the config",
            table,
        }],
    )
}

fn boxed<A: Agent + 'static>(agent: Result<A>) -> Result<Box<dyn Agent>> {
    Ok(Box::new(agent?))
}

/// One [`AlgoSpec`]: name, description, default env and steps, action
/// spaces, config type, and how an agent is built from a typed config.
macro_rules! spec {
    ($name:literal, $env:literal, $steps:expr, $spaces:expr, $config:ty, $build:expr, $description:literal) => {
        AlgoSpec {
            name: $name,
            description: $description,
            default_env: $env,
            default_steps: $steps,
            action_spaces: $spaces,
            resolve: resolve::<$config>,
            docs: <$config as AlgoConfig>::docs,
            build: |t, env, seed| {
                // Everything the run allocates is checked as one total.
                let _budget = crate::memory::Budget::begin();
                boxed($build(typed(t)?, env, seed))
            },
        }
    };
}

use crate::a2c::{A2c, A2cConfig};
use crate::actor_critic::{ActorCriticConfig, OneStepActorCritic};
use crate::ddpg::{Ddpg, DdpgConfig};
use crate::dqn::{Dqn, DqnConfig};
use crate::hierarchical::{Hdqn, HdqnConfig, HierarchicalQ, HierarchicalQConfig};
use crate::hierarchical::{IntraOptionQ, OptionCritic, OptionCriticConfig, OptionQConfig, SmdpQ};
use crate::model_based::{Pets, PetsConfig};
use crate::multi_agent::{
    Idqn, IdqnConfig, Ippo, IppoConfig, Maddpg, MaddpgConfig, Mappo, MappoConfig,
};
use crate::ppo::{Ppo, PpoConfig};
use crate::reinforce::{Reinforce, ReinforceConfig};
use crate::sac::{Sac, SacConfig};
use crate::tabular::{DynaQ, DynaQConfig, ExpectedSarsa, QLearning, Sarsa, TabularConfig};
use crate::td3::{Td3, Td3Config};

const TABULAR: &str = "discrete (tabular observations)";
const BOTH: &str = "discrete, continuous";
/// The policy-gradient learners: one categorical per component of a
/// multi-discrete action.
const POLICY: &str = "discrete, multi-discrete, continuous";
const MULTI: &str = "multi-agent, discrete, continuous";

static ALGOS: &[AlgoSpec] = &[
    spec!("q-learning", "GridWorld-5x5", 1_000_000, TABULAR, TabularConfig,
        QLearning::new,
        "tabular Q-learning (Watkins 1989): off-policy TD control"),
    spec!("sarsa", "GridWorld-5x5", 1_000_000, TABULAR, TabularConfig,
        Sarsa::new,
        "tabular SARSA (Rummery & Niranjan 1994): on-policy TD control"),
    spec!("expected-sarsa", "GridWorld-5x5", 1_000_000, TABULAR, TabularConfig,
        ExpectedSarsa::new,
        "tabular Expected SARSA (van Seijen et al. 2009): TD control on the expected next value"),
    spec!("dyna-q", "DynaMaze-v0", 200_000, TABULAR, DynaQConfig, DynaQ::new,
        "Dyna-Q (Sutton 1990; Sutton & Barto 2018, 8.2): Q-learning plus n planning updates per step on a learned deterministic model"),
    spec!("pets", "Pendulum-v1", 5_000, BOTH, PetsConfig, Pets::new,
        "PETS (Chua et al. 2018): CEM or random-shooting MPC on a bootstrapped ensemble of probabilistic dynamics models, trajectory sampling"),
    spec!("dqn", "CartPole-v1", 50_000, "discrete", DqnConfig, Dqn::new,
        "DQN (Mnih et al. 2015) with Double-DQN (van Hasselt et al. 2016) and prioritized replay (Schaul et al. 2016) switches"),
    spec!("reinforce", "CartPole-v1", 200_000, POLICY, ReinforceConfig, Reinforce::new,
        "REINFORCE (Williams 1992): Monte-Carlo policy gradient with reward-to-go and a none/mean/value baseline"),
    spec!("actor-critic", "CartPole-v1", 200_000, POLICY, ActorCriticConfig, OneStepActorCritic::new,
        "one-step actor-critic (Sutton & Barto 2018, 13.5): the TD error drives actor and critic"),
    spec!("a2c", "CartPole-v1", 200_000, POLICY, A2cConfig, A2c::new,
        "A2C (Mnih et al. 2016): synchronous advantage actor-critic on n-step rollouts"),
    spec!("ppo", "CartPole-v1", 100_000, POLICY, PpoConfig, Ppo::new,
        "PPO (Schulman et al. 2017): clipped surrogate, GAE, minibatch epochs (CleanRL ppo.py)"),
    spec!("ddpg", "Pendulum-v1", 20_000, "continuous", DdpgConfig, Ddpg::new,
        "DDPG (Lillicrap et al. 2016): deterministic actor, Q critic, Gaussian or OU exploration noise, soft targets"),
    spec!("td3", "Pendulum-v1", 20_000, "continuous", Td3Config, Td3::new,
        "TD3 (Fujimoto et al. 2018): twin critics with the min target, target policy smoothing, delayed actor updates"),
    spec!("sac", "Pendulum-v1", 20_000, "continuous", SacConfig, Sac::new,
        "SAC (Haarnoja et al. 2018): tanh-squashed Gaussian policy, twin critics, automatic entropy tuning"),
    spec!("ippo", "MPE/simple_spread-v3", 2_000_000, MULTI, IppoConfig, Ippo::new,
        "IPPO (de Witt et al. 2020): PPO for every agent of a multi-agent env, shared or separate networks"),
    spec!("mappo", "MPE/simple_spread-v3", 2_000_000, MULTI, MappoConfig, Mappo::new,
        "MAPPO (Yu et al. 2022): decentralised PPO actors, a centralised critic on the global state"),
    spec!("idqn", "MPE/simple_spread-v3", 1_000_000, "multi-agent, discrete", IdqnConfig, Idqn::new,
        "independent DQN (Tan 1993, Mnih et al. 2015): a Q network per agent, or one shared with the agent id"),
    spec!("h-dqn", "StochasticMDP-v0", 100_000, "discrete (one-hot state observations)", HdqnConfig, Hdqn::new,
        "h-DQN (Kulkarni et al. 2016): a meta-controller picks goal states, a controller reaches them for intrinsic reward"),
    spec!("hierarchical-q", "StochasticMDP-v0", 100_000, "discrete (one-hot state observations)", HierarchicalQConfig, HierarchicalQ::new,
        "hierarchical Q-learning: h-DQN's meta-controller and controller as two Q tables (for teaching)"),
    spec!("smdp-q", "FourRooms-v0", 50_000, "discrete (FourRooms)", OptionQConfig,
        SmdpQ::new,
        "SMDP Q-learning (Sutton, Precup & Singh 1999): Q over primitives and the eight hallway options, one update per finished option"),
    spec!("intra-option-q", "FourRooms-v0", 50_000, "discrete (FourRooms)", OptionQConfig,
        IntraOptionQ::new,
        "intra-option Q-learning (Sutton, Precup & Singh 1999): every option consistent with each step learns from it"),
    spec!("option-critic", "FourRooms-v0", 50_000, TABULAR, OptionCriticConfig, OptionCritic::new,
        "option-critic (Bacon, Harb & Precup 2017), tabular: softmax intra-option policies and sigmoid terminations learned by policy gradient"),
    spec!("maddpg", "MPE/simple_spread-v3", 1_000_000, MULTI, MaddpgConfig, Maddpg::new,
        "MADDPG (Lowe et al. 2017): deterministic actors, centralised critics on all observations and actions, Gumbel-softmax"),
];

/// Every registered algorithm.
pub fn algos() -> &'static [AlgoSpec] {
    ALGOS
}

/// The algorithm called `name`, or an error suggesting the closest names.
pub fn algo(name: &str) -> Result<&'static AlgoSpec> {
    ALGOS
        .iter()
        .find(|a| a.name == name)
        .ok_or_else(|| RlError::UnknownAlgo {
            name: name.to_string(),
            suggestions: nearest(name, ALGOS.iter().map(|a| a.name)),
        })
}

/// Up to three of `known` within edit distance 3 of `name`, nearest first.
pub fn nearest<'a>(name: &str, known: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    // Far longer than any name: none is within 3 edits, and the distances
    // would take seconds.
    if name.len() > 100 {
        return Vec::new();
    }
    let mut by_distance: Vec<(usize, &str)> = known.map(|k| (edit_distance(name, k), k)).collect();
    by_distance.sort();
    by_distance
        .into_iter()
        .filter(|(d, _)| *d <= 3)
        .take(3)
        .map(|(_, k)| k)
        .collect()
}

/// Levenshtein distance, for "did you mean" suggestions.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}
