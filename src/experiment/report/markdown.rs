//! The Markdown report (`report.md`) of a [`ReportModel`].

use std::fmt::Write as _;

use super::model::{ColKey, Metric, ReportModel, Row};
use crate::eval::mean_se;

fn or_dash(x: Option<String>) -> String {
    x.unwrap_or_else(|| "–".into())
}

/// The whole report; `figures` says whether the rows' figures were drawn
/// (their image links are included then).
pub fn render(model: &ReportModel, figures: bool) -> String {
    let mut md = header(model);
    for metric in Metric::ALL {
        means_table(&mut md, model, metric);
    }
    let mut leads = Vec::new();
    for metric in Metric::ALL {
        intervals_table(&mut md, model, metric);
    }
    for row in &model.rows {
        if let Some((col, m)) = row.leader(Metric::Total) {
            let k = &row.key;
            leads.push(format!(
                "- {} (D_N {} %, N = {}, K = {}): {} leads with a total return of {m:.1}.",
                k.env_id,
                k.non_expert_pct,
                k.n,
                k.k,
                col.label()
            ));
        }
    }
    let _ = writeln!(md, "## Who leads where\n\n{}\n", leads.join("\n"));
    super::extras::render(&mut md, model);
    super::markdown_against::render(&mut md, model, figures);
    let _ = writeln!(md, "## Learning curves (mean ± SE over seeds)\n");
    // Builds record the D_N policies' mean-action returns since 2026-12-25;
    // a report of older builds keeps its text.
    let mean_action = model.references.values().any(|r| !r.non_experts_mean_action.is_empty());
    if figures && !model.references.is_empty() {
        let _ = write!(
            md,
            "Dashed, where the data build's summary.json gives them (the reference returns below): the task's expert return \
             with its mean action (the evaluations' own protocol) and the return of the policy that collected the row's D_N, \
             with its exploration noise (as the build measured it when it chose that policy)"
        );
        let _ = writeln!(
            md,
            "{}.\n",
            if mean_action {
                " and, where the build recorded it, with its mean action (what cloning D_N can reach on the evaluations' scale)"
            } else {
                ""
            }
        );
    }
    if figures {
        for row in model.rows.iter().filter(|r| r.has_curves()) {
            let _ = writeln!(md, "![{}]({})\n", row.figure_title(), row.figure_name());
        }
        for row in model.rows.iter().filter(|r| r.has_offline_curves()) {
            let _ = writeln!(md, "![{} (over gradient steps)]({})\n", row.offline_figure_title(), row.offline_figure_name());
        }
    }
    if figures && model.rows.iter().any(|r| r.has_final_figure()) {
        let _ = writeln!(md, "## Final return per row (mean with 95 % bootstrap CI; GAIL's in grey under each method)\n");
        if !model.references.is_empty() {
            let _ = writeln!(
                md,
                "Dashed: the expert's return with its mean action and the D_N policy's with its noise{}, as in the curves; a \
                 level beyond the methods' range is named at that edge.\n",
                if mean_action { " and with its mean action" } else { "" }
            );
        }
        for row in model.rows.iter().filter(|r| r.has_final_figure()) {
            let _ = writeln!(md, "![{}: final return]({})\n", row.figure_title(), row.final_figure_name());
        }
    }
    compute(&mut md, model);
    if !model.missing.is_empty() {
        let _ = writeln!(
            md,
            "## Missing cells ({})\n\n{}\n",
            model.missing.len(),
            model.missing.iter().map(|m| format!("- {m}")).collect::<Vec<_>>().join("\n")
        );
    }
    if !model.damaged.is_empty() {
        let _ = writeln!(
            md,
            "## Damaged cells ({}, left out of the tables)\n\n{}\n",
            model.damaged.len(),
            model.damaged.iter().map(|(id, why)| format!("- {id}: {why}")).collect::<Vec<_>>().join("\n")
        );
    }
    md
}

fn header(model: &ReportModel) -> String {
    let mut md = format!("# Report: {}\n\n{} of {} cells done", model.grid_name, model.done, model.planned);
    if model.with_usage > 0 {
        let _ = write!(md, "; compute: at least {:.1} CPU-hours over the {} that recorded it", model.cpu_secs / 3600.0, model.with_usage);
    }
    md.push_str(".\n\n");
    super::extras::render_definitions(&mut md, &model.non_expert_definitions);
    if model.shared_gail {
        md.push_str(
            "GAIL does not learn from the non-expert set: its runs, made with the first set, are the GAIL column of every set's row \
             (the same runs, so the rows' tests against GAIL share them).\n\n",
        );
    }
    md
}

/// The "mean (SE)" text of a row's column, or `None` when it has no run.
pub(super) fn mean_se_text(row: &Row, col: &super::model::ColKey, metric: Metric) -> Option<(String, bool)> {
    let s = row.cell(col)?.stats(metric)?;
    // One seed has no spread to show.
    let text = if s.n < 2 { format!("{:.1} (–)", s.mean) } else { format!("{:.1} ({:.1})", s.mean, s.se) };
    Some((text, s.mean >= row.bold_threshold(metric)))
}

fn means_table(md: &mut String, model: &ReportModel, metric: Metric) {
    let cols = model.cols_of(metric);
    if cols.is_empty() {
        return;
    }
    let _ = writeln!(md, "## {} (mean (SE) over seeds; bold: best two of the row)\n", metric.title());
    let _ = writeln!(md, "| task | D_N | N | K | {} |", cols.iter().map(|c| c.label()).collect::<Vec<_>>().join(" | "));
    let _ = writeln!(md, "|---|---|---|---|{}", "---|".repeat(cols.len()));
    for row in &model.rows {
        let cells: Vec<String> = cols
            .iter()
            .map(|c| match mean_se_text(row, c, metric) {
                Some((text, true)) => format!("**{text}**"),
                Some((text, false)) => text,
                None => "–".into(),
            })
            .collect();
        let k = &row.key;
        let _ = writeln!(md, "| {} | {} % | {} | {} | {} |", k.env_id, k.non_expert_pct, k.n, k.k, cells.join(" | "));
    }
    md.push('\n');
}

fn intervals_table(md: &mut String, model: &ReportModel, metric: Metric) {
    let _ = writeln!(md, "## {}: 95 % bootstrap interval of the mean, and p against GAIL\n", metric.title());
    let _ = writeln!(
        md,
        "Exact two-sided permutation test of equal means over seeds (a random 20 000 relabellings when there are more); p ≥ 0.05 reads \"not clearly different from GAIL\". The second test is against M-GAIL (at the paper's λ = 0.5 when the row has it, else its smallest λ).\n"
    );
    let _ = writeln!(md, "| task | D_N | N | K | method | seeds | mean | 95 % CI | p vs GAIL | p vs M-GAIL | wall s/run | CPU h/run |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &model.rows {
        for cell in &row.cells {
            let Some(s) = cell.stats(metric) else { continue };
            let ci = or_dash(s.ci.map(|(l, h)| format!("[{l:.1}, {h:.1}]")));
            let p = or_dash(s.p_gail.map(|p| format!("{p:.3}")));
            let p_m = or_dash(s.p_mgail.map(|p| format!("{p:.3}")));
            let e = &cell.runs;
            let wall = if e.wall_secs.is_empty() { "–".into() } else { format!("{:.0}", mean_se(&e.wall_secs).0) };
            let cpu = if e.cpu_secs.is_empty() { "–".into() } else { format!("{:.3}", mean_se(&e.cpu_secs).0 / 3600.0) };
            let k = &row.key;
            let _ = writeln!(
                md,
                "| {} | {} % | {} | {} | {} | {} | {:.1} | {ci} | {p} | {p_m} | {wall} | {cpu} |",
                k.env_id,
                k.non_expert_pct,
                k.n,
                k.k,
                cell.col.label(),
                s.n,
                s.mean
            );
        }
    }
    md.push('\n');
}

/// Each method's CPU seconds per cell in each task (median, range and
/// count of the cells that recorded them) and its total: what a run of it
/// costs.
fn compute_per_method(md: &mut String, model: &ReportModel) {
    let mut envs: Vec<&str> = Vec::new();
    for c in &model.per_cell {
        if !envs.contains(&c.env_id.as_str()) {
            envs.push(&c.env_id);
        }
    }
    let secs = |col: &ColKey, env: Option<&str>| -> Vec<f64> {
        model.per_cell.iter().filter(|c| c.col == *col && env.is_none_or(|e| c.env_id == e)).filter_map(|c| c.cpu_secs).collect()
    };
    if model.cols.iter().all(|col| secs(col, None).is_empty()) {
        return;
    }
    let _ = writeln!(
        md,
        "## Compute per method\n\nCPU seconds of one cell (user + system, all threads, over the attempts its `usage.csv` recorded): \
         median [min–max] (cells), \
         and each method's total.\n"
    );
    let _ = writeln!(md, "| method | {} | total CPU h |", envs.join(" | "));
    let _ = writeln!(md, "|---|{}---:|", "---:|".repeat(envs.len()));
    for col in &model.cols {
        let all = secs(col, None);
        if all.is_empty() {
            continue;
        }
        let per_env: Vec<String> = envs
            .iter()
            .map(|env| {
                let v = secs(col, Some(env));
                if v.is_empty() {
                    return "–".to_owned();
                }
                let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
                let n = v.len();
                format!("{:.0} [{lo:.0}–{hi:.0}] ({n})", crate::eval::stats::median(v))
            })
            .collect();
        let _ = writeln!(md, "| {} | {} | {:.2} |", col.label(), per_env.join(" | "), all.iter().sum::<f64>() / 3600.0);
    }
    md.push('\n');
}

fn compute(md: &mut String, model: &ReportModel) {
    if model.per_cell.is_empty() {
        return;
    }
    compute_per_method(md, model);
    let _ = writeln!(md, "## Compute per cell\n\n| cell | wall s | CPU h |\n|---|---|---|");
    let show = |v: Option<f64>, scale: f64, digits: usize| v.map(|v| format!("{:.*}", digits, v / scale)).unwrap_or_else(|| "–".into());
    for c in &model.per_cell {
        let _ = writeln!(md, "| {} | {} | {} |", c.id, show(c.wall_secs, 1.0, 0), show(c.cpu_secs, 3600.0, 4));
    }
    md.push('\n');
}
