//! What a grid directory holds now: each cell's state, each task's data
//! build, and an estimate of the time left (`mgail grid status`).

use std::path::Path;

use serde::Serialize;

use super::{RunnerError, cell_usage, load_plan};
use crate::data::build;
use crate::experiment::layout::GridDir;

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
    /// last live record, see [`run_cell`](super::run_cell)),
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
    use crate::experiment::grid::Cell;
    use crate::experiment::runner::tests::{committed_plan, reproduction_plan};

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
}
