//! The value-based agents' math against PyTorch/NumPy references: every case
//! of every `rl_math` document (`rl_math.json`, found by its `"format"`
//! field) under the fixtures dir (`DRL_FIXTURES_DIR`) for
//! DQN and Double-DQN targets, the TD loss and its gradient, n-step targets
//! and prioritized-replay weights.

mod common;

use common::{
    assert_close_f64, fixture_docs, fixtures_dir, indices, section_cases, skip_or_fail, tensor,
};
use drl::autograd::Tape;
use drl::rl::buffers::{PrioritizedReplayBuffer, PrioritySettings, Transition};
use drl::rl::targets::{double_dqn_targets, dqn_targets, nstep_targets};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The sections of the `rl_math` documents this suite checks.
const SECTIONS: [&str; 3] = ["dqn_targets", "nstep", "per_weights"];

/// The `section` cases of every `rl_math` document (`"format": "rl_math"`,
/// whatever the file is called). None: a note if the documents hold another
/// section of this suite, a failure if they hold none.
fn cases_or_skip<'a>(docs: &'a [(PathBuf, Value)], section: &str) -> Vec<(&'a Path, &'a Value)> {
    let cases = section_cases(docs, section);
    if cases.is_empty() {
        skip_or_fail(
            &fixtures_dir(),
            &format!("rl_math `{section}` cases"),
            SECTIONS.iter().any(|s| !section_cases(docs, s).is_empty()),
        );
    }
    cases
}

#[test]
fn dqn_and_double_dqn_targets_and_the_td_loss() {
    let docs = fixture_docs("rl_math");
    for (_, case) in cases_or_skip(&docs, "dqn_targets") {
        let name = case["name"].as_str().unwrap();
        let gamma = case["gamma"].as_f64().unwrap();
        let rewards = tensor(&case["rewards"]);
        let terminated = tensor(&case["terminated"]);
        let discounts = vec![gamma; rewards.numel()];
        let (qt, qo) = (
            tensor(&case["q_target_next"]),
            tensor(&case["q_online_next"]),
        );
        let mut y = vec![0.0; rewards.numel()];
        dqn_targets(
            rewards.data(),
            terminated.data(),
            &discounts,
            qt.data(),
            &mut y,
        );
        assert_close_f64(
            &format!("{name} dqn"),
            &y,
            tensor(&case["dqn_target"]).data(),
        );
        let mut yd = vec![0.0; rewards.numel()];
        double_dqn_targets(
            rewards.data(),
            terminated.data(),
            &discounts,
            qt.data(),
            qo.data(),
            &mut yd,
        );
        assert_close_f64(
            &format!("{name} double"),
            &yd,
            tensor(&case["double_dqn_target"]).data(),
        );
        let argmax = qo.argmax(1).unwrap();
        assert_eq!(
            argmax,
            indices(&case["online_argmax_next"]),
            "{name} argmax"
        );

        // td_loss = mse(Q(s).gather(1, a), y) with y constant; its gradient in Q(s).
        let mut tape = Tape::<f64>::new();
        let q = tape.param(&tensor(&case["q_online_current"]));
        let taken = tape.gather(q, 1, &indices(&case["actions"])).unwrap();
        let taken = tape.reshape(taken, &[-1]).unwrap();
        let target = tape.leaf(&[y.len()], &y, false).unwrap();
        let loss = tape.mse_loss(taken, target).unwrap();
        let got = tape.value(loss).unwrap().data()[0];
        assert_close_f64(
            &format!("{name} td_loss"),
            &[got],
            &[case["td_loss"].as_f64().unwrap()],
        );
        tape.backward(loss).unwrap();
        assert_close_f64(
            &format!("{name} grad"),
            tape.grad(q).unwrap(),
            tensor(&case["grad_q_online_current"]).data(),
        );
    }
}

#[test]
fn n_step_targets() {
    let docs = fixture_docs("rl_math");
    for (_, case) in cases_or_skip(&docs, "nstep") {
        let name = case["name"].as_str().unwrap();
        let rewards = tensor(&case["rewards"]);
        let terminated: Vec<bool> = tensor(&case["terminated"])
            .data()
            .iter()
            .map(|&t| t != 0.0)
            .collect();
        let next_values = tensor(&case["next_values"]);
        let n = case["n"].as_u64().unwrap() as usize;
        let mut out = vec![0.0; rewards.numel()];
        nstep_targets(
            rewards.data(),
            &terminated,
            next_values.data(),
            n,
            case["gamma"].as_f64().unwrap(),
            &mut out,
        );
        assert_close_f64(name, &out, tensor(&case["targets"]).data());
    }
}

#[test]
fn prioritized_replay_probabilities_and_weights() {
    let docs = fixture_docs("rl_math");
    for (_, case) in cases_or_skip(&docs, "per_weights") {
        let name = case["name"].as_str().unwrap();
        let priorities = tensor(&case["priorities"]);
        let (alpha, beta) = (
            case["alpha"].as_f64().unwrap(),
            case["beta"].as_f64().unwrap(),
        );
        let n = priorities.numel();
        let settings = PrioritySettings {
            alpha,
            beta_start: beta,
            epsilon: 0.0,
        };
        let mut per = PrioritizedReplayBuffer::new(n, 1, 1, settings);
        for _ in 0..n {
            per.push(Transition {
                obs: &[0.0],
                action: &[0.0],
                reward: 0.0,
                next_obs: &[0.0],
                terminated: false,
                truncated: false,
                discount: 0.99,
                next_mask: None,
            });
        }
        let slots: Vec<usize> = (0..n).collect();
        let errors: Vec<f32> = priorities.data().iter().map(|&p| p as f32).collect();
        per.update_priorities(&slots, &errors);
        // The fixture's priorities are f64; ours pass through f32 TD errors,
        // so compare at f32 precision.
        let probabilities: Vec<f64> = slots.iter().map(|&i| per.probability(i)).collect();
        common::assert_close(
            &format!("{name} P"),
            &probabilities,
            tensor(&case["probabilities"]).data(),
            1e-6,
            1e-9,
        );
        let weights: Vec<f64> = slots
            .iter()
            .map(|&i| per.importance_weight(i, beta))
            .collect();
        common::assert_close(
            &format!("{name} w"),
            &weights,
            tensor(&case["weights"]).data(),
            1e-6,
            1e-9,
        );
        let sampled: Vec<f64> = indices(&case["sample_indices"])
            .iter()
            .map(|&i| weights[i])
            .collect();
        common::assert_close(
            &format!("{name} sampled"),
            &sampled,
            tensor(&case["sample_weights_max_over_all"]).data(),
            1e-6,
            1e-9,
        );
    }
}
