//! The local grid runner: environment by environment, builds the data
//! once, then runs the missing or unfinished cells J at a time (the next
//! environment's cells taking the slots the last ones free), each in a process of its
//! own (`mgail grid cell DIR ID`) that resumes from its checkpoint, with its
//! output in the cell's `log.txt`. A failed cell is recorded and does not
//! stop the others; killing the runner and starting it again finishes with
//! the results of an uninterrupted run.
//!
//! Layout of a grid directory:
//! - `plan.json`: the expanded grid;
//! - `data/<env>/`: each environment's data build;
//! - `cells/<id>/`: a cell's run directory, with `log.txt`, `lock` while a
//!   process runs it, and `FAILED` (its last error) if it failed;
//! - `slurm/`: the job scripts of [`super::slurm::write_slurm`] and their logs.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde::Serialize;

use super::grid::{Cell, Plan};
use super::layout::GridDir;
use crate::data::build::{self, BuildError};
use crate::il::AnyConfig;
use crate::il::offline::{self, OfflineError};
use crate::il::run::{self, RunError};
use crate::run::{Appender, Fixed};

/// Errors of the runner.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum RunnerError {
    #[error("{path}: {message}")]
    Plan { path: PathBuf, message: String },
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Offline(#[from] OfflineError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// A data file's SHA-256 differs from the one a finished cell's
    /// `data.json` records.
    #[error(
        "{} has SHA-256 {now}, but finished cell {cell} ran on a file with {recorded} ({}): the rebuilt data differ from the data \
         the committed cells used (another MuJoCo build or CPU target?); rebuild those cells or run on the machine that made them",
        file.display(),
        data_json.display()
    )]
    DataChanged { file: PathBuf, now: String, recorded: String, cell: String, data_json: PathBuf },
    /// [`run_grid_until`]'s `stop` asked the runner to stop: the cells it
    /// was running were killed (each resumes from its last saved state).
    #[error("{}", stopped_message(.0))]
    Stopped(Vec<String>),
}

fn stopped_message(cells: &[String]) -> String {
    if cells.is_empty() {
        return "stopped before any cell was started".into();
    }
    format!("stopped: the cells that were running ({}) were killed and resume when the grid is run again", cells.join(", "))
}

impl RunnerError {
    /// Whether another live process holds what this one was to write.
    pub fn is_locked(&self) -> bool {
        match self {
            RunnerError::Build(e) => e.is_locked(),
            RunnerError::Run(RunError::Run(crate::run::RunError::Locked(_))) => true,
            RunnerError::Offline(OfflineError::Run(crate::run::RunError::Locked(_))) => true,
            _ => false,
        }
    }
}

/// The exit status of `mgail grid cell` when another process holds the
/// cell (EX_TEMPFAIL): the runner that started it leaves the cell alone.
pub const EXIT_CELL_HELD: i32 = 75;

/// The cells a command acts on: every cell of the plan, or those whose id
/// matches at least one glob pattern (`*`, `?`, `[...]`; case does not
/// matter), e.g. `ant-v5_*_n100_*` for Ant's N = 100 cells. Cell ids spell out the task,
/// the non-expert set, N, K, the method with its λ and ω, and the seed.
#[derive(Debug, Clone, Default)]
pub struct Selection {
    patterns: Vec<glob::Pattern>,
}

impl Selection {
    /// Every cell.
    pub fn all() -> Self {
        Self::default()
    }

    /// The cells of `plan` whose id matches one of `patterns` (every cell if
    /// there are none). A pattern that does not parse, or that matches no
    /// cell of the plan (a typo would otherwise run nothing, quietly), is an
    /// error that names it.
    pub fn new(plan: &Plan, plan_path: &Path, patterns: &[String]) -> Result<Self, RunnerError> {
        let mut parsed = Vec::with_capacity(patterns.len());
        for p in patterns {
            let pattern = glob::Pattern::new(p)
                .map_err(|e| RunnerError::Plan { path: plan_path.to_owned(), message: format!("--only `{p}`: {e}") })?;
            if !plan.cells.iter().any(|c| pattern.matches_with(&c.id, MATCH)) {
                return Err(RunnerError::Plan {
                    path: plan_path.to_owned(),
                    message: format!(
                        "--only `{p}` matches none of the plan's {} cells (ids look like `{}`)",
                        plan.cells.len(),
                        plan.cells.first().map_or("", |c| c.id.as_str())
                    ),
                });
            }
            parsed.push(pattern);
        }
        Ok(Self { patterns: parsed })
    }

    /// Whether `cell` is selected.
    pub fn contains(&self, cell: &Cell) -> bool {
        self.patterns.is_empty() || self.patterns.iter().any(|p| p.matches_with(&cell.id, MATCH))
    }
}

/// Ids are lower case; `Ant-v5_*` selects them too.
const MATCH: glob::MatchOptions =
    glob::MatchOptions { case_sensitive: false, require_literal_separator: false, require_literal_leading_dot: false };

/// The order in which a task's cells are run: seed by seed, and within a
/// seed in the plan's order, so that a grid stopped early has every
/// configuration at the same number of seeds (or one fewer), which is what
/// its report can compare, rather than some configurations at every seed and
/// others at none.
pub fn schedule<'a>(cells: impl IntoIterator<Item = &'a Cell>) -> Vec<&'a Cell> {
    let mut cells: Vec<&Cell> = cells.into_iter().collect();
    cells.sort_by_key(|c| c.config.seed());
    cells
}

/// Reads `DIR/plan.json`.
pub fn load_plan(dir: &Path) -> Result<Plan, RunnerError> {
    let path = GridDir::new(dir).plan();
    let text = std::fs::read_to_string(&path).map_err(|source| RunnerError::Io { path: path.clone(), source })?;
    let plan: Plan = serde_json::from_str(&text).map_err(|e| RunnerError::Plan { path: path.clone(), message: e.to_string() })?;
    if plan.format != super::grid::PLAN_FORMAT {
        return Err(RunnerError::Plan {
            path,
            message: format!("format `{}`; this mgail reads `{}`", plan.format.escape_debug(), super::grid::PLAN_FORMAT),
        });
    }
    // Ids and env names become folder names under the grid: an edited plan
    // must not write outside it.
    let folders = plan.data.keys().chain(plan.cells.iter().map(|c| &c.env_id)).map(|e| ("environment", crate::env::folder_name(e)));
    let names = plan.cells.iter().map(|c| ("cell id", c.id.clone())).chain(folders);
    for (what, name) in names {
        crate::io::check_component(what, &name).map_err(|e| RunnerError::Plan { path: path.clone(), message: e.to_string() })?;
    }
    Ok(plan)
}

/// Runs one cell in this process (what `mgail grid cell` does), and
/// appends the attempt's CPU and wall time to the cell's `usage.csv`
/// (see [`cell_usage`]). While it runs, the attempt keeps its usage so far
/// in `usage-live-PID-T.json` (T: its start, in ns since the epoch, since
/// pids repeat across machines and boots; after its first iteration, then
/// at most every [`LIVE_USAGE_EVERY`]); an attempt killed from outside
/// leaves that file, and the next attempt to end appends it to `usage.csv`
/// as an attempt that did not finish (`ok` = false), so that the cell's
/// compute counts every attempt up to its last record.
pub fn run_cell(dir: &Path, id: &str) -> Result<(), RunnerError> {
    let grid = GridDir::new(dir);
    let plan = load_plan(dir)?;
    let cell = plan
        .cells
        .iter()
        .find(|c| c.id == id)
        .ok_or_else(|| RunnerError::Plan { path: grid.plan(), message: format!("no cell `{id}`") })?;
    let expert = grid.demonstrations(&cell.env_id, cell.n);
    let trajectories = grid.expert_trajectories(&cell.env_id);
    let non_experts = [grid.non_expert(&cell.env_id, cell.non_expert)];
    let files = run::RunFiles { heldout_expert: Some(&trajectories), ..run::RunFiles::new(&expert, &non_experts) };
    let cdir = grid.cell(id);
    let start = std::time::Instant::now();
    let live = live_usage_path(&cdir, &attempt_name());
    let mut last: Option<std::time::Instant> = None;
    // Called after each iteration, with the cell's lock held.
    let mut keep_live = || {
        if last.is_none_or(|t| t.elapsed() >= LIVE_USAGE_EVERY) {
            last = Some(std::time::Instant::now());
            let usage = LiveUsage { cpu_secs: process_cpu_secs(), wall_secs: start.elapsed().as_secs_f64() };
            let text = serde_json::to_string(&usage).expect("plain numbers");
            if let Err(e) = crate::io::write_atomic(&live, text.as_bytes()) {
                eprintln!("mgail: warning: cannot record this attempt's usage in {}: {e}", live.display());
            }
        }
    };
    let result: Result<_, RunnerError> = match &cell.config {
        AnyConfig::Gail(c) => run::run(c, &files, &cdir, &mut |_| keep_live()).map(drop).map_err(Into::into),
        AnyConfig::Offline(c) => offline::run::run(c, &expert, &non_experts, &cdir, &mut |_| keep_live()).map(drop).map_err(Into::into),
    };
    if result.as_ref().is_err_and(RunnerError::is_locked) {
        // Another process's cell: nothing of this attempt is recorded.
        return result;
    }
    let row = UsageRow { cpu_secs: Fixed(process_cpu_secs()), wall_secs: Fixed(start.elapsed().as_secs_f64()), ok: result.is_ok() };
    let written = record_usage(&cdir, &row);
    // The run's own error matters more than the accounting's.
    result?;
    Ok(written?)
}

/// How often a running cell rewrites its `usage-live-PID-T.json`.
pub const LIVE_USAGE_EVERY: Duration = Duration::from_secs(15);

/// An attempt's usage so far, as it keeps it while it runs.
#[derive(Serialize, serde::Deserialize)]
struct LiveUsage {
    cpu_secs: f64,
    wall_secs: f64,
}

/// This process's attempt: `PID-T`, T its start in ns since the epoch.
fn attempt_name() -> String {
    static NAME: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    NAME.get_or_init(|| {
        let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        format!("{}-{t}", std::process::id())
    })
    .clone()
}

/// The live usage file of `attempt` ([`attempt_name`]).
fn live_usage_path(cdir: &Path, attempt: &str) -> PathBuf {
    cdir.join(format!("usage-live-{attempt}.json"))
}

/// Appends `row` (this attempt's) to the cell's `usage.csv`, after the
/// live records of attempts killed from outside (`ok` = false), and
/// removes those records and this attempt's (first, so that no later
/// attempt counts it beside `row`). The killed attempts' records are taken
/// only under the cell's lock, so that a live record is never that of an
/// attempt still running; if another process has the lock now, they wait
/// for a later attempt. A record that cannot be read or removed is
/// skipped with a warning: this attempt's row is written whatever happens
/// to the others'.
fn record_usage(cdir: &Path, row: &UsageRow) -> Result<(), RunError> {
    let own = live_usage_path(cdir, &attempt_name());
    match std::fs::remove_file(&own) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => eprintln!("mgail: warning: cannot remove {}: {e}", own.display()),
        _ => {}
    }
    let mut usage = Appender::open(&cdir.join("usage.csv"), &["cpu_secs", "wall_secs", "ok"])?;
    if let Ok(_lock) = crate::io::DirLock::try_acquire(cdir) {
        let mut stale: Vec<PathBuf> =
            std::fs::read_dir(cdir).map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect()).unwrap_or_default();
        stale.retain(|p| {
            *p != own && p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("usage-live-") && n.ends_with(".json"))
        });
        stale.sort();
        for path in stale {
            let Some(u) = std::fs::read_to_string(&path).ok().and_then(|t| serde_json::from_str::<LiveUsage>(&t).ok()) else {
                eprintln!("mgail: warning: {} is not a usage record; its attempt is not counted", path.display());
                let _ = std::fs::remove_file(&path);
                continue;
            };
            // Removed before it is counted, and counted only by the process
            // that removed it: at worst an attempt is lost, never counted
            // twice.
            match std::fs::remove_file(&path) {
                Ok(()) => usage.append(&UsageRow { cpu_secs: Fixed(u.cpu_secs), wall_secs: Fixed(u.wall_secs), ok: false })?,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => eprintln!("mgail: warning: cannot remove {}: {e}; its attempt is not counted now", path.display()),
            }
        }
    }
    usage.append(row)?;
    Ok(usage.flush()?)
}

/// One attempt at a cell, as `usage.csv` records it.
#[derive(Serialize)]
struct UsageRow {
    cpu_secs: Fixed<3>,
    wall_secs: Fixed<3>,
    ok: bool,
}

/// One attempt at a cell, read back.
#[derive(serde::Deserialize)]
struct UsageEntry {
    cpu_secs: f64,
    wall_secs: f64,
}

/// CPU seconds (user + system, all threads) this process has used.
fn process_cpu_secs() -> f64 {
    // SAFETY: getrusage only writes the struct we pass, which is plain data.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        u
    };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}

/// A cell's compute: (CPU seconds, wall seconds) summed over the attempts
/// in `usage.csv` (an attempt killed from outside counts up to its last
/// live record once a later attempt has ended, see [`run_cell`]), or None
/// if there is none.
pub fn cell_usage(cell_dir: &Path) -> Option<(f64, f64)> {
    let rows: Vec<UsageEntry> = crate::run::read_rows(&cell_dir.join("usage.csv")).ok()?;
    (!rows.is_empty()).then(|| rows.iter().fold((0.0, 0.0), |(c, w), r| (c + r.cpu_secs, w + r.wall_secs)))
}

/// A cell's state on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CellStatus {
    /// Finished: its summary is written.
    Done,
    /// A process holds its lock.
    Running,
    /// Its last attempt failed (see `FAILED` and `log.txt`).
    Failed,
    /// Not started, or stopped before finishing.
    Pending,
}

/// Whether the process named in a cell's `lock` still runs that cell: it
/// exists, is not a zombie, and is an `mgail grid cell` (a reused pid is
/// another program).
fn lock_holder_alive(lock: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(lock) else { return false };
    let Ok(pid) = text.trim().parse::<u32>() else { return false };
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else { return false };
    // The state follows the parenthesised command name.
    let zombie = stat.rsplit_once(')').is_some_and(|(_, rest)| matches!(rest.trim_start().chars().next(), Some('Z' | 'X')));
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
    let args: Vec<&[u8]> = cmdline.split(|&b| b == 0).collect();
    !zombie && args.windows(2).any(|w| w[0] == b"grid" && w[1] == b"cell")
}

/// The state of cell `id` in `dir`.
pub fn cell_status(dir: &Path, id: &str) -> CellStatus {
    let cell = GridDir::new(dir).cell(id);
    if cell.join("summary.json").exists() {
        CellStatus::Done
    } else if crate::io::DirLock::is_held(&cell) || lock_holder_alive(&cell.join("lock")) {
        CellStatus::Running
    } else if cell.join("FAILED").exists() {
        CellStatus::Failed
    } else {
        CellStatus::Pending
    }
}

/// What the observer of [`run_grid`] is told.
#[allow(missing_docs)]
pub enum RunnerEvent<'a> {
    /// An environment's data build starts.
    Data(&'a str),
    /// A data-build event.
    Build(build::BuildEvent<'a>),
    /// An environment's data build failed: its `waiting` cells to run are
    /// not run.
    DataFailed { env: &'a str, error: &'a str, waiting: usize },
    /// The cells of an environment to run, of all of its cells: they join
    /// the queue (the previous environment's last cells may still run).
    Cells { env: &'a str, to_run: usize, total: usize },
    /// A cell's process was started.
    CellStarted { id: &'a str },
    /// A cell ended.
    CellDone { id: &'a str, ok: bool },
    /// A cell was left alone: another live process runs it.
    CellSkipped { id: &'a str },
    /// An environment's data build is held by another live process (another
    /// runner): its `waiting` cells to run are left to that process.
    DataHeld { env: &'a str, error: &'a str, waiting: usize },
}

impl RunnerEvent<'_> {
    /// The line a front end (the CLI, the Python package) shows for this
    /// event of the grid in `dir`, if any: failures, and what is left to
    /// another process.
    pub fn notice(&self, dir: &Path) -> Option<String> {
        match self {
            RunnerEvent::DataFailed { env, error, .. } => Some(format!("data build of {env} failed: {error}; its cells are not run")),
            RunnerEvent::DataHeld { env, error, .. } => {
                Some(format!("data build of {env} is held by another process, its cells are left to it: {error}"))
            }
            RunnerEvent::CellSkipped { id } => Some(format!("cell {id} is running in another process: left to it")),
            RunnerEvent::CellDone { id, ok: false } => Some(format!("cell {id} failed: see {}", GridDir::new(dir).cell_log(id).display())),
            RunnerEvent::Data(_)
            | RunnerEvent::Build(_)
            | RunnerEvent::Cells { .. }
            | RunnerEvent::CellStarted { .. }
            | RunnerEvent::CellDone { ok: true, .. } => None,
        }
    }
}

/// Builds (or resumes) the data build of every environment that has a
/// selected cell.
pub fn build_data(dir: &Path, only: &[String], observer: &mut dyn FnMut(RunnerEvent<'_>)) -> Result<(), RunnerError> {
    let plan = load_plan(dir)?;
    let selection = Selection::new(&plan, &GridDir::new(dir).plan(), only)?;
    for (env, config) in &plan.data {
        if !plan.cells.iter().any(|c| &c.env_id == env && selection.contains(c)) {
            continue;
        }
        observer(RunnerEvent::Data(env));
        build::build(config, &GridDir::new(dir).data(env), &mut |e| observer(RunnerEvent::Build(e)))?;
    }
    Ok(())
}

/// Runs the selected cells environment by environment, in the grid's order:
/// builds (or resumes) the environment's data, then queues each of its
/// selected cells that is not done, in the order of [`schedule`], and runs
/// them `jobs` at a time, by spawning `exe grid cell DIR ID`, so that the
/// first environment's results come in before the last one's data is built.
/// The cores do not wait at the end of an environment: once its last cells
/// are started, the next environment's data build runs (in this process,
/// beside them) and its cells take the slots as they free. An environment
/// without selected cells is left alone, data included. Failed cells are
/// retried once per invocation of the runner. Returns the ids of the cells
/// that failed, and a line for each data build that failed (whose cells
/// were not run).
pub fn run_grid(
    dir: &Path,
    jobs: usize,
    exe: &Path,
    selection: &Selection,
    observer: &mut dyn FnMut(RunnerEvent<'_>),
) -> Result<Vec<String>, RunnerError> {
    run_grid_until(dir, jobs, exe, selection, observer, &mut || false)
}

/// [`run_grid`], asking `stop` before each task's data build and every
/// 200 ms while cells run (for a caller that cannot be killed with its
/// cells, e.g. Python checking for Ctrl-C): when it says so, the running
/// cells are killed and waited for, their locks removed, and the run ends
/// with [`RunnerError::Stopped`]. A data build runs in this process and is
/// not interrupted: the previous task's last cells run on beside it
/// unattended (those that end meanwhile are recorded when it ends), and
/// `stop` is asked again when it ends, before any new cell starts.
pub fn run_grid_until(
    dir: &Path,
    jobs: usize,
    exe: &Path,
    selection: &Selection,
    observer: &mut dyn FnMut(RunnerEvent<'_>),
    stop: &mut dyn FnMut() -> bool,
) -> Result<Vec<String>, RunnerError> {
    let plan = load_plan(dir)?;
    let mut pool = Pool { dir, jobs: jobs.max(1), exe, running: Vec::new(), failed: Vec::new() };
    match run_tasks(dir, &plan, selection, &mut pool, observer, stop) {
        Ok(()) => Ok(pool.failed),
        Err(RunnerError::Stopped(mut stopped)) => {
            stopped.extend(pool.kill(observer));
            Err(RunnerError::Stopped(stopped))
        }
        Err(e) => {
            // A runner that lives on (Python) must not leave its cells
            // running unattended; the CLI's die with it anyway.
            pool.kill(observer);
            Err(e)
        }
    }
}

/// The body of [`run_grid_until`]: each task's data, then its cells into
/// the pool; at the end, the pool's last cells.
fn run_tasks(
    dir: &Path,
    plan: &Plan,
    selection: &Selection,
    pool: &mut Pool<'_>,
    observer: &mut dyn FnMut(RunnerEvent<'_>),
    stop: &mut dyn FnMut() -> bool,
) -> Result<(), RunnerError> {
    for env in &plan.grid.envs {
        let cells = schedule(plan.cells.iter().filter(|c| &c.env_id == env && selection.contains(c)));
        if cells.is_empty() {
            continue;
        }
        // A cell another process runs now stays in the queue: that process
        // may be on its way out (a runner just killed, its cells dying), so
        // the cell's state is looked at again when its turn comes.
        let todo: Vec<&Cell> = cells.iter().copied().filter(|c| cell_status(dir, &c.id) != CellStatus::Done).collect();
        if todo.is_empty() {
            observer(RunnerEvent::Cells { env, to_run: 0, total: cells.len() });
            continue;
        }
        if stop() {
            return Err(RunnerError::Stopped(Vec::new()));
        }
        // The other environments go on when this one's data fail; its
        // cells wait.
        let waiting = todo.len();
        let Some(config) = plan.data.get(env) else {
            let error = format!("{} has no data build for it", GridDir::new(dir).plan().display());
            observer(RunnerEvent::DataFailed { env, error: &error, waiting });
            pool.failed.push(format!("data build of {env}: {error}"));
            continue;
        };
        observer(RunnerEvent::Data(env));
        if let Err(e) = build::build(config, &GridDir::new(dir).data(env), &mut |e| observer(RunnerEvent::Build(e))) {
            let error = e.to_string();
            if e.is_locked() {
                observer(RunnerEvent::DataHeld { env, error: &error, waiting });
                continue;
            }
            observer(RunnerEvent::DataFailed { env, error: &error, waiting });
            pool.failed.push(format!("data build of {env}: {error}"));
            continue;
        }
        if let Err(e) = check_finished_cells_data(dir, &cells) {
            let error = e.to_string();
            observer(RunnerEvent::DataFailed { env, error: &error, waiting });
            pool.failed.push(format!("data of {env}: {error}"));
            continue;
        }
        observer(RunnerEvent::Cells { env, to_run: todo.len(), total: cells.len() });
        pool.run(&todo, false, observer, stop)?;
    }
    pool.run(&[], true, observer, stop)
}

/// The cells a runner has started and not reaped yet, over every task (so
/// that a task's last cells and the next task's first share the slots), and
/// the ids of the cells that failed and the data builds that failed.
struct Pool<'a> {
    dir: &'a Path,
    jobs: usize,
    exe: &'a Path,
    running: Vec<(String, Child)>,
    failed: Vec<String>,
}

impl Pool<'_> {
    /// Starts the cells of `todo` in order, each in a child process whose
    /// output goes to the cell's `log.txt`, as slots free (fewer than `jobs`
    /// running), and records the cells that end. Returns when every cell of
    /// `todo` has been started or found done or held elsewhere, the last
    /// ones still running; with `until_idle`, when none runs any more.
    fn run(
        &mut self,
        todo: &[&Cell],
        until_idle: bool,
        observer: &mut dyn FnMut(RunnerEvent<'_>),
        stop: &mut dyn FnMut() -> bool,
    ) -> Result<(), RunnerError> {
        let mut queue = todo.iter().peekable();
        loop {
            // What ended, and a stop asked, while this process was away (a
            // data build) come before any new cell.
            reap_cells(self.dir, &mut self.running, observer, &mut self.failed);
            if stop() {
                return Err(RunnerError::Stopped(Vec::new()));
            }
            while self.running.len() < self.jobs {
                let Some(cell) = queue.next() else { break };
                match cell_status(self.dir, &cell.id) {
                    CellStatus::Done => {
                        observer(RunnerEvent::CellDone { id: &cell.id, ok: true });
                        continue;
                    }
                    CellStatus::Running => {
                        observer(RunnerEvent::CellSkipped { id: &cell.id });
                        continue;
                    }
                    CellStatus::Failed | CellStatus::Pending => {}
                }
                self.running.push((cell.id.clone(), spawn_cell(self.dir, &cell.id, self.exe)?));
                observer(RunnerEvent::CellStarted { id: &cell.id });
            }
            if queue.peek().is_none() && (!until_idle || self.running.is_empty()) {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// Records the cells that have ended, then kills and waits for the
    /// others and removes their locks (they resume from their last saved
    /// state); returns the ids of those killed.
    fn kill(&mut self, observer: &mut dyn FnMut(RunnerEvent<'_>)) -> Vec<String> {
        reap_cells(self.dir, &mut self.running, observer, &mut self.failed);
        kill_cells(self.dir, std::mem::take(&mut self.running))
    }
}

/// Checks that the data now in the grid are the files its finished cells
/// ran on, by the SHA-256 each cell's `data.json` records: a grid continued
/// on another machine rebuilds its data, which must come out the same (it
/// does, on the same MuJoCo binary and CPU target; see docs/reliability.md),
/// or the new cells would be compared with old ones run on other data.
/// Returns the first difference, naming the cell and the file.
fn check_finished_cells_data(dir: &Path, cells: &[&Cell]) -> Result<(), RunnerError> {
    let grid = GridDir::new(dir);
    let mut hashes: std::collections::BTreeMap<PathBuf, String> = Default::default();
    for cell in cells.iter().filter(|c| cell_status(dir, &c.id) == CellStatus::Done) {
        let path = grid.cell(&cell.id).join("data.json");
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        let json: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| RunnerError::Plan { path: path.clone(), message: e.to_string() })?;
        // Only cells since the run machinery (`files` at the top) are
        // checked: before it, datasets recorded their source checkpoints by
        // absolute path, so their bytes depended on where they were built.
        let Some(files) = json.get("files") else { continue };
        let roles = [
            ("expert", grid.demonstrations(&cell.env_id, cell.n)),
            ("non_expert_1", grid.non_expert(&cell.env_id, cell.non_expert)),
            ("heldout_expert", grid.expert_trajectories(&cell.env_id)),
        ];
        for (role, file) in roles {
            let Some(recorded) = files.pointer(&format!("/{role}/sha256")).and_then(|v| v.as_str()) else { continue };
            if !hashes.contains_key(&file) {
                let hex = crate::io::sha256_file(&file).map_err(|source| RunnerError::Io { path: file.clone(), source })?;
                hashes.insert(file.clone(), hex);
            }
            let now = &hashes[&file];
            if now != recorded {
                return Err(RunnerError::DataChanged {
                    file,
                    now: now.clone(),
                    recorded: recorded.to_owned(),
                    cell: cell.id.clone(),
                    data_json: path,
                });
            }
        }
    }
    Ok(())
}

/// Kills and waits for the cells of `running` and removes their locks
/// (they resume from their last saved state); returns their ids.
fn kill_cells(dir: &Path, running: Vec<(String, Child)>) -> Vec<String> {
    let mut stopped = Vec::new();
    for (id, mut child) in running {
        let _ = child.kill();
        let _ = child.wait();
        let _ = std::fs::remove_file(GridDir::new(dir).cell(&id).join("lock"));
        stopped.push(id);
    }
    stopped
}

/// Starts `exe grid cell DIR ID` with its output appended to the cell's
/// log, and writes the cell's `lock` (the child's pid).
fn spawn_cell(dir: &Path, id: &str, exe: &Path) -> Result<Child, RunnerError> {
    let cdir = GridDir::new(dir).cell(id);
    std::fs::create_dir_all(&cdir).map_err(|source| RunnerError::Io { path: cdir.clone(), source })?;
    let _ = std::fs::remove_file(cdir.join("FAILED"));
    let log_path = GridDir::new(dir).cell_log(id);
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|source| RunnerError::Io { path: log_path.clone(), source })?;
    let err = log.try_clone().map_err(|source| RunnerError::Io { path: log_path.clone(), source })?;
    let mut command = Command::new(exe);
    command.arg("grid").arg("cell").arg(dir).arg(id).stdin(Stdio::null()).stdout(log).stderr(err);
    // A process group of its own: a terminal's Ctrl-C reaches the runner,
    // which stops its cells (the CLI by dying, see below; a runner that
    // lives on by killing them), not the cells directly, which would end
    // them as failed.
    std::os::unix::process::CommandExt::process_group(&mut command, 0);
    // A cell dies with its runner, however the runner is stopped, so
    // that a restarted runner resumes it instead of finding it still
    // running elsewhere.
    // If the runner died between fork and prctl, the parent is no
    // longer the runner: do not start.
    let runner = std::process::id();
    // SAFETY: prctl and getppid are async-signal-safe and touch no
    // memory of ours.
    unsafe {
        std::os::unix::process::CommandExt::pre_exec(&mut command, move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::getppid() as u32 != runner {
                return Err(std::io::Error::other("the runner is gone"));
            }
            Ok(())
        });
    }
    let mut child = command.spawn().map_err(|source| RunnerError::Io { path: exe.to_owned(), source })?;
    if let Err(source) = std::fs::write(cdir.join("lock"), child.id().to_string()) {
        // Not left running unattended.
        let _ = child.kill();
        let _ = child.wait();
        return Err(RunnerError::Io { path: cdir.join("lock"), source });
    }
    Ok(child)
}

/// Removes the cells that have exited from `running`: a cell another
/// runner's process held is reported skipped; one that exited without a
/// `summary.json` gets a `FAILED` marker and joins `failed`.
fn reap_cells(dir: &Path, running: &mut Vec<(String, Child)>, observer: &mut dyn FnMut(RunnerEvent<'_>), failed: &mut Vec<String>) {
    let mut i = 0;
    while i < running.len() {
        let Ok(Some(status)) = running[i].1.try_wait() else {
            i += 1;
            continue;
        };
        let (id, _) = running.swap_remove(i);
        if status.code() == Some(EXIT_CELL_HELD) {
            // Another runner's process started it first.
            observer(RunnerEvent::CellSkipped { id: &id });
            continue;
        }
        let cdir = GridDir::new(dir).cell(&id);
        let _ = std::fs::remove_file(cdir.join("lock"));
        let ok = status.success() && cdir.join("summary.json").exists();
        if !ok {
            let _ = std::fs::write(cdir.join("FAILED"), format!("exit status {status}; see log.txt\n"));
            failed.push(id.clone());
        }
        observer(RunnerEvent::CellDone { id: &id, ok });
    }
}

/// Counts of each state, and an estimate of the time left.
#[derive(Debug, Clone, Serialize)]
pub struct GridStatus {
    /// Cells done.
    pub done: usize,
    /// Cells running.
    pub running: usize,
    /// Cells failed.
    pub failed: Vec<String>,
    /// Cells pending.
    pub pending: usize,
    /// Estimated seconds left with `jobs` parallel cells (None before any
    /// cell is done): each task's cells left of each method times the
    /// median time of the finished cells of that task and method, or else,
    /// the first of these that has finished cells: for an offline method,
    /// the method's in every task, then the task's offline cells (offline
    /// methods differ: a DemoDICE cell takes about 17 times a BC cell); for
    /// an online one, the task's online cells, then the method's in every
    /// task (the simulator's cost is the task's); then that kind's in every
    /// task, all finished cells. A
    /// cell's time is its CPU seconds where `usage.csv` has them (a cell
    /// keeps about one core busy; its wall time runs long whenever the
    /// machine was shared; an attempt killed from outside counts up to its
    /// last live record, see [`run_cell`]),
    /// else its wall time. Cells beyond the machine's cores share them, so
    /// the divisor is `jobs`, at most the cores.
    pub eta_secs: Option<f64>,
    /// The parts of [`GridStatus::eta_secs`] that are a guess: a kind
    /// (`"online"`, `"offline"`) none of whose cells has finished (its time
    /// taken from the other kind's), then each offline method (its name,
    /// e.g. `"demodice"`) none of whose cells has finished in any task
    /// while others of its kind have (offline methods differ 17-fold).
    pub eta_guessed: Vec<&'static str>,
    /// The same counts per task, in the grid's order: (task, done, running,
    /// failed, pending).
    pub per_env: Vec<(String, usize, usize, usize, usize)>,
    /// Each task's data build, in the same order.
    pub data: Vec<DataState>,
}

/// How far a task's data build has got, read from its files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum DataState {
    /// Nothing written yet.
    NotStarted,
    /// Started, not complete.
    Partial {
        /// Expert candidates that have finished training.
        experts_trained: usize,
        /// Expert candidates in all.
        experts: usize,
    },
    /// Complete, with the plan's config ([`build::completed`]).
    Ready,
}

impl std::fmt::Display for DataState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DataState::NotStarted => write!(f, "data not built yet"),
            DataState::Partial { experts_trained, experts } => {
                write!(f, "data partly built ({experts_trained} of {experts} experts trained)")
            }
            DataState::Ready => write!(f, "data ready"),
        }
    }
}

/// The state of `env`'s data build in the grid at `dir`.
pub fn data_state(dir: &Path, env: &str, config: &build::DataBuildConfig) -> DataState {
    let data = GridDir::new(dir).data(env);
    if build::completed(config, &data).is_some() {
        return DataState::Ready;
    }
    if !data.exists() {
        return DataState::NotStarted;
    }
    let trained = config
        .expert_seeds
        .iter()
        .filter(|seed| {
            let csv = std::fs::read_to_string(data.join("experts").join(format!("seed-{seed}")).join("progress.csv")).unwrap_or_default();
            crate::io::last_iteration(&csv) == Some(config.expert.iterations)
        })
        .count();
    DataState::Partial { experts_trained: trained, experts: config.expert_seeds.len() }
}

/// The wall seconds in the last row of a finished cell's progress.csv.
pub fn cell_wall_secs(dir: &Path, id: &str) -> Option<f64> {
    #[derive(serde::Deserialize)]
    struct Row {
        wall_sec: Option<f64>,
    }
    let rows: Vec<Row> = crate::run::read_rows(&GridDir::new(dir).cell(id).join("progress.csv")).ok()?;
    rows.last()?.wall_sec
}

/// The grid's status (`jobs` for the time estimate).
pub fn status(dir: &Path, jobs: usize) -> Result<GridStatus, RunnerError> {
    let plan = load_plan(dir)?;
    let data =
        plan.grid.envs.iter().map(|env| plan.data.get(env).map_or(DataState::NotStarted, |config| data_state(dir, env, config))).collect();
    let mut s = GridStatus {
        done: 0,
        running: 0,
        failed: Vec::new(),
        pending: 0,
        eta_secs: None,
        eta_guessed: Vec::new(),
        per_env: Vec::new(),
        data,
    };
    // Finished cells' times and cells left per group: (task, method,
    // offline).
    type Group = (usize, &'static str, bool);
    type Keep<'a> = dyn Fn(&Group) -> bool + 'a;
    let mut walls: Vec<(Group, f64)> = Vec::new();
    let mut left: std::collections::BTreeMap<Group, usize> = std::collections::BTreeMap::new();
    for env in &plan.grid.envs {
        s.per_env.push((env.clone(), 0, 0, 0, 0));
    }
    for c in &plan.cells {
        let e = plan.grid.envs.iter().position(|x| *x == c.env_id).unwrap_or(0);
        let row = &mut s.per_env[e];
        let m = c.config.method();
        let g: Group = (e, m.name(), m.is_offline());
        match cell_status(dir, &c.id) {
            CellStatus::Done => {
                s.done += 1;
                row.1 += 1;
                let cpu = cell_usage(&GridDir::new(dir).cell(&c.id)).map(|(cpu, _)| cpu);
                if let Some(t) = cpu.or_else(|| cell_wall_secs(dir, &c.id)) {
                    walls.push((g, t));
                }
            }
            CellStatus::Running => {
                s.running += 1;
                row.2 += 1;
                *left.entry(g).or_default() += 1;
            }
            CellStatus::Failed => {
                s.failed.push(c.id.clone());
                row.3 += 1;
                *left.entry(g).or_default() += 1;
            }
            CellStatus::Pending => {
                s.pending += 1;
                row.4 += 1;
                *left.entry(g).or_default() += 1;
            }
        }
    }
    if !walls.is_empty() {
        use crate::eval::median;
        let mut guessed = Vec::new();
        let total: f64 = left
            .iter()
            .map(|(&(e, m, off), &n)| {
                let (method, task): (&Keep<'_>, &Keep<'_>) = (&|g| g.1 == m, &|g| g.0 == e && g.2 == off);
                // Offline methods differ more than tasks do (BC to DemoDICE
                // 17-fold); online methods less (the simulator's cost is
                // the task's), so their task comes first.
                let (second, third) = if off { (method, task) } else { (task, method) };
                let like: [&Keep<'_>; 5] = [&|g| g.0 == e && g.1 == m, second, third, &|g| g.2 == off, &|_| true];
                let t = like
                    .iter()
                    .map(|keep| walls.iter().filter(|w| keep(&w.0)).map(|w| w.1).collect::<Vec<f64>>())
                    .find(|v| !v.is_empty())
                    .map_or(0.0, median);
                let kind = if off { "offline" } else { "online" };
                let guess =
                    if !walls.iter().any(|w| w.0.2 == off) { Some(kind) } else { (off && !walls.iter().any(|w| w.0.1 == m)).then_some(m) };
                if let Some(g) = guess.filter(|g| !guessed.contains(g)) {
                    guessed.push(g);
                }
                n as f64 * t
            })
            .sum();
        // The kinds first, then the methods (by name).
        guessed.sort_by_key(|g| !matches!(*g, "online" | "offline"));
        s.eta_guessed = guessed;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        // `+ 0.0`: an empty sum is −0.0 ("-0 min left").
        s.eta_secs = Some(total / jobs.clamp(1, cores.max(1)) as f64 + 0.0);
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reproduction_plan() -> Plan {
        committed_plan("reproduction")
    }

    fn committed_plan(name: &str) -> Plan {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("grids/{name}.toml"));
        let grid: super::super::grid::Grid = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        grid.plan().unwrap()
    }

    /// Marks `cells` finished in `dir`, each with its CPU seconds.
    fn finish(dir: &Path, cells: &[(&Cell, f64)]) {
        for (c, cpu) in cells {
            let cd = dir.join("cells").join(&c.id);
            std::fs::create_dir_all(&cd).unwrap();
            std::fs::write(cd.join("summary.json"), "{}").unwrap();
            std::fs::write(cd.join("progress.csv"), "iteration,wall_sec\n1,900\n").unwrap();
            std::fs::write(cd.join("usage.csv"), format!("cpu_secs,wall_secs,ok\n{cpu},900,true\n")).unwrap();
        }
    }

    /// Methods differ in cost: each method's cells left take its own
    /// finished cells' median, in the task or else in any task, before the
    /// task's cells of the same kind and then that kind's anywhere.
    #[test]
    fn time_left_is_per_method() {
        let dir = std::env::temp_dir().join(format!("mgail-eta-methods-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let plan = committed_plan("baselines");
        std::fs::write(dir.join("plan.json"), serde_json::to_string(&plan).unwrap()).unwrap();
        let method = |c: &Cell| c.config.method().name();
        let first = |env: &str, m: &str| plan.cells.iter().find(|c| c.env_id == env && method(c) == m).unwrap();
        let finished = [(first("Hopper-v5", "bc"), 50.0), (first("Hopper-v5", "demodice"), 900.0), (first("Hopper-v5", "gail"), 200.0)];
        // With only an online cell finished, the offline cells' time is a
        // guess, and said to be.
        finish(&dir, &finished[2..]);
        assert_eq!(status(&dir, 1).unwrap().eta_guessed, vec!["offline"]);
        // With BC's too, every other offline method's time is BC's guess.
        finish(&dir, &finished[..1]);
        assert_eq!(status(&dir, 1).unwrap().eta_guessed, vec!["bc-all", "demodice", "dwbc", "isw-bc"]);
        finish(&dir, &finished);
        let s = status(&dir, 1).unwrap();
        assert_eq!(s.done, 3);
        assert_eq!(s.eta_guessed, vec!["bc-all", "dwbc", "isw-bc"]);
        let expected: f64 = plan
            .cells
            .iter()
            .filter(|c| !finished.iter().any(|(f, _)| f.id == c.id))
            .map(|c| match (method(c), c.config.method().is_offline(), c.env_id.as_str()) {
                ("bc", ..) => 50.0,
                ("demodice", ..) => 900.0,
                // BC-all, DWBC, ISW-BC: the offline cells' median.
                (_, true, _) => 475.0,
                // The online methods: GAIL's one cell.
                (_, false, _) => 200.0,
            })
            .sum();
        assert_eq!(s.eta_secs, Some(expected));
        // A method's own cells in the task come before its cells elsewhere,
        // and a task's offline cells before those of other tasks.
        let walker = first("Walker2d-v5", "demodice");
        finish(&dir, &[(walker, 1500.0)]);
        let expected: f64 = plan
            .cells
            .iter()
            .filter(|c| !finished.iter().any(|(f, _)| f.id == c.id) && c.id != walker.id)
            .map(|c| match (method(c), c.config.method().is_offline(), c.env_id.as_str()) {
                ("bc", ..) => 50.0,
                ("demodice", _, "Hopper-v5") => 900.0,
                ("demodice", _, "Walker2d-v5") => 1500.0,
                // HalfCheetah's: DemoDICE's median in the other tasks.
                ("demodice", ..) => 1200.0,
                (_, true, "Hopper-v5") => 475.0,
                (_, true, "Walker2d-v5") => 1500.0,
                // HalfCheetah's other offline cells: all offline cells'.
                (_, true, _) => 900.0,
                (_, false, _) => 200.0,
            })
            .sum();
        assert_eq!(status(&dir, 1).unwrap().eta_secs, Some(expected));
        // Online cells: the task's online cells before the method's in
        // other tasks.
        let (walker_gail, hopper_ugail) = (first("Walker2d-v5", "gail"), first("Hopper-v5", "u-gail"));
        finish(&dir, &[(walker_gail, 1000.0), (hopper_ugail, 250.0)]);
        let done = [finished[0].0, finished[1].0, finished[2].0, walker, walker_gail, hopper_ugail];
        let online: f64 = plan
            .cells
            .iter()
            .filter(|c| !c.config.method().is_offline() && !done.iter().any(|d| d.id == c.id))
            .map(|c| match (method(c), c.env_id.as_str()) {
                ("gail", "Hopper-v5") => 200.0,
                ("u-gail", "Hopper-v5") => 250.0,
                (_, "Hopper-v5") => 225.0,
                // Walker2d's U-GAIL: the task's GAIL cell, not Hopper's U-GAIL.
                (_, "Walker2d-v5") => 1000.0,
                // HalfCheetah has none: the method's elsewhere, else all online.
                ("gail", _) => 600.0,
                ("u-gail", _) => 250.0,
                _ => 250.0,
            })
            .sum();
        let offline_before: f64 = expected
            - plan.cells.iter().filter(|c| !c.config.method().is_offline() && !done[..4].iter().any(|d| d.id == c.id)).count() as f64
                * 200.0;
        assert_eq!(status(&dir, 1).unwrap().eta_secs, Some(offline_before + online));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn selections_match_cell_ids_and_reject_patterns_that_select_nothing() {
        let plan = reproduction_plan();
        let path = Path::new("g/plan.json");
        let count = |patterns: &[&str]| {
            let patterns: Vec<String> = patterns.iter().map(|p| p.to_string()).collect();
            let s = Selection::new(&plan, path, &patterns).unwrap();
            plan.cells.iter().filter(|c| s.contains(c)).count()
        };
        assert_eq!(count(&[]), 360);
        assert_eq!(count(&["ant-v5_*_n100_*"]), 45);
        assert_eq!(count(&["Ant-v5_*_N100_*"]), 45);
        assert_eq!(count(&["walker2d-v5_ne50_n100_*"]), 25);
        assert_eq!(count(&["*_s[0-2]_*"]), 216);
        // Any match selects; overlapping patterns do not count twice.
        assert_eq!(count(&["ant-v5_*", "*_mgail_*"]), 90 + 60);
        let e = Selection::new(&plan, path, &["ant_*".to_string()]).unwrap_err().to_string();
        assert!(e.contains("g/plan.json") && e.contains("`ant_*` matches none of the plan's 360 cells"), "{e}");
        let e = Selection::new(&plan, path, &["ant-v5_[".to_string()]).unwrap_err().to_string();
        assert!(e.contains("--only `ant-v5_[`"), "{e}");
    }

    /// A killed attempt's live record joins `usage.csv` when a later
    /// attempt ends, under the cell's lock only; this attempt's own record
    /// is never counted beside its row; a damaged one is dropped with a
    /// warning.
    #[test]
    fn killed_attempts_count_up_to_their_live_record() {
        let cdir = std::env::temp_dir().join(format!("mgail-live-usage-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&cdir);
        std::fs::create_dir_all(&cdir).unwrap();
        let own = live_usage_path(&cdir, &attempt_name());
        let write_own = || std::fs::write(&own, r#"{"cpu_secs": 1.0, "wall_secs": 1.0}"#).unwrap();
        write_own();
        // Other attempts: the same pid at other times too (pids repeat).
        // The records join in the order of their names: the others' names
        // sort after any pid's (at most 7 digits, below 4194305), so the
        // expected order does not depend on this process's pid.
        let pid = std::process::id();
        let (a, b, bad) =
            (live_usage_path(&cdir, &format!("{pid}-1")), live_usage_path(&cdir, "9999998-7"), live_usage_path(&cdir, "9999999-7"));
        std::fs::write(&a, r#"{"cpu_secs": 12.5, "wall_secs": 30.0}"#).unwrap();
        std::fs::write(&b, r#"{"cpu_secs": 7.25, "wall_secs": 9.0}"#).unwrap();
        std::fs::write(&bad, "{\"cpu_se").unwrap();
        let row = |cpu: f64| UsageRow { cpu_secs: Fixed(cpu), wall_secs: Fixed(2.0), ok: true };
        // Another process's lock: the live records are left for later.
        {
            let _held = crate::io::DirLock::try_acquire(&cdir).unwrap();
            record_usage(&cdir, &row(3.0)).unwrap();
        }
        let usage = std::fs::read_to_string(cdir.join("usage.csv")).unwrap();
        assert_eq!(usage, "cpu_secs,wall_secs,ok\n3.000,2.000,true\n");
        assert!(a.exists() && b.exists() && bad.exists() && !own.exists());
        // The lock free: the others are counted, this attempt's is not.
        write_own();
        record_usage(&cdir, &row(4.0)).unwrap();
        let usage = std::fs::read_to_string(cdir.join("usage.csv")).unwrap();
        assert_eq!(usage, "cpu_secs,wall_secs,ok\n3.000,2.000,true\n12.500,30.000,false\n7.250,9.000,false\n4.000,2.000,true\n");
        assert!(!a.exists() && !b.exists() && !bad.exists() && !own.exists());
        assert_eq!(cell_usage(&cdir), Some((3.0 + 12.5 + 7.25 + 4.0, 2.0 + 30.0 + 9.0 + 2.0)));
        std::fs::remove_dir_all(&cdir).unwrap();
    }

    /// The estimate takes each task's median CPU seconds per finished cell
    /// (not the wall time of cells that ran on a shared machine), and the
    /// median of all finished cells for a task with none.
    #[test]
    fn time_left_comes_from_the_cells_cpu_seconds() {
        let dir = std::env::temp_dir().join(format!("mgail-eta-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let plan = reproduction_plan();
        std::fs::write(dir.join("plan.json"), serde_json::to_string(&plan).unwrap()).unwrap();
        let of = |env: &str, k: usize| plan.cells.iter().filter(|c| c.env_id == env).take(k).cloned().collect::<Vec<Cell>>();
        let (hopper, ant) = (of("Hopper-v5", 3), of("Ant-v5", 2));
        // Hopper's: CPU seconds, wall times of a shared machine far above them.
        // Ant's: one with CPU seconds, one with only its wall time.
        let finished =
            [(&hopper[0], Some(100.0)), (&hopper[1], Some(120.0)), (&hopper[2], Some(400.0)), (&ant[0], Some(300.0)), (&ant[1], None)];
        for (c, cpu) in finished {
            let cd = dir.join("cells").join(&c.id);
            std::fs::create_dir_all(&cd).unwrap();
            std::fs::write(cd.join("summary.json"), "{}").unwrap();
            std::fs::write(cd.join("progress.csv"), "iteration,wall_sec\n1,900\n").unwrap();
            if let Some(cpu) = cpu {
                std::fs::write(cd.join("usage.csv"), format!("cpu_secs,wall_secs,ok\n{cpu},900,true\n")).unwrap();
            }
        }
        let s = status(&dir, 1).unwrap();
        assert_eq!((s.done, s.pending), (5, 355));
        // Hopper's left at its median 120 s, Ant's at (300 + 900) / 2, the
        // other tasks' at the median of all five, 300 s.
        let left = |env: &str, done: usize| (plan.cells.iter().filter(|c| c.env_id == env).count() - done) as f64;
        let expected =
            left("Hopper-v5", 3) * 120.0 + left("Ant-v5", 2) * 600.0 + (left("HalfCheetah-v5", 0) + left("Walker2d-v5", 0)) * 300.0;
        assert_eq!(s.eta_secs, Some(expected));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_task_runs_seed_by_seed_in_plan_order_within_a_seed() {
        let plan = reproduction_plan();
        let hopper: Vec<&Cell> = plan.cells.iter().filter(|c| c.env_id == "Hopper-v5").collect();
        let order = schedule(hopper.iter().copied());
        assert_eq!(order.len(), hopper.len());
        // The first 18 are every configuration of the task at seed 0.
        assert!(order[..18].iter().all(|c| c.config.seed() == 0));
        assert!(order.windows(2).all(|w| w[0].config.seed() <= w[1].config.seed()));
        for seed in 0..5 {
            let of_seed = |cells: &[&Cell]| cells.iter().filter(|c| c.config.seed() == seed).map(|c| c.id.clone()).collect::<Vec<_>>();
            assert_eq!(of_seed(&order), of_seed(&hopper));
        }
    }
}
