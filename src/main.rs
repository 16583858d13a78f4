//! The `drl` command line: `train`, `eval`, `envs`, `algos`, `bench`, `plot`.
//!
//! Errors are one line on stderr: exit code 2 for bad input (unknown names,
//! bad values, unreadable configs or checkpoints), 1 when the work itself
//! fails (e.g. a diverged loss), 130 after a clean stop by Ctrl-C.

use clap::Parser;
use drl::cli;

fn main() {
    std::panic::set_hook(Box::new(|info| {
        eprintln!("drl: internal error: {info}");
    }));
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            eprintln!("{}", one_line(&e.render().to_string()));
            std::process::exit(2);
        }
        // --help and --version.
        Err(e) => e.exit(),
    };
    match cli::run(cli) {
        Ok(()) => {}
        Err(cli::CliError::Interrupted) => std::process::exit(130),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(e.exit_code());
        }
    }
}

/// clap's message in one line: its first line, with a tip it gives after
/// it in parentheses (usage lines and the pointer to --help left out).
fn one_line(message: &str) -> String {
    let mut lines = message.lines().map(str::trim).filter(|l| !l.is_empty());
    let mut out = lines.next().unwrap_or("error: bad arguments").to_string();
    if let Some(tip) = lines.find_map(|l| l.strip_prefix("tip: ")) {
        out.push_str(&format!(" ({tip})"));
    }
    out
}
