//! SpaceInvaders (`minatar/environments/space_invaders.py`).
//!
//! The cannon moves along the bottom row and fires (cool-down 5 frames) a
//! bullet that rises one row per frame. A 4×6 block of aliens (rows 0–3,
//! columns 2–7) moves sideways one cell every `min(aliens left,
//! enemy_move_interval)` frames; when it touches the edge it is heading for
//! it moves down a row instead and turns. Every 10 frames the alien nearest
//! the cannon's column (lowest alien of the nearest non-empty column, ties
//! to the left) drops a bullet that falls one row per frame. A bullet on an
//! alien's cell removes both and pays +1. An enemy bullet or an alien on the
//! cannon's cell, or the block moving down from the bottom row, terminates.
//! A cleared wave is replaced by a new block; with ramping the new block
//! moves one frame faster (enemy_move_interval 12 down to 6). Channels:
//! cannon, alien, alien_left, alien_right (the aliens again in the channel
//! of the block's direction), friendly_bullet, enemy_bullet. The only
//! randomness is in the sticky actions.

use crate::error::EnvError;
use crate::minatar::{load_map, save_map, GameLogic, Grid, Move};
use crate::rng::Mt19937;
use crate::snapshot::{Decoder, Encoder};

const SHOT_COOL_DOWN: i32 = 5;
const ENEMY_MOVE_INTERVAL: i32 = 12;
const ENEMY_SHOT_INTERVAL: i32 = 10;

const CANNON: usize = 0;
const ALIEN: usize = 1;
const ALIEN_LEFT: usize = 2;
const ALIEN_RIGHT: usize = 3;
const FRIENDLY_BULLET: usize = 4;
const ENEMY_BULLET: usize = 5;

type Map = [[bool; 10]; 10];

fn count(map: &Map) -> i32 {
    map.iter().flatten().filter(|cell| **cell).count() as i32
}

fn any_in_column(map: &Map, col: usize) -> bool {
    map.iter().any(|row| row[col])
}

fn fresh_aliens() -> Map {
    let mut map = [[false; 10]; 10];
    for row in &mut map[0..4] {
        row[2..8].fill(true);
    }
    map
}

#[derive(Debug, Clone)]
pub(crate) struct SpaceInvaders {
    ramping: bool,
    pub(crate) pos: i32,
    pub(crate) f_bullets: Map,
    pub(crate) e_bullets: Map,
    pub(crate) aliens: Map,
    /// −1 (left) or +1 (right).
    pub(crate) alien_dir: i32,
    pub(crate) enemy_move_interval: i32,
    pub(crate) alien_move_timer: i32,
    pub(crate) alien_shot_timer: i32,
    ramp_index: u32,
    pub(crate) shot_timer: i32,
    terminal: bool,
}

impl SpaceInvaders {
    pub(crate) fn new(ramping: bool) -> SpaceInvaders {
        SpaceInvaders {
            ramping,
            pos: 5,
            f_bullets: [[false; 10]; 10],
            e_bullets: [[false; 10]; 10],
            aliens: fresh_aliens(),
            alien_dir: -1,
            enemy_move_interval: ENEMY_MOVE_INTERVAL,
            alien_move_timer: ENEMY_MOVE_INTERVAL,
            alien_shot_timer: ENEMY_SHOT_INTERVAL,
            ramp_index: 0,
            shot_timer: 0,
            terminal: false,
        }
    }

    /// The lowest alien of the column nearest `pos` that has one (columns
    /// ordered by distance, ties to the left, as Python's stable sort).
    fn nearest_alien(&self) -> Option<(usize, usize)> {
        let mut order: Vec<usize> = (0..10).collect();
        order.sort_by_key(|&col| (col as i32 - self.pos).abs());
        order.into_iter().find_map(|col| {
            (0..10)
                .rev()
                .find(|&row| self.aliens[row][col])
                .map(|row| (row, col))
        })
    }
}

impl GameLogic for SpaceInvaders {
    fn reset(&mut self, _rng: &mut Mt19937) {
        *self = SpaceInvaders::new(self.ramping);
    }

    fn act(&mut self, action: Move, _rng: &mut Mt19937) -> (f64, bool) {
        let mut reward = 0.0;
        if self.terminal {
            return (reward, true);
        }
        let pos = |s: &SpaceInvaders| s.pos as usize;
        if action == Move::Fire && self.shot_timer == 0 {
            self.f_bullets[9][pos(self)] = true;
            self.shot_timer = SHOT_COOL_DOWN;
        } else if action == Move::Left {
            self.pos = (self.pos - 1).max(0);
        } else if action == Move::Right {
            self.pos = (self.pos + 1).min(9);
        }
        // np.roll(f, -1, axis=0) then the bottom row cleared: bullets rise.
        self.f_bullets.rotate_left(1);
        self.f_bullets[9] = [false; 10];
        // np.roll(e, 1, axis=0) then the top row cleared: bullets fall.
        self.e_bullets.rotate_right(1);
        self.e_bullets[0] = [false; 10];
        if self.e_bullets[9][pos(self)] {
            self.terminal = true;
        }
        if self.aliens[9][pos(self)] {
            self.terminal = true;
        }
        if self.alien_move_timer == 0 {
            self.alien_move_timer = count(&self.aliens).min(self.enemy_move_interval);
            if (any_in_column(&self.aliens, 0) && self.alien_dir < 0)
                || (any_in_column(&self.aliens, 9) && self.alien_dir > 0)
            {
                self.alien_dir = -self.alien_dir;
                if self.aliens[9].iter().any(|cell| *cell) {
                    self.terminal = true;
                }
                self.aliens.rotate_right(1);
            } else {
                for row in &mut self.aliens {
                    if self.alien_dir > 0 {
                        row.rotate_right(1);
                    } else {
                        row.rotate_left(1);
                    }
                }
            }
            if self.aliens[9][pos(self)] {
                self.terminal = true;
            }
        }
        if self.alien_shot_timer == 0 {
            self.alien_shot_timer = ENEMY_SHOT_INTERVAL;
            if let Some((row, col)) = self.nearest_alien() {
                self.e_bullets[row][col] = true;
            }
        }
        for (aliens, bullets) in self.aliens.iter_mut().zip(&mut self.f_bullets) {
            for (alien, bullet) in aliens.iter_mut().zip(bullets.iter_mut()) {
                if *alien && *bullet {
                    reward += 1.0;
                    *alien = false;
                    *bullet = false;
                }
            }
        }
        if self.shot_timer > 0 {
            self.shot_timer -= 1;
        }
        self.alien_move_timer -= 1;
        self.alien_shot_timer -= 1;
        if count(&self.aliens) == 0 {
            if self.enemy_move_interval > 6 && self.ramping {
                self.enemy_move_interval -= 1;
                self.ramp_index += 1;
            }
            self.aliens = fresh_aliens();
        }
        (reward, self.terminal)
    }

    fn write_state(&self, grid: &mut Grid<'_>) {
        grid.set(CANNON, 9, self.pos);
        let direction = if self.alien_dir < 0 {
            ALIEN_LEFT
        } else {
            ALIEN_RIGHT
        };
        for row in 0..10 {
            for col in 0..10 {
                let (r, c) = (row as i32, col as i32);
                if self.aliens[row][col] {
                    grid.set(ALIEN, r, c);
                    grid.set(direction, r, c);
                }
                if self.f_bullets[row][col] {
                    grid.set(FRIENDLY_BULLET, r, c);
                }
                if self.e_bullets[row][col] {
                    grid.set(ENEMY_BULLET, r, c);
                }
            }
        }
    }

    fn difficulty_ramp(&self) -> Option<u32> {
        Some(self.ramp_index)
    }

    fn save(&self, encoder: &mut Encoder) {
        encoder.i32(self.pos);
        save_map(encoder, &self.f_bullets);
        save_map(encoder, &self.e_bullets);
        save_map(encoder, &self.aliens);
        encoder
            .i32(self.alien_dir)
            .i32(self.enemy_move_interval)
            .i32(self.alien_move_timer)
            .i32(self.alien_shot_timer)
            .u32(self.ramp_index)
            .i32(self.shot_timer)
            .bool(self.terminal);
    }

    fn load(&self, decoder: &mut Decoder<'_>) -> Result<Box<dyn GameLogic>, EnvError> {
        let pos = decoder.i32_in(0, 9, "cannon column")?;
        let f_bullets = load_map(decoder, "friendly bullets")?;
        let e_bullets = load_map(decoder, "enemy bullets")?;
        let aliens = load_map(decoder, "aliens")?;
        let alien_dir = decoder.i32_in(-1, 1, "alien direction")?;
        if alien_dir == 0 {
            return Err(decoder.error("alien direction is 0, not -1 or +1"));
        }
        Ok(Box::new(SpaceInvaders {
            ramping: self.ramping,
            pos,
            f_bullets,
            e_bullets,
            aliens,
            alien_dir,
            enemy_move_interval: decoder.i32("enemy move interval")?,
            alien_move_timer: decoder.i32("alien move timer")?,
            alien_shot_timer: decoder.i32("alien shot timer")?,
            ramp_index: decoder.u32("ramp index")?,
            shot_timer: decoder.i32("shot timer")?,
            terminal: decoder.bool("terminal flag")?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minatar::test_support::{cells, observe};
    use crate::minatar::Game;

    fn started() -> (SpaceInvaders, Mt19937) {
        let mut game = SpaceInvaders::new(true);
        let mut rng = Mt19937::seed(0);
        game.reset(&mut rng);
        (game, rng)
    }

    #[test]
    fn reset_shows_a_4_by_6_block_heading_left() {
        let (game, _) = started();
        let obs = observe(&game, Game::SpaceInvaders);
        assert_eq!(cells(&obs, CANNON), [(9, 5)]);
        assert_eq!(cells(&obs, ALIEN).len(), 24);
        assert_eq!(cells(&obs, ALIEN_LEFT), cells(&obs, ALIEN));
        assert!(cells(&obs, ALIEN_RIGHT).is_empty());
    }

    #[test]
    fn a_bullet_rises_and_kills_an_alien_for_one() {
        let (mut game, mut rng) = started();
        game.alien_move_timer = 100;
        game.alien_shot_timer = 100;
        game.pos = 4;
        let mut rewards = Vec::new();
        for t in 0..6 {
            let action = if t == 0 { Move::Fire } else { Move::Noop };
            rewards.push(game.act(action, &mut rng).0);
        }
        // Fired from row 9, the bullet is at row 8 after the first frame and
        // meets the lowest alien (row 3) on the sixth.
        assert_eq!(rewards, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(!game.aliens[3][4]);
        assert_eq!(count(&game.aliens), 23);
        assert_eq!(count(&game.f_bullets), 0);
    }

    #[test]
    fn fire_has_a_cool_down() {
        let (mut game, mut rng) = started();
        game.alien_move_timer = 100;
        game.alien_shot_timer = 100;
        game.pos = 0;
        for _ in 0..5 {
            game.act(Move::Fire, &mut rng);
        }
        assert_eq!(count(&game.f_bullets), 1);
        game.act(Move::Fire, &mut rng);
        assert_eq!(count(&game.f_bullets), 2);
    }

    #[test]
    fn the_block_turns_down_at_the_edge() {
        let (mut game, mut rng) = started();
        game.alien_shot_timer = 1000;
        game.pos = 9;
        // Two sideways moves bring it to column 0, the third moves it down.
        for _ in 0..3 {
            game.alien_move_timer = 0;
            game.act(Move::Noop, &mut rng);
        }
        let obs = observe(&game, Game::SpaceInvaders);
        let aliens = cells(&obs, ALIEN);
        assert_eq!(aliens.first(), Some(&(1, 0)));
        assert_eq!(aliens.last(), Some(&(4, 5)));
        assert_eq!(game.alien_dir, 1);
        assert_eq!(cells(&obs, ALIEN_RIGHT), aliens);
    }

    #[test]
    fn the_nearest_alien_shoots_and_its_bullet_ends_the_game() {
        let (mut game, mut rng) = started();
        game.alien_move_timer = 1000;
        game.pos = 8;
        game.alien_shot_timer = 0;
        game.act(Move::Noop, &mut rng);
        // Nearest non-empty column to 8 is 7; its lowest alien is in row 3.
        assert!(game.e_bullets[3][7]);
        game.alien_shot_timer = 1000;
        game.pos = 7;
        let mut terminal = false;
        for _ in 0..6 {
            terminal = game.act(Move::Noop, &mut rng).1;
        }
        assert!(terminal);
    }

    #[test]
    fn a_cleared_wave_comes_back_faster() {
        let (mut game, mut rng) = started();
        game.aliens = [[false; 10]; 10];
        game.aliens[0][0] = true;
        game.alien_move_timer = 1000;
        game.alien_shot_timer = 1000;
        game.f_bullets[1][0] = true;
        assert_eq!(game.act(Move::Noop, &mut rng).0, 1.0);
        assert_eq!(count(&game.aliens), 24);
        assert_eq!(game.enemy_move_interval, 11);
        assert_eq!(game.difficulty_ramp(), Some(1));
    }
}
