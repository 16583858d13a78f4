//! `drl bench`: median-of-repeats timings of network steps and env steps,
//! and seeded learning runs summarised as a markdown table row.
//!
//! The network cases are those of `benches/nn.rs` (and of PyTorch's
//! `bench_torch.py`, for comparison in docs/benchmarks.md).

use super::{BenchCaseArgs, CliError, LearningArgs};
use crate::bench_cases::{self, mlp, DdqnUpdate, GreedyAct, TrainStep};
use crate::envs::{Action, VecAction, VecEnv};
use crate::nn::{init, Activation, Cnn, ParamStore};
use crate::run::{Plan, Request};
use crate::stats::{self, Summary};
use serde::Serialize;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Each repeat runs for about this long.
const REPEAT_TIME: Duration = Duration::from_millis(20);
/// Repeats of a fast case (the median is reported).
const REPEATS: usize = 11;
/// Repeats of a case slower than [`SLOW`] per call.
const SLOW_REPEATS: usize = 3;
/// What counts as a slow case.
const SLOW: Duration = Duration::from_millis(100);

/// One timed case.
#[derive(Debug, Serialize)]
struct Measurement {
    case: String,
    median_ns: f64,
    /// What one `median_ns` is the time of (`call`, `env step`, …).
    per: &'static str,
    iters: u64,
}

/// Times `f`, which performs `per_call` units of work (each a `per`) per
/// call: warm-up, calibration to [`REPEAT_TIME`] per repeat, then the
/// median per unit.
fn measure(case: &str, per_call: u64, per: &'static str, mut f: impl FnMut()) -> Measurement {
    let start = Instant::now();
    f();
    let first = start.elapsed().max(Duration::from_nanos(1));
    f();
    let once = start
        .elapsed()
        .saturating_sub(first)
        .max(Duration::from_nanos(1));
    let calls = (REPEAT_TIME.as_nanos() / once.as_nanos()).clamp(1, 1_000_000) as u64;
    let repeats = if once > SLOW { SLOW_REPEATS } else { REPEATS };
    let mut per_unit: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                f();
            }
            t.elapsed().as_nanos() as f64 / (calls * per_call) as f64
        })
        .collect();
    per_unit.sort_by(f64::total_cmp);
    Measurement {
        case: case.to_string(),
        median_ns: per_unit[per_unit.len() / 2],
        per,
        iters: calls * per_call * repeats as u64,
    }
}

fn nn_err(e: crate::nn::Error) -> CliError {
    CliError::failed(format!("bench: {e}"))
}

/// Runs `step` once to surface errors, then times it.
fn timed(
    case: &str,
    mut step: impl FnMut() -> crate::nn::Result<()>,
) -> Result<Measurement, CliError> {
    step().map_err(nn_err)?;
    let mut failed = None;
    let m = measure(case, 1, "call", || {
        if let Err(e) = step() {
            failed.get_or_insert(e);
        }
    });
    match failed {
        Some(e) => Err(nn_err(e)),
        None => Ok(m),
    }
}

type Case = (&'static str, fn() -> Result<Measurement, CliError>);

/// A bench input, with setup errors reported like the cases' own.
fn filled(dims: &[usize], seed: u64) -> Result<crate::autograd::Tensor<f32>, CliError> {
    bench_cases::filled(dims, seed).map_err(nn_err)
}

const OPS: [Case; 6] = [
    ("mlp_small_act", || {
        let mut act = GreedyAct::new(mlp(&[4, 64, 64, 2], Activation::Tanh), filled(&[1, 4], 1)?)
            .map_err(nn_err)?;
        timed("mlp_small_act", || {
            black_box(act.run()?);
            Ok(())
        })
    }),
    ("mlp_small_train", || {
        let mut step = TrainStep::new(
            mlp(&[4, 64, 64, 2], Activation::Tanh),
            filled(&[64, 4], 2)?,
            filled(&[64, 2], 3)?,
        )
        .map_err(nn_err)?;
        timed("mlp_small_train", || step.run())
    }),
    ("mlp_large_train", || {
        let mut step = TrainStep::new(
            mlp(&[8, 256, 256, 4], Activation::Relu),
            filled(&[256, 8], 4)?,
            filled(&[256, 4], 5)?,
        )
        .map_err(nn_err)?;
        timed("mlp_large_train", || step.run())
    }),
    ("dqn_update", || {
        let mut update = DdqnUpdate::new(64).map_err(nn_err)?;
        timed("dqn_update", || update.run())
    }),
    ("minatar_cnn_train", || {
        let build = |s: &mut ParamStore<f32>| {
            Cnn::minatar([4, 10, 10])
                .head(6)
                .build(s, "", &mut init::rng(0))
        };
        let mut step = TrainStep::new(build, filled(&[32, 4, 10, 10], 10)?, filled(&[32, 6], 11)?)
            .map_err(nn_err)?;
        timed("minatar_cnn_train", || step.run())
    }),
    ("nature_cnn_train", || {
        let build = |s: &mut ParamStore<f32>| {
            Cnn::nature([4, 84, 84])
                .head(6)
                .build(s, "", &mut init::rng(0))
        };
        let mut step = TrainStep::new(build, filled(&[32, 4, 84, 84], 13)?, filled(&[32, 6], 14)?)
            .map_err(nn_err)?;
        timed("nature_cnn_train", || step.run())
    }),
];

/// One env stepped with a fixed cycle of actions, reset when an episode ends.
fn single_env(case: &str, id: &str) -> Result<Measurement, CliError> {
    let mut env = crate::envs::make(id).map_err(CliError::from_env)?;
    let mut obs = vec![0.0f32; env.obs_dim()];
    env.reset(Some(0), &mut obs).map_err(CliError::from_env)?;
    let (discrete, width) = match env.action_space() {
        crate::envs::Space::Discrete { n } => (Some(*n), 0),
        space => (None, space.flat_dim()),
    };
    let continuous = vec![0.5f32; width];
    let mut t = 0usize;
    let mut failed = None;
    let m = measure(case, 1, "env step", || {
        t += 1;
        let action = match discrete {
            Some(n) => Action::Discrete((t / 3) % n),
            None => Action::Continuous(&continuous),
        };
        match env.step(action, &mut obs) {
            Ok(step) if step.done() => {
                if let Err(e) = env.reset(None, &mut obs) {
                    failed.get_or_insert(e);
                }
            }
            Ok(_) => {}
            Err(e) => {
                failed.get_or_insert(e);
            }
        }
        black_box(&obs);
    });
    match failed {
        Some(e) => Err(CliError::from_env(e)),
        None => Ok(m),
    }
}

/// A multi-agent env stepped with a fixed cycle of every agent's discrete
/// actions (one measured iteration: one step of all agents), reset when the
/// episode is over.
fn parallel_env(case: &str, id: &str) -> Result<Measurement, CliError> {
    let mut env = crate::envs::make_parallel(id).map_err(CliError::from_env)?;
    let n = env.num_agents();
    let mut obs = vec![0.0f32; env.total_obs_dim()];
    let mut out = crate::envs::AgentSteps::new(n);
    env.reset(Some(0), &mut obs).map_err(CliError::from_env)?;
    let choices = match env.action_space(0) {
        crate::envs::Space::Discrete { n } => *n,
        space => {
            return Err(CliError::usage(format!(
                "{case}: needs discrete actions, {id} has {}",
                space.describe()
            )))
        }
    };
    let mut actions: Vec<Option<Action<'static>>> = vec![None; n];
    let mut t = 0usize;
    let mut failed = None;
    let m = measure(case, 1, "joint step (all agents)", || {
        t += 1;
        for (i, a) in actions.iter_mut().enumerate() {
            *a = Some(Action::Discrete(((t + i) / 3) % choices));
        }
        let result = env.step(&actions, &mut obs, &mut out).and_then(|()| {
            if env.is_over() {
                env.reset(None, &mut obs)
            } else {
                Ok(())
            }
        });
        if let Err(e) = result {
            failed.get_or_insert(e);
        }
        black_box(&obs);
    });
    match failed {
        Some(e) => Err(CliError::from_env(e)),
        None => Ok(m),
    }
}

/// A `VecEnv` of 16 copies stepped with a fixed cycle of discrete actions.
fn vec16_env(case: &str, id: &str) -> Result<Measurement, CliError> {
    let n = 16;
    let mut vec = VecEnv::make(id, n).map_err(CliError::from_env)?;
    vec.reset(Some(0)).map_err(CliError::from_env)?;
    let choices = match vec.single_action_space() {
        crate::envs::Space::Discrete { n } => *n,
        space => {
            return Err(CliError::usage(format!(
                "{case}: needs a discrete env, {id} has {}",
                space.describe()
            )))
        }
    };
    let mut actions = vec![0usize; n];
    let mut t = 0usize;
    let mut failed = None;
    let m = measure(case, n as u64, "env step (of a 16-env batch)", || {
        t += 1;
        for (i, a) in actions.iter_mut().enumerate() {
            *a = ((t + i) / 3) % choices;
        }
        if let Err(e) = vec.step(VecAction::Discrete(&actions)) {
            failed.get_or_insert(e);
        }
        black_box(vec.observations());
    });
    match failed {
        Some(e) => Err(CliError::from_env(e)),
        None => Ok(m),
    }
}

const ENVS: [Case; 12] = [
    ("mpe_simple_spread_step", || {
        parallel_env("mpe_simple_spread_step", "MPE/simple_spread-v3")
    }),
    ("mpe_simple_tag_step", || {
        parallel_env("mpe_simple_tag_step", "MPE/simple_tag-v3")
    }),
    ("cartpole_step", || {
        single_env("cartpole_step", "CartPole-v1")
    }),
    ("cartpole_vec16_step", || {
        vec16_env("cartpole_vec16_step", "CartPole-v1")
    }),
    ("pendulum_step", || {
        single_env("pendulum_step", "Pendulum-v1")
    }),
    ("mountaincar_step", || {
        single_env("mountaincar_step", "MountainCar-v0")
    }),
    ("mountaincar_continuous_step", || {
        single_env("mountaincar_continuous_step", "MountainCarContinuous-v0")
    }),
    ("acrobot_step", || single_env("acrobot_step", "Acrobot-v1")),
    ("gridworld_step", || {
        single_env("gridworld_step", "GridWorld-5x5")
    }),
    ("lunarlander_step", || {
        single_env("lunarlander_step", "LunarLander-v3")
    }),
    ("minatar_breakout_step", || {
        single_env("minatar_breakout_step", "MinAtar/Breakout-v1")
    }),
    ("minatar_breakout_vec16_step", || {
        vec16_env("minatar_breakout_vec16_step", "MinAtar/Breakout-v1")
    }),
];

fn human_ns(ns: f64) -> String {
    if ns >= 1e9 {
        format!("{:.3} s", ns / 1e9)
    } else if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.3} µs", ns / 1e3)
    } else {
        format!("{ns:.1} ns")
    }
}

fn run_cases(cases: &[Case], args: &BenchCaseArgs) -> Result<(), CliError> {
    let chosen: Vec<&Case> = cases
        .iter()
        .filter(|(name, _)| args.filter.as_deref().is_none_or(|f| name.contains(f)))
        .collect();
    if chosen.is_empty() {
        return Err(CliError::usage(format!(
            "no case matches --filter {}; the cases: {}",
            args.filter.as_deref().unwrap_or(""),
            cases.iter().map(|c| c.0).collect::<Vec<_>>().join(", ")
        )));
    }
    if !args.json {
        outln!(
            "{:<30} {:>14}  {:<30} {:>12}",
            "case",
            "median",
            "per",
            "iters"
        );
    }
    for (_, case) in chosen {
        let m = case()?;
        if args.json {
            let line = serde_json::to_string(&m)
                .map_err(|e| CliError::failed(format!("cannot write JSON: {e}")))?;
            outln!("{line}");
        } else {
            outln!(
                "{:<30} {:>14}  {:<30} {:>12}",
                m.case,
                human_ns(m.median_ns),
                m.per,
                m.iters
            );
        }
    }
    Ok(())
}

/// `drl bench ops`, on a thread of the compute pool as `drl train` trains.
pub fn ops(args: BenchCaseArgs) -> Result<(), CliError> {
    rayon::scope(|_| run_cases(&OPS, &args))
}

/// `drl bench envs`.
pub fn envs(args: BenchCaseArgs) -> Result<(), CliError> {
    run_cases(&ENVS, &args)
}

/// One run of `drl bench learning`: the plan's agent for `seed`, trained
/// over the run's length (the run-length rule of [`Plan::build`]).
fn train_seed(
    plan: &Plan,
    seed: u64,
    reporter: &mut dyn drl_rl::Reporter,
) -> Result<Box<dyn drl_rl::Agent>, CliError> {
    let built = plan.build(seed)?;
    let mut agent = built.agent;
    agent
        .train(built.steps, reporter)
        .map_err(|e| CliError::failed(format!("seed {seed}: {e}")))?;
    Ok(agent)
}

/// `drl bench learning`: K seeded runs resolved exactly as `drl train`
/// resolves one (preset, config file, `--set`, the run-length rule).
pub fn learning(args: LearningArgs) -> Result<(), CliError> {
    if args.seeds == 0 || args.steps == Some(0) || args.eval_episodes == 0 {
        return Err(CliError::usage(
            "--seeds, --steps and --eval-episodes must be at least 1",
        ));
    }
    let (plan, _) = Plan::fresh(&Request {
        algo: args.algo.as_deref(),
        env: args.env.as_deref(),
        seed: None,
        steps: args.steps,
        config: args.config.as_deref(),
        overrides: drl_rl::config::overrides_table(&args.set),
    })?;
    // Build an agent first, so a bad setting fails before any training.
    let steps = plan.build(1)?.steps;
    let (mut returns, mut walls) = (Vec::new(), Vec::new());
    for seed in 1..=args.seeds {
        let start = Instant::now();
        let mut agent = train_seed(&plan, seed, &mut drl_rl::Silent)?;
        let wall = start.elapsed().as_secs_f64();
        let results = drl_rl::evaluate(
            agent.as_mut(),
            args.eval_episodes,
            super::eval::DEFAULT_SEED,
        )
        .map_err(|e| CliError::failed(format!("seed {seed}: evaluation failed: {e}")))?;
        let mean = stats::mean(&results.iter().map(|r| r.0).collect::<Vec<_>>());
        eprintln!(
            "seed {seed}: final return {mean:.2} over {} episodes, trained {} steps in {wall:.1} s",
            args.eval_episodes,
            agent.global_step()
        );
        returns.push(mean);
        walls.push(wall);
    }
    let env = &plan.env;
    let (r, w) = (Summary::of(&returns), Summary::of(&walls));
    outln!(
        "| algorithm | env | steps | seeds | final return (mean ± std) | wall time per run (s) |"
    );
    outln!("| --- | --- | ---: | ---: | ---: | ---: |");
    outln!(
        "| {} | {env} | {steps} | {} | {:.1} ± {:.1} | {:.1} ± {:.1} |",
        plan.spec.name,
        args.seeds,
        r.mean,
        r.std,
        w.mean,
        w.std
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records the last value of one update metric.
    struct Last(&'static str, Option<(u64, f64)>);

    impl drl_rl::Reporter for Last {
        fn update(&mut self, step: u64, metrics: &[(&str, f64)]) {
            if let Some((_, v)) = metrics.iter().find(|(n, _)| *n == self.0) {
                self.1 = Some((step, *v));
            }
        }
    }

    /// `drl bench learning --steps N` spans the schedules over N: DQN's ε
    /// ends at its final value, PPO's annealed rate at 1/iterations.
    #[test]
    fn bench_learning_runs_span_their_schedules_over_the_steps() {
        let set = vec![
            ("learning_starts".to_string(), "100".to_string()),
            ("train_freq".to_string(), "50".to_string()),
            ("gradient_steps".to_string(), "1".to_string()),
        ];
        let (plan, _) = Plan::fresh(&Request {
            algo: Some("dqn"),
            steps: Some(3000),
            overrides: drl_rl::config::overrides_table(&set),
            ..Request::default()
        })
        .unwrap();
        let mut epsilon = Last("epsilon", None);
        train_seed(&plan, 1, &mut epsilon).unwrap();
        let (step, value) = epsilon.1.unwrap();
        assert_eq!(step, 3000);
        assert!((value - 0.04).abs() < 1e-12, "{value}");

        let (plan, _) = Plan::fresh(&Request {
            algo: Some("ppo"),
            steps: Some(2048),
            ..Request::default()
        })
        .unwrap();
        let mut lr = Last("learning_rate", None);
        train_seed(&plan, 1, &mut lr).unwrap();
        let (step, value) = lr.1.unwrap();
        assert_eq!(step, 2048);
        assert!((value - 1e-3 / 8.0).abs() < 1e-12, "{value}");
    }
}
