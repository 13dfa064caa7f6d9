//! One cell's attempt in this process (`mgail grid cell`), and the CPU and
//! wall time each attempt adds to the cell's `usage.csv`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Serialize;

use super::{RunnerError, load_plan};
use crate::experiment::layout::GridDir;
use crate::il::AnyConfig;
use crate::il::offline;
use crate::il::run::{self, RunError};
use crate::run::{Appender, Fixed};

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

#[cfg(test)]
mod tests {
    use super::*;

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
}
