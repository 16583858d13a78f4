//! The uniform replay buffer (Lin 1992; Mnih et al. 2015): a ring of the
//! last `capacity` transitions, stored as structure of arrays and sampled
//! uniformly into reusable batch tensors.
//!
//! `terminated` and `truncated` are stored apart, and `next_obs` is the
//! observation the step really produced (on auto-reset, the final one, not
//! the first of the next episode), so a time-limit cut still bootstraps.

use drl_autograd::{copy_values, Tensor};
use drl_nn::init::Rng;
use rand::Rng as _;

/// One sampled minibatch, in tensors reused from sample to sample.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// `[B, obs_dim]` observations.
    pub obs: Tensor<f32>,
    /// `[B, action_dim]` actions (a discrete action is its index as f32).
    pub actions: Tensor<f32>,
    /// `[B]` rewards (or n-step discounted reward sums).
    pub rewards: Tensor<f32>,
    /// `[B, obs_dim]` observations after the transition.
    pub next_obs: Tensor<f32>,
    /// `[B]` 1.0 where the transition ended in a terminal state.
    pub terminated: Tensor<f32>,
    /// `[B]` the discount to apply to the bootstrap value (γ, or γⁿ for n-step).
    pub discounts: Tensor<f32>,
    /// The buffer slots sampled (for priority updates).
    pub indices: Vec<usize>,
    /// `[B]` importance-sampling weights (all 1 for uniform sampling).
    pub weights: Tensor<f32>,
    /// `[B, A]` the legal actions in each next observation (empty when the
    /// env does not mask its actions).
    pub next_masks: Vec<bool>,
}

impl Batch {
    /// The sampled actions as indices (for discrete action spaces).
    pub fn discrete_actions(&self, out: &mut Vec<usize>) {
        out.clear();
        out.extend(self.actions.data().iter().map(|&a| a as usize));
    }

    fn resize(&mut self, batch: usize, obs_dim: usize, action_dim: usize) {
        let fit = |t: &mut Tensor<f32>, dims: &[usize]| {
            if t.dims() != dims {
                *t = Tensor::zeros(dims).expect("batch dims are at most 2-D");
            }
        };
        fit(&mut self.obs, &[batch, obs_dim]);
        fit(&mut self.next_obs, &[batch, obs_dim]);
        fit(&mut self.actions, &[batch, action_dim]);
        fit(&mut self.rewards, &[batch]);
        fit(&mut self.terminated, &[batch]);
        fit(&mut self.discounts, &[batch]);
        fit(&mut self.weights, &[batch]);
        self.indices.clear();
    }
}

/// One transition as the buffers store it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition<'a> {
    /// The observation the action was chosen on.
    pub obs: &'a [f32],
    /// The action (an index as f32 for a discrete one).
    pub action: &'a [f32],
    /// The reward (the discounted sum of k rewards for a k-step one).
    pub reward: f32,
    /// The observation the step really produced (the final one at an
    /// episode's end).
    pub next_obs: &'a [f32],
    /// Whether it reached a terminal state (no bootstrap).
    pub terminated: bool,
    /// Whether a time limit cut it (still bootstrapped).
    pub truncated: bool,
    /// The factor on the bootstrap value: γ for a one-step transition, γᵏ
    /// for k steps.
    pub discount: f32,
    /// The legal actions in `next_obs`, when the env masks its actions (the
    /// bootstrap maximises over them).
    pub next_mask: Option<&'a [bool]>,
}

/// A fixed-capacity ring of transitions.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    action_dim: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    discounts: Vec<f32>,
    /// Legal actions of each next observation, `[capacity, mask_width]`
    /// (allocated at the first masked transition; empty otherwise).
    next_masks: Vec<bool>,
    mask_width: usize,
    next: usize,
    len: usize,
}

impl ReplayBuffer {
    /// An empty buffer for `capacity` transitions of the given widths,
    /// allocated up front.
    pub fn new(capacity: usize, obs_dim: usize, action_dim: usize) -> ReplayBuffer {
        let capacity = capacity.max(1);
        ReplayBuffer {
            capacity,
            obs_dim,
            action_dim,
            obs: vec![0.0; capacity * obs_dim],
            next_obs: vec![0.0; capacity * obs_dim],
            actions: vec![0.0; capacity * action_dim],
            rewards: vec![0.0; capacity],
            terminated: vec![false; capacity],
            truncated: vec![false; capacity],
            discounts: vec![0.0; capacity],
            next_masks: Vec::new(),
            mask_width: 0,
            next: 0,
            len: 0,
        }
    }

    /// Transitions stored (at most the capacity).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The most transitions it holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Stores one transition, overwriting the oldest when full; returns its
    /// slot.
    pub fn push(&mut self, t: Transition<'_>) -> usize {
        let i = self.next;
        let (o, a) = (self.obs_dim, self.action_dim);
        self.obs[i * o..(i + 1) * o].copy_from_slice(t.obs);
        self.next_obs[i * o..(i + 1) * o].copy_from_slice(t.next_obs);
        self.actions[i * a..(i + 1) * a].copy_from_slice(t.action);
        self.rewards[i] = t.reward;
        self.terminated[i] = t.terminated;
        self.truncated[i] = t.truncated;
        self.discounts[i] = t.discount;
        if let Some(mask) = t.next_mask {
            if self.mask_width == 0 {
                self.mask_width = mask.len();
                self.next_masks = vec![true; self.capacity * mask.len()];
            }
            let w = self.mask_width;
            self.next_masks[i * w..(i + 1) * w].copy_from_slice(mask);
        }
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        i
    }

    /// The slots of the `k` most recent transitions (at most all of them),
    /// oldest first.
    pub fn recent(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        let k = k.min(self.len);
        (0..k).map(move |j| (self.next + self.capacity - k + j) % self.capacity)
    }

    /// Copies the transitions in `slots` (each below [`ReplayBuffer::len`])
    /// into `batch`, in that order.
    pub fn gather_slots(&self, slots: &[usize], batch: &mut Batch) {
        self.prepare(batch, slots.len());
        batch.indices.extend_from_slice(slots);
        self.gather(batch);
    }

    /// Whether slot `i` ended its episode by a time limit (kept for
    /// diagnostics: the targets use `terminated` only).
    pub fn truncated(&self, i: usize) -> bool {
        self.truncated[i]
    }

    /// Fills `batch` with `batch_size` transitions drawn uniformly with
    /// replacement (weights 1).
    pub fn sample(&self, batch_size: usize, rng: &mut Rng, batch: &mut Batch) {
        batch.resize(batch_size, self.obs_dim, self.action_dim);
        for _ in 0..batch_size {
            let i = rng.random_range(0..self.len.max(1));
            batch.indices.push(i);
        }
        self.gather(batch);
        batch.weights.data_mut().fill(1.0);
    }

    /// Copies the transitions at `batch.indices` into the batch tensors.
    pub(crate) fn gather(&self, batch: &mut Batch) {
        let (o, a) = (self.obs_dim, self.action_dim);
        for (k, &i) in batch.indices.iter().enumerate() {
            copy_values(
                &mut batch.obs.data_mut()[k * o..(k + 1) * o],
                &self.obs[i * o..(i + 1) * o],
            );
            copy_values(
                &mut batch.next_obs.data_mut()[k * o..(k + 1) * o],
                &self.next_obs[i * o..(i + 1) * o],
            );
            batch.actions.data_mut()[k * a..(k + 1) * a]
                .copy_from_slice(&self.actions[i * a..(i + 1) * a]);
            batch.rewards.data_mut()[k] = self.rewards[i];
            batch.terminated.data_mut()[k] = f32::from(u8::from(self.terminated[i]));
            batch.discounts.data_mut()[k] = self.discounts[i];
        }
        batch.next_masks.clear();
        let w = self.mask_width;
        for &i in &batch.indices {
            batch
                .next_masks
                .extend_from_slice(&self.next_masks[i * w..(i + 1) * w]);
        }
    }

    /// Resizes `batch` for `batch_size` samples from this buffer.
    pub(crate) fn prepare(&self, batch: &mut Batch, batch_size: usize) {
        batch.resize(batch_size, self.obs_dim, self.action_dim);
    }
}

/// A buffer's filled rows as serde writes and reads them: a buffer of a
/// million rows that holds a thousand saves a thousand.
#[derive(serde::Serialize, serde::Deserialize)]
struct Stored<O> {
    capacity: usize,
    obs_dim: usize,
    action_dim: usize,
    next: usize,
    obs: O,
    next_obs: O,
    actions: O,
    rewards: O,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    discounts: O,
    mask_width: usize,
    next_masks: Vec<bool>,
}

impl serde::Serialize for ReplayBuffer {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let (o, a, n) = (self.obs_dim, self.action_dim, self.len);
        Stored {
            capacity: self.capacity,
            obs_dim: o,
            action_dim: a,
            next: self.next,
            obs: &self.obs[..n * o],
            next_obs: &self.next_obs[..n * o],
            actions: &self.actions[..n * a],
            rewards: &self.rewards[..n],
            terminated: self.terminated[..n].to_vec(),
            truncated: self.truncated[..n].to_vec(),
            discounts: &self.discounts[..n],
            mask_width: self.mask_width,
            next_masks: self.next_masks[..(n * self.mask_width).min(self.next_masks.len())]
                .to_vec(),
        }
        .serialize(serializer)
    }
}

impl<'de> serde::Deserialize<'de> for ReplayBuffer {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let s = Stored::<Vec<f32>>::deserialize(deserializer)?;
        let (o, a, n) = (s.obs_dim, s.action_dim, s.rewards.len());
        let fits = n <= s.capacity
            && (s.next < s.capacity || s.capacity == 0)
            && [s.obs.len(), s.next_obs.len()] == [n * o; 2]
            && s.actions.len() == n * a
            && [s.terminated.len(), s.truncated.len(), s.discounts.len()] == [n; 3]
            && s.next_masks.len() == n * s.mask_width;
        if !fits {
            return Err(D::Error::custom(
                "a replay buffer whose lengths do not fit its capacity and widths",
            ));
        }
        let mut buffer = ReplayBuffer::new(s.capacity, o, a);
        buffer.obs[..n * o].copy_from_slice(&s.obs);
        buffer.next_obs[..n * o].copy_from_slice(&s.next_obs);
        buffer.actions[..n * a].copy_from_slice(&s.actions);
        buffer.rewards[..n].copy_from_slice(&s.rewards);
        buffer.terminated[..n].copy_from_slice(&s.terminated);
        buffer.truncated[..n].copy_from_slice(&s.truncated);
        buffer.discounts[..n].copy_from_slice(&s.discounts);
        if s.mask_width > 0 {
            buffer.mask_width = s.mask_width;
            buffer.next_masks = vec![true; s.capacity * s.mask_width];
            buffer.next_masks[..n * s.mask_width].copy_from_slice(&s.next_masks);
        }
        (buffer.next, buffer.len) = (s.next, n);
        Ok(buffer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ring_overwrites_the_oldest_and_keeps_both_end_flags() {
        let mut buf = ReplayBuffer::new(2, 1, 1);
        for (x, action, terminated, truncated) in [
            (1.0, 0.0, false, false),
            (2.0, 1.0, false, true),
            (3.0, 0.0, true, false),
        ] {
            buf.push(Transition {
                obs: &[x],
                action: &[action],
                reward: x,
                next_obs: &[x + 1.0],
                terminated,
                truncated,
                discount: 0.9,
                next_mask: None,
            });
        }
        assert_eq!(buf.len(), 2);
        let mut batch = Batch::default();
        let mut rng = drl_nn::init::rng(0);
        buf.sample(64, &mut rng, &mut batch);
        for k in 0..64 {
            let obs = batch.obs.data()[k];
            assert!(
                obs == 2.0 || obs == 3.0,
                "slot of the overwritten transition sampled"
            );
            assert_eq!(batch.next_obs.data()[k], obs + 1.0);
            assert_eq!(
                batch.terminated.data()[k],
                if obs == 3.0 { 1.0 } else { 0.0 }
            );
        }
        assert!(buf.truncated(1) && !buf.truncated(0));
    }
}
