//! Grids end to end on a tiny Pendulum grid: plan, run two cells at a time,
//! the same numbers as a direct run and after the runner is killed and
//! restarted, nothing redone on a rerun, a failed cell reported without
//! stopping the others; with an offline method beside GAIL, plan, run,
//! report and export.

mod common;

use std::path::Path;
use std::process::Command;

use common::TempDir;
use mgail::experiment::layout::GridDir;

/// The tiny Pendulum grid (GAIL and M-GAIL, 2 seeds, 4 cells), shared with
/// the Python tests (python/tests/test_grid.py).
const GRID: &str = include_str!("fixtures/tiny-grid.toml");

fn mgail(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mgail")).args(args).arg(dir).output().unwrap()
}

fn deterministic(path: &Path) -> Vec<String> {
    common::without_timings(path)
}

fn plan_ids(dir: &Path) -> Vec<String> {
    mgail::experiment::runner::load_plan(dir).map(|p| p.cells.into_iter().map(|c| c.id).collect()).unwrap_or_default()
}

#[test]
fn a_tiny_grid_runs_to_the_numbers_of_direct_runs() {
    let root = std::env::temp_dir().join(format!("mgail-grid-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let grid_file = root.join("tiny.toml");
    std::fs::write(&grid_file, GRID).unwrap();
    let dir = root.join("grid");
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "plan"]).arg(&grid_file).arg("--out").arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("4 cells"));
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(status.contains("  Pendulum-v1: 0 done, 0 running, 0 failed, 4 pending; data not built yet\n"), "{status}");

    // A pattern that selects nothing is an error naming it; a slice runs
    // only its cells (ids are lower case, patterns match either case); the
    // full run then does the rest.
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--only", "hopper*"]).arg(&dir).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("`hopper*` matches none"));
    let out =
        Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--jobs", "2", "--only", "*_S1_*"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(status.starts_with("2 done, 0 running, 0 failed, 2 pending"), "{status}");
    for id in plan_ids(&dir) {
        assert_eq!(dir.join("cells").join(&id).join("summary.json").exists(), id.contains("_s1_"), "{id}");
    }
    // Issue #16 item 9: data that differ from what a finished cell ran on
    // (as a rebuild on another machine could) stop the task, naming the
    // cell and the file, and run none of its cells.
    let done = plan_ids(&dir).into_iter().find(|id| id.contains("_s1_")).unwrap();
    let data_json = dir.join("cells").join(&done).join("data.json");
    let recorded = std::fs::read_to_string(&data_json).unwrap();
    let expert_sha = recorded.split("\"sha256\": \"").nth(1).unwrap().split('"').next().unwrap().to_owned();
    std::fs::write(&data_json, recorded.replace(&expert_sha, &"0".repeat(64))).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--jobs", "2"]).arg(&dir).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains(&done) && err.contains("rebuilt data differ"), "{err}");
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(status.starts_with("2 done, 0 running, 0 failed, 2 pending"), "{status}");
    std::fs::write(&data_json, recorded).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--jobs", "2"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(status.starts_with("4 done, 0 running, 0 failed, 0 pending"), "{status}");

    // Every cell equals a direct run of its config on the same data.
    let plan = mgail::experiment::runner::load_plan(&dir).unwrap();
    let data = dir.join("data/Pendulum-v1");
    for cell in &plan.cells {
        let direct = root.join(format!("direct-{}", cell.id));
        mgail::il::run::run(
            cell.config.gail().expect("a GAIL-family cell"),
            &mgail::il::run::RunFiles::new(&data.join("expert-N200.npz"), &[data.join("non-expert-50.npz")]),
            &direct,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(
            deterministic(&dir.join("cells").join(&cell.id).join("progress.csv")),
            deterministic(&direct.join("progress.csv")),
            "{}",
            cell.id
        );
    }

    // Killed at two moments (during the data build, then during the cells)
    // and started again, a runner finishes with the same numbers.
    let killed = root.join("killed");
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "plan"]).arg(&grid_file).arg("--out").arg(&killed).output().unwrap();
    assert!(out.status.success());
    // A cell has done an iteration and kept its usage so far.
    let cell_started = |d: &Path| {
        plan_ids(d).iter().any(|id| {
            std::fs::read_dir(d.join("cells").join(id))
                .is_ok_and(|mut entries| entries.any(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().starts_with("usage-live-"))))
        })
    };
    for stop_when in [0, 1] {
        let mut runner = Command::new(env!("CARGO_BIN_EXE_mgail"))
            .args(["grid", "run", "--jobs", "2"])
            .arg(&killed)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        let mut due = false;
        while t0.elapsed().as_secs() < 120 && !due {
            due = if stop_when == 0 { killed.join("data/Pendulum-v1/experts").exists() } else { cell_started(&killed) };
            assert!(runner.try_wait().unwrap().is_none() || due, "the runner ended before it could be killed (stop {stop_when})");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert!(due, "stop {stop_when} never came");
        runner.kill().unwrap();
        runner.wait().unwrap();
        // Its cells go with it (once the system has reaped them).
        let t0 = std::time::Instant::now();
        let mut status = String::new();
        while t0.elapsed().as_secs() < 10 {
            status = String::from_utf8_lossy(&mgail(&["grid", "status"], &killed).stdout).into_owned();
            if status.contains(" 0 running") {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        assert!(status.contains(" 0 running"), "{status}");
        if stop_when == 0 {
            assert!(status.contains("; data partly built ("), "{status}");
        }
    }
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--jobs", "2"]).arg(&killed).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut killed_attempts = 0;
    for cell in &plan.cells {
        assert_eq!(
            deterministic(&killed.join("cells").join(&cell.id).join("progress.csv")),
            deterministic(&dir.join("cells").join(&cell.id).join("progress.csv")),
            "{} after kills",
            cell.id
        );
        // Every attempt is counted, a killed one up to its live record,
        // and no live record is left behind.
        let cdir = killed.join("cells").join(&cell.id);
        let attempts = std::fs::read_to_string(cdir.join("usage.csv")).unwrap();
        assert!(attempts.ends_with(",true\n"), "{attempts}");
        assert!(attempts.lines().skip(1).all(|l| l.split(',').next().unwrap().parse::<f64>().unwrap() > 0.0), "{attempts}");
        let live: Vec<_> = std::fs::read_dir(&cdir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("usage-live-"))
            .collect();
        assert!(live.is_empty(), "{live:?}");
        killed_attempts += attempts.lines().filter(|l| l.ends_with(",false")).count();
    }
    // The runner was killed after a cell had kept its usage: that attempt counts.
    assert!(killed_attempts >= 1, "no killed attempt was counted");

    // Each cell recorded the CPU and wall time of its one attempt.
    for cell in &plan.cells {
        let cdir = dir.join("cells").join(&cell.id);
        let (cpu, wall) = mgail::experiment::runner::cell_usage(&cdir).expect("usage.csv");
        // Two workers and two update threads: at most a few cores' worth.
        assert!(cpu > 0.0 && wall > 0.0 && cpu < 4.0 * wall + 0.5, "{} {cpu} {wall}", cell.id);
        let attempts = std::fs::read_to_string(cdir.join("usage.csv")).unwrap();
        assert_eq!(attempts.lines().count(), 2, "a header and one attempt:\n{attempts}");
        assert!(attempts.ends_with(",true\n"), "{attempts}");
    }

    // The report: both tables, intervals, tests against GAIL, a figure.
    let rep = root.join("report");
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).arg("report").arg(&dir).arg("--out").arg(&rep).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    for needle in [
        "## Total return",
        "## Final return",
        "GAIL",
        "M-GAIL λ=0.5",
        "p vs GAIL",
        "p vs M-GAIL",
        "95 % CI",
        "## Final return: 95 % bootstrap interval",
        "leads",
        "curves-pendulum-v1-ne50-n200-k300.svg",
        "CPU h/run",
        "## Compute per cell",
        "CPU-hours over the 4 that recorded it",
    ] {
        assert!(md.contains(needle), "report lacks `{needle}`:\n{md}");
    }
    assert!(md.contains("**"), "the best two are in bold");
    for cell in &plan.cells {
        assert!(md.contains(&format!("| {} | ", cell.id)), "{} missing from the compute per cell", cell.id);
    }
    assert!(!md.contains("Missing cells"));
    assert!(std::fs::read_to_string(rep.join("tables.tex")).unwrap().contains("\\begin{tabular}"));
    assert!(rep.join("curves-pendulum-v1-ne50-n200-k300.svg").exists());

    // An export (evaluated rows only, no checkpoints) reports the same.
    let export = root.join("export");
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "export"]).arg(&dir).arg("--out").arg(&export).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("4 finished cells exported, 0 not finished"));
    assert!(!export.join("cells").join(&plan.cells[0].id).join("state.safetensors").exists());
    let rep2 = root.join("report-of-export");
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).arg("report").arg(&export).arg("--out").arg(&rep2).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(rep2.join("report.md")).unwrap(), md);
    assert!(!export.join("cells").join(&plan.cells[0].id).join("checkpoints.csv").exists());
    // With --final-policies, each cell's last policy too, byte for byte,
    // with a checkpoints.csv of its one row.
    let with = root.join("export-with-policies");
    let out = Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["grid", "export", "--final-policies"])
        .arg(&dir)
        .arg("--out")
        .arg(&with)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for cell in &plan.cells {
        let index = std::fs::read_to_string(dir.join("cells").join(&cell.id).join("checkpoints.csv")).unwrap();
        let last = index.lines().last().unwrap();
        let rel = last.split(',').nth(1).unwrap();
        let exported = with.join("cells").join(&cell.id);
        assert_eq!(std::fs::read(exported.join(rel)).unwrap(), std::fs::read(dir.join("cells").join(&cell.id).join(rel)).unwrap());
        let one = std::fs::read_to_string(exported.join("checkpoints.csv")).unwrap();
        assert_eq!(one.lines().collect::<Vec<_>>(), vec![index.lines().next().unwrap(), last]);
        // It reads back as the run's own index's last entry.
        let entries = mgail::run::read_index(&exported.join("checkpoints.csv")).unwrap();
        let all = mgail::run::read_index(&dir.join("cells").join(&cell.id).join("checkpoints.csv")).unwrap();
        assert!(all.len() > 1);
        assert_eq!(entries, all[all.len() - 1..]);
        assert_eq!(std::fs::read_dir(exported.join("checkpoints")).unwrap().count(), 1, "only the last policy");
    }
    // The copied policy is evaluated as any checkpoint.
    let rel = mgail::run::read_index(&with.join("cells").join(&plan.cells[0].id).join("checkpoints.csv")).unwrap().remove(0).path;
    let out = Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["policy", "eval", "--episodes", "2", "--checkpoint"])
        .arg(with.join("cells").join(&plan.cells[0].id).join(rel))
        .output()
        .unwrap();
    assert!(
        out.status.success() && String::from_utf8_lossy(&out.stdout).contains("Pendulum-v1"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A grid whose cells came from an export without policies exports
    // them without, and says how many.
    let copied = root.join("copied");
    std::fs::create_dir_all(copied.join("cells")).unwrap();
    std::fs::copy(dir.join("plan.json"), copied.join("plan.json")).unwrap();
    for cell in &plan.cells {
        let (from, to) = (export.join("cells").join(&cell.id), copied.join("cells").join(&cell.id));
        std::fs::create_dir_all(&to).unwrap();
        for f in std::fs::read_dir(&from).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, to.join(f.file_name().unwrap())).unwrap();
        }
    }
    let out = Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["grid", "export", "--final-policies"])
        .arg(&copied)
        .arg("--out")
        .arg(root.join("re-export"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("4 finished cells exported") && text.contains("4 of them without a final policy"), "{text}");

    // A rerun has nothing to do and changes nothing.
    let before = std::fs::read(dir.join("cells").join(&plan.cells[0].id).join("progress.csv")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--jobs", "2"]).arg(&dir).output().unwrap();
    assert!(out.status.success());
    assert_eq!(std::fs::read(dir.join("cells").join(&plan.cells[0].id).join("progress.csv")).unwrap(), before);

    // A broken cell fails alone, with its log named; the others are done.
    let broken = dir.join("cells").join(&plan.cells[1].id);
    std::fs::remove_file(broken.join("summary.json")).unwrap();
    std::fs::write(broken.join("state.safetensors"), b"garbage").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run"]).arg(&dir).output().unwrap();
    assert!(!out.status.success());
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(status.starts_with("3 done, 0 running, 1 failed, 0 pending"), "{status}");
    assert!(status.contains(&plan.cells[1].id) && status.contains("log.txt"), "{status}");
    let log = std::fs::read_to_string(broken.join("log.txt")).unwrap();
    assert!(log.contains("state.safetensors"), "{log}");
    // A report of the partial grid names the missing cell.
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).arg("report").arg(&dir).arg("--out").arg(&rep).output().unwrap();
    assert!(out.status.success());
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(md.contains("Missing cells (1)") && md.contains(&plan.cells[1].id), "{md}");

    // Slurm: the scripts list the cell left to do; run as an array task by
    // bash (the #SBATCH lines are comments there) it finishes the grid.
    std::fs::remove_dir_all(&broken).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "slurm", "--time", "1:00:00"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script = std::fs::read_to_string(dir.join("slurm/cells-0.sbatch")).unwrap();
    assert_eq!(script.matches("  'pendulum-v1_").count(), 1, "one cell left:\n{script}");
    assert!(script.contains(&format!("'{}'", plan.cells[1].id)), "{script}");
    for needle in ["#SBATCH --array=0-0", "#SBATCH --requeue", "#SBATCH --time=1:00:00", "grid cell"] {
        assert!(script.contains(needle), "{needle}:\n{script}");
    }
    assert!(std::fs::read_to_string(dir.join("slurm/data.sbatch")).unwrap().contains("grid data"));
    let ok = Command::new("bash").arg(dir.join("slurm/cells-0.sbatch")).env("SLURM_ARRAY_TASK_ID", "0").status().unwrap();
    assert!(ok.success());
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(status.starts_with("4 done"), "{status}");
    let direct = root.join(format!("direct-{}", plan.cells[1].id));
    assert_eq!(
        deterministic(&broken.join("progress.csv")),
        deterministic(&direct.join("progress.csv")),
        "the same numbers through Slurm's script"
    );
    std::fs::remove_dir_all(root).unwrap();
}

/// Whether a Slurm cluster answers; panics if one is required (as `cargo
/// xtask test`, which starts `tools/slurm/cluster.sh`, requires) and none does.
fn slurm_available() -> bool {
    let answers = std::env::var_os("SLURM_CONF").is_some()
        && Command::new("sinfo").args(["-h", "-o", "%T"]).output().is_ok_and(|o| o.status.success() && !o.stdout.is_empty());
    if !answers {
        assert!(
            std::env::var_os("MGAIL_REQUIRE_SLURM").is_none(),
            "MGAIL_REQUIRE_SLURM is set, but no Slurm cluster answers (SLURM_CONF={:?})",
            std::env::var_os("SLURM_CONF")
        );
        eprintln!("skipped: no Slurm cluster (`tools/slurm/cluster.sh start` and SLURM_CONF, as `cargo xtask test` does)");
    }
    answers
}

#[test]
fn a_tiny_grid_on_a_real_slurm_cluster_equals_the_local_runner() {
    if !slurm_available() {
        return;
    }
    let root = std::env::temp_dir().join(format!("mgail-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let grid_file = root.join("tiny.toml");
    std::fs::write(&grid_file, GRID).unwrap();
    let (local, slurm) = (root.join("local"), root.join("slurm"));
    for dir in [&local, &slurm] {
        let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "plan"]).arg(&grid_file).arg("--out").arg(dir).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--jobs", "2"]).arg(&local).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    // One CPU per task (the cells' configs ask for two workers: the numbers
    // must not depend on it).
    let out = Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["grid", "slurm", "--time", "0:10:00", "--cpus-per-task", "1", "--submit"])
        .arg(&slurm)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("submitted data job"), "{stdout}");
    // Until every cell is done, or the queue has stayed empty for a few
    // seconds (a failed job; squeue can briefly show nothing while an array
    // task ends).
    let t0 = std::time::Instant::now();
    let mut status = String::new();
    let mut empty_polls = 0;
    while t0.elapsed().as_secs() < 600 && empty_polls < 10 {
        status = String::from_utf8_lossy(&mgail(&["grid", "status"], &slurm).stdout).into_owned();
        if status.starts_with("4 done") {
            break;
        }
        let queue = Command::new("squeue").args(["-h", "-n", "mgail-tiny-data,mgail-tiny-cells"]).output().unwrap();
        empty_polls = if queue.status.success() && queue.stdout.is_empty() { empty_polls + 1 } else { 0 };
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
    let logs: String = std::fs::read_dir(slurm.join("slurm/logs"))
        .map(|d| {
            d.flatten().map(|e| format!("{}:\n{}\n", e.path().display(), std::fs::read_to_string(e.path()).unwrap_or_default())).collect()
        })
        .unwrap_or_default();
    assert!(status.starts_with("4 done, 0 running, 0 failed, 0 pending"), "{status}\n{logs}");
    let plan = mgail::experiment::runner::load_plan(&local).unwrap();
    for cell in &plan.cells {
        assert_eq!(
            deterministic(&slurm.join("cells").join(&cell.id).join("progress.csv")),
            deterministic(&local.join("cells").join(&cell.id).join("progress.csv")),
            "{} on Slurm",
            cell.id
        );
    }
    // Nothing left: writing the scripts again finds no cell to submit.
    let out =
        Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "slurm", "--time", "0:10:00", "--submit"]).arg(&slurm).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("no cell left"), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(!slurm.join("slurm/cells-0.sbatch").exists(), "no array script without cells");
    std::fs::remove_dir_all(root).unwrap();
}

/// Issue #16, item 1: two runners started at once on a fresh grid. The
/// data build and every cell are written by one process only (each holds an
/// OS lock on what it writes); the other says so and leaves them; run again,
/// the grid ends with the numbers of direct runs and logs without a
/// repeated row.
#[test]
fn two_runners_at_once_give_the_results_of_one() {
    let root = std::env::temp_dir().join(format!("mgail-grid-twice-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let grid_file = root.join("tiny.toml");
    std::fs::write(&grid_file, GRID).unwrap();
    let dir = root.join("grid");
    assert!(
        Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "plan"]).arg(&grid_file).arg("--out").arg(&dir).status().unwrap().success()
    );
    let start = || {
        Command::new(env!("CARGO_BIN_EXE_mgail"))
            .args(["grid", "run", "--jobs", "2"])
            .arg(&dir)
            .stderr(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (start(), start());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let said = format!("{}{}", String::from_utf8_lossy(&a.stderr), String::from_utf8_lossy(&b.stderr));
    assert!(a.status.success() && b.status.success(), "{said}");
    assert!(
        said.contains("held by another process") || said.contains("running in another process"),
        "one runner left work to the other:\n{said}"
    );
    // Whatever the second runner left pending, a rerun finishes it.
    let again = mgail(&["grid", "run", "--jobs", "2"], &dir);
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    assert!(String::from_utf8_lossy(&again.stdout).contains("4 done, 0 failed, 0 pending"), "{}", String::from_utf8_lossy(&again.stdout));

    let data = dir.join("data/Pendulum-v1");
    for log in ["experts/seed-0/progress.csv", "experts/seed-0/checkpoints.csv"] {
        let text = std::fs::read_to_string(data.join(log)).unwrap();
        let firsts: Vec<&str> = text.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
        let mut sorted = firsts.clone();
        sorted.dedup();
        assert_eq!(firsts, sorted, "{log}: each iteration once, in order");
    }
    let plan = mgail::experiment::runner::load_plan(&dir).unwrap();
    for cell in &plan.cells {
        let direct = root.join(format!("direct-{}", cell.id));
        mgail::il::run::run(
            cell.config.gail().expect("a GAIL-family cell"),
            &mgail::il::run::RunFiles::new(&data.join("expert-N200.npz"), &[data.join("non-expert-50.npz")]),
            &direct,
            &mut |_| {},
        )
        .unwrap();
        let cell_dir = dir.join("cells").join(&cell.id);
        assert_eq!(deterministic(&cell_dir.join("progress.csv")), deterministic(&direct.join("progress.csv")), "{}", cell.id);
        assert!(!cell_dir.join("FAILED").exists(), "{}", cell.id);
    }
    // A plain run on a directory another process holds is refused, naming it.
    let lock = mgail::io::DirLock::try_acquire(&root.join(format!("direct-{}", plan.cells[0].id))).unwrap();
    let e = mgail::il::run::run(
        plan.cells[0].config.gail().expect("a GAIL-family cell"),
        &mgail::il::run::RunFiles::new(&data.join("expert-N200.npz"), &[data.join("non-expert-50.npz")]),
        &root.join(format!("direct-{}", plan.cells[0].id)),
        &mut |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("another process is writing here") && e.contains(&format!("pid {}", std::process::id())), "{e}");
    drop(lock);
    std::fs::remove_dir_all(&root).unwrap();
}

/// The runner does not drain between tasks: at J = 2, with one cell of the
/// first task selected, the second task's one selected cell done already and
/// the third task's data built already (by running one of its cells), the
/// third task's first cell to run starts while the first task's runs. A
/// runner that waited for a task's last cell, or for the running cells at a
/// task with nothing to run, would report it done before starting the
/// third task's. (With the third task's data to build, the first cell could
/// end during the build, and the test would depend on their speeds.)
#[test]
fn the_next_tasks_cells_take_the_slots_a_task_frees() {
    use mgail::experiment::runner::{RunnerEvent, Selection, load_plan, run_grid};
    let root = TempDir::new("grid-overlap");
    // Two more tasks: Pendulum with other gravities and the same data build.
    let data = &GRID[GRID.find("[data.\"Pendulum-v1\"]").unwrap()..];
    let mut grid = GRID.replacen(r#"envs = ["Pendulum-v1"]"#, r#"envs = ["Pendulum-v1", "Pendulum-v1:g=9.0", "Pendulum-v1:g=8.0"]"#, 1);
    for g in ["9.0", "8.0"] {
        grid += &format!("\n{}", data.replace("[data.\"Pendulum-v1\"", &format!("[data.\"Pendulum-v1:g={g}\"")));
    }
    let grid_file = root.path().join("three.toml");
    std::fs::write(&grid_file, grid).unwrap();
    let dir = root.path().join("grid");
    ok(common::mgail().args(["grid", "plan"]).arg(&grid_file).arg("--out").arg(&dir));
    let plan = load_plan(&dir).unwrap();
    let task = |i: usize| -> Vec<String> {
        let env = &plan.grid.envs[i];
        plan.cells.iter().filter(|c| &c.env_id == env).map(|c| c.id.clone()).collect()
    };
    let (first, done, mut third) = (task(0)[0].clone(), task(1)[0].clone(), task(2));
    assert_eq!(third.len(), 4);
    ok(common::mgail().args(["grid", "run", "--only", &done]).arg(&dir));
    ok(common::mgail().args(["grid", "run", "--only", &third.remove(0)]).arg(&dir));
    let patterns: Vec<String> = [first.clone(), done.clone()].into_iter().chain(third.iter().cloned()).collect();
    let selection = Selection::new(&plan, &GridDir::new(&dir).plan(), &patterns).unwrap();
    let mut events = Vec::new();
    let failed = run_grid(&dir, 2, Path::new(env!("CARGO_BIN_EXE_mgail")), &selection, &mut |e| match e {
        RunnerEvent::CellStarted { id } => events.push(format!("start {id}")),
        RunnerEvent::CellDone { id, ok } => events.push(format!("done {id} {ok}")),
        _ => {}
    })
    .unwrap();
    assert!(failed.is_empty(), "{failed:?}");
    assert_eq!(events.iter().filter(|e| e.starts_with("start ")).count(), 4, "{events:?}");
    for id in std::iter::once(&first).chain(&third) {
        assert!(events.contains(&format!("done {id} true")), "{id}: {events:?}");
        assert!(dir.join("cells").join(id).join("summary.json").exists(), "{id}");
    }
    let first_done = events.iter().position(|e| *e == format!("done {first} true")).unwrap();
    let third_started = events.iter().position(|e| third.iter().any(|id| *e == format!("start {id}"))).unwrap();
    assert!(third_started < first_done, "the third task waited for the first's last cell: {events:?}");
    // The cells not selected were left alone.
    for id in task(0).iter().skip(1).chain(task(1).iter().skip(1)) {
        assert!(!dir.join("cells").join(id).exists(), "{id}");
    }
}

#[test]
fn a_failed_data_build_stops_only_its_own_task() {
    let root = std::env::temp_dir().join(format!("mgail-grid-datafail-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    // Hopper first, with a data build that passes validation but cannot
    // work (one expert episode, too short to cut N = 200 from in pieces of
    // 50); the Pendulum cells after it must still run.
    let grid = GRID.replacen(r#"envs = ["Pendulum-v1"]"#, r#"envs = ["Hopper-v5", "Pendulum-v1"]"#, 1)
        + "\n[data.\"Hopper-v5\"]\nexpert_seeds = [0]\nexpert_episodes = 1\ncheckpoint_episodes = 1\nselection_episodes = 1\n\
           non_expert_transitions = 100\n[data.\"Hopper-v5\".expert]\niterations = 1\nsamples_per_iteration = 200\n\
           checkpoint_every = 1\neval_every = 1\neval_episodes = 1\n";
    let grid_file = root.join("two.toml");
    std::fs::write(&grid_file, grid).unwrap();
    let dir = root.join("grid");
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "plan"]).arg(&grid_file).arg("--out").arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "run", "--jobs", "2"]).arg(&dir).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!out.status.success(), "the failed build makes the run fail");
    assert!(stderr.contains("data build of Hopper-v5") && stderr.contains("no trajectory has 50 transitions"), "{stderr}");
    assert!(stdout.contains("4 done"), "the Pendulum cells ran:\n{stdout}");
    let plan = mgail::experiment::runner::load_plan(&dir).unwrap();
    for cell in plan.cells.iter().filter(|c| c.env_id == "Pendulum-v1") {
        assert!(dir.join("cells").join(&cell.id).join("summary.json").exists(), "{}", cell.id);
    }
    // The status counts each task apart.
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(status.starts_with("4 done, 0 running, 0 failed, 4 pending"), "{status}");
    assert!(
        status.contains("  Hopper-v5: 0 done, 0 running, 0 failed, 4 pending; data partly built (1 of 1 experts trained)\n"),
        "{status}"
    );
    assert!(status.contains("  Pendulum-v1: 4 done, 0 running, 0 failed, 0 pending; data ready\n"), "{status}");
    // A data folder built with another config does not count as ready.
    let config = dir.join("data/Pendulum-v1/config.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(&config, text.replacen("non_expert_transitions = 1000", "non_expert_transitions = 999", 1)).unwrap();
    let status = String::from_utf8_lossy(&mgail(&["grid", "status"], &dir).stdout).into_owned();
    assert!(
        status.contains("  Pendulum-v1: 4 done, 0 running, 0 failed, 0 pending; data partly built (1 of 1 experts trained)\n"),
        "{status}"
    );
    std::fs::write(&config, text).unwrap();
    // A selection without Hopper cells leaves Hopper's data build alone.
    let _ = std::fs::remove_dir_all(dir.join("data/Hopper-v5"));
    for command in ["run", "data"] {
        let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", command, "--only", "pendulum-v1_*"]).arg(&dir).output().unwrap();
        assert!(out.status.success(), "grid {command}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(!dir.join("data/Hopper-v5").exists(), "grid {command} touched Hopper's data");
    }
    std::fs::remove_dir_all(root).unwrap();
}

fn ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{cmd:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The tiny grid with DWBC in place of M-GAIL, at a budget of 4 × 30
/// gradient steps (a GAIL method and an offline one, on the same data).
fn offline_grid() -> String {
    let grid =
        GRID.replace("name = \"tiny\"", "name = \"tiny-offline\"").replace("method = \"m-gail\"\nlambdas = [0.5]", "method = \"dwbc\"");
    assert!(grid.contains("dwbc"), "the tiny grid's method axis changed");
    format!("{grid}\n[offline]\niterations = 4\nsteps_per_iteration = 30\neval_every = 2\neval_episodes = 2\ncritic_hidden = [16, 16]\n")
}

/// The section of a Markdown report that starts at `heading`.
fn section<'a>(md: &'a str, heading: &str) -> &'a str {
    let start = md.find(heading).unwrap_or_else(|| panic!("no `{heading}` in\n{md}"));
    let rest = &md[start + heading.len()..];
    &rest[..rest.find("\n## ").unwrap_or(rest.len())]
}

/// PU-GAIL's cells in a grid: the report shows their share of clamped
/// discriminator steps, and none for GAIL.
#[test]
fn a_grid_with_pu_gail_reports_its_clamped_steps() {
    let root = TempDir::new("grid-pu");
    let grid =
        GRID.replace("name = \"tiny\"", "name = \"tiny-pu\"").replace("method = \"m-gail\"\nlambdas = [0.5]", "method = \"pu-gail\"");
    assert!(grid.contains("pu-gail"), "the tiny grid's method axis changed");
    std::fs::write(root.join("grid.toml"), grid).unwrap();
    let dir = root.join("grid");
    ok(common::mgail().args(["grid", "plan"]).arg(root.join("grid.toml")).arg("--out").arg(&dir));
    ok(common::mgail().args(["grid", "run"]).arg(&dir).args(["--jobs", "2"]));
    let report = root.join("report");
    ok(common::mgail().arg("report").arg(&dir).arg("--out").arg(&report));
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    let share = section(&md, "## Share of PU-GAIL's discriminator steps");
    let row: Vec<&str> =
        share.lines().find(|l| l.starts_with("| Pendulum-v1")).unwrap_or_else(|| panic!("{share}")).split('|').map(str::trim).collect();
    assert_eq!(row[5], "–", "GAIL has no clamp: {share}");
    let c: f64 = row[6].split(' ').next().unwrap().parse().unwrap_or_else(|_| panic!("{share}"));
    assert!((0.0..=1.0).contains(&c), "{share}");
    assert!(!md.contains("## Share of the policy loss's weight"), "no offline method here");
}

/// A grid with an offline method beside a GAIL-family one: the offline
/// cells are the runs `mgail train --method dwbc` makes from the same data
/// and config; the report puts them in the final-return tables with their
/// tests against GAIL, leaves them out of the total-return tables, and
/// draws their curves over gradient steps; the export reports the same.
#[test]
fn a_grid_with_an_offline_method_plans_runs_and_reports() {
    let root = TempDir::new("grid-offline");
    std::fs::write(root.join("grid.toml"), offline_grid()).unwrap();
    let dir = root.join("grid");
    let text = ok(common::mgail().args(["grid", "plan"]).arg(root.join("grid.toml")).arg("--out").arg(&dir));
    assert!(text.contains("4 cells") && text.contains("2 offline cells"), "{text}");
    let plan = mgail::experiment::runner::load_plan(&dir).unwrap();
    let offline: Vec<&str> = plan.cells.iter().filter(|c| c.config.method().is_offline()).map(|c| c.id.as_str()).collect();
    assert_eq!(offline.len(), 2);
    assert!(offline.iter().all(|id| id.starts_with("pendulum-v1_ne50_n200_dwbc_s")), "{offline:?}");

    ok(common::mgail().args(["grid", "run"]).arg(&dir).args(["--jobs", "2"]));
    let status = ok(common::mgail().args(["grid", "status"]).arg(&dir));
    assert!(status.contains("4 done"), "{status}");

    // An offline cell is the CLI's run of its config on the grid's data.
    let grid = GridDir::new(&dir);
    let cell = plan.cells.iter().find(|c| c.id == offline[1]).unwrap();
    let direct = root.join("direct");
    ok(common::mgail()
        .args(["train", "--method", "dwbc", "--env", "Pendulum-v1", "--seed", &cell.config.seed().to_string(), "--expert"])
        .arg(grid.demonstrations("Pendulum-v1", 200))
        .arg("--non-expert")
        .arg(grid.non_expert("Pendulum-v1", 0.5))
        .arg("--config")
        .arg(grid.cell(&cell.id).join("config.toml"))
        .arg("--out")
        .arg(&direct));
    let progress = grid.cell(&cell.id).join("progress.csv");
    assert_eq!(common::without_timings(&progress), common::without_timings(&direct.join("progress.csv")));
    assert_eq!(common::column(&progress, "iteration").last(), Some(&Some(4.0)));
    let data: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(grid.cell(&cell.id).join("data.json")).unwrap()).unwrap();
    assert!(data.pointer("/files/non_expert_1/sha256").is_some_and(|h| h.is_string()), "{data}");

    let report = root.join("report");
    ok(common::mgail().arg("report").arg(&dir).arg("--out").arg(&report));
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    // Total return: the online methods only; final return: both, with
    // DWBC's test against GAIL.
    let total = section(&md, "## Total return (mean (SE)");
    let final_ = section(&md, "## Final return (mean (SE)");
    assert!(total.contains("GAIL") && !total.contains("DWBC"), "{total}");
    assert!(final_.contains("| GAIL | DWBC |"), "{final_}");
    let tests = section(&md, "## Final return: 95 % bootstrap interval");
    let dwbc = tests.lines().find(|l| l.contains("| DWBC |")).unwrap_or_else(|| panic!("{tests}"));
    let p_gail = dwbc.split('|').map(str::trim).nth(9).unwrap();
    assert!(p_gail.parse::<f64>().is_ok(), "p vs GAIL of DWBC: `{p_gail}` in {dwbc}");
    assert!(!section(&md, "## Total return: 95 % bootstrap interval").contains("DWBC"));
    // The comparisons with GAIL: final return alone (DWBC has no total),
    // with its verdicts. No aggregates: this tiny build's expert (its
    // deterministic return about −1089) is no better than the runs'
    // untrained policy (about −1043 at iteration 0), so there is no
    // normalised score, and no section of them.
    let against = section(&md, "## Against GAIL: differences");
    assert!(against.contains("### Final return against GAIL") && !against.contains("### Total return against GAIL"), "{against}");
    assert!(against.lines().any(|l| l.contains("| DWBC | 2 vs 2 |")), "{against}");
    let verdicts = section(&md, "## Verdicts against GAIL");
    assert!(verdicts.lines().any(|l| l.contains("| DWBC |")) && !verdicts.contains("### Total return"), "{verdicts}");
    assert!(!md.contains("## Across tasks") && !report.join("aggregate-final.svg").exists(), "{md}");
    // DWBC's share of its policy loss's weight on D_N; none for GAIL.
    let share = section(&md, "## Share of the policy loss's weight on D_N");
    let row: Vec<&str> =
        share.lines().find(|l| l.starts_with("| Pendulum-v1")).unwrap_or_else(|| panic!("{share}")).split('|').map(str::trim).collect();
    assert_eq!(row[5], "–", "GAIL has no D_N weight: {share}");
    assert!(!md.contains("## Share of PU-GAIL's"), "no PU-GAIL here");
    let w: f64 = row[6].split(' ').next().unwrap().parse().unwrap_or_else(|_| panic!("{share}"));
    assert!((0.0..=1.0).contains(&w), "{share}");
    assert!(md.contains("(curves-pendulum-v1-ne50-n200-offline.svg)"), "{md}");
    assert!(report.join("curves-pendulum-v1-ne50-n200-offline.svg").exists());
    let svg = std::fs::read_to_string(report.join("curves-pendulum-v1-ne50-n200-offline.svg")).unwrap();
    assert!(svg.contains("gradient steps") && svg.contains("DWBC") && !svg.contains(">GAIL<"), "the offline figure");
    let tex = std::fs::read_to_string(report.join("tables.tex")).unwrap();
    assert!(tex.matches("DWBC").count() >= 2, "{tex}");

    // The exported results report the same.
    let exported = root.join("exported");
    ok(common::mgail().args(["grid", "export"]).arg(&dir).arg("--out").arg(&exported));
    let again = root.join("report-again");
    ok(common::mgail().arg("report").arg(&exported).arg("--out").arg(&again));
    // (The compute figures too: the export keeps usage.csv and the last row.)
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(&report.join("report.md")), read(&again.join("report.md")));
}
