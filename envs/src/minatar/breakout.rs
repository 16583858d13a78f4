//! Breakout (`minatar/environments/breakout.py`).
//!
//! The paddle moves along the bottom row; the ball moves one cell along a
//! diagonal per frame (direction 0: up-left, 1: up-right, 2: down-right,
//! 3: down-left) and starts in row 3 at the left edge moving down-right or
//! at the right edge moving down-left (one `randint(2)`). Walls reflect it;
//! a brick it enters is broken for +1 and reflects it vertically (one brick
//! per frame: the frame after a strike passes through). Reaching the bottom
//! row above the paddle's old column reflects it straight back, reaching it
//! on the paddle's new column reflects it sideways as well, otherwise the
//! episode terminates. Three rows of bricks (rows 1–3) are refilled when the
//! ball reaches the bottom with none left. Channels: paddle, ball, trail
//! (the ball's previous cell), brick. No difficulty ramping.

use crate::error::EnvError;
use crate::minatar::{load_map, save_map, GameLogic, Grid, Move};
use crate::rng::Mt19937;
use crate::snapshot::{Decoder, Encoder};

const PADDLE: usize = 0;
const BALL: usize = 1;
const TRAIL: usize = 2;
const BRICK: usize = 3;

/// The package's direction tables: after a side wall, after a vertical
/// reflection, after the paddle's side.
const REFLECT_X: [usize; 4] = [1, 0, 3, 2];
const REFLECT_Y: [usize; 4] = [3, 2, 1, 0];
const REFLECT_BOTH: [usize; 4] = [2, 3, 0, 1];

#[derive(Debug, Clone, Default)]
pub(crate) struct Breakout {
    pub(crate) ball_x: i32,
    pub(crate) ball_y: i32,
    pub(crate) ball_dir: usize,
    pub(crate) pos: i32,
    pub(crate) bricks: [[bool; 10]; 10],
    strike: bool,
    last_x: i32,
    last_y: i32,
    terminal: bool,
}

impl Breakout {
    pub(crate) fn new() -> Breakout {
        Breakout::default()
    }

    fn fill_bricks(&mut self) {
        for row in &mut self.bricks[1..4] {
            *row = [true; 10];
        }
    }
}

impl GameLogic for Breakout {
    fn reset(&mut self, rng: &mut Mt19937) {
        self.ball_y = 3;
        let ball_start = rng.randint(0, 2);
        (self.ball_x, self.ball_dir) = [(0, 2), (9, 3)][ball_start as usize];
        self.pos = 4;
        self.bricks = [[false; 10]; 10];
        self.fill_bricks();
        self.strike = false;
        self.last_x = self.ball_x;
        self.last_y = self.ball_y;
        self.terminal = false;
    }

    fn act(&mut self, action: Move, _rng: &mut Mt19937) -> (f64, bool) {
        let mut reward = 0.0;
        if self.terminal {
            return (reward, true);
        }
        match action {
            Move::Left => self.pos = (self.pos - 1).max(0),
            Move::Right => self.pos = (self.pos + 1).min(9),
            _ => {}
        }
        self.last_x = self.ball_x;
        self.last_y = self.ball_y;
        let (dx, dy) = [(-1, -1), (1, -1), (1, 1), (-1, 1)][self.ball_dir];
        let mut new_x = self.ball_x + dx;
        let mut new_y = self.ball_y + dy;
        let mut strike_toggle = false;
        if !(0..=9).contains(&new_x) {
            new_x = new_x.clamp(0, 9);
            self.ball_dir = REFLECT_X[self.ball_dir];
        }
        if new_y < 0 {
            new_y = 0;
            self.ball_dir = REFLECT_Y[self.ball_dir];
        } else if self.bricks[new_y as usize][new_x as usize] {
            strike_toggle = true;
            if !self.strike {
                reward += 1.0;
                self.strike = true;
                self.bricks[new_y as usize][new_x as usize] = false;
                new_y = self.last_y;
                self.ball_dir = REFLECT_Y[self.ball_dir];
            }
        } else if new_y == 9 {
            if self.bricks.iter().flatten().all(|brick| !brick) {
                self.fill_bricks();
            }
            if self.ball_x == self.pos {
                self.ball_dir = REFLECT_Y[self.ball_dir];
                new_y = self.last_y;
            } else if new_x == self.pos {
                self.ball_dir = REFLECT_BOTH[self.ball_dir];
                new_y = self.last_y;
            } else {
                self.terminal = true;
            }
        }
        if !strike_toggle {
            self.strike = false;
        }
        self.ball_x = new_x;
        self.ball_y = new_y;
        (reward, self.terminal)
    }

    fn write_state(&self, grid: &mut Grid<'_>) {
        grid.set(BALL, self.ball_y, self.ball_x);
        grid.set(PADDLE, 9, self.pos);
        grid.set(TRAIL, self.last_y, self.last_x);
        for (row, bricks) in self.bricks.iter().enumerate() {
            for (col, &brick) in bricks.iter().enumerate() {
                if brick {
                    grid.set(BRICK, row as i32, col as i32);
                }
            }
        }
    }

    fn difficulty_ramp(&self) -> Option<u32> {
        None
    }

    fn save(&self, encoder: &mut Encoder) {
        encoder
            .i32(self.ball_x)
            .i32(self.ball_y)
            .u8(self.ball_dir as u8)
            .i32(self.pos);
        save_map(encoder, &self.bricks);
        encoder
            .bool(self.strike)
            .i32(self.last_x)
            .i32(self.last_y)
            .bool(self.terminal);
    }

    fn load(&self, decoder: &mut Decoder<'_>) -> Result<Box<dyn GameLogic>, EnvError> {
        let ball_x = decoder.i32_in(0, 9, "ball column")?;
        let ball_y = decoder.i32_in(0, 9, "ball row")?;
        let ball_dir = usize::from(decoder.u8("ball direction")?);
        if ball_dir >= 4 {
            return Err(decoder.error(format!("ball direction {ball_dir} is not one of 0..4")));
        }
        Ok(Box::new(Breakout {
            ball_x,
            ball_y,
            ball_dir,
            pos: decoder.i32_in(0, 9, "paddle column")?,
            bricks: load_map(decoder, "bricks")?,
            strike: decoder.bool("strike flag")?,
            last_x: decoder.i32_in(0, 9, "trail column")?,
            last_y: decoder.i32_in(0, 9, "trail row")?,
            terminal: decoder.bool("terminal flag")?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minatar::test_support::{cells, observe};
    use crate::minatar::Game;

    fn started(seed: u32) -> (Breakout, Mt19937) {
        let mut rng = Mt19937::seed(seed);
        let mut game = Breakout::new();
        game.reset(&mut rng);
        (game, rng)
    }

    #[test]
    fn reset_puts_the_ball_in_row_3_at_either_edge_under_three_brick_rows() {
        let (game, _) = started(0);
        let obs = observe(&game, Game::Breakout);
        assert_eq!(cells(&obs, PADDLE), [(9, 4)]);
        assert_eq!(cells(&obs, BALL), [(3, 0)]);
        assert_eq!(cells(&obs, TRAIL), [(3, 0)]);
        assert_eq!(cells(&obs, BRICK).len(), 30);
        assert!(cells(&obs, BRICK)
            .iter()
            .all(|&(row, _)| (1..4).contains(&row)));
        // RandomState(1)'s first word is odd: the other edge, moving down-left.
        let (game, _) = started(1);
        assert_eq!((game.ball_x, game.ball_y, game.ball_dir), (9, 3, 3));
    }

    #[test]
    fn the_ball_bounces_off_the_side_walls() {
        let (mut game, mut rng) = started(0);
        // Moving down-left at the left wall: it stays in column 0 and turns down-right.
        (game.ball_x, game.ball_y, game.ball_dir) = (0, 5, 3);
        game.act(Move::Noop, &mut rng);
        assert_eq!((game.ball_x, game.ball_y, game.ball_dir), (0, 6, 2));
        (game.ball_x, game.ball_y, game.ball_dir) = (9, 6, 1);
        game.act(Move::Noop, &mut rng);
        assert_eq!((game.ball_x, game.ball_y, game.ball_dir), (9, 5, 0));
    }

    #[test]
    fn the_ball_bounces_off_the_ceiling() {
        let (mut game, mut rng) = started(0);
        game.bricks = [[false; 10]; 10];
        (game.ball_x, game.ball_y, game.ball_dir) = (4, 0, 1);
        game.act(Move::Noop, &mut rng);
        assert_eq!((game.ball_x, game.ball_y, game.ball_dir), (5, 0, 2));
    }

    #[test]
    fn a_brick_pays_one_and_reflects_the_ball() {
        let (mut game, mut rng) = started(0);
        // Moving up-right from row 4 (empty) into the brick at row 3, column 5.
        (game.ball_x, game.ball_y, game.ball_dir) = (4, 4, 1);
        let (reward, terminal) = game.act(Move::Noop, &mut rng);
        assert_eq!((reward, terminal), (1.0, false));
        assert!(!game.bricks[3][5]);
        // It stays in its row and now moves down-right.
        assert_eq!((game.ball_x, game.ball_y, game.ball_dir), (5, 4, 2));
        let obs = observe(&game, Game::Breakout);
        assert_eq!(cells(&obs, BRICK).len(), 29);
    }

    #[test]
    fn the_paddle_returns_the_ball_and_a_miss_ends_the_episode() {
        let (mut game, mut rng) = started(0);
        // Ball above the paddle's column, moving down-right: straight back up.
        (game.ball_x, game.ball_y, game.ball_dir, game.pos) = (4, 8, 2, 4);
        assert_eq!(game.act(Move::Noop, &mut rng), (0.0, false));
        assert_eq!((game.ball_x, game.ball_y, game.ball_dir), (5, 8, 1));
        // Ball landing on the paddle's new column: back the way it came.
        (game.ball_x, game.ball_y, game.ball_dir, game.pos) = (2, 8, 2, 2);
        assert_eq!(game.act(Move::Right, &mut rng), (0.0, false));
        assert_eq!((game.ball_x, game.ball_y, game.ball_dir), (3, 8, 0));
        // Anywhere else the ball reaches the bottom and the game is over.
        (game.ball_x, game.ball_y, game.ball_dir, game.pos) = (2, 8, 2, 7);
        assert_eq!(game.act(Move::Noop, &mut rng), (0.0, true));
        assert_eq!(game.ball_y, 9);
        assert_eq!(game.act(Move::Noop, &mut rng), (0.0, true));
    }

    #[test]
    fn the_paddle_stops_at_the_walls() {
        let (mut game, mut rng) = started(0);
        game.ball_dir = 1;
        game.ball_y = 7;
        for _ in 0..6 {
            game.act(Move::Left, &mut rng);
            game.ball_y = 7;
        }
        assert_eq!(game.pos, 0);
        for _ in 0..12 {
            game.act(Move::Right, &mut rng);
            game.ball_y = 7;
        }
        assert_eq!(game.pos, 9);
    }

    #[test]
    fn bricks_refill_when_the_ball_reaches_the_bottom_with_none_left() {
        let (mut game, mut rng) = started(0);
        game.bricks = [[false; 10]; 10];
        (game.ball_x, game.ball_y, game.ball_dir, game.pos) = (4, 8, 2, 4);
        game.act(Move::Noop, &mut rng);
        assert_eq!(game.bricks.iter().flatten().filter(|b| **b).count(), 30);
    }
}
