//! Learnt policies and discriminators, for use in the user's own code:
//! [`Policy`] acts from a policy file, [`Discriminator`] gives a run's
//! reward and class posteriors.

use std::path::PathBuf;
use std::sync::Mutex;

use mgail::il::MethodConfig;
use mgail::il::discriminator::{Discriminator as Net, Inputs};
use mgail::nn::Tape;
use mgail::rl::checkpoint::PolicyFile;
use mgail::rng::{self, SeededRng};
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::value_error;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Policy>()?;
    m.add_class::<Discriminator>()?;
    m.add_function(wrap_pyfunction!(load_policy, m)?)?;
    Ok(())
}

/// Rows of a 1-d (one row) or 2-d array, with whether it was 1-d.
fn rows<T: numpy::Element + Copy>(name: &str, a: &PyArrayLikeDyn<'_, T, AllowTypeChange>, width: usize) -> PyResult<(Vec<T>, usize, bool)> {
    let shape = a.shape().to_vec();
    let (n, single) = match shape[..] {
        [w] if w == width => (1, true),
        [n, w] if w == width => (n, false),
        _ => return Err(value_error(format!("{name} of shape {shape:?}: expected ({width},) or (batch, {width})"))),
    };
    Ok((a.as_array().iter().copied().collect(), n, single))
}

/// A policy: the Gaussian of a policy file (`checkpoints/policy-*.safetensors`).
#[pyclass(module = "mgail._mgail")]
pub struct Policy {
    file: PolicyFile,
    rng: Mutex<SeededRng>,
}

impl Policy {
    pub(crate) fn new(file: PolicyFile, seed: u64) -> Self {
        Self { file, rng: Mutex::new(rng::from_seed(seed)) }
    }
}

/// Reads a policy file; `seed` seeds the draws of `act(..., deterministic=False)`.
#[pyfunction]
#[pyo3(signature = (path, seed=0))]
fn load_policy(path: PathBuf, seed: u64) -> PyResult<Policy> {
    Ok(Policy::new(PolicyFile::load(&path).map_err(value_error)?, seed))
}

#[pymethods]
impl Policy {
    /// Actions (float32) for one observation (`(obs_dim,)` → `(act_dim,)`)
    /// or a batch (`(n, obs_dim)` → `(n, act_dim)`): the mean, or with
    /// `deterministic=False` a draw from the Gaussian. Observations are
    /// rounded to float32, as in training.
    #[pyo3(signature = (obs, deterministic=true))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: PyArrayLikeDyn<'py, f32, AllowTypeChange>,
        deterministic: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let p = &self.file.policy;
        let (obs, n, single) = rows("obs", &obs, p.obs_dim())?;
        let mut guard = self.rng.lock().map_err(|_| value_error("a previous call panicked"))?;
        let rng = &mut *guard;
        let actions = py.detach(|| p.act(&obs, n, !deterministic, rng, &mut Tape::default()));
        let array = PyArray1::from_vec(py, actions);
        Ok(if single { array.into_any() } else { array.reshape([n, p.act_dim()])?.into_any() })
    }

    /// The environment the policy was trained for.
    #[getter]
    fn env_id(&self) -> String {
        self.file.env_id.clone()
    }

    /// The training iteration it was saved at.
    #[getter]
    fn iteration(&self) -> u64 {
        self.file.iteration
    }

    /// Length of an observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.file.policy.obs_dim()
    }

    /// Length of an action.
    #[getter]
    fn act_dim(&self) -> usize {
        self.file.policy.act_dim()
    }

    /// The standard deviations of the Gaussian (one per action component).
    #[getter]
    fn std<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, self.file.policy.log_std().iter().map(|l| l.exp()).collect())
    }

    /// What was recorded with it (evaluation return, seed, …) as a dict.
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.file.info).map_err(value_error)?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// Mean and standard deviation of the return over `episodes` episodes
    /// in its environment (as `mgail policy eval`: resets from `seed`, the
    /// mean action unless `deterministic=False`), in `threads` threads.
    #[pyo3(signature = (episodes=10, seed=0, deterministic=true, threads=1))]
    fn evaluate(&self, py: Python<'_>, episodes: usize, seed: u64, deterministic: bool, threads: usize) -> PyResult<(f64, f64)> {
        if episodes == 0 {
            return Err(value_error("episodes must be at least 1"));
        }
        let f = &self.file;
        let stats =
            py.detach(|| mgail::rl::evaluate(&f.policy, &f.env_id, episodes, !deterministic, seed, threads.max(1))).map_err(value_error)?;
        Ok((stats.mean(), stats.std()))
    }

    fn __repr__(&self) -> String {
        format!("<mgail.Policy for {} (iteration {})>", self.file.env_id, self.file.iteration)
    }
}

/// A trained discriminator with its method: the reward the policy was
/// trained on and the class posteriors, for (s, a) pairs.
#[pyclass(module = "mgail._mgail")]
pub struct Discriminator {
    net: Net,
    method: MethodConfig,
    obs_dim: usize,
    act_dim: usize,
}

impl Discriminator {
    pub(crate) fn new(net: Net, method: MethodConfig, obs_dim: usize, act_dim: usize) -> Self {
        Self { net, method, obs_dim, act_dim }
    }

    fn inputs(
        &self,
        obs: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
        act: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    ) -> PyResult<(Inputs, bool)> {
        let (o, n, single) = rows("obs", obs, self.obs_dim)?;
        let (a, m, _) = rows("act", act, self.act_dim)?;
        if n != m {
            return Err(value_error(format!("{n} observations but {m} actions")));
        }
        Ok((Inputs::from_pairs(&o, &a, self.obs_dim, self.act_dim), single))
    }
}

#[pymethods]
impl Discriminator {
    /// The method's reward of each pair (`(n,)`, or a float for one pair):
    /// −log D of the method's softmax (MM-GAIL keeps ω in it).
    fn reward<'py>(
        &self,
        py: Python<'py>,
        obs: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        act: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (inputs, single) = self.inputs(&obs, &act)?;
        let weights = self.method.reward_weights(self.net.g_outputs());
        let r = py.detach(|| self.net.rewards(&inputs, &weights));
        Ok(if single { r[0].into_pyobject(py)?.into_any() } else { PyArray1::from_vec(py, r).into_any() })
    }

    /// The class posteriors `[P_E, P_N1, …, P_Nm, P_A]` of each pair
    /// (`(n, m + 2)`, or `(m + 2,)` for one pair), with the method's class
    /// weights (as logged in progress.csv's `p_*` columns).
    fn posteriors<'py>(
        &self,
        py: Python<'py>,
        obs: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        act: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (inputs, single) = self.inputs(&obs, &act)?;
        let weights = self.method.class_weights(self.net.g_outputs());
        let n = inputs.len();
        let p = py.detach(|| self.net.posteriors(&inputs, &weights));
        let classes = self.net.g_outputs() + 2;
        let array = PyArray1::from_vec(py, p);
        Ok(if single { array.into_any() } else { array.reshape([n, classes])?.into_any() })
    }

    /// The class names, in the order of `posteriors`: `E`, `N1`…, `A`.
    #[getter]
    fn classes(&self) -> Vec<String> {
        let mut c = vec!["E".to_owned()];
        c.extend((1..=self.net.g_outputs()).map(|j| format!("N{j}")));
        c.push("A".into());
        c
    }

    /// The method, e.g. `m-gail`.
    #[getter]
    fn method(&self) -> &'static str {
        self.method.method.name()
    }

    fn __repr__(&self) -> String {
        format!("<mgail.Discriminator of {} ({} classes)>", self.method.method.name(), self.net.g_outputs() + 2)
    }
}
