//! VecNormalize: the statistics and outputs of SB3's `VecNormalize` (bit
//! for bit against values numpy computed with SB3's `RunningMeanStd` and
//! `step_wait` arithmetic), a hand-written reward recurrence, state round
//! trips, the frozen path and bad input.

use drl_envs::wrappers::{NormalizeSettings, VecNormalize, VecNormalizeState};
use drl_envs::EnvError;

/// Step `t`'s observation of env `i`, component `j`: irregular values so
/// that numpy's summation order shows.
fn obs_at(t: usize, i: usize, j: usize) -> f32 {
    (((t * 7919 + i * 104729 + j * 1299709) % 1000) as f64 / 37.0 - 13.0 + t as f64 * 0.013) as f32
}

/// Step `t`'s reward of env `i` (float32 numbers, as SB3's `DummyVecEnv` holds).
fn reward_at(t: usize, i: usize) -> f64 {
    ((t * 31 + i * 17) % 9) as f64 * 0.25 - 1.0
}

fn done_at(t: usize, i: usize) -> bool {
    (t * 3 + i).is_multiple_of(4)
}

fn obs_batch(t: usize, n: usize, d: usize) -> Vec<f32> {
    (0..n)
        .flat_map(|i| (0..d).map(move |j| obs_at(t, i, j)))
        .collect()
}

/// What SB3 computed, as bit patterns (`f64::to_bits`, `f32::to_bits`).
struct Sb3Case {
    num_envs: usize,
    obs_dim: usize,
    steps: usize,
    obs_mean: &'static [u64],
    obs_var: &'static [u64],
    obs_count: u64,
    /// `ret_rms` mean, var and count.
    ret: [u64; 3],
    /// Empty where not recorded.
    returns: &'static [u64],
    last_obs: &'static [u32],
    last_rewards: &'static [u64],
}

/// SB3's `reset()` then `steps` times `step_wait()`, with defaults
/// (`gamma` 0.99, clips 10, epsilon 1e-8) and `training=True`, computed by
/// numpy 2.4 with SB3's `RunningMeanStd` and `VecNormalize` arithmetic on
/// [`obs_at`], [`reward_at`] and [`done_at`]. The cases cover both of
/// numpy's summation orders (row by row for `obs_dim > 1`, pairwise for a
/// single column), the pairwise sum's 8-way blocks (20 values) and its
/// halving (150 values).
const SB3_CASES: &[Sb3Case] = &[
    Sb3Case {
        num_envs: 3,
        obs_dim: 2,
        steps: 6,
        obs_mean: &[0x3fc64a0846b63498, 0xbff4176b01b8067a],
        obs_var: &[0x404a7ad5adfb8cac, 0x404eb21e6ab6a579],
        obs_count: 0x403500068db8bac7,
        ret: [0xbf8d013003356140, 0x3fe310488da3acec, 0x403200068db8bac7],
        returns: &[0x3f747ae147ae1480, 0x3fd0000000000000, 0x0000000000000000],
        last_obs: &[
            0x3ddff181, 0xbf383ffe, 0xbf65a8f3, 0x3fe5bee8, 0x3fe7b7c8, 0x3f5c2f87,
        ],
        last_rewards: &[0x3fe4bacbc7b7fd35, 0x3fd4bacbc7b7fd35, 0x0000000000000000],
    },
    Sb3Case {
        num_envs: 9,
        obs_dim: 1,
        steps: 5,
        obs_mean: &[0x3fe9f1e22e968757],
        obs_var: &[0x404dac209795deb1],
        obs_count: 0x404b000346dc5d64,
        ret: [0xbfa93b493074c2ae, 0x3fde05ad48855a68, 0x4046800346dc5d64],
        returns: &[
            0xbfe0000000000000,
            0x0000000000000000,
            0xbff7cd1b71758e21,
            0x3ff0000000000000,
            0x3fe8000000000000,
            0x0000000000000000,
            0xbf641205bc01a380,
            0xbfefae147ae147ae,
            0xbfd0000000000000,
        ],
        last_obs: &[
            0x3e9b35ff, 0xbf25cacd, 0xbfcc984d, 0x3f758f10, 0x3c0a50a4, 0xbf713c8a, 0x3fcec190,
            0x3f2a1d52, 0xbe9290f5,
        ],
        last_rewards: &[
            0xbfe75c6188140385,
            0xbff18549260f02a4,
            0xbff75c6188140385,
            0x3ff75c6188140385,
            0x3ff18549260f02a4,
            0x3fe75c6188140385,
            0x3fd75c6188140385,
            0x0000000000000000,
            0xbfd75c6188140385,
        ],
    },
    Sb3Case {
        num_envs: 20,
        obs_dim: 1,
        steps: 4,
        obs_mean: &[0x3fe44a9ba1f7572e],
        obs_var: &[0x404e62731699ed99],
        obs_count: 0x40590001a36e2eb2,
        ret: [0x3f7c02a0264484d6, 0x3fde5d375a1e11c9, 0x40540001a36e2eb2],
        returns: &[
            0x0000000000000000,
            0x3fe7aeb1c432ca57,
            0xbfdf851eb851eb84,
            0x0000000000000000,
            0x0000000000000000,
            0xbf64af4f0d844d80,
            0xbfd051eb851eb852,
            0xbff0000000000000,
            0x0000000000000000,
            0x3ff7b8bac710cb2a,
            0x3f747ae147ae1480,
            0x3fd0000000000000,
            0x0000000000000000,
            0x3fe7ae147ae147ae,
            0x3fcf0a3d70a3d708,
            0xbfe8000000000000,
            0x0000000000000000,
            0x3f9460aa64c2f840,
            0x3fe0147ae147ae14,
            0x3fe0000000000000,
        ],
        last_obs: &[
            0x3f19f525, 0xbead2426, 0xbfa38ca6, 0x3f9ff729, 0x3e9ece33, 0xbf21201f, 0xbfc8d3ab,
            0x3f756046, 0x3c9b21b6, 0xbf6bae2a, 0x3fcdacb9, 0x3f2ad23a, 0xbe8b69fc, 0xbf9b1e1b,
            0x3fa865b4, 0x3ec0885d, 0xbf10430a, 0xbfc06521, 0x3f831eae, 0x3dadb115,
        ],
        last_rewards: &[
            0x3ff16bf555fc5fd8,
            0x3fe73a9c72a5d520,
            0x3fd73a9c72a5d520,
            0x0000000000000000,
            0xbfd73a9c72a5d520,
            0xbfe73a9c72a5d520,
            0xbff16bf555fc5fd8,
            0xbff73a9c72a5d520,
            0x3ff73a9c72a5d520,
            0x3ff16bf555fc5fd8,
            0x3fe73a9c72a5d520,
            0x3fd73a9c72a5d520,
            0x0000000000000000,
            0xbfd73a9c72a5d520,
            0xbfe73a9c72a5d520,
            0xbff16bf555fc5fd8,
            0xbff73a9c72a5d520,
            0x3ff73a9c72a5d520,
            0x3ff16bf555fc5fd8,
            0x3fe73a9c72a5d520,
        ],
    },
    Sb3Case {
        num_envs: 150,
        obs_dim: 1,
        steps: 3,
        obs_mean: &[0x3fe1a20caab1cd85],
        obs_var: &[0x404e5b26270b2312],
        obs_count: 0x4082c000346dc5d6,
        ret: [0xbf741e1472fc4278, 0x3fde1b48b3794a40, 0x407c200068db8bac],
        returns: &[],
        last_obs: &[],
        last_rewards: &[],
    },
    Sb3Case {
        num_envs: 150,
        obs_dim: 3,
        steps: 3,
        obs_mean: &[0x3fe1a20cc2b1cd41, 0x3fdbc5405a5917a3, 0x3fdcec75671fa213],
        obs_var: &[0x404e5b25fe168923, 0x404e34fa03f7b361, 0x404e9d8e998009c3],
        obs_count: 0x4082c000346dc5d6,
        ret: [0xbf741e1472fc4278, 0x3fde1b48b3794a40, 0x407c200068db8bac],
        returns: &[],
        last_obs: &[],
        last_rewards: &[],
    },
];

/// Runs SB3's `reset` and `steps` calls of `step_wait` through `norm`; the
/// last normalised observations and rewards.
fn run_like_sb3(norm: &mut VecNormalize, steps: usize) -> (Vec<f32>, Vec<f64>) {
    let (n, d) = (norm.num_envs(), norm.obs_dim());
    let mut obs = obs_batch(0, n, d);
    norm.observations(&mut obs, true).unwrap();
    norm.reset_returns();
    let mut rewards = vec![0.0; n];
    for t in 1..=steps {
        obs = obs_batch(t, n, d);
        let raw: Vec<f64> = (0..n).map(|i| reward_at(t, i)).collect();
        let dones: Vec<bool> = (0..n).map(|i| done_at(t, i)).collect();
        norm.observations(&mut obs, true).unwrap();
        norm.rewards(&raw, &dones, &mut rewards, true).unwrap();
    }
    (obs, rewards)
}

fn bits64(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn statistics_and_outputs_match_sb3_bit_for_bit() {
    for case in SB3_CASES {
        let label = format!("{} envs x {} components", case.num_envs, case.obs_dim);
        let mut norm =
            VecNormalize::new(case.obs_dim, case.num_envs, NormalizeSettings::default()).unwrap();
        let (obs, rewards) = run_like_sb3(&mut norm, case.steps);
        let state = norm.state();
        assert_eq!(bits64(&state.obs_mean), case.obs_mean, "{label}: obs mean");
        assert_eq!(bits64(&state.obs_var), case.obs_var, "{label}: obs var");
        assert_eq!(state.obs_count.to_bits(), case.obs_count, "{label}");
        assert_eq!(
            [
                state.ret_mean.to_bits(),
                state.ret_var.to_bits(),
                state.ret_count.to_bits()
            ],
            case.ret,
            "{label}: ret_rms"
        );
        if !case.returns.is_empty() {
            assert_eq!(bits64(&state.returns), case.returns, "{label}: returns");
            let obs_bits: Vec<u32> = obs.iter().map(|o| o.to_bits()).collect();
            assert_eq!(obs_bits, case.last_obs, "{label}: observations");
            assert_eq!(bits64(&rewards), case.last_rewards, "{label}: rewards");
        }
    }
}

#[test]
fn statistics_are_the_mean_and_variance_of_the_samples_and_the_prior() {
    // RunningMeanStd(epsilon=1e-4) starts as 1e-4 pseudo-samples of mean 0
    // and variance 1; merged with the samples, that is mean Σx/(n + 1e-4)
    // and variance (1e-4·(1 + mean²) + Σ(x − mean)²)/(n + 1e-4).
    let (n, d, steps) = (4, 3, 50);
    let mut norm = VecNormalize::new(d, n, NormalizeSettings::default()).unwrap();
    let mut seen: Vec<Vec<f64>> = vec![Vec::new(); d];
    for t in 0..steps {
        let mut obs = obs_batch(t, n, d);
        for (k, &x) in obs.iter().enumerate() {
            seen[k % d].push(x as f64);
        }
        norm.observations(&mut obs, true).unwrap();
    }
    let total = (n * steps) as f64 + 1e-4;
    assert!((norm.obs_count() - total).abs() < 1e-9);
    for (j, samples) in seen.iter().enumerate() {
        let mean = samples.iter().sum::<f64>() / total;
        let m2 = 1e-4 * (1.0 + mean * mean)
            + samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
        let var = m2 / total;
        // Batch moments are float32, as numpy's over float32 observations.
        assert!(
            (norm.obs_mean()[j] - mean).abs() < 1e-5,
            "{j}: {} vs {mean}",
            norm.obs_mean()[j]
        );
        assert!(
            (norm.obs_var()[j] - var).abs() < 1e-5 * var,
            "{j}: {} vs {var}",
            norm.obs_var()[j]
        );
    }
}

#[test]
fn rewards_follow_sb3_recurrence_with_a_done_in_the_middle() {
    let settings = NormalizeSettings {
        gamma: 0.9,
        ..NormalizeSettings::default()
    };
    let mut norm = VecNormalize::new(1, 2, settings).unwrap();
    let steps: [([f64; 2], [bool; 2]); 4] = [
        ([1.0, 2.0], [false, false]),
        ([0.5, -1.0], [true, false]),
        ([3.0, 0.0], [false, false]),
        ([-2.0, 1.5], [false, true]),
    ];
    // By hand: returns = returns·γ + r; ret_rms.update(returns) with the
    // batch mean and population variance of the two returns; the reward is
    // r / sqrt(var + 1e-8) clipped to ±10; then done envs restart at 0.
    let (mut mean, mut var, mut count) = (0.0f64, 1.0f64, 1e-4f64);
    let mut returns = [0.0f64; 2];
    let mut out = [0.0f64; 2];
    for (rewards, dones) in steps {
        for i in 0..2 {
            returns[i] = returns[i] * 0.9 + rewards[i];
        }
        let batch_mean = (returns[0] + returns[1]) / 2.0;
        let batch_var =
            ((returns[0] - batch_mean).powi(2) + (returns[1] - batch_mean).powi(2)) / 2.0;
        let delta = batch_mean - mean;
        let total = count + 2.0;
        mean += delta * 2.0 / total;
        var = (var * count + batch_var * 2.0 + delta * delta * count * 2.0 / total) / total;
        count = total;
        norm.rewards(&rewards, &dones, &mut out, true).unwrap();
        for i in 0..2 {
            let expected = (rewards[i] / (var + 1e-8).sqrt()).clamp(-10.0, 10.0);
            assert!(
                (out[i] - expected).abs() < 1e-12,
                "{} vs {expected}",
                out[i]
            );
            if dones[i] {
                returns[i] = 0.0;
            }
        }
        assert_eq!(norm.returns(), returns);
        assert!((norm.ret_var() - var).abs() < 1e-12);
    }
    // The done in step 2 restarted env 0's return: step 3 saw 3.0, not
    // (0.9 + 0.5)·0.9 + 3.0.
    assert_eq!(norm.state().ret_count, 1e-4 + 8.0);
}

#[test]
fn rewards_are_clipped_and_pass_through_when_reward_normalisation_is_off() {
    let mut norm = VecNormalize::new(1, 1, NormalizeSettings::default()).unwrap();
    let mut out = [0.0];
    // Small returns give a small variance, so a large reward is clipped.
    for _ in 0..20 {
        norm.rewards(&[0.001], &[false], &mut out, true).unwrap();
    }
    norm.rewards(&[1000.0], &[false], &mut out, false).unwrap();
    assert_eq!(out, [10.0]);

    let off = NormalizeSettings {
        reward: false,
        ..NormalizeSettings::default()
    };
    let mut norm = VecNormalize::new(1, 2, off).unwrap();
    let mut out = [0.0; 2];
    norm.rewards(&[5.0, -3.0], &[true, false], &mut out, true)
        .unwrap();
    assert_eq!(out, [5.0, -3.0]);
    // As in SB3, the return statistics still learn.
    assert_eq!(norm.state().ret_count, 2.0 + 1e-4);
    assert_eq!(norm.returns(), [0.0, -3.0]);
}

#[test]
fn observations_are_clipped_and_left_alone_when_observation_normalisation_is_off() {
    let mut norm = VecNormalize::new(2, 1, NormalizeSettings::default()).unwrap();
    for _ in 0..10 {
        norm.observations(&mut [0.5, 0.5], true).unwrap();
    }
    let mut far = [1e6f32, -1e6];
    norm.observation_frozen(&mut far).unwrap();
    assert_eq!(far, [10.0, -10.0]);

    let off = NormalizeSettings {
        obs: false,
        ..NormalizeSettings::default()
    };
    let mut norm = VecNormalize::new(2, 1, off).unwrap();
    let mut obs = [3.0f32, -4.0];
    norm.observations(&mut obs, true).unwrap();
    assert_eq!(obs, [3.0, -4.0]);
    assert_eq!(norm.obs_count(), 1e-4);
}

#[test]
fn the_frozen_path_leaves_the_statistics_alone() {
    let mut norm = VecNormalize::new(2, 3, NormalizeSettings::default()).unwrap();
    run_like_sb3(&mut norm, 4);
    let before = norm.state();
    // Any number of rows: here two final observations.
    let raw = [1.5f32, -2.0, 0.25, 7.0];
    let mut obs = raw;
    norm.observation_frozen(&mut obs).unwrap();
    assert_eq!(norm.state(), before);
    for (k, (&o, &x)) in obs.iter().zip(&raw).enumerate() {
        let j = k % 2;
        let expected = ((x as f64 - before.obs_mean[j]) / (before.obs_var[j] + 1e-8).sqrt())
            .clamp(-10.0, 10.0) as f32;
        assert_eq!(o, expected);
    }
    // `update = false` is the same arithmetic on a whole batch.
    let mut batch = obs_batch(9, 3, 2);
    let mut frozen = batch.clone();
    norm.observations(&mut batch, false).unwrap();
    norm.observation_frozen(&mut frozen).unwrap();
    assert_eq!(batch, frozen);
    assert_eq!(norm.state(), before);
    // Rewards without update leave the statistics alone too, but done envs
    // still restart their returns.
    let mut out = [0.0; 3];
    norm.rewards(&[1.0, 1.0, 1.0], &[true, false, false], &mut out, false)
        .unwrap();
    let after = norm.state();
    assert_eq!(after.ret_var, before.ret_var);
    assert_eq!(after.ret_count, before.ret_count);
    assert_eq!(after.returns[0], 0.0);
    assert_eq!(after.returns[1..], before.returns[1..]);
}

#[test]
fn a_restored_state_resumes_exactly() {
    let mut norm = VecNormalize::new(2, 3, NormalizeSettings::default()).unwrap();
    run_like_sb3(&mut norm, 5);
    let saved = norm.state();
    let mut resumed = VecNormalize::new(2, 3, NormalizeSettings::default()).unwrap();
    resumed.set_state(&saved).unwrap();
    assert_eq!(resumed.state(), saved);
    for t in 6..12 {
        let mut a = obs_batch(t, 3, 2);
        let mut b = a.clone();
        norm.observations(&mut a, true).unwrap();
        resumed.observations(&mut b, true).unwrap();
        assert_eq!(a, b);
        let raw: Vec<f64> = (0..3).map(|i| reward_at(t, i)).collect();
        let dones: Vec<bool> = (0..3).map(|i| done_at(t, i)).collect();
        let (mut ra, mut rb) = ([0.0; 3], [0.0; 3]);
        norm.rewards(&raw, &dones, &mut ra, true).unwrap();
        resumed.rewards(&raw, &dones, &mut rb, true).unwrap();
        assert_eq!(ra, rb);
    }
    assert_eq!(norm.state(), resumed.state());
}

#[test]
fn a_malformed_state_is_refused_and_changes_nothing() {
    let mut norm = VecNormalize::new(2, 3, NormalizeSettings::default()).unwrap();
    run_like_sb3(&mut norm, 2);
    let good = norm.state();
    let cases: Vec<(VecNormalizeState, &str)> = vec![
        (
            VecNormalizeState {
                obs_mean: vec![0.0; 3],
                ..good.clone()
            },
            "wrong obs_mean length",
        ),
        (
            VecNormalizeState {
                obs_var: vec![1.0],
                ..good.clone()
            },
            "wrong obs_var length",
        ),
        (
            VecNormalizeState {
                returns: vec![0.0; 4],
                ..good.clone()
            },
            "wrong returns length",
        ),
        (
            VecNormalizeState {
                obs_mean: vec![f64::NAN, 0.0],
                ..good.clone()
            },
            "NaN mean",
        ),
        (
            VecNormalizeState {
                ret_var: -1.0,
                ..good.clone()
            },
            "negative variance",
        ),
        (
            VecNormalizeState {
                obs_count: 0.0,
                ..good.clone()
            },
            "zero count",
        ),
    ];
    for (state, label) in &cases {
        assert!(norm.set_state(state).is_err(), "{label}");
        assert_eq!(norm.state(), good, "{label}");
    }
    assert!(matches!(
        norm.set_state(&cases[0].0),
        Err(EnvError::WrongLength {
            expected: 2,
            got: 3,
            ..
        })
    ));
}

#[test]
fn non_finite_input_is_an_error_and_changes_nothing() {
    let mut norm = VecNormalize::new(2, 2, NormalizeSettings::default()).unwrap();
    run_like_sb3(&mut norm, 2);
    let before = norm.state();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut batch = [0.5, 1.0, bad, 2.0];
        let copy = batch;
        assert_eq!(
            norm.observations(&mut batch, true),
            Err(EnvError::NonFinite {
                what: "observation batch",
                index: 2
            })
        );
        assert_eq!(batch.map(f32::to_bits), copy.map(f32::to_bits));
        assert!(norm.observation_frozen(&mut batch).is_err());
        assert_eq!(norm.state(), before);
    }
    let mut out = [7.0; 2];
    assert!(matches!(
        norm.rewards(&[1.0, f64::NAN], &[false, true], &mut out, true),
        Err(EnvError::NonFinite { index: 1, .. })
    ));
    assert_eq!(out, [7.0; 2]);
    assert_eq!(norm.state(), before);
    let message = norm
        .observations(&mut [f32::NAN, 0.0, 0.0, 0.0], true)
        .unwrap_err()
        .to_string();
    assert!(message.contains("not finite"), "{message}");
}

#[test]
fn wrong_lengths_and_settings_are_errors() {
    let mut norm = VecNormalize::new(2, 2, NormalizeSettings::default()).unwrap();
    assert!(matches!(
        norm.observations(&mut [0.0; 3], true),
        Err(EnvError::WrongLength {
            expected: 4,
            got: 3,
            ..
        })
    ));
    assert!(norm.observation_frozen(&mut [0.0; 3]).is_err());
    assert!(norm.observation_frozen(&mut []).is_ok());
    let mut out = [0.0; 2];
    assert!(norm
        .rewards(&[0.0], &[false, false], &mut out, true)
        .is_err());
    assert!(norm.rewards(&[0.0; 2], &[false], &mut out, true).is_err());
    assert!(norm
        .rewards(&[0.0; 2], &[false; 2], &mut [0.0; 3], true)
        .is_err());
    assert_eq!(norm.obs_count(), 1e-4);

    let default = NormalizeSettings::default();
    for settings in [
        NormalizeSettings {
            gamma: 1.5,
            ..default
        },
        NormalizeSettings {
            clip_obs: 0.0,
            ..default
        },
        NormalizeSettings {
            clip_reward: f64::NAN,
            ..default
        },
        NormalizeSettings {
            epsilon: -1.0,
            ..default
        },
    ] {
        assert!(matches!(
            VecNormalize::new(2, 2, settings),
            Err(EnvError::InvalidConfig(_))
        ));
    }
    assert!(VecNormalize::new(0, 2, default).is_err());
    assert!(VecNormalize::new(2, 0, default).is_err());
}
