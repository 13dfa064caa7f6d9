//! Slurm job scripts for a planned grid: one job for the data builds and a
//! requeueable job array of the cells left, whose numbers equal the local
//! runner's (a cell's worker count is in its config, not taken from the
//! node). The settings and their validation are in `slurm::options`.

mod options;

use std::path::{Path, PathBuf};

use options::invalid;
pub use options::{DEFAULT_CPUS_PER_TASK, DEFAULT_MAX_ARRAY_SIZE, DEFAULT_TIME, GridSlurm, SlurmError, SlurmOptions, is_slurm_time};

use super::runner::{CellStatus, RunnerError, Selection, cell_status, load_plan, schedule};

/// `dir/pattern` as an `#SBATCH --output` value, where `pattern` is
/// mgail's own file name with sbatch's filename patterns (`data-%j.out`).
/// sbatch reads its directives with a parser of its own (no shell): `%`
/// starts a filename pattern (`%j`, so a literal one in `dir` is written
/// `%%`, while the pattern's stay single, so that each job and array task
/// gets its own log), whitespace ends the value and `#` starts a comment
/// unless quoted, and a backslash escapes the next character. A plain path
/// is written as it is; any other is double-quoted with `"` and `\`
/// escaped. A path with a control character cannot be written into a
/// one-line directive at all.
fn sbatch_path(dir: &Path, pattern: &str) -> Result<String, SlurmError> {
    let text = dir.to_str().ok_or_else(|| invalid("DIR", &dir.display().to_string(), "must be valid UTF-8 to go into a job script"))?;
    if text.chars().any(char::is_control) {
        return Err(invalid("DIR", text, "must not contain control characters (a newline would end an #SBATCH line)"));
    }
    let text = format!("{}/{pattern}", text.trim_end_matches('/').replace('%', "%%"));
    if text.chars().all(|c| c.is_ascii_alphanumeric() || "/_.,+-=:@%".contains(c)) {
        Ok(text)
    } else {
        Ok(format!("\"{}\"", text.replace('\\', "\\\\").replace('"', "\\\"")))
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

/// What [`submit`] submitted: Slurm's job ids.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submitted {
    /// The data builds' job.
    pub data_job: String,
    /// Each cell array's job, in the order of [`SlurmScripts::arrays`].
    pub array_jobs: Vec<String>,
}

/// Submits the scripts with `sbatch`: the data job, then every cell array
/// depending on it (`--dependency=afterok`), so that no cell starts before
/// its data exist. An sbatch that fails is an error with its message.
pub fn submit(scripts: &SlurmScripts) -> Result<Submitted, SlurmError> {
    let sbatch = |args: &[std::ffi::OsString], script: &Path| -> Result<String, SlurmError> {
        let out = std::process::Command::new("sbatch")
            .args(args)
            .arg(script)
            .output()
            .map_err(|source| RunnerError::Io { path: "sbatch".into(), source })?;
        if !out.status.success() {
            return Err(SlurmError::Submit { script: script.to_owned(), message: String::from_utf8_lossy(&out.stderr).trim().to_owned() });
        }
        // `--parsable` prints `id` or `id;cluster`.
        Ok(String::from_utf8_lossy(&out.stdout).trim().split(';').next().unwrap_or_default().to_owned())
    };
    let data_job = sbatch(&["--parsable".into()], &scripts.data)?;
    let mut array_jobs = Vec::new();
    for array in &scripts.arrays {
        array_jobs.push(sbatch(&["--parsable".into(), format!("--dependency=afterok:{data_job}").into()], array)?);
    }
    Ok(Submitted { data_job, array_jobs })
}

/// Writes `DIR/slurm/data.sbatch` (the data builds) and
/// `DIR/slurm/cells-I.sbatch`, job arrays of at most `max_array_size`
/// tasks, one per cell not yet done. The ids are in the scripts, which
/// sbatch copies at submission, so a later `grid slurm` cannot change what
/// a queued array runs. All are requeueable: a requeued cell resumes from
/// its checkpoint. Array scripts of an earlier call are removed first.
/// The options are validated before any file is touched, then put over
/// the grid file's `[slurm]` table ([`GridSlurm::merged_under`]).
pub fn write_slurm(dir: &Path, exe: &Path, options: &SlurmOptions) -> Result<SlurmScripts, SlurmError> {
    options.validate()?;
    let plan = load_plan(dir)?;
    // plan.json may have been edited since `grid plan` checked the table.
    plan.grid.slurm.validate()?;
    let options = &plan.grid.slurm.merged_under(options);
    let dir = std::path::absolute(dir).map_err(|source| RunnerError::Io { path: dir.to_owned(), source })?;
    let slurm = dir.join("slurm");
    std::fs::create_dir_all(slurm.join("logs")).map_err(io(&slurm))?;
    remove_arrays(&slurm)?;
    let selection = Selection::new(&plan, &super::layout::GridDir::new(&dir).plan(), &options.only)?;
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
    let header = Header { grid: &plan.grid.name, logs: slurm.join("logs"), options };
    let data = slurm.join("data.sbatch");
    let only: String = options.only.iter().map(|p| format!(" --only {}", quote(Path::new(p)))).collect();
    let data_text = format!("{}exec {} grid data {}{only}\n", header.render("data", "data-%j.out", None)?, quote(exe), quote(&dir));
    crate::io::write_atomic(&data, data_text.as_bytes()).map_err(io(&data))?;
    let mut arrays = Vec::new();
    for (i, chunk) in todo.chunks(options.max_array_size.unwrap_or(DEFAULT_MAX_ARRAY_SIZE)).enumerate() {
        let ids: String = chunk.iter().map(|id| format!("  {}\n", quote(Path::new(id)))).collect();
        let text = format!(
            "{}IDS=(\n{ids})\nexec {} grid cell {} \"${{IDS[$SLURM_ARRAY_TASK_ID]}}\"\n",
            header.render("cells", "cell-%A_%a.out", Some(chunk.len() - 1))?,
            quote(exe),
            quote(&dir)
        );
        let path = slurm.join(format!("cells-{i}.sbatch"));
        crate::io::write_atomic(&path, text.as_bytes()).map_err(io(&path))?;
        arrays.push(path);
    }
    Ok(SlurmScripts { data, arrays, cells: todo.len() })
}

/// The error of an I/O operation on `path`.
fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunnerError {
    let path = path.to_owned();
    move |source| RunnerError::Io { path, source }
}

/// Removes the `cells*.sbatch` arrays of an earlier call from `slurm`.
fn remove_arrays(slurm: &Path) -> Result<(), RunnerError> {
    for entry in std::fs::read_dir(slurm).map_err(io(slurm))?.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("cells") && name.ends_with(".sbatch") {
            std::fs::remove_file(entry.path()).map_err(io(&entry.path()))?;
        }
    }
    Ok(())
}

/// A path or id as one POSIX shell word (single quotes). Shell lines
/// quote every path and id this way; `#SBATCH` values are validated
/// ([`SlurmOptions::validate`]) or, for the log path, quoted for sbatch's
/// own parser ([`sbatch_path`]).
fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// The lines every job script starts with: the `#SBATCH` directives, then
/// `set -euo pipefail` and the setup commands.
struct Header<'a> {
    /// The grid's name, in the job names (unsafe characters as `_`).
    grid: &'a str,
    /// Where sbatch writes the jobs' output.
    logs: PathBuf,
    /// The merged, validated options.
    options: &'a SlurmOptions,
}

impl Header<'_> {
    /// The header of job `job` whose output goes to `logs/output`;
    /// `array`: the last index of a job array, if the job is one.
    fn render(&self, job: &str, output: &str, array: Option<usize>) -> Result<String, SlurmError> {
        let options = self.options;
        let name: String = self.grid.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name=mgail-{name}-{job}\n#SBATCH --cpus-per-task={}\n#SBATCH --time={}\n#SBATCH --requeue\n",
            options.cpus_per_task.unwrap_or(DEFAULT_CPUS_PER_TASK),
            options.time.as_deref().unwrap_or(DEFAULT_TIME)
        );
        if let Some(last) = array {
            h.push_str(&format!("#SBATCH --array=0-{last}\n"));
        }
        for (option, value) in
            [("partition", &options.partition), ("account", &options.account), ("qos", &options.qos), ("mem", &options.mem)]
        {
            if let Some(v) = value {
                h.push_str(&format!("#SBATCH --{option}={v}\n"));
            }
        }
        for line in &options.sbatch_lines {
            h.push_str(&format!("#SBATCH {line}\n"));
        }
        h.push_str(&format!("#SBATCH --output={}\nset -euo pipefail\n", sbatch_path(&self.logs, output)?));
        for command in &options.setup_commands {
            h.push_str(command);
            h.push('\n');
        }
        Ok(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue #16, item 2: a grid file's `[slurm]` table gives the cluster
    /// settings: each value is checked as its option is (newlines, `$(…)`,
    /// quotes and backticks refused where they could leave a directive, a
    /// newline in a setup command), errors naming `[slurm] FIELD`, at plan
    /// time; the command line's values replace the table's, its lines and
    /// commands come after the table's, and the scripts parse and run
    /// exactly the commands given.
    #[test]
    fn a_grid_files_slurm_table_is_validated_and_merged() {
        let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("grids/paper-small.toml")).unwrap();
        let with = |table: &str| format!("{text}\n[slurm]\n{table}\n");
        let plan_of = |table: &str| {
            toml::from_str::<crate::experiment::grid::Grid>(&with(table)).map_err(|e| e.to_string())?.plan().map_err(|e| e.to_string())
        };
        for (field, value) in [
            ("time", "\"1:00:00\\ntouch X\""),
            ("partition", "\"$(touch X)\""),
            ("account", "\"`touch X`\""),
            ("qos", "\"a'b\""),
            ("mem", "\"4G\\\"\""),
            ("cpus_per_task", "0"),
            ("max_array_size", "0"),
            ("sbatch", "[\"--x=1\\ntouch X\"]"),
            ("sbatch", "[\"touch X\"]"),
            ("setup", "[\"module load x\\ntouch X\"]"),
        ] {
            let err = plan_of(&format!("{field} = {value}")).expect_err(field);
            assert!(err.starts_with(&format!("[slurm] {field} ")), "{field} = {value}: {err}");
        }
        assert!(plan_of("bogus = 1").unwrap_err().contains("bogus"));
        // Without a table, plan.json is as before (the field is left out).
        let plain: crate::experiment::grid::Grid = toml::from_str(&text).unwrap();
        assert!(!serde_json::to_string(&plain.plan().unwrap()).unwrap().contains("\"slurm\""));

        let plan = plan_of(
            r#"account = "proj-42"
time = "12:00:00"
mem = "4G"
sbatch = ["--constraint=avx2"]
setup = ["test -n \"$SETUP_OUT\" && echo \"$(printf grid)\" > \"$SETUP_OUT\"", "export FROM_GRID='a b'"]"#,
        )
        .unwrap();
        let root = std::env::temp_dir().join(format!("mgail-slurm-table-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        std::fs::write(root.join("plan.json"), serde_json::to_string(&plan).unwrap()).unwrap();
        let exe = root.join("stub");
        std::fs::write(&exe, "#!/bin/sh\nprintf '%s\\n' \"$FROM_GRID\" \"$@\" > \"$STUB_OUT\"\n").unwrap();
        std::fs::set_permissions(&exe, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
        let cli = SlurmOptions {
            time: Some("2:00:00".into()),
            sbatch_lines: vec!["--exclusive".into()],
            setup_commands: vec!["export FROM_CLI=1".into()],
            only: vec!["*_s0_*".into()],
            ..SlurmOptions::default()
        };
        let s = write_slurm(&root, &exe, &cli).unwrap();
        let data = std::fs::read_to_string(&s.data).unwrap();
        for line in ["#SBATCH --time=2:00:00\n", "#SBATCH --account=proj-42\n", "#SBATCH --mem=4G\n", "#SBATCH --cpus-per-task=2\n"] {
            assert!(data.contains(line), "{line:?} missing from\n{data}");
        }
        let order = |a: &str, b: &str| data.find(a).unwrap() < data.find(b).unwrap();
        assert!(order("#SBATCH --constraint=avx2\n", "#SBATCH --exclusive\n"), "{data}");
        assert!(order("\nexport FROM_GRID='a b'\n", "\nexport FROM_CLI=1\n"), "{data}");
        assert!(!data.contains("12:00:00"), "the command line's --time replaces the table's");
        let (out, setup) = (root.join("args.txt"), root.join("setup.txt"));
        for script in [&s.data, &s.arrays[0]] {
            assert!(std::process::Command::new("bash").arg("-n").arg(script).status().unwrap().success());
            let status = std::process::Command::new("bash")
                .arg(script)
                .env("STUB_OUT", &out)
                .env("SETUP_OUT", &setup)
                .env("SLURM_ARRAY_TASK_ID", "0")
                .current_dir(&root)
                .status()
                .unwrap();
            assert!(status.success());
            assert_eq!(std::fs::read_to_string(&setup).unwrap(), "grid\n");
            assert_eq!(std::fs::read_to_string(&out).unwrap().lines().next(), Some("a b"));
        }
        // plan.json edited after planning is checked again.
        let mut bad = plan.clone();
        bad.grid.slurm.setup.push("x\n`touch X`".into());
        std::fs::write(root.join("plan.json"), serde_json::to_string(&bad).unwrap()).unwrap();
        let err = write_slurm(&root, &exe, &SlurmOptions::default()).unwrap_err().to_string();
        assert!(err.starts_with("[slurm] setup "), "{err}");
        assert!(!root.join("X").exists());
        std::fs::remove_dir_all(root).unwrap();
    }

    /// A grid directory (and executable, and --only glob) whose path holds
    /// spaces, quotes, `$(…)`, backticks, `#` and `%` gives scripts that
    /// bash parses and that run mgail with exactly those arguments, without
    /// running anything the path spells.
    #[test]
    fn scripts_quote_every_path_and_run_with_a_hostile_directory() {
        let root = std::env::temp_dir().join(format!("mgail-slurm-quote-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("grid 'a' \"b\" $(touch pwned) `touch pwned2` #c %j \\ d");
        std::fs::create_dir_all(&dir).unwrap();
        let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("grids/paper-small.toml")).unwrap();
        let grid: crate::experiment::grid::Grid = toml::from_str(&text).unwrap();
        let plan = grid.plan().unwrap();
        std::fs::write(dir.join("plan.json"), serde_json::to_string(&plan).unwrap()).unwrap();
        // A stub for mgail: writes its arguments, one a line.
        let exe = dir.join("mgail $(touch pwned3)");
        std::fs::write(&exe, "#!/bin/sh\nprintf '%s\\n' \"$@\" > \"$STUB_OUT\"\n").unwrap();
        std::fs::set_permissions(&exe, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
        // Matches the seed-0 cells (ids hold none of the bracket's characters).
        let glob = "[!$(touch pwned4) '`]*_s0_*";
        let options =
            SlurmOptions { only: vec![glob.into()], setup_commands: vec!["export SETUP_RAN=1".into()], ..SlurmOptions::default() };
        let s = write_slurm(&dir, &exe, &options).unwrap();
        let out = root.join("args.txt");
        for (script, task) in [(&s.data, None), (&s.arrays[0], Some("0"))] {
            let check = std::process::Command::new("bash").arg("-n").arg(script).status().unwrap();
            assert!(check.success(), "bash -n {}", script.display());
            let mut run = std::process::Command::new("bash");
            run.arg(script).env("STUB_OUT", &out).current_dir(&root);
            if let Some(t) = task {
                run.env("SLURM_ARRAY_TASK_ID", t);
            }
            assert!(run.status().unwrap().success(), "{}", script.display());
            let args: Vec<String> = std::fs::read_to_string(&out).unwrap().lines().map(str::to_owned).collect();
            let dir_text = dir.display().to_string();
            match task {
                None => assert_eq!(args, ["grid", "data", dir_text.as_str(), "--only", glob]),
                Some(_) => {
                    assert_eq!(args[..3], ["grid", "cell", dir_text.as_str()]);
                    assert!(plan.cells.iter().any(|c| c.id == args[3]), "{args:?}");
                }
            }
            let text = std::fs::read_to_string(script).unwrap();
            // The log path: one quoted sbatch value, `%` doubled so that
            // sbatch does not expand it.
            let output = text.lines().find(|l| l.starts_with("#SBATCH --output=")).unwrap();
            assert!(output.starts_with("#SBATCH --output=\"") && output.contains("%%j") && output.contains("\\\"b\\\""), "{output}");
            // sbatch's own patterns stay single: one log per job and task.
            let pattern = if task.is_some() { "/cell-%A_%a.out\"" } else { "/data-%j.out\"" };
            assert!(output.ends_with(pattern), "{output}");
            assert!(text.contains("\nexport SETUP_RAN=1\n"));
        }
        for name in ["pwned", "pwned2", "pwned3", "pwned4"] {
            assert!(!root.join(name).exists() && !dir.join(name).exists(), "{name} was created");
        }
        std::fs::remove_dir_all(root).unwrap();
    }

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
            ids.iter().map(|id| (plan.grid.envs.iter().position(|e| *e == cell(id).env_id).unwrap(), cell(id).config.seed())).collect();
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "not task by task, seed by seed");
        // A selection: only seed 0, and the data job is told so.
        let only = SlurmOptions { only: vec!["*_s0_*".into()], ..SlurmOptions::default() };
        let s = write_slurm(&dir, Path::new("/bin/mgail"), &only).unwrap();
        let ids = ids_of(&[std::fs::read_to_string(&s.arrays[0]).unwrap()]);
        assert_eq!(s.arrays.len(), 1);
        assert_eq!(ids.len(), plan.cells.iter().filter(|c| c.config.seed() == 0).count());
        assert!(ids.iter().all(|id| cell(id).config.seed() == 0));
        assert!(
            std::fs::read_to_string(&s.data).unwrap().contains(" grid data ")
                && std::fs::read_to_string(&s.data).unwrap().contains(" --only '*_s0_*'\n")
        );
        // A smaller limit splits further, and stale scripts go.
        let s = write_slurm(&dir, Path::new("/bin/mgail"), &SlurmOptions { max_array_size: Some(700), ..SlurmOptions::default() }).unwrap();
        assert_eq!(s.arrays.len(), 2);
        let s = write_slurm(&dir, Path::new("/bin/mgail"), &SlurmOptions { max_array_size: Some(500), ..SlurmOptions::default() }).unwrap();
        assert_eq!(s.arrays.len(), 3);
        let left = std::fs::read_dir(dir.join("slurm"))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".sbatch"))
            .count();
        assert_eq!(left, 4, "data + 3 arrays");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
