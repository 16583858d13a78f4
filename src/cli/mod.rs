//! The `drl` command line: argument parsing and one module per command.

/// `println!` that survives a closed stdout (`drl train … | head -1`): the
/// run goes on, and only the lost lines are lost.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` that survives a closed stdout.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

mod bench;
mod error;
mod eval;
mod list;
mod plot;
mod progress;
mod sweep;
mod train;

pub use error::CliError;

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Deep reinforcement learning from scratch in Rust: train, evaluate, plot and benchmark agents.
#[derive(Debug, Parser)]
#[command(name = "drl", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train an agent; writes a run directory (config, metrics, losses, plots, checkpoint).
    Train(TrainArgs),
    /// Evaluate a trained run's greedy policy.
    Eval(EvalArgs),
    /// List the environments (ids, spaces, time limits).
    Envs,
    /// List the algorithms, or print one's default config as TOML.
    Algos(AlgosArgs),
    /// Time operations, environments or whole learning runs.
    Bench(BenchArgs),
    /// Plot runs (e.g. several seeds) as a mean ± std band.
    Plot(PlotArgs),
    /// Train a grid of hyperparameter values × seeds as separate processes, then tabulate and plot them.
    Sweep(SweepArgs),
}

/// `drl train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The algorithm (see `drl algos`); optional with --resume or a --config that names it.
    pub algo: Option<String>,
    /// The env id (see `drl envs`); default: the algorithm's own.
    #[arg(long)]
    pub env: Option<String>,
    /// Env steps in total (over all parallel envs); default: the algorithm's own.
    #[arg(long)]
    pub steps: Option<u64>,
    /// The seed of every random generator of the run [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Parallel envs (the same as --set num_envs=N, for algorithms that have it).
    #[arg(long)]
    pub num_envs: Option<usize>,
    /// A TOML config file: `algo`, `env`, `seed`, `steps`, `checkpoint_every` and hyperparameters (flat or under `[hyperparameters]`).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Override a hyperparameter, e.g. --set learning_rate=1e-3 (repeatable; after --config).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
    /// The run directory [default: runs/<algo>-<env>-<seed>-<unix time>].
    #[arg(long, conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// Threads of the compute pool [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Env steps between checkpoints [default: a tenth of the run].
    #[arg(long)]
    pub checkpoint_every: Option<u64>,
    /// Evaluate the greedy policy every N env steps on an env of its own (eval.csv, best.safetensors); 0: never [default: every twentieth of runs of 200k steps or more, else never].
    #[arg(long, value_name = "N")]
    pub eval_every: Option<u64>,
    /// Episodes per evaluation during training [default: 10, or the resumed run's].
    #[arg(long)]
    pub eval_episodes: Option<u64>,
    /// Continue the run in DIR from its checkpoint (appends to its CSV files); --steps sets the new total.
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Save a GIF of one greedy episode every N env steps, into the run dir's `videos/step-<N>.gif` (CleanRL's --capture-video); 0: never.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub record_every: u64,
    /// Do not write TensorBoard event files (by default the run dir's `tensorboard/` gets SB3's tags: rollout/ep_rew_mean, train/…, eval/mean_reward, time/fps).
    #[arg(long)]
    pub no_tensorboard: bool,
}

/// `drl eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The run directory (holds config.toml and checkpoint.safetensors).
    pub dir: PathBuf,
    /// Episodes to run.
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Seed of the first episode's reset (later episodes continue its generator).
    #[arg(long, default_value_t = eval::DEFAULT_SEED)]
    pub seed: u64,
    /// End with one JSON line: algo, env, episodes, mean/std/min/max return, mean length.
    #[arg(long)]
    pub json: bool,
    /// Also draw one episode (seeded by --seed) to this GIF file.
    #[arg(long, value_name = "FILE")]
    pub gif: Option<PathBuf>,
    /// Evaluate best.safetensors (the best evaluation during training) instead of the last checkpoint.
    #[arg(long)]
    pub best: bool,
    /// On a multi-agent env: these agents act uniformly at random instead, by name or by role (`adversary` is every `adversary_<i>`); repeatable.
    #[arg(long, value_name = "AGENT")]
    pub random: Vec<String>,
}

/// `drl algos`.
#[derive(Debug, Args)]
pub struct AlgosArgs {
    /// Print this algorithm's config as TOML instead of the list.
    #[arg(long, value_name = "ALGO")]
    pub defaults: Option<String>,
    /// With --defaults: the config on this env, from its preset if there is one [default: the algorithm's env].
    #[arg(long, requires = "defaults")]
    pub env: Option<String>,
}

/// `drl bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to time.
    #[command(subcommand)]
    pub what: BenchCommand,
}

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Network steps: MLP inference and training, a Double-DQN update, CNN updates.
    Ops(BenchCaseArgs),
    /// Env steps: single envs and a VecEnv of 16.
    Envs(BenchCaseArgs),
    /// K seeded training runs, then a markdown row: final evaluation return (mean ± std) and wall time.
    Learning(LearningArgs),
}

/// Options of `drl bench ops` and `drl bench envs`.
#[derive(Debug, Args)]
pub struct BenchCaseArgs {
    /// One JSON line per case: {"case", "median_ns", "iters"}.
    #[arg(long)]
    pub json: bool,
    /// Only the cases whose name contains this text.
    #[arg(long)]
    pub filter: Option<String>,
}

/// `drl bench learning`.
#[derive(Debug, Args)]
pub struct LearningArgs {
    /// The algorithm (optional with a --config that names it).
    pub algo: Option<String>,
    /// The env id; default: the algorithm's own.
    #[arg(long)]
    pub env: Option<String>,
    /// Env steps per run; default: the preset's or the algorithm's own.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Runs, seeded 1..=K.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Evaluation episodes after each run.
    #[arg(long, default_value_t = 10)]
    pub eval_episodes: usize,
    /// A TOML config file, as `drl train --config` takes it (its algo, env and steps apply unless given here).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Override a hyperparameter (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
}

/// `drl sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The algorithm (optional with a --config that names it).
    pub algo: Option<String>,
    /// The env id; default: the algorithm's own.
    #[arg(long)]
    pub env: Option<String>,
    /// Env steps per run; default: the preset's or the algorithm's own.
    #[arg(long)]
    pub steps: Option<u64>,
    /// The seeds: numbers and ranges, e.g. 1-5 or 101,103,105-107.
    #[arg(long, default_value = "1-3")]
    pub seeds: String,
    /// A TOML config file, as `drl train --config` takes it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// A hyperparameter every run shares (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
    /// A hyperparameter's values to sweep, e.g. gamma=0.9,0.99 or 'net_arch=[64,64],[256,256]' (repeatable: every combination runs).
    #[arg(long = "grid", value_name = "KEY=V1,V2,...", value_parser = sweep::parse_grid)]
    pub grid: Vec<(String, Vec<String>)>,
    /// Runs at a time, each its own `drl train` process.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Threads of each run's compute pool.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Episodes of the greedy evaluation after each run.
    #[arg(long, default_value_t = 10)]
    pub eval_episodes: usize,
    /// The sweep's directory: a run dir per grid point and seed, logs/, sweep.md, sweep.png, finals.png; a sweep run again skips finished runs and resumes interrupted ones [default: sweeps/<algo>-<env>-<unix time>].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `drl plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Run directories; runs of one config (algorithm, env and hyperparameters; any seed or length) form one band.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The PNG file to write.
    #[arg(long, default_value = "plot.png")]
    pub out: PathBuf,
    /// Episodes in the moving average of each run's returns (and, for `--kind final`, the episodes averaged at the end).
    #[arg(long, default_value_t = crate::plots::MOVING_AVERAGE)]
    pub smooth: usize,
    /// The label of each group, in order of first appearance (repeatable); default: what differs between groups.
    #[arg(long)]
    pub label: Vec<String>,
    /// The x axis of curves: env steps, episodes, or wall time.
    #[arg(long, value_enum, default_value_t = PlotX::Steps)]
    pub x: PlotX,
    /// The y axis: episode returns, or episode lengths (steps per episode, as Sutton & Barto's Dyna-Q figure).
    #[arg(long, value_enum, default_value_t = PlotY::Return)]
    pub y: PlotY,
    /// Return curves as bands, or each group's final return as a bar with its runs as points.
    #[arg(long, value_enum, default_value_t = PlotKind::Curve)]
    pub kind: PlotKind,
}

/// The x axis of `drl plot`'s curves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotX {
    /// Env steps.
    Steps,
    /// Episodes.
    Episodes,
    /// Wall-clock seconds.
    Time,
}

/// The y axis of `drl plot`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotY {
    /// The episode's return.
    Return,
    /// The episode's length in steps.
    Length,
}

/// What `drl plot` draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotKind {
    /// Mean ± std bands of the return curves.
    Curve,
    /// Final return per group: a bar, and a point per run.
    Final,
}

/// Parses `key=value`.
fn parse_key_value(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => Err(format!("`{text}` is not KEY=VALUE")),
    }
}

/// Parses `args` (without the program name) as the `drl` command line and
/// runs it; a parse error (a help or version request too) is a usage error
/// carrying clap's message.
pub fn run_args<I: IntoIterator<Item = String>>(args: I) -> Result<(), CliError> {
    let argv = std::iter::once("drl".to_string()).chain(args);
    let cli = Cli::try_parse_from(argv).map_err(|e| CliError::usage(e.to_string()))?;
    run(cli)
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Train(args) => train::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Envs => list::envs(),
        Command::Algos(args) => list::algos(args),
        Command::Bench(args) => match args.what {
            BenchCommand::Ops(a) => bench::ops(a),
            BenchCommand::Envs(a) => bench::envs(a),
            BenchCommand::Learning(a) => bench::learning(a),
        },
        Command::Plot(args) => plot::run(args),
        Command::Sweep(args) => sweep::run(args),
    }
}
