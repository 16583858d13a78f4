//! `nn.Sequential`: layers applied in order, named by position.

use super::{Activation, Conv2d, Flatten, Linear};
use crate::error::Result;
use crate::init::{LayerInit, Rng};
use crate::params::{Bound, ParamStore};
use drl_autograd::{Scalar, Tape, Var};

/// One layer of a [`Sequential`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Layer {
    /// A fully connected layer.
    Linear(Linear),
    /// A 2-D convolution.
    Conv2d(Conv2d),
    /// An elementwise activation.
    Activation(Activation),
    /// Flatten all dims after the first.
    Flatten(Flatten),
}

impl Layer {
    /// Applies the layer on the tape.
    pub fn forward<S: Scalar>(&self, tape: &mut Tape<S>, params: &Bound, x: Var) -> Result<Var> {
        match self {
            Layer::Linear(l) => l.forward(tape, params, x),
            Layer::Conv2d(c) => c.forward(tape, params, x),
            Layer::Activation(a) => a.forward(tape, x),
            Layer::Flatten(f) => f.forward(tape, x),
        }
    }
}

/// Layers applied in order. Layer `i`'s parameters are named
/// `<prefix>i.weight` and `<prefix>i.bias`, as the `state_dict` of a PyTorch
/// `nn.Sequential` (activations and flatten take an index but no parameter).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sequential {
    layers: Vec<Layer>,
}

impl Sequential {
    /// A network of these layers.
    pub fn new(layers: Vec<Layer>) -> Sequential {
        Sequential { layers }
    }

    /// The layers, in order.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Runs every layer in turn on the tape. `params` is the binding of the
    /// store the layers were registered in.
    ///
    /// An activation followed by [`Flatten`] is recorded as one node that
    /// writes the activation's output already flattened (a convolution's
    /// `[B, C, H, W]` ReLU as `[B, C·H·W]`), saving the reshape's copies.
    pub fn forward<S: Scalar>(&self, tape: &mut Tape<S>, params: &Bound, x: Var) -> Result<Var> {
        let mut h = x;
        let mut layers = self.layers.iter().peekable();
        while let Some(layer) = layers.next() {
            if let (Layer::Activation(a), Some(Layer::Flatten(_))) = (layer, layers.peek()) {
                if let Some(flat) = activation_then_flatten(tape, a, h)? {
                    h = flat;
                    layers.next();
                    continue;
                }
            }
            h = layer.forward(tape, params, h)?;
        }
        Ok(h)
    }
}

/// `activation` then [`Flatten`] on `x` as one node, where both do
/// something: a function other than the identity, on an input of rank ≥ 2.
fn activation_then_flatten<S: Scalar>(
    tape: &mut Tape<S>,
    activation: &Activation,
    x: Var,
) -> Result<Option<Var>> {
    let shape = tape.shape(x)?;
    let (Some(f), [n, rest @ ..]) = (activation.unary(), shape.dims()) else {
        return Ok(None);
    };
    if rest.is_empty() {
        return Ok(None);
    }
    let flat = [*n, rest.iter().product()];
    Ok(Some(tape.unary_reshaped(x, f, &flat)?))
}

/// Builds a [`Sequential`] layer by layer, registering each layer's
/// parameters in a store under the PyTorch name for its position.
pub struct SequentialBuilder<'a, S> {
    store: &'a mut ParamStore<S>,
    rng: &'a mut Rng,
    prefix: String,
    layers: Vec<Layer>,
}

impl<'a, S: Scalar> SequentialBuilder<'a, S> {
    /// A builder whose parameter names start with `prefix` (`""` for
    /// `0.weight`, `"q"` for `q.0.weight`), drawing initial values from `rng`.
    pub fn new(store: &'a mut ParamStore<S>, prefix: &str, rng: &'a mut Rng) -> Self {
        SequentialBuilder {
            store,
            rng,
            prefix: prefix.to_string(),
            layers: Vec::new(),
        }
    }

    fn next_name(&self) -> String {
        super::join_name(&self.prefix, &self.layers.len().to_string())
    }

    /// Appends `nn.Linear(in, out)` with a bias.
    pub fn linear(
        mut self,
        in_features: usize,
        out_features: usize,
        init: LayerInit,
    ) -> Result<Self> {
        let name = self.next_name();
        let l = Linear::new(
            self.store,
            &name,
            in_features,
            out_features,
            true,
            init,
            self.rng,
        )?;
        self.layers.push(Layer::Linear(l));
        Ok(self)
    }

    /// Appends `nn.Conv2d(in, out, kernel, stride, padding)` with a bias.
    pub fn conv2d(
        mut self,
        in_channels: usize,
        out_channels: usize,
        kernel: [usize; 2],
        stride: [usize; 2],
        padding: [usize; 2],
        init: LayerInit,
    ) -> Result<Self> {
        let name = self.next_name();
        let c = Conv2d::new(
            self.store,
            &name,
            in_channels,
            out_channels,
            kernel,
            stride,
            padding,
            true,
            init,
            self.rng,
        )?;
        self.layers.push(Layer::Conv2d(c));
        Ok(self)
    }

    /// Appends an activation.
    pub fn activation(mut self, activation: Activation) -> Self {
        self.layers.push(Layer::Activation(activation));
        self
    }

    /// Appends `nn.Flatten()`.
    pub fn flatten(mut self) -> Self {
        self.layers.push(Layer::Flatten(Flatten));
        self
    }

    /// The finished network.
    pub fn build(self) -> Sequential {
        Sequential::new(self.layers)
    }
}
