//! Proportional prioritized experience replay (Schaul, Quan, Antonoglou &
//! Silver 2016, "Prioritized Experience Replay").
//!
//! Transition i is drawn with probability P(i) = p_iᵅ / Σ_k p_kᵅ, where
//! p_i = |δ_i| + ε is its last TD error; a new transition enters at the
//! largest priority seen so far, so it is replayed at least once soon. The
//! bias of non-uniform sampling is corrected by importance weights
//! w_i = (N·P(i))^(−β) / max_j w_j, with β annealed from β₀ to 1 over
//! training; the max runs over the whole buffer (as OpenAI baselines), i.e.
//! w_i = (p_iᵅ / min_j p_jᵅ)^(−β). The batch is drawn stratified: one draw
//! from each of B equal slices of the total priority mass.

use super::replay::{Batch, ReplayBuffer, Transition};
use super::sum_tree::SumTree;
use drl_nn::init::{uniform01, Rng};

/// The α, β and ε of prioritized replay.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PrioritySettings {
    /// How strongly priorities shape sampling (0: uniform). Paper: 0.6.
    pub alpha: f64,
    /// The importance-weight exponent at the start of training. Paper: 0.4.
    pub beta_start: f64,
    /// Added to |δ| so no transition gets probability 0.
    pub epsilon: f64,
}

impl Default for PrioritySettings {
    fn default() -> Self {
        PrioritySettings {
            alpha: 0.6,
            beta_start: 0.4,
            epsilon: 1e-6,
        }
    }
}

/// A replay buffer with proportional prioritized sampling.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PrioritizedReplayBuffer {
    buffer: ReplayBuffer,
    tree: SumTree,
    settings: PrioritySettings,
    max_priority: f64,
}

impl PrioritizedReplayBuffer {
    /// An empty buffer (see [`ReplayBuffer::new`]).
    pub fn new(
        capacity: usize,
        obs_dim: usize,
        action_dim: usize,
        settings: PrioritySettings,
    ) -> Self {
        PrioritizedReplayBuffer {
            buffer: ReplayBuffer::new(capacity, obs_dim, action_dim),
            tree: SumTree::new(capacity),
            settings,
            max_priority: 1.0,
        }
    }

    /// The underlying storage.
    pub fn storage(&self) -> &ReplayBuffer {
        &self.buffer
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.buffer.len()
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.buffer.is_empty()
    }

    /// Stores a transition at the largest priority seen so far.
    pub fn push(&mut self, t: Transition<'_>) -> usize {
        let i = self.buffer.push(t);
        self.tree
            .set(i, self.max_priority.powf(self.settings.alpha));
        i
    }

    /// The probability with which slot `i` is drawn.
    pub fn probability(&self, i: usize) -> f64 {
        self.tree.get(i) / self.tree.total()
    }

    /// Draws `batch_size` transitions (stratified by priority mass) and
    /// fills their importance weights for exponent `beta`.
    pub fn sample(&self, batch_size: usize, beta: f64, rng: &mut Rng, batch: &mut Batch) {
        self.buffer.prepare(batch, batch_size);
        let total = self.tree.total();
        let segment = total / batch_size as f64;
        for k in 0..batch_size {
            let mass = (segment * (k as f64 + uniform01(rng))).min(total * (1.0 - f64::EPSILON));
            let i = self
                .tree
                .find(mass)
                .min(self.buffer.len().saturating_sub(1));
            batch.indices.push(i);
        }
        self.buffer.gather(batch);
        for (w, &i) in batch.weights.data_mut().iter_mut().zip(&batch.indices) {
            *w = self.importance_weight(i, beta) as f32;
        }
    }

    /// The importance weight of slot `i`, (N·P(i))^(−β) divided by the
    /// largest over the buffer: (p_iᵅ / min_j p_jᵅ)^(−β).
    pub fn importance_weight(&self, i: usize, beta: f64) -> f64 {
        (self.tree.get(i) / self.tree.min()).powf(-beta)
    }

    /// Sets the priorities of sampled slots from their new TD errors:
    /// p = |δ| + ε.
    pub fn update_priorities(&mut self, indices: &[usize], td_errors: &[f32]) {
        for (&i, &delta) in indices.iter().zip(td_errors) {
            let p = f64::from(delta.abs()) + self.settings.epsilon;
            self.max_priority = self.max_priority.max(p);
            self.tree.set(i, p.powf(self.settings.alpha));
        }
    }
}

/// β at `step` of `total`, annealed linearly from `beta_start` to 1.
pub fn annealed_beta(beta_start: f64, step: u64, total: u64) -> f64 {
    let frac = (step as f64 / total.max(1) as f64).min(1.0);
    beta_start + frac * (1.0 - beta_start)
}
