//! A learned dynamics model: an ensemble of E MLPs, each predicting the
//! standardised change of state (and the reward, where it is learned) from
//! the standardised state and action (Chua et al. 2018, §4).
//!
//! * Deterministic members output the prediction μ and are trained on the
//!   mean squared error.
//! * Probabilistic members output μ and a raw log-variance, bounded softly
//!   by two learned rows `max_logvar` and `min_logvar`
//!   ([`crate::losses::bounded_log_variance`]), and are trained on the
//!   Gaussian negative log-likelihood ([`crate::losses::gaussian_nll`]),
//!   plus 0.01·(Σ max_logvar − Σ min_logvar), which keeps the bounds
//!   tight (PETS' appendix A.1; mbrl-lib's `GaussianMLP`).
//!
//! The loss of one minibatch is the sum over members of each member's
//! loss on its own rows. Each member draws its training rows from a
//! bootstrap of the training set (n rows with replacement), so that the
//! members disagree where data is scarce: the epistemic uncertainty that
//! trajectory sampling ([`crate::model_based::planner`]) propagates. A
//! fraction of the data is held out; its mean squared error (of the
//! members' mean prediction, in standardised units) is the validation
//! loss each fit reports.
//!
//! Inputs and targets are standardised by statistics of the training set
//! ([`Standardizer`]), which travel in the checkpoint beside the weights
//! (under `normalizer.`).

use super::normalizer::Standardizer;
use crate::acting::ActingCache;
use crate::error::{Result, RlError};
use crate::losses::{bounded_log_variance, bounded_log_variance_of, gaussian_nll};
use drl_autograd::{Scalar, Tape, Tensor, Var};
use drl_nn::init::Rng;
use drl_nn::{Activation, Adam, Bound, Mlp, Optimizer, ParamId, ParamStore, Sequential};
use rand::seq::SliceRandom;
use rand::Rng as _;
use rand_distr::StandardNormal;

/// PETS' initial log-variance bounds, in standardised target units.
const INITIAL_MAX_LOGVAR: f32 = 0.5;
const INITIAL_MIN_LOGVAR: f32 = -10.0;
/// The weight of the bound penalty Σ max_logvar − Σ min_logvar.
const BOUND_PENALTY: f64 = 0.01;

/// The shape of a [`DynamicsEnsemble`].
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleSpec {
    /// Members E (1: a single network).
    pub members: usize,
    /// Input columns: the observation and the action's features.
    pub inputs: usize,
    /// Target columns: the change of observation (and the reward).
    pub targets: usize,
    /// Hidden widths of each member.
    pub hidden: Vec<usize>,
    /// The hidden activation.
    pub activation: Activation,
    /// Gaussian outputs trained on the NLL, or point predictions on the MSE.
    pub probabilistic: bool,
    /// Adam's step size.
    pub learning_rate: f64,
    /// Adam's L2 weight decay.
    pub weight_decay: f64,
}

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

/// The members' networks and where their log-variance bounds live: what
/// a forward pass needs besides the bound parameters.
#[derive(Debug, Clone)]
struct Members {
    nets: Vec<Sequential>,
    logvar_bounds: Option<(ParamId, ParamId)>,
    targets: usize,
}

impl Members {
    /// Member `e`'s outputs for the standardised rows `x`: the mean
    /// `[B, T]` and, for a probabilistic member, the raw log-variance
    /// (before its bounds).
    fn forward_raw<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        bound: &Bound,
        e: usize,
        x: Var,
    ) -> Result<(Var, Option<Var>)> {
        let out = self.nets[e].forward(tape, bound, x)?;
        if self.logvar_bounds.is_none() {
            return Ok((out, None));
        }
        let t = self.targets;
        Ok((tape.narrow(out, 1, 0, t)?, Some(tape.narrow(out, 1, t, t)?)))
    }

    /// Member `e`'s prediction for the standardised rows `x`: the mean
    /// `[B, T]` and, for a probabilistic member, the bounded log-variance.
    fn forward<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        bound: &Bound,
        e: usize,
        x: Var,
    ) -> Result<(Var, Option<Var>)> {
        let (mean, raw) = self.forward_raw(tape, bound, e, x)?;
        match (raw, self.logvar_bounds) {
            (Some(raw), Some((max_id, min_id))) => {
                let (max, min) = (bound.var(max_id)?, bound.var(min_id)?);
                Ok((mean, Some(bounded_log_variance(tape, raw, max, min)?)))
            }
            _ => Ok((mean, None)),
        }
    }

    /// The training loss of one minibatch: Σ over members of member e's
    /// loss on its rows (`inputs[e]`, `targets[e]`, standardised), NLL or
    /// MSE, plus the bound penalty for probabilistic members. Generic over
    /// the scalar so that a test checks it in f64 against PyTorch.
    fn loss<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        bound: &Bound,
        inputs: &[Var],
        targets: &[Var],
    ) -> Result<Var> {
        let mut total = None;
        for (e, (&x, &y)) in inputs.iter().zip(targets).enumerate() {
            let member = match self.forward(tape, bound, e, x)? {
                (mean, Some(log_var)) => gaussian_nll(tape, mean, log_var, y)?,
                (mean, None) => tape.mse_loss(mean, y)?,
            };
            total = Some(match total {
                Some(sum) => tape.add(sum, member)?,
                None => member,
            });
        }
        let mut total = total.ok_or_else(|| RlError::Invalid("a loss over no members".into()))?;
        if let Some((max_id, min_id)) = self.logvar_bounds {
            let max_sum = tape.sum_all(bound.var(max_id)?)?;
            let min_sum = tape.sum_all(bound.var(min_id)?)?;
            let spread = tape.sub(max_sum, min_sum)?;
            let penalty = tape.mul_scalar(spread, S::from_f64(BOUND_PENALTY))?;
            total = tape.add(total, penalty)?;
        }
        Ok(total)
    }
}

/// E dynamics networks with their standardizers and optimizer.
pub struct DynamicsEnsemble {
    spec: EnsembleSpec,
    members: Members,
    store: ParamStore<f32>,
    optimizer: Box<dyn Optimizer<f32>>,
    inputs_norm: Standardizer,
    targets_norm: Standardizer,
    /// The standardizers as a store, for checkpoints.
    norm_store: ParamStore<f32>,
    acting: ActingCache,
    train_tape: Tape<f32>,
    train_bound: Bound,
    /// Reused by [`DynamicsEnsemble::predict`]: rows by member, their
    /// standardised inputs, and each member's outputs.
    order: Vec<usize>,
    grouped: Vec<f32>,
    outputs: Vec<f32>,
}

impl DynamicsEnsemble {
    /// A freshly initialised ensemble (PyTorch's default initialisation),
    /// with identity standardizers until the first fit.
    pub fn new(spec: EnsembleSpec, rng: &mut Rng) -> Result<DynamicsEnsemble> {
        if spec.members == 0 || spec.inputs == 0 || spec.targets == 0 {
            return Err(RlError::Invalid(format!(
                "a dynamics ensemble needs members, inputs and targets (got {}, {}, {})",
                spec.members, spec.inputs, spec.targets
            )));
        }
        let outputs = spec.targets * if spec.probabilistic { 2 } else { 1 };
        let mut sizes = vec![spec.inputs];
        sizes.extend_from_slice(&spec.hidden);
        sizes.push(outputs);
        let mut store = ParamStore::new();
        let nets = (0..spec.members)
            .map(|e| Mlp::new(&sizes, spec.activation).build(&mut store, &e.to_string(), rng))
            .collect::<drl_nn::Result<Vec<_>>>()?;
        let logvar_bounds = if spec.probabilistic {
            let row = |v| Tensor::from_vec(&[1, spec.targets], vec![v; spec.targets]);
            Some((
                store.add("max_logvar", row(INITIAL_MAX_LOGVAR)?)?,
                store.add("min_logvar", row(INITIAL_MIN_LOGVAR)?)?,
            ))
        } else {
            None
        };
        let targets = spec.targets;
        let mut ensemble = DynamicsEnsemble {
            optimizer: Box::new(Adam::new(spec.learning_rate).weight_decay(spec.weight_decay)),
            inputs_norm: Standardizer::identity(spec.inputs),
            targets_norm: Standardizer::identity(spec.targets),
            norm_store: ParamStore::new(),
            members: Members {
                nets,
                logvar_bounds,
                targets,
            },
            store,
            acting: ActingCache::new(),
            train_tape: Tape::new(),
            train_bound: Bound::new(),
            order: Vec::new(),
            grouped: Vec::new(),
            outputs: Vec::new(),
            spec,
        };
        for name in ["input_mean", "input_std", "target_mean", "target_std"] {
            let dim = if name.starts_with("input") {
                ensemble.spec.inputs
            } else {
                ensemble.spec.targets
            };
            ensemble.norm_store.add(name, Tensor::zeros(&[dim])?)?;
        }
        ensemble.write_norm_store()?;
        Ok(ensemble)
    }

    /// Its shape.
    pub fn spec(&self) -> &EnsembleSpec {
        &self.spec
    }

    /// The members' parameters (`E.L.weight`, `E.L.bias` for member E's
    /// layer L; `max_logvar`, `min_logvar`).
    pub fn store(&self) -> &ParamStore<f32> {
        &self.store
    }

    /// The parameters, their optimizer and the standardizers' store, to
    /// set or load into (call [`DynamicsEnsemble::parameters_changed`]
    /// after).
    pub fn parts_mut(
        &mut self,
    ) -> (
        &mut ParamStore<f32>,
        &mut dyn Optimizer<f32>,
        &mut ParamStore<f32>,
    ) {
        (
            &mut self.store,
            self.optimizer.as_mut(),
            &mut self.norm_store,
        )
    }

    /// The optimizer, for checkpoints.
    pub fn optimizer(&self) -> &dyn Optimizer<f32> {
        self.optimizer.as_ref()
    }

    /// The standardizers as a store (`input_mean`, `input_std`,
    /// `target_mean`, `target_std`), for checkpoints.
    pub fn norm_store(&self) -> &ParamStore<f32> {
        &self.norm_store
    }

    /// The input and target standardizers.
    pub fn standardizers(&self) -> (&Standardizer, &Standardizer) {
        (&self.inputs_norm, &self.targets_norm)
    }

    /// The parameters or standardizers were replaced (a load): read the
    /// standardizers back and bind the parameters afresh.
    pub fn parameters_changed(&mut self) -> Result<()> {
        let column = |name: &str| -> Result<Vec<f32>> {
            let p = self
                .norm_store
                .get(name)
                .ok_or_else(|| RlError::Invalid(format!("the checkpoint has no `{name}`")))?;
            Ok(p.value().data().to_vec())
        };
        self.inputs_norm = Standardizer::from_parts(&column("input_mean")?, &column("input_std")?)?;
        self.targets_norm =
            Standardizer::from_parts(&column("target_mean")?, &column("target_std")?)?;
        self.acting.invalidate();
        Ok(())
    }

    fn write_norm_store(&mut self) -> Result<()> {
        let columns = [
            ("input_mean", self.inputs_norm.mean().to_vec()),
            ("input_std", self.inputs_norm.std().to_vec()),
            ("target_mean", self.targets_norm.mean().to_vec()),
            ("target_std", self.targets_norm.std().to_vec()),
        ];
        for (name, values) in columns {
            let tensor = Tensor::from_vec(&[values.len()], values)?;
            self.norm_store.set(name, &tensor)?;
        }
        Ok(())
    }

    /// The training loss of one minibatch: Σ over members of member e's
    /// loss on its rows (`inputs[e]`, `targets[e]`, standardised), NLL or
    /// MSE, plus the bound penalty for probabilistic members. Generic over
    /// the scalar so that a test checks it in f64 against PyTorch.
    pub fn loss<S: Scalar>(
        &self,
        tape: &mut Tape<S>,
        bound: &Bound,
        inputs: &[Var],
        targets: &[Var],
    ) -> Result<Var> {
        self.members.loss(tape, bound, inputs, targets)
    }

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

    /// The members' mean prediction μ̄ = (1/E)Σₑ μₑ for standardised rows
    /// `x`, standardised, into `out` (`[n, T]`).
    fn mean_prediction_normalized(&mut self, x: &[f32], out: &mut [f32]) -> Result<()> {
        let (i_dim, t_dim) = (self.spec.inputs, self.spec.targets);
        let n = x.len() / i_dim;
        out.fill(0.0);
        let scale = 1.0 / self.spec.members as f32;
        for e in 0..self.spec.members {
            let (tape, bound) = self.acting.begin(&self.store);
            let input = tape.leaf(&[n, i_dim], x, false)?;
            let (mean, _) = self.members.forward_raw(tape, bound, e, input)?;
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
            let (mean, raw) = self.members.forward_raw(tape, bound, e, input)?;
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
