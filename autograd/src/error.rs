//! The error type of every fallible autograd operation.

use crate::shape::Shape;
use std::fmt;

/// What went wrong in an autograd operation. Every variant names the op and
/// carries the offending shapes or values, so that the message alone is enough
/// to find the bug in the calling code.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// Two operands have shapes that the op cannot combine.
    ShapeMismatch {
        /// The op that was called.
        op: &'static str,
        /// The left (or first) operand's shape.
        lhs: Shape,
        /// The right (or second) operand's shape.
        rhs: Shape,
        /// Why they do not fit.
        reason: &'static str,
    },
    /// An argument is invalid for this op (a dim out of range, a bad attribute).
    InvalidArgument {
        /// The op that was called.
        op: &'static str,
        /// What is wrong, with the values involved.
        message: String,
    },
    /// An index (for gather, index_select) is outside the indexed dimension.
    IndexOutOfRange {
        /// The op that was called.
        op: &'static str,
        /// The index found.
        index: usize,
        /// The size of the indexed dimension.
        size: usize,
    },
    /// A `Var` from before the last `Tape::reset`, or from another tape.
    StaleVar {
        /// The index the var points at.
        index: usize,
    },
    /// Backward was asked of a var that does not depend on any parameter, or
    /// whose value is not a scalar.
    Backward {
        /// What is wrong.
        message: String,
    },
    /// A gradient check found the analytic and numeric gradients apart.
    GradcheckFailed {
        /// Which input (position in the inputs list).
        input: usize,
        /// The flat element index in that input (or the direction number).
        element: usize,
        /// The gradient from `backward`.
        analytic: f64,
        /// The central finite difference.
        numeric: f64,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::ShapeMismatch {
                op,
                lhs,
                rhs,
                reason,
            } => write!(f, "{op}: shapes {lhs} and {rhs} do not fit: {reason}"),
            Error::InvalidArgument { op, message } => write!(f, "{op}: {message}"),
            Error::IndexOutOfRange { op, index, size } => {
                write!(f, "{op}: index {index} is out of range for a dimension of size {size}")
            }
            Error::StaleVar { index } => write!(
                f,
                "var #{index} belongs to an earlier recording (the tape was reset) or to another tape"
            ),
            Error::Backward { message } => write!(f, "backward: {message}"),
            Error::GradcheckFailed {
                input,
                element,
                analytic,
                numeric,
            } => write!(
                f,
                "gradcheck: input {input}, element {element}: analytic gradient {analytic:e} but finite difference {numeric:e}"
            ),
        }
    }
}

impl std::error::Error for Error {}

/// Shorthand for results of autograd operations.
pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn invalid(op: &'static str, message: impl Into<String>) -> Error {
    Error::InvalidArgument {
        op,
        message: message.into(),
    }
}
