//! Builders for the networks the agents use: MLPs and the MinAtar and
//! Nature-DQN convolutional nets.

use super::{Activation, Sequential, SequentialBuilder};
use crate::error::{invalid, Result};
use crate::init::{LayerInit, Rng};
use crate::params::ParamStore;
use drl_autograd::Scalar;

/// A multilayer perceptron: `Linear(sizes[0], sizes[1])`, activation, …,
/// `Linear(sizes[n-2], sizes[n-1])`, then the optional output activation,
/// as an `nn.Sequential` (so the linear layers are named `0`, `2`, `4`, …).
///
/// ```
/// use drl_nn::{init, Activation, Mlp, ParamStore};
/// let mut store = ParamStore::<f32>::new();
/// let net = Mlp::new(&[4, 64, 64, 2], Activation::Tanh)
///     .build(&mut store, "", &mut init::rng(0))
///     .unwrap();
/// let names: Vec<&str> = store.names().collect();
/// assert_eq!(names, ["0.weight", "0.bias", "2.weight", "2.bias", "4.weight", "4.bias"]);
/// # let _ = net;
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// Widths from the input to the output (at least two).
    pub sizes: Vec<usize>,
    /// The activation after every hidden layer.
    pub activation: Activation,
    /// An activation after the last layer (none by default).
    pub output_activation: Option<Activation>,
    /// The initialiser of the hidden layers (PyTorch's default by default).
    pub hidden_init: LayerInit,
    /// The initialiser of the last layer (PyTorch's default by default).
    pub output_init: LayerInit,
}

impl Mlp {
    /// An MLP of these widths with `activation` between layers and PyTorch's
    /// default initialisation.
    pub fn new(sizes: &[usize], activation: Activation) -> Mlp {
        Mlp {
            sizes: sizes.to_vec(),
            activation,
            output_activation: None,
            hidden_init: LayerInit::pytorch(),
            output_init: LayerInit::pytorch(),
        }
    }

    /// Adds an activation after the last layer (a tanh-bounded actor).
    pub fn output_activation(mut self, activation: Activation) -> Mlp {
        self.output_activation = Some(activation);
        self
    }

    /// Uses `init` for every layer.
    pub fn init(mut self, init: LayerInit) -> Mlp {
        self.hidden_init = init;
        self.output_init = init;
        self
    }

    /// Uses `hidden` for every layer but the last and `output` for the last.
    /// CleanRL's PPO actor is
    /// `layer_inits(LayerInit::orthogonal(√2, 0.0), LayerInit::orthogonal(0.01, 0.0))`
    /// and its critic the same with gain 1 for the head.
    pub fn layer_inits(mut self, hidden: LayerInit, output: LayerInit) -> Mlp {
        self.hidden_init = hidden;
        self.output_init = output;
        self
    }

    /// Registers the parameters in `store` under `prefix` and returns the network.
    pub fn build<S: Scalar>(
        &self,
        store: &mut ParamStore<S>,
        prefix: &str,
        rng: &mut Rng,
    ) -> Result<Sequential> {
        if self.sizes.len() < 2 {
            return Err(invalid(
                "Mlp::build",
                format!(
                    "needs at least an input and an output width, got {:?}",
                    self.sizes
                ),
            ));
        }
        let mut b = SequentialBuilder::new(store, prefix, rng);
        let last = self.sizes.len() - 2;
        for (i, w) in self.sizes.windows(2).enumerate() {
            if i < last {
                b = b
                    .linear(w[0], w[1], self.hidden_init)?
                    .activation(self.activation);
            } else {
                b = b.linear(w[0], w[1], self.output_init)?;
            }
        }
        if let Some(a) = self.output_activation {
            b = b.activation(a);
        }
        Ok(b.build())
    }
}

/// One convolution of a [`Cnn`] trunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvSpec {
    /// Output channels.
    pub out_channels: usize,
    /// Square kernel size.
    pub kernel: usize,
    /// Stride.
    pub stride: usize,
}

/// A convolutional network: convs each followed by ReLU, flatten, fully
/// connected hidden layers each followed by ReLU, and an optional linear head.
///
/// * [`Cnn::minatar`]: Young & Tian's MinAtar DQN net, conv 16 3×3 stride 1,
///   ReLU, flatten, Linear(16·(H−2)·(W−2), 128), ReLU — named `0.*`, `3.*`
///   and, with a head, `5.*`.
/// * [`Cnn::nature`]: Mnih et al. (2015), conv 32 8×8/4, 64 4×4/2, 64 3×3/1,
///   Linear(3136, 512) on 84×84 — named `0`, `2`, `4`, `7` and head `9`, as
///   CleanRL's `dqn_atari.py`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cnn {
    /// Input channels, height and width (NCHW without N).
    pub input: [usize; 3],
    /// The convolutions.
    pub convs: Vec<ConvSpec>,
    /// Widths of the fully connected hidden layers after flatten.
    pub hidden: Vec<usize>,
    /// Outputs of the final linear layer (none: the trunk ends at the last hidden ReLU).
    pub head: Option<usize>,
    /// The initialiser of every conv and hidden layer.
    pub init: LayerInit,
    /// The initialiser of the head.
    pub head_init: LayerInit,
}

impl Cnn {
    /// The MinAtar trunk for `[channels, height, width]` inputs (10×10 in MinAtar).
    pub fn minatar(input: [usize; 3]) -> Cnn {
        Cnn {
            input,
            convs: vec![ConvSpec {
                out_channels: 16,
                kernel: 3,
                stride: 1,
            }],
            hidden: vec![128],
            head: None,
            init: LayerInit::pytorch(),
            head_init: LayerInit::pytorch(),
        }
    }

    /// The Nature-DQN trunk for `[channels, height, width]` inputs (4×84×84 on Atari).
    pub fn nature(input: [usize; 3]) -> Cnn {
        let conv = |out_channels, kernel, stride| ConvSpec {
            out_channels,
            kernel,
            stride,
        };
        Cnn {
            input,
            convs: vec![conv(32, 8, 4), conv(64, 4, 2), conv(64, 3, 1)],
            hidden: vec![512],
            head: None,
            init: LayerInit::pytorch(),
            head_init: LayerInit::pytorch(),
        }
    }

    /// Adds a linear head of `outputs` (the number of actions).
    pub fn head(mut self, outputs: usize) -> Cnn {
        self.head = Some(outputs);
        self
    }

    /// Uses `trunk` for the convs and hidden layers and `head` for the head.
    pub fn layer_inits(mut self, trunk: LayerInit, head: LayerInit) -> Cnn {
        self.init = trunk;
        self.head_init = head;
        self
    }

    /// The width of the flattened conv output.
    pub fn flat_features(&self) -> Result<usize> {
        let [mut c, mut h, mut w] = self.input;
        for s in &self.convs {
            if h < s.kernel || w < s.kernel || s.stride == 0 {
                return Err(invalid(
                    "Cnn",
                    format!(
                        "a {0}×{0} conv with stride {1} does not fit a {h}×{w} input",
                        s.kernel, s.stride
                    ),
                ));
            }
            h = (h - s.kernel) / s.stride + 1;
            w = (w - s.kernel) / s.stride + 1;
            c = s.out_channels;
        }
        Ok(c * h * w)
    }

    /// The width of the network's output.
    pub fn out_features(&self) -> Result<usize> {
        match (self.head, self.hidden.last()) {
            (Some(n), _) => Ok(n),
            (None, Some(&n)) => Ok(n),
            (None, None) => self.flat_features(),
        }
    }

    /// Registers the parameters in `store` under `prefix` and returns the network.
    pub fn build<S: Scalar>(
        &self,
        store: &mut ParamStore<S>,
        prefix: &str,
        rng: &mut Rng,
    ) -> Result<Sequential> {
        let flat = self.flat_features()?;
        let mut b = SequentialBuilder::new(store, prefix, rng);
        let mut c = self.input[0];
        for s in &self.convs {
            b = b
                .conv2d(
                    c,
                    s.out_channels,
                    [s.kernel; 2],
                    [s.stride; 2],
                    [0, 0],
                    self.init,
                )?
                .activation(Activation::Relu);
            c = s.out_channels;
        }
        b = b.flatten();
        let mut width = flat;
        for &h in &self.hidden {
            b = b.linear(width, h, self.init)?.activation(Activation::Relu);
            width = h;
        }
        if let Some(n) = self.head {
            b = b.linear(width, n, self.head_init)?;
        }
        Ok(b.build())
    }
}
