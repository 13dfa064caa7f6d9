//! The expert trainer: TRPO + GAE on the environment's own reward, with a
//! run directory that holds everything needed to understand and resume it.
//!
//! Run directory:
//! - `config.toml`: the resolved [`ExpertConfig`];
//! - `meta.json`: mgail's version and code revision, MuJoCo's version;
//! - `progress.csv`: one row per iteration (see [`PROGRESS_HEADER`]);
//! - `checkpoints/policy-NNNNNN.safetensors`: policies at every
//!   `checkpoint_every` iterations, with their evaluation return, listed
//!   in `checkpoints.csv`;
//! - `state.safetensors`: the full trainer state of the last checkpoint
//!   (networks, optimiser, every generator, every environment), from which
//!   a rerun of the same command resumes to the same numbers.

use std::collections::{BTreeMap, VecDeque};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::checkpoint::{CheckpointError, PolicyFile, TensorFile, save_tensors};
use super::learner::{GaeConfig, Learner, LearnerConfig, LearnerState, PolicyConfig, UpdateStats, ValueConfig};
use super::rollout::{Worker, WorkerState};
use super::{EvalStats, TrpoConfig};
use crate::env::{self, EnvError};
use crate::io::write_atomic;

/// Everything that defines an expert-training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ExpertConfig {
    /// Environment id.
    pub env_id: String,
    /// Seed of every generator of the run.
    pub seed: u64,
    /// TRPO iterations.
    pub iterations: u64,
    /// Transitions collected per iteration (K).
    pub samples_per_iteration: usize,
    /// Rollout workers (parallel environments); the results depend on it,
    /// so it is part of the run, not read from the machine.
    pub workers: usize,
    /// Threads the update splits the batch over (the gradient, Fisher-vector
    /// products and line search). Sums over parts round differently for
    /// different counts, so it is part of the run as well.
    pub update_threads: usize,
    /// Evaluate with the mean action every this many iterations (0: never;
    /// the last iteration is always evaluated).
    pub eval_every: u64,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Save a policy checkpoint and the trainer state every this many
    /// iterations (and at the end).
    pub checkpoint_every: u64,
    /// Policy network.
    pub policy: PolicyConfig,
    /// Value function.
    pub value: ValueConfig,
    /// Advantage estimation.
    pub gae: GaeConfig,
    /// Policy step.
    pub trpo: TrpoConfig,
    /// Step the environment on the action clipped to its box, in training
    /// and evaluation (as SB3 does; the paper's TRPO does not); the
    /// learner keeps the raw sampled action and its log-likelihood.
    #[serde(default, skip_serializing_if = "crate::config::is_default")]
    pub clip_actions: bool,
}

impl Default for ExpertConfig {
    fn default() -> Self {
        Self::paper("Hopper-v5")
    }
}

impl ExpertConfig {
    /// The paper's expert settings for `env_id` (Appendix D): K = 2000, and
    /// an entropy bonus β = 1e-4 for Walker2d, which otherwise learns to
    /// stand still.
    pub fn paper(env_id: &str) -> Self {
        let mut trpo = TrpoConfig::default();
        if env_id.starts_with("Walker2d") {
            trpo.entropy_coef = 1e-4;
        }
        Self {
            env_id: env_id.to_owned(),
            seed: 0,
            iterations: 500,
            samples_per_iteration: 2000,
            workers: 2,
            update_threads: 2,
            eval_every: 10,
            eval_episodes: 10,
            checkpoint_every: 25,
            policy: PolicyConfig::default(),
            value: ValueConfig::default(),
            gae: GaeConfig::default(),
            trpo,
            clip_actions: false,
        }
    }

    /// The learner's part of the config.
    pub fn learner(&self) -> LearnerConfig {
        LearnerConfig { policy: self.policy.clone(), value: self.value.clone(), gae: self.gae, trpo: self.trpo }
    }

    /// Checks values a run cannot work with.
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            (self.samples_per_iteration == 0, "samples_per_iteration must be at least 1"),
            (self.workers == 0, "workers must be at least 1"),
            (self.update_threads == 0, "update_threads must be at least 1"),
            (self.samples_per_iteration < self.workers, "samples_per_iteration must be at least workers"),
            (self.checkpoint_every == 0, "checkpoint_every must be at least 1"),
            (self.eval_episodes == 0, "eval_episodes must be at least 1"),
            (!(self.trpo.max_kl > 0.0), "trpo.max_kl must be positive"),
            (!(self.gae.gamma > 0.0 && self.gae.gamma <= 1.0), "gae.gamma must be in (0, 1]"),
            (!(self.gae.lambda >= 0.0 && self.gae.lambda <= 1.0), "gae.lambda must be in [0, 1]"),
            (self.value.minibatch == 0, "value.minibatch must be at least 1"),
        ];
        if let Some((_, msg)) = checks.iter().find(|(bad, _)| *bad) {
            return Err((*msg).to_owned());
        }
        crate::nn::check_hidden("policy.hidden", &self.policy.hidden)?;
        crate::nn::check_hidden("value.hidden", &self.value.hidden)
    }
}

/// Errors of expert training.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum TrainError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Config { path: PathBuf, message: String },
    #[error(transparent)]
    Locked(#[from] crate::io::LockError),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> TrainError + '_ {
    move |source| TrainError::Io { path: path.to_owned(), source }
}

/// Statistics of one iteration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterationStats {
    /// Iterations completed, this one included.
    pub iteration: u64,
    /// Transitions collected so far.
    pub total_samples: u64,
    /// Episodes that ended in this iteration's batch.
    pub episodes: usize,
    /// Mean return (stochastic policy, environment reward) of the last ten
    /// episodes that ended, if any has.
    pub mean_return: Option<f64>,
    /// The update.
    pub update: UpdateStats,
    /// Wall seconds spent collecting, then updating (timing, not part of
    /// the run's deterministic output).
    #[serde(skip)]
    pub seconds: (f64, f64),
}

/// The trainer's state between iterations.
pub struct ExpertTrainer {
    config: ExpertConfig,
    learner: Learner,
    workers: Vec<Worker>,
    iteration: u64,
    total_samples: u64,
    recent_returns: VecDeque<f64>,
}

/// The non-tensor part of a saved trainer state.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedState {
    iteration: u64,
    total_samples: u64,
    learner: LearnerState,
    workers: Vec<WorkerState>,
    recent_returns: Vec<f64>,
}

const RECENT: usize = 10;

impl ExpertTrainer {
    /// A fresh run.
    pub fn new(config: ExpertConfig) -> Result<Self, EnvError> {
        super::parallel::reserve(config.workers.max(config.update_threads));
        let workers = (0..config.workers)
            .map(|i| Worker::new(&config.env_id, config.seed, i).map(|w| w.clipping(config.clip_actions)))
            .collect::<Result<Vec<_>, _>>()?;
        let spec = workers[0].spec().clone();
        let learner = Learner::new(spec.obs_dim, spec.action_dim(), &config.learner(), config.seed);
        Ok(Self { config, learner, workers, iteration: 0, total_samples: 0, recent_returns: VecDeque::new() })
    }

    /// The run's config.
    pub fn config(&self) -> &ExpertConfig {
        &self.config
    }

    /// Iterations completed.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// The current policy and value function (with the value fit of the
    /// last iteration done).
    pub fn learner(&mut self) -> &Learner {
        self.learner.finish_fit();
        &self.learner
    }

    /// The current policy.
    pub fn policy(&self) -> &super::GaussianPolicy {
        &self.learner.policy
    }

    /// One iteration: collect K transitions, then update the policy. With
    /// one worker the previous value fit runs beside the collection on the
    /// other core; with several (which occupy the cores) it runs at the
    /// start of the update.
    pub fn iterate(&mut self) -> Result<IterationStats, EnvError> {
        let t0 = Instant::now();
        let batch = self.learner.collect(&mut self.workers, self.config.samples_per_iteration)?;
        let t1 = Instant::now();
        let update = self.learner.update(&batch, &batch.rewards, &self.config.learner(), self.config.update_threads);
        let seconds = ((t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
        self.iteration += 1;
        self.total_samples += batch.len() as u64;
        for &r in &batch.episode_returns {
            if self.recent_returns.len() == RECENT {
                self.recent_returns.pop_front();
            }
            self.recent_returns.push_back(r);
        }
        let mean_return =
            (!self.recent_returns.is_empty()).then(|| self.recent_returns.iter().sum::<f64>() / self.recent_returns.len() as f64);
        Ok(IterationStats {
            iteration: self.iteration,
            total_samples: self.total_samples,
            episodes: batch.episode_returns.len(),
            mean_return,
            update,
            seconds,
        })
    }

    /// Deterministic evaluation of the current policy: `eval_episodes`
    /// episodes with the mean action, on environments of their own (the
    /// same reset draws at every evaluation of the run).
    pub fn evaluate(&self) -> Result<EvalStats, EnvError> {
        let c = &self.config;
        let seed = rand::Rng::next_u64(&mut crate::rng::derive(c.seed, 6));
        super::evaluate::evaluate_clipping(&self.learner.policy, &c.env_id, c.eval_episodes, false, c.clip_actions, seed, c.workers)
    }

    /// Writes the full state to `path` (completing the pending value fit
    /// first, which changes no number).
    pub fn save(&mut self, path: &Path) -> Result<(), CheckpointError> {
        self.learner.finish_fit();
        let saved = SavedState {
            iteration: self.iteration,
            total_samples: self.total_samples,
            learner: self.learner.state(),
            workers: self.workers.iter().map(Worker::save).collect(),
            recent_returns: self.recent_returns.iter().copied().collect(),
        };
        let mut meta = BTreeMap::new();
        meta.insert("format".to_string(), serde_json::to_string("mgail-expert-state/1").unwrap());
        meta.insert("state".to_string(), serde_json::to_string(&saved).unwrap());
        save_tensors(path, &self.learner.tensors(), meta)
    }

    /// A trainer for `config` continued from the state at `path`.
    pub fn load(config: ExpertConfig, path: &Path) -> Result<Self, TrainError> {
        let mut trainer = Self::new(config)?;
        let file = TensorFile::read(path)?;
        let saved: SavedState = file.meta("state")?;
        trainer.learner.restore(&file, saved.learner)?;
        if saved.workers.len() != trainer.workers.len() {
            return Err(TrainError::Config {
                path: path.into(),
                message: format!("state has {} workers, config {}", saved.workers.len(), trainer.workers.len()),
            });
        }
        for (w, s) in trainer.workers.iter_mut().zip(&saved.workers) {
            w.restore(s)?;
        }
        trainer.iteration = saved.iteration;
        trainer.total_samples = saved.total_samples;
        trainer.recent_returns = saved.recent_returns.into();
        Ok(trainer)
    }
}

/// Columns of `progress.csv`. `samples_per_sec` and `wall_sec` are
/// timings; every other column is a function of the config alone.
pub const PROGRESS_HEADER: &str =
    "iteration,total_samples,episodes,mean_return,eval_return,kl,entropy,value_loss,line_search_trial,samples_per_sec,wall_sec";

/// One iteration as the observer of [`run`] sees it.
#[derive(Debug, Clone)]
pub struct Progress {
    /// The iteration's statistics.
    pub stats: IterationStats,
    /// Mean deterministic evaluation return, when evaluated.
    pub eval_return: Option<f64>,
    /// Transitions per second of collection + update.
    pub samples_per_sec: f64,
    /// Iterations of the run in all.
    pub iterations: u64,
}

/// What a finished run reports.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Iterations completed.
    pub iterations: u64,
    /// Last evaluation's mean return.
    pub final_eval_return: f64,
    /// Whether the run continued from a saved state.
    pub resumed_from: Option<u64>,
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// Trains (or resumes training) an expert in `out`, calling `observer`
/// after every iteration.
///
/// If `out` holds a run with the same config (the iteration count may
/// grow), it resumes from its last saved state; a different config is an
/// error rather than a silent overwrite.
pub fn run(config: &ExpertConfig, out: &Path, observer: &mut dyn FnMut(&Progress)) -> Result<RunSummary, TrainError> {
    config.validate().map_err(|message| TrainError::Config { path: out.join("config.toml"), message })?;
    env::make(&config.env_id)?;
    let ckpt_dir = out.join("checkpoints");
    std::fs::create_dir_all(&ckpt_dir).map_err(io_err(&ckpt_dir))?;
    // Held until the run returns: no second process writes this run.
    let _lock = crate::io::DirLock::try_acquire(out)?;
    let config_path = out.join("config.toml");
    let state_path = out.join("state.safetensors");
    let progress_path = out.join("progress.csv");
    let index_path = out.join("checkpoints.csv");

    // A config.toml already there must be this run's (only `iterations`
    // may change), whether or not a state was saved yet.
    if let Ok(text) = std::fs::read_to_string(&config_path) {
        let existing: ExpertConfig =
            toml::from_str(&text).map_err(|e| TrainError::Config { path: config_path.clone(), message: e.to_string() })?;
        if (ExpertConfig { iterations: config.iterations, ..existing }) != *config {
            return Err(TrainError::Config {
                path: config_path,
                message:
                    "this directory holds a run with a different config; choose another --out (only `iterations` may change on resume)"
                        .into(),
            });
        }
    }
    let mut trainer = if state_path.exists() {
        let t = ExpertTrainer::load(config.clone(), &state_path)?;
        if t.iteration() > config.iterations {
            return Err(TrainError::Config {
                path: state_path,
                message: format!("the saved run is at iteration {}, beyond the {} asked for", t.iteration(), config.iterations),
            });
        }
        // Drop progress and checkpoint-index rows past the saved state.
        for path in [&progress_path, &index_path] {
            truncate_rows(path, t.iteration())?;
        }
        t
    } else {
        // Nothing saved yet: rows from an earlier start are stale.
        for path in [&progress_path, &index_path] {
            let _ = std::fs::remove_file(path);
        }
        ExpertTrainer::new(config.clone())?
    };
    let resumed_from = (trainer.iteration() > 0).then_some(trainer.iteration());
    let text = toml::to_string(config).expect("config serialises");
    write_atomic(&config_path, text.as_bytes()).map_err(io_err(&config_path))?;
    let meta = serde_json::json!({
        "mgail_version": crate::VERSION,
        "code_revision": option_env!("MGAIL_GIT_REVISION").unwrap_or("unknown"),
        "mujoco_version": env::MUJOCO_VERSION,
        "gymnasium_models": "1.4.0",
    });
    let meta_path = out.join("meta.json");
    write_atomic(&meta_path, serde_json::to_string_pretty(&meta).unwrap().as_bytes()).map_err(io_err(&meta_path))?;
    if !progress_path.exists() {
        write_atomic(&progress_path, format!("{PROGRESS_HEADER}\n").as_bytes()).map_err(io_err(&progress_path))?;
    }
    if !index_path.exists() {
        write_atomic(&index_path, b"iteration,path,eval_return\n").map_err(io_err(&index_path))?;
    }

    if trainer.iteration() == 0 {
        // The initial policy is checkpointed too: it is the paper's
        // "random" policy, the zero of the non-expert percentages.
        let e = trainer.evaluate()?.mean();
        save_policy(&trainer, config, out, 0, Some(e), 0)?;
        append(&index_path, &format!("0,checkpoints/policy-000000.safetensors,{e}\n"))?;
    }
    let started = Instant::now();
    let mut last_eval = f64::NAN;
    while trainer.iteration() < config.iterations {
        let t0 = Instant::now();
        let stats = trainer.iterate()?;
        let samples_per_sec = config.samples_per_iteration as f64 / t0.elapsed().as_secs_f64();
        let it = stats.iteration;
        let last = it == config.iterations;
        let checkpoint = it % config.checkpoint_every == 0 || last;
        let eval_return = if last || checkpoint || (config.eval_every > 0 && it % config.eval_every == 0) {
            let e = trainer.evaluate()?.mean();
            last_eval = e;
            Some(e)
        } else {
            None
        };
        let u = &stats.update;
        let row = format!(
            "{it},{},{},{},{},{},{},{},{},{samples_per_sec:.1},{:.3}\n",
            stats.total_samples,
            stats.episodes,
            opt(stats.mean_return),
            opt(eval_return),
            u.trpo.kl,
            u.trpo.entropy,
            u.value_loss,
            u.trpo.accepted_trial.map(|t| t.to_string()).unwrap_or_default(),
            started.elapsed().as_secs_f64(),
        );
        append(&progress_path, &row)?;
        if checkpoint {
            let rel = save_policy(&trainer, config, out, it, eval_return, stats.total_samples)?;
            // The index row first: a crash before the state is saved leaves
            // a row past the saved state, which the resume drops and redoes.
            append(&index_path, &format!("{it},{rel},{}\n", opt(eval_return)))?;
            trainer.save(&state_path)?;
        }
        observer(&Progress { stats, eval_return, samples_per_sec, iterations: config.iterations });
    }
    if last_eval.is_nan() {
        last_eval = trainer.evaluate()?.mean();
    }
    Ok(RunSummary { iterations: trainer.iteration(), final_eval_return: last_eval, resumed_from })
}

/// Writes the current policy as `checkpoints/policy-NNNNNN.safetensors`;
/// returns that relative path.
fn save_policy(
    trainer: &ExpertTrainer,
    config: &ExpertConfig,
    out: &Path,
    it: u64,
    eval_return: Option<f64>,
    total_samples: u64,
) -> Result<String, TrainError> {
    let rel = format!("checkpoints/policy-{it:06}.safetensors");
    let mut info = BTreeMap::new();
    info.insert("eval_return".to_string(), serde_json::json!(eval_return));
    info.insert("eval_episodes".to_string(), serde_json::json!(config.eval_episodes));
    info.insert("seed".to_string(), serde_json::json!(config.seed));
    info.insert("total_samples".to_string(), serde_json::json!(total_samples));
    let file = PolicyFile { env_id: config.env_id.clone(), policy: trainer.policy().clone(), iteration: it, info };
    file.save(&out.join(&rel))?;
    Ok(rel)
}

fn append(path: &Path, line: &str) -> Result<(), TrainError> {
    let mut f = std::fs::OpenOptions::new().append(true).open(path).map_err(io_err(path))?;
    f.write_all(line.as_bytes()).map_err(io_err(path))
}

fn truncate_rows(path: &Path, iteration: u64) -> Result<(), TrainError> {
    crate::io::truncate_csv_rows(path, iteration).map_err(io_err(path))
}
