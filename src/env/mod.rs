//! Environments: the [`Env`] trait the learners use, and the registry that
//! makes one from its id.
//!
//! An id is Gymnasium's (`Hopper-v5`), optionally with keyword arguments
//! written as Python literals (`Hopper-v5:ctrl_cost_weight=0.01,
//! healthy_z_range=(0.5,3.0)`); [`make`] parses it ([`id`]) into the task's
//! typed argument struct ([`args`], one struct per task under [`tasks`],
//! with Gymnasium 1.4.0's defaults), and every environment's spec carries
//! its [`canonical_id`]. [`TASKS`] is the one list of tasks.
//!
//! The MuJoCo tasks reproduce Gymnasium 1.4.0's v5 environments on the same
//! MuJoCo binary (3.17.0) and model files, so that a replay of the same
//! actions from the same state gives the same numbers bit for bit.
//! [`pendulum`] is Gymnasium's classic-control Pendulum-v1, in pure Rust:
//! the fast environment of the learner tests.
//!
//! Conventions shared with Gymnasium (without wrappers other than the time
//! limit): actions are `f64`; out-of-range actions are passed on (MuJoCo
//! clamps `ctrl` to `ctrlrange`, while the control cost sees the raw
//! action); stepping after termination is allowed; `truncated` is set once
//! the episode has lasted [`EnvSpec::max_episode_steps`] steps.

pub mod args;
pub mod bench;
pub mod check;
mod factory;
pub mod id;
pub mod model;
mod mujoco;
mod mujoco_env;
mod noise;
mod numpy;
pub mod pendulum;
mod registry;
pub mod replay;
pub mod tasks;

use serde::{Deserialize, Serialize};

use crate::rng::SeededRng;

pub use check::{Instability, MUJOCO_MAX_VALUE, Quantity, StepProblem, check_mujoco_state, check_step};
pub use factory::EnvFactory;
pub use id::{file_name, folder_name};
pub use mujoco::{Derived, MUJOCO_VERSION, Sim, check_mujoco_version};
pub use mujoco_env::{MujocoEnv, Task};
pub use noise::ResetNoise;
pub use numpy::Action;
pub use registry::{
    ANT_NO_CONTACT_OBS, Registration, TASKS, TaskDef, VARIANTS, WALKER_BACKWARD, WALKER_SLOW_BACKWARD, canonical_id, env_ids,
    from_gymnasium_call, gymnasium_call, identity_files, make, model_hash, observation_prefix, task, xml_file_sha256,
};

/// What a learner needs to know about an environment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvSpec {
    /// Canonical id, e.g. `"Hopper-v5"` or
    /// `"Walker2d-v5:forward_reward_weight=-1.0"` (see [`canonical_id`]).
    pub id: String,
    /// Length of an observation.
    pub obs_dim: usize,
    /// Lower bound of each action component (the actuator `ctrlrange`).
    pub action_low: Vec<f64>,
    /// Upper bound of each action component.
    pub action_high: Vec<f64>,
    /// Seconds of simulated time per [`Env::step`].
    pub dt: f64,
    /// Time limit: `truncated` is set from this many steps after a reset on.
    pub max_episode_steps: usize,
    /// Length of the position part of the physics state (MuJoCo's `nq`).
    pub nq: usize,
    /// Length of the velocity part of the physics state (MuJoCo's `nv`).
    pub nv: usize,
}

impl EnvSpec {
    /// Number of action components.
    pub fn action_dim(&self) -> usize {
        self.action_low.len()
    }
}

/// Named per-step quantities, as in Gymnasium's `info` dict: the reward
/// terms (`reward = Σ reward_*`) and the positions and velocities the tasks
/// report. A field is `None` where the task does not define it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct StepInfo {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_forward: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_ctrl: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_contact: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_survive: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_position: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_position: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_velocity: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_velocity: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_distance_from_origin: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance_from_origin: Option<f64>,
    /// Reacher, Pusher: −‖distance to the target‖ × weight.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_dist: Option<f64>,
    /// Pusher: −‖arm tip to object‖ × weight.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_near: Option<f64>,
    /// InvertedDoublePendulum: −(0.01 x² + (y − 2)²) of the pole's tip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance_penalty: Option<f64>,
    /// InvertedDoublePendulum: −(1e-3 ω₁² + 5e-3 ω₂²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_penalty: Option<f64>,
    /// HumanoidStandup: the torso's height over the time step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_linup: Option<f64>,
    /// HumanoidStandup: −ctrl_cost_weight · Σ ctrl².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_quadctrl: Option<f64>,
    /// HumanoidStandup: −(clipped impact cost of the contact forces).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward_impact: Option<f64>,
    /// Humanoid, HumanoidStandup: the tendons' lengths.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_length: Option<Vec<f64>>,
    /// Humanoid, HumanoidStandup: the tendons' velocities.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_velocity: Option<Vec<f64>>,
}

/// The outcome of one [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub obs: Vec<f64>,
    /// The environment's reward.
    pub reward: f64,
    /// The reward's named terms and other per-step quantities.
    pub info: StepInfo,
    /// The task ended (the robot fell): do not bootstrap past this step.
    pub terminated: bool,
    /// The time limit was reached: the episode was cut, not ended.
    pub truncated: bool,
    /// MuJoCo found a diverged state during the step and changed the
    /// simulation to go on (Gymnasium continues silently; mgail's loops
    /// refuse the step through [`check_step`]). Always `None` without MuJoCo.
    pub unstable: Option<Instability>,
}

/// Everything that determines an environment's future given the same
/// actions: enough to checkpoint a run mid-episode and resume it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvState {
    /// The environment this state belongs to.
    pub env_id: String,
    /// Steps since the last reset (drives truncation).
    pub elapsed_steps: u64,
    /// The simulator's state: for MuJoCo, `mjSTATE_INTEGRATION` (time,
    /// qpos, qvel, activations, warm-start, controls, applied forces, ...);
    /// for Pendulum, `[θ, θ̇]`.
    pub physics: Vec<f64>,
    /// Derived quantities an observation or the next reward reads before the
    /// simulator recomputes them (for MuJoCo: `xpos` and `cfrc_ext`).
    pub derived: Vec<f64>,
}

/// The numpy dtype of an action handed to an environment from Python
/// ([`Env::step_as`]): Gymnasium's control costs are computed in the
/// action's own type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ActionDtype {
    /// float64, as mgail's trainers step.
    #[default]
    F64,
    /// float32, as `action_space.sample()` and most learners give.
    F32,
}

/// A reinforcement-learning environment.
///
/// Randomness comes only from the generator passed to [`Env::reset`] (or
/// the noise source passed to [`Env::reset_with`]).
pub trait Env: Send {
    /// Dimensions, bounds, `dt` and time limit.
    fn spec(&self) -> &EnvSpec;

    /// Starts a new episode from the task's reset distribution, drawing from
    /// `rng`, and returns the first observation.
    fn reset(&mut self, rng: &mut SeededRng) -> Vec<f64> {
        self.reset_with(rng)
    }

    /// [`Env::reset`] drawing from any [`ResetNoise`] (in numpy's order,
    /// so that numpy's own generator gives Gymnasium's initial state).
    fn reset_with(&mut self, noise: &mut dyn ResetNoise) -> Vec<f64>;

    /// Applies `action` for one step (`frame_skip` physics steps).
    ///
    /// # Errors
    /// [`EnvError::ActionLength`] or [`EnvError::NonFiniteAction`]; the state
    /// is unchanged then.
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError>;

    /// [`Env::step`] with an action that came as a numpy array of `dtype`
    /// (for [`ActionDtype::F32`], every value is a float32 widened): the
    /// reward terms that Gymnasium computes from the action itself round
    /// as numpy rounds them in that type. The drop-in Python environments
    /// step this way; the default, for environments whose arithmetic does
    /// not depend on it, is [`Env::step`].
    fn step_as(&mut self, action: &[f64], dtype: ActionDtype) -> Result<Step, EnvError> {
        let _ = dtype;
        self.step(action)
    }

    /// The observation of the current state.
    fn observation(&self) -> Vec<f64>;

    /// What Gymnasium's `reset` returns as `info` for the current state
    /// (positions, for the locomotion tasks; empty for the others).
    fn reset_info(&self) -> StepInfo {
        StepInfo::default()
    }

    /// The physics state as positions and velocities (`qpos`, `qvel`).
    fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>);

    /// Sets positions and velocities (Gymnasium's `set_state`: the rest of
    /// the simulator state is left as it is, derived quantities recomputed).
    ///
    /// # Errors
    /// [`EnvError::StateLength`] or [`EnvError::NonFiniteState`].
    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError>;

    /// The full state, for exact checkpoints.
    fn save_state(&self) -> EnvState;

    /// Restores a state saved by [`Env::save_state`] of the same env id.
    ///
    /// # Errors
    /// [`EnvError::StateMismatch`] if the state is of another environment or
    /// has the wrong size.
    fn restore_state(&mut self, state: &EnvState) -> Result<(), EnvError>;

    /// Whether [`Env::save_state`] holds the whole state, so that a resumed
    /// run continues to the numbers of an uninterrupted one. An environment
    /// whose state cannot be read (a Python one) says `false`: a resumed
    /// worker then starts a fresh episode instead of restoring it.
    fn saves_state(&self) -> bool {
        true
    }

    /// The MuJoCo simulator, for benchmarks (`None` without one).
    fn sim(&self) -> Option<&Sim> {
        None
    }
}

/// Errors of the environment layer.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum EnvError {
    #[error("unknown environment id `{id}`; known tasks: {}", known.join(", "))]
    UnknownEnv { id: String, known: Vec<&'static str> },
    #[error("environment id `{id}`: {reason}")]
    BadId { id: String, reason: String },
    #[error("{task} has no argument `{key}`; its arguments: {}", known.join(", "))]
    UnknownArgument { task: String, key: String, known: Vec<&'static str> },
    #[error("{task}: argument `{key}` is not supported: {reason}")]
    UnsupportedArgument { task: String, key: String, reason: &'static str },
    #[error("{task}: argument `{key}` expected {expected}, got {got}")]
    ArgumentType { task: String, key: String, expected: &'static str, got: String },
    #[error("{task}: argument `{key}` = {value} is out of range: {reason}")]
    ArgumentRange { task: String, key: String, value: String, reason: String },
    #[error("{task}: xml_file `{file}`: {reason}")]
    Model { task: String, file: String, reason: String },
    #[error("{task}: the model `{file}` lacks {what}, which the task's code needs")]
    ModelLacks { task: String, file: String, what: String },
    #[error("{env}: action has {got} components, expected {expected}")]
    ActionLength { env: String, expected: usize, got: usize },
    #[error("{env}: action component {index} is not finite ({value})")]
    NonFiniteAction { env: String, index: usize, value: f64 },
    #[error("{env}: {field} has {got} components, expected {expected}")]
    StateLength { env: String, field: &'static str, expected: usize, got: usize },
    #[error("{env}: {field}[{index}] is not finite ({value})")]
    NonFiniteState { env: String, field: &'static str, index: usize, value: f64 },
    #[error("{env}: step {step} of the episode: {problem}")]
    BadStep { env: String, step: usize, problem: StepProblem },
    #[error(
        "{env}: {field}[{index}] = {} is beyond MuJoCo's bound of ±{MUJOCO_MAX_VALUE:e} on state values (MuJoCo would reset the simulation at the next step)",
        id::float_repr(*value)
    )]
    StateBeyondMujocoMax { env: String, field: &'static str, index: usize, value: f64 },
    #[error("{env}: cannot restore state: {reason}")]
    StateMismatch { env: String, reason: String },
    #[error("MuJoCo: {0}")]
    Mujoco(String),
    /// Raised by an environment implemented outside the library (e.g. a
    /// Python one), or by what it returned.
    #[error("{env}: {message}")]
    External { env: String, message: String },
}

/// Checks an action against the spec: length and finiteness.
///
/// # Errors
/// [`EnvError::ActionLength`] or [`EnvError::NonFiniteAction`].
pub fn check_action(spec: &EnvSpec, action: &[f64]) -> Result<(), EnvError> {
    if action.len() != spec.action_dim() {
        return Err(EnvError::ActionLength { env: spec.id.clone(), expected: spec.action_dim(), got: action.len() });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
        return Err(EnvError::NonFiniteAction { env: spec.id.clone(), index, value });
    }
    Ok(())
}

/// Checks a qpos/qvel pair against the spec: lengths and finiteness.
pub(crate) fn check_qpos_qvel(spec: &EnvSpec, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
    for (field, values, expected) in [("qpos", qpos, spec.nq), ("qvel", qvel, spec.nv)] {
        if values.len() != expected {
            return Err(EnvError::StateLength { env: spec.id.clone(), field, expected, got: values.len() });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EnvError::NonFiniteState { env: spec.id.clone(), field, index, value });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_id_lists_the_known_ones() {
        let Err(err) = make("Hopper-v3") else { panic!("Hopper-v3 must be unknown") };
        let text = err.to_string();
        assert!(text.contains("Hopper-v3"), "{text}");
        for t in TASKS {
            assert!(text.contains(t.id), "{text} does not list {}", t.id);
        }
    }

    #[test]
    fn ids_map_to_gymnasium_calls_and_back() {
        assert_eq!(gymnasium_call("Hopper-v5"), ("Hopper-v5", serde_json::json!({})));
        // Written as Python writes it: integers stay integers.
        let (_, args) = gymnasium_call("Hopper-v5:frame_skip=4,ctrl_cost_weight=0.01,terminate_when_unhealthy=True,xml_file=a.xml");
        assert_eq!(
            args,
            serde_json::json!({ "frame_skip": 4, "ctrl_cost_weight": 0.01, "terminate_when_unhealthy": true, "xml_file": "a.xml" })
        );
        let (base, kwargs) = gymnasium_call(ANT_NO_CONTACT_OBS);
        assert_eq!((base, &kwargs), ("Ant-v5", &serde_json::json!({ "include_cfrc_ext_in_observation": false })));
        for id in env_ids() {
            let (base, kwargs) = gymnasium_call(id);
            assert_eq!(from_gymnasium_call(base, &kwargs).as_deref(), Some(id));
        }
        // Arguments at their defaults name the default environment.
        assert_eq!(
            from_gymnasium_call("Ant-v5", &serde_json::json!({ "include_cfrc_ext_in_observation": true })).as_deref(),
            Some("Ant-v5")
        );
        assert_eq!(from_gymnasium_call("Ant-v5", &serde_json::json!({ "no_such_argument": true })), None);
        assert_eq!(from_gymnasium_call("Ant-v5", &serde_json::Value::Null).as_deref(), Some("Ant-v5"));
        let (_, kwargs) = gymnasium_call("Hopper-v5:healthy_z_range=(0.5,3.0)");
        assert_eq!(kwargs, serde_json::json!({ "healthy_z_range": [0.5, 3.0] }));
        assert_eq!(from_gymnasium_call("Hopper-v5", &kwargs).as_deref(), Some("Hopper-v5:healthy_z_range=(0.5,3.0)"));
        // The variant differs from Ant-v5 in its observation only: same
        // physics, same reward, from the same state.
        let (mut full, mut short) = (make("Ant-v5").unwrap(), make(ANT_NO_CONTACT_OBS).unwrap());
        let (o1, o2) = (full.reset(&mut crate::rng::from_seed(3)), short.reset(&mut crate::rng::from_seed(3)));
        assert_eq!((o1.len(), o2.len()), (105, 27));
        assert_eq!(observation_prefix("Ant-v5", ANT_NO_CONTACT_OBS), Some(27));
        assert_eq!(observation_prefix(ANT_NO_CONTACT_OBS, "Ant-v5"), None);
        assert_eq!(o1[..27], o2[..]);
        for t in 0..30 {
            let a: Vec<f64> = (0..8).map(|j| ((t * 8 + j) as f64 * 0.7).sin()).collect();
            let (s1, s2) = (full.step(&a).unwrap(), short.step(&a).unwrap());
            assert_eq!((s1.reward, s1.terminated), (s2.reward, s2.terminated));
            assert_eq!(s1.obs[..27], s2.obs[..]);
        }
        // Walking backward: Walker2d-v5's observations and termination,
        // the forward reward with its sign turned.
        for (id, w) in [(WALKER_BACKWARD, -1.0), (WALKER_SLOW_BACKWARD, -0.2)] {
            assert_eq!(gymnasium_call(id).1, serde_json::json!({ "forward_reward_weight": w }));
            let (mut fwd, mut back) = (make("Walker2d-v5").unwrap(), make(id).unwrap());
            assert_eq!(fwd.reset(&mut crate::rng::from_seed(4)), back.reset(&mut crate::rng::from_seed(4)));
            for t in 0..30 {
                let a: Vec<f64> = (0..6).map(|j| ((t * 6 + j) as f64 * 0.9).cos()).collect();
                let (s1, s2) = (fwd.step(&a).unwrap(), back.step(&a).unwrap());
                assert_eq!((&s1.obs, s1.terminated), (&s2.obs, s2.terminated));
                let (v, f2) = (s1.info.x_velocity.unwrap(), s2.info.reward_forward.unwrap());
                assert_eq!(f2, w * v);
                assert_eq!(s2.reward, f2 + s2.info.reward_survive.unwrap() + s2.info.reward_ctrl.unwrap());
            }
        }
    }

    #[test]
    fn every_registered_env_can_be_made_and_stepped() {
        for id in env_ids() {
            let mut env = make(id).unwrap();
            assert_eq!(env.spec().id, id);
            let obs = env.reset(&mut crate::rng::from_seed(1));
            assert_eq!(obs.len(), env.spec().obs_dim, "{id}");
            let step = env.step(&vec![0.0; env.spec().action_dim()]).unwrap();
            assert_eq!(step.obs.len(), env.spec().obs_dim, "{id}");
            assert!(step.reward.is_finite(), "{id}");
        }
    }

    #[test]
    fn bad_actions_are_rejected_without_stepping() {
        for id in env_ids() {
            let mut env = make(id).unwrap();
            env.reset(&mut crate::rng::from_seed(2));
            let before = env.save_state();
            let n = env.spec().action_dim();
            let err = env.step(&vec![0.0; n + 1]).unwrap_err();
            assert!(matches!(err, EnvError::ActionLength { expected, got, .. } if expected == n && got == n + 1), "{id}: {err}");
            let mut bad = vec![0.0; n];
            bad[n - 1] = f64::NAN;
            let err = env.step(&bad).unwrap_err();
            assert!(matches!(err, EnvError::NonFiniteAction { index, .. } if index == n - 1), "{id}: {err}");
            bad[n - 1] = f64::INFINITY;
            assert!(env.step(&bad).is_err(), "{id}");
            assert_eq!(env.save_state(), before, "{id}: a rejected action changed the state");
        }
    }
}
