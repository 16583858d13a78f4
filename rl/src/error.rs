//! The error type of the agents.

use std::fmt;

/// What went wrong while building, training or evaluating an agent.
#[derive(Debug)]
pub enum RlError {
    /// The environment rejected something (a bad action, an unknown id).
    Env(drl_envs::EnvError),
    /// A network, optimizer or checkpoint operation failed.
    Nn(drl_nn::Error),
    /// A hyperparameter key is unknown or its value does not parse or is out of range.
    Config {
        /// The key, e.g. `learning_rate`.
        key: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// The algorithm cannot act in this env's action (or observation) space.
    UnsupportedSpace {
        /// The algorithm.
        algo: &'static str,
        /// The env id.
        env: String,
        /// What the env has that the algorithm cannot take, as a clause:
        /// `"its action space is Box(shape [1])"`, `"its observations are …"`.
        space: String,
    },
    /// An unknown algorithm name.
    UnknownAlgo {
        /// The name given.
        name: String,
        /// Known names closest to it.
        suggestions: Vec<&'static str>,
    },
    /// A multi-agent algorithm was given an env with one agent.
    NotMultiAgent {
        /// The algorithm.
        algo: &'static str,
        /// The env id.
        env: String,
    },
    /// Data handed to a model, or state read back for one, does not fit
    /// it (rows of the wrong width, a corrupt standardizer).
    Invalid(String),
    /// A stop was requested while an update was under way; the update was
    /// abandoned half done ([`crate::interrupt`]).
    Interrupted,
    /// A loss, gradient or value became NaN or infinite.
    NonFinite {
        /// What was not finite (e.g. "td loss").
        what: &'static str,
        /// The global env step at which it happened.
        step: u64,
    },
}

impl fmt::Display for RlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RlError::Env(e) => write!(f, "environment: {e}"),
            RlError::Nn(e) => write!(f, "{e}"),
            RlError::Config { key, message } => write!(f, "config `{key}`: {message}"),
            RlError::UnsupportedSpace { algo, env, space } => {
                write!(f, "{algo} cannot train on {env}: {space}")
            }
            RlError::UnknownAlgo { name, suggestions } => {
                write!(f, "unknown algorithm `{name}`")?;
                if !suggestions.is_empty() {
                    write!(f, "; did you mean {}?", suggestions.join(", "))?;
                }
                Ok(())
            }
            RlError::NotMultiAgent { algo, env } => write!(
                f,
                "{algo} trains the agents of a multi-agent env, and {env} has one agent (see `drl envs`)"
            ),
            RlError::Invalid(message) => f.write_str(message),
            RlError::Interrupted => f.write_str("stopped inside an update, which was abandoned"),
            RlError::NonFinite { what, step } => write!(
                f,
                "the {what} became NaN or infinite at step {step}; training stopped (lower the learning rate or clip gradients)"
            ),
        }
    }
}

impl std::error::Error for RlError {}

impl From<drl_envs::EnvError> for RlError {
    fn from(e: drl_envs::EnvError) -> Self {
        RlError::Env(e)
    }
}

impl From<drl_nn::Error> for RlError {
    fn from(e: drl_nn::Error) -> Self {
        RlError::Nn(e)
    }
}

impl From<drl_autograd::Error> for RlError {
    fn from(e: drl_autograd::Error) -> Self {
        RlError::Nn(drl_nn::Error::Autograd(e))
    }
}

/// Shorthand for results of the agents.
pub type Result<T> = std::result::Result<T, RlError>;
