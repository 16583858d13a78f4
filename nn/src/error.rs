//! The error type of every fallible operation in drl-nn.

use std::fmt;
use std::path::PathBuf;

/// What went wrong in drl-nn. Every variant says which parameter, file or
/// argument is at fault, so that the message alone is enough to act on.
#[derive(Debug)]
pub enum Error {
    /// An autograd operation failed (a shape mismatch inside a layer, a stale var).
    Autograd(drl_autograd::Error),
    /// Reading or writing a file failed.
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A checkpoint is not a valid safetensors file (truncated, corrupt
    /// header), or its contents do not match its checksum (the message then
    /// starts with "checksum mismatch: the file is damaged").
    Corrupt {
        /// Where the bytes came from (a path, or "bytes").
        origin: String,
        /// What the safetensors parser found wrong.
        message: String,
    },
    /// A checkpoint's names do not match the store's: PyTorch's
    /// `load_state_dict(strict=True)` "Missing key(s) / Unexpected key(s)".
    NameMismatch {
        /// Names the store has and the checkpoint lacks.
        missing: Vec<String>,
        /// Names the checkpoint has and the store lacks.
        unexpected: Vec<String>,
    },
    /// A tensor's shape differs from the one expected for its name.
    ShapeMismatch {
        /// The parameter (or checkpoint key).
        name: String,
        /// The shape the store (or layer) has.
        expected: Vec<usize>,
        /// The shape found.
        found: Vec<usize>,
    },
    /// A checkpoint tensor has another element type than the store.
    DtypeMismatch {
        /// The checkpoint key.
        name: String,
        /// The store's type ("F32" or "F64").
        expected: String,
        /// The type in the file.
        found: String,
    },
    /// A checkpoint tensor that would be loaded (a parameter or an optimizer
    /// buffer) holds NaN or infinity: refused even when the file is intact,
    /// since it was saved from a run that had already diverged.
    NonFinite {
        /// Where the bytes came from (a path, or "bytes").
        origin: String,
        /// The checkpoint key of the tensor.
        name: String,
    },
    /// A parameter name is registered twice in one store.
    DuplicateName {
        /// The name.
        name: String,
    },
    /// A parameter id or name does not belong to the store.
    UnknownParameter {
        /// The id or name asked for.
        name: String,
    },
    /// An argument is out of its valid range (a learning rate, tau, a layer size).
    InvalidArgument {
        /// The function or type that was called.
        what: &'static str,
        /// What is wrong, with the value involved.
        message: String,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Autograd(e) => write!(f, "{e}"),
            Error::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Error::Corrupt { origin, message } => {
                write!(f, "{origin}: not a valid safetensors checkpoint: {message}")
            }
            Error::NameMismatch {
                missing,
                unexpected,
            } => {
                write!(f, "checkpoint names do not match the parameters:")?;
                if !missing.is_empty() {
                    write!(f, " missing {missing:?}")?;
                }
                if !unexpected.is_empty() {
                    write!(f, " unexpected {unexpected:?}")?;
                }
                Ok(())
            }
            Error::ShapeMismatch {
                name,
                expected,
                found,
            } => write!(f, "{name}: expected shape {expected:?}, found {found:?}"),
            Error::DtypeMismatch {
                name,
                expected,
                found,
            } => write!(f, "{name}: expected dtype {expected}, found {found}"),
            Error::NonFinite { origin, name } => {
                write!(f, "{origin}: tensor `{name}` holds NaN or infinity")
            }
            Error::DuplicateName { name } => {
                write!(f, "parameter name {name:?} is already registered")
            }
            Error::UnknownParameter { name } => {
                write!(f, "parameter {name} does not belong to this store")
            }
            Error::InvalidArgument { what, message } => write!(f, "{what}: {message}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Autograd(e) => Some(e),
            Error::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

impl From<drl_autograd::Error> for Error {
    fn from(e: drl_autograd::Error) -> Self {
        Error::Autograd(e)
    }
}

/// Shorthand for results of drl-nn operations.
pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn invalid(what: &'static str, message: impl Into<String>) -> Error {
    Error::InvalidArgument {
        what,
        message: message.into(),
    }
}
