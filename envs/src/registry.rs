//! Envs by Gymnasium id, with the time limits Gymnasium registers
//! (`gymnasium/envs/__init__.py`).
//!
//! [`make`] gives the env wrapped in [`TimeLimit`] as `gymnasium.make(id)`
//! does (Gymnasium's `OrderEnforcing` and `PassiveEnvChecker` have no
//! counterpart: every env here reports a step before reset as an error);
//! [`make_unwrapped`] gives the bare env. [`registry`] lists the ids with a
//! one-line description each. [`make_with`] passes Gymnasium's keyword
//! arguments (`gym.make(id, key=value)`) to the envs that take any
//! (LunarLander's; `FourRooms-v0`'s `goal`, a cell index).
//!
//! The MinAtar games are registered as the `minatar` package registers them
//! with Gymnasium (`minatar/gym.py`): `MinAtar/<Game>-v1` on the minimal
//! action set, `-v0` on all six actions, sticky actions 0.1, ramping on, and
//! no time limit.
//!
//! Users add their own envs at run time with [`register`] (or
//! [`EnvRegistration`]); every function here then finds them after the
//! built-ins, and [`registered`] lists both. [`registry`] stays the
//! built-ins alone, as a `&'static` slice.

use crate::classic::{Acrobot, CartPole, MountainCar, MountainCarContinuous, Pendulum};
use crate::dyna_maze::DynaMaze;
use crate::env::Env;
use crate::error::EnvError;
use crate::four_rooms::FourRooms;
use crate::grid_world::GridWorld;
use crate::minatar::registered as minatar;
use crate::pick_each::PickEach;
use crate::stochastic_mdp::StochasticMdp;
use crate::wrappers::TimeLimit;

mod user;

pub use user::{register, EnvRegistration};

/// One registered env.
#[derive(Debug, Clone, Copy)]
pub struct EnvSpec {
    /// The Gymnasium id, e.g. `CartPole-v1`.
    pub id: &'static str,
    /// One line saying what the env is.
    pub description: &'static str,
    /// The time limit [`make`] applies, if any.
    pub max_episode_steps: Option<usize>,
    /// The return at which Gymnasium considers the task solved, if it names one.
    pub reward_threshold: Option<f64>,
    constructor: fn() -> Box<dyn Env>,
}

fn boxed<E: Env + Default + 'static>() -> Box<dyn Env> {
    Box::new(E::default())
}

/// The built-in multi-agent env `id` in its joint view ([`JointEnv`]):
/// multi-agent envs are registered here too, so that the vector env,
/// evaluation and the command line take them as any other env.
fn joint(id: &str) -> Box<dyn Env> {
    let env = crate::multi_agent::make_parallel(id)
        .and_then(crate::multi_agent::JointEnv::new)
        .expect("the built-in multi-agent envs have valid defaults");
    Box::new(env)
}

fn frozen_lake() -> Box<dyn Env> {
    Box::new(
        crate::toy_text::ToyText::frozen_lake(&crate::toy_text::FROZEN_LAKE_4X4, true, 1.0 / 3.0)
            .expect("Gymnasium's 4x4 map is valid"),
    )
}

fn frozen_lake_8x8() -> Box<dyn Env> {
    Box::new(
        crate::toy_text::ToyText::frozen_lake(&crate::toy_text::FROZEN_LAKE_8X8, true, 1.0 / 3.0)
            .expect("Gymnasium's 8x8 map is valid"),
    )
}

fn taxi() -> Box<dyn Env> {
    Box::new(crate::toy_text::ToyText::taxi(false, 0.8).expect("the dry taxi is valid"))
}

fn cliff_walking() -> Box<dyn Env> {
    Box::new(crate::toy_text::ToyText::cliff_walking(false))
}

fn cliff_walking_slippery() -> Box<dyn Env> {
    Box::new(crate::toy_text::ToyText::cliff_walking(true))
}

static REGISTRY: &[EnvSpec] = &[
    EnvSpec {
        id: "CartPole-v1",
        description: "balance a pole on a cart pushed left or right (2 actions, 4-d obs)",
        max_episode_steps: Some(500),
        reward_threshold: Some(475.0),
        constructor: boxed::<CartPole>,
    },
    EnvSpec {
        id: "Pendulum-v1",
        description: "swing a pendulum up and hold it with a torque in [-2, 2] (1-d action, 3-d obs)",
        max_episode_steps: Some(200),
        reward_threshold: None,
        constructor: boxed::<Pendulum>,
    },
    EnvSpec {
        id: "MountainCar-v0",
        description: "rock an underpowered car up a hill (3 actions, 2-d obs)",
        max_episode_steps: Some(200),
        reward_threshold: Some(-110.0),
        constructor: boxed::<MountainCar>,
    },
    EnvSpec {
        id: "MountainCarContinuous-v0",
        description: "mountain car with a continuous push in [-1, 1] (1-d action, 2-d obs)",
        max_episode_steps: Some(999),
        reward_threshold: Some(90.0),
        constructor: boxed::<MountainCarContinuous>,
    },
    EnvSpec {
        id: "Acrobot-v1",
        description: "swing a two-link arm's tip above a bar with torque on the elbow (3 actions, 6-d obs)",
        max_episode_steps: Some(500),
        reward_threshold: Some(-100.0),
        constructor: boxed::<Acrobot>,
    },
    EnvSpec {
        id: "GridWorld-5x5",
        description: "walk from the top-left to the bottom-right corner of a 5x5 grid (4 actions, one-hot obs)",
        max_episode_steps: Some(100),
        reward_threshold: None,
        constructor: boxed::<GridWorld>,
    },
    EnvSpec {
        id: "FrozenLake-v1",
        description: "cross a slippery 4x4 frozen lake from S to G past the holes (Gymnasium's toy text; 4 actions, Discrete(16) obs)",
        max_episode_steps: Some(100),
        reward_threshold: Some(0.70),
        constructor: frozen_lake,
    },
    EnvSpec {
        id: "FrozenLake8x8-v1",
        description: "the 8x8 frozen lake (Gymnasium's toy text; 4 actions, Discrete(64) obs)",
        max_episode_steps: Some(200),
        reward_threshold: Some(0.85),
        constructor: frozen_lake_8x8,
    },
    EnvSpec {
        id: "CliffWalking-v1",
        description: "walk along a cliff from the bottom left to the bottom right, -1 a step, -100 and back to the start off the cliff (Sutton & Barto 6.6; 4 actions, Discrete(48) obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: cliff_walking,
    },
    EnvSpec {
        id: "CliffWalkingSlippery-v1",
        description: "CliffWalking where each move may slip to either side, 1/3 each (4 actions, Discrete(48) obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: cliff_walking_slippery,
    },
    EnvSpec {
        id: "Taxi-v4",
        description: "pick a passenger up at one of four stands and drop them at another (Dietterich 2000; 6 actions, Discrete(500) obs)",
        max_episode_steps: Some(200),
        reward_threshold: Some(8.0),
        constructor: taxi,
    },
    EnvSpec {
        id: "PickEach-v0",
        description: "pick each of 6 cells once: +1 a fresh cell, -1 and the end for a repeat; the action mask says which are free (6 actions, 6 flags)",
        max_episode_steps: Some(50),
        reward_threshold: Some(6.0),
        constructor: boxed::<PickEach>,
    },
    EnvSpec {
        id: "DynaMaze-v0",
        description: "Sutton & Barto's Dyna maze (Figure 8.2): a 6x9 grid with walls, 0 per step and 1 at the goal (4 actions, one-hot obs)",
        max_episode_steps: Some(crate::dyna_maze::MAX_EPISODE_STEPS),
        reward_threshold: None,
        constructor: boxed::<DynaMaze>,
    },
    EnvSpec {
        id: "StochasticMDP-v0",
        description: "Kulkarni et al.'s six-state chain: reach s6, then s1, for 1 (else 0.01); the visit is not observed (2 actions, one-hot obs)",
        max_episode_steps: Some(crate::stochastic_mdp::MAX_EPISODE_STEPS),
        reward_threshold: None,
        constructor: boxed::<StochasticMdp>,
    },
    EnvSpec {
        id: "FourRooms-v0",
        description: "Sutton et al.'s four rooms: walk to the east hallway, moves slip with probability 1/3 (4 actions, one-hot obs; keyword goal)",
        max_episode_steps: Some(crate::four_rooms::MAX_EPISODE_STEPS),
        reward_threshold: None,
        constructor: boxed::<FourRooms>,
    },
    #[cfg(feature = "box2d")]
    EnvSpec {
        id: "LunarLander-v3",
        description: "land a Box2D lander between the flags with a main and two side engines (4 actions, 8-d obs)",
        max_episode_steps: Some(1000),
        reward_threshold: Some(200.0),
        constructor: boxed::<crate::box2d::LunarLander>,
    },
    #[cfg(feature = "box2d")]
    EnvSpec {
        id: "LunarLanderContinuous-v3",
        description: "LunarLander with continuous throttles [main, lateral] in [-1, 1] (2-d action, 8-d obs)",
        max_episode_steps: Some(1000),
        reward_threshold: Some(200.0),
        constructor: || Box::new(crate::box2d::LunarLander::continuous()),
    },
    EnvSpec {
        id: "MPE/simple_spread-v3",
        description: "MPE: 3 agents cover 3 landmarks without colliding (joint view: 5 actions each, 3 x 75 obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: || joint("MPE/simple_spread-v3"),
    },
    EnvSpec {
        id: "MPE/simple_spread_continuous-v3",
        description: "MPE simple_spread with continuous actions (joint view: 5-d action each in [0, 1])",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: || joint("MPE/simple_spread_continuous-v3"),
    },
    EnvSpec {
        id: "MPE/simple_tag-v3",
        description: "MPE predator-prey: 3 slower adversaries chase 1 faster agent around 2 obstacles (joint view: 5 actions each, 4 x 82 obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: || joint("MPE/simple_tag-v3"),
    },
    EnvSpec {
        id: "MPE/simple_tag_continuous-v3",
        description: "MPE simple_tag with continuous actions (joint view: 5-d action each in [0, 1])",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: || joint("MPE/simple_tag_continuous-v3"),
    },
    EnvSpec {
        id: "MinAtar/Asterix-v1",
        description: "MinAtar: dodge enemies and collect gold crossing the screen (5 actions, [4, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<0, false>,
    },
    EnvSpec {
        id: "MinAtar/Asterix-v0",
        description: "MinAtar: dodge enemies and collect gold crossing the screen (all 6 actions, [4, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<0, true>,
    },
    EnvSpec {
        id: "MinAtar/Breakout-v1",
        description: "MinAtar: bounce a ball off a paddle into rows of bricks (3 actions, [4, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<1, false>,
    },
    EnvSpec {
        id: "MinAtar/Breakout-v0",
        description: "MinAtar: bounce a ball off a paddle into rows of bricks (all 6 actions, [4, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<1, true>,
    },
    EnvSpec {
        id: "MinAtar/Freeway-v1",
        description: "MinAtar: walk a chicken across eight lanes of traffic (3 actions, [7, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<2, false>,
    },
    EnvSpec {
        id: "MinAtar/Freeway-v0",
        description: "MinAtar: walk a chicken across eight lanes of traffic (all 6 actions, [7, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<2, true>,
    },
    EnvSpec {
        id: "MinAtar/Seaquest-v1",
        description: "MinAtar: shoot enemies, rescue divers and surface for oxygen in a submarine (6 actions, [10, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<3, false>,
    },
    EnvSpec {
        id: "MinAtar/Seaquest-v0",
        description: "MinAtar: shoot enemies, rescue divers and surface for oxygen in a submarine (all 6 actions, [10, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<3, true>,
    },
    EnvSpec {
        id: "MinAtar/SpaceInvaders-v1",
        description: "MinAtar: shoot a descending block of aliens (4 actions, [6, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<4, false>,
    },
    EnvSpec {
        id: "MinAtar/SpaceInvaders-v0",
        description: "MinAtar: shoot a descending block of aliens (all 6 actions, [6, 10, 10] obs)",
        max_episode_steps: None,
        reward_threshold: None,
        constructor: minatar::<4, true>,
    },
];

/// Every built-in env, in a fixed order (envs added with [`register`] are
/// listed by [`registered`]).
pub fn registry() -> &'static [EnvSpec] {
    REGISTRY
}

/// The listing of one env, built in or registered at run time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvInfo {
    /// The id [`make`] takes.
    pub id: &'static str,
    /// One line saying what the env is.
    pub description: &'static str,
    /// The time limit [`make`] applies, if any.
    pub max_episode_steps: Option<usize>,
    /// The return at which the task counts as solved, if one is named.
    pub reward_threshold: Option<f64>,
    /// Whether the env is one of [`registry`]'s rather than added with
    /// [`register`].
    pub builtin: bool,
}

impl From<&EnvSpec> for EnvInfo {
    fn from(spec: &EnvSpec) -> EnvInfo {
        EnvInfo {
            id: spec.id,
            description: spec.description,
            max_episode_steps: spec.max_episode_steps,
            reward_threshold: spec.reward_threshold,
            builtin: true,
        }
    }
}

/// Every env [`make`] knows: the built-ins in [`registry`]'s order, then the
/// envs added with [`register`] in the order they were added.
pub fn registered() -> Vec<EnvInfo> {
    let mut infos: Vec<EnvInfo> = REGISTRY.iter().map(EnvInfo::from).collect();
    user::with_table(|specs| infos.extend(specs.iter().map(|spec| spec.info)));
    infos
}

/// The listing of the env `id`, built in or registered; an unknown id is
/// [`make`]'s [`EnvError::UnknownEnv`].
pub fn env_info(id: &str) -> Result<EnvInfo, EnvError> {
    match find(id)? {
        Found::Builtin(spec) => Ok(EnvInfo::from(spec)),
        Found::User(info, _) => Ok(info),
    }
}

/// Where an id was found.
enum Found {
    Builtin(&'static EnvSpec),
    User(EnvInfo, std::sync::Arc<user::Factory>),
}

impl Found {
    fn max_episode_steps(&self) -> Option<usize> {
        match self {
            Found::Builtin(spec) => spec.max_episode_steps,
            Found::User(info, _) => info.max_episode_steps,
        }
    }

    fn build(&self) -> Box<dyn Env> {
        match self {
            Found::Builtin(spec) => (spec.constructor)(),
            Found::User(_, factory) => factory(),
        }
    }
}

fn find(id: &str) -> Result<Found, EnvError> {
    if let Some(spec) = REGISTRY.iter().find(|spec| spec.id == id) {
        return Ok(Found::Builtin(spec));
    }
    if let Some((info, factory)) = user::find(id) {
        return Ok(Found::User(info, factory));
    }
    Err(EnvError::UnknownEnv {
        id: id.to_string(),
        known: registered().iter().map(|info| info.id).collect(),
    })
}

fn with_time_limit(max_episode_steps: Option<usize>, env: Box<dyn Env>) -> Box<dyn Env> {
    match max_episode_steps {
        Some(limit) => Box::new(TimeLimit::new(env, limit)),
        None => env,
    }
}

/// The env registered as `id`, with its time limit (`gymnasium.make(id)`).
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    let found = find(id)?;
    Ok(with_time_limit(found.max_episode_steps(), found.build()))
}

/// The env registered as `id` built with Gymnasium keyword arguments given
/// as text, with its time limit: `make_with("LunarLander-v3",
/// &[("continuous", "true")])` is `gymnasium.make("LunarLander-v3",
/// continuous=True)`. No options is [`make`]; an env that takes none, an
/// unknown key or a bad value is an [`EnvError::InvalidConfig`].
pub fn make_with(id: &str, options: &[(&str, &str)]) -> Result<Box<dyn Env>, EnvError> {
    let found = find(id)?;
    if options.is_empty() {
        return Ok(with_time_limit(found.max_episode_steps(), found.build()));
    }
    Ok(with_time_limit(
        found.max_episode_steps(),
        configured(id, options)?,
    ))
}

/// A boolean keyword argument given as text (`true`/`false` in any case,
/// or `1`/`0`, as `gymnasium.make`'s booleans reach drl from the command
/// line and from Python); None for anything else.
pub(crate) fn option_bool(value: &str) -> Option<bool> {
    match value.to_ascii_lowercase().as_str() {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    }
}

/// The bare env `id` with keyword arguments, for the envs that take any.
fn configured(id: &str, options: &[(&str, &str)]) -> Result<Box<dyn Env>, EnvError> {
    use crate::toy_text::{ToyText, FROZEN_LAKE_4X4, FROZEN_LAKE_8X8};
    match id {
        "FourRooms-v0" => return Ok(Box::new(FourRooms::with_options(options)?)),
        "FrozenLake-v1" => {
            return Ok(Box::new(ToyText::frozen_lake_with(
                &FROZEN_LAKE_4X4,
                options,
            )?))
        }
        "FrozenLake8x8-v1" => {
            return Ok(Box::new(ToyText::frozen_lake_with(
                &FROZEN_LAKE_8X8,
                options,
            )?))
        }
        "CliffWalking-v1" => return Ok(Box::new(ToyText::cliff_walking_with(false, options)?)),
        "Taxi-v4" => return Ok(Box::new(ToyText::taxi_with(options)?)),
        "CliffWalkingSlippery-v1" => {
            return Ok(Box::new(ToyText::cliff_walking_with(true, options)?))
        }
        _ => {}
    }
    #[cfg(feature = "box2d")]
    {
        use crate::box2d::{LunarLander, LunarLanderConfig};
        let lander = |base: LunarLanderConfig| -> Result<Box<dyn Env>, EnvError> {
            Ok(Box::new(LunarLander::with_config(
                base.with_options(options)?,
            )?))
        };
        match id {
            "LunarLander-v3" => return lander(LunarLanderConfig::default()),
            "LunarLanderContinuous-v3" => return lander(LunarLanderConfig::continuous()),
            _ => {}
        }
    }
    Err(EnvError::InvalidConfig(format!(
        "{id} takes no options (got {})",
        options
            .iter()
            .map(|(key, value)| format!("{key}={value}"))
            .collect::<Vec<_>>()
            .join(", ")
    )))
}

/// The env registered as `id`, without a time limit (`gymnasium.make(id).unwrapped`).
pub fn make_unwrapped(id: &str) -> Result<Box<dyn Env>, EnvError> {
    Ok(find(id)?.build())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_registered_id_makes_an_env() {
        for spec in registry() {
            let mut env = make(spec.id).unwrap();
            let mut obs = vec![0.0; env.obs_dim()];
            env.reset(Some(0), &mut obs).unwrap();
        }
    }

    #[test]
    fn options_for_an_env_without_any_are_an_error() {
        assert!(make_with("CartPole-v1", &[]).is_ok());
        let message = make_with("CartPole-v1", &[("length", "2")])
            .err()
            .unwrap()
            .to_string();
        assert!(
            message.contains("CartPole-v1 takes no options"),
            "{message}"
        );
    }

    #[test]
    fn unknown_id_names_itself_and_the_known_ids() {
        let message = make("CartPole-v0").err().unwrap().to_string();
        assert!(message.contains("\"CartPole-v0\""), "{message}");
        assert!(message.contains("Acrobot-v1"), "{message}");
    }
}
