//! Where a trainer's envs come from: the registry, or the user's own.

use crate::error::Result;
use drl_envs::multi_agent::AgentLayout;
use drl_envs::wrappers::OneHot;
use drl_envs::{Env, EnvError, Space, VecEnv};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

type Factory = dyn Fn() -> std::result::Result<Box<dyn Env>, EnvError> + Send + Sync;

/// Where a trainer's envs come from: a name and a factory that makes one
/// fresh env per call. The registry is one way to get one
/// ([`EnvSource::registered`]); any env of the user's is as good
/// ([`EnvSource::new`]). An env with `Discrete(n)` observations (the toy
/// text grids) is seen through [`OneHot`]: its learners read the one-hot
/// vector, as SB3's do.
///
/// Each env is made once: the first one made to read the spaces (which
/// are then remembered) is kept, unstepped, and handed out by the next
/// [`make`](EnvSource::make), so that a run on an expensive simulator
/// builds only the envs it steps. Clones share that env and the spaces.
#[derive(Clone)]
pub struct EnvSource {
    id: String,
    factory: Arc<Factory>,
    described: Arc<OnceLock<Described>>,
    spare: Arc<Mutex<Option<Box<dyn Env>>>>,
}

/// What the envs of a source are, read once off the first one.
struct Described {
    observation: Space,
    action: Space,
    agents: Option<AgentLayout>,
}

impl std::fmt::Debug for EnvSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvSource").field("id", &self.id).finish()
    }
}

impl EnvSource {
    /// Envs of the user's own: `make` builds one fresh env per call; `id`
    /// names them in reports and run directories.
    pub fn new<E, F>(id: &str, make: F) -> EnvSource
    where
        E: Env + 'static,
        F: Fn() -> E + Send + Sync + 'static,
    {
        EnvSource::from_factory(id, Arc::new(move || Ok(Box::new(make()) as Box<dyn Env>)))
    }

    /// The env registered as `id` (built in or registered at run time with
    /// [`drl_envs::register`]), with its time limit. An id's source is
    /// made once per process and shared (an id cannot be registered
    /// twice), so that its spaces are read off one env however many runs
    /// and plans ask for them.
    pub fn registered(id: &str) -> Result<EnvSource> {
        static SOURCES: OnceLock<Mutex<HashMap<String, EnvSource>>> = OnceLock::new();
        drl_envs::env_info(id)?;
        let sources = SOURCES.get_or_init(Default::default);
        let mut sources = sources
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let source = sources.entry(id.to_string()).or_insert_with(|| {
            let owned = id.to_string();
            EnvSource::from_factory(id, Arc::new(move || drl_envs::make(&owned)))
        });
        Ok(source.clone())
    }

    /// A source of `factory`'s envs, those with `Discrete` observations
    /// seen one-hot ([`OneHot`]): every learner reads a vector.
    fn from_factory(id: &str, factory: Arc<Factory>) -> EnvSource {
        let factory: Arc<Factory> = Arc::new(move || {
            let env = factory()?;
            if matches!(env.observation_space(), Space::Discrete { .. }) {
                Ok(Box::new(OneHot::new(env)?) as Box<dyn Env>)
            } else {
                Ok(env)
            }
        });
        EnvSource {
            id: id.to_string(),
            factory,
            described: Arc::new(OnceLock::new()),
            spare: Arc::new(Mutex::new(None)),
        }
    }

    /// The name of the envs.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// One fresh env (the one kept from reading the spaces, if it is
    /// still unused).
    pub fn make(&self) -> Result<Box<dyn Env>> {
        let kept = self
            .spare
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take();
        match kept {
            Some(env) => Ok(env),
            None => Ok((self.factory)()?),
        }
    }

    /// `n` fresh envs stepped together.
    pub fn make_vec(&self, n: usize) -> Result<VecEnv> {
        // Each copy's state is small; its observation rows are what grows.
        let obs_dim = self.described()?.observation.flat_dim();
        let bytes = crate::memory::floats(&[n, obs_dim.max(1), 64]);
        crate::memory::check("vector env", "num_envs", bytes)?;
        let envs = (0..n).map(|_| self.make()).collect::<Result<Vec<_>>>()?;
        Ok(VecEnv::new(envs)?)
    }

    /// The observation and action spaces of the envs.
    pub fn spaces(&self) -> Result<(Space, Space)> {
        let described = self.described()?;
        Ok((described.observation.clone(), described.action.clone()))
    }

    /// Where each agent's row lies in the observations, for a multi-agent
    /// env seen as one ([`drl_envs::JointEnv`]); None for one agent.
    pub fn agents(&self) -> Result<Option<AgentLayout>> {
        Ok(self.described()?.agents.clone())
    }

    /// The spaces, read off a first env (kept for the next `make`) on the
    /// first call.
    fn described(&self) -> Result<&Described> {
        if let Some(described) = self.described.get() {
            return Ok(described);
        }
        let env = (self.factory)()?;
        let described = Described {
            observation: env.observation_space().clone(),
            action: env.action_space().clone(),
            agents: env.agents().cloned(),
        };
        self.spare
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .get_or_insert(env);
        // Two threads may both get here; the first to finish is kept, and
        // both read the same factory's spaces.
        Ok(self.described.get_or_init(|| described))
    }
}

/// An env's spaces and name: what a learner is built for.
#[derive(Debug, Clone, Copy)]
pub struct EnvSpaces<'a> {
    /// The observation space.
    pub observation: &'a Space,
    /// The action space.
    pub action: &'a Space,
    /// The env's name, for errors.
    pub id: &'a str,
    /// The agents' layout, for a multi-agent env seen as one.
    pub agents: Option<&'a AgentLayout>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A source of CartPoles that counts the envs it makes.
    fn counted() -> (EnvSource, Arc<AtomicUsize>) {
        let made = Arc::new(AtomicUsize::new(0));
        let count = Arc::clone(&made);
        let source = EnvSource::new("Counted", move || {
            count.fetch_add(1, Ordering::SeqCst);
            drl_envs::classic::CartPole::default()
        });
        (source, made)
    }

    #[test]
    fn the_env_that_told_the_spaces_is_the_first_one_stepped() {
        let (source, made) = counted();
        let (obs, _) = source.spaces().unwrap();
        assert_eq!(obs.flat_dim(), 4);
        source.clone().spaces().unwrap();
        assert!(source.agents().unwrap().is_none());
        assert_eq!(made.load(Ordering::SeqCst), 1);
        source.make_vec(3).unwrap();
        assert_eq!(made.load(Ordering::SeqCst), 3);
        source.make().unwrap();
        assert_eq!(made.load(Ordering::SeqCst), 4);
    }

    #[test]
    fn a_registered_id_reads_its_spaces_once_per_process() {
        let a = EnvSource::registered("CartPole-v1").unwrap();
        let b = EnvSource::registered("CartPole-v1").unwrap();
        assert!(Arc::ptr_eq(&a.described, &b.described));
        assert!(EnvSource::registered("CartPole-v0").is_err());
    }
}
