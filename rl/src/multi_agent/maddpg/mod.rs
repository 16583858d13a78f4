//! MADDPG (Lowe, Wu, Tamar, Harb, Abbeel & Mordatch 2017, "Multi-Agent
//! Actor-Critic for Mixed Cooperative-Competitive Environments"), with the
//! reference code's cadence (`openai/maddpg`: an update every 100 env
//! steps on batches of 1024, after 1024·25 steps of warm-up).
//!
//! Every agent i has a decentralised actor μᵢ(oᵢ) and a centralised critic
//! Qᵢ(x, a₁, …, a_K) on the global state x and every agent's action, each
//! with a Polyak-averaged target (′). On a replayed batch, for every i:
//!
//! ```text
//! yᵢ   = rᵢ + γ·(1 − terminated)·Qᵢ′(x′, μ₁′(o₁′), …, μ_K′(o_K′))
//! L(Qᵢ) = mean (Qᵢ(x, a₁, …, a_K) − yᵢ)²
//! J(μᵢ) = −mean Qᵢ(x, a₁, …, μᵢ(oᵢ), …, a_K) + 1e-3·mean zᵢ²
//! θ′   ← τ·θ + (1 − τ)·θ′        (after every agent's step)
//! ```
//!
//! where zᵢ is the actor's raw output. **Discrete actions** (Gumbel-softmax,
//! as the paper): the actor's output are logits; the env gets a sample of
//! softmax(z) (the argmax of z + Gumbel noise), the replay its one-hot; in
//! J and in the target, μᵢ is the relaxed sample softmax((z + g)/T) with
//! g = −ln(−ln u), which is differentiable in z. **Continuous actions**:
//! μᵢ = low + (high − low)·(tanh z + 1)/2, explored with Gaussian noise of
//! `exploration_noise` × (high − low), clipped to the bounds.
//! Gradients are clipped to a global norm of `max_grad_norm` (0.5, as the
//! reference code).

use crate::agent::PolicyAction;
use crate::config::{config_struct, named_config};
use crate::error::Result;
use crate::learner::{
    crossed, ActionBatch, Context, Learner, LoopShape, Metrics, PolicyQuery, StepBatch,
};
use crate::persist::Persist;
use crate::trainer::{EnvSource, Trainer};
use drl_autograd::{Tape, Tensor};
use drl_envs::multi_agent::AgentLayout;
use drl_envs::Space;
use drl_nn::init::{standard_normal, uniform01, Rng};
use drl_nn::{Activation, Adam, Bound, Mlp, Optimizer, ParamStore};

use crate::buffers::Batch;

mod nets;
mod replay;
mod update;

use nets::{gumbel_noise, Actions, AgentNets, Grads, Networks};
use replay::JointReplay;

config_struct! {
    /// Hyperparameters of MADDPG (the reference code's defaults for MPE).
    pub struct MaddpgConfig {
        /// Parallel envs (the reference code: 1).
        num_envs: usize = 4 => count(crate::config::MAX_ENVS),
        /// Adam's step size for actors and critics.
        learning_rate: f64 = 1e-2 => positive,
        /// Discount factor γ.
        gamma: f64 = 0.95 => unit_interval,
        /// Polyak factor τ of the targets (θ′ ← τθ + (1 − τ)θ′).
        tau: f64 = 0.01 => unit_interval,
        /// Joint transitions per update batch.
        batch_size: usize = 1024 => count(crate::config::MAX_ITEMS),
        /// Joint transitions the replay holds (the reference code: 1e6).
        buffer_size: usize = 200_000 => positive,
        /// Env steps before the first update.
        learning_starts: u64 = 25_600,
        /// Env steps between updates (each one step of every actor and critic).
        update_every: u64 = 100 => positive,
        /// Hidden widths of the actors and critics (ReLU).
        net_arch: Vec<usize> = vec![64, 64] => positive,
        /// Global gradient-norm clip (L2).
        max_grad_norm: f64 = 0.5 => positive,
        /// Gumbel-softmax temperature T of discrete actions.
        gumbel_temperature: f64 = 1.0 => positive,
        /// Exploration noise std of continuous actions, as a fraction of the action range.
        exploration_noise: f64 = 0.1 => non_negative,
        /// Weight of the actor's output penalty mean z² (the reference code: 1e-3).
        actor_reg: f64 = 1e-3 => non_negative,
    }
    also batch_fits_buffer;
}

impl MaddpgConfig {
    fn batch_fits_buffer(&self) -> Result<()> {
        crate::config::batch_fits(self.batch_size, self.buffer_size)
    }
}

/// A MADDPG agent: the shared loop around [`MaddpgLearner`].
pub type Maddpg = Trainer<MaddpgLearner>;

impl Maddpg {
    /// A fresh agent on the multi-agent env `env`.
    pub fn new(config: MaddpgConfig, env: EnvSource, seed: u64) -> Result<Maddpg> {
        crate::config::AlgoConfig::validate(&config)?;
        Trainer::build(env, seed, |spaces| {
            let layout = super::layout_of("maddpg", spaces)?;
            MaddpgLearner::new(config, layout, spaces.action, seed)
        })
    }
}

/// The actors, critics, replay and update of MADDPG.
pub struct MaddpgLearner {
    config: MaddpgConfig,
    layout: AgentLayout,
    nets: Networks,
    optimizers: Vec<Box<dyn Optimizer<f32>>>,
    prefixes: Vec<String>,
    replay: JointReplay,
    rng: Rng,
    /// The last actions, `[N, K·width]` (one-hot for discrete agents).
    last_actions: Vec<f32>,
    // Reused buffers.
    batch: Batch,
    row: Vec<f32>,
    targets: Tensor<f32>,
}

impl MaddpgLearner {
    /// Actors and critics for the agents of `layout`, whose joint action
    /// space is `action`.
    pub fn new(
        config: MaddpgConfig,
        layout: &AgentLayout,
        action: &Space,
        seed: u64,
    ) -> Result<MaddpgLearner> {
        let (k, a) = (layout.num_agents, layout.action_width);
        let actions = match action {
            Space::MultiDiscrete { nvec } => Actions::Discrete(nvec[0]),
            Space::Box { low, high, .. } => Actions::Box {
                low: low[..a].to_vec(),
                half: (0..a).map(|j| (high[j] - low[j]) / 2.0).collect(),
            },
            other => {
                return Err(crate::RlError::UnsupportedSpace {
                    algo: "maddpg",
                    env: layout.names.join(", "),
                    space: format!("its action space is {}", other.describe()),
                })
            }
        };
        // One-hot actions for discrete agents.
        let width = match actions {
            Actions::Discrete(n) => n,
            Actions::Box { .. } => a,
        };
        let mut rng = drl_nn::init::rng(seed);
        let sizes = |input: usize, output: usize| {
            let mut s = vec![input];
            s.extend(&config.net_arch);
            s.push(output);
            s
        };
        let actor_sizes = sizes(layout.local_width, width);
        let critic_sizes = sizes(layout.state_dim + k * width, 1);
        let mut agents = Vec::with_capacity(k);
        let (mut actor_net, mut critic_net) = (None, None);
        for _ in 0..k {
            let (mut actor, mut critic) = (ParamStore::new(), ParamStore::new());
            actor_net =
                Some(Mlp::new(&actor_sizes, Activation::Relu).build(&mut actor, "", &mut rng)?);
            critic_net =
                Some(Mlp::new(&critic_sizes, Activation::Relu).build(&mut critic, "", &mut rng)?);
            agents.push(AgentNets {
                actor_target: actor.clone(),
                critic_target: critic.clone(),
                actor,
                critic,
            });
        }
        let row = (k * layout.local_width + layout.state_dim) * 2 + k * width + k + 1;
        let bytes = crate::memory::floats(&[config.buffer_size, row]);
        crate::memory::check("replay buffer", "buffer_size", bytes)?;
        let optimizers = (0..2 * k)
            .map(|_| Box::new(Adam::new(config.learning_rate)) as Box<dyn Optimizer<f32>>)
            .collect();
        let prefixes = layout
            .names
            .iter()
            .flat_map(|n| {
                ["actor.", "critic.", "target_actor.", "target_critic."].map(|p| format!("{n}.{p}"))
            })
            .collect();
        Ok(MaddpgLearner {
            replay: JointReplay::new(config.buffer_size, layout, width),
            last_actions: Vec::new(),
            targets: Tensor::zeros(&[config.batch_size])?,
            nets: Networks {
                actions,
                actor_net: actor_net.expect("at least one agent"),
                critic_net: critic_net.expect("at least one agent"),
                agents,
                temperature: config.gumbel_temperature,
                tape: Tape::new(),
                bound: Bound::new(),
            },
            config,
            layout: layout.clone(),
            optimizers,
            prefixes,
            rng,
            batch: Batch::default(),
            row: Vec::new(),
        })
    }

    /// Agent `i`'s actions for `rows` observation rows in `self.row`, into
    /// `out` (indices or values): sampled when `explore`, else greedy.
    fn agent_actions(
        &mut self,
        i: usize,
        rows: usize,
        explore: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        self.nets.tape.reset();
        let obs = self
            .nets
            .tape
            .leaf(&[rows, self.layout.local_width], &self.row, false)?;
        let (action, z) = self.nets.policy((i, false), obs, None, Grads::NONE)?;
        out.clear();
        match self.nets.actions.clone() {
            Actions::Discrete(n) => {
                let logits = self.nets.tape.value(z)?.data().to_vec();
                for row in logits.chunks_exact(n) {
                    let pick = |g: &mut Rng| -> f32 {
                        if explore {
                            gumbel_noise(g)
                        } else {
                            0.0
                        }
                    };
                    let mut best = (0, f32::NEG_INFINITY);
                    for (a, &l) in row.iter().enumerate() {
                        let v = l + pick(&mut self.rng);
                        if v > best.1 {
                            best = (a, v);
                        }
                    }
                    out.push(best.0 as f32);
                }
            }
            Actions::Box { low, half } => {
                out.extend_from_slice(self.nets.tape.value(action)?.data());
                if explore {
                    let sigma = self.config.exploration_noise;
                    for (j, v) in out.iter_mut().enumerate() {
                        let c = j % low.len();
                        let noise = (sigma * standard_normal(&mut self.rng)) as f32 * 2.0 * half[c];
                        *v = (*v + noise).clamp(low[c], low[c] + 2.0 * half[c]);
                    }
                }
            }
        }
        self.nets.tape.set_grad_enabled(true);
        Ok(())
    }

    /// Agent `i`'s local rows of the `[rows, K·row]` joint batch `obs` into `self.row`.
    fn local_rows(&mut self, obs: &[f32], i: usize) {
        let l = &self.layout;
        let (row, k) = (l.row_dim(), l.num_agents);
        self.row.clear();
        for e in 0..obs.len() / (row * k) {
            let start = (e * k + i) * row;
            self.row
                .extend_from_slice(&obs[start..start + l.local_width]);
        }
    }
}

impl Learner for MaddpgLearner {
    named_config!("maddpg", config);
    fn shape(&self) -> LoopShape {
        LoopShape::envs(self.config.num_envs)
    }

    fn act(&mut self, obs: &[f32], ctx: &Context, out: &mut ActionBatch) -> Result<()> {
        let (k, n) = (self.layout.num_agents, self.config.num_envs);
        let warming = ctx.global_step < self.config.learning_starts;
        let discrete = matches!(self.nets.actions, Actions::Discrete(_));
        let w = self.layout.action_width;
        out.discrete.resize(if discrete { n * k } else { 0 }, 0);
        out.continuous
            .resize(if discrete { 0 } else { n * k * w }, 0.0);
        let width = self.replay.width;
        self.last_actions.clear();
        self.last_actions.resize(n * k * width, 0.0);
        let mut chosen = Vec::new();
        for i in 0..k {
            self.local_rows(obs, i);
            if warming {
                // Uniform random actions fill the replay first.
                chosen.clear();
                for _ in 0..n {
                    match &self.nets.actions {
                        Actions::Discrete(m) => chosen.push(
                            (uniform01(&mut self.rng) * *m as f64)
                                .min(*m as f64 - 1.0)
                                .floor() as f32,
                        ),
                        Actions::Box { low, half } => chosen.extend(
                            low.iter()
                                .zip(half)
                                .map(|(&l, &h)| l + 2.0 * h * uniform01(&mut self.rng) as f32),
                        ),
                    }
                }
            } else {
                self.agent_actions(i, n, true, &mut chosen)?;
            }
            for e in 0..n {
                let stored = &mut self.last_actions[(e * k + i) * width..(e * k + i + 1) * width];
                if discrete {
                    out.discrete[e * k + i] = chosen[e] as usize;
                    stored[chosen[e] as usize] = 1.0;
                } else {
                    let action = &chosen[e * w..(e + 1) * w];
                    out.continuous[(e * k + i) * w..(e * k + i + 1) * w].copy_from_slice(action);
                    stored.copy_from_slice(action);
                }
            }
        }
        Ok(())
    }

    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let gamma = self.config.gamma as f32;
        self.replay
            .push(&self.layout, step, &self.last_actions, gamma);
        Ok(())
    }

    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let n = self.config.num_envs as u64;
        let before = ctx.global_step.saturating_sub(n);
        if ctx.global_step < self.config.learning_starts
            || self.replay.len() == 0
            || !crossed(before, ctx.global_step, self.config.update_every)
        {
            return Ok(());
        }
        let [critic, q, actor] = self.learn()?;
        metrics.push("critic_loss", critic);
        metrics.push("q_values", q);
        metrics.push("actor_loss", actor);
        Ok(())
    }

    /// Every agent's greedy action: its actor's deterministic output.
    fn predict(&mut self, query: &PolicyQuery<'_>, _rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let k = self.layout.num_agents;
        let mut out = Vec::new();
        let (mut all, mut chosen) = (Vec::new(), Vec::new());
        for (obs, _) in query.rows("maddpg", k * self.layout.row_dim(), false)? {
            all.clear();
            for i in 0..k {
                self.local_rows(obs, i);
                self.agent_actions(i, 1, false, &mut chosen)?;
                all.extend_from_slice(&chosen);
            }
            out.push(match self.nets.actions {
                Actions::Discrete(_) => {
                    PolicyAction::MultiDiscrete(all.iter().map(|&a| a as usize).collect())
                }
                Actions::Box { .. } => PolicyAction::Continuous(all.clone()),
            });
        }
        Ok(out)
    }

    /// Each agent's actor, critic and their targets; the generator and the
    /// joint replay buffer.
    fn persist(&mut self) -> Persist<'_> {
        let mut persist = Persist::new();
        let mut optimizers = self.optimizers.iter_mut();
        for (nets, p) in self.nets.agents.iter_mut().zip(self.prefixes.chunks(4)) {
            let mut optimizer = || {
                optimizers
                    .next()
                    .map(|o| o.as_mut() as &mut dyn Optimizer<f32>)
            };
            let (actor, critic) = (optimizer(), optimizer());
            persist = persist
                .network(&p[0], &mut nets.actor, actor)
                .network(&p[1], &mut nets.critic, critic)
                .network(&p[2], &mut nets.actor_target, None)
                .network(&p[3], &mut nets.critic_target, None);
        }
        persist.state(&mut self.rng).replay(&mut self.replay)
    }
}
