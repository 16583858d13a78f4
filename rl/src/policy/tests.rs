//! The shared trunk: what it builds and where the value loss's gradient goes.

use super::*;

fn spec(hidden: &[usize], shared_trunk: bool) -> NetSpec {
    NetSpec {
        shared_trunk,
        ..NetSpec::cleanrl(hidden, 0.0, true)
    }
}

fn net(shared_trunk: bool) -> ActorCritic {
    let mut rng = drl_nn::init::rng(3);
    let spec = spec(&[8, 6], shared_trunk);
    ActorCritic::new(ObsShape::Flat(4), ActionSpec::Discrete(2), &spec, &mut rng).unwrap()
}

const OBS: [f32; 8] = [0.1, -0.2, 0.3, 0.05, -0.4, 0.2, 0.0, 0.7];

/// The value of two observations and the gradient of its sum, per parameter name.
fn value_gradients(net: &mut ActorCritic) -> (Vec<f32>, Vec<(String, f32)>) {
    let mut tape = Tape::new();
    let mut bound = Bound::new();
    net.store.bind_into(&mut tape, &mut bound);
    let obs = tape.leaf(&[2, 4], &OBS, false).unwrap();
    let value = net.value(&mut tape, &bound, obs).unwrap().unwrap();
    let values = tape.value(value).unwrap().data().to_vec();
    let sum = tape.sum_all(value).unwrap();
    tape.backward(sum).unwrap();
    net.store.take_grads(&mut tape, &bound).unwrap();
    let norms = net
        .store
        .iter()
        .map(|p| (p.name().to_string(), p.grad().iter().map(|g| g * g).sum()))
        .collect();
    (values, norms)
}

#[test]
fn a_shared_trunk_has_one_linear_value_head_on_the_actors_last_hidden_layer() {
    let shared = net(true);
    let critic: Vec<(&str, Vec<usize>)> = shared
        .store
        .iter()
        .filter(|p| p.name().starts_with("critic."))
        .map(|p| (p.name(), p.value().shape().dims().to_vec()))
        .collect();
    assert_eq!(
        critic,
        [("critic.0.weight", vec![1, 6]), ("critic.0.bias", vec![1])]
    );
    let separate = net(false);
    assert!(separate.store.get("critic.4.weight").is_some());
    assert_eq!(separate.store.len(), shared.store.len() + 4);
}

#[test]
fn the_value_loss_trains_a_shared_trunk_and_only_its_own_network_otherwise() {
    for shared_trunk in [true, false] {
        let (_, norms) = value_gradients(&mut net(shared_trunk));
        for (name, norm) in norms {
            let trunk = name.starts_with("actor.0.") || name.starts_with("actor.2.");
            let expected = if name.starts_with("critic.") {
                true
            } else {
                shared_trunk && trunk
            };
            assert_eq!(
                norm > 0.0,
                expected,
                "{name} (shared trunk: {shared_trunk})"
            );
        }
    }
}

#[test]
fn the_forward_pass_and_the_value_alone_agree() {
    for shared_trunk in [true, false] {
        let mut net = net(shared_trunk);
        let (values, _) = value_gradients(&mut net);
        let mut tape = Tape::new();
        let mut bound = Bound::new();
        net.store.bind_into(&mut tape, &mut bound);
        let obs = tape.leaf(&[2, 4], &OBS, false).unwrap();
        let forward = net.forward(&mut tape, &bound, obs).unwrap();
        let from_forward = tape.value(forward.value.unwrap()).unwrap().data().to_vec();
        assert_eq!(from_forward, values);
        assert!(forward.features.is_none(), "features are gSDE's only");
    }
}

#[test]
fn a_shared_trunk_needs_a_critic_that_reads_what_the_actor_reads() {
    let mut rng = drl_nn::init::rng(3);
    let err = ActorCritic::with_inputs(
        6,
        (0..4, 0..6),
        ActionSpec::Discrete(2),
        &spec(&[8], true),
        &mut rng,
    )
    .err()
    .unwrap();
    assert!(
        matches!(&err, RlError::Config { key, .. } if key == "shared_trunk"),
        "{err}"
    );
    let no_critic = NetSpec {
        critic: false,
        ..spec(&[8], true)
    };
    assert!(ActorCritic::new(
        ObsShape::Flat(4),
        ActionSpec::Discrete(2),
        &no_critic,
        &mut rng
    )
    .is_err());
}

/// Each parameter's name and shape.
fn shapes(net: &ActorCritic) -> Vec<(String, Vec<usize>)> {
    net.store
        .iter()
        .map(|p| (p.name().to_string(), p.value().dims().to_vec()))
        .collect()
}

#[test]
fn net_arch_per_head_gives_the_actor_and_the_critic_their_own_widths() {
    let table = crate::config::overrides_table(&[
        ("net_arch".into(), "{ pi = [8], vf = [5, 3] }".into()),
        ("activation".into(), "relu".into()),
        ("ortho_init".into(), "false".into()),
    ]);
    let layer = crate::config::Layer {
        source: "--set",
        table: &table,
    };
    let shape: PolicyShape = crate::config::merge(&PolicyShape::default(), &[layer]).unwrap();
    let spec = shape.net_spec(true);
    assert_eq!(spec.activation, Activation::Relu);
    assert!(!spec.orthogonal);
    let mut rng = drl_nn::init::rng(3);
    let net =
        ActorCritic::new(ObsShape::Flat(4), ActionSpec::Discrete(2), &spec, &mut rng).unwrap();
    let shapes = shapes(&net);
    let widths = |prefix: &str| -> Vec<usize> {
        shapes
            .iter()
            .filter(|(name, dims)| {
                name.starts_with(prefix) && name.ends_with("weight") && dims.len() == 2
            })
            .map(|(_, dims)| dims[0])
            .collect()
    };
    assert_eq!(widths("actor."), vec![8, 2], "{shapes:?}");
    assert_eq!(widths("critic."), vec![5, 3, 1], "{shapes:?}");

    let shared = PolicyShape {
        shared_trunk: true,
        ..shape
    };
    let err = ActorCritic::new(
        ObsShape::Flat(4),
        ActionSpec::Discrete(2),
        &shared.net_spec(true),
        &mut rng,
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("one net_arch"), "{err}");
}

#[test]
fn a_policy_shape_is_refused_with_its_key_when_a_width_is_zero_or_the_activation_unknown() {
    for (key, value) in [
        ("net_arch", "{ pi = [8], vf = [0] }"),
        ("activation", "swish"),
    ] {
        let table = crate::config::overrides_table(&[(key.into(), value.into())]);
        let layer = crate::config::Layer {
            source: "--set",
            table: &table,
        };
        let err = crate::config::merge(&PolicyShape::default(), &[layer]).unwrap_err();
        assert!(
            matches!(&err, RlError::Config { key: k, .. } if k == key),
            "{err}"
        );
    }
}
