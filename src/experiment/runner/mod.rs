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

mod cell;
mod status;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

pub use cell::{LIVE_USAGE_EVERY, cell_usage, run_cell};
pub use status::{CellStatus, DataState, GridStatus, cell_status, cell_wall_secs, data_state, status};

use super::grid::{Cell, Plan};
use super::layout::GridDir;
use crate::data::build::{self, BuildError};
use crate::il::offline::OfflineError;
use crate::il::run::RunError;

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

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    pub(super) fn reproduction_plan() -> Plan {
        committed_plan("reproduction")
    }

    pub(super) fn committed_plan(name: &str) -> Plan {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("grids/{name}.toml"));
        let grid: crate::experiment::grid::Grid = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        grid.plan().unwrap()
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
