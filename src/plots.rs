//! PNG plots of runs, drawn with plotters on its bitmap backend and text
//! rendered from the DejaVu Sans font compiled into the binary (so no system
//! font library is needed):
//!
//! * [`reward_curve`]: one run's episode returns and their moving average
//!   against env steps.
//! * [`bands`] (with [`Band::from_curves`]): several runs — usually seeds of
//!   one config — as their mean moving-average curve with a ± std band.
//! * [`finals`]: each group's final return as a bar, its runs as points.
//! * [`policy_map`]: a tabular agent's greedy policy on the grid world, an
//!   arrow per cell on a colour given by the cell's value.

use crate::run_dir::EpisodeRow;
use crate::stats;
use drl_rl::GridPolicy;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The font every plot's text is drawn in (DejaVu Sans, see `assets/fonts`).
pub(crate) static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// Episodes in the trailing moving average of the reward curves.
pub const MOVING_AVERAGE: usize = 20;

/// A plot could not be drawn or written.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotError(pub String);

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plot: {}", self.0)
    }
}

impl std::error::Error for PlotError {}

/// Shorthand for results of this module.
pub type Result<T> = std::result::Result<T, PlotError>;

fn err<E: fmt::Display>(e: E) -> PlotError {
    PlotError(e.to_string())
}

/// Registers the built-in font as `sans-serif` (once).
fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and known to parse; if it ever did not,
        // text would be missing and plotting would report the error.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Checks that `path` is a `.png` in a folder that can be written (so a
/// read-only or missing folder is one clear line naming the file), and
/// gives the partial file beside it that the picture is drawn into.
fn check_png(path: &Path) -> Result<PathBuf> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(ext) if ext.eq_ignore_ascii_case("png") => {}
        _ => {
            return Err(PlotError(format!(
                "{}: the plot file must end in .png",
                path.display()
            )))
        }
    }
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let partial = path.with_file_name(format!(".{name}.partial.png"));
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&partial)
        .map(drop)
        .map_err(|e| PlotError(format!("{}: cannot write it: {e}", path.display())))?;
    Ok(partial)
}

/// Moves a finished drawing from `partial` onto `path` in one rename, so
/// that a reader sees the old picture or the new one, never half of one;
/// on any error the partial file goes and the error is one line naming
/// `path` (a full disk, say), the old picture left as it was.
fn finish(drawn: Result<()>, partial: &Path, path: &Path) -> Result<()> {
    let moved =
        drawn.and_then(|()| std::fs::rename(partial, path).map_err(|e| PlotError(e.to_string())));
    moved.map_err(|e| {
        let _ = std::fs::remove_file(partial);
        PlotError(format!(
            "{}: cannot write it: {}",
            path.display(),
            os_message(&e.0)
        ))
    })
}

/// The OS's own words in an error that plotters renders as a Debug dump
/// (`IOError(Os { …, message: "No space left on device" })`), else its
/// first line, cut at 200 characters.
fn os_message(text: &str) -> String {
    let quoted = text
        .split_once("message: \"")
        .and_then(|(_, rest)| rest.split_once('"'))
        .map(|(message, _)| message);
    let line = quoted.unwrap_or_else(|| text.lines().next().unwrap_or(""));
    line.chars().take(200).collect()
}

/// Pads a value range so a flat curve still has a visible axis.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span.abs() < 1e-9 {
        let pad = (lo.abs() * 0.1).max(1.0);
        (lo - pad, hi + pad)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

/// Draws one run's episode returns (dots) and their trailing moving average
/// over [`MOVING_AVERAGE`] episodes (line) against env steps, into a PNG.
pub fn reward_curve(
    path: &Path,
    rows: &[EpisodeRow],
    evals: &[(u64, f64)],
    title: &str,
) -> Result<()> {
    let partial = check_png(path)?;
    let drawn = draw_reward_curve(&partial, rows, evals, title);
    finish(drawn, &partial, path)
}

fn draw_reward_curve(
    path: &Path,
    rows: &[EpisodeRow],
    evals: &[(u64, f64)],
    title: &str,
) -> Result<()> {
    ensure_font();
    let xs: Vec<f64> = rows.iter().map(|r| r.global_step as f64).collect();
    let ys: Vec<f64> = rows.iter().map(|r| r.episode_return).collect();
    let avg = stats::moving_average(&ys, MOVING_AVERAGE);
    let x_max = xs
        .last()
        .copied()
        .unwrap_or(1.0)
        .max(evals.last().map_or(1.0, |e| e.0 as f64));
    let finite = ys
        .iter()
        .copied()
        .chain(evals.iter().map(|e| e.1))
        .filter(|v| v.is_finite());
    let (lo, hi) = padded(
        finite.clone().fold(f64::INFINITY, f64::min),
        finite.fold(f64::NEG_INFINITY, f64::max),
    );

    let root = BitMapBackend::new(path, (960, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(0.0..x_max, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("env steps")
        .y_desc("episode return")
        .x_label_formatter(&|v| short_number(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    let dot = RGBColor(31, 119, 180).mix(0.35).filled();
    chart
        .draw_series(
            xs.iter()
                .zip(&ys)
                .filter(|(_, y)| y.is_finite())
                .map(|(&x, &y)| Circle::new((x, y), 2, dot)),
        )
        .map_err(err)?
        .label("episode return")
        .legend(move |(x, y)| Circle::new((x + 10, y), 3, dot));
    let line = RGBColor(214, 39, 40);
    chart
        .draw_series(LineSeries::new(
            xs.iter().copied().zip(avg.iter().copied()),
            line.stroke_width(2),
        ))
        .map_err(err)?
        .label(format!("moving average ({MOVING_AVERAGE} episodes)"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line.stroke_width(2)));
    if !evals.is_empty() {
        let green = RGBColor(44, 160, 44);
        let points: Vec<(f64, f64)> = evals
            .iter()
            .filter(|e| e.1.is_finite())
            .map(|&(s, m)| (s as f64, m))
            .collect();
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                green.stroke_width(2),
            ))
            .map_err(err)?
            .label("greedy evaluation (mean)")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], green.stroke_width(2))
            });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, green.filled())))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// `12000` as `12k`, `1500000` as `1.5M`.
fn short_number(v: f64) -> String {
    let a = v.abs();
    let (scaled, suffix) = if a >= 1e6 {
        (v / 1e6, "M")
    } else if a >= 1e3 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let text = format!("{scaled:.1}");
    let text = text.strip_suffix(".0").unwrap_or(&text).to_string();
    format!("{text}{suffix}")
}

/// Several runs summarised on one step grid: the mean of their moving
/// averages and its standard deviation across runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// The legend label (e.g. `dqn on CartPole-v1 (3 runs)`).
    pub label: String,
    /// Env steps of the grid.
    pub steps: Vec<f64>,
    /// Mean across runs at each grid step.
    pub mean: Vec<f64>,
    /// Standard deviation across runs at each grid step.
    pub std: Vec<f64>,
}

impl Band {
    /// Smooths each run's curve (`xs`, `ys`: x values ascending and their
    /// returns) by a moving average over `smooth` points and interpolates it
    /// onto `points` x values spanning every run's range, from the earliest
    /// start to the latest end; at each x the mean and std are over the runs
    /// that reach it, so a longer run is drawn to its end rather than cut to
    /// the shortest. `None` if no run has a point.
    pub fn from_curves(
        label: impl Into<String>,
        runs: &[(Vec<f64>, Vec<f64>)],
        points: usize,
        smooth: usize,
    ) -> Option<Band> {
        let curves: Vec<(Vec<f64>, Vec<f64>)> = runs
            .iter()
            .filter(|(xs, _)| !xs.is_empty())
            .map(|(xs, ys)| (xs.clone(), stats::moving_average(ys, smooth)))
            .collect();
        if curves.is_empty() {
            return None;
        }
        let start = curves
            .iter()
            .map(|(xs, _)| xs[0])
            .fold(f64::INFINITY, f64::min);
        let end = curves
            .iter()
            .map(|(xs, _)| xs[xs.len() - 1])
            .fold(f64::NEG_INFINITY, f64::max);
        let points = points.max(2);
        let grid: Vec<f64> = if end > start {
            (0..points)
                .map(|i| start + (end - start) * i as f64 / (points - 1) as f64)
                .collect()
        } else {
            vec![start]
        };
        let (mut steps, mut mean, mut std) = (Vec::new(), Vec::new(), Vec::new());
        for &s in &grid {
            let at: Vec<f64> = curves
                .iter()
                .filter_map(|(xs, ys)| stats::interpolate(xs, ys, s))
                .collect();
            if at.is_empty() {
                continue;
            }
            steps.push(s);
            mean.push(stats::mean(&at));
            std.push(stats::std(&at));
        }
        Some(Band {
            label: label.into(),
            steps,
            mean,
            std,
        })
    }
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Draws each band as its mean line and a shaded ± std area, into a PNG,
/// against `x_desc` (env steps, episodes or seconds), the y axis labelled
/// `y_desc`.
pub fn bands(path: &Path, bands: &[Band], title: &str, x_desc: &str, y_desc: &str) -> Result<()> {
    let partial = check_png(path)?;
    let drawn = draw_bands(&partial, bands, title, x_desc, y_desc);
    finish(drawn, &partial, path)
}

fn draw_bands(path: &Path, bands: &[Band], title: &str, x_desc: &str, y_desc: &str) -> Result<()> {
    ensure_font();
    let x_max = bands
        .iter()
        .flat_map(|b| b.steps.last().copied())
        .fold(1.0, f64::max);
    let lows = bands
        .iter()
        .flat_map(|b| b.mean.iter().zip(&b.std).map(|(m, s)| m - s));
    let highs = bands
        .iter()
        .flat_map(|b| b.mean.iter().zip(&b.std).map(|(m, s)| m + s));
    let (lo, hi) = padded(
        lows.filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min),
        highs
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max),
    );
    let root = BitMapBackend::new(path, (960, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(0.0..x_max, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| short_number(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    for (i, band) in bands.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let upper = band.steps.iter().zip(band.mean.iter().zip(&band.std));
        let mut area: Vec<(f64, f64)> = upper.clone().map(|(&x, (m, s))| (x, m + s)).collect();
        area.extend(upper.rev().map(|(&x, (m, s))| (x, m - s)));
        chart
            .draw_series(std::iter::once(Polygon::new(area, color.mix(0.2).filled())))
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                band.steps.iter().copied().zip(band.mean.iter().copied()),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(band.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// One bar of [`finals`]: a group's label and each of its runs' value.
#[derive(Debug, Clone, PartialEq)]
pub struct FinalBar {
    /// The group's label.
    pub label: String,
    /// One value per run (the bar is their mean).
    pub values: Vec<f64>,
}

/// Draws each group's mean as a bar and its runs as points (a results
/// table's picture), into a PNG.
pub fn finals(path: &Path, bars: &[FinalBar], title: &str, y_desc: &str) -> Result<()> {
    let partial = check_png(path)?;
    let drawn = draw_finals(&partial, bars, title, y_desc);
    finish(drawn, &partial, path)
}

fn draw_finals(path: &Path, bars: &[FinalBar], title: &str, y_desc: &str) -> Result<()> {
    ensure_font();
    let all = bars.iter().flat_map(|b| b.values.iter().copied());
    let (lo, hi) = padded(all.clone().fold(0.0, f64::min), all.fold(0.0, f64::max));
    let n = bars.len().max(1);
    // The labels go in a key below the chart: config labels are long.
    let key_height = 24 * bars.len() as u32 + 16;
    let root = BitMapBackend::new(path, (960, 480 + key_height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (plot_area, key_area) = root.split_vertically(480);
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(24)
        .y_label_area_size(72)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|v| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 {
                format!("{}", i as usize + 1)
            } else {
                String::new()
            }
        })
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    for (i, bar) in bars.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = 8 + 24 * i as i32;
        key_area
            .draw(&Rectangle::new(
                [(88, y + 2), (104, y + 18)],
                color.filled(),
            ))
            .map_err(err)?;
        let line = format!(
            "{}: {} ({} runs, mean {:.1})",
            i + 1,
            bar.label,
            bar.values.len(),
            stats::mean(&bar.values)
        );
        key_area
            .draw(&Text::new(line, (112, y + 2), ("sans-serif", 15)))
            .map_err(err)?;
    }
    for (i, bar) in bars.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let x = i as f64;
        let mean = stats::mean(&bar.values);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - 0.35, 0.0), (x + 0.35, mean)],
                color.mix(0.35).filled(),
            )))
            .map_err(err)?;
        let k = bar.values.len().max(1) as f64;
        chart
            .draw_series(bar.values.iter().enumerate().map(|(j, &v)| {
                // Spread the points across the bar so equal values stay visible.
                let dx = if k > 1.0 {
                    -0.2 + 0.4 * j as f64 / (k - 1.0)
                } else {
                    0.0
                };
                Circle::new((x + dx, v), 5, color.filled())
            }))
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// A colour from a viridis-like map, `t` in `[0, 1]`.
fn colormap(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |u: f64, v: f64| (u + (v - u) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Draws a grid policy: each cell coloured by its value (dark low, yellow
/// high), an arrow for its greedy action, its value written below, the goal
/// marked `G`. Into a PNG.
pub fn policy_map(path: &Path, policy: &GridPolicy, title: &str) -> Result<()> {
    let partial = check_png(path)?;
    let drawn = draw_policy_map(&partial, policy, title);
    finish(drawn, &partial, path)
}

fn draw_policy_map(path: &Path, policy: &GridPolicy, title: &str) -> Result<()> {
    ensure_font();
    let (rows, cols) = (policy.rows.max(1), policy.cols.max(1));
    if policy.values.len() < rows * cols || policy.actions.len() < rows * cols {
        return Err(PlotError(format!(
            "the policy has {} values and {} actions for a {rows}x{cols} grid",
            policy.values.len(),
            policy.actions.len()
        )));
    }
    let cell = (560 / rows.max(cols)).clamp(24, 120) as i32;
    let (top, left) = (56i32, 24i32);
    let width = left * 2 + cell * cols as i32;
    let height = top + 40 + cell * rows as i32;
    let root = BitMapBackend::new(path, (width as u32, height as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let is_goal = |r: usize, c: usize| (r, c) == policy.goal;
    let shown: Vec<f64> = (0..rows * cols)
        .filter(|i| !is_goal(i / cols, i % cols))
        .map(|i| policy.values[i])
        .filter(|v| v.is_finite())
        .collect();
    let lo = shown.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = shown.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let norm = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 1.0 };
    root.draw(&Text::new(
        title.to_string(),
        (left, 12),
        ("sans-serif", 20).into_font().color(&BLACK),
    ))
    .map_err(err)?;
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            let (x0, y0) = (left + c as i32 * cell, top + r as i32 * cell);
            let (cx, cy) = (x0 + cell / 2, y0 + cell / 2);
            let t = norm(policy.values[i]);
            let fill = if is_goal(r, c) {
                RGBColor(255, 255, 255)
            } else {
                colormap(t)
            };
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + cell, y0 + cell)],
                fill.filled(),
            ))
            .map_err(err)?;
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + cell, y0 + cell)],
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(err)?;
            let ink = if t > 0.6 && !is_goal(r, c) {
                BLACK
            } else {
                WHITE
            };
            if is_goal(r, c) {
                let size = (cell / 2).max(10);
                root.draw(&Text::new(
                    "G",
                    (cx - size / 3, cy - size / 2),
                    ("sans-serif", size as f64).into_font().color(&BLACK),
                ))
                .map_err(err)?;
                continue;
            }
            let (dx, dy) = match policy.actions[i] {
                0 => (0, -1),
                1 => (1, 0),
                2 => (0, 1),
                _ => (-1, 0),
            };
            let len = cell * 3 / 10;
            let tip = (cx + dx * len, cy - cell / 10 + dy * len);
            let tail = (cx - dx * len, cy - cell / 10 - dy * len);
            root.draw(&PathElement::new(vec![tail, tip], ink.stroke_width(3)))
                .map_err(err)?;
            let head = cell / 6;
            let (px, py) = (-dy, dx);
            let base = (tip.0 - dx * head, tip.1 - dy * head);
            root.draw(&Polygon::new(
                vec![
                    tip,
                    (base.0 + px * head / 2, base.1 + py * head / 2),
                    (base.0 - px * head / 2, base.1 - py * head / 2),
                ],
                ink.filled(),
            ))
            .map_err(err)?;
            let label = format!("{:.2}", policy.values[i]);
            let size = (cell / 6).max(9);
            root.draw(&Text::new(
                label,
                (x0 + 4, y0 + cell - size - 4),
                ("sans-serif", size as f64).into_font().color(&ink),
            ))
            .map_err(err)?;
        }
    }
    let legend = if shown.is_empty() {
        "value: none".to_string()
    } else {
        format!("colour: max_a Q(s, a), {lo:.2} (dark) to {hi:.2} (yellow)")
    };
    root.draw(&Text::new(
        legend,
        (left, top + cell * rows as i32 + 12),
        ("sans-serif", 15).into_font().color(&BLACK),
    ))
    .map_err(err)?;
    root.present().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A drawing that fails leaves the old picture and no partial file,
    /// and says so in one line with the OS's own words.
    #[test]
    fn a_failed_drawing_leaves_the_old_picture_and_one_line() {
        let dir = std::env::temp_dir().join(format!("drl-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("curve.png");
        std::fs::write(&path, b"the old picture").unwrap();
        let partial = check_png(&path).unwrap();
        assert!(partial.exists());
        let dump = r#"Drawing backend error: IOError(Os { code: 28, kind: StorageFull, message: "No space left on device" })"#;
        let err = finish(Err(PlotError(dump.into())), &partial, &path).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "plot: {}: cannot write it: No space left on device",
                path.display()
            )
        );
        assert!(!partial.exists());
        assert_eq!(std::fs::read(&path).unwrap(), b"the old picture");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short_number(12000.0), "12k");
        assert_eq!(short_number(1_500_000.0), "1.5M");
        assert_eq!(short_number(250.0), "250");
    }

    #[test]
    fn bands_average_runs_on_a_common_grid_and_keep_the_longer_run() {
        let run = |offset: f64, episodes: u32| -> (Vec<f64>, Vec<f64>) {
            let xs = (1..=episodes).map(|i| f64::from(i) * 10.0).collect();
            (xs, vec![offset; episodes as usize])
        };
        let band = Band::from_curves("x", &[run(1.0, 10), run(3.0, 10)], 5, 20).unwrap();
        assert_eq!(band.steps, vec![10.0, 32.5, 55.0, 77.5, 100.0]);
        assert!(band.mean.iter().all(|m| (m - 2.0).abs() < 1e-12));
        assert!(band.std.iter().all(|s| (s - 1.0).abs() < 1e-12));
        // A run twice as long is drawn to its end, alone past the shorter one.
        let band = Band::from_curves("y", &[run(1.0, 10), run(3.0, 20)], 3, 1).unwrap();
        assert_eq!(band.steps, vec![10.0, 105.0, 200.0]);
        assert_eq!(band.mean, vec![2.0, 3.0, 3.0]);
    }

    #[test]
    fn plots_are_written() {
        let dir = std::env::temp_dir().join(format!("drl-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rows: Vec<EpisodeRow> = (1..=50)
            .map(|i| EpisodeRow {
                global_step: i * 20,
                wall_time_s: 0.0,
                episode: i,
                episode_return: (i as f64).sqrt(),
                episode_length: 20,
            })
            .collect();
        reward_curve(
            &dir.join("curve.png"),
            &rows,
            &[(10, 1.0), (20, 2.0)],
            "test",
        )
        .unwrap();
        assert!(std::fs::metadata(dir.join("curve.png")).unwrap().len() > 1000);
        let curve: (Vec<f64>, Vec<f64>) = rows
            .iter()
            .map(|r| (r.global_step as f64, r.episode_return))
            .unzip();
        let band = Band::from_curves("b", &[curve.clone(), curve], 50, MOVING_AVERAGE).unwrap();
        bands(
            &dir.join("bands.png"),
            &[band],
            "bands",
            "env steps",
            "episode return",
        )
        .unwrap();
        let policy = GridPolicy {
            rows: 3,
            cols: 3,
            values: (0..9).map(f64::from).collect(),
            actions: vec![0, 1, 2, 3, 0, 1, 2, 3, 0],
            goal: (2, 2),
        };
        policy_map(&dir.join("policy.png"), &policy, "policy").unwrap();
        assert!(reward_curve(&dir.join("curve.jpg"), &[], &[], "x").is_err());
    }
}
