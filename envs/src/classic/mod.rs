//! Exact ports of Gymnasium's five classic-control environments
//! (`gymnasium/envs/classic_control`, Gymnasium 1.x).
//!
//! Each port keeps Gymnasium's constants, integrator, reward, termination,
//! observation bounds and reset distribution, and copies its floating-point
//! operations in order, so that a trajectory matches Gymnasium's bit for bit
//! (checked by `tests/gym_parity.rs` against recorded episodes). The time
//! limits are not part of the envs: [`crate::make`] wraps them in
//! [`crate::wrappers::TimeLimit`] as Gymnasium's registry does.

mod acrobot;
mod cartpole;
mod mountain_car;
mod mountain_car_continuous;
mod pendulum;

pub use acrobot::Acrobot;
pub use cartpole::CartPole;
pub use mountain_car::MountainCar;
pub use mountain_car_continuous::MountainCarContinuous;
pub use pendulum::Pendulum;
