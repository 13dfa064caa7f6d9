//! The run machinery: one run directory and one driver loop for every
//! trainer (expert TRPO, the GAIL family, the offline baselines).
//!
//! A trainer implements [`Trainer`] (iterate, evaluate, save and restore
//! its state, write its policy, make its progress record) and never touches
//! the run directory; [`drive`] owns it:
//! - `run.json`: the format version, the run's identity (its config with
//!   the iteration count left out, and the SHA-256 of its data files) and
//!   the versions of mgail and MuJoCo that wrote it;
//! - `config.toml`: the resolved config;
//! - `progress.csv`: one row per iteration, the trainer's columns then
//!   `samples_per_sec,wall_sec` (timings, the only columns that are not a
//!   function of the config and seeds);
//! - `checkpoints/policy-NNNNNN.safetensors`: the policy at iteration 0 and
//!   at every checkpoint the [`Schedule`] asks for, listed with its
//!   evaluation return in `checkpoints.csv`;
//! - `state.safetensors`: the trainer's full state at the last state save,
//!   from which a rerun of the same command resumes to the numbers of an
//!   uninterrupted run;
//! - `.mgail-lock`: held (an OS lock) while a process writes the run.
//!
//! Resuming: a directory whose `run.json` holds another identity is an
//! error, never overwritten; the same identity with a saved state continues
//! from it, after cutting the logs back to that state (a crash between a
//! row and the next state save leaves rows that the resume redoes).

mod records;
mod results;
mod summary;
mod trainer;

use std::path::{Path, PathBuf};
use std::time::Instant;

pub use records::{Appender, Decimal, Fixed, IndexEntry, IndexRow, Timing, read_curve, read_index, read_rows};
pub use results::{Axis, RunResults};
pub use summary::{FinalEvaluation, RunSummary};
pub use trainer::Trainer;

use crate::io::{DirLock, LockError, write_atomic};

/// Version of the run-directory layout, recorded in `run.json`.
pub const RUN_FORMAT: &str = "mgail-run/1";

/// Errors of the run machinery (the trainer's own errors aside).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The directory holds something this run cannot continue from.
    #[error("{path}: {message}")]
    Resume {
        /// The file or directory.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// A file read back is not what the run wrote.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Another process writes the directory.
    #[error(transparent)]
    Locked(#[from] LockError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io { path: path.to_owned(), source }
}

/// When a run evaluates, saves its state and checkpoints its policy. The
/// last iteration is always evaluated, saved and checkpointed; so is the
/// policy before training (iteration 0, evaluated).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    /// Iterations of the run.
    pub iterations: u64,
    /// Evaluate every this many iterations (0: only at the end).
    pub eval_every: u64,
    /// Save the state every this many iterations (0: only at the end).
    pub save_every: u64,
    /// Which iterations get a policy checkpoint.
    pub policies: PolicyCheckpoints,
    /// Whether `progress.csv` starts with row 0, the evaluation before
    /// training ([`Trainer::initial_record`]).
    pub row_zero: bool,
}

/// Which iterations get a policy checkpoint (beside 0 and the last).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyCheckpoints {
    /// Every evaluated iteration (imitation runs: the curve's policies).
    AtEvaluations,
    /// Every state save, each evaluated (experts: the data build measures
    /// these checkpoints to choose non-expert policies).
    AtStateSaves,
}

impl Schedule {
    fn saves_state(&self, it: u64) -> bool {
        it == self.iterations || (self.save_every > 0 && it.is_multiple_of(self.save_every))
    }

    fn checkpoints_policy(&self, it: u64) -> bool {
        match self.policies {
            PolicyCheckpoints::AtEvaluations => self.evaluates(it),
            PolicyCheckpoints::AtStateSaves => self.saves_state(it),
        }
    }

    fn evaluates(&self, it: u64) -> bool {
        it == self.iterations
            || (self.eval_every > 0 && it.is_multiple_of(self.eval_every))
            || (self.policies == PolicyCheckpoints::AtStateSaves && self.saves_state(it))
    }
}

/// What makes two runs the same run: the config without its iteration
/// count, and the data. Only a run of the same identity resumes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Identity {
    /// The config, serialised, with the iteration count set to 0.
    pub config: serde_json::Value,
    /// Data files by role (`expert`, `non_expert_1`, …): SHA-256 and rows.
    #[serde(default, skip_serializing_if = "serde_json::Map::is_empty")]
    pub files: serde_json::Map<String, serde_json::Value>,
}

/// `run.json`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct RunFile {
    format: String,
    identity: Identity,
    mgail_version: String,
    code_revision: String,
    mujoco_version: String,
}

/// A run directory, held by this process (an OS lock) while the value
/// lives.
#[derive(Debug)]
pub struct RunDir {
    root: PathBuf,
    _lock: DirLock,
}

impl RunDir {
    /// Creates (or reopens) the run directory `root` and locks it;
    /// [`LockError::Held`] if another process writes it.
    pub fn create(root: &Path) -> Result<Self, RunError> {
        let ckpt = root.join("checkpoints");
        std::fs::create_dir_all(&ckpt).map_err(io(&ckpt))?;
        let lock = DirLock::try_acquire(root)?;
        Ok(Self { root: root.to_owned(), _lock: lock })
    }

    /// The directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `progress.csv`.
    pub fn progress(&self) -> PathBuf {
        self.root.join("progress.csv")
    }

    /// `checkpoints.csv`, the index of the policy checkpoints.
    pub fn index(&self) -> PathBuf {
        self.root.join("checkpoints.csv")
    }

    /// `state.safetensors`.
    pub fn state(&self) -> PathBuf {
        self.root.join("state.safetensors")
    }

    /// The policy checkpoint of iteration `it`, relative to the directory.
    pub fn policy_rel(it: u64) -> String {
        format!("checkpoints/policy-{it:06}.safetensors")
    }

    /// Writes `name` in the directory atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), RunError> {
        let path = self.root.join(name);
        write_atomic(&path, bytes).map_err(io(&path))
    }

    /// Writes `name` as pretty JSON, atomically.
    pub fn write_json(&self, name: &str, value: &impl serde::Serialize) -> Result<(), RunError> {
        self.write(name, serde_json::to_string_pretty(value).expect("serialises").as_bytes())
    }

    /// Writes `run.json`: the format, `identity` and the versions of the
    /// code and of MuJoCo.
    fn write_run_file(&self, identity: &Identity) -> Result<(), RunError> {
        self.write_json(
            "run.json",
            &RunFile {
                format: RUN_FORMAT.into(),
                identity: identity.clone(),
                mgail_version: crate::VERSION.into(),
                code_revision: option_env!("MGAIL_GIT_REVISION").unwrap_or("unknown").into(),
                mujoco_version: crate::env::MUJOCO_VERSION.into(),
            },
        )
    }

    /// Checks that the directory holds no other run than `identity`.
    fn check_identity(&self, identity: &Identity) -> Result<(), RunError> {
        let path = self.root.join("run.json");
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let file: RunFile = serde_json::from_str(&text)
                    .map_err(|e| RunError::Resume { path: path.clone(), message: format!("not a readable run file ({e})") })?;
                if file.format != RUN_FORMAT {
                    return Err(RunError::Resume {
                        path,
                        message: format!("format {:?}, this mgail reads {RUN_FORMAT:?}; choose another --out", file.format),
                    });
                }
                if file.identity != *identity {
                    let mut diffs = Vec::new();
                    differences("", &file.identity.config, &identity.config, &mut diffs);
                    let (there, now) = (serde_json::Value::Object(file.identity.files), serde_json::Value::Object(identity.files.clone()));
                    differences("files", &there, &now, &mut diffs);
                    let shown = diffs.len().min(4);
                    let more = if diffs.len() > shown { format!("; {} more", diffs.len() - shown) } else { String::new() };
                    return Err(RunError::Resume {
                        path,
                        message: format!(
                            "holds a run with another config or other data ({}{more}); choose another --out (only `iterations` may change on resume)",
                            diffs[..shown].join("; ")
                        ),
                    });
                }
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if self.state().exists() {
                    return Err(RunError::Resume {
                        path: self.root.clone(),
                        message: format!("holds a saved state but no run.json (written by an mgail before {RUN_FORMAT}); cannot resume it"),
                    });
                }
                Ok(())
            }
            Err(e) => Err(io(&path)(e)),
        }
    }
}

/// One iteration as the driver's observer sees it.
#[derive(Debug, Clone)]
pub struct Progress<'a, S> {
    /// The iteration's result.
    pub step: &'a S,
    /// Iterations completed.
    pub iteration: u64,
    /// Iterations of the run.
    pub iterations: u64,
    /// Evaluation return, when evaluated.
    pub eval_return: Option<f64>,
    /// Work items per second of the iteration (evaluation aside).
    pub samples_per_sec: f64,
}

/// What [`drive`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Driven {
    /// The iteration the run continued from, if it resumed a saved state.
    pub resumed_from: Option<u64>,
    /// `(iteration, evaluation return)` of every evaluated row of
    /// `progress.csv`, over the whole run.
    pub curve: Vec<(u64, f64)>,
}

/// Runs `trainer` in `dir` to `schedule.iterations`, resuming from the
/// directory's saved state when it holds one of the same `identity`.
/// `config_toml` is written as `config.toml`. `observer` sees every
/// iteration.
pub fn drive<T: Trainer>(
    trainer: &mut T,
    dir: &RunDir,
    identity: &Identity,
    config_toml: &str,
    schedule: &Schedule,
    observer: &mut dyn FnMut(&Progress<'_, T::Step>),
) -> Result<Driven, T::Error> {
    dir.check_identity(identity)?;
    let (progress_path, index_path, state_path) = (dir.progress(), dir.index(), dir.state());
    let mut header = trainer.progress_header();
    header.extend(["samples_per_sec".to_string(), "wall_sec".to_string()]);
    const INDEX_HEADER: [&str; 3] = ["iteration", "path", "eval_return"];
    if state_path.exists() {
        // The logs a resume continues must have this version's columns;
        // checked before anything is written (without a saved state, the
        // logs are stale and removed).
        records::check_columns(&progress_path, &header)?;
        records::check_columns(&index_path, &INDEX_HEADER)?;
    }
    restore_or_start(trainer, dir, schedule)?;
    let resumed_from = (trainer.iteration() > 0).then_some(trainer.iteration());
    dir.write("config.toml", config_toml.as_bytes())?;
    dir.write_run_file(identity)?;

    let mut progress = Appender::open(&progress_path, &header)?;
    let mut index = Appender::open(&index_path, &INDEX_HEADER)?;
    if trainer.iteration() == 0 {
        // The policy before training, evaluated: the curve's first point,
        // and the "random" policy of the data build's percentages.
        let e0 = trainer.evaluate()?;
        if schedule.row_zero
            && let Some(record) = trainer.initial_record(e0)
        {
            progress.append(&(record, Timing::blank()))?;
        }
        save_policy(trainer, dir, &mut index, 0, Some(e0))?;
    }

    let started = Instant::now();
    while trainer.iteration() < schedule.iterations {
        let t0 = Instant::now();
        let step = trainer.iterate()?;
        let samples_per_sec = trainer.samples_per_iteration() as f64 / t0.elapsed().as_secs_f64();
        let it = trainer.iteration();
        let eval_return = if schedule.evaluates(it) { Some(trainer.evaluate()?) } else { None };
        let timing = Timing::new(samples_per_sec, started.elapsed().as_secs_f64());
        progress.append(&(trainer.record(&step, eval_return), timing))?;
        // Each row reaches the file before anyone is told of it (observers,
        // such as the Python package's callbacks, read the log).
        progress.flush()?;
        if schedule.checkpoints_policy(it) {
            save_policy(trainer, dir, &mut index, it, eval_return)?;
        }
        if schedule.saves_state(it) {
            // The rows are in the files first: a crash before the state is
            // saved leaves rows past the saved state, which the resume drops
            // and redoes.
            trainer.save_state(&state_path)?;
        }
        observer(&Progress { step: &step, iteration: it, iterations: schedule.iterations, eval_return, samples_per_sec });
    }
    progress.flush()?;
    let curve = read_curve(&progress_path)?;
    Ok(Driven { resumed_from, curve })
}

/// Continues from the directory's saved state, with its logs cut back to
/// it, or starts afresh with no stale rows.
fn restore_or_start<T: Trainer>(trainer: &mut T, dir: &RunDir, schedule: &Schedule) -> Result<(), T::Error> {
    let (progress_path, index_path, state_path) = (dir.progress(), dir.index(), dir.state());
    if !state_path.exists() {
        // Nothing saved yet: rows from an earlier start are stale.
        for path in [&progress_path, &index_path] {
            match std::fs::remove_file(path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(path)(e).into()),
                _ => {}
            }
        }
        return Ok(());
    }
    trainer.restore_state(&state_path)?;
    let it = trainer.iteration();
    if it > schedule.iterations {
        let message = format!("the saved run is at iteration {it}, beyond the {} asked for", schedule.iterations);
        return Err(RunError::Resume { path: state_path, message }.into());
    }
    for path in [&progress_path, &index_path] {
        crate::io::truncate_csv_rows(path, it).map_err(io(path))?;
    }
    // The log must reach the saved state, or the curve would have a gap.
    let logged = std::fs::read_to_string(&progress_path).ok().and_then(|t| crate::io::last_iteration(&t));
    if logged != Some(it) {
        let ends = logged.map_or_else(|| "has no iteration".to_owned(), |l| format!("ends at iteration {l}"));
        let message = format!("the log {ends} but the saved state is at {it}; cannot resume");
        return Err(RunError::Resume { path: progress_path, message }.into());
    }
    Ok(())
}

fn save_policy<T: Trainer>(trainer: &T, dir: &RunDir, index: &mut Appender, it: u64, eval_return: Option<f64>) -> Result<(), T::Error> {
    let rel = RunDir::policy_rel(it);
    trainer.save_policy(&dir.root().join(&rel), eval_return)?;
    index.append(&IndexRow { iteration: it, path: rel, eval_return: eval_return.map(Decimal) })?;
    index.flush()?;
    Ok(())
}

/// The dotted paths at which the identity `there` (a run directory's) and
/// `now` (the call's) differ, each with both values, for a refused resume:
/// `` `seed` = 3 there, 0 now ``.
fn differences(path: &str, there: &serde_json::Value, now: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value;
    // A data file's SHA-256 is long: its start tells two files apart.
    let short = |p: &str, v: &Value| match v {
        // (By characters: a hand-edited value need not be hex.)
        Value::String(s) if p.ends_with("sha256") && s.chars().count() > 16 => format!("\"{}…\"", s.chars().take(12).collect::<String>()),
        v => v.to_string(),
    };
    match (there, now) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match (a.get(k), b.get(k)) {
                    (Some(x), Some(y)) => differences(&p, x, y, out),
                    (Some(x), None) => out.push(format!("`{p}` = {} there, unset now", short(&p, x))),
                    (None, Some(y)) => out.push(format!("`{p}` unset there, {} now", short(&p, y))),
                    (None, None) => {}
                }
            }
        }
        (a, b) if a != b => out.push(format!("`{path}` = {} there, {} now", short(path, a), short(path, b))),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::differences;

    /// Each differing field with both values; a SHA-256 cut to its start by
    /// characters, so that a hand-edited value that is not hex cannot split
    /// one.
    #[test]
    fn differences_name_each_field_and_shorten_hashes() {
        let there = serde_json::json!({"seed": 1, "files": {"expert": {"sha256": "é".repeat(20)}}, "name": "x".repeat(20)});
        let now = serde_json::json!({"seed": 2, "files": {"expert": {"sha256": "a".repeat(64)}}, "name": "x".repeat(20)});
        let mut out = Vec::new();
        differences("", &there, &now, &mut out);
        let hash = format!("\"{}…\" there, \"{}…\" now", "é".repeat(12), "a".repeat(12));
        assert_eq!(out, [format!("`files.expert.sha256` = {hash}"), "`seed` = 1 there, 2 now".to_owned()]);
    }
}
