//! One file per task: its keyword arguments with Gymnasium 1.4.0's
//! defaults, its observation, reward, termination and reset distribution.
//! The registry ([`super::TASKS`]) lists them.
//!
//! What several tasks compute the same way lives here (observation of
//! positions and velocities, planar motion and its step info, the
//! forward-minus-control reward, the arms' resets), in [`runner`] (Hopper
//! and Walker2d) and in [`humanoid_body`] (Humanoid and HumanoidStandup).

pub mod ant;
pub mod half_cheetah;
pub mod hopper;
pub mod humanoid;
pub mod humanoid_body;
pub mod humanoid_standup;
pub mod inverted_double_pendulum;
pub mod inverted_pendulum;
pub mod pusher;
pub mod reacher;
pub mod runner;
pub mod swimmer;
pub mod walker2d;

use super::mujoco::Sim;
use super::mujoco_env::uniform;
use super::numpy::{Action, norm};
use super::{ResetNoise, StepInfo};

/// `qpos` (without its first `skip` values if `exclude`) followed by `qvel`
/// (clipped to ±`clip` if set): the observation of the planar runners, the
/// Ant and the Swimmer.
pub(crate) fn positions_and_velocities(sim: &Sim, exclude: bool, skip: usize, clip: Option<f64>) -> Vec<f64> {
    let start = if exclude { skip } else { 0 };
    let mut obs: Vec<f64> = sim.qpos()[start..].to_vec();
    match clip {
        Some(c) => obs.extend(sim.qvel().iter().map(|&v| super::numpy::clip(v, -c, c))),
        None => obs.extend_from_slice(sim.qvel()),
    }
    obs
}

/// Gymnasium's `(xy_position_after - xy_position_before) / dt`, per
/// coordinate: `[ẋ, ẏ]`.
pub(crate) fn velocity(before: [f64; 2], after: [f64; 2], dt: f64) -> [f64; 2] {
    [(after[0] - before[0]) / dt, (after[1] - before[1]) / dt]
}

/// The step info of a body free in the plane (Ant, Swimmer, Humanoid):
/// the root's `x_position` and `y_position` (`qpos[0]`, `qpos[1]`), its
/// `distance_from_origin` (`‖qpos[:2]‖`) and, after a step, the velocity
/// the reward used.
pub(crate) fn planar_info(qpos: &[f64], velocity: Option<[f64; 2]>) -> StepInfo {
    StepInfo {
        x_position: Some(qpos[0]),
        y_position: Some(qpos[1]),
        distance_from_origin: Some(norm(&qpos[..2])),
        x_velocity: velocity.map(|v| v[0]),
        y_velocity: velocity.map(|v| v[1]),
        ..StepInfo::default()
    }
}

/// HalfCheetah's and Swimmer's reward `w_f·ẋ − w_c·Σa²` (`weights` =
/// `[w_f, w_c]`), and `info` with its terms `reward_forward` and
/// `reward_ctrl`.
pub(crate) fn forward_minus_ctrl(weights: [f64; 2], x_velocity: f64, action: Action<'_>, info: StepInfo) -> (f64, StepInfo) {
    let forward_reward = weights[0] * x_velocity;
    let ctrl_cost = action.ctrl_cost(weights[1]);
    let reward = forward_reward - ctrl_cost;
    (reward, StepInfo { reward_forward: Some(forward_reward), reward_ctrl: Some(-ctrl_cost), ..info })
}

/// The arms' (Reacher, Pusher) reset velocity: `init_qvel + U(±0.005)`,
/// one draw per component in order, with the last `fixed` (the target's
/// or object's joints) set to 0.
pub(crate) fn arm_qvel(sim: &Sim, fixed: usize, rng: &mut dyn ResetNoise) -> Vec<f64> {
    let mut qvel: Vec<f64> = sim.init_qvel.iter().map(|&v| v + uniform(rng, -0.005, 0.005)).collect();
    let m = qvel.len();
    qvel[m - fixed..].fill(0.0);
    qvel
}

/// A point drawn as `[U(x.0, x.1), U(y.0, y.1)]` until `accept(‖point‖)`:
/// the arms' rejection sampling of a goal or object position.
pub(crate) fn draw_point(rng: &mut dyn ResetNoise, x: (f64, f64), y: (f64, f64), accept: impl Fn(f64) -> bool) -> [f64; 2] {
    loop {
        let point = [uniform(rng, x.0, x.1), uniform(rng, y.0, y.1)];
        if accept(norm(&point)) {
            return point;
        }
    }
}
