//! Train drl's agents on an env of your own: a point on a line that must
//! reach the goal at x = 1, defined here and nowhere in drl's registry.
//! PPO learns the discrete form (step left or right), SAC the continuous
//! one (push by a ∈ [−1, 1]); each is evaluated, saved and loaded back.
//!
//! `cargo run --release --example custom_env [-- STEPS]`

use drl::envs::{Action, Env, EnvError, Space, Step};
use drl::rl::ppo::{Ppo, PpoConfig};
use drl::rl::sac::{Sac, SacConfig};
use drl::rl::{evaluate, Agent, EnvSource, Silent};

/// Start at x = 0; each step moves by 0.1·a; reaching x = 1 pays 1 and
/// ends the episode; every other step costs 0.01; 100 steps at most.
struct Line {
    /// Position x and steps t.
    state: (f32, usize),
    spaces: [Space; 2],
}

fn line(actions: Space) -> Line {
    let observations = Space::bounded(vec![-1.0], vec![1.0]);
    let spaces = [observations, actions];
    Line {
        state: (0.0, 0),
        spaces,
    }
}

impl Env for Line {
    fn observation_space(&self) -> &Space {
        &self.spaces[0]
    }
    fn action_space(&self) -> &Space {
        &self.spaces[1]
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        self.state = (0.0, 0);
        self.observe(obs)
    }
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let push = match action {
            Action::Discrete(0) => -1.0,
            Action::Discrete(1) => 1.0,
            Action::Continuous(&[a]) if a.is_finite() => a.clamp(-1.0, 1.0),
            other => return Err(EnvError::InvalidConfig(format!("{other:?}"))),
        };
        let (x, t) = self.state;
        self.state = ((x + 0.1 * push).clamp(-1.0, 1.0), t + 1);
        self.observe(obs)?;
        let terminated = self.state.0 >= 1.0;
        Ok(Step {
            reward: if terminated { 1.0 } else { -0.01 },
            terminated,
            truncated: !terminated && self.state.1 == 100,
        })
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        obs[0] = self.state.0;
        Ok(())
    }
}

type Fallible<T> = Result<T, Box<dyn std::error::Error>>;

/// Trains, evaluates, saves, loads into a fresh agent, and checks that the
/// loaded agent acts the same.
fn run<A: Agent>(name: &str, make: impl Fn() -> drl::rl::Result<A>, steps: u64) -> Fallible<()> {
    let mut agent = make()?;
    agent.train(steps, &mut Silent)?;
    let returns: Vec<f64> = evaluate(&mut agent, 10, 0)?.iter().map(|e| e.0).collect();
    let mean = returns.iter().sum::<f64>() / 10.0;
    println!("{name}: greedy return {mean:.2} after {steps} steps");
    let path = std::env::temp_dir().join(format!("drl-example-{name}.safetensors"));
    agent.save(&path)?;
    let mut loaded = make()?;
    loaded.load(&path)?;
    assert_eq!(loaded.act(&[0.5])?, agent.act(&[0.5])?);
    println!("{name}: saved to and loaded from {}", path.display());
    Ok(())
}

fn main() -> Fallible<()> {
    let steps: u64 = std::env::args().nth(1).map_or(Ok(20_000), |s| s.parse())?;
    let discrete = EnvSource::new("Line", || line(Space::Discrete { n: 2 }));
    let ppo = || Ppo::new(PpoConfig::default(), discrete.clone(), 1);
    run("ppo", ppo, steps)?;

    let box_actions = || line(Space::bounded(vec![-1.0], vec![1.0]));
    let continuous = EnvSource::new("LineContinuous", box_actions);
    // A small fixed entropy coefficient suits this sparse −0.01 reward.
    let mut config = SacConfig::default();
    (config.replay.learning_starts, config.autotune, config.alpha) = (500, false, 0.01);
    let sac = || Sac::new(config.clone(), continuous.clone(), 1);
    run("sac", sac, steps / 10)
}
