//! The report over committed grid exports: on docs/results/ablation-lambda
//! (50 cells) the model's statistics agree with the functions they come
//! from and the q-values are the Benjamini–Hochberg q of the table's
//! p-values; and every committed report (ablation, reproduction, baselines,
//! paper budget, Ant 3M) is what the report command writes from its export
//! today, byte for byte.

use std::path::{Path, PathBuf};

use mgail::eval::stats::{benjamini_hochberg, permutation_p};
use mgail::experiment::report::{self, Metric, RandomSource};

fn grid_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results/ablation-lambda")
}

#[test]
fn model_of_a_committed_grid() {
    let dir = grid_dir();
    let plan = mgail::experiment::runner::load_plan(&dir).unwrap();
    let m = report::load(&dir, &plan).unwrap();
    assert_eq!((m.done, m.planned, m.missing.len()), (50, 50, 0));
    // The expert return is the data build's deterministic one.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("data/HalfCheetah-v5/summary.json")).unwrap()).unwrap();
    let r = &m.references["HalfCheetah-v5"];
    assert_eq!(r.expert, summary["expert_deterministic_return"].as_f64().unwrap());
    assert!(matches!(r.random_source, RandomSource::InitialEvaluations(50)), "{r:?}");
    for metric in Metric::ALL {
        let mut ps = Vec::new();
        let mut qs = Vec::new();
        for (row, cell, a) in m.comparisons(metric) {
            let gail = row.cells.iter().find(|c| c.col.is_gail()).unwrap();
            let (x, y) = (cell.runs.values(metric), gail.runs.values(metric));
            assert_eq!(a.comparison.p, permutation_p(x, y, 11));
            // The same p as the older column of the report.
            assert_eq!(a.comparison.p, cell.stats(metric).unwrap().p_gail);
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            assert!((a.comparison.diff - (mean(x) - mean(y))).abs() < 1e-9);
            assert!(a.comparison.q.unwrap() >= a.comparison.p.unwrap());
            ps.push(a.comparison.p.unwrap());
            qs.push(a.comparison.q.unwrap());
        }
        assert!(ps.len() >= 8, "{} comparisons", ps.len());
        assert_eq!(qs, benjamini_hochberg(&ps));
        assert_eq!(m.aggregates(metric).len(), m.cols.iter().filter(|c| !c.is_gail()).count());
    }
}

/// Writes the report of the committed grid export `docs/results/GRID` and
/// checks it against the committed report `docs/REPORT`, byte for byte:
/// the markdown, the LaTeX tables and every figure.
fn check_committed_report(grid: &str, report_dir: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("docs/results").join(grid);
    let plan = mgail::experiment::runner::load_plan(&dir).unwrap();
    let out = std::env::temp_dir().join(format!("mgail-test-report-{grid}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    report::report(&dir, &plan, &out).unwrap();
    let committed = root.join("docs").join(report_dir);
    let regenerate = format!("regenerate with `mgail report docs/results/{grid} --out docs/{report_dir}`");
    for name in ["report.md", "tables.tex"] {
        let old = std::fs::read_to_string(committed.join(name)).unwrap();
        let new = std::fs::read_to_string(out.join(name)).unwrap();
        assert_eq!(new, old, "{report_dir}/{name}: {regenerate}");
    }
    let figures = |d: &Path| -> std::collections::BTreeSet<String> {
        std::fs::read_dir(d)
            .unwrap()
            .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| ["curves-", "aggregate-", "final-"].iter().any(|p| n.starts_with(p)))
            .collect()
    };
    let names = figures(&committed);
    assert!(!names.is_empty(), "no figures in docs/{report_dir}");
    assert_eq!(figures(&out), names, "{report_dir}: the figures written are not the committed ones; {regenerate}");
    for name in &names {
        let same = std::fs::read(committed.join(name)).unwrap() == std::fs::read(out.join(name)).unwrap();
        assert!(same, "{report_dir}/{name}: {regenerate}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// The committed report is what the report command writes today, byte for
/// byte (it was regenerated when the comparisons with GAIL and the
/// non-expert definitions were added; its earlier tables were kept).
#[test]
fn rendering_keeps_the_committed_bytes() {
    check_committed_report("ablation-lambda", "ablation-lambda");
}

/// The baselines report (600 cells: the GAIL family, PU-GAIL and the
/// offline methods, with the data builds' mean-action levels) is what the
/// report command writes from the committed export, byte for byte, so that
/// docs/baselines.md's tables, made from it, stand on the committed cells.
#[test]
fn baselines_report_keeps_the_committed_bytes() {
    check_committed_report("baselines", "baselines-report");
}

/// The reproduction's report (the paper's study, 360 cells) from its
/// committed export.
#[test]
fn reproduction_report_keeps_the_committed_bytes() {
    check_committed_report("reproduction", "reproduction");
}

/// The paper-budget and Ant 3M reports from their committed exports.
#[test]
fn longer_budget_reports_keep_the_committed_bytes() {
    check_committed_report("paper-budget-halfcheetah", "paper-budget-halfcheetah");
    check_committed_report("ant-3m", "ant-3m");
}
