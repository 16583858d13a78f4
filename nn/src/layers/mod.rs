//! Layers and the networks built from them.
//!
//! A layer holds the [`ParamId`](crate::ParamId)s of its parameters, not the
//! tensors: the values live in a [`ParamStore`](crate::ParamStore), and a
//! forward pass reads them through a [`Bound`](crate::Bound), the store's
//! parameters recorded on a tape. Each layer's forward is written once over
//! `&mut Tape<S>`, so the same code runs on a training tape (`Tape::new()`)
//! and on an inference tape (`Tape::inference()`, which records no graph
//! for gradients).

mod activation;
mod builders;
mod conv;
mod linear;
mod sequential;

pub use activation::{Activation, Flatten};
pub use builders::{Cnn, ConvSpec, Mlp};
pub use conv::Conv2d;
pub use linear::Linear;
pub use sequential::{Layer, Sequential, SequentialBuilder};

/// `prefix.suffix`, or `suffix` alone for an empty prefix; a prefix that
/// already ends in '.' gets no second one.
pub(crate) fn join_name(prefix: &str, suffix: &str) -> String {
    if prefix.is_empty() {
        suffix.to_string()
    } else if prefix.ends_with('.') {
        format!("{prefix}{suffix}")
    } else {
        format!("{prefix}.{suffix}")
    }
}
