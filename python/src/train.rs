//! The trainers from Python: `expert_train` (TRPO on the environment's
//! reward) and `train` (the GAIL family and the offline baselines), the
//! same runs as `mgail expert train` and `mgail train` (same config
//! resolution, files and numbers).
//!
//! This is the one module that calls the library's run functions
//! ([`run_expert`], [`run_imitation`], [`run_offline`]); the rest of the
//! bindings only read the run directory they leave.
//!
//! Stopping: the run's observer is called after every iteration, and
//! there it runs the user's callback and checks for Ctrl-C. A Python
//! exception unwinds out of the run (without the panic hook) to here and
//! is raised again; the run directory is then as after a kill, which the
//! library resumes from its last saved state when the same call is made
//! again.

use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use indicatif::{ProgressBar, ProgressStyle};
use mgail::il::offline::{OfflineConfig, OfflineMethod, run as offline_run};
use mgail::il::run::{self as il_run, RunFiles};
use mgail::il::{AnyMethod, Discriminator as Net, GailConfig, MethodSetting};
use mgail::nn::{Adam, MlpShape};
use mgail::rl::checkpoint::{PolicyFile, TensorFile};
use mgail::rl::expert::{self, ExpertConfig};
use numpy::PyArray1;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use mgail::env::EnvFactory;

use crate::policy::{Discriminator, Policy};
use crate::pyenv::{ErrorSlot, PyEnvFactory, take_error};
use crate::value_error;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<TrainResult>()?;
    m.add_function(wrap_pyfunction!(expert_train, m)?)?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(read_progress, m)?)?;
    Ok(())
}

/// The environments of a run: mgail's own (an id of the registry) or the
/// user's Gymnasium environment.
pub(crate) struct RunEnvs {
    /// The id the run records.
    pub(crate) id: String,
    pub(crate) factory: Arc<dyn EnvFactory>,
    /// For a Python environment: its observation and action sizes, and
    /// where its first exception is kept.
    python: Option<((usize, usize), ErrorSlot)>,
}

impl RunEnvs {
    /// `env` is an mgail id (`env_id` must then be None), a `gymnasium.Env`
    /// or a zero-argument callable that makes one (recorded as `env_id`,
    /// default its `spec.id` or class path).
    pub(crate) fn new(py: Python<'_>, env: &Bound<'_, PyAny>, env_id: Option<String>) -> PyResult<Self> {
        if let Ok(id) = env.extract::<String>() {
            if env_id.is_some() {
                return Err(value_error(format!("env_id= names a Python environment's runs; `{id}` is an mgail id already")));
            }
            return Ok(Self { id: id.clone(), factory: Arc::new(id), python: None });
        }
        let f = PyEnvFactory::new(py, env, env_id)?;
        let (dims, errors) = ((f.spec().obs_dim, f.spec().action_dim()), f.errors());
        Ok(Self { id: f.id().to_owned(), factory: Arc::new(f), python: Some((dims, errors)) })
    }

    /// Observation and action sizes.
    fn dims(&self) -> PyResult<(usize, usize)> {
        match &self.python {
            Some((dims, _)) => Ok(*dims),
            None => {
                let env = mgail::env::make(&self.id).map_err(value_error)?;
                Ok((env.spec().obs_dim, env.spec().action_dim()))
            }
        }
    }

    /// On a Python environment, the warning a resumed run of `out` gives.
    fn resume_warning(&self, out: &Path) -> Option<String> {
        self.python.as_ref().map(|_| {
            format!(
                "mgail: resumed the run in {} on a Python environment, whose state cannot be saved: the workers started fresh \
                 episodes, so the run will not give the numbers of an uninterrupted one",
                out.display()
            )
        })
    }

    /// The Python exception that stopped the run, if one did, else `e`.
    pub(crate) fn error(&self, e: PyErr) -> PyErr {
        self.python.as_ref().and_then(|(_, slot)| take_error(slot)).unwrap_or(e)
    }
}

/// Calls `mgail::rl::expert::run_in`.
fn run_expert(config: &ExpertConfig, envs: &RunEnvs, out: &Path, observer: &mut Observer<'_>) -> Result<(), String> {
    let mut best = f64::NEG_INFINITY;
    expert::run_in(config, envs.factory.clone(), out, &mut |p| {
        if let Some(e) = p.eval_return {
            best = best.max(e);
        }
        let ret = p.step.mean_return.map(|r| format!("{r:.1}")).unwrap_or_else(|| "-".into());
        observer.after(p.iteration, &format!("return {ret} | eval best {best:.1} | {:.0} samples/s", p.samples_per_sec));
    })
    .map(|_| ())
    .map_err(|e| e.to_string())
}

/// Calls `mgail::il::run::run_in`.
fn run_imitation(config: &GailConfig, envs: &RunEnvs, files: &RunFiles<'_>, out: &Path, observer: &mut Observer<'_>) -> Result<(), String> {
    let mut last_eval = f64::NAN;
    il_run::run_in(config, envs.factory.clone(), files, out, &mut |p| {
        if let Some(e) = p.eval_return {
            last_eval = e;
        }
        let message = format!("eval {last_eval:.1} | reward {:.3} | disc loss {:.3}", p.step.mean_reward, p.step.disc_loss);
        observer.after(p.iteration, &message);
    })
    .map(|_| ())
    .map_err(|e| e.to_string())
}

/// Calls `mgail::il::offline::run::run`.
fn run_offline(
    config: &OfflineConfig,
    expert: &Path,
    non_experts: &[PathBuf],
    out: &Path,
    observer: &mut Observer<'_>,
) -> Result<(), String> {
    let mut last_eval = f64::NAN;
    offline_run::run(config, expert, non_experts, out, &mut |p| {
        if let Some(e) = p.eval_return {
            last_eval = e;
        }
        let message = format!("eval {last_eval:.1} | policy loss {:.3} | {} gradient steps", p.step.policy_loss, p.step.gradient_steps);
        observer.after(p.iteration, &message);
    })
    .map(|_| ())
    .map_err(|e| e.to_string())
}

/// What unwinds out of a run when Python asks it to stop.
struct Stop;

/// The run's observer: the progress bar, the callback, Ctrl-C.
struct Observer<'a> {
    out: &'a Path,
    callback: Option<&'a Py<PyAny>>,
    bar: Option<ProgressBar>,
    error: Option<PyErr>,
    /// The last iteration seen.
    iteration: u64,
    /// Given as a `RuntimeWarning` if the first iteration seen is not the
    /// first of the run (it resumed).
    resume_warning: Option<String>,
}

impl<'a> Observer<'a> {
    fn new(out: &'a Path, iterations: u64, callback: Option<&'a Py<PyAny>>, progress: Option<bool>) -> Self {
        use std::io::IsTerminal;
        let show = progress.unwrap_or_else(|| std::io::stderr().is_terminal());
        let bar = show.then(|| {
            let bar = ProgressBar::new(iterations);
            bar.set_style(
                ProgressStyle::with_template("{bar:30} {pos}/{len} it [{elapsed_precise} < {eta_precise}] {msg}").expect("valid template"),
            );
            bar
        });
        Self { out, callback, bar, error: None, iteration: 0, resume_warning: None }
    }

    fn after(&mut self, iteration: u64, message: &str) {
        self.iteration = iteration;
        if let Some(bar) = &self.bar {
            bar.set_position(iteration);
            bar.set_message(message.to_owned());
        }
        let warning = self.resume_warning.take().filter(|_| iteration > 1);
        let result = Python::attach(|py| -> PyResult<()> {
            if let Some(w) = warning {
                let category = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
                PyErr::warn(py, &category, &std::ffi::CString::new(w).expect("no NUL"), 1)?;
            }
            py.check_signals()?;
            if let Some(cb) = self.callback {
                let row = last_row(py, &self.out.join("progress.csv"))?;
                cb.bind(py).call1((row,))?;
            }
            Ok(())
        });
        if let Err(e) = result {
            self.error = Some(e);
            resume_unwind(Box::new(Stop));
        }
    }

    /// Runs `run` with the GIL released; a stop requested from Python
    /// comes back as that Python error.
    fn drive(&mut self, py: Python<'_>, iterations: u64, run: impl FnOnce(&mut Self) -> Result<(), String> + Send) -> PyResult<()> {
        let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(|| run(self))));
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        match outcome {
            Ok(result) => result.map_err(value_error),
            Err(payload) if payload.is::<Stop>() => {
                let e = self.error.take().expect("a stop carries its error");
                if e.is_instance_of::<PyKeyboardInterrupt>(py) {
                    return Err(PyKeyboardInterrupt::new_err(format!(
                        "mgail: the run in {} stopped after iteration {} of {iterations}; the same call resumes it from its last saved state",
                        self.out.display(),
                        self.iteration
                    )));
                }
                Err(e)
            }
            Err(payload) => resume_unwind(payload),
        }
    }
}

/// `defaults` overlaid with `config`: a dict shaped like the TOML config,
/// or the path of a TOML file (the CLI's `--config`).
fn overlay<T: serde::Serialize + serde::de::DeserializeOwned>(
    py: Python<'_>,
    defaults: T,
    config: Option<&Bound<'_, PyAny>>,
) -> PyResult<T> {
    let Some(config) = config else { return Ok(defaults) };
    let (table, source): (toml::Table, String) = if config.is_instance_of::<PyDict>() {
        let text: String = py.import("json")?.call_method1("dumps", (config,))?.extract()?;
        let json: serde_json::Value = serde_json::from_str(&text).map_err(value_error)?;
        (toml::Table::try_from(json).map_err(|e| value_error(format!("config: {e}")))?, "config".into())
    } else {
        let path: PathBuf = config.extract().map_err(|_| value_error("config: expected a dict or the path of a TOML file"))?;
        let text = std::fs::read_to_string(&path).map_err(|e| value_error(format!("{}: {e}", path.display())))?;
        (text.parse().map_err(|e| value_error(format!("{}: {e}", path.display())))?, path.display().to_string())
    };
    mgail::config::overlay(&defaults, table).map_err(|e| value_error(format!("{source}: {e}")))
}

/// A progress.csv row as a dict: numbers, `None` where blank.
fn last_row<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyDict>> {
    let text = std::fs::read_to_string(path).map_err(|e| value_error(format!("{}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let row = lines.rfind(|l| !l.is_empty()).unwrap_or_default();
    let dict = PyDict::new(py);
    for (name, field) in header.iter().zip(row.split(',')) {
        if field.is_empty() {
            dict.set_item(name, py.None())?;
        } else if let Ok(i) = field.parse::<i64>() {
            dict.set_item(name, i)?;
        } else {
            dict.set_item(name, field.parse::<f64>().unwrap_or(f64::NAN))?;
        }
    }
    Ok(dict)
}

/// The columns of a run's progress.csv: a dict of numpy arrays named as
/// the header, int64 for columns of integers without blanks, else float64
/// with NaN where blank.
#[pyfunction]
fn read_progress<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let path = if path.is_dir() { path.join("progress.csv") } else { path };
    let text = std::fs::read_to_string(&path).map_err(|e| value_error(format!("{}: {e}", path.display())))?;
    let mut lines = text.lines().filter(|l| !l.is_empty());
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let dict = PyDict::new(py);
    for (c, name) in header.iter().enumerate() {
        let fields: Vec<&str> = rows.iter().map(|r| r.get(c).copied().unwrap_or("")).collect();
        let ints: Option<Vec<i64>> = fields.iter().map(|f| f.parse().ok()).collect();
        match ints {
            Some(ints) => dict.set_item(name, PyArray1::from_vec(py, ints))?,
            None => {
                let floats: Vec<f64> = fields.iter().map(|f| f.parse().unwrap_or(f64::NAN)).collect();
                dict.set_item(name, PyArray1::from_vec(py, floats))?
            }
        }
    }
    Ok(dict)
}

/// `(iteration, eval_return)` of the evaluated rows.
fn curve(py: Python<'_>, progress: &Bound<'_, PyDict>) -> PyResult<Vec<(u64, f64)>> {
    let column = |name: &str| -> PyResult<Vec<f64>> {
        let c = progress.get_item(name)?.ok_or_else(|| value_error(format!("progress.csv has no `{name}` column")))?;
        py.import("numpy")?.call_method1("asarray", (c, "float64"))?.call_method0("tolist")?.extract()
    };
    let (its, evals) = (column("iteration")?, column("eval_return")?);
    Ok(its.into_iter().zip(evals).filter(|(_, e)| !e.is_nan()).map(|(i, e)| (i as u64, e)).collect())
}

/// The policy file of the highest iteration in `out/checkpoints/`.
fn last_policy(out: &Path) -> PyResult<PolicyFile> {
    let dir = out.join("checkpoints");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| value_error(format!("{}: {e}", dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("policy-") && n.ends_with(".safetensors")))
        .collect();
    files.sort();
    let last = files.last().ok_or_else(|| value_error(format!("{}: no policy checkpoint", dir.display())))?;
    PolicyFile::load(last).map_err(value_error)
}

/// The discriminator saved in an imitation run's state (`state.safetensors`,
/// tensor `disc`, the network `[obs_dim + act_dim, hidden…, g + 1]` with
/// g = max(1, non-expert sets)).
fn saved_discriminator(out: &Path, config: &GailConfig, sets: usize, (obs_dim, act_dim): (usize, usize)) -> PyResult<Discriminator> {
    let mut sizes = vec![obs_dim + act_dim];
    sizes.extend_from_slice(&config.discriminator.hidden);
    sizes.push(sets.max(1) + 1);
    let shape = MlpShape::new(&sizes);
    let state = TensorFile::read(&out.join("state.safetensors")).map_err(value_error)?;
    let params = state.tensor("disc", shape.n_params()).map_err(value_error)?;
    let adam = Adam::new(config.discriminator.adam, params.len());
    Ok(Discriminator::new(Net { shape, params, adam }, config.method.clone(), obs_dim, act_dim))
}

/// What a run left: its progress, returns, policy and (imitation) discriminator.
#[pyclass(module = "mgail._mgail", frozen)]
pub struct TrainResult {
    /// The run directory.
    #[pyo3(get)]
    out: PathBuf,
    /// progress.csv as a dict of numpy columns.
    #[pyo3(get)]
    progress: Py<PyDict>,
    /// Area under the evaluation curve per iteration (`mgail summarize`'s).
    #[pyo3(get)]
    total_return: f64,
    /// Mean of the last evaluations (the paper's final window).
    #[pyo3(get)]
    final_return: f64,
    /// How the final window was chosen.
    #[pyo3(get)]
    final_return_rule: &'static str,
    /// The policy of the last checkpoint.
    #[pyo3(get)]
    policy: Py<Policy>,
    /// The discriminator at the end (imitation runs; None for experts).
    #[pyo3(get)]
    discriminator: Option<Py<Discriminator>>,
}

#[pymethods]
impl TrainResult {
    fn __repr__(&self) -> String {
        format!(
            "<mgail.TrainResult {}: total return {:.1}, final return {:.1} ({})>",
            self.out.display(),
            self.total_return,
            self.final_return,
            self.final_return_rule
        )
    }
}

fn result(py: Python<'_>, out: &Path, iterations: u64, discriminator: Option<Discriminator>) -> PyResult<TrainResult> {
    let progress = read_progress(py, out.to_owned())?;
    let curve = curve(py, &progress)?;
    let total = mgail::eval::total_return(&curve).ok_or_else(|| value_error("progress.csv has no evaluation"))?;
    let fin = mgail::eval::final_return(&curve, iterations).ok_or_else(|| value_error("progress.csv has no evaluation"))?;
    Ok(TrainResult {
        out: out.to_owned(),
        progress: progress.unbind(),
        total_return: total,
        final_return: fin.value,
        final_return_rule: fin.rule,
        policy: Py::new(py, Policy::new(last_policy(out)?, 0))?,
        discriminator: discriminator.map(|d| Py::new(py, d)).transpose()?,
    })
}

/// Trains a TRPO expert on `env` into `out`, as `mgail expert train`
/// (the paper's config for the environment, overlaid with `config`, then
/// the keyword arguments); calling it again on the same `out` resumes.
/// `env` is an mgail id or the user's Gymnasium environment (see
/// [`RunEnvs::new`]).
#[pyfunction]
#[pyo3(signature = (env, out, *, env_id=None, seed=0, iterations=None, samples_per_iteration=None, workers=None, config=None, callback=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn expert_train(
    py: Python<'_>,
    env: &Bound<'_, PyAny>,
    out: PathBuf,
    env_id: Option<String>,
    seed: u64,
    iterations: Option<u64>,
    samples_per_iteration: Option<usize>,
    workers: Option<usize>,
    config: Option<&Bound<'_, PyAny>>,
    callback: Option<Py<PyAny>>,
    progress: Option<bool>,
) -> PyResult<TrainResult> {
    let envs = RunEnvs::new(py, env, env_id)?;
    let mut c = overlay(py, ExpertConfig::paper(&envs.id), config)?;
    c.env_id = envs.id.clone();
    c.seed = seed;
    if let Some(n) = iterations {
        c.iterations = n;
    }
    if let Some(k) = samples_per_iteration {
        c.samples_per_iteration = k;
    }
    if let Some(w) = workers {
        c.workers = w;
    }
    let mut observer = Observer::new(&out, c.iterations, callback.as_ref(), progress);
    observer.resume_warning = envs.resume_warning(&out);
    observer.drive(py, c.iterations, |o| run_expert(&c, &envs, &out, o)).map_err(|e| envs.error(e))?;
    result(py, &out, c.iterations, None)
}

/// Runs `method` (any of `mgail train --method`: the GAIL family `gail`,
/// `u-gail`, `v-gail`, `m-gail`, `mm-gail`, `pu-gail`, or an offline
/// baseline `bc`, `bc-all`, `dwbc`, `isw-bc`, `demodice`) on `env_id` with
/// the expert dataset and the non-expert datasets into `out`, as `mgail
/// train` (the method's paper config, overlaid with `config`, then the
/// keyword arguments; `lambda_` is `--lambda`); calling it again on the
/// same `out` resumes. `env` is an mgail id or, for the GAIL family, the
/// user's Gymnasium environment (see [`RunEnvs::new`]). A keyword of the
/// other kind of method is a `ValueError` that names it.
#[pyfunction]
#[pyo3(signature = (method, env, expert, non_expert=None, *, out, env_id=None, seed=0, lambda_=None, omega=None, eta=None, iterations=None, samples_per_iteration=None, steps_per_iteration=None, eval_every=None, final_eval_episodes=None, heldout_expert=None, clip_actions=false, workers=None, config=None, callback=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn train(
    py: Python<'_>,
    method: &str,
    env: &Bound<'_, PyAny>,
    expert: PathBuf,
    non_expert: Option<&Bound<'_, PyAny>>,
    out: PathBuf,
    env_id: Option<String>,
    seed: u64,
    lambda_: Option<f64>,
    omega: Option<f64>,
    eta: Option<f64>,
    iterations: Option<u64>,
    samples_per_iteration: Option<usize>,
    steps_per_iteration: Option<u64>,
    eval_every: Option<u64>,
    final_eval_episodes: Option<usize>,
    heldout_expert: Option<PathBuf>,
    clip_actions: bool,
    workers: Option<usize>,
    config: Option<&Bound<'_, PyAny>>,
    callback: Option<Py<PyAny>>,
    progress: Option<bool>,
) -> PyResult<TrainResult> {
    let non_expert = path_sequence("non_expert", non_expert)?;
    let any = AnyMethod::from_name(method)
        .ok_or_else(|| value_error(format!("unknown method `{method}`; the methods: {}", AnyMethod::ALL.map(|m| m.name()).join(", "))))?;
    // The keywords of one kind only, as `mgail train`'s flags.
    let online_only = [
        ("lambda_", lambda_.is_some()),
        ("omega", omega.is_some()),
        ("eta", eta.is_some()),
        ("samples_per_iteration", samples_per_iteration.is_some()),
        ("heldout_expert", heldout_expert.is_some()),
        ("clip_actions", clip_actions),
    ];
    let m = match any {
        AnyMethod::Gail(m) => m,
        AnyMethod::Offline(m) => {
            if let Some((name, _)) = online_only.iter().find(|(_, given)| *given) {
                return Err(value_error(format!("{name} does not apply to the offline method `{method}`")));
            }
            let args = OfflineArgs { env_id, seed, iterations, steps_per_iteration, eval_every, final_eval_episodes, workers };
            return train_offline(py, m, env, &expert, &non_expert, &out, args, config, callback, progress);
        }
    };
    if steps_per_iteration.is_some() {
        return Err(value_error(format!("steps_per_iteration does not apply to `{method}` (offline methods only)")));
    }
    // A setting the method does not read would be recorded and change no
    // number (`Method::reads`), as on the command line.
    for (name, setting, given) in [
        ("lambda_", MethodSetting::Lambda, lambda_.is_some()),
        ("omega", MethodSetting::Omega, omega.is_some()),
        ("eta", MethodSetting::Eta, eta.is_some()),
    ] {
        if let Some(refusal) = m.refuse_unread(setting, name).filter(|_| given) {
            return Err(value_error(refusal));
        }
    }
    let envs = RunEnvs::new(py, env, env_id)?;
    let mut c = overlay(py, GailConfig::paper(&envs.id, m), config)?;
    c.env_id = envs.id.clone();
    c.seed = seed;
    c.method.method = m;
    if let Some(l) = lambda_ {
        c.method.lambda = l;
        c.method.lambdas = None;
    }
    if let Some(o) = omega {
        c.method.omega = o;
    }
    if let Some(e) = eta {
        c.method.eta = e;
    }
    if let Some(n) = iterations {
        c.iterations = n;
    }
    if let Some(k) = samples_per_iteration {
        c.samples_per_iteration = k;
    }
    if let Some(e) = eval_every {
        c.eval_every = e;
    }
    if let Some(e) = final_eval_episodes {
        c.final_eval_episodes = e;
    }
    if heldout_expert.is_some() {
        c.log_heldout = true;
    }
    if clip_actions {
        c.clip_actions = true;
    }
    if let Some(w) = workers {
        c.workers = w;
    }
    // Before the run directory is made (a refused call leaves none).
    c.validate_for(non_expert.len()).map_err(value_error)?;
    let files = RunFiles { heldout_expert: heldout_expert.as_deref(), ..RunFiles::new(&expert, &non_expert) };
    let mut observer = Observer::new(&out, c.iterations, callback.as_ref(), progress);
    observer.resume_warning = envs.resume_warning(&out);
    observer.drive(py, c.iterations, |o| run_imitation(&c, &envs, &files, &out, o)).map_err(|e| envs.error(e))?;
    let disc = saved_discriminator(&out, &c, non_expert.len(), envs.dims()?)?;
    result(py, &out, c.iterations, Some(disc))
}

/// A sequence of paths, one per non-expert set: a single path (a `str`,
/// which PyO3 would refuse as "Can't extract `str` to `Vec`", or an
/// `os.PathLike`) is a TypeError that says what to pass.
fn path_sequence(name: &str, value: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<PathBuf>> {
    let Some(value) = value else { return Ok(Vec::new()) };
    if value.is_instance_of::<pyo3::types::PyString>() || value.hasattr("__fspath__")? {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{name}: a list of paths, one per non-expert set, not a single path (pass [{}])",
            value.repr()?
        )));
    }
    value.extract().map_err(|e| pyo3::exceptions::PyTypeError::new_err(format!("{name}: a list of paths, one per non-expert set ({e})")))
}

/// The keyword arguments an offline run takes.
struct OfflineArgs {
    env_id: Option<String>,
    seed: u64,
    iterations: Option<u64>,
    steps_per_iteration: Option<u64>,
    eval_every: Option<u64>,
    final_eval_episodes: Option<usize>,
    workers: Option<usize>,
}

/// [`train`] for an offline method: its paper config, overlaid with
/// `config`, then the keywords; evaluated on mgail's own environment
/// `env` (an id: the offline trainer makes its evaluation environments
/// from the registry).
#[allow(clippy::too_many_arguments)]
fn train_offline(
    py: Python<'_>,
    method: OfflineMethod,
    env: &Bound<'_, PyAny>,
    expert: &Path,
    non_expert: &[PathBuf],
    out: &Path,
    args: OfflineArgs,
    config: Option<&Bound<'_, PyAny>>,
    callback: Option<Py<PyAny>>,
    progress: Option<bool>,
) -> PyResult<TrainResult> {
    let id: String = env.extract().map_err(|_| {
        value_error(format!(
            "`{}` evaluates on mgail's own environments: pass an environment id, not a Gymnasium environment",
            method.name()
        ))
    })?;
    if args.env_id.is_some() {
        return Err(value_error("env_id is for a Gymnasium environment; with an mgail id leave it out"));
    }
    let mut c = overlay(py, OfflineConfig::paper(&id, method), config)?;
    c.env_id = id;
    c.seed = args.seed;
    c.method = method;
    if let Some(n) = args.iterations {
        c.iterations = n;
    }
    if let Some(s) = args.steps_per_iteration {
        c.steps_per_iteration = s;
    }
    if let Some(e) = args.eval_every {
        c.eval_every = e;
    }
    if let Some(e) = args.final_eval_episodes {
        c.final_eval_episodes = e;
    }
    if let Some(w) = args.workers {
        c.workers = w;
    }
    mgail::config::Validate::validate(&c).map_err(value_error)?;
    let mut observer = Observer::new(out, c.iterations, callback.as_ref(), progress);
    observer.drive(py, c.iterations, |o| run_offline(&c, expert, non_expert, out, o))?;
    result(py, out, c.iterations, None)
}
