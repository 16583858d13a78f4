//! How a training run reports: one small trait that the command line turns
//! into a progress bar, CSV files and plots, and that tests use to collect
//! episode returns.

/// Receives what happens during training. Every method has a default that
/// ignores it.
pub trait Reporter {
    /// An episode ended at `global_step` (env steps so far, over all envs).
    fn episode(&mut self, global_step: u64, episode_return: f64, length: usize) {
        let _ = (global_step, episode_return, length);
    }
    /// For a multi-agent env, called just before [`Reporter::episode`]
    /// with each agent's return of that episode, in agent order (the
    /// episode's return is their mean).
    fn agent_returns(&mut self, returns: &[f64]) {
        let _ = returns;
    }
    /// An update ran; `metrics` are named scalars (losses, epsilon, ...).
    fn update(&mut self, global_step: u64, metrics: &[(&str, f64)]) {
        let _ = (global_step, metrics);
    }
    /// Called after every vector step with the env steps so far, so a
    /// progress bar can move and a stopping rule can look at the step.
    fn progress(&mut self, global_step: u64) {
        let _ = global_step;
    }
    /// Whether training should stop as soon as possible (e.g. on Ctrl-C).
    fn should_stop(&self) -> bool {
        false
    }
    /// A probe of the same request that a long update can call between its
    /// repeats ([`crate::interrupt`]); `None` (the default): updates run
    /// to their end.
    fn stop_probe(&self) -> Option<crate::interrupt::StopProbe> {
        None
    }
}

/// A reporter that ignores everything.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Reporter for Silent {}

/// A reporter that keeps every episode, for tests and summaries.
#[derive(Debug, Default, Clone)]
pub struct EpisodeLog {
    /// `(global_step, return, length)` of each finished episode, in order.
    pub episodes: Vec<(u64, f64, usize)>,
}

impl EpisodeLog {
    /// The mean return of the last `n` episodes (fewer if there are fewer).
    pub fn recent_mean(&self, n: usize) -> Option<f64> {
        let tail = &self.episodes[self.episodes.len().saturating_sub(n)..];
        (!tail.is_empty()).then(|| tail.iter().map(|e| e.1).sum::<f64>() / tail.len() as f64)
    }
}

impl Reporter for EpisodeLog {
    fn episode(&mut self, global_step: u64, episode_return: f64, length: usize) {
        self.episodes.push((global_step, episode_return, length));
    }
}

/// Sums of each metric since the last report. The trainer reports their
/// means each time the run crosses a multiple of
/// [`crate::trainer::REPORT_EVERY`] env steps, so the rows fall on one grid
/// however the run is cut into calls; the sums in progress are part of the
/// run state, so a stopped and resumed run reports what an uninterrupted
/// one does.
#[derive(Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct MetricWindow {
    sums: Vec<(String, f64, usize)>,
    pub(crate) last_report: u64,
}

impl MetricWindow {
    /// An empty window whose last report was at `global_step`.
    pub(crate) fn starting_at(global_step: u64) -> Self {
        Self {
            sums: Vec::new(),
            last_report: global_step,
        }
    }

    pub(crate) fn add(&mut self, metrics: &crate::learner::Metrics) {
        for &(name, value) in metrics.entries() {
            match self.sums.iter_mut().find(|(n, _, _)| n == name) {
                Some(entry) => {
                    entry.1 += value;
                    entry.2 += 1;
                }
                None => self.sums.push((name.to_string(), value, 1)),
            }
        }
    }

    /// Whether `global_step` is past the grid line after the last report.
    pub(crate) fn due(&self, global_step: u64, every: u64) -> bool {
        global_step / every > self.last_report / every
    }

    pub(crate) fn flush(&mut self, global_step: u64, reporter: &mut dyn Reporter) {
        self.last_report = global_step;
        let report: Vec<(&str, f64)> = self
            .sums
            .iter()
            .filter(|(_, _, count)| *count > 0)
            .map(|(name, sum, count)| (name.as_str(), *sum / *count as f64))
            .collect();
        if !report.is_empty() {
            reporter.update(global_step, &report);
        }
        for (_, sum, count) in &mut self.sums {
            (*sum, *count) = (0.0, 0);
        }
    }
}
