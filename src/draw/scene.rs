//! What each env looks like: a [`Scene`] draws an env's state with the
//! geometry the env exports (its constants, its terrain, its bodies).

use super::palette::{
    AXLE, BACKGROUND, BLACK, BLUE, CYAN, DARK, GREEN, LIGHT, OLIVE, PALE, PALE_GREEN, POLE, RED,
    YELLOW,
};
use super::Canvas;
use std::fmt;

/// How to draw one env.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scene {
    /// `CartPole-v1`: a cart on a track and its pole.
    CartPole,
    /// `Pendulum-v1`: a rod around a pivot.
    Pendulum,
    /// `MountainCar-v0` / `MountainCarContinuous-v0`: a car in a valley and
    /// the goal flag at `goal`.
    MountainCar {
        /// The goal position.
        goal: f64,
    },
    /// `Acrobot-v1`: two links hanging from a pivot, and the target height.
    Acrobot,
    /// `GridWorld-NxN`: the grid, the goal cell and the agent.
    GridWorld {
        /// The side of the grid.
        size: usize,
        /// The goal cell (row, column).
        goal: (usize, usize),
    },
    /// `DynaMaze-v0`: the 6×9 maze with its walls, the start and the goal
    /// (from [`drl_envs::dyna_maze`]) and the agent (state `[row, column]`).
    DynaMaze,
    /// `FourRooms-v0`: the map with its walls (from
    /// [`drl_envs::four_rooms::LAYOUT`]), the goal cell and the agent
    /// (state `[row, column]`).
    FourRooms {
        /// The goal cell (an index of [`drl_envs::FourRooms`]'s cells).
        goal: usize,
    },
    /// `StochasticMDP-v0`: the six states in a row, `s1` (terminal) dark,
    /// the agent, and `s6` lit once visited (state `[index, visited]`).
    StochasticMdp,
    /// `LunarLander-v3` / `LunarLanderContinuous-v3`: the black sky above
    /// the terrain, the pad's flags, the hull and the legs.
    LunarLander,
    /// `MinAtar/<Game>-v*`: the 10×10 grid of a `[channels, 10, 10]`
    /// observation, one colour per channel on black.
    MinAtar {
        /// The number of channels.
        channels: usize,
    },
    /// `MPE/*`: the bodies on the plane (from `Env::state()` of the joint
    /// view: x, y, size and kind of each), as mpe2's renderer shows them —
    /// the camera spans the farthest body, agents blue (prey green,
    /// predators red), landmarks and obstacles dark.
    Mpe,
}

/// The colour of each MinAtar channel, in channel order.
const MINATAR_COLORS: [u8; 10] = [
    CYAN, RED, DARK, YELLOW, GREEN, BLUE, POLE, AXLE, OLIVE, PALE_GREEN,
];
/// Pixels per MinAtar cell.
const MINATAR_CELL: usize = 32;

/// An env has no picture.
#[derive(Debug, Clone, PartialEq)]
pub struct NotDrawable(pub String);

impl fmt::Display for NotDrawable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cannot draw {}: only CartPole, Pendulum, MountainCar(Continuous), Acrobot, GridWorld, DynaMaze, FourRooms, StochasticMDP, LunarLander(Continuous), MinAtar and MPE envs can be drawn",
            self.0
        )
    }
}

impl std::error::Error for NotDrawable {}

impl Scene {
    /// The scene of a registered env id (`GridWorld-NxN` with its goal in
    /// the bottom-right corner and `FourRooms-v0` with its default goal, as
    /// registered; a moved goal is `Scene::FourRooms { goal }`).
    pub fn for_env(env_id: &str) -> Result<Scene, NotDrawable> {
        if env_id.starts_with("MinAtar/") {
            let env =
                drl_envs::make_unwrapped(env_id).map_err(|_| NotDrawable(env_id.to_string()))?;
            return match env.observation_space() {
                drl_envs::Space::Box { shape, .. } if shape.len() == 3 => {
                    Ok(Scene::MinAtar { channels: shape[0] })
                }
                _ => Err(NotDrawable(env_id.to_string())),
            };
        }
        if env_id.starts_with("MPE/") {
            return Ok(Scene::Mpe);
        }
        let base = env_id.split('-').next().unwrap_or("");
        Ok(match base {
            "CartPole" => Scene::CartPole,
            "Pendulum" => Scene::Pendulum,
            "MountainCar" => Scene::MountainCar {
                goal: drl_envs::classic::geometry::MOUNTAIN_CAR_GOAL,
            },
            "MountainCarContinuous" => Scene::MountainCar {
                goal: drl_envs::classic::geometry::MOUNTAIN_CAR_CONTINUOUS_GOAL,
            },
            "Acrobot" => Scene::Acrobot,
            "LunarLander" | "LunarLanderContinuous" => Scene::LunarLander,
            "FourRooms" => Scene::FourRooms {
                goal: drl_envs::four_rooms::DEFAULT_GOAL,
            },
            "StochasticMDP" => Scene::StochasticMdp,
            "DynaMaze" => Scene::DynaMaze,
            "GridWorld" => {
                let size = env_id
                    .rsplit('-')
                    .next()
                    .and_then(|dims| dims.split('x').next())
                    .and_then(|n| n.parse::<usize>().ok())
                    .filter(|&n| (1..=64).contains(&n))
                    .ok_or_else(|| NotDrawable(env_id.to_string()))?;
                Scene::GridWorld {
                    size,
                    goal: (size - 1, size - 1),
                }
            }
            _ => return Err(NotDrawable(env_id.to_string())),
        })
    }

    /// The picture's size in pixels (width, height).
    pub fn size(&self) -> (usize, usize) {
        match self {
            Scene::CartPole => (480, 320),
            Scene::MountainCar { .. } => (480, 400),
            Scene::Pendulum | Scene::Acrobot => (320, 320),
            Scene::LunarLander => (600, 400),
            Scene::GridWorld { size, .. } => {
                let side = 48 * size + 16;
                (side, side + 8)
            }
            Scene::MinAtar { .. } => (10 * MINATAR_CELL, 10 * MINATAR_CELL + 8),
            Scene::Mpe => (400, 400),
            Scene::FourRooms { .. } => {
                let side = FOUR_ROOMS_CELL * drl_envs::four_rooms::SIDE + 16;
                (side, side + 8)
            }
            Scene::StochasticMdp => (MDP_CELL * drl_envs::stochastic_mdp::NUM_STATES + 16, 96),
            Scene::DynaMaze => {
                use drl_envs::dyna_maze::{COLUMNS, ROWS};
                (MAZE_CELL * COLUMNS + 16, MAZE_CELL * ROWS + 24)
            }
        }
    }

    /// Whether the body the picture follows is on it: a LunarLander's hull
    /// can fly off the top or sides and keep falling for hundreds of steps
    /// of empty sky; every other scene keeps its subject in view.
    pub fn in_view(&self, state: &[f64]) -> bool {
        match self {
            Scene::LunarLander => {
                use drl_envs::box2d::lunar_lander::{CHUNKS, WORLD_H, WORLD_W};
                let (x, y) = (state.get(CHUNKS), state.get(CHUNKS + 1));
                matches!((x, y), (Some(&x), Some(&y)) if (0.0..=WORLD_W).contains(&x) && (0.0..=WORLD_H).contains(&y))
            }
            _ => true,
        }
    }

    /// Whether [`Scene::draw`] takes the observation rather than `Env::state()`
    /// (MinAtar, whose observation is the game's state).
    pub fn draws_observation(&self) -> bool {
        matches!(self, Scene::MinAtar { .. })
    }

    /// The delay between frames in hundredths of a second (the env's time
    /// step where it has one, as Gymnasium's `render_fps`).
    pub fn frame_delay(&self) -> u16 {
        match self {
            Scene::CartPole => 2,
            Scene::Pendulum => 3,
            Scene::MountainCar { .. } => 3,
            Scene::Acrobot => 7,
            Scene::LunarLander => 2,
            Scene::GridWorld { .. }
            | Scene::DynaMaze
            | Scene::FourRooms { .. }
            | Scene::StochasticMdp => 25,
            Scene::MinAtar { .. } => 10,
            Scene::Mpe => 10,
        }
    }

    /// Draws `state` (the env's `state()`, or its observation where
    /// [`Scene::draws_observation`]); `progress` in `[0, 1]`, if given, is
    /// drawn as a thin bar along the top edge.
    pub fn draw(&self, state: &[f64], progress: Option<f64>, canvas: &mut Canvas) {
        canvas.clear(BACKGROUND);
        let at = |i: usize| state.get(i).copied().unwrap_or(0.0);
        let (w, h) = (canvas.width() as f64, canvas.height() as f64);
        match *self {
            Scene::CartPole => {
                use drl_envs::classic::geometry::{CARTPOLE_POLE_LENGTH, CARTPOLE_X_THRESHOLD};
                let scale = w / (2.0 * CARTPOLE_X_THRESHOLD);
                let (x, theta) = (at(0), at(2));
                let track = h - 90.0;
                canvas.line((0.0, track), (w, track), 1.0, BLACK);
                let cx = w / 2.0 + x * scale;
                let (cw, ch) = (0.4 * scale, 0.24 * scale);
                canvas.rect(
                    (cx - cw / 2.0, track - ch / 2.0),
                    (cx + cw / 2.0, track + ch / 2.0),
                    BLACK,
                );
                let pivot = (cx, track - ch / 4.0);
                let len = CARTPOLE_POLE_LENGTH * scale;
                let tip = (pivot.0 + len * theta.sin(), pivot.1 - len * theta.cos());
                canvas.line(pivot, tip, 0.08 * scale, POLE);
                canvas.disc(pivot, 0.04 * scale, AXLE);
            }
            Scene::Pendulum => {
                let centre = (w / 2.0, h / 2.0);
                let len = 0.36 * w;
                let theta = at(0);
                let tip = (centre.0 - len * theta.sin(), centre.1 - len * theta.cos());
                canvas.line(centre, tip, 0.07 * w, RED);
                canvas.disc(centre, 0.02 * w, BLACK);
            }
            Scene::MountainCar { goal } => {
                use drl_envs::classic::geometry::{
                    mountain_car_height as height, MOUNTAIN_CAR_POSITIONS,
                };
                let (min_x, max_x) = MOUNTAIN_CAR_POSITIONS;
                let scale = w / (max_x - min_x);
                let to_px = |p: f64, y: f64| ((p - min_x) * scale, h - 10.0 - y * scale);
                let curve: Vec<(f64, f64)> = (0..=100)
                    .map(|i| min_x + (max_x - min_x) * i as f64 / 100.0)
                    .map(|p| to_px(p, height(p)))
                    .collect();
                canvas.polyline(&curve, 2.0, BLACK);
                let base = to_px(goal, height(goal));
                canvas.line(base, (base.0, base.1 - 50.0), 2.0, BLACK);
                canvas.polygon(
                    &[
                        (base.0, base.1 - 50.0),
                        (base.0, base.1 - 38.0),
                        (base.0 + 25.0, base.1 - 44.0),
                    ],
                    YELLOW,
                );
                let pos = at(0);
                let angle = (1.35 * (3.0 * pos).cos()).atan();
                let (ux, uy) = (angle.cos(), -angle.sin());
                let (nx, ny) = (uy, -ux);
                let ground = to_px(pos, height(pos));
                let clearance = 10.0;
                let (half, tall) = (20.0, 20.0);
                let corner = |along: f64, up: f64| {
                    (
                        ground.0 + ux * along + nx * (up + clearance),
                        ground.1 + uy * along + ny * (up + clearance),
                    )
                };
                canvas.polygon(
                    &[
                        corner(-half, 0.0),
                        corner(half, 0.0),
                        corner(half, tall),
                        corner(-half, tall),
                    ],
                    BLACK,
                );
                for along in [-half * 0.6, half * 0.6] {
                    canvas.disc(corner(along, 0.0), 5.0, DARK);
                }
            }
            Scene::Acrobot => {
                use drl_envs::classic::geometry::ACROBOT_LINKS;
                let (l1, l2) = ACROBOT_LINKS;
                // Gymnasium's bound: both links and a margin of 0.2.
                let scale = w / (2.0 * (l1 + l2 + 0.2));
                let centre = (w / 2.0, h / 2.0);
                let (t1, t2) = (at(0), at(1));
                let p1 = (
                    centre.0 + scale * l1 * t1.sin(),
                    centre.1 + scale * l1 * t1.cos(),
                );
                let p2 = (
                    p1.0 + scale * l2 * (t1 + t2).sin(),
                    p1.1 + scale * l2 * (t1 + t2).cos(),
                );
                // The goal height: the tip 1 above the pivot.
                let target = centre.1 - scale;
                canvas.line((0.1 * w, target), (0.9 * w, target), 1.0, BLACK);
                canvas.line(centre, p1, 0.1 * scale, CYAN);
                canvas.line(p1, p2, 0.1 * scale, CYAN);
                for p in [centre, p1] {
                    canvas.disc(p, 0.1 * scale, OLIVE);
                }
            }
            Scene::GridWorld { size, goal } => {
                let (cell, margin) = (48.0, 8.0);
                let top = margin + 8.0;
                for r in 0..size {
                    for c in 0..size {
                        let (x0, y0) = (margin + c as f64 * cell, top + r as f64 * cell);
                        let fill = if (r, c) == goal { PALE_GREEN } else { PALE };
                        canvas.rect(
                            (x0 + 1.0, y0 + 1.0),
                            (x0 + cell - 1.0, y0 + cell - 1.0),
                            fill,
                        );
                    }
                }
                for i in 0..=size {
                    let v = i as f64 * cell;
                    canvas.line(
                        (margin + v, top),
                        (margin + v, top + size as f64 * cell),
                        1.0,
                        LIGHT,
                    );
                    canvas.line(
                        (margin, top + v),
                        (margin + size as f64 * cell, top + v),
                        1.0,
                        LIGHT,
                    );
                }
                let g = (
                    margin + (goal.1 as f64 + 0.5) * cell,
                    top + (goal.0 as f64 + 0.5) * cell,
                );
                canvas.rect((g.0 - 10.0, g.1 - 10.0), (g.0 + 10.0, g.1 + 10.0), GREEN);
                let (row, col) = (at(0), at(1));
                let agent = (margin + (col + 0.5) * cell, top + (row + 0.5) * cell);
                canvas.disc(agent, cell * 0.3, BLUE);
            }
            Scene::FourRooms { goal } => draw_four_rooms(goal, (at(0), at(1)), canvas),
            Scene::DynaMaze => draw_dyna_maze((at(0), at(1)), canvas),
            Scene::StochasticMdp => draw_stochastic_mdp((at(0), at(1)), canvas),
            Scene::LunarLander => draw_lunar_lander(state, canvas),
            Scene::Mpe => draw_mpe(state, canvas),
            Scene::MinAtar { channels } => {
                canvas.clear(BLACK);
                let cell = MINATAR_CELL as f64;
                for row in 0..10 {
                    for col in 0..10 {
                        let top = (0..channels.min(MINATAR_COLORS.len()))
                            .rev()
                            .find(|c| at(c * 100 + row * 10 + col) > 0.5);
                        if let Some(c) = top {
                            let (x0, y0) = (col as f64 * cell, 8.0 + row as f64 * cell);
                            canvas.rect(
                                (x0 + 1.0, y0 + 1.0),
                                (x0 + cell - 1.0, y0 + cell - 1.0),
                                MINATAR_COLORS[c],
                            );
                        }
                    }
                }
            }
        }
        if let Some(p) = progress {
            let p = if p.is_finite() {
                p.clamp(0.0, 1.0)
            } else {
                0.0
            };
            canvas.rect((0.0, 0.0), (w, 4.0), LIGHT);
            canvas.rect((0.0, 0.0), (w * p, 4.0), DARK);
        }
    }
}

/// Pixels per four-rooms square.
const FOUR_ROOMS_CELL: usize = 32;
/// Pixels per stochastic-MDP state.
const MDP_CELL: usize = 64;
/// Pixels per Dyna-maze square.
const MAZE_CELL: usize = 48;

/// A map of square cells `cell` pixels wide below the progress bar: a wall
/// (where `fill` gives `None`) dark and whole, every other cell in its
/// colour inside a 1-pixel gap, a green square `mark` pixels wide at the
/// centre of `goal`, and the agent a blue disc at `(row, column)`.
fn draw_cell_map(
    canvas: &mut Canvas,
    (rows, columns, cell): (usize, usize, f64),
    fill: impl Fn(usize, usize) -> Option<u8>,
    goal: Option<((usize, usize), f64)>,
    (row, col): (f64, f64),
) {
    let margin = 8.0;
    let top = margin + 8.0;
    let corner = |r: usize, c: usize| (margin + c as f64 * cell, top + r as f64 * cell);
    for r in 0..rows {
        for c in 0..columns {
            let (x0, y0) = corner(r, c);
            match fill(r, c) {
                None => canvas.rect((x0, y0), (x0 + cell, y0 + cell), DARK),
                Some(color) => canvas.rect(
                    (x0 + 1.0, y0 + 1.0),
                    (x0 + cell - 1.0, y0 + cell - 1.0),
                    color,
                ),
            }
        }
    }
    if let Some(((r, c), mark)) = goal {
        let (x0, y0) = corner(r, c);
        let g = (x0 + cell / 2.0, y0 + cell / 2.0);
        let half = mark / 2.0;
        canvas.rect((g.0 - half, g.1 - half), (g.0 + half, g.1 + half), GREEN);
    }
    let agent = (margin + (col + 0.5) * cell, top + (row + 0.5) * cell);
    canvas.disc(agent, cell * 0.3, BLUE);
}

/// The Dyna maze: walls dark, open cells pale, the start light grey, the
/// goal green, the agent a blue disc at `(row, column)`.
fn draw_dyna_maze(agent: (f64, f64), canvas: &mut Canvas) {
    use drl_envs::dyna_maze::{COLUMNS, GOAL, ROWS, START};
    use drl_envs::DynaMaze;
    let fill = |r, c| match (r, c) {
        _ if DynaMaze::is_wall(r, c) => None,
        p if p == GOAL => Some(PALE_GREEN),
        p if p == START => Some(LIGHT),
        _ => Some(PALE),
    };
    let size = (ROWS, COLUMNS, MAZE_CELL as f64);
    draw_cell_map(canvas, size, fill, Some((GOAL, 20.0)), agent);
}

/// The four-rooms map: walls dark, open cells pale, the goal green, the
/// agent a blue disc at `(row, column)`.
fn draw_four_rooms(goal: usize, agent: (f64, f64), canvas: &mut Canvas) {
    use drl_envs::four_rooms::{NUM_CELLS, SIDE};
    use drl_envs::FourRooms;
    let fill = |r, c| match FourRooms::cell_at(r, c) {
        _ if FourRooms::is_wall(r, c) => None,
        Some(g) if g == goal => Some(PALE_GREEN),
        _ => Some(PALE),
    };
    let mark = (goal < NUM_CELLS).then(|| (FourRooms::coordinates(goal), 14.0));
    draw_cell_map(
        canvas,
        (SIDE, SIDE, FOUR_ROOMS_CELL as f64),
        fill,
        mark,
        agent,
    );
}

/// The stochastic MDP's six states in a row: `s1` (terminal) light grey,
/// `s6` yellow once visited, the agent a blue disc.
fn draw_stochastic_mdp((index, visited): (f64, f64), canvas: &mut Canvas) {
    use drl_envs::stochastic_mdp::{FAR_STATE, NUM_STATES, TERMINAL_STATE};
    let (cell, margin) = (MDP_CELL as f64, 8.0);
    let top = 16.0;
    for s in 0..NUM_STATES {
        let x0 = margin + s as f64 * cell;
        let fill = if s == TERMINAL_STATE {
            LIGHT
        } else if s == FAR_STATE && visited > 0.5 {
            YELLOW
        } else {
            PALE
        };
        canvas.rect(
            (x0 + 2.0, top + 2.0),
            (x0 + cell - 2.0, top + cell - 2.0),
            fill,
        );
    }
    let agent = (margin + (index + 0.5) * cell, top + cell / 2.0);
    canvas.disc(agent, cell * 0.3, BLUE);
}

/// Gymnasium's LunarLander picture from the env's `state()` (terrain
/// heights, then `(x, y, θ)` of the hull and the two legs, in metres): the
/// sky above the terrain in black, the flags at the pad's ends, the hull and
/// the legs filled in the lander's lilac with a dark outline. Exhaust
/// particles are not drawn (the env does not simulate them).
/// MPE bodies: mpe2's `render` scales positions by the largest |coordinate|
/// (at least 1 here, so a calm world does not zoom in), y up.
fn draw_mpe(state: &[f64], canvas: &mut Canvas) {
    use drl_envs::{Entity, EntityKind};
    let bodies: Vec<&[f64]> = state.chunks_exact(Entity::WIDTH).collect();
    let range = bodies
        .iter()
        .map(|b| b[0].abs().max(b[1].abs()))
        .fold(1.0, f64::max);
    let (w, h) = (canvas.width() as f64, canvas.height() as f64);
    let scale = 0.45 * w / range;
    // Landmarks and obstacles first, agents over them.
    let mut order: Vec<&[f64]> = bodies.clone();
    order.sort_by_key(|b| {
        matches!(
            EntityKind::from_code(b[3]),
            Some(EntityKind::Agent | EntityKind::Adversary)
        )
    });
    for body in order {
        let color = match EntityKind::from_code(body[3]) {
            Some(EntityKind::Agent)
                if bodies.iter().any(|b| b[3] == EntityKind::Adversary.code()) =>
            {
                GREEN
            }
            Some(EntityKind::Agent) => BLUE,
            Some(EntityKind::Adversary) => RED,
            Some(EntityKind::Landmark) => DARK,
            Some(EntityKind::Obstacle) | None => BLACK,
        };
        let centre = (w / 2.0 + body[0] * scale, h / 2.0 - body[1] * scale);
        canvas.disc(centre, (body[2] * scale).max(2.0), color);
    }
}

fn draw_lunar_lander(state: &[f64], canvas: &mut Canvas) {
    use drl_envs::box2d::lunar_lander::{
        CHUNKS, HELIPAD_X1, HELIPAD_X2, HELIPAD_Y, LANDER_POLY, LEG_H, LEG_W, SCALE, WORLD_H,
        WORLD_W,
    };
    let at = |i: usize| state.get(i).copied().unwrap_or(0.0);
    let (w, h) = (canvas.width() as f64, canvas.height() as f64);
    let (sx, sy) = (w / WORLD_W, h / WORLD_H);
    let to_px = |x: f64, y: f64| (x * sx, h - y * sy);
    canvas.clear(BLACK);
    // The ground: everything below the terrain line, in white.
    for i in 0..CHUNKS - 1 {
        let x = |i: usize| WORLD_W / (CHUNKS - 1) as f64 * i as f64;
        canvas.polygon(
            &[
                to_px(x(i), -1.0),
                to_px(x(i + 1), -1.0),
                to_px(x(i + 1), at(i + 1)),
                to_px(x(i), at(i)),
            ],
            BACKGROUND,
        );
    }
    // Flags: a 50-pixel pole and a 25 × 10 pennant, as Gymnasium draws them.
    for x in [HELIPAD_X1, HELIPAD_X2] {
        let base = to_px(x, HELIPAD_Y);
        let top = (base.0, base.1 - 50.0 * sy / SCALE);
        canvas.line(base, top, 1.0, LIGHT);
        let px = sx / SCALE;
        canvas.polygon(
            &[
                top,
                (top.0, top.1 + 10.0 * px),
                (top.0 + 25.0 * px, top.1 + 5.0 * px),
            ],
            OLIVE,
        );
    }
    // Hull and legs: body-frame polygons turned by θ about (x, y).
    let place = |body: usize, corners: &[(f64, f64)]| -> Vec<(f64, f64)> {
        let (x, y, theta) = (
            at(CHUNKS + 3 * body),
            at(CHUNKS + 3 * body + 1),
            at(CHUNKS + 3 * body + 2),
        );
        let (sin, cos) = theta.sin_cos();
        corners
            .iter()
            .map(|&(cx, cy)| to_px(x + cx * cos - cy * sin, y + cx * sin + cy * cos))
            .collect()
    };
    let (hw, hh) = (LEG_W / SCALE, LEG_H / SCALE);
    let leg = [(-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)];
    let hull: Vec<(f64, f64)> = LANDER_POLY
        .iter()
        .map(|&(x, y)| (x / SCALE, y / SCALE))
        .collect();
    for (body, corners) in [(1, &leg[..]), (2, &leg[..]), (0, &hull[..])] {
        let outline = place(body, corners);
        canvas.polygon(&outline, AXLE);
        canvas.outline(&outline, 1.5, DARK);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixels of exactly the named colour `color`.
    fn count(canvas: &Canvas, color: u8) -> usize {
        let c = super::super::palette::rgb(color);
        canvas
            .rgba()
            .chunks_exact(4)
            .filter(|p| p[..3] == c)
            .count()
    }

    #[test]
    fn a_lander_off_the_picture_is_out_of_view() {
        use drl_envs::box2d::lunar_lander::{CHUNKS, WORLD_H, WORLD_W};
        let mut state = vec![0.0; CHUNKS + 9];
        (state[CHUNKS], state[CHUNKS + 1]) = (WORLD_W / 2.0, WORLD_H / 2.0);
        assert!(Scene::LunarLander.in_view(&state));
        state[CHUNKS + 1] = WORLD_H * 1.5;
        assert!(!Scene::LunarLander.in_view(&state));
        state[CHUNKS + 1] = WORLD_H / 2.0;
        state[CHUNKS] = -1.0;
        assert!(!Scene::LunarLander.in_view(&state));
        assert!(Scene::CartPole.in_view(&[9.0, 0.0, 0.0, 0.0]));
    }

    #[test]
    fn scenes_for_registered_envs() {
        for id in [
            "CartPole-v1",
            "Pendulum-v1",
            "MountainCar-v0",
            "MountainCarContinuous-v0",
            "Acrobot-v1",
            "GridWorld-5x5",
            "DynaMaze-v0",
            "FourRooms-v0",
            "StochasticMDP-v0",
        ] {
            let scene = Scene::for_env(id).unwrap();
            let (w, h) = scene.size();
            let mut c = Canvas::new(w, h);
            scene.draw(&[0.1, 0.2, 0.3, 0.4], Some(0.5), &mut c);
            assert!(count(&c, BACKGROUND) < w * h, "{id} drew nothing");
        }
        assert_eq!(
            Scene::for_env("GridWorld-5x5").unwrap(),
            Scene::GridWorld {
                size: 5,
                goal: (4, 4)
            }
        );
        assert!(Scene::for_env("Breakout-v5").is_err());
    }

    #[test]
    fn four_rooms_and_the_stochastic_mdp_are_drawn_from_the_envs_state() {
        use drl_envs::four_rooms::{DEFAULT_GOAL, SIDE};
        use drl_envs::{Env, FourRooms, StateDtype};
        let scene = Scene::for_env("FourRooms-v0").unwrap();
        assert_eq!(scene, Scene::FourRooms { goal: DEFAULT_GOAL });
        let (w, h) = scene.size();
        let mut c = Canvas::new(w, h);
        let mut env = FourRooms::default();
        env.set_state(&[2.0, 3.0], StateDtype::F64).unwrap();
        scene.draw(env.state(), None, &mut c);
        let cell = FOUR_ROOMS_CELL;
        let centre =
            |(r, col): (usize, usize)| (8 + col * cell + cell / 2, 16 + r * cell + cell / 2);
        assert!(c.is(centre((2, 3)), BLUE));
        assert!(c.is(centre(FourRooms::coordinates(DEFAULT_GOAL)), GREEN));
        assert!(c.is(centre((0, 0)), DARK));
        assert!(c.is(centre((1, 6)), DARK));
        assert!(c.is(centre((3, 6)), PALE));
        let walls = (0..SIDE * SIDE)
            .filter(|i| FourRooms::is_wall(i / SIDE, i % SIDE))
            .count();
        assert_eq!(walls, SIDE * SIDE - drl_envs::four_rooms::NUM_CELLS);
        assert!(count(&c, DARK) >= walls * cell * cell);

        let scene = Scene::for_env("StochasticMDP-v0").unwrap();
        assert_eq!(scene, Scene::StochasticMdp);
        let (w, h) = scene.size();
        let mut c = Canvas::new(w, h);
        let mut env = drl_envs::make_unwrapped("StochasticMDP-v0").unwrap();
        let mut obs = [0.0f32; 6];
        env.reset(Some(0), &mut obs).unwrap();
        scene.draw(env.state(), None, &mut c);
        let centre = |s: usize| (8 + s * MDP_CELL + MDP_CELL / 2, 16 + MDP_CELL / 2);
        assert!(c.is(centre(1), BLUE));
        assert_eq!(count(&c, YELLOW), 0, "s6 not visited yet");
        scene.draw(&[3.0, 1.0], None, &mut c);
        assert!(c.is(centre(3), BLUE));
        assert!(c.is(centre(5), YELLOW));
        assert!(c.is(centre(0), LIGHT));
    }

    #[test]
    fn the_dyna_maze_is_drawn_from_the_envs_state() {
        use drl_envs::dyna_maze::{COLUMNS, GOAL, ROWS, START, WALLS};
        use drl_envs::{DynaMaze, Env};
        let scene = Scene::for_env("DynaMaze-v0").unwrap();
        assert_eq!(scene, Scene::DynaMaze);
        let (w, h) = scene.size();
        let mut c = Canvas::new(w, h);
        let mut env = DynaMaze::new();
        let mut obs = vec![0.0f32; env.obs_dim()];
        env.reset(None, &mut obs).unwrap();
        env.step(
            drl_envs::Action::Discrete(drl_envs::dyna_maze::DOWN),
            &mut obs,
        )
        .unwrap();
        scene.draw(env.state(), None, &mut c);
        let cell = MAZE_CELL;
        let pixel =
            |(r, col): (usize, usize), dx: usize| (8 + col * cell + dx, 16 + r * cell + cell / 2);
        assert!(
            c.is(pixel((3, 0), cell / 2), BLUE),
            "the agent one below the start"
        );
        assert!(c.is(pixel(START, cell / 2), LIGHT));
        assert!(c.is(pixel(GOAL, cell / 2), GREEN));
        assert!(c.is(pixel(GOAL, 4), PALE_GREEN));
        for wall in WALLS {
            assert!(c.is(pixel(wall, cell / 2), DARK), "{wall:?}");
        }
        assert!(c.is(pixel((5, 8), cell / 2), PALE));
        assert_eq!(count(&c, DARK), WALLS.len() * cell * cell);
        assert!(w >= 8 + COLUMNS * cell && h >= 16 + ROWS * cell);
    }

    #[test]
    fn the_lander_is_drawn_where_the_env_puts_it() {
        use drl_envs::Env;
        for id in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
            let scene = Scene::for_env(id).unwrap();
            let mut env = drl_envs::make_unwrapped(id).unwrap();
            let mut obs = [0.0f32; 8];
            env.reset(Some(0), &mut obs).unwrap();
            let (w, h) = scene.size();
            let mut c = Canvas::new(w, h);
            scene.draw(env.state(), None, &mut c);
            // The lander starts at the top centre; the flags stand on the pad.
            let lilac = (0..60).flat_map(|y| (260..340).map(move |x| (x, y)));
            let lander = lilac.filter(|&(x, y)| c.is((x, y), AXLE)).count();
            assert!(
                lander > 300,
                "{id}: {lander} lander pixels at the top centre"
            );
            assert!(count(&c, OLIVE) > 100, "{id}: flags");
            assert!(count(&c, BACKGROUND) > w * h / 10, "{id}: ground");
        }
    }

    #[test]
    fn mpe_bodies_are_drawn_where_the_env_puts_them_in_their_roles_colours() {
        use drl_envs::Env;
        let scene = Scene::for_env("MPE/simple_spread-v3").unwrap();
        assert_eq!(scene, Scene::Mpe);
        let (w, h) = scene.size();
        let pixel = |c: &Canvas, (x, y): (f64, f64), color: u8| {
            // The camera spans ±1 here (every body is within it).
            let (px, py) = (
                w as f64 / 2.0 + x * 0.45 * w as f64,
                h as f64 / 2.0 - y * 0.45 * w as f64,
            );
            c.is((px as usize, py as usize), color)
        };
        // An agent (blue) at the origin, a landmark (dark) up right.
        let mut c = Canvas::new(w, h);
        scene.draw(&[0.0, 0.0, 0.15, 0.0, 0.5, 0.5, 0.05, 2.0], None, &mut c);
        assert!(pixel(&c, (0.0, 0.0), BLUE));
        assert!(pixel(&c, (0.5, 0.5), DARK));
        assert!(pixel(&c, (-0.5, -0.5), BACKGROUND));
        // With predators about, agents are prey (green), predators red.
        scene.draw(&[0.0, 0.0, 0.05, 0.0, -0.5, 0.5, 0.075, 1.0], None, &mut c);
        assert!(pixel(&c, (0.0, 0.0), GREEN));
        assert!(pixel(&c, (-0.5, 0.5), RED));
        // The env's own state draws: three agents and three landmarks.
        let mut env = drl_envs::make("MPE/simple_spread-v3").unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(env.state().len(), 6 * drl_envs::Entity::WIDTH);
        scene.draw(env.state(), None, &mut c);
        assert!(count(&c, BLUE) > 100 && count(&c, DARK) > 10);
    }

    #[test]
    fn minatar_cells_take_the_colour_of_their_highest_channel() {
        let scene = Scene::for_env("MinAtar/Breakout-v1").unwrap();
        assert_eq!(scene, Scene::MinAtar { channels: 4 });
        assert!(scene.draws_observation());
        let mut obs = vec![0.0; 400];
        obs[9 * 10 + 4] = 1.0; // paddle at row 9, column 4
        obs[100 + 3 * 10] = 1.0; // ball at row 3, column 0 ...
        obs[200 + 3 * 10] = 1.0; // ... over its trail
        let (w, h) = scene.size();
        let mut c = Canvas::new(w, h);
        scene.draw(&obs, None, &mut c);
        let cell = MINATAR_CELL * MINATAR_CELL;
        let at = |row: usize, col: usize| (col * MINATAR_CELL + 16, 8 + row * MINATAR_CELL + 16);
        assert!(c.is(at(9, 4), MINATAR_COLORS[0]));
        assert!(c.is(at(3, 0), MINATAR_COLORS[2]));
        assert!(c.is(at(0, 0), BLACK));
        let coloured = c.width() * c.height() - count(&c, BLACK);
        assert!(coloured > cell && coloured < 2 * cell, "{coloured}");
    }

    #[test]
    fn the_pole_leans_with_theta() {
        let mut c = Canvas::new(480, 320);
        Scene::CartPole.draw(&[0.0, 0.0, 0.5, 0.0], None, &mut c);
        let right = (0..320).flat_map(|y| (260..480).map(move |x| (x, y)));
        let pole_right = right.filter(|&(x, y)| c.is((x, y), POLE)).count();
        assert!(pole_right > 100, "{pole_right}");
    }
}
