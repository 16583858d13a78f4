//! VecEnv: seeding as Gymnasium's vector envs, same-step auto-reset with the
//! final observation and episode statistics kept, and results independent of
//! the thread count.

use drl_envs::classic::{Acrobot, CartPole, Pendulum};
use drl_envs::rng::Pcg64;
use drl_envs::vec_env::Parallelism;
use drl_envs::{make, Action, Env, VecAction, VecEnv};

#[test]
fn reset_seeds_copy_i_with_seed_plus_i() {
    let mut envs = VecEnv::make("Acrobot-v1", 4).unwrap();
    envs.reset(Some(100)).unwrap();
    for i in 0..4 {
        let mut single = make("Acrobot-v1").unwrap();
        let mut obs = [0.0f32; 6];
        single.reset(Some(100 + i as u64), &mut obs).unwrap();
        assert_eq!(envs.observation(i), obs);
    }
}

#[test]
fn same_step_auto_reset_keeps_the_final_observation_and_episode_stats() {
    // Always pushing left ends a CartPole episode within a few dozen steps.
    let mut envs = VecEnv::make("CartPole-v1", 2).unwrap();
    envs.reset(Some(7)).unwrap();
    let mut single = make("CartPole-v1").unwrap();
    let mut obs = [0.0f32; 4];
    single.reset(Some(7), &mut obs).unwrap();
    let mut length = 0;
    loop {
        envs.step(VecAction::Discrete(&[0, 0])).unwrap();
        let step = single.step(Action::Discrete(0), &mut obs).unwrap();
        length += 1;
        assert_eq!(envs.rewards()[0], step.reward);
        assert_eq!(envs.terminated()[0], step.terminated);
        if step.done() {
            break;
        }
        assert_eq!(envs.observation(0), obs);
        assert_eq!(envs.final_observation(0), None);
        assert_eq!(envs.finished_episode(0), None);
    }
    assert_eq!(envs.final_observation(0), Some(&obs[..]));
    let stats = envs.finished_episode(0).unwrap();
    assert_eq!(stats.length, length);
    assert_eq!(stats.episode_return, length as f64);
    // The row already holds the next episode's start, drawn from the same
    // generator as an unseeded reset of the single env.
    single.reset(None, &mut obs).unwrap();
    assert_eq!(envs.observation(0), obs);
    envs.step(VecAction::Discrete(&[0, 0])).unwrap();
    assert_eq!(envs.finished_episode(0), None);
}

/// Steps `envs` with pseudo-random actions and returns everything it reported.
fn rollout<E: Env>(envs: &mut VecEnv<E>, steps: usize, continuous: bool) -> Vec<u64> {
    let n = envs.num_envs();
    let mut action_rng = Pcg64::seed(99);
    let mut trace = Vec::new();
    envs.reset(Some(5)).unwrap();
    for _ in 0..steps {
        if continuous {
            let actions: Vec<f32> = (0..n)
                .map(|_| action_rng.uniform(-3.0, 3.0) as f32)
                .collect();
            envs.step(VecAction::Continuous(&actions)).unwrap();
        } else {
            let actions: Vec<usize> = (0..n).map(|_| action_rng.below(2) as usize).collect();
            envs.step(VecAction::Discrete(&actions)).unwrap();
        }
        trace.extend(envs.observations().iter().map(|o| u64::from(o.to_bits())));
        trace.extend(envs.rewards().iter().map(|r| r.to_bits()));
        trace.extend(envs.terminated().iter().map(|&t| u64::from(t)));
        trace.extend(envs.truncated().iter().map(|&t| u64::from(t)));
        for i in 0..n {
            if let Some(stats) = envs.finished_episode(i) {
                trace.push(stats.length as u64);
                trace.push(stats.episode_return.to_bits());
            }
        }
    }
    trace
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let cartpole = |threads| {
        in_pool(threads, || {
            let envs = (0..7)
                .map(|_| drl_envs::wrappers::TimeLimit::new(CartPole::new(), 500))
                .collect();
            let mut envs = VecEnv::new(envs)
                .unwrap()
                .with_parallelism(Parallelism::Parallel);
            rollout(&mut envs, 600, false)
        })
    };
    assert_eq!(cartpole(1), cartpole(2));
    let pendulum = |threads| {
        in_pool(threads, || {
            let mut envs = VecEnv::make("Pendulum-v1", 5)
                .unwrap()
                .with_parallelism(Parallelism::Parallel);
            rollout(&mut envs, 450, true)
        })
    };
    assert_eq!(pendulum(1), pendulum(2));
}

#[test]
fn parallel_and_sequential_stepping_agree() {
    let run = |parallelism| {
        let envs = (0..6)
            .map(|_| drl_envs::wrappers::TimeLimit::new(Pendulum::new(), 200))
            .collect();
        let mut envs = VecEnv::new(envs).unwrap().with_parallelism(parallelism);
        rollout(&mut envs, 500, true)
    };
    assert_eq!(
        run(Parallelism::Sequential),
        in_pool(2, || run(Parallelism::Parallel))
    );
}

#[test]
fn the_same_seed_gives_the_same_trajectory() {
    let run = || {
        let mut envs = VecEnv::make("CartPole-v1", 3).unwrap();
        rollout(&mut envs, 300, false)
    };
    assert_eq!(run(), run());
}

#[test]
fn auto_parallelism_keeps_cheap_classic_control_batches_sequential() {
    let mut envs = VecEnv::new((0..16).map(|_| CartPole::new()).collect()).unwrap();
    envs.reset(Some(0)).unwrap();
    for _ in 0..8 {
        envs.step(VecAction::Discrete(&[1; 16])).unwrap();
    }
    assert_eq!(envs.auto_decision(), Some(false));
}

#[test]
fn copies_with_different_spaces_are_rejected() {
    let envs: Vec<Box<dyn Env>> = vec![Box::new(CartPole::new()), Box::new(Acrobot::new())];
    assert!(matches!(
        VecEnv::new(envs),
        Err(drl_envs::EnvError::MismatchedSpaces { index: 1 })
    ));
}

#[test]
fn auto_parallelism_decides_on_costly_batches_without_changing_results() {
    let run = |parallelism| {
        let mut envs = VecEnv::make("Acrobot-v1", 300)
            .unwrap()
            .with_parallelism(parallelism);
        let trace = rollout(&mut envs, 40, false);
        (trace, envs.auto_decision())
    };
    let (sequential, _) = run(Parallelism::Sequential);
    let (auto, decision) = in_pool(2, || run(Parallelism::Auto));
    assert_eq!(sequential, auto);
    assert!(decision.is_some(), "Auto decides within 16 batch steps");
}
