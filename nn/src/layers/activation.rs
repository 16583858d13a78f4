//! Parameter-free layers: elementwise activations and flatten.

use crate::error::Result;
use drl_autograd::{Scalar, Tape, Unary, Var};

/// An elementwise activation, as the PyTorch module of the same name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Activation {
    /// The identity (`nn.Identity`).
    Identity,
    /// max(x, 0) (`nn.ReLU`).
    Relu,
    /// tanh x (`nn.Tanh`).
    Tanh,
    /// 1/(1 + e⁻ˣ) (`nn.Sigmoid`).
    Sigmoid,
    /// x for x > 0, else slope·x (`nn.LeakyReLU`, default slope 0.01).
    LeakyRelu {
        /// The slope for negative inputs.
        negative_slope: f64,
    },
    /// x for x > 0, else α(eˣ − 1) (`nn.ELU`, default α = 1).
    Elu {
        /// α.
        alpha: f64,
    },
    /// ln(1 + e^(βx))/β, or x where βx > threshold (`nn.Softplus`, defaults β = 1, threshold 20).
    Softplus {
        /// β.
        beta: f64,
        /// Above β·x > threshold the output is x.
        threshold: f64,
    },
}

impl Activation {
    /// `nn.LeakyReLU()` with PyTorch's default slope 0.01.
    pub fn leaky_relu() -> Activation {
        Activation::LeakyRelu {
            negative_slope: 0.01,
        }
    }
    /// `nn.Softplus()` with PyTorch's defaults β = 1, threshold 20.
    pub fn softplus() -> Activation {
        Activation::Softplus {
            beta: 1.0,
            threshold: 20.0,
        }
    }

    /// The tape's elementwise function for this activation; `None` for the
    /// identity.
    pub fn unary<S: Scalar>(&self) -> Option<Unary<S>> {
        Some(match *self {
            Activation::Identity => return None,
            Activation::Relu => Unary::Relu,
            Activation::Tanh => Unary::Tanh,
            Activation::Sigmoid => Unary::Sigmoid,
            Activation::LeakyRelu { negative_slope } => {
                Unary::LeakyRelu(S::from_f64(negative_slope))
            }
            Activation::Elu { alpha } => Unary::Elu(S::from_f64(alpha)),
            Activation::Softplus { beta, threshold } => Unary::Softplus {
                beta: S::from_f64(beta),
                threshold: S::from_f64(threshold),
            },
        })
    }

    /// Applies the activation on the tape (the identity records nothing).
    pub fn forward<S: Scalar>(&self, tape: &mut Tape<S>, x: Var) -> Result<Var> {
        Ok(match self.unary() {
            Some(f) => tape.unary(x, f)?,
            None => x,
        })
    }
}

/// `nn.Flatten()`: `[N, d1, d2, …]` becomes `[N, d1·d2·…]` in row-major order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Flatten;

impl Flatten {
    /// Flattens every dim after the first.
    pub fn forward<S: Scalar>(&self, tape: &mut Tape<S>, x: Var) -> Result<Var> {
        let shape = tape.shape(x)?;
        match shape.dims() {
            // `Tape::flatten` builds its target shape in a Vec; a reshape to
            // [N, rest] from a stack array keeps the step allocation-free.
            [n, rest @ ..] if !rest.is_empty() => {
                let rest: usize = rest.iter().product();
                Ok(tape.reshape(x, &[*n as isize, rest as isize])?)
            }
            _ => Ok(tape.flatten(x, 1, -1)?),
        }
    }
}
