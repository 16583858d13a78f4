//! Gymnasium's toy-text grid worlds, ported exactly (Gymnasium 1.4.0's
//! `frozen_lake.py`, `cliffwalking.py` and `taxi.py`): `FrozenLake-v1`,
//! `FrozenLake8x8-v1`, `CliffWalking-v1`, `CliffWalkingSlippery-v1` and
//! `Taxi-v4` (its `fickle_passenger` option is not ported, and the action
//! mask Gymnasium puts in Taxi's infos is not the env's mask here: a
//! learner may take any action, as on Gymnasium's env).
//!
//! Each is a table of transitions `P[s][a] = [(p, s′, r, terminated), …]`
//! built as Gymnasium builds it; a step draws u = `np_random.random()` and
//! takes the first outcome whose cumulative probability exceeds u
//! (`categorical_sample`), and a reset draws the start the same way, so
//! a seed gives Gymnasium's episode.
//!
//! The observation is `Discrete(nS)`: the state's index, one value (the
//! learners one-hot it, as SB3 does; the tabular ones index their table
//! with it).
//!
//! * **FrozenLake**: walk from `S` to `G` on a map of frozen cells `F`
//!   and holes `H` (the 4×4 and 8×8 maps are Gymnasium's `MAPS`); actions
//!   left 0, down 1, right 2, up 3. On slippery ice (`is_slippery`, the
//!   default) the intended move happens with probability `success_rate`
//!   (1/3) and each perpendicular one with (1 − success_rate)/2. Reward 1
//!   on reaching `G` (`reward_schedule` (1, 0, 0)); a hole or the goal
//!   ends the episode. Time limits 100 (4×4) and 200 (8×8).
//! * **CliffWalking**: a 4×12 grid, start at the bottom left, goal at the
//!   bottom right, the cliff between them; actions up 0, right 1, down 2,
//!   left 3. Every step costs −1; stepping into the cliff costs −100 and
//!   sends the agent back to the start (the episode goes on). Slippery:
//!   the intended move or either perpendicular one, 1/3 each. No time
//!   limit (Gymnasium registers none).

use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::rng::EnvRng;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::{check_obs_len, state_values, Space};

/// One outcome of a transition: probability, next state, reward, terminated.
type Outcome = (f64, usize, f64, bool);

/// Gymnasium's FrozenLake maps.
pub const FROZEN_LAKE_4X4: [&str; 4] = ["SFFF", "FHFH", "FFFH", "HFFG"];
/// The 8×8 map.
pub const FROZEN_LAKE_8X8: [&str; 8] = [
    "SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF", "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG",
];

/// A toy-text env: its transition table, the start distribution, the
/// state and the generator.
#[derive(Debug, Clone)]
pub struct ToyText {
    name: &'static str,
    transitions: Vec<Vec<Vec<Outcome>>>,
    initial: Vec<f64>,
    /// Rows and columns of the state table as a grid, for `state()` and
    /// `set_state`: the map's (Taxi: 25 taxi cells × 20 passenger and
    /// destination pairs).
    shape: (usize, usize),
    observation_space: Space,
    action_space: Space,
    state: usize,
    physical: [f64; 2],
    has_state: bool,
    rng: EnvRng,
}

/// Gymnasium's `categorical_sample`: the first index whose cumulative
/// probability exceeds `u` (index 0 when none does, as `np.argmax` of an
/// all-false array).
fn categorical(probabilities: impl Iterator<Item = f64>, u: f64) -> usize {
    let mut sum = 0.0;
    for (i, p) in probabilities.enumerate() {
        sum += p;
        if sum > u {
            return i;
        }
    }
    0
}

impl ToyText {
    fn new(
        name: &'static str,
        shape: (usize, usize),
        transitions: Vec<Vec<Vec<Outcome>>>,
        initial: Vec<f64>,
    ) -> ToyText {
        ToyText {
            name,
            observation_space: Space::Discrete {
                n: transitions.len(),
            },
            action_space: Space::Discrete { n: 4 },
            transitions,
            initial,
            shape,
            state: 0,
            physical: [0.0; 2],
            has_state: false,
            rng: EnvRng::default(),
        }
    }

    /// FrozenLake on `map` (rows of `S`, `F`, `H`, `G`; exactly one `S`
    /// is not required: the start is uniform over the `S` cells, as
    /// Gymnasium's), slippery or not, with the intended move's probability
    /// `success_rate` on slippery ice.
    pub fn frozen_lake(
        map: &[&str],
        is_slippery: bool,
        success_rate: f64,
    ) -> Result<ToyText, EnvError> {
        let nrow = map.len();
        let ncol = map.first().map_or(0, |r| r.len());
        let cells: Vec<&[u8]> = map.iter().map(|r| r.as_bytes()).collect();
        if nrow == 0 || ncol == 0 || cells.iter().any(|r| r.len() != ncol) {
            return Err(EnvError::InvalidConfig(
                "a FrozenLake map needs rows of one length".into(),
            ));
        }
        if let Some(&bad) = cells
            .iter()
            .flat_map(|r| r.iter())
            .find(|c| !b"SFHG".contains(c))
        {
            return Err(EnvError::InvalidConfig(format!(
                "a FrozenLake map has only S, F, H and G cells, not {:?}",
                bad as char
            )));
        }
        if !(0.0..=1.0).contains(&success_rate) {
            return Err(EnvError::InvalidConfig(format!(
                "FrozenLake success_rate must be in [0, 1], got {success_rate}"
            )));
        }
        let starts = cells
            .iter()
            .flat_map(|r| r.iter())
            .filter(|&&c| c == b'S')
            .count();
        if starts == 0 {
            return Err(EnvError::InvalidConfig(
                "a FrozenLake map needs an S".into(),
            ));
        }
        let fail_rate = (1.0 - success_rate) / 2.0;
        // LEFT 0, DOWN 1, RIGHT 2, UP 3.
        let moved = |row: usize, col: usize, a: usize| match a {
            0 => (row, col.saturating_sub(1)),
            1 => ((row + 1).min(nrow - 1), col),
            2 => (row, (col + 1).min(ncol - 1)),
            _ => (row.saturating_sub(1), col),
        };
        let outcome = |row: usize, col: usize, a: usize, p: f64| -> Outcome {
            let (r, c) = moved(row, col, a);
            let letter = cells[r][c];
            let reward = if letter == b'G' { 1.0 } else { 0.0 };
            (p, r * ncol + c, reward, letter == b'G' || letter == b'H')
        };
        let mut transitions = Vec::with_capacity(nrow * ncol);
        for (row, letters) in cells.iter().enumerate() {
            for (col, &letter) in letters.iter().enumerate() {
                let s = row * ncol + col;
                let terminal = matches!(letter, b'G' | b'H');
                transitions.push(
                    (0..4)
                        .map(|a| {
                            if terminal {
                                vec![(1.0, s, 0.0, true)]
                            } else if is_slippery {
                                [(a + 3) % 4, a, (a + 1) % 4]
                                    .iter()
                                    .map(|&b| {
                                        let p = if b == a { success_rate } else { fail_rate };
                                        outcome(row, col, b, p)
                                    })
                                    .collect()
                            } else {
                                vec![outcome(row, col, a, 1.0)]
                            }
                        })
                        .collect(),
                );
            }
        }
        let initial = cells
            .iter()
            .flat_map(|r| r.iter())
            .map(|&c| if c == b'S' { 1.0 / starts as f64 } else { 0.0 })
            .collect();
        Ok(ToyText::new(
            "FrozenLake",
            (nrow, ncol),
            transitions,
            initial,
        ))
    }

    /// FrozenLake with Gymnasium's keyword arguments as text: `map_name`
    /// (`4x4`, `8x8`), `desc` (rows separated by commas, e.g.
    /// `SFF,FHF,FFG`), `is_slippery`, `success_rate`; `default_map` when
    /// neither names one.
    pub fn frozen_lake_with(
        default_map: &[&str],
        options: &[(&str, &str)],
    ) -> Result<ToyText, EnvError> {
        let mut map: Vec<String> = default_map.iter().map(|r| r.to_string()).collect();
        let (mut slippery, mut success_rate) = (true, 1.0 / 3.0);
        for &(key, value) in options {
            let value = value.trim();
            match key {
                "map_name" => {
                    map = match value.trim_matches(|c| c == '"' || c == '\'') {
                        "4x4" => FROZEN_LAKE_4X4.iter().map(|r| r.to_string()).collect(),
                        "8x8" => FROZEN_LAKE_8X8.iter().map(|r| r.to_string()).collect(),
                        other => {
                            return Err(EnvError::InvalidConfig(format!(
                                "FrozenLake map_name is 4x4 or 8x8, not {other:?}"
                            )))
                        }
                    }
                }
                "desc" => map = value.split(',').map(|r| r.trim().to_string()).collect(),
                "is_slippery" => slippery = parse_bool("FrozenLake", key, value)?,
                "success_rate" => {
                    success_rate = value.parse().map_err(|_| {
                        EnvError::InvalidConfig(format!(
                            "FrozenLake success_rate={value:?} is not a number"
                        ))
                    })?
                }
                _ => {
                    return Err(EnvError::InvalidConfig(format!(
                        "FrozenLake has no option {key:?} (it takes map_name, desc, is_slippery, success_rate)"
                    )))
                }
            }
        }
        let rows: Vec<&str> = map.iter().map(String::as_str).collect();
        ToyText::frozen_lake(&rows, slippery, success_rate)
    }

    /// CliffWalking, slippery or not.
    pub fn cliff_walking(is_slippery: bool) -> ToyText {
        let (nrow, ncol) = (4usize, 12usize);
        let start = 3 * ncol;
        // UP 0, RIGHT 1, DOWN 2, LEFT 3.
        let delta = |a: usize| -> (isize, isize) {
            match a {
                0 => (-1, 0),
                1 => (0, 1),
                2 => (1, 0),
                _ => (0, -1),
            }
        };
        let mut transitions = Vec::with_capacity(nrow * ncol);
        for row in 0..nrow {
            for col in 0..ncol {
                transitions.push(
                    (0..4)
                        .map(|a| {
                            let moves: Vec<usize> = if is_slippery {
                                vec![(a + 3) % 4, a, (a + 1) % 4]
                            } else {
                                vec![a]
                            };
                            let p = 1.0 / moves.len() as f64;
                            moves
                                .into_iter()
                                .map(|m| {
                                    let (dr, dc) = delta(m);
                                    let r =
                                        (row as isize + dr).clamp(0, nrow as isize - 1) as usize;
                                    let c =
                                        (col as isize + dc).clamp(0, ncol as isize - 1) as usize;
                                    if r == 3 && (1..ncol - 1).contains(&c) {
                                        (p, start, -100.0, false)
                                    } else {
                                        (p, r * ncol + c, -1.0, (r, c) == (3, ncol - 1))
                                    }
                                })
                                .collect()
                        })
                        .collect(),
                );
            }
        }
        let mut initial = vec![0.0; nrow * ncol];
        initial[start] = 1.0;
        ToyText::new("CliffWalking", (nrow, ncol), transitions, initial)
    }

    /// CliffWalking with Gymnasium's keyword argument `is_slippery` as text.
    pub fn cliff_walking_with(
        slippery: bool,
        options: &[(&str, &str)],
    ) -> Result<ToyText, EnvError> {
        let mut slippery = slippery;
        for &(key, value) in options {
            match key {
                "is_slippery" => slippery = parse_bool("CliffWalking", key, value)?,
                _ => {
                    return Err(EnvError::InvalidConfig(format!(
                        "CliffWalking has no option {key:?} (it takes is_slippery)"
                    )))
                }
            }
        }
        Ok(ToyText::cliff_walking(slippery))
    }

    /// Taxi (Dietterich 2000; Gymnasium's `Taxi-v4`): a 5×5 grid with
    /// walls, four stands R, G, Y, B; pick the passenger up at one and drop
    /// them at another. The state `((row·5 + col)·5 + passenger)·4 +
    /// destination` (passenger 4: in the taxi), 500 in all; actions south
    /// 0, north 1, east 2, west 3, pickup 4, dropoff 5. Every step costs −1,
    /// an illegal pickup or dropoff −10; delivering pays 20 and ends the
    /// episode; the start is uniform over the 300 states with the
    /// passenger waiting at a stand other than the destination. On a rainy
    /// road (`is_rainy`) a move goes where intended with probability
    /// `rainy_probability` (0.8) and to either side with half the rest.
    pub fn taxi(is_rainy: bool, rainy_probability: f64) -> Result<ToyText, EnvError> {
        if !(0.0..=1.0).contains(&rainy_probability) {
            return Err(EnvError::InvalidConfig(format!(
                "Taxi rainy_probability must be in [0, 1], got {rainy_probability}"
            )));
        }
        const MAP: [&str; 7] = [
            "+---------+",
            "|R: | : :G|",
            "| : | : : |",
            "| : : : : |",
            "| | : | : |",
            "|Y| : |B: |",
            "+---------+",
        ];
        const STANDS: [(usize, usize); 4] = [(0, 0), (0, 4), (4, 0), (4, 3)];
        let desc: Vec<&[u8]> = MAP.iter().map(|r| r.as_bytes()).collect();
        let encode = |row: usize, col: usize, pass: usize, dest: usize| {
            ((row * 5 + col) * 5 + pass) * 4 + dest
        };
        // Whether the wall east (west) of (row, col) is open.
        let east_open = |row: usize, col: usize| desc[1 + row][2 * col + 2] == b':';
        let west_open = |row: usize, col: usize| desc[1 + row][2 * col] == b':';
        let pickup = |taxi: (usize, usize), pass: usize| -> (usize, f64) {
            if pass < 4 && taxi == STANDS[pass] {
                (4, -1.0)
            } else {
                (pass, -10.0)
            }
        };
        let dropoff = |taxi: (usize, usize), pass: usize, dest: usize| -> (usize, f64, bool) {
            if taxi == STANDS[dest] && pass == 4 {
                (dest, 20.0, true)
            } else if pass == 4 && STANDS.contains(&taxi) {
                let stand = STANDS.iter().position(|&l| l == taxi).unwrap_or(pass);
                (stand, -1.0, false)
            } else {
                (pass, -10.0, false)
            }
        };
        // A sideways slip on a rainy road: blocked by the walls it meets.
        let slide = |row: usize, col: usize, (dr, dc): (isize, isize)| -> (usize, usize) {
            let r = (row as isize + dr).clamp(0, 4) as usize;
            let c = (col as isize + dc).clamp(0, 4) as usize;
            if (dc == 1 && desc[1 + r][2 * c] != b':')
                || (dc == -1 && desc[1 + r][2 * c + 2] != b':')
            {
                (row, col)
            } else {
                (r, c)
            }
        };
        let lateral = (1.0 - rainy_probability) / 2.0;
        let mut transitions = vec![Vec::new(); 500];
        let mut initial = vec![0.0; 500];
        for row in 0..5 {
            for col in 0..5 {
                for pass in 0..5 {
                    for dest in 0..4 {
                        let state = encode(row, col, pass, dest);
                        if pass < 4 && pass != dest {
                            initial[state] += 1.0;
                        }
                        let taxi = (row, col);
                        let actions = (0..6)
                            .map(|action| {
                                let (mut r, mut c, mut p) = (row, col, pass);
                                let (mut reward, mut done) = (-1.0, false);
                                let can_move = match action {
                                    0 => row < 4,
                                    1 => row > 0,
                                    2 => east_open(row, col),
                                    3 => west_open(row, col),
                                    _ => false,
                                };
                                match action {
                                    0 => r = (row + 1).min(4),
                                    1 => r = row.saturating_sub(1),
                                    2 if can_move => c = (col + 1).min(4),
                                    3 if can_move => c = col.saturating_sub(1),
                                    4 => (p, reward) = pickup(taxi, pass),
                                    5 => (p, reward, done) = dropoff(taxi, pass, dest),
                                    _ => {}
                                }
                                let intended = encode(r, c, p, dest);
                                if !is_rainy || action > 3 {
                                    return vec![(1.0, intended, reward, done)];
                                }
                                // Rainy: (intended, left, right) as Gymnasium's table.
                                let sides: [(isize, isize); 2] = match action {
                                    0 => [(0, 1), (0, -1)],
                                    1 => [(0, -1), (0, 1)],
                                    2 => [(-1, 0), (1, 0)],
                                    _ => [(1, 0), (-1, 0)],
                                };
                                let (intended, left, right) = if can_move {
                                    let step: (isize, isize) = match action {
                                        0 => (1, 0),
                                        1 => (-1, 0),
                                        2 => (0, 1),
                                        _ => (0, -1),
                                    };
                                    let r = (row as isize + step.0).clamp(0, 4) as usize;
                                    let c = (col as isize + step.1).clamp(0, 4) as usize;
                                    let (lr, lc) = slide(row, col, sides[0]);
                                    let (rr, rc) = slide(row, col, sides[1]);
                                    (
                                        encode(r, c, p, dest),
                                        encode(lr, lc, p, dest),
                                        encode(rr, rc, p, dest),
                                    )
                                } else {
                                    (state, state, state)
                                };
                                vec![
                                    (rainy_probability, intended, -1.0, done),
                                    (lateral, left, -1.0, done),
                                    (lateral, right, -1.0, done),
                                ]
                            })
                            .collect();
                        transitions[state] = actions;
                    }
                }
            }
        }
        let total: f64 = initial.iter().sum();
        for p in &mut initial {
            *p /= total;
        }
        let mut taxi = ToyText::new("Taxi", (25, 20), transitions, initial);
        taxi.action_space = Space::Discrete { n: 6 };
        Ok(taxi)
    }

    /// Taxi with Gymnasium's keyword arguments as text: `is_rainy`,
    /// `rainy_probability` (`fickle_passenger` is not ported).
    pub fn taxi_with(options: &[(&str, &str)]) -> Result<ToyText, EnvError> {
        let (mut rainy, mut probability) = (false, 0.8);
        for &(key, value) in options {
            match key {
                "is_rainy" => rainy = parse_bool("Taxi", key, value)?,
                "rainy_probability" => {
                    probability = value.trim().parse().map_err(|_| {
                        EnvError::InvalidConfig(format!(
                            "Taxi rainy_probability={value:?} is not a number"
                        ))
                    })?
                }
                _ => {
                    return Err(EnvError::InvalidConfig(format!(
                        "Taxi has no option {key:?} (it takes is_rainy, rainy_probability; fickle_passenger is not ported)"
                    )))
                }
            }
        }
        ToyText::taxi(rainy, probability)
    }

    /// The state's index.
    pub fn state_index(&self) -> usize {
        self.state
    }

    fn place(&mut self, s: usize, obs: &mut [f32]) {
        self.state = s;
        self.physical = [(s / self.shape.1) as f64, (s % self.shape.1) as f64];
        obs[0] = s as f32;
    }
}

fn parse_bool(env: &str, key: &str, value: &str) -> Result<bool, EnvError> {
    crate::registry::option_bool(value).ok_or_else(|| {
        EnvError::InvalidConfig(format!("{env} {key}={value:?} is not true or false"))
    })
}

impl Env for ToyText {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        let u = self.rng.for_reset(seed).next_double();
        let s = categorical(self.initial.iter().copied(), u);
        self.has_state = true;
        self.place(s, obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        if !self.has_state {
            return Err(EnvError::StepBeforeReset);
        }
        let a = self.action_space.discrete_action(&action)?;
        let u = self.rng.generator().next_double();
        let outcomes = &self.transitions[self.state][a];
        let (_, next, reward, terminated) = outcomes[categorical(outcomes.iter().map(|o| o.0), u)];
        self.place(next, obs);
        Ok(Step {
            reward,
            terminated,
            truncated: false,
        })
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        if !self.has_state {
            return Err(EnvError::StepBeforeReset);
        }
        obs[0] = self.state as f32;
        Ok(())
    }

    /// `[row, column]`.
    fn state(&self) -> &[f64] {
        &self.physical
    }

    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        let [row, col]: [f64; 2] = state_values(state)?;
        let (nrow, ncol) = self.shape;
        if !(row >= 0.0 && col >= 0.0 && row < nrow as f64 && col < ncol as f64)
            || row.fract() != 0.0
            || col.fract() != 0.0
        {
            return Err(EnvError::InvalidConfig(format!(
                "{} state ({row}, {col}) is not a cell of the {nrow}×{ncol} grid",
                self.name
            )));
        }
        let mut obs = [0.0];
        self.place(row as usize * ncol + col as usize, &mut obs);
        self.has_state = true;
        Ok(())
    }

    /// The table's size (checked on restore), the state, whether the env
    /// was reset, and the generator (format `ToyText` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new("ToyText", 1);
        encoder
            .usize(self.transitions.len())
            .usize(self.state)
            .bool(self.has_state)
            .env_rng(&self.rng);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "ToyText", 1)?;
        let states = decoder.usize("states")?;
        check_same(&decoder, "states", states, self.transitions.len())?;
        let state = decoder.usize("state")?;
        if state >= states {
            return Err(decoder.error(format!("state {state} is not in 0..{states}")));
        }
        let has_state = decoder.bool("reset flag")?;
        let rng = decoder.env_rng()?;
        decoder.finish()?;
        let mut obs = [0.0];
        self.place(state, &mut obs);
        self.has_state = has_state;
        self.rng = rng;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lake_is_gymnasiums_table() {
        let lake = ToyText::frozen_lake(&FROZEN_LAKE_4X4, true, 1.0 / 3.0).unwrap();
        // State 14 (row 3, column 2), action right, in Gymnasium's order
        // [(a − 1) % 4, a, (a + 1) % 4]: slips down (stays at the bottom),
        // goes right into the goal, or slips up.
        let right = &lake.transitions[14][2];
        assert_eq!(right.len(), 3);
        assert_eq!((right[0].1, right[1].1, right[2].1), (14, 15, 10));
        assert_eq!((right[1].2, right[1].3), (1.0, true));
        // A hole is absorbing.
        assert_eq!(lake.transitions[5][0], vec![(1.0, 5, 0.0, true)]);
    }

    #[test]
    fn walking_off_the_cliff_costs_100_and_restarts() {
        let mut cliff = ToyText::cliff_walking(false);
        let mut obs = [0.0];
        cliff.reset(Some(0), &mut obs).unwrap();
        assert_eq!(obs[0], 36.0);
        let step = cliff.step(Action::Discrete(1), &mut obs).unwrap();
        assert_eq!(
            (obs[0], step.reward, step.terminated),
            (36.0, -100.0, false)
        );
        cliff.step(Action::Discrete(0), &mut obs).unwrap();
        for _ in 0..11 {
            cliff.step(Action::Discrete(1), &mut obs).unwrap();
        }
        let step = cliff.step(Action::Discrete(2), &mut obs).unwrap();
        assert_eq!((obs[0], step.terminated), (47.0, true));
    }

    #[test]
    fn bad_maps_and_options_say_what_is_wrong() {
        assert!(ToyText::frozen_lake(&["SFX"], false, 0.5).is_err());
        assert!(ToyText::frozen_lake_with(&FROZEN_LAKE_4X4, &[("map_name", "5x5")]).is_err());
        assert!(ToyText::frozen_lake_with(&FROZEN_LAKE_4X4, &[("slippery", "true")]).is_err());
        let lake = ToyText::frozen_lake_with(
            &FROZEN_LAKE_4X4,
            &[("desc", "SF,FG"), ("is_slippery", "false")],
        )
        .unwrap();
        assert_eq!(lake.observation_space, Space::Discrete { n: 4 });
    }
}
