//! Building the [`ReportModel`] of a grid directory: where each cell goes,
//! reading the finished ones, and the statistics over seeds.

use std::collections::BTreeMap;
use std::path::Path;

use super::ReportError;
use super::against;
use super::model::{Cell, CellCompute, CellStats, ColKey, Entry, Metric, ReportModel, Row, RowKey};
use crate::eval::stats::bootstrap::DRAWS;
use crate::eval::stats::robust::{iqm, iqm_ci};
use crate::eval::stats::{bootstrap_ci, permutation_p};
use crate::eval::{final_return, mean_se, total_return};
use crate::experiment::grid::{self, Plan};
use crate::experiment::runner;
use crate::il::run::read_curve;
use crate::il::{AnyConfig, AnyMethod, Method};

fn row_key(plan: &Plan, c: &grid::Cell, k: usize) -> RowKey {
    let env_rank = plan.grid.envs.iter().position(|e| *e == c.env_id).unwrap_or(usize::MAX);
    RowKey { env_rank, env_id: c.env_id.clone(), non_expert_pct: (c.non_expert * 100.0).round() as u32, n: c.n, k }
}

fn col_key(c: &grid::Cell) -> ColKey {
    let AnyConfig::Gail(config) = &c.config else { return ColKey { method: c.config.method(), lambda: 0.0, omega: 0.0 } };
    let m = &config.method;
    let lambda = if m.method == Method::Gail { 0.0 } else { m.lambda };
    let omega = if m.method == Method::MmGail { m.omega } else { 0.0 };
    ColKey { method: AnyMethod::Gail(m.method), lambda, omega }
}

/// The K values of a cell's rows: its own K for the GAIL family; for an
/// offline cell (which has no K) every K its N is planned with, so that it
/// sits beside the online methods of the same data (0 if there is none).
fn row_ks(plan: &Plan, c: &grid::Cell) -> Vec<usize> {
    match &c.config {
        AnyConfig::Gail(g) => vec![g.samples_per_iteration],
        AnyConfig::Offline(_) => {
            let scenarios = plan.grid.resolved_scenarios().unwrap_or_default();
            let ks: Vec<usize> = scenarios.iter().filter(|s| s.n.contains(&c.n)).flat_map(|s| s.k.iter().copied()).collect();
            if ks.is_empty() { vec![0] } else { ks }
        }
    }
}

/// Every cell with the table row it goes in, and whether that is its own
/// row (`false`: a cell shown in another row too). An offline cell goes in
/// the row of every K of its N (its own: the first). GAIL and BC do not
/// learn from the non-expert set, so a plan runs them with the first set
/// only, and their cells go in the rows of every set of the task that has
/// no cell of its own with the same config (plans made before that ran
/// GAIL with every set; their cells stay in their rows).
pub(super) fn placements(plan: &Plan) -> Vec<(&grid::Cell, RowKey, bool)> {
    let mut out: Vec<(&grid::Cell, RowKey, bool)> = Vec::new();
    for c in &plan.cells {
        out.extend(row_ks(plan, c).into_iter().enumerate().map(|(i, k)| (c, row_key(plan, c, k), i == 0)));
    }
    let gail: Vec<&grid::Cell> = plan.cells.iter().filter(|c| !c.config.method().uses_non_experts()).collect();
    for cell in &gail {
        let sets = plan.data.get(&cell.env_id).map(|d| d.non_expert_fractions.clone()).unwrap_or_default();
        let has = |ne: f64| gail.iter().any(|g| g.env_id == cell.env_id && g.n == cell.n && g.non_expert == ne && g.config == cell.config);
        // The cells of the first set that has them fill the other rows.
        if sets.iter().find(|&&ne| has(ne)) != Some(&cell.non_expert) {
            continue;
        }
        for &ne in &sets {
            if !has(ne) {
                for k in row_ks(plan, cell) {
                    let mut rk = row_key(plan, cell, k);
                    rk.non_expert_pct = (ne * 100.0).round() as u32;
                    out.push((cell, rk, false));
                }
            }
        }
    }
    out
}

/// A finished cell's learning curve from its `progress.csv`, checked
/// against the curve its `summary.json` records (written at the end from
/// the same rows): a log cut short, torn or edited since is an error that
/// says so, not a different number in a table.
fn checked_curve(cell: &Path) -> Result<Vec<(u64, f64)>, DamagedCell> {
    let curve = read_curve(&cell.join("progress.csv")).map_err(|e| DamagedCell::Log(e.to_string()))?;
    let path = cell.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|source| DamagedCell::Io { path: path.clone(), source })?;
    #[derive(serde::Deserialize)]
    struct Summary {
        curve: Option<Vec<(u64, f64)>>,
    }
    let summary: Summary = serde_json::from_str(&text).map_err(|source| DamagedCell::Summary { path, source })?;
    match summary.curve {
        Some(recorded) if recorded != curve => Err(DamagedCell::Mismatch {
            evaluations: curve.len(),
            last: curve.last().map_or(0, |c| c.0),
            recorded: recorded.len(),
            recorded_last: recorded.last().map_or(0, |c| c.0),
        }),
        _ => Ok(curve),
    }
}

/// Why a finished cell's results cannot be reported ([`checked_curve`]);
/// the report lists the cell with this text.
#[derive(Debug, thiserror::Error)]
enum DamagedCell {
    /// `progress.csv` does not read.
    #[error("{0}")]
    Log(String),
    /// `summary.json` does not read.
    #[error("{}: {source}", path.display())]
    Io { path: std::path::PathBuf, source: std::io::Error },
    /// `summary.json` does not parse.
    #[error("{}: {source}", path.display())]
    Summary { path: std::path::PathBuf, source: serde_json::Error },
    /// The log and the summary's curve differ.
    #[error("progress.csv holds {evaluations} evaluations (last at iteration {last}), summary.json {recorded} (last at {recorded_last})")]
    Mismatch { evaluations: usize, last: u64, recorded: usize, recorded_last: u64 },
}

/// The model of the grid in `dir` with plan `plan`: runs read, statistics
/// over seeds computed, rows and columns in table order, the comparisons
/// with GAIL and the aggregates over tasks (see `report::against`).
pub fn load(dir: &Path, plan: &Plan) -> Result<ReportModel, ReportError> {
    let mut table: BTreeMap<RowKey, Vec<(ColKey, Entry)>> = BTreeMap::new();
    let mut cols: Vec<ColKey> = Vec::new();
    let mut model = ReportModel {
        grid_name: plan.grid.name.clone(),
        planned: plan.cells.len(),
        done: 0,
        cpu_secs: 0.0,
        with_usage: 0,
        shared_gail: false,
        cols: Vec::new(),
        rows: Vec::new(),
        per_cell: Vec::new(),
        missing: Vec::new(),
        damaged: Vec::new(),
        non_expert_definitions: super::extras::definitions(dir, &plan.grid.envs),
        references: BTreeMap::new(),
        aggregates: [Vec::new(), Vec::new()],
    };
    // Each task's iteration-0 (untrained policy) evaluations, for its reference.
    let mut initial: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let placed = placements(plan);
    model.shared_gail = placed.iter().any(|(_, _, own)| !own);
    for (cell, rk, own_row) in placed {
        let ck = col_key(cell);
        if !cols.contains(&ck) {
            cols.push(ck.clone());
        }
        let row = table.entry(rk).or_default();
        if !row.iter().any(|(c, _)| *c == ck) {
            row.push((ck.clone(), Entry::default()));
        }
        let cdir = crate::experiment::layout::GridDir::new(dir).cell(&cell.id);
        if !cdir.join("summary.json").exists() {
            if own_row {
                model.missing.push(cell.id.clone());
            }
            continue;
        }
        let curve = match checked_curve(&cdir) {
            Ok(curve) => curve,
            Err(problem) => {
                if own_row {
                    model.damaged.push((cell.id.clone(), problem.to_string()));
                }
                continue;
            }
        };
        let entry = &mut row.iter_mut().find(|(c, _)| *c == ck).expect("inserted").1;
        let (wall, cpu) = add_run(entry, &ck, cell, dir, &cdir, &curve)?;
        // A cell shown in several rows counts once.
        if own_row {
            if let Some(&(0, r)) = curve.first() {
                initial.entry(cell.env_id.clone()).or_default().push(r);
            }
            if let Some(cpu) = cpu {
                model.cpu_secs += cpu;
                model.with_usage += 1;
            }
            model.per_cell.push(CellCompute {
                id: cell.id.clone(),
                env_id: cell.env_id.clone(),
                col: ck.clone(),
                wall_secs: wall,
                cpu_secs: cpu,
            });
            model.done += 1;
        }
    }
    let order = |a: &ColKey, b: &ColKey| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal);
    cols.sort_by(order);
    model.cols = cols;
    for (key, mut entries) in table {
        entries.sort_by(|a, b| order(&a.0, &b.0));
        model.rows.push(row_with_stats(key, entries));
    }
    model.references = against::references(dir, &initial, &plan.grid.envs);
    against::add(&mut model);
    Ok(model)
}

/// Adds the finished `cell`'s results (in `cdir`, of the grid in `dir`,
/// with its checked `curve`) to its `entry` in column `ck`: total return
/// where the column has it, final return, the dedicated final evaluation,
/// held-out scores, the curve, and its wall and CPU seconds, which it also
/// returns.
fn add_run(
    entry: &mut Entry,
    ck: &ColKey,
    cell: &grid::Cell,
    dir: &Path,
    cdir: &Path,
    curve: &[(u64, f64)],
) -> Result<(Option<f64>, Option<f64>), ReportError> {
    let path = cdir.join("progress.csv");
    let empty = || ReportError::EmptyCurve { path: path.clone() };
    if ck.has(super::Metric::Total) {
        entry.total.push(total_return(curve).ok_or_else(empty)?);
    }
    if let AnyConfig::Offline(c) = &cell.config {
        entry.gradient_steps = Some(c.steps_per_iteration);
    }
    let fin = final_return(curve, cell.config.iterations()).ok_or_else(empty)?;
    entry.final_.push(fin.value);
    let extras = super::extras::read(cdir, fin.after_iteration);
    entry.final_eval.extend(extras.final_eval);
    entry.nonexpert_weight.extend(extras.nonexpert_weight);
    entry.pu_clamped.extend(extras.pu_clamped);
    if let Some((acc, loss)) = extras.heldout {
        entry.heldout_acc.push(acc);
        entry.heldout_logloss.push(loss);
    }
    for &(it, r) in curve {
        entry.curve.entry(it).or_default().push(r);
    }
    let wall = runner::cell_wall_secs(dir, &cell.id);
    if let Some(w) = wall {
        entry.wall_secs.push(w);
    }
    let cpu = runner::cell_usage(cdir).map(|(cpu, _)| cpu);
    if let Some(cpu) = cpu {
        entry.cpu_secs.push(cpu);
    }
    Ok((wall, cpu))
}

/// The row's cells with their statistics over seeds: mean, SE, bootstrap
/// interval, and the permutation tests against the row's GAIL and its
/// reference M-GAIL (λ = 0.5 when the row has it, else its first M-GAIL
/// column).
fn row_with_stats(key: RowKey, entries: Vec<(ColKey, Entry)>) -> Row {
    let gail = entries.iter().find(|(k, _)| k.is_gail()).map(|(_, e)| e);
    let mgails: Vec<&(ColKey, Entry)> = entries.iter().filter(|(k, _)| k.method == AnyMethod::Gail(Method::MGail)).collect();
    let mgail = mgails.iter().find(|(k, _)| k.lambda == 0.5).or(mgails.first()).copied();
    let stats = |col: &ColKey, e: &Entry, metric: Metric| -> Option<CellStats> {
        let v = e.values(metric);
        if v.is_empty() {
            return None;
        }
        let (mean, se) = mean_se(v);
        let p_gail = match gail {
            Some(g) if !col.is_gail() => permutation_p(v, g.values(metric), 11),
            _ => None,
        };
        let p_mgail = match mgail {
            Some((k, m)) if k != col => permutation_p(v, m.values(metric), 13),
            _ => None,
        };
        Some(CellStats { n: v.len(), mean, se, ci: bootstrap_ci(v, 2000, 7), p_gail, p_mgail, iqm: iqm(v), iqm_ci: iqm_ci(v, DRAWS, 19) })
    };
    let cells = entries
        .iter()
        .map(|(col, e)| Cell {
            col: col.clone(),
            stats: Metric::ALL.map(|m| stats(col, e, m)),
            against_gail: [None, None],
            runs: e.clone(),
        })
        .collect();
    Row { key, cells }
}
