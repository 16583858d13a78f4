//! The transfer experiment of Sutton, Precup & Singh 1999 and Bacon, Harb
//! & Precup 2017 on `FourRooms-v0`: learn with the goal in the east
//! hallway (cell 62) for N episodes, then move the goal into the
//! south-east room and go on learning from what was learned. Flat
//! Q-learning, SMDP Q-learning and intra-option Q-learning over the hallway
//! options, and option-critic.
//!
//! Prints one CSV row per episode, `algo,seed,phase,episode,length`
//! (phase 0 before the move, 1 after), to stdout.
//!
//! `cargo run --release --example four_rooms_transfer [-- EPISODES SEEDS GOAL]`
//! (default 1000 episodes per phase, 5 seeds, goal cell 102 at (11, 10)).

use drl::envs::four_rooms::MAX_EPISODE_STEPS;
use drl::envs::wrappers::TimeLimit;
use drl::envs::FourRooms;
use drl::rl::hierarchical::options::{
    OptionCritic, OptionCriticConfig, OptionQ, OptionQConfig, OptionRule,
};
use drl::rl::learner::Context;
use drl::rl::tabular::{TabularAgent, TabularConfig, TdRule};
use drl::rl::{Agent, EnvSource, EpisodeLog, Learner, Result, Trainer};

/// Trains `first` for its episode budget, copies its learner's tables
/// into `second` (an agent on the moved goal), and trains that; the
/// episode lengths of both phases.
fn transfer<L: Learner>(mut first: Trainer<L>, mut second: Trainer<L>) -> Result<[Vec<usize>; 2]> {
    let mut before = EpisodeLog::default();
    first.train(u64::MAX / 2, &mut before)?;
    // What was learned moves; the counters (and the spent budget) do not.
    let from = first.learner_mut().persist();
    let mut to = second.learner_mut().persist();
    for (to, from) in to.tables.iter_mut().zip(&from.tables) {
        to.values.clone_from(from.values);
    }
    second.learner_mut().loaded(&Context::default())?;
    let mut after = EpisodeLog::default();
    second.train(u64::MAX / 2, &mut after)?;
    let lengths = |log: &EpisodeLog| log.episodes.iter().map(|e| e.2).collect();
    Ok([lengths(&before), lengths(&after)])
}

fn main() -> Result<()> {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("EPISODES SEEDS GOAL are numbers"))
        .collect();
    let episodes = args.first().copied().unwrap_or(1000);
    let seeds = args.get(1).copied().unwrap_or(5);
    let goal = args.get(2).copied().unwrap_or(102) as usize;
    FourRooms::new(goal).map_err(drl::rl::RlError::Env)?;
    let original = || EnvSource::registered("FourRooms-v0");
    let moved = || {
        EnvSource::new(&format!("FourRooms-v0-goal-{goal}"), move || {
            TimeLimit::new(FourRooms::new(goal).unwrap(), MAX_EPISODE_STEPS)
        })
    };
    println!("algo,seed,phase,episode,length");
    for seed in 1..=seeds {
        let tabular = TabularConfig {
            episodes,
            ..TabularConfig::default()
        };
        let options = OptionQConfig {
            episodes,
            ..OptionQConfig::default()
        };
        let critic = OptionCriticConfig {
            episodes,
            ..OptionCriticConfig::default()
        };
        let q = |env| TabularAgent::with_rule(TdRule::QLearning, tabular.clone(), env, seed);
        let o = |rule, env| OptionQ::with_rule(rule, options.clone(), env, seed);
        let c = |env| OptionCritic::new(critic.clone(), env, seed);
        let runs = [
            ("q-learning", transfer(q(original()?)?, q(moved())?)?),
            (
                "smdp-q",
                transfer(
                    o(OptionRule::Smdp, original()?)?,
                    o(OptionRule::Smdp, moved())?,
                )?,
            ),
            (
                "intra-option-q",
                transfer(
                    o(OptionRule::IntraOption, original()?)?,
                    o(OptionRule::IntraOption, moved())?,
                )?,
            ),
            ("option-critic", transfer(c(original()?)?, c(moved())?)?),
        ];
        for (algo, phases) in &runs {
            for (phase, lengths) in phases.iter().enumerate() {
                for (episode, length) in lengths.iter().enumerate() {
                    println!("{algo},{seed},{phase},{episode},{length}");
                }
            }
        }
    }
    Ok(())
}
