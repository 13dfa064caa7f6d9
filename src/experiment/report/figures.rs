//! The learning-curve figures of a [`ReportModel`]: one per row, the mean
//! evaluation return of every column against agent samples (iteration ×
//! K), with a ±SE band over seeds; SVG and a PNG beside it.

use std::path::{Path, PathBuf};

use super::ReportError;
use super::model::ReportModel;
use crate::plot::{Series, line_chart};

/// Draws the figure of every row with curves into `out`; returns the SVG
/// paths in row order.
pub fn render(model: &ReportModel, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut files = Vec::new();
    for row in model.rows.iter().filter(|r| r.has_curves()) {
        let series: Vec<Series> = row
            .cells
            .iter()
            .filter(|c| !c.runs.curve.is_empty())
            .map(|c| {
                let values: Vec<(f64, Vec<f64>)> =
                    c.runs.curve.iter().map(|(&it, v)| ((it as usize * row.key.k) as f64, v.clone())).collect();
                Series::mean_se(c.col.label(), &values)
            })
            .collect();
        let path = out.join(row.figure_name());
        line_chart(&path, &row.figure_title(), "agent samples", "evaluation return", &series, &[])
            .map_err(|message| ReportError::Figure { message })?;
        files.push(path);
    }
    Ok(files)
}
