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

macro_rules! tabular {
    ($name:literal, $rule:ident, $description:literal) => {
        AlgoSpec {
            name: $name,
            description: $description,
            default_env: "GridWorld-5x5",
            default_steps: 1_000_000,
            action_spaces: "discrete (tabular observations)",
            resolve: resolve::<crate::tabular::TabularConfig>,
            docs: crate::tabular::TabularConfig::docs,
            build: |t, env, seed| {
                boxed(crate::tabular::TabularAgent::new(
                    crate::tabular::TdRule::$rule,
                    typed(t)?,
                    env,
                    seed,
                ))
            },
        }
    };
}

static ALGOS: &[AlgoSpec] = &[
    tabular!(
        "q-learning",
        QLearning,
        "tabular Q-learning (Watkins 1989): off-policy TD control"
    ),
    tabular!(
        "sarsa",
        Sarsa,
        "tabular SARSA (Rummery & Niranjan 1994): on-policy TD control"
    ),
    tabular!(
        "expected-sarsa",
        ExpectedSarsa,
        "tabular Expected SARSA (van Seijen et al. 2009): TD control on the expected next value"
    ),
    AlgoSpec {
        name: "dqn",
        description: "DQN (Mnih et al. 2015) with Double-DQN (van Hasselt et al. 2016) and prioritized replay (Schaul et al. 2016) switches",
        default_env: "CartPole-v1",
        default_steps: 50_000,
        action_spaces: "discrete",
        resolve: resolve::<crate::dqn::DqnConfig>,
        docs: crate::dqn::DqnConfig::docs,
        build: |t, env, seed| boxed(crate::dqn::Dqn::new(typed(t)?, env, seed)),
    },
    AlgoSpec {
        name: "reinforce",
        description: "REINFORCE (Williams 1992): Monte-Carlo policy gradient with reward-to-go and a none/mean/value baseline",
        default_env: "CartPole-v1",
        default_steps: 200_000,
        action_spaces: "discrete, continuous",
        resolve: resolve::<crate::reinforce::ReinforceConfig>,
        docs: crate::reinforce::ReinforceConfig::docs,
        build: |t, env, seed| boxed(crate::reinforce::Reinforce::new(typed(t)?, env, seed)),
    },
    AlgoSpec {
        name: "actor-critic",
        description: "one-step actor-critic (Sutton & Barto 2018, 13.5): the TD error drives actor and critic",
        default_env: "CartPole-v1",
        default_steps: 200_000,
        action_spaces: "discrete, continuous",
        resolve: resolve::<crate::actor_critic::ActorCriticConfig>,
        docs: crate::actor_critic::ActorCriticConfig::docs,
        build: |t, env, seed| {
            boxed(crate::actor_critic::OneStepActorCritic::new(
                typed(t)?,
                env,
                seed,
            ))
        },
    },
    AlgoSpec {
        name: "a2c",
        description: "A2C (Mnih et al. 2016): synchronous advantage actor-critic on n-step rollouts",
        default_env: "CartPole-v1",
        default_steps: 200_000,
        action_spaces: "discrete, continuous",
        resolve: resolve::<crate::a2c::A2cConfig>,
        docs: crate::a2c::A2cConfig::docs,
        build: |t, env, seed| boxed(crate::a2c::A2c::new(typed(t)?, env, seed)),
    },
    AlgoSpec {
        name: "ppo",
        description: "PPO (Schulman et al. 2017): clipped surrogate, GAE, minibatch epochs (CleanRL ppo.py)",
        default_env: "CartPole-v1",
        default_steps: 100_000,
        action_spaces: "discrete, continuous",
        resolve: resolve::<crate::ppo::PpoConfig>,
        docs: crate::ppo::PpoConfig::docs,
        build: |t, env, seed| boxed(crate::ppo::Ppo::new(typed(t)?, env, seed)),
    },
    AlgoSpec {
        name: "ddpg",
        description: "DDPG (Lillicrap et al. 2016): deterministic actor, Q critic, Gaussian or OU exploration noise, soft targets",
        default_env: "Pendulum-v1",
        default_steps: 20_000,
        action_spaces: "continuous",
        resolve: resolve::<crate::ddpg::DdpgConfig>,
        docs: crate::ddpg::DdpgConfig::docs,
        build: |t, env, seed| boxed(crate::ddpg::Ddpg::agent(typed(t)?, env, seed)),
    },
    AlgoSpec {
        name: "td3",
        description: "TD3 (Fujimoto et al. 2018): twin critics with the min target, target policy smoothing, delayed actor updates",
        default_env: "Pendulum-v1",
        default_steps: 20_000,
        action_spaces: "continuous",
        resolve: resolve::<crate::td3::Td3Config>,
        docs: crate::td3::Td3Config::docs,
        build: |t, env, seed| boxed(crate::td3::Td3::agent(typed(t)?, env, seed)),
    },
    AlgoSpec {
        name: "sac",
        description: "SAC (Haarnoja et al. 2018): tanh-squashed Gaussian policy, twin critics, automatic entropy tuning",
        default_env: "Pendulum-v1",
        default_steps: 20_000,
        action_spaces: "continuous",
        resolve: resolve::<crate::sac::SacConfig>,
        docs: crate::sac::SacConfig::docs,
        build: |t, env, seed| boxed(crate::sac::Sac::agent(typed(t)?, env, seed)),
    },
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
