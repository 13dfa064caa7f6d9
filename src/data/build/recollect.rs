//! Rebuilding a finished build's datasets from the policies it chose
//! (`mgail data recollect`), without training or choosing anything again.

use std::path::Path;

use serde::Deserialize;

use super::{
    BuildError, BuildEvent, BuildSummary, CheckpointReturn, Chosen, DataBuildConfig, collect_sets, completed, selection_seed, write_summary,
};
use crate::data::DataError;
use crate::io::write_atomic;
use crate::rl::checkpoint::PolicyFile;
use crate::rl::evaluate;
use crate::rl::expert::{self, ExpertConfig};

/// The files of a finished build from which [`recollect`] rebuilds its
/// datasets: its config, summary and checkpoint returns, and the policies
/// it chose (the expert, the non-expert checkpoints, the random policy),
/// relative to the build folder.
pub fn recollect_files(summary: &BuildSummary) -> Vec<String> {
    let mut files: Vec<String> = ["config.toml", "summary.json", "checkpoint-returns.csv"].map(String::from).into();
    files.push(summary.expert.path.clone());
    files.push(summary.random.path.clone());
    files.extend(summary.non_experts.iter().map(|n| n.checkpoint.path.clone()));
    files
}

/// Rebuilds into `out` the datasets of the finished build in `from` (its
/// [`recollect_files`], e.g. an exported result), without choosing
/// anything again: the expert's trajectories, the non-expert sets and the
/// demonstrations are collected again from the chosen policies, with the
/// build's seeds, so that they are bit for bit the build's own. Where
/// `from` lacks the chosen expert's policies (a results folder that kept
/// only the summaries) and `train_expert` is set, the chosen expert alone
/// is trained again first, with the build's expert config and its seed
/// (one run instead of the build's five). The expert policy is checked
/// before anything is collected: its selection evaluation must give the
/// return the summary recorded, or the policies are not the build's (or
/// this machine does not reproduce its numbers). The non-experts'
/// mean-action returns are measured again on the same episodes and must
/// match the recorded ones; a build made before they were recorded gets
/// them.
pub fn recollect(
    config: &DataBuildConfig,
    from: &Path,
    out: &Path,
    train_expert: bool,
    observer: &mut dyn FnMut(BuildEvent<'_>),
) -> Result<BuildSummary, BuildError> {
    crate::config::Validate::validate(config).map_err(|e| BuildError::Config(e.to_string()))?;
    let read = |name: &str| {
        let path = from.join(name);
        std::fs::read_to_string(&path).map_err(|source| DataError::Io { path, source })
    };
    let config_text = toml::to_string(config).expect("config serialises");
    if read("config.toml")? != config_text {
        return Err(BuildError::Config(format!("{}: the build there has another config", from.join("config.toml").display())));
    }
    let summary: BuildSummary = serde_json::from_str(&read("summary.json")?)
        .map_err(|e| BuildError::Config(format!("{}: {e}", from.join("summary.json").display())))?;
    #[derive(Deserialize)]
    struct Row {
        iteration: u64,
        path: String,
        stochastic_return_mean: f64,
        stochastic_return_std: f64,
    }
    let measured: Vec<CheckpointReturn> = crate::run::read_rows::<Row>(&from.join("checkpoint-returns.csv"))?
        .into_iter()
        .map(|r| CheckpointReturn { iteration: r.iteration, path: r.path, mean: r.stochastic_return_mean, std: r.stochastic_return_std })
        .collect();
    std::fs::create_dir_all(out).map_err(|source| DataError::Io { path: out.to_owned(), source })?;
    let _lock = crate::io::DirLock::try_acquire(out)?;
    if let Some(s) = completed(config, out) {
        return Ok(s);
    }
    let seed = summary.expert_seed;
    let files = recollect_files(&summary);
    for rel in &files {
        crate::io::check_relative(rel).map_err(|e| BuildError::Config(e.to_string()))?;
    }
    let missing: Vec<&String> = files.iter().filter(|rel| !from.join(rel).exists()).collect();
    if let Some(first) = missing.first() {
        let run_dir = format!("experts/seed-{seed}/");
        let policies_only = missing.iter().all(|rel| rel.starts_with(&run_dir));
        if !(train_expert && policies_only) {
            let hint = if policies_only { " (`--train-expert` trains the chosen expert again to make its policies)" } else { "" };
            return Err(BuildError::Config(format!("{}: {first} is missing{hint}", from.display())));
        }
        let c = ExpertConfig { env_id: config.env_id.clone(), seed, ..config.expert.clone() };
        observer(BuildEvent::Stage { name: format!("expert seed {seed}"), steps: c.iterations });
        expert::run(&c, &out.join(&run_dir), &mut |p| observer(BuildEvent::Expert { seed, progress: p }))?;
    }
    for rel in files {
        let (src, dst) = (from.join(&rel), out.join(&rel));
        // A policy missing in `from` was trained into `out` above.
        if src != dst && src.exists() {
            if let Some(parent) = dst.parent() {
                std::fs::create_dir_all(parent).map_err(|source| DataError::Io { path: parent.to_owned(), source })?;
            }
            let bytes = std::fs::read(&src).map_err(|source| DataError::Io { path: src.clone(), source })?;
            write_atomic(&dst, &bytes).map_err(|source| DataError::Io { path: dst.clone(), source })?;
        }
    }
    for extra in ["figure3.svg", "figure3.png"] {
        if let Ok(bytes) = std::fs::read(from.join(extra)) {
            write_atomic(&out.join(extra), &bytes).map_err(|source| DataError::Io { path: out.join(extra), source })?;
        }
    }
    // The expert's selection evaluation, as the build ran it.
    let last = PolicyFile::load(&out.join(&summary.expert.path))?;
    let r = evaluate(&last.policy, &config.env_id, config.selection_episodes, false, selection_seed(seed), config.expert.workers.max(1))?;
    if r.mean() != summary.expert_deterministic_return {
        return Err(BuildError::Config(format!(
            "{}: its selection return is {} here, the build recorded {}; these are not the build's policies, or this machine does not reproduce its numbers",
            out.join(&summary.expert.path).display(),
            r.mean(),
            summary.expert_deterministic_return
        )));
    }
    let chosen = Chosen {
        candidates: summary.candidates.clone(),
        expert_seed: seed,
        expert_deterministic_return: summary.expert_deterministic_return,
        measured,
        random: summary.random.clone(),
        expert: summary.expert.clone(),
    };
    let collected = collect_sets(config, out, chosen, observer)?;
    // A build made before the non-experts' mean-action returns were
    // recorded lacks them: the recollection measures them, and they are not
    // compared.
    let mut compared = collected.summary.clone();
    for (c, r) in compared.non_experts.iter_mut().zip(&summary.non_experts) {
        if r.deterministic_return.is_none() {
            c.deterministic_return = None;
        }
    }
    if compared != summary {
        return Err(BuildError::Config(format!("{}: the recollected build's summary differs from the one recorded", from.display())));
    }
    write_summary(out, &collected.summary, config.selection_episodes)?;
    Ok(collected.summary)
}
