//! `mgail train`: the GAIL family and the offline baselines.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use mgail::il::offline::{self, OfflineConfig};
use mgail::il::run::{self, RunSummary};
use mgail::il::{AnyConfig, AnyMethod, GailConfig, MethodSetting};

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The method: the GAIL family (online, in the TRPO loop) or an offline
    /// baseline (gradient steps on the datasets alone).
    #[arg(long, value_enum)]
    method: AnyMethod,
    /// Environment id (offline methods only evaluate on it).
    #[arg(long)]
    env: String,
    /// Expert demonstrations D_E (.npz).
    #[arg(long)]
    expert: PathBuf,
    /// Non-expert sets D_N (.npz), one class each; GAIL only logs them, BC
    /// ignores them.
    #[arg(long = "non-expert")]
    non_expert: Vec<PathBuf>,
    /// GAIL family: λ of every non-expert set (default: the paper's for the
    /// method).
    #[arg(long = "lambda", allow_negative_numbers = true)]
    lambda: Option<f64>,
    /// GAIL family: ω of MM-GAIL (default 0.01).
    #[arg(long, allow_negative_numbers = true)]
    omega: Option<f64>,
    /// GAIL family: η of PU-GAIL, the expert share of the unlabelled data
    /// (default 0.25; above 0 with the paper's class weights, the default;
    /// `[method] pu_weighting = "balanced"` in `--config` for GAIL's).
    #[arg(long, allow_negative_numbers = true)]
    eta: Option<f64>,
    /// Seed (default: the config's, 0).
    #[arg(long)]
    seed: Option<u64>,
    /// Iterations: TRPO steps (default 1000), or, for an offline method,
    /// blocks of `--steps-per-iteration` gradient steps (default 100
    /// blocks).
    #[arg(long)]
    iterations: Option<u64>,
    /// GAIL family: agent transitions per iteration K (default 1000).
    #[arg(long)]
    samples_per_iteration: Option<usize>,
    /// Offline methods: gradient steps per iteration (default 1000).
    #[arg(long)]
    steps_per_iteration: Option<u64>,
    /// Evaluate every this many iterations (default 10; offline 5).
    #[arg(long)]
    eval_every: Option<u64>,
    /// Episodes of a dedicated evaluation of the last policy at the end
    /// (seeds of their own; 0: none, the config's default).
    #[arg(long)]
    final_eval_episodes: Option<usize>,
    /// GAIL family: the expert trajectories the demonstrations were cut
    /// from (a data build's expert-trajectories.npz): log the
    /// discriminator's expert-vs-agent accuracy and log-loss on held-out
    /// data at every evaluation (sets log_heldout).
    #[arg(long)]
    heldout_expert: Option<PathBuf>,
    /// GAIL family: step the environment on actions clipped to the action
    /// box (training and evaluation; the learner keeps the raw samples), as
    /// SB3 does.
    #[arg(long)]
    clip_actions: bool,
    /// TOML file with a GailConfig or, for an offline method, an
    /// OfflineConfig (missing fields: the method's paper settings).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run directory (rerunning the same command resumes).
    #[arg(long)]
    out: PathBuf,
}

/// The flags that apply to one kind of method only, with whether each was
/// given: naming one for the other kind is an error, not a silent no-op.
fn kind_flags(args: &TrainArgs) -> [(&'static str, bool, bool); 7] {
    // (flag, given, applies to the GAIL family (else: to offline methods))
    [
        ("--lambda", args.lambda.is_some(), true),
        ("--omega", args.omega.is_some(), true),
        ("--eta", args.eta.is_some(), true),
        ("--samples-per-iteration", args.samples_per_iteration.is_some(), true),
        ("--heldout-expert", args.heldout_expert.is_some(), true),
        ("--clip-actions", args.clip_actions, true),
        ("--steps-per-iteration", args.steps_per_iteration.is_some(), false),
    ]
}

/// The run's config: the method's paper settings, the `--config` file over
/// them, the flags over both; checked once.
fn resolve(args: &TrainArgs) -> Result<AnyConfig> {
    let file = args.config.as_deref();
    let mut config = match args.method {
        AnyMethod::Gail(m) => AnyConfig::Gail(super::train::overlay(GailConfig::paper(&args.env, m), file)?),
        AnyMethod::Offline(m) => AnyConfig::Offline(super::train::overlay(OfflineConfig::paper(&args.env, m), file)?),
    };
    let common = config.common();
    common.env_id.clone_from(&args.env);
    if let Some(seed) = args.seed {
        *common.seed = seed;
    }
    for (field, flag) in [(common.iterations, args.iterations), (common.eval_every, args.eval_every)] {
        if let Some(v) = flag {
            *field = v;
        }
    }
    if let Some(e) = args.final_eval_episodes {
        *common.final_eval_episodes = e;
    }
    let gail = matches!(args.method, AnyMethod::Gail(_));
    if let Some((flag, ..)) = kind_flags(args).into_iter().find(|&(_, given, for_gail)| given && for_gail != gail) {
        let kind = if gail { "the GAIL family" } else { "offline methods" };
        bail!("{flag} does not apply to {kind} (--method {})", args.method.name());
    }
    match &mut config {
        AnyConfig::Gail(c) => gail_flags(c, args)?,
        AnyConfig::Offline(c) => {
            c.method = match args.method {
                AnyMethod::Offline(m) => m,
                AnyMethod::Gail(_) => unreachable!("an offline config is made for an offline method"),
            };
            if let Some(n) = args.steps_per_iteration {
                c.steps_per_iteration = n;
            }
            if !args.method.uses_non_experts() && !args.non_expert.is_empty() {
                eprintln!("mgail: note: bc fits D_E only; the non-expert sets are recorded but not used");
            }
        }
    }
    super::train::checked(config, file, |c| c.validate_for(args.non_expert.len()))
}

/// The GAIL family's own flags; a setting the method does not read is an
/// error ([`mgail::il::Method::reads`]).
fn gail_flags(config: &mut GailConfig, args: &TrainArgs) -> Result<()> {
    if let AnyMethod::Gail(m) = args.method {
        config.method.method = m;
    }
    let m = config.method.method;
    for (flag, setting, given) in [
        ("--lambda", MethodSetting::Lambda, args.lambda.is_some()),
        ("--omega", MethodSetting::Omega, args.omega.is_some()),
        ("--eta", MethodSetting::Eta, args.eta.is_some()),
    ] {
        if let Some(refusal) = m.refuse_unread(setting, flag).filter(|_| given) {
            bail!("{refusal}");
        }
    }
    if let Some(l) = args.lambda {
        config.method.lambda = l;
        // The flag sets every set's λ, over per-set values from --config.
        config.method.lambdas = None;
    }
    if let Some(o) = args.omega {
        config.method.omega = o;
    }
    if let Some(e) = args.eta {
        config.method.eta = e;
    }
    if let Some(k) = args.samples_per_iteration {
        config.samples_per_iteration = k;
    }
    if args.heldout_expert.is_some() {
        config.log_heldout = true;
    }
    if args.clip_actions {
        config.clip_actions = true;
    }
    Ok(())
}

pub fn train(args: TrainArgs) -> Result<()> {
    let config = resolve(&args)?;
    let bar = super::progress::Bar::iterations(config.iterations());
    let mut last_eval = f64::NAN;
    let mut show = |iteration: u64, eval: Option<f64>, message: String| {
        bar.set_position(iteration);
        if let Some(e) = eval {
            last_eval = e;
        }
        bar.message(format!("eval {last_eval:.1} | {message}"));
    };
    let summary = match &config {
        AnyConfig::Gail(c) => {
            let files =
                run::RunFiles { heldout_expert: args.heldout_expert.as_deref(), ..run::RunFiles::new(&args.expert, &args.non_expert) };
            run::run(c, &files, &args.out, &mut |p| {
                show(p.iteration, p.eval_return, format!("reward {:.3} | disc loss {:.3}", p.step.mean_reward, p.step.disc_loss))
            })?
        }
        AnyConfig::Offline(c) => offline::run::run(c, &args.expert, &args.non_expert, &args.out, &mut |p| {
            show(p.iteration, p.eval_return, format!("policy loss {:.3} | nll {:.3}", p.step.policy_loss, p.step.nll))
        })?,
    };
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
