//! What a report shows beyond the paper's tables, when the runs recorded
//! it (issue #20): each run's dedicated final evaluation
//! (`summary.json`'s `final_evaluation`), the discriminator's held-out
//! expert-vs-agent scores (`heldout_acc`, `heldout_logloss` in
//! progress.csv) over the final-return window, the offline methods' share
//! of their policy loss's weight on D_N (`nonexpert_weight`, issue #19)
//! and PU-GAIL's share of clamped discriminator steps (`pu_clamped`) over
//! the same window, and each task's non-expert definition (its data
//! build's `summary.json`).

use std::fmt::Write as _;
use std::path::Path;

use super::model::{ReportModel, Row};
use crate::eval::mean_se;

/// A finished run's extra measurements.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunExtras {
    /// Mean return of the dedicated final evaluation.
    pub final_eval: Option<f64>,
    /// Mean held-out (accuracy, log-loss) over the evaluations after
    /// `after_iteration` (the final-return window).
    pub heldout: Option<(f64, f64)>,
    /// Mean `nonexpert_weight` over the evaluated rows and the last after
    /// `after_iteration` (the offline methods but BC).
    pub nonexpert_weight: Option<f64>,
    /// Mean `pu_clamped` over the evaluated rows and the last after
    /// `after_iteration` (PU-GAIL).
    pub pu_clamped: Option<f64>,
}

/// The extras of the run in `cell_dir` whose final-return window starts
/// after iteration `after` (unreadable or absent values are left out).
pub fn read(cell_dir: &Path, after: u64) -> RunExtras {
    let final_eval = std::fs::read_to_string(cell_dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("final_evaluation")?.get("mean")?.as_f64());
    let progress = cell_dir.join("progress.csv");
    let heldout = window_means(&progress, after, &["heldout_acc", "heldout_logloss"]).map(|m| (m[0], m[1]));
    let nonexpert_weight = window_means(&progress, after, &["nonexpert_weight"]).map(|m| m[0]);
    let pu_clamped = window_means(&progress, after, &["pu_clamped"]).map(|m| m[0]);
    RunExtras { final_eval, heldout, nonexpert_weight, pu_clamped }
}

/// The means of the columns `names` of the CSV log at `path` over its rows
/// after iteration `after` that have all of them (`None` when the log lacks
/// a column or no row has them all). Only the rows an export keeps count
/// (the evaluated ones and the last): a live grid's log has every row, its
/// export's these, and the two reports must give the same numbers.
fn window_means(path: &Path, after: u64, names: &[&str]) -> Option<Vec<f64>> {
    let kept = crate::experiment::export::evaluated_rows(&std::fs::read_to_string(path).ok()?);
    let mut reader = csv::Reader::from_reader(kept.as_bytes());
    let header = reader.headers().ok()?.clone();
    let col = |name: &str| header.iter().position(|h| h == name);
    let it = col("iteration")?;
    let cols: Vec<usize> = names.iter().map(|n| col(n)).collect::<Option<_>>()?;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
    for record in reader.records().flatten() {
        let num = |i: usize| record.get(i).and_then(|v| v.parse::<f64>().ok());
        if num(it).is_some_and(|i| i > after as f64)
            && let Some(row) = cols.iter().map(|&c| num(c)).collect::<Option<Vec<f64>>>()
        {
            values.iter_mut().zip(row).for_each(|(v, x)| v.push(x));
        }
    }
    (!values[0].is_empty()).then(|| values.iter().map(|v| mean_se(v).0).collect())
}

fn table(md: &mut String, model: &ReportModel, title: &str, note: &str, value: impl Fn(&super::model::Entry) -> Vec<f64>, digits: usize) {
    let has = |r: &Row| r.cells.iter().any(|c| !value(&c.runs).is_empty());
    if !model.rows.iter().any(has) {
        return;
    }
    let cols = &model.cols;
    let _ = writeln!(md, "## {title}\n\n{note}\n");
    let _ = writeln!(md, "| task | D_N | N | K | {} |", cols.iter().map(|c| c.label()).collect::<Vec<_>>().join(" | "));
    let _ = writeln!(md, "|---|---|---|---|{}", "---|".repeat(cols.len()));
    for row in model.rows.iter().filter(|r| has(r)) {
        let cells: Vec<String> = cols
            .iter()
            .map(|c| {
                let v = row.cell(c).map(|c| value(&c.runs)).unwrap_or_default();
                match v.len() {
                    0 => "–".into(),
                    1 => format!("{:.*} (–)", digits, v[0]),
                    _ => {
                        let (m, se) = mean_se(&v);
                        format!("{m:.digits$} ({se:.digits$})")
                    }
                }
            })
            .collect();
        let k = &row.key;
        let _ = writeln!(md, "| {} | {} % | {} | {} | {} |", k.env_id, k.non_expert_pct, k.n, k.k, cells.join(" | "));
    }
    md.push('\n');
}

/// The Markdown sections of the extras the runs have (none when none has).
pub fn render(md: &mut String, model: &ReportModel) {
    table(
        md,
        model,
        "Final evaluation of the last policy (mean (SE) over seeds)",
        "Each run's dedicated evaluation at its end (`final_eval_episodes` episodes with the mean action and reset draws of their own), beside the windowed final return above.",
        |e| e.final_eval.clone(),
        1,
    );
    table(
        md,
        model,
        "Held-out discriminator accuracy, expert vs agent (mean (SE) over seeds)",
        "At each evaluation, the discriminator's two-class accuracy F / (F + H) (D for GAIL) on expert trajectories that D_E does not come from and on the agent samples its minibatches did not draw, classes weighted equally; the mean over the final-return window of each run.",
        |e| e.heldout_acc.clone(),
        3,
    );
    table(
        md,
        model,
        "Held-out discriminator log-loss, expert vs agent (nats, mean (SE) over seeds)",
        "The same samples' two-class log-loss.",
        |e| e.heldout_logloss.clone(),
        3,
    );
    table(
        md,
        model,
        "Share of the policy loss's weight on D_N, offline methods (mean (SE) over seeds)",
        "Each offline run's `nonexpert_weight` (Σ over D_N rows of the policy loss's row weights / Σ over all its rows) averaged over the final-return window's evaluated rows and its last (the rows an export keeps). BC-all's is D_N's share of the rows (about |D_N| / (N + |D_N|)); a method below it leans on D_E, at 0 it ignores D_N. BC has none.",
        |e| e.nonexpert_weight.clone(),
        3,
    );
    table(
        md,
        model,
        "Share of PU-GAIL's discriminator steps with Kiryo's step (mean (SE) over seeds)",
        "Each PU-GAIL run's `pu_clamped` (the share of an iteration's discriminator steps whose estimated non-expert risk was below −β, so that the step raised it instead of descending the loss) averaged over the final-return window's evaluated rows and its last (the rows an export keeps).",
        |e| e.pu_clamped.clone(),
        3,
    );
}

/// Each task's non-expert definition, from its data build's summary.json
/// (`"from_random"` when the field is absent, as builds before it wrote).
pub fn definitions(dir: &Path, envs: &[String]) -> Vec<(String, String)> {
    envs.iter()
        .filter_map(|env| {
            let text = std::fs::read_to_string(super::super::layout::GridDir::new(dir).data(env).join("summary.json")).ok()?;
            let v: serde_json::Value = serde_json::from_str(&text).ok()?;
            let d = v.get("non_expert_definition").and_then(|d| d.as_str()).unwrap_or("from_random");
            Some((env.clone(), d.to_owned()))
        })
        .collect()
}

/// The sentence on how the tasks' non-expert sets were chosen.
pub fn render_definitions(md: &mut String, defs: &[(String, String)]) {
    if defs.is_empty() {
        return;
    }
    let say = |d: &str| match d {
        "plain" => "a fraction of the expert's return (the paper's definition)",
        _ => "a fraction of the way from the random policy to the expert (not the paper's definition)",
    };
    let _ = writeln!(md, "Non-expert sets (the D_N column's percentage):");
    for (env, d) in defs {
        let _ = writeln!(md, "- {env}: {}.", say(d));
    }
    md.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extras_are_read_from_the_window_and_absent_when_not_recorded() {
        let dir = std::env::temp_dir().join(format!("mgail-extras-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("summary.json"),
            r#"{"total_return": 1.0, "final_evaluation": {"mean": 812.5, "se": 3.0, "episodes": 50}}"#,
        )
        .unwrap();
        std::fs::write(
            dir.join("progress.csv"),
            "iteration,eval_return,heldout_acc,heldout_logloss,wall_sec\n0,1,,,0\n50,2,0.9,0.2,1\n90,3,0.7,0.6,2\n95,,,,3\n100,4,0.8,0.4,4\n",
        )
        .unwrap();
        // Window after iteration 60: the rows at 90 and 100.
        let e = read(&dir, 60);
        assert_eq!(e.final_eval, Some(812.5));
        let (acc, loss) = e.heldout.unwrap();
        assert!((acc - 0.75).abs() < 1e-12 && (loss - 0.5).abs() < 1e-12, "{e:?}");
        assert_eq!(e.nonexpert_weight, None);
        // An offline log: the window's rows that have the column, of those an
        // export keeps (the row at 3, not evaluated and not the last, is
        // not: with it the mean would be 0.633).
        let live = "iteration,gradient_steps,eval_return,nonexpert_weight,wall_sec\n0,0,1,,0\n1,10,,0.5,1\n2,20,2,0.25,2\n3,30,,0.9,3\n4,40,3,0.75,4\n";
        std::fs::write(dir.join("progress.csv"), live).unwrap();
        assert_eq!(read(&dir, 1).nonexpert_weight, Some(0.5));
        assert_eq!(read(&dir, 4).nonexpert_weight, None);
        // The live log and its export give the same extras.
        let exported = crate::experiment::export::evaluated_rows(live);
        assert_ne!(exported, live);
        for after in 0..4 {
            std::fs::write(dir.join("progress.csv"), live).unwrap();
            let from_live = read(&dir, after);
            std::fs::write(dir.join("progress.csv"), &exported).unwrap();
            assert_eq!(read(&dir, after), from_live, "after {after}");
        }
        assert_eq!(read(&dir, 1).pu_clamped, None);
        // PU-GAIL's log: its share of clamped steps.
        std::fs::write(
            dir.join("progress.csv"),
            "iteration,total_samples,eval_return,pu_clamped,wall_sec\n0,0,1,,0\n25,100,2,0.3,1\n50,200,3,0.1,2\n75,300,,0.6,3\n",
        )
        .unwrap();
        let e = read(&dir, 25);
        assert!((e.pu_clamped.unwrap() - 0.35).abs() < 1e-12, "{e:?}");
        assert_eq!(e.nonexpert_weight, None);
        std::fs::write(dir.join("summary.json"), r#"{"total_return": 1.0}"#).unwrap();
        std::fs::write(dir.join("progress.csv"), "iteration,eval_return,wall_sec\n0,1,0\n").unwrap();
        assert_eq!(read(&dir, 0), RunExtras::default());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
