//! `Hopper-v5`: a planar one-legged hopper rewarded for hopping forward
//! and for staying healthy (the rules it shares with Walker2d are in
//! [`super::runner`]).

use super::runner::{Health, Runner, rules_of};
use crate::env::EnvError;
use crate::env::args::{Range, mujoco_task_args, range};
use crate::env::mujoco_env::{Model, MujocoTask};

mujoco_task_args! {
    /// `Hopper-v5`'s keyword arguments.
    pub struct HopperArgs(xml_file = "hopper.xml", frame_skip = 4) {
        /// Weight of the forward velocity in the reward.
        forward_reward_weight: f64 = 1.0,
        /// Weight of the squared action in the cost.
        ctrl_cost_weight: f64 = 1e-3,
        /// Reward for each step the hopper is healthy.
        healthy_reward: f64 = 1.0,
        /// End the episode when the hopper is unhealthy.
        terminate_when_unhealthy: bool = true,
        /// Healthy while every value of `qpos[2:] ++ qvel` is inside (strictly).
        healthy_state_range: Range = range(-100.0, 100.0),
        /// Healthy while the torso's height is inside (strictly).
        healthy_z_range: Range = range(0.7, f64::INFINITY),
        /// Healthy while the torso's angle is inside (strictly).
        healthy_angle_range: Range = range(-0.2, 0.2),
        /// Reset noise: qpos + U(±s), qvel + U(±s).
        reset_noise_scale: f64 = 5e-3,
        /// Leave the root's x out of the observation.
        exclude_current_positions_from_observation: bool = true,
    }
}

/// The task: observation `qpos[1:] ++ clip(qvel, ±10)`; healthy while the
/// state, the height and the angle are inside their ranges.
pub type Hopper = Runner<HopperArgs>;

impl MujocoTask for Hopper {
    const ID: &'static str = "Hopper-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "planar one-legged hopper, hop forward";
    type Args = HopperArgs;

    fn build(model: &Model<'_>, args: HopperArgs) -> Result<Self, EnvError> {
        model.require_qpos("x, z, angle", 3)?;
        let health = Health { state: Some(args.healthy_state_range), z: args.healthy_z_range, angle: args.healthy_angle_range };
        Ok(Runner::new(rules_of!(args), health))
    }
}
