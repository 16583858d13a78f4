//! Every case of every `ops` fixture document (`ops.json`, found by its
//! `"format"` field) under the fixtures directory (`DRL_FIXTURES_DIR`,
//! default `tests/data/fixtures`) against PyTorch:
//! forward values and the gradient of ⟨output, grad_output⟩ for every float
//! input. An op name this test does not know fails it.

mod common;

use common::{assert_close_f64, fixture_docs, fixtures_dir, indices, tensor};
use drl::autograd::{Result, Tape, Tensor, Var};
use serde_json::Value;

fn num(attrs: &Value, key: &str) -> f64 {
    attrs[key]
        .as_f64()
        .unwrap_or_else(|| panic!("attr {key} missing in {attrs}"))
}

fn int(attrs: &Value, key: &str) -> isize {
    attrs[key]
        .as_i64()
        .unwrap_or_else(|| panic!("attr {key} missing in {attrs}")) as isize
}

fn pair(attrs: &Value, key: &str) -> [usize; 2] {
    let a = attrs[key]
        .as_array()
        .unwrap_or_else(|| panic!("attr {key} missing in {attrs}"));
    [
        a[0].as_u64().unwrap() as usize,
        a[1].as_u64().unwrap() as usize,
    ]
}

fn opt_num(attrs: &Value, key: &str) -> Option<f64> {
    attrs[key].as_f64()
}

fn opt_dim(attrs: &Value) -> Option<isize> {
    attrs["dim"].as_i64().map(|d| d as isize)
}

/// Records one fixture op on the tape. `x` maps input names to vars.
fn apply(
    tape: &mut Tape<f64>,
    op: &str,
    attrs: &Value,
    x: &dyn Fn(&str) -> Var,
    ints: &dyn Fn(&str) -> Vec<usize>,
) -> Result<Var> {
    let keepdim = attrs["keepdim"].as_bool().unwrap_or(false);
    match op {
        "add" => tape.add(x("a"), x("b")),
        "sub" => tape.sub(x("a"), x("b")),
        "mul" => tape.mul(x("a"), x("b")),
        "div" => tape.div(x("a"), x("b")),
        "add_scalar" => tape.add_scalar(x("x"), num(attrs, "scalar")),
        "sub_scalar" => tape.sub_scalar(x("x"), num(attrs, "scalar")),
        "rsub_scalar" => tape.rsub_scalar(x("x"), num(attrs, "scalar")),
        "mul_scalar" => tape.mul_scalar(x("x"), num(attrs, "scalar")),
        "div_scalar" => tape.div_scalar(x("x"), num(attrs, "scalar")),
        "matmul" => tape.matmul(x("a"), x("b")),
        "transpose" => tape.transpose(x("x"), int(attrs, "dim0"), int(attrs, "dim1")),
        "neg" => tape.neg(x("x")),
        "exp" => tape.exp(x("x")),
        "log" => tape.log(x("x")),
        "sqrt" => tape.sqrt(x("x")),
        "pow" => tape.pow(x("x"), num(attrs, "exponent")),
        "square" => tape.square(x("x")),
        "abs" => tape.abs(x("x")),
        "tanh" => tape.tanh(x("x")),
        "sigmoid" => tape.sigmoid(x("x")),
        "relu" => tape.relu(x("x")),
        "leaky_relu" => tape.leaky_relu(x("x"), num(attrs, "negative_slope")),
        "elu" => tape.elu(x("x"), num(attrs, "alpha")),
        "softplus" => tape.softplus(x("x"), num(attrs, "beta"), num(attrs, "threshold")),
        "clamp" => tape.clamp(x("x"), opt_num(attrs, "min"), opt_num(attrs, "max")),
        "minimum" => tape.minimum(x("a"), x("b")),
        "maximum" => tape.maximum(x("a"), x("b")),
        "sum" => tape.sum(x("x"), opt_dim(attrs), keepdim),
        "mean" => tape.mean(x("x"), opt_dim(attrs), keepdim),
        "max" => tape.max(x("x"), int(attrs, "dim"), keepdim),
        "log_softmax" => tape.log_softmax(x("x"), int(attrs, "dim")),
        "softmax" => tape.softmax(x("x"), int(attrs, "dim")),
        "logsumexp" => tape.logsumexp(x("x"), int(attrs, "dim"), keepdim),
        "gather" => tape.gather(x("x"), int(attrs, "dim"), &ints("index")),
        "index_select" => tape.index_select(x("x"), int(attrs, "dim"), &ints("index")),
        "concat" => {
            let order: Vec<Var> = attrs["inputs_order"]
                .as_array()
                .unwrap()
                .iter()
                .map(|n| x(n.as_str().unwrap()))
                .collect();
            tape.concat(&order, int(attrs, "dim"))
        }
        "narrow" => tape.narrow(
            x("x"),
            int(attrs, "dim"),
            int(attrs, "start") as usize,
            int(attrs, "length") as usize,
        ),
        "reshape" => {
            let shape: Vec<isize> = attrs["shape"]
                .as_array()
                .unwrap()
                .iter()
                .map(|d| d.as_i64().unwrap() as isize)
                .collect();
            tape.reshape(x("x"), &shape)
        }
        "flatten" => tape.flatten(x("x"), int(attrs, "start_dim"), int(attrs, "end_dim")),
        "mse_loss" => tape.mse_loss(x("input"), x("target")),
        "smooth_l1_loss" => tape.smooth_l1_loss(x("input"), x("target"), num(attrs, "beta")),
        "conv2d" => tape.conv2d(
            x("x"),
            x("weight"),
            Some(x("bias")),
            pair(attrs, "stride"),
            pair(attrs, "padding"),
        ),
        "max_pool2d" => tape.max_pool2d(x("x"), pair(attrs, "kernel_size"), pair(attrs, "stride")),
        other => panic!("unknown op `{other}` in the fixtures: the engine must implement it"),
    }
}

fn run_case(case: &Value) {
    let name = case["name"].as_str().unwrap();
    let op = case["op"].as_str().unwrap();
    let inputs = case["inputs"].as_object().unwrap();
    let ints = |n: &str| indices(&inputs[n]);
    // Record the op once on NaN inputs, backpropagate a NaN gradient and
    // reset, so that every buffer the real recording reuses (values and
    // gradients) holds NaN: an output or gradient element that a kernel or
    // backward rule forgets to write shows up as a mismatch.
    let mut tape = Tape::<f64>::new();
    let mut poisoned: Vec<(String, Var)> = Vec::new();
    for (key, v) in inputs {
        if v.get("dtype").is_none() {
            let mut t = tensor(v);
            t.data_mut().fill(f64::NAN);
            poisoned.push((key.clone(), tape.param(&t)));
        }
    }
    let lookup_poisoned = |n: &str| poisoned.iter().find(|(k, _)| k == n).unwrap().1;
    let out = apply(&mut tape, op, &case["attrs"], &lookup_poisoned, &ints)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let nans = vec![f64::NAN; tape.value(out).unwrap().numel()];
    tape.backward_with_grad(out, &nans)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    tape.reset();
    let mut vars: Vec<(String, Var)> = Vec::new();
    for (key, v) in inputs {
        if v.get("dtype").is_none() {
            vars.push((key.clone(), tape.param(&tensor(v))));
        }
    }
    let lookup = |n: &str| {
        vars.iter()
            .find(|(k, _)| k == n)
            .unwrap_or_else(|| panic!("{name}: no input {n}"))
            .1
    };
    let out = apply(&mut tape, op, &case["attrs"], &lookup, &ints)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let want = tensor(&case["output"]);
    let got = tape.value(out).unwrap().clone();
    assert_eq!(got.dims(), want.dims(), "{name}: output shape");
    assert_close_f64(&format!("{name} output"), got.data(), want.data());
    let grad_output = tensor(&case["grad_output"]);
    tape.backward_with_grad(out, grad_output.data())
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    for (key, want) in case["grads"].as_object().unwrap() {
        let want: Tensor<f64> = tensor(want);
        let got = tape.grad(lookup(key)).unwrap();
        assert_close_f64(&format!("{name} grad {key}"), got, want.data());
    }
}

#[test]
fn every_ops_fixture_case_matches_pytorch() {
    // Every `ops` document (`"format": "ops"`, in the public set `ops.json`)
    // under the fixtures directory, whatever it is called, and every case in
    // it; a data set without one case fails.
    let docs = fixture_docs("ops");
    let mut count = 0;
    for (path, doc) in &docs {
        let cases = doc["cases"]
            .as_array()
            .unwrap_or_else(|| panic!("{}: no cases", path.display()));
        for case in cases {
            run_case(case);
            count += 1;
        }
    }
    eprintln!("{count} ops cases in {} files", docs.len());
    assert!(
        count > 0,
        "no ops fixture cases under {}",
        fixtures_dir().display()
    );
}
