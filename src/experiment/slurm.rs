//! Slurm job scripts for a planned grid: one job for the data builds and a
//! requeueable job array of the cells left, whose numbers equal the local
//! runner's (a cell's worker count is in its config, not taken from the
//! node).

use std::path::{Path, PathBuf};

use super::runner::{CellStatus, RunnerError, Selection, cell_status, load_plan, schedule};

/// Slurm settings of [`write_slurm`].
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// `--time` of each cell, e.g. `24:00:00`.
    pub time: String,
    /// `--cpus-per-task`; results do not depend on it (the worker count is
    /// in each cell's config).
    pub cpus_per_task: usize,
    /// Most tasks in one job array; larger grids get several arrays (Slurm's
    /// default `MaxArraySize` of 1001 allows indices up to 1000).
    pub max_array_size: usize,
    /// Glob patterns of the cell ids to run (all cells if empty), as in
    /// [`Selection`]; the data job builds only the selected cells' tasks.
    pub only: Vec<String>,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        Self { partition: None, time: "24:00:00".into(), cpus_per_task: 2, max_array_size: 1000, only: Vec::new() }
    }
}

/// What [`write_slurm`] wrote.
#[derive(Debug, Clone)]
pub struct SlurmScripts {
    /// The data builds' job.
    pub data: PathBuf,
    /// The job arrays of the cells left (none when no cell is left).
    pub arrays: Vec<PathBuf>,
    /// Cells in the arrays.
    pub cells: usize,
}

/// Writes `DIR/slurm/data.sbatch` (the data builds) and
/// `DIR/slurm/cells-I.sbatch`, job arrays of at most `max_array_size`
/// tasks, one per cell not yet done. The ids are in the scripts, which
/// sbatch copies at submission, so a later `grid slurm` cannot change what
/// a queued array runs. All are requeueable: a requeued cell resumes from
/// its checkpoint. Array scripts of an earlier call are removed first.
pub fn write_slurm(dir: &Path, exe: &Path, options: &SlurmOptions) -> Result<SlurmScripts, RunnerError> {
    let plan = load_plan(dir)?;
    let dir = std::path::absolute(dir).map_err(|source| RunnerError::Io { path: dir.to_owned(), source })?;
    let slurm = dir.join("slurm");
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| RunnerError::Io { path, source }
    };
    std::fs::create_dir_all(slurm.join("logs")).map_err(io(&slurm))?;
    for entry in std::fs::read_dir(&slurm).map_err(io(&slurm))?.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("cells") && name.ends_with(".sbatch") {
            std::fs::remove_file(entry.path()).map_err(io(&entry.path()))?;
        }
    }
    let selection = Selection::new(&plan, &dir.join("plan.json"), &options.only)?;
    // Task by task, each in the local runner's order, so that the arrays'
    // first tasks (which a busy cluster starts first) cover every
    // configuration at the first seeds.
    let todo: Vec<&str> = plan
        .grid
        .envs
        .iter()
        .flat_map(|env| schedule(plan.cells.iter().filter(|c| &c.env_id == env && selection.contains(c))))
        .filter(|c| cell_status(&dir, &c.id) != CellStatus::Done)
        .map(|c| c.id.as_str())
        .collect();
    let q = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', "'\\''"));
    // Job names and #SBATCH values are not shell-quoted: keep them plain.
    let name: String = plan.grid.name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    let header = |job: &str| {
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name=mgail-{name}-{job}\n#SBATCH --cpus-per-task={}\n#SBATCH --time={}\n#SBATCH --requeue\n",
            options.cpus_per_task, options.time
        );
        if let Some(p) = &options.partition {
            h.push_str(&format!("#SBATCH --partition={p}\n"));
        }
        h
    };
    let logs = slurm.join("logs");
    let data = slurm.join("data.sbatch");
    let only: String = options.only.iter().map(|p| format!(" --only {}", q(Path::new(p)))).collect();
    let data_text = format!(
        "{}#SBATCH --output={}/data-%j.out\nset -euo pipefail\nexec {} grid data {}{only}\n",
        header("data"),
        logs.display(),
        q(exe),
        q(&dir)
    );
    crate::io::write_atomic(&data, data_text.as_bytes()).map_err(io(&data))?;
    let mut arrays = Vec::new();
    for (i, chunk) in todo.chunks(options.max_array_size.max(1)).enumerate() {
        let ids: String = chunk.iter().map(|id| format!("  {}\n", q(Path::new(id)))).collect();
        let text = format!(
            "{}#SBATCH --array=0-{}\n#SBATCH --output={}/cell-%A_%a.out\nset -euo pipefail\nIDS=(\n{ids})\nexec {} grid cell {} \"${{IDS[$SLURM_ARRAY_TASK_ID]}}\"\n",
            header("cells"),
            chunk.len() - 1,
            logs.display(),
            q(exe),
            q(&dir)
        );
        let path = slurm.join(format!("cells-{i}.sbatch"));
        crate::io::write_atomic(&path, text.as_bytes()).map_err(io(&path))?;
        arrays.push(path);
    }
    Ok(SlurmScripts { data, arrays, cells: todo.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_grids_get_several_arrays_within_the_size_limit() {
        let dir = std::env::temp_dir().join(format!("mgail-slurm-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("grids/paper-small.toml")).unwrap();
        let grid: crate::experiment::grid::Grid = toml::from_str(&text).unwrap();
        let plan = grid.plan().unwrap();
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("plan.json"), serde_json::to_string(&plan).unwrap()).unwrap();
        let s = write_slurm(&dir, Path::new("/bin/mgail"), &SlurmOptions::default()).unwrap();
        assert_eq!(s.cells, 1260);
        assert_eq!(s.arrays.len(), 2);
        let first = std::fs::read_to_string(&s.arrays[0]).unwrap();
        let second = std::fs::read_to_string(&s.arrays[1]).unwrap();
        assert!(first.contains("#SBATCH --array=0-999\n") && second.contains("#SBATCH --array=0-259\n"));
        assert!(first.contains("--job-name=mgail-paper-small-cells"));
        // Every cell exactly once: task by task in the grid's order, and
        // within a task seed by seed.
        let ids_of = |texts: &[String]| -> Vec<String> {
            texts
                .iter()
                .flat_map(|t| {
                    t.lines().filter(|l| l.starts_with("  '")).map(|l| l.trim().trim_matches('\'').to_owned()).collect::<Vec<_>>()
                })
                .collect()
        };
        let ids = ids_of(&[first, second]);
        let mut sorted = ids.clone();
        sorted.sort();
        let mut all: Vec<String> = plan.cells.iter().map(|c| c.id.clone()).collect();
        all.sort();
        assert_eq!(sorted, all);
        let cell = |id: &str| plan.cells.iter().find(|c| c.id == id).unwrap();
        let keys: Vec<(usize, u64)> =
            ids.iter().map(|id| (plan.grid.envs.iter().position(|e| *e == cell(id).env_id).unwrap(), cell(id).config.seed)).collect();
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "not task by task, seed by seed");
        // A selection: only seed 0, and the data job is told so.
        let only = SlurmOptions { only: vec!["*_s0_*".into()], ..SlurmOptions::default() };
        let s = write_slurm(&dir, Path::new("/bin/mgail"), &only).unwrap();
        let ids = ids_of(&[std::fs::read_to_string(&s.arrays[0]).unwrap()]);
        assert_eq!(s.arrays.len(), 1);
        assert_eq!(ids.len(), plan.cells.iter().filter(|c| c.config.seed == 0).count());
        assert!(ids.iter().all(|id| cell(id).config.seed == 0));
        assert!(
            std::fs::read_to_string(&s.data).unwrap().contains(" grid data ")
                && std::fs::read_to_string(&s.data).unwrap().contains(" --only '*_s0_*'\n")
        );
        // A smaller limit splits further, and stale scripts go.
        let s = write_slurm(&dir, Path::new("/bin/mgail"), &SlurmOptions { max_array_size: 700, ..SlurmOptions::default() }).unwrap();
        assert_eq!(s.arrays.len(), 2);
        let s = write_slurm(&dir, Path::new("/bin/mgail"), &SlurmOptions { max_array_size: 500, ..SlurmOptions::default() }).unwrap();
        assert_eq!(s.arrays.len(), 3);
        let left = std::fs::read_dir(dir.join("slurm"))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".sbatch"))
            .count();
        assert_eq!(left, 4, "data + 3 arrays");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
