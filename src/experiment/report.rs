//! Reports on a grid: tables laid out like the paper's Tables 1–4 (rows:
//! task × non-expert set × N × K; columns: method × λ × ω; "mean (SE)" over
//! seeds, the best two of a row in bold), with a bootstrap confidence
//! interval of each mean and an exact permutation test of each method
//! against GAIL, wall time per cell, learning-curve figures per row, and a
//! list of the cells still missing. GAIL's runs (made with a task's first
//! non-expert set, which GAIL does not learn from) fill the GAIL column of
//! every set's row.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::RngExt;
use serde::Serialize;

use super::grid::{Cell, Plan};
use crate::eval::{final_return, mean_se, total_return};
use crate::il::Method;
use crate::il::run::read_curve;
use crate::io::write_atomic;
use crate::plot::{Series, line_chart};
use crate::rng;

/// A table row: one task, non-expert set, N and K.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct RowKey {
    /// Position of the environment in the grid (rows follow the grid's order).
    pub env_rank: usize,
    /// Environment.
    pub env_id: String,
    /// Non-expert set, percent of the expert's return targeted.
    pub non_expert_pct: u32,
    /// N.
    pub n: usize,
    /// K.
    pub k: usize,
}

/// A table column: a method with its weights.
#[derive(Debug, Clone, PartialEq, PartialOrd, Serialize)]
pub struct ColKey {
    /// Method.
    pub method: Method,
    /// λ (0 for GAIL).
    pub lambda: f64,
    /// ω (MM-GAIL only, else 0).
    pub omega: f64,
}

impl ColKey {
    fn label(&self) -> String {
        match self.method {
            Method::Gail => "GAIL".into(),
            Method::UGail => format!("U-GAIL λ={}", self.lambda),
            Method::VGail => format!("V-GAIL λ={}", self.lambda),
            Method::MGail => format!("M-GAIL λ={}", self.lambda),
            Method::MmGail => format!("MM-GAIL λ={} ω={}", self.lambda, self.omega),
        }
    }
}

/// Per-seed results of one table cell.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Entry {
    /// Total return per finished seed.
    pub total: Vec<f64>,
    /// Final return per finished seed.
    pub final_: Vec<f64>,
    /// Evaluation returns of the seeds at each iteration.
    #[serde(skip)]
    curve: BTreeMap<u64, Vec<f64>>,
    /// Wall seconds of the finished runs.
    pub wall_secs: Vec<f64>,
    /// CPU seconds per run, of the runs that recorded them.
    pub cpu_secs: Vec<f64>,
}

/// 95 % bootstrap interval of the mean (percentile method, `draws`
/// resamples from a generator seeded with `seed`).
pub fn bootstrap_ci(xs: &[f64], draws: usize, seed: u64) -> Option<(f64, f64)> {
    if xs.len() < 2 {
        return None;
    }
    let mut r = rng::from_seed(seed);
    let mut means: Vec<f64> =
        (0..draws).map(|_| (0..xs.len()).map(|_| xs[r.random_range(0..xs.len())]).sum::<f64>() / xs.len() as f64).collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * (draws - 1) as f64).round() as usize).min(draws - 1)];
    Some((at(0.025), at(0.975)))
}

/// Two-sided permutation test of equal means: the fraction of the
/// relabellings of `a ∪ b` whose |mean difference| is at least the observed
/// one. Exact (every split) when there are at most 20 000 splits, else
/// `20 000` random ones from a seeded generator.
pub fn permutation_p(a: &[f64], b: &[f64], seed: u64) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let all: Vec<f64> = a.iter().chain(b).copied().collect();
    let (n, na) = (all.len(), a.len());
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    let observed = (mean(a) - mean(b)).abs() - 1e-12;
    let diff_of = |mask: &[bool]| {
        let (mut sa, mut sb) = (0.0, 0.0);
        for (x, &in_a) in all.iter().zip(mask) {
            if in_a { sa += x } else { sb += x }
        }
        (sa / na as f64 - sb / (n - na) as f64).abs()
    };
    let splits = (0..na).fold(1.0f64, |acc, i| acc * (n - i) as f64 / (i + 1) as f64);
    let (mut hits, mut total) = (0usize, 0usize);
    if splits <= 20_000.0 && n < 64 {
        for bits in 0u64..(1u64 << n) {
            if bits.count_ones() as usize != na {
                continue;
            }
            let mask: Vec<bool> = (0..n).map(|i| bits >> i & 1 == 1).collect();
            total += 1;
            hits += usize::from(diff_of(&mask) >= observed);
        }
    } else {
        let mut r = rng::from_seed(seed);
        for _ in 0..20_000 {
            let mut idx: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                idx.swap(i, r.random_range(0..=i));
            }
            let mut mask = vec![false; n];
            for &i in &idx[..na] {
                mask[i] = true;
            }
            total += 1;
            hits += usize::from(diff_of(&mask) >= observed);
        }
    }
    Some(hits as f64 / total as f64)
}

/// What a report found.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Cells of the plan not finished yet.
    pub missing: Vec<String>,
    /// Finished cells.
    pub done: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
}

fn row_key(plan: &Plan, c: &Cell) -> RowKey {
    let env_rank = plan.grid.envs.iter().position(|e| *e == c.env_id).unwrap_or(usize::MAX);
    RowKey {
        env_rank,
        env_id: c.env_id.clone(),
        non_expert_pct: (c.non_expert * 100.0).round() as u32,
        n: c.n,
        k: c.config.samples_per_iteration,
    }
}

fn col_key(c: &Cell) -> ColKey {
    let m = &c.config.method;
    let lambda = if m.method == Method::Gail { 0.0 } else { m.lambda };
    let omega = if m.method == Method::MmGail { m.omega } else { 0.0 };
    ColKey { method: m.method, lambda, omega }
}

/// Every cell with the table row it goes in, and whether that is its own
/// row (`false`: a GAIL cell shown in another non-expert set's row). GAIL
/// does not learn from the non-expert set, so a plan runs it with the
/// first set only, and its cells go in the rows of every set of the task
/// that has no GAIL cell of its own with the same config (plans made
/// before that ran GAIL with every set; their cells stay in their rows).
fn placements(plan: &Plan) -> Vec<(&Cell, RowKey, bool)> {
    let mut out: Vec<(&Cell, RowKey, bool)> = plan.cells.iter().map(|c| (c, row_key(plan, c), true)).collect();
    let gail: Vec<&Cell> = plan.cells.iter().filter(|c| c.config.method.method == Method::Gail).collect();
    for cell in &gail {
        let sets = plan.data.get(&cell.env_id).map(|d| d.non_expert_fractions.clone()).unwrap_or_default();
        let has = |ne: f64| gail.iter().any(|g| g.env_id == cell.env_id && g.n == cell.n && g.non_expert == ne && g.config == cell.config);
        // The cells of the first set that has them fill the other rows.
        if sets.iter().find(|&&ne| has(ne)) != Some(&cell.non_expert) {
            continue;
        }
        for &ne in &sets {
            if !has(ne) {
                let mut rk = row_key(plan, cell);
                rk.non_expert_pct = (ne * 100.0).round() as u32;
                out.push((cell, rk, false));
            }
        }
    }
    out
}

/// Writes the report of the grid in `dir` into `out`.
pub fn report(dir: &Path, plan: &Plan, out: &Path) -> Result<Report, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut table: BTreeMap<RowKey, Vec<(ColKey, Entry)>> = BTreeMap::new();
    let mut cols: Vec<ColKey> = Vec::new();
    let mut missing = Vec::new();
    let mut done = 0;
    let (mut cpu_total, mut with_usage) = (0.0, 0);
    // (id, wall seconds, CPU seconds) of each finished cell.
    let mut per_cell: Vec<(String, Option<f64>, Option<f64>)> = Vec::new();
    let placed = placements(plan);
    let shared_gail = placed.iter().any(|(_, _, own)| !own);
    for (cell, rk, own_row) in placed {
        let ck = col_key(cell);
        if !cols.contains(&ck) {
            cols.push(ck.clone());
        }
        let row = table.entry(rk).or_default();
        if !row.iter().any(|(c, _)| *c == ck) {
            row.push((ck.clone(), Entry::default()));
        }
        let cdir = dir.join("cells").join(&cell.id);
        if !cdir.join("summary.json").exists() {
            if own_row {
                missing.push(cell.id.clone());
            }
            continue;
        }
        let curve = read_curve(&cdir.join("progress.csv")).map_err(|e| e.to_string())?;
        let entry = &mut row.iter_mut().find(|(c, _)| *c == ck).expect("inserted").1;
        entry.total.push(total_return(&curve).ok_or("empty curve")?);
        entry.final_.push(final_return(&curve, cell.config.iterations).ok_or("empty curve")?.value);
        for &(it, r) in &curve {
            entry.curve.entry(it).or_default().push(r);
        }
        let wall = super::runner::cell_wall_secs(dir, &cell.id);
        if let Some(w) = wall {
            entry.wall_secs.push(w);
        }
        let cpu = super::runner::cell_usage(&cdir).map(|(cpu, _)| cpu);
        if let Some(cpu) = cpu {
            entry.cpu_secs.push(cpu);
        }
        // A cell shown in several rows counts once.
        if own_row {
            if let Some(cpu) = cpu {
                cpu_total += cpu;
                with_usage += 1;
            }
            per_cell.push((cell.id.clone(), wall, cpu));
            done += 1;
        }
    }
    cols.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    for row in table.values_mut() {
        row.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
    }

    let mut files = Vec::new();
    let mut md = format!("# Report: {}\n\n{done} of {} cells done", plan.grid.name, plan.cells.len());
    if with_usage > 0 {
        let _ = write!(md, "; compute: at least {:.1} CPU-hours over the {with_usage} that recorded it", cpu_total / 3600.0);
    }
    md.push_str(".\n\n");
    if shared_gail {
        md.push_str(
            "GAIL does not learn from the non-expert set: its runs, made with the first set, are the GAIL column of every set's row \
             (the same runs, so the rows' tests against GAIL share them).\n\n",
        );
    }
    let mut tex = String::new();
    for (title, pick) in [("Total return", 0), ("Final return", 1)] {
        let values = |e: &Entry| if pick == 0 { e.total.clone() } else { e.final_.clone() };
        let _ = writeln!(md, "## {title} (mean (SE) over seeds; bold: best two of the row)\n");
        let _ = writeln!(md, "| task | D_N | N | K | {} |", cols.iter().map(ColKey::label).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(md, "|---|---|---|---|{}", "---|".repeat(cols.len()));
        let _ = writeln!(
            tex,
            "% {title}\n\\begin{{tabular}}{{llrr{}}}\n\\hline\ntask & $D_N$ & $N$ & $K$ & {} \\\\\n\\hline",
            "r".repeat(cols.len()),
            cols.iter().map(|c| c.label().replace('λ', "$\\lambda$").replace('ω', "$\\omega$")).collect::<Vec<_>>().join(" & ")
        );
        for (rk, row) in &table {
            let means: Vec<Option<f64>> = cols
                .iter()
                .map(|c| row.iter().find(|(k, _)| k == c).map(|(_, e)| values(e)).filter(|v| !v.is_empty()).map(|v| mean_se(&v).0))
                .collect();
            let mut ranked: Vec<f64> = means.iter().flatten().copied().collect();
            ranked.sort_by(|a, b| b.total_cmp(a));
            let bold_from = ranked.get(1).or(ranked.first()).copied().unwrap_or(f64::INFINITY);
            let (mut md_cells, mut tex_cells) = (Vec::new(), Vec::new());
            for (c, m) in cols.iter().zip(&means) {
                let v = row.iter().find(|(k, _)| k == c).map(|(_, e)| values(e)).unwrap_or_default();
                match m {
                    Some(m) => {
                        let (_, se) = mean_se(&v);
                        // One seed has no spread to show.
                        let text = if v.len() < 2 { format!("{m:.1} (–)") } else { format!("{m:.1} ({se:.1})") };
                        let bold = *m >= bold_from;
                        md_cells.push(if bold { format!("**{text}**") } else { text.clone() });
                        tex_cells.push(if bold { format!("\\textbf{{{text}}}") } else { text });
                    }
                    None => {
                        md_cells.push("–".into());
                        tex_cells.push("--".into());
                    }
                }
            }
            let _ = writeln!(md, "| {} | {} % | {} | {} | {} |", rk.env_id, rk.non_expert_pct, rk.n, rk.k, md_cells.join(" | "));
            let _ = writeln!(tex, "{} & {}\\% & {} & {} & {} \\\\", rk.env_id, rk.non_expert_pct, rk.n, rk.k, tex_cells.join(" & "));
        }
        let _ = writeln!(tex, "\\hline\n\\end{{tabular}}\n");
        md.push('\n');
    }

    // Intervals and tests against GAIL, on the total and the final return;
    // who leads where, by total return.
    let mut leads = Vec::new();
    for (title, pick) in [("Total return", 0), ("Final return", 1)] {
        let values = |e: &Entry| if pick == 0 { e.total.clone() } else { e.final_.clone() };
        let _ = writeln!(md, "## {title}: 95 % bootstrap interval of the mean, and p against GAIL\n");
        let _ = writeln!(
            md,
            "Exact two-sided permutation test of equal means over seeds (a random 20 000 relabellings when there are more); p ≥ 0.05 reads \"not clearly different from GAIL\". The second test is against M-GAIL (at the paper's λ = 0.5 when the row has it, else its smallest λ).\n"
        );
        let _ = writeln!(md, "| task | D_N | N | K | method | seeds | mean | 95 % CI | p vs GAIL | p vs M-GAIL | wall s/run | CPU h/run |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (rk, row) in &table {
            let gail = row.iter().find(|(k, _)| k.method == Method::Gail).map(|(_, e)| values(e)).unwrap_or_default();
            let mgails: Vec<&(ColKey, Entry)> = row.iter().filter(|(k, _)| k.method == Method::MGail).collect();
            let mgail = mgails.iter().find(|(k, _)| k.lambda == 0.5).or(mgails.first()).map(|(k, e)| (k.clone(), values(e)));
            let mut best: Option<(f64, String)> = None;
            for (c, e) in row {
                let v = values(e);
                if v.is_empty() {
                    continue;
                }
                let (m, _) = mean_se(&v);
                if best.as_ref().is_none_or(|(b, _)| m > *b) {
                    best = Some((m, c.label()));
                }
                let ci = bootstrap_ci(&v, 2000, 7).map(|(l, h)| format!("[{l:.1}, {h:.1}]")).unwrap_or_else(|| "–".into());
                let p = if c.method == Method::Gail {
                    "–".into()
                } else {
                    permutation_p(&v, &gail, 11).map(|p| format!("{p:.3}")).unwrap_or_else(|| "–".into())
                };
                let p_m = match &mgail {
                    Some((k, _)) if k == c => "–".into(),
                    Some((_, m)) => permutation_p(&v, m, 13).map(|p| format!("{p:.3}")).unwrap_or_else(|| "–".into()),
                    None => "–".into(),
                };
                let wall = if e.wall_secs.is_empty() { "–".into() } else { format!("{:.0}", mean_se(&e.wall_secs).0) };
                let cpu = if e.cpu_secs.is_empty() { "–".into() } else { format!("{:.3}", mean_se(&e.cpu_secs).0 / 3600.0) };
                let _ = writeln!(
                    md,
                    "| {} | {} % | {} | {} | {} | {} | {m:.1} | {ci} | {p} | {p_m} | {wall} | {cpu} |",
                    rk.env_id,
                    rk.non_expert_pct,
                    rk.n,
                    rk.k,
                    c.label(),
                    v.len()
                );
            }
            if let (0, Some((m, label))) = (pick, best) {
                leads.push(format!(
                    "- {} (D_N {} %, N = {}, K = {}): {label} leads with a total return of {m:.1}.",
                    rk.env_id, rk.non_expert_pct, rk.n, rk.k
                ));
            }
        }
        md.push('\n');
    }
    let _ = writeln!(md, "## Who leads where\n\n{}\n", leads.join("\n"));

    // One figure per row: the mean evaluation curve of every column.
    let _ = writeln!(md, "## Learning curves (mean ± SE over seeds)\n");
    for (rk, row) in &table {
        let series: Vec<Series> = row
            .iter()
            .filter(|(_, e)| !e.curve.is_empty())
            .map(|(c, e)| {
                let values: Vec<(f64, Vec<f64>)> = e.curve.iter().map(|(&it, v)| ((it as usize * rk.k) as f64, v.clone())).collect();
                Series::mean_se(c.label(), &values)
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let name = format!("curves-{}-ne{}-n{}-k{}.svg", rk.env_id.to_lowercase(), rk.non_expert_pct, rk.n, rk.k);
        let title = format!("{}: D_N {} %, N = {}, K = {}", rk.env_id, rk.non_expert_pct, rk.n, rk.k);
        line_chart(&out.join(&name), &title, "agent samples", "evaluation return", &series, &[])?;
        let _ = writeln!(md, "![{title}]({name})\n");
        files.push(out.join(name));
    }
    if !per_cell.is_empty() {
        let _ = writeln!(md, "## Compute per cell\n\n| cell | wall s | CPU h |\n|---|---|---|");
        let show = |v: Option<f64>, scale: f64, digits: usize| v.map(|v| format!("{:.*}", digits, v / scale)).unwrap_or_else(|| "–".into());
        for (id, wall, cpu) in &per_cell {
            let _ = writeln!(md, "| {id} | {} | {} |", show(*wall, 1.0, 0), show(*cpu, 3600.0, 4));
        }
        md.push('\n');
    }
    if !missing.is_empty() {
        let _ = writeln!(
            md,
            "## Missing cells ({})\n\n{}\n",
            missing.len(),
            missing.iter().map(|m| format!("- {m}")).collect::<Vec<_>>().join("\n")
        );
    }
    for (name, text) in [("report.md", &md), ("tables.tex", &tex)] {
        let path = out.join(name);
        write_atomic(&path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
        files.push(path);
    }
    Ok(Report { missing, done, files })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_test_on_known_cases() {
        // Identical samples: every relabelling is as extreme, p = 1.
        assert_eq!(permutation_p(&[1.0, 2.0], &[1.0, 2.0], 0), Some(1.0));
        // Complete separation, 3 vs 3: only the 2 extreme splits of 20 reach it.
        let p = permutation_p(&[10.0, 11.0, 12.0], &[1.0, 2.0, 3.0], 0).unwrap();
        assert!((p - 2.0 / 20.0).abs() < 1e-12, "{p}");
        assert_eq!(permutation_p(&[], &[1.0], 0), None);
    }

    /// Writes a finished cell whose evaluations are all `value`.
    fn finished(dir: &Path, id: &str, value: f64) {
        let c = dir.join("cells").join(id);
        std::fs::create_dir_all(&c).unwrap();
        std::fs::write(c.join("summary.json"), "{}").unwrap();
        std::fs::write(c.join("progress.csv"), format!("iteration,eval_return,wall_sec\n5,{value},1\n10,{value},2\n")).unwrap();
        std::fs::write(c.join("usage.csv"), "cpu_secs,wall_secs,ok\n3.0,2.0,true\n").unwrap();
    }

    /// GAIL runs with the first non-expert set only, and is shown in every
    /// set's row; a plan that ran it with every set keeps each in its row.
    #[test]
    fn gail_cells_fill_every_sets_row_once() {
        let grid = |sets: &str| -> super::super::grid::Grid {
            toml::from_str(&format!(
                "name = \"r\"\nenvs = [\"Hopper-v5\"]\nnon_expert = {sets}\nn = [100]\nk = [1000]\nseeds = [0]\n\
                 iterations = 10\neval_every = 5\n[[methods]]\nmethod = \"gail\"\n[[methods]]\nmethod = \"m-gail\"\n"
            ))
            .unwrap()
        };
        let dir = std::env::temp_dir().join(format!("mgail-report-gail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut plan = grid("[0.5, 0.7]").plan().unwrap();
        assert_eq!(plan.cells.len(), 3);
        for (c, v) in plan.cells.iter().zip([100.0, 200.0, 300.0]) {
            finished(&dir, &c.id, v);
        }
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
        let gail70 = old.cells.iter().find(|c| c.config.method.method == Method::Gail).unwrap().clone();
        finished(&dir, &gail70.id, 150.0);
        plan.cells.insert(1, gail70);
        let r = report(&dir, &plan, &dir.join("out")).unwrap();
        assert_eq!(r.done, 4);
        let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
        assert!(md.contains("| Hopper-v5 | 50 % | 100 | 1000 | **100.0 (–)** | **200.0 (–)** |"), "{md}");
        assert!(md.contains("| Hopper-v5 | 70 % | 100 | 1000 | **150.0 (–)** | **300.0 (–)** |"), "{md}");
        assert!(!md.contains("made with the first set"), "{md}");

        // A GAIL cell not finished is missing once.
        std::fs::remove_dir_all(dir.join("cells").join(&plan.cells[0].id)).unwrap();
        let r = report(&dir, &plan, &dir.join("out")).unwrap();
        assert_eq!(r.missing, vec![plan.cells[0].id.clone()]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bootstrap_interval_brackets_the_mean() {
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        let (lo, hi) = bootstrap_ci(&xs, 4000, 1).unwrap();
        assert!(lo < 3.0 && hi > 3.0 && lo >= 1.0 && hi <= 5.0, "{lo} {hi}");
        assert_eq!(bootstrap_ci(&[2.0], 100, 0), None);
    }
}
