//! A grid with an offline method beside a GAIL-family one, end to end on a
//! tiny Pendulum grid: plan, run, status, report and export. The offline
//! cells are the runs `mgail train --method dwbc` makes from the same
//! data and config; the report puts them in the final-return tables with
//! their tests against GAIL, leaves them out of the total-return tables,
//! and draws their curves over gradient steps.

mod common;

use std::path::Path;

use common::{TempDir, mgail};
use mgail::experiment::layout::GridDir;

const GRID: &str = r#"
name = "tiny-offline"
envs = ["Pendulum-v1"]
non_expert = [0.5]
n = [200]
k = [300]
seeds = [0, 1]
iterations = 4
eval_every = 2

[[methods]]
method = "gail"
[[methods]]
method = "dwbc"

[imitation]
eval_episodes = 2

[offline]
iterations = 4
steps_per_iteration = 30
eval_every = 2
eval_episodes = 2
critic_hidden = [16, 16]

[data."Pendulum-v1"]
expert_seeds = [0]
checkpoint_episodes = 3
selection_episodes = 3
non_expert_transitions = 1000
expert_episodes = 2
[data."Pendulum-v1".subsample]
whole_trajectories_from = 200
[data."Pendulum-v1".expert]
iterations = 9
samples_per_iteration = 1000
checkpoint_every = 3
eval_every = 3
eval_episodes = 2
"#;

fn ok(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{cmd:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The section of a Markdown report that starts at `heading`.
fn section<'a>(md: &'a str, heading: &str) -> &'a str {
    let start = md.find(heading).unwrap_or_else(|| panic!("no `{heading}` in\n{md}"));
    let rest = &md[start + heading.len()..];
    &rest[..rest.find("\n## ").unwrap_or(rest.len())]
}

#[test]
fn a_grid_with_an_offline_method_plans_runs_and_reports() {
    let root = TempDir::new("grid-offline");
    std::fs::write(root.join("grid.toml"), GRID).unwrap();
    let dir = root.join("grid");
    let text = ok(mgail().args(["grid", "plan"]).arg(root.join("grid.toml")).arg("--out").arg(&dir));
    assert!(text.contains("4 cells") && text.contains("2 offline cells"), "{text}");
    let plan = mgail::experiment::runner::load_plan(&dir).unwrap();
    let offline: Vec<&str> = plan.cells.iter().filter(|c| c.config.method().is_offline()).map(|c| c.id.as_str()).collect();
    assert_eq!(offline.len(), 2);
    assert!(offline.iter().all(|id| id.starts_with("pendulum-v1_ne50_n200_dwbc_s")), "{offline:?}");

    ok(mgail().args(["grid", "run"]).arg(&dir).args(["--jobs", "2"]));
    let status = ok(mgail().args(["grid", "status"]).arg(&dir));
    assert!(status.contains("4 done"), "{status}");

    // An offline cell is the CLI's run of its config on the grid's data.
    let grid = GridDir::new(&dir);
    let cell = plan.cells.iter().find(|c| c.id == offline[1]).unwrap();
    let direct = root.join("direct");
    ok(mgail()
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

    let report = root.join("report");
    ok(mgail().arg("report").arg(&dir).arg("--out").arg(&report));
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
    assert!(md.contains("(curves-pendulum-v1-ne50-n200-offline.svg)"), "{md}");
    assert!(report.join("curves-pendulum-v1-ne50-n200-offline.svg").exists());
    let svg = std::fs::read_to_string(report.join("curves-pendulum-v1-ne50-n200-offline.svg")).unwrap();
    assert!(svg.contains("gradient steps") && svg.contains("DWBC") && !svg.contains(">GAIL<"), "the offline figure");
    let tex = std::fs::read_to_string(report.join("tables.tex")).unwrap();
    assert!(tex.matches("DWBC").count() >= 2, "{tex}");

    // The exported results report the same.
    let exported = root.join("exported");
    ok(mgail().args(["grid", "export"]).arg(&dir).arg("--out").arg(&exported));
    let again = root.join("report-again");
    ok(mgail().arg("report").arg(&exported).arg("--out").arg(&again));
    // (The compute figures too: the export keeps usage.csv and the last row.)
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(&report.join("report.md")), read(&again.join("report.md")));
}
