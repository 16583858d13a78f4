//! What PETS fits and scores its model on, read off its replay buffer:
//! the training set (s, a) → (Δs, r) and the held-out prediction errors.

use super::PetsLearner;
use crate::buffers::Replay;
use crate::error::Result;

impl PetsLearner {
    /// Every stored transition as model inputs (s, features(a)) and targets
    /// (Δs, and r where learned).
    pub(super) fn dataset(&mut self) -> (Vec<f32>, Vec<f32>) {
        let Replay::Uniform(buffer) = &self.replay else {
            unreachable!("PETS keeps a uniform buffer")
        };
        let slots: Vec<usize> = buffer.recent(buffer.len()).collect();
        buffer.gather_slots(&slots, &mut self.batch);
        let (o, f) = (self.obs_dim, self.coding.feature_dim());
        let t = self.ensemble.spec().targets;
        let (mut inputs, mut targets) = (Vec::with_capacity(slots.len() * (o + f)), Vec::new());
        targets.reserve(slots.len() * t);
        let b = &self.batch;
        for k in 0..slots.len() {
            let s = &b.obs.data()[k * o..(k + 1) * o];
            let next = &b.next_obs.data()[k * o..(k + 1) * o];
            inputs.extend_from_slice(s);
            inputs.extend_from_slice(&b.actions.data()[k * f..(k + 1) * f]);
            targets.extend(next.iter().zip(s).map(|(n, x)| n - x));
            if t > o {
                targets.push(b.rewards.data()[k]);
            }
        }
        (inputs, targets)
    }

    /// The current model's RMSE on the `count` newest transitions, one step
    /// ahead and `k` steps ahead open loop along the actions taken (windows
    /// within one episode only); NaN where no window fits.
    pub(super) fn prediction_errors(&mut self, count: usize, k: usize) -> Result<(f64, f64)> {
        let Replay::Uniform(buffer) = &self.replay else {
            unreachable!("PETS keeps a uniform buffer")
        };
        let slots: Vec<usize> = buffer.recent(count).collect();
        let ended: Vec<bool> = slots.iter().map(|&i| buffer.truncated(i)).collect();
        buffer.gather_slots(&slots, &mut self.batch);
        let (o, f) = (self.obs_dim, self.coding.feature_dim());
        let b = &self.batch;
        let done: Vec<bool> = (0..slots.len())
            .map(|j| ended[j] || b.terminated.data()[j] > 0.5)
            .collect();
        let obs = b.obs.data().to_vec();
        let next_obs = b.next_obs.data().to_vec();
        let actions = b.actions.data().to_vec();
        let mut errors = [f64::NAN; 2];
        for (slot, horizon) in [1, k].into_iter().enumerate() {
            // Windows t..t+horizon with no episode end before their last step.
            let starts: Vec<usize> = (0..slots.len().saturating_sub(horizon - 1))
                .filter(|&t| !done[t..t + horizon - 1].iter().any(|&d| d))
                .collect();
            if starts.is_empty() {
                continue;
            }
            let mut state: Vec<f32> = starts
                .iter()
                .flat_map(|&t| obs[t * o..(t + 1) * o].iter().copied())
                .collect();
            let t_dim = self.ensemble.spec().targets;
            let mut inputs = vec![0.0; starts.len() * (o + f)];
            let mut delta = vec![0.0; starts.len() * t_dim];
            for step in 0..horizon {
                for (w, &t) in starts.iter().enumerate() {
                    let row = &mut inputs[w * (o + f)..(w + 1) * (o + f)];
                    row[..o].copy_from_slice(&state[w * o..(w + 1) * o]);
                    row[o..].copy_from_slice(&actions[(t + step) * f..(t + step + 1) * f]);
                }
                self.ensemble.mean_prediction(&inputs, &mut delta)?;
                for w in 0..starts.len() {
                    for j in 0..o {
                        state[w * o + j] += delta[w * t_dim + j];
                    }
                }
            }
            let squares: f64 = starts
                .iter()
                .enumerate()
                .flat_map(|(w, &t)| {
                    let real = &next_obs[(t + horizon - 1) * o..(t + horizon) * o];
                    let predicted = &state[w * o..(w + 1) * o];
                    real.iter()
                        .zip(predicted)
                        .map(|(r, p)| f64::from(r - p).powi(2))
                        .collect::<Vec<_>>()
                })
                .sum();
            errors[slot] = (squares / (starts.len() * o) as f64).sqrt();
        }
        Ok((errors[0], errors[1]))
    }
}
