//! `DynaMaze-v0`: the maze of Sutton & Barto 2018, *Reinforcement Learning:
//! An Introduction* (2nd ed.), Example 8.1 and Figure 8.2, on which Dyna-Q
//! with more planning steps finds the shortest path in fewer episodes.
//!
//! A 6×9 grid, [`LAYOUT`] (`w` a wall, `S` the start, `G` the goal, a dot
//! an open cell), as in the book's figure and in ShangtongZhang's
//! `reinforcement-learning-an-introduction/chapter08/maze.py`: start
//! [`START`] = `(2, 0)`, goal [`GOAL`] = `(0, 8)`, walls at `(1, 2)`,
//! `(2, 2)`, `(3, 2)`, `(4, 5)`, `(0, 7)`, `(1, 7)`, `(2, 7)` (47 open
//! cells). Coordinates are `(row, column)`, row 0 at the top; a cell's
//! index is `row·9 + column` (walls included, so indices run over all 54
//! squares and walls are never occupied).
//!
//! | action | move |
//! |---|---|
//! | [`UP`] = 0 | row − 1 |
//! | [`DOWN`] = 1 | row + 1 |
//! | [`LEFT`] = 2 | column − 1 |
//! | [`RIGHT`] = 3 | column + 1 |
//!
//! (the book's code's order). Moves are deterministic; a move into a wall or
//! off the grid leaves the agent where it is. Every step pays 0 except the
//! one that enters the goal, which pays [`GOAL_REWARD`] = 1 and terminates
//! the episode. Every episode starts at `S`; nothing is random, so
//! `reset(seed)` ignores the seed. The shortest path from `S` to `G` is
//! [`SHORTEST_PATH`] = 14 steps (below the wall in column 2, then along
//! row 3 and up column 8).
//!
//! The observation is the one-hot encoding of the cell index, `Box(54)` in
//! `[0, 1]`; the physical state is `[row, column]` as `f64`, like
//! `GridWorld-5x5`'s.
//!
//! **Time limit.** The book's maze has none. Registered here with
//! [`MAX_EPISODE_STEPS`] = 10,000, so that evaluating a policy that never
//! reaches the goal ends, yet the first episode of an agent whose Q table
//! is still all zero is almost never cut short: that episode is a uniform
//! random walk, which reaches the goal in 869 steps on average (the
//! hitting-time equations solved exactly), needs more than 2,000 steps in
//! 9% of walks and more than 10,000 in about 1 in 10⁵. So the
//! steps-per-episode curve of Figure 8.2 is measured as the book's.

use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, state_values, whole_below, Space};

/// The number of rows.
pub const ROWS: usize = 6;
/// The number of columns.
pub const COLUMNS: usize = 9;
/// The number of squares, walls included (the observation's length).
pub const NUM_CELLS: usize = ROWS * COLUMNS;

/// The map: `w` a wall, `S` the start, `G` the goal, `.` an open cell, row
/// 0 at the top (Sutton & Barto 2018, Figure 8.2).
pub const LAYOUT: [&str; ROWS] = [
    ".......wG",
    "..w....w.",
    "S.w....w.",
    "..w......",
    ".....w...",
    ".........",
];

/// The start cell `(row, column)`.
pub const START: (usize, usize) = (2, 0);
/// The goal cell `(row, column)`.
pub const GOAL: (usize, usize) = (0, 8);
/// The walls `(row, column)`, in the book's code's order.
pub const WALLS: [(usize, usize); 7] = [(1, 2), (2, 2), (3, 2), (0, 7), (1, 7), (2, 7), (4, 5)];

/// Move to the row above (row − 1).
pub const UP: usize = 0;
/// Move to the row below (row + 1).
pub const DOWN: usize = 1;
/// Move to the column on the left (column − 1).
pub const LEFT: usize = 2;
/// Move to the column on the right (column + 1).
pub const RIGHT: usize = 3;
/// The number of actions.
pub const NUM_ACTIONS: usize = 4;

/// The reward for entering the goal (every other step pays 0).
pub const GOAL_REWARD: f64 = 1.0;
/// The length of a shortest path from the start to the goal.
pub const SHORTEST_PATH: usize = 14;
/// The time limit of the registered `DynaMaze-v0`.
pub const MAX_EPISODE_STEPS: usize = 10_000;

/// The index of `(row, column)`: `row·9 + column`.
pub const fn cell_index((row, column): (usize, usize)) -> usize {
    row * COLUMNS + column
}

/// The Dyna maze (see the module docs for the rules).
#[derive(Debug, Clone)]
pub struct DynaMaze {
    observation_space: Space,
    action_space: Space,
    cell: usize,
    state: [f64; 2],
    has_state: bool,
}

impl Default for DynaMaze {
    fn default() -> DynaMaze {
        DynaMaze::new()
    }
}

impl DynaMaze {
    /// The maze with the agent at the start (reset before stepping).
    pub fn new() -> DynaMaze {
        DynaMaze {
            observation_space: Space::bounded(vec![0.0; NUM_CELLS], vec![1.0; NUM_CELLS]),
            action_space: Space::Discrete { n: NUM_ACTIONS },
            cell: cell_index(START),
            state: [START.0 as f64, START.1 as f64],
            has_state: false,
        }
    }

    /// The `(row, column)` of the cell index `cell`.
    pub fn coordinates(cell: usize) -> (usize, usize) {
        (cell / COLUMNS, cell % COLUMNS)
    }

    /// Whether `(row, column)` is a wall (squares off the grid count as
    /// walls).
    pub fn is_wall(row: usize, column: usize) -> bool {
        row >= ROWS || column >= COLUMNS || WALLS.contains(&(row, column))
    }

    /// The agent's cell index.
    pub fn agent_cell(&self) -> usize {
        self.cell
    }

    /// Where the move `direction` ([`UP`], [`DOWN`], [`LEFT`], [`RIGHT`])
    /// leads from `cell`: the neighbour, or `cell` itself when a wall or
    /// the edge is in the way.
    pub fn move_target(cell: usize, direction: usize) -> usize {
        let (row, column) = DynaMaze::coordinates(cell);
        let (row, column) = match direction {
            UP => (row.wrapping_sub(1), column),
            DOWN => (row + 1, column),
            LEFT => (row, column.wrapping_sub(1)),
            _ => (row, column + 1),
        };
        if DynaMaze::is_wall(row, column) {
            cell
        } else {
            cell_index((row, column))
        }
    }

    fn place(&mut self, cell: usize) {
        self.cell = cell;
        let (row, column) = DynaMaze::coordinates(cell);
        self.state = [row as f64, column as f64];
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs.fill(0.0);
        obs[self.cell] = 1.0;
    }

    /// The maze as text: [`LAYOUT`]'s characters with `A` on the agent,
    /// one line per row.
    pub fn render_text(&self) -> String {
        let mut text = String::with_capacity(ROWS * (COLUMNS + 1));
        for (row, line) in LAYOUT.iter().enumerate() {
            for (column, square) in line.chars().enumerate() {
                let here = cell_index((row, column)) == self.cell;
                text.push(if here { 'A' } else { square });
            }
            text.push('\n');
        }
        text
    }
}

impl Env for DynaMaze {
    crate::classic::spaces_observe_and_state!(fields);

    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        self.place(cell_index(START));
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = self.action_space.discrete_action(&action)?;
        check_ready(&self.observation_space, obs, self.has_state)?;
        let next = DynaMaze::move_target(self.cell, action);
        self.place(next);
        let terminated = next == cell_index(GOAL);
        self.write_obs(obs);
        Ok(Step {
            reward: if terminated { GOAL_REWARD } else { 0.0 },
            terminated,
            truncated: false,
        })
    }

    /// Places the agent at `(row, column)`, which must be an open cell.
    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        let [row, column]: [f64; 2] = state_values(state)?;
        if !whole_below(row, ROWS)
            || !whole_below(column, COLUMNS)
            || DynaMaze::is_wall(row as usize, column as usize)
        {
            return Err(EnvError::InvalidConfig(format!(
                "DynaMaze state ({row}, {column}) is not an open cell of the 6x9 maze"
            )));
        }
        self.place(cell_index((row as usize, column as usize)));
        self.has_state = true;
        Ok(())
    }

    fn render(&self) -> Option<String> {
        Some(self.render_text())
    }

    /// The maze's size (checked on restore), the agent's cell and whether
    /// the env was reset (format `DynaMaze` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new("DynaMaze", 1);
        encoder
            .usize(ROWS)
            .usize(COLUMNS)
            .usize(self.cell)
            .bool(self.has_state);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "DynaMaze", 1)?;
        let rows = decoder.usize("rows")?;
        check_same(&decoder, "rows", rows, ROWS)?;
        let columns = decoder.usize("columns")?;
        check_same(&decoder, "columns", columns, COLUMNS)?;
        let cell = decoder.usize("cell")?;
        let (row, column) = DynaMaze::coordinates(cell);
        if cell >= NUM_CELLS || DynaMaze::is_wall(row, column) {
            return Err(decoder.error(format!("cell {cell} is not an open cell of the maze")));
        }
        let has_state = decoder.bool("reset flag")?;
        decoder.finish()?;
        self.place(cell);
        self.has_state = has_state;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Breadth-first distances from the start over [`DynaMaze::move_target`].
    fn distances_from_start() -> Vec<Option<usize>> {
        let mut distance = vec![None; NUM_CELLS];
        distance[cell_index(START)] = Some(0);
        let mut frontier = vec![cell_index(START)];
        let mut d = 0;
        while !frontier.is_empty() {
            d += 1;
            let mut next = Vec::new();
            for &cell in &frontier {
                for a in 0..NUM_ACTIONS {
                    let to = DynaMaze::move_target(cell, a);
                    if distance[to].is_none() {
                        distance[to] = Some(d);
                        next.push(to);
                    }
                }
            }
            frontier = next;
        }
        distance
    }

    #[test]
    fn the_layout_is_the_books() {
        for (row, line) in LAYOUT.iter().enumerate() {
            assert_eq!(line.len(), COLUMNS);
            for (column, square) in line.chars().enumerate() {
                assert_eq!(
                    square == 'w',
                    WALLS.contains(&(row, column)),
                    "{row},{column}"
                );
                assert_eq!(square == 'S', (row, column) == START);
                assert_eq!(square == 'G', (row, column) == GOAL);
            }
        }
        let open = (0..NUM_CELLS)
            .filter(|&c| {
                let (r, col) = DynaMaze::coordinates(c);
                !DynaMaze::is_wall(r, col)
            })
            .count();
        assert_eq!(open, 47);
        let distance = distances_from_start();
        assert_eq!(distance[cell_index(GOAL)], Some(SHORTEST_PATH));
        assert_eq!(
            distance.iter().flatten().count(),
            47,
            "every open cell is reachable"
        );
    }

    #[test]
    fn walls_and_edges_block_and_the_goal_pays_one() {
        let mut env = DynaMaze::new();
        let mut obs = vec![0.0; NUM_CELLS];
        env.reset(Some(3), &mut obs).unwrap();
        assert_eq!(obs[cell_index(START)], 1.0);
        let step = env.step(Action::Discrete(LEFT), &mut obs).unwrap();
        assert_eq!((env.state(), step.reward), (&[2.0, 0.0][..], 0.0));
        env.step(Action::Discrete(RIGHT), &mut obs).unwrap();
        env.step(Action::Discrete(RIGHT), &mut obs).unwrap();
        assert_eq!(env.state(), [2.0, 1.0], "the wall at (2, 2) blocks");
        env.set_state(&[0.0, 6.0], StateDtype::F64).unwrap();
        env.step(Action::Discrete(RIGHT), &mut obs).unwrap();
        env.step(Action::Discrete(UP), &mut obs).unwrap();
        assert_eq!(
            env.state(),
            [0.0, 6.0],
            "the wall at (0, 7) and the top edge block"
        );
        env.set_state(&[1.0, 8.0], StateDtype::F64).unwrap();
        let step = env.step(Action::Discrete(UP), &mut obs).unwrap();
        assert!(step.terminated && !step.truncated);
        assert_eq!(step.reward, GOAL_REWARD);
        assert_eq!(obs[cell_index(GOAL)], 1.0);
        assert_eq!(obs.iter().sum::<f32>(), 1.0);
        assert!(env.set_state(&[4.0, 5.0], StateDtype::F64).is_err());
        assert!(env.set_state(&[6.0, 0.0], StateDtype::F64).is_err());
    }

    #[test]
    fn render_shows_the_maze_and_the_agent() {
        let mut env = DynaMaze::new();
        let mut obs = vec![0.0; NUM_CELLS];
        env.reset(None, &mut obs).unwrap();
        let text = env.render().unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], ".......wG");
        assert_eq!(lines[2], "A.w....w.");
        assert_eq!(lines[4], ".....w...");
    }
}
