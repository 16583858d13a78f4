//! drl-nn against PyTorch: every case of every `nn`, `optim` and `interop`
//! document (in the public set `nn.json`, `optim.json` and
//! `interop/*_io.json`; found by their `"format"` field, whatever the files
//! are called) under the fixtures directory (`DRL_FIXTURES_DIR`, default
//! `tests/data/fixtures`). A kind of record the fixtures lack is skipped
//! with a note; fixtures with nothing this suite checks fail.
//!
//! * `nn.json`: `F.linear` cases, the MLP (4-64-64-2 tanh in the public set;
//!   sizes from its parameters, activation from its `architecture`) and the MinAtar CNN
//!   (output, loss, every parameter gradient, the input gradient) at
//!   1e-9 relative + 1e-10 absolute.
//! * `optim.json`: 15-step trajectories of each optimizer setting at 1e-8
//!   relative, `clip_grad_norm_` and Polyak cases.
//! * `interop/`: PyTorch-written float32 `state_dict`s loaded by name and
//!   run in f32 (1e-5) and, upcast, in f64 (1e-9).

mod common;

use common::{
    assert_close, assert_close_f64, fixture_docs, fixtures_dir, read_json, section_cases,
    skip_or_fail, tensor,
};
use drl::autograd::{Tape, Tensor};
use drl::nn::{
    checkpoint, clip_grad_norm, init, Activation, Adam, Bound, Cnn, Mlp, Optimizer, ParamStore,
    RmsProp, Sequential, Sgd,
};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The kinds of record this suite checks: (format, section), a section
/// being an object or a list of `cases`, or for `interop` the documents.
const KINDS: [(&str, &str); 6] = [
    ("nn", "linear"),
    ("nn", "mlp"),
    ("nn", "cnn"),
    ("optim", "runs"),
    ("optim", "clip_grad_norm"),
    ("optim", "polyak"),
];

/// Whether `doc` holds a usable `section`: a non-empty `cases` list, a
/// non-empty list, or an object without `cases`.
fn has_section(doc: &Value, section: &str) -> bool {
    match &doc[section] {
        Value::Array(a) => !a.is_empty(),
        Value::Object(o) => match o.get("cases") {
            Some(cases) => cases.as_array().is_some_and(|c| !c.is_empty()),
            None => !o.is_empty(),
        },
        _ => false,
    }
}

/// Whether the fixtures hold anything this suite checks.
fn suite_has_any() -> bool {
    !fixture_docs("interop").is_empty()
        || KINDS.iter().any(|(format, section)| {
            fixture_docs(format)
                .iter()
                .any(|(_, d)| has_section(d, section))
        })
}

/// The `section` cases of `docs`; none is a note (a failure when the
/// fixtures hold nothing this suite checks).
fn cases_or_skip<'a>(docs: &'a [(PathBuf, Value)], section: &str) -> Vec<(&'a Path, &'a Value)> {
    let cases = section_cases(docs, section);
    if cases.is_empty() {
        skip_or_fail(
            &fixtures_dir(),
            &format!("`{section}` cases"),
            suite_has_any(),
        );
    }
    cases
}

/// The documents of `format` (found by their `"format"` field, whatever the
/// files are called) that hold `section`; none is a note (a failure when the
/// fixtures hold nothing this suite checks).
fn docs_with(format: &str, section: &str) -> Vec<(PathBuf, Value)> {
    let docs: Vec<(PathBuf, Value)> = fixture_docs(format)
        .into_iter()
        .filter(|(_, doc)| has_section(doc, section))
        .collect();
    if docs.is_empty() {
        skip_or_fail(
            &fixtures_dir(),
            &format!("`{format}` document with `{section}`"),
            suite_has_any(),
        );
    }
    docs
}

/// The interop documents (`interop/*_io.json` in the public set, found by
/// their `"format"` field) of a CNN (a `[B, C, H, W]` input) or of an MLP.
fn interop_files(cnn: bool) -> Vec<PathBuf> {
    let files: Vec<PathBuf> = fixture_docs("interop")
        .into_iter()
        .filter(|(_, io)| {
            io["input"]["shape"].as_array().map(Vec::len) == Some(if cnn { 4 } else { 2 })
        })
        .map(|(path, _)| path)
        .collect();
    if files.is_empty() {
        let what = if cnn { "CNN" } else { "MLP" };
        skip_or_fail(
            &fixtures_dir(),
            &format!("{what} interop document"),
            suite_has_any(),
        );
    }
    files
}

/// The activation an `architecture` description names (ReLU, else tanh).
fn activation_of(architecture: &Value) -> Activation {
    if architecture.as_str().unwrap_or("").contains("ReLU") {
        Activation::Relu
    } else {
        Activation::Tanh
    }
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} missing"))
}

/// The widths of an MLP from the shapes of its `<i>.weight` parameters, in index order.
fn mlp_sizes(shapes: &[(String, Vec<usize>)]) -> Vec<usize> {
    let mut weights: Vec<(usize, &Vec<usize>)> = shapes
        .iter()
        .filter_map(|(n, s)| {
            n.strip_suffix(".weight")
                .and_then(|i| i.parse().ok())
                .map(|i| (i, s))
        })
        .collect();
    weights.sort();
    let mut sizes = vec![weights[0].1[1]];
    sizes.extend(weights.iter().map(|(_, s)| s[0]));
    sizes
}

/// The MinAtar CNN for inputs `[C, H, W]`, sized from its parameter shapes.
fn minatar_cnn(input: [usize; 3], shapes: &[(String, Vec<usize>)]) -> Cnn {
    let shape = |name: &str| {
        &shapes
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no {name}"))
            .1
    };
    let mut cnn = Cnn::minatar(input).head(shape("5.weight")[0]);
    cnn.convs[0].out_channels = shape("0.weight")[0];
    cnn.convs[0].kernel = shape("0.weight")[2];
    cnn.hidden = vec![shape("3.weight")[0]];
    cnn
}

/// Builds `net` in a fresh f64 store and sets its parameters from `params`.
fn store_with(
    build: impl FnOnce(&mut ParamStore<f64>) -> Sequential,
    params: &[(String, Tensor<f64>)],
) -> (ParamStore<f64>, Sequential) {
    let mut store = ParamStore::new();
    let net = build(&mut store);
    assert_eq!(store.len(), params.len(), "parameter count");
    for (name, t) in params {
        store.set(name, t).unwrap_or_else(|e| panic!("{e}"));
    }
    (store, net)
}

/// Runs `net` on `x` with an MSE loss against `target` on a training tape
/// and checks output, loss, parameter gradients (`grads(name)`) and grad_x.
fn check_training_step(
    what: &str,
    store: &mut ParamStore<f64>,
    net: &Sequential,
    case: &Value,
    grads: &dyn Fn(&str) -> Tensor<f64>,
) {
    let (x, target) = (tensor(&case["x"]), tensor(&case["target"]));
    let mut tape = Tape::new();
    let bound = store.bind(&mut tape);
    let xv = tape.leaf(x.dims(), x.data(), true).unwrap();
    let tv = tape.input(&target);
    let out = net.forward(&mut tape, &bound, xv).unwrap();
    let loss = tape.mse_loss(out, tv).unwrap();
    assert_close_f64(
        &format!("{what} output"),
        tape.value(out).unwrap().data(),
        tensor(&case["output"]).data(),
    );
    assert_close_f64(
        &format!("{what} loss"),
        tape.value(loss).unwrap().data(),
        &[num(case, "loss_value")],
    );
    tape.backward(loss).unwrap();
    store.zero_grad();
    store.accumulate_grads(&tape, &bound).unwrap();
    for p in store.iter() {
        let want = grads(p.name());
        assert_eq!(p.dims(), want.dims(), "{what} grad {} shape", p.name());
        assert_close_f64(&format!("{what} grad {}", p.name()), p.grad(), want.data());
    }
    assert_close_f64(
        &format!("{what} grad_x"),
        tape.grad(xv).unwrap(),
        tensor(&case["grad_x"]).data(),
    );
}

#[test]
fn nn_linear_cases_match_torch() {
    let docs = fixture_docs("nn");
    for (_, case) in cases_or_skip(&docs, "linear") {
        let name = case["name"].as_str().unwrap();
        let inputs = &case["inputs"];
        let (x, w, b) = (
            tensor(&inputs["x"]),
            tensor(&inputs["weight"]),
            tensor(&inputs["bias"]),
        );
        let (out_f, in_f) = (w.dims()[0], w.dims()[1]);
        assert_eq!(
            (in_f as u64, out_f as u64),
            (
                case["in_features"].as_u64().unwrap(),
                case["out_features"].as_u64().unwrap()
            )
        );
        let mut store = ParamStore::new();
        let layer = drl::nn::Linear::new(
            &mut store,
            "",
            in_f,
            out_f,
            true,
            Default::default(),
            &mut init::rng(0),
        )
        .unwrap();
        store.set("weight", &w).unwrap();
        store.set("bias", &b).unwrap();
        let mut tape = Tape::new();
        let bound = store.bind(&mut tape);
        let xv = tape.leaf(x.dims(), x.data(), true).unwrap();
        let y = layer.forward(&mut tape, &bound, xv).unwrap();
        assert_close_f64(
            &format!("{name} output"),
            tape.value(y).unwrap().data(),
            tensor(&case["output"]).data(),
        );
        tape.backward_with_grad(y, tensor(&case["grad_output"]).data())
            .unwrap();
        store.accumulate_grads(&tape, &bound).unwrap();
        let g = &case["grads"];
        assert_close_f64(
            &format!("{name} grad x"),
            tape.grad(xv).unwrap(),
            tensor(&g["x"]).data(),
        );
        assert_close_f64(
            &format!("{name} grad weight"),
            store.get("weight").unwrap().grad(),
            tensor(&g["weight"]).data(),
        );
        assert_close_f64(
            &format!("{name} grad bias"),
            store.get("bias").unwrap().grad(),
            tensor(&g["bias"]).data(),
        );
    }
}

#[test]
fn nn_tanh_mlp_matches_torch() {
    for (path, doc) in docs_with("nn", "mlp") {
        let mlp = &doc["mlp"];
        let params: Vec<(String, Tensor<f64>)> = mlp["params"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), tensor(v)))
            .collect();
        let shapes: Vec<(String, Vec<usize>)> = params
            .iter()
            .map(|(n, t)| (n.clone(), t.dims().to_vec()))
            .collect();
        let sizes = mlp_sizes(&shapes);
        let activation = activation_of(&mlp["architecture"]);
        let (mut store, net) = store_with(
            |s| {
                Mlp::new(&sizes, activation)
                    .build(s, "", &mut init::rng(0))
                    .unwrap()
            },
            &params,
        );
        let grads = |name: &str| tensor(&mlp["grads"][name]);
        check_training_step(
            &format!("{} mlp", path.display()),
            &mut store,
            &net,
            mlp,
            &grads,
        );
    }
}

#[test]
fn nn_minatar_cnn_matches_torch() {
    for (path, doc) in docs_with("nn", "cnn") {
        let cnn = &doc["cnn"];
        let file = path
            .parent()
            .unwrap()
            .join(cnn["params_file"].as_str().unwrap());
        let tensors = checkpoint::read_tensors::<f64>(&file).unwrap_or_else(|e| panic!("{e}"));
        let params: Vec<(String, Tensor<f64>)> = tensors
            .iter()
            .filter_map(|(k, t)| k.strip_prefix("param/").map(|n| (n.to_string(), t.clone())))
            .collect();
        let shapes: Vec<(String, Vec<usize>)> = params
            .iter()
            .map(|(n, t)| (n.clone(), t.dims().to_vec()))
            .collect();
        for (name, shape) in cnn["param_shapes"].as_object().unwrap() {
            let want: Vec<usize> = shape
                .as_array()
                .unwrap()
                .iter()
                .map(|d| d.as_u64().unwrap() as usize)
                .collect();
            assert_eq!(
                shapes.iter().find(|(n, _)| n == name).map(|(_, s)| s),
                Some(&want),
                "param_shapes[{name}]"
            );
        }
        let x = tensor(&cnn["x"]);
        let spec = minatar_cnn([x.dims()[1], x.dims()[2], x.dims()[3]], &shapes);
        let (mut store, net) =
            store_with(|s| spec.build(s, "", &mut init::rng(0)).unwrap(), &params);
        let grads = |name: &str| {
            let key = format!("grad/{name}");
            tensors
                .iter()
                .find(|(k, _)| *k == key)
                .unwrap_or_else(|| panic!("no {key}"))
                .1
                .clone()
        };
        check_training_step(
            &format!("{} cnn", path.display()),
            &mut store,
            &net,
            cnn,
            &grads,
        );
    }
}

/// The optimizer of an `optim.json` run, from its torch class and hyperparameters.
fn optimizer(run: &Value) -> Box<dyn Optimizer<f64>> {
    let h = &run["hyperparams"];
    let get = |k: &str, default: f64| h[k].as_f64().unwrap_or(default);
    let lr = num(h, "lr");
    match run["optimizer"].as_str().unwrap() {
        "torch.optim.SGD" => Box::new(
            Sgd::new(lr)
                .momentum(get("momentum", 0.0))
                .dampening(get("dampening", 0.0))
                .weight_decay(get("weight_decay", 0.0))
                .nesterov(h["nesterov"].as_bool().unwrap_or(false)),
        ),
        name @ ("torch.optim.Adam" | "torch.optim.AdamW") => {
            assert!(
                !h["amsgrad"].as_bool().unwrap_or(false),
                "amsgrad is not supported"
            );
            let base = if name.ends_with('W') {
                Adam::adamw(lr)
            } else {
                Adam::new(lr)
            };
            let betas = h["betas"]
                .as_array()
                .map(|b| (b[0].as_f64().unwrap(), b[1].as_f64().unwrap()))
                .unwrap_or((0.9, 0.999));
            Box::new(
                base.betas(betas.0, betas.1)
                    .eps(get("eps", 1e-8))
                    .weight_decay(get(
                        "weight_decay",
                        if name.ends_with('W') { 0.01 } else { 0.0 },
                    )),
            )
        }
        "torch.optim.RMSprop" => Box::new(
            RmsProp::new(lr)
                .alpha(get("alpha", 0.99))
                .eps(get("eps", 1e-8))
                .weight_decay(get("weight_decay", 0.0))
                .momentum(get("momentum", 0.0))
                .centered(h["centered"].as_bool().unwrap_or(false)),
        ),
        other => panic!("optimizer {other} is not known to this test"),
    }
}

#[test]
fn optim_trajectories_match_torch() {
    for (path, doc) in docs_with("optim", "runs") {
        let (x, y) = (tensor(&doc["x"]), tensor(&doc["y"]));
        for run in doc["runs"].as_array().unwrap() {
            let name = format!("{} {}", path.display(), run["name"].as_str().unwrap());
            let mut store = ParamStore::new();
            let p = store.add("p", tensor(&doc["initial_params"]["p"])).unwrap();
            let q = store.add("q", tensor(&doc["initial_params"]["q"])).unwrap();
            let mut opt = optimizer(run);
            let (mut tape, mut bound) = (Tape::new(), Bound::new());
            for step in run["steps"].as_array().unwrap() {
                let t = step["step"].as_u64().unwrap();
                // loss = Σ (x·p + q − y)²
                tape.reset();
                store.bind_into(&mut tape, &mut bound);
                let (xv, yv) = (tape.input(&x), tape.input(&y));
                let xp = tape.matmul(xv, bound.var(p).unwrap()).unwrap();
                let pred = tape.add(xp, bound.var(q).unwrap()).unwrap();
                let d = tape.sub(pred, yv).unwrap();
                let sq = tape.square(d).unwrap();
                let loss = tape.sum_all(sq).unwrap();
                assert_close_f64(
                    &format!("{name} step {t} loss"),
                    tape.value(loss).unwrap().data(),
                    &[num(step, "loss_before")],
                );
                tape.backward(loss).unwrap();
                store.zero_grad();
                store.accumulate_grads(&tape, &bound).unwrap();
                for (id, key) in [(p, "p"), (q, "q")] {
                    assert_close_f64(
                        &format!("{name} step {t} grad {key}"),
                        store.grad(id).unwrap(),
                        tensor(&step["grads"][key]).data(),
                    );
                }
                opt.step(&mut store).unwrap();
                assert_eq!(opt.steps(), t);
                for (id, key) in [(p, "p"), (q, "q")] {
                    let want = tensor(&step["params_after"][key]);
                    assert_close(
                        &format!("{name} step {t} {key} after"),
                        store.value(id).unwrap().data(),
                        want.data(),
                        1e-8,
                        1e-12,
                    );
                }
            }
        }
    }
}

fn tensor_list(v: &Value) -> Vec<Tensor<f64>> {
    v.as_array().unwrap().iter().map(tensor).collect()
}

fn store_of(tensors: &[Tensor<f64>]) -> ParamStore<f64> {
    let mut s = ParamStore::new();
    for (i, t) in tensors.iter().enumerate() {
        s.add(format!("{i}"), t.clone()).unwrap();
    }
    s
}

#[test]
fn clip_grad_norm_matches_torch() {
    let docs = fixture_docs("optim");
    for (path, case) in cases_or_skip(&docs, "clip_grad_norm") {
        let name = format!("{} clip {}", path.display(), case["name"].as_str().unwrap());
        assert_eq!(
            num(case, "norm_type"),
            2.0,
            "{name}: only the 2-norm is supported"
        );
        let grads = tensor_list(&case["grads"]);
        let mut store = store_of(&grads);
        for (p, g) in store.iter_mut().zip(&grads) {
            p.grad_mut().copy_from_slice(g.data());
        }
        let norm = clip_grad_norm(&mut store, num(case, "max_norm")).unwrap();
        assert_close_f64(
            &format!("{name} total_norm"),
            &[norm],
            &[num(case, "total_norm")],
        );
        for (i, (p, want)) in store
            .iter()
            .zip(tensor_list(&case["clipped_grads"]))
            .enumerate()
        {
            assert_close_f64(&format!("{name} clipped grad {i}"), p.grad(), want.data());
        }
    }
}

#[test]
fn polyak_matches_torch() {
    let docs = fixture_docs("optim");
    for (path, case) in cases_or_skip(&docs, "polyak") {
        let name = format!(
            "{} polyak {}",
            path.display(),
            case["name"].as_str().unwrap()
        );
        let mut target = store_of(&tensor_list(&case["target"]));
        let source = store_of(&tensor_list(&case["source"]));
        target.polyak(&source, num(case, "tau")).unwrap();
        for (i, (p, want)) in target
            .iter()
            .zip(tensor_list(&case["new_target"]))
            .enumerate()
        {
            assert_close_f64(&format!("{name} tensor {i}"), p.value().data(), want.data());
        }
    }
}

/// Builds a network from the checkpoint's (name, shape) list and the input shape.
type BuildNet<'a> =
    dyn Fn(&[(String, Vec<usize>)], &[usize], &mut ParamStore<f32>) -> Sequential + 'a;

/// Loads a PyTorch-written f32 state_dict into `net`'s store and checks the
/// f32 and upcast f64 outputs.
fn check_interop(io_path: &Path, build: &BuildNet) {
    let io = read_json(io_path);
    let what = io_path.display().to_string();
    let weights = io_path
        .parent()
        .unwrap()
        .join(io["weights_file"].as_str().unwrap());
    let file_tensors = checkpoint::read_tensors::<f32>(&weights).unwrap_or_else(|e| panic!("{e}"));
    let shapes: Vec<(String, Vec<usize>)> = file_tensors
        .iter()
        .map(|(n, t)| (n.clone(), t.dims().to_vec()))
        .collect();
    let input = tensor(&io["input"]);
    let mut store = ParamStore::<f32>::new();
    let net = build(&shapes, input.dims(), &mut store);
    checkpoint::load(&weights, &mut store).unwrap_or_else(|e| panic!("{what}: {e}"));
    for (name, sum) in io["param_sums"].as_object().unwrap() {
        let p = store
            .get(name)
            .unwrap_or_else(|| panic!("{what}: no {name}"));
        let got: f64 = p.value().data().iter().map(|&v| v as f64).sum();
        assert_close(
            &format!("{what} param_sum {name}"),
            &[got],
            &[sum.as_f64().unwrap()],
            1e-9,
            1e-9,
        );
    }
    // f32, on an inference tape.
    let mut tape = Tape::<f32>::inference();
    let bound = store.bind(&mut tape);
    let x = tape.input(&input.cast::<f32>());
    let y = net.forward(&mut tape, &bound, x).unwrap();
    let got: Vec<f64> = tape
        .value(y)
        .unwrap()
        .data()
        .iter()
        .map(|&v| v as f64)
        .collect();
    assert_close(
        &format!("{what} f32 output"),
        &got,
        tensor(&io["output"]).data(),
        1e-5,
        1e-5,
    );
    // f64 from the same weights.
    let store64 = store.cast::<f64>();
    let mut tape = Tape::<f64>::inference();
    let bound = store64.bind(&mut tape);
    let x = tape.input(&input);
    let y = net.forward(&mut tape, &bound, x).unwrap();
    assert_close_f64(
        &format!("{what} f64 output"),
        tape.value(y).unwrap().data(),
        tensor(&io["output_f64_from_same_weights"]).data(),
    );
}

#[test]
fn interop_mlp_runs_pytorch_weights() {
    for path in interop_files(false) {
        let act = activation_of(&read_json(&path)["architecture"]);
        check_interop(&path, &|shapes, _, store| {
            Mlp::new(&mlp_sizes(shapes), act)
                .build(store, "", &mut init::rng(0))
                .unwrap()
        });
    }
}

#[test]
fn interop_cnn_runs_pytorch_weights() {
    for path in interop_files(true) {
        check_interop(&path, &|shapes, input, store| {
            minatar_cnn([input[1], input[2], input[3]], shapes)
                .build(store, "", &mut init::rng(0))
                .unwrap()
        });
    }
}
