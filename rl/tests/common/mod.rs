//! What the rl integration tests share.

use drl_rl::Reporter;

/// Everything a run reports: each episode and each update, in order.
#[derive(Default, Debug, PartialEq)]
pub struct Log {
    /// `(global_step, return, length)` of each episode.
    pub episodes: Vec<(u64, f64, usize)>,
    /// `(global_step, metrics)` of each update.
    pub updates: Vec<(u64, Vec<(String, f64)>)>,
}

impl Reporter for Log {
    fn episode(&mut self, step: u64, episode_return: f64, length: usize) {
        self.episodes.push((step, episode_return, length));
    }
    fn update(&mut self, step: u64, metrics: &[(&str, f64)]) {
        self.updates.push((
            step,
            metrics.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
        ));
    }
}
