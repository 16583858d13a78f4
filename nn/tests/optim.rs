//! The optimizer paths that the PyTorch fixtures do not cover (Nesterov,
//! dampening, weight decay, centered RMSprop with momentum, AdamW's
//! decoupled decay), checked against the update equations written out by
//! hand for one parameter; and invalid settings are errors.

use drl_autograd::Tensor;
use drl_nn::{clip_grad_norm, Adam, Optimizer, ParamStore, RmsProp, Sgd};

/// A one-element store with value `p0`.
fn single(p0: f64) -> ParamStore<f64> {
    let mut s = ParamStore::new();
    s.add("p", Tensor::from_vec(&[1], vec![p0]).unwrap())
        .unwrap();
    s
}

/// Runs `opt` on f(p) = p³ (g = 3p²) for `steps` steps, returning each p.
fn run(opt: &mut dyn Optimizer<f64>, p0: f64, steps: usize) -> Vec<f64> {
    let mut s = single(p0);
    (0..steps)
        .map(|_| {
            let p = s.iter().next().unwrap().value().data()[0];
            s.iter_mut().next().unwrap().grad_mut()[0] = 3.0 * p * p;
            opt.step(&mut s).unwrap();
            s.iter().next().unwrap().value().data()[0]
        })
        .collect()
}

fn close(got: &[f64], want: &[f64]) {
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-14 * w.abs().max(1.0),
            "got {got:?}, want {want:?}"
        );
    }
}

#[test]
fn sgd_nesterov_with_weight_decay() {
    let (lr, mu, wd) = (0.1, 0.9, 0.01);
    let got = run(
        &mut Sgd::new(lr).momentum(mu).weight_decay(wd).nesterov(true),
        0.7,
        4,
    );
    let (mut p, mut b, mut want) = (0.7f64, 0.0, vec![]);
    for t in 0..4 {
        let g = 3.0 * p * p + wd * p;
        b = if t == 0 { g } else { mu * b + g };
        p -= lr * (g + mu * b);
        want.push(p);
    }
    close(&got, &want);
}

#[test]
fn sgd_momentum_with_dampening() {
    let (lr, mu, damp) = (0.05, 0.8, 0.3);
    let got = run(&mut Sgd::new(lr).momentum(mu).dampening(damp), 0.5, 4);
    let (mut p, mut b, mut want) = (0.5f64, 0.0, vec![]);
    for t in 0..4 {
        let g = 3.0 * p * p;
        b = if t == 0 { g } else { mu * b + (1.0 - damp) * g };
        p -= lr * b;
        want.push(p);
    }
    close(&got, &want);
}

#[test]
fn adam_with_l2_weight_decay_and_adamw_decoupled() {
    for decoupled in [false, true] {
        let (lr, b1, b2, eps, wd) = (0.01, 0.8, 0.99, 1e-6, 0.1);
        let base = if decoupled {
            Adam::adamw(lr)
        } else {
            Adam::new(lr)
        };
        let got = run(&mut base.betas(b1, b2).eps(eps).weight_decay(wd), 0.9, 5);
        let (mut p, mut m, mut v, mut want) = (0.9f64, 0.0, 0.0, vec![]);
        for t in 1..=5 {
            let mut g = 3.0 * p * p;
            if decoupled {
                p *= 1.0 - lr * wd;
            } else {
                g += wd * p;
            }
            m = b1 * m + (1.0 - b1) * g;
            v = b2 * v + (1.0 - b2) * g * g;
            let (bc1, bc2) = (1.0 - b1.powi(t), 1.0 - b2.powi(t));
            p -= lr / bc1 * m / (v.sqrt() / bc2.sqrt() + eps);
            want.push(p);
        }
        close(&got, &want);
    }
}

#[test]
fn centered_rmsprop_with_momentum() {
    // MinAtar's DQN setting (alpha 0.95, eps 0.01, centered), plus momentum.
    let (lr, alpha, eps, mu) = (0.01, 0.95, 0.01, 0.5);
    let got = run(
        &mut RmsProp::new(lr)
            .alpha(alpha)
            .eps(eps)
            .centered(true)
            .momentum(mu),
        0.8,
        5,
    );
    let (mut p, mut v, mut gbar, mut b, mut want) = (0.8f64, 0.0, 0.0, 0.0, vec![]);
    for _ in 0..5 {
        let g = 3.0 * p * p;
        v = alpha * v + (1.0 - alpha) * g * g;
        gbar = alpha * gbar + (1.0 - alpha) * g;
        let d = (v - gbar * gbar).sqrt() + eps;
        b = mu * b + g / d;
        p -= lr * b;
        want.push(p);
    }
    close(&got, &want);
}

#[test]
fn set_lr_changes_the_next_steps() {
    let mut opt = Sgd::new(0.1);
    let mut s = single(1.0);
    s.iter_mut().next().unwrap().grad_mut()[0] = 1.0;
    opt.step(&mut s).unwrap();
    opt.set_lr(0.5).unwrap();
    assert_eq!(opt.lr(), 0.5);
    opt.step(&mut s).unwrap();
    assert_eq!(s.iter().next().unwrap().value().data()[0], 1.0 - 0.1 - 0.5);
    assert!(opt.set_lr(-1.0).is_err());
    assert!(opt.set_lr(f64::NAN).is_err());
}

#[test]
fn invalid_settings_and_changed_stores_are_errors() {
    let mut s = single(1.0);
    assert!(Adam::new(1e-3).betas(1.0, 0.999).step(&mut s).is_err());
    assert!(Adam::new(-1e-3).step(&mut s).is_err());
    assert!(Sgd::new(0.1).nesterov(true).step(&mut s).is_err());
    assert!(RmsProp::new(0.1).eps(-1.0).step(&mut s).is_err());
    let mut adam = Adam::new(1e-3);
    adam.step(&mut s).unwrap();
    s.add("extra", Tensor::zeros(&[3]).unwrap()).unwrap();
    let err = adam.step(&mut s).unwrap_err();
    assert!(err.to_string().contains("changed"), "{err}");
    assert!(clip_grad_norm(&mut s, -1.0).is_err());
}

#[test]
fn clip_grad_norm_scales_to_max_norm_and_returns_the_norm_before() {
    let mut s = ParamStore::<f64>::new();
    s.add("a", Tensor::zeros(&[2]).unwrap()).unwrap();
    s.add("b", Tensor::zeros(&[1]).unwrap()).unwrap();
    s.iter_mut()
        .next()
        .unwrap()
        .grad_mut()
        .copy_from_slice(&[3.0, 0.0]);
    s.iter_mut().nth(1).unwrap().grad_mut()[0] = 4.0;
    assert_eq!(clip_grad_norm(&mut s, 10.0).unwrap(), 5.0); // below max: unchanged
    assert_eq!(s.iter().next().unwrap().grad(), &[3.0, 0.0]);
    assert_eq!(clip_grad_norm(&mut s, 1.0).unwrap(), 5.0);
    let c = 1.0 / (5.0 + 1e-6);
    assert_eq!(s.iter().next().unwrap().grad(), &[3.0 * c, 0.0]);
    assert_eq!(s.iter().nth(1).unwrap().grad(), &[4.0 * c]);
}

#[test]
fn subnormal_optimizer_state_is_flushed_to_zero() {
    // A parameter whose gradient vanished, with second moments already
    // subnormal: after one step with g = 0 they are exactly 0, and the
    // parameter is unchanged.
    let tiny = f32::MIN_POSITIVE / 4.0;
    let mut s = ParamStore::<f32>::new();
    s.add("p", Tensor::from_vec(&[1], vec![0.5]).unwrap())
        .unwrap();
    let mut adam = Adam::<f32>::new(1e-3);
    adam.load_state(drl_nn::OptimizerState {
        step: 10,
        buffers: vec![
            ("exp_avg".into(), vec![vec![tiny]]),
            ("exp_avg_sq".into(), vec![vec![tiny]]),
        ],
    })
    .unwrap();
    adam.step(&mut s).unwrap();
    assert_eq!(
        adam.state().buffers,
        [
            ("exp_avg".to_string(), vec![vec![0.0]]),
            ("exp_avg_sq".to_string(), vec![vec![0.0]])
        ]
    );
    assert_eq!(s.iter().next().unwrap().value().data(), &[0.5]);

    let mut rms = RmsProp::<f32>::new(1e-2).centered(true);
    rms.load_state(drl_nn::OptimizerState {
        step: 10,
        buffers: vec![
            ("square_avg".into(), vec![vec![tiny]]),
            ("grad_avg".into(), vec![vec![tiny]]),
        ],
    })
    .unwrap();
    rms.step(&mut s).unwrap();
    assert!(rms.state().buffers.iter().all(|(_, b)| b[0][0] == 0.0));
}
