//! The command line's errors and their exit codes.

use std::fmt;

/// Why a command failed, which decides the exit code.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: an unknown name, a bad value, an unreadable config or
    /// checkpoint. Exit code 2.
    Usage(String),
    /// The work itself failed (a diverged loss, a disk error). Exit code 1.
    Failed(String),
    /// Stopped by Ctrl-C after saving what there was to save. Exit code 130.
    Interrupted,
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Failed(_) => 1,
            CliError::Interrupted => 130,
        }
    }

    /// A usage error.
    pub fn usage(message: impl fmt::Display) -> CliError {
        CliError::Usage(message.to_string())
    }

    /// A failure.
    pub fn failed(message: impl fmt::Display) -> CliError {
        CliError::Failed(message.to_string())
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m) | CliError::Failed(m) => write!(f, "{m}"),
            CliError::Interrupted => write!(f, "interrupted"),
        }
    }
}

impl From<crate::run::RunError> for CliError {
    fn from(e: crate::run::RunError) -> CliError {
        match e {
            crate::run::RunError::Usage(m) => CliError::Usage(m),
            crate::run::RunError::Failed(m) => CliError::Failed(m),
        }
    }
}

impl From<drl_rl::RlError> for CliError {
    /// As [`crate::run::RunError`] sorts it: unknown names, bad
    /// hyperparameters and spaces an algorithm cannot handle are usage
    /// errors; a diverged loss and everything else fail.
    fn from(e: drl_rl::RlError) -> CliError {
        crate::run::RunError::from(e).into()
    }
}

impl From<crate::run_dir::RunDirError> for CliError {
    fn from(e: crate::run_dir::RunDirError) -> CliError {
        CliError::Failed(e.to_string())
    }
}

impl From<crate::plots::PlotError> for CliError {
    fn from(e: crate::plots::PlotError) -> CliError {
        CliError::Failed(e.to_string())
    }
}

impl From<crate::draw::GifError> for CliError {
    fn from(e: crate::draw::GifError) -> CliError {
        CliError::Failed(e.to_string())
    }
}

impl CliError {
    /// An env error: an unknown id or bad config is a usage error, the rest fail.
    pub fn from_env(e: drl_envs::EnvError) -> CliError {
        crate::run::RunError::from(e).into()
    }
}
