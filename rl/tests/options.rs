//! Options on the four-rooms grid: the hallway options reach their
//! hallways; SMDP Q-learning, intra-option Q-learning and option-critic
//! learn FourRooms-v0 (greedy steps to the goal far below a random walk's);
//! training is deterministic and resumes exactly.

mod common;

use common::Log;
use drl_envs::four_rooms::{Room, NUM_ACTIONS, NUM_CELLS};
use drl_envs::{Env, FourRooms};
use drl_rl::hierarchical::options::{HallwayOptions, OptionQ, OptionQConfig, OptionRule};
use drl_rl::{evaluate, Agent, EnvSource, EpisodeLog};

fn agent(algo: &str, seed: u64, set: &[(&str, &str)]) -> Box<dyn Agent> {
    let pairs: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    drl_rl::algo(algo)
        .unwrap()
        .make("FourRooms-v0", seed, &pairs)
        .unwrap()
}

/// Mean greedy episode length over `episodes` episodes.
fn greedy_steps(agent: &mut dyn Agent, episodes: usize) -> f64 {
    let results = evaluate(agent, episodes, 99).unwrap();
    assert!(
        results.iter().all(|r| r.0 > 0.5),
        "every episode reaches the goal"
    );
    results.iter().map(|r| r.1 as f64).sum::<f64>() / episodes as f64
}

/// Mean episode length of uniformly random actions (cut at 1000 steps).
fn random_walk_steps(episodes: usize) -> f64 {
    let mut env = drl_envs::make("FourRooms-v0").unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut total = 0usize;
    for e in 0..episodes {
        env.reset(Some(e as u64), &mut obs).unwrap();
        for t in 1..=1000 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let a = ((state >> 33) % NUM_ACTIONS as u64) as usize;
            let step = env.step(drl_envs::Action::Discrete(a), &mut obs).unwrap();
            if step.terminated || step.truncated {
                total += t;
                break;
            }
        }
    }
    total as f64 / episodes as f64
}

#[test]
fn hallway_options_reach_their_hallway_from_every_cell_of_their_room() {
    let options = HallwayOptions::new();
    assert_eq!(options.options().len(), 8);
    assert_eq!(options.num_choices(), 12);
    for option in options.options() {
        assert!(option.room.hallways().contains(&option.target));
        let other = option.room.hallways()[usize::from(option.room.hallways()[0] == option.target)];
        let start: Vec<usize> = option.room.cells().chain([other]).collect();
        for cell in 0..NUM_CELLS {
            assert_eq!(
                option.can_start(cell),
                start.contains(&cell),
                "{option:?} at {cell}"
            );
        }
        assert_eq!(option.termination(option.target), 1.0);
        for &cell in &start {
            assert_eq!(option.termination(cell), 0.0);
            // Deterministic moves (no slip): the path stays in the room and ends at the hallway.
            let (mut at, mut steps) = (cell, 0);
            while at != option.target {
                assert!(
                    option.can_start(at),
                    "{:?} left its room at {at}",
                    option.room
                );
                at = FourRooms::move_target(at, option.action(at).unwrap());
                steps += 1;
                assert!(
                    steps <= 12,
                    "{:?} from {cell} does not reach {}",
                    option.room,
                    option.target
                );
            }
        }
        let outside = (0..NUM_CELLS).find(|&c| !start.contains(&c)).unwrap();
        assert_eq!(option.termination(outside), 1.0);
        assert_eq!(option.action(outside), None);
    }
    // Each room has one option per hallway.
    for room in Room::ALL {
        let mut targets: Vec<usize> = options
            .options()
            .iter()
            .filter(|o| o.room == room)
            .map(|o| o.target)
            .collect();
        targets.sort();
        assert_eq!(targets, room.hallways().to_vec());
    }
}

#[test]
fn the_paths_are_shortest_from_the_far_corner() {
    // North-west room to its east (north) hallway (3, 6): from (1, 1) it is 2 down and 5 right.
    let options = HallwayOptions::new();
    let north = drl_envs::four_rooms::HALLWAYS[0];
    let option = options
        .options()
        .iter()
        .find(|o| o.room == Room::NorthWest && o.target == north)
        .unwrap();
    let (mut at, mut steps) = (FourRooms::cell_at(1, 1).unwrap(), 0);
    while at != north {
        at = FourRooms::move_target(at, option.action(at).unwrap());
        steps += 1;
    }
    assert_eq!(steps, 7);
}

#[test]
fn smdp_and_intra_option_q_learning_learn_four_rooms() {
    let random = random_walk_steps(100);
    assert!(random > 150.0, "random walk {random}");
    for algo in ["smdp-q", "intra-option-q"] {
        let mut a = agent(algo, 1, &[("episodes", "300")]);
        a.train(1_000_000, &mut drl_rl::Silent).unwrap();
        assert_eq!(a.episodes(), 300);
        let greedy = greedy_steps(a.as_mut(), 200);
        assert!(
            greedy < 30.0,
            "{algo}: greedy {greedy} steps, random walk {random}"
        );
    }
}

#[test]
fn option_critic_learns_four_rooms() {
    let mut a = agent("option-critic", 1, &[("episodes", "500")]);
    a.train(1_000_000, &mut drl_rl::Silent).unwrap();
    let greedy = greedy_steps(a.as_mut(), 200);
    assert!(greedy < 40.0, "option-critic: greedy {greedy} steps");
}

#[test]
fn option_learners_are_deterministic() {
    for algo in ["smdp-q", "intra-option-q", "option-critic"] {
        let run = || {
            let mut a = agent(algo, 4, &[("episodes", "50")]);
            let mut log = EpisodeLog::default();
            a.train(100_000, &mut log).unwrap();
            (log.episodes, evaluate(a.as_mut(), 20, 3).unwrap())
        };
        assert_eq!(run(), run(), "{algo}");
    }
}

#[test]
fn option_learners_resume_exactly() {
    let dir = std::env::temp_dir().join(format!("drl-options-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let steps = 3_001; // mid-option at the cut
    for algo in ["smdp-q", "intra-option-q", "option-critic"] {
        let make = || {
            let mut a = agent(algo, 3, &[]);
            a.set_run_length(steps);
            a
        };
        let mut whole = make();
        let mut whole_log = Log::default();
        whole.train(steps / 2, &mut whole_log).unwrap();
        whole.train(steps, &mut whole_log).unwrap();

        let mut first = make();
        let mut log = Log::default();
        first.train(steps / 2, &mut log).unwrap();
        let path = dir.join(format!("{algo}.safetensors"));
        first.save(&path).unwrap();
        drop(first);
        let mut resumed = make();
        resumed.load(&path).unwrap();
        assert_eq!(resumed.resume_note(), None, "{algo}");
        resumed.train(steps, &mut log).unwrap();

        assert_eq!(log.episodes, whole_log.episodes, "{algo}: episodes");
        assert_eq!(log.updates, whole_log.updates, "{algo}: updates");
        assert!(!log.updates.is_empty());
        assert_eq!(
            evaluate(resumed.as_mut(), 20, 5).unwrap(),
            evaluate(whole.as_mut(), 20, 5).unwrap(),
            "{algo}: final policy"
        );
        assert_eq!(resumed.episodes(), whole.episodes());
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn hallway_learners_refuse_other_envs_and_take_a_moved_goal() {
    for algo in ["smdp-q", "intra-option-q"] {
        let err = drl_rl::algo(algo)
            .unwrap()
            .make("GridWorld-5x5", 1, &[])
            .err()
            .expect("GridWorld is not four rooms")
            .to_string();
        assert!(err.contains("FourRooms"), "{err}");
    }
    let err = drl_rl::algo("option-critic")
        .unwrap()
        .make("CartPole-v1", 1, &[])
        .err()
        .expect("CartPole's observations are not one-hot")
        .to_string();
    assert!(err.contains("one-hot"), "{err}");
    // Option-critic takes any one-hot env.
    drl_rl::algo("option-critic")
        .unwrap()
        .make("GridWorld-5x5", 1, &[])
        .unwrap();

    // A goal in the south-east room, (10, 8), through the library.
    let source = EnvSource::new("FourRooms-goal-90", || FourRooms::new(90).unwrap());
    let config = OptionQConfig {
        episodes: 200,
        ..OptionQConfig::default()
    };
    let mut moved = OptionQ::with_rule(OptionRule::IntraOption, config, source, 2).unwrap();
    moved.train(1_000_000, &mut drl_rl::Silent).unwrap();
    let greedy = greedy_steps(&mut moved, 100);
    assert!(greedy < 40.0, "moved goal: greedy {greedy} steps");
}
