//! The four locomotion tasks of the paper, exactly as Gymnasium 1.4.0's
//! `*_v5.py` define them with default arguments. [`MujocoEnv`] holds what
//! they share (the simulator, the time limit, the [`Env`] plumbing); each
//! [`Task`] adds only its observation, reward, health and reset rules.
//!
//! Every arithmetic step follows Gymnasium's expression order (and numpy's
//! summation order), so that rewards agree bit for bit, not just closely.

use std::marker::PhantomData;

use rand::RngExt;
use rand_distr::StandardNormal;

use super::mujoco::Sim;
use super::numpy::sum_of_squares;
use super::{Env, EnvError, EnvSpec, EnvState, Step, StepInfo, check_action, check_qpos_qvel};
use crate::rng::SeededRng;

/// Gymnasium's `max_episode_steps` for all four tasks.
const TIME_LIMIT: usize = 1000;

macro_rules! gym_asset {
    ($file:literal) => {
        include_str!(concat!(env!("MGAIL_GYMNASIUM_ASSETS"), "/", $file))
    };
}

/// The rules that make a MuJoCo model a task. The defaults are those of
/// the planar runners (HalfCheetah, Hopper, Walker2d); Ant overrides the
/// observation and the position.
pub trait Task: Send + 'static {
    /// Gymnasium id.
    const ID: &'static str;
    /// The model XML (Gymnasium's asset file, embedded at build time).
    const XML: &'static str;
    /// Physics steps per environment step.
    const FRAME_SKIP: usize;
    /// Whether the task reads `cfrc_ext`, which costs an
    /// `mj_rnePostConstraint` per step. Gymnasium calls it for every task;
    /// it only computes derived quantities (`cacc`, `cfrc_int`,
    /// `cfrc_ext`) that no later physics step reads, so skipping it where
    /// they are not observed changes no number.
    const CONTACT_FORCES: bool = false;
    /// Reset noise scale s: qpos ← qpos0 + U(±s).
    const RESET_NOISE: f64;
    /// qvel ← s·N(0, 1) if true, U(±s) if false.
    const QVEL_NOISE_NORMAL: bool;
    /// Velocities in the observation are clipped to ±this, if set.
    const QVEL_CLIP: Option<f64> = None;

    /// Length of the observation of `sim`'s model: `qpos[1:] ++ qvel`.
    fn obs_dim(sim: &Sim) -> usize {
        sim.init_qpos.len() + sim.init_qvel.len() - 1
    }

    /// Draws the initial `(qpos, qvel)` around the model's default pose,
    /// qpos first (numpy's draw order in Gymnasium).
    fn reset_state(sim: &Sim, rng: &mut SeededRng) -> (Vec<f64>, Vec<f64>) {
        let qpos = add_uniform(&sim.init_qpos, Self::RESET_NOISE, rng);
        let qvel = if Self::QVEL_NOISE_NORMAL {
            add_normal(&sim.init_qvel, Self::RESET_NOISE, rng)
        } else {
            add_uniform(&sim.init_qvel, Self::RESET_NOISE, rng)
        };
        (qpos, qvel)
    }

    /// The observation of the current state: `qpos[1:] ++ qvel`, velocities
    /// clipped to ±[`Task::QVEL_CLIP`] if set.
    fn observe(sim: &Sim) -> Vec<f64> {
        let mut obs: Vec<f64> = sim.qpos()[1..].to_vec();
        match Self::QVEL_CLIP {
            Some(c) => obs.extend(sim.qvel().iter().map(|v| v.clamp(-c, c))),
            None => obs.extend_from_slice(sim.qvel()),
        }
        obs
    }

    /// The position the forward velocity is measured from, read before the
    /// physics steps: the root's x.
    fn position(sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], 0.0]
    }

    /// Reward, its terms, and `terminated`, after the physics steps.
    fn outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool);
}

/// A MuJoCo environment: a [`Sim`] stepped by the rules of task `T`.
pub struct MujocoEnv<T: Task> {
    sim: Sim,
    spec: EnvSpec,
    elapsed_steps: usize,
    task: PhantomData<T>,
}

impl<T: Task> MujocoEnv<T> {
    /// Loads the task's model.
    ///
    /// # Errors
    /// [`EnvError::Mujoco`] if the library is not the pinned version or the
    /// model does not compile.
    pub fn new() -> Result<Self, EnvError> {
        let sim = Sim::load(T::XML, T::FRAME_SKIP)?;
        let (action_low, action_high) = sim.ctrl_range();
        let spec = EnvSpec {
            id: T::ID,
            obs_dim: T::obs_dim(&sim),
            action_low,
            action_high,
            dt: sim.dt(),
            max_episode_steps: TIME_LIMIT,
            nq: sim.init_qpos.len(),
            nv: sim.init_qvel.len(),
        };
        Ok(Self { sim, spec, elapsed_steps: 0, task: PhantomData })
    }

    /// The simulator, for benchmarks and diagnostics.
    pub fn sim_mut(&mut self) -> &mut Sim {
        &mut self.sim
    }
}

impl<T: Task> Env for MujocoEnv<T> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, rng: &mut SeededRng) -> Vec<f64> {
        self.sim.reset_data();
        let (qpos, qvel) = T::reset_state(&self.sim, rng);
        self.sim.set_qpos_qvel(&qpos, &qvel);
        self.elapsed_steps = 0;
        T::observe(&self.sim)
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        check_action(&self.spec, action)?;
        let before = T::position(&self.sim);
        self.sim.step(action, T::CONTACT_FORCES);
        self.elapsed_steps += 1;
        let (reward, info, terminated) = T::outcome(&self.sim, before, action, self.spec.dt);
        Ok(Step { obs: T::observe(&self.sim), reward, info, terminated, truncated: self.elapsed_steps >= self.spec.max_episode_steps })
    }

    fn observation(&self) -> Vec<f64> {
        T::observe(&self.sim)
    }

    fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
        (self.sim.qpos().to_vec(), self.sim.qvel().to_vec())
    }

    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
        check_qpos_qvel(&self.spec, qpos, qvel)?;
        self.sim.set_qpos_qvel(qpos, qvel);
        Ok(())
    }

    fn save_state(&self) -> EnvState {
        let (physics, derived) = self.sim.save();
        EnvState { env_id: T::ID.to_owned(), elapsed_steps: self.elapsed_steps as u64, physics, derived }
    }

    fn restore_state(&mut self, state: &EnvState) -> Result<(), EnvError> {
        if state.env_id != T::ID {
            return Err(EnvError::StateMismatch { env: T::ID, reason: format!("the state is of {}", state.env_id) });
        }
        self.sim.restore(&state.physics, &state.derived).map_err(|reason| EnvError::StateMismatch { env: T::ID, reason })?;
        self.elapsed_steps = state.elapsed_steps as usize;
        Ok(())
    }
}

/// numpy's `uniform(low, high)`: `low + (high - low) · U[0, 1)`.
fn uniform(rng: &mut SeededRng, low: f64, high: f64) -> f64 {
    low + (high - low) * rng.random::<f64>()
}

/// `init + U(-scale, scale)` for each component.
fn add_uniform(init: &[f64], scale: f64, rng: &mut SeededRng) -> Vec<f64> {
    init.iter().map(|&x| x + uniform(rng, -scale, scale)).collect()
}

/// `init + scale · N(0, 1)` for each component.
fn add_normal(init: &[f64], scale: f64, rng: &mut SeededRng) -> Vec<f64> {
    init.iter().map(|&x| x + scale * rng.sample::<f64, _>(StandardNormal)).collect()
}

/// Hopper and Walker2d: forward velocity of the root's x (times
/// `forward_weight`, Gymnasium's `forward_reward_weight`), healthy reward,
/// control cost 1e-3, termination when unhealthy.
fn walker_outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64, healthy: bool, forward_weight: f64) -> (f64, StepInfo, bool) {
    let x_after = sim.qpos()[0];
    let x_velocity = (x_after - before[0]) / dt;
    let forward_reward = forward_weight * x_velocity;
    let healthy_reward = if healthy { 1.0 } else { 0.0 };
    let rewards = forward_reward + healthy_reward;
    let ctrl_cost = 0.001 * sum_of_squares(action);
    let reward = rewards - ctrl_cost;
    let info = StepInfo {
        reward_forward: Some(forward_reward),
        reward_ctrl: Some(-ctrl_cost),
        reward_survive: Some(healthy_reward),
        x_position: Some(x_after),
        x_velocity: Some(x_velocity),
        z_distance_from_origin: Some(sim.qpos()[1] - sim.init_qpos[1]),
        ..StepInfo::default()
    };
    (reward, info, !healthy)
}

/// `Hopper-v5`: `hopper.xml`, frame skip 4, observation `qpos[1:] ++
/// clip(qvel, ±10)` (11), healthy while `qpos[2:] ++ qvel` ∈ (−100, 100),
/// z > 0.7 and angle ∈ (−0.2, 0.2), all strict; reset noise U(±0.005).
pub struct HopperTask;

impl Task for HopperTask {
    const ID: &'static str = "Hopper-v5";
    const XML: &'static str = gym_asset!("hopper.xml");
    const FRAME_SKIP: usize = 4;
    const RESET_NOISE: f64 = 0.005;
    const QVEL_NOISE_NORMAL: bool = false;
    const QVEL_CLIP: Option<f64> = Some(10.0);

    fn outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        let (z, angle) = (qpos[1], qpos[2]);
        let healthy_state = qpos[2..].iter().chain(qvel).all(|&s| -100.0 < s && s < 100.0);
        let healthy = healthy_state && 0.7 < z && z < f64::INFINITY && -0.2 < angle && angle < 0.2;
        walker_outcome(sim, before, action, dt, healthy, 1.0)
    }
}

/// `Walker2d-v5`: `walker2d_v5.xml` (both feet with friction 0.9), frame
/// skip 4, observation `qpos[1:] ++ clip(qvel, ±10)` (17), healthy while
/// z ∈ (0.8, 2.0) and angle ∈ (−1, 1); reset noise U(±0.005).
pub struct Walker2dTask;

impl Task for Walker2dTask {
    const ID: &'static str = "Walker2d-v5";
    const XML: &'static str = gym_asset!("walker2d_v5.xml");
    const FRAME_SKIP: usize = 4;
    const RESET_NOISE: f64 = 0.005;
    const QVEL_NOISE_NORMAL: bool = false;
    const QVEL_CLIP: Option<f64> = Some(10.0);

    fn outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        walker_outcome(sim, before, action, dt, Self::healthy(sim), 1.0)
    }
}

impl Walker2dTask {
    fn healthy(sim: &Sim) -> bool {
        let (z, angle) = (sim.qpos()[1], sim.qpos()[2]);
        0.8 < z && z < 2.0 && -1.0 < angle && angle < 1.0
    }
}

/// A `forward_reward_weight` of Gymnasium's `Walker2d-v5` other than 1:
/// the id of the variant and the weight.
pub trait ForwardWeight: Send + 'static {
    /// Our id: `Walker2d-v5:forward_reward_weight=W`.
    const ID: &'static str;
    /// The weight.
    const WEIGHT: f64;
}

/// Gymnasium's `Walker2d-v5` made with `forward_reward_weight=W::WEIGHT`:
/// the same walker with its forward reward scaled (a negative weight
/// rewards walking backward, to train a non-expert that walks the other
/// way, as the paper's Walker2d non-expert did); observation, termination
/// and reset are Walker2d-v5's.
pub struct Walker2dWeightedTask<W: ForwardWeight>(PhantomData<W>);

impl<W: ForwardWeight> Task for Walker2dWeightedTask<W> {
    const ID: &'static str = W::ID;
    const XML: &'static str = Walker2dTask::XML;
    const FRAME_SKIP: usize = Walker2dTask::FRAME_SKIP;
    const RESET_NOISE: f64 = Walker2dTask::RESET_NOISE;
    const QVEL_NOISE_NORMAL: bool = Walker2dTask::QVEL_NOISE_NORMAL;
    const QVEL_CLIP: Option<f64> = Walker2dTask::QVEL_CLIP;

    fn outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        walker_outcome(sim, before, action, dt, Walker2dTask::healthy(sim), W::WEIGHT)
    }
}

/// Weight −1: rewarded for walking backward as much as Walker2d-v5 rewards
/// walking forward.
pub struct BackwardWeight;

impl ForwardWeight for BackwardWeight {
    const ID: &'static str = "Walker2d-v5:forward_reward_weight=-1.0";
    const WEIGHT: f64 = -1.0;
}

/// Weight −0.2: surviving is worth most, walking backward a little more.
pub struct SlowBackwardWeight;

impl ForwardWeight for SlowBackwardWeight {
    const ID: &'static str = "Walker2d-v5:forward_reward_weight=-0.2";
    const WEIGHT: f64 = -0.2;
}

/// `HalfCheetah-v5`: `half_cheetah.xml` (total mass set by the XML), frame
/// skip 5, observation `qpos[1:] ++ qvel` (17), control cost 0.1, never
/// terminates; reset noise U(±0.1) on qpos and 0.1·N(0, 1) on qvel.
pub struct HalfCheetahTask;

impl Task for HalfCheetahTask {
    const ID: &'static str = "HalfCheetah-v5";
    const XML: &'static str = gym_asset!("half_cheetah.xml");
    const FRAME_SKIP: usize = 5;
    const RESET_NOISE: f64 = 0.1;
    const QVEL_NOISE_NORMAL: bool = true;

    fn outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let x_after = sim.qpos()[0];
        let x_velocity = (x_after - before[0]) / dt;
        let forward_reward = 1.0 * x_velocity;
        let ctrl_cost = 0.1 * sum_of_squares(action);
        let reward = forward_reward - ctrl_cost;
        let info = StepInfo {
            reward_forward: Some(forward_reward),
            reward_ctrl: Some(-ctrl_cost),
            x_position: Some(x_after),
            x_velocity: Some(x_velocity),
            ..StepInfo::default()
        };
        (reward, info, false)
    }
}

/// `Ant-v5`: `ant.xml`, frame skip 5, observation `qpos[2:] ++ qvel ++
/// clip(cfrc_ext[1:], ±1)` (13 + 14 + 78 = 105); forward velocity from the
/// torso body's `xpos` before and after the step; control cost 0.5, contact
/// cost 5e-4 of the clipped external forces; healthy while the state is
/// finite and z ∈ [0.2, 1.0] (inclusive). Reset noise U(±0.1) on qpos (the
/// quaternion is left unnormalised, as in Gymnasium) and 0.1·N(0, 1) on qvel.
pub struct AntTask;

/// Ant's `main_body`: body 1, the torso.
const ANT_TORSO: usize = 1;

fn ant_clipped_forces(sim: &Sim) -> impl Iterator<Item = f64> + '_ {
    sim.cfrc_ext().iter().flatten().map(|f| f.clamp(-1.0, 1.0))
}

impl Task for AntTask {
    const ID: &'static str = "Ant-v5";
    const XML: &'static str = gym_asset!("ant.xml");
    const FRAME_SKIP: usize = 5;
    const CONTACT_FORCES: bool = true;
    const RESET_NOISE: f64 = 0.1;
    const QVEL_NOISE_NORMAL: bool = true;

    /// The variant's observation, then the contact forces.
    fn obs_dim(sim: &Sim) -> usize {
        AntNoContactObsTask::obs_dim(sim) + (sim.cfrc_ext().len() - 1) * 6
    }

    fn observe(sim: &Sim) -> Vec<f64> {
        let mut obs = AntNoContactObsTask::observe(sim);
        obs.extend(ant_clipped_forces(sim).skip(6));
        obs
    }

    fn position(sim: &Sim) -> [f64; 2] {
        let p = sim.xpos(ANT_TORSO);
        [p[0], p[1]]
    }

    fn outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let after = Self::position(sim);
        let x_velocity = (after[0] - before[0]) / dt;
        let y_velocity = (after[1] - before[1]) / dt;
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        let healthy = qpos.iter().chain(qvel).all(|s| s.is_finite()) && 0.2 <= qpos[2] && qpos[2] <= 1.0;
        let forward_reward = x_velocity * 1.0;
        let healthy_reward = if healthy { 1.0 } else { 0.0 };
        let rewards = forward_reward + healthy_reward;
        let ctrl_cost = 0.5 * sum_of_squares(action);
        let forces: Vec<f64> = ant_clipped_forces(sim).collect();
        let contact_cost = 0.0005 * sum_of_squares(&forces);
        let costs = ctrl_cost + contact_cost;
        let reward = rewards - costs;
        let info = StepInfo {
            reward_forward: Some(forward_reward),
            reward_ctrl: Some(-ctrl_cost),
            reward_contact: Some(-contact_cost),
            reward_survive: Some(healthy_reward),
            x_position: Some(qpos[0]),
            y_position: Some(qpos[1]),
            // np.linalg.norm: sqrt of a BLAS dot, which numpy's OpenBLAS
            // computes with one fused multiply-add.
            distance_from_origin: Some(qpos[1].mul_add(qpos[1], qpos[0] * qpos[0]).sqrt()),
            x_velocity: Some(x_velocity),
            y_velocity: Some(y_velocity),
            ..StepInfo::default()
        };
        (reward, info, !healthy)
    }
}

/// Gymnasium's `Ant-v5` made with `include_cfrc_ext_in_observation=False`:
/// the observation is `qpos[2:] ++ qvel` only (27 values, Ant-v4's default
/// observation), without the 78 contact-force components; reward (contact
/// cost included), termination and reset are Ant-v5's.
pub struct AntNoContactObsTask;

impl Task for AntNoContactObsTask {
    const ID: &'static str = "Ant-v5:include_cfrc_ext_in_observation=False";
    const XML: &'static str = AntTask::XML;
    const FRAME_SKIP: usize = AntTask::FRAME_SKIP;
    // The contact cost still reads `cfrc_ext`.
    const CONTACT_FORCES: bool = true;
    const RESET_NOISE: f64 = AntTask::RESET_NOISE;
    const QVEL_NOISE_NORMAL: bool = AntTask::QVEL_NOISE_NORMAL;

    fn obs_dim(sim: &Sim) -> usize {
        sim.init_qpos.len() - 2 + sim.init_qvel.len()
    }

    fn observe(sim: &Sim) -> Vec<f64> {
        let mut obs: Vec<f64> = sim.qpos()[2..].to_vec();
        obs.extend_from_slice(sim.qvel());
        obs
    }

    fn position(sim: &Sim) -> [f64; 2] {
        AntTask::position(sim)
    }

    fn outcome(sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        AntTask::outcome(sim, before, action, dt)
    }
}

/// Gymnasium's `Hopper-v5`.
pub type Hopper = MujocoEnv<HopperTask>;
/// Gymnasium's `Walker2d-v5`.
pub type Walker2d = MujocoEnv<Walker2dTask>;
/// Gymnasium's `Walker2d-v5` with `forward_reward_weight=-1.0`.
pub type Walker2dBackward = MujocoEnv<Walker2dWeightedTask<BackwardWeight>>;
/// Gymnasium's `Walker2d-v5` with `forward_reward_weight=-0.2`.
pub type Walker2dSlowBackward = MujocoEnv<Walker2dWeightedTask<SlowBackwardWeight>>;
/// Gymnasium's `HalfCheetah-v5`.
pub type HalfCheetah = MujocoEnv<HalfCheetahTask>;
/// Gymnasium's `Ant-v5`.
pub type Ant = MujocoEnv<AntTask>;
/// Gymnasium's `Ant-v5` with `include_cfrc_ext_in_observation=False`.
pub type AntNoContactObs = MujocoEnv<AntNoContactObsTask>;
