//! A steady-state training step allocates nothing: after two warm-up steps,
//! tape reset → bind → forward → MSE → backward → accumulate → Adam step of
//! the 4→64→64→2 tanh MLP at batch 64 performs zero heap allocations
//! (counted by a global allocator wrapping the system one). So do the
//! MinAtar CNN step (taking its gradients with `take_grads`), a
//! Double-DQN update (gather, Huber loss, Polyak) and a whole PETS action
//! (CEM's iterations, every candidate's particles through the ensemble).

use drl::autograd::{Tape, Tensor};
use drl::nn::{
    clip_grad_norm, init, Activation, Adam, Bound, Cnn, Mlp, Optimizer, ParamStore, Sequential,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts the allocations and reallocations of each thread (tests run in
/// parallel; each counts its own).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    ALLOCATIONS.with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// How many allocations `f` makes on this thread.
fn allocations_of(f: impl FnOnce()) -> usize {
    let before = allocations();
    f();
    allocations() - before
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

struct Step {
    store: ParamStore<f32>,
    net: Sequential,
    opt: Adam<f32>,
    tape: Tape<f32>,
    bound: Bound,
    x: Tensor<f32>,
    y: Tensor<f32>,
    /// Take the gradients over (`take_grads`) instead of zeroing and adding.
    take: bool,
}

impl Step {
    fn run(&mut self) {
        self.tape.reset();
        self.store.bind_into(&mut self.tape, &mut self.bound);
        let x = self.tape.input(&self.x);
        let y = self.tape.input(&self.y);
        let out = self.net.forward(&mut self.tape, &self.bound, x).unwrap();
        let loss = self.tape.mse_loss(out, y).unwrap();
        self.tape.backward(loss).unwrap();
        if self.take {
            self.store.take_grads(&mut self.tape, &self.bound).unwrap();
        } else {
            self.store.zero_grad();
            self.store
                .accumulate_grads(&self.tape, &self.bound)
                .unwrap();
        }
        self.opt.step(&mut self.store).unwrap();
    }
}

#[test]
fn mlp_training_step_allocates_nothing_after_warm_up() {
    let mut store = ParamStore::new();
    let net = Mlp::new(&[4, 64, 64, 2], Activation::Tanh)
        .build(&mut store, "", &mut init::rng(0))
        .unwrap();
    let x = Tensor::from_vec(
        &[64, 4],
        (0..256)
            .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
            .collect(),
    )
    .unwrap();
    let y = Tensor::from_vec(
        &[64, 2],
        (0..128)
            .map(|i| ((i * 13 % 7) as f32 / 3.0) - 1.0)
            .collect(),
    )
    .unwrap();
    let mut step = Step {
        store,
        net,
        opt: Adam::new(1e-3),
        tape: Tape::new(),
        bound: Bound::new(),
        x,
        y,
        take: false,
    };
    step.run();
    step.run();
    let n = allocations_of(|| {
        for _ in 0..5 {
            step.run();
        }
    });
    assert_eq!(n, 0, "5 steady-state steps made {n} allocations");
    assert_eq!(step.opt.steps(), 7);
}

#[test]
fn minatar_cnn_training_step_allocates_nothing_after_warm_up() {
    let mut store = ParamStore::new();
    let net = Cnn::minatar([4, 10, 10])
        .head(6)
        .build(&mut store, "", &mut init::rng(1))
        .unwrap();
    let x = Tensor::from_vec(
        &[8, 4, 10, 10],
        (0..3200)
            .map(|i| ((i * 7919) % 5 == 0) as u8 as f32)
            .collect(),
    )
    .unwrap();
    let y = Tensor::from_vec(&[8, 6], (0..48).map(|i| (i % 5) as f32 / 4.0).collect()).unwrap();
    let mut step = Step {
        store,
        net,
        opt: Adam::new(1e-3),
        tape: Tape::new(),
        bound: Bound::new(),
        x,
        y,
        take: true,
    };
    step.run();
    step.run();
    let n = allocations_of(|| step.run());
    assert_eq!(n, 0, "a steady-state CNN step made {n} allocations");
}

#[test]
fn double_dqn_update_allocates_nothing_after_warm_up() {
    let mlp = Mlp::new(&[4, 32, 2], Activation::Relu);
    let (mut online, mut target) = (ParamStore::<f32>::new(), ParamStore::<f32>::new());
    let net = mlp.build(&mut online, "", &mut init::rng(2)).unwrap();
    mlp.build(&mut target, "", &mut init::rng(3)).unwrap();
    let batch = 16;
    let obs = Tensor::from_vec(
        &[batch, 4],
        (0..batch * 4).map(|i| (i % 9) as f32 / 4.0 - 1.0).collect(),
    )
    .unwrap();
    let next_obs = Tensor::from_vec(
        &[batch, 4],
        (0..batch * 4).map(|i| (i % 7) as f32 / 3.0 - 1.0).collect(),
    )
    .unwrap();
    let actions: Vec<usize> = (0..batch).map(|i| i % 2).collect();
    let rewards: Vec<f32> = (0..batch).map(|i| (i % 3) as f32).collect();
    let mut opt = Adam::new(1e-3);
    let (mut tape, mut act, mut bound) = (Tape::new(), Tape::inference(), Bound::new());
    let (mut argmax, mut y) = (Vec::new(), Tensor::zeros(&[batch, 1]).unwrap());
    let mut update = || {
        // Targets: argmax from the online net, value from the target net.
        act.reset();
        online.bind_into(&mut act, &mut bound);
        let nx = act.input(&next_obs);
        let q_online = net.forward(&mut act, &bound, nx).unwrap();
        act.argmax_into(q_online, 1, &mut argmax).unwrap();
        act.reset();
        target.bind_into(&mut act, &mut bound);
        let nx = act.input(&next_obs);
        let q_target = net.forward(&mut act, &bound, nx).unwrap();
        let q_next = act.value(q_target).unwrap().data();
        for (i, yv) in y.data_mut().iter_mut().enumerate() {
            *yv = rewards[i] + 0.99 * q_next[i * 2 + argmax[i]];
        }
        // TD step.
        tape.reset();
        online.bind_into(&mut tape, &mut bound);
        let x = tape.input(&obs);
        let q = net.forward(&mut tape, &bound, x).unwrap();
        let qa = tape.gather(q, 1, &actions).unwrap();
        let yv = tape.input(&y);
        let loss = tape.smooth_l1_loss(qa, yv, 1.0).unwrap();
        tape.backward(loss).unwrap();
        online.zero_grad();
        online.accumulate_grads(&tape, &bound).unwrap();
        clip_grad_norm(&mut online, 10.0).unwrap();
        opt.step(&mut online).unwrap();
        target.polyak(&online, 0.005).unwrap();
    };
    update();
    update();
    let n = allocations_of(&mut update);
    assert_eq!(
        n, 0,
        "a steady-state Double-DQN update made {n} allocations"
    );
}

#[test]
fn a_pets_action_allocates_nothing_after_warm_up() {
    use drl::envs::{task::task_rules, Space};
    use drl::rl::model_based::ensemble::{DynamicsEnsemble, EnsembleSpec, FitSettings};
    use drl::rl::model_based::imagination::{
        ActionCoding, Imagination, ImaginationBuffers, Propagation,
    };
    use drl::rl::model_based::planner::{Planner, PlannerKind, PlannerSettings};

    let mut rng = init::rng(0);
    let spec = EnsembleSpec {
        members: 5,
        inputs: 4,
        targets: 3,
        hidden: vec![32, 32],
        activation: Activation::Relu,
        probabilistic: true,
        learning_rate: 1e-3,
        weight_decay: 0.0,
    };
    let mut ensemble = DynamicsEnsemble::new(spec, &mut rng).unwrap();
    let inputs: Vec<f32> = (0..400).map(|i| (i % 13) as f32 / 6.0 - 1.0).collect();
    let targets: Vec<f32> = (0..300).map(|i| (i % 7) as f32 / 30.0).collect();
    let fit = FitSettings {
        epochs: 1,
        batch_size: 32,
        validation_fraction: 0.1,
    };
    ensemble.fit(&inputs, &targets, &fit, &mut rng).unwrap();
    let torque = Space::bounded(vec![-2.0], vec![2.0]);
    let coding = ActionCoding::of("pets", "Pendulum-v1", &torque).unwrap();
    let mut buffers = ImaginationBuffers::default();
    let mut planner = Planner::new(PlannerSettings {
        kind: PlannerKind::Cem,
        horizon: 10,
        population: 40,
        iterations: 3,
        elite_fraction: 0.1,
        momentum: 0.1,
        particles: 5,
        action_dim: 1,
    });
    let (obs, mut action) = ([1.0f32, 0.0, 0.0], [0.0f32]);
    let mut act = || {
        let mut model = Imagination {
            ensemble: &mut ensemble,
            rules: task_rules("Pendulum-v1"),
            coding: &coding,
            propagation: Propagation::TsInf,
            obs_dim: 3,
            buffers: &mut buffers,
        };
        planner
            .act(&mut model, &obs, &mut rng, &mut action)
            .unwrap();
    };
    act();
    act();
    let n = allocations_of(act);
    assert_eq!(n, 0, "a steady-state PETS action made {n} allocations");
}
