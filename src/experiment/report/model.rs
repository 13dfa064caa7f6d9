//! The report model: what the renderers show, as typed data. Rows are the
//! paper's table rows (task × non-expert set × N × K), cells its columns
//! (method × λ × ω) within a row, each with its runs and, per metric, the
//! statistics over seeds.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::eval::stats::robust::Aggregate;
use crate::il::{AnyMethod, Method};

use super::against::{Against, Reference};

/// A table row: one task, non-expert set, N and K.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct RowKey {
    /// Position of the environment in the grid (rows follow the grid's order).
    pub env_rank: usize,
    /// Environment.
    pub env_id: String,
    /// Non-expert set, percent of the expert's return targeted.
    pub non_expert_pct: u32,
    /// N.
    pub n: usize,
    /// K.
    pub k: usize,
}

/// A table column: a method with its weights.
#[derive(Debug, Clone, PartialEq, PartialOrd, Serialize)]
pub struct ColKey {
    /// Method.
    pub method: AnyMethod,
    /// λ (0 for GAIL).
    pub lambda: f64,
    /// ω (MM-GAIL only, else 0).
    pub omega: f64,
}

impl ColKey {
    /// The column's heading, e.g. `M-GAIL λ=0.5`.
    pub fn label(&self) -> String {
        let AnyMethod::Gail(method) = self.method else { return self.method.label().into() };
        match method {
            Method::Gail => "GAIL".into(),
            Method::UGail => format!("U-GAIL λ={}", self.lambda),
            Method::VGail => format!("V-GAIL λ={}", self.lambda),
            Method::MGail => format!("M-GAIL λ={}", self.lambda),
            Method::MmGail => format!("MM-GAIL λ={} ω={}", self.lambda, self.omega),
            Method::PuGail => format!("PU-GAIL λ={}", self.lambda),
        }
    }

    /// Whether the column is GAIL's, the reference of every test.
    pub fn is_gail(&self) -> bool {
        self.method == AnyMethod::Gail(Method::Gail)
    }

    /// Whether `metric` is a number of this column: total return is an
    /// area over iterations, and an offline run's iterations are blocks of
    /// gradient steps, so only the online methods have one.
    pub fn has(&self, metric: Metric) -> bool {
        metric == Metric::Final || !self.method.is_offline()
    }
}

/// The paper's two metrics of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Metric {
    /// Area under the evaluation curve per iteration.
    Total,
    /// Mean of the last evaluations.
    Final,
}

impl Metric {
    /// Both, in the tables' order.
    pub const ALL: [Metric; 2] = [Metric::Total, Metric::Final];

    /// Its title in the report.
    pub fn title(self) -> &'static str {
        match self {
            Metric::Total => "Total return",
            Metric::Final => "Final return",
        }
    }

    fn index(self) -> usize {
        self as usize
    }

    /// The file name of the figure of its aggregates across rows.
    pub fn aggregate_figure_name(self) -> &'static str {
        match self {
            Metric::Total => "aggregate-total.svg",
            Metric::Final => "aggregate-final.svg",
        }
    }
}

/// Per-seed results of one table cell (in the order the plan lists the
/// seeds).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Entry {
    /// Total return per finished seed.
    pub total: Vec<f64>,
    /// Final return per finished seed.
    pub final_: Vec<f64>,
    /// Evaluation returns of the seeds at each iteration.
    #[serde(skip)]
    pub curve: BTreeMap<u64, Vec<f64>>,
    /// Gradient steps per iteration of an offline column's runs (their
    /// curves' x axis); `None` for the online methods (x: iteration × K).
    #[serde(skip)]
    pub gradient_steps: Option<u64>,
    /// Wall seconds of the finished runs.
    pub wall_secs: Vec<f64>,
    /// CPU seconds per run, of the runs that recorded them.
    pub cpu_secs: Vec<f64>,
    /// Dedicated final evaluation per seed, of the runs that made one.
    pub final_eval: Vec<f64>,
    /// Held-out expert-vs-agent accuracy per seed (final window), of the
    /// runs that logged it.
    pub heldout_acc: Vec<f64>,
    /// The same runs' held-out log-loss.
    pub heldout_logloss: Vec<f64>,
    /// Share of the policy loss's weight on D_N per seed (final window), of
    /// the offline runs that logged it. Unlike the other fields, written to
    /// report.json only when not empty, so that the reports of grids
    /// without such runs stay as they were.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub nonexpert_weight: Vec<f64>,
    /// PU-GAIL's share of clamped discriminator steps per seed (final
    /// window); written to report.json only when not empty, as
    /// `nonexpert_weight`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pu_clamped: Vec<f64>,
}

impl Entry {
    /// The seeds' values of `metric`.
    pub fn values(&self, metric: Metric) -> &[f64] {
        match metric {
            Metric::Total => &self.total,
            Metric::Final => &self.final_,
        }
    }
}

/// Statistics of one cell on one metric, over its finished seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellStats {
    /// Seeds.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean (0 for one seed).
    pub se: f64,
    /// 95 % percentile-bootstrap interval of the mean (2 000 resamples,
    /// seed 7); `None` for one seed.
    pub ci: Option<(f64, f64)>,
    /// Exact permutation p against the row's GAIL (seed 11 when sampled);
    /// `None` for GAIL itself or without GAIL runs.
    pub p_gail: Option<f64>,
    /// The same against the row's reference M-GAIL (seed 13).
    pub p_mgail: Option<f64>,
    /// Interquartile mean over seeds.
    pub iqm: f64,
    /// Its 95 % bootstrap interval (10 000 resamples, seed 19).
    pub iqm_ci: Option<(f64, f64)>,
}

/// One cell of a row: a column's runs and statistics.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// The column.
    pub col: ColKey,
    /// Its runs.
    pub runs: Entry,
    /// Statistics per metric (`None` while no seed is done).
    pub stats: [Option<CellStats>; 2],
    /// The comparison with the row's GAIL per metric (`None` for GAIL
    /// itself, or while either has no finished seed).
    pub against_gail: [Option<Against>; 2],
}

impl Cell {
    /// The statistics of `metric`.
    pub fn stats(&self, metric: Metric) -> Option<&CellStats> {
        self.stats[metric.index()].as_ref()
    }

    /// The comparison with GAIL on `metric`.
    pub fn against_gail(&self, metric: Metric) -> Option<&Against> {
        self.against_gail[metric.index()].as_ref()
    }
}

/// A table row.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Task, non-expert set, N, K.
    pub key: RowKey,
    /// Its cells in column order.
    pub cells: Vec<Cell>,
}

impl Row {
    /// The cell of column `col`.
    pub fn cell(&self, col: &ColKey) -> Option<&Cell> {
        self.cells.iter().find(|c| c.col == *col)
    }

    /// The means that are bold on `metric` are at least this: the second
    /// highest mean of the row (the highest when there is one), infinite
    /// when none.
    pub fn bold_threshold(&self, metric: Metric) -> f64 {
        let mut ranked: Vec<f64> = self.cells.iter().filter_map(|c| c.stats(metric)).map(|s| s.mean).collect();
        ranked.sort_by(|a, b| b.total_cmp(a));
        ranked.get(1).or(ranked.first()).copied().unwrap_or(f64::INFINITY)
    }

    /// The first column with the highest mean on `metric`, with that mean.
    pub fn leader(&self, metric: Metric) -> Option<(&ColKey, f64)> {
        let mut best: Option<(&ColKey, f64)> = None;
        for c in &self.cells {
            if let Some(s) = c.stats(metric)
                && best.is_none_or(|(_, b)| s.mean > b)
            {
                best = Some((&c.col, s.mean));
            }
        }
        best
    }

    /// Whether the row has a figure of its final returns: two or more
    /// cells with one.
    pub fn has_final_figure(&self) -> bool {
        self.cells.iter().filter(|c| c.stats(Metric::Final).is_some()).count() >= 2
    }

    /// Whether any online cell has an evaluation curve to draw.
    pub fn has_curves(&self) -> bool {
        self.cells.iter().any(|c| !c.col.method.is_offline() && !c.runs.curve.is_empty())
    }

    /// Whether any offline cell has an evaluation curve to draw (over
    /// gradient steps, in a figure of its own).
    pub fn has_offline_curves(&self) -> bool {
        self.cells.iter().any(|c| c.col.method.is_offline() && !c.runs.curve.is_empty())
    }

    /// The file name of the row's figure.
    pub fn figure_name(&self) -> String {
        let k = &self.key;
        format!("curves-{}-ne{}-n{}-k{}.svg", crate::env::file_name(&k.env_id), k.non_expert_pct, k.n, k.k)
    }

    /// The title of the row's figure.
    pub fn figure_title(&self) -> String {
        let k = &self.key;
        format!("{}: D_N {} %, N = {}, K = {}", k.env_id, k.non_expert_pct, k.n, k.k)
    }

    /// The file name of the figure of the row's final returns.
    pub fn final_figure_name(&self) -> String {
        let k = &self.key;
        format!("final-{}-ne{}-n{}-k{}.svg", crate::env::file_name(&k.env_id), k.non_expert_pct, k.n, k.k)
    }

    /// The file name of the figure of the row's offline methods.
    pub fn offline_figure_name(&self) -> String {
        let k = &self.key;
        format!("curves-{}-ne{}-n{}-offline.svg", k.env_id.to_lowercase(), k.non_expert_pct, k.n)
    }

    /// Its title.
    pub fn offline_figure_title(&self) -> String {
        let k = &self.key;
        format!("{}: D_N {} %, N = {}, offline methods", k.env_id, k.non_expert_pct, k.n)
    }
}

/// Wall and CPU time of one finished cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellCompute {
    /// Cell id.
    pub id: String,
    /// Its task.
    pub env_id: String,
    /// Its method's column.
    pub col: ColKey,
    /// Wall seconds (the last `wall_sec` of its progress).
    pub wall_secs: Option<f64>,
    /// CPU seconds, when it recorded them.
    pub cpu_secs: Option<f64>,
}

/// One method's aggregate over rows on one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AggregateRow {
    /// The method.
    pub col: ColKey,
    /// Its aggregate against GAIL on expert-normalised scores.
    pub aggregate: Aggregate,
}

/// Everything a report shows.
#[derive(Debug, Clone, Serialize)]
pub struct ReportModel {
    /// The grid's name.
    pub grid_name: String,
    /// Cells in the plan.
    pub planned: usize,
    /// Cells finished (each once, whatever rows it is shown in).
    pub done: usize,
    /// CPU seconds over the finished cells that recorded them.
    pub cpu_secs: f64,
    /// How many recorded them.
    pub with_usage: usize,
    /// Whether GAIL's runs of one non-expert set fill other sets' rows.
    pub shared_gail: bool,
    /// Columns in table order (the online methods', then the offline
    /// ones').
    pub cols: Vec<ColKey>,
    /// Rows in table order.
    pub rows: Vec<Row>,
    /// Compute of each finished cell, in plan order.
    pub per_cell: Vec<CellCompute>,
    /// Cells of the plan not finished, in plan order.
    pub missing: Vec<String>,
    /// Finished cells whose files disagree (e.g. a `progress.csv` cut short
    /// or edited), left out of every table: `(id, what is wrong)`.
    pub damaged: Vec<(String, String)>,
    /// Each task's non-expert definition (`from_random` or `plain`), for
    /// the tasks whose data build summary is there.
    pub non_expert_definitions: Vec<(String, String)>,
    /// Random and expert returns per task, for normalised scores.
    pub references: BTreeMap<String, Reference>,
    /// Per metric, every method's aggregate against GAIL over the rows that
    /// have both (in column order).
    pub aggregates: [Vec<AggregateRow>; 2],
}

impl ReportModel {
    /// The columns that have `metric` (see [`ColKey::has`]).
    pub fn cols_of(&self, metric: Metric) -> Vec<&ColKey> {
        self.cols.iter().filter(|c| c.has(metric)).collect()
    }

    /// The aggregates of `metric`.
    pub fn aggregates(&self, metric: Metric) -> &[AggregateRow] {
        &self.aggregates[metric.index()]
    }

    /// `(row, cell, comparison)` for every comparison with GAIL on
    /// `metric`, in table order.
    pub fn comparisons(&self, metric: Metric) -> impl Iterator<Item = (&Row, &Cell, &Against)> {
        self.rows.iter().flat_map(move |r| r.cells.iter().filter_map(move |c| c.against_gail(metric).map(|a| (r, c, a))))
    }
}
