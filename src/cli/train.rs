//! `mgail expert train`, `mgail policy eval`, `mgail bench train`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use mgail::env::bench;
use mgail::eval::median;
use mgail::rl::checkpoint::PolicyFile;
use mgail::rl::evaluate;
use mgail::rl::expert::{self, ExpertConfig, ExpertTrainer};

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
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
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
    },
}

#[derive(Debug, Args)]
pub struct BenchTrainArgs {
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
pub(crate) fn checked<T>(config: T, file: Option<&std::path::Path>, check: impl FnOnce(&T) -> Result<(), String>) -> Result<T> {
    check(&config).map_err(|e| match file {
        Some(p) => anyhow::anyhow!("{} (with the command-line flags over it): {e}", p.display()),
        None => anyhow::anyhow!("the command-line flags: {e}"),
    })?;
    Ok(config)
}

/// The paper's config for `env`, overlaid with the TOML file at `path`.
fn load_config(env: &str, path: Option<&std::path::Path>) -> Result<ExpertConfig> {
    overlay(ExpertConfig::paper(env), path)
}

fn resolve(args: &TrainArgs) -> Result<ExpertConfig> {
    let mut config = load_config(&args.env, args.config.as_deref())?;
    config.env_id.clone_from(&args.env);
    config.seed = args.seed;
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
    let PolicyCommand::Eval { checkpoint, episodes, stochastic, seed } = cmd;
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let file = PolicyFile::load(&checkpoint)?;
    let stats = evaluate(&file.policy, &file.env_id, episodes, stochastic, seed, 2)?;
    println!(
        "{} iteration {}: {} return {:.1} ± {:.1} over {episodes} episodes (mean length {:.0})",
        file.env_id,
        file.iteration,
        if stochastic { "stochastic" } else { "deterministic" },
        stats.mean(),
        stats.std(),
        stats.lengths.iter().sum::<usize>() as f64 / episodes as f64
    );
    Ok(())
}

pub fn bench_train(args: BenchTrainArgs) -> Result<()> {
    // Rounds, each timing the physics and both worker counts in turn; the
    // best of each kind counts, so that a noisy neighbour or frequency drift
    // during one measurement biases no ratio. The median over rounds of the
    // ratios within a round is printed as well: the two agree on a quiet
    // machine.
    let rounds = args.rounds as usize;
    let k = args.samples_per_iteration;
    let mut trainers = Vec::new();
    for workers in [1, 2] {
        let base = load_config(&args.env, args.config.as_deref())?;
        let config = ExpertConfig { env_id: args.env.clone(), samples_per_iteration: k, workers, ..base };
        let mut trainer = ExpertTrainer::new(config)?;
        trainer.iterate()?; // warm-up
        trainers.push(trainer);
    }
    let mut best_raw: f64 = 0.0;
    let mut best: Vec<(f64, f64, f64)> = vec![(0.0, 0.0, 0.0); trainers.len()];
    // Per round: raw rate, then each worker count's rate.
    let mut per_round: Vec<Vec<f64>> = Vec::new();
    for _ in 0..rounds {
        let raw = bench::bench(&args.env, 5_000, 0)?.env_steps_per_sec;
        best_raw = best_raw.max(raw);
        let mut round = vec![raw];
        for (trainer, b) in trainers.iter_mut().zip(&mut best) {
            let start = Instant::now();
            let (mut collect, mut update) = (0.0, 0.0);
            for _ in 0..args.iterations {
                let s = trainer.iterate()?;
                collect += s.seconds.0;
                update += s.seconds.1;
            }
            let rate = (args.iterations as usize * k) as f64 / start.elapsed().as_secs_f64();
            round.push(rate);
            if rate > b.0 {
                let n = args.iterations as f64;
                *b = (rate, collect / n * 1e3, update / n * 1e3);
            }
        }
        per_round.push(round);
    }
    println!("{}: K = {k}, best of {rounds} rounds of {} iterations (evaluation excluded)", args.env, args.iterations);
    println!("{:<28} {:>12} {:>16}", "", "samples/s", "vs raw physics");
    println!("{:<28} {:>12.0} {:>16}", "environment steps, 1 core", best_raw, "1.00");
    for (i, (rate, collect, update)) in best.iter().enumerate() {
        let vs_one = if i > 0 { format!(", {:.2}× one worker", rate / best[0].0) } else { String::new() };
        println!(
            "{:<28} {:>12.0} {:>16.2}   (per iteration: collect {collect:.1} ms, update {update:.1} ms{vs_one})",
            format!("training, {} worker(s)", i + 1),
            rate,
            rate / best_raw
        );
    }
    // The physics of two workers alone, in parallel and one after the
    // other (same workers, same policy): how far the machine's two cores
    // scale before any learning is added.
    let policy = load_config(&args.env, args.config.as_deref())?.policy;
    let (parallel, serial) = parallel_collection(&args.env, &policy, k, rounds)?;
    println!(
        "collection alone, 2 × {} steps: {parallel:.1} ms in parallel, {serial:.1} ms one after the other ({:.2}×, best of {})",
        k / 2,
        serial / parallel,
        rounds * 5
    );
    if rounds > 1 {
        let one_vs_raw = median(per_round.iter().map(|r| r[1] / r[0]).collect());
        let two_vs_one = median(per_round.iter().map(|r| r[2] / r[1]).collect());
        let rows: Vec<String> = per_round.iter().map(|r| format!("{:.2}/{:.2}", r[1] / r[0], r[2] / r[1])).collect();
        println!("median over rounds: 1 worker {one_vs_raw:.2} of raw, 2 workers {two_vs_one:.2}× one (per round: {})", rows.join(" "));
    }
    Ok(())
}

/// Best times (ms) of two workers collecting `k / 2` steps each with a
/// fresh policy of the run's shape, in parallel and one after the other,
/// over `5 × rounds` interleaved tries.
fn parallel_collection(env: &str, config: &mgail::rl::learner::PolicyConfig, k: usize, rounds: usize) -> Result<(f64, f64)> {
    use mgail::rl::rollout::{Worker, collect};
    let mut workers = vec![Worker::new(env, 0, 0)?, Worker::new(env, 0, 1)?];
    let spec = workers[0].spec().clone();
    let policy = mgail::rl::gaussian::GaussianPolicy::new(
        spec.obs_dim,
        &config.hidden,
        spec.action_dim(),
        config.init_log_std,
        &mut mgail::rng::from_seed(0),
    );
    let (mut parallel, mut serial) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 * rounds {
        let t = Instant::now();
        collect(&mut workers, &policy, k)?;
        parallel = parallel.min(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        collect(&mut workers[..1], &policy, k / 2)?;
        collect(&mut workers[1..], &policy, k - k / 2)?;
        serial = serial.min(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok((parallel, serial))
}

#[derive(Debug, Args)]
pub struct BenchGailArgs {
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

/// The imitation loop's own cost (discriminator steps, reward relabelling,
/// posteriors) on top of the TRPO learner: M-GAIL with one non-expert set
/// against the expert trainer, same K and workers, interleaved rounds.
pub fn bench_gail(args: BenchGailArgs) -> Result<()> {
    use mgail::data::collect::{Budget, collect};
    use mgail::data::{Dataset, DatasetMeta};
    use mgail::il::{GailConfig, GailTrainer, Method};
    use mgail::rl::GaussianPolicy;
    let rounds = args.rounds as usize;
    let k = args.samples_per_iteration;
    let expert_cfg = ExpertConfig { env_id: args.env.clone(), samples_per_iteration: k, ..ExpertConfig::paper(&args.env) };
    let mut expert = ExpertTrainer::new(expert_cfg)?;
    // Demonstrations from an untrained policy: their content does not
    // matter for timing, only their shapes.
    let spec = mgail::env::make(&args.env)?.spec().clone();
    let policy = GaussianPolicy::new(spec.obs_dim, &[100, 100], spec.action_dim(), 0.0, &mut mgail::rng::from_seed(0));
    let meta = |role: &str| DatasetMeta::new(&args.env, role, 0, serde_json::json!({ "kind": "bench" }));
    let e = Dataset::new(meta("expert"), collect(&policy, &args.env, Budget::Transitions(1000), true, 1)?)?;
    let n = Dataset::new(meta("non-expert"), collect(&policy, &args.env, Budget::Transitions(10_000), true, 2)?)?;
    let mut gail_cfg = GailConfig::paper(&args.env, Method::MGail);
    gail_cfg.samples_per_iteration = k;
    let mut gail = GailTrainer::new(gail_cfg, &e, std::slice::from_ref(&n))?;
    expert.iterate()?;
    gail.iterate()?;
    let (mut best_rl, mut best_il): (f64, f64) = (0.0, 0.0);
    let mut overheads = Vec::new();
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..args.iterations {
            expert.iterate()?;
        }
        let rl = (args.iterations as usize * k) as f64 / t.elapsed().as_secs_f64();
        let t = Instant::now();
        for _ in 0..args.iterations {
            gail.iterate()?;
        }
        let il = (args.iterations as usize * k) as f64 / t.elapsed().as_secs_f64();
        (best_rl, best_il) = (best_rl.max(rl), best_il.max(il));
        overheads.push((rl / il - 1.0) * 100.0);
    }
    println!("{}: K = {k}, best of {rounds} rounds of {} iterations, 2 workers", args.env, args.iterations);
    println!("{:<36} {:>10.0} samples/s", "TRPO on the environment reward", best_rl);
    println!("{:<36} {:>10.0} samples/s", "M-GAIL (1 non-expert set, 10 steps)", best_il);
    println!("imitation overhead: {:.1} % (best against best)", (best_rl / best_il - 1.0) * 100.0);
    if rounds > 1 {
        let rows: Vec<String> = overheads.iter().map(|o| format!("{o:.1}")).collect();
        println!("median over rounds: {:.1} % (per round: {})", median(overheads), rows.join(" "));
    }
    Ok(())
}
