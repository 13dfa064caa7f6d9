//! A Gymnasium environment of the user's as a library environment: the
//! Rust trainers step it through Python.
//!
//! [`PyEnvFactory`] is the run's [`EnvFactory`]: from a zero-argument
//! callable it makes one environment per rollout worker and evaluation
//! thread; from an instance, copies of it (`copy.deepcopy`), so that the
//! instance itself is never stepped. [`PyEnv`] implements [`Env`] by calling
//! the environment's `reset` and `step`, holding the GIL for those calls
//! only.
//!
//! Seeding: every reset is `reset(seed=s)` with `s` drawn from the worker's
//! (or the evaluation episode's) seeded generator, so a run is as
//! deterministic as the environment is given its seed. `terminated` and
//! `truncated` are the environment's own (its `TimeLimit`, for instance).
//! A Python environment's state cannot be saved: [`Env::saves_state`] is
//! false, and a resumed run starts fresh episodes.

use std::sync::{Arc, Mutex};

use mgail::env::{Env, EnvError, EnvFactory, EnvSpec, EnvState, ResetNoise, Step, check_action};
use mgail::rng::SeededRng;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyTuple};

use crate::value_error;

/// The first Python exception the environments of a run raised, kept to
/// be raised again (with its traceback) when the run stops on it.
pub(crate) type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// Makes the user's environments: one per worker and evaluation thread.
pub(crate) struct PyEnvFactory {
    id: String,
    /// A zero-argument callable that returns a new environment.
    make: Py<PyAny>,
    spec: EnvSpec,
    source: serde_json::Value,
    error: ErrorSlot,
}

fn class_path(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    let t = obj.get_type();
    Ok(format!("{}:{}", t.module()?, t.qualname()?))
}

/// A Box space's bounds as float64, checked to be 1-D.
fn box_bounds(py: Python<'_>, space: &Bound<'_, PyAny>, what: &str, floats_only: bool) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let gym_box = py.import("gymnasium.spaces")?.getattr("Box")?;
    let expected = if floats_only { "a gymnasium.spaces.Box of floats" } else { "a gymnasium.spaces.Box of numbers" };
    let refuse = || -> PyResult<PyErr> {
        Ok(PyTypeError::new_err(format!("{what}: {} is not supported; expected {expected} of shape (n,), n ≥ 1", space.repr()?)))
    };
    if !space.is_instance(&gym_box)? {
        return Err(refuse()?);
    }
    let shape: Vec<usize> = space.getattr("shape")?.extract()?;
    let kind: String = space.getattr("dtype")?.getattr("kind")?.extract()?;
    if shape.len() != 1 || shape[0] == 0 || (floats_only && kind != "f") || !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(refuse()?);
    }
    let bound = |name: &str| -> PyResult<Vec<f64>> {
        py.import("numpy")?.call_method1("asarray", (space.getattr(name)?, "float64"))?.call_method0("tolist")?.extract()
    };
    Ok((bound("low")?, bound("high")?))
}

/// The spec of `env`: its spaces (checked), `dt` and time limit.
fn spec_of(py: Python<'_>, env: &Bound<'_, PyAny>, id: &str) -> PyResult<EnvSpec> {
    let (obs_low, _) = box_bounds(py, &env.getattr("observation_space")?, "observation_space", false)?;
    let (action_low, action_high) = box_bounds(py, &env.getattr("action_space")?, "action_space", true)?;
    let unwrapped = env.getattr("unwrapped")?;
    let dt = unwrapped.getattr("dt").ok().and_then(|d| d.extract::<f64>().ok()).unwrap_or(0.0);
    let gym_spec = env.getattr("spec")?;
    let max_episode_steps = if gym_spec.is_none() { None } else { gym_spec.getattr("max_episode_steps")?.extract::<Option<usize>>()? };
    Ok(EnvSpec {
        id: id.to_owned(),
        obs_dim: obs_low.len(),
        action_low,
        action_high,
        dt,
        max_episode_steps: max_episode_steps.unwrap_or(0),
        nq: 0,
        nv: 0,
    })
}

impl PyEnvFactory {
    /// The factory of `env`: a `gymnasium.Env` (copied for every use) or a
    /// zero-argument callable that makes one (called once here to read the
    /// spaces). The id is `env_id`, else the environment's `spec.id`, else
    /// its class path.
    pub(crate) fn new(py: Python<'_>, env: &Bound<'_, PyAny>, env_id: Option<String>) -> PyResult<Self> {
        let gym_env = py.import("gymnasium")?.getattr("Env")?;
        let (probe, make, kind) = if env.is_instance(&gym_env)? {
            let make = py.import("functools")?.getattr("partial")?.call1((py.import("copy")?.getattr("deepcopy")?, env))?;
            make.call0().map_err(|e| {
                PyTypeError::new_err(format!(
                    "env: copy.deepcopy of {} failed ({e}); pass a zero-argument callable that makes the environment instead",
                    env.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?;
            (env.clone(), make, "instance")
        } else if env.is_callable() {
            let probe = env.call0()?;
            if !probe.is_instance(&gym_env)? {
                return Err(PyTypeError::new_err(format!(
                    "env: the factory returned {}, expected a gymnasium.Env",
                    probe.get_type().name()?
                )));
            }
            (probe, env.clone(), "factory")
        } else {
            return Err(PyTypeError::new_err(format!(
                "env: expected an mgail environment id (str), a gymnasium.Env or a zero-argument callable that makes one, got {}",
                env.get_type().name()?
            )));
        };
        let class = class_path(&probe.getattr("unwrapped")?)?;
        let gym_spec = probe.getattr("spec")?;
        let spec_id: Option<String> = if gym_spec.is_none() { None } else { gym_spec.getattr("id")?.extract()? };
        let id = env_id.or(spec_id).unwrap_or_else(|| class.clone());
        if id.is_empty() {
            return Err(value_error("env_id: an empty id"));
        }
        let spec = spec_of(py, &probe, &id)?;
        let spec_json: Option<serde_json::Value> = if gym_spec.is_none() {
            None
        } else {
            gym_spec.call_method0("to_json").ok().and_then(|j| j.extract::<String>().ok()).and_then(|j| serde_json::from_str(&j).ok())
        };
        if kind == "factory" {
            let _ = probe.call_method0("close");
        }
        let source = serde_json::json!({ "python": class, "gymnasium_spec": spec_json });
        Ok(Self { id, make: make.unbind(), spec, source, error: Arc::default() })
    }

    /// The spec of the environments made.
    pub(crate) fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// The handle of the run's first Python exception (see [`take_error`]).
    pub(crate) fn errors(&self) -> ErrorSlot {
        self.error.clone()
    }
}

/// The first Python exception the environments raised, if any.
pub(crate) fn take_error(slot: &ErrorSlot) -> Option<PyErr> {
    slot.lock().unwrap_or_else(|e| e.into_inner()).take()
}

/// Keeps `e` (if it is the first) and describes it for the library.
fn external(slot: &ErrorSlot, env: &str, what: &str, e: PyErr) -> EnvError {
    let message = format!("{what} raised {e}");
    let mut first = slot.lock().unwrap_or_else(|e| e.into_inner());
    if first.is_none() {
        *first = Some(e);
    }
    EnvError::External { env: env.to_owned(), message }
}

impl EnvFactory for PyEnvFactory {
    fn id(&self) -> &str {
        &self.id
    }

    fn make(&self) -> Result<Box<dyn Env>, EnvError> {
        Python::attach(|py| {
            let env = self.make.bind(py).call0().map_err(|e| external(&self.error, &self.id, "making the environment", e))?;
            let action_dtype = env
                .getattr("action_space")
                .and_then(|s| s.getattr("dtype"))
                .map_err(|e| external(&self.error, &self.id, "action_space.dtype", e))?;
            // Every instance must have the first one's spaces.
            let spec = spec_of(py, &env, &self.id).map_err(|e| EnvError::External { env: self.id.clone(), message: e.to_string() })?;
            if (spec.obs_dim, &spec.action_low, &spec.action_high) != (self.spec.obs_dim, &self.spec.action_low, &self.spec.action_high) {
                return Err(EnvError::External {
                    env: self.id.clone(),
                    message: format!(
                        "a new instance has other spaces than the first ({} observations, actions in {:?}..{:?}; the first: {}, {:?}..{:?})",
                        spec.obs_dim, spec.action_low, spec.action_high, self.spec.obs_dim, self.spec.action_low, self.spec.action_high
                    ),
                });
            }
            Ok(Box::new(PyEnv {
                env: env.unbind(),
                action_dtype: action_dtype.unbind(),
                spec: self.spec.clone(),
                obs: vec![0.0; self.spec.obs_dim],
                elapsed: 0,
                error: self.error.clone(),
            }) as Box<dyn Env>)
        })
    }

    fn source(&self) -> Option<serde_json::Value> {
        Some(self.source.clone())
    }
}

/// One Python environment, stepped by a rollout worker or an evaluation.
struct PyEnv {
    env: Py<PyAny>,
    action_dtype: Py<PyAny>,
    spec: EnvSpec,
    /// The last observation.
    obs: Vec<f64>,
    /// Steps since the last reset.
    elapsed: u64,
    error: ErrorSlot,
}

impl PyEnv {
    fn bad(&self, message: String) -> EnvError {
        EnvError::External { env: self.spec.id.clone(), message }
    }

    /// An observation the environment returned, checked: an array of
    /// numbers of shape (obs_dim,), finite.
    fn observation_of(&self, py: Python<'_>, obs: &Bound<'_, PyAny>, what: &str) -> Result<Vec<f64>, EnvError> {
        let numpy = py.import("numpy").map_err(|e| external(&self.error, &self.spec.id, "import numpy", e))?;
        let arr = numpy.call_method1("asarray", (obs,)).map_err(|e| external(&self.error, &self.spec.id, what, e))?;
        let describe = || -> String {
            let shape = arr.getattr("shape").and_then(|s| s.str()).map(|s| s.to_string()).unwrap_or_default();
            let dtype = arr.getattr("dtype").and_then(|s| s.str()).map(|s| s.to_string()).unwrap_or_default();
            format!("shape {shape}, dtype {dtype}")
        };
        let kind: String = arr.getattr("dtype").and_then(|d| d.getattr("kind")).and_then(|k| k.extract()).unwrap_or_default();
        let shape: Vec<usize> = arr.getattr("shape").and_then(|s| s.extract()).unwrap_or_default();
        if !matches!(kind.as_str(), "f" | "i" | "u") || shape != [self.spec.obs_dim] {
            return Err(self.bad(format!(
                "{what} returned an observation of {}, expected numbers of shape ({},) as observation_space says",
                describe(),
                self.spec.obs_dim
            )));
        }
        let values: Vec<f64> = arr
            .call_method1("astype", ("float64",))
            .and_then(|a| Ok(a.cast_into::<PyArray1<f64>>()?.readonly().as_slice()?.to_vec()))
            .map_err(|e| external(&self.error, &self.spec.id, what, e))?;
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(self.bad(format!("{what} returned an observation whose component {i} is not finite ({v})")));
        }
        Ok(values)
    }

    fn flag(&self, value: &Bound<'_, PyAny>, name: &str) -> Result<bool, EnvError> {
        let numpy_bool = value.py().import("numpy").and_then(|n| n.getattr("bool_"));
        let is_bool = value.is_instance_of::<PyBool>() || numpy_bool.and_then(|b| value.is_instance(&b)).unwrap_or(false);
        if !is_bool {
            let t = value.get_type().name().map(|n| n.to_string()).unwrap_or_default();
            return Err(self.bad(format!("step returned {name} = {value} ({t}), expected a bool")));
        }
        value.is_truthy().map_err(|e| external(&self.error, &self.spec.id, name, e))
    }

    fn reset_seeded(&mut self, seed: u64) -> Vec<f64> {
        let result = Python::attach(|py| -> Result<Vec<f64>, EnvError> {
            let kwargs = pyo3::types::PyDict::new(py);
            kwargs.set_item("seed", seed).expect("a dict takes an int");
            let out =
                self.env.bind(py).call_method("reset", (), Some(&kwargs)).map_err(|e| external(&self.error, &self.spec.id, "reset", e))?;
            let pair = out.cast_into::<PyTuple>().ok().filter(|t| t.len() == 2);
            let Some(pair) = pair else { return Err(self.bad("reset returned something other than a pair (observation, info)".into())) };
            self.observation_of(py, &pair.get_item(0).expect("two items"), "reset")
        });
        self.elapsed = 0;
        // The library's reset cannot fail (its environments' cannot); the
        // error is kept and the next step reports it.
        match result {
            Ok(obs) => self.obs = obs,
            Err(e) => {
                let mut first = self.error.lock().unwrap_or_else(|p| p.into_inner());
                if first.is_none() {
                    *first = Some(value_error(e.to_string()));
                }
                self.obs = vec![f64::NAN; self.spec.obs_dim];
            }
        }
        self.obs.clone()
    }
}

impl Env for PyEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// `reset(seed=s)`, `s` the generator's next 64 bits.
    fn reset(&mut self, rng: &mut SeededRng) -> Vec<f64> {
        let seed = rand::Rng::next_u64(rng);
        self.reset_seeded(seed)
    }

    /// `reset(seed=s)`, `s` an integer below 2⁵³ from one uniform draw.
    fn reset_with(&mut self, noise: &mut dyn ResetNoise) -> Vec<f64> {
        let seed = (noise.uniform01() * 9_007_199_254_740_992.0) as u64;
        self.reset_seeded(seed)
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        if let Some(e) = self.error.lock().unwrap_or_else(|p| p.into_inner()).as_ref() {
            // A reset (here or in another worker) failed: stop the run on it.
            return Err(self.bad(format!("stopped on an error of the environment: {e}")));
        }
        check_action(&self.spec, action)?;
        let step = Python::attach(|py| -> Result<Step, EnvError> {
            let a = PyArray1::from_slice(py, action)
                .call_method1("astype", (self.action_dtype.bind(py),))
                .map_err(|e| external(&self.error, &self.spec.id, "action_space.dtype", e))?;
            let out = self.env.bind(py).call_method1("step", (a,)).map_err(|e| external(&self.error, &self.spec.id, "step", e))?;
            let t = out.cast_into::<PyTuple>().ok().filter(|t| t.len() == 5);
            let Some(t) = t else {
                return Err(self.bad("step returned something other than (observation, reward, terminated, truncated, info)".into()));
            };
            let item = |i| t.get_item(i).expect("five items");
            let obs = self.observation_of(py, &item(0), "step")?;
            let reward: f64 = item(1).extract().map_err(|_| {
                let r = item(1);
                self.bad(format!(
                    "step returned a reward of {} ({}), expected a float",
                    r,
                    r.get_type().name().map(|n| n.to_string()).unwrap_or_default()
                ))
            })?;
            if !reward.is_finite() {
                return Err(self.bad(format!("step returned a reward of {reward}")));
            }
            let terminated = self.flag(&item(2), "terminated")?;
            let truncated = self.flag(&item(3), "truncated")?;
            Ok(Step { obs, reward, info: Default::default(), terminated, truncated, unstable: None })
        })?;
        self.elapsed += 1;
        self.obs.clone_from(&step.obs);
        Ok(step)
    }

    fn observation(&self) -> Vec<f64> {
        self.obs.clone()
    }

    fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
        (Vec::new(), Vec::new())
    }

    fn set_qpos_qvel(&mut self, _qpos: &[f64], _qvel: &[f64]) -> Result<(), EnvError> {
        Err(EnvError::StateMismatch { env: self.spec.id.clone(), reason: "a Python environment's state cannot be set".into() })
    }

    /// Only the step count: the environment's own state cannot be read.
    fn save_state(&self) -> EnvState {
        EnvState { env_id: self.spec.id.clone(), elapsed_steps: self.elapsed, physics: Vec::new(), derived: Vec::new() }
    }

    fn restore_state(&mut self, _state: &EnvState) -> Result<(), EnvError> {
        Err(EnvError::StateMismatch { env: self.spec.id.clone(), reason: "a Python environment's state cannot be restored".into() })
    }

    fn saves_state(&self) -> bool {
        false
    }
}

impl Drop for PyEnv {
    fn drop(&mut self) {
        Python::attach(|py| {
            let _ = self.env.bind(py).call_method0("close");
        });
    }
}
