//! `Run` used from Rust, as a program that embeds drl uses it: callbacks
//! see every event and can stop the run, stop requests end runs with a
//! checkpoint (any number of runs in one process, one after another), and
//! a stopped run resumes to the same numbers as one that never stopped.

use drl::run::{
    Callback, Checkpoint, Control, Episode, Evaluation, Outcome, Plan, Request, Result, Run,
    RunInfo, RunOptions, StopOnRewardThreshold, StopReason, StopRequest,
};
use drl::toml;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("drl-run-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Fast DQN on CartPole: learning from step 200, an update every 10 steps.
fn dqn_plan(steps: u64, seed: u64) -> Plan {
    dqn_plan_with(
        steps,
        seed,
        "learning_starts = 200\ntrain_freq = 10\nnet_arch = [32]\nbuffer_size = 5000",
    )
}

/// DQN on CartPole with `overrides` (TOML) on its defaults.
fn dqn_plan_with(steps: u64, seed: u64, overrides: &str) -> Plan {
    let overrides: toml::Table = toml::from_str(overrides).unwrap();
    Plan::new(&Request {
        algo: Some("dqn"),
        env: Some("CartPole-v1"),
        seed: Some(seed),
        steps: Some(steps),
        overrides,
        ..Request::default()
    })
    .unwrap()
}

fn options(dir: &Path) -> RunOptions {
    RunOptions {
        tensorboard: false,
        plots: false,
        ..RunOptions::new(dir)
    }
}

/// What a callback saw, shared with the test.
#[derive(Default)]
struct Seen {
    started: Option<(u64, u64)>,
    episodes: Vec<(u64, f64)>,
    updates: usize,
    evaluations: Vec<(u64, f64, bool)>,
    checkpoints: Vec<u64>,
    ended: Option<Outcome>,
    last_step: u64,
}

struct Recorder(Rc<RefCell<Seen>>);

impl Callback for Recorder {
    fn on_training_start(&mut self, info: &RunInfo<'_>) -> Result<()> {
        self.0.borrow_mut().started = Some((info.start_step, info.steps));
        Ok(())
    }
    fn on_step(&mut self, global_step: u64) -> Result<Control> {
        let mut seen = self.0.borrow_mut();
        assert!(global_step > seen.last_step, "steps only grow");
        seen.last_step = global_step;
        Ok(Control::Continue)
    }
    fn on_episode(&mut self, episode: &Episode<'_>) -> Result<Control> {
        let mut seen = self.0.borrow_mut();
        assert_eq!(episode.episode, seen.episodes.len() as u64 + 1);
        seen.episodes
            .push((episode.global_step, episode.episode_return));
        Ok(Control::Continue)
    }
    fn on_update(&mut self, _step: u64, metrics: &[(&str, f64)]) -> Result<Control> {
        assert!(
            metrics.iter().any(|(name, _)| *name == "td_loss"),
            "{metrics:?}"
        );
        self.0.borrow_mut().updates += 1;
        Ok(Control::Continue)
    }
    fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
        assert_eq!(evaluation.returns.len(), 2);
        self.0.borrow_mut().evaluations.push((
            evaluation.global_step,
            evaluation.mean_return,
            evaluation.best,
        ));
        Ok(Control::Continue)
    }
    fn on_checkpoint(&mut self, agent: &dyn drl::rl::Agent, path: &Path) -> Result<()> {
        assert!(path.is_file());
        self.0.borrow_mut().checkpoints.push(agent.global_step());
        Ok(())
    }
    fn on_training_end(
        &mut self,
        _agent: &dyn drl::rl::Agent,
        outcome: Option<&Outcome>,
    ) -> Result<()> {
        self.0.borrow_mut().ended = outcome.cloned();
        Ok(())
    }
}

#[test]
fn callbacks_see_every_event_of_a_run_in_order() {
    let dir = scratch("events");
    let seen = Rc::new(RefCell::new(Seen::default()));
    let mut opts = options(&dir.join("run"));
    opts.checkpoint_every = Some(1000);
    opts.eval_every = Some(1000);
    opts.eval_episodes = Some(2);
    let mut run = Run::create(dqn_plan(3000, 1), opts).unwrap();
    run.add_callback(Recorder(seen.clone()));
    let outcome = run.train().unwrap();
    let seen = seen.borrow();
    assert_eq!(seen.started, Some((0, 3000)));
    assert_eq!(seen.last_step, 3000);
    assert_eq!(outcome.global_step, 3000);
    assert_eq!(outcome.stopped, None);
    assert_eq!(seen.ended.as_ref(), Some(&outcome));
    // Every evaluation is seen, each a row of eval.csv; the first is the best so far.
    let steps: Vec<u64> = seen.evaluations.iter().map(|e| e.0).collect();
    assert_eq!(steps, [1000, 2000, 3000]);
    assert!(seen.evaluations[0].2);
    let eval_csv = std::fs::read_to_string(dir.join("run/eval.csv")).unwrap();
    assert_eq!(eval_csv.lines().count(), 1 + 3);
    assert_eq!(seen.checkpoints, [1000, 2000, 3000]);
    // The episodes the callback saw are metrics.csv's rows.
    let rows = drl::run_dir::read_metrics(&dir.join("run/metrics.csv")).unwrap();
    assert_eq!(rows.len(), seen.episodes.len());
    assert_eq!(outcome.episodes, rows.len() as u64);
    for (row, (step, ret)) in rows.iter().zip(&seen.episodes) {
        assert_eq!((row.global_step, row.episode_return), (*step, *ret));
    }
    assert!(seen.updates > 0);
}

/// Stops once the mean of the last five training episodes reaches a threshold.
struct StopAtMeanReturn {
    threshold: f64,
    returns: Vec<f64>,
}

impl Callback for StopAtMeanReturn {
    fn on_episode(&mut self, episode: &Episode<'_>) -> Result<Control> {
        self.returns.push(episode.episode_return);
        let tail = &self.returns[self.returns.len().saturating_sub(5)..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        Ok(if tail.len() == 5 && mean >= self.threshold {
            Control::Stop(format!("mean return {mean}"))
        } else {
            Control::Continue
        })
    }
}

#[test]
fn a_custom_callback_stops_the_run_at_a_reward_threshold_with_a_checkpoint() {
    let dir = scratch("threshold");
    // DQN's CartPole defaults learn: the mean of five passes 150 near step 3300.
    let plan = dqn_plan_with(20_000, 2, "learning_starts = 200");
    let mut run = Run::create(plan, options(&dir.join("run"))).unwrap();
    run.add_callback(StopAtMeanReturn {
        threshold: 150.0,
        returns: Vec::new(),
    });
    let outcome = run.train().unwrap();
    let Some(StopReason::Callback(why)) = &outcome.stopped else {
        panic!("not stopped by the callback: {outcome:?}");
    };
    assert!(why.starts_with("mean return"), "{why}");
    assert!(outcome.global_step < 20_000, "{outcome:?}");
    // Stopped right after the episode that crossed the threshold.
    let rows = drl::run_dir::read_metrics(&dir.join("run/metrics.csv")).unwrap();
    let last = rows.last().unwrap();
    assert_eq!(last.global_step, outcome.global_step);
    let tail: f64 = rows[rows.len() - 5..]
        .iter()
        .map(|r| r.episode_return)
        .sum();
    assert!(tail / 5.0 >= 150.0);
    // The final checkpoint is of that step.
    drop(run);
    let loaded = drl::run::load(&dir.join("run"), Checkpoint::Last).unwrap();
    assert_eq!(loaded.agent.global_step(), outcome.global_step);
}

#[test]
fn the_reward_threshold_rule_stops_at_the_first_evaluation_that_reaches_it() {
    let dir = scratch("eval-threshold");
    let mut opts = options(&dir.join("run"));
    opts.eval_every = Some(500);
    opts.eval_episodes = Some(2);
    let mut run = Run::create(dqn_plan(5000, 3), opts).unwrap();
    // A threshold every evaluation meets: the first one stops the run.
    run.add_callback(StopOnRewardThreshold { threshold: 0.0 });
    let outcome = run.train().unwrap();
    assert_eq!(outcome.global_step, 500);
    assert!(matches!(outcome.stopped, Some(StopReason::Callback(_))));
}

/// Asks the run's stop request once the run reaches a step, as another
/// thread (or Ctrl-C) would.
struct StopAt {
    step: u64,
    stop: StopRequest,
}

impl Callback for StopAt {
    fn on_step(&mut self, global_step: u64) -> Result<Control> {
        if global_step >= self.step {
            self.stop.stop();
        }
        Ok(Control::Continue)
    }
}

#[test]
fn runs_one_after_another_in_one_process_each_stop_on_a_request_with_a_checkpoint() {
    let dir = scratch("stops");
    for (name, at) in [("first", 700), ("second", 1300)] {
        let mut run = Run::create(dqn_plan(5000, 4), options(&dir.join(name))).unwrap();
        let stop = run.stop_request();
        run.add_callback(StopAt { step: at, stop });
        let outcome = run.train().unwrap();
        assert_eq!(outcome.stopped, Some(StopReason::Requested), "{name}");
        assert_eq!(
            outcome.global_step, at,
            "{name}: stopped after that vector step"
        );
        drop(run);
        let loaded = drl::run::load(&dir.join(name), Checkpoint::Last).unwrap();
        assert_eq!(loaded.agent.global_step(), at, "{name}");
    }
}

#[test]
fn two_runs_side_by_side_stop_on_one_shared_request() {
    let dir = scratch("shared");
    let stop = StopRequest::new();
    let handles: Vec<_> = ["a", "b"]
        .into_iter()
        .map(|name| {
            let dir = dir.join(name);
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut run = Run::create(dqn_plan(1_000_000, 5), options(&dir)).unwrap();
                run.set_stop_request(stop);
                run.train().unwrap()
            })
        })
        .collect();
    // Both are training; one request stops both.
    while !(dir.join("a/metrics.csv").exists() && dir.join("b/metrics.csv").exists()) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    stop.stop();
    for (handle, name) in handles.into_iter().zip(["a", "b"]) {
        let outcome = handle.join().unwrap();
        assert_eq!(outcome.stopped, Some(StopReason::Requested));
        assert!(outcome.global_step < 1_000_000);
        let loaded = drl::run::load(&dir.join(name), Checkpoint::Last).unwrap();
        assert_eq!(loaded.agent.global_step(), outcome.global_step);
    }
}

#[test]
fn a_stopped_run_resumes_to_the_numbers_of_one_that_never_stopped() {
    let dir = scratch("resume");
    let whole = Run::create(dqn_plan(3000, 6), options(&dir.join("whole")))
        .unwrap()
        .train()
        .unwrap();
    let mut run = Run::create(dqn_plan(3000, 6), options(&dir.join("parts"))).unwrap();
    let stop = run.stop_request();
    run.add_callback(StopAt { step: 1234, stop });
    run.train().unwrap();
    drop(run);
    let mut resumed = Run::resume(
        &dir.join("parts"),
        None,
        &toml::Table::new(),
        options(&dir.join("parts")),
    )
    .unwrap();
    assert!(resumed.is_resumed());
    assert_eq!(resumed.start_step(), 1234);
    let parts = resumed.train().unwrap();
    assert_eq!(parts.global_step, whole.global_step);
    let rows = |name: &str| -> Vec<(u64, f64)> {
        drl::run_dir::read_metrics(&dir.join(name).join("metrics.csv"))
            .unwrap()
            .iter()
            .map(|r| (r.global_step, r.episode_return))
            .collect()
    };
    assert_eq!(rows("whole"), rows("parts"));
    let losses = |name: &str| std::fs::read_to_string(dir.join(name).join("losses.csv")).unwrap();
    assert_eq!(losses("whole"), losses("parts"));
}

#[test]
fn a_run_resumed_before_its_first_checkpoint_writes_its_logs_again_whole() {
    let dir = scratch("no-checkpoint");
    let run_dir = dir.join("run");
    // A run killed before its first checkpoint: config.toml and a CSV
    // without its header (a torn write).
    let run = Run::create(dqn_plan(2000, 7), options(&run_dir)).unwrap();
    drop(run);
    std::fs::write(run_dir.join("metrics.csv"), "12,0.1,1,12.0").unwrap();
    let mut resumed = Run::resume(&run_dir, None, &toml::Table::new(), options(&run_dir)).unwrap();
    assert!(!resumed.is_resumed());
    assert!(
        resumed.notes()[0].contains("no checkpoint yet"),
        "{:?}",
        resumed.notes()
    );
    resumed.train().unwrap();
    let rows = drl::run_dir::read_metrics(&run_dir.join("metrics.csv")).unwrap();
    assert!(!rows.is_empty());
    assert_eq!(rows[0].episode, 1);
}

#[test]
fn a_directory_that_holds_a_run_is_refused_before_anything_is_written() {
    let dir = scratch("refused");
    Run::create(dqn_plan(500, 8), options(&dir.join("run")))
        .unwrap()
        .train()
        .unwrap();
    let before = std::fs::read(dir.join("run/metrics.csv")).unwrap();
    let e = Run::create(dqn_plan(500, 8), options(&dir.join("run")))
        .err()
        .expect("refused");
    assert!(
        e.is_usage() && e.to_string().contains("already holds a run"),
        "{e}"
    );
    assert_eq!(std::fs::read(dir.join("run/metrics.csv")).unwrap(), before);
    let mut zero = options(&dir.join("other"));
    zero.checkpoint_every = Some(0);
    let e = Run::create(dqn_plan(500, 8), zero).err().expect("refused");
    assert!(e.to_string().contains("--checkpoint-every"), "{e}");
    assert!(!dir.join("other").exists());
}

/// A stop request reaches inside a long update: DQN with 100,000 gradient
/// steps a round stops within seconds of the request, abandons the update
/// it was in, and keeps its last checkpoint (of a whole update).
#[test]
fn a_stop_inside_a_long_update_abandons_it_and_keeps_the_last_checkpoint() {
    let dir = scratch("inside-update");
    let plan = dqn_plan_with(
        5000,
        9,
        "learning_starts = 200\ntrain_freq = 100\ngradient_steps = 100000\nbuffer_size = 5000",
    );
    let mut opts = options(&dir.join("run"));
    opts.checkpoint_every = Some(100);
    let mut run = Run::create(plan, opts).unwrap();
    let stop = run.stop_request();
    let asker = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_secs(1));
        stop.stop();
    });
    let started = std::time::Instant::now();
    let outcome = run.train().unwrap();
    asker.join().unwrap();
    assert!(started.elapsed() < std::time::Duration::from_secs(20));
    assert_eq!(outcome.stopped, Some(StopReason::Requested));
    drop(run);
    // Rounds are due every 100 steps from step 300 (each about a minute of
    // gradient steps here); the checkpoint kept is the one before the round
    // that was abandoned.
    let loaded = drl::run::load(&dir.join("run"), Checkpoint::Last).unwrap();
    assert_eq!(loaded.agent.global_step() + 100, outcome.global_step);
}
