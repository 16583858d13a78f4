//! `StochasticMDP-v0`: the discrete stochastic decision process of
//! Kulkarni, Narasimhan, Saeedi & Tenenbaum 2016, *Hierarchical Deep
//! Reinforcement Learning: Integrating Temporal Abstraction and Intrinsic
//! Motivation* (h-DQN), experiment 1.
//!
//! Six states `s1 … s6` (indices `0 … 5`) in a row; every episode starts in
//! `s2`. Actions:
//!
//! | action | move |
//! |---|---|
//! | [`LEFT`] = 0 | one state left, always |
//! | [`RIGHT`] = 1 | one state right with probability ½, one state left otherwise |
//!
//! Entering `s1` ends the episode (terminated) and pays [`VISITED_REWARD`]
//! = 1 if `s6` was visited during the episode, [`UNVISITED_REWARD`] = 0.01
//! otherwise; every other step pays 0. The paper leaves the right edge
//! open; here, as in the reference implementation the h-DQN ports copy
//! (EthanMacdonald/h-DQN `StochasticMDPEnv`: `if random() < 0.5 and state
//! < 6: state += 1 else: state -= 1`), "right" in `s6` moves to `s5` with
//! probability 1. (The edge does not change the undiscounted optimum: once
//! `s6` is visited, every continuation ends in `s1` with reward 1.)
//!
//! The observation is the one-hot encoding of the current state, `Box(6)`
//! in `[0, 1]`; whether `s6` was visited is *not* observed, which is what
//! makes the task hard for a flat agent and easy for one that sets `s6` as
//! a subgoal. The physical state is `[state index, visited flag]` as
//! `f64`. Each "right" taken in `s2 … s5` draws one `next_double() < 0.5`
//! from the env's PCG64 generator; nothing else draws, so `reset(seed)`
//! reseeds only that. A step taken in `s1` (after termination, without a
//! reset) stays there, pays 0 and reports `terminated` again.
//!
//! Registered as `StochasticMDP-v0` with a [`MAX_EPISODE_STEPS`] = 100
//! step limit, so that evaluating a policy that never goes left ends.
//!
//! **The optimum.** Over the state augmented with the visited flag,
//! [`optimal_values`] runs value iteration. Undiscounted, once `s6` is
//! visited the value of every state is 1 (walk left). Before, "right" is
//! best everywhere and makes a fair random walk on `s1 … s6`; by the
//! gambler's ruin it reaches `s6` before `s1` from `s_k` with probability
//! `(k − 1)/5`, so `V(s_k, unvisited) = 0.01 + 0.99·(k − 1)/5` and the
//! optimal return from the start `s2` is `0.2·1 + 0.8·0.01 = 0.208`
//! exactly. Under the 100-step limit the optimum is smaller by the chance
//! that the walk is still undecided near step 95: `optimal_values(1.0,
//! 100)` gives `0.208 − 7.14·10⁻¹⁰` (the same in exact rational arithmetic).

use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::rng::EnvRng;
use crate::snapshot::{Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, state_values, whole_below, Space};

/// The number of states, `s1 … s6`.
pub const NUM_STATES: usize = 6;
/// The index of `s1`, the terminal state.
pub const TERMINAL_STATE: usize = 0;
/// The index of `s2`, where every episode starts.
pub const START_STATE: usize = 1;
/// The index of `s6`, the far end whose visit raises the final reward.
pub const FAR_STATE: usize = NUM_STATES - 1;

/// Move one state left (deterministic).
pub const LEFT: usize = 0;
/// Move one state right with probability [`RIGHT_SUCCESS_PROBABILITY`],
/// one state left otherwise.
pub const RIGHT: usize = 1;
/// The number of actions.
pub const NUM_ACTIONS: usize = 2;

/// The probability that "right" moves right (in `s2 … s5`).
pub const RIGHT_SUCCESS_PROBABILITY: f64 = 0.5;
/// The reward for entering `s1` after visiting `s6`.
pub const VISITED_REWARD: f64 = 1.0;
/// The reward for entering `s1` without having visited `s6`.
pub const UNVISITED_REWARD: f64 = 0.01;
/// The time limit of the registered `StochasticMDP-v0`.
pub const MAX_EPISODE_STEPS: usize = 100;

/// One outcome of an action in the augmented state: probability, next
/// state, reward, whether it ends the episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Its probability.
    pub probability: f64,
    /// The next state index.
    pub next_state: usize,
    /// Whether `s6` has been visited after the move.
    pub next_visited: bool,
    /// The reward.
    pub reward: f64,
    /// Whether the next state is `s1`.
    pub terminal: bool,
}

/// The optimal values of the augmented states (see [`optimal_values`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimalValues {
    /// `V(s, not visited)` for each state index (index [`FAR_STATE`] is
    /// unreachable without the visit and holds 0).
    pub unvisited: [f64; NUM_STATES],
    /// `V(s, visited)` for each state index (index [`START_STATE`] and up
    /// are reachable).
    pub visited: [f64; NUM_STATES],
}

impl OptimalValues {
    /// The optimal value of the start, `V(s2, not visited)`.
    pub fn start(&self) -> f64 {
        self.unvisited[START_STATE]
    }
}

/// Kulkarni et al.'s six-state stochastic decision process (see the module
/// docs for the rules).
#[derive(Debug, Clone)]
pub struct StochasticMdp {
    observation_space: Space,
    action_space: Space,
    current: usize,
    visited: bool,
    state: [f64; 2],
    has_state: bool,
    rng: EnvRng,
}

impl Default for StochasticMdp {
    fn default() -> StochasticMdp {
        StochasticMdp::new()
    }
}

impl StochasticMdp {
    /// The env, not yet reset.
    pub fn new() -> StochasticMdp {
        StochasticMdp {
            observation_space: Space::bounded(vec![0.0; NUM_STATES], vec![1.0; NUM_STATES]),
            action_space: Space::Discrete { n: NUM_ACTIONS },
            current: START_STATE,
            visited: false,
            state: [START_STATE as f64, 0.0],
            has_state: false,
            rng: EnvRng::default(),
        }
    }

    /// The current state index (0 for `s1`, …, 5 for `s6`).
    pub fn current_state(&self) -> usize {
        self.current
    }

    /// Whether `s6` was visited in this episode (not part of the
    /// observation).
    pub fn visited_far_state(&self) -> bool {
        self.visited
    }

    /// The outcomes of `action` in state `state` with visited flag
    /// `visited`, with their probabilities (outcomes of probability 0 left
    /// out). In `s1` every action stays there with reward 0.
    pub fn transitions(state: usize, visited: bool, action: usize) -> Vec<Transition> {
        let outcome = |probability: f64, next_state: usize| {
            let next_visited = visited || next_state == FAR_STATE;
            let terminal = next_state == TERMINAL_STATE;
            Transition {
                probability,
                next_state,
                next_visited,
                reward: if terminal {
                    final_reward(next_visited)
                } else {
                    0.0
                },
                terminal,
            }
        };
        if state == TERMINAL_STATE {
            return vec![Transition {
                probability: 1.0,
                next_state: TERMINAL_STATE,
                next_visited: visited,
                reward: 0.0,
                terminal: true,
            }];
        }
        if action == RIGHT && state < FAR_STATE {
            vec![
                outcome(RIGHT_SUCCESS_PROBABILITY, state + 1),
                outcome(1.0 - RIGHT_SUCCESS_PROBABILITY, state - 1),
            ]
        } else {
            vec![outcome(1.0, state - 1)]
        }
    }

    fn place(&mut self, current: usize, visited: bool) {
        self.current = current;
        self.visited = visited;
        self.state = [current as f64, f64::from(u8::from(visited))];
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs.fill(0.0);
        obs[self.current] = 1.0;
    }

    /// The row as text: `A` the agent, `.` the other states, then whether
    /// `s6` was visited, e.g. `.A.... s6 not visited`.
    pub fn render_text(&self) -> String {
        let row: String = (0..NUM_STATES)
            .map(|s| if s == self.current { 'A' } else { '.' })
            .collect();
        let visited = if self.visited {
            "visited"
        } else {
            "not visited"
        };
        format!("{row} s6 {visited}\n")
    }
}

/// The reward for entering `s1` with visited flag `visited`.
fn final_reward(visited: bool) -> f64 {
    if visited {
        VISITED_REWARD
    } else {
        UNVISITED_REWARD
    }
}

/// The optimal values of every augmented state `(s, visited)` with
/// discount `gamma` and at most `horizon` steps left: `horizon`
/// synchronous value-iteration sweeps from zero (`s1` is terminal, value
/// 0). With `gamma = 1` and `horizon = MAX_EPISODE_STEPS` this is the
/// optimum of the registered env; as `horizon` grows it converges
/// geometrically to the unlimited optimum (0.208 from the start,
/// undiscounted).
pub fn optimal_values(gamma: f64, horizon: usize) -> OptimalValues {
    let mut values = [[0.0f64; NUM_STATES]; 2];
    for _ in 0..horizon {
        let mut next = [[0.0f64; NUM_STATES]; 2];
        for (flag, row) in next.iter_mut().enumerate() {
            for (state, value) in row.iter_mut().enumerate().skip(1) {
                let visited = flag == 1;
                if state == FAR_STATE && !visited {
                    continue;
                }
                *value = (0..NUM_ACTIONS)
                    .map(|action| {
                        StochasticMdp::transitions(state, visited, action)
                            .iter()
                            .map(|t| {
                                let continuation = if t.terminal {
                                    0.0
                                } else {
                                    gamma * values[usize::from(t.next_visited)][t.next_state]
                                };
                                t.probability * (t.reward + continuation)
                            })
                            .sum::<f64>()
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
            }
        }
        values = next;
    }
    OptimalValues {
        unvisited: values[0],
        visited: values[1],
    }
}

impl Env for StochasticMdp {
    crate::classic::spaces_observe_and_state!(fields);

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        // Reseed even though the start is fixed: "right" draws from it.
        self.rng.for_reset(seed);
        self.place(START_STATE, false);
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = self.action_space.discrete_action(&action)?;
        check_ready(&self.observation_space, obs, self.has_state)?;
        if self.current == TERMINAL_STATE {
            self.write_obs(obs);
            return Ok(Step {
                reward: 0.0,
                terminated: true,
                truncated: false,
            });
        }
        let moves_right = action == RIGHT
            && self.current < FAR_STATE
            && self.rng.generator().next_double() < RIGHT_SUCCESS_PROBABILITY;
        let next = if moves_right {
            self.current + 1
        } else {
            self.current - 1
        };
        self.place(next, self.visited || next == FAR_STATE);
        let terminated = next == TERMINAL_STATE;
        self.write_obs(obs);
        Ok(Step {
            reward: if terminated {
                final_reward(self.visited)
            } else {
                0.0
            },
            terminated,
            truncated: false,
        })
    }

    /// Puts the env in state `[index, visited]`: a whole index in `0..6`
    /// and a flag 0 or 1 (in `s6` the flag must be 1).
    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        let [index, flag]: [f64; 2] = state_values(state)?;
        if !whole_below(index, NUM_STATES) || !(flag == 0.0 || flag == 1.0) {
            return Err(EnvError::InvalidConfig(format!(
                "StochasticMDP state [{index}, {flag}] is not [state index in 0..6, visited 0 or 1]"
            )));
        }
        let (current, visited) = (index as usize, flag == 1.0);
        if current == FAR_STATE && !visited {
            return Err(EnvError::InvalidConfig(
                "StochasticMDP state [5, 0]: being in s6 means s6 was visited".to_string(),
            ));
        }
        self.place(current, visited);
        self.has_state = true;
        Ok(())
    }

    fn render(&self) -> Option<String> {
        Some(self.render_text())
    }

    /// The current state, the visited flag, whether the env was reset,
    /// and the generator "right" draws from (format `StochasticMDP`
    /// version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new("StochasticMDP", 1);
        encoder
            .usize(self.current)
            .bool(self.visited)
            .bool(self.has_state)
            .env_rng(&self.rng);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "StochasticMDP", 1)?;
        let current = decoder.usize("state")?;
        if current >= NUM_STATES {
            return Err(decoder.error(format!("state {current} is not in 0..{NUM_STATES}")));
        }
        let visited = decoder.bool("visited flag")?;
        if current == FAR_STATE && !visited {
            return Err(decoder.error("in s6 without the visited flag"));
        }
        let has_state = decoder.bool("reset flag")?;
        let rng = decoder.env_rng()?;
        decoder.finish()?;
        self.place(current, visited);
        self.has_state = has_state;
        self.rng = rng;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transition_probabilities_sum_to_one() {
        for state in 0..NUM_STATES {
            for visited in [false, true] {
                for action in 0..NUM_ACTIONS {
                    let total: f64 = StochasticMdp::transitions(state, visited, action)
                        .iter()
                        .map(|t| t.probability)
                        .sum();
                    assert_eq!(total, 1.0, "{state} {visited} {action}");
                }
            }
        }
    }

    #[test]
    fn render_shows_the_agent_and_the_flag() {
        let mut env = StochasticMdp::new();
        let mut obs = [0.0f32; NUM_STATES];
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(env.render().unwrap(), ".A.... s6 not visited\n");
        env.set_state(&[5.0, 1.0], StateDtype::F64).unwrap();
        assert_eq!(env.render().unwrap(), ".....A s6 visited\n");
    }
}
