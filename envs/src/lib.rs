//! drl-envs: Gymnasium-faithful environments, wrappers and vectorised
//! stepping, in plain Rust.
//!
//! * [`Env`]: Gymnasium's contract — `reset(seed)` and `step(action)` over a
//!   caller's `&mut [f32]` observation buffer, returning a [`Step`] with
//!   `reward`, `terminated` and `truncated`.
//! * [`make`]: envs by Gymnasium id (`CartPole-v1`, `Pendulum-v1`,
//!   `MountainCar-v0`, `MountainCarContinuous-v0`, `Acrobot-v1`,
//!   `GridWorld-5x5`, `DynaMaze-v0`, `StochasticMDP-v0`, `FourRooms-v0`), with the
//!   registered time limit; [`registry`] lists them.
//! * [`register`]: add an env of your own under an id at run time;
//!   [`make`], [`VecEnv::make`] and [`registered`] (built-ins and yours)
//!   then find it.
//! * `box2d` (cargo feature `box2d`): `LunarLander-v3` and
//!   `LunarLanderContinuous-v3` on the `box2d-rs` physics engine.
//! * [`classic`]: exact ports of Gymnasium's classic-control envs, seeded
//!   with numpy's `SeedSequence`/`PCG64` ([`rng`]) so a seed gives the same
//!   start as in Gymnasium.
//! * [`minatar`]: the five MinAtar games (`MinAtar/Breakout-v1`, …), ports
//!   of the `minatar` package with its `RandomState` generator, observing
//!   `[C, 10, 10]` grids.
//! * [`multi_agent`]: PettingZoo's Parallel API as [`ParallelEnv`] (all
//!   live agents act at once, agents leave when done, a global `state()`),
//!   and [`JointEnv`], which shows one as a single [`Env`] (a row per
//!   agent, every agent's action, the team-mean reward and each agent's)
//!   so that [`VecEnv`], the registry and the agents take it; [`mpe`]:
//!   `simple_spread_v3` and `simple_tag_v3` from mpe2, bit for bit
//!   ([`make_parallel`]`("MPE/simple_tag-v3")`; `make("MPE/simple_tag-v3")`
//!   is the joint view).
//! * [`grid_world`]: a small grid world with its transition model and value
//!   iteration.
//! * [`dyna_maze`]: Sutton & Barto's Dyna maze (`DynaMaze-v0`, Figure 8.2),
//!   the test bed of Dyna-Q's planning.
//! * For hierarchical RL, two envs whose optimum is known exactly:
//!   [`stochastic_mdp`], Kulkarni et al. 2016's six-state chain
//!   (`StochasticMDP-v0`, optimal return 0.208), and [`four_rooms`], Sutton,
//!   Precup & Singh 1999's four rooms (`FourRooms-v0`) with the geometry
//!   that hallway options need.
//! * [`task`]: the reward and termination rules of Pendulum, CartPole and
//!   MountainCarContinuous as functions of observations, for planners.
//! * [`VecEnv`]: N copies stepped together with same-step auto-reset.
//! * Exact resume: [`Env::snapshot`]/[`Env::restore`] and
//!   [`VecEnv::snapshot`]/[`VecEnv::restore`] save and restore the whole
//!   state of an env (generator included) as bytes, for checkpoints that
//!   continue bit for bit.
//! * [`wrappers`]: TimeLimit, RecordEpisodeStatistics, NormalizeObservation,
//!   NormalizeReward, FrameStack, ClipAction, RescaleAction; and
//!   [`VecNormalize`], SB3's observation and reward normalisation for a
//!   whole `VecEnv` batch with shared statistics.
//!
//! ```
//! use drl_envs::{make, Action};
//!
//! let mut env = make("CartPole-v1").unwrap();
//! let mut obs = vec![0.0f32; env.obs_dim()];
//! env.reset(Some(0), &mut obs).unwrap();
//! let step = env.step(Action::Discrete(1), &mut obs).unwrap();
//! assert_eq!(step.reward, 1.0);
//! ```

#![warn(missing_docs)]

#[cfg(feature = "box2d")]
pub mod box2d;
pub mod classic;
pub mod dyna_maze;
mod env;
mod error;
pub mod four_rooms;
pub mod grid_world;
pub mod minatar;
pub mod mpe;
pub mod multi_agent;
mod numerics;
pub mod pick_each;
mod registry;
pub mod rng;
pub mod snapshot;
mod space;
pub mod stochastic_mdp;
pub mod task;
pub mod toy_text;
pub mod vec_env;
pub mod wrappers;

pub use dyna_maze::DynaMaze;
pub use env::{Action, Env, StateDtype, Step};
pub use error::EnvError;
pub use four_rooms::FourRooms;
pub use grid_world::GridWorld;
pub use minatar::{Game, MinAtar, MinAtarConfig};
pub use mpe::{
    simple_spread, simple_tag, SimpleSpread, SimpleSpreadConfig, SimpleTag, SimpleTagConfig,
};
pub use multi_agent::{
    make_parallel, make_parallel_with, parallel_registry, AgentSteps, Entity, EntityKind, JointEnv,
    ParallelEnv,
};
pub use pick_each::PickEach;
pub use registry::{
    env_info, make, make_unwrapped, make_with, register, registered, registry, EnvInfo,
    EnvRegistration, EnvSpec,
};
pub use space::Space;
pub use stochastic_mdp::StochasticMdp;
pub use toy_text::ToyText;
pub use vec_env::{EpisodeStats, VecAction, VecEnv};
pub use wrappers::{NormalizeSettings, VecNormalize, VecNormalizeState};
