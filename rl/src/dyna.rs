//! Dyna-Q's model and planning (Sutton 1990, *Integrated architectures for
//! learning, planning, and reacting based on approximating dynamic
//! programming*; Sutton & Barto 2018, §8.2, the box "Tabular Dyna-Q").
//!
//! Dyna-Q is tabular Q-learning ([`crate::tabular`]) that also learns a
//! model and plans with it. After each real step (S, A, R, S′):
//!
//! 1. direct RL: Q(S, A) ← Q(S, A) + α[R + γ(1 − terminated)·maxₐ Q(S′, a) − Q(S, A)];
//! 2. model learning: Model(S, A) ← (R, S′, terminated), the last outcome
//!    observed (the book assumes a deterministic environment);
//! 3. planning, `n` times ([`Planner::steps`]): S ← a state observed so
//!    far, drawn uniformly; A ← an action taken in S so far, drawn
//!    uniformly; (R, S′, terminated) ← Model(S, A); and the same update as
//!    in 1.
//!
//! The draw in 3 is the book's: a uniform state, then a uniform action
//! among those tried in it (as ShangtongZhang's `chapter08/maze.py`), not
//! a uniform pair. Whether S′ ended the episode is part of the model, so a
//! planned update into the goal does not bootstrap, as the real one does
//! not; a time-limit truncation is not an end (the model records the cell
//! reached). `n = 0` is plain Q-learning. The planning draws come from a
//! generator of their own, so the behaviour policy's draws are the same
//! for every `n`; the model, its order of first visits and that generator
//! travel in the run state, so a resumed run plans as if it had not
//! stopped.

use drl_nn::init::Rng;
use rand::Rng as _;

/// What the model predicts for a state and action: the last outcome seen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Outcome {
    /// The reward R.
    pub reward: f64,
    /// The next state S′.
    pub next_state: usize,
    /// Whether S′ ended the episode (no bootstrap from it).
    pub terminated: bool,
}

/// The deterministic tabular model: Model(s, a) for every pair tried, and
/// the states and actions observed so far in the order first seen (what
/// planning draws from).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Model {
    actions: usize,
    /// Model(s, a), row-major `[states, actions]`.
    outcomes: Vec<Option<Outcome>>,
    /// The states observed, in order of first visit.
    observed: Vec<usize>,
    /// For each state, the actions taken in it, in order of first try.
    tried: Vec<Vec<usize>>,
}

impl Model {
    /// An empty model of `states` states and `actions` actions.
    pub fn new(states: usize, actions: usize) -> Model {
        Model {
            actions,
            outcomes: vec![None; states * actions],
            observed: Vec::new(),
            tried: vec![Vec::new(); states],
        }
    }

    /// Model(s, a) ← `outcome` (replacing what was seen before).
    pub fn record(&mut self, state: usize, action: usize, outcome: Outcome) {
        let slot = &mut self.outcomes[state * self.actions + action];
        if slot.is_none() {
            if self.tried[state].is_empty() {
                self.observed.push(state);
            }
            self.tried[state].push(action);
        }
        *slot = Some(outcome);
    }

    /// Model(s, a), None if `action` was never taken in `state`.
    pub fn outcome(&self, state: usize, action: usize) -> Option<Outcome> {
        self.outcomes[state * self.actions + action]
    }

    /// The states observed so far, in order of first visit.
    pub fn observed_states(&self) -> &[usize] {
        &self.observed
    }

    /// A uniform observed state and a uniform action tried in it (two
    /// draws from `rng`); None while the model is empty.
    pub fn sample(&self, rng: &mut Rng) -> Option<(usize, usize)> {
        if self.observed.is_empty() {
            return None;
        }
        let state = self.observed[rng.random_range(0..self.observed.len())];
        let tried = &self.tried[state];
        Some((state, tried[rng.random_range(0..tried.len())]))
    }
}

/// Dyna-Q's planning: the model, the number of planning updates per real
/// step, and the generator that draws the pairs to update.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Planner {
    /// Planning updates after each real step (`n`).
    pub steps: usize,
    model: Model,
    rng: Rng,
}

impl Planner {
    /// `steps` planning updates per real step on a table of `states` ×
    /// `actions`, drawing from a generator seeded by `seed`.
    pub fn new(steps: usize, states: usize, actions: usize, seed: u64) -> Planner {
        Planner {
            steps,
            model: Model::new(states, actions),
            // Not the behaviour policy's generator: its draws stay those
            // of plain Q-learning.
            rng: drl_nn::init::rng(seed.wrapping_add(0xd1_7a)),
        }
    }

    /// The model learned so far.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Model learning: Model(s, a) ← `outcome`.
    pub fn record(&mut self, state: usize, action: usize, outcome: Outcome) {
        self.model.record(state, action, outcome);
    }

    /// [`Planner::steps`] planning updates of the table `q` (row-major
    /// `[states, actions]`): Q(S, A) ← Q(S, A) + α[R + γ(1 − terminated)·maxₐ Q(S′, a) − Q(S, A)]
    /// on pairs drawn from the model.
    pub fn plan(&mut self, q: &mut [f64], alpha: f64, gamma: f64) -> crate::Result<()> {
        let actions = self.model.actions;
        for i in 0..self.steps {
            if i % 1024 == 1023 {
                crate::interrupt::check()?;
            }
            let Some((s, a)) = self.model.sample(&mut self.rng) else {
                return Ok(());
            };
            let o = self.model.outcome(s, a).expect("sampled pairs were tried");
            let next = &q[o.next_state * actions..(o.next_state + 1) * actions];
            let bootstrap = if o.terminated {
                0.0
            } else {
                crate::tabular::max_value(next)
            };
            let target = o.reward + gamma * bootstrap;
            let value = &mut q[s * actions + a];
            *value += alpha * (target - *value);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(reward: f64, next_state: usize, terminated: bool) -> Outcome {
        Outcome {
            reward,
            next_state,
            terminated,
        }
    }

    #[test]
    fn the_model_keeps_the_last_outcome_and_the_first_visit_order() {
        let mut model = Model::new(3, 2);
        assert_eq!(model.sample(&mut drl_nn::init::rng(0)), None);
        model.record(2, 1, outcome(0.0, 0, false));
        model.record(0, 0, outcome(0.0, 1, false));
        model.record(2, 0, outcome(1.0, 1, true));
        model.record(2, 1, outcome(0.5, 2, false));
        assert_eq!(model.observed_states(), [2, 0]);
        assert_eq!(model.tried[2], [1, 0]);
        assert_eq!(model.outcome(2, 1), Some(outcome(0.5, 2, false)));
        assert_eq!(model.outcome(1, 0), None);
        // Uniform over states first: state 0's one pair is drawn about half
        // the time although it is one of three pairs.
        let mut rng = drl_nn::init::rng(1);
        let draws = 20_000;
        let zero = (0..draws)
            .filter(|_| model.sample(&mut rng).unwrap() == (0, 0))
            .count();
        assert!((zero as f64 / draws as f64 - 0.5).abs() < 0.02, "{zero}");
    }

    /// Two states, two actions, α ½, γ 0.9: by hand.
    #[test]
    fn a_planning_step_is_the_q_learning_update_on_the_model() {
        let mut planner = Planner::new(1, 2, 2, 0);
        // One pair known: (0, 1) -> reward 0, state 1, not terminal.
        planner.record(0, 1, outcome(0.0, 1, false));
        let mut q = vec![0.0, 0.0, 4.0, 2.0];
        planner.plan(&mut q, 0.5, 0.9).unwrap();
        // Q(0, 1) = 0 + ½(0 + 0.9·max(4, 2) − 0) = 1.8.
        assert_eq!(q, [0.0, 1.8, 4.0, 2.0]);
        planner.plan(&mut q, 0.5, 0.9).unwrap();
        assert!((q[1] - (1.8 + 0.5 * (3.6 - 1.8))).abs() < 1e-12);
        // A terminal outcome does not bootstrap.
        let mut planner = Planner::new(3, 2, 2, 0);
        planner.record(1, 0, outcome(1.0, 0, true));
        let mut q = vec![10.0, 10.0, 0.0, 0.0];
        planner.plan(&mut q, 0.5, 0.9).unwrap();
        // Three updates toward 1: 1 − ½³.
        assert_eq!(q, [10.0, 10.0, 0.875, 0.0]);
        // No pairs, no updates.
        let mut empty = Planner::new(5, 2, 2, 0);
        let mut q = vec![1.0; 4];
        empty.plan(&mut q, 0.5, 0.9).unwrap();
        assert_eq!(q, [1.0; 4]);
    }

    #[test]
    fn the_run_state_restores_the_model_and_the_draws() {
        let mut planner = Planner::new(4, 3, 2, 9);
        planner.record(1, 1, outcome(0.0, 2, false));
        planner.record(2, 0, outcome(1.0, 0, true));
        planner.record(1, 0, outcome(0.0, 1, false));
        let mut q = vec![0.5; 6];
        planner.plan(&mut q, 0.1, 0.95).unwrap();
        use crate::persist::Persistent;
        let bytes = planner.to_bytes().unwrap();
        let mut restored = Planner::new(4, 3, 2, 123);
        let decoded = restored.decode(&bytes).unwrap();
        restored.assign(decoded).unwrap();
        assert_eq!(restored.model(), planner.model());
        let (mut a, mut b) = (q.clone(), q);
        planner.plan(&mut a, 0.1, 0.95).unwrap();
        restored.plan(&mut b, 0.1, 0.95).unwrap();
        assert_eq!(a, b);
    }
}
