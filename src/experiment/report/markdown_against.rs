//! The Markdown sections on the comparisons with GAIL: per-cell figures,
//! verdicts, reference returns and the aggregates over tasks.

use std::fmt::Write as _;

use super::against::RandomSource;
use super::model::{AggregateRow, Metric, ReportModel};
use crate::eval::stats::verdict::RULE;

/// `[lo, hi]` with `digits` decimals, or `–`.
pub(super) fn interval(ci: Option<(f64, f64)>, digits: usize) -> String {
    ci.map(|(l, h)| format!("[{l:.digits$}, {h:.digits$}]")).unwrap_or_else(|| "–".into())
}

/// The cells of an aggregate row after the method's label (rows, runs,
/// IQM, GAIL's IQM, probability of improvement, each with its interval),
/// as both the Markdown and the LaTeX tables show them.
pub(super) fn aggregate_cells(r: &AggregateRow) -> [String; 5] {
    let a = &r.aggregate;
    [
        a.tasks.to_string(),
        a.runs.to_string(),
        format!("{:.3} {}", a.iqm, interval(a.iqm_ci, 3)),
        format!("{:.3} {}", a.reference_iqm, interval(a.reference_iqm_ci, 3)),
        format!("{:.2} {}", a.poi, interval(a.poi_ci, 2)),
    ]
}

/// `x` with `digits` decimals, or `–`.
pub(super) fn num(x: Option<f64>, digits: usize) -> String {
    x.map(|x| format!("{x:.digits$}")).unwrap_or_else(|| "–".into())
}

/// `s` inside a Markdown table cell (`|` escaped).
fn cell_text(s: &str) -> String {
    s.replace('|', "\\|")
}

/// What the added columns mean.
const LEGEND: &str = "Each method's cell against its row's GAIL runs. **Δ**: its mean less GAIL's, with a 95 % \
percentile-bootstrap interval (10 000 resamples, each side resampled within itself, seed 17). **Δ/span**: Δ in \
expert-normalised units (span = expert − random, see the reference returns below). **p**: the exact permutation test \
above; **q**: its Benjamini–Hochberg q over the table's tests (one family per metric). **IQM**: the interquartile \
mean over seeds, the middle 50 % with the two boundary seeds weighted by the fraction of them inside (5 seeds: \
(¾ x₍₂₎ + x₍₃₎ + ¾ x₍₄₎) / 2.5), with a 95 % bootstrap interval (seed 19). **P(>GAIL)**: the probability of \
improvement P(X > Y) + ½ P(X = Y) over pairs of runs (Mann–Whitney U / n₁n₂), with a 95 % stratified-bootstrap \
interval (seed 23). **TOST p**: Welch's two one-sided tests of |Δ| < δ, δ = 10 % of the span (equivalent at α = 0.05 \
when below 0.05). **MDE**: the smallest difference a two-sided t test of these seeds detects with 80 % power at \
α = 0.05, (t₀.₉₇₅,ν + t₀.₈,ν) s_p √(1/n₁ + 1/n₂), ν = n₁ + n₂ − 2 with the pooled SD s_p; the permutation test's \
power with 5 seeds against 5 is close to the t test's, but with 3 against 3 it cannot give p < 0.05 at all.";

/// Every added section, on the metrics with a comparison (an offline
/// method's is final return alone); with `figures`, the aggregates'
/// figures too.
pub fn render(md: &mut String, model: &ReportModel, figures: bool) {
    let metrics: Vec<Metric> = Metric::ALL.into_iter().filter(|&m| model.comparisons(m).next().is_some()).collect();
    if metrics.is_empty() {
        return;
    }
    let _ = writeln!(md, "## Against GAIL: differences, robust summaries, equivalence and power\n\n{LEGEND}\n");
    for &metric in &metrics {
        figures_table(md, model, metric);
    }
    let _ = writeln!(md, "## Verdicts against GAIL\n\n{RULE}\n");
    for &metric in &metrics {
        verdicts_table(md, model, metric);
    }
    // Without reference returns there is no normalised score to aggregate.
    if !model.references.is_empty() {
        references(md, model);
        for &metric in &metrics {
            aggregates_table(md, model, metric, figures);
        }
    }
}

fn figures_table(md: &mut String, model: &ReportModel, metric: Metric) {
    let _ = writeln!(md, "### {} against GAIL\n", metric.title());
    let _ = writeln!(
        md,
        "| task | D_N | N | K | method | seeds | Δ | 95 % CI of Δ | Δ/span | p | q | IQM [95 % CI] | GAIL IQM [95 % CI] | P(>GAIL) [95 % CI] | TOST p | MDE |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (row, cell, a) in model.comparisons(metric) {
        let c = &a.comparison;
        let k = &row.key;
        let s = cell.stats(metric).expect("a compared cell has runs");
        let gail = row.cells.iter().find(|c| c.col.is_gail()).and_then(|c| c.stats(metric));
        let _ = writeln!(
            md,
            "| {} | {} % | {} | {} | {} | {} vs {} | {:.1} | {} | {} | {} | {} | {:.1} {} | {} | {:.2} {} | {} | {} |",
            k.env_id,
            k.non_expert_pct,
            k.n,
            k.k,
            cell.col.label(),
            c.n,
            c.n_reference,
            c.diff,
            interval(c.diff_ci, 1),
            num(c.normalised_diff(), 3),
            num(c.p, 3),
            num(c.q, 3),
            s.iqm,
            interval(s.iqm_ci, 1),
            gail.map(|g| format!("{:.1} {}", g.iqm, interval(g.iqm_ci, 1))).unwrap_or_else(|| "–".into()),
            c.poi,
            interval(c.poi_ci, 2),
            num(c.tost.map(|t| t.p), 3),
            num(c.mde, 1),
        );
    }
    md.push('\n');
}

fn verdicts_table(md: &mut String, model: &ReportModel, metric: Metric) {
    let _ = writeln!(md, "### {}\n", metric.title());
    let _ = writeln!(md, "| task | D_N | N | K | method | \"better than GAIL\" | \"no different from GAIL\" |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (row, cell, a) in model.comparisons(metric) {
        let k = &row.key;
        let _ = writeln!(
            md,
            "| {} | {} % | {} | {} | {} | {} | {} |",
            k.env_id,
            k.non_expert_pct,
            k.n,
            k.k,
            cell.col.label(),
            cell_text(&a.better.to_string()),
            cell_text(&a.equivalent.to_string())
        );
    }
    md.push('\n');
}

fn references(md: &mut String, model: &ReportModel) {
    let _ = writeln!(
        md,
        "## Across tasks: expert-normalised scores\n\n\
         Normalised score = (x − random) / (expert − random): 0 is the untrained policy, 1 the expert. Both are deterministic \
         (mean-action) evaluations like the learning curves: the expert's is the data build's `expert_deterministic_return`; \
         the build stores the random policy's return only under exploration noise (`random.mean`), so the random one is \
         the mean of the runs' own evaluations at iteration 0 (the untrained policy) where there are any.\n"
    );
    let _ = writeln!(md, "| task | random | expert | random from |\n|---|---|---|---|");
    for (env, r) in &model.references {
        let from = match r.random_source {
            RandomSource::InitialEvaluations(n) => format!("iteration-0 evaluations of {n} runs"),
            RandomSource::StochasticRandomPolicy => "the data build's random.mean (with exploration noise)".into(),
        };
        let _ = writeln!(md, "| {env} | {:.1} | {:.1} | {from} |", r.random, r.expert);
    }
    let _ = writeln!(
        md,
        "\nPer method, over the rows with its runs and GAIL's (rows are the tasks of Agarwal et al. 2021; GAIL's runs \
         count in every row they fill): the IQM of its runs' normalised scores pooled over the rows, GAIL's on the same \
         rows, and the probability of improvement averaged over the rows, with 95 % stratified-bootstrap intervals (runs \
         resampled within each row and method; 10 000 resamples, seeds 29, 30, 31).\n"
    );
}

fn aggregates_table(md: &mut String, model: &ReportModel, metric: Metric, figures: bool) {
    let rows = model.aggregates(metric);
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(md, "### {}\n", metric.title());
    let _ = writeln!(md, "| method | rows | runs | IQM [95 % CI] | GAIL IQM [95 % CI] | P(>GAIL) [95 % CI] |\n|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(md, "| {} | {} |", r.col.label(), aggregate_cells(r).join(" | "));
    }
    md.push('\n');
    if figures {
        let name = metric.aggregate_figure_name();
        let _ =
            writeln!(md, "![{}: IQM of expert-normalised scores with 95 % CI, GAIL's on the same rows in grey]({name})\n", metric.title());
    }
}
