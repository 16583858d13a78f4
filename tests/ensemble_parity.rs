//! The dynamics ensemble's training loss (PETS' Gaussian NLL with
//! mbrl-lib's soft log-variance bounds, and the deterministic members'
//! MSE) and every parameter's gradient, against PyTorch in f64.
//!
//! The data lives in `$DRL_MODEL_FIXTURES_DIR` (default
//! `tests/data/model_based`, made by its `make_ensemble_nll.py`): every
//! `*.json` of format `ensemble_nll` there, each case checked to 1e-9
//! relative + 1e-10 absolute.

mod common;

use drl::autograd::{Tape, Tensor};
use drl::nn::{Activation, ParamStore};
use drl::rl::model_based::ensemble::{DynamicsEnsemble, EnsembleSpec};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn data_dir() -> PathBuf {
    match std::env::var_os("DRL_MODEL_FIXTURES_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model_based"),
    }
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array of numbers")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-10 + 1e-9 * want.abs()
}

fn check_case(case: &Value) {
    let name = case["name"].as_str().unwrap();
    let count = |k: &str| case[k].as_u64().unwrap() as usize;
    let spec = EnsembleSpec {
        members: count("members"),
        inputs: count("inputs"),
        targets: count("targets"),
        hidden: floats(&case["hidden"])
            .iter()
            .map(|&h| h as usize)
            .collect(),
        activation: Activation::Relu,
        probabilistic: case["probabilistic"].as_bool().unwrap(),
        learning_rate: 1e-3,
        weight_decay: 0.0,
    };
    let mut ensemble = DynamicsEnsemble::new(spec.clone(), &mut drl::nn::init::rng(0)).unwrap();
    let params = case["params"].as_object().unwrap();
    assert_eq!(
        ensemble.store().len(),
        params.len(),
        "{name}: the ensemble and the fixture name different parameters"
    );
    let store64: ParamStore<f64> = {
        let mut store = ensemble.store().cast::<f64>();
        for (key, p) in params {
            let shape: Vec<usize> = floats(&p["shape"]).iter().map(|&d| d as usize).collect();
            let tensor = Tensor::from_vec(&shape, floats(&p["data"])).unwrap();
            store
                .set(key, &tensor)
                .unwrap_or_else(|e| panic!("{name}: parameter {key}: {e}"));
        }
        store
    };
    // The f32 store keeps the layout; the loss reads parameter ids only.
    ensemble
        .parts_mut()
        .0
        .copy_from(&store64.cast::<f32>())
        .unwrap();

    let rows = count("rows");
    let mut tape = Tape::<f64>::new();
    let bound = store64.bind(&mut tape);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for e in 0..spec.members {
        let x = floats(&case["member_inputs"][e]);
        let y = floats(&case["member_targets"][e]);
        xs.push(tape.leaf(&[rows, spec.inputs], &x, false).unwrap());
        ys.push(tape.leaf(&[rows, spec.targets], &y, false).unwrap());
    }
    let loss = ensemble.loss(&mut tape, &bound, &xs, &ys).unwrap();
    let got = tape.value(loss).unwrap().data()[0];
    let want = case["loss"].as_f64().unwrap();
    assert!(close(got, want), "{name}: loss {got} vs PyTorch {want}");
    tape.backward(loss).unwrap();
    let mut store64 = store64;
    store64.take_grads(&mut tape, &bound).unwrap();
    for (key, grad) in case["grads"].as_object().unwrap() {
        let want = floats(grad);
        let got = store64.get(key).unwrap().grad();
        assert_eq!(got.len(), want.len(), "{name}: gradient of {key}");
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                close(*g, *w),
                "{name}: d loss / d {key}[{k}] = {g} vs PyTorch {w}"
            );
        }
    }
}

#[test]
fn ensemble_losses_and_gradients_match_pytorch() {
    let files = common::files_ending_with(&data_dir(), ".json");
    let mut cases = 0;
    for file in files {
        let data: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        if data["format"] != "ensemble_nll" {
            continue;
        }
        for case in data["cases"].as_array().unwrap() {
            check_case(case);
            cases += 1;
        }
    }
    assert!(
        cases > 0,
        "no ensemble_nll cases under {}",
        data_dir().display()
    );
}
