//! Unit tests of the report over small synthetic grids.

use super::*;
use crate::il::{AnyMethod, Method};

/// Writes a finished cell whose evaluations are all `value`.
fn finished(dir: &Path, id: &str, value: f64) {
    let c = dir.join("cells").join(id);
    std::fs::create_dir_all(&c).unwrap();
    std::fs::write(c.join("summary.json"), "{}").unwrap();
    std::fs::write(c.join("progress.csv"), format!("iteration,eval_return,wall_sec\n5,{value},1\n10,{value},2\n")).unwrap();
    std::fs::write(c.join("usage.csv"), "cpu_secs,wall_secs,ok\n3.0,2.0,true\n").unwrap();
}

fn grid(sets: &str) -> super::super::grid::Grid {
    toml::from_str(&format!(
        "name = \"r\"\nenvs = [\"Hopper-v5\"]\nnon_expert = {sets}\nn = [100]\nk = [1000]\nseeds = [0]\n\
         iterations = 10\neval_every = 5\n[[methods]]\nmethod = \"gail\"\n[[methods]]\nmethod = \"m-gail\"\n"
    ))
    .unwrap()
}

/// The means of a row, by column label, on `metric`.
fn means(row: &Row, metric: Metric) -> Vec<(String, f64)> {
    row.cells.iter().filter_map(|c| c.stats(metric).map(|s| (c.col.label(), s.mean))).collect()
}

/// GAIL runs with the first non-expert set only, and is shown in every
/// set's row; a plan that ran it with every set keeps each in its row.
#[test]
fn gail_cells_fill_every_sets_row_once() {
    let dir = std::env::temp_dir().join(format!("mgail-report-gail-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut plan = grid("[0.5, 0.7]").plan().unwrap();
    assert_eq!(plan.cells.len(), 3);
    for (c, v) in plan.cells.iter().zip([100.0, 200.0, 300.0]) {
        finished(&dir, &c.id, v);
    }
    // The model: two rows, GAIL's one run in both, counted once.
    let m = load(&dir, &plan).unwrap();
    assert_eq!((m.done, m.planned, m.with_usage, m.missing.len()), (3, 3, 3, 0));
    assert!(m.shared_gail);
    assert_eq!(m.cpu_secs, 9.0);
    let keys: Vec<u32> = m.rows.iter().map(|r| r.key.non_expert_pct).collect();
    assert_eq!(keys, vec![50, 70]);
    let want = |g: f64, mg: f64| vec![("GAIL".to_owned(), g), ("M-GAIL λ=0.5".to_owned(), mg)];
    assert_eq!(means(&m.rows[0], Metric::Total), want(100.0, 200.0));
    assert_eq!(means(&m.rows[1], Metric::Final), want(100.0, 300.0));
    let mg = &m.rows[1].cells[1];
    assert_eq!(mg.stats(Metric::Total).unwrap().p_gail, Some(1.0), "1 run against 1: the only split");
    assert_eq!(m.rows[1].cells[0].stats(Metric::Total).unwrap().p_gail, None, "GAIL against itself");
    assert_eq!(m.rows[1].leader(Metric::Total).map(|(c, v)| (c.method, v)), Some((AnyMethod::Gail(Method::MGail), 300.0)));

    // The renderers over it.
    let r = report(&dir, &plan, &dir.join("out")).unwrap();
    assert_eq!((r.done, r.missing.len()), (3, 0));
    let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    assert!(md.contains("3 of 3 cells done; compute: at least 0.0 CPU-hours over the 3"), "{md}");
    assert!(md.contains("its runs, made with the first set, are the GAIL column of every set's row"), "{md}");
    assert!(md.contains("| Hopper-v5 | 50 % | 100 | 1000 | **100.0 (–)** | **200.0 (–)** |"), "{md}");
    assert!(md.contains("| Hopper-v5 | 70 % | 100 | 1000 | **100.0 (–)** | **300.0 (–)** |"), "{md}");
    assert!(md.contains("| Hopper-v5 | 70 % | 100 | 1000 | GAIL | 1 | 100.0 |"), "{md}");

    // An older plan with a GAIL cell of the second set: it stays there.
    let old = grid("[0.7]").plan().unwrap();
    let gail70 = old.cells.iter().find(|c| c.config.method() == AnyMethod::Gail(Method::Gail)).unwrap().clone();
    finished(&dir, &gail70.id, 150.0);
    plan.cells.insert(1, gail70);
    let m = load(&dir, &plan).unwrap();
    assert_eq!(m.done, 4);
    assert!(!m.shared_gail);
    assert_eq!(means(&m.rows[0], Metric::Total), want(100.0, 200.0));
    assert_eq!(means(&m.rows[1], Metric::Total), want(150.0, 300.0));

    // A GAIL cell not finished is missing once, and its column is empty.
    std::fs::remove_dir_all(dir.join("cells").join(&plan.cells[0].id)).unwrap();
    let m = load(&dir, &plan).unwrap();
    assert_eq!(m.missing, vec![plan.cells[0].id.clone()]);
    assert!(m.rows[0].cells[0].stats(Metric::Total).is_none());
    assert_eq!(m.rows[0].cells[1].stats(Metric::Total).unwrap().p_gail, None);
    let r = report(&dir, &plan, &dir.join("out")).unwrap();
    assert_eq!(r.missing, vec![plan.cells[0].id.clone()]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bold rule: the best two means of a row, ties included.
#[test]
fn bold_threshold_is_the_second_best() {
    let dir = std::env::temp_dir().join(format!("mgail-report-bold-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let plan = grid("[0.5]").plan().unwrap();
    for (c, v) in plan.cells.iter().zip([100.0, 200.0]) {
        finished(&dir, &c.id, v);
    }
    let m = load(&dir, &plan).unwrap();
    assert_eq!(m.rows[0].bold_threshold(Metric::Total), 100.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes a finished cell with evaluations `start` at iteration 0 and
/// `value` at 5 and 10.
fn finished_from(dir: &Path, id: &str, start: f64, value: f64) {
    let c = dir.join("cells").join(id);
    std::fs::create_dir_all(&c).unwrap();
    std::fs::write(c.join("summary.json"), "{}").unwrap();
    std::fs::write(c.join("progress.csv"), format!("iteration,eval_return,wall_sec\n0,{start},0\n5,{value},1\n10,{value},2\n")).unwrap();
}

/// The comparisons with GAIL in the model: references from the data build
/// and the runs' first evaluations, Δ, q over the table, verdicts and the
/// aggregate, on a grid of 5 seeds whose numbers are known.
#[test]
fn comparisons_with_gail_in_the_model() {
    use crate::eval::stats::verdict::VerdictKind;
    let dir = std::env::temp_dir().join(format!("mgail-report-against-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let g: super::super::grid::Grid = toml::from_str(
        "name = \"r\"\nenvs = [\"Hopper-v5\"]\nnon_expert = [0.5]\nn = [100]\nk = [1000]\nseeds = [0, 1, 2, 3, 4]\n\
         iterations = 10\neval_every = 5\n[[methods]]\nmethod = \"gail\"\n[[methods]]\nmethod = \"m-gail\"\n",
    )
    .unwrap();
    let plan = g.plan().unwrap();
    std::fs::create_dir_all(dir.join("data/Hopper-v5")).unwrap();
    std::fs::write(
        dir.join("data/Hopper-v5/summary.json"),
        r#"{"expert_deterministic_return": 1010.0, "random": {"mean": -50.0}, "other": 1,
            "non_experts": [{"target": 0.5, "checkpoint": {"mean": 400.0, "iteration": 3}, "deterministic_return": 700.0},
                            {"target": 0.7, "checkpoint": {"mean": 600.0}}]}"#,
    )
    .unwrap();
    // GAIL's seeds end at 100..104, M-GAIL's at 200..204; all start at 10.
    let (mut gi, mut mi) = (0.0, 0.0);
    for c in &plan.cells {
        let v = if c.config.method() == AnyMethod::Gail(Method::Gail) {
            gi += 1.0;
            99.0 + gi
        } else {
            mi += 1.0;
            199.0 + mi
        };
        finished_from(&dir, &c.id, 10.0, v);
    }
    let m = load(&dir, &plan).unwrap();
    let r = &m.references["Hopper-v5"];
    assert_eq!((r.random, r.expert, r.random_source), (10.0, 1010.0, RandomSource::InitialEvaluations(10)));
    assert_eq!(r.non_experts, [(50, 400.0), (70, 600.0)].into_iter().collect());
    // The mean-action return where the build recorded it (the 70 % set's
    // is missing, as in builds before it was).
    assert_eq!(r.non_experts_mean_action, [(50, 700.0)].into_iter().collect());
    let cell = &m.rows[0].cells[1];
    let a = cell.against_gail(Metric::Final).unwrap();
    assert_eq!(a.comparison.diff, 100.0);
    assert_eq!((a.comparison.n, a.comparison.n_reference), (5, 5));
    // Complete separation: p = 2/252; one test in the table, so q = p.
    assert!((a.comparison.p.unwrap() - 2.0 / 252.0).abs() < 1e-15);
    assert_eq!(a.comparison.q, a.comparison.p);
    assert_eq!(a.comparison.poi, 1.0);
    assert_eq!(a.better.kind, VerdictKind::Reproduced);
    // q < 0.05 and the interval of Δ excludes 0: "no different" is contradicted.
    assert_eq!(a.equivalent.kind, VerdictKind::Contradicted);
    // GAIL is not compared with itself.
    assert!(m.rows[0].cells[0].against_gail(Metric::Final).is_none());
    // Aggregate on normalised scores: final (x − 10) / 1000, IQM of 5 seeds
    // (¾·191 + 192 + ¾·193)/2.5 / 1000 = 0.192 for M-GAIL.
    let agg = &m.aggregates(Metric::Final)[0].aggregate;
    assert_eq!((agg.tasks, agg.runs), (1, 5));
    assert!((agg.iqm - 0.192).abs() < 1e-12, "{agg:?}");
    assert!((agg.reference_iqm - 0.092).abs() < 1e-12, "{agg:?}");
    assert_eq!(agg.poi, 1.0);
    // Per-cell IQM: M-GAIL's final returns 200..204 give 202.
    assert!((cell.stats(Metric::Final).unwrap().iqm - 202.0).abs() < 1e-12);

    // Without iteration-0 evaluations the build's stochastic random.mean is used.
    let mut initial = std::collections::BTreeMap::new();
    initial.insert("Hopper-v5".to_owned(), Vec::new());
    let refs = super::against::references(&dir, &initial, &["Hopper-v5".to_owned()]);
    assert_eq!(refs["Hopper-v5"].random, -50.0);
    assert_eq!(refs["Hopper-v5"].random_source, RandomSource::StochasticRandomPolicy);

    // The rendered sections carry the model's numbers.
    report(&dir, &plan, &dir.join("out")).unwrap();
    let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    assert!(md.contains("| Hopper-v5 | 50 % | 100 | 1000 | M-GAIL λ=0.5 | reproduced | contradicted (different) |"), "{md}");
    assert!(md.contains("| Hopper-v5 | 10.0 | 1010.0 | iteration-0 evaluations of 10 runs |"), "{md}");
    let tex = std::fs::read_to_string(dir.join("out/tables.tex")).unwrap();
    assert!(tex.contains("Final return against GAIL"), "{tex}");
    // The row's figure has the expert's level and its own D_N's (50 %), not
    // the other set's.
    let svg = std::fs::read_to_string(dir.join("out").join(m.rows[0].figure_name())).unwrap();
    assert!(svg.contains("expert, mean action: 1010") && svg.contains("D_N&apos;s policy, with its noise: 400"), "{svg}");
    assert!(svg.contains("D_N&apos;s policy, mean action: 700"), "{svg}");
    assert!(!svg.contains(": 600"));
    assert!(md.contains("Dashed, where the data build's summary.json gives them"), "{md}");
    assert!(md.contains("and, where the build recorded it, with its mean action"), "{md}");
    assert!(md.contains("with its noise and with its mean action, as in the curves"), "{md}");
    // The row's final returns: both methods, GAIL's under M-GAIL, the levels.
    let fin = std::fs::read_to_string(dir.join("out").join(m.rows[0].final_figure_name())).unwrap();
    for text in [
        "GAIL (5 seeds)",
        "M-GAIL λ=0.5 (5 seeds)",
        "expert, mean action: 1010",
        "D_N&apos;s policy, with its noise: 400",
        "D_N&apos;s policy, mean action: 700",
    ] {
        assert!(fin.contains(text), "no `{text}` in {fin}");
    }
    // Two dots, and one reference (a white fill and a ring) under M-GAIL
    // alone: none under GAIL itself.
    assert_eq!(fin.matches("<circle").count(), 4, "{fin}");
    assert!(md.contains(&format!("]({})", m.rows[0].final_figure_name())), "{md}");
    // The aggregates' figures, one per metric, linked below their tables.
    for metric in Metric::ALL {
        let svg = std::fs::read_to_string(dir.join("out").join(metric.aggregate_figure_name())).unwrap();
        assert!(svg.contains("M-GAIL λ=0.5 (1 row, 5 runs)") && svg.contains("GAIL on the same rows"), "{svg}");
        assert!(md.contains(&format!("]({})", metric.aggregate_figure_name())), "{md}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue #16 item 8: a finished cell whose progress.csv no longer holds
/// the curve its summary records (cut mid-row, rows lost) is listed as
/// damaged and left out of the tables, not reported with other numbers.
#[test]
fn cells_whose_log_disagrees_with_their_summary_are_damaged() {
    let dir = std::env::temp_dir().join(format!("mgail-report-damaged-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let plan = grid("[0.5]").plan().unwrap();
    let summary = r#"{"curve": [[5, 100.0], [10, 100.0]]}"#;
    for c in &plan.cells {
        finished(&dir, &c.id, 100.0);
        std::fs::write(dir.join("cells").join(&c.id).join("summary.json"), summary).unwrap();
    }
    let m = load(&dir, &plan).unwrap();
    assert_eq!((m.done, m.damaged.len()), (2, 0));
    // The last row cut mid-way, then a row lost.
    let progress = dir.join("cells").join(&plan.cells[1].id).join("progress.csv");
    std::fs::write(&progress, "iteration,eval_return,wall_sec\n5,100,1\n10,10").unwrap();
    let m = load(&dir, &plan).unwrap();
    assert_eq!((m.done, m.damaged.len()), (1, 1));
    assert_eq!(m.damaged[0].0, plan.cells[1].id);
    assert!(m.damaged[0].1.contains("progress.csv"), "{:?}", m.damaged);
    std::fs::write(&progress, "iteration,eval_return,wall_sec\n5,100,1\n").unwrap();
    let m = load(&dir, &plan).unwrap();
    assert!(m.damaged[0].1.contains("1 evaluations (last at iteration 5), summary.json 2 (last at 10)"), "{:?}", m.damaged);
    let md = super::markdown::render(&m, false);
    assert!(md.contains("## Damaged cells (1, left out of the tables)") && md.contains(&plan.cells[1].id), "{md}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The compute per method: each method's median CPU seconds per cell in each
/// task, with the range and count, and its total in CPU hours.
#[test]
fn compute_per_method_is_each_methods_cells_median_range_and_total() {
    let dir = std::env::temp_dir().join(format!("mgail-report-cpu-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let plan = grid("[0.5, 0.7]").plan().unwrap();
    // GAIL once, M-GAIL with each set.
    for (c, cpu) in plan.cells.iter().zip([1800.0, 3600.0, 10800.0]) {
        finished(&dir, &c.id, 1.0);
        std::fs::write(dir.join("cells").join(&c.id).join("usage.csv"), format!("cpu_secs,wall_secs,ok\n{cpu},1.0,true\n")).unwrap();
    }
    report(&dir, &plan, &dir.join("out")).unwrap();
    let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    for line in [
        "| method | Hopper-v5 | total CPU h |",
        "| GAIL | 1800 [1800–1800] (1) | 0.50 |",
        "| M-GAIL λ=0.5 | 7200 [3600–10800] (2) | 4.00 |",
    ] {
        assert!(md.contains(&format!("\n{line}\n")), "no line `{line}`:\n{md}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
