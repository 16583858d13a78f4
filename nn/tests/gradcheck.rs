//! Every layer passes a finite-difference gradient check in f64: the
//! gradients `backward` gives for the input and for every parameter agree
//! with central differences (PyTorch's gradcheck tolerances).

use drl_autograd::{gradcheck, gradcheck_directional, GradcheckOptions, Tape, Tensor, Var};
use drl_nn::{
    init, Activation, Bound, Cnn, Conv2d, Flatten, LayerInit, Linear, Mlp, ParamStore, Sequential,
};

/// Turns a layer error into an autograd error for the gradcheck closure.
fn ag(e: drl_nn::Error) -> drl_autograd::Error {
    match e {
        drl_nn::Error::Autograd(e) => e,
        other => drl_autograd::Error::InvalidArgument {
            op: "layer",
            message: other.to_string(),
        },
    }
}

/// A random tensor with entries in [-1, 1), from a seeded generator.
fn random(dims: &[usize], seed: u64) -> Tensor<f64> {
    let mut rng = init::rng(seed);
    let n = dims.iter().product();
    Tensor::from_vec(
        dims,
        (0..n)
            .map(|_| 2.0 * init::uniform01(&mut rng) - 1.0)
            .collect(),
    )
    .unwrap()
}

/// The input followed by every parameter of `store`, as gradcheck inputs.
fn inputs(x: Tensor<f64>, store: &ParamStore<f64>) -> Vec<Tensor<f64>> {
    std::iter::once(x)
        .chain(store.iter().map(|p| p.value().clone()))
        .collect()
}

/// The check's closure for `net`: vars[0] is the input, the rest the parameters.
fn run_net<'a>(
    net: &'a Sequential,
) -> impl Fn(&mut Tape<f64>, &[Var]) -> drl_autograd::Result<Var> + 'a {
    move |tape, vars| {
        let bound = Bound::from_vars(vars[1..].to_vec());
        net.forward(tape, &bound, vars[0]).map_err(ag)
    }
}

#[test]
fn linear_gradients_match_finite_differences() {
    let mut store = ParamStore::new();
    let layer = Linear::new(
        &mut store,
        "fc",
        5,
        3,
        true,
        LayerInit::pytorch(),
        &mut init::rng(1),
    )
    .unwrap();
    let f = |tape: &mut Tape<f64>, v: &[Var]| {
        layer
            .forward(tape, &Bound::from_vars(v[1..].to_vec()), v[0])
            .map_err(ag)
    };
    gradcheck(
        f,
        &inputs(random(&[4, 5], 2), &store),
        GradcheckOptions::default(),
    )
    .unwrap();
}

#[test]
fn linear_without_bias_gradients_match_finite_differences() {
    let mut store = ParamStore::new();
    let layer = Linear::new(
        &mut store,
        "fc",
        3,
        2,
        false,
        LayerInit::pytorch(),
        &mut init::rng(1),
    )
    .unwrap();
    assert_eq!(store.names().collect::<Vec<_>>(), ["fc.weight"]);
    let f = |tape: &mut Tape<f64>, v: &[Var]| {
        layer
            .forward(tape, &Bound::from_vars(v[1..].to_vec()), v[0])
            .map_err(ag)
    };
    gradcheck(
        f,
        &inputs(random(&[1, 3], 3), &store),
        GradcheckOptions::default(),
    )
    .unwrap();
}

#[test]
fn conv2d_gradients_match_finite_differences() {
    for (stride, padding) in [([1, 1], [0, 0]), ([2, 2], [1, 1]), ([2, 1], [0, 1])] {
        let mut store = ParamStore::new();
        let conv = Conv2d::new(
            &mut store,
            "c",
            2,
            3,
            [3, 3],
            stride,
            padding,
            true,
            LayerInit::pytorch(),
            &mut init::rng(4),
        )
        .unwrap();
        let f = |tape: &mut Tape<f64>, v: &[Var]| {
            conv.forward(tape, &Bound::from_vars(v[1..].to_vec()), v[0])
                .map_err(ag)
        };
        gradcheck(
            f,
            &inputs(random(&[2, 2, 6, 5], 5), &store),
            GradcheckOptions::default(),
        )
        .unwrap();
    }
}

#[test]
fn activations_gradients_match_finite_differences() {
    // Inputs kept away from the kinks of relu / leaky relu / elu.
    let mut x = random(&[3, 7], 6);
    for v in x.data_mut() {
        if v.abs() < 0.05 {
            *v += 0.1;
        }
    }
    for act in [
        Activation::Identity,
        Activation::Relu,
        Activation::Tanh,
        Activation::Sigmoid,
        Activation::leaky_relu(),
        Activation::LeakyRelu {
            negative_slope: 0.2,
        },
        Activation::Elu { alpha: 1.0 },
        Activation::softplus(),
    ] {
        // y = act(x)·2, so that the identity also records an op.
        let f = |tape: &mut Tape<f64>, v: &[Var]| {
            let y = act.forward(tape, v[0]).map_err(ag)?;
            tape.mul_scalar(y, 2.0)
        };
        gradcheck(f, std::slice::from_ref(&x), GradcheckOptions::default())
            .unwrap_or_else(|e| panic!("{act:?}: {e}"));
    }
}

#[test]
fn flatten_gradients_match_finite_differences() {
    let f = |tape: &mut Tape<f64>, v: &[Var]| Flatten.forward(tape, v[0]).map_err(ag);
    gradcheck(f, &[random(&[2, 3, 2, 2], 7)], GradcheckOptions::default()).unwrap();
}

#[test]
fn mlp_gradients_match_finite_differences() {
    for act in [Activation::Tanh, Activation::Elu { alpha: 1.0 }] {
        let mut store = ParamStore::new();
        let net = Mlp::new(&[3, 8, 6, 2], act)
            .output_activation(Activation::Tanh)
            .build(&mut store, "pi", &mut init::rng(8))
            .unwrap();
        gradcheck(
            run_net(&net),
            &inputs(random(&[4, 3], 9), &store),
            GradcheckOptions::default(),
        )
        .unwrap();
    }
}

#[test]
fn minatar_cnn_gradients_match_finite_differences() {
    // A small MinAtar-shaped net (conv 16 3×3 → relu → flatten → 128 → relu → 3)
    // on 2×6×6 inputs; directional checks keep the cost down.
    let mut store = ParamStore::new();
    let net = Cnn::minatar([2, 6, 6])
        .head(3)
        .build(&mut store, "", &mut init::rng(10))
        .unwrap();
    let opts = GradcheckOptions::default();
    gradcheck_directional(
        run_net(&net),
        &inputs(random(&[2, 2, 6, 6], 11), &store),
        8,
        opts,
    )
    .unwrap();
}

#[test]
fn a_networks_fused_activation_and_flatten_equal_the_layers_one_by_one() {
    // Sequential records a ReLU followed by Flatten as one node; run layer
    // by layer, they are two. Values and gradients agree to the bit.
    let mut store = ParamStore::<f64>::new();
    let net = Cnn::minatar([2, 6, 6])
        .head(3)
        .build(&mut store, "", &mut init::rng(13))
        .unwrap();
    let x = random(&[3, 2, 6, 6], 14);
    let mut results = Vec::new();
    for fused in [true, false] {
        let mut tape = Tape::new();
        let bound = store.bind(&mut tape);
        let input = tape.param(&x);
        let out = if fused {
            net.forward(&mut tape, &bound, input).unwrap()
        } else {
            let mut h = input;
            for layer in net.layers() {
                h = layer.forward(&mut tape, &bound, h).unwrap();
            }
            h
        };
        let sq = tape.mul(out, out).unwrap();
        let loss = tape.sum_all(sq).unwrap();
        tape.backward(loss).unwrap();
        let mut all = vec![tape.value(out).unwrap().data().to_vec()];
        all.push(tape.grad(input).unwrap().to_vec());
        for &v in bound.vars() {
            all.push(tape.grad(v).unwrap().to_vec());
        }
        results.push((all, tape.len()));
    }
    let ((fused, fused_nodes), (layered, layered_nodes)) = (&results[0], &results[1]);
    assert_eq!(fused, layered);
    assert_eq!(
        *fused_nodes + 1,
        *layered_nodes,
        "the reshape node is saved"
    );
}

#[test]
fn nature_cnn_gradients_match_finite_differences() {
    // The Nature trunk on the smallest input it accepts (36×36 → 8 → 3 → 1).
    let mut store = ParamStore::new();
    let net = Cnn::nature([1, 36, 36])
        .head(2)
        .build(&mut store, "", &mut init::rng(12))
        .unwrap();
    let opts = GradcheckOptions::default();
    gradcheck_directional(
        run_net(&net),
        &inputs(random(&[1, 1, 36, 36], 13), &store),
        4,
        opts,
    )
    .unwrap();
}
