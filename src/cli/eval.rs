//! `drl eval`: load a run's config and checkpoint, run the greedy policy,
//! summarise the returns, optionally draw an episode to a GIF.

use super::names;

use super::{CliError, EvalArgs};
use crate::draw::{GifRecorder, Scene};
use crate::run_dir::{self, RunConfig, RunDirError};
use crate::stats::{self, Summary};
use drl_rl::Agent;
use serde::Serialize;
use std::path::Path;

/// Seed of the first evaluation episode when none is given: away from the
/// seeds training runs use.
pub const DEFAULT_SEED: u64 = 10_000;

/// The most frames a GIF gets (an episode without a time limit stops there).
const MAX_FRAMES: usize = 2_000;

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

/// Reads a run directory's config; a missing or bad one is a usage error.
pub fn read_run(dir: &Path) -> Result<RunConfig, CliError> {
    if !dir.is_dir() {
        let why = if dir.exists() {
            "it is a file; give the directory that holds config.toml"
        } else {
            "it does not exist"
        };
        return Err(CliError::usage(format!(
            "{} is not a run directory ({why})",
            dir.display()
        )));
    }
    RunConfig::read(dir).map_err(|e| match e {
        RunDirError::Io { path, source } if source.kind() == std::io::ErrorKind::NotFound => {
            CliError::usage(format!(
                "{} is not a run directory: {} does not exist",
                dir.display(),
                path.display()
            ))
        }
        other => CliError::usage(format!("cannot read the run's config: {other}")),
    })
}

/// Builds a run's agent and loads its checkpoint.
pub fn load_agent(dir: &Path, run: &RunConfig, best: bool) -> Result<Box<dyn Agent>, CliError> {
    let plan = super::plan::Plan::resumed(run, None, &[])
        .map_err(|e| CliError::usage(format!("cannot rebuild the run's agent: {e}")))?;
    let mut agent = plan
        .build(run.seed)
        .map_err(|e| CliError::usage(format!("cannot rebuild the run's agent: {e}")))?
        .agent;
    let file = if best {
        run_dir::BEST
    } else {
        run_dir::CHECKPOINT
    };
    super::train::load_file(agent.as_mut(), dir, &dir.join(file))?;
    Ok(agent)
}

/// Frames in a row with the subject off the picture after which a GIF is
/// cut (its last frame says so).
const OUT_OF_VIEW_FRAMES: usize = 10;

/// An action as a caption shows it: `2`, `[0.53, -1.00]`.
fn describe(action: &drl_rl::PolicyAction) -> String {
    use drl_rl::PolicyAction;
    match action {
        PolicyAction::Discrete(a) => a.to_string(),
        PolicyAction::Continuous(v) => format!(
            "[{}]",
            v.iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        PolicyAction::MultiDiscrete(v) => format!("{v:?}"),
    }
}

/// Runs one greedy episode, seeded by `seed`, drawing each state with a
/// caption (step, return so far, action); an episode whose subject leaves
/// the picture is cut after [`OUT_OF_VIEW_FRAMES`] frames.
pub(super) fn record_gif(
    agent: &mut dyn Agent,
    env_id: &str,
    seed: u64,
    path: &Path,
) -> Result<usize, CliError> {
    let scene = Scene::for_env(env_id).map_err(CliError::usage)?;
    // The bare env: wrappers do not pass `state()` through; the time limit
    // is applied here.
    let mut env = drl_envs::make_unwrapped(env_id).map_err(CliError::from_env)?;
    let limit = names::env(env_id)?
        .max_episode_steps
        .unwrap_or(MAX_FRAMES)
        .min(MAX_FRAMES);
    let mut recorder = GifRecorder::create(path, scene)
        .map_err(|e| CliError::usage(format!("cannot write the GIF: {e}")))?;
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(seed), &mut obs)
        .map_err(CliError::from_env)?;
    agent.begin_episode();
    // MinAtar scenes draw the observation, which is the game's state.
    let picture = |env: &dyn drl_envs::Env, obs: &[f32]| -> Vec<f64> {
        if scene.draws_observation() {
            obs.iter().map(|&v| f64::from(v)).collect()
        } else {
            env.state().to_vec()
        }
    };
    recorder.push_captioned(
        &picture(env.as_ref(), &obs),
        Some(0.0),
        Some("t 0  return 0.0"),
    )?;
    let (mut total, mut out_of_view) = (0.0, 0);
    for t in 1..=limit {
        let action = agent.act(&obs).map_err(CliError::from)?;
        let step = env
            .step(action.as_env_action(), &mut obs)
            .map_err(CliError::from_env)?;
        total += step.reward;
        let state = picture(env.as_ref(), &obs);
        out_of_view = if scene.in_view(&state) {
            0
        } else {
            out_of_view + 1
        };
        // A return that rounds to zero reads "0.0", not "-0.0".
        let shown = if total.abs() < 0.05 { 0.0 } else { total };
        let caption = if out_of_view >= OUT_OF_VIEW_FRAMES {
            format!("t {t}  return {shown:.1}  left the screen: cut here")
        } else {
            format!("t {t}  return {shown:.1}  action {}", describe(&action))
        };
        recorder.push_captioned(&state, Some(t as f64 / limit as f64), Some(&caption))?;
        if step.terminated || step.truncated || out_of_view >= OUT_OF_VIEW_FRAMES {
            break;
        }
    }
    let frames = recorder.frames();
    recorder.finish()?;
    Ok(frames)
}

/// `drl eval`.
pub fn run(args: EvalArgs) -> Result<(), CliError> {
    if args.episodes == 0 {
        return Err(CliError::usage("--episodes must be at least 1"));
    }
    let run = read_run(&args.dir)?;
    if args.gif.is_some() {
        Scene::for_env(&run.env).map_err(CliError::usage)?;
    }
    let mut agent = load_agent(&args.dir, &run, args.best)?;
    let failed = |e: drl_rl::RlError| CliError::failed(format!("evaluation failed: {e}"));
    let layout = agent.make_env()?.agents().cloned();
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
            let results = drl_rl::agent::evaluate(agent.as_mut(), args.episodes, args.seed)
                .map_err(failed)?;
            let returns = results.iter().map(|r| r.0).collect();
            (returns, results.iter().map(|r| r.1 as f64).collect(), None)
        }
    };
    let summary = Summary::of(&returns);
    let mean_length = stats::mean(&lengths);
    if let Some(path) = &args.gif {
        let frames = record_gif(agent.as_mut(), &run.env, args.seed, path)?;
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
