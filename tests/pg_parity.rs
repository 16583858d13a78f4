//! The policy-gradient math against PyTorch references: every case of every
//! `distributions` document (`distributions.json`; documents are found by
//! their `"format"` field, whatever the files are called) (categorical,
//! diagonal Normal and tanh-squashed
//! Normal with CleanRL's SAC head: log-probabilities, entropies, actions and
//! their gradients) and of every `rl_math` document (`gae`,
//! `returns_to_go`, `ppo_loss` with its gradients) under the fixtures dir
//! (`DRL_FIXTURES_DIR`), in f64 to 1e-9 relative + 1e-10 absolute.

mod common;

use common::{
    assert_close_f64, fixture_docs, fixtures_dir, indices, section_cases, skip_or_fail, tensor,
};
use drl::autograd::{Tape, Tensor, Var};
use drl::rl::distributions::{Categorical, DiagGaussian, Squash, TanhGaussian};
use drl::rl::ppo::{ppo_loss, PpoBatch, PpoLossConfig};
use drl::rl::returns::{explained_variance, gae, normalize, returns_to_go, GaeInput};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The sections this suite checks, by fixture format.
const SECTIONS: [(&str, &str); 6] = [
    ("distributions", "categorical"),
    ("distributions", "normal"),
    ("distributions", "tanh_normal"),
    ("rl_math", "gae"),
    ("rl_math", "returns_to_go"),
    ("rl_math", "ppo_loss"),
];

/// The `section` cases of `docs` (the fixture documents of one format,
/// whatever the files are called). None: a note if the fixtures hold another
/// section of this suite, a failure if they hold none.
fn cases_or_skip<'a>(docs: &'a [(PathBuf, Value)], section: &str) -> Vec<(&'a Path, &'a Value)> {
    let cases = section_cases(docs, section);
    if cases.is_empty() {
        let any = SECTIONS
            .iter()
            .any(|(format, s)| !section_cases(&fixture_docs(format), s).is_empty());
        skip_or_fail(&fixtures_dir(), &format!("`{section}` cases"), any);
    }
    cases
}

fn num(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

/// sum(a·w) + sum(b·v) on the tape, for `[B]` vars a, b and constants w, v.
fn weighted_sum(tape: &mut Tape<f64>, a: Var, w: &Tensor<f64>, b: Var, v: &Tensor<f64>) -> Var {
    let w = tape.input(w);
    let v = tape.input(v);
    let aw = tape.mul(a, w).unwrap();
    let bv = tape.mul(b, v).unwrap();
    let s1 = tape.sum_all(aw).unwrap();
    let s2 = tape.sum_all(bv).unwrap();
    tape.add(s1, s2).unwrap()
}

#[test]
fn categorical_log_prob_entropy_and_gradients() {
    let docs = fixture_docs("distributions");
    for (_, case) in cases_or_skip(&docs, "categorical") {
        let name = case["name"].as_str().unwrap();
        let mut tape = Tape::<f64>::new();
        let logits = tape.param(&tensor(&case["logits"]));
        let dist = Categorical::new(&mut tape, logits).unwrap();
        let actions = indices(&case["actions"]);
        let lp = dist.log_prob(&mut tape, &actions).unwrap();
        let ent = dist.entropy(&mut tape).unwrap();
        let probs = dist.probs(&mut tape).unwrap();
        let check = |what: &str, var: Var, key: &str, tape: &Tape<f64>| {
            assert_close_f64(
                &format!("{name} {what}"),
                tape.value(var).unwrap().data(),
                tensor(&case[key]).data(),
            )
        };
        check("log_prob", lp, "log_prob", &tape);
        check("entropy", ent, "entropy", &tape);
        check("probs", probs, "probs", &tape);
        let loss = weighted_sum(&mut tape, lp, &tensor(&case["w"]), ent, &tensor(&case["v"]));
        tape.backward(loss).unwrap();
        assert_close_f64(
            &format!("{name} grad_logits"),
            tape.grad(logits).unwrap(),
            tensor(&case["grad_logits"]).data(),
        );
    }
}

#[test]
fn normal_log_prob_entropy_and_gradients() {
    let docs = fixture_docs("distributions");
    for (_, case) in cases_or_skip(&docs, "normal") {
        let name = case["name"].as_str().unwrap();
        let mut tape = Tape::<f64>::new();
        let mean = tape.param(&tensor(&case["mean"]));
        let log_std = tape.param(&tensor(&case["log_std"]));
        let x = tape.param(&tensor(&case["x"]));
        let dist = DiagGaussian::new(&mut tape, mean, log_std).unwrap();
        let lp = dist.log_prob(&mut tape, x).unwrap();
        let ent = dist.entropy(&mut tape).unwrap();
        assert_close_f64(
            &format!("{name} log_prob"),
            tape.value(lp).unwrap().data(),
            tensor(&case["log_prob"]).data(),
        );
        assert_close_f64(
            &format!("{name} entropy"),
            tape.value(ent).unwrap().data(),
            tensor(&case["entropy"]).data(),
        );
        let loss = weighted_sum(&mut tape, lp, &tensor(&case["w"]), ent, &tensor(&case["v"]));
        tape.backward(loss).unwrap();
        for (var, key) in [
            (mean, "grad_mean"),
            (log_std, "grad_log_std"),
            (x, "grad_x"),
        ] {
            let want = tensor(&case[key]);
            assert_eq!(
                tape.value(var).unwrap().dims(),
                want.dims(),
                "{name} {key} shape"
            );
            assert_close_f64(
                &format!("{name} {key}"),
                tape.grad(var).unwrap(),
                want.data(),
            );
        }
    }
}

/// `sum(a·w)` for a `[B]` var and a `[B, 1]` (or `[B]`) constant.
fn dot(tape: &mut Tape<f64>, a: Var, w: &Tensor<f64>) -> Var {
    let flat = Tensor::from_vec(&[w.numel()], w.data().to_vec()).unwrap();
    let w = tape.input(&flat);
    let aw = tape.mul(a, w).unwrap();
    tape.sum_all(aw).unwrap()
}

/// CleanRL's tanh-squashed Normal (`sac_continuous_action.py`): the action
/// s·tanh(x) + b and log π with the tanh correction, for a given x_t
/// (`fixed_x`) and for the full SAC head — log σ bounded from a raw output,
/// x_t = μ + σ·ε reparameterised, gradients through the sample
/// (`rsample_cleanrl_head`).
#[test]
fn tanh_normal_log_prob_sac_head_and_gradients() {
    let docs = fixture_docs("distributions");
    for (_, case) in cases_or_skip(&docs, "tanh_normal") {
        let name = case["name"].as_str().unwrap();
        let kind = case["kind"].as_str().unwrap();
        let (scale, bias) = (tensor(&case["action_scale"]), tensor(&case["action_bias"]));
        let squash = Some(Squash {
            scale: scale.data(),
            bias: bias.data(),
        });
        let mut tape = Tape::<f64>::new();
        let mean = tape.param(&tensor(&case["mean"]));
        let value = |tape: &Tape<f64>, v: Var| tape.value(v).unwrap().data().to_vec();
        let grad_check = |tape: &Tape<f64>, var: Var, key: &str| {
            assert_close_f64(
                &format!("{name} {key}"),
                tape.grad(var).unwrap(),
                tensor(&case[key]).data(),
            )
        };
        match kind {
            "fixed_x" => {
                let log_std = tape.param(&tensor(&case["log_std"]));
                let x = tape.param(&tensor(&case["x_t"]));
                let dist = TanhGaussian::new(&mut tape, mean, log_std).unwrap();
                let action = dist.action(&mut tape, x, squash).unwrap();
                let lp = dist.log_prob(&mut tape, x, squash).unwrap();
                assert_close_f64(
                    &format!("{name} action"),
                    &value(&tape, action),
                    tensor(&case["action"]).data(),
                );
                assert_close_f64(
                    &format!("{name} log_prob"),
                    &value(&tape, lp),
                    tensor(&case["log_prob"]).data(),
                );
                let loss = dot(&mut tape, lp, &tensor(&case["w"]));
                tape.backward(loss).unwrap();
                grad_check(&tape, mean, "grad_mean");
                grad_check(&tape, log_std, "grad_log_std");
                grad_check(&tape, x, "grad_x_t");
            }
            "rsample_cleanrl_head" => {
                let raw = tape.param(&tensor(&case["log_std_raw"]));
                let eps = tape.input(&tensor(&case["eps"]));
                let dist = TanhGaussian::sac_head(&mut tape, mean, raw).unwrap();
                let x = dist.rsample(&mut tape, eps).unwrap();
                let action = dist.action(&mut tape, x, squash).unwrap();
                let lp = dist.log_prob(&mut tape, x, squash).unwrap();
                let mode = dist.mode(&mut tape, squash).unwrap();
                for (var, key) in [
                    (dist.normal.log_std, "log_std"),
                    (x, "x_t"),
                    (action, "action"),
                    (lp, "log_prob"),
                    (mode, "mean_action"),
                ] {
                    assert_close_f64(
                        &format!("{name} {key}"),
                        &value(&tape, var),
                        tensor(&case[key]).data(),
                    );
                }
                let l1 = dot(&mut tape, lp, &tensor(&case["w"]));
                let u = tape.input(&tensor(&case["u"]));
                let au = tape.mul(action, u).unwrap();
                let l2 = tape.sum_all(au).unwrap();
                let loss = tape.add(l1, l2).unwrap();
                tape.backward(loss).unwrap();
                grad_check(&tape, mean, "grad_mean");
                grad_check(&tape, raw, "grad_log_std_raw");
            }
            other => panic!("{name}: unknown kind {other}"),
        }
    }
}

#[test]
fn gae_advantages_returns_and_explained_variance() {
    let docs = fixture_docs("rl_math");
    for (_, case) in cases_or_skip(&docs, "gae") {
        let name = case["name"].as_str().unwrap();
        let rewards = tensor(&case["rewards"]);
        let dims = rewards.dims().to_vec();
        assert_eq!(dims.len(), 2, "{name}: rewards are [T, N]");
        let mut adv = vec![0.0; rewards.numel()];
        let mut ret = vec![0.0; rewards.numel()];
        let values = tensor(&case["values"]);
        gae(
            &GaeInput {
                rewards: rewards.data(),
                values: values.data(),
                dones: tensor(&case["dones"]).data(),
                next_value: tensor(&case["next_value"]).data(),
                next_done: tensor(&case["next_done"]).data(),
                num_envs: dims[1],
                gamma: num(&case["gamma"]),
                lambda: num(&case["gae_lambda"]),
            },
            &mut adv,
            &mut ret,
        )
        .unwrap();
        assert_close_f64(
            &format!("{name} advantages"),
            &adv,
            tensor(&case["advantages"]).data(),
        );
        assert_close_f64(
            &format!("{name} returns"),
            &ret,
            tensor(&case["returns"]).data(),
        );
        assert_close_f64(
            &format!("{name} explained_variance"),
            &[explained_variance(values.data(), &ret)],
            &[num(&case["explained_variance"])],
        );
    }
}

#[test]
fn returns_to_go_and_their_normalisation() {
    let docs = fixture_docs("rl_math");
    for (_, case) in cases_or_skip(&docs, "returns_to_go") {
        let name = case["name"].as_str().unwrap();
        let rewards = tensor(&case["rewards"]);
        let mut g = vec![0.0; rewards.numel()];
        returns_to_go(
            rewards.data(),
            tensor(&case["episode_ends"]).data(),
            num(&case["gamma"]),
            &mut g,
        )
        .unwrap();
        assert_close_f64(
            &format!("{name} returns"),
            &g,
            tensor(&case["returns"]).data(),
        );
        normalize(&mut g);
        assert_close_f64(
            &format!("{name} returns_normalized"),
            &g,
            tensor(&case["returns_normalized"]).data(),
        );
    }
}

#[test]
fn ppo_loss_its_parts_diagnostics_and_gradients() {
    let docs = fixture_docs("rl_math");
    for (_, case) in cases_or_skip(&docs, "ppo_loss") {
        let name = case["name"].as_str().unwrap();
        let mut tape = Tape::<f64>::new();
        let new_lp = tape.param(&tensor(&case["newlogprob"]));
        let new_v = tape.param(&tensor(&case["newvalue"]));
        let ent = tape.param(&tensor(&case["entropy"]));
        let (old_lp, adv, old_v, ret) = (
            tensor(&case["oldlogprob"]),
            tensor(&case["advantages"]),
            tensor(&case["oldvalue"]),
            tensor(&case["returns"]),
        );
        let config = PpoLossConfig {
            clip_coef: num(&case["clip_coef"]),
            ent_coef: num(&case["ent_coef"]),
            vf_coef: num(&case["vf_coef"]),
            norm_adv: case["norm_adv"].as_bool().unwrap(),
            clip_vloss: case["clip_vloss"].as_bool().unwrap(),
        };
        let mut used = Vec::new();
        let parts = ppo_loss(
            &mut tape,
            new_lp,
            new_v,
            ent,
            &PpoBatch {
                old_log_probs: old_lp.data(),
                advantages: adv.data(),
                old_values: old_v.data(),
                returns: ret.data(),
            },
            &config,
            &mut used,
        )
        .unwrap();
        assert_close_f64(
            &format!("{name} advantages_used"),
            &used,
            tensor(&case["advantages_used"]).data(),
        );
        for (var, key) in [
            (parts.loss, "loss"),
            (parts.pg_loss, "pg_loss"),
            (parts.v_loss, "v_loss"),
            (parts.entropy_loss, "entropy_loss"),
        ] {
            assert_close_f64(
                &format!("{name} {key}"),
                tape.value(var).unwrap().data(),
                &[num(&case[key])],
            );
        }
        for (got, key) in [
            (parts.old_approx_kl, "old_approx_kl"),
            (parts.approx_kl, "approx_kl"),
            (parts.clipfrac, "clipfrac"),
        ] {
            assert_close_f64(&format!("{name} {key}"), &[got], &[num(&case[key])]);
        }
        tape.backward(parts.loss).unwrap();
        for (var, key) in [
            (new_lp, "grad_newlogprob"),
            (new_v, "grad_newvalue"),
            (ent, "grad_entropy"),
        ] {
            assert_close_f64(
                &format!("{name} {key}"),
                tape.grad(var).unwrap(),
                tensor(&case[key]).data(),
            );
        }
    }
}
