//! `mgail data ...`: build, collect, subsample, convert, info, Minari.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use mgail::data::build::{self, DataBuildConfig};
use mgail::data::collect::Budget;
use mgail::data::subsample::SubsampleConfig;
use mgail::data::{minari, npz};

#[derive(Debug, Subcommand)]
pub enum DataCommand {
    /// The paper's data build: experts, the best one, 50 % / 70 %
    /// non-experts, expert trajectories and demonstrations of each N.
    Build(BuildArgs),
    /// Rebuilds the datasets of a finished build (e.g. a committed export
    /// under docs/results/…/data/ENV) from the policies it chose (or, with
    /// --train-expert, from its chosen expert trained again): bit for bit
    /// the build's own files, checked against its recorded returns.
    Recollect {
        /// The finished build's folder (config.toml, summary.json,
        /// checkpoint-returns.csv and the chosen policies).
        from: PathBuf,
        /// Output folder (may be a grid's data/ENV folder).
        #[arg(long)]
        out: PathBuf,
        /// Where FROM lacks the chosen expert's policies (a results folder
        /// that kept only the summaries), train that expert again first:
        /// the build's expert config and seed, one run of the five.
        #[arg(long)]
        train_expert: bool,
    },
    /// Rolls out a policy checkpoint (with exploration noise) into a dataset.
    Collect {
        /// Policy file written by `mgail expert train`.
        #[arg(long)]
        checkpoint: PathBuf,
        /// Exactly this many transitions (the last episode is cut).
        #[arg(long, conflicts_with = "episodes")]
        transitions: Option<usize>,
        /// This many complete episodes.
        #[arg(long)]
        episodes: Option<usize>,
        /// Role recorded in the metadata.
        #[arg(long, default_value = "non-expert")]
        role: String,
        /// Seed of the resets and action noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Roll out in this environment instead of the checkpoint's (same
        /// observation and action sizes), e.g. a policy trained on
        /// `Walker2d-v5:forward_reward_weight=-1.0` in `Walker2d-v5`.
        #[arg(long)]
        env: Option<String>,
        /// Output file (.npz).
        #[arg(long)]
        out: PathBuf,
    },
    /// Cuts N expert demonstrations from a dataset of full trajectories.
    Subsample {
        /// Source dataset (.npz).
        #[arg(long)]
        input: PathBuf,
        /// Number of transitions N.
        #[arg(long)]
        n: usize,
        /// Seed of the sampling.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output file (.npz).
        #[arg(long)]
        out: PathBuf,
    },
    /// Imports a Minari dataset directory (HDF5) into a dataset file.
    ImportMinari {
        /// Minari dataset directory (holding data/main_data.hdf5).
        dir: PathBuf,
        /// Output file (.npz).
        #[arg(long)]
        out: PathBuf,
    },
    /// Exports a dataset file as a Minari dataset directory.
    ExportMinari {
        /// Dataset file (.npz).
        file: PathBuf,
        /// Output directory (must not exist).
        #[arg(long)]
        out: PathBuf,
        /// Minari dataset id, e.g. `hopper/mgail-expert-v0`.
        #[arg(long)]
        dataset_id: Option<String>,
    },
    /// Rewrites a dataset as one of an environment that observes a prefix
    /// of its environment's observation (Ant-v5 →
    /// `Ant-v5:include_cfrc_ext_in_observation=False`).
    Convert {
        /// Source dataset (.npz).
        file: PathBuf,
        /// Target environment id.
        #[arg(long)]
        env: String,
        /// Output file (.npz).
        #[arg(long)]
        out: PathBuf,
    },
    /// Shapes, return statistics and metadata of a dataset file.
    Info {
        /// Dataset file (.npz).
        file: PathBuf,
    },
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// Environment id.
    #[arg(long)]
    env: String,
    /// TOML file with a DataBuildConfig (missing fields: the paper's).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(cmd: DataCommand) -> Result<()> {
    match cmd {
        DataCommand::Build(args) => build_cmd(args),
        DataCommand::Recollect { from, out, train_expert } => {
            let path = from.join("config.toml");
            let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
            let config: DataBuildConfig = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            let bar = super::progress::Bar::stages(22);
            let summary = build::recollect(&config, &from, &out, train_expert, &mut |event| bar.build_event(&event))?;
            bar.finish();
            println!("{}: {} files rebuilt in {}", summary.env_id, summary.files().len(), out.display());
            Ok(())
        }
        DataCommand::Collect { checkpoint, transitions, episodes, role, seed, env, out } => {
            let budget = match (transitions, episodes) {
                (Some(n), None) => Budget::Transitions(n),
                (None, Some(e)) => Budget::Episodes(e),
                _ => bail!("give one of --transitions or --episodes"),
            };
            let d = build::collect_file_in(&checkpoint, env.as_deref(), budget, seed, &role, None, Default::default(), &out)?;
            println!("{}: {} transitions, {} episodes", out.display(), d.len(), d.episodes().len());
            Ok(())
        }
        DataCommand::Subsample { input, n, seed, out } => {
            let source = npz::load(&input)?;
            let d = build::subsample_file(&source, &input, n, &SubsampleConfig::default(), seed, &out)?;
            println!("{}: {} transitions in {} pieces", out.display(), d.len(), d.episodes().len());
            Ok(())
        }
        DataCommand::Convert { file, env, out } => {
            let d = npz::load(&file)?.with_env(&env).map_err(|e| e.in_file(&file))?;
            npz::save(&d, &out)?;
            println!("{}: {} transitions of {env}, observation width {}", out.display(), d.len(), d.obs_dim());
            Ok(())
        }
        DataCommand::Info { file } => info(&file),
        DataCommand::ImportMinari { dir, out } => {
            let d = minari::import(&dir)?;
            npz::save(&d, &out)?;
            println!("{}: {} transitions, {} episodes of {}", out.display(), d.len(), d.episodes().len(), d.meta.env_id);
            Ok(())
        }
        DataCommand::ExportMinari { file, out, dataset_id } => {
            let d = npz::load(&file)?;
            let id = dataset_id.unwrap_or_else(|| {
                let env = d.meta.env_id.split('-').next().unwrap_or("env").to_lowercase();
                format!("{env}/mgail-{}-v0", d.meta.role)
            });
            minari::export(&d, &out, &id)?;
            println!("{}: Minari dataset {id}, {} episodes", out.display(), d.episodes().len());
            Ok(())
        }
    }
}

fn info(file: &std::path::Path) -> Result<()> {
    let d = npz::load(file)?;
    let m = &d.meta;
    println!("{}", file.display());
    println!(
        "  env {} ({}, MuJoCo {}), role {}, seed {}, written by mgail {}",
        m.env_id, m.env_version, m.mujoco_version, m.role, m.seed, m.mgail_version
    );
    println!("  {} transitions × (obs {}, action {}), {} episodes", d.len(), d.obs_dim(), d.act_dim(), d.episodes().len());
    let returns = d.complete_episode_returns();
    if !returns.is_empty() {
        let mean = returns.iter().sum::<f64>() / returns.len() as f64;
        let sd = (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / returns.len() as f64).sqrt();
        println!("  complete episodes: {}, return {mean:.1} ± {sd:.1}", returns.len());
    }
    if let Some(s) = &m.source {
        println!("  source policy: {} (iteration {}, sha256 {})", s.checkpoint, s.iteration, &s.sha256[..16.min(s.sha256.len())]);
    }
    if let Some(r) = &m.policy_returns {
        println!(
            "  policy return: {:.1} ± {:.1} over {} episodes ({})",
            r.mean,
            r.std,
            r.episodes,
            if r.stochastic { "with exploration noise" } else { "mean action" }
        );
    }
    println!("  sampling: {}", m.sampling);
    Ok(())
}

fn build_cmd(args: BuildArgs) -> Result<()> {
    let mut config = super::train::overlay(DataBuildConfig::paper(&args.env), args.config.as_deref())?;
    config.env_id.clone_from(&args.env);
    let config =
        super::train::checked(config, args.config.as_deref(), |c| mgail::config::Validate::validate(c).map_err(|e| e.to_string()))?;
    let bar = super::progress::Bar::stages(22);
    let summary = build::build(&config, &args.out, &mut |event| bar.build_event(&event))?;
    bar.finish();
    println!("{}", std::fs::read_to_string(args.out.join("summary.md"))?);
    println!("expert seed {} chosen; files in {}", summary.expert_seed, args.out.display());
    Ok(())
}
