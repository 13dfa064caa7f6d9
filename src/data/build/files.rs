//! One dataset file at a time: collected from a policy checkpoint, or cut
//! from an expert's trajectories (`mgail data collect`, `mgail data
//! subsample`, and the build's own steps).

use std::path::Path;

use super::BuildError;
use crate::data::collect::{Budget, collect_in};
use crate::data::subsample::{SubsampleConfig, choose_pieces, extract};
use crate::data::{DataError, Dataset, DatasetMeta, PolicySource, ReturnStats, npz};
use crate::env::EnvFactory;
use crate::rl::checkpoint::PolicyFile;

pub(super) fn sha256_hex(path: &Path) -> Result<String, DataError> {
    crate::io::sha256_file(path).map_err(|source| DataError::Io { path: path.to_owned(), source })
}

pub(super) fn meta(
    env_id: &str,
    role: &str,
    source: Option<PolicySource>,
    returns: Option<ReturnStats>,
    seed: u64,
    sampling: serde_json::Value,
) -> DatasetMeta {
    DatasetMeta { source, policy_returns: returns, ..DatasetMeta::new(env_id, role, seed, sampling) }
}

/// How a dataset's metadata names a file it came from: relative to the
/// dataset's own folder when the file lies below it (a data build's
/// checkpoints and trajectories), so that a build's files are the same
/// bytes wherever it runs; otherwise as given.
pub(super) fn recorded_path(file: &Path, dataset: &Path) -> String {
    let folder = dataset.parent().unwrap_or(Path::new(""));
    match file.strip_prefix(folder) {
        Ok(rel) if !folder.as_os_str().is_empty() => rel.display().to_string(),
        _ => file.display().to_string(),
    }
}

/// Collects a dataset from the policy in `checkpoint` and writes it.
pub fn collect_file(
    checkpoint: &Path,
    budget: Budget,
    seed: u64,
    role: &str,
    returns: Option<ReturnStats>,
    out: &Path,
) -> Result<Dataset, BuildError> {
    collect_file_in(checkpoint, None, budget, seed, role, returns, serde_json::Map::new(), out)
}

/// [`collect_file`] in environment `env` instead of the policy's own, if
/// given: one with the policy's observation and action sizes (e.g. a policy
/// trained on a reward variant, rolled out in the task whose non-expert it
/// is; the rewards recorded are `env`'s). `extra_sampling` is added to the
/// metadata's `sampling` record.
///
/// # Errors
/// [`BuildError::Config`] naming the checkpoint and both environments if the
/// sizes differ.
#[allow(clippy::too_many_arguments)]
pub fn collect_file_in(
    checkpoint: &Path,
    env: Option<&str>,
    budget: Budget,
    seed: u64,
    role: &str,
    returns: Option<ReturnStats>,
    extra_sampling: serde_json::Map<String, serde_json::Value>,
    out: &Path,
) -> Result<Dataset, BuildError> {
    let env = env.map(str::to_owned);
    collect_file_with(checkpoint, env.as_ref().map(|e| e as &dyn EnvFactory), budget, seed, role, returns, extra_sampling, out)
}

/// [`collect_file_in`] on an environment `envs` makes, if given (e.g. a
/// user's own environment); the dataset is of `envs.id()`.
#[allow(clippy::too_many_arguments)]
pub fn collect_file_with(
    checkpoint: &Path,
    envs: Option<&dyn EnvFactory>,
    budget: Budget,
    seed: u64,
    role: &str,
    returns: Option<ReturnStats>,
    extra_sampling: serde_json::Map<String, serde_json::Value>,
    out: &Path,
) -> Result<Dataset, BuildError> {
    let mut file = PolicyFile::load(checkpoint)?;
    let trained_in = file.env_id.clone();
    let own = file.env_id.clone();
    let envs = envs.unwrap_or(&own);
    let mut env = envs.make()?;
    if envs.id() != file.env_id {
        let (env, spec) = (envs.id(), env.spec());
        if (spec.obs_dim, spec.action_dim()) != (file.policy.obs_dim(), file.policy.act_dim()) {
            return Err(BuildError::Config(format!(
                "{}: the policy (of {}) observes {} values and acts on {}; {env} observes {} and acts on {}",
                checkpoint.display(),
                file.env_id,
                file.policy.obs_dim(),
                file.policy.act_dim(),
                spec.obs_dim,
                spec.action_dim()
            )));
        }
        file.env_id = env.to_owned();
    }
    let arrays = collect_in(&file.policy, env.as_mut(), budget, true, seed)?;
    let source = PolicySource { checkpoint: recorded_path(checkpoint, out), sha256: sha256_hex(checkpoint)?, iteration: file.iteration };
    let mut sampling = serde_json::json!({ "kind": "rollout", "budget": budget, "stochastic": true });
    if trained_in != file.env_id {
        sampling["policy_env_id"] = trained_in.into();
    }
    sampling.as_object_mut().expect("an object").extend(extra_sampling);
    let dataset = Dataset::new(meta(&file.env_id, role, Some(source), returns, seed, sampling), arrays)?;
    npz::save(&dataset, out)?;
    Ok(dataset)
}

/// Cuts `n` demonstrations from `source` (read from `source_path`) and writes them.
pub fn subsample_file(
    source: &Dataset,
    source_path: &Path,
    n: usize,
    config: &SubsampleConfig,
    seed: u64,
    out: &Path,
) -> Result<Dataset, BuildError> {
    let pieces = choose_pieces(source, n, config, seed).map_err(|e| e.in_file(source_path))?;
    let sampling = serde_json::json!({
        "kind": if n < config.whole_trajectories_from { "subtrajectories" } else { "trajectories" },
        "n": n,
        "config": config,
        "parent": recorded_path(source_path, out),
        "parent_sha256": sha256_hex(source_path)?,
        "pieces": pieces,
    });
    let m = &source.meta;
    let meta = meta(&m.env_id, "expert-demonstrations", m.source.clone(), m.policy_returns.clone(), seed, sampling);
    let dataset = Dataset::new(meta, extract(source, &pieces))?;
    npz::save(&dataset, out)?;
    Ok(dataset)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::gaussian::GaussianPolicy;

    /// A policy of the backward-walking variant rolled out in Walker2d-v5
    /// gives the dataset the same policy gives as a Walker2d-v5 checkpoint;
    /// an environment of other sizes is refused with the sizes named.
    #[test]
    fn collect_in_another_environment_of_the_same_sizes() {
        let dir = std::env::temp_dir().join(format!("mgail-collect-in-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let policy = GaussianPolicy::new(17, &[8], 6, -0.5, &mut crate::rng::from_seed(1));
        let save = |env: &str, name: &str| {
            let path = dir.join(name);
            PolicyFile { env_id: env.into(), policy: policy.clone(), iteration: 3, info: Default::default() }.save(&path).unwrap();
            path
        };
        let (back, plain) = (save(crate::env::WALKER_BACKWARD, "back.safetensors"), save("Walker2d-v5", "plain.safetensors"));
        let budget = Budget::Transitions(300);
        let got =
            collect_file_in(&back, Some("Walker2d-v5"), budget, 5, "non-expert", None, Default::default(), &dir.join("a.npz")).unwrap();
        let want = collect_file(&plain, budget, 5, "non-expert", None, &dir.join("b.npz")).unwrap();
        assert_eq!(got.meta.env_id, "Walker2d-v5");
        assert_eq!(got.meta.sampling["policy_env_id"], crate::env::WALKER_BACKWARD, "where the policy was trained");
        assert!(want.meta.sampling.get("policy_env_id").is_none());
        assert_eq!((&got.observations, &got.actions, &got.rewards), (&want.observations, &want.actions, &want.rewards));
        let own = collect_file(&back, budget, 5, "non-expert", None, &dir.join("c.npz")).unwrap();
        assert_eq!(own.actions, want.actions);
        assert_ne!(own.rewards, want.rewards, "the variant's own rewards differ");
        let e = collect_file_in(&back, Some("Hopper-v5"), budget, 5, "non-expert", None, Default::default(), &dir.join("d.npz"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("back.safetensors") && e.contains("observes 17 values and acts on 6; Hopper-v5 observes 11 and acts on 3"),
            "{e}"
        );
        assert!(!dir.join("d.npz").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
