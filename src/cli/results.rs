//! `mgail summarize` and `mgail plot`: the results of finished (or
//! running) run directories, of any trainer, with the report's statistics.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use mgail::eval::mean_se;
use mgail::eval::stats::compare::{CompareConfig, compare};
use mgail::eval::stats::permutation_p;
use mgail::eval::stats::robust::{iqm, iqm_ci};
use mgail::eval::stats::verdict::{Claim, verdict};
use mgail::run::RunResults;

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

pub fn summarize(args: SummarizeArgs) -> Result<()> {
    let Group { totals, finals, rule, task } = summarize_group(&args.runs, true, "these runs")?;
    let (tm, tse) = mean_se(&totals);
    let (fm, fse) = mean_se(&finals);
    println!("{} runs: total return {tm:.1} ± {tse:.1} (SE), final return {fm:.1} ± {fse:.1} (SE; {rule})", args.runs.len());
    if !args.against.is_empty() {
        let Group { totals: other_t, finals: other_f, rule: other_rule, task: other_task } =
            summarize_group(&args.against, false, "the --against runs")?;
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

/// A group of runs read back, with their total and final returns.
struct Group {
    totals: Vec<f64>,
    finals: Vec<f64>,
    /// The final-return rule(s) used.
    rule: String,
    /// The task(s) and budget(s).
    task: String,
}

/// Reads a group of runs (printed per run if `print`); a warning names the
/// `group` if its runs differ in more than the seed.
fn summarize_group(runs: &[PathBuf], print: bool, group: &str) -> Result<Group> {
    let (mut totals, mut finals) = (Vec::new(), Vec::new());
    let (mut rules, mut kinds, mut tasks) = (BTreeSet::new(), BTreeSet::new(), BTreeSet::new());
    for dir in runs {
        let run = RunResults::load(dir)?;
        let (t, f) = (run.total_return(), run.final_return());
        if print {
            let status = if run.done < run.planned { format!("  (incomplete: {} of {})", run.done, run.planned) } else { String::new() };
            println!("{:<40} iterations {:>6}  total {t:>9.1}  final {:>9.1}{status}", dir.display(), run.done, f.value);
        }
        rules.insert(f.rule.to_string());
        kinds.insert(run.kind());
        tasks.insert(run.task());
        totals.push(t);
        finals.push(f.value);
    }
    if kinds.len() > 1 {
        eprintln!("mgail: warning: {group} differ in more than the seed: {}", kinds.into_iter().collect::<Vec<_>>().join("; "));
    }
    let join = |s: BTreeSet<String>| s.into_iter().collect::<Vec<_>>().join(", ");
    Ok(Group { totals, finals, rule: join(rules), task: join(tasks) })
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
    let mut units = BTreeSet::new();
    for spec in &args.groups {
        let (label, runs) = group_runs(spec)?;
        // Evaluation returns of the group's runs at each point of the x axis.
        let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for dir in &runs {
            let run = RunResults::load(dir)?;
            units.insert(run.axis.label());
            for (x, r) in run.curve_in_units() {
                at.entry(x).or_default().push(r);
            }
        }
        let values: Vec<(f64, Vec<f64>)> = at.into_iter().map(|(x, v)| (x as f64, v)).collect();
        println!("{label}: {} runs", runs.len());
        series.push(mgail::plot::Series::mean_se(format!("{label} ({})", runs.len()), &values));
    }
    if units.len() > 1 {
        bail!(
            "the groups are on different axes ({}): plot online and offline runs apart",
            units.into_iter().collect::<Vec<_>>().join(" and ")
        );
    }
    let x_label = units.into_iter().next().unwrap_or("agent samples");
    mgail::plot::line_chart(&args.out, &args.title, x_label, "evaluation return", &series, &[], &[])?;
    println!("{} (and .png)", args.out.display());
    Ok(())
}
