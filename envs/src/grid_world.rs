//! `GridWorld-5x5`: a square grid world, with its transition model and
//! value iteration.
//!
//! The agent starts in a start cell (default: top-left `(0, 0)`) and walks
//! to a goal cell (default: bottom-right). Cells are `(row, column)`, row 0
//! at the top. Actions:
//!
//! | action | move |
//! |---|---|
//! | [`UP`] = 0 | row − 1 |
//! | [`RIGHT`] = 1 | column + 1 |
//! | [`DOWN`] = 2 | row + 1 |
//! | [`LEFT`] = 3 | column − 1 |
//!
//! A move into the outer wall leaves the agent where it is. Every step
//! costs −1, except the step that enters the goal, which pays +10 and
//! terminates the episode. With slip probability `p`, the executed move is
//! replaced, with probability `p`, by one drawn uniformly from all four (so
//! the intended move happens with probability `1 − p + p/4`); each step
//! then draws from the env's PCG64 generator (`next_double() < p`, then a
//! uniform index). The observation is the one-hot encoding of the agent's
//! cell (`row·size + column`), the physical state `(row, column)`.
//! Registered as `GridWorld-5x5` with a 100-step time limit.
//!
//! [`GridWorld::transitions`] exposes the model and [`value_iteration`]
//! solves it. For the deterministic grid the optimal value of a cell at
//! Manhattan distance `d ≥ 1` from the goal is
//! `V(d) = 10·γ^(d−1) − (1 − γ^(d−1))/(1 − γ)` (`11 − d` for `γ = 1`).

use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::rng::EnvRng;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, state_values, whole_below, Space};

/// Move to the row above (row − 1).
pub const UP: usize = 0;
/// Move to the column on the right (column + 1).
pub const RIGHT: usize = 1;
/// Move to the row below (row + 1).
pub const DOWN: usize = 2;
/// Move to the column on the left (column − 1).
pub const LEFT: usize = 3;
/// The number of actions.
pub const NUM_ACTIONS: usize = 4;

/// The reward of every step that does not enter the goal.
pub const STEP_REWARD: f64 = -1.0;
/// The reward of the step that enters the goal.
pub const GOAL_REWARD: f64 = 10.0;

/// The shape of a grid world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridWorldConfig {
    /// The side of the square grid.
    pub size: usize,
    /// The start cell `(row, column)`.
    pub start: (usize, usize),
    /// The goal cell `(row, column)`.
    pub goal: (usize, usize),
    /// The probability that a move is replaced by a uniformly random one.
    pub slip_probability: f64,
}

impl Default for GridWorldConfig {
    /// The registered `GridWorld-5x5`: start top-left, goal bottom-right, no slip.
    fn default() -> GridWorldConfig {
        GridWorldConfig {
            size: 5,
            start: (0, 0),
            goal: (4, 4),
            slip_probability: 0.0,
        }
    }
}

/// One outcome of a move: probability, next cell, reward, whether it ends
/// the episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Its probability.
    pub probability: f64,
    /// The next cell, as `row·size + column`.
    pub next_cell: usize,
    /// The reward.
    pub reward: f64,
    /// Whether the next cell is the goal.
    pub terminal: bool,
}

/// A grid world (see the module docs for the rules).
#[derive(Debug, Clone)]
pub struct GridWorld {
    config: GridWorldConfig,
    observation_space: Space,
    action_space: Space,
    cell: usize,
    state: [f64; 2],
    has_state: bool,
    rng: EnvRng,
}

impl Default for GridWorld {
    fn default() -> GridWorld {
        GridWorld::new(GridWorldConfig::default()).expect("the default configuration is valid")
    }
}

impl GridWorld {
    /// A grid world of the given shape; errors if the size is 0, a cell lies
    /// outside the grid, start equals goal or the slip probability is not in
    /// `[0, 1]`.
    pub fn new(config: GridWorldConfig) -> Result<GridWorld, EnvError> {
        let GridWorldConfig {
            size,
            start,
            goal,
            slip_probability,
        } = config;
        let inside = |(row, column): (usize, usize)| row < size && column < size;
        if size == 0 || !inside(start) || !inside(goal) {
            return Err(EnvError::InvalidConfig(format!(
                "GridWorld of size {size} with start {start:?} and goal {goal:?}: cells must lie in 0..{size}"
            )));
        }
        if start == goal {
            return Err(EnvError::InvalidConfig(format!(
                "GridWorld start and goal are both {start:?}"
            )));
        }
        if !(0.0..=1.0).contains(&slip_probability) {
            return Err(EnvError::InvalidConfig(format!(
                "GridWorld slip probability must be in [0, 1], got {slip_probability}"
            )));
        }
        let cells = size * size;
        Ok(GridWorld {
            config,
            observation_space: Space::bounded(vec![0.0; cells], vec![1.0; cells]),
            action_space: Space::Discrete { n: NUM_ACTIONS },
            cell: start.0 * size + start.1,
            state: [start.0 as f64, start.1 as f64],
            has_state: false,
            rng: EnvRng::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &GridWorldConfig {
        &self.config
    }

    /// The number of cells, `size²`.
    pub fn num_cells(&self) -> usize {
        self.config.size * self.config.size
    }

    /// The goal's cell index.
    pub fn goal_cell(&self) -> usize {
        self.config.goal.0 * self.config.size + self.config.goal.1
    }

    /// The agent's cell index.
    pub fn agent_cell(&self) -> usize {
        self.cell
    }

    /// Where a move from `cell` leads when it is executed as `action`.
    pub fn move_target(&self, cell: usize, action: usize) -> usize {
        let size = self.config.size;
        let (row, column) = (cell / size, cell % size);
        let (row, column) = match action {
            UP => (row.saturating_sub(1), column),
            RIGHT => (row, (column + 1).min(size - 1)),
            DOWN => ((row + 1).min(size - 1), column),
            _ => (row, column.saturating_sub(1)),
        };
        row * size + column
    }

    /// The outcomes of choosing `action` in `cell` (a cell that is not the
    /// goal), with their probabilities: the intended move with probability
    /// `1 − p + p/4` and each other move with `p/4`. Outcomes with
    /// probability 0 are left out.
    pub fn transitions(&self, cell: usize, action: usize) -> impl Iterator<Item = Transition> + '_ {
        let slip = self.config.slip_probability;
        let goal = self.goal_cell();
        (0..NUM_ACTIONS).filter_map(move |executed| {
            let probability = if executed == action {
                1.0 - slip + slip / NUM_ACTIONS as f64
            } else {
                slip / NUM_ACTIONS as f64
            };
            (probability > 0.0).then(|| {
                let next_cell = self.move_target(cell, executed);
                let terminal = next_cell == goal;
                Transition {
                    probability,
                    next_cell,
                    reward: if terminal { GOAL_REWARD } else { STEP_REWARD },
                    terminal,
                }
            })
        })
    }

    fn place(&mut self, cell: usize) {
        self.cell = cell;
        let size = self.config.size;
        self.state = [(cell / size) as f64, (cell % size) as f64];
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs.fill(0.0);
        obs[self.cell] = 1.0;
    }

    /// The grid as text: `A` the agent, `G` the goal, `.` other cells, one
    /// line per row, row 0 first.
    pub fn render_text(&self) -> String {
        let size = self.config.size;
        let goal = self.goal_cell();
        let mut text = String::with_capacity(size * (size + 1));
        for row in 0..size {
            for column in 0..size {
                let cell = row * size + column;
                text.push(if cell == self.cell {
                    'A'
                } else if cell == goal {
                    'G'
                } else {
                    '.'
                });
            }
            text.push('\n');
        }
        text
    }
}

impl Env for GridWorld {
    crate::classic::spaces_observe_and_state!(fields);

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        // Reseed even though the start is fixed: the slips draw from it.
        self.rng.for_reset(seed);
        let (row, column) = self.config.start;
        self.place(row * self.config.size + column);
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let mut executed = self.action_space.discrete_action(&action)?;
        check_ready(&self.observation_space, obs, self.has_state)?;
        let slip = self.config.slip_probability;
        if slip > 0.0 {
            let rng = self.rng.generator();
            if rng.next_double() < slip {
                executed = rng.below(NUM_ACTIONS as u64) as usize;
            }
        }
        let next = self.move_target(self.cell, executed);
        self.place(next);
        let terminated = next == self.goal_cell();
        self.write_obs(obs);
        Ok(Step {
            reward: if terminated { GOAL_REWARD } else { STEP_REWARD },
            terminated,
            truncated: false,
        })
    }

    /// Places the agent at `(row, column)`; both must be whole numbers in
    /// `0..size`.
    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        let [row, column]: [f64; 2] = state_values(state)?;
        let size = self.config.size;
        if !whole_below(row, size) || !whole_below(column, size) {
            return Err(EnvError::InvalidConfig(format!(
                "GridWorld state ({row}, {column}) is not a cell of the {size}x{size} grid"
            )));
        }
        self.place(row as usize * size + column as usize);
        self.has_state = true;
        Ok(())
    }

    fn render(&self) -> Option<String> {
        Some(self.render_text())
    }

    /// The configuration (checked on restore), the agent's cell, whether
    /// the env was reset, and the generator the slips draw from (format
    /// `GridWorld` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let GridWorldConfig {
            size,
            start,
            goal,
            slip_probability,
        } = self.config;
        let mut encoder = Encoder::new("GridWorld", 1);
        encoder
            .usize(size)
            .usize(start.0)
            .usize(start.1)
            .usize(goal.0)
            .usize(goal.1)
            .f64(slip_probability)
            .usize(self.cell)
            .bool(self.has_state)
            .env_rng(&self.rng);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "GridWorld", 1)?;
        let config = &self.config;
        let size = decoder.usize("size")?;
        check_same(&decoder, "size", size, config.size)?;
        let start = (decoder.usize("start")?, decoder.usize("start")?);
        check_same(&decoder, "start", start, config.start)?;
        let goal = (decoder.usize("goal")?, decoder.usize("goal")?);
        check_same(&decoder, "goal", goal, config.goal)?;
        let slip = decoder.f64("slip probability")?;
        check_same(&decoder, "slip probability", slip, config.slip_probability)?;
        let cell = decoder.usize("cell")?;
        if cell >= self.num_cells() {
            return Err(decoder.error(format!("cell {cell} is outside the {size}x{size} grid")));
        }
        let has_state = decoder.bool("reset flag")?;
        let rng = decoder.env_rng()?;
        decoder.finish()?;
        self.place(cell);
        self.has_state = has_state;
        self.rng = rng;
        Ok(())
    }
}

/// The optimal state values of `world` under discount `gamma`, by value
/// iteration from zero until no value moves by more than `tolerance` (or
/// after `max_iterations` sweeps). The goal's value is 0 (terminal).
pub fn value_iteration(
    world: &GridWorld,
    gamma: f64,
    tolerance: f64,
    max_iterations: usize,
) -> Vec<f64> {
    let goal = world.goal_cell();
    let mut values = vec![0.0; world.num_cells()];
    for _ in 0..max_iterations {
        let mut largest_change = 0.0f64;
        for cell in (0..world.num_cells()).filter(|&cell| cell != goal) {
            let best = (0..NUM_ACTIONS)
                .map(|action| action_value(world, &values, gamma, cell, action))
                .fold(f64::NEG_INFINITY, f64::max);
            largest_change = largest_change.max((best - values[cell]).abs());
            values[cell] = best;
        }
        if largest_change <= tolerance {
            break;
        }
    }
    values
}

/// The value of choosing `action` in `cell` and then following `values`.
pub fn action_value(
    world: &GridWorld,
    values: &[f64],
    gamma: f64,
    cell: usize,
    action: usize,
) -> f64 {
    world
        .transitions(cell, action)
        .map(|t| {
            let continuation = if t.terminal {
                0.0
            } else {
                gamma * values[t.next_cell]
            };
            t.probability * (t.reward + continuation)
        })
        .sum()
}

/// A greedy action for every cell under `values` (the lowest-numbered among
/// equally good ones; the goal's entry is [`UP`] and never used).
pub fn greedy_policy(world: &GridWorld, values: &[f64], gamma: f64) -> Vec<usize> {
    (0..world.num_cells())
        .map(|cell| {
            (0..NUM_ACTIONS)
                .map(|action| (action, action_value(world, values, gamma, cell, action)))
                .fold((UP, f64::NEG_INFINITY), |best, candidate| {
                    if candidate.1 > best.1 {
                        candidate
                    } else {
                        best
                    }
                })
                .0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn closed_form_value(distance: usize, gamma: f64) -> f64 {
        if distance == 0 {
            return 0.0;
        }
        let steps_before_goal = (distance - 1) as i32;
        if gamma == 1.0 {
            11.0 - distance as f64
        } else {
            GOAL_REWARD * gamma.powi(steps_before_goal)
                - (1.0 - gamma.powi(steps_before_goal)) / (1.0 - gamma)
        }
    }

    #[test]
    fn value_iteration_gives_the_closed_form_optimal_values() {
        for (goal, gamma) in [((4, 4), 0.9), ((4, 4), 1.0), ((2, 1), 0.95)] {
            let world = GridWorld::new(GridWorldConfig {
                goal,
                ..GridWorldConfig::default()
            })
            .unwrap();
            let values = value_iteration(&world, gamma, 1e-12, 10_000);
            for (cell, value) in values.iter().enumerate() {
                let (row, column) = (cell / 5, cell % 5);
                let distance = row.abs_diff(goal.0) + column.abs_diff(goal.1);
                let expected = closed_form_value(distance, gamma);
                assert!(
                    (value - expected).abs() < 1e-9,
                    "cell {cell}: {value} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn greedy_policy_walks_to_the_goal_in_manhattan_distance_steps() {
        let mut world = GridWorld::default();
        let values = value_iteration(&world, 0.9, 1e-12, 10_000);
        let policy = greedy_policy(&world, &values, 0.9);
        let mut obs = vec![0.0; 25];
        world.reset(Some(0), &mut obs).unwrap();
        let mut steps = 0;
        let mut total = 0.0;
        loop {
            let step = world
                .step(Action::Discrete(policy[world.agent_cell()]), &mut obs)
                .unwrap();
            steps += 1;
            total += step.reward;
            if step.terminated {
                break;
            }
        }
        assert_eq!(steps, 8);
        assert_eq!(total, 7.0 * STEP_REWARD + GOAL_REWARD);
    }

    #[test]
    fn up_decreases_the_row_and_walls_block() {
        let mut world = GridWorld::default();
        let mut obs = vec![0.0; 25];
        world.reset(None, &mut obs).unwrap();
        world.step(Action::Discrete(UP), &mut obs).unwrap();
        assert_eq!(world.state(), [0.0, 0.0]);
        world.step(Action::Discrete(DOWN), &mut obs).unwrap();
        assert_eq!(world.state(), [1.0, 0.0]);
        world.step(Action::Discrete(RIGHT), &mut obs).unwrap();
        assert_eq!(world.state(), [1.0, 1.0]);
        world.step(Action::Discrete(UP), &mut obs).unwrap();
        assert_eq!(world.state(), [0.0, 1.0]);
        world.step(Action::Discrete(LEFT), &mut obs).unwrap();
        assert_eq!(world.state(), [0.0, 0.0]);
        assert_eq!(obs[0], 1.0);
        assert_eq!(obs.iter().sum::<f32>(), 1.0);
    }

    #[test]
    fn render_shows_agent_and_goal() {
        let mut world = GridWorld::default();
        let mut obs = vec![0.0; 25];
        world.reset(None, &mut obs).unwrap();
        assert_eq!(
            world.render().unwrap(),
            "A....\n.....\n.....\n.....\n....G\n"
        );
    }

    #[test]
    fn slip_probabilities_sum_to_one_and_match_sampling() {
        let config = GridWorldConfig {
            slip_probability: 0.4,
            ..GridWorldConfig::default()
        };
        let world = GridWorld::new(config).unwrap();
        let total: f64 = world.transitions(12, RIGHT).map(|t| t.probability).sum();
        assert!((total - 1.0).abs() < 1e-12);

        let mut world = GridWorld::new(config).unwrap();
        let mut obs = vec![0.0; 25];
        let trials = 20_000;
        let mut intended = 0;
        world.reset(Some(1), &mut obs).unwrap();
        for _ in 0..trials {
            world.set_state(&[2.0, 2.0], StateDtype::F64).unwrap();
            world.step(Action::Discrete(RIGHT), &mut obs).unwrap();
            intended += usize::from(world.state() == [2.0, 3.0]);
        }
        let frequency = intended as f64 / trials as f64;
        assert!((frequency - 0.7).abs() < 0.02, "{frequency}");
    }

    #[test]
    fn invalid_configurations_are_errors() {
        let bad = [
            GridWorldConfig {
                size: 0,
                ..GridWorldConfig::default()
            },
            GridWorldConfig {
                goal: (5, 0),
                ..GridWorldConfig::default()
            },
            GridWorldConfig {
                goal: (0, 0),
                ..GridWorldConfig::default()
            },
            GridWorldConfig {
                slip_probability: 1.5,
                ..GridWorldConfig::default()
            },
        ];
        for config in bad {
            assert!(
                matches!(GridWorld::new(config), Err(EnvError::InvalidConfig(_))),
                "{config:?}"
            );
        }
    }
}
