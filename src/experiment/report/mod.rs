//! Reports on a grid: tables laid out like the paper's Tables 1–4 (rows:
//! task × non-expert set × N × K; columns: method × λ × ω; "mean (SE)" over
//! seeds, the best two of a row in bold), with a bootstrap confidence
//! interval of each mean and an exact permutation test of each method
//! against GAIL, wall time per cell, learning-curve figures per row, and a
//! list of the cells still missing. GAIL's runs (made with a task's first
//! non-expert set, which GAIL does not learn from) fill the GAIL column of
//! every set's row.
//!
//! A report is a [`ReportModel`] ([`load`]: the runs read and the
//! statistics of [`crate::eval::stats`] computed) and its renderers
//! ([`markdown`], [`latex`], [`figures`]), which only lay it out.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::grid::Plan;
use crate::io::write_atomic;

mod against;
pub mod extras;
pub mod figures;
pub mod latex;
mod load;
pub mod markdown;
mod markdown_against;
pub mod model;

pub use crate::eval::stats::{bootstrap_ci, permutation_p};
pub use against::{Against, RandomSource, Reference};
pub use load::load;
pub use model::{AggregateRow, Cell, CellCompute, CellStats, ColKey, Entry, Metric, ReportModel, Row, RowKey};

/// What can stop a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A finished cell's progress has no evaluation.
    #[error("{}: empty curve", path.display())]
    EmptyCurve {
        /// Its progress.csv.
        path: PathBuf,
    },
    /// A run's table could not be read.
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    /// A figure could not be drawn or written.
    #[error("{message}")]
    Figure {
        /// What plotting said (with the file).
        message: String,
    },
}

/// What a report found.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Cells of the plan not finished yet.
    pub missing: Vec<String>,
    /// Finished cells left out because their files disagree: `(id, why)`.
    pub damaged: Vec<(String, String)>,
    /// Finished cells.
    pub done: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Writes the report of the grid in `dir` into `out`: the figures, then
/// `report.md` and `tables.tex`.
pub fn report(dir: &Path, plan: &Plan, out: &Path) -> Result<Report, ReportError> {
    std::fs::create_dir_all(out).map_err(|source| ReportError::Io { path: out.to_owned(), source })?;
    let model = load(dir, plan)?;
    let mut files = figures::render(&model, out)?;
    for (name, text) in [("report.md", markdown::render(&model, true)), ("tables.tex", latex::render(&model))] {
        let path = out.join(name);
        write_atomic(&path, text.as_bytes()).map_err(|source| ReportError::Io { path: path.clone(), source })?;
        files.push(path);
    }
    Ok(Report { missing: model.missing, damaged: model.damaged, done: model.done, files })
}

#[cfg(test)]
mod tests;
