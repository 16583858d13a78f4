//! The shape of an actor-critic policy as a user sets it (SB3's
//! `policy_kwargs`): hidden widths for both heads or per head, the hidden
//! activation, the init and a Gaussian policy's initial log-std. PPO, A2C,
//! REINFORCE and the one-step actor-critic embed [`PolicyShape`] in their
//! configs, so the same keys mean the same network everywhere.

use super::NetSpec;
use crate::config::ranges::RangeValues;
use crate::config::{config_enum, config_struct};
use drl_nn::Activation;

/// Hidden widths: one list for the actor and the critic (`[64, 64]`), or
/// one per head (`{ pi = [64, 64], vf = [256, 256] }`, SB3's dict form).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum NetArch {
    /// The same widths for the actor and the critic.
    Shared(Vec<usize>),
    /// The actor's widths (`pi`) and the critic's (`vf`).
    PerHead {
        /// The actor's hidden widths.
        pi: Vec<usize>,
        /// The critic's hidden widths.
        vf: Vec<usize>,
    },
}

impl NetArch {
    /// The actor's hidden widths.
    pub fn actor(&self) -> &[usize] {
        match self {
            NetArch::Shared(widths) | NetArch::PerHead { pi: widths, .. } => widths,
        }
    }

    /// The critic's hidden widths.
    pub fn critic(&self) -> &[usize] {
        match self {
            NetArch::Shared(widths) | NetArch::PerHead { vf: widths, .. } => widths,
        }
    }
}

impl RangeValues for NetArch {
    fn values(&self) -> Vec<f64> {
        let mut widths = self.actor().to_vec();
        if let NetArch::PerHead { vf, .. } = self {
            widths.extend(vf);
        }
        widths.values()
    }
}

config_enum! {
    /// The hidden activation of a policy's MLPs (each is an nn activation,
    /// gradient-checked there).
    pub enum HiddenActivation {
        /// tanh x (SB3's and CleanRL's choice for on-policy nets).
        Tanh = "tanh",
        /// max(x, 0).
        Relu = "relu",
        /// x for x > 0, else 0.01·x.
        LeakyRelu = "leaky_relu",
        /// x for x > 0, else eˣ − 1.
        Elu = "elu",
        /// 1/(1 + e⁻ˣ).
        Sigmoid = "sigmoid",
        /// ln(1 + eˣ).
        Softplus = "softplus",
    }
}

impl HiddenActivation {
    /// The nn activation, with PyTorch's default constants.
    pub fn activation(self) -> Activation {
        match self {
            HiddenActivation::Tanh => Activation::Tanh,
            HiddenActivation::Relu => Activation::Relu,
            HiddenActivation::LeakyRelu => Activation::leaky_relu(),
            HiddenActivation::Elu => Activation::Elu { alpha: 1.0 },
            HiddenActivation::Sigmoid => Activation::Sigmoid,
            HiddenActivation::Softplus => Activation::softplus(),
        }
    }
}

config_struct! {
    /// The policy's networks (SB3's `policy_kwargs`).
    pub struct PolicyShape {
        /// Hidden widths of the actor and of the critic: one list for both, or { pi = [...], vf = [...] } per head.
        net_arch: NetArch = NetArch::Shared(vec![64, 64]) => positive,
        /// Hidden activation of the MLPs: tanh, relu, leaky_relu, elu, sigmoid or softplus (a CNN uses ReLU).
        activation: HiddenActivation = HiddenActivation::Tanh,
        /// Orthogonal init (gains √2 hidden, 0.01 policy head, 1 value head, zero biases; SB3's ortho_init) instead of PyTorch's default.
        ortho_init: bool = true,
        /// Initial log-std of a Gaussian policy (continuous actions).
        log_std_init: f64 = 0.0 => finite,
        /// One trunk for both: the critic is a linear value head on the actor's last hidden layer (needs one net_arch for both).
        shared_trunk: bool = false,
    }
}

impl PolicyShape {
    /// The networks these settings describe, with a value network when
    /// `critic` (gSDE off; an algorithm that offers it sets
    /// [`NetSpec::gsde`]).
    pub fn net_spec(&self, critic: bool) -> NetSpec {
        NetSpec {
            hidden: self.net_arch.actor().to_vec(),
            critic_hidden: match &self.net_arch {
                NetArch::Shared(_) => None,
                NetArch::PerHead { vf, .. } => Some(vf.clone()),
            },
            activation: self.activation.activation(),
            orthogonal: self.ortho_init,
            critic,
            log_std_init: self.log_std_init,
            gsde: false,
            shared_trunk: self.shared_trunk,
        }
    }
}
