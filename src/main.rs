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
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(()) => {}
        Err(cli::CliError::Interrupted) => std::process::exit(130),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
