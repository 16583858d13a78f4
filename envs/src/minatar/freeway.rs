//! Freeway (`minatar/environments/freeway.py`).
//!
//! The chicken stands in column 4 and moves up or down one row at most every
//! 3 frames, starting in row 9. Reaching row 0 pays +1, sends it back to row
//! 9 and redraws the car speeds. Eight cars, one per row 1–8, move one cell
//! every `|speed|` frames (speed 1–5, drawn by `randint(1, 6, 8)`) in the
//! direction of its sign (`sign(rand(8) − 0.5)`), wrapping at the edges; a
//! car on the chicken's cell sends it back to row 9. The episode terminates
//! after 2,500 frames (on the 2,501st step). Channels: chicken, car, and
//! five trail channels `speed1`…`speed5` marking the cell behind each car in
//! the channel of its speed. No difficulty ramping.

use crate::error::EnvError;
use crate::minatar::{GameLogic, Grid, Move};
use crate::rng::Mt19937;
use crate::snapshot::{Decoder, Encoder};

const PLAYER_SPEED: i32 = 3;
const TIME_LIMIT: i32 = 2500;

const CHICKEN: usize = 0;
const CAR: usize = 1;
const SPEED1: usize = 2;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Car {
    pub(crate) x: i32,
    pub(crate) y: i32,
    pub(crate) timer: i32,
    /// Frames per move, signed by direction (positive: rightwards).
    pub(crate) speed: i32,
}

#[derive(Debug, Clone, Default)]
pub(crate) struct Freeway {
    pub(crate) cars: [Car; 8],
    pub(crate) pos: i32,
    pub(crate) move_timer: i32,
    terminate_timer: i32,
    terminal: bool,
}

impl Freeway {
    pub(crate) fn new() -> Freeway {
        Freeway::default()
    }

    fn randomize_cars(&mut self, rng: &mut Mt19937, initialize: bool) {
        let mut speeds = [0i32; 8];
        for speed in &mut speeds {
            *speed = rng.randint(1, 6) as i32;
        }
        for speed in &mut speeds {
            // np.sign(u - 0.5); u == 0.5 exactly (sign 0) has probability 2⁻⁵³
            // and would leave the package without a trail channel, so it
            // counts as rightwards here.
            if rng.random_sample() < 0.5 {
                *speed = -*speed;
            }
        }
        for (i, (car, speed)) in self.cars.iter_mut().zip(speeds).enumerate() {
            if initialize {
                *car = Car {
                    x: 0,
                    y: i as i32 + 1,
                    timer: speed.abs(),
                    speed,
                };
            } else {
                car.timer = speed.abs();
                car.speed = speed;
            }
        }
    }
}

impl GameLogic for Freeway {
    fn reset(&mut self, rng: &mut Mt19937) {
        self.randomize_cars(rng, true);
        self.pos = 9;
        self.move_timer = PLAYER_SPEED;
        self.terminate_timer = TIME_LIMIT;
        self.terminal = false;
    }

    fn act(&mut self, action: Move, rng: &mut Mt19937) -> (f64, bool) {
        let mut reward = 0.0;
        if self.terminal {
            return (reward, true);
        }
        if action == Move::Up && self.move_timer == 0 {
            self.move_timer = PLAYER_SPEED;
            self.pos = (self.pos - 1).max(0);
        } else if action == Move::Down && self.move_timer == 0 {
            self.move_timer = PLAYER_SPEED;
            self.pos = (self.pos + 1).min(9);
        }
        if self.pos == 0 {
            reward += 1.0;
            self.randomize_cars(rng, false);
            self.pos = 9;
        }
        for car in &mut self.cars {
            if (car.x, car.y) == (4, self.pos) {
                self.pos = 9;
            }
            if car.timer == 0 {
                car.timer = car.speed.abs();
                car.x += if car.speed > 0 { 1 } else { -1 };
                if car.x < 0 {
                    car.x = 9;
                } else if car.x > 9 {
                    car.x = 0;
                }
                if (car.x, car.y) == (4, self.pos) {
                    self.pos = 9;
                }
            } else {
                car.timer -= 1;
            }
        }
        if self.move_timer > 0 {
            self.move_timer -= 1;
        }
        self.terminate_timer -= 1;
        if self.terminate_timer < 0 {
            self.terminal = true;
        }
        (reward, self.terminal)
    }

    fn write_state(&self, grid: &mut Grid<'_>) {
        grid.set(CHICKEN, self.pos, 4);
        for car in &self.cars {
            grid.set(CAR, car.y, car.x);
            let back_x = (if car.speed > 0 { car.x - 1 } else { car.x + 1 }).rem_euclid(10);
            grid.set(
                SPEED1 + car.speed.unsigned_abs() as usize - 1,
                car.y,
                back_x,
            );
        }
    }

    fn difficulty_ramp(&self) -> Option<u32> {
        None
    }

    fn save(&self, encoder: &mut Encoder) {
        for car in &self.cars {
            encoder.i32(car.x).i32(car.y).i32(car.timer).i32(car.speed);
        }
        encoder
            .i32(self.pos)
            .i32(self.move_timer)
            .i32(self.terminate_timer)
            .bool(self.terminal);
    }

    fn load(&self, decoder: &mut Decoder<'_>) -> Result<Box<dyn GameLogic>, EnvError> {
        let mut cars = [Car::default(); 8];
        for car in &mut cars {
            *car = Car {
                x: decoder.i32_in(0, 9, "car column")?,
                y: decoder.i32_in(0, 9, "car row")?,
                timer: decoder.i32("car timer")?,
                // 0 only before the first reset; the speed picks a channel.
                speed: decoder.i32_in(-5, 5, "car speed")?,
            };
        }
        Ok(Box::new(Freeway {
            cars,
            pos: decoder.i32_in(0, 9, "chicken row")?,
            move_timer: decoder.i32("move timer")?,
            terminate_timer: decoder.i32("terminate timer")?,
            terminal: decoder.bool("terminal flag")?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minatar::test_support::{cells, observe};
    use crate::minatar::Game;

    fn started() -> (Freeway, Mt19937) {
        let mut rng = Mt19937::seed(0);
        let mut game = Freeway::new();
        game.reset(&mut rng);
        (game, rng)
    }

    /// Cars that never reach column 4 during a test.
    fn park_cars(game: &mut Freeway) {
        for (i, car) in game.cars.iter_mut().enumerate() {
            *car = Car {
                x: 0,
                y: i as i32 + 1,
                timer: 1000,
                speed: 5,
            };
        }
    }

    #[test]
    fn reset_puts_one_car_per_lane_at_the_left_edge() {
        let (game, _) = started();
        let obs = observe(&game, Game::Freeway);
        assert_eq!(cells(&obs, CHICKEN), [(9, 4)]);
        assert_eq!(
            cells(&obs, CAR),
            (1..9).map(|row| (row, 0)).collect::<Vec<_>>()
        );
        let trails: usize = (SPEED1..SPEED1 + 5).map(|c| cells(&obs, c).len()).sum();
        assert_eq!(trails, 8);
        assert!(game
            .cars
            .iter()
            .all(|car| (1..=5).contains(&car.speed.abs())));
    }

    #[test]
    fn the_chicken_moves_every_third_frame_and_scores_at_the_top() {
        let (mut game, mut rng) = started();
        park_cars(&mut game);
        let mut rows = Vec::new();
        let mut total = 0.0;
        for _ in 0..30 {
            total += game.act(Move::Up, &mut rng).0;
            rows.push(game.pos);
        }
        // Three frames of cool-down after reset, then one row per three frames.
        assert_eq!(&rows[..7], [9, 9, 9, 8, 8, 8, 7]);
        assert_eq!(total, 1.0);
        assert_eq!(rows[27], 9, "back at the bottom after reaching row 0");
    }

    #[test]
    fn a_car_sends_the_chicken_back_and_the_game_ends_after_2500_frames() {
        let (mut game, mut rng) = started();
        park_cars(&mut game);
        game.pos = 5;
        game.cars[4] = Car {
            x: 3,
            y: 5,
            timer: 0,
            speed: 1,
        };
        game.act(Move::Noop, &mut rng);
        assert_eq!(game.pos, 9);
        let (mut game, mut rng) = started();
        let mut steps = 0;
        loop {
            steps += 1;
            if game.act(Move::Noop, &mut rng).1 {
                break;
            }
        }
        assert_eq!(steps, 2501);
    }

    #[test]
    fn cars_wrap_around_the_edges() {
        let (mut game, mut rng) = started();
        game.cars[0] = Car {
            x: 0,
            y: 1,
            timer: 0,
            speed: -2,
        };
        game.act(Move::Noop, &mut rng);
        assert_eq!((game.cars[0].x, game.cars[0].timer), (9, 2));
        let obs = observe(&game, Game::Freeway);
        assert!(cells(&obs, SPEED1 + 1).contains(&(1, 0)), "trail wraps too");
    }
}
