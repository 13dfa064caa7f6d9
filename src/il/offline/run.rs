//! An offline run from its data files: the trainer driven by
//! [`crate::run::drive`] in its run directory (plus `data.json`, the data
//! files with their SHA-256 and paths, as the GAIL family writes it), then
//! `summary.json` (total
//! and final return over the curve, the dedicated final evaluation when the
//! config asks for one), as the GAIL family's runs write it.

use std::path::{Path, PathBuf};

use super::OfflineConfig;
use super::trainer::{OfflineError, OfflineStats, OfflineTrainer};
use crate::data::npz;
use crate::run::{Identity, PolicyCheckpoints, Progress, RunDir, Schedule, drive};

/// What a finished offline run reports (`summary.json`): the GAIL family's
/// summary, over iterations of `steps_per_iteration` gradient steps (so its
/// total return is not comparable with the online methods').
pub type OfflineSummary = crate::run::RunSummary;

fn sha256(path: &Path) -> Result<String, OfflineError> {
    crate::io::sha256_file(path).map_err(|source| crate::run::RunError::Io { path: path.to_owned(), source }.into())
}

/// Runs `config` on D_E = `expert` and D_N = `non_experts` in `out`,
/// resuming a run of the same config and data found there (only
/// `iterations` may change), to the numbers of an uninterrupted run.
pub fn run(
    config: &OfflineConfig,
    expert: &Path,
    non_experts: &[PathBuf],
    out: &Path,
    observer: &mut dyn FnMut(&Progress<'_, OfflineStats>),
) -> Result<OfflineSummary, OfflineError> {
    // As the GAIL family's runs: the environment first, then each dataset
    // against it, by file name, before the run directory is made.
    let spec = crate::env::make(&config.env_id)?.spec().clone();
    let (expert_data, ne_data) = npz::load_run_data(expert, non_experts, &config.env_id, &spec)?;
    let dir = RunDir::create(out)?;
    let mut trainer = OfflineTrainer::new(config.clone(), &expert_data, &ne_data)?;
    let mut files = serde_json::Map::new();
    let mut paths = serde_json::Map::new();
    files.insert("expert".into(), serde_json::json!({ "sha256": sha256(expert)?, "transitions": expert_data.len() }));
    paths.insert("expert".into(), expert.display().to_string().into());
    for (j, (p, d)) in non_experts.iter().zip(&ne_data).enumerate() {
        files.insert(format!("non_expert_{}", j + 1), serde_json::json!({ "sha256": sha256(p)?, "transitions": d.len() }));
        paths.insert(format!("non_expert_{}", j + 1), p.display().to_string().into());
    }
    files.extend(crate::env::identity_files(&config.env_id)?);
    // As the GAIL family's runs: a grid checks its rebuilt data against it.
    dir.write_json("data.json", &serde_json::json!({ "files": files, "paths": paths }))?;
    let identity = Identity { config: serde_json::to_value(OfflineConfig { iterations: 0, ..config.clone() }).expect("serialises"), files };
    let schedule = Schedule {
        iterations: config.iterations,
        eval_every: config.eval_every,
        save_every: config.checkpoint_every,
        policies: PolicyCheckpoints::AtEvaluations,
        row_zero: true,
    };
    let toml = toml::to_string(config).expect("serialises");
    let driven = drive(&mut trainer, &dir, &identity, &toml, &schedule, observer)?;
    let final_returns = trainer.final_evaluation()?.map(|e| e.returns);
    let summary = OfflineSummary::new(driven.curve, config.iterations, final_returns.as_deref());
    dir.write_json("summary.json", &summary)?;
    Ok(summary)
}
