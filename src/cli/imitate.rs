//! `mgail train` (the GAIL family and the offline baselines), `mgail
//! summarize` and `mgail plot`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use mgail::eval::stats::compare::{CompareConfig, compare};
use mgail::eval::stats::permutation_p;
use mgail::eval::stats::robust::{iqm, iqm_ci};
use mgail::eval::stats::verdict::{Claim, verdict};
use mgail::eval::{final_return, mean_se, total_return};
use mgail::il::offline::{self, OfflineConfig};
use mgail::il::run::{self, RunSummary};
use mgail::il::{AnyConfig, AnyMethod, GailConfig, Method};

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
    #[arg(long = "lambda")]
    lambda: Option<f64>,
    /// GAIL family: ω of MM-GAIL (default 0.01).
    #[arg(long)]
    omega: Option<f64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Iterations: TRPO steps (default 1000), or offline blocks of
    /// `--steps-per-iteration` gradient steps (default 100).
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
fn kind_flags(args: &TrainArgs) -> [(&'static str, bool, bool); 6] {
    // (flag, given, applies to the GAIL family (else: to offline methods))
    [
        ("--lambda", args.lambda.is_some(), true),
        ("--omega", args.omega.is_some(), true),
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
    *common.seed = args.seed;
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
        AnyConfig::Gail(c) => gail_flags(c, args),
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

/// The GAIL family's own flags.
fn gail_flags(config: &mut GailConfig, args: &TrainArgs) {
    if let AnyMethod::Gail(m) = args.method {
        config.method.method = m;
    }
    if let Some(l) = args.lambda {
        if config.method.method == Method::Gail {
            eprintln!("mgail: warning: --lambda has no effect on GAIL");
        }
        config.method.lambda = l;
        // The flag sets every set's λ, over per-set values from --config.
        config.method.lambdas = None;
    }
    if let Some(o) = args.omega {
        config.method.omega = o;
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

#[derive(Debug, Args)]
pub struct SummarizeArgs {
    /// Run directories (each with progress.csv and config.toml).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Runs to compare with (e.g. another method's seeds): their mean ± SE
    /// and the permutation test of equal means (the report's: exact, or
    /// 20 000 random relabellings when there are more), on total and final
    /// return.
    #[arg(long, num_args = 1.., value_name = "RUN")]
    against: Vec<PathBuf>,
    /// The task's random-policy return (deterministic evaluation, e.g. the
    /// runs' iteration-0 evaluation), for the equivalence test: its margin is
    /// ±10 % of expert − random. Needs --expert-return.
    #[arg(long, requires = "expert_return", allow_hyphen_values = true)]
    random_return: Option<f64>,
    /// The task's expert return (the data build's
    /// `expert_deterministic_return`). Needs --random-return.
    #[arg(long, requires = "random_return", allow_hyphen_values = true)]
    expert_return: Option<f64>,
}

/// (iteration, evaluation return) points of a run.
type Curve = Vec<(u64, f64)>;

/// The learning curve, the iterations done and the run's config.
fn read_run(dir: &std::path::Path) -> Result<(Curve, u64, AnyConfig)> {
    let path = dir.join("progress.csv");
    let curve = run::read_curve(&path).with_context(|| format!("reading {}", path.display()))?;
    let text = std::fs::read_to_string(&path)?;
    let done = mgail::io::last_iteration(&text).unwrap_or(0);
    let config_path = dir.join("config.toml");
    let text = std::fs::read_to_string(&config_path).with_context(|| format!("reading {}", config_path.display()))?;
    let config = AnyConfig::from_run_toml(&text).with_context(|| format!("{}", config_path.display()))?;
    if curve.is_empty() {
        bail!("{}: no evaluation yet", path.display());
    }
    Ok((curve, done, config))
}

pub fn summarize(args: SummarizeArgs) -> Result<()> {
    let (totals, finals, rule, task) = summarize_group(&args.runs, true, "these runs")?;
    let (tm, tse) = mean_se(&totals);
    let (fm, fse) = mean_se(&finals);
    println!("{} runs: total return {tm:.1} ± {tse:.1} (SE), final return {fm:.1} ± {fse:.1} (SE; {rule})", args.runs.len());
    if !args.against.is_empty() {
        let (other_t, other_f, other_rule, other_task) = summarize_group(&args.against, false, "the --against runs")?;
        if other_task != task {
            eprintln!("mgail: warning: the two groups are of different tasks or budgets: {task} against {other_task}");
        }
        let p = |a: &[f64], b: &[f64], seed| permutation_p(a, b, seed).map_or("–".to_owned(), |p| format!("{p:.3}"));
        let ((om, ose), (ofm, ofse)) = (mean_se(&other_t), mean_se(&other_f));
        println!(
            "against {} runs: total return {om:.1} ± {ose:.1}, final return {ofm:.1} ± {ofse:.1} ({other_rule}); p = {} (total), \
             {} (final), two-sided permutation test of equal means (exact; 20 000 random relabellings when there are more)",
            args.against.len(),
            p(&totals, &other_t, 11),
            p(&finals, &other_f, 11)
        );
        let span = args.expert_return.zip(args.random_return).map(|(e, r)| e - r);
        for (name, a, b) in [("total", &totals, &other_t), ("final", &finals, &other_f)] {
            print_comparison(name, a, b, span);
        }
    }
    Ok(())
}

/// The report's figures against the other group, on one metric (one test
/// per metric, so q = p): difference of means with its bootstrap interval,
/// IQMs, probability of improvement, MDE, TOST when the span is known, and
/// the verdicts on both claims.
fn print_comparison(metric: &str, a: &[f64], b: &[f64], span: Option<f64>) {
    let config = CompareConfig::default();
    let Some(c) = compare(a, b, span, &config) else { return };
    let ci = |x: Option<(f64, f64)>, d: usize| x.map_or("–".to_owned(), |(l, h)| format!("[{l:.d$}, {h:.d$}]"));
    let num = |x: Option<f64>, d: usize| x.map_or("–".to_owned(), |x| format!("{x:.d$}"));
    println!(
        "{metric}: Δ = {:.1} {} (95 % bootstrap, {} resamples); IQM {:.1} {} against {:.1} {}; P(these > against) = {:.2} {}; \
         MDE (80 % power, α = 0.05) = {}; TOST p (±10 % of expert − random) = {}",
        c.diff,
        ci(c.diff_ci, 1),
        config.draws,
        iqm(a),
        ci(iqm_ci(a, config.draws, 19), 1),
        iqm(b),
        ci(iqm_ci(b, config.draws, 19), 1),
        c.poi,
        ci(c.poi_ci, 2),
        num(c.mde, 1),
        num(c.tost.map(|t| t.p), 3),
    );
    println!(
        "{metric}: \"better than the --against runs\": {}; \"no different\": {}",
        verdict(&c, Claim::Greater),
        verdict(&c, Claim::Equivalent)
    );
}

/// Total and final returns of a group of runs (printed per run if `print`),
/// the final-return rule(s) used and the task and budget (env, K,
/// iterations); a warning names the `group` if its runs differ in more than
/// the seed.
fn summarize_group(runs: &[PathBuf], print: bool, group: &str) -> Result<(Vec<f64>, Vec<f64>, String, String)> {
    let (mut totals, mut finals) = (Vec::new(), Vec::new());
    let mut rules = std::collections::BTreeSet::new();
    let (mut kinds, mut tasks) = (std::collections::BTreeSet::new(), std::collections::BTreeSet::new());
    for dir in runs {
        let (curve, done, config) = read_run(dir)?;
        let t = total_return(&curve).context("empty curve")?;
        // The final window follows the run's planned length, not how far it got.
        let f = final_return(&curve, config.iterations()).context("empty curve")?;
        let status = if done < config.iterations() { format!("  (incomplete: {done} of {})", config.iterations()) } else { String::new() };
        if print {
            println!("{:<40} iterations {done:>6}  total {t:>9.1}  final {:>9.1}{status}", dir.display(), f.value);
        }
        rules.insert(f.rule.to_string());
        let (per_iteration, unit) = config.x_per_iteration();
        let budget = format!("{} {per_iteration} {unit} per iteration, iterations={}", config.env_id(), config.iterations());
        let lambda = config.gail().map_or(String::new(), |c| format!(" λ={}", c.method.lambda));
        kinds.insert(format!("{}{lambda} {budget}", config.method().name()));
        tasks.insert(budget);
        totals.push(t);
        finals.push(f.value);
    }
    if kinds.len() > 1 {
        eprintln!("mgail: warning: {group} differ in more than the seed: {}", kinds.into_iter().collect::<Vec<_>>().join("; "));
    }
    let join = |s: std::collections::BTreeSet<String>| s.into_iter().collect::<Vec<_>>().join(", ");
    Ok((totals, finals, join(rules), join(tasks)))
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Groups of runs, each `LABEL=GLOB` (quote it; the glob names run
    /// directories, e.g. `'M-GAIL=runs/m-gail-s*'`): one curve per group,
    /// the mean evaluation return over its runs with a ±SE band.
    #[arg(required = true, value_name = "LABEL=GLOB")]
    groups: Vec<String>,
    /// Figure title.
    #[arg(long, default_value = "")]
    title: String,
    /// Output SVG (a PNG is written beside it).
    #[arg(long)]
    out: PathBuf,
}

/// The runs of a `LABEL=GLOB` group, in path order. The label and the glob
/// may both hold `=`: the split is at the first `=` after which the rest
/// matches a run directory.
fn group_runs(spec: &str) -> Result<(String, Vec<PathBuf>)> {
    let splits: Vec<usize> = spec.match_indices('=').map(|(i, _)| i).collect();
    if splits.is_empty() {
        bail!("`{spec}`: expected LABEL=GLOB");
    }
    for i in splits {
        let (label, pattern) = (&spec[..i], &spec[i + 1..]);
        let Ok(paths) = glob::glob(pattern) else { continue };
        let runs: Vec<PathBuf> = paths.filter_map(Result::ok).filter(|p| p.join("progress.csv").exists()).collect();
        if !runs.is_empty() {
            return Ok((label.to_owned(), runs));
        }
    }
    bail!("`{spec}`: no LABEL=GLOB split of it has a glob that matches a run directory (one with a progress.csv)")
}

pub fn plot(args: PlotArgs) -> Result<()> {
    let mut series = Vec::new();
    let mut x_unit = None;
    for spec in &args.groups {
        let (label, runs) = group_runs(spec)?;
        // Evaluation returns of the group's runs at each number of samples.
        let mut at: std::collections::BTreeMap<u64, Vec<f64>> = std::collections::BTreeMap::new();
        for dir in &runs {
            let (curve, _, config) = read_run(dir)?;
            let (per_iteration, unit) = config.x_per_iteration();
            if *x_unit.get_or_insert(unit) != unit {
                bail!(
                    "{}: a run over {unit}, in a figure over {}; plot the online and the offline methods apart",
                    dir.display(),
                    x_unit.unwrap_or(unit)
                );
            }
            for (it, r) in curve {
                at.entry(it * per_iteration).or_default().push(r);
            }
        }
        let values: Vec<(f64, Vec<f64>)> = at.into_iter().map(|(x, v)| (x as f64, v)).collect();
        println!("{label}: {} runs", runs.len());
        series.push(mgail::plot::Series::mean_se(format!("{label} ({})", runs.len()), &values));
    }
    mgail::plot::line_chart(&args.out, &args.title, x_unit.unwrap_or("agent samples"), "evaluation return", &series, &[])
        .map_err(anyhow::Error::msg)?;
    println!("{} (and .png)", args.out.display());
    Ok(())
}
