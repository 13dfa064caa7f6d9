//! The learning-curve figures of a [`ReportModel`]: one per row, the mean
//! evaluation return of every online column against agent samples
//! (iteration × K), with a ±SE band over seeds, and one of the row's
//! offline columns against gradient steps (an offline run steps no
//! environment to learn); SVG and a PNG beside each. Both have the task's
//! expert return and the return of the policy that collected the row's
//! D_N as dashed levels, where the data build's summary.json has them.
//! Per row, a forest plot of its final returns (each method's mean with
//! its bootstrap interval, GAIL's under it, the two levels as vertical
//! lines); per metric, one of every method's aggregate across rows (IQM of
//! expert-normalised scores with its interval, GAIL's on the same rows
//! under it).

use std::path::{Path, PathBuf};

use super::ReportError;
use super::model::{Cell, Metric, ReportModel, Row};
use crate::plot::{Interval, Level, Series, interval_chart, line_chart};

/// A column's mean curve, each iteration at `x_per_iteration` on the x axis.
fn series(cell: &Cell, x_per_iteration: u64) -> Series {
    let values: Vec<(f64, Vec<f64>)> = cell.runs.curve.iter().map(|(&it, v)| ((it * x_per_iteration) as f64, v.clone())).collect();
    Series::mean_se(cell.col.label(), &values)
}

/// The reference levels of a figure: the expert's deterministic return
/// (the scale of the evaluations) and, if known, the return of the policy
/// that collected D_N under its exploration noise (the data's own quality).
pub(crate) fn reference_levels(expert: f64, non_expert: Option<f64>) -> Vec<Level> {
    let mut out = vec![Level { label: format!("expert, mean action: {expert:.0}"), at: expert }];
    if let Some(y) = non_expert {
        out.push(Level { label: format!("D_N's policy, with its noise: {y:.0}"), at: y });
    }
    out
}

/// A row's [`reference_levels`], from its task's reference returns.
fn levels(model: &ReportModel, row: &Row) -> Vec<Level> {
    let Some(r) = model.references.get(&row.key.env_id) else { return Vec::new() };
    reference_levels(r.expert, r.non_experts.get(&row.key.non_expert_pct).copied())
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
                .map(|c| series(c, if offline { c.runs.gradient_steps.unwrap_or(1) } else { row.key.k as u64 }))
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
                let seeds = if s.n == 1 { "1 seed".to_owned() } else { format!("{} seeds", s.n) };
                Some(Interval { label: format!("{} ({seeds})", c.col.label()), value: s.mean, ci: s.ci, reference })
            })
            .collect();
        let path = out.join(row.final_figure_name());
        let levels: Vec<Level> = model
            .references
            .get(&row.key.env_id)
            .map(|r| {
                let mut l = vec![Level { label: "expert, mean action".into(), at: r.expert }];
                l.extend(r.non_experts.get(&row.key.non_expert_pct).map(|&at| Level { label: "D_N's policy, with noise".into(), at }));
                l
            })
            .unwrap_or_default();
        let title = format!("{}: final return", row.figure_title());
        interval_chart(&path, &title, "mean final return, 95 % bootstrap CI", "GAIL", &rows, &levels)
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
                Interval {
                    label: format!("{} ({rows} row{}, {runs} runs)", r.col.label(), if rows == 1 { "" } else { "s" }),
                    value: a.iqm,
                    ci: a.iqm_ci,
                    reference: Some((a.reference_iqm, a.reference_iqm_ci)),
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
