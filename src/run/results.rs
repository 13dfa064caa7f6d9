//! A run directory read back for its results (`mgail summarize`, `mgail
//! plot`): the learning curve, how far the run got, and what the run was,
//! for any trainer.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::{RunError, read_curve};
use crate::eval::{FinalReturn, final_return, total_return};

/// The fields every trainer's `config.toml` shares, read leniently (the
/// rest of the config is the trainer's own).
#[derive(Debug, Deserialize)]
struct Header {
    env_id: String,
    iterations: u64,
    /// Environment transitions per iteration (online trainers).
    samples_per_iteration: Option<u64>,
    /// Gradient steps per iteration (offline trainers).
    steps_per_iteration: Option<u64>,
    /// The GAIL family's `[method]` table, or an offline method's name;
    /// none for experts.
    method: Option<toml::Value>,
}

/// What one unit of a run's x axis is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Environment transitions the learner collected.
    Samples,
    /// Gradient steps (offline methods, which never step the environment
    /// to learn).
    GradientSteps,
}

impl Axis {
    /// The axis label.
    pub fn label(self) -> &'static str {
        match self {
            Self::Samples => "agent samples",
            Self::GradientSteps => "gradient steps",
        }
    }
}

/// A run's results, read from its directory.
#[derive(Debug, Clone)]
pub struct RunResults {
    /// The run directory.
    pub dir: PathBuf,
    /// `(iteration, mean evaluation return)`.
    pub curve: Vec<(u64, f64)>,
    /// Iterations done (the last row of `progress.csv`).
    pub done: u64,
    /// Iterations the config plans.
    pub planned: u64,
    /// Environment id.
    pub env_id: String,
    /// Units of [`Self::axis`] per iteration.
    pub per_iteration: u64,
    /// What an iteration's units are.
    pub axis: Axis,
    /// The method and its settings (e.g. `m-gail λ=0.5`), `expert` for an
    /// expert run.
    pub method: String,
}

impl RunResults {
    /// Reads `dir`'s `progress.csv` and `config.toml`; an error names the
    /// file, and a run with no evaluation yet is one.
    pub fn load(dir: &Path) -> Result<Self, RunError> {
        let progress = dir.join("progress.csv");
        let curve = read_curve(&progress)?;
        let done = curve_rows_done(&progress)?;
        if curve.is_empty() {
            return Err(RunError::Invalid { path: progress, message: "no evaluation yet".into() });
        }
        let config_path = dir.join("config.toml");
        let text = std::fs::read_to_string(&config_path).map_err(super::io(&config_path))?;
        let header: Header = toml::from_str(&text)
            .map_err(|e| RunError::Invalid { path: config_path.clone(), message: format!("not a run config ({})", e.message()) })?;
        let (axis, per_iteration) = match (header.samples_per_iteration, header.steps_per_iteration) {
            (Some(k), _) => (Axis::Samples, k),
            (None, Some(s)) => (Axis::GradientSteps, s),
            (None, None) => {
                let message = "neither samples_per_iteration nor steps_per_iteration".into();
                return Err(RunError::Invalid { path: config_path, message });
            }
        };
        Ok(Self {
            dir: dir.to_owned(),
            curve,
            done,
            planned: header.iterations,
            env_id: header.env_id,
            per_iteration,
            axis,
            method: header.method.as_ref().map_or_else(|| "expert".to_owned(), describe_method),
        })
    }

    /// Area under the learning curve per iteration.
    pub fn total_return(&self) -> f64 {
        total_return(&self.curve).expect("a loaded run has an evaluation")
    }

    /// The final return over the window of the run's planned length (not of
    /// how far it got).
    pub fn final_return(&self) -> FinalReturn {
        final_return(&self.curve, self.planned).expect("a loaded run has an evaluation")
    }

    /// The task and budget: environment, units per iteration and planned
    /// iterations (runs to compare should share it).
    pub fn task(&self) -> String {
        let unit = match self.axis {
            Axis::Samples => "K",
            Axis::GradientSteps => "steps",
        };
        format!("{} {unit}={} iterations={}", self.env_id, self.per_iteration, self.planned)
    }

    /// The task and the method: what seeds of one experiment share.
    pub fn kind(&self) -> String {
        format!("{} {}", self.task(), self.method)
    }

    /// The curve on the x axis of [`Self::axis`] units.
    pub fn curve_in_units(&self) -> impl Iterator<Item = (u64, f64)> + '_ {
        self.curve.iter().map(|&(it, r)| (it * self.per_iteration, r))
    }
}

/// The last iteration of `progress.csv` (0 for a header alone).
fn curve_rows_done(path: &Path) -> Result<u64, RunError> {
    #[derive(Deserialize)]
    struct Row {
        iteration: u64,
    }
    let rows: Vec<Row> = super::read_rows(path)?;
    Ok(rows.last().map_or(0, |r| r.iteration))
}

/// `m-gail λ=0.5` from the GAIL family's method table; an offline method's
/// name as it is.
fn describe_method(value: &toml::Value) -> String {
    match value {
        toml::Value::String(name) => name.clone(),
        toml::Value::Table(t) => {
            let name = t.get("method").and_then(toml::Value::as_str).unwrap_or("?");
            let num = |key: &str| t.get(key).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)));
            let mut out = name.to_owned();
            if let Some(l) = num("lambda") {
                out += &format!(" λ={l}");
            }
            if name == "mm-gail"
                && let Some(w) = num("omega")
            {
                out += &format!(" ω={w}");
            }
            out
        }
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, progress: &str, config: &str) {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join("progress.csv"), progress).unwrap();
        std::fs::write(dir.join("config.toml"), config).unwrap();
    }

    #[test]
    fn reads_an_online_and_an_offline_run() {
        let root = std::env::temp_dir().join(format!("mgail-results-{}", std::process::id()));
        let gail = root.join("gail");
        write(
            &gail,
            "iteration,eval_return,x\n0,-10,1\n1,,2\n2,-4,3\n",
            "env_id = \"Pendulum-v1\"\niterations = 4\nsamples_per_iteration = 100\n[method]\nmethod = \"m-gail\"\nlambda = 0.5\n",
        );
        let r = RunResults::load(&gail).unwrap();
        assert_eq!((r.done, r.planned, r.per_iteration, r.axis), (2, 4, 100, Axis::Samples));
        assert_eq!(r.curve, vec![(0, -10.0), (2, -4.0)]);
        assert_eq!(r.kind(), "Pendulum-v1 K=100 iterations=4 m-gail λ=0.5");
        assert_eq!(r.curve_in_units().collect::<Vec<_>>(), vec![(0, -10.0), (200, -4.0)]);
        assert_eq!(r.total_return(), total_return(&r.curve).unwrap());

        let bc = root.join("bc");
        write(
            &bc,
            "iteration,eval_return\n0,-3\n",
            "env_id = \"Hopper-v5\"\niterations = 10\nsteps_per_iteration = 1000\nmethod = \"bc\"\n",
        );
        let r = RunResults::load(&bc).unwrap();
        assert_eq!((r.axis, r.method.as_str()), (Axis::GradientSteps, "bc"));

        let empty = root.join("empty");
        write(&empty, "iteration,eval_return\n", "env_id = \"Hopper-v5\"\niterations = 10\nsamples_per_iteration = 5\n");
        let e = RunResults::load(&empty).unwrap_err().to_string();
        assert!(e.contains("progress.csv") && e.contains("no evaluation yet"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }
}
