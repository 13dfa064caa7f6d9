//! The `mgail` command line: argument parsing and display only; every
//! command is a thin call into the library.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("mgail: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
