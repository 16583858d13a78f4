//! The multi-agent contract, as PettingZoo's Parallel API.
//!
//! A [`ParallelEnv`] has a fixed list of possible agents (`agent_0`,
//! `agent_1`, …, [`ParallelEnv::possible_agents`]), each with its own
//! observation and action [`Space`]. All live agents act at once: `step`
//! takes one action per live agent, applies them together and returns each
//! acting agent's reward, termination and truncation, as
//! `parallel_env.step(actions)` does. Agents that are done leave the
//! live list ([`ParallelEnv::agents`], PettingZoo's `env.agents`); once it
//! is empty the episode is over and only `reset` continues.
//! [`ParallelEnv::state`] is PettingZoo's `state()`, the global state a
//! centralised critic sees.
//!
//! **Layout, allocation-free.** Everything per agent is indexed by the
//! agent's position in `possible_agents`:
//!
//! * Observations go into one caller's flat `&mut [f32]` holding every
//!   possible agent's observation in agent order
//!   ([`ParallelEnv::obs_range`] gives agent `i`'s slice, length
//!   [`ParallelEnv::total_obs_dim`]). When all agents have the same space
//!   this is a row-major `[N, obs_dim]` batch, ready as a shared policy's
//!   input without a copy; agents with different spaces still fit. A flat
//!   buffer rather than `&mut [Vec<f32>]` keeps one allocation for the
//!   whole batch and the same shape as [`VecEnv`](crate::VecEnv)'s buffer.
//! * Actions are `&[Option<Action>]`, one slot per possible agent: `Some`
//!   for every live agent, `None` for an agent that has left (PettingZoo's
//!   dict keyed by live agents, without a map). A `None` for a live agent
//!   ([`EnvError::MissingAgentAction`]) or a `Some` for a gone one
//!   ([`EnvError::UnexpectedAgentAction`]) is refused.
//! * Rewards and flags go into a caller's [`AgentSteps`], made once with
//!   [`AgentSteps::new`]; its `acted` entries say which agents acted in
//!   the step (PettingZoo returns dict entries only for them). The entries
//!   of the other agents are zero/false and their observation rows zeros.
//!
//! Every refused call leaves the env exactly as it was: the whole input is
//! checked before anything changes.
//!
//! ```
//! use drl_envs::{make_parallel, Action, AgentSteps, ParallelEnv};
//!
//! let mut env = make_parallel("MPE/simple_spread-v3").unwrap();
//! let mut obs = vec![0.0f32; env.total_obs_dim()]; // [3, 18] row-major
//! let mut out = AgentSteps::new(env.num_agents());
//! env.reset(Some(0), &mut obs).unwrap();
//! let joint = vec![Some(Action::Discrete(4)); env.num_agents()];
//! let mut steps = 0;
//! while !env.is_over() {
//!     env.step(&joint, &mut obs, &mut out).unwrap();
//!     steps += 1;
//! }
//! assert_eq!(steps, 25);
//! assert!(out.truncations.iter().all(|t| *t));
//! let mut state = vec![0.0f32; env.state_space().flat_dim()];
//! env.state(&mut state).unwrap(); // every agent's observation, concatenated
//! assert_eq!(state, obs);
//! ```

use std::ops::Range;

mod joint;

pub use joint::{AgentLayout, JointEnv};

use crate::env::Action;
use crate::error::EnvError;
use crate::space::Space;

/// The per-agent results of one multi-agent step, indexed by the agent's
/// position in `possible_agents`. Made once and reused, so stepping
/// allocates nothing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AgentSteps {
    /// Each agent's reward for this step (0 for agents that did not act).
    pub rewards: Vec<f64>,
    /// Each agent reached a terminal state.
    pub terminations: Vec<bool>,
    /// Each agent's episode was cut short (a time limit).
    pub truncations: Vec<bool>,
    /// Which agents acted in this step (were live when it began).
    pub acted: Vec<bool>,
}

impl AgentSteps {
    /// Buffers for `num_agents` possible agents.
    pub fn new(num_agents: usize) -> AgentSteps {
        AgentSteps {
            rewards: vec![0.0; num_agents],
            terminations: vec![false; num_agents],
            truncations: vec![false; num_agents],
            acted: vec![false; num_agents],
        }
    }

    /// Whether agent `i` acted and is now done (terminated or truncated).
    pub fn done(&self, i: usize) -> bool {
        self.terminations[i] || self.truncations[i]
    }

    /// Checks that the buffers are sized for `num_agents` agents.
    pub fn check_len(&self, num_agents: usize) -> Result<(), EnvError> {
        for (what, got) in [
            ("rewards", self.rewards.len()),
            ("terminations", self.terminations.len()),
            ("truncations", self.truncations.len()),
            ("acted", self.acted.len()),
        ] {
            if got != num_agents {
                return Err(EnvError::WrongLength {
                    what,
                    expected: num_agents,
                    got,
                });
            }
        }
        Ok(())
    }

    /// Clears every entry (no agent acted).
    pub fn clear(&mut self) {
        self.rewards.fill(0.0);
        self.terminations.fill(false);
        self.truncations.fill(false);
        self.acted.fill(false);
    }
}

/// A multi-agent environment with PettingZoo's Parallel API semantics.
pub trait ParallelEnv: Send {
    /// Every agent's name, in the fixed agent order (`possible_agents`).
    fn possible_agents(&self) -> &[String];

    /// The indices (into `possible_agents`) of the live agents, in order
    /// (PettingZoo's `env.agents`; empty before the first reset and after
    /// the episode is over).
    fn agents(&self) -> &[usize];

    /// Agent `agent`'s observation space.
    fn observation_space(&self, agent: usize) -> &Space;

    /// Agent `agent`'s action space.
    fn action_space(&self, agent: usize) -> &Space;

    /// The space of [`state`](ParallelEnv::state).
    fn state_space(&self) -> &Space;

    /// Starts an episode: every possible agent becomes live, and their
    /// observations are written into `obs` (length
    /// [`total_obs_dim`](ParallelEnv::total_obs_dim)). `Some(seed)` reseeds
    /// the env's generator as `reset(seed=seed)` does; `None` continues it.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError>;

    /// Applies one action per live agent at once, writes the acting
    /// agents' next observations into `obs` and their rewards and flags
    /// into `out`; agents that are done then leave [`agents`](ParallelEnv::agents).
    fn step(
        &mut self,
        actions: &[Option<Action<'_>>],
        obs: &mut [f32],
        out: &mut AgentSteps,
    ) -> Result<(), EnvError>;

    /// Writes every possible agent's observation of the current state into
    /// `obs` (as the last `reset`/`step` returned them).
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError>;

    /// Writes the global state (PettingZoo's `state()`) into `state`, of
    /// length `state_space().flat_dim()`.
    fn state(&self, state: &mut [f32]) -> Result<(), EnvError>;

    /// What a picture of the current state shows, into `out` (cleared
    /// first): every body on the plane with its size and kind, for envs
    /// that can be drawn (none by default).
    fn entities(&self, out: &mut Vec<Entity>) {
        out.clear();
    }

    /// Everything that determines the env's future as opaque bytes, as
    /// [`Env::snapshot`](crate::Env::snapshot) (None by default: cannot be
    /// snapshot).
    fn snapshot(&self) -> Option<Vec<u8>> {
        None
    }

    /// Restores a [`snapshot`](ParallelEnv::snapshot) of an env made the
    /// same way, as [`Env::restore`](crate::Env::restore): bad bytes are an
    /// [`EnvError::BadSnapshot`] and change nothing.
    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let _ = snapshot;
        Err(EnvError::StateUnsupported)
    }

    /// The number of possible agents.
    fn num_agents(&self) -> usize {
        self.possible_agents().len()
    }

    /// The sum of every possible agent's observation length.
    fn total_obs_dim(&self) -> usize {
        (0..self.num_agents())
            .map(|i| self.observation_space(i).flat_dim())
            .sum()
    }

    /// Where agent `agent`'s observation lies in the flat `obs` buffer.
    fn obs_range(&self, agent: usize) -> Range<usize> {
        let start: usize = (0..agent)
            .map(|i| self.observation_space(i).flat_dim())
            .sum();
        start..start + self.observation_space(agent).flat_dim()
    }

    /// The index of the agent called `name`, if there is one.
    fn agent_index(&self, name: &str) -> Option<usize> {
        self.possible_agents().iter().position(|a| a == name)
    }

    /// Whether every agent is done (no live agent left).
    fn is_over(&self) -> bool {
        self.agents().is_empty()
    }
}

impl<E: ParallelEnv + ?Sized> ParallelEnv for Box<E> {
    fn possible_agents(&self) -> &[String] {
        (**self).possible_agents()
    }
    fn agents(&self) -> &[usize] {
        (**self).agents()
    }
    fn observation_space(&self, agent: usize) -> &Space {
        (**self).observation_space(agent)
    }
    fn action_space(&self, agent: usize) -> &Space {
        (**self).action_space(agent)
    }
    fn state_space(&self) -> &Space {
        (**self).state_space()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        (**self).reset(seed, obs)
    }
    fn step(
        &mut self,
        actions: &[Option<Action<'_>>],
        obs: &mut [f32],
        out: &mut AgentSteps,
    ) -> Result<(), EnvError> {
        (**self).step(actions, obs, out)
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        (**self).observe(obs)
    }
    fn state(&self, state: &mut [f32]) -> Result<(), EnvError> {
        (**self).state(state)
    }
    fn entities(&self, out: &mut Vec<Entity>) {
        (**self).entities(out)
    }
    fn snapshot(&self) -> Option<Vec<u8>> {
        (**self).snapshot()
    }
    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        (**self).restore(snapshot)
    }
}

/// What a body on a multi-agent env's plane is, for pictures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// A cooperating (or "good") agent.
    Agent,
    /// An adversary (a predator in `simple_tag`).
    Adversary,
    /// A landmark agents navigate to (not colliding).
    Landmark,
    /// An obstacle that blocks agents.
    Obstacle,
}

impl EntityKind {
    /// A number for the kind, as [`Entity::encode`] writes it.
    pub fn code(self) -> f64 {
        match self {
            EntityKind::Agent => 0.0,
            EntityKind::Adversary => 1.0,
            EntityKind::Landmark => 2.0,
            EntityKind::Obstacle => 3.0,
        }
    }

    /// The kind of a [`code`](EntityKind::code), if it is one.
    pub fn from_code(code: f64) -> Option<EntityKind> {
        Some(match code as i64 {
            0 => EntityKind::Agent,
            1 => EntityKind::Adversary,
            2 => EntityKind::Landmark,
            3 => EntityKind::Obstacle,
            _ => return None,
        })
    }
}

/// One body on a multi-agent env's plane, as [`ParallelEnv::entities`]
/// reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entity {
    /// Its position (x, y).
    pub position: [f64; 2],
    /// Its radius.
    pub size: f64,
    /// What it is.
    pub kind: EntityKind,
}

impl Entity {
    /// The values an entity takes in a flat `f64` state (x, y, size, kind).
    pub const WIDTH: usize = 4;

    /// Appends `[x, y, size, kind code]` to `out`.
    pub fn encode(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(&[
            self.position[0],
            self.position[1],
            self.size,
            self.kind.code(),
        ]);
    }
}

/// Checks a joint action against the live agents and their action spaces
/// (one slot per possible agent, `Some` exactly for the live ones, each
/// action valid for its agent's space), changing nothing. For envs to call
/// before they touch their state.
pub fn check_joint_action<E: ParallelEnv + ?Sized>(
    env: &E,
    actions: &[Option<Action<'_>>],
) -> Result<(), EnvError> {
    let names = env.possible_agents();
    if actions.len() != names.len() {
        return Err(EnvError::WrongLength {
            what: "actions (one slot per possible agent)",
            expected: names.len(),
            got: actions.len(),
        });
    }
    let live = env.agents();
    for (i, action) in actions.iter().enumerate() {
        let is_live = live.contains(&i);
        match (action, is_live) {
            (None, true) => {
                return Err(EnvError::MissingAgentAction {
                    agent: names[i].clone(),
                })
            }
            (Some(_), false) => {
                return Err(EnvError::UnexpectedAgentAction {
                    agent: names[i].clone(),
                })
            }
            (Some(action), true) => {
                env.action_space(i)
                    .check(action)
                    .map_err(|error| EnvError::AgentAction {
                        agent: names[i].clone(),
                        error: Box::new(error),
                    })?
            }
            (None, false) => {}
        }
    }
    Ok(())
}

/// The ids of the built-in multi-agent envs, for [`make_parallel`].
pub fn parallel_registry() -> &'static [&'static str] {
    &[
        "MPE/simple_spread-v3",
        "MPE/simple_spread_continuous-v3",
        "MPE/simple_tag-v3",
        "MPE/simple_tag_continuous-v3",
    ]
}

/// A built-in multi-agent env with PettingZoo's keyword arguments given as
/// text: `make_parallel_with("MPE/simple_spread-v3", &[("N", "4")])` is
/// `simple_spread_v3.parallel_env(N=4)`. simple_spread takes `N`,
/// `local_ratio`, `max_cycles`; simple_tag takes `num_good`,
/// `num_adversaries`, `num_obstacles`, `max_cycles` (`continuous_actions`
/// is the id's). No options is [`make_parallel`]; an unknown key or a bad
/// value is an [`EnvError::InvalidConfig`] naming it.
pub fn make_parallel_with(
    id: &str,
    options: &[(&str, &str)],
) -> Result<Box<dyn ParallelEnv>, EnvError> {
    use crate::mpe::{simple_spread, simple_tag, SimpleSpreadConfig, SimpleTagConfig};
    if options.is_empty() {
        return make_parallel(id);
    }
    fn parse<T: std::str::FromStr>(id: &str, key: &str, value: &str) -> Result<T, EnvError> {
        value.parse().map_err(|_| {
            EnvError::InvalidConfig(format!("{id}: {key}={value:?} is not a valid {key}"))
        })
    }
    let unknown = |key: &str, known: &str| {
        EnvError::InvalidConfig(format!("{id} takes no option {key:?} (it takes {known})"))
    };
    let continuous = id.contains("continuous");
    Ok(match id {
        "MPE/simple_spread-v3" | "MPE/simple_spread_continuous-v3" => {
            let mut config = SimpleSpreadConfig {
                continuous_actions: continuous,
                ..SimpleSpreadConfig::default()
            };
            for &(key, value) in options {
                match key {
                    "N" => config.n = parse(id, key, value)?,
                    "local_ratio" => config.local_ratio = parse(id, key, value)?,
                    "max_cycles" => config.max_cycles = parse(id, key, value)?,
                    _ => return Err(unknown(key, "N, local_ratio, max_cycles")),
                }
            }
            Box::new(simple_spread(config)?)
        }
        "MPE/simple_tag-v3" | "MPE/simple_tag_continuous-v3" => {
            let mut config = SimpleTagConfig {
                continuous_actions: continuous,
                ..SimpleTagConfig::default()
            };
            for &(key, value) in options {
                match key {
                    "num_good" => config.num_good = parse(id, key, value)?,
                    "num_adversaries" => config.num_adversaries = parse(id, key, value)?,
                    "num_obstacles" => config.num_obstacles = parse(id, key, value)?,
                    "max_cycles" => config.max_cycles = parse(id, key, value)?,
                    _ => {
                        return Err(unknown(
                            key,
                            "num_good, num_adversaries, num_obstacles, max_cycles",
                        ))
                    }
                }
            }
            Box::new(simple_tag(config)?)
        }
        _ => return make_parallel(id),
    })
}

/// A built-in multi-agent env by id, with its default settings
/// (`MPE/simple_spread-v3`: 3 agents, discrete actions;
/// `MPE/simple_tag-v3`: 3 adversaries, 1 good agent, 2 obstacles, discrete
/// actions; the `_continuous` ids: the same with continuous actions).
pub fn make_parallel(id: &str) -> Result<Box<dyn ParallelEnv>, EnvError> {
    use crate::mpe::{simple_spread, simple_tag, SimpleSpreadConfig, SimpleTagConfig};
    Ok(match id {
        "MPE/simple_spread-v3" | "MPE/simple_spread_continuous-v3" => {
            Box::new(simple_spread(SimpleSpreadConfig {
                continuous_actions: id.contains("continuous"),
                ..SimpleSpreadConfig::default()
            })?)
        }
        "MPE/simple_tag-v3" | "MPE/simple_tag_continuous-v3" => {
            Box::new(simple_tag(SimpleTagConfig {
                continuous_actions: id.contains("continuous"),
                ..SimpleTagConfig::default()
            })?)
        }
        _ => {
            return Err(EnvError::UnknownEnv {
                id: id.to_string(),
                known: parallel_registry().to_vec(),
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpe::{simple_spread, SimpleSpreadConfig};

    #[test]
    fn pettingzoo_keyword_arguments_configure_the_mpe_envs() {
        let four = make_parallel_with("MPE/simple_spread-v3", &[("N", "4")]).unwrap();
        assert_eq!(four.num_agents(), 4);
        let tag = make_parallel_with(
            "MPE/simple_tag-v3",
            &[("num_good", "2"), ("num_adversaries", "2")],
        )
        .unwrap();
        assert_eq!(tag.num_agents(), 4);
        let err = make_parallel_with("MPE/simple_spread-v3", &[("n", "4")])
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("\"n\"") && err.contains("N, local_ratio"),
            "{err}"
        );
        assert!(make_parallel_with("MPE/simple_spread-v3", &[("N", "four")]).is_err());
    }

    #[test]
    fn joint_actions_need_exactly_the_live_agents() {
        let mut env = simple_spread(SimpleSpreadConfig::default()).unwrap();
        let ok = [Some(Action::Discrete(0)); 3];
        // Before a reset no agent is live: any action is unexpected.
        assert_eq!(
            check_joint_action(&env, &ok),
            Err(EnvError::UnexpectedAgentAction {
                agent: "agent_0".into()
            })
        );
        assert_eq!(check_joint_action(&env, &[None, None, None]), Ok(()));
        let mut obs = vec![0.0; env.total_obs_dim()];
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(check_joint_action(&env, &ok), Ok(()));
        assert!(matches!(
            check_joint_action(&env, &ok[..1]),
            Err(EnvError::WrongLength {
                expected: 3,
                got: 1,
                ..
            })
        ));
        assert_eq!(
            check_joint_action(&env, &[ok[0], ok[1], None]),
            Err(EnvError::MissingAgentAction {
                agent: "agent_2".into()
            })
        );
    }

    #[test]
    fn agent_steps_check_their_length() {
        let mut steps = AgentSteps::new(2);
        assert_eq!(steps.check_len(2), Ok(()));
        assert!(steps.check_len(3).is_err());
        steps.truncations[1] = true;
        assert!(steps.done(1) && !steps.done(0));
        steps.clear();
        assert!(!steps.done(1));
    }

    #[test]
    fn unknown_parallel_ids_are_refused() {
        assert!(matches!(
            make_parallel("simple_spread"),
            Err(EnvError::UnknownEnv { .. })
        ));
        assert!(make_parallel(parallel_registry()[0]).is_ok());
    }
}
