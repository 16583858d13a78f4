//! Seaquest (`minatar/environments/seaquest.py`).
//!
//! The player's submarine is two cells (front and back, showing which way
//! it faces) in rows 0–8, starting at the surface (row 0) facing left. It
//! fires (cool-down 5 frames) bullets that travel one cell per frame the
//! way it faces. Every `e_spawn_speed` frames (20 at first) an enemy fish or,
//! with probability ⅓, an enemy sub enters a random row 1–8 from a random
//! side, unless an enemy already in that row heads the other way; every 30
//! frames a diver does. Enemies move every `move_speed` frames (5 at first),
//! divers every 5; subs fire every 10 frames. A bullet on a fish or sub pays
//! +1 and removes both. Touching a diver picks it up (at most 6). Oxygen
//! (200) drops one per frame under water; surfacing refills it and drops one
//! diver, or with 6 divers drops all of them and pays `oxygen·10 // 200`.
//! Terminated by touching an enemy or an enemy bullet, running out of
//! oxygen, or surfacing with no diver. Each surfacing ramps the difficulty:
//! `e_spawn_speed` down by one (to 1) and `move_speed` down by one every
//! second time (to 2). Channels: sub_front, sub_back, friendly_bullet,
//! trail, enemy_bullet, enemy_fish, enemy_sub, oxygen_guage, diver_guage,
//! diver.
//!
//! The package loops over its entity lists backwards while removing from
//! them with `list.remove` (the first *equal* entity), and keeps using a
//! removed sub to fire in the same frame; both are reproduced, so the
//! lists evolve exactly as in Python. So is the package's diver count of
//! −1 after surfacing with six divers (`diver_count = 0` then `-= 1`): the
//! next surfacing is then free and the gauge shows no diver.

use crate::error::EnvError;
use crate::minatar::{remove_first_equal, GameLogic, Grid, Move};
use crate::rng::Mt19937;
use crate::snapshot::{Decoder, Encoder};

const MAX_OXYGEN: i32 = 200;
const INIT_SPAWN_SPEED: i32 = 20;
const DIVER_SPAWN_SPEED: i32 = 30;
const INIT_MOVE_INTERVAL: i32 = 5;
const SHOT_COOL_DOWN: i32 = 5;
const ENEMY_SHOT_INTERVAL: i32 = 10;
const DIVER_MOVE_INTERVAL: i32 = 5;

const SUB_FRONT: usize = 0;
const SUB_BACK: usize = 1;
const FRIENDLY_BULLET: usize = 2;
const TRAIL: usize = 3;
const ENEMY_BULLET: usize = 4;
const ENEMY_FISH: usize = 5;
const ENEMY_SUB: usize = 6;
const OXYGEN_GAUGE: usize = 7;
const DIVER_GAUGE: usize = 8;
const DIVER: usize = 9;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bullet {
    pub(crate) x: i32,
    pub(crate) y: i32,
    pub(crate) right: bool,
}

/// A fish or diver (`[x, y, lr, move_timer]`), or a sub with its shot timer
/// (`[x, y, lr, move_timer, shot_timer]`; `None` for the others).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Swimmer {
    pub(crate) x: i32,
    pub(crate) y: i32,
    pub(crate) right: bool,
    pub(crate) move_timer: i32,
    pub(crate) shot_timer: Option<i32>,
}

fn step_x(x: &mut i32, right: bool) {
    *x += if right { 1 } else { -1 };
}

fn off_screen(x: i32) -> bool {
    !(0..=9).contains(&x)
}

#[derive(Debug, Clone)]
pub(crate) struct Seaquest {
    ramping: bool,
    pub(crate) oxygen: i32,
    pub(crate) diver_count: i32,
    pub(crate) sub_x: i32,
    pub(crate) sub_y: i32,
    /// Facing right.
    pub(crate) sub_or: bool,
    pub(crate) f_bullets: Vec<Bullet>,
    pub(crate) e_bullets: Vec<Bullet>,
    pub(crate) e_fish: Vec<Swimmer>,
    pub(crate) e_subs: Vec<Swimmer>,
    pub(crate) divers: Vec<Swimmer>,
    pub(crate) e_spawn_speed: i32,
    pub(crate) e_spawn_timer: i32,
    pub(crate) d_spawn_timer: i32,
    pub(crate) move_speed: i32,
    ramp_index: u32,
    pub(crate) shot_timer: i32,
    surface: bool,
    terminal: bool,
}

impl Seaquest {
    pub(crate) fn new(ramping: bool) -> Seaquest {
        Seaquest {
            ramping,
            oxygen: MAX_OXYGEN,
            diver_count: 0,
            sub_x: 5,
            sub_y: 0,
            sub_or: false,
            f_bullets: Vec::new(),
            e_bullets: Vec::new(),
            e_fish: Vec::new(),
            e_subs: Vec::new(),
            divers: Vec::new(),
            e_spawn_speed: INIT_SPAWN_SPEED,
            e_spawn_timer: INIT_SPAWN_SPEED,
            d_spawn_timer: DIVER_SPAWN_SPEED,
            move_speed: INIT_MOVE_INTERVAL,
            ramp_index: 0,
            shot_timer: 0,
            surface: true,
            terminal: false,
        }
    }

    fn at_sub(&self, x: i32, y: i32) -> bool {
        (x, y) == (self.sub_x, self.sub_y)
    }

    fn spawn_enemy(&mut self, rng: &mut Mt19937) {
        let right = rng.random_sample() < 0.5;
        let is_sub = rng.random_sample() < 1.0 / 3.0;
        let x = if right { 0 } else { 9 };
        let y = rng.randint(1, 9) as i32;
        if self
            .e_subs
            .iter()
            .chain(&self.e_fish)
            .any(|z| z.y == y && z.right != right)
        {
            return;
        }
        let swimmer = Swimmer {
            x,
            y,
            right,
            move_timer: self.move_speed,
            shot_timer: is_sub.then_some(ENEMY_SHOT_INTERVAL),
        };
        if is_sub {
            self.e_subs.push(swimmer);
        } else {
            self.e_fish.push(swimmer);
        }
    }

    fn spawn_diver(&mut self, rng: &mut Mt19937) {
        let right = rng.random_sample() < 0.5;
        let x = if right { 0 } else { 9 };
        let y = rng.randint(1, 9) as i32;
        self.divers.push(Swimmer {
            x,
            y,
            right,
            move_timer: DIVER_MOVE_INTERVAL,
            shot_timer: None,
        });
    }

    fn surface(&mut self) -> f64 {
        self.surface = true;
        let reward = if self.diver_count == 6 {
            self.diver_count = 0;
            f64::from(self.oxygen * 10 / MAX_OXYGEN)
        } else {
            0.0
        };
        self.oxygen = MAX_OXYGEN;
        self.diver_count -= 1;
        if self.ramping && (self.e_spawn_speed > 1 || self.move_speed > 2) {
            if self.move_speed > 2 && self.ramp_index % 2 == 1 {
                self.move_speed -= 1;
            }
            if self.e_spawn_speed > 1 {
                self.e_spawn_speed -= 1;
            }
            self.ramp_index += 1;
        }
        reward
    }

    fn update_friendly_bullets(&mut self, reward: &mut f64) {
        let mut index = self.f_bullets.len();
        while index > 0 && index <= self.f_bullets.len() {
            index -= 1;
            let bullet = &mut self.f_bullets[index];
            step_x(&mut bullet.x, bullet.right);
            let (x, y) = (bullet.x, bullet.y);
            if off_screen(x) {
                remove_first_equal(&mut self.f_bullets, index);
                continue;
            }
            if let Some(fish) = self.e_fish.iter().position(|f| (f.x, f.y) == (x, y)) {
                self.e_fish.remove(fish);
                remove_first_equal(&mut self.f_bullets, index);
                *reward += 1.0;
            } else if let Some(sub) = self.e_subs.iter().position(|s| (s.x, s.y) == (x, y)) {
                self.e_subs.remove(sub);
                remove_first_equal(&mut self.f_bullets, index);
                *reward += 1.0;
            }
        }
    }

    fn update_divers(&mut self) {
        let mut index = self.divers.len();
        while index > 0 && index <= self.divers.len() {
            index -= 1;
            let diver = self.divers[index];
            if self.at_sub(diver.x, diver.y) && self.diver_count < 6 {
                remove_first_equal(&mut self.divers, index);
                self.diver_count += 1;
            } else if diver.move_timer == 0 {
                let diver = &mut self.divers[index];
                diver.move_timer = DIVER_MOVE_INTERVAL;
                step_x(&mut diver.x, diver.right);
                let (x, y) = (diver.x, diver.y);
                if off_screen(x) {
                    remove_first_equal(&mut self.divers, index);
                } else if self.at_sub(x, y) && self.diver_count < 6 {
                    remove_first_equal(&mut self.divers, index);
                    self.diver_count += 1;
                }
            } else {
                self.divers[index].move_timer -= 1;
            }
        }
    }

    /// Enemy subs (`subs = true`) or fish: touch, move, get shot, and (subs)
    /// fire — a sub removed this frame still fires, as in the package.
    fn update_enemies(&mut self, subs: bool, reward: &mut f64) {
        let len = |s: &Seaquest| if subs { s.e_subs.len() } else { s.e_fish.len() };
        let mut index = len(self);
        while index > 0 && index <= len(self) {
            index -= 1;
            let list = if subs {
                &mut self.e_subs
            } else {
                &mut self.e_fish
            };
            let mut enemy = list[index];
            // Where the entity being updated sits in its list (None once removed).
            let mut slot = Some(index);
            if (enemy.x, enemy.y) == (self.sub_x, self.sub_y) {
                self.terminal = true;
            }
            if enemy.move_timer == 0 {
                enemy.move_timer = self.move_speed;
                step_x(&mut enemy.x, enemy.right);
                list[index] = enemy;
                if off_screen(enemy.x) {
                    slot = remove_first_equal(list, index);
                } else if (enemy.x, enemy.y) == (self.sub_x, self.sub_y) {
                    self.terminal = true;
                } else if let Some(hit) = self
                    .f_bullets
                    .iter()
                    .position(|b| (b.x, b.y) == (enemy.x, enemy.y))
                {
                    slot = remove_first_equal(list, index);
                    self.f_bullets.remove(hit);
                    *reward += 1.0;
                }
            } else {
                enemy.move_timer -= 1;
            }
            if let Some(shot_timer) = enemy.shot_timer.as_mut() {
                if *shot_timer == 0 {
                    *shot_timer = ENEMY_SHOT_INTERVAL;
                    self.e_bullets.push(Bullet {
                        x: enemy.x,
                        y: enemy.y,
                        right: enemy.right,
                    });
                } else {
                    *shot_timer -= 1;
                }
            }
            if let Some(slot) = slot {
                let list = if subs {
                    &mut self.e_subs
                } else {
                    &mut self.e_fish
                };
                list[slot] = enemy;
            }
        }
    }

    fn update_enemy_bullets(&mut self) {
        let mut index = self.e_bullets.len();
        while index > 0 && index <= self.e_bullets.len() {
            index -= 1;
            let bullet = self.e_bullets[index];
            if self.at_sub(bullet.x, bullet.y) {
                self.terminal = true;
            }
            let bullet = &mut self.e_bullets[index];
            step_x(&mut bullet.x, bullet.right);
            let (x, y) = (bullet.x, bullet.y);
            if off_screen(x) {
                remove_first_equal(&mut self.e_bullets, index);
            } else if self.at_sub(x, y) {
                self.terminal = true;
            }
        }
    }
}

impl GameLogic for Seaquest {
    fn reset(&mut self, _rng: &mut Mt19937) {
        *self = Seaquest::new(self.ramping);
    }

    fn act(&mut self, action: Move, rng: &mut Mt19937) -> (f64, bool) {
        let mut reward = 0.0;
        if self.terminal {
            return (reward, true);
        }
        if self.e_spawn_timer == 0 {
            self.spawn_enemy(rng);
            self.e_spawn_timer = self.e_spawn_speed;
        }
        if self.d_spawn_timer == 0 {
            self.spawn_diver(rng);
            self.d_spawn_timer = DIVER_SPAWN_SPEED;
        }
        if action == Move::Fire && self.shot_timer == 0 {
            self.f_bullets.push(Bullet {
                x: self.sub_x,
                y: self.sub_y,
                right: self.sub_or,
            });
            self.shot_timer = SHOT_COOL_DOWN;
        } else if action == Move::Left {
            self.sub_x = (self.sub_x - 1).max(0);
            self.sub_or = false;
        } else if action == Move::Right {
            self.sub_x = (self.sub_x + 1).min(9);
            self.sub_or = true;
        } else if action == Move::Up {
            self.sub_y = (self.sub_y - 1).max(0);
        } else if action == Move::Down {
            self.sub_y = (self.sub_y + 1).min(8);
        }
        self.update_friendly_bullets(&mut reward);
        self.update_divers();
        self.update_enemies(true, &mut reward);
        self.update_enemy_bullets();
        self.update_enemies(false, &mut reward);
        if self.e_spawn_timer > 0 {
            self.e_spawn_timer -= 1;
        }
        if self.d_spawn_timer > 0 {
            self.d_spawn_timer -= 1;
        }
        if self.shot_timer > 0 {
            self.shot_timer -= 1;
        }
        if self.oxygen <= 0 {
            self.terminal = true;
        }
        if self.sub_y > 0 {
            self.oxygen -= 1;
            self.surface = false;
        } else if !self.surface {
            if self.diver_count == 0 {
                self.terminal = true;
            } else {
                reward += self.surface();
            }
        }
        (reward, self.terminal)
    }

    fn write_state(&self, grid: &mut Grid<'_>) {
        grid.set(SUB_FRONT, self.sub_y, self.sub_x);
        let back_x = if self.sub_or {
            self.sub_x - 1
        } else {
            self.sub_x + 1
        };
        grid.set(SUB_BACK, self.sub_y, back_x);
        for col in 0..self.oxygen.max(0) * 10 / MAX_OXYGEN {
            grid.set(OXYGEN_GAUGE, 9, col);
        }
        for col in (9 - self.diver_count).max(0)..9 {
            grid.set(DIVER_GAUGE, 9, col);
        }
        for bullet in &self.f_bullets {
            grid.set(FRIENDLY_BULLET, bullet.y, bullet.x);
        }
        for bullet in &self.e_bullets {
            grid.set(ENEMY_BULLET, bullet.y, bullet.x);
        }
        let with_trail = |grid: &mut Grid<'_>, swimmers: &[Swimmer], channel: usize| {
            for s in swimmers {
                grid.set(channel, s.y, s.x);
                let back_x = if s.right { s.x - 1 } else { s.x + 1 };
                if !off_screen(back_x) {
                    grid.set(TRAIL, s.y, back_x);
                }
            }
        };
        with_trail(grid, &self.e_fish, ENEMY_FISH);
        with_trail(grid, &self.e_subs, ENEMY_SUB);
        with_trail(grid, &self.divers, DIVER);
    }

    fn difficulty_ramp(&self) -> Option<u32> {
        Some(self.ramp_index)
    }

    fn save(&self, encoder: &mut Encoder) {
        encoder
            .i32(self.oxygen)
            .i32(self.diver_count)
            .i32(self.sub_x)
            .i32(self.sub_y)
            .bool(self.sub_or);
        for bullets in [&self.f_bullets, &self.e_bullets] {
            encoder.usize(bullets.len());
            for bullet in bullets {
                encoder.i32(bullet.x).i32(bullet.y).bool(bullet.right);
            }
        }
        for swimmers in [&self.e_fish, &self.e_subs, &self.divers] {
            encoder.usize(swimmers.len());
            for swimmer in swimmers {
                encoder
                    .i32(swimmer.x)
                    .i32(swimmer.y)
                    .bool(swimmer.right)
                    .i32(swimmer.move_timer);
                match swimmer.shot_timer {
                    Some(timer) => encoder.bool(true).i32(timer),
                    None => encoder.bool(false),
                };
            }
        }
        encoder
            .i32(self.e_spawn_speed)
            .i32(self.e_spawn_timer)
            .i32(self.d_spawn_timer)
            .i32(self.move_speed)
            .u32(self.ramp_index)
            .i32(self.shot_timer)
            .bool(self.surface)
            .bool(self.terminal);
    }

    fn load(&self, decoder: &mut Decoder<'_>) -> Result<Box<dyn GameLogic>, EnvError> {
        let oxygen = decoder.i32("oxygen")?;
        let diver_count = decoder.i32("diver count")?;
        let sub_x = decoder.i32_in(0, 9, "sub column")?;
        let sub_y = decoder.i32_in(0, 9, "sub row")?;
        let sub_or = decoder.bool("sub orientation")?;
        let bullets = |decoder: &mut Decoder<'_>, what: &str| {
            let len = decoder.count(9, what)?;
            (0..len)
                .map(|_| {
                    Ok(Bullet {
                        x: decoder.i32_in(0, 9, what)?,
                        y: decoder.i32_in(0, 9, what)?,
                        right: decoder.bool(what)?,
                    })
                })
                .collect::<Result<Vec<_>, EnvError>>()
        };
        let f_bullets = bullets(decoder, "friendly bullets")?;
        let e_bullets = bullets(decoder, "enemy bullets")?;
        let swimmers = |decoder: &mut Decoder<'_>, what: &str| {
            let len = decoder.count(14, what)?;
            (0..len)
                .map(|_| {
                    Ok(Swimmer {
                        x: decoder.i32_in(0, 9, what)?,
                        y: decoder.i32_in(0, 9, what)?,
                        right: decoder.bool(what)?,
                        move_timer: decoder.i32(what)?,
                        shot_timer: if decoder.bool(what)? {
                            Some(decoder.i32(what)?)
                        } else {
                            None
                        },
                    })
                })
                .collect::<Result<Vec<_>, EnvError>>()
        };
        Ok(Box::new(Seaquest {
            ramping: self.ramping,
            oxygen,
            diver_count,
            sub_x,
            sub_y,
            sub_or,
            f_bullets,
            e_bullets,
            e_fish: swimmers(decoder, "fish")?,
            e_subs: swimmers(decoder, "enemy subs")?,
            divers: swimmers(decoder, "divers")?,
            e_spawn_speed: decoder.i32("enemy spawn speed")?,
            e_spawn_timer: decoder.i32("enemy spawn timer")?,
            d_spawn_timer: decoder.i32("diver spawn timer")?,
            move_speed: decoder.i32("move speed")?,
            ramp_index: decoder.u32("ramp index")?,
            shot_timer: decoder.i32("shot timer")?,
            surface: decoder.bool("surface flag")?,
            terminal: decoder.bool("terminal flag")?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minatar::test_support::{cells, observe};
    use crate::minatar::Game;

    fn started() -> (Seaquest, Mt19937) {
        let mut game = Seaquest::new(true);
        let mut rng = Mt19937::seed(0);
        game.reset(&mut rng);
        // No spawns unless a test asks for them.
        game.e_spawn_timer = 10_000;
        game.d_spawn_timer = 10_000;
        (game, rng)
    }

    fn swimmer(x: i32, y: i32, right: bool, move_timer: i32, shot: Option<i32>) -> Swimmer {
        Swimmer {
            x,
            y,
            right,
            move_timer,
            shot_timer: shot,
        }
    }

    #[test]
    fn reset_shows_the_sub_at_the_surface_with_full_oxygen() {
        let (game, _) = started();
        let obs = observe(&game, Game::Seaquest);
        assert_eq!(cells(&obs, SUB_FRONT), [(0, 5)]);
        assert_eq!(cells(&obs, SUB_BACK), [(0, 6)]);
        assert_eq!(cells(&obs, OXYGEN_GAUGE).len(), 10);
        assert!(cells(&obs, DIVER_GAUGE).is_empty());
    }

    #[test]
    fn shooting_a_fish_pays_one() {
        let (mut game, mut rng) = started();
        game.sub_y = 4;
        game.e_fish.push(swimmer(2, 4, true, 100, None));
        assert_eq!(game.act(Move::Left, &mut rng), (0.0, false));
        // Facing left at column 4; the bullet reaches column 3, then 2.
        assert_eq!(game.act(Move::Fire, &mut rng), (0.0, false));
        assert_eq!(game.act(Move::Noop, &mut rng), (1.0, false));
        assert!(game.e_fish.is_empty() && game.f_bullets.is_empty());
    }

    #[test]
    fn touching_an_enemy_or_its_bullet_ends_the_game() {
        let (mut game, mut rng) = started();
        game.sub_y = 4;
        game.e_subs.push(swimmer(6, 4, false, 0, Some(100)));
        assert_eq!(game.act(Move::Noop, &mut rng), (0.0, true));
        let (mut game, mut rng) = started();
        game.sub_y = 4;
        game.e_subs.push(swimmer(8, 4, false, 100, Some(0)));
        // The sub fires at once; the bullet travels left one cell per frame.
        assert!(!game.act(Move::Noop, &mut rng).1);
        assert!(!game.act(Move::Noop, &mut rng).1);
        assert!(game.act(Move::Noop, &mut rng).1);
    }

    #[test]
    fn oxygen_runs_out_under_water() {
        let (mut game, mut rng) = started();
        game.act(Move::Down, &mut rng);
        let mut frames = 1;
        loop {
            frames += 1;
            if game.act(Move::Noop, &mut rng).1 {
                break;
            }
        }
        assert_eq!(frames, 201);
        assert_eq!(game.oxygen, -1);
    }

    #[test]
    fn surfacing_needs_a_diver_and_six_divers_pay_for_the_oxygen_left() {
        let (mut game, mut rng) = started();
        game.act(Move::Down, &mut rng);
        assert_eq!(game.act(Move::Up, &mut rng), (0.0, true));

        let (mut game, mut rng) = started();
        game.act(Move::Down, &mut rng);
        game.divers.push(swimmer(5, 2, true, 100, None));
        game.act(Move::Down, &mut rng);
        assert_eq!(game.diver_count, 1);
        let obs = observe(&game, Game::Seaquest);
        assert_eq!(cells(&obs, DIVER_GAUGE), [(9, 8)]);
        game.act(Move::Up, &mut rng);
        assert_eq!(game.act(Move::Up, &mut rng), (0.0, false));
        assert_eq!((game.diver_count, game.oxygen), (0, MAX_OXYGEN));
        assert_eq!(game.difficulty_ramp(), Some(1));

        let (mut game, mut rng) = started();
        game.act(Move::Down, &mut rng);
        game.diver_count = 6;
        for _ in 0..98 {
            game.act(Move::Noop, &mut rng);
        }
        // 200 − 99 = 101 oxygen left when surfacing: 101·10 // 200 = 5.
        assert_eq!(game.act(Move::Up, &mut rng), (5.0, false));
        // The package leaves the count at −1 after a full load.
        assert_eq!(game.diver_count, -1);
    }

    #[test]
    fn enemies_spawn_at_an_edge_and_divers_every_30_frames() {
        let mut game = Seaquest::new(true);
        let mut rng = Mt19937::seed(3);
        game.reset(&mut rng);
        game.sub_y = 0;
        let mut spawned_enemy_at = None;
        let mut divers_seen = 0;
        for t in 1..=61 {
            let had = game.e_fish.len() + game.e_subs.len();
            let divers = game.divers.len();
            game.act(Move::Noop, &mut rng);
            if spawned_enemy_at.is_none() && game.e_fish.len() + game.e_subs.len() > had {
                spawned_enemy_at = Some(t);
            }
            divers_seen += game.divers.len().saturating_sub(divers);
        }
        assert_eq!(spawned_enemy_at, Some(21));
        assert_eq!(divers_seen, 2, "frames 31 and 61");
    }
}
