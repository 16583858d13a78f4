//! # drl-autograd
//!
//! Reverse-mode automatic differentiation over small dense tensors, written
//! for the networks reinforcement learning uses (64–512 wide, batches of
//! 1–256), where the cost per op matters as much as the arithmetic.
//!
//! * [`Tensor`]: a shape (up to 4-D) and contiguous row-major data, for
//!   `f32` (training) and `f64` (gradient checks).
//! * [`Tape`]: records ops into an arena of nodes; a [`Var`] is a handle into
//!   it. [`Tape::backward`] accumulates gradients; [`Tape::reset`] keeps
//!   every buffer, so a steady-state training step allocates nothing.
//!   [`Tape::inference`] runs the same ops without gradients.
//! * Matrix products (matmul, linear, conv2d through im2col) run on faer over
//!   the tape's memory.
//! * [`gradcheck`]: central finite differences in f64, per element or along
//!   random directions, used by the tests of every op.
//!
//! ```
//! use drl_autograd::{Tape, Tensor};
//! let mut tape = Tape::<f64>::new();
//! let w = tape.param(&Tensor::from_vec(&[2, 1], vec![0.5, -1.0]).unwrap());
//! let x = tape.input(&Tensor::from_vec(&[1, 2], vec![3.0, 4.0]).unwrap());
//! let y = tape.matmul(x, w).unwrap();          // 3·0.5 − 4 = −2.5
//! let loss = tape.square(y).unwrap();
//! let loss = tape.sum_all(loss).unwrap();      // 6.25
//! tape.backward(loss).unwrap();
//! assert_eq!(tape.grad(w).unwrap(), &[2.0 * -2.5 * 3.0, 2.0 * -2.5 * 4.0]);
//! ```

#![warn(missing_docs)]

mod copy;
mod error;
pub mod gradcheck;
mod ops;
mod parallel;
mod scalar;
mod shape;
mod tape;
mod tensor;

pub use copy::copy_values;
pub use error::{Error, Result};
pub use gradcheck::{gradcheck, gradcheck_directional, GradcheckOptions, GradcheckReport};
pub use ops::Unary;
pub use parallel::{side_by_side, worth_a_thread, JOIN_MIN_MACS};
pub use scalar::{MatMut, MatRef, Scalar, Threads, PARALLEL_MIN_FLOPS};
pub use shape::{Shape, MAX_DIMS};
pub use tape::{Tape, TapeMark, Var};
pub use tensor::Tensor;
