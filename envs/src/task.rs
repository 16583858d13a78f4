//! The reward and termination rules of registered envs, as functions of
//! observations: what a planner needs to score an imagined trajectory
//! without stepping the env. PETS (Chua et al. 2018) assumes the reward is
//! known and learns only the dynamics; [`task_rules`] gives that knowledge
//! for the envs whose observation carries everything the rule reads.
//!
//! * `Pendulum-v1`: r(s, a) = −(θ² + 0.1·θ̇² + 0.001·u²), θ = atan2(sin θ,
//!   cos θ) read off the observation, u the torque clipped to [−2, 2]; never
//!   terminates.
//! * `CartPole-v1`: r = 1 per step, the terminating one included;
//!   terminated when |x| > 2.4 or |θ| > 12° in the next observation.
//! * `MountainCarContinuous-v0`: r = 100·𝟙(terminated) − 0.1·u²; terminated
//!   when the next position ≥ 0.45 with velocity ≥ 0.
//!
//! Each rule sits beside its env's constants ([`crate::classic`]); a test
//! replays random episodes and checks that the rules give what the env's
//! own step gave.

/// The reward r(s, a, s′) of one transition, from the observation s, the
/// action a in the env's own units (one value per component; a discrete
/// action as its index) and the next observation s′.
pub type RewardRule = fn(obs: &[f32], action: &[f32], next_obs: &[f32]) -> f64;

/// Whether the next observation s′ is terminal.
pub type TerminationRule = fn(next_obs: &[f32]) -> bool;

/// An env's reward and termination rules.
#[derive(Debug, Clone, Copy)]
pub struct TaskRules {
    /// The reward of a transition.
    pub reward: RewardRule,
    /// Whether an observation is terminal (`None`: the env never
    /// terminates).
    pub terminated: Option<TerminationRule>,
}

/// The rules of the registered env `id`, where they are known.
pub fn task_rules(id: &str) -> Option<TaskRules> {
    use crate::classic::{cartpole, mountain_car_continuous, pendulum};
    match id {
        "Pendulum-v1" => Some(TaskRules {
            reward: pendulum::reward_rule,
            terminated: None,
        }),
        "CartPole-v1" => Some(TaskRules {
            reward: |_, _, _| 1.0,
            terminated: Some(cartpole::termination_rule),
        }),
        "MountainCarContinuous-v0" => Some(TaskRules {
            reward: mountain_car_continuous::reward_rule,
            terminated: Some(mountain_car_continuous::termination_rule),
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{make, Action};

    /// Steps `id` with `policy` from a few seeds and checks every reward and
    /// termination against the rules; returns how many steps terminated.
    fn replay(id: &str, policy: impl Fn(&[f32], usize) -> Vec<f32>) -> usize {
        let rules = task_rules(id).unwrap();
        let mut env = make(id).unwrap();
        let discrete = matches!(env.action_space(), crate::Space::Discrete { .. });
        let mut terminations = 0;
        for seed in 0..4 {
            let mut obs = vec![0.0; env.obs_dim()];
            env.reset(Some(seed), &mut obs).unwrap();
            for t in 0..1000 {
                let action = policy(&obs, t);
                let before = obs.clone();
                let step = if discrete {
                    env.step(Action::Discrete(action[0] as usize), &mut obs)
                } else {
                    env.step(Action::Continuous(&action), &mut obs)
                }
                .unwrap();
                let reward = (rules.reward)(&before, &action, &obs);
                assert!(
                    (reward - step.reward).abs() <= 1e-5 * (1.0 + step.reward.abs()),
                    "{id} seed {seed} step {t}: rule {reward} vs env {}",
                    step.reward
                );
                let terminated = rules.terminated.is_some_and(|rule| rule(&obs));
                assert_eq!(terminated, step.terminated, "{id} seed {seed} step {t}");
                terminations += usize::from(step.terminated);
                if step.terminated || step.truncated {
                    break;
                }
            }
        }
        terminations
    }

    #[test]
    fn pendulum_rewards_follow_from_observations_and_clipped_torques() {
        replay("Pendulum-v1", |_, t| vec![(t % 11) as f32 * 0.5 - 2.5]);
    }

    #[test]
    fn cartpole_terminations_follow_from_observations() {
        let ended = replay("CartPole-v1", |_, t| vec![((t / 3) % 2) as f32]);
        assert_eq!(ended, 4);
    }

    #[test]
    fn mountain_car_reaches_its_goal_by_the_rules() {
        // Push along the velocity: the car pumps energy and reaches the goal.
        let ended = replay("MountainCarContinuous-v0", |obs, _| {
            vec![if obs[1] >= 0.0 { 1.0 } else { -1.0 }]
        });
        assert_eq!(ended, 4);
    }

    #[test]
    fn unknown_envs_have_no_rules() {
        assert!(task_rules("Acrobot-v1").is_none());
        assert!(task_rules("nope").is_none());
    }
}
