//! `FourRooms-v0`: the four-rooms grid world of Sutton, Precup & Singh
//! 1999, *Between MDPs and semi-MDPs: A framework for temporal abstraction
//! in reinforcement learning* (Artificial Intelligence 112), the classic
//! test bed of options; also that of Bacon, Harb & Precup 2017, *The
//! Option-Critic Architecture*.
//!
//! The map is [`LAYOUT`], 13×13 with the outer wall (`w` a wall, a space
//! an open cell), as in the paper's figure and Bacon et al.'s
//! `fourrooms.py`: 11×11 interior cells split into four rooms (25, 30, 25
//! and 20 cells) joined by four one-cell hallways, 104 open cells in all.
//! Coordinates are `(row, column)` in that map, row 0 the top wall, so
//! open cells have rows and columns in `1..=11`. Cells are numbered in
//! reading order (row-major over the open cells), Bacon et al.'s
//! numbering: cell 0 is `(1, 1)`, cell 103 is `(11, 11)`.
//!
//! | action | move |
//! |---|---|
//! | [`UP`] = 0 | row − 1 |
//! | [`DOWN`] = 1 | row + 1 |
//! | [`LEFT`] = 2 | column − 1 |
//! | [`RIGHT`] = 3 | column + 1 |
//!
//! As in Sutton et al.: the chosen move happens with probability 2/3, and
//! with probability 1/3 one of the other three happens instead, each with
//! probability 1/9; a move into a wall leaves the agent where it is. Each
//! step draws one `below(9)` from the env's PCG64 generator: 0–5 is the
//! chosen move, 6, 7, 8 the other three in action order. (Bacon et al.'s
//! code slips differently, to a uniform *open* neighbour with probability
//! 1/3; this follows the paper.)
//!
//! Entering the goal pays 1 and terminates the episode; every other step
//! pays 0. The default goal, [`DEFAULT_GOAL`] = cell 62 at `(7, 9)`, is the
//! east hallway between the two eastern rooms: the paper's goal `G` of its
//! planning experiments, and the cell Bacon et al. use (their "east
//! doorway", `self.goal = 62`). Each episode starts in a cell drawn
//! uniformly from the 103 non-goal cells, as in Bacon et al. (one
//! `below(103)` draw at reset). [`FourRooms::new`] and the `goal` keyword
//! (`make_with("FourRooms-v0", &[("goal", "40")])`) move the goal.
//!
//! The observation is the one-hot encoding of the cell, `Box(104)` in
//! `[0, 1]`; the physical state is `[row, column]` as `f64`. Registered as
//! `FourRooms-v0` with a [`MAX_EPISODE_STEPS`] = 1000 step limit (Bacon et
//! al.'s episode length).
//!
//! **For options.** [`FourRooms::coordinates`], [`FourRooms::cell_at`],
//! [`FourRooms::room_of`], [`HALLWAYS`], [`Room::hallways`] and
//! [`FourRooms::hallway_rooms`] give what Sutton et al.'s eight hallway
//! options need (from inside each room to each of its two hallways), and
//! [`FourRooms::transitions`] the model to plan them with.

use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::rng::EnvRng;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, state_values, whole_below, Space};

/// The map with its outer wall: `w` a wall, a space an open cell, row 0 at
/// the top (Sutton et al. 1999, Figure 2; Bacon et al.'s `fourrooms.py`).
pub const LAYOUT: [&str; SIDE] = [
    "wwwwwwwwwwwww",
    "w     w     w",
    "w     w     w",
    "w           w",
    "w     w     w",
    "w     w     w",
    "ww wwww     w",
    "w     www www",
    "w     w     w",
    "w     w     w",
    "w           w",
    "w     w     w",
    "wwwwwwwwwwwww",
];

/// The side of [`LAYOUT`], walls included.
pub const SIDE: usize = 13;
/// The number of open cells.
pub const NUM_CELLS: usize = 104;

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

/// The probability that the chosen move happens.
pub const SUCCESS_PROBABILITY: f64 = 2.0 / 3.0;
/// The probability of each of the three other moves.
pub const SLIP_PROBABILITY: f64 = 1.0 / 9.0;
/// The reward for entering the goal.
pub const GOAL_REWARD: f64 = 1.0;
/// The default goal: cell 62, the east hallway `(7, 9)`.
pub const DEFAULT_GOAL: usize = 62;
/// The time limit of the registered `FourRooms-v0`.
pub const MAX_EPISODE_STEPS: usize = 1000;

/// The four hallway cells `(row, column)`: north `(3, 6)` (north-west to
/// north-east), west `(6, 2)` (north-west to south-west), east `(7, 9)`
/// (north-east to south-east), south `(10, 6)` (south-west to south-east).
pub const HALLWAY_COORDINATES: [(usize, usize); 4] = [(3, 6), (6, 2), (7, 9), (10, 6)];

/// The hallway cells, in the order of [`HALLWAY_COORDINATES`].
pub const HALLWAYS: [usize; 4] = [
    cell_index(HALLWAY_COORDINATES[0]),
    cell_index(HALLWAY_COORDINATES[1]),
    cell_index(HALLWAY_COORDINATES[2]),
    cell_index(HALLWAY_COORDINATES[3]),
];

/// Where each cell is and which cell each map square holds, computed from
/// [`LAYOUT`] at compile time.
struct Geometry {
    coordinates: [(usize, usize); NUM_CELLS],
    /// The cell at `(row, column)`, [`WALL`] for walls.
    cells: [[usize; SIDE]; SIDE],
}

const WALL: usize = usize::MAX;

const GEOMETRY: Geometry = {
    let mut geometry = Geometry {
        coordinates: [(0, 0); NUM_CELLS],
        cells: [[WALL; SIDE]; SIDE],
    };
    let mut next = 0;
    let mut row = 0;
    while row < SIDE {
        let line = LAYOUT[row].as_bytes();
        assert!(line.len() == SIDE, "every LAYOUT row has SIDE squares");
        let mut column = 0;
        while column < SIDE {
            if line[column] == b' ' {
                geometry.coordinates[next] = (row, column);
                geometry.cells[row][column] = next;
                next += 1;
            }
            column += 1;
        }
        row += 1;
    }
    assert!(next == NUM_CELLS, "LAYOUT has NUM_CELLS open cells");
    geometry
};

/// The cell at `(row, column)`, which must be open (a compile-time helper).
const fn cell_index((row, column): (usize, usize)) -> usize {
    let cell = GEOMETRY.cells[row][column];
    assert!(cell != WALL, "not an open cell");
    cell
}

/// One of the four rooms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Room {
    /// Rows 1–5, columns 1–5 (25 cells).
    NorthWest,
    /// Rows 1–6, columns 7–11 (30 cells).
    NorthEast,
    /// Rows 7–11, columns 1–5 (25 cells).
    SouthWest,
    /// Rows 8–11, columns 7–11 (20 cells).
    SouthEast,
}

impl Room {
    /// The four rooms.
    pub const ALL: [Room; 4] = [
        Room::NorthWest,
        Room::NorthEast,
        Room::SouthWest,
        Room::SouthEast,
    ];

    /// The room's two hallway cells (the lower-numbered first).
    pub fn hallways(self) -> [usize; 2] {
        let [north, west, east, south] = HALLWAYS;
        match self {
            Room::NorthWest => [north, west],
            Room::NorthEast => [north, east],
            Room::SouthWest => [west, south],
            Room::SouthEast => [east, south],
        }
    }

    /// The room's cells (hallways excluded), in increasing order.
    pub fn cells(self) -> impl Iterator<Item = usize> {
        (0..NUM_CELLS).filter(move |&cell| FourRooms::room_of(cell) == Some(self))
    }
}

/// One outcome of a move: probability, next cell, reward, whether it ends
/// the episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Its probability.
    pub probability: f64,
    /// The next cell.
    pub next_cell: usize,
    /// The reward.
    pub reward: f64,
    /// Whether the next cell is the goal.
    pub terminal: bool,
}

/// The four-rooms grid world (see the module docs for the rules).
#[derive(Debug, Clone)]
pub struct FourRooms {
    goal: usize,
    observation_space: Space,
    action_space: Space,
    cell: usize,
    state: [f64; 2],
    has_state: bool,
    rng: EnvRng,
}

impl Default for FourRooms {
    /// The registered `FourRooms-v0`: the goal in the east hallway.
    fn default() -> FourRooms {
        FourRooms::new(DEFAULT_GOAL).expect("the default goal is a cell")
    }
}

impl FourRooms {
    /// The grid with its goal in cell `goal`; errors if `goal` is not in
    /// `0..104`.
    pub fn new(goal: usize) -> Result<FourRooms, EnvError> {
        if goal >= NUM_CELLS {
            return Err(EnvError::InvalidConfig(format!(
                "FourRooms goal {goal} is not a cell (cells are 0..{NUM_CELLS})"
            )));
        }
        let start = if goal == 0 { 1 } else { 0 };
        let (row, column) = FourRooms::coordinates(start);
        Ok(FourRooms {
            goal,
            observation_space: Space::bounded(vec![0.0; NUM_CELLS], vec![1.0; NUM_CELLS]),
            action_space: Space::Discrete { n: NUM_ACTIONS },
            cell: start,
            state: [row as f64, column as f64],
            has_state: false,
            rng: EnvRng::default(),
        })
    }

    /// Applies keyword arguments given as text: `goal` = a cell index in
    /// `0..104`. Anything else is an [`EnvError::InvalidConfig`].
    pub fn with_options(options: &[(&str, &str)]) -> Result<FourRooms, EnvError> {
        let mut goal = DEFAULT_GOAL;
        for &(key, value) in options {
            match key {
                "goal" => {
                    goal = value.trim().parse::<usize>().map_err(|_| {
                        EnvError::InvalidConfig(format!(
                            "FourRooms option goal={value:?} is not a cell index (0..{NUM_CELLS})"
                        ))
                    })?
                }
                _ => {
                    return Err(EnvError::InvalidConfig(format!(
                        "FourRooms has no option {key:?} (it takes goal)"
                    )))
                }
            }
        }
        FourRooms::new(goal)
    }

    /// The goal cell.
    pub fn goal_cell(&self) -> usize {
        self.goal
    }

    /// The agent's cell.
    pub fn agent_cell(&self) -> usize {
        self.cell
    }

    /// The `(row, column)` of `cell` in [`LAYOUT`]; panics if `cell` is not
    /// in `0..104`.
    pub fn coordinates(cell: usize) -> (usize, usize) {
        GEOMETRY.coordinates[cell]
    }

    /// The cell at `(row, column)`, None for a wall or a square outside the
    /// map.
    pub fn cell_at(row: usize, column: usize) -> Option<usize> {
        let cell = *GEOMETRY.cells.get(row)?.get(column)?;
        (cell != WALL).then_some(cell)
    }

    /// Whether `(row, column)` is a wall (squares outside the map count as
    /// walls).
    pub fn is_wall(row: usize, column: usize) -> bool {
        FourRooms::cell_at(row, column).is_none()
    }

    /// The room `cell` lies in; None for the four hallways.
    pub fn room_of(cell: usize) -> Option<Room> {
        let (row, column) = FourRooms::coordinates(cell);
        // The wall between west and east is column 6; the one between north
        // and south is row 6 in the west and row 7 in the east. The squares
        // open on those walls are the hallways.
        match column {
            ..=5 if row < 6 => Some(Room::NorthWest),
            ..=5 if row > 6 => Some(Room::SouthWest),
            7.. if row < 7 => Some(Room::NorthEast),
            7.. if row > 7 => Some(Room::SouthEast),
            _ => None,
        }
    }

    /// Whether `cell` is one of the four hallways.
    pub fn is_hallway(cell: usize) -> bool {
        HALLWAYS.contains(&cell)
    }

    /// The two rooms a hallway joins, None if `cell` is not a hallway.
    pub fn hallway_rooms(cell: usize) -> Option<[Room; 2]> {
        let [north, west, east, south] = HALLWAYS;
        match cell {
            c if c == north => Some([Room::NorthWest, Room::NorthEast]),
            c if c == west => Some([Room::NorthWest, Room::SouthWest]),
            c if c == east => Some([Room::NorthEast, Room::SouthEast]),
            c if c == south => Some([Room::SouthWest, Room::SouthEast]),
            _ => None,
        }
    }

    /// Where the move `direction` ([`UP`], [`DOWN`], [`LEFT`], [`RIGHT`])
    /// leads from `cell`: the neighbour, or `cell` itself when a wall is in
    /// the way.
    pub fn move_target(cell: usize, direction: usize) -> usize {
        let (row, column) = FourRooms::coordinates(cell);
        // Open cells have a wall on every side of the map, so the
        // neighbours stay inside it.
        let (row, column) = match direction {
            UP => (row - 1, column),
            DOWN => (row + 1, column),
            LEFT => (row, column - 1),
            _ => (row, column + 1),
        };
        FourRooms::cell_at(row, column).unwrap_or(cell)
    }

    /// The outcomes of choosing `action` in `cell`: the chosen move with
    /// probability 2/3, each other move with 1/9 (outcomes with the same
    /// next cell are listed separately).
    pub fn transitions(&self, cell: usize, action: usize) -> impl Iterator<Item = Transition> + '_ {
        (0..NUM_ACTIONS).map(move |executed| {
            let next_cell = FourRooms::move_target(cell, executed);
            let terminal = next_cell == self.goal;
            Transition {
                probability: if executed == action {
                    SUCCESS_PROBABILITY
                } else {
                    SLIP_PROBABILITY
                },
                next_cell,
                reward: if terminal { GOAL_REWARD } else { 0.0 },
                terminal,
            }
        })
    }

    fn place(&mut self, cell: usize) {
        self.cell = cell;
        let (row, column) = FourRooms::coordinates(cell);
        self.state = [row as f64, column as f64];
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs.fill(0.0);
        obs[self.cell] = 1.0;
    }

    /// The map as text: `#` walls, `A` the agent, `G` the goal, `.` other
    /// cells, one line per row.
    pub fn render_text(&self) -> String {
        let mut text = String::with_capacity(SIDE * (SIDE + 1));
        for row in 0..SIDE {
            for column in 0..SIDE {
                text.push(match FourRooms::cell_at(row, column) {
                    None => '#',
                    Some(cell) if cell == self.cell => 'A',
                    Some(cell) if cell == self.goal => 'G',
                    Some(_) => '.',
                });
            }
            text.push('\n');
        }
        text
    }
}

impl Env for FourRooms {
    crate::classic::spaces_observe_and_state!(fields);

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        let draw = self.rng.for_reset(seed).below(NUM_CELLS as u64 - 1) as usize;
        // Uniform over the cells other than the goal.
        self.place(if draw >= self.goal { draw + 1 } else { draw });
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = self.action_space.discrete_action(&action)?;
        check_ready(&self.observation_space, obs, self.has_state)?;
        // 0..6 (probability 2/3): the chosen move; 6, 7, 8: the others.
        let draw = self.rng.generator().below(9) as usize;
        let executed = if draw < 6 {
            action
        } else {
            let other = draw - 6;
            if other < action {
                other
            } else {
                other + 1
            }
        };
        let next = FourRooms::move_target(self.cell, executed);
        self.place(next);
        let terminated = next == self.goal;
        self.write_obs(obs);
        Ok(Step {
            reward: if terminated { GOAL_REWARD } else { 0.0 },
            terminated,
            truncated: false,
        })
    }

    /// Places the agent at `(row, column)`, which must be an open cell of
    /// [`LAYOUT`].
    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        let [row, column]: [f64; 2] = state_values(state)?;
        let cell = (whole_below(row, SIDE) && whole_below(column, SIDE))
            .then(|| FourRooms::cell_at(row as usize, column as usize))
            .flatten()
            .ok_or_else(|| {
                EnvError::InvalidConfig(format!(
                    "FourRooms state ({row}, {column}) is not an open cell of the map"
                ))
            })?;
        self.place(cell);
        self.has_state = true;
        Ok(())
    }

    fn render(&self) -> Option<String> {
        Some(self.render_text())
    }

    /// The goal (checked on restore), the agent's cell, whether the env
    /// was reset, and the generator (format `FourRooms` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new("FourRooms", 1);
        encoder
            .usize(self.goal)
            .usize(self.cell)
            .bool(self.has_state)
            .env_rng(&self.rng);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "FourRooms", 1)?;
        let goal = decoder.usize("goal")?;
        check_same(&decoder, "goal", goal, self.goal)?;
        let cell = decoder.usize("cell")?;
        if cell >= NUM_CELLS {
            return Err(decoder.error(format!("cell {cell} is not in 0..{NUM_CELLS}")));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_geometry_is_the_papers() {
        assert_eq!(FourRooms::coordinates(0), (1, 1));
        assert_eq!(FourRooms::coordinates(NUM_CELLS - 1), (11, 11));
        assert_eq!(FourRooms::coordinates(DEFAULT_GOAL), (7, 9));
        assert_eq!(HALLWAYS[2], DEFAULT_GOAL);
        let sizes: Vec<usize> = Room::ALL.iter().map(|r| r.cells().count()).collect();
        assert_eq!(sizes, [25, 30, 25, 20]);
        let hallways: Vec<usize> = (0..NUM_CELLS)
            .filter(|&c| FourRooms::room_of(c).is_none())
            .collect();
        let mut expected = HALLWAYS.to_vec();
        expected.sort();
        assert_eq!(hallways, expected);
        for cell in 0..NUM_CELLS {
            let (row, column) = FourRooms::coordinates(cell);
            assert_eq!(FourRooms::cell_at(row, column), Some(cell));
        }
    }

    #[test]
    fn render_shows_walls_agent_and_goal() {
        let mut env = FourRooms::default();
        env.set_state(&[1.0, 1.0], StateDtype::F64).unwrap();
        let text = env.render().unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), SIDE);
        assert_eq!(lines[0], "#############");
        assert_eq!(lines[1], "#A....#.....#");
        assert_eq!(lines[7], "#.....###G###");
    }
}
