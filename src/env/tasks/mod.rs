//! One file per task: its keyword arguments with Gymnasium 1.4.0's
//! defaults, its observation, reward, termination and reset distribution.
//! The registry ([`super::TASKS`]) lists them.

pub mod ant;
pub mod half_cheetah;
pub mod hopper;
pub mod humanoid;
pub mod humanoid_standup;
pub mod inverted_double_pendulum;
pub mod inverted_pendulum;
pub mod pusher;
pub mod reacher;
pub mod swimmer;
pub mod walker2d;

use super::mujoco::Sim;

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
