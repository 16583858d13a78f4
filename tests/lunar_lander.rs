//! LunarLander-v3 against Gymnasium: the reset draws bit for bit, the
//! heuristic controller's and a random policy's episode statistics over the
//! seed range each run records (`lunarlander_stats.json` under
//! `$DRL_PARITY_DIR`, found by content; the public set's, seeds 0..99, was
//! made with Gymnasium 1.4.0 on Box2D 2.3.10), and the rules of the game on
//! hand-made situations (which read no data). A kind of record the data set
//! lacks is skipped with a note; a data set with no LunarLander record fails.

mod common;

use common::parity_dir;
use drl::envs::box2d::{heuristic, LanderAction, LunarLander};
use drl::envs::rng::Pcg64;
use drl::envs::{make, make_with, Action, Env, EnvError};
use serde_json::Value;

/// Every LunarLander statistics document (`lunarlander_stats.json`: the
/// reset references per variant and the policies' runs), found by content.
fn stats_docs() -> Vec<(std::path::PathBuf, Value)> {
    common::json_docs_where(&parity_dir(), |doc| {
        doc["runs"].is_object()
            || VARIANTS
                .iter()
                .any(|(_, key, _)| doc["env"][key]["reset_reference"].is_array())
    })
}

/// Whether the data set holds anything this suite checks.
fn suite_has_any() -> bool {
    stats_docs().iter().any(|(_, doc)| {
        VARIANTS.iter().any(|(_, key, _)| {
            doc["env"][key]["reset_reference"]
                .as_array()
                .is_some_and(|r| !r.is_empty())
                || ["heuristic", "random"]
                    .iter()
                    .any(|p| doc["runs"][format!("{key}_{p}")].is_object())
        })
    })
}

fn f(value: &Value) -> f64 {
    value.as_f64().unwrap()
}

/// The two registered variants, with their key in the stats file.
const VARIANTS: [(&str, &str, bool); 2] = [
    ("LunarLander-v3", "discrete", false),
    ("LunarLanderContinuous-v3", "continuous", true),
];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Policy {
    Heuristic,
    Random,
}

/// Return and length of one episode of `gymnasium.make(id)` from
/// `reset(seed)`.
fn episode(id: &str, continuous: bool, policy: Policy, seed: u64) -> (f64, usize) {
    let mut env = make(id).unwrap();
    let mut obs = [0.0f32; 8];
    env.reset(Some(seed), &mut obs).unwrap();
    let mut actions = Pcg64::seed(seed + 1_000_000);
    let (mut total, mut length) = (0.0, 0);
    loop {
        let action = match policy {
            Policy::Heuristic => heuristic(&obs, continuous),
            Policy::Random if continuous => LanderAction::Continuous([
                actions.uniform(-1.0, 1.0) as f32,
                actions.uniform(-1.0, 1.0) as f32,
            ]),
            Policy::Random => LanderAction::Discrete(actions.below(4) as usize),
        };
        let step = env.step(action.as_action(), &mut obs).unwrap();
        total += step.reward;
        length += 1;
        if step.done() {
            return (total, length);
        }
    }
}

/// The seed range of a run of the stats file (`"seeds": [first, last]`),
/// checked against its episode count where the run records one.
fn run_seeds(what: &str, reference: &Value) -> std::ops::RangeInclusive<u64> {
    let seeds = reference["seeds"]
        .as_array()
        .unwrap_or_else(|| panic!("{what}: no seed range"));
    let seeds = seeds[0].as_u64().unwrap()..=seeds[1].as_u64().unwrap();
    if let Some(n) = reference["return"]["n"].as_u64() {
        assert_eq!(seeds.clone().count() as u64, n, "{what}: seeds vs n");
    }
    seeds
}

/// Mean return, mean length and fraction of returns ≥ 200 over `seeds`.
fn summary(
    id: &str,
    continuous: bool,
    policy: Policy,
    seeds: std::ops::RangeInclusive<u64>,
) -> (f64, f64, f64) {
    let runs: Vec<(f64, usize)> = seeds
        .map(|seed| episode(id, continuous, policy, seed))
        .collect();
    let n = runs.len() as f64;
    let mean_return = runs.iter().map(|r| r.0).sum::<f64>() / n;
    let mean_length = runs.iter().map(|r| r.1 as f64).sum::<f64>() / n;
    let landed = runs.iter().filter(|r| r.0 >= 200.0).count() as f64 / n;
    (mean_return, mean_length, landed)
}

#[test]
fn reset_draws_the_terrain_and_push_of_gymnasium() {
    let mut checked = 0;
    for (path, stats) in stats_docs() {
        for (id, key, continuous) in VARIANTS {
            let Some(references) = stats["env"][key]["reset_reference"].as_array() else {
                continue;
            };
            for reference in references {
                let seed = reference["seed"].as_u64().unwrap();
                let what = format!("{} {id} ({key}) seed {seed}", path.display());
                let mut env = if continuous {
                    LunarLander::continuous()
                } else {
                    LunarLander::new()
                };
                let mut obs = [0.0f32; 8];
                env.reset(Some(seed), &mut obs).unwrap();
                let smooth_y = reference["smooth_y"].as_array().unwrap();
                assert_eq!(env.terrain().len(), smooth_y.len(), "{what}: terrain");
                for (ours, theirs) in env.terrain().iter().zip(smooth_y) {
                    assert!((ours - f(theirs)).abs() < 1e-12, "{what}: terrain");
                }
                // One physics step after the push: position to a millimetre,
                // velocity to 1%, as the two Box2D versions agree on free flight.
                let theirs: Vec<f64> = reference["reset_obs"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(f)
                    .collect();
                assert_eq!(theirs.len(), 8, "{what}: reset obs");
                for i in 0..8 {
                    let tolerance = if i == 2 || i == 3 {
                        0.01 * theirs[i].abs() + 1e-3
                    } else {
                        1e-3
                    };
                    assert!(
                        (f64::from(obs[i]) - theirs[i]).abs() < tolerance,
                        "{what}: reset obs[{i}] {} vs {}",
                        obs[i],
                        theirs[i]
                    );
                }
                checked += 1;
            }
        }
    }
    eprintln!("{checked} reset references checked");
    if checked == 0 {
        common::skip_or_fail(
            &parity_dir(),
            "LunarLander reset references",
            suite_has_any(),
        );
    }
}

/// The runs of `policy` (`<variant>_<policy>` in the stats' `runs`), with
/// their variant: (label, id, continuous, reference).
fn runs_of(policy: &str) -> Vec<(String, &'static str, bool, Value)> {
    let mut runs = Vec::new();
    for (path, stats) in stats_docs() {
        for (id, key, continuous) in VARIANTS {
            let reference = &stats["runs"][format!("{key}_{policy}")];
            if reference.is_object() {
                let label = format!("{} {id} ({key}) {policy}", path.display());
                runs.push((label, id, continuous, reference.clone()));
            }
        }
    }
    if runs.is_empty() {
        common::skip_or_fail(
            &parity_dir(),
            &format!("LunarLander {policy} runs"),
            suite_has_any(),
        );
    }
    runs
}

#[test]
fn heuristic_lands_as_often_and_as_well_as_in_gymnasium() {
    for (what, id, continuous, reference) in runs_of("heuristic") {
        let seeds = run_seeds(&what, &reference);
        let (mean_return, mean_length, landed) =
            summary(id, continuous, Policy::Heuristic, seeds.clone());
        let their_return = f(&reference["return"]["mean"]);
        let their_landed = f(&reference["frac_return_ge_200"]);
        eprintln!(
            "{what}, seeds {seeds:?}: mean return {mean_return:.1} (Gymnasium {their_return:.1}), \
             landed {landed:.2} ({their_landed:.2}), mean length {mean_length:.1} ({:.1})",
            f(&reference["length"]["mean"])
        );
        assert!(
            (mean_return - their_return).abs() <= 0.10 * their_return.abs(),
            "{what}: heuristic mean return {mean_return:.1}, Gymnasium {their_return:.1}"
        );
        assert!(
            (landed - their_landed).abs() <= 0.10,
            "{what}: heuristic landing rate {landed:.2}, Gymnasium {their_landed:.2}"
        );
    }
}

#[test]
fn random_policy_crashes_as_soon_and_as_badly_as_in_gymnasium() {
    for (what, id, continuous, reference) in runs_of("random") {
        let seeds = run_seeds(&what, &reference);
        let (mean_return, mean_length, _) = summary(id, continuous, Policy::Random, seeds.clone());
        let their_return = f(&reference["return"]["mean"]);
        let their_length = f(&reference["length"]["mean"]);
        eprintln!("{what}, seeds {seeds:?}: mean return {mean_return:.1} (Gymnasium {their_return:.1}), mean length {mean_length:.1} ({their_length:.1})");
        assert!(
            (mean_return - their_return).abs() <= 0.15 * their_return.abs(),
            "{what}: random mean return {mean_return:.1}, Gymnasium {their_return:.1}"
        );
        assert!(
            (mean_length - their_length).abs() <= 0.15 * their_length,
            "{what}: random mean length {mean_length:.1}, Gymnasium {their_length:.1}"
        );
    }
}

/// Gymnasium's shaping of an observation.
fn shaping(o: &[f32]) -> f64 {
    let o: Vec<f64> = o.iter().map(|&v| f64::from(v)).collect();
    -100.0 * o[0].hypot(o[1]) - 100.0 * o[2].hypot(o[3]) - 100.0 * o[4].abs()
        + 10.0 * o[6]
        + 10.0 * o[7]
}

/// One step from the reset of `seed`: (observation before, reward, observation after).
fn first_step(env: &mut LunarLander, seed: u64, action: Action<'_>) -> ([f32; 8], f64, [f32; 8]) {
    let (mut before, mut after) = ([0.0f32; 8], [0.0f32; 8]);
    env.reset(Some(seed), &mut before).unwrap();
    after.copy_from_slice(&before);
    let step = env.step(action, &mut after).unwrap();
    assert!(!step.done());
    (before, step.reward, after)
}

#[test]
fn engines_cost_fuel_and_the_main_engine_pushes_up() {
    // Discrete: main engine 0.3 a step, side engines 0.03, on top of the
    // change of shaping; the same seed gives the same state and dispersion.
    let mut env = LunarLander::new();
    let (before, idle_reward, idle) = first_step(&mut env, 3, Action::Discrete(0));
    assert!((idle_reward - (shaping(&idle) - shaping(&before))).abs() < 1e-3);
    for (action, fuel) in [(2, 0.3), (1, 0.03), (3, 0.03)] {
        let (_, reward, after) = first_step(&mut env, 3, Action::Discrete(action));
        let paid = shaping(&after) - shaping(&before) - reward;
        assert!((paid - fuel).abs() < 1e-3, "action {action}: paid {paid}");
    }
    let (_, _, fired) = first_step(&mut env, 3, Action::Discrete(2));
    assert!(
        fired[3] > idle[3] + 0.01,
        "main engine: vy {} vs {} idle",
        fired[3],
        idle[3]
    );
    // The side engines turn the lander opposite ways.
    let (_, _, left) = first_step(&mut env, 3, Action::Discrete(1));
    let (_, _, right) = first_step(&mut env, 3, Action::Discrete(3));
    assert!(left[5] > idle[5] && right[5] < idle[5]);

    // Continuous: the main engine fires above 0 at (m + 1)/2 power, the side
    // engines beyond ±0.5 at |s| power; fuel costs 0.3 and 0.03 a unit.
    let mut env = LunarLander::continuous();
    for (action, fuel) in [
        ([0.0, 0.0], 0.0),
        ([-1.0, 0.5], 0.0),
        ([0.5, 0.0], 0.3 * 0.75),
        ([1.0, 0.0], 0.3),
        ([0.0, 0.75], 0.03 * 0.75),
        ([-0.2, -1.0], 0.03),
    ] {
        let (before, reward, after) = first_step(&mut env, 3, Action::Continuous(&action));
        let paid = shaping(&after) - shaping(&before) - reward;
        assert!(
            (paid - fuel).abs() < 1e-3,
            "action {action:?}: paid {paid}, fuel {fuel}"
        );
    }
    let (_, _, idle) = first_step(&mut env, 3, Action::Continuous(&[0.0, 0.0]));
    let (_, _, fired) = first_step(&mut env, 3, Action::Continuous(&[1.0, 0.0]));
    assert!(fired[3] > idle[3] + 0.01);
    // Out-of-range throttles are clipped to [-1, 1], as Gymnasium does.
    let (_, clipped_reward, clipped) = first_step(&mut env, 3, Action::Continuous(&[7.0, -3.0]));
    let (_, full_reward, full) = first_step(&mut env, 3, Action::Continuous(&[1.0, -1.0]));
    assert_eq!((clipped, clipped_reward), (full, full_reward));
}

#[test]
fn hull_touching_the_ground_ends_the_episode_with_minus_100() {
    // Engines off from seed 0: the lander falls onto its legs and then onto
    // its hull, inside the viewport.
    let mut env = LunarLander::new();
    let mut obs = [0.0f32; 8];
    env.reset(Some(0), &mut obs).unwrap();
    let mut steps = 0;
    let last = loop {
        let step = env.step(Action::Discrete(0), &mut obs).unwrap();
        steps += 1;
        assert!(
            !env.game_over() || step.terminated,
            "the game is over: the episode ends"
        );
        if step.done() || steps == 1000 {
            break step;
        }
    };
    assert!(last.terminated && env.game_over(), "after {steps} steps");
    assert_eq!(last.reward, -100.0);
    assert!(obs[0].abs() < 1.0, "crashed, not out of bounds");
}

#[test]
fn leaving_the_viewport_ends_the_episode_with_minus_100() {
    // The heuristic, told the pad is 1.5 half-widths to the right, flies
    // there and leaves the viewport at x = 1.
    let mut env = LunarLander::new();
    let mut obs = [0.0f32; 8];
    env.reset(Some(1), &mut obs).unwrap();
    let last = loop {
        let mut shifted = obs;
        shifted[0] -= 1.5;
        let action = heuristic(&shifted, false);
        let step = env.step(action.as_action(), &mut obs).unwrap();
        if step.done() {
            break step;
        }
    };
    assert!(last.terminated && !env.game_over());
    assert!(obs[0].abs() >= 1.0);
    assert_eq!(last.reward, -100.0);
}

#[test]
fn coming_to_rest_ends_the_episode_with_plus_100() {
    for continuous in [false, true] {
        let mut env = if continuous {
            LunarLander::continuous()
        } else {
            LunarLander::new()
        };
        let mut obs = [0.0f32; 8];
        env.reset(Some(0), &mut obs).unwrap();
        let last = loop {
            let action = heuristic(&obs, continuous);
            let step = env.step(action.as_action(), &mut obs).unwrap();
            if step.done() {
                break step;
            }
        };
        assert!(last.terminated && !env.lander_awake() && !env.game_over());
        assert_eq!(last.reward, 100.0);
        // Standing on its legs on the pad (the contact flags are not checked:
        // as in Gymnasium, a leg's flag clears when any one of its contacts
        // ends, so a resting leg can read 0).
        assert!(
            obs[1].abs() < 0.05 && obs[2] == 0.0 && obs[3] == 0.0,
            "{obs:?}"
        );
        assert!(obs[0].abs() < 0.2, "between the flags: x = {}", obs[0]);
    }
}

#[test]
fn bad_actions_are_errors() {
    let mut obs = [0.0f32; 8];
    let mut discrete = LunarLander::new();
    assert_eq!(
        discrete.step(Action::Discrete(0), &mut obs),
        Err(EnvError::StepBeforeReset)
    );
    discrete.reset(Some(0), &mut obs).unwrap();
    assert_eq!(
        discrete.step(Action::Discrete(4), &mut obs),
        Err(EnvError::ActionOutOfRange { action: 4, n: 4 })
    );
    assert!(matches!(
        discrete.step(Action::Continuous(&[1.0, 0.0]), &mut obs),
        Err(EnvError::WrongActionKind { .. })
    ));
    let mut continuous = LunarLander::continuous();
    continuous.reset(Some(0), &mut obs).unwrap();
    assert_eq!(
        continuous.step(Action::Continuous(&[0.0, f32::NAN]), &mut obs),
        Err(EnvError::NanAction { index: 1 })
    );
    assert_eq!(
        continuous.step(Action::Continuous(&[0.0]), &mut obs),
        Err(EnvError::WrongActionLength {
            expected: 2,
            got: 1
        })
    );
    assert!(matches!(
        continuous.step(Action::Discrete(2), &mut obs),
        Err(EnvError::WrongActionKind { .. })
    ));
    assert!(matches!(
        continuous.step(Action::Continuous(&[0.0, 0.0]), &mut [0.0; 7]),
        Err(EnvError::WrongObservationLength { .. })
    ));
}

#[test]
fn keyword_arguments_as_in_gymnasium_make() {
    let continuous = make_with("LunarLander-v3", &[("continuous", "true")]).unwrap();
    assert_eq!(
        continuous.action_space(),
        make("LunarLanderContinuous-v3").unwrap().action_space()
    );
    assert!(make_with("LunarLander-v3", &[("gravity", "-12.5")]).is_err());
    assert!(make_with("LunarLander-v3", &[("wind", "true")]).is_err());

    // Wind pushes an idle lander sideways; weaker gravity lets it fall slower.
    let fall = |options: &[(&str, &str)]| {
        let mut env = make_with("LunarLander-v3", options).unwrap();
        let mut obs = vec![0.0f32; 8];
        env.reset(Some(5), &mut obs).unwrap();
        for _ in 0..20 {
            env.step(Action::Discrete(0), &mut obs).unwrap();
        }
        obs
    };
    let calm = fall(&[]);
    let windy = fall(&[("enable_wind", "true"), ("wind_power", "20")]);
    assert!(
        (windy[2] - calm[2]).abs() > 0.01,
        "wind changes vx: {} vs {}",
        windy[2],
        calm[2]
    );
    let light = fall(&[("gravity", "-2")]);
    assert!(light[3] > calm[3] + 0.1, "vy {} vs {}", light[3], calm[3]);
}
