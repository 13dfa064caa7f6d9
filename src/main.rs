//! The `mgail` command line: argument parsing and display only; every
//! command is a thin call into the library.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    // Output piped into `head` and the like: end quietly when the reader
    // goes, as command-line tools do, instead of panicking on EPIPE.
    // SAFETY: restoring a signal's default disposition at start-up, before
    // any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match cli::run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("mgail: error: {}", cli::error_message(&err));
            ExitCode::FAILURE
        }
    }
}
