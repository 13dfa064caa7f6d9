//! Exports a grid's results (what reports read, without datasets or
//! training state, and with each cell's final policy if asked) into
//! another folder, to commit or share.

use crate::data::build::BuildSummary;
use std::path::Path;

use super::layout::GridDir;
use super::runner::{CellStatus, RunnerError, cell_status, load_plan};

/// What [`export`] copied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exported {
    /// Finished cells copied.
    pub cells: usize,
    /// Cells not finished (not copied).
    pub missing: usize,
    /// With [`ExportOptions::final_policy`], finished cells without a
    /// `checkpoints.csv` (cells copied into the grid from an export
    /// without policies): exported without a policy. (A `checkpoints.csv`
    /// whose last policy file is missing is an error.)
    pub without_policy: usize,
}

/// What [`export`] copies beyond what reports read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExportOptions {
    /// Every row of progress.csv, not only the evaluated ones and the last.
    pub all_rows: bool,
    /// Each cell's last policy checkpoint (the last row of its
    /// `checkpoints.csv`, at the same relative path, about 50 kB on the
    /// MuJoCo tasks), so that its final policy can be evaluated again
    /// later (`mgail policy eval`, e.g. with `--clip-actions`).
    pub final_policy: bool,
}

/// Copies the results of the grid in `dir` that reports read into `dest`,
/// without datasets or training state, to commit or share: `plan.json`; for
/// each finished cell its `config.toml`, `summary.json`, `usage.csv`,
/// `data.json` and `progress.csv` (only the rows with an evaluation, and
/// the last row, unless `all_rows`), and with `final_policy` its last
/// policy checkpoint and a `checkpoints.csv` of that one row (where it
/// has a `checkpoints.csv`: [`Exported::without_policy`] counts those that
/// have none); for each
/// task the data build's summaries, checkpoint returns and Figure 3.
/// `mgail report` reads the copy as it reads the grid. Files are written
/// atomically; a cell already in `dest` is overwritten by the same content
/// (a policy of an earlier export with `final_policy` stays).
pub fn export(dir: &Path, dest: &Path, options: ExportOptions) -> Result<Exported, RunnerError> {
    let plan = load_plan(dir)?;
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| RunnerError::Io { path, source }
    };
    let same = |a: &Path, b: &Path| a.canonicalize().ok().zip(b.canonicalize().ok()).is_some_and(|(a, b)| a == b);
    if same(dir, dest) {
        return Err(RunnerError::Plan { path: dest.to_owned(), message: "the export would overwrite the grid it copies".into() });
    }
    let copy = |from: &Path, to: &Path| -> Result<(), RunnerError> {
        let bytes = std::fs::read(from).map_err(io(from))?;
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        crate::io::write_atomic(to, &bytes).map_err(io(to))
    };
    let (grid, exported) = (GridDir::new(dir), GridDir::new(dest));
    copy(&grid.plan(), &exported.plan())?;
    let mut out = Exported { cells: 0, missing: 0, without_policy: 0 };
    for cell in &plan.cells {
        if cell_status(dir, &cell.id) != CellStatus::Done {
            out.missing += 1;
            continue;
        }
        let (from, to) = (grid.cell(&cell.id), exported.cell(&cell.id));
        for name in ["config.toml", "summary.json", "usage.csv", "data.json"] {
            if from.join(name).exists() {
                copy(&from.join(name), &to.join(name))?;
            }
        }
        let progress = from.join("progress.csv");
        let text = std::fs::read_to_string(&progress).map_err(io(&progress))?;
        let kept = if options.all_rows { text } else { evaluated_rows(&text) };
        crate::io::write_atomic(&to.join("progress.csv"), kept.as_bytes()).map_err(io(&to.join("progress.csv")))?;
        if options.final_policy && !from.join("checkpoints.csv").exists() {
            out.without_policy += 1;
        } else if options.final_policy {
            let index = from.join("checkpoints.csv");
            let bad = |message: String| RunnerError::Plan { path: index.clone(), message };
            let entries = crate::run::read_index(&index).map_err(|e| bad(e.to_string()))?;
            let last = entries.last().ok_or_else(|| bad("no checkpoint rows".into()))?;
            crate::io::check_relative(&last.path).map_err(|e| bad(e.to_string()))?;
            copy(&from.join(&last.path), &to.join(&last.path))?;
            // The header and the last row as written (read_index parsed them).
            let text = std::fs::read_to_string(&index).map_err(io(&index))?;
            let mut lines = text.lines().filter(|l| !l.is_empty());
            let one = format!("{}\n{}\n", lines.next().unwrap_or_default(), lines.next_back().unwrap_or_default());
            crate::io::write_atomic(&to.join("checkpoints.csv"), one.as_bytes()).map_err(io(&to.join("checkpoints.csv")))?;
        }
        out.cells += 1;
    }
    for env in plan.data.keys() {
        let (from, to) = (grid.data(env), exported.data(env));
        for name in ["summary.md", "summary.json", "checkpoint-returns.csv", "figure3.svg", "config.toml"] {
            if from.join(name).exists() {
                copy(&from.join(name), &to.join(name))?;
            }
        }
        // The policies the build chose (a few hundred kB), from which
        // `mgail data recollect` rebuilds its datasets bit for bit.
        let summary = std::fs::read_to_string(from.join("summary.json")).ok().and_then(|t| serde_json::from_str::<BuildSummary>(&t).ok());
        for rel in summary.iter().flat_map(crate::data::build::recollect_files) {
            if crate::io::check_relative(&rel).is_ok() && from.join(&rel).is_file() {
                copy(&from.join(&rel), &to.join(&rel))?;
            }
        }
        // Figure 3's PNG, drawn again from its SVG by this version.
        if let Ok(svg) = std::fs::read_to_string(from.join("figure3.svg")) {
            let png = to.join("figure3.png");
            let bytes = crate::plot::rasterise(&svg, 2.0).map_err(|e| RunnerError::Plan { path: png.clone(), message: e.to_string() })?;
            crate::io::write_atomic(&png, &bytes).map_err(io(&png))?;
        }
    }
    Ok(out)
}

/// The header, the rows with an `eval_return`, and the last row of a
/// progress.csv: what an export keeps of it, and what a report averages
/// over (so that a grid's report and its export's agree).
pub(crate) fn evaluated_rows(text: &str) -> String {
    let mut lines = text.lines();
    let Some(header) = lines.next() else { return String::new() };
    let col = header.split(',').position(|h| h == "eval_return");
    let rows: Vec<&str> = lines.collect();
    let mut out = format!("{header}\n");
    for (i, row) in rows.iter().enumerate() {
        let evaluated = col.is_some_and(|c| row.split(',').nth(c).is_some_and(|v| !v.is_empty()));
        if evaluated || i + 1 == rows.len() {
            out.push_str(row);
            out.push('\n');
        }
    }
    out
}
