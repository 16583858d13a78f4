//! drl-rl
