//! `mgail offline`: the offline baselines (BC, BC-all, DWBC, ISW-BC,
//! DemoDICE) on the GAIL family's data files.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use mgail::il::offline::{OfflineConfig, OfflineMethod, run};

#[derive(Debug, Args)]
pub struct OfflineArgs {
    /// The method.
    #[arg(long, value_enum)]
    method: OfflineMethod,
    /// Environment id (evaluation only).
    #[arg(long)]
    env: String,
    /// Expert demonstrations D_E (.npz).
    #[arg(long)]
    expert: PathBuf,
    /// Non-expert sets D_N (.npz); BC ignores them.
    #[arg(long = "non-expert")]
    non_expert: Vec<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Iterations, each `steps_per_iteration` gradient steps (default 100).
    #[arg(long)]
    iterations: Option<u64>,
    /// Gradient steps per iteration (default 1000).
    #[arg(long)]
    steps_per_iteration: Option<u64>,
    /// Evaluate every this many iterations (default 5).
    #[arg(long)]
    eval_every: Option<u64>,
    /// Episodes of a dedicated evaluation of the last policy (0: none).
    #[arg(long)]
    final_eval_episodes: Option<usize>,
    /// TOML file with an OfflineConfig (missing fields: the method's paper
    /// settings).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run directory (rerunning the same command resumes).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: OfflineArgs) -> Result<()> {
    let mut config = super::train::overlay(OfflineConfig::paper(&args.env, args.method), args.config.as_deref())?;
    config.env_id.clone_from(&args.env);
    config.seed = args.seed;
    config.method = args.method;
    if let Some(n) = args.iterations {
        config.iterations = n;
    }
    if let Some(n) = args.steps_per_iteration {
        config.steps_per_iteration = n;
    }
    if let Some(e) = args.eval_every {
        config.eval_every = e;
    }
    if let Some(e) = args.final_eval_episodes {
        config.final_eval_episodes = e;
    }
    if args.method == OfflineMethod::Bc && !args.non_expert.is_empty() {
        eprintln!("mgail: note: bc fits D_E only; the non-expert sets are recorded but not used");
    }
    let bar = ProgressBar::new(config.iterations);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} it [{elapsed_precise} < {eta_precise}] {msg}").expect("valid template"),
    );
    let mut last_eval = f64::NAN;
    let summary = run::run(&config, &args.expert, &args.non_expert, &args.out, &mut |p| {
        bar.set_position(p.iteration);
        if let Some(e) = p.eval_return {
            last_eval = e;
        }
        bar.set_message(format!("eval {last_eval:.1} | policy loss {:.3} | nll {:.3}", p.step.policy_loss, p.step.nll));
    })?;
    bar.finish_and_clear();
    let s = &summary;
    println!(
        "{}: total return {:.1}, final return {:.1} ({})",
        args.out.display(),
        s.total_return,
        s.final_return.value,
        s.final_return.rule
    );
    if let Some(f) = &s.final_evaluation {
        println!("final evaluation of the last policy: {:.1} ± {:.1} ({} episodes)", f.mean, f.se, f.episodes);
    }
    Ok(())
}
