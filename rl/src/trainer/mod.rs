//! The one training loop. A [`Trainer`] owns what every algorithm shares —
//! a [`VecEnv`] of at least one env made from an [`EnvSource`], seeding,
//! the global step, episode statistics (from the vector env's own
//! trackers), the reporting cadence, stop requests, the non-finite check,
//! observation and reward normalisation, and the checkpoint's counters —
//! and drives a [`Learner`], which supplies only what differs: how it
//! acts, what it stores, its update and its checkpoint parts (see
//! [`crate::learner`] for the order of calls).
//!
//! A `Trainer` is an [`Agent`], so the command line, evaluation, plots and
//! logs work the same for every algorithm.

use crate::agent::{Agent, GridPolicy, PolicyAction};
pub use crate::env_source::{EnvSource, EnvSpaces};

use crate::error::{Result, RlError};
use crate::learner::{ActionBatch, Context, Learner, Metrics, PolicyQuery, StepBatch};
use crate::report::{MetricWindow, Reporter};
use drl_envs::wrappers::{NormalizeSettings, VecNormalize};
use drl_envs::{Env, EnvError, Space, VecEnv};
use std::path::Path;

mod checkpoint;

/// The grid of update-metric rows: a row each time the run passes a
/// multiple of this many env steps (and at the end of each
/// [`Agent::train`] call that reaches its step), each the mean of the
/// updates since the last.
pub const REPORT_EVERY: u64 = 100;

/// The shared loop around a learner (see the module doc).
pub struct Trainer<L> {
    learner: L,
    source: EnvSource,
    envs: VecEnv,
    action_space: Space,
    obs_dim: usize,
    seed: u64,
    run_length: Option<u64>,
    global_step: u64,
    episodes: u64,
    started: bool,
    normalizer: Option<VecNormalize>,
    /// The seed of the next first reset: the run's, or a stream of its own
    /// after a resume that could not restore the envs.
    reset_seed: u64,
    resume_note: Option<String>,
    /// The run directory's id, when a run owns this trainer.
    run_id: Option<String>,
    // Reused buffers of one vector step.
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    real_next_obs: Vec<f32>,
    rewards: Vec<f64>,
    real_rewards: Vec<f64>,
    dones: Vec<bool>,
    /// The legal actions of the current observations, `[N, n]`, when the
    /// env masks them (empty otherwise).
    masks: Vec<bool>,
    /// The legal actions of the step's next observations (see
    /// [`StepBatch::next_masks`]).
    next_masks: Vec<bool>,
    /// Whether the learner takes them ([`LoopShape::takes_masks`](crate::LoopShape)).
    takes_masks: bool,
    actions: ActionBatch,
    /// Each agent's reward of the step and return so far, `[N, K]`, for a
    /// multi-agent env (empty otherwise).
    agent_rewards: Vec<f64>,
    agent_returns: Vec<f64>,
    metrics: Metrics,
    window: MetricWindow,
    /// Whether [`Agent::act`]'s next observation starts an episode
    /// ([`Agent::begin_episode`] since the last act).
    greedy_episode_start: bool,
    /// The generator of [`Agent::predict`]'s drawn actions: a stream of
    /// its own, so that predicting leaves training's numbers as they are.
    predict_rng: drl_nn::init::Rng,
}

impl<L: Learner> Trainer<L> {
    /// Runs `learner` on its [`LoopShape`](crate::LoopShape)'s envs from `source`; `seed`
    /// seeds their first reset (env `i` with `seed + i`).
    pub fn with_learner(learner: L, source: EnvSource, seed: u64) -> Result<Trainer<L>> {
        let shape = learner.shape();
        let n = shape.num_envs.max(1);
        let mut envs = source.make_vec(n)?;
        if !shape.takes_masks && envs.masks_actions(Some(seed))? {
            return Err(RlError::UnsupportedSpace {
                algo: learner.algo(),
                env: source.id().to_string(),
                space: "it masks its actions, and this algorithm does not take action masks (PPO, A2C, DQN and REINFORCE do)".into(),
            });
        }
        let obs_dim = envs.obs_dim();
        let agents = envs.envs()[0]
            .agents()
            .map_or(0, |layout| layout.num_agents);
        let norm = shape.normalization;
        let normalizer = if norm.obs || norm.reward {
            Some(VecNormalize::new(
                obs_dim,
                n,
                NormalizeSettings {
                    obs: norm.obs,
                    reward: norm.reward,
                    gamma: norm.gamma,
                    ..NormalizeSettings::default()
                },
            )?)
        } else {
            None
        };
        Ok(Trainer {
            action_space: envs.single_action_space().clone(),
            obs_dim,
            learner,
            source,
            envs,
            seed,
            run_length: None,
            global_step: 0,
            episodes: 0,
            started: false,
            normalizer,
            reset_seed: seed,
            resume_note: None,
            run_id: None,
            obs: vec![0.0; n * obs_dim],
            next_obs: vec![0.0; n * obs_dim],
            real_next_obs: vec![0.0; n * obs_dim],
            rewards: vec![0.0; n],
            real_rewards: vec![0.0; n],
            dones: vec![false; n],
            masks: Vec::new(),
            next_masks: Vec::new(),
            takes_masks: shape.takes_masks,
            actions: ActionBatch::default(),
            agent_rewards: vec![0.0; n * agents],
            agent_returns: vec![0.0; n * agents],
            metrics: Metrics::default(),
            window: MetricWindow::default(),
            greedy_episode_start: true,
            predict_rng: drl_nn::init::rng(seed ^ 0x9e37_79b9_7f4a_7c15),
        })
    }

    /// Builds the learner for `env`'s spaces with `make`, then runs it as
    /// [`Trainer::with_learner`] does.
    pub fn build(
        env: EnvSource,
        seed: u64,
        make: impl FnOnce(&EnvSpaces<'_>) -> Result<L>,
    ) -> Result<Trainer<L>> {
        let _budget = crate::memory::Budget::begin();
        let (observation, action) = env.spaces()?;
        let agents = env.agents()?;
        let spaces = EnvSpaces {
            observation: &observation,
            action: &action,
            id: env.id(),
            agents: agents.as_ref(),
        };
        let learner = make(&spaces)?;
        Trainer::with_learner(learner, env, seed)
    }

    /// The learner (networks, optimizers, buffers), for inspection.
    pub fn learner(&self) -> &L {
        &self.learner
    }

    /// The learner, to change or query it between calls to train.
    pub fn learner_mut(&mut self) -> &mut L {
        &mut self.learner
    }

    /// The counters (no masks: [`Trainer::step`] adds the step's).
    fn context(&self) -> Context<'static> {
        Context {
            global_step: self.global_step,
            run_length: self.run_length.unwrap_or(self.global_step),
            episodes: self.episodes,
            masks: None,
        }
    }

    fn start(&mut self) -> Result<()> {
        let first = self.envs.reset(Some(self.reset_seed))?;
        self.obs.copy_from_slice(first);
        self.agent_returns.fill(0.0);
        if let Some(norm) = &mut self.normalizer {
            norm.reset_returns();
            norm.observations(&mut self.obs, true)?;
        }
        self.started = true;
        Ok(())
    }

    /// One vector step: act, step, report episodes, observe, update.
    fn step(&mut self, reporter: &mut dyn Reporter) -> Result<()> {
        let n = self.envs.num_envs();
        let d = self.obs_dim;
        let probe = reporter.stop_probe();
        let masked = self.takes_masks && self.envs.action_masks(&mut self.masks);
        let ctx = Context {
            masks: masked.then_some(self.masks.as_slice()),
            ..self.context()
        };
        let (learner, obs, actions) = (&mut self.learner, &self.obs, &mut self.actions);
        crate::interrupt::during(probe.clone(), || learner.act(obs, &ctx, actions))?;
        // A diverged policy shows first in its actions: stop it as a
        // divergence, before the env refuses the action.
        if self.actions.continuous.iter().any(|a| !a.is_finite()) {
            return Err(RlError::NonFinite {
                what: "policy's action",
                step: self.global_step,
            });
        }
        self.envs
            .step(self.actions.as_vec_action(&self.action_space))?;
        self.global_step += n as u64;

        self.next_obs.copy_from_slice(self.envs.observations());
        self.real_next_obs.copy_from_slice(&self.next_obs);
        let k = self.agent_rewards.len() / n;
        for e in 0..n {
            if k > 0 {
                let rows = e * k..(e + 1) * k;
                self.agent_rewards[rows.clone()].copy_from_slice(self.envs.agent_rewards(e));
                for (sum, r) in self.agent_returns[rows]
                    .iter_mut()
                    .zip(self.envs.agent_rewards(e))
                {
                    *sum += r;
                }
            }
            self.rewards[e] = self.envs.rewards()[e];
            self.real_rewards[e] = self.rewards[e];
            self.dones[e] = self.envs.terminated()[e] || self.envs.truncated()[e];
            if let Some(last) = self.envs.final_observation(e) {
                self.real_next_obs[e * d..(e + 1) * d].copy_from_slice(last);
            }
            if let Some(episode) = self.envs.finished_episode(e) {
                self.episodes += 1;
                if k > 0 {
                    let returns = &mut self.agent_returns[e * k..(e + 1) * k];
                    reporter.agent_returns(returns);
                    returns.fill(0.0);
                }
                reporter.episode(self.global_step, episode.episode_return, episode.length);
            }
        }
        if let Some(norm) = &mut self.normalizer {
            // SB3's order: the stats learn the new observations first, and
            // the final observations are normalised with those stats.
            norm.observations(&mut self.next_obs, true)?;
            for e in 0..n {
                let row = e * d..(e + 1) * d;
                if self.dones[e] {
                    norm.observation_frozen(&mut self.real_next_obs[row])?;
                } else {
                    self.real_next_obs[row.clone()].copy_from_slice(&self.next_obs[row]);
                }
            }
            let raw = std::mem::take(&mut self.real_rewards);
            norm.rewards(&raw, &self.dones, &mut self.rewards, true)?;
            self.real_rewards = raw;
        }

        let next_masked = self.takes_masks && self.envs.action_masks(&mut self.next_masks);
        if next_masked {
            let a = self.next_masks.len() / n.max(1);
            for e in (0..n).filter(|&e| self.dones[e]) {
                self.next_masks[e * a..(e + 1) * a].fill(true);
            }
        }
        let ctx = self.context();
        self.learner.observe(
            &StepBatch {
                obs: &self.obs,
                rewards: &self.rewards,
                terminated: self.envs.terminated(),
                truncated: self.envs.truncated(),
                real_next_obs: &self.real_next_obs,
                next_obs: &self.next_obs,
                agent_rewards: &self.agent_rewards,
                next_masks: next_masked.then_some(self.next_masks.as_slice()),
            },
            &ctx,
        )?;
        self.metrics.clear();
        let (learner, metrics) = (&mut self.learner, &mut self.metrics);
        crate::interrupt::during(probe, || learner.update(&ctx, metrics))?;
        // The non-finite check of the update: a diverged loss stops the run here,
        // before anything is saved from it.
        if let Some(&(what, _)) = self.metrics.entries().iter().find(|(_, v)| !v.is_finite()) {
            return Err(RlError::NonFinite {
                what,
                step: self.global_step,
            });
        }
        self.window.add(&self.metrics);
        if self.window.due(self.global_step, REPORT_EVERY) {
            self.window.flush(self.global_step, reporter);
        }
        reporter.progress(self.global_step);
        std::mem::swap(&mut self.obs, &mut self.next_obs);
        Ok(())
    }
}

impl<L: Learner> Agent for Trainer<L> {
    fn algo(&self) -> &'static str {
        self.learner.algo()
    }
    fn env_id(&self) -> &str {
        self.source.id()
    }
    fn config(&self) -> Result<toml::Table> {
        self.learner.config()
    }
    fn global_step(&self) -> u64 {
        self.global_step
    }
    fn episodes(&self) -> u64 {
        self.episodes
    }
    fn set_run_length(&mut self, steps: u64) {
        self.run_length = Some(steps);
    }
    fn steps_per_cycle(&self) -> u64 {
        self.learner.shape().steps_per_cycle.max(1)
    }
    fn budget_spent(&self) -> Option<String> {
        self.learner.budget_spent(&self.context())
    }

    fn train(&mut self, until_step: u64, reporter: &mut dyn Reporter) -> Result<()> {
        if self.run_length.is_none() {
            self.run_length = Some(until_step);
        }
        if !self.started {
            self.start()?;
        }
        while self.global_step < until_step
            && !reporter.should_stop()
            && self.learner.budget_spent(&self.context()).is_none()
        {
            self.step(reporter)?;
        }
        // A row at the end of each call that reaches its step (a run's
        // checkpoints, its end); a call cut short by a stop request keeps its
        // sums in the run state instead, so that the resumed run writes the
        // rows of one that never stopped.
        let reached =
            self.global_step >= until_step || self.learner.budget_spent(&self.context()).is_some();
        if reached {
            self.window.flush(self.global_step, reporter);
        }
        Ok(())
    }

    fn predict(&mut self, query: &PolicyQuery<'_>) -> Result<Vec<PolicyAction>> {
        let rows = query.episode_start.len();
        if query.obs.len() != rows * self.obs_dim {
            return Err(RlError::Env(EnvError::WrongObservationLength {
                expected: rows * self.obs_dim,
                got: query.obs.len(),
            }));
        }
        match &self.normalizer {
            Some(norm) => {
                let mut obs = query.obs.to_vec();
                for row in obs.chunks_exact_mut(self.obs_dim.max(1)) {
                    norm.observation_frozen(row)?;
                }
                let query = PolicyQuery {
                    obs: &obs,
                    ..*query
                };
                self.learner.predict(&query, &mut self.predict_rng)
            }
            None => self.learner.predict(query, &mut self.predict_rng),
        }
    }

    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        let start = [std::mem::replace(&mut self.greedy_episode_start, false)];
        let mut actions = self.predict(&PolicyQuery::greedy(obs, &start))?;
        actions
            .pop()
            .ok_or_else(|| RlError::Invalid("the policy answered no action".into()))
    }

    fn begin_episode(&mut self) {
        self.greedy_episode_start = true;
    }

    fn make_env(&self) -> Result<Box<dyn Env>> {
        self.source.make()
    }

    fn env_agents(&self) -> Option<&drl_envs::multi_agent::AgentLayout> {
        self.envs.envs().first().and_then(|env| env.agents())
    }

    /// Writes the networks, optimizers, counters and normalisation
    /// statistics, and beside them the run state and the replay buffer
    /// ([`crate::run_state`]).
    fn save(&mut self, path: &Path) -> Result<()> {
        self.save_checkpoint(path)
    }

    /// Restores what [`Agent::save`] wrote: the run continues as if it had
    /// not stopped when the run state is there and the envs can be
    /// snapshot; otherwise (see [`Agent::resume_note`]) the envs start
    /// fresh episodes, or the replay buffer refills.
    fn load(&mut self, path: &Path) -> Result<()> {
        self.load_checkpoint(path)
    }

    fn save_policy(&mut self, path: &Path) -> Result<()> {
        self.save_weights(path)
    }

    fn bind_to_run(&mut self, run_id: &str) {
        self.run_id = Some(run_id.to_string());
    }

    fn resume_note(&self) -> Option<String> {
        self.resume_note.clone()
    }

    fn grid_policy(&self) -> Option<GridPolicy> {
        self.learner.grid_policy()
    }
}
