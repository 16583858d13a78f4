//! What a run is, resolved once from a request (the command line's flags,
//! Python's arguments, a sweep's grid point), a config file, a preset or a
//! run being resumed — for [`crate::run::Run`], `drl bench learning` and
//! `drl sweep` alike.
//!
//! The run-length rule lives here, in [`Plan::build`]: an agent's
//! schedules span the run's steps (its `total_timesteps = "auto"` fields
//! follow them unless a number pins them), and a run whose agent learns in
//! whole cycles (rollouts of N·T steps) is rounded up to a whole number of
//! them, so that the last rollout is learned from — and says so.

use super::{names, RunError};
use crate::run_dir::{PartialConfig, RunConfig, NO_PRESET};
use drl_rl::config::Layer;
use drl_rl::presets::Preset;
use drl_rl::{Agent, AlgoSpec, EnvSource};
use std::path::Path;

/// The seed when none is given (CleanRL's default).
pub const DEFAULT_SEED: u64 = 1;

/// A resolved run, before its agent is built.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The algorithm.
    pub spec: &'static AlgoSpec,
    /// The env id.
    pub env: String,
    /// The seed.
    pub seed: u64,
    /// Env steps the user asked for (before rounding to whole cycles).
    pub steps: u64,
    /// The preset the config started from, if any.
    pub preset: Option<String>,
    /// The resolved hyperparameters: the algorithm's config struct serialized.
    pub config: toml::Table,
    /// Where its envs come from (the one source the plan read the env's
    /// spaces from, so that building the agent makes no env twice).
    pub source: EnvSource,
}

/// A built agent and the length of its run.
pub struct Built {
    /// The agent, its run length set.
    pub agent: Box<dyn Agent>,
    /// The run's env steps: the steps asked for, rounded up to whole cycles.
    pub steps: u64,
    /// Env steps per update cycle of the agent.
    pub cycle: u64,
}

impl Built {
    /// "" or a note that the step count was rounded up, for the final line.
    pub fn rounding_note(&self, asked: u64) -> String {
        if self.steps == asked {
            String::new()
        } else {
            format!(
                " (--steps {asked} rounded up to whole rollouts of {} steps)",
                self.cycle
            )
        }
    }
}

/// What a fresh run is asked for (each `None` falls back to the config
/// file, then the preset, then the algorithm's default).
#[derive(Debug, Default)]
pub struct Request<'a> {
    /// The algorithm's name.
    pub algo: Option<&'a str>,
    /// The env id.
    pub env: Option<&'a str>,
    /// The seed.
    pub seed: Option<u64>,
    /// The env steps.
    pub steps: Option<u64>,
    /// A config file.
    pub config: Option<&'a Path>,
    /// Hyperparameters laid over the config file's, typed as TOML values
    /// (`drl train --set k=v` reads each value as TOML).
    pub overrides: toml::Table,
}

fn read_error(what: &str, e: crate::run_dir::RunDirError) -> RunError {
    match e {
        crate::run_dir::RunDirError::Io { path, source }
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            RunError::usage(format!("{what}: {} does not exist", path.display()))
        }
        other => RunError::usage(format!("{what}: {other}")),
    }
}

impl Plan {
    /// A fresh run of `request` ([`Plan::fresh`] without a config file's
    /// run settings).
    pub fn new(request: &Request<'_>) -> Result<Plan, RunError> {
        Plan::fresh(request).map(|(plan, _)| plan)
    }

    /// A fresh run: the algorithm's defaults, the env's preset (unless the
    /// config file says `preset = "none"`), the config file's
    /// hyperparameters, then `--set`. Steps: `--steps`, else the file's,
    /// else the preset's, else the algorithm's default.
    pub fn fresh(request: &Request<'_>) -> Result<(Plan, PartialConfig), RunError> {
        let file = match request.config {
            Some(path) => PartialConfig::read(path)
                .map_err(|e| read_error("cannot read the config file", e))?,
            None => PartialConfig::default(),
        };
        let name = request.algo.or(file.algo.as_deref()).ok_or_else(|| {
            RunError::usage("name an algorithm: drl train ALGO (see `drl algos`)")
        })?;
        let spec = names::algo(name)?;
        let env = request
            .env
            .or(file.env.as_deref())
            .unwrap_or(spec.default_env)
            .to_string();
        names::env(&env)?;
        let source = EnvSource::registered(&env)?;
        let preset = match file.preset.as_deref() {
            Some(NO_PRESET) => None,
            named => {
                let preset = spec.preset(&source)?;
                match (named, &preset) {
                    (Some(name), Some(p)) if name != p.name => {
                        return Err(RunError::usage(format!(
                            "the config file names the preset `{name}`; {} on {env} has `{}` (or write \"none\")",
                            spec.name, p.name
                        )))
                    }
                    (Some(name), None) => {
                        return Err(RunError::usage(format!(
                            "the config file names the preset `{name}`; {} on {env} has none (write \"none\")",
                            spec.name
                        )))
                    }
                    _ => preset,
                }
            }
        };
        let config = spec.resolve(
            preset.as_ref(),
            &[
                Layer {
                    source: "the config file",
                    table: &file.hyperparameters,
                },
                Layer {
                    source: "--set",
                    table: &request.overrides,
                },
            ],
        )?;
        let steps = request
            .steps
            .or(file.steps)
            .or(preset.as_ref().and_then(|p| p.steps))
            .unwrap_or(spec.default_steps);
        if steps == 0 {
            return Err(RunError::usage("--steps must be at least 1"));
        }
        let seed = request.seed.or(file.seed).unwrap_or(DEFAULT_SEED);
        // config.toml records it as a TOML integer, which is an i64.
        if i64::try_from(seed).is_err() || i64::try_from(steps).is_err() {
            return Err(RunError::usage(format!(
                "--seed and --steps must be at most {} (got seed {seed}, steps {steps})",
                i64::MAX
            )));
        }
        let plan = Plan {
            spec,
            env,
            seed,
            steps,
            preset: preset.map(|p: Preset| p.name),
            config,
            source,
        };
        Ok((plan, file))
    }

    /// The run in `run` (its config.toml) continued to `steps` env steps
    /// (its own when `None`), with `overrides` laid over its hyperparameters.
    pub fn resumed(
        run: &RunConfig,
        steps: Option<u64>,
        overrides: &toml::Table,
    ) -> Result<Plan, RunError> {
        let spec = names::algo(&run.algo)?;
        names::env(&run.env)?;
        let config = spec.resolve(
            None,
            &[
                Layer {
                    source: "the run's config.toml",
                    table: &run.hyperparameters,
                },
                Layer {
                    source: "--set",
                    table: overrides,
                },
            ],
        )?;
        Ok(Plan {
            spec,
            env: run.env.clone(),
            seed: run.seed,
            steps: steps.unwrap_or(run.steps),
            preset: run.preset.clone(),
            config,
            source: EnvSource::registered(&run.env)?,
        })
    }

    /// Builds the agent seeded by `seed` and applies the run-length rule:
    /// the run is `steps` rounded up to whole update cycles, and the
    /// agent's schedules span it.
    pub fn build(&self, seed: u64) -> Result<Built, RunError> {
        self.adopt(self.spec.build(&self.config, self.source.clone(), seed)?)
    }

    /// The run-length rule applied to an agent built elsewhere for this
    /// plan's algorithm and env (an SB3-style model's own agent, which
    /// keeps its envs from one `learn` to the next).
    pub fn adopt(&self, mut agent: Box<dyn Agent>) -> Result<Built, RunError> {
        if agent.algo() != self.spec.name || agent.env_id() != self.env {
            return Err(RunError::usage(format!(
                "an agent of {} on {} cannot run a plan of {} on {}",
                agent.algo(),
                agent.env_id(),
                self.spec.name,
                self.env
            )));
        }
        let cycle = agent.steps_per_cycle().max(1);
        if cycle > self.steps {
            return Err(RunError::usage(format!(
                "one update cycle of {} ({cycle} env steps: num_envs × steps per rollout) is longer than the whole run (--steps {}); use fewer envs or steps per rollout, or a longer run",
                self.spec.name, self.steps
            )));
        }
        let steps = self.steps.div_ceil(cycle) * cycle;
        agent.set_run_length(steps);
        Ok(Built {
            agent,
            steps,
            cycle,
        })
    }
}
