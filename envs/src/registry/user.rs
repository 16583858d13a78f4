//! Envs registered at run time, in one process-wide table.
//!
//! Registrations are never removed, so their id and description are leaked
//! into `&'static str`s: that lets [`EnvInfo`] and
//! [`EnvError::UnknownEnv`]'s list of known ids treat built-in and user envs
//! alike, at the cost of a few bytes per registration for the life of the
//! process (a registration that is refused leaks nothing).
//!
//! The table's lock is never held while a factory runs, so a factory may
//! itself call [`make`](crate::make) or [`register`](crate::register).

use std::sync::{Arc, OnceLock, PoisonError, RwLock};

use super::{EnvInfo, REGISTRY};
use crate::env::Env;
use crate::error::EnvError;

/// What builds a registered env.
pub(super) type Factory = dyn Fn() -> Box<dyn Env> + Send + Sync;

/// One run-time registration.
pub(super) struct UserSpec {
    pub(super) info: EnvInfo,
    pub(super) factory: Arc<Factory>,
}

fn table() -> &'static RwLock<Vec<UserSpec>> {
    static TABLE: OnceLock<RwLock<Vec<UserSpec>>> = OnceLock::new();
    TABLE.get_or_init(|| RwLock::new(Vec::new()))
}

/// Calls `f` with the registrations, in the order they were made.
///
/// No user code runs under the lock, so a poisoned lock can only come from a
/// panic in this module between consistent states; the table is still
/// usable then.
pub(super) fn with_table<R>(f: impl FnOnce(&[UserSpec]) -> R) -> R {
    let guard = table().read().unwrap_or_else(PoisonError::into_inner);
    f(&guard)
}

/// The registration `id`: its listing and a handle on its factory, cloned so
/// that the factory runs after the lock is released.
pub(super) fn find(id: &str) -> Option<(EnvInfo, Arc<Factory>)> {
    with_table(|specs| {
        specs
            .iter()
            .find(|spec| spec.info.id == id)
            .map(|spec| (spec.info, Arc::clone(&spec.factory)))
    })
}

/// An env to register under an id, with the fields of its listing.
///
/// [`register`] covers the common case in one call; this builder also sets
/// a [`reward_threshold`](EnvRegistration::reward_threshold), and lets a
/// future field be added without changing `register`'s signature.
///
/// ```
/// use drl_envs::classic::CartPole;
/// use drl_envs::{make, EnvRegistration};
///
/// EnvRegistration::new("MyCartPole-v0", || Box::new(CartPole::new()))
///     .description("CartPole with a 50-step limit")
///     .max_episode_steps(50)
///     .reward_threshold(45.0)
///     .register()
///     .unwrap();
/// assert_eq!(make("MyCartPole-v0").unwrap().obs_dim(), 4);
/// ```
pub struct EnvRegistration {
    id: String,
    description: String,
    max_episode_steps: Option<usize>,
    reward_threshold: Option<f64>,
    factory: Arc<Factory>,
}

impl EnvRegistration {
    /// A registration of the env that `factory` builds (bare, without a time
    /// limit) under `id`, with an empty description, no time limit and no
    /// reward threshold.
    pub fn new(
        id: &str,
        factory: impl Fn() -> Box<dyn Env> + Send + Sync + 'static,
    ) -> EnvRegistration {
        EnvRegistration {
            id: id.to_string(),
            description: String::new(),
            max_episode_steps: None,
            reward_threshold: None,
            factory: Arc::new(factory),
        }
    }

    /// The one-line description listings show.
    pub fn description(mut self, description: &str) -> EnvRegistration {
        self.description = description.to_string();
        self
    }

    /// The time limit [`make`](crate::make) applies (must be at least 1).
    pub fn max_episode_steps(mut self, max_episode_steps: usize) -> EnvRegistration {
        self.max_episode_steps = Some(max_episode_steps);
        self
    }

    /// The return at which the task counts as solved (must be finite).
    pub fn reward_threshold(mut self, reward_threshold: f64) -> EnvRegistration {
        self.reward_threshold = Some(reward_threshold);
        self
    }

    /// Adds the env to the process-wide table, after which
    /// [`make`](crate::make), [`make_with`](crate::make_with),
    /// [`make_unwrapped`](crate::make_unwrapped),
    /// [`VecEnv::make`](crate::VecEnv::make) and
    /// [`registered`](crate::registered) know it.
    ///
    /// An id that is built in or already registered is an
    /// [`EnvError::AlreadyRegistered`]; an empty id, one containing
    /// whitespace, a time limit of 0 or a non-finite threshold is an
    /// [`EnvError::InvalidConfig`].
    pub fn register(self) -> Result<(), EnvError> {
        let id = self.id.as_str();
        if id.is_empty() {
            return Err(EnvError::InvalidConfig(
                "an env id must not be empty".into(),
            ));
        }
        if id.chars().any(char::is_whitespace) {
            return Err(EnvError::InvalidConfig(format!(
                "env id {id:?} contains whitespace"
            )));
        }
        if self.max_episode_steps == Some(0) {
            return Err(EnvError::InvalidConfig(format!(
                "env {id}: max_episode_steps must be at least 1 (as in Gymnasium's TimeLimit)"
            )));
        }
        if let Some(threshold) = self.reward_threshold.filter(|t| !t.is_finite()) {
            return Err(EnvError::InvalidConfig(format!(
                "env {id}: reward_threshold must be finite, got {threshold}"
            )));
        }
        if REGISTRY.iter().any(|spec| spec.id == id) {
            return Err(EnvError::AlreadyRegistered { id: self.id });
        }
        // The duplicate check and the insertion share one write lock, so two
        // threads registering the same id cannot both succeed.
        let mut specs = table().write().unwrap_or_else(PoisonError::into_inner);
        if specs.iter().any(|spec| spec.info.id == id) {
            return Err(EnvError::AlreadyRegistered { id: self.id });
        }
        specs.push(UserSpec {
            info: EnvInfo {
                id: Box::leak(self.id.into_boxed_str()),
                description: Box::leak(self.description.into_boxed_str()),
                max_episode_steps: self.max_episode_steps,
                reward_threshold: self.reward_threshold,
                builtin: false,
            },
            factory: self.factory,
        });
        Ok(())
    }
}

/// Registers the env that `factory` builds under `id`, with a one-line
/// `description` and the time limit [`make`](crate::make) is to apply; the
/// rules are [`EnvRegistration::register`]'s, which also sets a reward
/// threshold.
///
/// ```
/// use drl_envs::classic::Pendulum;
/// use drl_envs::{make, register, EnvError};
///
/// register("ShortPendulum-v0", "Pendulum, 20 steps", Some(20), || {
///     Box::new(Pendulum::new())
/// })
/// .unwrap();
/// assert!(make("ShortPendulum-v0").is_ok());
/// assert!(matches!(
///     register("Pendulum-v1", "", None, || Box::new(Pendulum::new())),
///     Err(EnvError::AlreadyRegistered { .. })
/// ));
/// ```
pub fn register(
    id: &str,
    description: &str,
    max_episode_steps: Option<usize>,
    factory: impl Fn() -> Box<dyn Env> + Send + Sync + 'static,
) -> Result<(), EnvError> {
    let mut registration = EnvRegistration::new(id, factory).description(description);
    registration.max_episode_steps = max_episode_steps;
    registration.register()
}
