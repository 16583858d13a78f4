//! The fully connected layer, as `torch.nn.Linear`.

use super::join_name;
use crate::error::{invalid, Result};
use crate::init::{Fans, LayerInit, Rng};
use crate::params::{Bound, ParamId, ParamStore};
use drl_autograd::{Scalar, Tape, Var};

/// y = x·Wᵀ + b, with the weight `[out, in]` and the bias `[out]` named
/// `<name>.weight` and `<name>.bias` as in PyTorch. The input is `[B, in]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Linear {
    weight: ParamId,
    bias: Option<ParamId>,
    in_features: usize,
    out_features: usize,
}

impl Linear {
    /// Registers `<name>.weight` `[out, in]` and (with `bias`) `<name>.bias`
    /// `[out]` in `store`, drawn from `init`.
    pub fn new<S: Scalar>(
        store: &mut ParamStore<S>,
        name: &str,
        in_features: usize,
        out_features: usize,
        bias: bool,
        init: LayerInit,
        rng: &mut Rng,
    ) -> Result<Linear> {
        if in_features == 0 || out_features == 0 {
            return Err(invalid(
                "Linear::new",
                format!("sizes must be positive, got in {in_features}, out {out_features}"),
            ));
        }
        let dims = [out_features, in_features];
        let fans = Fans::of(&dims);
        let weight = store.add(
            join_name(name, "weight"),
            init.weight.tensor(&dims, fans, rng)?,
        )?;
        let bias = if bias {
            Some(store.add(
                join_name(name, "bias"),
                init.bias.tensor(&[out_features], fans, rng)?,
            )?)
        } else {
            None
        };
        Ok(Linear {
            weight,
            bias,
            in_features,
            out_features,
        })
    }

    /// `F.linear(x, W, b)` on the tape: `x` `[B, in]` gives `[B, out]`.
    pub fn forward<S: Scalar>(&self, tape: &mut Tape<S>, params: &Bound, x: Var) -> Result<Var> {
        let w = params.var(self.weight)?;
        let b = match self.bias {
            Some(b) => Some(params.var(b)?),
            None => None,
        };
        Ok(tape.linear(x, w, b)?)
    }

    /// The weight's id.
    pub fn weight(&self) -> ParamId {
        self.weight
    }
    /// The bias's id, if the layer has one.
    pub fn bias(&self) -> Option<ParamId> {
        self.bias
    }
    /// The input width.
    pub fn in_features(&self) -> usize {
        self.in_features
    }
    /// The output width.
    pub fn out_features(&self) -> usize {
        self.out_features
    }
}
