//! Slurm job scripts for a planned grid: one job for the data builds and a
//! requeueable job array of the cells left, whose numbers equal the local
//! runner's (a cell's worker count is in its config, not taken from the
//! node).

use std::path::{Path, PathBuf};

use super::runner::{CellStatus, RunnerError, cell_status, load_plan};

/// Slurm settings of [`write_slurm`].
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// `--time` of each cell, e.g. `24:00:00`.
    pub time: String,
    /// `--cpus-per-task`; results do not depend on it (the worker count is
    /// in each cell's config).
    pub cpus_per_task: usize,
}

/// Writes `DIR/slurm/data.sbatch` (the data builds) and
/// `DIR/slurm/cells.sbatch` (a job array, one index per cell not yet done;
/// the ids are in the script, which sbatch copies at submission, so a
/// later `grid slurm` cannot change what a queued array runs), both
/// requeueable: a requeued cell resumes from its checkpoint. Returns the
/// two script paths and the number of array indices; with no cell left,
/// no array script is written (and a stale one is removed).
pub fn write_slurm(dir: &Path, exe: &Path, options: &SlurmOptions) -> Result<(PathBuf, PathBuf, usize), RunnerError> {
    let plan = load_plan(dir)?;
    let dir = std::path::absolute(dir).map_err(|source| RunnerError::Io { path: dir.to_owned(), source })?;
    let slurm = dir.join("slurm");
    std::fs::create_dir_all(slurm.join("logs")).map_err(|source| RunnerError::Io { path: slurm.clone(), source })?;
    let todo: Vec<&str> = plan.cells.iter().filter(|c| cell_status(&dir, &c.id) != CellStatus::Done).map(|c| c.id.as_str()).collect();
    let q = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', "'\\''"));
    let header = |name: &str, cpus: usize| {
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name=mgail-{}-{name}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --time={}\n#SBATCH --requeue\n",
            plan.grid.name, options.time
        );
        if let Some(p) = &options.partition {
            h.push_str(&format!("#SBATCH --partition={p}\n"));
        }
        h
    };
    let data = slurm.join("data.sbatch");
    let data_text = format!(
        "{}#SBATCH --output={}/data-%j.out\nset -euo pipefail\nexec {} grid data {}\n",
        header("data", options.cpus_per_task),
        slurm.join("logs").display(),
        q(exe),
        q(&dir)
    );
    let cells = slurm.join("cells.sbatch");
    crate::io::write_atomic(&data, data_text.as_bytes()).map_err(|source| RunnerError::Io { path: data.clone(), source })?;
    if todo.is_empty() {
        match std::fs::remove_file(&cells) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(RunnerError::Io { path: cells, source: e }),
            _ => return Ok((data, cells, 0)),
        }
    }
    let ids: String = todo.iter().map(|id| format!("  {}\n", q(Path::new(id)))).collect();
    let cells_text = format!(
        "{}#SBATCH --array=0-{}\n#SBATCH --output={}/cell-%A_%a.out\nset -euo pipefail\nIDS=(\n{ids})\nexec {} grid cell {} \"${{IDS[$SLURM_ARRAY_TASK_ID]}}\"\n",
        header("cells", options.cpus_per_task),
        todo.len() - 1,
        slurm.join("logs").display(),
        q(exe),
        q(&dir)
    );
    crate::io::write_atomic(&cells, cells_text.as_bytes()).map_err(|source| RunnerError::Io { path: cells.clone(), source })?;
    Ok((data, cells, todo.len()))
}
