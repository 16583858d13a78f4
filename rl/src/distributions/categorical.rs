//! The categorical distribution of discrete policies.

use drl_autograd::{Result, Scalar, Tape, Var};
use drl_nn::init::{uniform01, Rng};

/// The logit a masked action gets (sb3-contrib's `HUGE_NEG`).
pub const MASKED_LOGIT: f64 = -1e8;

/// A categorical distribution per row of a logits matrix `[B, A]`.
#[derive(Clone, Copy, Debug)]
pub struct Categorical {
    /// The normalised log-probabilities, `log_softmax(logits)`, `[B, A]`.
    pub log_probs: Var,
    batch: usize,
    actions: usize,
}

impl Categorical {
    /// The distribution with these logits (`[B, A]`), normalised on the tape.
    pub fn new<S: Scalar>(tape: &mut Tape<S>, logits: Var) -> Result<Categorical> {
        let shape = tape.shape(logits)?;
        let dims = shape.dims();
        if dims.len() != 2 || dims[1] == 0 {
            return Err(drl_autograd::Error::InvalidArgument {
                op: "Categorical::new",
                message: format!("logits must be [B, A] with A ≥ 1, got {shape}"),
            });
        }
        let (batch, actions) = (dims[0], dims[1]);
        let log_probs = tape.log_softmax(logits, -1)?;
        Ok(Categorical {
            log_probs,
            batch,
            actions,
        })
    }

    /// The distribution with these logits where `mask` (`[B, A]`) allows,
    /// and none elsewhere: the masked logits are pushed to −10⁸
    /// (sb3-contrib's `MaskableCategorical`), so a masked action has
    /// probability 0 (its log-probability −10⁸, finite, so the entropy
    /// −Σ π log π stays finite) and no gradient reaches it. Without a mask,
    /// [`Categorical::new`].
    pub fn masked<S: Scalar>(
        tape: &mut Tape<S>,
        logits: Var,
        mask: Option<&[bool]>,
    ) -> Result<Categorical> {
        let Some(mask) = mask else {
            return Categorical::new(tape, logits);
        };
        let shape = tape.shape(logits)?;
        if shape.numel() != mask.len() {
            return Err(drl_autograd::Error::InvalidArgument {
                op: "Categorical::masked",
                message: format!("{} mask flags for logits {shape}", mask.len()),
            });
        }
        let bias: Vec<S> = mask
            .iter()
            .map(|&legal| S::from_f64(if legal { 0.0 } else { MASKED_LOGIT }))
            .collect();
        let bias = tape.leaf(shape.dims(), &bias, false)?;
        let logits = tape.add(logits, bias)?;
        Categorical::new(tape, logits)
    }

    /// The batch size B.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The number of actions A.
    pub fn num_actions(&self) -> usize {
        self.actions
    }

    /// log π(aᵦ) for one action per row, `[B]`.
    pub fn log_prob<S: Scalar>(&self, tape: &mut Tape<S>, actions: &[usize]) -> Result<Var> {
        let picked = tape.gather(self.log_probs, 1, actions)?;
        tape.reshape(picked, &[-1])
    }

    /// The entropy of each row, −Σₐ π(a) log π(a), `[B]`.
    pub fn entropy<S: Scalar>(&self, tape: &mut Tape<S>) -> Result<Var> {
        let p = tape.exp(self.log_probs)?;
        let plogp = tape.mul(p, self.log_probs)?;
        let sum = tape.sum(plogp, Some(1), false)?;
        tape.neg(sum)
    }

    /// The probabilities π(a) of each row, `[B, A]` (on the tape).
    pub fn probs<S: Scalar>(&self, tape: &mut Tape<S>) -> Result<Var> {
        tape.exp(self.log_probs)
    }

    /// Draws one action per row into `out` (by inverting the CDF of the
    /// recorded probabilities with one uniform draw per row).
    pub fn sample<S: Scalar>(
        &self,
        tape: &Tape<S>,
        rng: &mut Rng,
        out: &mut Vec<usize>,
    ) -> Result<()> {
        let lp = tape.value(self.log_probs)?.data();
        out.clear();
        for row in lp.chunks_exact(self.actions) {
            let u = uniform01(rng);
            let mut acc = 0.0;
            let mut chosen = None;
            for (a, &l) in row.iter().enumerate() {
                acc += l.to_f64().exp();
                if u < acc {
                    chosen = Some(a);
                    break;
                }
            }
            // Where rounding leaves u past the last sum: the last action
            // of positive probability (never a masked one).
            let last = || {
                row.iter()
                    .rposition(|l| l.to_f64().exp() > 0.0)
                    .unwrap_or(0)
            };
            out.push(chosen.unwrap_or_else(last));
        }
        Ok(())
    }

    /// The most probable action of each row into `out` (the greedy action).
    pub fn mode<S: Scalar>(&self, tape: &Tape<S>, out: &mut Vec<usize>) -> Result<()> {
        tape.argmax_into(self.log_probs, 1, out)
    }
}
