//! An imitation run on disk: `config.toml` (the resolved [`GailConfig`]),
//! `data.json` (the data files with their SHA-256), `progress.csv` (one row
//! per iteration), `checkpoints/policy-NNNNNN.safetensors` at every
//! evaluation, `summary.json` (total and final return, and the dedicated
//! final evaluation when the config asks for one).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::trainer::{GailConfig, GailError, GailStats, GailTrainer};
use crate::data::{DataError, npz};
use crate::eval::{FinalReturn, final_return, total_return};
use crate::io::write_atomic;
use crate::rl::checkpoint::{CheckpointError, PolicyFile};

/// Errors of a run.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum RunError {
    #[error(transparent)]
    Gail(#[from] GailError),
    #[error(transparent)]
    Data(#[from] DataError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Exists { path: PathBuf, message: String },
    #[error("{0}")]
    Config(String),
    #[error(transparent)]
    Locked(#[from] crate::io::LockError),
}

/// The data files of a run.
#[derive(Debug, Clone, Copy)]
pub struct RunFiles<'a> {
    /// Expert demonstrations D_E.
    pub expert: &'a Path,
    /// Non-expert sets D_N, one class each.
    pub non_experts: &'a [PathBuf],
    /// The expert trajectories D_E was cut from, for the held-out scores
    /// (read only when [`GailConfig::log_heldout`] is set, and then needed).
    pub heldout_expert: Option<&'a Path>,
}

impl<'a> RunFiles<'a> {
    /// D_E and the sets D_N, without held-out data.
    pub fn new(expert: &'a Path, non_experts: &'a [PathBuf]) -> Self {
        Self { expert, non_experts, heldout_expert: None }
    }
}

/// The dedicated evaluation of a run's last policy
/// ([`GailConfig::final_eval_episodes`]).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct FinalEvaluation {
    /// Mean return.
    pub mean: f64,
    /// Standard error of the mean (sample standard deviation / √episodes).
    pub se: f64,
    /// Episodes.
    pub episodes: usize,
}

/// What a finished run reports.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// `(iteration, mean evaluation return)`.
    pub curve: Vec<(u64, f64)>,
    /// Area under the learning curve per iteration.
    pub total_return: f64,
    /// Mean of the last evaluations.
    pub final_return: FinalReturn,
    /// The dedicated final evaluation, if the config asks for one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_evaluation: Option<FinalEvaluation>,
}

/// One iteration as the observer sees it.
pub struct Progress<'a> {
    /// The iteration's statistics.
    pub stats: &'a GailStats,
    /// Evaluation return, when evaluated.
    pub eval_return: Option<f64>,
    /// Iterations in all.
    pub iterations: u64,
}

fn sha256(path: &Path) -> Result<String, RunError> {
    let bytes = std::fs::read(path).map_err(|source| RunError::Io { path: path.to_owned(), source })?;
    Ok(Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect())
}

/// The progress.csv header for `sets` non-expert sets and a discriminator
/// with `g_outputs` non-expert logits: posterior columns `p_{source}_{class}`
/// for every source (expert, ne1…, agent) and class (E, N1…, A), so that
/// every method given the same data writes the same columns; with
/// `heldout`, the held-out scores `heldout_acc,heldout_logloss`; the
/// timings last.
pub fn progress_header(g_outputs: usize, sets: usize, heldout: bool) -> String {
    let mut h = String::from("iteration,total_samples,eval_return,mean_reward,disc_loss,kl,entropy,value_loss");
    let mut sources = vec!["expert".to_string()];
    sources.extend((1..=sets).map(|j| format!("ne{j}")));
    sources.push("agent".into());
    let mut classes = vec!["E".to_string()];
    classes.extend((1..=g_outputs).map(|j| format!("N{j}")));
    classes.push("A".into());
    for s in &sources {
        for c in &classes {
            h.push_str(&format!(",p_{s}_{c}"));
        }
    }
    if heldout {
        h.push_str(",heldout_acc,heldout_logloss");
    }
    h.push_str(",samples_per_sec,wall_sec");
    h
}

/// The held-out expert rows for the run: those of the trajectories file's
/// episodes that D_E's pieces do not come from.
fn heldout_rows(expert: &crate::data::Dataset, path: &Path) -> Result<(Vec<f64>, Vec<f64>), RunError> {
    let trajectories = npz::load(path)?;
    crate::data::subsample::held_out_for(expert, &trajectories, &sha256(path)?).map_err(|e| RunError::Data(e.in_file(path)))
}

/// Runs `config` on the expert file and non-expert files into `out`. If
/// `out` holds a run of the same config and data (only `iterations` may
/// grow), it resumes from the last saved state, to the numbers of an
/// uninterrupted run; a different config or data is an error. (A run
/// extended past its old end keeps the evaluation of that end, which an
/// uninterrupted run evaluates only if it falls on `eval_every`; the
/// training numbers are the same either way.)
pub fn run(config: &GailConfig, data: &RunFiles<'_>, out: &Path, observer: &mut dyn FnMut(Progress<'_>)) -> Result<RunSummary, RunError> {
    let (expert, non_experts) = (data.expert, data.non_experts);
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| RunError::Io { path, source }
    };
    let progress_path = out.join("progress.csv");
    let config_path = out.join("config.toml");
    let data_path = out.join("data.json");
    let state_path = out.join("state.safetensors");
    let ckpt = out.join("checkpoints");
    std::fs::create_dir_all(&ckpt).map_err(io(&ckpt))?;
    // Held until the run returns: no second process writes this run.
    let _lock = crate::io::DirLock::try_acquire(out)?;
    let expert_data = npz::load(expert)?;
    let ne_data = non_experts.iter().map(|p| npz::load(p)).collect::<Result<Vec<_>, _>>()?;
    let mut trainer = GailTrainer::new(config.clone(), &expert_data, &ne_data)?;

    let mut files = BTreeMap::new();
    files.insert("expert".to_string(), serde_json::json!({ "sha256": sha256(expert)?, "transitions": expert_data.len() }));
    for (j, (p, d)) in non_experts.iter().zip(&ne_data).enumerate() {
        files.insert(format!("non_expert_{}", j + 1), serde_json::json!({ "sha256": sha256(p)?, "transitions": d.len() }));
    }
    let heldout_path = if config.log_heldout {
        let path = data.heldout_expert.ok_or_else(|| {
            RunError::Config("log_heldout needs the expert trajectories the demonstrations were cut from (--heldout-expert)".into())
        })?;
        let (obs, actions) = heldout_rows(&expert_data, path)?;
        files.insert(
            "heldout_expert".into(),
            serde_json::json!({ "sha256": sha256(path)?, "transitions": actions.len() / expert_data.act_dim() }),
        );
        // With every trajectory used by D_E there is nothing held out: the
        // columns stay empty.
        if !actions.is_empty() {
            trainer = trainer.with_heldout_expert(&obs, &actions);
        }
        Some(path)
    } else {
        None
    };
    // What must not change across a resume: the config (but the iteration
    // count) and the data's content.
    let identity = serde_json::json!({ "config": GailConfig { iterations: 0, ..config.clone() }, "files": files });
    if state_path.exists() {
        let previous: serde_json::Value =
            std::fs::read_to_string(&data_path).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default();
        if previous.get("identity") != Some(&identity) {
            return Err(RunError::Exists {
                path: out.to_owned(),
                message: "holds a run with another config or other data; choose another --out (only `iterations` may change on resume)"
                    .into(),
            });
        }
        trainer.restore(&state_path)?;
        if trainer.iteration() > config.iterations {
            return Err(RunError::Exists {
                path: out.to_owned(),
                message: format!("the saved run is at iteration {}, beyond {}", trainer.iteration(), config.iterations),
            });
        }
        crate::io::truncate_csv_rows(&progress_path, trainer.iteration()).map_err(io(&progress_path))?;
        // The log must reach the saved state, or the curve would have a gap.
        let logged = std::fs::read_to_string(&progress_path).ok().and_then(|t| crate::io::last_iteration(&t));
        if logged != Some(trainer.iteration()) {
            return Err(RunError::Exists {
                path: progress_path.clone(),
                message: format!("the log ends at iteration {logged:?} but the saved state is at {}; cannot resume", trainer.iteration()),
            });
        }
    } else {
        let _ = std::fs::remove_file(&progress_path);
    }
    write_atomic(&config_path, toml::to_string(config).expect("serialises").as_bytes()).map_err(io(&config_path))?;
    let mut paths = BTreeMap::new();
    paths.insert("expert".to_string(), expert.display().to_string());
    for (j, p) in non_experts.iter().enumerate() {
        paths.insert(format!("non_expert_{}", j + 1), p.display().to_string());
    }
    if let Some(p) = heldout_path {
        paths.insert("heldout_expert".to_string(), p.display().to_string());
    }
    let data_json = serde_json::json!({
        "identity": identity,
        "paths": paths,
        "mgail_version": crate::VERSION,
        "code_revision": option_env!("MGAIL_GIT_REVISION").unwrap_or("unknown"),
    });
    write_atomic(&data_path, serde_json::to_string_pretty(&data_json).expect("serialises").as_bytes()).map_err(io(&data_path))?;
    let header = progress_header(ne_data.len().max(1), ne_data.len(), config.log_heldout);
    if !progress_path.exists() {
        // Row 0 is the evaluation before training.
        let e0 = trainer.evaluate()?.mean();
        let blanks = ",".repeat(header.matches(',').count() - 2);
        write_atomic(&progress_path, format!("{header}\n0,0,{e0}{blanks}\n").as_bytes()).map_err(io(&progress_path))?;
    }
    let mut csv = std::fs::OpenOptions::new().append(true).open(&progress_path).map_err(io(&progress_path))?;

    let started = Instant::now();
    while trainer.iteration() < config.iterations {
        let t0 = Instant::now();
        let stats = trainer.iterate()?;
        let it = stats.iteration;
        let rate = config.samples_per_iteration as f64 / t0.elapsed().as_secs_f64();
        let last = it == config.iterations;
        let evaluate = last || (config.eval_every > 0 && it % config.eval_every == 0);
        let eval_return = if evaluate { Some(trainer.evaluate()?.mean()) } else { None };
        if let Some(e) = eval_return {
            let file = PolicyFile {
                env_id: config.env_id.clone(),
                policy: trainer.policy().clone(),
                iteration: it,
                info: BTreeMap::from([("eval_return".to_string(), serde_json::json!(e))]),
            };
            file.save(&ckpt.join(format!("policy-{it:06}.safetensors")))?;
        }
        let u = &stats.update;
        let mut row = format!(
            "{it},{},{},{},{},{},{},{}",
            stats.total_samples,
            eval_return.map(|e| e.to_string()).unwrap_or_default(),
            stats.mean_reward,
            stats.disc_loss,
            u.trpo.kl,
            u.trpo.entropy,
            u.value_loss
        );
        for p in stats.posteriors.iter().flatten() {
            row.push_str(&format!(",{p}"));
        }
        if config.log_heldout {
            match if evaluate { trainer.heldout_score() } else { None } {
                Some(h) => row.push_str(&format!(",{},{}", h.accuracy, h.log_loss)),
                None => row.push_str(",,"),
            }
        }
        row.push_str(&format!(",{rate:.1},{:.3}\n", started.elapsed().as_secs_f64()));
        csv.write_all(row.as_bytes()).map_err(io(&progress_path))?;
        if last || (config.checkpoint_every > 0 && it % config.checkpoint_every == 0) {
            csv.flush().map_err(io(&progress_path))?;
            trainer.save(&state_path)?;
        }
        observer(Progress { stats: &stats, eval_return, iterations: config.iterations });
    }
    let curve = read_curve(&progress_path).map_err(io(&progress_path))?;
    let final_evaluation = trainer.final_evaluation()?.map(|e| {
        let (mean, se) = crate::eval::mean_se(&e.returns);
        FinalEvaluation { mean, se, episodes: e.returns.len() }
    });
    let summary = RunSummary {
        total_return: total_return(&curve).expect("row 0 is there"),
        final_return: final_return(&curve, config.iterations).expect("row 0 is there"),
        curve,
        final_evaluation,
    };
    let summary_path = out.join("summary.json");
    write_atomic(&summary_path, serde_json::to_string_pretty(&summary).expect("serialises").as_bytes()).map_err(io(&summary_path))?;
    Ok(summary)
}

/// `(iteration, eval_return)` of the evaluated rows of a progress.csv.
pub fn read_curve(path: &Path) -> std::io::Result<Vec<(u64, f64)>> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "eval_return")
        .ok_or_else(|| std::io::Error::other(format!("{}: no eval_return column", path.display())))?;
    let mut curve = Vec::new();
    for (n, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let bad = |what: &str| std::io::Error::other(format!("{}: line {}: bad {what}", path.display(), n + 2));
        let it: u64 = f.first().and_then(|x| x.parse().ok()).ok_or_else(|| bad("iteration"))?;
        if let Some(v) = f.get(col).filter(|v| !v.is_empty()) {
            curve.push((it, v.parse::<f64>().map_err(|_| bad("eval_return"))?));
        }
    }
    Ok(curve)
}
