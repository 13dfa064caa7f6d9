//! Slurm job scripts for a planned grid: one job for the data builds and a
//! requeueable job array of the cells left, whose numbers equal the local
//! runner's (a cell's worker count is in its config, not taken from the
//! node).

use std::path::{Path, PathBuf};

use super::runner::{CellStatus, RunnerError, Selection, cell_status, load_plan, schedule};

/// Slurm settings of [`write_slurm`]. Every value that goes into a script
/// is checked by [`SlurmOptions::validate`] (Slurm's own formats, no
/// control characters); paths and ids are shell-quoted. The default sets
/// nothing: the grid file's `[slurm]` table, then the `DEFAULT_*` values.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// `--partition`, if any: `[A-Za-z0-9_.,-]+`.
    pub partition: Option<String>,
    /// `--account`, if any: `[A-Za-z0-9_.,-]+`.
    pub account: Option<String>,
    /// `--qos`, if any: `[A-Za-z0-9_.,-]+`.
    pub qos: Option<String>,
    /// `--mem` per node, if any: an integer with an optional unit
    /// `K`, `M`, `G` or `T`, e.g. `4G`.
    pub mem: Option<String>,
    /// `--time` of each cell in one of sbatch's formats: `minutes`,
    /// `minutes:seconds`, `hours:minutes:seconds`, `days-hours`,
    /// `days-hours:minutes`, `days-hours:minutes:seconds`, e.g. `24:00:00`
    /// (`None`: the grid file's, else [`DEFAULT_TIME`]).
    pub time: Option<String>,
    /// `--cpus-per-task`, at least 1; results do not depend on it (the
    /// worker count is in each cell's config). `None`: the grid file's,
    /// else [`DEFAULT_CPUS_PER_TASK`].
    pub cpus_per_task: Option<usize>,
    /// Most tasks in one job array, at least 1; larger grids get several
    /// arrays (Slurm's default `MaxArraySize` of 1001 allows indices up to
    /// 1000). `None`: the grid file's, else [`DEFAULT_MAX_ARRAY_SIZE`].
    pub max_array_size: Option<usize>,
    /// Glob patterns of the cell ids to run (all cells if empty), as in
    /// [`Selection`]; the data job builds only the selected cells' tasks.
    pub only: Vec<String>,
    /// Further `#SBATCH` directives, each one line starting with `--`
    /// (e.g. `--constraint=avx2`), written after the others.
    pub sbatch_lines: Vec<String>,
    /// Shell commands run before mgail in every job (e.g. `module load
    /// gcc`), each written as given on its own line: they are shell by
    /// intent, so only control characters (a newline would hide a second
    /// command in one option) are refused.
    pub setup_commands: Vec<String>,
}

/// `--time` when neither the command line nor the grid file gives one.
pub const DEFAULT_TIME: &str = "24:00:00";
/// `--cpus-per-task` when neither the command line nor the grid file
/// gives one.
pub const DEFAULT_CPUS_PER_TASK: usize = 2;
/// Most tasks per job array when neither the command line nor the grid
/// file gives a number.
pub const DEFAULT_MAX_ARRAY_SIZE: usize = 1000;

/// A grid file's `[slurm]` table: the cluster settings of `grid slurm`
/// for this grid, e.g.
///
/// ```toml
/// [slurm]
/// account = "proj-42"
/// time = "12:00:00"
/// sbatch = ["--constraint=avx2"]
/// setup = ["module load gcc/12"]
/// ```
///
/// A value given on the command line replaces the table's; the table's
/// `sbatch` lines and `setup` commands come first, the command line's
/// after them. Each value is checked as its option is
/// ([`SlurmOptions::validate`]), when the grid is planned and again when
/// the scripts are written, errors naming `slurm.FIELD`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GridSlurm {
    /// `--partition`: letters, digits and `_.,-`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partition: Option<String>,
    /// `--account`: letters, digits and `_.,-`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub account: Option<String>,
    /// `--qos`: letters, digits and `_.,-`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qos: Option<String>,
    /// `--mem` per node: an integer with an optional unit K, M, G or T.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mem: Option<String>,
    /// `--time` of each job, in one of sbatch's formats (default 24:00:00).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// `--cpus-per-task`, at least 1 (default 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpus_per_task: Option<usize>,
    /// Most tasks per job array, at least 1 (default 1000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_array_size: Option<usize>,
    /// Further `#SBATCH` directives, each one line starting with `--`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sbatch: Vec<String>,
    /// Shell commands run before mgail in every job (`module load gcc`),
    /// one line each, without control characters.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub setup: Vec<String>,
}

impl GridSlurm {
    /// Whether the table sets nothing (and is left out of `plan.json`, so
    /// that a grid without one plans as before).
    pub fn is_unset(&self) -> bool {
        *self == Self::default()
    }

    /// Checks every value as [`SlurmOptions::validate`] checks its
    /// option; the error names `slurm.FIELD` and the value.
    pub fn validate(&self) -> Result<(), SlurmError> {
        self.merged_under(&SlurmOptions::default()).validate().map_err(|e| match e {
            SlurmError::Invalid { option, value, reason } => {
                let field = match option.as_str() {
                    "--sbatch-line" => "sbatch",
                    "--setup-command" => "setup",
                    other => other.trim_start_matches("--"),
                };
                SlurmError::Invalid { option: format!("[slurm] {}", field.replace('-', "_")), value, reason }
            }
            other => other,
        })
    }

    /// `cli` over this table: the command line's values where given, this
    /// table's otherwise; the table's lines and commands, then the
    /// command line's.
    pub fn merged_under(&self, cli: &SlurmOptions) -> SlurmOptions {
        let pick = |cli: &Option<String>, grid: &Option<String>| cli.clone().or_else(|| grid.clone());
        SlurmOptions {
            partition: pick(&cli.partition, &self.partition),
            account: pick(&cli.account, &self.account),
            qos: pick(&cli.qos, &self.qos),
            mem: pick(&cli.mem, &self.mem),
            time: pick(&cli.time, &self.time),
            cpus_per_task: cli.cpus_per_task.or(self.cpus_per_task),
            max_array_size: cli.max_array_size.or(self.max_array_size),
            only: cli.only.clone(),
            sbatch_lines: self.sbatch.iter().chain(&cli.sbatch_lines).cloned().collect(),
            setup_commands: self.setup.iter().chain(&cli.setup_commands).cloned().collect(),
        }
    }
}

/// Errors of [`write_slurm`].
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// An option's value that cannot go into a job script.
    #[error("{option} {value:?}: {reason}")]
    Invalid {
        /// The option, as on the command line (`--time`), or the grid
        /// file's field (`[slurm] time`).
        option: String,
        /// The value given.
        value: String,
        /// What is wrong and what is expected.
        reason: String,
    },
    /// Reading the plan or writing the scripts.
    #[error(transparent)]
    Runner(#[from] RunnerError),
    /// sbatch refused a script.
    #[error("sbatch {}: {message}", script.display())]
    Submit {
        /// The script.
        script: PathBuf,
        /// What sbatch said.
        message: String,
    },
}

fn invalid(option: &str, value: &str, reason: impl Into<String>) -> SlurmError {
    SlurmError::Invalid { option: option.to_owned(), value: value.to_owned(), reason: reason.into() }
}

fn digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// Whether `time` is in one of sbatch's `--time` formats (see
/// [`SlurmOptions::time`]).
pub fn is_slurm_time(time: &str) -> bool {
    let (days, rest) = match time.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, time),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    days.is_none_or(digits) && parts.iter().all(|p| digits(p)) && (1..=3).contains(&parts.len())
}

impl SlurmOptions {
    /// Checks every value that goes into a script; the error names the
    /// option and the value.
    pub fn validate(&self) -> Result<(), SlurmError> {
        if let Some(time) = &self.time
            && !is_slurm_time(time)
        {
            return Err(invalid(
                "--time",
                time,
                "expected minutes, minutes:seconds, hours:minutes:seconds, days-hours, days-hours:minutes or days-hours:minutes:seconds",
            ));
        }
        for (option, value) in [("--partition", &self.partition), ("--account", &self.account), ("--qos", &self.qos)] {
            if let Some(v) = value
                && (v.is_empty() || !v.chars().all(|c| c.is_ascii_alphanumeric() || "_.,-".contains(c)))
            {
                return Err(invalid(option, v, "expected a Slurm name: letters, digits and `_.,-`"));
            }
        }
        if let Some(m) = &self.mem
            && !digits(m.strip_suffix(['K', 'M', 'G', 'T']).unwrap_or(m))
        {
            return Err(invalid("--mem", m, "expected an integer with an optional unit K, M, G or T, e.g. 4G"));
        }
        if self.cpus_per_task == Some(0) {
            return Err(invalid("--cpus-per-task", "0", "must be at least 1"));
        }
        if self.max_array_size == Some(0) {
            return Err(invalid("--max-array-size", "0", "must be at least 1"));
        }
        for line in &self.sbatch_lines {
            if line.chars().any(char::is_control) {
                return Err(invalid("--sbatch-line", line, "must be one line without control characters"));
            }
            if !line.starts_with("--") {
                return Err(invalid("--sbatch-line", line, "must be an sbatch option starting with `--`, e.g. --constraint=avx2"));
            }
        }
        for command in &self.setup_commands {
            if command.chars().any(char::is_control) {
                return Err(invalid("--setup-command", command, "must be one line without control characters"));
            }
        }
        for glob in &self.only {
            if glob.chars().any(char::is_control) {
                return Err(invalid("--only", glob, "must not contain control characters"));
            }
        }
        Ok(())
    }
}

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
    let time = options.time.as_deref().unwrap_or(DEFAULT_TIME);
    let cpus_per_task = options.cpus_per_task.unwrap_or(DEFAULT_CPUS_PER_TASK);
    let max_array_size = options.max_array_size.unwrap_or(DEFAULT_MAX_ARRAY_SIZE);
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
    // Shell lines quote every path and id (POSIX single quotes); #SBATCH
    // values are validated (SlurmOptions::validate) or, for the log path,
    // quoted for sbatch's own parser (sbatch_path).
    let q = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', "'\\''"));
    let name: String = plan.grid.name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    let logs = slurm.join("logs");
    // `array`: the last index of a job array, if the job is one.
    let header = |job: &str, output: &str, array: Option<usize>| -> Result<String, SlurmError> {
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name=mgail-{name}-{job}\n#SBATCH --cpus-per-task={}\n#SBATCH --time={}\n#SBATCH --requeue\n",
            cpus_per_task, time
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
        h.push_str(&format!("#SBATCH --output={}\nset -euo pipefail\n", sbatch_path(&logs, output)?));
        for command in &options.setup_commands {
            h.push_str(command);
            h.push('\n');
        }
        Ok(h)
    };
    let data = slurm.join("data.sbatch");
    let only: String = options.only.iter().map(|p| format!(" --only {}", q(Path::new(p)))).collect();
    let data_text = format!("{}exec {} grid data {}{only}\n", header("data", "data-%j.out", None)?, q(exe), q(&dir));
    crate::io::write_atomic(&data, data_text.as_bytes()).map_err(io(&data))?;
    let mut arrays = Vec::new();
    for (i, chunk) in todo.chunks(max_array_size).enumerate() {
        let ids: String = chunk.iter().map(|id| format!("  {}\n", q(Path::new(id)))).collect();
        let text = format!(
            "{}IDS=(\n{ids})\nexec {} grid cell {} \"${{IDS[$SLURM_ARRAY_TASK_ID]}}\"\n",
            header("cells", "cell-%A_%a.out", Some(chunk.len() - 1))?,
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

    /// Issue #16, item 2: values with newlines, `$(…)`, quotes or
    /// backticks are refused in every option that goes into a directive;
    /// sbatch's formats are accepted.
    #[test]
    fn every_option_is_validated_and_named() {
        let ok = SlurmOptions::default();
        for time in ["60", "60:30", "24:00:00", "2-12", "2-12:30", "2-12:30:15"] {
            assert!(SlurmOptions { time: Some(time.into()), ..ok.clone() }.validate().is_ok(), "{time}");
        }
        let good = SlurmOptions {
            partition: Some("gpu-a100_x.1,cpu".into()),
            account: Some("proj-42".into()),
            qos: Some("normal".into()),
            mem: Some("4G".into()),
            sbatch_lines: vec!["--constraint=avx2".into()],
            setup_commands: vec!["module load gcc/12 && echo \"$(hostname)\"".into()],
            ..ok.clone()
        };
        assert!(good.validate().is_ok());
        let attacks = ["1:00:00\ntouch X", "$(touch X)", "`touch X`", "a'b", "a\"b", "a b", ""];
        let cases: Vec<(&str, Box<dyn Fn(&str) -> SlurmOptions>)> = vec![
            ("--time", Box::new(|v| SlurmOptions { time: Some(v.into()), ..SlurmOptions::default() })),
            ("--partition", Box::new(|v| SlurmOptions { partition: Some(v.into()), ..SlurmOptions::default() })),
            ("--account", Box::new(|v| SlurmOptions { account: Some(v.into()), ..SlurmOptions::default() })),
            ("--qos", Box::new(|v| SlurmOptions { qos: Some(v.into()), ..SlurmOptions::default() })),
            ("--mem", Box::new(|v| SlurmOptions { mem: Some(v.into()), ..SlurmOptions::default() })),
        ];
        for (option, make) in &cases {
            for value in attacks {
                let err = make(value).validate().expect_err(value).to_string();
                assert!(err.starts_with(option), "{option} {value:?}: {err}");
            }
        }
        for time in ["1:2:3:4", "1-", "-1", "1::2", "24h", "1-2-3"] {
            assert!(SlurmOptions { time: Some(time.into()), ..ok.clone() }.validate().is_err(), "{time}");
        }
        for mem in ["4GB", "G", "-1G", "4 G"] {
            assert!(SlurmOptions { mem: Some(mem.into()), ..ok.clone() }.validate().is_err(), "{mem}");
        }
        for line in ["--x=1\ntouch X", "touch X", "#SBATCH --x", "--x\r"] {
            let err = SlurmOptions { sbatch_lines: vec![line.into()], ..ok.clone() }.validate().unwrap_err().to_string();
            assert!(err.starts_with("--sbatch-line"), "{err}");
        }
        let err = SlurmOptions { setup_commands: vec!["module load x\ntouch X".into()], ..ok.clone() }.validate().unwrap_err();
        assert!(err.to_string().starts_with("--setup-command"), "{err}");
        let err = SlurmOptions { only: vec!["*\n".into()], ..ok.clone() }.validate().unwrap_err();
        assert!(err.to_string().starts_with("--only"), "{err}");
        let err = SlurmOptions { cpus_per_task: Some(0), ..ok.clone() }.validate().unwrap_err();
        assert!(err.to_string().starts_with("--cpus-per-task"), "{err}");
        let err = SlurmOptions { max_array_size: Some(0), ..ok.clone() }.validate().unwrap_err();
        assert!(err.to_string().starts_with("--max-array-size"), "{err}");
    }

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
        let plan_of = |table: &str| toml::from_str::<crate::experiment::grid::Grid>(&with(table)).map_err(|e| e.to_string())?.plan();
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
