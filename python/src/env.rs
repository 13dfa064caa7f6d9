//! One environment from Python: [`RawEnv`] wraps a `Box<dyn mgail::env::Env>`
//! made from an id, and the functions here turn Gymnasium-style keyword
//! arguments into mgail ids. `mgail.Env` (python/mgail/envs.py) is the
//! `gymnasium.Env` that forwards to it.

use std::sync::Mutex;

use mgail::env::id::Literal;
use mgail::env::{self, ActionDtype, Env, StepInfo};
use numpy::{AllowTypeChange, PyArray1, PyArrayDescrMethods, PyArrayLike1, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::noise::NumpyNoise;
use crate::value_error;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<RawEnv>()?;
    m.add_function(wrap_pyfunction!(make_id, m)?)?;
    m.add_function(wrap_pyfunction!(canonical_id, m)?)?;
    m.add_function(wrap_pyfunction!(gymnasium_call, m)?)?;
    m.add_function(wrap_pyfunction!(tasks, m)?)?;
    m.add_function(wrap_pyfunction!(env_ids, m)?)?;
    Ok(())
}

/// A keyword argument's Python value as the id's literal: `bool`, `int`,
/// `float` (numpy scalars included), `str`, and tuples or lists of them.
fn literal(key: &str, value: &Bound<'_, PyAny>) -> PyResult<Literal> {
    // bool before int: Python's bool is an int.
    if value.is_instance_of::<PyBool>() || value.is_instance(&value.py().import("numpy")?.getattr("bool_")?)? {
        return Ok(Literal::Bool(value.is_truthy()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(Literal::Int(value.extract().map_err(|_| value_error(format!("argument `{key}` = {value}: integer out of range")))?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Literal::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(Literal::Str(value.extract()?));
    }
    if value.is_instance_of::<PyTuple>() || value.is_instance_of::<PyList>() {
        let items: PyResult<Vec<Literal>> = value.try_iter()?.map(|item| literal(key, &item?)).collect();
        return Ok(Literal::Tuple(items?));
    }
    // Other integers (numpy's) have __index__; numpy's floats other than
    // float64 (which is a float) convert with float().
    if let Ok(i) = value.call_method0("__index__") {
        return Ok(Literal::Int(i.extract()?));
    }
    let numpy = value.py().import("numpy")?;
    if value.is_instance(&numpy.getattr("floating")?)? {
        return Ok(Literal::Float(value.call_method0("__float__")?.extract()?));
    }
    Err(PyTypeError::new_err(format!(
        "argument `{key}`: a {} cannot be an environment argument (use bool, int, float, str or a tuple of them)",
        value.get_type().name()?
    )))
}

/// The mgail id of Gymnasium's `task` made with `kwargs`
/// (`gymnasium.make(task, **kwargs)`), canonical: arguments at their
/// defaults are left out, the rest sorted by key.
#[pyfunction]
#[pyo3(signature = (task, kwargs=None))]
fn make_id(task: &str, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<String> {
    let mut pairs = Vec::new();
    if let Some(kwargs) = kwargs {
        for (k, v) in kwargs.iter() {
            let key: String = k.extract()?;
            pairs.push(format!("{key}={}", literal(&key, &v)?.repr()));
        }
    }
    let id = if pairs.is_empty() { task.to_owned() } else { format!("{task}:{}", pairs.join(",")) };
    env::canonical_id(&id).map_err(value_error)
}

/// The canonical form of an mgail id (`Hopper-v5:ctrl_cost_weight=0.001`
/// → `Hopper-v5`).
#[pyfunction]
fn canonical_id(id: &str) -> PyResult<String> {
    env::canonical_id(id).map_err(value_error)
}

/// `(gymnasium_id, kwargs)` of an mgail id: what `gymnasium.make` takes to
/// make the same environment.
#[pyfunction]
fn gymnasium_call<'py>(py: Python<'py>, id: &str) -> PyResult<(String, Bound<'py, PyDict>)> {
    env::canonical_id(id).map_err(value_error)?;
    let (base, kwargs) = env::gymnasium_call(id);
    let dict = PyDict::new(py);
    if let serde_json::Value::Object(map) = kwargs {
        for (k, v) in map {
            dict.set_item(k, json_to_py(py, &v)?)?;
        }
    }
    Ok((base.to_owned(), dict))
}

/// A keyword argument's JSON value back in Python: tuples stay tuples.
fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        serde_json::Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        serde_json::Value::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any(),
            None => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        serde_json::Value::String(s) => s.into_pyobject(py)?.into_any(),
        serde_json::Value::Array(items) => {
            let items: PyResult<Vec<Bound<'py, PyAny>>> = items.iter().map(|x| json_to_py(py, x)).collect();
            PyTuple::new(py, items?)?.into_any()
        }
        serde_json::Value::Null => f64::NAN.into_pyobject(py)?.into_any(),
        serde_json::Value::Object(_) => return Err(value_error("unexpected table in an id")),
    })
}

/// Every task: `(gymnasium_id, max_episode_steps, summary)`.
#[pyfunction]
fn tasks() -> Vec<(&'static str, usize, &'static str)> {
    env::TASKS.iter().map(|t| (t.id, t.max_episode_steps, t.summary)).collect()
}

/// Every task's default id, then the variants mgail's experiments use.
#[pyfunction]
fn env_ids() -> Vec<&'static str> {
    env::env_ids()
}

/// Gymnasium's observation dtype of a task: float32 for the classic-control
/// Pendulum, float64 for the MuJoCo tasks.
pub(crate) fn observation_is_f32(id: &str) -> bool {
    id.split(':').next() == Some("Pendulum-v1")
}

/// Gymnasium's observation bounds of a task: Pendulum's `[1, 1, 8]`
/// (cos, sin, the speed limit), unbounded for the MuJoCo tasks.
pub(crate) fn observation_bounds(spec: &mgail::env::EnvSpec) -> (Vec<f64>, Vec<f64>) {
    if observation_is_f32(&spec.id) {
        (vec![-1.0, -1.0, -8.0], vec![1.0, 1.0, 8.0])
    } else {
        (vec![f64::NEG_INFINITY; spec.obs_dim], vec![f64::INFINITY; spec.obs_dim])
    }
}

/// An observation as the numpy array Gymnasium returns (the values are
/// already rounded to float32 where Gymnasium's are float32).
pub(crate) fn obs_array<'py>(py: Python<'py>, obs: Vec<f64>, f32_obs: bool) -> Bound<'py, PyAny> {
    if f32_obs {
        PyArray1::from_vec(py, obs.into_iter().map(|x| x as f32).collect()).into_any()
    } else {
        PyArray1::from_vec(py, obs).into_any()
    }
}

/// The named per-step quantities as Gymnasium's `info` dict (floats, and
/// arrays for the tendon lengths and velocities).
pub(crate) fn info_dict<'py>(py: Python<'py>, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (key, value) in info_fields(info) {
        match value {
            InfoValue::Scalar(x) => dict.set_item(key, x)?,
            InfoValue::Array(v) => dict.set_item(key, PyArray1::from_vec(py, v))?,
        }
    }
    Ok(dict)
}

/// One value of a [`StepInfo`].
pub(crate) enum InfoValue {
    Scalar(f64),
    Array(Vec<f64>),
}

/// The fields of `info` that the task defines, by name (serde's names,
/// which are Gymnasium's keys).
pub(crate) fn info_fields(info: &StepInfo) -> Vec<(String, InfoValue)> {
    let serde_json::Value::Object(map) = serde_json::to_value(info).expect("StepInfo serialises") else {
        return Vec::new();
    };
    // serde_json writes a non-finite float as null: NaN stands for it.
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    map.into_iter()
        .map(|(k, v)| {
            let value = match &v {
                serde_json::Value::Array(items) => InfoValue::Array(items.iter().map(num).collect()),
                other => InfoValue::Scalar(num(other)),
            };
            (k, value)
        })
        .collect()
}

/// An action from any array-like (float32 actions are widened exactly).
pub(crate) fn action_vec(action: PyArrayLike1<'_, f64, AllowTypeChange>) -> Vec<f64> {
    action.as_array().iter().copied().collect()
}

/// The numpy dtype of an action: a float32 array keeps Gymnasium's float32
/// control costs ([`mgail::env::Env::step_as`]); anything else is
/// converted to float64, as numpy's arithmetic would.
pub(crate) fn action_dtype(action: &Bound<'_, PyAny>) -> ActionDtype {
    match action.cast::<PyUntypedArray>() {
        Ok(array) if array.dtype().is_equiv_to(&numpy::dtype::<f32>(action.py())) => ActionDtype::F32,
        _ => ActionDtype::F64,
    }
}

/// One mgail environment, stepped from Python (`mgail.Env` wraps it).
#[pyclass(module = "mgail._mgail")]
pub struct RawEnv {
    env: Mutex<Box<dyn Env>>,
    f32_obs: bool,
}

impl RawEnv {
    fn env(&self) -> std::sync::MutexGuard<'_, Box<dyn Env>> {
        self.env.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

#[pymethods]
impl RawEnv {
    /// Makes the environment `id` (an mgail id, `ID:key=value,...`).
    #[new]
    fn new(id: &str) -> PyResult<Self> {
        let env = env::make(id).map_err(value_error)?;
        Ok(Self { f32_obs: observation_is_f32(id), env: Mutex::new(env) })
    }

    /// The canonical id.
    #[getter]
    fn id(&self) -> String {
        self.env().spec().id.clone()
    }

    /// Length of an observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.env().spec().obs_dim
    }

    /// Whether observations are float32 (Pendulum) rather than float64.
    #[getter]
    fn obs_f32(&self) -> bool {
        self.f32_obs
    }

    /// `(low, high)` of the observation space.
    #[getter]
    fn obs_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (low, high) = observation_bounds(self.env().spec());
        (PyArray1::from_vec(py, low), PyArray1::from_vec(py, high))
    }

    /// `(low, high)` of the action (the actuators' `ctrlrange`).
    #[getter]
    fn action_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let env = self.env();
        (PyArray1::from_vec(py, env.spec().action_low.clone()), PyArray1::from_vec(py, env.spec().action_high.clone()))
    }

    /// Seconds of simulated time per step.
    #[getter]
    fn dt(&self) -> f64 {
        self.env().spec().dt
    }

    /// The time limit in steps.
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.env().spec().max_episode_steps
    }

    /// `(nq, nv)`: lengths of `qpos` and `qvel`.
    #[getter]
    fn state_dims(&self) -> (usize, usize) {
        let env = self.env();
        (env.spec().nq, env.spec().nv)
    }

    /// Starts an episode, drawing the initial state from `np_random` (a
    /// `numpy.random.Generator`) in Gymnasium's order; returns the first
    /// observation and Gymnasium's reset info.
    fn reset<'py>(&self, py: Python<'py>, np_random: Py<PyAny>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let mut noise = NumpyNoise::new(&np_random);
        let mut env = self.env();
        let obs = env.reset_with(&mut noise);
        noise.finish()?;
        Ok((obs_array(py, obs, self.f32_obs), info_dict(py, &env.reset_info())?))
    }

    /// One step: `(obs, reward, terminated, truncated, info)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(&self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, f64, bool, bool, Bound<'py, PyDict>)> {
        let dtype = action_dtype(action);
        let action = action_vec(action.extract()?);
        let step = self.env().step_as(&action, dtype).map_err(value_error)?;
        let info = info_dict(py, &step.info)?;
        // Gymnasium goes on silently after MuJoCo resets a diverged state;
        // the drop-in goes on too, and says so in the step's info.
        if let Some(unstable) = step.unstable {
            info.set_item("mujoco_unstable", unstable.to_string())?;
        }
        Ok((obs_array(py, step.obs, self.f32_obs), step.reward, step.terminated, step.truncated, info))
    }

    /// The observation of the current state.
    fn observation<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let obs = self.env().observation();
        obs_array(py, obs, self.f32_obs)
    }

    /// Sets positions and velocities (Gymnasium's `set_state`).
    fn set_state(&self, qpos: PyArrayLike1<'_, f64, AllowTypeChange>, qvel: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.env().set_qpos_qvel(&action_vec(qpos), &action_vec(qvel)).map_err(value_error)
    }

    /// `(qpos, qvel)` of the current state.
    fn qpos_qvel<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (q, v) = self.env().qpos_qvel();
        (PyArray1::from_vec(py, q), PyArray1::from_vec(py, v))
    }
}
