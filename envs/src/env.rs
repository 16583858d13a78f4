//! The environment contract, as Gymnasium's `Env`.
//!
//! `reset(seed)` starts an episode and writes the first observation;
//! `step(action)` advances one step, writes the next observation and returns
//! the reward and the two end flags. As in Gymnasium ≥ 0.26, `terminated`
//! means the MDP reached a terminal state (no bootstrapping past it) and
//! `truncated` means the episode was cut short from outside, usually by a
//! time limit (bootstrapping is still correct). Observations go into a
//! caller's `&mut [f32]` of `observation_space().flat_dim()` values, so
//! stepping allocates nothing.
//!
//! Seeding follows `gymnasium.Env.reset`: `reset(Some(seed))` replaces the
//! env's generator by `PCG64(SeedSequence(seed))`; `reset(None)` keeps
//! drawing from the generator it has (and seeds one from system entropy if
//! it never had one).
//!
//! Exact resume: [`Env::snapshot`] gives opaque bytes holding everything
//! that decides an env's future (physical state, generator state, step
//! counters, whether it was reset, a wrapper's own fields and then its
//! inner env's snapshot), and [`Env::restore`] puts an env made the same
//! way into that state, so a run stopped and resumed steps bit for bit as
//! if never stopped. The bytes start with the env kind and a format
//! version and end with a checksum, so bytes of another env, of another
//! layout or cut short are refused ([`EnvError::BadSnapshot`]) with the
//! env left as it was.

use crate::error::EnvError;
use crate::space::Space;

/// One action, borrowed from the caller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action<'a> {
    /// An index into a [`Space::Discrete`].
    Discrete(usize),
    /// The components of a [`Space::Box`] action.
    Continuous(&'a [f32]),
    /// The components of a [`Space::MultiDiscrete`] action.
    MultiDiscrete(&'a [usize]),
}

impl Action<'_> {
    /// `"discrete"`, `"continuous"` or `"multi-discrete"`, for messages.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Action::Discrete(_) => "discrete",
            Action::Continuous(_) => "continuous",
            Action::MultiDiscrete(_) => "multi-discrete",
        }
    }
}

/// What one step returns besides the observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The reward for this transition.
    pub reward: f64,
    /// The env reached a terminal state of its MDP.
    pub terminated: bool,
    /// The episode was cut short from outside (e.g. a time limit).
    pub truncated: bool,
}

impl Step {
    /// `terminated || truncated`: the episode is over and needs a reset.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// The numeric type in which Gymnasium holds an env's state array.
///
/// It matters for `MountainCarContinuous-v0`, whose state is `float32`
/// after a step and whose next step then computes in `float32` (numpy's
/// NEP 50 rules); the other envs compute in `float64` whatever they hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateDtype {
    /// `np.float64`, what `env.unwrapped.state = np.array(values)` stores.
    F64,
    /// `np.float32`; the values must then be exact `f32` numbers.
    F32,
}

/// An environment: Gymnasium's `reset`/`step` contract over flat `f32`
/// observation buffers.
pub trait Env: Send {
    /// The space of observations (`obs` buffers hold `flat_dim()` values).
    fn observation_space(&self) -> &Space;

    /// The space of actions that `step` accepts.
    fn action_space(&self) -> &Space;

    /// Starts an episode and writes its first observation into `obs`.
    ///
    /// `Some(seed)` reseeds the env's generator as Gymnasium's
    /// `reset(seed=seed)` does; `None` continues the current generator.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError>;

    /// Applies `action`, writes the next observation into `obs`.
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError>;

    /// Writes the observation of the current state (what the last `reset` or
    /// `step` returned, or what a `set_state` implies) into `obs`.
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError>;

    /// The physical state, Gymnasium's `env.unwrapped.state`, as `f64`
    /// (empty for an env without one).
    fn state(&self) -> &[f64] {
        &[]
    }

    /// Overwrites the physical state, as `env.unwrapped.state = values` does
    /// in Gymnasium (held as `dtype`). The env counts as reset afterwards.
    fn set_state(&mut self, state: &[f64], dtype: StateDtype) -> Result<(), EnvError> {
        let _ = (state, dtype);
        Err(EnvError::StateUnsupported)
    }

    /// A text picture of the current state, for envs that have one.
    fn render(&self) -> Option<String> {
        None
    }

    /// Everything that determines the env's future as opaque bytes, for
    /// [`restore`](Env::restore) into an env made the same way; None if
    /// this env cannot be snapshot (the default).
    fn snapshot(&self) -> Option<Vec<u8>> {
        None
    }

    /// Puts the env into the state of `snapshot` (from
    /// [`snapshot`](Env::snapshot) of an env made the same way). Bytes that
    /// are truncated, damaged, of another env kind or format version, or
    /// taken with other settings are an [`EnvError::BadSnapshot`], and the
    /// env is then left unchanged. The default, for envs that cannot be
    /// snapshot, is [`EnvError::StateUnsupported`].
    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let _ = snapshot;
        Err(EnvError::StateUnsupported)
    }

    /// `observation_space().flat_dim()`.
    fn obs_dim(&self) -> usize {
        self.observation_space().flat_dim()
    }

    /// For a multi-agent env seen as one ([`JointEnv`](crate::JointEnv)):
    /// where each agent's row lies in the observation. None for a
    /// single-agent env (the default).
    fn agents(&self) -> Option<&crate::multi_agent::AgentLayout> {
        None
    }

    /// For a multi-agent env seen as one: each agent's reward of the last
    /// step (the step's reward is their mean). Empty for a single-agent
    /// env (the default).
    fn agent_rewards(&self) -> &[f64] {
        &[]
    }

    /// The actions legal in the current state, one flag per action of a
    /// discrete space (sb3-contrib's `action_masks()`), for envs whose
    /// legal moves change; None (the default): every action is legal.
    fn action_mask(&self) -> Option<&[bool]> {
        None
    }
}

impl<E: Env + ?Sized> Env for Box<E> {
    fn observation_space(&self) -> &Space {
        (**self).observation_space()
    }
    fn action_space(&self) -> &Space {
        (**self).action_space()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        (**self).reset(seed, obs)
    }
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        (**self).step(action, obs)
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        (**self).observe(obs)
    }
    fn state(&self) -> &[f64] {
        (**self).state()
    }
    fn set_state(&mut self, state: &[f64], dtype: StateDtype) -> Result<(), EnvError> {
        (**self).set_state(state, dtype)
    }
    fn render(&self) -> Option<String> {
        (**self).render()
    }
    fn snapshot(&self) -> Option<Vec<u8>> {
        (**self).snapshot()
    }
    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        (**self).restore(snapshot)
    }
    fn obs_dim(&self) -> usize {
        (**self).obs_dim()
    }
    fn agents(&self) -> Option<&crate::multi_agent::AgentLayout> {
        (**self).agents()
    }
    fn agent_rewards(&self) -> &[f64] {
        (**self).agent_rewards()
    }
    fn action_mask(&self) -> Option<&[bool]> {
        (**self).action_mask()
    }
}
