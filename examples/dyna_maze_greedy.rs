//! Sutton & Barto's Example 8.1 on `DynaMaze-v0`: Dyna-Q with n planning
//! steps, and after every episode the length of the greedy path from the
//! start (what Figure 8.3 shows halfway through the second episode).
//!
//! Prints one CSV row per episode, `planning_steps,seed,episode,steps,greedy_path`
//! (`greedy_path` empty where the greedy policy does not reach the goal
//! within 100 steps), to stdout. The agents are built as `drl train dyna-q
//! --seed SEED --set planning_steps=N` builds them, so `steps` is those
//! runs' `episode_length`.
//!
//! `cargo run --release --example dyna_maze_greedy [-- SEEDS EPISODES]`
//! (default 30 seeds, 1 to 30, and the default 50 episodes), for n = 0, 5
//! and 50.

use drl::envs::dyna_maze::{cell_index, GOAL, START};
use drl::envs::DynaMaze;
use drl::rl::tabular::{DynaQ, DynaQConfig, TabularAgent};
use drl::rl::{Agent, EnvSource, EpisodeLog, Result};

/// The greedy policy's steps from the start to the goal, None if it does
/// not get there within 100 steps.
fn greedy_path(agent: &TabularAgent) -> Option<usize> {
    let greedy = agent.greedy_actions();
    let mut cell = cell_index(START);
    for steps in 1..=100 {
        cell = DynaMaze::move_target(cell, greedy[cell]);
        if cell == cell_index(GOAL) {
            return Some(steps);
        }
    }
    None
}

fn main() -> Result<()> {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("SEEDS and EPISODES are whole numbers"))
        .collect();
    let seeds = args.first().copied().unwrap_or(30);
    let episodes = args.get(1).copied().unwrap_or(50);
    println!("planning_steps,seed,episode,steps,greedy_path");
    for n in [0, 5, 50] {
        for seed in 1..=seeds {
            let mut config = DynaQConfig {
                planning_steps: n,
                ..DynaQConfig::default()
            };
            config.tabular.episodes = episodes;
            let mut agent = DynaQ::new(config, EnvSource::registered("DynaMaze-v0")?, seed)?;
            let mut log = EpisodeLog::default();
            // One step at a time (a run trained in pieces is the same run),
            // to read the greedy path at the end of every episode.
            while agent.budget_spent().is_none() {
                let before = log.episodes.len();
                agent.train(agent.global_step() + 1, &mut log)?;
                if log.episodes.len() > before {
                    let (_, _, steps) = log.episodes[before];
                    let path = greedy_path(&agent).map_or(String::new(), |p| p.to_string());
                    println!("{n},{seed},{},{steps},{path}", log.episodes.len());
                }
            }
        }
    }
    Ok(())
}
