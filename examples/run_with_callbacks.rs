//! A training run embedded in a Rust program: `drl::run::Run` keeps the run
//! directory (checkpoints, CSV logs, evaluation, resume), and callbacks
//! watch it and decide when it ends.
//!
//! PPO trains on CartPole with an evaluation every 5,000 steps; SB3's
//! reward-threshold rule ends the run once an evaluation reaches 400, a
//! callback of our own prints a line every 25 episodes, and Ctrl-C stops the
//! run with a checkpoint. Run it with
//! `cargo run --release --example run_with_callbacks`.

use drl::run::{
    Callback, Checkpoint, Control, Episode, Evaluation, Plan, Request, Result, Run, RunError,
    RunOptions, StopOnRewardThreshold, StopRequest,
};
use drl::toml;

/// Prints every 25th episode and each evaluation.
struct PrintProgress;

impl Callback for PrintProgress {
    fn on_episode(&mut self, episode: &Episode<'_>) -> Result<Control> {
        if episode.episode.is_multiple_of(25) {
            println!(
                "episode {:>4} at step {:>6}: return {:.0}",
                episode.episode, episode.global_step, episode.episode_return
            );
        }
        Ok(Control::Continue)
    }

    fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
        println!(
            "evaluation at step {}: {:.1} ± {:.1}{}",
            evaluation.global_step,
            evaluation.mean_return,
            evaluation.std_return,
            if evaluation.best {
                " (best so far)"
            } else {
                ""
            }
        );
        Ok(Control::Continue)
    }
}

fn main() -> Result<()> {
    // Hyperparameters arrive as typed TOML values, as a config file holds them.
    let overrides: toml::Table = toml::from_str("learning_rate = 1e-3").expect("valid TOML");
    let plan = Plan::new(&Request {
        algo: Some("ppo"),
        env: Some("CartPole-v1"),
        seed: Some(1),
        steps: Some(200_000),
        overrides,
        ..Request::default()
    })?;
    let dir = std::env::temp_dir().join(format!("drl-example-run-{}", std::process::id()));
    let mut options = RunOptions::new(&dir);
    options.eval_every = Some(5_000);
    options.eval_episodes = Some(5);
    let mut run = Run::create(plan, options)?;
    run.set_stop_request(StopRequest::new().on_ctrl_c().map_err(RunError::failed)?);
    run.add_callback(PrintProgress);
    run.add_callback(StopOnRewardThreshold { threshold: 400.0 });
    let outcome = run.train()?;
    println!(
        "stopped at step {} ({:?}); run directory {}",
        outcome.global_step,
        outcome.stopped,
        dir.display()
    );
    // The run directory is a finished run: its best policy loads back.
    let best = drl::run::load(&dir, Checkpoint::Best)?;
    println!("best checkpoint: step {}", best.agent.global_step());
    Ok(())
}
