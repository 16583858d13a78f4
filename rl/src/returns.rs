//! Returns and advantages of on-policy rollouts, one place each.
//!
//! * [`returns_to_go`]: Gₜ = rₜ + γ·Gₜ₊₁·(1 − endₜ) for REINFORCE, over one
//!   env's steps, where `episode_ends[t] = 1` marks the last step of an
//!   episode.
//! * [`gae`]: generalised advantage estimation (Schulman et al. 2016,
//!   "High-Dimensional Continuous Control Using Generalized Advantage
//!   Estimation") over time-major `[T, N]` rollouts of N envs, exactly as
//!   CleanRL's `ppo.py`:
//!
//!   δₜ = rₜ + γ·(1 − doneₜ₊₁)·V(sₜ₊₁) − V(sₜ),
//!   Âₜ = δₜ + γλ·(1 − doneₜ₊₁)·Âₜ₊₁,   Rₜ = Âₜ + V(sₜ),
//!
//!   where `dones[t] = 1` means obs[t] is the first observation of a new
//!   episode (the step before it ended one), and `next_value`, `next_done`
//!   belong to the observation after the last step. λ = 1 gives the
//!   Monte-Carlo (or n-step, bootstrapped at the rollout's end) return minus
//!   the value, λ = 0 the TD(0) error.
//! * **Termination vs truncation.** A terminal step has no future: the
//!   bootstrap is zeroed. A step cut by a time limit does have one, but the
//!   auto-reset env already shows the next episode's first observation, so
//!   the value of the *final* observation is folded into that step's reward
//!   with [`bootstrap_truncated`] (rₜ += γ·V(s_final), as SB3 does) and the
//!   step is then treated as an episode end like a termination.
//! * [`normalize`]: (x − mean)/(std + 1e-8) with the unbiased std, PPO's
//!   advantage normalisation and REINFORCE's return normalisation.
//! * [`explained_variance`]: 1 − Var(R − V)/Var(R), a critic diagnostic.
//!
//! Everything is generic over [`Scalar`] (`f32` in training, `f64` in the
//! fixture tests) and writes into caller-provided slices.

use crate::error::{Result, RlError};
use drl_autograd::Scalar;

fn length_error(what: &str, got: usize, want: usize) -> RlError {
    RlError::Config {
        key: what.to_string(),
        message: format!("has {got} elements, expected {want}"),
    }
}

fn check_len(what: &str, got: usize, want: usize) -> Result<()> {
    if got == want {
        Ok(())
    } else {
        Err(length_error(what, got, want))
    }
}

/// Discounted reward-to-go of one env's steps: Gₜ = rₜ + γ·Gₜ₊₁·(1 − endₜ),
/// with G_L = 0 (an unfinished last episode is cut off with 0 — bootstrap
/// it by adding γ·V to its last reward first if it was truncated).
/// `episode_ends[t]` is nonzero when step t was the last of its episode.
pub fn returns_to_go<S: Scalar>(
    rewards: &[S],
    episode_ends: &[S],
    gamma: S,
    out: &mut [S],
) -> Result<()> {
    check_len("episode_ends", episode_ends.len(), rewards.len())?;
    check_len("returns", out.len(), rewards.len())?;
    let mut g = S::ZERO;
    for t in (0..rewards.len()).rev() {
        let not_end = S::ONE - episode_ends[t];
        g = rewards[t] + gamma * g * not_end;
        out[t] = g;
    }
    Ok(())
}

/// The inputs of [`gae`]: a time-major `[T, N]` rollout of N envs.
#[derive(Clone, Copy, Debug)]
pub struct GaeInput<'a, S> {
    /// rₜ per step and env, `[T·N]` (truncation bootstraps already added).
    pub rewards: &'a [S],
    /// V(sₜ), `[T·N]`.
    pub values: &'a [S],
    /// 1 where obs[t] starts a new episode (CleanRL's `dones`), `[T·N]`.
    pub dones: &'a [S],
    /// V of the observation after the last step, `[N]`.
    pub next_value: &'a [S],
    /// Whether that observation starts a new episode, `[N]`.
    pub next_done: &'a [S],
    /// The number of envs N.
    pub num_envs: usize,
    /// Discount γ.
    pub gamma: S,
    /// GAE λ.
    pub lambda: S,
}

/// GAE(λ) advantages and returns (= advantages + values) of a rollout, into
/// `advantages` and `returns` (`[T·N]` each). See the module doc for the
/// recursion and the done convention.
pub fn gae<S: Scalar>(
    input: &GaeInput<'_, S>,
    advantages: &mut [S],
    returns: &mut [S],
) -> Result<()> {
    let n = input.num_envs;
    if n == 0 || !input.rewards.len().is_multiple_of(n) {
        return Err(length_error("rewards", input.rewards.len(), n.max(1)));
    }
    let len = input.rewards.len();
    check_len("values", input.values.len(), len)?;
    check_len("dones", input.dones.len(), len)?;
    check_len("next_value", input.next_value.len(), n)?;
    check_len("next_done", input.next_done.len(), n)?;
    check_len("advantages", advantages.len(), len)?;
    check_len("returns", returns.len(), len)?;
    let steps = len / n;
    let (gamma, gl) = (input.gamma, input.gamma * input.lambda);
    for e in 0..n {
        let mut last = S::ZERO;
        for t in (0..steps).rev() {
            let i = t * n + e;
            let (not_done, next_v) = if t + 1 == steps {
                (S::ONE - input.next_done[e], input.next_value[e])
            } else {
                (S::ONE - input.dones[i + n], input.values[i + n])
            };
            let delta = input.rewards[i] + gamma * next_v * not_done - input.values[i];
            last = delta + gl * not_done * last;
            advantages[i] = last;
            returns[i] = last + input.values[i];
        }
    }
    Ok(())
}

/// Folds the bootstrap of a truncated step into its reward: r + γ·V(s_final).
/// Afterwards the step is an episode end like a termination.
pub fn bootstrap_truncated<S: Scalar>(reward: S, gamma: S, final_value: S) -> S {
    reward + gamma * final_value
}

/// Normalises in place: x ← (x − mean)/(std + 1e-8), with the unbiased
/// (n − 1) standard deviation (as `torch.std`). One element becomes 0
/// (its std is taken as 0), nothing happens to an empty slice.
pub fn normalize<S: Scalar>(x: &mut [S]) {
    let n = x.len();
    if n == 0 {
        return;
    }
    let mean = x.iter().map(|v| v.to_f64()).sum::<f64>() / n as f64;
    let var = if n > 1 {
        x.iter().map(|v| (v.to_f64() - mean).powi(2)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    let denom = var.sqrt() + 1e-8;
    for v in x.iter_mut() {
        *v = S::from_f64((v.to_f64() - mean) / denom);
    }
}

/// 1 − Var(returns − values)/Var(returns) with population variances; NaN
/// when the returns have no variance (as CleanRL reports it).
pub fn explained_variance<S: Scalar>(values: &[S], returns: &[S]) -> f64 {
    let n = values.len().min(returns.len());
    if n == 0 {
        return f64::NAN;
    }
    let var = |f: &dyn Fn(usize) -> f64| {
        let mean = (0..n).map(f).sum::<f64>() / n as f64;
        (0..n).map(|i| (f(i) - mean).powi(2)).sum::<f64>() / n as f64
    };
    let var_y = var(&|i| returns[i].to_f64());
    if var_y == 0.0 {
        return f64::NAN;
    }
    1.0 - var(&|i| returns[i].to_f64() - values[i].to_f64()) / var_y
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // several arrays indexed in step
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A [T, N] rollout with episode starts and a final bootstrap.
    #[derive(Debug, Clone)]
    struct Rollout {
        n: usize,
        rewards: Vec<f64>,
        values: Vec<f64>,
        dones: Vec<f64>,
        next_value: Vec<f64>,
        next_done: Vec<f64>,
    }

    fn rollout() -> impl Strategy<Value = Rollout> {
        (1usize..4, 1usize..12).prop_flat_map(|(n, t)| {
            let len = n * t;
            (
                proptest::collection::vec(-2.0f64..2.0, len),
                proptest::collection::vec(-3.0f64..3.0, len),
                proptest::collection::vec(proptest::bool::weighted(0.2), len),
                proptest::collection::vec(-3.0f64..3.0, n),
                proptest::collection::vec(proptest::bool::weighted(0.2), n),
            )
                .prop_map(move |(rewards, values, dones, next_value, next_done)| {
                    Rollout {
                        n,
                        rewards,
                        values,
                        dones: dones.into_iter().map(|d| f64::from(u8::from(d))).collect(),
                        next_value,
                        next_done: next_done
                            .into_iter()
                            .map(|d| f64::from(u8::from(d)))
                            .collect(),
                    }
                })
        })
    }

    fn run(r: &Rollout, rewards: &[f64], gamma: f64, lambda: f64) -> (Vec<f64>, Vec<f64>) {
        let mut adv = vec![0.0; rewards.len()];
        let mut ret = vec![0.0; rewards.len()];
        gae(
            &GaeInput {
                rewards,
                values: &r.values,
                dones: &r.dones,
                next_value: &r.next_value,
                next_done: &r.next_done,
                num_envs: r.n,
                gamma,
                lambda,
            },
            &mut adv,
            &mut ret,
        )
        .unwrap();
        (adv, ret)
    }

    /// V(sₜ₊₁)·(1 − doneₜ₊₁) for step i, from the rollout.
    fn next_of(r: &Rollout, i: usize) -> (f64, f64) {
        let len = r.rewards.len();
        if i + r.n >= len {
            let e = i % r.n;
            (r.next_value[e], 1.0 - r.next_done[e])
        } else {
            (r.values[i + r.n], 1.0 - r.dones[i + r.n])
        }
    }

    proptest! {
        #[test]
        fn returns_are_advantages_plus_values(r in rollout(), lambda in 0.0f64..1.0) {
            let (adv, ret) = run(&r, &r.rewards, 0.99, lambda);
            for i in 0..adv.len() {
                prop_assert!((ret[i] - (adv[i] + r.values[i])).abs() < 1e-12);
            }
        }

        #[test]
        fn lambda_zero_is_the_td_error(r in rollout()) {
            let (adv, _) = run(&r, &r.rewards, 0.9, 0.0);
            for i in 0..adv.len() {
                let (nv, nd) = next_of(&r, i);
                let td = r.rewards[i] + 0.9 * nv * nd - r.values[i];
                prop_assert!((adv[i] - td).abs() < 1e-12);
            }
        }

        #[test]
        fn lambda_one_is_the_monte_carlo_return_minus_the_value(r in rollout()) {
            let gamma = 0.95;
            let (adv, _) = run(&r, &r.rewards, gamma, 1.0);
            let (n, t) = (r.n, r.rewards.len() / r.n);
            for e in 0..n {
                // Discounted return to the episode's end, or to the rollout's
                // end bootstrapped with next_value.
                let mut g = r.next_value[e] * (1.0 - r.next_done[e]);
                for s in (0..t).rev() {
                    let i = s * n + e;
                    let nd = if s + 1 == t { 1.0 - r.next_done[e] } else { 1.0 - r.dones[i + n] };
                    if s + 1 < t && nd == 0.0 { g = 0.0; }
                    g = r.rewards[i] + gamma * g;
                    prop_assert!((adv[i] - (g - r.values[i])).abs() < 1e-9);
                }
            }
        }

        #[test]
        fn gae_is_linear_in_the_rewards(r in rollout(), a in -3.0f64..3.0, lambda in 0.0f64..1.0) {
            // With zero values the advantages are linear in the rewards.
            let mut z = r.clone();
            z.values.iter_mut().for_each(|v| *v = 0.0);
            z.next_value.iter_mut().for_each(|v| *v = 0.0);
            let other: Vec<f64> = r.rewards.iter().map(|x| 0.5 - x * x).collect();
            let mixed: Vec<f64> = r.rewards.iter().zip(&other).map(|(x, y)| a * x + y).collect();
            let (ax, _) = run(&z, &r.rewards, 0.99, lambda);
            let (ay, _) = run(&z, &other, 0.99, lambda);
            let (am, _) = run(&z, &mixed, 0.99, lambda);
            for i in 0..am.len() {
                prop_assert!((am[i] - (a * ax[i] + ay[i])).abs() < 1e-9);
            }
        }

        #[test]
        fn returns_to_go_are_linear_and_stop_at_episode_ends(
            rewards in proptest::collection::vec(-2.0f64..2.0, 1..30),
            ends in proptest::collection::vec(proptest::bool::weighted(0.2), 30),
            a in -3.0f64..3.0,
        ) {
            let ends: Vec<f64> = ends[..rewards.len()].iter().map(|&e| f64::from(u8::from(e))).collect();
            let mut g = vec![0.0; rewards.len()];
            returns_to_go(&rewards, &ends, 0.9, &mut g).unwrap();
            let scaled: Vec<f64> = rewards.iter().map(|r| a * r).collect();
            let mut gs = vec![0.0; rewards.len()];
            returns_to_go(&scaled, &ends, 0.9, &mut gs).unwrap();
            for t in 0..rewards.len() {
                prop_assert!((gs[t] - a * g[t]).abs() < 1e-9);
                if ends[t] == 1.0 {
                    prop_assert_eq!(g[t], rewards[t]);
                }
            }
        }
    }

    #[test]
    fn a_terminal_zeroes_the_bootstrap_and_a_truncation_keeps_it() {
        // One env, three steps; the episode ends after step 1 (obs[2] starts
        // a new one). The values of the states visited are 1, 2, 3.
        let (gamma, v_final) = (0.9, 10.0);
        let values = [1.0, 2.0, 3.0];
        let dones = [0.0, 0.0, 1.0];
        let adv_of = |rewards: &[f64]| {
            let mut adv = [0.0; 3];
            let mut ret = [0.0; 3];
            gae(
                &GaeInput {
                    rewards,
                    values: &values,
                    dones: &dones,
                    next_value: &[0.0],
                    next_done: &[0.0],
                    num_envs: 1,
                    gamma,
                    lambda: 0.0,
                },
                &mut adv,
                &mut ret,
            )
            .unwrap();
            adv
        };
        // Terminated: no bootstrap at step 1.
        let terminated = adv_of(&[1.0, 1.0, 1.0]);
        assert!((terminated[1] - (1.0 - 2.0)).abs() < 1e-12);
        // Truncated: the final observation's value is bootstrapped.
        let truncated = adv_of(&[1.0, bootstrap_truncated(1.0, gamma, v_final), 1.0]);
        assert!((truncated[1] - (1.0 + gamma * v_final - 2.0)).abs() < 1e-12);
        // Neither: the next state's value (3) would have been used.
        assert_eq!(terminated[0], truncated[0]);
    }

    #[test]
    fn length_mismatches_are_errors() {
        let mut out = [0.0; 2];
        assert!(returns_to_go(&[1.0, 2.0], &[0.0], 0.9, &mut out).is_err());
        let mut adv = [0.0; 3];
        let mut ret = [0.0; 3];
        let input = GaeInput {
            rewards: &[0.0; 3],
            values: &[0.0; 3],
            dones: &[0.0; 3],
            next_value: &[0.0; 2],
            next_done: &[0.0; 2],
            num_envs: 2,
            gamma: 0.9,
            lambda: 0.9,
        };
        assert!(gae(&input, &mut adv, &mut ret).is_err());
    }

    #[test]
    fn normalize_matches_the_unbiased_formula() {
        let mut x = [1.0f64, 2.0, 3.0, 6.0];
        normalize(&mut x);
        let std = ((4.0f64 + 1.0 + 0.0 + 9.0) / 3.0).sqrt();
        assert!((x[0] - (1.0 - 3.0) / (std + 1e-8)).abs() < 1e-12);
        let mut one = [5.0f64];
        normalize(&mut one);
        assert_eq!(one[0], 0.0);
    }
}
