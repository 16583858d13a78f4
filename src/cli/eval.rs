//! `drl eval`: load a run's config and checkpoint, run the greedy policy,
//! summarise the returns, optionally draw an episode to a GIF.

use super::{CliError, EvalArgs};
use crate::draw::Scene;
use crate::run::{self, Checkpoint};
use crate::stats::{self, Summary};
use serde::Serialize;

/// Seed of the first evaluation episode when none is given: away from the
/// seeds training runs use.
pub const DEFAULT_SEED: u64 = 10_000;

/// The `--json` line.
#[derive(Debug, Serialize)]
struct EvalJson<'a> {
    algo: &'a str,
    env: &'a str,
    episodes: usize,
    mean_return: f64,
    std_return: f64,
    min_return: f64,
    max_return: f64,
    mean_length: f64,
    /// Each episode's return, in order (SB3's `return_episode_rewards`).
    returns: &'a [f64],
    /// Each episode's length, in order.
    lengths: &'a [f64],
    /// On a multi-agent env: each agent's mean return.
    #[serde(skip_serializing_if = "Option::is_none")]
    agent_returns: Option<std::collections::BTreeMap<&'a str, f64>>,
    /// On a multi-agent env: the agents that acted at random.
    #[serde(skip_serializing_if = "Option::is_none")]
    random_agents: Option<Vec<&'a str>>,
}

/// Which agents `--random` names: by name, or by role (the name without
/// its `_<index>`); an unknown one is a usage error listing the agents.
fn random_agents(names: &[String], wanted: &[String]) -> Result<Vec<bool>, CliError> {
    let role = |name: &str| name.rsplit_once('_').map_or(name, |(r, _)| r).to_string();
    for w in wanted {
        if !names.iter().any(|n| n == w || role(n) == *w) {
            return Err(CliError::usage(format!(
                "--random {w}: no such agent or role (agents: {})",
                names.join(", ")
            )));
        }
    }
    Ok(names
        .iter()
        .map(|n| wanted.iter().any(|w| w == n || *w == role(n)))
        .collect())
}

/// `drl eval`.
pub fn run(args: EvalArgs) -> Result<(), CliError> {
    crate::run::check_eval_episodes(args.episodes as u64)?;
    if args.episodes == 0 {
        return Err(CliError::usage("--episodes must be at least 1"));
    }
    let run = run::read_run(&args.dir)?;
    if args.gif.is_some() {
        Scene::for_env(&run.env).map_err(CliError::usage)?;
    }
    let which = if args.best {
        Checkpoint::Best
    } else {
        Checkpoint::Last
    };
    let (mut agent, note) = run::load_agent(&args.dir, &run, which)?;
    if let Some(note) = note {
        eprintln!("note: {note}");
    }
    let failed = |e: drl_rl::RlError| CliError::failed(format!("evaluation failed: {e}"));
    let layout = agent.env_agents().cloned();
    if layout.is_none() && !args.random.is_empty() {
        return Err(CliError::usage(format!(
            "--random: {} has one agent",
            run.env
        )));
    }
    let (returns, lengths, per_agent): (Vec<f64>, Vec<f64>, _) = match &layout {
        Some(layout) => {
            let random = random_agents(&layout.names, &args.random)?;
            let eval = drl_rl::multi_agent::evaluate_agents(
                agent.as_mut(),
                args.episodes,
                args.seed,
                &random,
            )
            .map_err(failed)?;
            let lengths = eval.lengths.iter().map(|&l| l as f64).collect();
            (
                eval.team_returns(),
                lengths,
                Some((eval.agent_means(), random)),
            )
        }
        None => {
            let results =
                drl_rl::evaluate(agent.as_mut(), args.episodes, args.seed).map_err(failed)?;
            let returns = results.iter().map(|r| r.0).collect();
            (returns, results.iter().map(|r| r.1 as f64).collect(), None)
        }
    };
    let summary = Summary::of(&returns);
    let mean_length = stats::mean(&lengths);
    if let Some(path) = &args.gif {
        let frames = run::video::record_gif(agent.as_mut(), &run.env, args.seed, path)?;
        outln!("gif: {} ({frames} frames)", path.display());
    }
    outln!(
        "{} on {}: {} episodes, return {:.2} ± {:.2} (min {:.2}, max {:.2}), mean length {:.1}",
        run.algo,
        run.env,
        args.episodes,
        summary.mean,
        summary.std,
        summary.min,
        summary.max,
        mean_length
    );
    if let (Some(layout), Some((means, random))) = (&layout, &per_agent) {
        let cells: Vec<String> = layout
            .names
            .iter()
            .zip(means)
            .zip(random)
            .map(|((name, mean), random)| {
                format!("{name} {mean:.2}{}", if *random { " (random)" } else { "" })
            })
            .collect();
        outln!("per agent: {}", cells.join(", "));
    }
    if args.json {
        let line = EvalJson {
            algo: &run.algo,
            env: &run.env,
            episodes: args.episodes,
            mean_return: summary.mean,
            std_return: summary.std,
            min_return: summary.min,
            max_return: summary.max,
            mean_length,
            returns: &returns,
            lengths: &lengths,
            agent_returns: layout
                .as_ref()
                .zip(per_agent.as_ref())
                .map(|(l, (means, _))| {
                    l.names
                        .iter()
                        .map(String::as_str)
                        .zip(means.iter().copied())
                        .collect()
                }),
            random_agents: layout
                .as_ref()
                .zip(per_agent.as_ref())
                .map(|(l, (_, random))| {
                    l.names
                        .iter()
                        .zip(random)
                        .filter(|(_, r)| **r)
                        .map(|(n, _)| n.as_str())
                        .collect()
                }),
        };
        let text = serde_json::to_string(&line)
            .map_err(|e| CliError::failed(format!("cannot write JSON: {e}")))?;
        outln!("{text}");
    }
    Ok(())
}
