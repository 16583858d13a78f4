//! Bootstrap targets of the value-based agents and of the continuous-control critics.
//!
//! Every target masks the bootstrap with `terminated` alone: a transition cut
//! by a time limit (`truncated`) still bootstraps from its next state, since
//! that state is not terminal (Pardo et al. 2018, "Time Limits in
//! Reinforcement Learning").

use crate::buffers::Batch;
use crate::error::Result;
use crate::networks::Network;
use drl_autograd::{Scalar, Tape, Tensor};
use drl_nn::{Bound, ParamStore};

/// DQN (Mnih et al. 2015): y = r + γ(1 − terminated)·maxₐ Q_target(s′, a),
/// with `q_next_target` row-major `[B, A]` and γ per transition.
pub fn dqn_targets<S: Scalar>(
    rewards: &[S],
    terminated: &[S],
    discounts: &[S],
    q_next_target: &[S],
    out: &mut [S],
) {
    let actions = (q_next_target.len() / rewards.len().max(1)).max(1);
    for (y, row) in out.iter_mut().zip(q_next_target.chunks_exact(actions)) {
        *y = row[1..].iter().fold(row[0], |m, &v| m.max(v));
    }
    bootstrap_in_place(rewards, terminated, discounts, out);
}

/// Double DQN (van Hasselt, Guez & Silver 2016): the online net picks the
/// action, the target net values it:
/// y = r + γ(1 − terminated)·Q_target(s′, argmaxₐ Q_online(s′, a)).
pub fn double_dqn_targets<S: Scalar>(
    rewards: &[S],
    terminated: &[S],
    discounts: &[S],
    q_next_target: &[S],
    q_next_online: &[S],
    out: &mut [S],
) {
    let actions = (q_next_target.len() / rewards.len().max(1)).max(1);
    let rows = q_next_target
        .chunks_exact(actions)
        .zip(q_next_online.chunks_exact(actions));
    for (y, (target, online)) in out.iter_mut().zip(rows) {
        // The first of equal maxima, as torch.argmax.
        let pick = (1..actions).fold(0, |p, a| if online[a] > online[p] { a } else { p });
        *y = target[pick];
    }
    bootstrap_in_place(rewards, terminated, discounts, out);
}

/// The one-step target of the continuous-control critics (DDPG, TD3, SAC):
/// y = r + γ(1 − terminated)·V(s′), where `next_values` already holds
/// V(s′) — Q_target(s′, a′) (DDPG), min of the twin targets (TD3), or that
/// minus α·log π(a′|s′) (SAC).
pub fn bootstrap_targets<S: Scalar>(
    rewards: &[S],
    terminated: &[S],
    discounts: &[S],
    next_values: &[S],
    out: &mut [S],
) {
    out.copy_from_slice(&next_values[..out.len()]);
    bootstrap_in_place(rewards, terminated, discounts, out);
}

/// y = r + γ(1 − terminated)·V(s′), with V(s′) in `values` on entry and y
/// there on return: the one rule every target above ends in.
fn bootstrap_in_place<S: Scalar>(
    rewards: &[S],
    terminated: &[S],
    discounts: &[S],
    values: &mut [S],
) {
    for (b, v) in values.iter_mut().enumerate() {
        *v = rewards[b] + discounts[b] * (S::ONE - terminated[b]) * *v;
    }
}

/// n-step targets over one trajectory: for each t, the discounted sum of up
/// to n rewards r_t … r_m (stopping after a terminal step or at the end of
/// the data), plus γ^(m−t+1)·(1 − terminated_m)·V(s_{m+1}) from
/// `next_values[m]`.
pub fn nstep_targets(
    rewards: &[f64],
    terminated: &[bool],
    next_values: &[f64],
    n: usize,
    gamma: f64,
    out: &mut [f64],
) {
    let len = rewards.len();
    for (t, y) in out.iter_mut().enumerate() {
        let mut g = 0.0;
        let mut discount = 1.0;
        let mut m = t;
        for j in t..(t + n).min(len) {
            g += discount * rewards[j];
            discount *= gamma;
            m = j;
            if terminated[j] {
                break;
            }
        }
        let bootstrap = if terminated[m] { 0.0 } else { next_values[m] };
        *y = g + discount * bootstrap;
    }
}

/// Turns a stream of one-step transitions of one env into n-step ones:
/// push each step, and complete transitions (first observation, first
/// action, discounted reward sum, the observation n steps later, whether a
/// terminal state was reached, and the bootstrap discount γᵏ) come out as
/// the window fills or the episode ends.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct NStepWindow {
    n: usize,
    gamma: f64,
    obs_dim: usize,
    action_dim: usize,
    obs: std::collections::VecDeque<Vec<f32>>,
    actions: std::collections::VecDeque<Vec<f32>>,
    rewards: std::collections::VecDeque<f64>,
}

/// One n-step transition from [`NStepWindow`].
#[derive(Debug, Clone, PartialEq)]
pub struct NStepTransition {
    /// The observation the window starts at.
    pub obs: Vec<f32>,
    /// The action taken there.
    pub action: Vec<f32>,
    /// Σ_{j<k} γʲ r_{t+j}.
    pub reward: f64,
    /// The observation after the k-th step.
    pub next_obs: Vec<f32>,
    /// Whether the k-th step reached a terminal state.
    pub terminated: bool,
    /// Whether the k-th step was cut by a time limit.
    pub truncated: bool,
    /// γᵏ, the factor on the bootstrap value.
    pub discount: f64,
}

impl NStepTransition {
    /// The transition as the replay buffers store it.
    pub fn as_stored(&self) -> crate::buffers::Transition<'_> {
        crate::buffers::Transition {
            obs: &self.obs,
            action: &self.action,
            reward: self.reward as f32,
            next_obs: &self.next_obs,
            terminated: self.terminated,
            truncated: self.truncated,
            discount: self.discount as f32,
            next_mask: None,
        }
    }
}

impl NStepWindow {
    /// A window of `n ≥ 1` steps for discount γ.
    pub fn new(n: usize, gamma: f64, obs_dim: usize, action_dim: usize) -> NStepWindow {
        NStepWindow {
            n: n.max(1),
            gamma,
            obs_dim,
            action_dim,
            obs: Default::default(),
            actions: Default::default(),
            rewards: Default::default(),
        }
    }

    /// Adds one step and appends the transitions it completes to `out`.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        obs: &[f32],
        action: &[f32],
        reward: f64,
        next_obs: &[f32],
        terminated: bool,
        truncated: bool,
        out: &mut Vec<NStepTransition>,
    ) {
        debug_assert_eq!(obs.len(), self.obs_dim);
        debug_assert_eq!(action.len(), self.action_dim);
        self.obs.push_back(obs.to_vec());
        self.actions.push_back(action.to_vec());
        self.rewards.push_back(reward);
        let done = terminated || truncated;
        while self.rewards.len() >= self.n || (done && !self.rewards.is_empty()) {
            let k = self.rewards.len().min(self.n);
            let mut g = 0.0;
            let mut discount = 1.0;
            for r in self.rewards.iter().take(k) {
                g += discount * r;
                discount *= self.gamma;
            }
            out.push(NStepTransition {
                obs: self.obs.pop_front().unwrap_or_default(),
                action: self.actions.pop_front().unwrap_or_default(),
                reward: g,
                next_obs: next_obs.to_vec(),
                terminated: terminated && k == self.rewards.len(),
                truncated: truncated && k == self.rewards.len(),
                discount,
            });
            self.rewards.pop_front();
            if !done {
                break;
            }
        }
    }
}

/// [`bootstrap_targets`] of a replayed batch: y = r + γ·(1 − terminated)·V(s′)
/// for the next-state values `next_values` (the off-policy critics' targets).
pub fn batch_targets(batch: &Batch, next_values: &[f32], out: &mut Tensor<f32>) {
    bootstrap_targets(
        batch.rewards.data(),
        batch.terminated.data(),
        batch.discounts.data(),
        next_values,
        out.data_mut(),
    );
}

/// DQN's targets for a replayed batch, computed on an inference tape (they
/// are constants of the update): y = r + γᵏ·(1 − terminated)·Q_θ⁻(s′, a′)
/// with a′ = argmax Q_θ⁻ (DQN) or argmax Q_θ (Double DQN).
pub struct QTargets {
    tape: Tape<f32>,
    bound: Bound,
    next_target: Vec<f32>,
    next_online: Vec<f32>,
    /// The targets of the last [`QTargets::compute`], `[B, 1]`.
    pub y: Tensor<f32>,
}

/// Sets the Q values of illegal actions (`legal`, one flag per value; none:
/// all legal) to the lowest f32, so that no maximum picks them (and a row
/// with no legal action stays finite).
fn mask_out(q: &mut [f32], legal: &[bool]) {
    for (v, &l) in q.iter_mut().zip(legal) {
        if !l {
            *v = f32::MIN;
        }
    }
}

impl QTargets {
    /// Buffers for batches of `batch_size`.
    pub fn new(batch_size: usize) -> Result<QTargets> {
        Ok(QTargets {
            tape: Tape::inference(),
            bound: Bound::new(),
            next_target: Vec::new(),
            next_online: Vec::new(),
            y: Tensor::zeros(&[batch_size, 1])?,
        })
    }

    /// Q values of `obs` under `store`'s parameters of `net`, into `out`.
    fn q_of(
        &mut self,
        net: &Network,
        store: &ParamStore<f32>,
        obs: &Tensor<f32>,
    ) -> Result<Vec<f32>> {
        let tape = &mut self.tape;
        tape.reset();
        store.bind_into(tape, &mut self.bound);
        let x = tape.input(obs);
        let q = net.forward(tape, &self.bound, x)?;
        Ok(tape.value(q)?.data().to_vec())
    }

    /// The targets of `batch` into [`QTargets::y`]; where the batch has
    /// next-state masks, the maximum (and Double DQN's argmax) runs over
    /// the legal next actions only.
    pub fn compute(
        &mut self,
        net: &Network,
        online: &ParamStore<f32>,
        target: &ParamStore<f32>,
        batch: &Batch,
        double_q: bool,
    ) -> Result<&Tensor<f32>> {
        self.next_target = self.q_of(net, target, &batch.next_obs)?;
        mask_out(&mut self.next_target, &batch.next_masks);
        let (r, term, disc) = (
            batch.rewards.data(),
            batch.terminated.data(),
            batch.discounts.data(),
        );
        if double_q {
            self.next_online = self.q_of(net, online, &batch.next_obs)?;
            mask_out(&mut self.next_online, &batch.next_masks);
            double_dqn_targets(
                r,
                term,
                disc,
                &self.next_target,
                &self.next_online,
                self.y.data_mut(),
            );
        } else {
            dqn_targets(r, term, disc, &self.next_target, self.y.data_mut());
        }
        Ok(&self.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_next_actions_are_left_out_of_the_bootstrap_maximum() {
        let mut q = vec![5.0, 1.0, 2.0, -1.0, 7.0, 0.0];
        mask_out(&mut q, &[false, true, true, true, false, true]);
        let y = &mut [0.0f32; 2];
        dqn_targets(&[0.0, 1.0], &[0.0, 0.0], &[0.5, 0.5], &q, y);
        // max over {1, 2} and over {−1, 0}: 2 and 0.
        assert_eq!(y, &[1.0, 1.0]);
    }

    #[test]
    fn bootstrap_targets_cut_only_at_termination() {
        let (r, t, d, v) = ([1.0, -2.0], [0.0, 1.0], [0.5, 0.5], [4.0, 4.0]);
        let mut y = [0.0; 2];
        bootstrap_targets(&r, &t, &d, &v, &mut y);
        assert_eq!(y, [3.0, -2.0]);
    }

    #[test]
    fn double_dqn_equals_dqn_when_the_nets_agree() {
        let q = [1.0, 3.0, 2.0, -1.0, -2.0, 0.5];
        let (r, t, d) = ([1.0, 0.5], [0.0, 1.0], [0.99, 0.99]);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        dqn_targets(&r, &t, &d, &q, &mut a);
        double_dqn_targets(&r, &t, &d, &q, &q, &mut b);
        assert_eq!(a, b);
        assert_eq!(a, [1.0 + 0.99 * 3.0, 0.5]);
    }

    #[test]
    fn the_n_step_window_discounts_and_stops_at_the_episode_end() {
        let mut w = NStepWindow::new(3, 0.5, 1, 1);
        let mut out = Vec::new();
        w.push(&[0.0], &[0.0], 1.0, &[1.0], false, false, &mut out);
        w.push(&[1.0], &[0.0], 1.0, &[2.0], false, false, &mut out);
        assert!(out.is_empty());
        w.push(&[2.0], &[0.0], 1.0, &[3.0], false, false, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(
            (out[0].reward, out[0].discount, out[0].next_obs[0]),
            (1.75, 0.125, 3.0)
        );
        w.push(&[3.0], &[0.0], 4.0, &[4.0], true, false, &mut out);
        // The episode ends: the windows starting at 1, 2 and 3 all close at the terminal obs 4.
        assert_eq!(out.len(), 4);
        assert_eq!(out[1].obs[0], 1.0);
        assert_eq!(out[1].reward, 1.0 + 0.5 + 0.25 * 4.0);
        assert!(out
            .iter()
            .skip(1)
            .all(|t| t.terminated && t.next_obs[0] == 4.0));
        assert_eq!(out[3].reward, 4.0);
        assert_eq!(out[3].discount, 0.5);
    }
}
