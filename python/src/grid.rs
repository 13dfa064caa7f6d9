//! Grids from Python: plan, run, status, export, report, and the report's
//! model as plain data (dicts and lists) for pandas and notebooks. The same
//! library calls as `mgail grid plan|run|status|export` and `mgail report`,
//! so the same files and numbers.
//!
//! `grid_run` runs each cell in a process of its own, as the CLI does: the
//! `mgail` command-line program (`mgail_bin`, else `MGAIL_BIN`, else
//! `mgail` on `PATH`), which `cargo install --path .` or the README's build
//! puts there.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use mgail::experiment::runner::RunnerEvent;
use mgail::experiment::{export, grid, layout::GridDir, report, runner};
use pyo3::prelude::*;

use crate::value_error;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(grid_plan, m)?)?;
    m.add_function(wrap_pyfunction!(grid_run, m)?)?;
    m.add_function(wrap_pyfunction!(grid_status, m)?)?;
    m.add_function(wrap_pyfunction!(grid_export, m)?)?;
    m.add_function(wrap_pyfunction!(grid_report, m)?)?;
    m.add_function(wrap_pyfunction!(grid_results, m)?)?;
    Ok(())
}

/// A serialisable value as Python data (through JSON: dicts, lists,
/// floats, strings, None).
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(value_error)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Plans the grid file `grid` into the folder `out` (`out/plan.json`) and
/// returns the plan: `{"grid": …, "data": {env: build config}, "cells":
/// [{"id", "env_id", "non_expert", "n", "config"}, …]}`.
#[pyfunction]
fn grid_plan<'py>(py: Python<'py>, grid: PathBuf, out: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let (_, plan) = py.detach(|| grid::plan_file(&grid, &out)).map_err(value_error)?;
    to_python(py, &plan)
}

/// The `mgail` program that runs a cell (`mgail grid cell DIR ID`).
fn mgail_program(given: Option<PathBuf>) -> PyResult<PathBuf> {
    let given = given.map(|p| ("mgail_bin", p)).or_else(|| std::env::var_os("MGAIL_BIN").map(|p| ("MGAIL_BIN", PathBuf::from(p))));
    if let Some((from, p)) = given {
        return if p.is_file() { Ok(p) } else { Err(value_error(format!("{from} = {}: no such file", p.display()))) };
    }
    std::env::var_os("PATH").iter().flat_map(std::env::split_paths).map(|d| d.join("mgail")).find(|p| p.is_file()).ok_or_else(|| {
        value_error(
            "grid_run runs each cell with the mgail program, which is not on PATH: build it (`cargo build --release`, \
                 then target/release/mgail) and pass mgail_bin= or set MGAIL_BIN",
        )
    })
}

/// Runs the grid planned in `dir` (every cell not done, or those whose id
/// matches one of the glob patterns `only`), `jobs` cells at a time
/// (default: the machine's cores), each in its own `mgail grid cell`
/// process, resuming whatever an earlier run left, with a progress bar of
/// cells on a terminal (`progress`). Returns the ids of the cells that
/// failed (each with a `log.txt` in its folder), and a line for each data
/// build that failed; raises only for what stops the whole run (no plan, a
/// pattern that matches no cell, no mgail program). Ctrl-C kills the
/// running cells (they resume from their last saved state next time) and
/// raises KeyboardInterrupt (from the main thread, where Python sees
/// signals); a data build is not interrupted (the previous task's last
/// cells run on beside it), the stop comes when it ends.
#[pyfunction]
#[pyo3(signature = (dir, jobs=None, only=None, mgail_bin=None, progress=None))]
fn grid_run(
    py: Python<'_>,
    dir: PathBuf,
    jobs: Option<usize>,
    only: Option<Vec<String>>,
    mgail_bin: Option<PathBuf>,
    progress: Option<bool>,
) -> PyResult<Vec<String>> {
    use std::io::IsTerminal;
    if jobs == Some(0) {
        return Err(value_error("jobs must be at least 1"));
    }
    let exe = mgail_program(mgail_bin)?;
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let show = progress.unwrap_or_else(|| std::io::stderr().is_terminal());
    let mut interrupt: Option<PyErr> = None;
    let result = py.detach(|| {
        let plan = runner::load_plan(&dir)?;
        let selection = runner::Selection::new(&plan, &GridDir::new(&dir).plan(), &only.unwrap_or_default())?;
        // Every selected cell not done yet, over all tasks, so that the ETA
        // is the grid's.
        let left =
            plan.cells.iter().filter(|c| selection.contains(c) && runner::cell_status(&dir, &c.id) != runner::CellStatus::Done).count();
        let bar = show.then(|| {
            let bar = ProgressBar::new(left as u64);
            bar.set_style(
                ProgressStyle::with_template("{bar:30} {pos}/{len} cells [{elapsed_precise} < {eta_precise}] {msg}")
                    .expect("valid template"),
            );
            bar.enable_steady_tick(std::time::Duration::from_secs(1));
            bar
        });
        let mut observe = |event: RunnerEvent<'_>| {
            match &event {
                RunnerEvent::Data(env) => bar.iter().for_each(|b| b.set_message(format!("building data for {env}"))),
                RunnerEvent::Cells { env, .. } => bar.iter().for_each(|b| b.set_message((*env).to_owned())),
                RunnerEvent::CellDone { .. } | RunnerEvent::CellSkipped { .. } => bar.iter().for_each(|b| b.inc(1)),
                // Those cells are not run by this call.
                RunnerEvent::DataFailed { waiting, .. } | RunnerEvent::DataHeld { waiting, .. } => {
                    bar.iter().for_each(|b| b.set_length(b.length().unwrap_or(0).saturating_sub(*waiting as u64)))
                }
                _ => {}
            }
            // What the CLI prints, above the bar (or on stderr without one).
            if let Some(line) = event.notice(&dir) {
                match &bar {
                    Some(bar) => bar.println(line),
                    None => eprintln!("mgail: {line}"),
                }
            }
        };
        let mut stop = || Python::attach(|py| py.check_signals()).map_err(|e| interrupt = Some(e)).is_err();
        let result = runner::run_grid_until(&dir, jobs, &exe, &selection, &mut observe, &mut stop);
        if let Some(bar) = bar {
            bar.finish_and_clear();
        }
        result
    });
    match (result, interrupt) {
        (Err(runner::RunnerError::Stopped(_)), Some(e)) => Err(e),
        (result, _) => result.map_err(value_error),
    }
}

/// The grid's state: `{"done", "running", "failed": [ids], "pending",
/// "eta_secs", "eta_guessed": [kinds and offline methods], "per_env": [[env, done, running,
/// failed, pending], …],
/// "data": [state per env]}`, the estimate for `jobs` cells at a time.
#[pyfunction]
#[pyo3(signature = (dir, jobs=1))]
fn grid_status<'py>(py: Python<'py>, dir: PathBuf, jobs: usize) -> PyResult<Bound<'py, PyAny>> {
    let s = py.detach(|| runner::status(&dir, jobs.max(1))).map_err(value_error)?;
    to_python(py, &s)
}

/// Copies what reports read (and with `final_policies` each cell's last
/// policy) into `out`, as `mgail grid export`; returns `{"cells",
/// "missing", "without_policy"}`.
#[pyfunction]
#[pyo3(signature = (dir, out, all_rows=false, final_policies=false))]
fn grid_export<'py>(py: Python<'py>, dir: PathBuf, out: PathBuf, all_rows: bool, final_policies: bool) -> PyResult<Bound<'py, PyAny>> {
    let options = export::ExportOptions { all_rows, final_policy: final_policies };
    let e = py.detach(|| export::export(&dir, &out, options)).map_err(value_error)?;
    to_python(py, &serde_json::json!({ "cells": e.cells, "missing": e.missing, "without_policy": e.without_policy }))
}

/// Writes the report of the grid (or export) in `dir` into `out`
/// (`report.md`, `tables.tex`, the figures), as `mgail report`; returns
/// `{"done", "missing": [ids], "damaged": [[id, why]], "files": [paths]}`.
#[pyfunction]
fn grid_report<'py>(py: Python<'py>, dir: PathBuf, out: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let r = py
        .detach(|| -> Result<report::Report, String> {
            let plan = runner::load_plan(&dir).map_err(|e| e.to_string())?;
            report::report(&dir, &plan, &out).map_err(|e| e.to_string())
        })
        .map_err(value_error)?;
    let files: Vec<String> = r.files.iter().map(|p| p.display().to_string()).collect();
    to_python(py, &serde_json::json!({ "done": r.done, "missing": r.missing, "damaged": r.damaged, "files": files }))
}

/// The report's model of the grid (or export) in `dir`, as data: `rows`
/// (task, non-expert set, N, K) of `cells` (method, λ, ω) with each
/// column's per-seed `runs` (`total`, `final_`, `final_eval`, `heldout_acc`,
/// `cpu_secs`, …), its `stats` (mean, SE, bootstrap interval, IQM, p
/// against GAIL) and its comparison with GAIL; the aggregates, the
/// compute per cell, and the missing and damaged cells. Nothing is written.
#[pyfunction]
fn grid_results<'py>(py: Python<'py>, dir: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let model = py.detach(|| load_model(&dir)).map_err(value_error)?;
    to_python(py, &model)
}

fn load_model(dir: &Path) -> Result<report::ReportModel, String> {
    let plan = runner::load_plan(dir).map_err(|e| e.to_string())?;
    report::load(dir, &plan).map_err(|e| e.to_string())
}
