//! `HalfCheetah-v5`: a planar cheetah rewarded for running forward; it
//! never terminates.

use super::forward_minus_ctrl;
use crate::env::args::mujoco_task_args;
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{Model, MujocoTask, QvelNoise, Task, noisy_reset};
use crate::env::numpy::Action;
use crate::env::{EnvError, ResetNoise, StepInfo};

mujoco_task_args! {
    /// `HalfCheetah-v5`'s keyword arguments.
    pub struct HalfCheetahArgs(xml_file = "half_cheetah.xml", frame_skip = 5) {
        /// Weight of the forward velocity in the reward.
        forward_reward_weight: f64 = 1.0,
        /// Weight of the squared action in the cost.
        ctrl_cost_weight: f64 = 0.1,
        /// Reset noise: qpos + U(±s), qvel + s·N(0, 1).
        reset_noise_scale: f64 = 0.1,
        /// Leave the root's x out of the observation.
        exclude_current_positions_from_observation: bool = true,
    }
}

/// The task: observation `qpos[1:] ++ qvel`, reward `w_f·ẋ − w_c·Σa²`.
pub struct HalfCheetah {
    args: HalfCheetahArgs,
}

impl MujocoTask for HalfCheetah {
    const ID: &'static str = "HalfCheetah-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "planar cheetah, run forward";
    type Args = HalfCheetahArgs;

    fn build(model: &Model<'_>, args: HalfCheetahArgs) -> Result<Self, EnvError> {
        model.require("qpos values", model.sim.init_qpos.len(), 1)?;
        Ok(HalfCheetah { args })
    }
}

impl Task for HalfCheetah {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        noisy_reset(sim, self.args.reset_noise_scale, QvelNoise::Normal, rng)
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        StepInfo { x_position: Some(sim.qpos()[0]), ..StepInfo::default() }
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, self.args.exclude_current_positions_from_observation, 1, None)
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], 0.0]
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: Action<'_>, dt: f64) -> (f64, StepInfo, bool) {
        let x_velocity = (sim.qpos()[0] - before[0]) / dt;
        let info = StepInfo { x_velocity: Some(x_velocity), ..self.reset_info(sim) };
        let a = &self.args;
        let (reward, info) = forward_minus_ctrl([a.forward_reward_weight, a.ctrl_cost_weight], x_velocity, action, info);
        (reward, info, false)
    }
}
