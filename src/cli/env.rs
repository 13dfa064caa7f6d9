//! `mgail env ...` and the interim demo.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;

use mgail::env::{self, bench, replay};
use mgail::io::write_atomic;

#[derive(Debug, Subcommand)]
pub enum EnvCommand {
    /// Lists every task with its dimensions, dt, time limit and keyword
    /// arguments (with Gymnasium's defaults).
    List,
    /// Replays actions from a physics state; writes the observations,
    /// rewards, flags, reward terms and states as JSON.
    Replay {
        /// JSON object with `env_id`, `qpos0`, `qvel0` and `actions`.
        input: PathBuf,
        /// Where to write the result (standard output if absent).
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
    /// Environment steps per second next to the bare `mj_step` rate.
    Bench {
        /// One environment (all of them if absent).
        #[arg(long)]
        env: Option<String>,
        /// Environment steps to time per environment.
        #[arg(long, default_value_t = 20_000)]
        steps: usize,
        /// Seed of the random actions.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

pub fn run(cmd: EnvCommand) -> Result<()> {
    match cmd {
        EnvCommand::List => list(),
        EnvCommand::Replay { input, output } => replay_file(&input, output.as_deref()),
        EnvCommand::Bench { env, steps, seed } => {
            let ids: Vec<String> = match env {
                Some(id) => vec![id],
                None => env::env_ids().into_iter().map(str::to_owned).collect(),
            };
            print_bench(&ids, steps, seed)
        }
    }
}

fn list() -> Result<()> {
    let ids = env::env_ids();
    let w = ids.iter().map(|id| id.len()).max().unwrap_or(2);
    println!("{:<w$} {:>5} {:>6} {:>4} {:>4} {:>7} {:>6}", "id", "obs", "action", "nq", "nv", "dt", "limit");
    for id in &ids {
        let e = env::make(id)?;
        let s = e.spec();
        println!("{:<w$} {:>5} {:>6} {:>4} {:>4} {:>7} {:>6}", s.id, s.obs_dim, s.action_dim(), s.nq, s.nv, s.dt, s.max_episode_steps);
    }
    println!("MuJoCo {} (loaded library checked), model files of Gymnasium 1.4.0", env::MUJOCO_VERSION);
    println!("\nKeyword arguments (ID:key=value,... with Python literals; defaults are Gymnasium 1.4.0's):");
    for task in env::TASKS {
        println!("\n{} ({}, time limit {})", task.id, task.summary, task.max_episode_steps);
        let args = task.arguments();
        let kw = args.iter().map(|a| a.name.len()).max().unwrap_or(0);
        let dw = args.iter().map(|a| a.default.len()).max().unwrap_or(0);
        for a in args {
            println!("  {:<kw$} = {:<dw$}  {:<20} {}", a.name, a.default, a.ty, a.doc);
        }
    }
    Ok(())
}

fn replay_file(input: &std::path::Path, output: Option<&std::path::Path>) -> Result<()> {
    let text = std::fs::read_to_string(input).with_context(|| format!("reading {}", input.display()))?;
    let request = replay::parse_input(&text).with_context(|| format!("{}", input.display()))?;
    let result = replay::replay(&request).with_context(|| format!("{}", input.display()))?;
    let json = serde_json::to_vec(&result)?;
    match output {
        Some(path) => write_atomic(path, &json).with_context(|| format!("writing {}", path.display()))?,
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(&json)?;
            out.write_all(b"\n")?;
        }
    }
    Ok(())
}

fn print_bench(ids: &[String], steps: usize, seed: u64) -> Result<()> {
    let w = ids.iter().map(String::len).max().unwrap_or(3).max(3);
    println!(
        "{:<w$} {:>6} {:>14} {:>14} {:>18} {:>10} {:>12} {:>16}",
        "env", "skip", "env steps/s", "mj_step/s", "skip×env / mj_step", "overhead", "env CPU µs", "skip×mj CPU µs"
    );
    for id in ids {
        let r = bench::bench(id, steps, seed)?;
        let env_cpu_us = 1e6 / r.env_cpu_steps_per_sec;
        match (r.mj_steps_per_sec, r.efficiency(), r.mj_cpu_steps_per_sec) {
            (Some(raw), Some(eff), Some(raw_cpu)) => println!(
                "{:<w$} {:>6} {:>14.0} {:>14.0} {:>18.3} {:>9.1}% {:>12.2} {:>16.2}",
                r.env_id,
                r.frame_skip,
                r.env_steps_per_sec,
                raw,
                eff,
                (1.0 / eff - 1.0) * 100.0,
                env_cpu_us,
                1e6 * r.frame_skip as f64 / raw_cpu
            ),
            _ => println!(
                "{:<w$} {:>6} {:>14.0} {:>14} {:>18} {:>10} {:>12.2} {:>16}",
                r.env_id, r.frame_skip, r.env_steps_per_sec, "-", "-", "-", env_cpu_us, "-"
            ),
        }
    }
    Ok(())
}
