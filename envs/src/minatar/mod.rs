//! MinAtar (Young & Tian 2019, "MinAtar: An Atari-Inspired Testbed for
//! Thorough and Reproducible Reinforcement Learning Experiments"): five
//! Atari games on a 10×10 grid of boolean channels, ported from the
//! `minatar` Python package (version 1.0.15, `minatar/environment.py` and
//! `minatar/environments/*.py`).
//!
//! Each game keeps the package's rules, channels and their order, rewards,
//! termination, difficulty ramping and the order of its random draws.
//! The generator is the package's: one `np.random.RandomState(seed)`
//! ([`Mt19937`]) shared by the sticky-action wrapper and the game, so a seed
//! gives the same episode as `env.seed(seed); env.reset()` in Python (checked
//! by `tests/minatar_parity.rs` against recorded episodes and random-policy
//! returns).
//!
//! What the games share lives here:
//!
//! * **Actions.** The package's six actions `n, l, u, r, d, f` (no-op, left,
//!   up, right, down, fire), and per game a minimal action set of the ones
//!   that do something. The `-v1` ids act on the minimal set, the `-v0` ids
//!   on all six, as the package's Gymnasium registration (`minatar/gym.py`).
//! * **Sticky actions.** Before every step one uniform draw decides whether
//!   the previous action is repeated instead (probability 0.1 by default);
//!   the draw happens even at probability 0, and the previous action
//!   survives a reset, as in `Environment.act`.
//! * **Observations.** The package's `[10, 10, C]` boolean state as `f32`
//!   in channel-first layout `[C, 10, 10]`: value `obs[c·100 + row·10 + col]`
//!   is 1 when channel `c` is on at that cell, ready for a convolution.
//! * **Episodes.** A step on a finished game returns reward 0 and
//!   `terminated`, as `Env.act` does. The package registers no time limit
//!   (Freeway ends itself after 2,500 frames), so neither does [`crate::make`].
//! * **Ramping.** Asterix, Seaquest and SpaceInvaders speed up as the
//!   episode goes on unless `difficulty_ramping` is off; Breakout and
//!   Freeway do not ramp.

mod asterix;
mod breakout;
mod freeway;
mod seaquest;
mod space_invaders;

use std::fmt;

use crate::env::{Action, Env, Step};
use crate::error::EnvError;
use crate::rng::Mt19937;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, Space};

/// The side of the square grid.
pub const GRID: usize = 10;

/// The package's action names, by full-set index: no-op, left, up, right,
/// down, fire.
pub const ACTION_NAMES: [&str; 6] = ["n", "l", "u", "r", "d", "f"];

/// One of the six actions of the full set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Move {
    Noop,
    Left,
    Up,
    Right,
    Down,
    Fire,
}

impl Move {
    fn from_index(index: usize) -> Move {
        match index {
            0 => Move::Noop,
            1 => Move::Left,
            2 => Move::Up,
            3 => Move::Right,
            4 => Move::Down,
            _ => Move::Fire,
        }
    }
}

/// The five games.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Game {
    /// Dodge enemies and pick up gold that cross the screen in rows.
    Asterix,
    /// Bounce a ball off a paddle into three rows of bricks.
    Breakout,
    /// Walk a chicken up across eight lanes of traffic.
    Freeway,
    /// Shoot fish and subs, rescue divers, surface for oxygen.
    Seaquest,
    /// Shoot down a descending block of aliens.
    SpaceInvaders,
}

impl Game {
    /// All five, in the package's (alphabetical) order.
    pub const ALL: [Game; 5] = [
        Game::Asterix,
        Game::Breakout,
        Game::Freeway,
        Game::Seaquest,
        Game::SpaceInvaders,
    ];

    /// The kind in this game's snapshots, e.g. `MinAtar/SpaceInvaders`.
    fn snapshot_kind(self) -> &'static str {
        match self {
            Game::Asterix => "MinAtar/Asterix",
            Game::Breakout => "MinAtar/Breakout",
            Game::Freeway => "MinAtar/Freeway",
            Game::Seaquest => "MinAtar/Seaquest",
            Game::SpaceInvaders => "MinAtar/SpaceInvaders",
        }
    }

    /// The package's module name, e.g. `space_invaders`.
    pub fn module_name(self) -> &'static str {
        match self {
            Game::Asterix => "asterix",
            Game::Breakout => "breakout",
            Game::Freeway => "freeway",
            Game::Seaquest => "seaquest",
            Game::SpaceInvaders => "space_invaders",
        }
    }

    /// The name in the Gymnasium ids, e.g. `SpaceInvaders`.
    pub fn title(self) -> &'static str {
        match self {
            Game::Asterix => "Asterix",
            Game::Breakout => "Breakout",
            Game::Freeway => "Freeway",
            Game::Seaquest => "Seaquest",
            Game::SpaceInvaders => "SpaceInvaders",
        }
    }

    /// The channel names in channel order (the package's `channels` dict).
    pub fn channel_names(self) -> &'static [&'static str] {
        match self {
            Game::Asterix => &["player", "enemy", "trail", "gold"],
            Game::Breakout => &["paddle", "ball", "trail", "brick"],
            Game::Freeway => &[
                "chicken", "car", "speed1", "speed2", "speed3", "speed4", "speed5",
            ],
            Game::Seaquest => &[
                "sub_front",
                "sub_back",
                "friendly_bullet",
                "trail",
                "enemy_bullet",
                "enemy_fish",
                "enemy_sub",
                "oxygen_guage",
                "diver_guage",
                "diver",
            ],
            Game::SpaceInvaders => &[
                "cannon",
                "alien",
                "alien_left",
                "alien_right",
                "friendly_bullet",
                "enemy_bullet",
            ],
        }
    }

    /// The number of channels `C` of the `[C, 10, 10]` observation.
    pub fn num_channels(self) -> usize {
        self.channel_names().len()
    }

    /// The minimal action set, as indices into [`ACTION_NAMES`].
    pub fn minimal_action_set(self) -> &'static [usize] {
        match self {
            Game::Asterix => &[0, 1, 2, 3, 4],
            Game::Breakout => &[0, 1, 3],
            Game::Freeway => &[0, 2, 4],
            Game::Seaquest => &[0, 1, 2, 3, 4, 5],
            Game::SpaceInvaders => &[0, 1, 3, 5],
        }
    }

    fn logic(self, ramping: bool) -> Box<dyn GameLogic> {
        match self {
            Game::Asterix => Box::new(asterix::Asterix::new(ramping)),
            Game::Breakout => Box::new(breakout::Breakout::new()),
            Game::Freeway => Box::new(freeway::Freeway::new()),
            Game::Seaquest => Box::new(seaquest::Seaquest::new(ramping)),
            Game::SpaceInvaders => Box::new(space_invaders::SpaceInvaders::new(ramping)),
        }
    }
}

/// How a [`MinAtar`] env is set up (the package's `Environment` arguments
/// and the Gymnasium wrapper's `use_minimal_action_set`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinAtarConfig {
    /// The probability that a step repeats the previous action instead of
    /// the given one (default 0.1).
    pub sticky_action_prob: f64,
    /// Whether the games that ramp get harder as the episode goes on
    /// (default true).
    pub difficulty_ramping: bool,
    /// Act on the game's minimal action set (default, the `-v1` ids) or on
    /// all six actions (the `-v0` ids).
    pub minimal_action_set: bool,
}

impl Default for MinAtarConfig {
    fn default() -> MinAtarConfig {
        MinAtarConfig {
            sticky_action_prob: 0.1,
            difficulty_ramping: true,
            minimal_action_set: true,
        }
    }
}

/// Writes cells of a zeroed `[C, 10, 10]` observation.
pub(crate) struct Grid<'a> {
    cells: &'a mut [f32],
}

impl Grid<'_> {
    /// Turns channel `channel` on at `(row, col)`; both must be in `0..10`.
    #[inline]
    pub(crate) fn set(&mut self, channel: usize, row: i32, col: i32) {
        debug_assert!((0..GRID as i32).contains(&row) && (0..GRID as i32).contains(&col));
        self.cells[channel * GRID * GRID + row as usize * GRID + col as usize] = 1.0;
    }
}

/// One game's rules: what the package's `Env` classes implement.
pub(crate) trait GameLogic: Send + fmt::Debug {
    /// The package's `reset()`, drawing from the shared generator.
    fn reset(&mut self, rng: &mut Mt19937);
    /// The package's `act(a)` with a full-set action: `(reward, terminal)`.
    fn act(&mut self, action: Move, rng: &mut Mt19937) -> (f64, bool);
    /// The package's `state()`, written into a zeroed grid.
    fn write_state(&self, grid: &mut Grid<'_>);
    /// The package's `difficulty_ramp()` (None for the games that do not ramp).
    fn difficulty_ramp(&self) -> Option<u32>;
    /// Appends every field that the game's future depends on to a snapshot.
    fn save(&self, encoder: &mut Encoder);
    /// The game in the state that `save` wrote, with this game's settings
    /// (ramping); built aside so that an error leaves the running game as it is.
    fn load(&self, decoder: &mut Decoder<'_>) -> Result<Box<dyn GameLogic>, EnvError>;
}

/// Appends a 10×10 boolean map (bricks, aliens, bullets), row by row.
pub(crate) fn save_map(encoder: &mut Encoder, map: &[[bool; GRID]; GRID]) {
    for &cell in map.iter().flatten() {
        encoder.bool(cell);
    }
}

/// A map written by [`save_map`].
pub(crate) fn load_map(
    decoder: &mut Decoder<'_>,
    what: &str,
) -> Result<[[bool; GRID]; GRID], EnvError> {
    let mut map = [[false; GRID]; GRID];
    for cell in map.iter_mut().flatten() {
        *cell = decoder.bool(what)?;
    }
    Ok(map)
}

/// Python's `list.remove(items[index])` inside a loop over `items`: removes
/// the *first* element equal to `items[index]` and returns where the element
/// that was at `index` is afterwards (`None` when it was the one removed).
/// Seaquest's loops remove by value while iterating, and equal entities can
/// coexist, so this keeps the package's exact list order.
pub(crate) fn remove_first_equal<T: PartialEq>(items: &mut Vec<T>, index: usize) -> Option<usize> {
    let first = items
        .iter()
        .position(|item| *item == items[index])
        .unwrap_or(index);
    items.remove(first);
    (first != index).then(|| index - 1)
}

/// A MinAtar game as an [`Env`]: the package's `Environment` (sticky actions,
/// shared generator) with the Gymnasium wrapper's action set, observing
/// `[C, 10, 10]` `f32` grids.
#[derive(Debug)]
pub struct MinAtar {
    game: Game,
    config: MinAtarConfig,
    logic: Box<dyn GameLogic>,
    action_set: &'static [usize],
    observation_space: Space,
    action_space: Space,
    rng: Option<Mt19937>,
    last_action: usize,
    has_state: bool,
}

impl MinAtar {
    /// The game with the given settings; errs on a sticky-action
    /// probability outside `[0, 1]`.
    pub fn new(game: Game, config: MinAtarConfig) -> Result<MinAtar, EnvError> {
        if !(0.0..=1.0).contains(&config.sticky_action_prob) {
            return Err(EnvError::InvalidConfig(format!(
                "MinAtar sticky_action_prob must be in [0, 1], got {}",
                config.sticky_action_prob
            )));
        }
        const FULL: [usize; 6] = [0, 1, 2, 3, 4, 5];
        let action_set: &'static [usize] = if config.minimal_action_set {
            game.minimal_action_set()
        } else {
            &FULL
        };
        let cells = game.num_channels() * GRID * GRID;
        Ok(MinAtar {
            game,
            config,
            logic: game.logic(config.difficulty_ramping),
            action_set,
            observation_space: Space::Box {
                low: vec![0.0; cells],
                high: vec![1.0; cells],
                shape: vec![game.num_channels(), GRID, GRID],
            },
            action_space: Space::Discrete {
                n: action_set.len(),
            },
            rng: None,
            last_action: 0,
            has_state: false,
        })
    }

    /// The game with the default settings (sticky actions 0.1, ramping,
    /// minimal action set): `MinAtar/<Game>-v1`.
    pub fn with_defaults(game: Game) -> MinAtar {
        MinAtar::new(game, MinAtarConfig::default()).expect("the default config is valid")
    }

    /// Which game this is.
    pub fn game(&self) -> Game {
        self.game
    }

    /// The settings it was made with.
    pub fn config(&self) -> MinAtarConfig {
        self.config
    }

    /// The full-set action (index into [`ACTION_NAMES`]) of each action of
    /// the action space.
    pub fn action_set(&self) -> &'static [usize] {
        self.action_set
    }

    /// The game's difficulty level (`difficulty_ramp()` in the package;
    /// None for Breakout and Freeway).
    pub fn difficulty_ramp(&self) -> Option<u32> {
        self.logic.difficulty_ramp()
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs.fill(0.0);
        self.logic.write_state(&mut Grid { cells: obs });
    }
}

impl Env for MinAtar {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    /// `env.seed(seed)` (a fresh `RandomState(seed)`) when `seed` is given,
    /// then `env.reset()`.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        let rng = match seed {
            Some(seed) => self.rng.insert(Mt19937::seed_u64(seed)),
            None => self.rng.get_or_insert_with(Mt19937::from_system_entropy),
        };
        self.logic.reset(rng);
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    #[inline]
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let index = self.action_space.discrete_action(&action)?;
        check_ready(&self.observation_space, obs, self.has_state)?;
        let rng = self.rng.as_mut().ok_or(EnvError::StepBeforeReset)?;
        let mut full = self.action_set[index];
        if rng.random_sample() < self.config.sticky_action_prob {
            full = self.last_action;
        }
        self.last_action = full;
        let (reward, terminated) = self.logic.act(Move::from_index(full), rng);
        self.write_obs(obs);
        Ok(Step {
            reward,
            terminated,
            truncated: false,
        })
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        check_ready(&self.observation_space, obs, self.has_state)?;
        self.write_obs(obs);
        Ok(())
    }

    /// Ten lines of ten characters: `.` for an empty cell, otherwise the
    /// index of the highest channel on there (as the package's
    /// `display_state` colours a cell).
    fn render(&self) -> Option<String> {
        if !self.has_state {
            return None;
        }
        let mut obs = vec![0.0; self.observation_space.flat_dim()];
        self.write_obs(&mut obs);
        let mut text = String::with_capacity(GRID * (GRID + 1));
        for row in 0..GRID {
            for col in 0..GRID {
                let top = (0..self.game.num_channels())
                    .rev()
                    .find(|c| obs[c * GRID * GRID + row * GRID + col] > 0.0);
                text.push(match top {
                    Some(c) => char::from_digit(c as u32, 10).unwrap_or('#'),
                    None => '.',
                });
            }
            text.push('\n');
        }
        Some(text)
    }

    /// The settings (checked on restore), whether the env was reset, the
    /// previous action that sticky actions repeat, the full `RandomState`
    /// (key and position) and every field of the game: its entities,
    /// timers and ramping level (format `MinAtar/<Game>` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new(self.game.snapshot_kind(), 1);
        encoder
            .f64(self.config.sticky_action_prob)
            .bool(self.config.difficulty_ramping)
            .bool(self.config.minimal_action_set)
            .bool(self.has_state)
            .usize(self.last_action);
        match &self.rng {
            Some(rng) => encoder.bool(true).mt19937(rng),
            None => encoder.bool(false),
        };
        self.logic.save(&mut encoder);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, self.game.snapshot_kind(), 1)?;
        let config = self.config;
        let sticky = decoder.f64("sticky action probability")?;
        check_same(
            &decoder,
            "sticky_action_prob",
            sticky,
            config.sticky_action_prob,
        )?;
        let ramping = decoder.bool("ramping flag")?;
        check_same(
            &decoder,
            "difficulty_ramping",
            ramping,
            config.difficulty_ramping,
        )?;
        let minimal = decoder.bool("action set flag")?;
        check_same(
            &decoder,
            "minimal_action_set",
            minimal,
            config.minimal_action_set,
        )?;
        let has_state = decoder.bool("reset flag")?;
        let last_action = decoder.usize("last action")?;
        if last_action >= ACTION_NAMES.len() {
            return Err(decoder.error(format!("last action {last_action} is not one of 0..6")));
        }
        let rng = if decoder.bool("generator flag")? {
            Some(decoder.mt19937()?)
        } else {
            None
        };
        let logic = self.logic.load(&mut decoder)?;
        decoder.finish()?;
        self.has_state = has_state;
        self.last_action = last_action;
        self.rng = rng;
        self.logic = logic;
        Ok(())
    }
}

/// `MinAtar/<Game>-v1` (`FULL = false`) or `-v0` (`FULL = true`) for the
/// registry, by the game's index in [`Game::ALL`].
pub(crate) fn registered<const GAME: usize, const FULL: bool>() -> Box<dyn Env> {
    let config = MinAtarConfig {
        minimal_action_set: !FULL,
        ..MinAtarConfig::default()
    };
    Box::new(MinAtar::new(Game::ALL[GAME], config).expect("the registered configs are valid"))
}

#[cfg(test)]
pub(crate) mod test_support {
    //! Helpers for the games' rules tests.
    use super::*;

    /// The `[C, 10, 10]` observation of a game's state.
    pub(crate) fn observe(logic: &dyn GameLogic, game: Game) -> Vec<f32> {
        let mut obs = vec![0.0; game.num_channels() * GRID * GRID];
        logic.write_state(&mut Grid { cells: &mut obs });
        obs
    }

    /// The cells where channel `channel` is on, as `(row, col)`.
    pub(crate) fn cells(obs: &[f32], channel: usize) -> Vec<(usize, usize)> {
        (0..GRID * GRID)
            .filter(|i| obs[channel * GRID * GRID + i] > 0.0)
            .map(|i| (i / GRID, i % GRID))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spaces_follow_the_game_and_the_action_set() {
        for game in Game::ALL {
            let env = MinAtar::with_defaults(game);
            assert_eq!(
                env.observation_space().flat_dim(),
                game.num_channels() * 100
            );
            assert_eq!(
                env.action_space(),
                &Space::Discrete {
                    n: game.minimal_action_set().len()
                }
            );
            let full = MinAtar::new(
                game,
                MinAtarConfig {
                    minimal_action_set: false,
                    ..MinAtarConfig::default()
                },
            )
            .unwrap();
            assert_eq!(full.action_space(), &Space::Discrete { n: 6 });
        }
        let shape = match MinAtar::with_defaults(Game::Seaquest).observation_space() {
            Space::Box { shape, .. } => shape.clone(),
            other => panic!("{other:?}"),
        };
        assert_eq!(shape, [10, 10, 10]);
    }

    #[test]
    fn bad_actions_and_configs_are_errors() {
        let mut env = MinAtar::with_defaults(Game::Breakout);
        let mut obs = vec![0.0; env.obs_dim()];
        assert_eq!(
            env.step(Action::Discrete(0), &mut obs),
            Err(EnvError::StepBeforeReset)
        );
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(
            env.step(Action::Discrete(3), &mut obs),
            Err(EnvError::ActionOutOfRange { action: 3, n: 3 })
        );
        assert!(matches!(
            env.step(Action::Continuous(&[0.0]), &mut obs),
            Err(EnvError::WrongActionKind { .. })
        ));
        assert!(matches!(
            env.step(Action::Discrete(0), &mut obs[..10]),
            Err(EnvError::WrongObservationLength { .. })
        ));
        let bad = MinAtarConfig {
            sticky_action_prob: 1.5,
            ..MinAtarConfig::default()
        };
        assert!(matches!(
            MinAtar::new(Game::Breakout, bad),
            Err(EnvError::InvalidConfig(_))
        ));
    }

    #[test]
    fn sticky_actions_repeat_the_previous_action() {
        // With probability 1 every step repeats the first action ever taken
        // (0, no-op), so the paddle never moves whatever is asked.
        let config = MinAtarConfig {
            sticky_action_prob: 1.0,
            ..MinAtarConfig::default()
        };
        let mut env = MinAtar::new(Game::Breakout, config).unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        env.reset(Some(3), &mut obs).unwrap();
        for _ in 0..4 {
            env.step(Action::Discrete(1), &mut obs).unwrap();
            assert_eq!(test_support::cells(&obs, 0), [(9, 4)]);
        }
        // Without stickiness "left" moves the paddle at once.
        let mut env = MinAtar::new(
            Game::Breakout,
            MinAtarConfig {
                sticky_action_prob: 0.0,
                ..config
            },
        )
        .unwrap();
        env.reset(Some(3), &mut obs).unwrap();
        env.step(Action::Discrete(1), &mut obs).unwrap();
        assert_eq!(test_support::cells(&obs, 0), [(9, 3)]);
    }

    #[test]
    fn a_seed_fixes_the_episode_and_finished_games_stay_finished() {
        let mut env = MinAtar::with_defaults(Game::Asterix);
        let run = |env: &mut MinAtar| {
            let mut obs = vec![0.0; env.obs_dim()];
            env.reset(Some(11), &mut obs).unwrap();
            let mut trace = obs.clone();
            for t in 0..300 {
                let step = env.step(Action::Discrete(t % 5), &mut obs).unwrap();
                trace.extend_from_slice(&obs);
                if step.terminated {
                    let after = env.step(Action::Discrete(0), &mut obs).unwrap();
                    assert_eq!((after.reward, after.terminated), (0.0, true));
                    break;
                }
            }
            trace
        };
        let first = run(&mut env);
        assert_eq!(first, run(&mut env));
        assert!(env.render().unwrap().lines().count() == 10);
    }

    #[test]
    fn remove_first_equal_removes_like_python_list_remove() {
        let mut items = vec![1, 2, 1, 3];
        // The 1 at index 2 equals the one at index 0, which is removed; the
        // element that was at 2 now sits at 1.
        assert_eq!(remove_first_equal(&mut items, 2), Some(1));
        assert_eq!(items, [2, 1, 3]);
        assert_eq!(remove_first_equal(&mut items, 2), None);
        assert_eq!(items, [2, 1]);
    }
}
