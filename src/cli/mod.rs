//! Command-line interface: parses arguments into one [`Cli`] and dispatches.

mod env;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Imitation learning from a few expert and many non-expert demonstrations.
#[derive(Debug, Parser)]
#[command(name = "mgail", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Environments: list, replay actions, benchmark.
    #[command(subcommand)]
    Env(env::EnvCommand),
    /// The end-to-end demo (for now: random-policy statistics of every
    /// environment, with the physics rate).
    Demo(env::DemoArgs),
}

/// Parses the command line and runs the command.
pub fn run() -> Result<()> {
    mgail::env::check_mujoco_version()?;
    let cli = Cli::parse();
    match cli.command {
        Command::Env(cmd) => env::run(cmd),
        Command::Demo(args) => env::demo(args),
    }
}
