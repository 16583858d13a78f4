//! The one place where an agent's network is chosen from its observations:
//! an MLP over flat vectors, or, over image observations `[C, H, W]` (a
//! `Box` space of rank 3, as the MinAtar games), the MinAtar convolutional
//! trunk of Young & Tian (2019) — conv 16 3×3 stride 1, ReLU, flatten, then
//! the fully connected hidden layers (128 in the paper), each with ReLU —
//! followed by the linear head.
//!
//! The off-policy agents' networks are here too (in `critics.rs`): [`Critics`], one Q(s, a)
//! network or the twin pair of TD3 and SAC in one store (so one optimizer
//! steps both, as CleanRL's `q_optimizer`), each an MLP on the
//! concatenation [s, a]; and [`deterministic_actor`], the tanh actor of
//! DDPG and TD3.
//!
//! A [`Network`] takes the agents' flat `[B, obs_dim]` batches either way:
//! for a CNN it first reshapes them to `[B, C, H, W]` (the env's
//! channel-first layout), so DQN, A2C and PPO feed it exactly as they feed
//! an MLP.

use crate::error::{Result, RlError};
use crate::memory::mlp_params;
use drl_autograd::{Tape, Var};
use drl_envs::Space;
use drl_nn::init::Rng;
use drl_nn::{Activation, Bound, Cnn, LayerInit, Mlp, ParamStore, Sequential};

mod critics;
pub use critics::{deterministic_actor, Critics};
pub(crate) use critics::{mean_of, scalar};

/// What an agent's observations look like to its networks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObsShape {
    /// A flat vector of this many values.
    Flat(usize),
    /// An image, channels first.
    Image([usize; 3]),
}

impl ObsShape {
    /// The shape of an env's observation space: an image for a `Box` of
    /// rank 3, flat otherwise.
    pub fn of(space: &Space) -> ObsShape {
        match space {
            Space::Box { shape, .. } if shape.len() == 3 => {
                ObsShape::Image([shape[0], shape[1], shape[2]])
            }
            other => ObsShape::Flat(other.flat_dim()),
        }
    }

    /// Values per observation.
    pub fn flat_dim(&self) -> usize {
        match self {
            ObsShape::Flat(d) => *d,
            ObsShape::Image([c, h, w]) => c * h * w,
        }
    }
}

/// How to build a [`Network`].
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkSpec<'a> {
    /// The input.
    pub obs: ObsShape,
    /// Hidden widths: of the MLP, or of the fully connected layers after the
    /// CNN's convolution.
    pub hidden: &'a [usize],
    /// Outputs of the linear head.
    pub outputs: usize,
    /// The MLP's hidden activation (a CNN always uses ReLU, as the paper).
    pub activation: Activation,
    /// The initialiser of the hidden layers (and the convolution).
    pub hidden_init: LayerInit,
    /// The initialiser of the head.
    pub head_init: LayerInit,
}

impl NetworkSpec<'_> {
    /// The memory a network of this spec holds in training, or `None` on
    /// overflow: parameters, gradients, two optimizer moments, a target
    /// copy and the tapes they are bound on — ten copies of four bytes.
    pub fn bytes(&self) -> Option<u64> {
        let params = match self.obs {
            ObsShape::Flat(d) => mlp_params(&[&[d], self.hidden, &[self.outputs]].concat()),
            ObsShape::Image([c, h, w]) => {
                let conv = (c * 9 + 1) * 16;
                let flat = 16 * h * w;
                mlp_params(&[&[flat], self.hidden, &[self.outputs]].concat())
                    .and_then(|p| p.checked_add(conv as u64))
            }
        };
        params.and_then(|p| p.checked_mul(40))
    }
}

/// An MLP or a CNN that reads flat `[B, obs_dim]` observation batches.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    obs: ObsShape,
    layers: Sequential,
}

impl Network {
    /// Registers the parameters under `prefix` in `store` (an MLP's linear
    /// layers are `0`, `2`, …; the CNN's conv is `0`, its hidden layers `3`,
    /// `5`, …, as `nn.Sequential` would name them) and returns the network.
    pub fn build(
        spec: &NetworkSpec<'_>,
        store: &mut ParamStore<f32>,
        prefix: &str,
        rng: &mut Rng,
    ) -> Result<Network> {
        crate::memory::check("network", "net_arch", spec.bytes())?;
        let layers = match spec.obs {
            ObsShape::Flat(d) => {
                let mut sizes = vec![d];
                sizes.extend_from_slice(spec.hidden);
                sizes.push(spec.outputs);
                Mlp::new(&sizes, spec.activation)
                    .layer_inits(spec.hidden_init, spec.head_init)
                    .build(store, prefix, rng)?
            }
            ObsShape::Image(input) => {
                let mut cnn = Cnn::minatar(input)
                    .head(spec.outputs)
                    .layer_inits(spec.hidden_init, spec.head_init);
                cnn.hidden = spec.hidden.to_vec();
                cnn.build(store, prefix, rng)?
            }
        };
        Ok(Network {
            obs: spec.obs,
            layers,
        })
    }

    /// The input it reads.
    pub fn obs_shape(&self) -> ObsShape {
        self.obs
    }

    /// Whether it is convolutional.
    pub fn is_cnn(&self) -> bool {
        matches!(self.obs, ObsShape::Image(_))
    }

    /// The layers.
    pub fn layers(&self) -> &Sequential {
        &self.layers
    }

    /// The outputs `[B, outputs]` of observations `x` (`[B, obs_dim]`).
    pub fn forward(&self, tape: &mut Tape<f32>, params: &Bound, x: Var) -> Result<Var> {
        let x = self.shaped(tape, x)?;
        Ok(self.layers.forward(tape, params, x)?)
    }

    /// The input of the head `[B, latent]` (the last hidden layer's
    /// activations, gSDE's features) and the outputs `[B, outputs]`.
    pub fn forward_with_features(
        &self,
        tape: &mut Tape<f32>,
        params: &Bound,
        x: Var,
    ) -> Result<(Var, Var)> {
        let h = self.features(tape, params, x)?;
        let out = self.split()?.0.forward(tape, params, h)?;
        Ok((h, out))
    }

    /// The input of the head `[B, latent]` alone: every layer but the last.
    pub fn features(&self, tape: &mut Tape<f32>, params: &Bound, x: Var) -> Result<Var> {
        let mut h = self.shaped(tape, x)?;
        for layer in self.split()?.1 {
            h = layer.forward(tape, params, h)?;
        }
        Ok(h)
    }

    /// The head and the layers before it.
    fn split(&self) -> Result<(&drl_nn::Layer, &[drl_nn::Layer])> {
        self.layers
            .layers()
            .split_last()
            .ok_or_else(|| RlError::Config {
                key: "net_arch".into(),
                message: "a network without layers has no features".into(),
            })
    }

    /// The width of the head's input (what
    /// [`Network::forward_with_features`] returns first).
    pub fn latent_width(&self) -> usize {
        match self.layers.layers().last() {
            Some(drl_nn::Layer::Linear(l)) => l.in_features(),
            _ => 0,
        }
    }

    fn shaped(&self, tape: &mut Tape<f32>, x: Var) -> Result<Var> {
        Ok(match self.obs {
            ObsShape::Flat(_) => x,
            ObsShape::Image([c, h, w]) => {
                tape.reshape(x, &[-1, c as isize, h as isize, w as isize])?
            }
        })
    }
}

impl Network {
    /// DQN's online and target Q networks for observations of `obs_space`:
    /// `hidden` ReLU layers (after the MinAtar convolution on images) and
    /// `actions` outputs, PyTorch's default init from `rng`; the target a
    /// copy of the online net.
    pub fn q_pair(
        obs_space: &Space,
        hidden: &[usize],
        actions: usize,
        rng: &mut Rng,
    ) -> Result<(Network, ParamStore<f32>, ParamStore<f32>)> {
        let spec = NetworkSpec {
            obs: ObsShape::of(obs_space),
            hidden,
            outputs: actions,
            activation: Activation::Relu,
            hidden_init: LayerInit::pytorch(),
            head_init: LayerInit::pytorch(),
        };
        let mut online = ParamStore::new();
        let net = Network::build(&spec, &mut online, "", rng)?;
        let target = online.clone();
        Ok((net, online, target))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use drl_autograd::Tensor;
    use drl_nn::Layer;

    fn spec(obs: ObsShape) -> NetworkSpec<'static> {
        NetworkSpec {
            obs,
            hidden: &[128],
            outputs: 3,
            activation: Activation::Tanh,
            hidden_init: LayerInit::pytorch(),
            head_init: LayerInit::pytorch(),
        }
    }

    #[test]
    fn image_spaces_get_the_minatar_cnn_and_flat_ones_an_mlp() {
        let image = Space::Box {
            low: vec![0.0; 400],
            high: vec![1.0; 400],
            shape: vec![4, 10, 10],
        };
        assert_eq!(ObsShape::of(&image), ObsShape::Image([4, 10, 10]));
        assert_eq!(
            ObsShape::of(&Space::bounded(vec![0.0; 4], vec![1.0; 4])),
            ObsShape::Flat(4)
        );

        let mut store = ParamStore::new();
        let cnn = Network::build(
            &spec(ObsShape::of(&image)),
            &mut store,
            "q.",
            &mut drl_nn::init::rng(0),
        )
        .unwrap();
        assert!(cnn.is_cnn());
        let names: Vec<&str> = store.names().collect();
        assert_eq!(
            names,
            [
                "q.0.weight",
                "q.0.bias",
                "q.3.weight",
                "q.3.bias",
                "q.5.weight",
                "q.5.bias"
            ]
        );
        assert_eq!(
            store.get("q.0.weight").unwrap().value().shape().dims(),
            [16, 4, 3, 3]
        );
        assert_eq!(
            store.get("q.3.weight").unwrap().value().shape().dims(),
            [128, 16 * 8 * 8]
        );
        assert!(matches!(
            cnn.layers().layers()[1],
            Layer::Activation(Activation::Relu)
        ));

        let mut store = ParamStore::new();
        let mlp = Network::build(
            &spec(ObsShape::Flat(4)),
            &mut store,
            "",
            &mut drl_nn::init::rng(0),
        )
        .unwrap();
        assert!(!mlp.is_cnn());
        assert!(matches!(
            mlp.layers().layers()[1],
            Layer::Activation(Activation::Tanh)
        ));
    }

    #[test]
    fn a_cnn_reads_flat_batches_in_channel_first_order() {
        let obs = ObsShape::Image([4, 10, 10]);
        let mut store = ParamStore::new();
        let net = Network::build(&spec(obs), &mut store, "", &mut drl_nn::init::rng(1)).unwrap();
        let batch: Vec<f32> = (0..2 * 400).map(|i| ((i * 7) % 11) as f32 / 11.0).collect();
        let mut tape = Tape::inference();
        let mut bound = Bound::new();
        store.bind_into(&mut tape, &mut bound);
        let x = tape.leaf(&[2, 400], &batch, false).unwrap();
        let q = net.forward(&mut tape, &bound, x).unwrap();
        assert_eq!(tape.value(q).unwrap().shape().dims(), [2, 3]);
        // The same rows as a [2, 4, 10, 10] tensor through the bare layers.
        let image = Tensor::from_vec(&[2, 4, 10, 10], batch).unwrap();
        let x = tape.input(&image);
        let direct = net.layers().forward(&mut tape, &bound, x).unwrap();
        assert_eq!(
            tape.value(q).unwrap().data(),
            tape.value(direct).unwrap().data()
        );
    }
}
