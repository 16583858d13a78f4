//! The network steps that drl times, written once for the criterion bench
//! (`benches/nn.rs`, which includes this file by path) and `drl bench
//! ops`: the cases of `python/benches/peer_torch.py`, so that both compare
//! with PyTorch on the same work. Not part of the library's API.

use crate::autograd::{Tape, Tensor};
use crate::nn::{init, Activation, Adam, Bound, Mlp, Optimizer, ParamStore, Result, Sequential};

/// A tensor of deterministic values in [−1, 1) from PCG-64 seeded by `seed`.
pub fn filled(dims: &[usize], seed: u64) -> Result<Tensor<f32>> {
    let n: usize = dims.iter().product();
    let mut rng = init::rng(seed);
    let values = (0..n)
        .map(|_| 2.0 * init::uniform01(&mut rng) as f32 - 1.0)
        .collect();
    Ok(Tensor::from_vec(dims, values)?)
}

/// An MLP of `sizes` with `activation` between layers, PyTorch's init from seed 0.
pub fn mlp(
    sizes: &[usize],
    activation: Activation,
) -> impl FnOnce(&mut ParamStore<f32>) -> Result<Sequential> + '_ {
    move |store| Mlp::new(sizes, activation).build(store, "", &mut init::rng(0))
}

/// One supervised step: reset, bind, forward, MSE, backward, take the
/// gradients into the store (PyTorch's `zero_grad()` + `backward()`), Adam.
pub struct TrainStep {
    store: ParamStore<f32>,
    net: Sequential,
    opt: Adam<f32>,
    tape: Tape<f32>,
    bound: Bound,
    x: Tensor<f32>,
    y: Tensor<f32>,
}

impl TrainStep {
    /// A step on the net that `build` registers, regressing `x` onto `y`.
    pub fn new(
        build: impl FnOnce(&mut ParamStore<f32>) -> Result<Sequential>,
        x: Tensor<f32>,
        y: Tensor<f32>,
    ) -> Result<TrainStep> {
        let mut store = ParamStore::new();
        let net = build(&mut store)?;
        Ok(TrainStep {
            store,
            net,
            opt: Adam::new(1e-3),
            tape: Tape::new(),
            bound: Bound::new(),
            x,
            y,
        })
    }

    /// Runs the step once.
    pub fn run(&mut self) -> Result<()> {
        self.tape.reset();
        self.store.bind_into(&mut self.tape, &mut self.bound);
        let x = self.tape.input(&self.x);
        let y = self.tape.input(&self.y);
        let out = self.net.forward(&mut self.tape, &self.bound, x)?;
        let loss = self.tape.mse_loss(out, y)?;
        self.tape.backward(loss)?;
        self.store.take_grads(&mut self.tape, &self.bound)?;
        self.opt.step(&mut self.store)?;
        Ok(())
    }
}

/// A greedy action from a net on an inference tape: reset, bind, forward, argmax.
pub struct GreedyAct {
    store: ParamStore<f32>,
    net: Sequential,
    tape: Tape<f32>,
    bound: Bound,
    x: Tensor<f32>,
    argmax: Vec<usize>,
}

impl GreedyAct {
    /// Acting with the net that `build` registers on the observation batch `x`.
    pub fn new(
        build: impl FnOnce(&mut ParamStore<f32>) -> Result<Sequential>,
        x: Tensor<f32>,
    ) -> Result<GreedyAct> {
        let mut store = ParamStore::new();
        let net = build(&mut store)?;
        Ok(GreedyAct {
            store,
            net,
            tape: Tape::inference(),
            bound: Bound::new(),
            x,
            argmax: Vec::new(),
        })
    }

    /// The greedy action for the first observation.
    pub fn run(&mut self) -> Result<usize> {
        self.tape.reset();
        self.store.bind_into(&mut self.tape, &mut self.bound);
        let x = self.tape.input(&self.x);
        let q = self.net.forward(&mut self.tape, &self.bound, x)?;
        self.tape.argmax_into(q, 1, &mut self.argmax)?;
        Ok(self.argmax[0])
    }
}

/// CleanRL's Double-DQN update on 4→128→64→2 relu nets: a* = argmax
/// online(s′), y = r + γ(1−d)·target(s′)[a*], Huber(online(s)[a], y),
/// backward, Adam.
pub struct DdqnUpdate {
    net: Sequential,
    online: ParamStore<f32>,
    target: ParamStore<f32>,
    opt: Adam<f32>,
    tape: Tape<f32>,
    act: Tape<f32>,
    bound: Bound,
    act_bound: Bound,
    obs: Tensor<f32>,
    next_obs: Tensor<f32>,
    actions: Vec<usize>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
    a_star: Vec<usize>,
    y: Tensor<f32>,
}

impl DdqnUpdate {
    /// An update on a fixed random minibatch of `batch` transitions.
    pub fn new(batch: usize) -> Result<DdqnUpdate> {
        let spec = Mlp::new(&[4, 128, 64, 2], Activation::Relu);
        let (mut online, mut target) = (ParamStore::new(), ParamStore::new());
        let net = spec.build(&mut online, "", &mut init::rng(0))?;
        spec.build(&mut target, "", &mut init::rng(1))?;
        target.copy_from(&online)?;
        let u = filled(&[batch, 3], 9)?;
        Ok(DdqnUpdate {
            net,
            online,
            target,
            opt: Adam::new(1e-3),
            tape: Tape::new(),
            act: Tape::inference(),
            bound: Bound::new(),
            act_bound: Bound::new(),
            obs: filled(&[batch, 4], 6)?,
            next_obs: filled(&[batch, 4], 7)?,
            actions: u
                .data()
                .chunks(3)
                .map(|r| usize::from(r[0] > 0.0))
                .collect(),
            rewards: u.data().chunks(3).map(|r| r[1]).collect(),
            dones: u.data().chunks(3).map(|r| f32::from(r[2] > 0.9)).collect(),
            a_star: Vec::new(),
            y: Tensor::zeros(&[batch, 1])?,
        })
    }

    /// Runs the update once: the targets beside the online forward pass
    /// where the nets are large enough, as drl's DQN does.
    pub fn run(&mut self) -> Result<()> {
        let gamma = 0.99f32;
        let (online, target, net) = (&self.online, &self.target, &self.net);
        let (act, act_bound, a_star, y) = (
            &mut self.act,
            &mut self.act_bound,
            &mut self.a_star,
            &mut self.y,
        );
        let (next_obs, rewards, dones) = (&self.next_obs, &self.rewards, &self.dones);
        let targets = move || -> Result<()> {
            act.reset();
            online.bind_into(act, act_bound);
            let nx = act.input(next_obs);
            let q = net.forward(act, act_bound, nx)?;
            act.argmax_into(q, 1, a_star)?;
            act.reset();
            target.bind_into(act, act_bound);
            let nx = act.input(next_obs);
            let q = net.forward(act, act_bound, nx)?;
            let q_next = act.value(q)?.data();
            for (i, y) in y.data_mut().iter_mut().enumerate() {
                *y = rewards[i] + gamma * (1.0 - dones[i]) * q_next[i * 2 + a_star[i]];
            }
            Ok(())
        };
        let (tape, bound, obs) = (&mut self.tape, &mut self.bound, &self.obs);
        let forward = move || {
            tape.reset();
            online.bind_into(tape, bound);
            let x = tape.input(obs);
            net.forward(tape, bound, x)
        };
        let macs = online.num_elements() * self.obs.dims()[0];
        let (done, q) = crate::autograd::side_by_side(macs, targets, forward);
        done?;
        let (q, tape, bound) = (q?, &mut self.tape, &mut self.bound);
        let qa = tape.gather(q, 1, &self.actions)?;
        let y = tape.input(&self.y);
        let loss = tape.smooth_l1_loss(qa, y, 1.0)?;
        tape.backward(loss)?;
        self.online.take_grads(tape, bound)?;
        self.opt.step(&mut self.online)?;
        Ok(())
    }
}
