//! The transition dataset: validated on construction, so that every
//! dataset in memory is consistent.

use serde::{Deserialize, Serialize};

use super::DataError;

/// What a dataset is and where it came from (stored in the file as JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetMeta {
    /// Format tag, [`FORMAT`].
    pub format: String,
    /// Environment id, e.g. `Hopper-v5`.
    pub env_id: String,
    /// Version of the environment definitions (Gymnasium's, which ours match).
    pub env_version: String,
    /// MuJoCo version of the physics.
    pub mujoco_version: String,
    /// mgail's version that wrote it.
    pub mgail_version: String,
    /// Role: `expert`, `non-expert`, `imported`, ...
    pub role: String,
    /// The policy that produced the transitions, if known.
    pub source: Option<PolicySource>,
    /// Returns of the source policy as measured when the data was made.
    pub policy_returns: Option<ReturnStats>,
    /// Seed of the collection or sampling.
    pub seed: u64,
    /// How the transitions were produced (free-form JSON: collection
    /// settings, sub-trajectory positions, the parent dataset...).
    pub sampling: serde_json::Value,
    /// SHA-256 of the model file when `env_id` names one with `xml_file`
    /// ([`crate::env::xml_file_sha256`]); absent otherwise, and in files
    /// written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_sha256: Option<String>,
}

impl DatasetMeta {
    /// Metadata for data made by this build of mgail for `env_id`: current
    /// format, environment and MuJoCo versions, no source policy yet.
    pub fn new(env_id: &str, role: &str, seed: u64, sampling: serde_json::Value) -> Self {
        let env_version = if env_id.starts_with("Pendulum") { "gymnasium-1.4.0 classic_control" } else { "gymnasium-1.4.0 mujoco v5" };
        Self {
            format: FORMAT.into(),
            env_id: env_id.into(),
            env_version: env_version.into(),
            mujoco_version: crate::env::MUJOCO_VERSION.into(),
            mgail_version: crate::VERSION.into(),
            role: role.into(),
            source: None,
            policy_returns: None,
            seed,
            sampling,
            // The environment was made from this file moments ago (the data
            // are being made in it), so the file reads; an id that does not
            // parse has no model to record.
            model_sha256: crate::env::xml_file_sha256(env_id).ok().flatten(),
        }
    }
}

/// Widest observation or action a dataset may have.
pub const MAX_WIDTH: usize = 1 << 16;

/// The current format tag of dataset files.
pub const FORMAT: &str = "mgail-dataset/1";

/// A policy checkpoint, identified by content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicySource {
    /// Path of the checkpoint when the data was made.
    pub checkpoint: String,
    /// SHA-256 of the checkpoint file, hex.
    pub sha256: String,
    /// Training iteration of the checkpoint.
    pub iteration: u64,
}

/// Mean and spread of a set of episode returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReturnStats {
    /// Mean return.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
    /// Episodes measured.
    pub episodes: usize,
    /// Whether actions were sampled (exploration noise) or the mean.
    pub stochastic: bool,
}

/// Transitions `(s, a, r, s', terminated, truncated, episode)`; row t of
/// each array is transition t. Episodes are contiguous runs of equal
/// `episode_id` (non-decreasing), consecutive within an episode (s'_t =
/// s_{t+1}); `terminated` or `truncated` may only be set on an episode's
/// last row. An episode may also end with neither (cut by the budget or
/// by sub-sampling).
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Provenance.
    pub meta: DatasetMeta,
    obs_dim: usize,
    act_dim: usize,
    /// Observations, `len × obs_dim`.
    pub observations: Vec<f64>,
    /// Actions, `len × act_dim`.
    pub actions: Vec<f64>,
    /// Environment rewards.
    pub rewards: Vec<f64>,
    /// Next observations, `len × obs_dim`.
    pub next_observations: Vec<f64>,
    /// Episode ended by termination after this transition.
    pub terminated: Vec<bool>,
    /// Episode ended by the time limit after this transition.
    pub truncated: Vec<bool>,
    /// Episode of each transition.
    pub episode_id: Vec<i64>,
}

/// The arrays of a dataset, before validation.
#[derive(Debug, Clone, Default, PartialEq)]
#[allow(missing_docs)]
pub struct Arrays {
    pub obs_dim: usize,
    pub act_dim: usize,
    pub observations: Vec<f64>,
    pub actions: Vec<f64>,
    pub rewards: Vec<f64>,
    pub next_observations: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    pub episode_id: Vec<i64>,
}

impl Dataset {
    /// Validates and wraps the arrays. Errors name the field (the file is
    /// added by the loader). Longer than 80 lines: one check per field and
    /// invariant, in the order of the fields, which splitting would scatter.
    pub fn new(meta: DatasetMeta, a: Arrays) -> Result<Self, DataError> {
        let n = a.rewards.len();
        let bad = |field: &str, message: String| DataError::Invalid { field: field.to_owned(), message };
        if meta.format != FORMAT {
            return Err(bad("metadata.format", format!("`{}`, expected `{FORMAT}`", meta.format)));
        }
        if n == 0 {
            return Err(bad("rewards", "the dataset is empty".into()));
        }
        if a.obs_dim == 0 || a.act_dim == 0 || a.obs_dim > MAX_WIDTH || a.act_dim > MAX_WIDTH {
            return Err(bad(
                "observations",
                format!("widths {} (observation) and {} (action) must lie in 1..={MAX_WIDTH}", a.obs_dim, a.act_dim),
            ));
        }
        if let (Some(recorded), Ok(Some(now))) = (&meta.model_sha256, crate::env::xml_file_sha256(&meta.env_id))
            && *recorded != now
        {
            return Err(bad(
                "metadata.model_sha256",
                format!("the data were made with a model file of SHA-256 {recorded}; the `xml_file` of {} now has {now}", meta.env_id),
            ));
        }
        if let Ok(env) = crate::env::make(&meta.env_id) {
            let spec = env.spec();
            // The array whose width is wrong is named (the observations' when
            // both are).
            let field = if a.obs_dim != spec.obs_dim { "observations" } else { "actions" };
            if (a.obs_dim, a.act_dim) != (spec.obs_dim, spec.action_dim()) {
                return Err(bad(
                    field,
                    format!(
                        "widths {} (observation) × {} (action) do not match {} ({} × {})",
                        a.obs_dim,
                        a.act_dim,
                        spec.id,
                        spec.obs_dim,
                        spec.action_dim()
                    ),
                ));
            }
        }
        for (field, len, expect) in [
            ("observations", a.observations.len(), n * a.obs_dim),
            ("next_observations", a.next_observations.len(), n * a.obs_dim),
            ("actions", a.actions.len(), n * a.act_dim),
            ("terminated", a.terminated.len(), n),
            ("truncated", a.truncated.len(), n),
            ("episode_id", a.episode_id.len(), n),
        ] {
            if len != expect {
                return Err(bad(field, format!("{len} values, expected {expect} ({n} transitions)")));
            }
        }
        for (field, values, width) in [
            ("observations", &a.observations, a.obs_dim),
            ("next_observations", &a.next_observations, a.obs_dim),
            ("actions", &a.actions, a.act_dim),
            ("rewards", &a.rewards, 1),
        ] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                let at = if width == 1 { format!("row {i}") } else { format!("row {}, column {}", i / width, i % width) };
                return Err(bad(field, format!("{at} is not finite ({})", values[i])));
            }
        }
        let d = a.obs_dim;
        for t in 0..n {
            let last_of_episode = t + 1 == n || a.episode_id[t + 1] != a.episode_id[t];
            if t + 1 < n && a.episode_id[t + 1] < a.episode_id[t] {
                return Err(bad("episode_id", format!("decreases at transition {}", t + 1)));
            }
            if (a.terminated[t] || a.truncated[t]) && !last_of_episode {
                return Err(bad("terminated", format!("transition {t} ends its episode but episode {} goes on", a.episode_id[t])));
            }
            if !last_of_episode && a.next_observations[t * d..(t + 1) * d] != a.observations[(t + 1) * d..(t + 2) * d] {
                return Err(bad(
                    "next_observations",
                    format!("transition {t}: s' is not the next transition's s within episode {}", a.episode_id[t]),
                ));
            }
        }
        Ok(Self {
            meta,
            obs_dim: a.obs_dim,
            act_dim: a.act_dim,
            observations: a.observations,
            actions: a.actions,
            rewards: a.rewards,
            next_observations: a.next_observations,
            terminated: a.terminated,
            truncated: a.truncated,
            episode_id: a.episode_id,
        })
    }

    /// The same transitions as a dataset of environment `env_id`, whose
    /// observation is the first components of this dataset's
    /// ([`crate::env::observation_prefix`]): e.g. Ant-v5 demonstrations for
    /// Ant-v5 without contact forces in the observation. Rewards, actions
    /// and the source policy's returns stay (the reward is the same).
    pub fn with_env(&self, env_id: &str) -> Result<Self, DataError> {
        let k = crate::env::observation_prefix(&self.meta.env_id, env_id).ok_or_else(|| DataError::Invalid {
            field: "metadata.env_id".into(),
            message: format!("a dataset of {} cannot be read as one of {env_id} (its observation is not a prefix)", self.meta.env_id),
        })?;
        let cut = |rows: &[f64]| -> Vec<f64> { rows.chunks_exact(self.obs_dim).flat_map(|r| r[..k].iter().copied()).collect() };
        let mut meta = self.meta.clone();
        meta.env_id = env_id.to_owned();
        meta.sampling = serde_json::json!({ "kind": "observation-prefix", "from_env": self.meta.env_id, "components": k, "parent": self.meta.sampling });
        let arrays = Arrays {
            obs_dim: k,
            act_dim: self.act_dim,
            observations: cut(&self.observations),
            actions: self.actions.clone(),
            rewards: self.rewards.clone(),
            next_observations: cut(&self.next_observations),
            terminated: self.terminated.clone(),
            truncated: self.truncated.clone(),
            episode_id: self.episode_id.clone(),
        };
        Dataset::new(meta, arrays)
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether there are no transitions.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Checks that this dataset, read from `path`, is of the run's
    /// environment `env_id` (whose spec is `spec`, so that an unknown id
    /// has been reported as such before): the id its metadata records and
    /// its observation and action widths.
    ///
    /// # Errors
    /// [`DataError::InFile`] naming `path`, the field and both values.
    pub fn check_env(&self, path: &std::path::Path, env_id: &str, spec: &crate::env::EnvSpec) -> Result<(), DataError> {
        let error = |field: &str, message: String| DataError::InFile { path: path.to_owned(), field: field.into(), message };
        if self.meta.env_id != env_id {
            return Err(error("env_id", format!("the data is of {}, the run of {env_id}", self.meta.env_id)));
        }
        if (self.obs_dim, self.act_dim) != (spec.obs_dim, spec.action_dim()) {
            return Err(error(
                "observations",
                format!(
                    "{} observation and {} action components, {env_id} has {} and {}",
                    self.obs_dim,
                    self.act_dim,
                    spec.obs_dim,
                    spec.action_dim()
                ),
            ));
        }
        Ok(())
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// Observation t.
    pub fn obs(&self, t: usize) -> &[f64] {
        &self.observations[t * self.obs_dim..(t + 1) * self.obs_dim]
    }

    /// Action t.
    pub fn action(&self, t: usize) -> &[f64] {
        &self.actions[t * self.act_dim..(t + 1) * self.act_dim]
    }

    /// The episodes as `(episode_id, rows)`, in order.
    pub fn episodes(&self) -> Vec<(i64, std::ops::Range<usize>)> {
        let mut out = Vec::new();
        let mut start = 0;
        for t in 0..self.len() {
            if t + 1 == self.len() || self.episode_id[t + 1] != self.episode_id[t] {
                out.push((self.episode_id[t], start..t + 1));
                start = t + 1;
            }
        }
        out
    }

    /// Undiscounted returns of the episodes that ended (terminated or
    /// truncated) in the data.
    pub fn complete_episode_returns(&self) -> Vec<f64> {
        self.episodes()
            .into_iter()
            .filter(|(_, r)| self.terminated[r.end - 1] || self.truncated[r.end - 1])
            .map(|(_, r)| self.rewards[r].iter().sum())
            .collect()
    }

    /// The arrays (for writing).
    pub fn arrays(&self) -> Arrays {
        Arrays {
            obs_dim: self.obs_dim,
            act_dim: self.act_dim,
            observations: self.observations.clone(),
            actions: self.actions.clone(),
            rewards: self.rewards.clone(),
            next_observations: self.next_observations.clone(),
            terminated: self.terminated.clone(),
            truncated: self.truncated.clone(),
            episode_id: self.episode_id.clone(),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn meta(env_id: &str) -> DatasetMeta {
        DatasetMeta::new(env_id, "test", 0, serde_json::json!({}))
    }

    #[test]
    fn ant_data_reads_as_the_variant_without_contact_forces() {
        use crate::data::collect::{Budget, collect};
        let policy = crate::rl::GaussianPolicy::new(105, &[8], 8, 0.0, &mut crate::rng::from_seed(0));
        let full = Dataset::new(meta("Ant-v5"), collect(&policy, "Ant-v5", Budget::Transitions(120), true, 5).unwrap()).unwrap();
        let variant = crate::env::ANT_NO_CONTACT_OBS;
        let cut = full.with_env(variant).unwrap();
        assert_eq!((cut.obs_dim(), cut.len(), cut.meta.env_id.as_str()), (27, full.len(), variant));
        for t in 0..full.len() {
            assert_eq!(cut.observations[t * 27..(t + 1) * 27], full.observations[t * 105..t * 105 + 27]);
            assert_eq!(cut.next_observations[t * 27..(t + 1) * 27], full.next_observations[t * 105..t * 105 + 27]);
        }
        assert_eq!((&cut.actions, &cut.rewards, &cut.episode_id), (&full.actions, &full.rewards, &full.episode_id));
        assert_eq!(cut.meta.sampling["from_env"], "Ant-v5");
        // Only where the observation is a prefix.
        let e = full.with_env("Hopper-v5").unwrap_err().to_string();
        assert!(e.contains("metadata.env_id") && e.contains("Hopper-v5"), "{e}");
        assert!(cut.with_env("Ant-v5").is_err());
    }

    /// Two episodes of a 1-d "environment" whose state is the step count.
    pub(crate) fn arrays() -> Arrays {
        let obs = vec![0.0, 1.0, 2.0, 10.0, 11.0];
        let next = vec![1.0, 2.0, 3.0, 11.0, 12.0];
        Arrays {
            obs_dim: 1,
            act_dim: 1,
            observations: obs,
            actions: vec![0.5; 5],
            rewards: vec![1.0; 5],
            next_observations: next,
            terminated: vec![false, false, true, false, false],
            truncated: vec![false; 5],
            episode_id: vec![0, 0, 0, 1, 1],
        }
    }

    #[test]
    fn valid_data_is_accepted_and_episodes_are_found() {
        let d = Dataset::new(meta("X"), arrays()).unwrap();
        assert_eq!(d.episodes(), vec![(0, 0..3), (1, 3..5)]);
        assert_eq!(d.complete_episode_returns(), vec![3.0]);
    }

    #[test]
    fn widths_must_match_a_known_environment() {
        let err = Dataset::new(meta("Pendulum-v1"), arrays()).unwrap_err().to_string();
        assert!(err.starts_with("observations") && err.contains("Pendulum-v1") && err.contains("3 × 1"), "{err}");
        // Only the actions' width is wrong: they are named.
        let mut a = arrays();
        (a.obs_dim, a.act_dim) = (3, 2);
        a.observations = (0..15).map(f64::from).collect();
        a.next_observations = (1..16).map(f64::from).collect();
        a.actions = vec![0.5; 10];
        let err = Dataset::new(meta("Pendulum-v1"), a).unwrap_err().to_string();
        assert!(err.starts_with("actions") && err.contains("3 (observation) × 2 (action) do not match Pendulum-v1 (3 × 1)"), "{err}");
        // A value that is not finite is placed by row and column.
        let mut a = arrays();
        a.obs_dim = 3;
        a.observations = (0..15).map(f64::from).collect();
        a.next_observations = (1..16).map(f64::from).collect();
        a.observations[7] = f64::NAN;
        let err = Dataset::new(meta("X"), a).unwrap_err().to_string();
        assert!(err.starts_with("observations") && err.contains("row 2, column 1 is not finite (NaN)"), "{err}");
    }

    #[test]
    #[allow(clippy::type_complexity)]
    fn inconsistent_data_names_the_field() {
        let cases: Vec<(&str, Box<dyn Fn(&mut Arrays)>)> = vec![
            (
                "actions",
                Box::new(|a| {
                    a.actions.pop();
                }),
            ),
            ("rewards", Box::new(|a| a.rewards[2] = f64::NAN)),
            ("terminated", Box::new(|a| a.terminated[1] = true)),
            ("episode_id", Box::new(|a| a.episode_id[4] = 0)),
            ("next_observations", Box::new(|a| a.next_observations[0] = 5.0)),
            ("observations", Box::new(|a| a.observations[3] = f64::INFINITY)),
            ("rewards", Box::new(|a| *a = Arrays { obs_dim: 1, act_dim: 1, ..Arrays::default() })),
        ];
        for (field, corrupt) in cases {
            let mut a = arrays();
            corrupt(&mut a);
            let err = Dataset::new(meta("X"), a).unwrap_err().to_string();
            assert!(err.starts_with(field), "`{err}` should name `{field}`");
        }
    }
}
