//! The 2-D convolution layer, as `torch.nn.Conv2d` (dilation 1, one group).

use super::join_name;
use crate::error::{invalid, Result};
use crate::init::{Fans, LayerInit, Rng};
use crate::params::{Bound, ParamId, ParamStore};
use drl_autograd::{Scalar, Tape, Var};

/// A cross-correlation over NCHW images: weight `[out, in, kh, kw]` and bias
/// `[out]` named `<name>.weight` and `<name>.bias`; input `[N, in, H, W]`
/// gives `[N, out, Ho, Wo]` with Ho = ⌊(H + 2·ph − kh)/sh⌋ + 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conv2d {
    weight: ParamId,
    bias: Option<ParamId>,
    in_channels: usize,
    out_channels: usize,
    kernel: [usize; 2],
    stride: [usize; 2],
    padding: [usize; 2],
}

impl Conv2d {
    /// Registers `<name>.weight` `[out, in, kh, kw]` and (with `bias`)
    /// `<name>.bias` `[out]` in `store`, drawn from `init` (fan_in = in·kh·kw).
    #[allow(clippy::too_many_arguments)]
    pub fn new<S: Scalar>(
        store: &mut ParamStore<S>,
        name: &str,
        in_channels: usize,
        out_channels: usize,
        kernel: [usize; 2],
        stride: [usize; 2],
        padding: [usize; 2],
        bias: bool,
        init: LayerInit,
        rng: &mut Rng,
    ) -> Result<Conv2d> {
        if in_channels == 0 || out_channels == 0 || kernel.contains(&0) || stride.contains(&0) {
            return Err(invalid(
                "Conv2d::new",
                format!(
                    "channels, kernel and stride must be positive, got in {in_channels}, out {out_channels}, kernel {kernel:?}, stride {stride:?}"
                ),
            ));
        }
        let dims = [out_channels, in_channels, kernel[0], kernel[1]];
        let fans = Fans::of(&dims);
        let weight = store.add(
            join_name(name, "weight"),
            init.weight.tensor(&dims, fans, rng)?,
        )?;
        let bias = if bias {
            Some(store.add(
                join_name(name, "bias"),
                init.bias.tensor(&[out_channels], fans, rng)?,
            )?)
        } else {
            None
        };
        Ok(Conv2d {
            weight,
            bias,
            in_channels,
            out_channels,
            kernel,
            stride,
            padding,
        })
    }

    /// `F.conv2d(x, W, b, stride, padding)` on the tape.
    pub fn forward<S: Scalar>(&self, tape: &mut Tape<S>, params: &Bound, x: Var) -> Result<Var> {
        let w = params.var(self.weight)?;
        let b = match self.bias {
            Some(b) => Some(params.var(b)?),
            None => None,
        };
        Ok(tape.conv2d(x, w, b, self.stride, self.padding)?)
    }

    /// The output height and width for an input of `h × w`, or an error if
    /// the kernel does not fit.
    pub fn output_hw(&self, h: usize, w: usize) -> Result<[usize; 2]> {
        let size = |input: usize, d: usize| {
            let padded = input + 2 * self.padding[d];
            if padded < self.kernel[d] {
                Err(invalid(
                    "Conv2d::output_hw",
                    format!(
                        "a kernel of {} does not fit an input of {input} with padding {}",
                        self.kernel[d], self.padding[d]
                    ),
                ))
            } else {
                Ok((padded - self.kernel[d]) / self.stride[d] + 1)
            }
        };
        Ok([size(h, 0)?, size(w, 1)?])
    }

    /// The weight's id.
    pub fn weight(&self) -> ParamId {
        self.weight
    }
    /// The bias's id, if the layer has one.
    pub fn bias(&self) -> Option<ParamId> {
        self.bias
    }
    /// Input channels.
    pub fn in_channels(&self) -> usize {
        self.in_channels
    }
    /// Output channels.
    pub fn out_channels(&self) -> usize {
        self.out_channels
    }
    /// Kernel height and width.
    pub fn kernel(&self) -> [usize; 2] {
        self.kernel
    }
    /// Stride (vertical, horizontal).
    pub fn stride(&self) -> [usize; 2] {
        self.stride
    }
    /// Zero padding (vertical, horizontal).
    pub fn padding(&self) -> [usize; 2] {
        self.padding
    }
}
