//! The tabular level of a hierarchy: a Q table over one-hot inputs,
//! learned by Watkins's Q-learning on every transition as it comes,
//!
//! ```text
//! Q(s, c) ← Q(s, c) + α·[r + γ·(1 − done)·max_c′ Q(s′, c′) − Q(s, c)]
//! ```
//!
//! An input is a concatenation of one-hot blocks (the meta-controller's:
//! the state; the controller's: the state, then the goal), indexed in mixed
//! radix. Hierarchical Q-learning with two such levels is h-DQN with the
//! networks taken out, for teaching.

use super::q_level::Level;
use crate::error::{Result, RlError};
use crate::exploration::argmax;
use crate::persist::Persist;
use drl_autograd::Tensor;
use drl_nn::init::Rng;
use drl_nn::{ParamId, ParamStore};

/// A Q table over inputs of one-hot blocks (see the module doc).
pub struct TabularLevel {
    blocks: Vec<usize>,
    choices: usize,
    alpha: f64,
    gamma: f64,
    store: ParamStore<f32>,
    q: ParamId,
}

impl TabularLevel {
    /// A zero table for inputs made of one-hot blocks of the given sizes,
    /// choosing among `choices`, with step size `alpha` and discount `gamma`.
    pub fn new(blocks: &[usize], choices: usize, alpha: f64, gamma: f64) -> Result<TabularLevel> {
        let rows: usize = blocks.iter().product();
        let cells = rows.checked_mul(choices).filter(|&c| c > 0 && c <= 1 << 26);
        if cells.is_none() {
            return Err(RlError::Config {
                key: "observation".into(),
                message: format!(
                    "a Q table of {rows} inputs × {choices} choices is empty or too big"
                ),
            });
        }
        let mut store = ParamStore::new();
        let q = store.add("q", Tensor::zeros(&[rows, choices])?)?;
        Ok(TabularLevel {
            blocks: blocks.to_vec(),
            choices,
            alpha,
            gamma,
            store,
            q,
        })
    }

    /// The table row of `input`: each block's hot index, in mixed radix.
    fn row(&self, input: &[f32]) -> usize {
        let mut row = 0;
        let mut start = 0;
        for &size in &self.blocks {
            row = row * size + argmax(&input[start..start + size]);
            start += size;
        }
        row
    }

    /// Q(s, ·) of table row `row` (the table is this level's own, so its
    /// id always resolves).
    fn values(&self, row: usize) -> &[f32] {
        let cells = row * self.choices..(row + 1) * self.choices;
        self.store
            .value(self.q)
            .map_or(&[][..], |t| &t.data()[cells])
    }
}

impl Level for TabularLevel {
    fn choices(&self) -> usize {
        self.choices
    }

    fn greedy(&mut self, input: &[f32]) -> Result<usize> {
        Ok(argmax(self.values(self.row(input))))
    }

    /// The Q-learning update, at once.
    fn push(&mut self, input: &[f32], choice: usize, reward: f64, next: &[f32], terminated: bool) {
        let (row, next_row) = (self.row(input), self.row(next));
        let best_next = self
            .values(next_row)
            .iter()
            .copied()
            .fold(f32::NEG_INFINITY, f32::max);
        let bootstrap = if terminated {
            0.0
        } else {
            self.gamma * f64::from(best_next)
        };
        let cell = row * self.choices + choice;
        if let Ok(param) = self.store.param_mut(self.q) {
            let q = &mut param.value_mut()[cell];
            *q += (self.alpha * (reward + bootstrap - f64::from(*q))) as f32;
        }
    }

    fn learn(&mut self, _rng: &mut Rng) -> Result<Option<(f64, f64)>> {
        Ok(None)
    }

    fn persist<'a>(&'a mut self, prefix: &'a str, _target_prefix: &'a str) -> Persist<'a> {
        Persist::new().network(prefix, &mut self.store, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_mixed_radix_and_updates_are_q_learning() {
        let mut level = TabularLevel::new(&[3, 2], 2, 0.5, 0.9).unwrap();
        let input = |s: usize, g: usize| {
            let mut v = vec![0.0; 5];
            v[s] = 1.0;
            v[3 + g] = 1.0;
            v
        };
        assert_eq!(level.row(&input(2, 1)), 5);
        assert_eq!(level.row(&input(1, 0)), 2);
        level.push(&input(0, 0), 1, 1.0, &input(1, 0), true);
        assert_eq!(level.values(0), [0.0, 0.5]);
        // Bootstraps from the best next value unless terminated.
        level.push(&input(2, 1), 0, 0.0, &input(0, 0), false);
        assert!((level.values(5)[0] - 0.5 * 0.9 * 0.5).abs() < 1e-7);
        assert_eq!(level.greedy(&input(0, 0)).unwrap(), 1);
    }
}
