//! `LunarLander-v3`, a port of Gymnasium's `box2d/lunar_lander.py`
//! (Gymnasium 1.x) on `box2d-rs`.
//!
//! A lander (a six-sided polygon, density 5) with two legs (boxes of
//! density 1 on revolute joints with limits and a weak motor, the "spring")
//! starts at the top centre of a 20 × 13.3 m world with a random push and
//! must land on the pad between two flags at `(0, 0)` in observation
//! coordinates. The moon is 10 edges through 11 smoothed random heights,
//! flat (`H/4`) under the pad. Units: Box2D metres, `SCALE = 30` pixels
//! each, `FPS = 50` steps a second, `world.Step(1/50, 180, 60)`.
//!
//! **Engines.** Each step draws two dispersion numbers
//! `d = uniform(−1, 1)/SCALE` (whether or not an engine fires). With
//! `tip = (sin θ, cos θ)` and `side = (−cos θ, sin θ)`:
//!
//! ```text
//! main (power m):  o = tip·(4/SCALE + 2·d0)·(1, −1) + side·d1·(1, −1)
//!                  impulse −13·m·o at (x + ox, y + oy)
//! side (power s, direction ±1):
//!                  o = tip·d0·(1, −1) + side·(3·d1 + dir·12/SCALE)·(1, −1)
//!                  impulse −0.6·s·o at (x + ox − sin θ·17/SCALE, y + oy + cos θ·14/SCALE)
//! ```
//!
//! Discrete actions: 0 nothing, 1 left engine (dir −1), 2 main, 3 right
//! engine (dir +1), each at power 1. Continuous actions `[main, lateral]`
//! are clipped to `[-1, 1]`; the main engine fires only when `main > 0`, at
//! `m = (main + 1)/2 ∈ (0.5, 1]`; a side engine fires only when
//! `|lateral| > 0.5`, at `s = |lateral|` and direction `sign(lateral)`.
//!
//! **Observation** (8 × `f32`), with `(x, y)` the lander's position:
//! `((x − W/2)/(W/2), (y − (H/4 + 18/SCALE))/(H/2), vx·(W/2)/FPS,
//! vy·(H/2)/FPS, θ, 20·ω/FPS, left leg contact, right leg contact)`.
//!
//! **Reward.** `shaping = −100·‖(o0, o1)‖ − 100·‖(o2, o3)‖ − 100·|o4| +
//! 10·o6 + 10·o7`; each step earns `shaping − previous shaping`, minus
//! `0.3·m` for the main engine and `0.03·s` for a side engine. The episode
//! terminates with reward −100 when the lander's body touches the ground or
//! `|o0| ≥ 1`, and with +100 when the lander's body falls asleep (Box2D's
//! rest detection: `not lander.awake`); the registry adds the 1,000-step
//! time limit.
//!
//! **Reset.** A new world; 12 terrain heights `uniform(0, H/2)` (the five
//! around the pad set to `H/4`, then smoothed `0.33·(h[i−1] + h[i] +
//! h[i+1])` with Python's `h[−1]`); the force `(uniform(±1000),
//! uniform(±1000))` on the lander's centre; with wind, the wind and
//! turbulence phases `integers(−9999, 9999)`. Then one no-op step is taken
//! and its observation returned, as Gymnasium does. The leg joints' reference
//! angle is the legs' initial angle `±0.05`, as pybox2d's
//! `revoluteJointDef(bodyA=…, bodyB=…)` sets it.
//!
//! **Wind** (`enable_wind`), while neither leg touches the ground: a force
//! `(tanh(sin(0.02·k) + sin(0.01·π·k))·wind_power, 0)` and a torque
//! `tanh(sin(0.02·j) + sin(0.01·π·j))·turbulence_power`, `k` and `j`
//! counting up one a step.
//!
//! **Differences from Gymnasium.** The terrain heights, the push and the
//! dispersion draws come from numpy's generator bit for bit (the same
//! `PCG64(SeedSequence(seed))`), but the wind phases use this crate's
//! unbiased bounded integers, not numpy's `integers`, and the physics is
//! Box2D 2.4 (`box2d-rs`) where Gymnasium has Box2D 2.3: trajectories agree
//! statistically, not bit for bit. Fed the same actions from the same
//! seed, the two agree to a few tenths of return on most episodes (17 of 25
//! random-action episodes); they part where Box2D 2.4 solves differently:
//! after a hard leg impact (the legs overshoot their joint limits) the hull
//! comes out spinning faster — a random policy turns it past ±π in 29 of 300
//! episodes against Gymnasium's 1, so its returns are 8–18% lower (the
//! joints are the cause: with their limits off both engines agree); and a
//! landed lander keeps a jitter of about a centimetre a second a little
//! longer before it falls asleep, so the heuristic's episodes run about 7%
//! longer (same returns). The figures are in `docs/benchmarks.md`.
//! Exhaust particles are not simulated:
//! in Gymnasium they are decoration (created only when rendering, and their
//! filter, category `0x100` with mask `0x001`, makes them collide with the
//! ground only, never with the lander or legs of categories `0x10`/`0x20`).

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::LazyLock;

use box2d_rs::b2_body::{B2body, B2bodyDef, B2bodyType, BodyPtr};
use box2d_rs::b2_contact::B2contactDynTrait;
use box2d_rs::b2_fixture::{B2filter, B2fixtureDef};
use box2d_rs::b2_joint::{B2JointDefEnum, B2jointDef};
use box2d_rs::b2_math::B2vec2;
use box2d_rs::b2_world::{B2world, B2worldPtr};
use box2d_rs::b2_world_callbacks::B2contactListener;
use box2d_rs::b2rs_common::UserDataType;
use box2d_rs::joints::b2_revolute_joint::B2revoluteJointDef;
use box2d_rs::shapes::b2_edge_shape::B2edgeShape;
use box2d_rs::shapes::b2_polygon_shape::B2polygonShape;

use crate::env::{Action, Env, Step};
use crate::error::EnvError;
use crate::rng::EnvRng;
use crate::space::{check_obs_len, check_ready, Space};

/// Simulation steps a second.
pub const FPS: f64 = 50.0;
/// Pixels a metre; all lengths below in pixels are divided by it.
pub const SCALE: f64 = 30.0;
/// Main engine impulse factor.
pub const MAIN_ENGINE_POWER: f64 = 13.0;
/// Side engine impulse factor.
pub const SIDE_ENGINE_POWER: f64 = 0.6;
/// Bound of each component of the random push at reset.
pub const INITIAL_RANDOM: f64 = 1000.0;
/// The lander's hull in pixels, counter-clockwise, about its body origin.
pub const LANDER_POLY: [(f64, f64); 6] = [
    (-14.0, 17.0),
    (-17.0, 0.0),
    (-17.0, -10.0),
    (17.0, -10.0),
    (17.0, 0.0),
    (14.0, 17.0),
];
/// Horizontal distance of each leg from the hull's origin, in pixels.
pub const LEG_AWAY: f64 = 20.0;
/// How far below the hull's origin a leg hangs, in pixels.
pub const LEG_DOWN: f64 = 18.0;
/// Half-width of a leg, in pixels.
pub const LEG_W: f64 = 2.0;
/// Half-height of a leg, in pixels.
pub const LEG_H: f64 = 8.0;
/// The leg joints' maximal motor torque.
pub const LEG_SPRING_TORQUE: f64 = 40.0;
/// Height of the side engines above the hull's origin, in pixels.
pub const SIDE_ENGINE_HEIGHT: f64 = 14.0;
/// Horizontal offset of the side engines, in pixels.
pub const SIDE_ENGINE_AWAY: f64 = 12.0;
/// Depth of the main engine below the hull's origin, in pixels.
pub const MAIN_ENGINE_Y_LOCATION: f64 = 4.0;
/// Viewport width in pixels.
pub const VIEWPORT_W: f64 = 600.0;
/// Viewport height in pixels.
pub const VIEWPORT_H: f64 = 400.0;
/// World width in metres (`VIEWPORT_W / SCALE`).
pub const WORLD_W: f64 = VIEWPORT_W / SCALE;
/// World height in metres (`VIEWPORT_H / SCALE`).
pub const WORLD_H: f64 = VIEWPORT_H / SCALE;
/// Number of terrain points (10 edges).
pub const CHUNKS: usize = 11;
/// Left flag of the landing pad, in metres.
pub const HELIPAD_X1: f64 = WORLD_W / (CHUNKS - 1) as f64 * (CHUNKS / 2 - 1) as f64;
/// Right flag of the landing pad, in metres.
pub const HELIPAD_X2: f64 = WORLD_W / (CHUNKS - 1) as f64 * (CHUNKS / 2 + 1) as f64;
/// Height of the landing pad, in metres.
pub const HELIPAD_Y: f64 = WORLD_H / 4.0;

/// Length of [`LunarLander::state`]: the terrain heights, then `(x, y, θ)`
/// of the hull, the left leg and the right leg, then the two leg contacts.
pub const STATE_LEN: usize = CHUNKS + 9 + 2;

const VELOCITY_ITERATIONS: i32 = 6 * 30;
const POSITION_ITERATIONS: i32 = 2 * 30;
const GROUND_CATEGORY: u16 = 0x0001;
const LANDER_CATEGORY: u16 = 0x0010;
const LEG_CATEGORY: u16 = 0x0020;

static OBSERVATION_SPACE: LazyLock<Space> = LazyLock::new(|| {
    let two_pi = 2.0 * std::f32::consts::PI;
    Space::bounded(
        vec![-2.5, -2.5, -10.0, -10.0, -two_pi, -10.0, -0.0, -0.0],
        vec![2.5, 2.5, 10.0, 10.0, two_pi, 10.0, 1.0, 1.0],
    )
});
static DISCRETE_ACTIONS: LazyLock<Space> = LazyLock::new(|| Space::Discrete { n: 4 });
static CONTINUOUS_ACTIONS: LazyLock<Space> =
    LazyLock::new(|| Space::bounded(vec![-1.0, -1.0], vec![1.0, 1.0]));

/// Gymnasium's keyword arguments of `LunarLander` (`gym.make("LunarLander-v3",
/// continuous=..., gravity=..., ...)`), with its defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LunarLanderConfig {
    /// Continuous actions `Box(-1, 1, (2,))` instead of `Discrete(4)`.
    pub continuous: bool,
    /// Gravity along y, in `(-12, 0)`; default −10.
    pub gravity: f64,
    /// Apply wind and turbulence while no leg touches the ground.
    pub enable_wind: bool,
    /// Largest wind force (Gymnasium recommends 0..20); default 15.
    pub wind_power: f64,
    /// Largest turbulence torque (Gymnasium recommends 0..2); default 1.5.
    pub turbulence_power: f64,
}

impl Default for LunarLanderConfig {
    fn default() -> Self {
        LunarLanderConfig {
            continuous: false,
            gravity: -10.0,
            enable_wind: false,
            wind_power: 15.0,
            turbulence_power: 1.5,
        }
    }
}

impl LunarLanderConfig {
    /// The default configuration with continuous actions
    /// (`LunarLanderContinuous-v3`).
    pub fn continuous() -> Self {
        LunarLanderConfig {
            continuous: true,
            ..LunarLanderConfig::default()
        }
    }

    /// Checks the values as Gymnasium's constructor does: gravity strictly
    /// between −12 and 0 (Gymnasium only warns about the powers; here they
    /// must be finite).
    pub fn validate(&self) -> Result<(), EnvError> {
        if !(self.gravity > -12.0 && self.gravity < 0.0) {
            return Err(EnvError::InvalidConfig(format!(
                "LunarLander gravity is {}, it must be between -12 and 0",
                self.gravity
            )));
        }
        for (name, value) in [
            ("wind_power", self.wind_power),
            ("turbulence_power", self.turbulence_power),
        ] {
            if !value.is_finite() {
                return Err(EnvError::InvalidConfig(format!(
                    "LunarLander {name} is {value}, it must be finite"
                )));
            }
        }
        Ok(())
    }

    /// Applies Gymnasium keyword arguments given as text, e.g.
    /// `[("enable_wind", "true"), ("wind_power", "10")]`, to `self`.
    pub fn with_options(mut self, options: &[(&str, &str)]) -> Result<Self, EnvError> {
        for &(key, value) in options {
            let bad = |kind: &str| {
                EnvError::InvalidConfig(format!("LunarLander option {key}={value:?} is not {kind}"))
            };
            let parse_bool =
                |value: &str| crate::registry::option_bool(value).ok_or_else(|| bad("a boolean"));
            let parse_f64 = |value: &str| value.trim().parse::<f64>().map_err(|_| bad("a number"));
            match key {
                "continuous" => self.continuous = parse_bool(value)?,
                "enable_wind" => self.enable_wind = parse_bool(value)?,
                "gravity" => self.gravity = parse_f64(value)?,
                "wind_power" => self.wind_power = parse_f64(value)?,
                "turbulence_power" => self.turbulence_power = parse_f64(value)?,
                _ => {
                    return Err(EnvError::InvalidConfig(format!(
                        "LunarLander has no option {key:?} (it takes continuous, gravity, \
                         enable_wind, wind_power, turbulence_power)"
                    )))
                }
            }
        }
        self.validate()?;
        Ok(self)
    }
}

/// The user data types of the world: each body carries its [`Part`].
#[derive(Debug, Default, Clone, Copy, PartialEq)]
struct Parts;

impl UserDataType for Parts {
    type Fixture = ();
    type Body = Part;
    type Joint = ();
}

/// What a body is, for the contact listener.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
enum Part {
    #[default]
    Moon,
    Lander,
    Leg(usize),
}

/// Gymnasium's `ContactDetector`: a contact touching the hull ends the game;
/// a leg's contact flag is set when one of its contacts begins and cleared
/// when one ends.
#[derive(Debug, Default)]
struct ContactDetector {
    game_over: bool,
    leg_contact: [bool; 2],
}

fn contact_parts(contact: &dyn B2contactDynTrait<Parts>) -> [Option<Part>; 2] {
    let base = contact.get_base();
    [base.get_fixture_a(), base.get_fixture_b()]
        .map(|fixture| fixture.borrow().get_body().borrow().get_user_data())
}

impl B2contactListener<Parts> for ContactDetector {
    fn begin_contact(&mut self, contact: &mut dyn B2contactDynTrait<Parts>) {
        for part in contact_parts(contact).into_iter().flatten() {
            match part {
                Part::Lander => self.game_over = true,
                Part::Leg(i) => self.leg_contact[i] = true,
                Part::Moon => {}
            }
        }
    }

    fn end_contact(&mut self, contact: &mut dyn B2contactDynTrait<Parts>) {
        for part in contact_parts(contact).into_iter().flatten() {
            if let Part::Leg(i) = part {
                self.leg_contact[i] = false;
            }
        }
    }
}

/// One episode's world and the handles into it.
struct Physics {
    world: B2worldPtr<Parts>,
    lander: BodyPtr<Parts>,
    legs: [BodyPtr<Parts>; 2],
    contacts: Rc<RefCell<ContactDetector>>,
}

fn vec2(x: f64, y: f64) -> B2vec2 {
    B2vec2::new(x as f32, y as f32)
}

impl Physics {
    /// Gymnasium's `reset` up to (not including) its no-op step; draws the
    /// terrain heights and the push from `rng`.
    fn build(
        config: &LunarLanderConfig,
        rng: &mut crate::rng::Pcg64,
        terrain: &mut [f64; CHUNKS],
    ) -> Physics {
        let world = B2world::<Parts>::new(vec2(0.0, config.gravity));
        let contacts = Rc::new(RefCell::new(ContactDetector::default()));
        world.borrow_mut().set_contact_listener(contacts.clone());

        // Terrain.
        let mut height = [0.0; CHUNKS + 1];
        for h in &mut height {
            *h = rng.uniform(0.0, WORLD_H / 2.0);
        }
        for h in &mut height[CHUNKS / 2 - 2..=CHUNKS / 2 + 2] {
            *h = HELIPAD_Y;
        }
        for (i, y) in terrain.iter_mut().enumerate() {
            let before = height[(i + CHUNKS) % (CHUNKS + 1)];
            *y = 0.33 * (before + height[i] + height[i + 1]);
        }
        let chunk_x = |i: usize| WORLD_W / (CHUNKS - 1) as f64 * i as f64;
        let moon = B2world::create_body(world.clone(), &B2bodyDef::default());
        moon.borrow_mut().set_user_data(&Part::Moon);
        let mut edge = B2edgeShape::default();
        edge.set_two_sided(vec2(0.0, 0.0), vec2(WORLD_W, 0.0));
        B2body::create_fixture(
            moon.clone(),
            &B2fixtureDef {
                shape: Some(Rc::new(RefCell::new(edge))),
                ..B2fixtureDef::default()
            },
        );
        for i in 0..CHUNKS - 1 {
            let mut edge = B2edgeShape::default();
            edge.set_two_sided(
                vec2(chunk_x(i), terrain[i]),
                vec2(chunk_x(i + 1), terrain[i + 1]),
            );
            B2body::create_fixture(
                moon.clone(),
                &B2fixtureDef {
                    shape: Some(Rc::new(RefCell::new(edge))),
                    density: 0.0,
                    friction: 0.1,
                    ..B2fixtureDef::default()
                },
            );
        }

        // The hull.
        let (initial_x, initial_y) = (WORLD_W / 2.0, WORLD_H);
        let lander = B2world::create_body(
            world.clone(),
            &B2bodyDef {
                body_type: B2bodyType::B2DynamicBody,
                position: vec2(initial_x, initial_y),
                angle: 0.0,
                user_data: Some(Part::Lander),
                ..B2bodyDef::default()
            },
        );
        let mut hull = B2polygonShape::default();
        let points = LANDER_POLY.map(|(x, y)| vec2(x / SCALE, y / SCALE));
        hull.set(&points);
        B2body::create_fixture(
            lander.clone(),
            &B2fixtureDef {
                shape: Some(Rc::new(RefCell::new(hull))),
                density: 5.0,
                friction: 0.1,
                restitution: 0.0,
                filter: B2filter {
                    category_bits: LANDER_CATEGORY,
                    mask_bits: GROUND_CATEGORY,
                    group_index: 0,
                },
                ..B2fixtureDef::default()
            },
        );
        let push = vec2(
            rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM),
            rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM),
        );
        lander.borrow_mut().apply_force_to_center(push, true);

        // The legs, left (i = −1) then right (i = +1).
        let legs = [-1.0f64, 1.0].map(|i| {
            let index = usize::from(i > 0.0);
            let leg = B2world::create_body(
                world.clone(),
                &B2bodyDef {
                    body_type: B2bodyType::B2DynamicBody,
                    position: vec2(initial_x - i * LEG_AWAY / SCALE, initial_y),
                    angle: (i * 0.05) as f32,
                    user_data: Some(Part::Leg(index)),
                    ..B2bodyDef::default()
                },
            );
            let mut shape = B2polygonShape::default();
            shape.set_as_box((LEG_W / SCALE) as f32, (LEG_H / SCALE) as f32);
            B2body::create_fixture(
                leg.clone(),
                &B2fixtureDef {
                    shape: Some(Rc::new(RefCell::new(shape))),
                    density: 1.0,
                    restitution: 0.0,
                    filter: B2filter {
                        category_bits: LEG_CATEGORY,
                        mask_bits: GROUND_CATEGORY,
                        group_index: 0,
                    },
                    ..B2fixtureDef::default()
                },
            );
            let (lower, upper) = if i < 0.0 {
                (0.9 - 0.5, 0.9)
            } else {
                (-0.9, -0.9 + 0.5)
            };
            let joint = B2revoluteJointDef {
                base: B2jointDef {
                    body_a: Some(lander.clone()),
                    body_b: Some(leg.clone()),
                    ..B2revoluteJointDef::<Parts>::default().base
                },
                local_anchor_a: vec2(0.0, 0.0),
                local_anchor_b: vec2(i * LEG_AWAY / SCALE, LEG_DOWN / SCALE),
                // pybox2d's revoluteJointDef(bodyA=..., bodyB=...) sets
                // referenceAngle = bodyB.angle − bodyA.angle when not given.
                reference_angle: (i * 0.05) as f32,
                enable_motor: true,
                enable_limit: true,
                max_motor_torque: LEG_SPRING_TORQUE as f32,
                motor_speed: (0.3 * i) as f32,
                lower_angle: lower as f32,
                upper_angle: upper as f32,
            };
            world
                .borrow_mut()
                .create_joint(&B2JointDefEnum::RevoluteJoint(joint));
            leg
        });
        Physics {
            world,
            lander,
            legs,
            contacts,
        }
    }
}

/// One action of the [`heuristic`] controller, of either variant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LanderAction {
    /// 0 nothing, 1 left engine, 2 main engine, 3 right engine.
    Discrete(usize),
    /// `[main, lateral]`, each in `[-1, 1]`.
    Continuous([f32; 2]),
}

impl LanderAction {
    /// The action as [`Env::step`] takes it.
    pub fn as_action(&self) -> Action<'_> {
        match self {
            LanderAction::Discrete(a) => Action::Discrete(*a),
            LanderAction::Continuous(a) => Action::Continuous(a),
        }
    }
}

/// Gymnasium's `heuristic(env, s)`: a PD controller on the observation that
/// tilts towards the pad and hovers at a height proportional to the
/// horizontal offset, then only brakes once a leg touches.
///
/// ```text
/// angle_targ = clip(s0·0.5 + s2·1.0, −0.4, 0.4)
/// hover_targ = 0.55·|s0|
/// angle_todo = (angle_targ − s4)·0.5 − s5·1.0
/// hover_todo = (hover_targ − s1)·0.5 − s3·0.5
/// if s6 or s7: angle_todo = 0, hover_todo = −s3·0.5
/// continuous: clip([hover_todo·20 − 1, −angle_todo·20], −1, 1)
/// discrete:   2 if hover_todo > |angle_todo| and hover_todo > 0.05,
///             else 3 if angle_todo < −0.05, else 1 if angle_todo > 0.05, else 0
/// ```
///
/// The arithmetic is in `f32`, as numpy does it on Gymnasium's `float32`
/// observation; `obs` is an observation of [`LunarLander`].
pub fn heuristic(obs: &[f32; 8], continuous: bool) -> LanderAction {
    let s = obs;
    let angle_targ = (s[0] * 0.5 + s[2]).clamp(-0.4, 0.4);
    let hover_targ = 0.55 * s[0].abs();
    let mut angle_todo = (angle_targ - s[4]) * 0.5 - s[5];
    let mut hover_todo = (hover_targ - s[1]) * 0.5 - s[3] * 0.5;
    if s[6] != 0.0 || s[7] != 0.0 {
        angle_todo = 0.0;
        hover_todo = -s[3] * 0.5;
    }
    if continuous {
        LanderAction::Continuous([
            (hover_todo * 20.0 - 1.0).clamp(-1.0, 1.0),
            (-angle_todo * 20.0).clamp(-1.0, 1.0),
        ])
    } else if hover_todo > angle_todo.abs() && hover_todo > 0.05 {
        LanderAction::Discrete(2)
    } else if angle_todo < -0.05 {
        LanderAction::Discrete(3)
    } else if angle_todo > 0.05 {
        LanderAction::Discrete(1)
    } else {
        LanderAction::Discrete(0)
    }
}

/// The lunar lander (`LunarLander-v3` / `LunarLanderContinuous-v3` without
/// their time limit).
///
/// It cannot be snapshot: [`Env::snapshot`] is None and [`Env::restore`]
/// is [`EnvError::StateUnsupported`]. Box2D's world holds more than the
/// bodies' positions and velocities (contact manifolds with their warm-start
/// impulses, the broad-phase tree, sleep timers, joint impulses), and
/// `box2d-rs` exposes no way to read or rebuild all of it, so a world rebuilt
/// from the visible state would step differently from the saved one; an
/// inexact snapshot would break the bit-for-bit resume that snapshots
/// promise. A run on LunarLander resumes from its agent only.
pub struct LunarLander {
    config: LunarLanderConfig,
    rng: EnvRng,
    physics: Option<Physics>,
    terrain: [f64; CHUNKS],
    prev_shaping: Option<f64>,
    wind_idx: i64,
    torque_idx: i64,
    obs: [f32; 8],
    state: [f64; STATE_LEN],
}

// SAFETY: `Physics` holds `Rc<RefCell<…>>` handles, which are `!Send`
// because two threads could clone or drop handles of the same allocation at
// once. Every handle to this world (the world, its bodies, fixtures, joints,
// contacts and the contact listener, which hold one another) is owned by
// the `Physics` value inside this `LunarLander`: none is ever returned,
// cloned out or stored elsewhere (`LunarLander` is not `Clone`, and its
// methods hand out only plain numbers). Moving a `LunarLander` to another
// thread therefore moves every handle of its world together, and only the
// thread owning it can touch them. `box2d-rs` has no global or thread-local
// state.
unsafe impl Send for LunarLander {}

impl std::fmt::Debug for LunarLander {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LunarLander")
            .field("config", &self.config)
            .field("obs", &self.obs)
            .field("started", &self.physics.is_some())
            .finish()
    }
}

impl Default for LunarLander {
    fn default() -> Self {
        LunarLander::build(LunarLanderConfig::default())
    }
}

impl LunarLander {
    /// The discrete lander with Gymnasium's defaults (`LunarLander-v3`); it
    /// needs a `reset` before its first step.
    pub fn new() -> LunarLander {
        LunarLander::default()
    }

    /// The continuous lander with Gymnasium's defaults
    /// (`LunarLanderContinuous-v3`).
    pub fn continuous() -> LunarLander {
        LunarLander::build(LunarLanderConfig::continuous())
    }

    /// A lander with the given keyword arguments, checked by
    /// [`LunarLanderConfig::validate`].
    pub fn with_config(config: LunarLanderConfig) -> Result<LunarLander, EnvError> {
        config.validate()?;
        Ok(LunarLander::build(config))
    }

    fn build(config: LunarLanderConfig) -> LunarLander {
        LunarLander {
            config,
            rng: EnvRng::default(),
            physics: None,
            terrain: [0.0; CHUNKS],
            prev_shaping: None,
            wind_idx: 0,
            torque_idx: 0,
            obs: [0.0; 8],
            state: [0.0; STATE_LEN],
        }
    }

    /// Its configuration.
    pub fn config(&self) -> &LunarLanderConfig {
        &self.config
    }

    /// The smoothed terrain heights at `x = i·W/10`, in metres (zeros
    /// before the first reset).
    pub fn terrain(&self) -> &[f64; CHUNKS] {
        &self.terrain
    }

    /// Whether the hull has touched the ground this episode (Gymnasium's
    /// `game_over`, which ends the episode with −100).
    pub fn game_over(&self) -> bool {
        self.physics
            .as_ref()
            .is_some_and(|physics| physics.contacts.borrow().game_over)
    }

    /// Whether the hull is awake in Box2D's sense (`lander.awake`); `false`
    /// before the first reset.
    pub fn lander_awake(&self) -> bool {
        self.physics
            .as_ref()
            .is_some_and(|physics| physics.lander.borrow().is_awake())
    }

    /// The engine powers `(main, side, direction)` that `action` gives.
    fn powers(&self, action: &Action<'_>) -> Result<(f64, f64, f64), EnvError> {
        if self.config.continuous {
            let a = CONTINUOUS_ACTIONS.continuous_action(action)?;
            // np.clip(action, -1, +1).astype(np.float64)
            let main = f64::from(a[0].clamp(-1.0, 1.0));
            let lateral = f64::from(a[1].clamp(-1.0, 1.0));
            let m = if main > 0.0 {
                (main.clamp(0.0, 1.0) + 1.0) * 0.5
            } else {
                0.0
            };
            let (s, direction) = if lateral.abs() > 0.5 {
                (lateral.abs().clamp(0.5, 1.0), lateral.signum())
            } else {
                (0.0, 0.0)
            };
            Ok((m, s, direction))
        } else {
            Ok(match DISCRETE_ACTIONS.discrete_action(action)? {
                2 => (1.0, 0.0, 0.0),
                a @ (1 | 3) => (0.0, 1.0, a as f64 - 2.0),
                _ => (0.0, 0.0, 0.0),
            })
        }
    }

    /// Gymnasium's `step` after the action check.
    fn advance(&mut self, m_power: f64, s_power: f64, direction: f64) -> Step {
        let physics = self.physics.as_ref().expect("advance runs after a reset");
        let rng = self.rng.generator();
        let wind_blows = {
            let contacts = physics.contacts.borrow();
            self.config.enable_wind && !(contacts.leg_contact[0] || contacts.leg_contact[1])
        };
        {
            let mut lander = physics.lander.borrow_mut();
            if wind_blows {
                let wave = |k: i64| {
                    let k = k as f64;
                    ((0.02 * k).sin() + (std::f64::consts::PI * 0.01 * k).sin()).tanh()
                };
                let wind = wave(self.wind_idx) * self.config.wind_power;
                self.wind_idx += 1;
                lander.apply_force_to_center(vec2(wind, 0.0), true);
                let torque = wave(self.torque_idx) * self.config.turbulence_power;
                self.torque_idx += 1;
                lander.apply_torque(torque as f32, true);
            }

            let angle = f64::from(lander.get_angle());
            let tip = (angle.sin(), angle.cos());
            let side = (-tip.1, tip.0);
            let dispersion = [
                rng.uniform(-1.0, 1.0) / SCALE,
                rng.uniform(-1.0, 1.0) / SCALE,
            ];
            if m_power > 0.0 {
                let along = MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * dispersion[0];
                let ox = tip.0 * along + side.0 * dispersion[1];
                let oy = -tip.1 * along - side.1 * dispersion[1];
                let position = lander.get_position();
                let at = vec2(f64::from(position.x) + ox, f64::from(position.y) + oy);
                let impulse = vec2(
                    -ox * MAIN_ENGINE_POWER * m_power,
                    -oy * MAIN_ENGINE_POWER * m_power,
                );
                lander.apply_linear_impulse(impulse, at, true);
            }
            if s_power > 0.0 {
                let across = 3.0 * dispersion[1] + direction * SIDE_ENGINE_AWAY / SCALE;
                let ox = tip.0 * dispersion[0] + side.0 * across;
                let oy = -tip.1 * dispersion[0] - side.1 * across;
                let position = lander.get_position();
                let at = vec2(
                    f64::from(position.x) + ox - tip.0 * 17.0 / SCALE,
                    f64::from(position.y) + oy + tip.1 * SIDE_ENGINE_HEIGHT / SCALE,
                );
                let impulse = vec2(
                    -ox * SIDE_ENGINE_POWER * s_power,
                    -oy * SIDE_ENGINE_POWER * s_power,
                );
                lander.apply_linear_impulse(impulse, at, true);
            }
        }

        physics.world.borrow_mut().step(
            (1.0 / FPS) as f32,
            VELOCITY_ITERATIONS,
            POSITION_ITERATIONS,
        );

        let lander = physics.lander.borrow();
        let position = lander.get_position();
        let velocity = lander.get_linear_velocity();
        let contacts = physics.contacts.borrow();
        let leg = |i: usize| if contacts.leg_contact[i] { 1.0 } else { 0.0 };
        let state = [
            (f64::from(position.x) - WORLD_W / 2.0) / (WORLD_W / 2.0),
            (f64::from(position.y) - (HELIPAD_Y + LEG_DOWN / SCALE)) / (WORLD_H / 2.0),
            f64::from(velocity.x) * (WORLD_W / 2.0) / FPS,
            f64::from(velocity.y) * (WORLD_H / 2.0) / FPS,
            f64::from(lander.get_angle()),
            20.0 * f64::from(lander.get_angular_velocity()) / FPS,
            leg(0),
            leg(1),
        ];
        for (o, s) in self.obs.iter_mut().zip(state) {
            *o = s as f32;
        }

        let shaping = -100.0 * state[0].hypot(state[1])
            - 100.0 * state[2].hypot(state[3])
            - 100.0 * state[4].abs()
            + 10.0 * state[6]
            + 10.0 * state[7];
        let mut reward = match self.prev_shaping {
            Some(previous) => shaping - previous,
            None => 0.0,
        };
        self.prev_shaping = Some(shaping);
        reward -= m_power * 0.30;
        reward -= s_power * 0.03;

        let mut terminated = false;
        if contacts.game_over || state[0].abs() >= 1.0 {
            terminated = true;
            reward = -100.0;
        }
        if !lander.is_awake() {
            terminated = true;
            reward = 100.0;
        }

        // The picture: terrain, then (x, y, θ) of hull and legs, contacts.
        self.state[..CHUNKS].copy_from_slice(&self.terrain);
        for (k, body) in [&physics.lander, &physics.legs[0], &physics.legs[1]]
            .into_iter()
            .enumerate()
        {
            let (p, a) = if k == 0 {
                (position, lander.get_angle())
            } else {
                let b = body.borrow();
                (b.get_position(), b.get_angle())
            };
            self.state[CHUNKS + 3 * k..CHUNKS + 3 * k + 3].copy_from_slice(&[
                f64::from(p.x),
                f64::from(p.y),
                f64::from(a),
            ]);
        }
        self.state[CHUNKS + 9] = state[6];
        self.state[CHUNKS + 10] = state[7];

        Step {
            reward,
            terminated,
            truncated: false,
        }
    }
}

impl Env for LunarLander {
    fn observation_space(&self) -> &Space {
        &OBSERVATION_SPACE
    }

    fn action_space(&self) -> &Space {
        if self.config.continuous {
            &CONTINUOUS_ACTIONS
        } else {
            &DISCRETE_ACTIONS
        }
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&OBSERVATION_SPACE, obs)?;
        // Drop the old world before building the new one.
        self.physics = None;
        let rng = self.rng.for_reset(seed);
        let physics = Physics::build(&self.config, rng, &mut self.terrain);
        if self.config.enable_wind {
            // np_random.integers(-9999, 9999): uniform on -9999..=9998.
            self.wind_idx = -9999 + rng.below(19_998) as i64;
            self.torque_idx = -9999 + rng.below(19_998) as i64;
        }
        self.physics = Some(physics);
        self.prev_shaping = None;
        self.advance(0.0, 0.0, 0.0);
        obs.copy_from_slice(&self.obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        check_ready(&OBSERVATION_SPACE, obs, self.physics.is_some())?;
        let (m_power, s_power, direction) = self.powers(&action)?;
        let step = self.advance(m_power, s_power, direction);
        obs.copy_from_slice(&self.obs);
        Ok(step)
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        check_ready(&OBSERVATION_SPACE, obs, self.physics.is_some())?;
        obs.copy_from_slice(&self.obs);
        Ok(())
    }

    /// What a picture needs ([`STATE_LEN`] values): the 11 terrain heights,
    /// `(x, y, θ)` in metres and radians of the hull, the left leg and the
    /// right leg, and the two leg contacts (0 or 1). Not settable.
    fn state(&self) -> &[f64] {
        if self.physics.is_some() {
            &self.state
        } else {
            &[]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lander_is_send() {
        fn is_send<T: Send>() {}
        is_send::<LunarLander>();
    }

    #[test]
    fn gravity_outside_gymnasium_bounds_is_rejected() {
        for gravity in [0.0, -12.0, 3.0, f64::NAN] {
            let config = LunarLanderConfig {
                gravity,
                ..LunarLanderConfig::default()
            };
            assert!(LunarLander::with_config(config).is_err(), "{gravity}");
        }
    }

    #[test]
    fn options_parse_like_keyword_arguments() {
        let config = LunarLanderConfig::default()
            .with_options(&[
                ("continuous", "true"),
                ("enable_wind", "1"),
                ("wind_power", "5"),
            ])
            .unwrap();
        assert!(config.continuous && config.enable_wind);
        assert_eq!(config.wind_power, 5.0);
        assert!(LunarLanderConfig::default()
            .with_options(&[("gravty", "-5")])
            .is_err());
        assert!(LunarLanderConfig::default()
            .with_options(&[("gravity", "strong")])
            .is_err());
    }

    #[test]
    fn heuristic_fires_main_engine_when_falling_fast() {
        let falling = [0.0, 0.2, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(heuristic(&falling, false), LanderAction::Discrete(2));
        let LanderAction::Continuous([main, _]) = heuristic(&falling, true) else {
            panic!("continuous heuristic gives a continuous action")
        };
        assert!(main > 0.0);
    }
}
