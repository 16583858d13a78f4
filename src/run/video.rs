//! One greedy episode drawn to a GIF: `drl eval --gif`, and a run's
//! videos during training (`record_every`, CleanRL's `--capture-video`).

use super::{names, RunError};
use crate::draw::{GifRecorder, Scene};
use drl_rl::Agent;
use std::path::Path;

/// The most frames a GIF gets (an episode without a time limit stops there).
pub const MAX_FRAMES: usize = 2_000;

impl From<crate::draw::GifError> for RunError {
    fn from(e: crate::draw::GifError) -> RunError {
        RunError::Failed(e.to_string())
    }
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
/// the picture is cut after `OUT_OF_VIEW_FRAMES` frames.
pub fn record_gif(
    agent: &mut dyn Agent,
    env_id: &str,
    seed: u64,
    path: &Path,
) -> Result<usize, RunError> {
    let scene = Scene::for_env(env_id).map_err(RunError::usage)?;
    // The bare env: wrappers do not pass `state()` through; the time limit
    // is applied here.
    let mut env = drl_envs::make_unwrapped(env_id)?;
    let limit = names::env(env_id)?
        .max_episode_steps
        .unwrap_or(MAX_FRAMES)
        .min(MAX_FRAMES);
    let mut recorder = GifRecorder::create(path, scene)
        .map_err(|e| RunError::usage(format!("cannot write the GIF: {e}")))?;
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(seed), &mut obs)?;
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
        let action = drl_rl::greedy_in(agent, env.as_ref(), &obs, t == 1)?;
        let step = env.step(action.as_env_action(), &mut obs)?;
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
