//! `mgail expert train` and `mgail policy eval`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use mgail::rl::checkpoint::PolicyFile;
use mgail::rl::evaluate::evaluate_in;
use mgail::rl::expert::{self, ExpertConfig};

#[derive(Debug, Subcommand)]
pub enum ExpertCommand {
    /// Trains a TRPO expert on the environment's reward (resumes if OUT
    /// holds a run of the same config).
    Train(TrainArgs),
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Environment id.
    #[arg(long)]
    env: String,
    /// Seed (default: the config's, 0).
    #[arg(long)]
    seed: Option<u64>,
    /// TRPO iterations (default: the config's, 500).
    #[arg(long)]
    iterations: Option<u64>,
    /// Transitions per iteration, K (default: the config's, 2000).
    #[arg(long)]
    samples_per_iteration: Option<usize>,
    /// Rollout workers (default: the config's, 2).
    #[arg(long)]
    workers: Option<usize>,
    /// TOML file with an ExpertConfig (missing fields take the paper's
    /// values for the environment); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run directory.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Subcommand)]
pub enum PolicyCommand {
    /// Mean ± std return of a policy checkpoint.
    Eval {
        /// Policy file (safetensors) written by `mgail expert train`.
        #[arg(long)]
        checkpoint: PathBuf,
        /// Episodes.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Sample actions from the Gaussian instead of taking its mean.
        #[arg(long)]
        stochastic: bool,
        /// Seed of the resets (and samples).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Step the environment on the actions clipped to the action box
        /// (as `clip_actions` does in training). On the MuJoCo tasks, which
        /// clamp the controls anyway, only the control cost in the reward
        /// changes: the gap to an unclipped evaluation is what the
        /// policy's actions outside the box cost.
        #[arg(long)]
        clip_actions: bool,
    },
    /// A video (MP4 or GIF) of a policy's episodes, through the Python
    /// package (`python -m mgail render`).
    Render(super::render::RenderArgs),
}

/// `defaults` overlaid with the TOML file at `path`, if any: the file
/// needs only the fields it changes; unknown fields are errors naming the
/// file.
pub(crate) fn overlay<T: serde::Serialize + serde::de::DeserializeOwned>(defaults: T, path: Option<&std::path::Path>) -> Result<T> {
    let Some(path) = path else { return Ok(defaults) };
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let file: toml::Table = text.parse().with_context(|| format!("{}", path.display()))?;
    mgail::config::overlay(&defaults, file).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// `config` if every field is in its range; otherwise an error that names
/// where the values came from: the `--config` file (and the flags over it).
pub(crate) fn checked<T, E: std::fmt::Display>(
    config: T,
    file: Option<&std::path::Path>,
    check: impl FnOnce(&T) -> Result<(), E>,
) -> Result<T> {
    check(&config).map_err(|e| match file {
        Some(p) => anyhow::anyhow!("{} (with the command-line flags over it): {e}", p.display()),
        None => anyhow::anyhow!("the command-line flags: {e}"),
    })?;
    Ok(config)
}

/// The paper's config for `env`, overlaid with the TOML file at `path`.
pub(crate) fn load_config(env: &str, path: Option<&std::path::Path>) -> Result<ExpertConfig> {
    overlay(ExpertConfig::paper(env), path)
}

fn resolve(args: &TrainArgs) -> Result<ExpertConfig> {
    let mut config = load_config(&args.env, args.config.as_deref())?;
    config.env_id.clone_from(&args.env);
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(n) = args.iterations {
        config.iterations = n;
    }
    if let Some(k) = args.samples_per_iteration {
        config.samples_per_iteration = k;
    }
    if let Some(w) = args.workers {
        config.workers = w;
    }
    checked(config, args.config.as_deref(), |c| mgail::config::Validate::validate(c).map_err(|e| e.to_string()))
}

pub fn expert(cmd: ExpertCommand) -> Result<()> {
    let ExpertCommand::Train(args) = cmd;
    let config = resolve(&args)?;
    let bar = super::progress::Bar::iterations(config.iterations);
    let mut best_eval = f64::NEG_INFINITY;
    let summary = expert::run(&config, &args.out, &mut |p| {
        bar.set_position(p.iteration);
        if let Some(e) = p.eval_return {
            best_eval = best_eval.max(e);
        }
        let ret = p.step.mean_return.map(|r| format!("{r:.1}")).unwrap_or_else(|| "-".into());
        bar.message(format!("return {ret} | eval best {best_eval:.1} | {:.0} samples/s", p.samples_per_sec));
    })?;
    bar.finish();
    if let Some(it) = summary.resumed_from {
        println!("resumed from iteration {it}");
    }
    println!(
        "{}: {} iterations, final deterministic return {:.1}; run in {}",
        config.env_id,
        summary.iterations,
        summary.final_eval_return,
        args.out.display()
    );
    Ok(())
}

pub fn policy(cmd: PolicyCommand) -> Result<()> {
    let (checkpoint, episodes, stochastic, seed, clip) = match cmd {
        PolicyCommand::Eval { checkpoint, episodes, stochastic, seed, clip_actions } => {
            (checkpoint, episodes, stochastic, seed, clip_actions)
        }
        PolicyCommand::Render(args) => return super::render::render(args),
    };
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let file = PolicyFile::load(&checkpoint)?;
    let stats = evaluate_in(&file.policy, &file.env_id, episodes, stochastic, clip, seed, 2)?;
    println!(
        "{} iteration {}: {}{} return {:.1} ± {:.1} over {episodes} episodes (mean length {:.0})",
        file.env_id,
        file.iteration,
        if stochastic { "stochastic" } else { "deterministic" },
        if clip { ", actions clipped," } else { "" },
        stats.mean(),
        stats.std(),
        stats.lengths.iter().sum::<usize>() as f64 / episodes as f64
    );
    Ok(())
}
