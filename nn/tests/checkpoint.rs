//! Checkpoints: a save → load round trip reproduces every bit (parameters
//! and optimizer state, f32 and f64); every mismatch between a file and a
//! store is an error that names what is wrong, and leaves the store as it
//! was; truncated and bit-flipped files never panic and are refused.

use drl_autograd::{Tape, Tensor};
use drl_nn::checkpoint::{self, from_bytes, to_bytes};
use drl_nn::{
    init, Activation, Adam, Bound, Error, Mlp, Optimizer, ParamStore, RmsProp, Scalar, Sequential,
    Sgd,
};

fn net<S: Scalar>(seed: u64) -> (ParamStore<S>, Sequential) {
    let mut store = ParamStore::new();
    let net = Mlp::new(&[3, 5, 2], Activation::Tanh)
        .build(&mut store, "q", &mut init::rng(seed))
        .unwrap();
    (store, net)
}

/// One MSE training step of `net` on fixed data.
fn train_step<S: Scalar>(store: &mut ParamStore<S>, net: &Sequential, opt: &mut dyn Optimizer<S>) {
    let x = Tensor::from_vec(
        &[4, 3],
        (0..12).map(|i| S::from_f64(i as f64 / 7.0 - 0.8)).collect(),
    )
    .unwrap();
    let y = Tensor::from_vec(
        &[4, 2],
        (0..8).map(|i| S::from_f64((i % 3) as f64 - 1.0)).collect(),
    )
    .unwrap();
    let mut tape = Tape::new();
    let mut bound = Bound::new();
    store.bind_into(&mut tape, &mut bound);
    let (xv, yv) = (tape.input(&x), tape.input(&y));
    let out = net.forward(&mut tape, &bound, xv).unwrap();
    let loss = tape.mse_loss(out, yv).unwrap();
    tape.backward(loss).unwrap();
    store.zero_grad();
    store.accumulate_grads(&tape, &bound).unwrap();
    opt.step(store).unwrap();
}

fn bits<S: Scalar>(store: &ParamStore<S>) -> Vec<u64> {
    store
        .iter()
        .flat_map(|p| p.value().data().iter().map(|v| v.to_f64().to_bits()))
        .collect()
}

/// Makes a fresh optimizer of one kind.
type MakeOptimizer = Box<dyn Fn() -> Box<dyn Optimizer<f64>>>;

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("drl-nn-checkpoint-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn round_trip_reproduces_every_bit_f32_and_f64() {
    let dir = temp_dir("roundtrip");
    let (a32, _) = net::<f32>(1);
    let path = dir.join("f32.safetensors");
    checkpoint::save(&path, &a32).unwrap();
    let (mut b32, _) = net::<f32>(2);
    assert_ne!(bits(&a32), bits(&b32));
    checkpoint::load(&path, &mut b32).unwrap();
    assert_eq!(bits(&a32), bits(&b32));

    let (a64, _) = net::<f64>(3);
    let path = dir.join("f64.safetensors");
    checkpoint::save(&path, &a64).unwrap();
    let (mut b64, _) = net::<f64>(4);
    checkpoint::load(&path, &mut b64).unwrap();
    assert_eq!(bits(&a64), bits(&b64));
    // No temporary file is left beside the checkpoints.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["f32.safetensors", "f64.safetensors"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn checkpoint_uses_state_dict_names_shapes_and_dtypes() {
    let (store, _) = net::<f32>(5);
    let tensors =
        checkpoint::read_tensors_from_bytes::<f32>("test", &to_bytes(&store, None).unwrap())
            .unwrap();
    let got: Vec<(&str, &[usize])> = tensors
        .iter()
        .map(|(n, t)| (n.as_str(), t.dims()))
        .collect();
    assert_eq!(
        got,
        [
            ("q.0.bias", &[5][..]),
            ("q.0.weight", &[5, 3]),
            ("q.2.bias", &[2]),
            ("q.2.weight", &[2, 5])
        ]
    );
    // The same bytes read as f64 are a dtype error naming the tensor.
    let err = checkpoint::read_tensors_from_bytes::<f64>("test", &to_bytes(&store, None).unwrap())
        .unwrap_err();
    assert!(matches!(err, Error::DtypeMismatch { .. }), "{err}");
}

#[test]
fn optimizer_state_round_trip_resumes_the_same_trajectory() {
    let dir = temp_dir("optim");
    let optimizers: Vec<(&str, MakeOptimizer)> = vec![
        ("adam", Box::new(|| Box::new(Adam::new(1e-2)))),
        ("adamw", Box::new(|| Box::new(Adam::adamw(1e-2)))),
        ("sgd", Box::new(|| Box::new(Sgd::new(1e-2).momentum(0.9)))),
        (
            "rmsprop",
            Box::new(|| Box::new(RmsProp::new(1e-3).centered(true).momentum(0.5))),
        ),
    ];
    for (name, make) in optimizers {
        // Uninterrupted: 6 steps.
        let (mut s1, n) = net::<f64>(6);
        let mut o1 = make();
        for _ in 0..6 {
            train_step(&mut s1, &n, o1.as_mut());
        }
        // Interrupted after 3 steps: save, load into fresh objects, 3 more.
        let (mut s2, _) = net::<f64>(6);
        let mut o2 = make();
        for _ in 0..3 {
            train_step(&mut s2, &n, o2.as_mut());
        }
        let path = dir.join(format!("{name}.safetensors"));
        checkpoint::save_with_optimizer(&path, &s2, o2.as_ref()).unwrap();
        let (mut s3, _) = net::<f64>(99);
        let mut o3 = make();
        checkpoint::load_with_optimizer(&path, &mut s3, o3.as_mut()).unwrap();
        assert_eq!(o3.steps(), 3, "{name}");
        assert_eq!(o3.state(), o2.state(), "{name}");
        for _ in 0..3 {
            train_step(&mut s3, &n, o3.as_mut());
        }
        assert_eq!(bits(&s1), bits(&s3), "{name}: resumed trajectory differs");
        // The parameters alone load from the same file without an optimizer.
        let (mut s4, _) = net::<f64>(100);
        checkpoint::load(&path, &mut s4).unwrap();
        assert_eq!(bits(&s4), bits(&s2));
    }
    // State of one optimizer does not load into another.
    let (mut s, n) = net::<f64>(7);
    let mut adam = Adam::new(1e-3);
    train_step(&mut s, &n, &mut adam);
    let bytes = to_bytes(&s, Some(&adam)).unwrap();
    let err = from_bytes(&bytes, &mut s, Some(&mut RmsProp::new(1e-3))).unwrap_err();
    assert!(err.to_string().contains("adam"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mismatches_are_errors_that_leave_the_store_unchanged() {
    let (saved, _) = net::<f32>(8);
    let bytes = to_bytes(&saved, None).unwrap();

    // Missing and unexpected names.
    let mut other = ParamStore::<f32>::new();
    Mlp::new(&[3, 5, 2], Activation::Tanh)
        .build(&mut other, "pi", &mut init::rng(0))
        .unwrap();
    let before = other.clone();
    let err = from_bytes(&bytes, &mut other, None).unwrap_err();
    match &err {
        Error::NameMismatch {
            missing,
            unexpected,
        } => {
            assert_eq!(
                missing,
                &["pi.0.bias", "pi.0.weight", "pi.2.bias", "pi.2.weight"]
            );
            assert_eq!(
                unexpected,
                &["q.0.bias", "q.0.weight", "q.2.bias", "q.2.weight"]
            );
        }
        e => panic!("expected a name mismatch, got {e}"),
    }
    assert!(
        err.to_string().contains("missing") && err.to_string().contains("q.0.weight"),
        "{err}"
    );
    assert_eq!(other, before);

    // Wrong shapes: a wider hidden layer.
    let mut wide = ParamStore::<f32>::new();
    Mlp::new(&[3, 6, 2], Activation::Tanh)
        .build(&mut wide, "q", &mut init::rng(0))
        .unwrap();
    let before = wide.clone();
    let err = from_bytes(&bytes, &mut wide, None).unwrap_err();
    assert!(
        matches!(&err, Error::ShapeMismatch { name, expected, found } if name == "q.0.weight" && expected == &[6, 3] && found == &[5, 3]),
        "{err}"
    );
    assert_eq!(wide, before);

    // Wrong dtype: an f32 file into an f64 store.
    let (mut f64_store, _) = net::<f64>(9);
    let before = f64_store.clone();
    let err = from_bytes(&bytes, &mut f64_store, None).unwrap_err();
    assert!(
        matches!(&err, Error::DtypeMismatch { expected, found, .. } if expected == "F64" && found == "F32"),
        "{err}"
    );
    assert_eq!(f64_store, before);

    // An optimizer load from a file without optimizer state.
    let (mut s, _) = net::<f32>(8);
    let err = from_bytes(&bytes, &mut s, Some(&mut Adam::new(1e-3))).unwrap_err();
    assert!(err.to_string().contains("optim/step"), "{err}");

    // A file that does not exist.
    let err = checkpoint::load("/nonexistent/dir/x.safetensors", &mut s).unwrap_err();
    assert!(
        matches!(err, Error::Io { .. })
            && err.to_string().contains("/nonexistent/dir/x.safetensors"),
        "{err}"
    );
    let err = checkpoint::save("/nonexistent/dir/x.safetensors", &s).unwrap_err();
    assert!(matches!(err, Error::Io { .. }), "{err}");
}

#[test]
fn truncated_files_are_errors_at_every_length() {
    let (saved, _) = net::<f32>(10);
    let mut opt = Adam::new(1e-3);
    let (mut s, n) = net::<f32>(10);
    train_step(&mut s, &n, &mut opt);
    for bytes in [
        to_bytes(&saved, None).unwrap(),
        to_bytes(&s, Some(&opt)).unwrap(),
    ] {
        for len in 0..bytes.len() {
            let (mut target, _) = net::<f32>(11);
            let before = target.clone();
            let mut adam = Adam::new(1e-3);
            let err = from_bytes(&bytes[..len], &mut target, Some(&mut adam));
            assert!(
                matches!(err, Err(Error::Corrupt { .. })),
                "length {len} of {}: {err:?}",
                bytes.len()
            );
            assert!(from_bytes(&bytes[..len], &mut target, None).is_err());
            assert_eq!(target, before);
        }
    }
}

/// Every single-bit flip of a checkpoint, in its length prefix, its header
/// or its data, parameters and optimizer state alike, is refused, and
/// leaves the store and the optimizer as they were (the checksum covers
/// what the parser alone would accept: a flipped weight, a flipped
/// metadata value).
#[test]
fn every_single_bit_flip_is_refused_and_changes_nothing() {
    let mut opt = Adam::new(1e-3);
    let (mut saved, n) = net::<f32>(12);
    train_step(&mut saved, &n, &mut opt);
    let bytes = to_bytes(&saved, Some(&opt)).unwrap();
    let header_end = 8 + u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let (mut target, _) = net::<f32>(14);
    let before = target.clone();
    let mut adam = Adam::new(1e-3);
    let mut checksum_errors = 0;
    for at in 0..bytes.len() {
        for bit in 0..8 {
            let mut corrupt = bytes.clone();
            corrupt[at] ^= 1 << bit;
            let err = from_bytes(&corrupt, &mut target, Some(&mut adam))
                .expect_err(&format!("flip of bit {bit} at byte {at} was accepted"));
            assert!(matches!(err, Error::Corrupt { .. }), "byte {at}: {err}");
            if at >= header_end {
                assert!(
                    err.to_string()
                        .contains("checksum mismatch: the file is damaged"),
                    "byte {at}: {err}"
                );
            }
            if err.to_string().contains("checksum mismatch") {
                checksum_errors += 1;
            }
            assert!(from_bytes(&corrupt, &mut target, None).is_err());
        }
    }
    assert_eq!(target, before);
    assert_eq!(adam.steps(), 0);
    assert!(checksum_errors >= 8 * (bytes.len() - header_end));
}

#[test]
fn an_extra_tensor_is_an_unexpected_name() {
    // Loading only succeeds for exactly the store's names: an extra tensor is unexpected.
    let (mut a, _) = net::<f32>(15);
    let (mut b, _) = net::<f32>(16);
    b.add("extra", Tensor::zeros(&[2]).unwrap()).unwrap();
    let err = from_bytes(&to_bytes(&b, None).unwrap(), &mut a, None).unwrap_err();
    assert!(
        matches!(&err, Error::NameMismatch { missing, unexpected } if missing.is_empty() && unexpected == &["extra"]),
        "{err}"
    );
}

/// Several stores with their own optimizers in one file (an agent's actor
/// and critic): a round trip restores every part and resumes the same
/// trajectories; a file missing a part, or holding one the loader does not
/// expect, is refused and changes nothing.
#[test]
fn parts_round_trip_and_are_strict() {
    use drl_nn::checkpoint::{load_parts, save_parts, Part, PartMut};
    let dir = temp_dir("parts");
    let path = dir.join("agent.safetensors");
    let (mut actor, actor_net) = net::<f32>(1);
    let (mut critic, critic_net) = net::<f32>(2);
    let (mut actor_opt, mut critic_opt) = (Adam::new(1e-2), Adam::new(3e-2));
    train_step(&mut actor, &actor_net, &mut actor_opt);
    for _ in 0..2 {
        train_step(&mut critic, &critic_net, &mut critic_opt);
    }
    save_parts(
        &path,
        &[
            Part {
                prefix: "actor.",
                store: &actor,
                optimizer: Some(&actor_opt),
            },
            Part {
                prefix: "qf.",
                store: &critic,
                optimizer: Some(&critic_opt),
            },
        ],
        &[("note", "two parts".to_string())],
    )
    .unwrap();
    assert_eq!(
        checkpoint::read_metadata(&path).unwrap()["qf.optimizer"],
        "adam"
    );

    let (mut actor2, _) = net::<f32>(3);
    let (mut critic2, _) = net::<f32>(4);
    let (mut actor_opt2, mut critic_opt2) = (Adam::new(1e-2), Adam::new(3e-2));
    load_parts(
        &path,
        &mut [
            PartMut {
                prefix: "actor.",
                store: &mut actor2,
                optimizer: Some(&mut actor_opt2),
            },
            PartMut {
                prefix: "qf.",
                store: &mut critic2,
                optimizer: Some(&mut critic_opt2),
            },
        ],
    )
    .unwrap();
    assert_eq!(bits(&actor2), bits(&actor));
    assert_eq!(bits(&critic2), bits(&critic));
    assert_eq!((actor_opt2.steps(), critic_opt2.steps()), (1, 2));
    train_step(&mut critic, &critic_net, &mut critic_opt);
    train_step(&mut critic2, &critic_net, &mut critic_opt2);
    assert_eq!(bits(&critic2), bits(&critic), "resumed trajectory");

    // Only the actor expected: the critic's keys are unexpected.
    let (mut lone, _) = net::<f32>(5);
    let before = bits(&lone);
    let err = load_parts(
        &path,
        &mut [PartMut {
            prefix: "actor.",
            store: &mut lone,
            optimizer: None,
        }],
    )
    .unwrap_err();
    assert!(
        matches!(&err, Error::NameMismatch { unexpected, .. } if unexpected.iter().any(|n| n == "qf.q.0.weight")),
        "{err:?}"
    );
    assert_eq!(bits(&lone), before);

    // A part the file lacks: missing names, nothing changed.
    let (mut a, _) = net::<f32>(6);
    let (mut b, _) = net::<f32>(7);
    let (mut c, _) = net::<f32>(8);
    let before = (bits(&a), bits(&b));
    let err = load_parts(
        &path,
        &mut [
            PartMut {
                prefix: "actor.",
                store: &mut a,
                optimizer: None,
            },
            PartMut {
                prefix: "qf.",
                store: &mut b,
                optimizer: None,
            },
            PartMut {
                prefix: "qf_target.",
                store: &mut c,
                optimizer: None,
            },
        ],
    )
    .unwrap_err();
    assert!(
        matches!(&err, Error::NameMismatch { missing, .. } if missing.iter().any(|n| n == "qf_target.q.0.weight")),
        "{err:?}"
    );
    assert_eq!((bits(&a), bits(&b)), before);
    std::fs::remove_dir_all(&dir).ok();
}
