//! The trainer trait: what a learner gives the run driver, and nothing
//! about files.

use std::path::Path;

use serde::Serialize;

use super::RunError;

/// A learner that [`super::drive`] steps through its iterations.
///
/// Expert TRPO, the GAIL family and the offline baselines implement it;
/// the driver owns the run directory (layout, identity, lock, resume,
/// progress and checkpoint files, summary), so a trainer never chooses a
/// path or writes a table. `save_state` and `save_policy` write the one
/// file the driver names, in the trainer's own format (atomically).
pub trait Trainer {
    /// The trainer's error; the driver's own errors convert into it.
    type Error: From<RunError>;
    /// One iteration's result, from which its progress record is made.
    type Step;
    /// One `progress.csv` row without the timing columns, in the order of
    /// [`Trainer::progress_header`] (the driver appends `samples_per_sec`
    /// and `wall_sec`).
    type Record: Serialize;

    /// Iterations completed (0 for a fresh trainer).
    fn iteration(&self) -> u64;

    /// Work items per iteration (transitions collected, or rows of the
    /// gradient steps), for the `samples_per_sec` column and the progress
    /// rate.
    fn samples_per_iteration(&self) -> usize;

    /// The `progress.csv` columns before the timings.
    fn progress_header(&self) -> Vec<String>;

    /// One iteration.
    fn iterate(&mut self) -> Result<Self::Step, Self::Error>;

    /// Mean return of the deterministic evaluation of the current policy
    /// (the same episodes at every evaluation of the run).
    fn evaluate(&mut self) -> Result<f64, Self::Error>;

    /// The progress record of `step`, with the evaluation return when the
    /// driver evaluated after it (a trainer may add its own evaluation-time
    /// columns then).
    fn record(&self, step: &Self::Step, eval_return: Option<f64>) -> Self::Record;

    /// The record of the evaluation before training (progress row 0), for
    /// trainers whose schedule has one.
    fn initial_record(&self, eval_return: f64) -> Option<Self::Record> {
        let _ = eval_return;
        None
    }

    /// Writes the current policy to `path`, with the evaluation return it
    /// was checkpointed with.
    fn save_policy(&self, path: &Path, eval_return: Option<f64>) -> Result<(), Self::Error>;

    /// Writes the full state (everything a resume needs to continue to the
    /// numbers of an uninterrupted run) to `path`.
    fn save_state(&mut self, path: &Path) -> Result<(), Self::Error>;

    /// Continues from the state at `path`.
    fn restore_state(&mut self, path: &Path) -> Result<(), Self::Error>;
}
