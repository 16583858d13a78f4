//! PETS and its parts as specifications: CEM finds a quadratic's optimum;
//! the planner alone, given Pendulum's true dynamics, swings it up; PETS
//! learns Pendulum from a few hundred steps; the same seed gives the same
//! run.

use drl_envs::classic::Pendulum;
use drl_envs::task::{task_rules, TaskRules};
use drl_envs::{Action, Env, StateDtype};
use drl_nn::init::Rng;
use drl_rl::model_based::planner::{
    cem_maximize, CemScratch, ImaginedStep, Planner, PlannerKind, PlannerSettings, PlanningModel,
};
use drl_rl::model_based::{Pets, PetsConfig};
use drl_rl::{evaluate, Agent, EnvSource, Silent};

fn settings(kind: PlannerKind, population: usize, horizon: usize, dim: usize) -> PlannerSettings {
    PlannerSettings {
        kind,
        horizon,
        population,
        iterations: 5,
        elite_fraction: 0.1,
        momentum: 0.1,
        particles: 1,
        action_dim: dim,
    }
}

/// CEM's final mean on −|x − optimum|², from the mean `start`, after
/// `iterations` rounds of `population` candidates.
fn cem_on_quadratic(
    optimum: &[f64],
    start: f64,
    population: usize,
    iterations: usize,
    seed: u64,
) -> Vec<f64> {
    let mut s = settings(PlannerKind::Cem, population, 1, optimum.len());
    s.iterations = iterations;
    let mut mean = vec![start; optimum.len()];
    let mut rng = drl_nn::init::rng(seed);
    cem_maximize(
        &s,
        &mut mean,
        &mut CemScratch::default(),
        &mut rng,
        |xs, scores, _| {
            for (x, score) in xs.chunks_exact(optimum.len()).zip(scores.iter_mut()) {
                *score = -x
                    .iter()
                    .zip(optimum)
                    .map(|(&x, c)| (f64::from(x) - c).powi(2))
                    .sum::<f64>();
            }
            Ok(())
        },
    )
    .unwrap();
    mean
}

#[test]
fn cem_finds_the_maximum_of_a_concave_quadratic() {
    let optimum = [0.3, -0.7, 0.55, 0.0, -0.2, 0.9];
    let mean = cem_on_quadratic(&optimum, 0.0, 200, 30, 3);
    for (m, c) in mean.iter().zip(&optimum) {
        assert!(
            (m - c).abs() < 0.01,
            "CEM ended at {mean:?}, optimum {optimum:?}"
        );
    }
}

/// A warm start at a bound does not trap the search: from a mean of +1 in
/// every component CEM moves at least half way to an optimum elsewhere. (With
/// σ shrunk to fit between μ and the bound, as PETS samples, it would not
/// move at all.)
#[test]
fn cem_leaves_a_warm_start_that_sits_on_a_bound() {
    let optimum = [-0.8, -0.6, 0.9];
    let mean = cem_on_quadratic(&optimum, 1.0, 100, 10, 5);
    for (m, c) in mean.iter().zip(&optimum) {
        assert!(
            (m - c).abs() < (1.0 - c) / 2.0,
            "CEM ended at {mean:?}, optimum {optimum:?}"
        );
    }
}

/// Pendulum's own step as the planner's model: each row's state (θ, θ̇) is
/// read off its observation and stepped by the env.
struct TruePendulum {
    env: Pendulum,
    rules: TaskRules,
}

impl PlanningModel for TruePendulum {
    fn obs_dim(&self) -> usize {
        3
    }
    fn begin(&mut self, _rows: usize, _particles: usize, _rng: &mut Rng) {}
    fn step(&mut self, step: ImaginedStep<'_>, _rng: &mut Rng) -> drl_rl::Result<()> {
        let ImaginedStep {
            obs,
            actions,
            next_obs,
            rewards,
            terminal,
        } = step;
        for r in 0..rewards.len() {
            let s = &obs[r * 3..(r + 1) * 3];
            let theta = f64::from(s[1]).atan2(f64::from(s[0]));
            self.env
                .set_state(&[theta, f64::from(s[2])], StateDtype::F64)?;
            let torque = [2.0 * actions[r]];
            let next = &mut next_obs[r * 3..(r + 1) * 3];
            self.env.step(Action::Continuous(&torque), next)?;
            rewards[r] = (self.rules.reward)(s, &torque, next);
            terminal[r] = false;
        }
        Ok(())
    }
}

#[test]
fn random_shooting_on_the_true_dynamics_swings_the_pendulum_up() {
    let mut model = TruePendulum {
        env: Pendulum::new(),
        rules: task_rules("Pendulum-v1").unwrap(),
    };
    let mut planner = Planner::new(settings(PlannerKind::Random, 300, 20, 1));
    let mut env = drl_envs::make("Pendulum-v1").unwrap();
    let mut rng = drl_nn::init::rng(0);
    let mut obs = [0.0f32; 3];
    let mut returns = Vec::new();
    for seed in 0..2 {
        env.reset(Some(seed), &mut obs).unwrap();
        planner.reset();
        let mut total = 0.0;
        loop {
            let mut unit = [0.0f32];
            planner.act(&mut model, &obs, &mut rng, &mut unit).unwrap();
            let step = env
                .step(Action::Continuous(&[2.0 * unit[0]]), &mut obs)
                .unwrap();
            total += step.reward;
            if step.done() {
                break;
            }
        }
        returns.push(total);
    }
    // A random policy scores about −1200; swinging up and balancing, −100
    // to −350 by the start.
    assert!(
        returns.iter().all(|&r| r > -400.0),
        "returns with the true model: {returns:?}"
    );
}

/// A smaller search than the defaults, for CI.
fn small_config() -> PetsConfig {
    PetsConfig {
        population: 60,
        horizon: 15,
        particles: 5,
        model_epochs: 15,
        ..PetsConfig::default()
    }
}

#[test]
fn pets_learns_pendulum_from_a_few_hundred_steps() {
    let env = EnvSource::registered("Pendulum-v1").unwrap();
    let mut agent = Pets::new(small_config(), env, 1).unwrap();
    agent.train(1_000, &mut Silent).unwrap();
    let returns = evaluate(&mut agent, 3, 0).unwrap();
    let mean = returns.iter().map(|r| r.0).sum::<f64>() / returns.len() as f64;
    eprintln!("greedy returns after 1000 steps: {returns:?}");
    assert!(
        mean > -500.0,
        "mean greedy return {mean} (random: about −1200)"
    );
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let run = || {
        let env = EnvSource::registered("Pendulum-v1").unwrap();
        let config = PetsConfig {
            population: 20,
            learning_starts: 100,
            train_freq: 100,
            model_epochs: 3,
            ..small_config()
        };
        let mut agent = Pets::new(config, env, 7).unwrap();
        agent.train(300, &mut Silent).unwrap();
        let learner = agent.learner();
        let weights: Vec<f32> = learner
            .ensemble()
            .store()
            .iter()
            .flat_map(|p| p.value().data().to_vec())
            .collect();
        (evaluate(&mut agent, 1, 0).unwrap(), weights)
    };
    assert_eq!(run(), run());
}
