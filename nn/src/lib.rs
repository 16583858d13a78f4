//! # drl-nn
//!
//! Layers, initialisers, optimizers and safetensors checkpoints on
//! [`drl_autograd`], following PyTorch's conventions exactly: parameter names
//! and layouts of an `nn.Sequential` `state_dict`, `y = x·Wᵀ + b` with
//! weights `[out, in]`, NCHW convolutions with weights `[out, in, kh, kw]`,
//! and the update rules and defaults of `torch.optim`.
//!
//! * [`ParamStore`]: named parameters with gradients; [`ParamStore::bind_into`]
//!   records them on a tape, [`ParamStore::accumulate_grads`] collects the
//!   gradients after `backward`; hard ([`ParamStore::copy_from`]) and soft
//!   ([`ParamStore::polyak`]) target updates.
//! * Layers ([`Linear`], [`Conv2d`], [`Activation`], [`Flatten`]) and
//!   networks ([`Sequential`], built by [`Mlp`], [`Cnn`] or
//!   [`SequentialBuilder`]), each forward written once over `&mut Tape<S>`
//!   for training and inference alike.
//! * [`init`]: PyTorch's default, orthogonal, Xavier and constant
//!   initialisers from seeded PCG-64 generators.
//! * [`optim`]: [`Sgd`], [`Adam`] (and AdamW), [`RmsProp`], [`clip_grad_norm`].
//! * [`checkpoint`]: atomic, checksummed, strict safetensors save and load.
//!
//! One training step (allocation-free once warm):
//!
//! ```
//! use drl_autograd::{Tape, Tensor};
//! use drl_nn::{init, Activation, Adam, Bound, Mlp, Optimizer, ParamStore};
//!
//! let mut store = ParamStore::<f32>::new();
//! let net = Mlp::new(&[4, 64, 64, 2], Activation::Tanh).build(&mut store, "", &mut init::rng(0))?;
//! let mut opt = Adam::new(1e-3);
//! let (mut tape, mut bound) = (Tape::new(), Bound::new());
//! let x = Tensor::zeros(&[8, 4])?;
//! let y = Tensor::zeros(&[8, 2])?;
//! for _ in 0..3 {
//!     tape.reset();
//!     store.bind_into(&mut tape, &mut bound);
//!     let (xv, yv) = (tape.input(&x), tape.input(&y));
//!     let out = net.forward(&mut tape, &bound, xv)?;
//!     let loss = tape.mse_loss(out, yv)?;
//!     tape.backward(loss)?;
//!     store.zero_grad();
//!     store.accumulate_grads(&tape, &bound)?;
//!     opt.step(&mut store)?;
//! }
//! // Acting: the same forward on an inference tape.
//! let mut act = Tape::inference();
//! store.bind_into(&mut act, &mut bound);
//! let obs = act.input(&Tensor::zeros(&[1, 4])?);
//! let q = net.forward(&mut act, &bound, obs)?;
//! assert_eq!(act.value(q)?.dims(), &[1, 2]);
//! # Ok::<(), drl_nn::Error>(())
//! ```

#![warn(missing_docs)]

pub mod checkpoint;
mod error;
pub mod init;
mod layers;
pub mod optim;
mod params;

pub use drl_autograd::Scalar;
pub use error::{Error, Result};
pub use init::{Fans, Init, LayerInit};
pub use layers::{
    Activation, Cnn, Conv2d, ConvSpec, Flatten, Layer, Linear, Mlp, Sequential, SequentialBuilder,
};
pub use optim::{clip_grad_norm, Adam, Optimizer, OptimizerState, RmsProp, Sgd};
pub use params::{Bound, Param, ParamId, ParamStore};
