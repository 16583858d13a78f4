//! Multi-agent particle environments, ports of Farama's `mpe2` (1.1.1)
//! through PettingZoo's parallel API ([`ParallelEnv`](crate::ParallelEnv)).
//!
//! * [`SimpleSpread`] (`simple_spread_v3`, cooperative navigation): N
//!   agents cover N landmarks while avoiding each other.

mod simple_spread;

pub use simple_spread::{simple_spread, SimpleSpread, SimpleSpreadConfig};
