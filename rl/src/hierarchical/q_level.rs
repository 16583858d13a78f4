//! One level of a hierarchy of Q-learners ([`Level`]), and the deep one:
//! [`QLevel`], a Q network with its target copy, a uniform replay buffer
//! and one-step DQN updates (Mnih et al. 2015) on the Huber loss of
//! δ = Q_θ(s, a) − (r + γ·(1 − done)·maxₐ′ Q_θ′(s′, a′)). h-DQN stacks two:
//! the meta-controller over goals and the controller over actions
//! ([`super::tabular_level`] is the tabular one).

use crate::acting::ActingCache;
use crate::buffers::{Batch, ReplayBuffer, Transition};
use crate::error::Result;
use crate::exploration::{argmax, epsilon_greedy};
use crate::losses::{td_loss, Loss};
use crate::networks::Network;
use crate::persist::Persist;
use crate::targets::QTargets;
use drl_autograd::Tape;
use drl_envs::Space;
use drl_nn::init::Rng;
use drl_nn::{Adam, Bound, Optimizer, ParamStore};

/// What a hierarchy needs of each of its levels: choose among its
/// choices for an input, store (and, if tabular, learn from) transitions,
/// learn from replay, and checkpoint itself.
pub trait Level {
    /// The number of choices (goals or actions).
    fn choices(&self) -> usize;

    /// The greedy choice for `input`.
    fn greedy(&mut self, input: &[f32]) -> Result<usize>;

    /// An ε-greedy choice for `input`: uniform with probability ε.
    fn choose(&mut self, input: &[f32], epsilon: f64, rng: &mut Rng) -> Result<usize> {
        epsilon_greedy(epsilon, self.choices(), rng, || self.greedy(input))
    }

    /// One transition (bootstrapped unless `terminated`).
    fn push(&mut self, input: &[f32], choice: usize, reward: f64, next: &[f32], terminated: bool);

    /// One learning step from stored experience, if the level learns so;
    /// (loss, mean Q(s, a)).
    fn learn(&mut self, rng: &mut Rng) -> Result<Option<(f64, f64)>>;

    /// Copies the online values into the target, for levels that have one.
    fn sync_target(&mut self) {}

    /// What its checkpoint holds, its networks under `prefix` (a target,
    /// if any, under `target_prefix`).
    fn persist<'a>(&'a mut self, prefix: &'a str, target_prefix: &'a str) -> Persist<'a>;

    /// The parameters were replaced: forget what was derived from them.
    fn loaded(&mut self) {}
}

/// The settings one level learns with.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelSettings {
    /// Hidden widths of the Q network (ReLU).
    pub hidden: Vec<usize>,
    /// Adam's step size.
    pub learning_rate: f64,
    /// The discount γ of this level's transitions.
    pub gamma: f64,
    /// Transitions the replay holds.
    pub buffer_size: usize,
    /// Transitions per gradient step.
    pub batch_size: usize,
}

/// A Q network, its target, replay and optimizer (see the module doc).
pub struct QLevel {
    settings: LevelSettings,
    obs_dim: usize,
    choices: usize,
    net: Network,
    online: ParamStore<f32>,
    target: ParamStore<f32>,
    optimizer: Box<dyn Optimizer<f32>>,
    replay: ReplayBuffer,
    targets: QTargets,
    acting: ActingCache,
    tape: Tape<f32>,
    bound: Bound,
    batch: Batch,
    index: Vec<usize>,
}

impl QLevel {
    /// A level over inputs of `obs_dim` values choosing among `choices`.
    pub fn new(
        settings: LevelSettings,
        obs_dim: usize,
        choices: usize,
        rng: &mut Rng,
    ) -> Result<QLevel> {
        let space = Space::bounded(vec![0.0; obs_dim], vec![1.0; obs_dim]);
        let (net, online, target) = Network::q_pair(&space, &settings.hidden, choices, rng)?;
        let bytes = crate::memory::floats(&[settings.buffer_size, 2 * obs_dim + 6]);
        crate::memory::check("replay buffer", "buffer_size", bytes)?;
        Ok(QLevel {
            optimizer: Box::new(Adam::new(settings.learning_rate)),
            replay: ReplayBuffer::new(settings.buffer_size, obs_dim, 1),
            targets: QTargets::new(settings.batch_size)?,
            obs_dim,
            choices,
            net,
            online,
            target,
            settings,
            acting: ActingCache::new(),
            tape: Tape::new(),
            bound: Bound::new(),
            batch: Batch::default(),
            index: Vec::new(),
        })
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.replay.len()
    }

    /// Whether none are stored.
    pub fn is_empty(&self) -> bool {
        self.replay.is_empty()
    }
}

impl Level for QLevel {
    fn choices(&self) -> usize {
        self.choices
    }

    fn greedy(&mut self, obs: &[f32]) -> Result<usize> {
        let (tape, bound) = self.acting.begin(&self.online);
        let x = tape.leaf(&[1, self.obs_dim], obs, false)?;
        let q = self.net.forward(tape, bound, x)?;
        Ok(argmax(self.acting.tape().value(q)?.data()))
    }

    fn push(&mut self, obs: &[f32], choice: usize, reward: f64, next: &[f32], terminated: bool) {
        let gamma = self.settings.gamma as f32;
        self.replay.push(Transition {
            obs,
            action: &[choice as f32],
            reward: reward as f32,
            next_obs: next,
            terminated,
            truncated: false,
            discount: gamma,
            next_mask: None,
        });
    }

    /// One gradient step on a replayed batch, once anything is stored.
    fn learn(&mut self, rng: &mut Rng) -> Result<Option<(f64, f64)>> {
        if self.replay.is_empty() {
            return Ok(None);
        }
        self.replay
            .sample(self.settings.batch_size, rng, &mut self.batch);
        let y = self
            .targets
            .compute(&self.net, &self.online, &self.target, &self.batch, false)?;
        self.batch.discrete_actions(&mut self.index);
        let tape = &mut self.tape;
        tape.reset();
        self.online.bind_into(tape, &mut self.bound);
        let x = tape.input(&self.batch.obs);
        let q = self.net.forward(tape, &self.bound, x)?;
        let q_taken = tape.gather(q, 1, &self.index)?;
        let y = tape.input(y);
        let loss = td_loss(tape, q_taken, y, Loss::Huber, None)?;
        let value = f64::from(tape.value(loss)?.data()[0]);
        tape.backward(loss)?;
        self.online.take_grads(tape, &self.bound)?;
        self.optimizer.step(&mut self.online)?;
        self.acting.invalidate();
        let taken = tape.value(q_taken)?.data();
        let mean_q = taken.iter().map(|&v| f64::from(v)).sum::<f64>() / taken.len().max(1) as f64;
        Ok(Some((value, mean_q)))
    }

    fn sync_target(&mut self) {
        self.target = self.online.clone();
    }

    fn persist<'a>(&'a mut self, prefix: &'a str, target_prefix: &'a str) -> Persist<'a> {
        Persist::new()
            .network(prefix, &mut self.online, Some(self.optimizer.as_mut()))
            .network(target_prefix, &mut self.target, None)
            .replay(&mut self.replay)
    }

    fn loaded(&mut self) {
        self.acting.invalidate();
    }
}
