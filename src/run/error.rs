//! Why a run could not be set up or did not finish: bad input (the caller's
//! to fix) or a failure of the work itself.

use std::fmt;

/// A run's error, split the way a caller reacts to it: bad input is
/// reported and fixed, a failure is reported and looked into.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunError {
    /// Bad input: an unknown name, a bad value, an unreadable config or
    /// checkpoint, a run directory that holds another run. Nothing was
    /// trained.
    Usage(String),
    /// The work itself failed: a diverged loss, a disk error, a callback's
    /// error. Whatever was saved before it is kept.
    Failed(String),
}

/// The result of the run's operations.
pub type Result<T, E = RunError> = std::result::Result<T, E>;

impl RunError {
    /// A usage error.
    pub fn usage(message: impl fmt::Display) -> RunError {
        RunError::Usage(message.to_string())
    }

    /// A failure.
    pub fn failed(message: impl fmt::Display) -> RunError {
        RunError::Failed(message.to_string())
    }

    /// Whether it is bad input rather than a failure.
    pub fn is_usage(&self) -> bool {
        matches!(self, RunError::Usage(_))
    }

    /// The same kind of error with `context: ` before its message.
    pub fn context(self, context: impl fmt::Display) -> RunError {
        match self {
            RunError::Usage(m) => RunError::Usage(format!("{context}: {m}")),
            RunError::Failed(m) => RunError::Failed(format!("{context}: {m}")),
        }
    }
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Usage(m) | RunError::Failed(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<drl_rl::RlError> for RunError {
    /// Unknown names, bad hyperparameters and spaces an algorithm cannot
    /// handle are usage errors; a diverged loss and everything else fail.
    fn from(e: drl_rl::RlError) -> RunError {
        use drl_rl::RlError;
        if let RlError::UnsupportedSpace { env, .. } = &e {
            return RunError::Usage(format!("{e}{}", fitting_algorithms(env)));
        }
        match &e {
            RlError::UnknownAlgo { .. }
            | RlError::Config { .. }
            | RlError::Env(drl_envs::EnvError::UnknownEnv { .. })
            | RlError::Env(drl_envs::EnvError::InvalidConfig(_)) => RunError::Usage(e.to_string()),
            _ => RunError::Failed(e.to_string()),
        }
    }
}

impl From<drl_envs::EnvError> for RunError {
    /// An unknown id or a bad env config is a usage error, the rest fail.
    fn from(e: drl_envs::EnvError) -> RunError {
        RunError::from(drl_rl::RlError::Env(e))
    }
}

impl From<crate::run_dir::RunDirError> for RunError {
    fn from(e: crate::run_dir::RunDirError) -> RunError {
        RunError::Failed(e.to_string())
    }
}

/// `; algorithms for its discrete actions: dqn, ppo, …` for a registered
/// env, read off each algorithm's declared action spaces; empty when the
/// env cannot be made.
fn fitting_algorithms(env_id: &str) -> String {
    let Ok(env) = drl_envs::make(env_id) else {
        return String::new();
    };
    let multi_agent = env.agents().is_some();
    let kind = match env.action_space() {
        drl_envs::Space::Discrete { .. } => "discrete",
        // A multi-agent env's joint action: each agent's is discrete.
        drl_envs::Space::MultiDiscrete { .. } if multi_agent => "discrete",
        drl_envs::Space::MultiDiscrete { .. } => "multi-discrete",
        drl_envs::Space::Box { .. } => "continuous",
    };
    let names: Vec<&str> = drl_rl::algos()
        .iter()
        .filter(|a| a.multi_agent() == multi_agent)
        .filter(|a| a.action_spaces.split(", ").any(|s| s == kind))
        .map(|a| a.name)
        .collect();
    if names.is_empty() {
        String::new()
    } else {
        format!("; algorithms for its {kind} actions: {}", names.join(", "))
    }
}
