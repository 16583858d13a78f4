//! Run-time registration: a user env is found by every entry point that
//! takes an id, gets its time limit, and cannot take a built-in or taken id.
//!
//! The table is process-wide and tests run in parallel, so every test
//! registers its own ids.

use drl_envs::{
    env_info, make, make_unwrapped, make_with, register, registered, registry, Action, Env,
    EnvError, EnvRegistration, Space, Step, VecAction, VecEnv,
};

/// A counter: observes how many steps it has taken, never ends by itself.
struct Counter {
    observation_space: Space,
    action_space: Space,
    steps: usize,
}

impl Counter {
    fn boxed() -> Box<dyn Env> {
        Box::new(Counter {
            observation_space: Space::bounded(vec![0.0], vec![f32::INFINITY]),
            action_space: Space::Discrete { n: 2 },
            steps: 0,
        })
    }
}

impl Env for Counter {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        self.steps = 0;
        self.observe(obs)
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        self.action_space.check(&action)?;
        self.steps += 1;
        self.observe(obs)?;
        Ok(Step {
            reward: 1.0,
            terminated: false,
            truncated: false,
        })
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        obs[0] = self.steps as f32;
        Ok(())
    }
}

/// Steps `env` until its episode ends (at most `cap` steps); the length.
fn episode_length(env: &mut dyn Env, cap: usize) -> usize {
    let mut obs = [0.0f32];
    env.reset(Some(0), &mut obs).unwrap();
    for t in 1..=cap {
        if env.step(Action::Discrete(0), &mut obs).unwrap().done() {
            return t;
        }
    }
    cap
}

#[test]
fn a_registered_env_is_made_by_id_with_its_time_limit() {
    register("Counter-v0", "counts its steps", Some(7), Counter::boxed).unwrap();
    let mut env = make("Counter-v0").unwrap();
    assert_eq!(env.obs_dim(), 1);
    assert_eq!(episode_length(env.as_mut(), 100), 7);
    assert_eq!(
        episode_length(make_with("Counter-v0", &[]).unwrap().as_mut(), 100),
        7
    );
    // Unwrapped: no time limit.
    assert_eq!(
        episode_length(make_unwrapped("Counter-v0").unwrap().as_mut(), 100),
        100
    );
    let message = make_with("Counter-v0", &[("speed", "2")])
        .err()
        .unwrap()
        .to_string();
    assert!(message.contains("Counter-v0 takes no options"), "{message}");
}

#[test]
fn a_registered_env_without_a_limit_runs_on() {
    register("Counter-nolimit-v0", "", None, Counter::boxed).unwrap();
    assert_eq!(
        episode_length(make("Counter-nolimit-v0").unwrap().as_mut(), 50),
        50
    );
}

#[test]
fn vec_env_makes_a_registered_env_and_truncates_it() {
    register("Counter-vec-v0", "counts", Some(3), Counter::boxed).unwrap();
    let mut envs = VecEnv::make("Counter-vec-v0", 2).unwrap();
    envs.reset(Some(0)).unwrap();
    for t in 1..=3 {
        envs.step(VecAction::Discrete(&[0, 1])).unwrap();
        assert_eq!(envs.truncated(), [t == 3, t == 3]);
    }
    assert_eq!(envs.final_observation(1), Some(&[3.0f32][..]));
    assert_eq!(envs.observation(1), [0.0]);
}

#[test]
fn listings_show_built_ins_then_user_envs() {
    EnvRegistration::new("Counter-listed-v0", Counter::boxed)
        .description("a listed counter")
        .max_episode_steps(11)
        .reward_threshold(10.0)
        .register()
        .unwrap();
    let infos = registered();
    let builtins = registry();
    assert!(infos.len() > builtins.len());
    for (info, spec) in infos.iter().zip(builtins) {
        assert_eq!(info.id, spec.id);
        assert!(info.builtin);
    }
    assert!(infos[builtins.len()..].iter().all(|info| !info.builtin));
    let listed = infos
        .iter()
        .find(|info| info.id == "Counter-listed-v0")
        .unwrap();
    assert_eq!(listed.description, "a listed counter");
    assert_eq!(listed.max_episode_steps, Some(11));
    assert_eq!(listed.reward_threshold, Some(10.0));
    assert_eq!(env_info("Counter-listed-v0").unwrap(), *listed);
    assert_eq!(
        env_info("CartPole-v1").unwrap().reward_threshold,
        Some(475.0)
    );
}

#[test]
fn built_in_and_taken_ids_are_refused() {
    let refused = register("CartPole-v1", "", None, Counter::boxed);
    assert_eq!(
        refused,
        Err(EnvError::AlreadyRegistered {
            id: "CartPole-v1".into()
        })
    );
    assert!(refused
        .unwrap_err()
        .to_string()
        .contains("\"CartPole-v1\" is already registered"));
    // The built-in is unchanged.
    assert_eq!(make("CartPole-v1").unwrap().obs_dim(), 4);

    register("Counter-twice-v0", "first", Some(2), Counter::boxed).unwrap();
    assert!(matches!(
        register("Counter-twice-v0", "second", Some(5), Counter::boxed),
        Err(EnvError::AlreadyRegistered { .. })
    ));
    assert_eq!(env_info("Counter-twice-v0").unwrap().description, "first");
    assert_eq!(
        episode_length(make("Counter-twice-v0").unwrap().as_mut(), 100),
        2
    );
}

#[test]
fn malformed_registrations_are_refused() {
    for id in ["", "Counter v0", "Counter-v0\n", "\tCounter"] {
        assert!(
            matches!(
                register(id, "", None, Counter::boxed),
                Err(EnvError::InvalidConfig(_))
            ),
            "{id:?}"
        );
    }
    assert!(matches!(
        register("Counter-zero-v0", "", Some(0), Counter::boxed),
        Err(EnvError::InvalidConfig(_))
    ));
    assert!(matches!(
        EnvRegistration::new("Counter-nan-v0", Counter::boxed)
            .reward_threshold(f64::NAN)
            .register(),
        Err(EnvError::InvalidConfig(_))
    ));
    // A refused registration leaves nothing behind.
    assert!(make("Counter-zero-v0").is_err());
}

#[test]
fn unknown_ids_name_themselves_and_list_built_in_and_user_ids() {
    register("Counter-known-v0", "", None, Counter::boxed).unwrap();
    let error = make("Counter-unknown-v0").err().unwrap();
    let message = error.to_string();
    assert!(message.contains("\"Counter-unknown-v0\""), "{message}");
    assert!(message.contains("CartPole-v1"), "{message}");
    assert!(message.contains("Counter-known-v0"), "{message}");
    assert!(VecEnv::make("Counter-unknown-v0", 2).is_err());
    assert!(env_info("Counter-unknown-v0").is_err());
}

#[test]
fn a_factory_may_make_other_envs() {
    // The table's lock is not held while a factory runs, so this neither
    // deadlocks nor panics.
    register("CartPole-via-make-v0", "", Some(5), || {
        make("CartPole-v1").unwrap()
    })
    .unwrap();
    assert_eq!(make("CartPole-via-make-v0").unwrap().obs_dim(), 4);
}
