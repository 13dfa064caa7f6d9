//! The report's comparisons with GAIL: per cell, [`Comparison`] with
//! Benjamini–Hochberg q over each metric's table and the verdicts on both
//! claims; across tasks, the IQM and the probability of improvement on
//! expert-normalised scores.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::model::{AggregateRow, Metric, ReportModel};
use crate::eval::stats::benjamini_hochberg;
use crate::eval::stats::bootstrap::DRAWS;
use crate::eval::stats::compare::{CompareConfig, Comparison, compare};
use crate::eval::stats::robust::aggregate;
use crate::eval::stats::verdict::{Claim, Verdict, verdict};

/// Seed of the aggregate intervals (and the next two).
const AGGREGATE_SEED: u64 = 29;

/// Where a task's random-policy return comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum RandomSource {
    /// The mean deterministic evaluation at iteration 0 (the untrained
    /// policy) over this many of the task's runs.
    InitialEvaluations(usize),
    /// The data build's `random.mean`, under exploration noise (no run had
    /// an iteration-0 evaluation).
    StochasticRandomPolicy,
}

/// A task's reference returns: normalised score `(x − random) / (expert −
/// random)`, 0 = random policy, 1 = expert.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reference {
    /// The random policy's return.
    pub random: f64,
    /// Where it comes from.
    pub random_source: RandomSource,
    /// The chosen expert's deterministic return
    /// (`expert_deterministic_return` of the data build's summary.json).
    pub expert: f64,
    /// Each non-expert set's policy's return under its exploration noise,
    /// the policy that collected the set (the build's `non_experts[].
    /// checkpoint.mean`), by target percent; for the figures, not the
    /// normalised scores.
    pub non_experts: BTreeMap<u32, f64>,
    /// The same policies' returns with their mean action (the build's
    /// `non_experts[].deterministic_return`), where the build recorded
    /// them: the level the methods' deterministic evaluations compare with.
    pub non_experts_mean_action: BTreeMap<u32, f64>,
}

impl Reference {
    /// `expert − random`.
    pub fn span(&self) -> f64 {
        self.expert - self.random
    }

    /// `(x − random) / span`.
    pub fn normalise(&self, x: f64) -> f64 {
        (x - self.random) / self.span()
    }
}

/// The fields of a data build's summary.json that the report reads.
#[derive(Deserialize)]
struct BuildReturns {
    expert_deterministic_return: f64,
    random: MeanReturn,
    #[serde(default)]
    non_experts: Vec<NonExpertReturn>,
}

#[derive(Deserialize)]
struct MeanReturn {
    mean: f64,
}

#[derive(Deserialize)]
struct NonExpertReturn {
    target: f64,
    checkpoint: MeanReturn,
    #[serde(default)]
    deterministic_return: Option<f64>,
}

/// The references of the tasks with a readable `data/ENV/summary.json`
/// in `dir`. `initial` holds each task's iteration-0 evaluations.
///
/// Why these two: the learning curves, hence total and final return, are
/// deterministic (mean-action) evaluations, so the expert's deterministic
/// return is the comparable 1. The build stores the random policy's return
/// only under exploration noise, not comparable (on Ant the untrained
/// policy's deterministic return is ≈ 990, standing still, against −106
/// with noise); every run's first evaluation is that policy, evaluated
/// deterministically, so their mean is the 0.
pub(super) fn references(dir: &Path, initial: &BTreeMap<String, Vec<f64>>, envs: &[String]) -> BTreeMap<String, Reference> {
    let mut out = BTreeMap::new();
    for env in envs {
        let Ok(text) = std::fs::read_to_string(crate::experiment::layout::GridDir::new(dir).data(env).join("summary.json")) else {
            continue;
        };
        let Ok(b) = serde_json::from_str::<BuildReturns>(&text) else { continue };
        let (random, random_source) = match initial.get(env).filter(|v| !v.is_empty()) {
            Some(v) => (crate::eval::stats::mean(v), RandomSource::InitialEvaluations(v.len())),
            None => (b.random.mean, RandomSource::StochasticRandomPolicy),
        };
        let pct = |n: &NonExpertReturn| (n.target * 100.0).round() as u32;
        let non_experts = b.non_experts.iter().map(|n| (pct(n), n.checkpoint.mean)).collect();
        let non_experts_mean_action = b.non_experts.iter().filter_map(|n| Some((pct(n), n.deterministic_return?))).collect();
        let r = Reference { random, random_source, expert: b.expert_deterministic_return, non_experts, non_experts_mean_action };
        if r.span() > 0.0 {
            out.insert(env.clone(), r);
        }
    }
    out
}

/// A cell's comparison with GAIL on one metric, and the verdicts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Against {
    /// The figures (q set over the metric's table).
    pub comparison: Comparison,
    /// Verdict on "better than GAIL".
    pub better: Verdict,
    /// Verdict on "no different from GAIL".
    pub equivalent: Verdict,
}

impl Against {
    /// The verdict on `claim`.
    pub fn verdict(&self, claim: Claim) -> Verdict {
        match claim {
            Claim::Greater => self.better,
            Claim::Equivalent => self.equivalent,
        }
    }
}

/// Fills every non-GAIL cell's comparison with its row's GAIL, the q over
/// each metric's table, the verdicts, and the aggregates.
pub(super) fn add(model: &mut ReportModel) {
    let config = CompareConfig::default();
    for (mi, metric) in Metric::ALL.into_iter().enumerate() {
        // (row, cell, comparison) of every test of the metric: one family.
        let mut found: Vec<(usize, usize, Comparison)> = Vec::new();
        for (ri, row) in model.rows.iter().enumerate() {
            let span = model.references.get(&row.key.env_id).map(Reference::span);
            let Some(gail) = row.cells.iter().find(|c| c.col.is_gail()) else { continue };
            for (ci, cell) in row.cells.iter().enumerate().filter(|(_, c)| !c.col.is_gail()) {
                if let Some(c) = compare(cell.runs.values(metric), gail.runs.values(metric), span, &config) {
                    found.push((ri, ci, c));
                }
            }
        }
        let ps: Vec<f64> = found.iter().filter_map(|(_, _, c)| c.p).collect();
        let mut qs = benjamini_hochberg(&ps).into_iter();
        for (ri, ci, mut comparison) in found {
            if comparison.p.is_some() {
                comparison.q = qs.next();
            }
            let (better, equivalent) = (verdict(&comparison, Claim::Greater), verdict(&comparison, Claim::Equivalent));
            model.rows[ri].cells[ci].against_gail[mi] = Some(Against { comparison, better, equivalent });
        }
        model.aggregates[mi] = aggregates(model, metric);
    }
}

/// Every non-GAIL column's aggregate over the rows with a reference and
/// runs of both it and GAIL, on normalised scores.
fn aggregates(model: &ReportModel, metric: Metric) -> Vec<AggregateRow> {
    let mut out = Vec::new();
    for col in model.cols.iter().filter(|c| !c.is_gail()) {
        let mut tasks = Vec::new();
        for row in &model.rows {
            let Some(r) = model.references.get(&row.key.env_id) else { continue };
            let gail = row.cells.iter().find(|c| c.col.is_gail()).map(|c| c.runs.values(metric));
            let (Some(x), Some(y)) = (row.cell(col).map(|c| c.runs.values(metric)), gail) else { continue };
            if !x.is_empty() && !y.is_empty() {
                let norm = |v: &[f64]| v.iter().map(|&s| r.normalise(s)).collect::<Vec<f64>>();
                tasks.push((norm(x), norm(y)));
            }
        }
        if let Some(aggregate) = aggregate(&tasks, DRAWS, AGGREGATE_SEED) {
            out.push(AggregateRow { col: col.clone(), aggregate });
        }
    }
    out
}
