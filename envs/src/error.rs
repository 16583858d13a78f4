//! The one error type of this crate.
//!
//! Every fallible call returns [`EnvError`]; its message names the offending
//! value and what was expected, so a caller can log it as it is.

use std::fmt;

/// Everything that can go wrong when driving an environment.
#[derive(Debug, Clone, PartialEq)]
pub enum EnvError {
    /// A discrete action outside `0..n`.
    ActionOutOfRange {
        /// The action that was given.
        action: usize,
        /// The number of actions (valid actions are `0..n`).
        n: usize,
    },
    /// One component of a multi-discrete action outside `0..nvec[index]`.
    MultiDiscreteOutOfRange {
        /// Which component.
        index: usize,
        /// Its value.
        action: usize,
        /// The number of choices of that component.
        n: usize,
    },
    /// A continuous action containing NaN.
    NanAction {
        /// The index of the first NaN component.
        index: usize,
    },
    /// A continuous or multi-discrete action of the wrong length.
    WrongActionLength {
        /// The length the action space wants.
        expected: usize,
        /// The length that was given.
        got: usize,
    },
    /// An action of another kind than the action space (e.g. continuous for a
    /// discrete space).
    WrongActionKind {
        /// The action space, in words.
        expected: String,
        /// The kind of action that was given.
        got: &'static str,
    },
    /// `step` (or `observe`) was called before the first `reset`.
    StepBeforeReset,
    /// An id that the registry does not know.
    UnknownEnv {
        /// The id asked for.
        id: String,
        /// The ids the registry knows.
        known: Vec<&'static str>,
    },
    /// An observation buffer of the wrong length.
    WrongObservationLength {
        /// `observation_space().flat_dim()`.
        expected: usize,
        /// The length of the buffer given.
        got: usize,
    },
    /// A physical state of the wrong length.
    WrongStateLength {
        /// The env's state length.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The env has no settable physical state, or cannot be snapshot and
    /// restored ([`Env::restore`](crate::Env::restore)).
    StateUnsupported,
    /// Bytes given to [`Env::restore`](crate::Env::restore) (or
    /// [`VecEnv::restore`](crate::VecEnv::restore)) that are not a snapshot
    /// this env can take: truncated or damaged, of another env kind or
    /// format version, or taken with other settings (the message says which).
    BadSnapshot(String),
    /// A constructor argument that makes no sense (the message says which).
    InvalidConfig(String),
    /// Envs of a vectorised batch whose spaces differ.
    MismatchedSpaces {
        /// The index of the first env whose spaces differ from env 0's.
        index: usize,
    },
    /// [`register`](crate::register) was given an id that is built in or
    /// already registered.
    AlreadyRegistered {
        /// The id that is taken.
        id: String,
    },
    /// A NaN or infinite value where only finite ones make sense (e.g. an
    /// observation batch given to [`VecNormalize`](crate::wrappers::VecNormalize)).
    NonFinite {
        /// What the value was part of, e.g. `"observation batch"`.
        what: &'static str,
        /// Its index in that slice.
        index: usize,
    },
    /// A slice of the wrong length that is not an observation buffer (a
    /// batch of rewards, a saved state's vector).
    WrongLength {
        /// What the slice is, e.g. `"dones"`.
        what: &'static str,
        /// The length wanted.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A multi-agent step without an action for a live agent.
    MissingAgentAction {
        /// The agent's name.
        agent: String,
    },
    /// A multi-agent step with an action for an agent that is not live
    /// (it has left the episode).
    UnexpectedAgentAction {
        /// The agent's name.
        agent: String,
    },
    /// One agent's action was refused (the inner error says why).
    AgentAction {
        /// The agent's name.
        agent: String,
        /// What was wrong with its action.
        error: Box<EnvError>,
    },
    /// A multi-agent step after every agent is done; reset first.
    EpisodeOver,
}

impl fmt::Display for EnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnvError::ActionOutOfRange { action, n } => {
                write!(f, "discrete action {action} is out of range 0..{n}")
            }
            EnvError::MultiDiscreteOutOfRange { index, action, n } => write!(
                f,
                "multi-discrete action component {index} is {action}, out of range 0..{n}"
            ),
            EnvError::NanAction { index } => {
                write!(f, "continuous action component {index} is NaN")
            }
            EnvError::WrongActionLength { expected, got } => write!(
                f,
                "action has length {got}, the action space wants length {expected}"
            ),
            EnvError::WrongActionKind { expected, got } => write!(
                f,
                "a {got} action was given, the action space is {expected}"
            ),
            EnvError::StepBeforeReset => write!(f, "step called before reset"),
            EnvError::UnknownEnv { id, known } => {
                write!(f, "unknown env id {id:?}; known ids: {}", known.join(", "))
            }
            EnvError::WrongObservationLength { expected, got } => write!(
                f,
                "observation buffer has length {got}, the observation space wants {expected}"
            ),
            EnvError::WrongStateLength { expected, got } => write!(
                f,
                "state has length {got}, the env's state has length {expected}"
            ),
            EnvError::StateUnsupported => write!(
                f,
                "this env has no settable physical state or cannot be snapshot"
            ),
            EnvError::BadSnapshot(message) => write!(f, "bad env snapshot: {message}"),
            EnvError::InvalidConfig(message) => write!(f, "invalid configuration: {message}"),
            EnvError::MismatchedSpaces { index } => {
                write!(f, "env {index} of the batch has other spaces than env 0")
            }
            EnvError::AlreadyRegistered { id } => write!(
                f,
                "env id {id:?} is already registered; register the env under another id"
            ),
            EnvError::NonFinite { what, index } => {
                write!(f, "{what} value {index} is not finite (NaN or infinite)")
            }
            EnvError::WrongLength {
                what,
                expected,
                got,
            } => write!(f, "{what} has length {got}, expected {expected}"),
            EnvError::MissingAgentAction { agent } => {
                write!(f, "no action was given for live agent {agent}")
            }
            EnvError::UnexpectedAgentAction { agent } => write!(
                f,
                "an action was given for agent {agent}, which is not live"
            ),
            EnvError::AgentAction { agent, error } => {
                write!(f, "action of agent {agent}: {error}")
            }
            EnvError::EpisodeOver => write!(
                f,
                "step called after every agent is done; reset the env first"
            ),
        }
    }
}

impl std::error::Error for EnvError {}
