//! Every algorithm trains on an env defined here, outside the registry,
//! through the public API: built from an `EnvSource` of the user's own,
//! and by name once the env is registered at run time. Each learns to beat
//! the random policy within a short budget.

use drl_envs::{Action, Env, EnvError, Space, Step};
use drl_rl::config::{overrides_table, Layer};
use drl_rl::{evaluate, Agent, EnvSource, RlError, Silent};

/// A corridor of `CELLS` cells: start at the left end, +1 for reaching the
/// right end (terminal), −0.01 per step, cut after 50 steps. The discrete
/// form moves one cell left or right and observes the cell one-hot (so the
/// tabular agents take it too); the continuous form moves by 0.2·a for
/// a ∈ [−1, 1] along [0, 1] and observes the position.
struct Corridor {
    continuous: bool,
    position: f64,
    t: usize,
    started: bool,
    obs_space: Space,
    action_space: Space,
}

const CELLS: usize = 10;
const LIMIT: usize = 50;

impl Corridor {
    fn discrete() -> Corridor {
        Corridor {
            continuous: false,
            position: 0.0,
            t: 0,
            started: false,
            obs_space: Space::bounded(vec![0.0; CELLS], vec![1.0; CELLS]),
            action_space: Space::Discrete { n: 2 },
        }
    }

    fn continuous() -> Corridor {
        Corridor {
            continuous: true,
            obs_space: Space::bounded(vec![0.0], vec![1.0]),
            action_space: Space::bounded(vec![-1.0], vec![1.0]),
            ..Corridor::discrete()
        }
    }
}

impl Env for Corridor {
    fn observation_space(&self) -> &Space {
        &self.obs_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        (self.position, self.t, self.started) = (0.0, 0, true);
        self.observe(obs)
    }
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        if !self.started {
            return Err(EnvError::StepBeforeReset);
        }
        let last = (CELLS - 1) as f64;
        self.position = match (self.continuous, action) {
            (false, Action::Discrete(a)) if a < 2 => {
                (self.position + if a == 1 { 1.0 } else { -1.0 }).clamp(0.0, last)
            }
            (true, Action::Continuous(&[a])) if a.is_finite() => {
                (self.position + 0.2 * f64::from(a.clamp(-1.0, 1.0))).clamp(0.0, 1.0)
            }
            _ => return Err(EnvError::InvalidConfig(format!("bad action {action:?}"))),
        };
        self.t += 1;
        let goal = if self.continuous { 1.0 } else { last };
        let terminated = self.position >= goal;
        self.observe(obs)?;
        Ok(Step {
            reward: if terminated { 1.0 } else { -0.01 },
            terminated,
            truncated: !terminated && self.t >= LIMIT,
        })
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        if self.continuous {
            obs[0] = self.position as f32;
        } else {
            obs.fill(0.0);
            obs[self.position as usize] = 1.0;
        }
        Ok(())
    }
}

/// Short budgets that suit the corridor.
fn settings(algo: &str) -> (u64, &'static [(&'static str, &'static str)]) {
    match algo {
        "q-learning" | "sarsa" | "expected-sarsa" => (3_000, &[("gamma", "0.99")]),
        "dqn" => (
            10_000,
            &[
                ("learning_starts", "500"),
                ("train_freq", "4"),
                ("gradient_steps", "1"),
                ("target_update_interval", "100"),
                ("net_arch", "[32]"),
                ("learning_rate", "1e-3"),
                ("batch_size", "32"),
                ("exploration_fraction", "0.5"),
            ],
        ),
        // A fixed small α: tuned toward the target entropy −1, the entropy
        // bonus outweighs this corridor's −0.01 steps and the policy
        // wanders at the wall.
        "sac" => (
            2_000,
            &[
                ("learning_starts", "300"),
                ("net_arch", "[32, 32]"),
                ("autotune", "false"),
                ("alpha", "0.01"),
            ],
        ),
        "ddpg" | "td3" => (
            2_000,
            &[("learning_starts", "300"), ("net_arch", "[32, 32]")],
        ),
        "ppo" => (8_000, &[("num_envs", "4"), ("num_steps", "64")]),
        // Random exploration rarely walks the corridor's ten cells, so the
        // warm-up is long; the reward (unknown for a user's env) is learned.
        "pets" => (
            1_500,
            &[
                ("learning_starts", "1000"),
                ("train_freq", "250"),
                ("horizon", "12"),
                ("population", "100"),
                ("particles", "5"),
            ],
        ),
        // Goals are the corridor's cells; the meta-controller's ε anneals
        // within the short run.
        "h-dqn" | "hierarchical-q" => (
            20_000,
            &[
                ("learning_starts", "300"),
                ("meta_exploration_steps", "4000"),
            ],
        ),
        _ => (8_000, &[]),
    }
}

/// The mean return of uniformly random actions over 200 episodes.
fn random_mean(mut env: Corridor) -> f64 {
    let mut rng = drl_nn::init::rng(0);
    let mut obs = vec![0.0; env.obs_dim()];
    let mut total = 0.0;
    for _ in 0..200 {
        env.reset(None, &mut obs).unwrap();
        loop {
            let u = drl_nn::init::uniform01(&mut rng);
            let a = [(2.0 * u - 1.0) as f32];
            let action = if env.continuous {
                Action::Continuous(&a)
            } else {
                Action::Discrete(usize::from(u < 0.5))
            };
            let step = env.step(action, &mut obs).unwrap();
            total += step.reward;
            if step.done() {
                break;
            }
        }
    }
    total / 200.0
}

/// The mean greedy return over 5 episodes.
fn greedy_mean(agent: &mut dyn Agent) -> f64 {
    let results = evaluate(agent, 5, 0).unwrap();
    results.iter().map(|r| r.0).sum::<f64>() / results.len() as f64
}

#[test]
fn every_algorithm_trains_on_a_user_env() {
    // The multi-agent ones train on a user's multi-agent env in multi_agent.rs.
    // SMDP-Q and intra-option Q plan their hallway options on FourRooms' map
    // and refuse other envs (rl/tests/options.rs).
    let only = std::env::var("DRL_ONLY_ALGO").ok();
    for spec in drl_rl::algos()
        .iter()
        .filter(|s| !s.multi_agent() && !s.action_spaces.contains("FourRooms"))
        .filter(|s| only.as_deref().is_none_or(|o| o == s.name))
    {
        let (steps, set) = settings(spec.name);
        let pairs: Vec<(String, String)> = set
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let table = overrides_table(&pairs);
        let config = spec
            .resolve(
                None,
                &[Layer {
                    source: "the test",
                    table: &table,
                }],
            )
            .unwrap();
        let discrete = EnvSource::new("Corridor", Corridor::discrete);
        let mut agent = match spec.build(&config, discrete, 1) {
            Err(RlError::UnsupportedSpace { .. }) => spec
                .build(&config, EnvSource::new("Corridor", Corridor::continuous), 1)
                .unwrap_or_else(|e| panic!("{}: fits neither corridor: {e}", spec.name)),
            other => other.unwrap(),
        };
        let random = random_mean(
            if agent.env_id() == "Corridor" && spec.action_spaces == "continuous" {
                Corridor::continuous()
            } else {
                Corridor::discrete()
            },
        );
        agent.train(steps, &mut Silent).unwrap();
        assert!(agent.global_step() >= steps || agent.budget_spent().is_some());
        let trained = greedy_mean(agent.as_mut());
        eprintln!(
            "{}: greedy return {trained:.2}, random {random:.2}",
            spec.name
        );
        // The shortest path pays about 0.95; the random policy far less.
        assert!(
            trained > 0.9 && trained > random + 0.3,
            "{}: greedy return {trained} after {steps} steps (random policy {random})",
            spec.name
        );
    }
}

#[test]
fn a_registered_user_env_is_made_by_name() {
    drl_envs::register("Corridor-v0", "a test corridor", Some(LIMIT), || {
        Box::new(Corridor::discrete())
    })
    .unwrap();
    let spec = drl_rl::algo("q-learning").unwrap();
    let mut agent = spec.make("Corridor-v0", 2, &[]).unwrap();
    agent.train(3_000, &mut Silent).unwrap();
    assert!(greedy_mean(agent.as_mut()) > 0.5);
    assert_eq!(agent.env_id(), "Corridor-v0");
    // A space the algorithm cannot act in is refused when it is built.
    let err = drl_rl::algo("sac")
        .unwrap()
        .make("Corridor-v0", 0, &[])
        .err()
        .unwrap();
    assert!(matches!(err, RlError::UnsupportedSpace { .. }), "{err}");
}
