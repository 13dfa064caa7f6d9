//! Datasets as numpy arrays: [`Dataset`] holds the arrays of a validated
//! `mgail::data::Dataset` (moved into numpy, not copied) and its metadata
//! as a dict; `save_dataset` validates arrays through the library's
//! constructor before writing them.

use std::path::PathBuf;

use mgail::data::{self, Arrays, DatasetMeta, minari, npz};
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyArrayLike2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::value_error;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Dataset>()?;
    m.add_function(wrap_pyfunction!(load_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(save_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(import_minari, m)?)?;
    m.add_function(wrap_pyfunction!(export_minari, m)?)?;
    m.add_function(wrap_pyfunction!(collect, m)?)?;
    Ok(())
}

/// A transition dataset: `observations` (n × obs_dim), `actions` (n ×
/// act_dim), `rewards` (n), `next_observations` (n × obs_dim) as float64,
/// `terminated`, `truncated` (n, bool), `episode_id` (n, int64), and
/// `metadata`, the provenance as a dict.
#[pyclass(module = "mgail._mgail", frozen)]
pub struct Dataset {
    #[pyo3(get)]
    observations: Py<PyAny>,
    #[pyo3(get)]
    actions: Py<PyAny>,
    #[pyo3(get)]
    rewards: Py<PyAny>,
    #[pyo3(get)]
    next_observations: Py<PyAny>,
    #[pyo3(get)]
    terminated: Py<PyAny>,
    #[pyo3(get)]
    truncated: Py<PyAny>,
    #[pyo3(get)]
    episode_id: Py<PyAny>,
    meta: DatasetMeta,
    len: usize,
}

impl Dataset {
    fn from_library(py: Python<'_>, d: data::Dataset) -> PyResult<Self> {
        let (n, od, ad) = (d.len(), d.obs_dim(), d.act_dim());
        let a = d.arrays();
        let meta = d.meta;
        let rows = |v: Vec<f64>, w: usize| -> PyResult<Py<PyAny>> { Ok(PyArray1::from_vec(py, v).reshape([n, w])?.into_any().unbind()) };
        Ok(Self {
            observations: rows(a.observations, od)?,
            actions: rows(a.actions, ad)?,
            rewards: PyArray1::from_vec(py, a.rewards).into_any().unbind(),
            next_observations: rows(a.next_observations, od)?,
            terminated: PyArray1::from_vec(py, a.terminated).into_any().unbind(),
            truncated: PyArray1::from_vec(py, a.truncated).into_any().unbind(),
            episode_id: PyArray1::from_vec(py, a.episode_id).into_any().unbind(),
            meta,
            len: n,
        })
    }

    /// The library's dataset of these arrays (validated again: the
    /// arrays are writable from Python).
    pub(crate) fn to_library(&self, py: Python<'_>) -> PyResult<data::Dataset> {
        let arrays = arrays(
            self.observations.bind(py),
            self.actions.bind(py),
            self.rewards.bind(py),
            self.next_observations.bind(py),
            self.terminated.bind(py),
            self.truncated.bind(py),
            self.episode_id.bind(py),
        );
        data::Dataset::new(self.meta.clone(), arrays?).map_err(value_error)
    }
}

/// A 2-d float64 array (any array-like convertible to one) as rows and width.
fn matrix(name: &str, value: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, usize)> {
    let a: PyArrayLike2<'_, f64, AllowTypeChange> =
        value.extract().map_err(|e| value_error(format!("{name}: expected a 2-d float array (rows × width): {e}")))?;
    let width = a.shape()[1];
    Ok((a.as_array().iter().copied().collect(), width))
}

/// A 1-d array (any array-like convertible to one) of `T`.
fn vector<'py, T>(name: &str, value: &Bound<'py, PyAny>) -> PyResult<Vec<T>>
where
    T: numpy::Element + Copy + 'static + for<'a> FromPyObject<'a, 'py>,
{
    let a: PyArrayLike1<'_, T, AllowTypeChange> =
        value.extract().map_err(|e| value_error(format!("{name}: expected a 1-d array of {}: {e}", std::any::type_name::<T>())))?;
    Ok(a.as_array().iter().copied().collect())
}

/// The seven arrays of a dataset from Python values, before validation.
fn arrays(
    observations: &Bound<'_, PyAny>,
    actions: &Bound<'_, PyAny>,
    rewards: &Bound<'_, PyAny>,
    next_observations: &Bound<'_, PyAny>,
    terminated: &Bound<'_, PyAny>,
    truncated: &Bound<'_, PyAny>,
    episode_id: &Bound<'_, PyAny>,
) -> PyResult<Arrays> {
    let (observations, obs_dim) = matrix("observations", observations)?;
    let (actions, act_dim) = matrix("actions", actions)?;
    let (next_observations, next_dim) = matrix("next_observations", next_observations)?;
    if next_dim != obs_dim {
        return Err(value_error(format!("next_observations: {next_dim} columns, observations have {obs_dim}")));
    }
    Ok(Arrays {
        obs_dim,
        act_dim,
        observations,
        actions,
        rewards: vector("rewards", rewards)?,
        next_observations,
        terminated: vector("terminated", terminated)?,
        truncated: vector("truncated", truncated)?,
        episode_id: vector("episode_id", episode_id)?,
    })
}

/// The metadata as a Python dict (through JSON, as stored in the file).
fn meta_dict<'py>(py: Python<'py>, meta: &DatasetMeta) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(meta).map_err(value_error)?;
    py.import("json")?.call_method1("loads", (text,))
}

#[pymethods]
impl Dataset {
    /// The provenance (`env_id`, `role`, `seed`, `sampling`, versions, …).
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        meta_dict(py, &self.meta)
    }

    /// The environment id the data is of.
    #[getter]
    fn env_id(&self) -> String {
        self.meta.env_id.clone()
    }

    fn __len__(&self) -> usize {
        self.len
    }

    fn __repr__(&self) -> String {
        format!("<mgail.Dataset of {}: {} transitions, role {}>", self.meta.env_id, self.len, self.meta.role)
    }
}

/// Reads and validates a dataset file (`.npz`); errors name the file and
/// the array.
#[pyfunction]
fn load_dataset(py: Python<'_>, path: PathBuf) -> PyResult<Dataset> {
    let d = py.detach(|| npz::load(&path)).map_err(value_error)?;
    Dataset::from_library(py, d)
}

/// The metadata for `save_dataset`: a dict shaped as a loaded dataset's
/// `metadata` (every field), or one made for `env_id`.
fn resolve_meta(py: Python<'_>, env_id: Option<String>, metadata: Option<&Bound<'_, PyAny>>) -> PyResult<DatasetMeta> {
    let mut meta = match metadata {
        Some(m) => {
            let text: String = py.import("json")?.call_method1("dumps", (m,))?.extract()?;
            let de = &mut serde_json::Deserializer::from_str(&text);
            serde_path_to_error::deserialize(de).map_err(|e| value_error(format!("metadata.{}: {}", e.path(), e.inner())))?
        }
        None => {
            let env_id = env_id.clone().ok_or_else(|| value_error("save_dataset needs env_id= (or a full metadata= dict)"))?;
            DatasetMeta::new(&env_id, "python", 0, serde_json::json!({ "written_by": "mgail.save_dataset" }))
        }
    };
    if let Some(id) = env_id {
        meta.env_id = id;
    }
    Ok(meta)
}

/// Writes a dataset file after the library's validation (shapes,
/// finiteness, episode boundaries): either `dataset` (a `Dataset`) or the
/// seven arrays, with `env_id=` or a full `metadata=` dict.
#[pyfunction]
#[pyo3(signature = (path, dataset=None, *, observations=None, actions=None, rewards=None, next_observations=None, terminated=None, truncated=None, episode_id=None, env_id=None, metadata=None))]
#[allow(clippy::too_many_arguments)]
fn save_dataset(
    py: Python<'_>,
    path: PathBuf,
    dataset: Option<&Bound<'_, Dataset>>,
    observations: Option<&Bound<'_, PyAny>>,
    actions: Option<&Bound<'_, PyAny>>,
    rewards: Option<&Bound<'_, PyAny>>,
    next_observations: Option<&Bound<'_, PyAny>>,
    terminated: Option<&Bound<'_, PyAny>>,
    truncated: Option<&Bound<'_, PyAny>>,
    episode_id: Option<&Bound<'_, PyAny>>,
    env_id: Option<String>,
    metadata: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let d = match dataset {
        Some(ds) => {
            let mut d = ds.get().to_library(py)?;
            if env_id.is_some() || metadata.is_some() {
                d.meta = resolve_meta(py, env_id.or(Some(d.meta.env_id.clone())), metadata)?;
            }
            d
        }
        None => {
            fn need<'a, 'py>(name: &str, v: Option<&'a Bound<'py, PyAny>>) -> PyResult<&'a Bound<'py, PyAny>> {
                v.ok_or_else(|| value_error(format!("save_dataset: `{name}` is missing (give a Dataset or all seven arrays)")))
            }
            let arrays = arrays(
                need("observations", observations)?,
                need("actions", actions)?,
                need("rewards", rewards)?,
                need("next_observations", next_observations)?,
                need("terminated", terminated)?,
                need("truncated", truncated)?,
                need("episode_id", episode_id)?,
            )?;
            data::Dataset::new(resolve_meta(py, env_id, metadata)?, arrays).map_err(value_error)?
        }
    };
    py.detach(|| npz::save(&d, &path)).map_err(value_error)
}

/// Reads a Minari dataset directory (Minari 0.5's HDF5 layout, Box spaces).
#[pyfunction]
fn import_minari(py: Python<'_>, path: PathBuf) -> PyResult<Dataset> {
    let d = py.detach(|| minari::import(&path)).map_err(value_error)?;
    Dataset::from_library(py, d)
}

/// Writes a dataset (a `Dataset` or a dataset file) as the Minari dataset
/// `dataset_id` in the new directory `path` (the default id as the CLI's:
/// `ENV/mgail-ROLE-v0`).
#[pyfunction]
#[pyo3(signature = (dataset, path, dataset_id=None))]
fn export_minari(py: Python<'_>, dataset: &Bound<'_, PyAny>, path: PathBuf, dataset_id: Option<String>) -> PyResult<()> {
    let d = match dataset.cast::<Dataset>() {
        Ok(ds) => ds.get().to_library(py)?,
        Err(_) => {
            let file: PathBuf = dataset.extract().map_err(|_| value_error("export_minari: expected a Dataset or a dataset file path"))?;
            py.detach(|| npz::load(&file)).map_err(value_error)?
        }
    };
    let id = dataset_id.unwrap_or_else(|| {
        let env = d.meta.env_id.split('-').next().unwrap_or("env").to_lowercase();
        format!("{env}/mgail-{}-v0", d.meta.role)
    });
    py.detach(|| minari::export(&d, &path, &id)).map_err(value_error)
}

/// Rolls a policy file out (actions sampled from its Gaussian) and writes
/// the transitions to `out`, as `mgail data collect`: exactly `transitions`
/// transitions or `episodes` whole episodes, resets from `seed`, in `env_id`
/// (default: the policy's environment) or in `env`, the user's Gymnasium
/// environment (or a callable that makes one), recorded as `env_id`
/// (default its `spec.id` or class path). Returns the dataset written.
#[pyfunction]
#[pyo3(signature = (checkpoint, out, *, episodes=None, transitions=None, seed=0, role="expert", env_id=None, env=None))]
#[allow(clippy::too_many_arguments)]
fn collect(
    py: Python<'_>,
    checkpoint: PathBuf,
    out: PathBuf,
    episodes: Option<usize>,
    transitions: Option<usize>,
    seed: u64,
    role: &str,
    env_id: Option<String>,
    env: Option<&Bound<'_, PyAny>>,
) -> PyResult<Dataset> {
    use mgail::data::collect::Budget;
    let budget = match (transitions, episodes) {
        (Some(n), None) => Budget::Transitions(n),
        (None, Some(e)) => Budget::Episodes(e),
        _ => return Err(value_error("collect: give one of episodes= or transitions=")),
    };
    let envs = match (env, env_id) {
        (Some(env), env_id) => Some(crate::train::RunEnvs::new(py, env, env_id)?),
        (None, Some(id)) => Some(crate::train::RunEnvs::new(py, pyo3::types::PyString::new(py, &id).as_any(), None)?),
        (None, None) => None,
    };
    let factory = envs.as_ref().map(|e| e.factory.as_ref());
    let d = py
        .detach(|| mgail::data::build::collect_file_with(&checkpoint, factory, budget, seed, role, None, Default::default(), &out))
        .map_err(|e| envs.as_ref().map_or_else(|| value_error(&e), |envs| envs.error(value_error(&e))))?;
    Dataset::from_library(py, d)
}
