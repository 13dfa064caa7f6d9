//! The figures of a [`ReportModel`], each as SVG with a PNG beside it:
//! - per row, the mean evaluation return of every online column against
//!   agent samples (iteration × K), with a ±SE band over seeds, and one of
//!   the row's offline columns against gradient steps (an offline run
//!   steps no environment to learn);
//! - per row, a forest plot of its final returns: each method's mean with
//!   its bootstrap interval, GAIL's under it;
//! - per metric, a forest plot of every method's aggregate across rows: the
//!   IQM of expert-normalised scores with its interval, GAIL's on the same
//!   rows under it, 0 (random) and 1 (expert) as levels.
//!
//! The row figures have the task's expert return (mean action) and the
//! return of the policy that collected the row's D_N (with its noise, and
//! with its mean action where the build recorded it) as dashed levels, for the tasks with reference returns (a data build
//! summary whose expert beats the untrained policy, see
//! [`super::Reference`]). A method has one colour in every figure: its
//! column's place in the report.

use std::path::{Path, PathBuf};

use super::ReportError;
use super::model::{Cell, ColKey, Metric, ReportModel, Row};
use crate::plot::{Interval, Level, Series, interval_chart, line_chart};

/// A column's palette index: its place among the report's columns.
fn color(model: &ReportModel, col: &ColKey) -> Option<usize> {
    model.cols.iter().position(|c| c == col)
}

/// A column's mean curve, each iteration at `x_per_iteration` on the x axis.
fn series(model: &ReportModel, cell: &Cell, x_per_iteration: u64) -> Series {
    let values: Vec<(f64, Vec<f64>)> = cell.runs.curve.iter().map(|(&it, v)| ((it * x_per_iteration) as f64, v.clone())).collect();
    let s = Series::mean_se(cell.col.label(), &values);
    match color(model, &cell.col) {
        Some(i) => s.with_color(i),
        None => s,
    }
}

/// The reference levels of a figure: the expert's deterministic return
/// (the scale of the evaluations) and, if known, the return of the policy
/// that collected D_N under its exploration noise (the data's own quality)
/// and with its mean action (what cloning D_N can reach, on the scale of
/// the evaluations).
pub(crate) fn reference_levels(expert: f64, non_expert: Option<f64>, non_expert_mean_action: Option<f64>) -> Vec<Level> {
    let mut out = vec![Level { label: format!("expert, mean action: {expert:.0}"), at: expert }];
    if let Some(y) = non_expert {
        out.push(Level { label: format!("D_N's policy, with its noise: {y:.0}"), at: y });
    }
    if let Some(y) = non_expert_mean_action {
        out.push(Level { label: format!("D_N's policy, mean action: {y:.0}"), at: y });
    }
    out
}

/// A row's [`reference_levels`], from its task's reference returns.
fn levels(model: &ReportModel, row: &Row) -> Vec<Level> {
    let Some(r) = model.references.get(&row.key.env_id) else { return Vec::new() };
    let pct = row.key.non_expert_pct;
    reference_levels(r.expert, r.non_experts.get(&pct).copied(), r.non_experts_mean_action.get(&pct).copied())
}

/// Draws the figures into `out`: each row's curves (the online figure,
/// then the offline one), each row's final returns, the aggregates; returns
/// the SVG paths in that order.
pub fn render(model: &ReportModel, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut files = Vec::new();
    for row in &model.rows {
        let drawn = |c: &&Cell, offline: bool| c.col.method.is_offline() == offline && !c.runs.curve.is_empty();
        let figures = [
            (row.has_curves(), false, row.figure_name(), row.figure_title(), "agent samples"),
            (row.has_offline_curves(), true, row.offline_figure_name(), row.offline_figure_title(), "gradient steps"),
        ];
        for (_, offline, name, title, x_label) in figures.into_iter().filter(|f| f.0) {
            let lines: Vec<Series> = row
                .cells
                .iter()
                .filter(|c| drawn(c, offline))
                .map(|c| series(model, c, if offline { c.runs.gradient_steps.unwrap_or(1) } else { row.key.k as u64 }))
                .collect();
            let path = out.join(name);
            line_chart(&path, &title, x_label, "evaluation return", &lines, &[], &levels(model, row))
                .map_err(|e| ReportError::Figure { message: e.to_string() })?;
            files.push(path);
        }
    }
    for row in model.rows.iter().filter(|r| r.has_final_figure()) {
        let gail = row.cells.iter().find(|c| c.col.is_gail()).and_then(|c| c.stats(Metric::Final));
        let rows: Vec<Interval> = row
            .cells
            .iter()
            .filter_map(|c| {
                let s = c.stats(Metric::Final)?;
                let reference = if c.col.is_gail() { None } else { gail.map(|g| (g.mean, g.ci)) };
                let seeds = if s.n == 1 { "1 seed, no CI".to_owned() } else { format!("{} seeds", s.n) };
                let label = format!("{} ({seeds})", c.col.label());
                Some(Interval { label, value: s.mean, ci: s.ci, reference, color: color(model, &c.col) })
            })
            .collect();
        let path = out.join(row.final_figure_name());
        let title = format!("{}: final return", row.figure_title());
        interval_chart(&path, &title, "mean final return, 95 % bootstrap CI", "GAIL", &rows, &levels(model, row))
            .map_err(|e| ReportError::Figure { message: e.to_string() })?;
        files.push(path);
    }
    for metric in Metric::ALL {
        let rows: Vec<Interval> = model
            .aggregates(metric)
            .iter()
            .map(|r| {
                let a = &r.aggregate;
                let (rows, runs) = (a.tasks, a.runs);
                // The stratified bootstrap needs two runs in every row.
                let no_ci = if a.iqm_ci.is_none() { "; no CI: a row with one run" } else { "" };
                Interval {
                    label: format!("{} ({rows} row{}, {runs} runs{no_ci})", r.col.label(), if rows == 1 { "" } else { "s" }),
                    value: a.iqm,
                    ci: a.iqm_ci,
                    reference: Some((a.reference_iqm, a.reference_iqm_ci)),
                    color: color(model, &r.col),
                }
            })
            .collect();
        if rows.is_empty() {
            continue;
        }
        let path = out.join(metric.aggregate_figure_name());
        let title = format!("{} across rows: IQM of expert-normalised scores, 95 % CI", metric.title());
        let levels = [Level { label: "random".into(), at: 0.0 }, Level { label: "expert".into(), at: 1.0 }];
        interval_chart(&path, &title, "normalised score", "GAIL on the same rows", &rows, &levels)
            .map_err(|e| ReportError::Figure { message: e.to_string() })?;
        files.push(path);
    }
    Ok(files)
}
