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

mod fit;
mod predict;

pub use fit::{FitReport, FitSettings};

use super::normalizer::Standardizer;
use crate::acting::ActingCache;
use crate::error::{Result, RlError};
use crate::losses::{bounded_log_variance, gaussian_nll};
use drl_autograd::{Scalar, Tape, Tensor, Var};
use drl_nn::init::Rng;
use drl_nn::{Activation, Adam, Bound, Mlp, Optimizer, ParamId, ParamStore, Sequential};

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
    fn forward<S: Scalar>(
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
            let member = match (self.forward(tape, bound, e, x)?, self.logvar_bounds) {
                ((mean, Some(raw)), Some((max_id, min_id))) => {
                    let (max, min) = (bound.var(max_id)?, bound.var(min_id)?);
                    let log_var = bounded_log_variance(tape, raw, max, min)?;
                    gaussian_nll(tape, mean, log_var, y)?
                }
                ((mean, _), _) => tape.mse_loss(mean, y)?,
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
}
