//! `Walker2d-v5`: a planar biped rewarded for walking forward and for
//! staying healthy (both feet with friction 0.9 in `walker2d_v5.xml`;
//! `xml_file=walker2d.xml` is v4's model).

use std::num::NonZeroUsize;

use super::hopper::runner_outcome;
use crate::env::ResetNoise;
use crate::env::args::{Range, range, skip, task_args};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{MujocoEnv, Task, add_uniform, require_len};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `Walker2d-v5`'s keyword arguments.
    pub struct Walker2dArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "walker2d_v5.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(4),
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

/// The task: observation `qpos[1:] ++ clip(qvel, ±10)`.
pub struct Walker2d {
    args: Walker2dArgs,
}

impl TaskDef for Walker2d {
    const ID: &'static str = "Walker2d-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "planar biped, walk forward";
    type Args = Walker2dArgs;

    fn make(id: String, args: Walker2dArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qpos values (x, z, angle)", sim.init_qpos.len(), 3)?;
            Ok(Walker2d { args })
        })?))
    }

    fn xml_file(args: &Walker2dArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

impl Task for Walker2d {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let s = self.args.reset_noise_scale;
        let qpos = add_uniform(&sim.init_qpos, s, rng);
        (qpos, add_uniform(&sim.init_qvel, s, rng))
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        super::hopper::runner_reset_info(sim)
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, self.args.exclude_current_positions_from_observation, 1, Some(10.0))
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], 0.0]
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let a = &self.args;
        let (z, angle) = (sim.qpos()[1], sim.qpos()[2]);
        let healthy = a.healthy_z_range.low < z
            && z < a.healthy_z_range.high
            && a.healthy_angle_range.low < angle
            && angle < a.healthy_angle_range.high;
        runner_outcome(
            sim,
            before,
            action,
            dt,
            healthy,
            [a.forward_reward_weight, a.healthy_reward, a.ctrl_cost_weight],
            a.terminate_when_unhealthy,
        )
    }
}
