//! Replays a list of actions from a given physics state: the tool for
//! checking an environment against a reference implementation.
//!
//! Input (JSON): `{"env_id", "qpos0", "qvel0", "actions": [[...], ...]}`;
//! other fields are ignored, so a reference file can carry its own results.
//! The environment is reset, then `qpos0`/`qvel0` are set (Gymnasium's
//! `set_state`), and every action is applied in order, also after
//! termination. Output: `{"env_id", "obs0", "steps": [{"obs", "reward",
//! "terminated", "truncated", "info", "qpos", "qvel"}, ...]}`.
//!
//! Every value written is finite and continues the given trajectory: a
//! MuJoCo state beyond MuJoCo's bound (±1e10, from which it would reset),
//! a step whose reward or observation is not finite, and a step at which
//! MuJoCo reset a diverged simulation are errors naming the field
//! (`qvel0`, `actions[12]`) and the step.

use serde::{Deserialize, Serialize};

use super::{EnvError, StepInfo, check_mujoco_state, check_step, make};
use crate::rng;

/// What to replay.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
pub struct ReplayInput {
    /// Gymnasium id of the environment.
    pub env_id: String,
    /// Positions set after the reset.
    pub qpos0: Vec<f64>,
    /// Velocities set after the reset.
    pub qvel0: Vec<f64>,
    /// Actions, one list per step.
    pub actions: Vec<Vec<f64>>,
}

/// One replayed step.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayStep {
    /// Observation after the step.
    pub obs: Vec<f64>,
    /// Reward of the step.
    pub reward: f64,
    /// Whether the task ended at this step.
    pub terminated: bool,
    /// Whether the time limit was reached at this step.
    pub truncated: bool,
    /// Named reward terms and other per-step quantities.
    pub info: StepInfo,
    /// Positions after the step.
    pub qpos: Vec<f64>,
    /// Velocities after the step.
    pub qvel: Vec<f64>,
}

/// The result of a replay.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
pub struct ReplayOutput {
    /// Gymnasium id of the environment.
    pub env_id: String,
    /// Observation once `qpos0`/`qvel0` are set.
    pub obs0: Vec<f64>,
    /// Every step, in order.
    pub steps: Vec<ReplayStep>,
}

/// Errors of a replay.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The JSON text does not describe a replay; `path` names the field.
    #[error("{path}: {message}")]
    Json {
        /// Where in the document, e.g. `actions[3][1]` (`.` for the root).
        path: String,
        /// What is wrong there.
        message: String,
    },
    /// The environment refused the input; `field` names the part of it.
    #[error("{field}: {source}")]
    Env {
        /// The input field, e.g. `env_id`, `qpos0` or `actions[12]`.
        field: String,
        /// The environment's error.
        source: EnvError,
    },
}

/// Parses a replay request; errors name the offending field.
pub fn parse_input(json: &str) -> Result<ReplayInput, ReplayError> {
    let de = &mut serde_json::Deserializer::from_str(json);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        ReplayError::Json { path, message: e.into_inner().to_string() }
    })
}

/// Replays `input` (see the module doc).
pub fn replay(input: &ReplayInput) -> Result<ReplayOutput, ReplayError> {
    let env_error = |field: &str| {
        let field = field.to_owned();
        move |source| ReplayError::Env { field, source }
    };
    let mut env = make(&input.env_id).map_err(env_error("env_id"))?;
    // The reset's draws are overwritten by qpos0/qvel0 (the rest of the
    // state it leaves is the same for any draw), so the seed is immaterial.
    env.reset(&mut rng::from_seed(0));
    let state_error = |e: EnvError| match &e {
        EnvError::StateLength { field, .. } | EnvError::NonFiniteState { field, .. } | EnvError::StateBeyondMujocoMax { field, .. } => {
            ReplayError::Env { field: format!("{field}0"), source: e }
        }
        _ => ReplayError::Env { field: "qpos0".into(), source: e },
    };
    if env.sim().is_some() {
        check_mujoco_state(&input.env_id, &input.qpos0, &input.qvel0).map_err(state_error)?;
    }
    env.set_qpos_qvel(&input.qpos0, &input.qvel0).map_err(state_error)?;
    let obs0 = env.observation();
    let mut steps = Vec::with_capacity(input.actions.len());
    for (i, action) in input.actions.iter().enumerate() {
        let field = format!("actions[{i}]");
        let step = env.step(action).map_err(env_error(&field))?;
        // A replay is a check against a reference: an infinite reward (JSON
        // has none) or a reset by MuJoCo is an error, not a silent output.
        check_step(&input.env_id, i + 1, &step).map_err(env_error(&field))?;
        let (qpos, qvel) = env.qpos_qvel();
        steps.push(ReplayStep {
            obs: step.obs,
            reward: step.reward,
            terminated: step.terminated,
            truncated: step.truncated,
            info: step.info,
            qpos,
            qvel,
        });
    }
    Ok(ReplayOutput { env_id: input.env_id.clone(), obs0, steps })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn malformed_input_names_the_field() {
        let cases = [
            (r#"{"env_id": "Pendulum-v1", "qpos0": [0.0], "qvel0": [0.0]}"#, "actions"),
            (r#"{"env_id": "Pendulum-v1", "qpos0": [0.0], "qvel0": [0.0], "actions": [[0.1], ["x"]]}"#, "actions[1][0]"),
            (r#"{"env_id": 3, "qpos0": [0.0], "qvel0": [0.0], "actions": []}"#, "env_id"),
            (r#"{"env_id": "Pendulum-v1", "qpos0": 0.5, "qvel0": [0.0], "actions": []}"#, "qpos0"),
        ];
        for (json, field) in cases {
            let err = parse_input(json).unwrap_err();
            assert!(err.to_string().contains(field), "`{err}` does not name `{field}`");
        }
    }

    #[test]
    fn environment_errors_name_the_field() {
        let input =
            |env_id: &str, qpos0: Vec<f64>, actions: Vec<Vec<f64>>| ReplayInput { env_id: env_id.into(), qpos0, qvel0: vec![0.0], actions };
        let err = replay(&input("Pendulum-v0", vec![0.0], vec![])).unwrap_err();
        assert!(err.to_string().starts_with("env_id: unknown environment id `Pendulum-v0`"), "{err}");
        let err = replay(&input("Pendulum-v1", vec![0.0, 1.0], vec![])).unwrap_err();
        assert!(err.to_string().starts_with("qpos0:"), "{err}");
        let err = replay(&input("Pendulum-v1", vec![0.0], vec![vec![0.0], vec![0.0, 1.0]])).unwrap_err();
        assert!(err.to_string().starts_with("actions[1]:"), "{err}");
    }

    /// Issue #16 item 10: what Gymnasium passes on silently (an infinite
    /// reward, which JSON would write as `null`; MuJoCo's reset of a
    /// diverged state) is an error naming the field and the step.
    #[test]
    fn non_finite_outputs_and_mujoco_resets_are_errors_naming_the_step() {
        let hopper = |qvel2: f64, a0: f64| ReplayInput {
            env_id: "Hopper-v5".into(),
            qpos0: vec![0.0, 1.25, 0.0, 0.0, 0.0, 0.0],
            qvel0: vec![0.0, 0.0, qvel2, 0.0, 0.0, 0.0],
            actions: vec![vec![0.0; 3], vec![a0, 0.0, 0.0], vec![0.0; 3]],
        };
        assert_eq!(replay(&hopper(0.0, 0.0)).unwrap().steps.len(), 3);
        let err = replay(&hopper(0.0, 1e300)).unwrap_err().to_string();
        assert_eq!(err, "actions[1]: Hopper-v5: step 2 of the episode: the reward is not finite (-inf)");
        let err = replay(&hopper(1e300, 0.0)).unwrap_err().to_string();
        assert!(err.starts_with("qvel0: Hopper-v5: qvel[2] = 1e+300 is beyond MuJoCo's bound"), "{err}");
        let err = replay(&hopper(1e9, 0.0)).unwrap_err().to_string();
        assert!(err.starts_with("actions[0]: Hopper-v5: step 1 of the episode: the physics diverged"), "{err}");
        assert!(err.contains("qacc at DOF") && err.contains("reset the simulation"), "{err}");
    }

    #[test]
    fn output_round_trips_through_json() {
        let input = ReplayInput { env_id: "Pendulum-v1".into(), qpos0: vec![0.1], qvel0: vec![-0.2], actions: vec![vec![0.5]; 3] };
        let out = replay(&input).unwrap();
        let text = serde_json::to_string(&out).unwrap();
        let back: ReplayOutput = serde_json::from_str(&text).unwrap();
        assert_eq!(back, out);
    }
}
