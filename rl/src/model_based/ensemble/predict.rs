//! Predictions of a [`DynamicsEnsemble`] on the inference tape: each
//! member's sampled next state for the planner, and the members' mean for
//! the prediction errors.

use super::DynamicsEnsemble;
use crate::error::{Result, RlError};
use crate::losses::bounded_log_variance_of;
use drl_nn::init::Rng;
use rand::Rng as _;
use rand_distr::StandardNormal;

impl DynamicsEnsemble {
    /// The members' mean prediction μ̄ = (1/E)Σₑ μₑ for standardised rows
    /// `x`, standardised, into `out` (`[n, T]`).
    pub(super) fn mean_prediction_normalized(&mut self, x: &[f32], out: &mut [f32]) -> Result<()> {
        let (i_dim, t_dim) = (self.spec.inputs, self.spec.targets);
        let n = x.len() / i_dim;
        out.fill(0.0);
        let scale = 1.0 / self.spec.members as f32;
        for e in 0..self.spec.members {
            let (tape, bound) = self.acting.begin(&self.store);
            let input = tape.leaf(&[n, i_dim], x, false)?;
            let (mean, _) = self.members.forward(tape, bound, e, input)?;
            let values = tape.value(mean)?.data();
            for (o, v) in out.iter_mut().zip(&values[..n * t_dim]) {
                *o += scale * v;
            }
        }
        Ok(())
    }

    /// The members' mean prediction for raw rows `inputs` (`[n, I]`), in raw
    /// target units, into `out` (`[n, T]`): the point forecast the
    /// prediction-error metrics score.
    pub fn mean_prediction(&mut self, inputs: &[f32], out: &mut [f32]) -> Result<()> {
        let mut x = inputs.to_vec();
        self.inputs_norm.normalize(&mut x);
        self.mean_prediction_normalized(&x, out)?;
        self.targets_norm.denormalize(out);
        Ok(())
    }

    /// One prediction per raw row of `inputs` (`[n, I]`) by the member
    /// `members[r]` of row r, in raw target units, into `out` (`[n, T]`): a
    /// probabilistic member's is a draw μ + σ·ε from its Gaussian (ε from
    /// `rng`), a deterministic one's its μ. Rows are grouped by member, so
    /// each member runs one batched forward pass on the inference tape.
    pub fn predict(
        &mut self,
        inputs: &[f32],
        members: &[usize],
        rng: &mut Rng,
        out: &mut [f32],
    ) -> Result<()> {
        let (i_dim, t_dim, e_count) = (self.spec.inputs, self.spec.targets, self.spec.members);
        let n = members.len();
        if inputs.len() != n * i_dim
            || out.len() != n * t_dim
            || members.iter().any(|&e| e >= e_count)
        {
            return Err(RlError::Invalid(format!(
                "predict needs {n} rows of {i_dim} inputs, {t_dim} outputs and members below {e_count}"
            )));
        }
        // Rows by member (a counting sort, stable).
        self.order.clear();
        for e in 0..e_count {
            self.order.extend((0..n).filter(|&r| members[r] == e));
        }
        self.grouped.clear();
        for &r in &self.order {
            self.grouped
                .extend_from_slice(&inputs[r * i_dim..(r + 1) * i_dim]);
        }
        self.inputs_norm.normalize(&mut self.grouped);
        self.outputs.resize(n * t_dim, 0.0);
        let mut start = 0;
        for e in 0..e_count {
            let count = members.iter().filter(|&&m| m == e).count();
            if count == 0 {
                continue;
            }
            let (tape, bound) = self.acting.begin(&self.store);
            let rows = &self.grouped[start * i_dim..(start + count) * i_dim];
            let input = tape.leaf(&[count, i_dim], rows, false)?;
            let (mean, raw) = self.members.forward(tape, bound, e, input)?;
            let mean = tape.value(mean)?.data();
            let block = &mut self.outputs[start * t_dim..(start + count) * t_dim];
            block.copy_from_slice(&mean[..count * t_dim]);
            if let (Some(raw), Some((max_id, min_id))) = (raw, self.members.logvar_bounds) {
                let max = self.store.value(max_id)?.data();
                let min = self.store.value(min_id)?.data();
                for (row, raw) in block
                    .chunks_exact_mut(t_dim)
                    .zip(tape.value(raw)?.data().chunks_exact(t_dim))
                {
                    for j in 0..t_dim {
                        let log_var = bounded_log_variance_of(raw[j], max[j], min[j]);
                        let noise: f32 = rng.sample(StandardNormal);
                        row[j] += (0.5 * log_var).exp() as f32 * noise;
                    }
                }
            }
            start += count;
        }
        self.targets_norm.denormalize(&mut self.outputs);
        for (k, &r) in self.order.iter().enumerate() {
            out[r * t_dim..(r + 1) * t_dim]
                .copy_from_slice(&self.outputs[k * t_dim..(k + 1) * t_dim]);
        }
        Ok(())
    }
}
