//! Command-line interface: parses arguments into one [`Cli`] and dispatches.

mod data;
mod demo;
mod env;
mod imitate;
mod train;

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
    /// Expert policies: train with TRPO.
    #[command(subcommand)]
    Expert(train::ExpertCommand),
    /// Policy checkpoints: evaluate.
    #[command(subcommand)]
    Policy(train::PolicyCommand),
    /// Imitation with the GAIL family (GAIL, U-, V-, M-, MM-GAIL).
    Train(imitate::TrainArgs),
    /// Total and final return of imitation runs, with mean ± SE.
    Summarize(imitate::SummarizeArgs),
    /// Experiment grids (planning for now).
    #[command(subcommand)]
    Grid(GridCommand),
    /// Demonstration datasets: build, collect, subsample, inspect.
    #[command(subcommand)]
    Data(data::DataCommand),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// The end-to-end demo: expert, datasets, GAIL / U-GAIL / M-GAIL with
    /// two seeds, report with a figure (about five minutes on Hopper-v5).
    Demo(demo::DemoArgs),
}

#[derive(Debug, Subcommand)]
enum GridCommand {
    /// Expands a grid file into its cells (stable ids) and data builds;
    /// writes DIR/plan.json.
    Plan {
        /// Grid file (TOML); presets are in grids/.
        grid: std::path::PathBuf,
        /// Output folder.
        #[arg(long)]
        out: std::path::PathBuf,
    },
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// End-to-end training samples/s with one and two rollout workers,
    /// next to the raw physics rate.
    Train(train::BenchTrainArgs),
    /// The imitation loop's overhead over plain TRPO (discriminator steps,
    /// reward relabelling).
    Gail(train::BenchGailArgs),
    /// Microseconds per network operation (forward, backward, Adam,
    /// Fisher-vector product) on the paper's MLP shapes.
    Nn,
}

/// Parses the command line and runs the command.
pub fn run() -> Result<()> {
    mgail::env::check_mujoco_version()?;
    let cli = Cli::parse();
    match cli.command {
        Command::Env(cmd) => env::run(cmd),
        Command::Expert(cmd) => train::expert(cmd),
        Command::Data(cmd) => data::run(cmd),
        Command::Grid(GridCommand::Plan { grid, out }) => grid_plan(&grid, &out),
        Command::Train(args) => imitate::train(args),
        Command::Summarize(args) => imitate::summarize(args),
        Command::Policy(cmd) => train::policy(cmd),
        Command::Bench(BenchCommand::Train(args)) => train::bench_train(args),
        Command::Bench(BenchCommand::Gail(args)) => train::bench_gail(args),
        Command::Bench(BenchCommand::Nn) => {
            for row in mgail::nn::bench::bench_all() {
                println!("{:<72} {:>10.1} µs", row.op, row.micros);
            }
            Ok(())
        }
        Command::Demo(args) => demo::run(args),
    }
}

fn grid_plan(grid: &std::path::Path, out: &std::path::Path) -> Result<()> {
    use anyhow::Context;
    let text = std::fs::read_to_string(grid).with_context(|| format!("reading {}", grid.display()))?;
    let g: mgail::experiment::grid::Grid = toml::from_str(&text).with_context(|| format!("{}", grid.display()))?;
    let plan = g.plan().map_err(|e| anyhow::anyhow!("{}: {e}", grid.display()))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join("plan.json");
    mgail::io::write_atomic(&path, serde_json::to_string_pretty(&plan)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    let runs: u64 = plan.cells.len() as u64;
    let samples: u64 = plan.cells.iter().map(|c| c.config.iterations * c.config.samples_per_iteration as u64).sum();
    println!(
        "{}: {runs} cells over {} environments, {:.1}M agent samples in all; plan in {}",
        g.name,
        plan.data.len(),
        samples as f64 / 1e6,
        path.display()
    );
    Ok(())
}
