//! `mgail train`: the GAIL family.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use mgail::il::run::{self, RunSummary};
use mgail::il::{GailConfig, Method};

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The method.
    #[arg(long, value_enum)]
    method: Method,
    /// Environment id.
    #[arg(long)]
    env: String,
    /// Expert demonstrations (.npz).
    #[arg(long)]
    expert: PathBuf,
    /// Non-expert sets (.npz), one class each; GAIL only logs them.
    #[arg(long = "non-expert")]
    non_expert: Vec<PathBuf>,
    /// λ of every non-expert set (default: the paper's for the method).
    #[arg(long = "lambda")]
    lambda: Option<f64>,
    /// ω of MM-GAIL (default 0.01).
    #[arg(long)]
    omega: Option<f64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Iterations (default 1000).
    #[arg(long)]
    iterations: Option<u64>,
    /// Agent transitions per iteration K (default 1000).
    #[arg(long)]
    samples_per_iteration: Option<usize>,
    /// Evaluate every this many iterations (default 10).
    #[arg(long)]
    eval_every: Option<u64>,
    /// Episodes of a dedicated evaluation of the last policy at the end
    /// (seeds of their own; 0: none, the config's default).
    #[arg(long)]
    final_eval_episodes: Option<usize>,
    /// The expert trajectories the demonstrations were cut from (a data
    /// build's expert-trajectories.npz): log the discriminator's
    /// expert-vs-agent accuracy and log-loss on held-out data at every
    /// evaluation (sets log_heldout).
    #[arg(long)]
    heldout_expert: Option<PathBuf>,
    /// Step the environment on actions clipped to the action box (training
    /// and evaluation; the learner keeps the raw samples), as SB3 does.
    #[arg(long)]
    clip_actions: bool,
    /// TOML file with a GailConfig (missing fields: the paper's values).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run directory.
    #[arg(long)]
    out: PathBuf,
}

pub fn train(args: TrainArgs) -> Result<()> {
    let mut config = super::train::overlay(GailConfig::paper(&args.env, args.method), args.config.as_deref())?;
    config.env_id.clone_from(&args.env);
    config.seed = args.seed;
    config.method.method = args.method;
    if let Some(l) = args.lambda {
        if args.method == Method::Gail {
            eprintln!("mgail: warning: --lambda has no effect on GAIL");
        }
        config.method.lambda = l;
        // The flag sets every set's λ, over per-set values from --config.
        config.method.lambdas = None;
    }
    if let Some(o) = args.omega {
        config.method.omega = o;
    }
    if let Some(n) = args.iterations {
        config.iterations = n;
    }
    if let Some(k) = args.samples_per_iteration {
        config.samples_per_iteration = k;
    }
    if let Some(e) = args.eval_every {
        config.eval_every = e;
    }
    if let Some(e) = args.final_eval_episodes {
        config.final_eval_episodes = e;
    }
    if args.heldout_expert.is_some() {
        config.log_heldout = true;
    }
    if args.clip_actions {
        config.clip_actions = true;
    }
    let config = super::train::checked(config, args.config.as_deref(), |c| c.validate_for(args.non_expert.len()))?;
    let bar = super::progress::Bar::iterations(config.iterations);
    let mut last_eval = f64::NAN;
    let files = run::RunFiles { heldout_expert: args.heldout_expert.as_deref(), ..run::RunFiles::new(&args.expert, &args.non_expert) };
    let summary = run::run(&config, &files, &args.out, &mut |p| {
        bar.set_position(p.iteration);
        if let Some(e) = p.eval_return {
            last_eval = e;
        }
        bar.message(format!("eval {last_eval:.1} | reward {:.3} | disc loss {:.3}", p.step.mean_reward, p.step.disc_loss));
    })?;
    bar.finish();
    print_summary(&args.out, &summary);
    Ok(())
}

fn print_summary(dir: &std::path::Path, s: &RunSummary) {
    println!("{}: total return {:.1}, final return {:.1} ({})", dir.display(), s.total_return, s.final_return.value, s.final_return.rule);
    if let Some(f) = &s.final_evaluation {
        println!("final evaluation of the last policy: {:.1} ± {:.1} ({} episodes)", f.mean, f.se, f.episodes);
    }
}
