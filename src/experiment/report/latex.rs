//! The LaTeX tables (`tables.tex`) of a [`ReportModel`]: the paper's
//! Tables 1–4 layout, one `tabular` per metric.

use std::fmt::Write as _;

use super::markdown::mean_se_text;
use super::model::{ColKey, Metric, ReportModel};

/// A column heading with λ and ω in math mode.
pub(super) fn tex_label(c: &ColKey) -> String {
    c.label().replace('λ', "$\\lambda$").replace('ω', "$\\omega$")
}

/// Every table.
pub fn render(model: &ReportModel) -> String {
    let mut tex = String::new();
    for metric in Metric::ALL {
        means_table(&mut tex, model, metric);
    }
    tex
}

fn means_table(tex: &mut String, model: &ReportModel, metric: Metric) {
    let cols = &model.cols;
    let _ = writeln!(
        tex,
        "% {}\n\\begin{{tabular}}{{llrr{}}}\n\\hline\ntask & $D_N$ & $N$ & $K$ & {} \\\\\n\\hline",
        metric.title(),
        "r".repeat(cols.len()),
        cols.iter().map(tex_label).collect::<Vec<_>>().join(" & ")
    );
    for row in &model.rows {
        let cells: Vec<String> = cols
            .iter()
            .map(|c| match mean_se_text(row, c, metric) {
                Some((text, true)) => format!("\\textbf{{{text}}}"),
                Some((text, false)) => text,
                None => "--".into(),
            })
            .collect();
        let k = &row.key;
        let _ = writeln!(tex, "{} & {}\\% & {} & {} & {} \\\\", k.env_id, k.non_expert_pct, k.n, k.k, cells.join(" & "));
    }
    let _ = writeln!(tex, "\\hline\n\\end{{tabular}}\n");
}
