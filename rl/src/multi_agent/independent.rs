//! Independent learners: any single-agent [`Learner`] run on every agent of
//! a multi-agent env, with one network for all agents (parameter sharing)
//! or one per agent.
//!
//! The envs are [`JointEnv`](drl_envs::JointEnv)s, whose batch of N envs
//! `[N, K·row]` is the batch of N·K agent rows (see
//! [`AgentLayout`]). [`Independent`] hands each inner learner the rows it
//! owns, cut to the columns it reads ([`Inputs`]), with each agent's own
//! reward and the env's flags:
//!
//! * **shared**: one learner over all N·K rows, which it takes for N·K envs
//!   (its counters then count agent steps: K per env step); the one-hot
//!   agent id is among its inputs, so one network can still act
//!   differently per agent;
//! * **separate**: K learners, learner k over the N rows of agent k.

pub use super::agent_view::{layout_of, AgentSpaces, Inputs};
use crate::agent::PolicyAction;
use crate::error::{Result, RlError};
use crate::learner::{ActionBatch, Context, Learner, LoopShape, Metrics, PolicyQuery, StepBatch};
use crate::persist::Persist;
use drl_envs::multi_agent::AgentLayout;
use drl_nn::init::Rng;

/// Single-agent learners on the agents of a multi-agent env (see the
/// module doc).
pub struct Independent<L> {
    algo: &'static str,
    config: toml::Table,
    layout: AgentLayout,
    num_envs: usize,
    columns: Vec<usize>,
    learners: Vec<L>,
    /// `agent_name.` + each part's prefix, per separate learner.
    prefixes: Vec<Vec<String>>,
    discrete: bool,
    scratch: Scratch,
}

/// What one inner learner's call is given, reused.
#[derive(Default)]
struct Scratch {
    /// Each inner learner's inputs of the last act, which its observe
    /// takes again (the trainer hands observe the observations it acted on).
    obs: Vec<Vec<f32>>,
    next_obs: Vec<f32>,
    real_next_obs: Vec<f32>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    actions: ActionBatch,
}

impl<L: Learner> Independent<L> {
    /// `learners` (one, shared by all agents, or one per agent) on
    /// `num_envs` joint envs of `layout`, reading the row `columns`;
    /// `config` is the algorithm's whole config, serialized.
    pub fn new(
        (algo, config): (&'static str, toml::Table),
        layout: &AgentLayout,
        num_envs: usize,
        columns: Vec<usize>,
        mut learners: Vec<L>,
        discrete: bool,
    ) -> Result<Independent<L>> {
        if learners.len() != 1 && learners.len() != layout.num_agents {
            return Err(RlError::Config {
                key: "parameter_sharing".into(),
                message: format!(
                    "{} learners for {} agents: give one (shared) or one per agent",
                    learners.len(),
                    layout.num_agents
                ),
            });
        }
        let prefixes = if learners.len() == 1 {
            Vec::new()
        } else {
            learners
                .iter_mut()
                .zip(&layout.names)
                .map(|(l, name)| {
                    l.persist()
                        .networks
                        .iter()
                        .map(|p| format!("{name}.{}", p.prefix))
                        .collect()
                })
                .collect()
        };
        Ok(Independent {
            algo,
            config,
            layout: layout.clone(),
            num_envs,
            columns,
            learners,
            prefixes,
            discrete,
            scratch: Scratch::default(),
        })
    }

    /// Whether one learner acts for every agent.
    pub fn shared(&self) -> bool {
        self.learners.len() == 1
    }

    /// The inner learners (one if shared, else one per agent).
    pub fn learners(&self) -> &[L] {
        &self.learners
    }

    /// The rows inner learner `j` owns, in its batch order.
    fn rows(&self, j: usize) -> Rows {
        Rows {
            shared: self.shared(),
            num_envs: self.num_envs,
            num_agents: self.layout.num_agents,
            learner: j,
        }
    }

    /// Env steps count as this many steps of an inner learner.
    fn scale(&self) -> u64 {
        if self.shared() {
            self.layout.num_agents as u64
        } else {
            1
        }
    }

    /// The inner learners' counters (the multi-agent envs do not mask).
    fn inner(&self, ctx: &Context<'_>) -> Context<'static> {
        let s = self.scale();
        Context {
            global_step: ctx.global_step * s,
            run_length: ctx.run_length * s,
            episodes: ctx.episodes * s,
            masks: None,
        }
    }
}

/// The rows of the `[N·K, row]` batch one inner learner owns: all of them
/// when shared, else agent `learner`'s row of every env.
#[derive(Debug, Clone, Copy)]
struct Rows {
    shared: bool,
    num_envs: usize,
    num_agents: usize,
    learner: usize,
}

impl Rows {
    fn iter(self) -> impl Iterator<Item = usize> {
        let Rows {
            shared,
            num_envs: n,
            num_agents: k,
            learner: j,
        } = self;
        (0..if shared { n * k } else { n }).map(move |i| if shared { i } else { i * k + j })
    }
}

/// Appends the `columns` of each of `rows` of the `[rows, row_dim]` batch `src`.
fn gather(
    src: &[f32],
    row_dim: usize,
    rows: impl Iterator<Item = usize>,
    columns: &[usize],
    out: &mut Vec<f32>,
) {
    out.clear();
    for r in rows {
        let row = &src[r * row_dim..(r + 1) * row_dim];
        out.extend(columns.iter().map(|&c| row[c]));
    }
}

impl<L: Learner> Learner for Independent<L> {
    fn algo(&self) -> &'static str {
        self.algo
    }
    fn config(&self) -> Result<toml::Table> {
        Ok(self.config.clone())
    }
    fn shape(&self) -> LoopShape {
        let inner = self.learners[0].shape();
        LoopShape {
            num_envs: self.num_envs,
            steps_per_cycle: (inner.steps_per_cycle / self.scale()).max(1),
            normalization: inner.normalization,
            takes_masks: false,
        }
    }

    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let (k, w) = (self.layout.num_agents, self.layout.action_width);
        let inner = self.inner(ctx);
        let row_dim = self.layout.row_dim();
        if self.discrete {
            actions.discrete.resize(self.num_envs * k, 0);
        } else {
            actions.continuous.resize(self.num_envs * k * w, 0.0);
        }
        for j in 0..self.learners.len() {
            let rows = self.rows(j);
            let s = &mut self.scratch;
            s.obs.resize_with(self.learners.len(), Vec::new);
            gather(obs, row_dim, rows.iter(), &self.columns, &mut s.obs[j]);
            self.learners[j].act(&s.obs[j], &inner, &mut s.actions)?;
            for (i, r) in rows.iter().enumerate() {
                if self.discrete {
                    actions.discrete[r] = s.actions.discrete[i];
                } else {
                    actions.continuous[r * w..(r + 1) * w]
                        .copy_from_slice(&s.actions.continuous[i * w..(i + 1) * w]);
                }
            }
        }
        Ok(())
    }

    fn observe(&mut self, step: &StepBatch<'_>, ctx: &Context) -> Result<()> {
        let k = self.layout.num_agents;
        let inner = self.inner(ctx);
        let row_dim = self.layout.row_dim();
        for j in 0..self.learners.len() {
            let rows = self.rows(j);
            let s = &mut self.scratch;
            let columns = &self.columns;
            if s.obs.len() != self.learners.len() {
                // No act before this observe (not the trainer's order).
                s.obs.resize_with(self.learners.len(), Vec::new);
                gather(step.obs, row_dim, rows.iter(), columns, &mut s.obs[j]);
            }
            gather(
                step.next_obs,
                row_dim,
                rows.iter(),
                columns,
                &mut s.next_obs,
            );
            gather(
                step.real_next_obs,
                row_dim,
                rows.iter(),
                columns,
                &mut s.real_next_obs,
            );
            s.rewards.clear();
            s.rewards.extend(rows.iter().map(|r| step.agent_rewards[r]));
            s.terminated.clear();
            s.terminated
                .extend(rows.iter().map(|r| step.terminated[r / k]));
            s.truncated.clear();
            s.truncated
                .extend(rows.iter().map(|r| step.truncated[r / k]));
            let batch = StepBatch {
                obs: &s.obs[j],
                rewards: &s.rewards,
                terminated: &s.terminated,
                truncated: &s.truncated,
                real_next_obs: &s.real_next_obs,
                next_obs: &s.next_obs,
                agent_rewards: &[],
                next_masks: None,
            };
            self.learners[j].observe(&batch, &inner)?;
        }
        Ok(())
    }

    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let inner = self.inner(ctx);
        for learner in &mut self.learners {
            learner.update(&inner, metrics)?;
        }
        Ok(())
    }

    /// Each agent's action from its own learner (or the shared one) on its
    /// own columns, joined.
    fn predict(&mut self, query: &PolicyQuery<'_>, rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let row_dim = self.layout.row_dim();
        let k = self.layout.num_agents;
        let mut out = Vec::new();
        for (obs, episode_start) in query.rows(self.algo, k * row_dim, true)? {
            let (mut indices, mut values) = (Vec::new(), Vec::new());
            for agent in 0..k {
                let j = if self.shared() { 0 } else { agent };
                let s = &mut self.scratch;
                gather(
                    obs,
                    row_dim,
                    std::iter::once(agent),
                    &self.columns,
                    &mut s.next_obs,
                );
                let start = [episode_start];
                let one = PolicyQuery {
                    obs: &s.next_obs,
                    episode_start: &start,
                    ..*query
                };
                match self.learners[j].predict(&one, rng)?.pop() {
                    Some(PolicyAction::Discrete(a)) => indices.push(a),
                    Some(PolicyAction::Continuous(v)) => values.extend_from_slice(&v),
                    Some(PolicyAction::MultiDiscrete(v)) => indices.extend_from_slice(&v),
                    None => {}
                }
            }
            out.push(if self.discrete {
                PolicyAction::MultiDiscrete(indices)
            } else {
                PolicyAction::Continuous(values)
            });
        }
        Ok(out)
    }

    /// Each learner's, its networks under its agent's prefixes (a shared
    /// learner's as they are).
    fn persist(&mut self) -> Persist<'_> {
        let mut all = Persist::new();
        for (j, learner) in self.learners.iter_mut().enumerate() {
            let mut inner = learner.persist();
            if let Some(prefixes) = self.prefixes.get(j) {
                for (part, prefix) in inner.networks.iter_mut().zip(prefixes) {
                    part.prefix = prefix;
                }
            }
            all = all.with(inner);
        }
        all
    }

    fn loaded(&mut self, ctx: &Context) -> Result<()> {
        let inner = self.inner(ctx);
        self.learners
            .iter_mut()
            .try_for_each(|learner| learner.loaded(&inner))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Whatever the layout, an inner learner's inputs are its agent's
        /// own columns, then (when asked) the one-hot id, then the global
        /// state, for exactly the rows it owns.
        #[test]
        fn inner_inputs_are_the_owned_rows_own_id_and_state_columns(
            k in 1usize..5, local in 1usize..6, state in 0usize..8, n in 1usize..4,
            agent_id: bool, with_state: bool, shared: bool,
        ) {
            let l = AgentLayout::uniform(k, local, state, 1);
            let row = l.row_dim();
            // Each cell holds its (row, column) so a gathered value says where it came from.
            let joint: Vec<f32> = (0..n * k * row).map(|i| i as f32).collect();
            let inputs = Inputs { agent_id, state: with_state };
            let columns = inputs.columns(&l);
            let width = local + if agent_id { k } else { 0 } + if with_state { state } else { 0 };
            prop_assert_eq!(columns.len(), width);
            for j in 0..if shared { 1 } else { k } {
                let rows = Rows { shared, num_envs: n, num_agents: k, learner: j };
                let mut out = Vec::new();
                gather(&joint, row, rows.iter(), &columns, &mut out);
                let owned: Vec<usize> = rows.iter().collect();
                prop_assert_eq!(owned.len(), if shared { n * k } else { n });
                for (i, &r) in owned.iter().enumerate() {
                    if !shared {
                        prop_assert_eq!(r % k, j, "separate learner {} owns its agent's rows", j);
                    }
                    let got = &out[i * width..(i + 1) * width];
                    let mut want: Vec<f32> = l.local().map(|c| (r * row + c) as f32).collect();
                    if agent_id {
                        want.extend(l.agent_id().map(|c| (r * row + c) as f32));
                    }
                    if with_state {
                        want.extend(l.state().map(|c| (r * row + c) as f32));
                    }
                    prop_assert_eq!(got, &want[..]);
                }
            }
        }
    }
}
