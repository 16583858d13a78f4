//! Training progress: an indicatif bar on a terminal, plain periodic lines
//! otherwise (a pipe, a file, CI).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Lines are printed at least this often when stdout is not a terminal.
const LINE_INTERVAL: Duration = Duration::from_secs(15);
/// And at every tenth of the run.
const LINE_FRACTION: u64 = 10;

enum Display {
    Bar(ProgressBar),
    Lines { last: Instant, next_mark: u64 },
}

/// Shows a run's progress: steps, steps/s, episodes, recent mean return, ETA.
pub struct Progress {
    display: Display,
    total: u64,
    start_step: u64,
    started: Instant,
    stride: u64,
    shown_step: u64,
    step: u64,
    episodes: u64,
    recent: Option<f64>,
    last_message: Instant,
    printed_step: Option<u64>,
}

impl Progress {
    /// Progress of a run going from `start_step` to `total` env steps.
    pub fn new(total: u64, start_step: u64) -> Progress {
        let display = if std::io::stdout().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stdout());
            let style = ProgressStyle::with_template(
                "{wide_bar:.cyan/blue} {pos}/{len} ({percent}%) | {msg} | elapsed {elapsed} | ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
            bar.set_style(style);
            bar.set_position(start_step);
            bar.set_message("starting");
            Display::Bar(bar)
        } else {
            Display::Lines {
                last: Instant::now(),
                next_mark: next_mark_after(start_step, total),
            }
        };
        Progress {
            display,
            total,
            start_step,
            started: Instant::now(),
            stride: (total / 2000).max(1),
            shown_step: start_step,
            step: start_step,
            episodes: 0,
            recent: None,
            last_message: Instant::now(),
            printed_step: None,
        }
    }

    fn rate(&self) -> f64 {
        let secs = self.started.elapsed().as_secs_f64();
        if secs > 0.0 {
            (self.step.saturating_sub(self.start_step)) as f64 / secs
        } else {
            0.0
        }
    }

    /// The short form, for the bar (the return is the recent mean).
    fn short_message(&self) -> String {
        let recent = match self.recent {
            Some(r) => format!("{r:.2}"),
            None => "-".to_string(),
        };
        format!(
            "{:.0} steps/s | {} ep | return (last {}) {recent}",
            self.rate(),
            self.episodes,
            crate::run::RECENT
        )
    }

    fn message(&self) -> String {
        let recent = match self.recent {
            Some(r) => format!("{r:.2}"),
            None => "-".to_string(),
        };
        format!(
            "{:.0} steps/s | {} episodes | mean return (last {}) {recent}",
            self.rate(),
            self.episodes,
            crate::run::RECENT
        )
    }

    /// The run is at `step`.
    pub fn step(&mut self, step: u64) {
        self.step = step;
        if step < self.shown_step + self.stride && step < self.total {
            return;
        }
        self.shown_step = step;
        match &mut self.display {
            Display::Bar(bar) => {
                bar.set_position(step);
            }
            Display::Lines { last, next_mark } => {
                if step >= *next_mark || last.elapsed() >= LINE_INTERVAL {
                    *last = Instant::now();
                    *next_mark = next_mark_after(step, self.total);
                } else {
                    return;
                }
            }
        }
        if matches!(self.display, Display::Lines { .. }) {
            self.print_line();
        } else if self.last_message.elapsed() > Duration::from_millis(200) {
            self.last_message = Instant::now();
            let message = self.short_message();
            if let Display::Bar(bar) = &self.display {
                bar.set_message(message);
            }
        }
    }

    /// An episode ended; `recent` is the mean return of the latest episodes.
    pub fn episode(&mut self, episodes: u64, recent: Option<f64>) {
        self.episodes = episodes;
        self.recent = recent;
    }

    fn print_line(&mut self) {
        self.printed_step = Some(self.step);
        let eta = if self.rate() > 0.0 {
            clock(self.total.saturating_sub(self.step) as f64 / self.rate())
        } else {
            "-".to_string()
        };
        outln!(
            "step {}/{} ({:.0}%) | {} | elapsed {} | ETA {eta}",
            self.step,
            self.total,
            100.0 * self.step as f64 / self.total.max(1) as f64,
            self.message(),
            clock(self.started.elapsed().as_secs_f64())
        );
    }

    /// Prints a line above the bar (or as a plain line).
    pub fn println(&self, line: &str) {
        match &self.display {
            Display::Bar(bar) => bar.println(line),
            Display::Lines { .. } => outln!("{line}"),
        }
    }

    /// Ends the display: the bar is cleared and one plain line stays.
    pub fn finish(&mut self) {
        if let Display::Bar(bar) = &self.display {
            bar.finish_and_clear();
        }
        if self.printed_step != Some(self.step) {
            self.print_line();
        }
    }
}

/// Seconds as `42s`, `3m07s` or `1h02m`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, s % 3600 / 60),
    }
}

/// The first multiple of a tenth of `total` above `step`.
fn next_mark_after(step: u64, total: u64) -> u64 {
    let tenth = (total / LINE_FRACTION).max(1);
    (step / tenth + 1) * tenth
}

#[cfg(test)]
mod tests {
    use super::clock;

    #[test]
    fn clock_reads_as_seconds_minutes_and_hours() {
        assert_eq!(clock(42.4), "42s");
        assert_eq!(clock(187.0), "3m07s");
        assert_eq!(clock(3720.0), "1h02m");
    }
}
