//! `Walker2d-v5`: a planar biped rewarded for walking forward and for
//! staying healthy (both feet with friction 0.9 in `walker2d_v5.xml`;
//! `xml_file=walker2d.xml` is v4's model). The rules it shares with Hopper
//! are in [`super::runner`].

use super::runner::{Health, Runner, rules_of};
use crate::env::EnvError;
use crate::env::args::{Range, mujoco_task_args, range};
use crate::env::mujoco_env::{Model, MujocoTask};

mujoco_task_args! {
    /// `Walker2d-v5`'s keyword arguments.
    pub struct Walker2dArgs(xml_file = "walker2d_v5.xml", frame_skip = 4) {
        /// Weight of the forward velocity in the reward (negative: walk backward).
        forward_reward_weight: f64 = 1.0,
        /// Weight of the squared action in the cost.
        ctrl_cost_weight: f64 = 1e-3,
        /// Reward for each step the walker is healthy.
        healthy_reward: f64 = 1.0,
        /// End the episode when the walker is unhealthy.
        terminate_when_unhealthy: bool = true,
        /// Healthy while the torso's height is inside (strictly).
        healthy_z_range: Range = range(0.8, 2.0),
        /// Healthy while the torso's angle is inside (strictly).
        healthy_angle_range: Range = range(-1.0, 1.0),
        /// Reset noise: qpos + U(±s), qvel + U(±s).
        reset_noise_scale: f64 = 5e-3,
        /// Leave the root's x out of the observation.
        exclude_current_positions_from_observation: bool = true,
    }
}

/// The task: observation `qpos[1:] ++ clip(qvel, ±10)`; healthy while the
/// height and the angle are inside their ranges (no state range).
pub type Walker2d = Runner<Walker2dArgs>;

impl MujocoTask for Walker2d {
    const ID: &'static str = "Walker2d-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "planar biped, walk forward";
    type Args = Walker2dArgs;

    fn build(model: &Model<'_>, args: Walker2dArgs) -> Result<Self, EnvError> {
        model.require_qpos("x, z, angle", 3)?;
        let health = Health { state: None, z: args.healthy_z_range, angle: args.healthy_angle_range };
        Ok(Runner::new(rules_of!(args), health))
    }
}
