//! MADDPG's replay buffer of joint transitions.

use crate::buffers::{Batch, ReplayBuffer, Transition};
use crate::learner::StepBatch;
use drl_envs::multi_agent::AgentLayout;

/// MADDPG's replay: joint transitions in a [`ReplayBuffer`] (observation
/// `[o₁ … o_K | x]`, action `[a₁ … a_K]`), each agent's reward beside it
/// in a ring of the same slots.
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct JointReplay {
    pub(super) buffer: ReplayBuffer,
    rewards: Vec<f32>,
    num_agents: usize,
    pub(super) width: usize,
    #[serde(skip)]
    transition: Vec<f32>,
    #[serde(skip)]
    next: Vec<f32>,
}

impl JointReplay {
    pub(super) fn new(capacity: usize, layout: &AgentLayout, width: usize) -> JointReplay {
        let obs = layout.num_agents * layout.local_width + layout.state_dim;
        JointReplay {
            buffer: ReplayBuffer::new(capacity, obs, layout.num_agents * width),
            rewards: vec![0.0; capacity.max(1) * layout.num_agents],
            num_agents: layout.num_agents,
            width,
            transition: Vec::with_capacity(obs),
            next: Vec::with_capacity(obs),
        }
    }

    /// `[o₁ … o_K | x]` of env `e` of the joint batch `obs`, into `out`.
    pub(super) fn joint_obs(layout: &AgentLayout, obs: &[f32], e: usize, out: &mut Vec<f32>) {
        let (row, k) = (layout.row_dim(), layout.num_agents);
        let env = &obs[e * k * row..(e + 1) * k * row];
        out.clear();
        for agent in env.chunks_exact(row) {
            out.extend_from_slice(&agent[layout.local()]);
        }
        // The state from a live agent's row (a gone agent's row is zeros).
        let live = env
            .chunks_exact(row)
            .find(|r| r[layout.agent_id()].contains(&1.0));
        match live {
            Some(r) => out.extend_from_slice(&r[layout.state()]),
            None => out.extend(std::iter::repeat_n(0.0, layout.state_dim)),
        }
    }

    /// Stores every env's joint transition of `step`.
    pub(super) fn push(
        &mut self,
        layout: &AgentLayout,
        step: &StepBatch<'_>,
        actions: &[f32],
        gamma: f32,
    ) {
        let (k, w) = (self.num_agents, self.width);
        for e in 0..step.num_envs() {
            JointReplay::joint_obs(layout, step.obs, e, &mut self.transition);
            JointReplay::joint_obs(layout, step.real_next_obs, e, &mut self.next);
            let action = &actions[e * k * w..(e + 1) * k * w];
            let (terminated, truncated) = (step.terminated[e], step.truncated[e]);
            let slot = self.buffer.push(Transition {
                obs: &self.transition,
                action,
                // Each agent's reward is in the ring beside it.
                reward: 0.0,
                next_obs: &self.next,
                terminated,
                truncated,
                discount: gamma,
                next_mask: None,
            });
            for (out, &r) in self.rewards[slot * k..(slot + 1) * k]
                .iter_mut()
                .zip(&step.agent_rewards[e * k..])
            {
                *out = r as f32;
            }
        }
    }

    pub(super) fn len(&self) -> usize {
        self.buffer.len()
    }

    /// Agent `i`'s reward of sampled transition `row`.
    pub(super) fn reward(&self, batch: &Batch, row: usize, i: usize) -> f32 {
        self.rewards[batch.indices[row] * self.num_agents + i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// A stored joint observation is every agent's own columns in
        /// agent order, then the state from a live agent's row (a gone
        /// agent's row is all zeros).
        #[test]
        fn joint_observations_are_every_own_observation_then_the_state(
            k in 1usize..5, local in 1usize..5, state in 1usize..6, gone in 0usize..5,
        ) {
            let layout = AgentLayout::uniform(k, local, state, 1);
            let row = layout.row_dim();
            let mut obs = vec![0.0f32; 2 * k * row];
            for e in 0..2 {
                for a in 0..k {
                    let r = &mut obs[(e * k + a) * row..(e * k + a + 1) * row];
                    if a == gone {
                        continue;
                    }
                    for c in layout.local() {
                        r[c] = (100 * e + 10 * a + c) as f32;
                    }
                    r[layout.local_width + a] = 1.0;
                    for (i, c) in layout.state().enumerate() {
                        r[c] = (1000 + 100 * e + i) as f32;
                    }
                }
            }
            let mut out = Vec::new();
            JointReplay::joint_obs(&layout, &obs, 1, &mut out);
            prop_assert_eq!(out.len(), k * local + state);
            for a in 0..k {
                for c in 0..local {
                    let want = if a == gone { 0.0 } else { (100 + 10 * a + c) as f32 };
                    prop_assert_eq!(out[a * local + c], want);
                }
            }
            let live = (0..k).any(|a| a != gone);
            for i in 0..state {
                let want = if live { (1100 + i) as f32 } else { 0.0 };
                prop_assert_eq!(out[k * local + i], want);
            }
        }
    }
}
