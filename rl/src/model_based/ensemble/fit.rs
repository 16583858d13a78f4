//! [`DynamicsEnsemble::fit`]: standardizers from the training rows, a
//! bootstrap per member, minibatch epochs on the summed loss, and the
//! held-out error.

use super::{DynamicsEnsemble, Standardizer};
use crate::error::{Result, RlError};
use drl_nn::init::Rng;
use rand::seq::SliceRandom;
use rand::Rng as _;

/// How [`DynamicsEnsemble::fit`] trains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Passes over each member's bootstrap.
    pub epochs: usize,
    /// Rows per member per gradient step.
    pub batch_size: usize,
    /// The fraction of rows held out for the validation loss.
    pub validation_fraction: f64,
}

/// What one fit measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport {
    /// The mean training loss of the last epoch (summed over members).
    pub train_loss: f64,
    /// The held-out mean squared error of the members' mean prediction, in
    /// standardised units (NaN when too few rows were held out).
    pub validation_mse: f64,
    /// Gradient steps taken.
    pub steps: usize,
}

impl DynamicsEnsemble {
    /// Fits the standardizers and then the members on `inputs` (`[n, I]`)
    /// and `targets` (`[n, T]`), in raw units (see the module doc).
    pub fn fit(
        &mut self,
        inputs: &[f32],
        targets: &[f32],
        settings: &FitSettings,
        rng: &mut Rng,
    ) -> Result<FitReport> {
        let (i_dim, t_dim) = (self.spec.inputs, self.spec.targets);
        let n = inputs.len() / i_dim;
        if n == 0 || inputs.len() != n * i_dim || targets.len() != n * t_dim {
            return Err(RlError::Invalid(format!(
                "fit needs rows of {i_dim} inputs and {t_dim} targets, got {} and {} values",
                inputs.len(),
                targets.len()
            )));
        }
        let mut rows: Vec<usize> = (0..n).collect();
        rows.shuffle(rng);
        let held_out = if n >= 20 {
            ((n as f64 * settings.validation_fraction) as usize).min(n - 1)
        } else {
            0
        };
        let (validation, train) = rows.split_at(held_out);
        let gather = |data: &[f32], dim: usize, rows: &[usize]| -> Vec<f32> {
            rows.iter()
                .flat_map(|&r| data[r * dim..(r + 1) * dim].iter().copied())
                .collect()
        };
        self.inputs_norm = Standardizer::fit(&gather(inputs, i_dim, train), i_dim)?;
        self.targets_norm = Standardizer::fit(&gather(targets, t_dim, train), t_dim)?;
        self.write_norm_store()?;
        let mut x = inputs.to_vec();
        let mut y = targets.to_vec();
        self.inputs_norm.normalize(&mut x);
        self.targets_norm.normalize(&mut y);

        let members = self.spec.members;
        let mut bootstraps: Vec<Vec<usize>> = (0..members)
            .map(|_| {
                if members == 1 {
                    train.to_vec()
                } else {
                    (0..train.len())
                        .map(|_| train[rng.random_range(0..train.len())])
                        .collect()
                }
            })
            .collect();
        let batch = settings.batch_size.min(train.len()).max(1);
        let batches = train.len().div_ceil(batch);
        let (mut steps, mut epoch_loss) = (0, 0.0);
        let mut member_x = vec![Vec::new(); members];
        let mut member_y = vec![Vec::new(); members];
        for _ in 0..settings.epochs {
            crate::interrupt::check()?;
            bootstraps.iter_mut().for_each(|b| b.shuffle(rng));
            epoch_loss = 0.0;
            for k in 0..batches {
                let tape = &mut self.train_tape;
                tape.reset();
                self.store.bind_into(tape, &mut self.train_bound);
                let (mut xs, mut ys) = (Vec::with_capacity(members), Vec::with_capacity(members));
                for e in 0..members {
                    let chosen = &bootstraps[e][k * batch..((k + 1) * batch).min(train.len())];
                    member_x[e].clear();
                    member_y[e].clear();
                    for &r in chosen {
                        member_x[e].extend_from_slice(&x[r * i_dim..(r + 1) * i_dim]);
                        member_y[e].extend_from_slice(&y[r * t_dim..(r + 1) * t_dim]);
                    }
                    xs.push(tape.leaf(&[chosen.len(), i_dim], &member_x[e], false)?);
                    ys.push(tape.leaf(&[chosen.len(), t_dim], &member_y[e], false)?);
                }
                let loss = self.members.loss(tape, &self.train_bound, &xs, &ys)?;
                let value = f64::from(tape.value(loss)?.data()[0]);
                if !value.is_finite() {
                    return Err(RlError::NonFinite {
                        what: "dynamics model loss",
                        step: 0,
                    });
                }
                epoch_loss += value;
                tape.backward(loss)?;
                self.store.take_grads(tape, &self.train_bound)?;
                self.optimizer.step(&mut self.store)?;
                steps += 1;
            }
            epoch_loss /= batches as f64;
        }
        self.acting.invalidate();
        let validation_mse = if validation.is_empty() {
            f64::NAN
        } else {
            let vx = gather(&x, i_dim, validation);
            let vy = gather(&y, t_dim, validation);
            let mut mean = vec![0.0; vy.len()];
            self.mean_prediction_normalized(&vx, &mut mean)?;
            let sum: f64 = mean
                .iter()
                .zip(&vy)
                .map(|(p, t)| f64::from(p - t).powi(2))
                .sum();
            sum / vy.len() as f64
        };
        Ok(FitReport {
            train_loss: epoch_loss,
            validation_mse,
            steps,
        })
    }
}
