//! `smcmr`: a thin command-line front end over the smcmr library crates.
//! Results go to files or stdout, logging to stderr; exit code 0 on success, 1 with a
//! one-line error otherwise (2 for usage errors, from clap).

mod args;
mod cli;
mod experiment_cmds;
mod stage_cmds;
mod view_cmd;

use clap::FromArgMatches;
use std::process::ExitCode;

fn main() -> ExitCode {
    let matches = args::command().get_matches();
    let cli = match args::Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    match cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("smcmr: error: {e}");
            ExitCode::FAILURE
        }
    }
}
