//! `mgail bench train|gail|nn`: the library's benchmarks, printed.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};

use mgail::eval::median;
use mgail::rl::bench::{TrainBenchConfig, train_bench};

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// End-to-end training samples/s with one and two rollout workers,
    /// next to the raw physics rate.
    Train(TrainArgs),
    /// The imitation loop's overhead over plain TRPO (discriminator steps,
    /// reward relabelling).
    Gail(GailArgs),
    /// Microseconds per network operation (forward, backward, Adam,
    /// Fisher-vector product) on the paper's MLP shapes.
    Nn,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Environment id.
    #[arg(long, default_value = "Hopper-v5")]
    env: String,
    /// Timed iterations per worker count.
    #[arg(long, default_value_t = 10)]
    iterations: u64,
    /// Transitions per iteration.
    #[arg(long, default_value_t = 1000)]
    samples_per_iteration: usize,
    /// TOML file overriding the paper's ExpertConfig (e.g. trpo.fisher_fraction).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Interleaved rounds (physics, 1 worker, 2 workers in each); more
    /// rounds give steadier figures on a noisy machine.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    rounds: u64,
}

#[derive(Debug, Args)]
pub struct GailArgs {
    /// Environment id.
    #[arg(long, default_value = "Hopper-v5")]
    env: String,
    /// Timed iterations per trainer and round.
    #[arg(long, default_value_t = 10)]
    iterations: u64,
    /// Agent transitions per iteration.
    #[arg(long, default_value_t = 1000)]
    samples_per_iteration: usize,
    /// Interleaved rounds (TRPO, then M-GAIL, in each).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    rounds: u64,
}

pub fn run(cmd: BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Train(args) => train(args),
        BenchCommand::Gail(args) => gail(args),
        BenchCommand::Nn => {
            for row in mgail::nn::bench::bench_all() {
                println!("{:<72} {:>10.1} µs", row.op, row.micros);
            }
            Ok(())
        }
    }
}

/// The best round of each kind counts, so that a noisy neighbour or
/// frequency drift during one measurement biases no ratio; the median over
/// rounds of the ratios within a round is printed as well (the two agree
/// on a quiet machine).
fn train(args: TrainArgs) -> Result<()> {
    let mut config = super::train::load_config(&args.env, args.config.as_deref())?;
    config.env_id.clone_from(&args.env);
    let k = args.samples_per_iteration;
    let rounds = args.rounds as usize;
    let b = train_bench(&TrainBenchConfig { config, samples_per_iteration: k, iterations: args.iterations, rounds })?;
    println!("{}: K = {k}, best of {rounds} rounds of {} iterations (evaluation excluded)", args.env, args.iterations);
    println!("{:<28} {:>12} {:>16}", "", "samples/s", "vs raw physics");
    println!("{:<28} {:>12.0} {:>16}", "environment steps, 1 core", b.physics_steps_per_sec, "1.00");
    for (i, w) in b.workers.iter().enumerate() {
        let vs_one = if i > 0 { format!(", {:.2}× one worker", w.samples_per_sec / b.workers[0].samples_per_sec) } else { String::new() };
        println!(
            "{:<28} {:>12.0} {:>16.2}   (per iteration: collect {:.1} ms, update {:.1} ms{vs_one})",
            format!("training, {} worker(s)", i + 1),
            w.samples_per_sec,
            w.samples_per_sec / b.physics_steps_per_sec,
            w.collect_ms,
            w.update_ms,
        );
    }
    println!(
        "collection alone, 2 × {} steps: {:.1} ms in parallel, {:.1} ms one after the other ({:.2}×, best of {})",
        k / 2,
        b.parallel_collect_ms,
        b.serial_collect_ms,
        b.serial_collect_ms / b.parallel_collect_ms,
        rounds * 5
    );
    if rounds > 1 {
        let one_vs_raw = median(b.rounds.iter().map(|r| r[1] / r[0]).collect());
        let two_vs_one = median(b.rounds.iter().map(|r| r[2] / r[1]).collect());
        let rows: Vec<String> = b.rounds.iter().map(|r| format!("{:.2}/{:.2}", r[1] / r[0], r[2] / r[1])).collect();
        println!("median over rounds: 1 worker {one_vs_raw:.2} of raw, 2 workers {two_vs_one:.2}× one (per round: {})", rows.join(" "));
    }
    Ok(())
}

fn gail(args: GailArgs) -> Result<()> {
    let (k, rounds) = (args.samples_per_iteration, args.rounds as usize);
    let b = mgail::il::bench::gail_bench(&args.env, k, args.iterations, rounds)?;
    println!("{}: K = {k}, best of {rounds} rounds of {} iterations, 2 workers", args.env, args.iterations);
    println!("{:<36} {:>10.0} samples/s", "TRPO on the environment reward", b.trpo_samples_per_sec);
    println!("{:<36} {:>10.0} samples/s", "M-GAIL (1 non-expert set, 10 steps)", b.gail_samples_per_sec);
    println!("imitation overhead: {:.1} % (best against best)", b.overhead());
    if rounds > 1 {
        let rows: Vec<String> = b.overhead_per_round.iter().map(|o| format!("{o:.1}")).collect();
        println!("median over rounds: {:.1} % (per round: {})", median(b.overhead_per_round.clone()), rows.join(" "));
    }
    Ok(())
}
