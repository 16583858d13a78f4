//! The sum tree behind prioritized replay, as properties.

use drl_nn::init::{rng, uniform01};
use drl_rl::buffers::{Batch, PrioritizedReplayBuffer, PrioritySettings, SumTree, Transition};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// After any sequence of updates the root is the sum of the leaves and
    /// the min tree the smallest leaf.
    #[test]
    fn the_total_is_the_sum_of_the_leaves(
        capacity in 1usize..50,
        updates in prop::collection::vec((0usize..50, 0.0f64..10.0), 1..200),
    ) {
        let mut tree = SumTree::new(capacity);
        let mut leaves = vec![None; capacity];
        for (i, p) in updates {
            let i = i % capacity;
            tree.set(i, p);
            leaves[i] = Some(p);
        }
        let total: f64 = leaves.iter().flatten().sum();
        prop_assert!((tree.total() - total).abs() <= 1e-9 * total.max(1.0));
        let min = leaves.iter().flatten().copied().fold(f64::INFINITY, f64::min);
        prop_assert_eq!(tree.min(), min);
        for (i, p) in leaves.iter().enumerate() {
            prop_assert_eq!(tree.get(i), p.unwrap_or(0.0));
        }
    }

    /// `find` returns the leaf whose prefix-sum interval holds the mass.
    #[test]
    fn find_walks_prefix_sums(priorities in prop::collection::vec(0.01f64..5.0, 1..40), u in 0.0f64..1.0) {
        let mut tree = SumTree::new(priorities.len());
        for (i, &p) in priorities.iter().enumerate() {
            tree.set(i, p);
        }
        let mass = u * tree.total();
        let i = tree.find(mass);
        let before: f64 = priorities[..i].iter().sum();
        prop_assert!(before <= mass + 1e-9 && mass <= before + priorities[i] + 1e-9);
    }
}

/// Sampling frequencies follow the priorities (chi-square test, 0.1% level).
#[test]
fn sampling_is_proportional_to_priority() {
    let priorities = [1.0, 2.0, 3.0, 4.0, 10.0];
    let mut tree = SumTree::new(priorities.len());
    for (i, &p) in priorities.iter().enumerate() {
        tree.set(i, p);
    }
    let mut r = rng(11);
    let n = 100_000;
    let mut counts = [0.0; 5];
    for _ in 0..n {
        counts[tree.find(uniform01(&mut r) * tree.total())] += 1.0;
    }
    let total: f64 = priorities.iter().sum();
    let chi2: f64 = counts
        .iter()
        .zip(&priorities)
        .map(|(&c, &p)| {
            let expected = n as f64 * p / total;
            (c - expected).powi(2) / expected
        })
        .sum();
    // The 99.9th percentile of chi-square with 4 degrees of freedom is 18.47.
    assert!(chi2 < 18.47, "chi-square {chi2} for counts {counts:?}");
}

/// With α = 0 prioritized replay is uniform: every weight is 1.
#[test]
fn alpha_zero_gives_unit_weights() {
    let settings = PrioritySettings {
        alpha: 0.0,
        beta_start: 0.4,
        epsilon: 1e-6,
    };
    let mut per = PrioritizedReplayBuffer::new(16, 2, 1, settings);
    for k in 0..16 {
        per.push(Transition {
            obs: &[k as f32, 0.0],
            action: &[0.0],
            reward: 1.0,
            next_obs: &[0.0, 0.0],
            terminated: false,
            truncated: false,
            discount: 0.99,
            next_mask: None,
        });
    }
    per.update_priorities(&[0, 3, 5], &[10.0, 0.001, 3.0]);
    let mut batch = Batch::default();
    per.sample(32, 0.4, &mut rng(5), &mut batch);
    assert!(
        batch.weights.data().iter().all(|&w| w == 1.0),
        "{:?}",
        batch.weights.data()
    );
}
