//! Asterix (`minatar/environments/asterix.py`).
//!
//! The player moves in the four directions within rows 1–8. Rows 1–8 are
//! eight slots; every `spawn_speed` frames an entity enters a random free
//! slot's row from the left or right edge (two uniform draws: side with
//! probability ½, gold with probability ⅓; then `randint(free slots)`), and
//! every `move_speed` frames all entities move one cell along their row,
//! leaving the screen at the far edge. Touching gold pays +1 and removes
//! it; touching an enemy terminates. Channels: player, enemy, trail (the
//! cell behind each entity), gold. Ramping: `spawn_speed` starts at 10 and
//! `move_speed` at 5; on frame 102 and then every 102 frames (a timer of
//! 100 counted down past 0, then one frame to ramp) `spawn_speed` drops by
//! one, and `move_speed` by one every second time, both down to 1.

use crate::error::EnvError;
use crate::minatar::{GameLogic, Grid, Move};
use crate::rng::Mt19937;
use crate::snapshot::{Decoder, Encoder};

const RAMP_INTERVAL: i32 = 100;
const INIT_SPAWN_SPEED: i32 = 10;
const INIT_MOVE_INTERVAL: i32 = 5;

const PLAYER: usize = 0;
const ENEMY: usize = 1;
const TRAIL: usize = 2;
const GOLD: usize = 3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Entity {
    pub(crate) x: i32,
    pub(crate) y: i32,
    /// Moving right (entered at the left edge).
    pub(crate) right: bool,
    pub(crate) gold: bool,
}

#[derive(Debug, Clone)]
pub(crate) struct Asterix {
    ramping: bool,
    pub(crate) player_x: i32,
    pub(crate) player_y: i32,
    pub(crate) entities: [Option<Entity>; 8],
    pub(crate) spawn_speed: i32,
    pub(crate) spawn_timer: i32,
    pub(crate) move_speed: i32,
    pub(crate) move_timer: i32,
    ramp_timer: i32,
    ramp_index: u32,
    terminal: bool,
}

impl Asterix {
    pub(crate) fn new(ramping: bool) -> Asterix {
        Asterix {
            ramping,
            player_x: 5,
            player_y: 5,
            entities: [None; 8],
            spawn_speed: INIT_SPAWN_SPEED,
            spawn_timer: INIT_SPAWN_SPEED,
            move_speed: INIT_MOVE_INTERVAL,
            move_timer: INIT_MOVE_INTERVAL,
            ramp_timer: RAMP_INTERVAL,
            ramp_index: 0,
            terminal: false,
        }
    }

    fn spawn_entity(&mut self, rng: &mut Mt19937) {
        let right = rng.random_sample() < 0.5;
        let gold = rng.random_sample() < 1.0 / 3.0;
        let x = if right { 0 } else { 9 };
        let free: Vec<usize> = (0..8).filter(|&i| self.entities[i].is_none()).collect();
        if free.is_empty() {
            return;
        }
        let slot = free[rng.randint(0, free.len() as i64) as usize];
        self.entities[slot] = Some(Entity {
            x,
            y: slot as i32 + 1,
            right,
            gold,
        });
    }

    /// The package's collision check for slot `i`: gold pays and goes,
    /// an enemy ends the game.
    fn touch(&mut self, i: usize, reward: &mut f64) {
        if let Some(entity) = self.entities[i] {
            if (entity.x, entity.y) == (self.player_x, self.player_y) {
                if entity.gold {
                    self.entities[i] = None;
                    *reward += 1.0;
                } else {
                    self.terminal = true;
                }
            }
        }
    }
}

impl GameLogic for Asterix {
    fn reset(&mut self, _rng: &mut Mt19937) {
        *self = Asterix::new(self.ramping);
    }

    fn act(&mut self, action: Move, rng: &mut Mt19937) -> (f64, bool) {
        let mut reward = 0.0;
        if self.terminal {
            return (reward, true);
        }
        if self.spawn_timer == 0 {
            self.spawn_entity(rng);
            self.spawn_timer = self.spawn_speed;
        }
        match action {
            Move::Left => self.player_x = (self.player_x - 1).max(0),
            Move::Right => self.player_x = (self.player_x + 1).min(9),
            Move::Up => self.player_y = (self.player_y - 1).max(1),
            Move::Down => self.player_y = (self.player_y + 1).min(8),
            _ => {}
        }
        for i in 0..8 {
            self.touch(i, &mut reward);
        }
        if self.move_timer == 0 {
            self.move_timer = self.move_speed;
            for i in 0..8 {
                if let Some(entity) = self.entities[i].as_mut() {
                    entity.x += if entity.right { 1 } else { -1 };
                    if !(0..=9).contains(&entity.x) {
                        self.entities[i] = None;
                    }
                }
                self.touch(i, &mut reward);
            }
        }
        self.spawn_timer -= 1;
        self.move_timer -= 1;
        if self.ramping && (self.spawn_speed > 1 || self.move_speed > 1) {
            if self.ramp_timer >= 0 {
                self.ramp_timer -= 1;
            } else {
                if self.move_speed > 1 && self.ramp_index % 2 == 1 {
                    self.move_speed -= 1;
                }
                if self.spawn_speed > 1 {
                    self.spawn_speed -= 1;
                }
                self.ramp_index += 1;
                self.ramp_timer = RAMP_INTERVAL;
            }
        }
        (reward, self.terminal)
    }

    fn write_state(&self, grid: &mut Grid<'_>) {
        grid.set(PLAYER, self.player_y, self.player_x);
        for entity in self.entities.iter().flatten() {
            grid.set(if entity.gold { GOLD } else { ENEMY }, entity.y, entity.x);
            let back_x = if entity.right {
                entity.x - 1
            } else {
                entity.x + 1
            };
            if (0..=9).contains(&back_x) {
                grid.set(TRAIL, entity.y, back_x);
            }
        }
    }

    fn difficulty_ramp(&self) -> Option<u32> {
        Some(self.ramp_index)
    }

    fn save(&self, encoder: &mut Encoder) {
        encoder.i32(self.player_x).i32(self.player_y);
        for entity in &self.entities {
            match entity {
                Some(entity) => encoder
                    .bool(true)
                    .i32(entity.x)
                    .i32(entity.y)
                    .bool(entity.right)
                    .bool(entity.gold),
                None => encoder.bool(false),
            };
        }
        encoder
            .i32(self.spawn_speed)
            .i32(self.spawn_timer)
            .i32(self.move_speed)
            .i32(self.move_timer)
            .i32(self.ramp_timer)
            .u32(self.ramp_index)
            .bool(self.terminal);
    }

    fn load(&self, decoder: &mut Decoder<'_>) -> Result<Box<dyn GameLogic>, EnvError> {
        let player_x = decoder.i32_in(0, 9, "player column")?;
        let player_y = decoder.i32_in(0, 9, "player row")?;
        let mut entities = [None; 8];
        for entity in &mut entities {
            if decoder.bool("entity flag")? {
                *entity = Some(Entity {
                    x: decoder.i32_in(0, 9, "entity column")?,
                    y: decoder.i32_in(0, 9, "entity row")?,
                    right: decoder.bool("entity direction")?,
                    gold: decoder.bool("entity gold flag")?,
                });
            }
        }
        Ok(Box::new(Asterix {
            ramping: self.ramping,
            player_x,
            player_y,
            entities,
            spawn_speed: decoder.i32("spawn speed")?,
            spawn_timer: decoder.i32("spawn timer")?,
            move_speed: decoder.i32("move speed")?,
            move_timer: decoder.i32("move timer")?,
            ramp_timer: decoder.i32("ramp timer")?,
            ramp_index: decoder.u32("ramp index")?,
            terminal: decoder.bool("terminal flag")?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minatar::test_support::{cells, observe};
    use crate::minatar::Game;

    fn entity(x: i32, y: i32, right: bool, gold: bool) -> Option<Entity> {
        Some(Entity { x, y, right, gold })
    }

    #[test]
    fn the_player_moves_within_rows_1_to_8() {
        let mut game = Asterix::new(true);
        let mut rng = Mt19937::seed(0);
        game.reset(&mut rng);
        for _ in 0..9 {
            game.act(Move::Up, &mut rng);
            game.entities = [None; 8];
        }
        assert_eq!((game.player_x, game.player_y), (5, 1));
        for _ in 0..9 {
            game.act(Move::Down, &mut rng);
            game.act(Move::Left, &mut rng);
            game.entities = [None; 8];
        }
        assert_eq!((game.player_x, game.player_y), (0, 8));
    }

    #[test]
    fn gold_pays_one_and_an_enemy_ends_the_game() {
        let mut game = Asterix::new(true);
        let mut rng = Mt19937::seed(0);
        game.reset(&mut rng);
        game.entities[4] = entity(4, 5, true, true);
        assert_eq!(game.act(Move::Left, &mut rng), (1.0, false));
        assert!(game.entities[4].is_none());
        game.entities[4] = entity(3, 5, true, false);
        assert_eq!(game.act(Move::Noop, &mut rng), (0.0, false));
        // The enemy moves onto the player on the next move frame.
        while game.move_timer != 0 {
            assert_eq!(game.act(Move::Noop, &mut rng), (0.0, false));
        }
        assert_eq!(game.act(Move::Noop, &mut rng), (0.0, true));
    }

    #[test]
    fn entities_spawn_at_the_edges_move_every_move_speed_frames_and_leave() {
        let mut game = Asterix::new(false);
        let mut rng = Mt19937::seed(4);
        game.reset(&mut rng);
        game.player_y = 1;
        let mut spawned = None;
        for _ in 0..10 {
            game.act(Move::Noop, &mut rng);
        }
        // The spawn timer ran out after 10 frames: one entity at an edge.
        game.act(Move::Noop, &mut rng);
        for (slot, entity) in game.entities.iter().enumerate() {
            if let Some(entity) = entity {
                assert_eq!(entity.y, slot as i32 + 1);
                assert!(entity.x == 0 || entity.x == 9 || entity.x == 1 || entity.x == 8);
                spawned = Some(slot);
            }
        }
        let slot = spawned.expect("an entity spawned");
        let obs = observe(&game, Game::Asterix);
        let e = game.entities[slot].unwrap();
        let channel = if e.gold { GOLD } else { ENEMY };
        assert_eq!(cells(&obs, channel), [(e.y as usize, e.x as usize)]);
        game.entities = [None; 8];
        game.entities[0] = entity(9, 1, true, true);
        game.player_y = 4;
        game.move_timer = 0;
        game.spawn_timer = 50;
        game.act(Move::Noop, &mut rng);
        assert!(game.entities[0].is_none(), "it left at the right edge");
    }

    #[test]
    fn ramping_speeds_up_spawns_and_moves() {
        let mut game = Asterix::new(true);
        let mut rng = Mt19937::seed(0);
        game.reset(&mut rng);
        for _ in 0..102 {
            game.entities = [None; 8];
            game.act(Move::Noop, &mut rng);
        }
        assert_eq!(
            (game.spawn_speed, game.move_speed, game.ramp_index),
            (9, 5, 1)
        );
        for _ in 0..101 {
            game.entities = [None; 8];
            game.act(Move::Noop, &mut rng);
        }
        assert_eq!(game.ramp_index, 1, "the next ramp comes 102 frames later");
        game.act(Move::Noop, &mut rng);
        assert_eq!(
            (game.spawn_speed, game.move_speed, game.ramp_index),
            (8, 4, 2)
        );
        let mut flat = Asterix::new(false);
        flat.reset(&mut rng);
        for _ in 0..300 {
            flat.entities = [None; 8];
            flat.act(Move::Noop, &mut rng);
        }
        assert_eq!((flat.spawn_speed, flat.move_speed), (10, 5));
    }
}
