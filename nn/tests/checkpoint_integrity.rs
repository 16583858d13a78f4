//! Checkpoint integrity: every file carries a checksum over its tensors
//! and metadata, and every reader refuses a file that fails it, so that a
//! damaged file never loads silently; files written before the checksum
//! still load and say that they have none; NaN and infinity are refused by
//! name; truncations and bit flips anywhere never panic and are refused.

use drl_autograd::{Tape, Tensor};
use drl_nn::checkpoint::{
    self, checksum_of, from_bytes, has_checksum_from_bytes, load_parts, read_metadata_from_bytes,
    read_tensors_from_bytes, save_parts, to_bytes, to_bytes_parts, Part, PartMut,
    CHECKSUM_ALGORITHM, CHECKSUM_ALGORITHM_KEY, CHECKSUM_KEY,
};
use drl_nn::{
    init, Activation, Adam, Bound, Error, Mlp, Optimizer, ParamStore, Scalar, Sequential,
};
use proptest::prelude::*;
use safetensors::tensor::TensorView;
use safetensors::SafeTensors;
use std::collections::HashMap;

const DAMAGED: &str = "checksum mismatch: the file is damaged";

fn net<S: Scalar>(seed: u64) -> (ParamStore<S>, Sequential) {
    let mut store = ParamStore::new();
    let net = Mlp::new(&[3, 5, 2], Activation::Tanh)
        .build(&mut store, "q", &mut init::rng(seed))
        .unwrap();
    (store, net)
}

/// One MSE training step, so that the optimizer has state to save.
fn train_step<S: Scalar>(store: &mut ParamStore<S>, net: &Sequential, opt: &mut dyn Optimizer<S>) {
    let x = Tensor::from_vec(
        &[4, 3],
        (0..12).map(|i| S::from_f64(i as f64 / 7.0 - 0.8)).collect(),
    )
    .unwrap();
    let y = Tensor::from_vec(&[4, 2], (0..8).map(|i| S::from_f64(i as f64)).collect()).unwrap();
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

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("drl-nn-integrity-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A trained store and its Adam, and their checkpoint with a note.
fn trained(seed: u64) -> (ParamStore<f32>, Adam<f32>, Vec<u8>) {
    let (mut store, n) = net::<f32>(seed);
    let mut opt = Adam::new(1e-2);
    train_step(&mut store, &n, &mut opt);
    let bytes = checkpoint::to_bytes_with_metadata(
        &store,
        Some(&opt),
        &[("note", "resume here".to_string())],
    )
    .unwrap();
    (store, opt, bytes)
}

/// The file `bytes` written again as another writer would: its metadata
/// edited by `edit`, its tensors as they are, and the checksum recomputed
/// with [`checksum_of`] when `checksum` (else both checksum keys dropped, as
/// in a file from before checksums).
fn rewrite(
    bytes: &[u8],
    edit: impl FnOnce(&mut HashMap<String, String>),
    checksum: bool,
) -> Vec<u8> {
    let st = SafeTensors::deserialize(bytes).unwrap();
    let mut metadata = SafeTensors::read_metadata(bytes)
        .unwrap()
        .1
        .metadata()
        .clone()
        .unwrap_or_default();
    metadata.remove(CHECKSUM_KEY);
    metadata.remove(CHECKSUM_ALGORITHM_KEY);
    edit(&mut metadata);
    let tensors: Vec<(String, TensorView<'_>)> = st.tensors();
    if checksum {
        metadata.insert(
            CHECKSUM_ALGORITHM_KEY.to_string(),
            CHECKSUM_ALGORITHM.to_string(),
        );
        let sum = checksum_of(
            tensors
                .iter()
                .map(|(n, v)| (n.as_str(), v.dtype(), v.shape(), v.data())),
            &metadata,
        );
        metadata.insert(CHECKSUM_KEY.to_string(), format!("{sum:016x}"));
    }
    safetensors::serialize(tensors.iter().map(|(n, v)| (n.as_str(), v)), Some(metadata)).unwrap()
}

/// Every reader of bytes refuses `bytes`; a load changes nothing.
fn assert_refused_everywhere(bytes: &[u8], what: &str) -> Error {
    let (mut store, _) = net::<f32>(99);
    let before = store.clone();
    let mut adam = Adam::new(1e-2);
    let err = from_bytes(bytes, &mut store, Some(&mut adam))
        .expect_err(&format!("{what}: accepted by from_bytes"));
    assert!(from_bytes(bytes, &mut store, None).is_err(), "{what}");
    assert_eq!(store, before, "{what}");
    assert_eq!(adam.steps(), 0, "{what}");
    assert!(
        read_tensors_from_bytes::<f32>("bytes", bytes).is_err(),
        "{what}"
    );
    assert!(read_metadata_from_bytes("bytes", bytes).is_err(), "{what}");
    assert!(has_checksum_from_bytes("bytes", bytes).is_err(), "{what}");
    err
}

#[test]
fn round_trips_are_exact_and_carry_a_verified_checksum() {
    let dir = temp_dir("roundtrip");
    let path = dir.join("agent.safetensors");
    let (actor, actor_opt, _) = trained(1);
    let (critic, critic_opt, _) = trained(2);
    // Stale checksum keys among the extras (metadata read from an earlier
    // checkpoint) are replaced, not written.
    let extra = [
        ("note", "two parts".to_string()),
        (CHECKSUM_KEY, "0123456789abcdef".to_string()),
        (CHECKSUM_ALGORITHM_KEY, "crc32".to_string()),
    ];
    let parts = [
        Part {
            prefix: "actor.",
            store: &actor,
            optimizer: Some(&actor_opt as &dyn Optimizer<f32>),
        },
        Part {
            prefix: "qf.",
            store: &critic,
            optimizer: Some(&critic_opt),
        },
    ];
    save_parts(&path, &parts, &extra).unwrap();
    assert!(checkpoint::has_checksum(&path).unwrap());
    let metadata = checkpoint::read_metadata(&path).unwrap();
    assert_eq!(metadata["note"], "two parts");
    assert_eq!(metadata[CHECKSUM_ALGORITHM_KEY], CHECKSUM_ALGORITHM);
    let sum = &metadata[CHECKSUM_KEY];
    assert!(
        sum.len() == 16
            && sum
                .chars()
                .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()),
        "{sum}"
    );
    assert_ne!(sum, "0123456789abcdef");
    // Written again, the header's JSON may come in another order (the
    // metadata is a hash map): the checksum does not depend on it.
    let again = to_bytes_parts(&parts, &extra).unwrap();
    assert!(has_checksum_from_bytes("again", &again).unwrap());
    assert_eq!(read_metadata_from_bytes("again", &again).unwrap(), metadata);

    let (mut actor2, _) = net::<f32>(3);
    let (mut critic2, _) = net::<f32>(4);
    let (mut actor_opt2, mut critic_opt2) = (Adam::new(1e-2), Adam::new(1e-2));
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
    assert_eq!(actor_opt2.state(), actor_opt.state());
    assert_eq!(critic_opt2.state(), critic_opt.state());

    // Metadata read back can be passed on whole to the next save.
    let passed: Vec<(&str, String)> = metadata
        .iter()
        .map(|(k, v)| (k.as_str(), v.clone()))
        .collect();
    let again = to_bytes_parts(&parts, &passed).unwrap();
    assert!(has_checksum_from_bytes("again", &again).unwrap());
    assert_eq!(read_metadata_from_bytes("again", &again).unwrap(), metadata);

    // One store, f64, through the file API.
    let (a64, _) = net::<f64>(5);
    let path64 = dir.join("f64.safetensors");
    checkpoint::save(&path64, &a64).unwrap();
    let (mut b64, _) = net::<f64>(6);
    checkpoint::load(&path64, &mut b64).unwrap();
    assert_eq!(bits(&a64), bits(&b64));
    let tensors = checkpoint::read_tensors::<f64>(&path64).unwrap();
    assert_eq!(tensors.len(), a64.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn another_writer_reproduces_the_checksum() {
    // Metadata in another order and the checksum computed by `checksum_of`
    // from the parsed file: it verifies, so the definition is complete.
    let (store, opt, bytes) = trained(7);
    let other = rewrite(
        &bytes,
        |m| {
            m.insert("zzz".to_string(), "last".to_string());
            m.insert("aaa".to_string(), "first".to_string());
        },
        true,
    );
    assert!(has_checksum_from_bytes("other", &other).unwrap());
    let (mut s, _) = net::<f32>(8);
    let mut o = Adam::new(1e-2);
    from_bytes(&other, &mut s, Some(&mut o)).unwrap();
    assert_eq!(bits(&s), bits(&store));
    assert_eq!(o.state(), opt.state());
}

#[test]
fn a_weight_with_a_flipped_exponent_bit_is_refused() {
    // The case: one exponent bit of a weight flipped turns 0.3 into
    // about 1e37, which parses as well as the right value.
    let (_, _, bytes) = trained(9);
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let view = st.tensor("q.0.weight").unwrap();
    let header_end = bytes.len()
        - st.tensors()
            .iter()
            .map(|(_, v)| v.data().len())
            .sum::<usize>();
    let data_start = bytes
        .windows(view.data().len())
        .position(|w| w == view.data())
        .unwrap();
    assert!(data_start >= header_end);
    let mut corrupt = bytes.clone();
    corrupt[data_start + 3] ^= 0x40; // bit 30: the exponent's top bit
    let flipped = f32::from_le_bytes(corrupt[data_start..data_start + 4].try_into().unwrap());
    assert!(flipped.is_finite() && flipped.abs() > 1e30, "{flipped}");
    let err = assert_refused_everywhere(&corrupt, "exponent flip");
    assert!(matches!(err, Error::Corrupt { .. }), "{err}");
    assert!(err.to_string().contains(DAMAGED), "{err}");
}

#[test]
fn every_bit_of_every_metadata_key_and_value_is_guarded() {
    let (_, _, bytes) = trained(10);
    let metadata = read_metadata_from_bytes("bytes", &bytes).unwrap();
    // `format`, `optimizer`, `note` and the checksum pair itself.
    assert_eq!(metadata.len(), 5, "{metadata:?}");
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header = &bytes[8..8 + header_len];
    for (key, value) in &metadata {
        let pair = format!("\"{key}\":\"{value}\"");
        let at = 8 + header
            .windows(pair.len())
            .position(|w| w == pair.as_bytes())
            .unwrap_or_else(|| panic!("{pair} not in the header"));
        // Every byte of the key and the value, quotes excluded.
        for i in (at + 1..at + 1 + key.len()).chain(at + key.len() + 4..at + pair.len() - 1) {
            for bit in 0..8 {
                let mut corrupt = bytes.clone();
                corrupt[i] ^= 1 << bit;
                let err = assert_refused_everywhere(&corrupt, &format!("{key} byte {i} bit {bit}"));
                assert!(matches!(err, Error::Corrupt { .. }), "{err}");
            }
        }
        // A flip inside a value that stays valid JSON is the checksum's to
        // catch, and it says so.
        let mut corrupt = bytes.clone();
        corrupt[at + key.len() + 4] ^= 0x01;
        let err = from_bytes(&corrupt, &mut net::<f32>(0).0, None).unwrap_err();
        assert!(err.to_string().contains(DAMAGED), "{key}: {err}");
    }
}

#[test]
fn legacy_files_without_a_checksum_load_and_say_so() {
    let dir = temp_dir("legacy");
    let (store, opt, bytes) = trained(11);
    let legacy = rewrite(&bytes, |_| {}, false);
    assert!(!has_checksum_from_bytes("legacy", &legacy).unwrap());
    let path = dir.join("old.safetensors");
    std::fs::write(&path, &legacy).unwrap();
    assert!(!checkpoint::has_checksum(&path).unwrap());
    let metadata = checkpoint::read_metadata(&path).unwrap();
    assert_eq!(metadata["note"], "resume here");
    assert!(!metadata.contains_key(CHECKSUM_KEY));
    let (mut s, _) = net::<f32>(12);
    let mut o = Adam::new(1e-2);
    checkpoint::load_with_optimizer(&path, &mut s, &mut o).unwrap();
    assert_eq!(bits(&s), bits(&store));
    assert_eq!(o.state(), opt.state());
    let params_only = rewrite(&to_bytes(&store, None).unwrap(), |_| {}, false);
    assert_eq!(
        read_tensors_from_bytes::<f32>("legacy", &params_only)
            .unwrap()
            .len(),
        store.len()
    );
    // Saving it again adds the checksum.
    checkpoint::save_with_optimizer(&path, &s, &o).unwrap();
    assert!(checkpoint::has_checksum(&path).unwrap());

    // One checksum key without the other is damage, not a legacy file: a
    // flip in one key's name must not pass the file off as unchecked.
    for keep in [CHECKSUM_KEY, CHECKSUM_ALGORITHM_KEY] {
        let half = rewrite(
            &bytes,
            |m| {
                m.insert(keep.to_string(), "x".to_string());
            },
            false,
        );
        let err = assert_refused_everywhere(&half, keep);
        assert!(err.to_string().contains(DAMAGED), "{err}");
    }
    // An unknown algorithm is refused.
    let unknown = rewrite(
        &bytes,
        |m| {
            m.insert(CHECKSUM_ALGORITHM_KEY.to_string(), "crc32".to_string());
            m.insert(CHECKSUM_KEY.to_string(), "0000000000000000".to_string());
        },
        false,
    );
    let err = assert_refused_everywhere(&unknown, "unknown algorithm");
    assert!(err.to_string().contains("crc32"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn nan_and_infinity_are_refused_by_name_and_change_nothing() {
    let (mut actor, n) = net::<f32>(13);
    let (critic, _) = net::<f32>(14);
    let mut opt = Adam::new(1e-2);
    train_step(&mut actor, &n, &mut opt);
    let save = |actor: &ParamStore<f32>, opt: &Adam<f32>| {
        to_bytes_parts(
            &[
                Part {
                    prefix: "qf.",
                    store: &critic,
                    optimizer: None,
                },
                Part {
                    prefix: "actor.",
                    store: actor,
                    optimizer: Some(opt as &dyn Optimizer<f32>),
                },
            ],
            &[],
        )
        .unwrap()
    };
    let load = |bytes: &[u8], with_optimizer: bool| {
        let (mut a, _) = net::<f32>(15);
        let (mut c, _) = net::<f32>(16);
        let mut o = Adam::new(1e-2);
        let before = (a.clone(), c.clone());
        let result = checkpoint::from_bytes_parts(
            bytes,
            &mut [
                PartMut {
                    prefix: "qf.",
                    store: &mut c,
                    optimizer: None,
                },
                PartMut {
                    prefix: "actor.",
                    store: &mut a,
                    optimizer: with_optimizer.then_some(&mut o as &mut dyn Optimizer<f32>),
                },
            ],
        );
        if result.is_err() {
            assert_eq!((a, c), before);
            assert_eq!(o.steps(), 0);
        }
        result
    };

    // A parameter: NaN, then infinity.
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut broken = actor.clone();
        broken.get_mut("q.0.weight").unwrap().value_mut()[4] = bad;
        let bytes = save(&broken, &opt);
        for with_optimizer in [false, true] {
            let err = load(&bytes, with_optimizer).unwrap_err();
            assert!(
                matches!(&err, Error::NonFinite { name, .. } if name == "actor.q.0.weight"),
                "{err:?}"
            );
            assert!(
                err.to_string()
                    .contains("tensor `actor.q.0.weight` holds NaN or infinity"),
                "{err}"
            );
        }
    }

    // An optimizer buffer: refused when the optimizer's state is loaded, and
    // harmless (not loaded) when only the parameters are.
    let mut state = opt.state();
    let (_, per_param) = state
        .buffers
        .iter_mut()
        .find(|(kind, _)| kind == "exp_avg_sq")
        .unwrap();
    per_param[1][0] = f32::NAN;
    let mut broken_opt = Adam::new(1e-2);
    broken_opt.load_state(state).unwrap();
    let bytes = save(&actor, &broken_opt);
    let err = load(&bytes, true).unwrap_err();
    let name = format!("actor.optim/{}/exp_avg_sq", actor.names().nth(1).unwrap());
    assert!(
        matches!(&err, Error::NonFinite { name: n, .. } if *n == name),
        "{err:?}"
    );
    assert!(
        err.to_string().contains(&format!("tensor `{name}`")),
        "{err}"
    );
    load(&bytes, false).unwrap();

    // Reference data read by `read_tensors` is returned as it is.
    let mut reference = ParamStore::<f32>::new();
    reference
        .add(
            "grad/x",
            Tensor::from_vec(&[2], vec![f32::INFINITY, 1.0]).unwrap(),
        )
        .unwrap();
    let tensors =
        read_tensors_from_bytes::<f32>("bytes", &to_bytes(&reference, None).unwrap()).unwrap();
    assert_eq!(tensors[0].1.data()[0], f32::INFINITY);
}

/// A checkpoint with optimizer state from a seed drawn by proptest.
fn sample(seed: u64) -> Vec<u8> {
    let (mut store, n) = net::<f32>(seed);
    let mut opt = Adam::new(1e-2);
    train_step(&mut store, &n, &mut opt);
    to_bytes(&store, Some(&opt)).unwrap()
}

/// What a reader accepted from `corrupt` must be exactly what `original`
/// holds; returns whether anything accepted it.
fn accepted_only_if_identical(original: &[u8], corrupt: &[u8]) -> bool {
    let (mut s, _) = net::<f32>(1_000);
    let before = s.clone();
    let mut o = Adam::new(1e-2);
    let mut accepted = false;
    match from_bytes(corrupt, &mut s, Some(&mut o)) {
        Ok(()) => {
            let (mut s0, _) = net::<f32>(1_000);
            let mut o0 = Adam::new(1e-2);
            from_bytes(original, &mut s0, Some(&mut o0)).unwrap();
            assert_eq!(bits(&s), bits(&s0));
            assert_eq!(o.state(), o0.state());
            accepted = true;
        }
        Err(e) => {
            assert!(!e.to_string().is_empty());
            assert_eq!(s, before);
            assert_eq!(o.steps(), 0);
        }
    }
    if let Ok(t) = read_tensors_from_bytes::<f32>("bytes", corrupt) {
        let t0 = read_tensors_from_bytes::<f32>("bytes", original).unwrap();
        let flat = |t: &[(String, Tensor<f32>)]| -> Vec<(String, Vec<usize>, Vec<u32>)> {
            t.iter()
                .map(|(n, t)| {
                    (
                        n.clone(),
                        t.dims().to_vec(),
                        t.data().iter().map(|v| v.to_bits()).collect(),
                    )
                })
                .collect()
        };
        assert_eq!(flat(&t), flat(&t0));
        accepted = true;
    }
    if let Ok(m) = read_metadata_from_bytes("bytes", corrupt) {
        assert_eq!(m, read_metadata_from_bytes("bytes", original).unwrap());
        accepted = true;
    }
    accepted
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(192))]

    /// Every proper prefix of a checkpoint is refused by every reader.
    #[test]
    fn truncations_never_panic_and_are_refused(seed in 0u64..1_000, cut in any::<prop::sample::Index>()) {
        let bytes = sample(seed);
        let len = cut.index(bytes.len());
        prop_assert!(!accepted_only_if_identical(&bytes, &bytes[..len]), "length {len} accepted");
    }

    /// A flipped bit anywhere (length prefix, header, data) is never taken
    /// silently: with the checksum over data and metadata, it is refused.
    #[test]
    fn bit_flips_anywhere_never_panic_and_are_refused(
        seed in 0u64..1_000,
        at in any::<prop::sample::Index>(),
        bit in 0u8..8,
    ) {
        let bytes = sample(seed);
        let mut corrupt = bytes.clone();
        let i = at.index(bytes.len());
        corrupt[i] ^= 1 << bit;
        prop_assert!(!accepted_only_if_identical(&bytes, &corrupt), "flip of bit {bit} at {i} accepted");
    }

    /// Several random bytes overwritten at once are refused as well.
    #[test]
    fn random_overwrites_never_panic_and_are_refused(
        seed in 0u64..1_000,
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
    ) {
        let bytes = sample(seed);
        let mut corrupt = bytes.clone();
        for (at, value) in &edits {
            corrupt[at.index(bytes.len())] = *value;
        }
        if corrupt != bytes {
            prop_assert!(!accepted_only_if_identical(&bytes, &corrupt), "{edits:?} accepted");
        }
    }
}
