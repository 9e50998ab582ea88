//! `smcmr`: a thin command-line front end over the smcmr library crates.
//! Results go to files or stdout, logging to stderr; exit code 0 on success, 1 with a
//! one-line error otherwise (2 for usage errors, from clap).

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    let args = <cli::Cli as clap::Parser>::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("smcmr: error: {e}");
            ExitCode::FAILURE
        }
    }
}
