//! The continuous-control networks of DDPG, TD3 and SAC: the deterministic
//! actor and the Q(s, a) critics (one, or the twin pair), and the small
//! readers of their outputs the agents log.

use crate::buffers::Batch;
use crate::config::out_of_range;
use crate::error::Result;
use crate::memory::mlp_params;
use drl_autograd::Tensor;
use drl_autograd::{Tape, Var};
use drl_nn::init::Rng;
use drl_nn::{Activation, Bound, Mlp, Optimizer, ParamStore, Sequential};

/// The deterministic actor of DDPG and TD3: an MLP from observations to
/// D actions, ReLU between hidden layers and tanh on the output, so actions
/// are in [−1, 1] (CleanRL's `Actor` before its rescaling).
pub fn deterministic_actor(
    obs_dim: usize,
    action_dim: usize,
    hidden: &[usize],
    store: &mut ParamStore<f32>,
    rng: &mut Rng,
) -> Result<Sequential> {
    let mut sizes = vec![obs_dim];
    sizes.extend(hidden);
    sizes.push(action_dim);
    let bytes = mlp_params(&sizes).and_then(|p| p.checked_mul(20));
    crate::memory::check("actor", "net_arch", bytes)?;
    Ok(Mlp::new(&sizes, Activation::Relu)
        .output_activation(Activation::Tanh)
        .build(store, "", rng)?)
}

/// One Q(s, a) network, or the twin pair, in one store (`qf1.*`, `qf2.*`).
#[derive(Clone)]
pub struct Critics {
    /// The parameters of every critic.
    pub store: ParamStore<f32>,
    qf1: Sequential,
    qf2: Option<Sequential>,
}

impl Critics {
    /// `n` critics (1 or 2), MLPs [obs_dim + action_dim, hidden…, 1] with ReLU.
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        hidden: &[usize],
        n: usize,
        rng: &mut Rng,
    ) -> Result<Critics> {
        if !(1..=2).contains(&n) {
            return Err(out_of_range(
                "n_critics",
                format!("must be 1 or 2, got {n}"),
            ));
        }
        let mut sizes = vec![obs_dim + action_dim];
        sizes.extend(hidden);
        sizes.push(1);
        let bytes = mlp_params(&sizes).and_then(|p| p.checked_mul(40));
        crate::memory::check("critics", "net_arch", bytes)?;
        let mut store = ParamStore::new();
        let qf1 = Mlp::new(&sizes, Activation::Relu).build(&mut store, "qf1.", rng)?;
        let qf2 = if n == 2 {
            Some(Mlp::new(&sizes, Activation::Relu).build(&mut store, "qf2.", rng)?)
        } else {
            None
        };
        Ok(Critics { store, qf1, qf2 })
    }

    /// Whether there are two critics.
    pub fn twin(&self) -> bool {
        self.qf2.is_some()
    }

    /// Q₁(s, a) and, for a twin pair, Q₂(s, a), each `[B]`, for `obs`
    /// `[B, obs_dim]` and `action` `[B, D]`.
    pub fn forward(
        &self,
        tape: &mut Tape<f32>,
        bound: &Bound,
        obs: Var,
        action: Var,
    ) -> Result<(Var, Option<Var>)> {
        let x = tape.concat(&[obs, action], 1)?;
        let q1 = q_values(&self.qf1, tape, bound, x)?;
        let q2 = match &self.qf2 {
            Some(net) => Some(q_values(net, tape, bound, x)?),
            None => None,
        };
        Ok((q1, q2))
    }

    /// Q₁(s, a) `[B]` alone (TD3's and DDPG's actor objective), without
    /// the second critic's forward pass.
    pub fn q1(&self, tape: &mut Tape<f32>, bound: &Bound, obs: Var, action: Var) -> Result<Var> {
        let x = tape.concat(&[obs, action], 1)?;
        q_values(&self.qf1, tape, bound, x)
    }

    /// One regression step of every critic toward the targets `y` `[B]` of a
    /// replayed batch: minimises Σᵢ mean_B (Qᵢ(s, a) − y)² and steps
    /// `optimizer`. Returns (loss, mean Q₁(s, a)).
    pub(crate) fn regress(
        &mut self,
        tape: &mut Tape<f32>,
        bound: &mut Bound,
        batch: &Batch,
        targets: &Tensor<f32>,
        optimizer: &mut dyn Optimizer<f32>,
    ) -> Result<(f64, f64)> {
        tape.reset();
        self.store.bind_into(tape, bound);
        let obs = tape.input(&batch.obs);
        let actions = tape.input(&batch.actions);
        let y = tape.input(targets);
        let (q1, q2) = self.forward(tape, bound, obs, actions)?;
        let mut loss = tape.mse_loss(q1, y)?;
        if let Some(q2) = q2 {
            let l2 = tape.mse_loss(q2, y)?;
            loss = tape.add(loss, l2)?;
        }
        let value = scalar(tape, loss)?;
        let mean_q = mean_of(tape, q1)?;
        tape.backward(loss)?;
        self.store.take_grads(tape, bound)?;
        optimizer.step(&mut self.store)?;
        Ok((value, mean_q))
    }

    /// min(Q₁, Q₂) of a twin pair (the clipped double-Q estimate of TD3 and
    /// SAC), or Q₁ alone.
    pub fn min_q(&self, tape: &mut Tape<f32>, bound: &Bound, obs: Var, action: Var) -> Result<Var> {
        match self.forward(tape, bound, obs, action)? {
            (q1, Some(q2)) => Ok(tape.minimum(q1, q2)?),
            (q1, None) => Ok(q1),
        }
    }
}

/// A Q network's outputs on `[s, a]` rows `x`, as `[B]`.
fn q_values(net: &Sequential, tape: &mut Tape<f32>, bound: &Bound, x: Var) -> Result<Var> {
    let q = net.forward(tape, bound, x)?;
    Ok(tape.reshape(q, &[-1])?)
}

/// The mean of a `[B]` var's values.
pub(crate) fn mean_of(tape: &Tape<f32>, v: Var) -> Result<f64> {
    let data = tape.value(v)?.data();
    Ok(data.iter().map(|&x| f64::from(x)).sum::<f64>() / data.len().max(1) as f64)
}

/// The value of a 0-d var.
pub(crate) fn scalar(tape: &Tape<f32>, v: Var) -> Result<f64> {
    Ok(f64::from(tape.value(v)?.data()[0]))
}
