//! `HalfCheetah-v5`: a planar cheetah rewarded for running forward; it
//! never terminates.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{skip, task_args};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{MujocoEnv, Task, add_normal, add_uniform, require_len};
use crate::env::numpy::sum_of_squares;
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `HalfCheetah-v5`'s keyword arguments.
    pub struct HalfCheetahArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "half_cheetah.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(5),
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

impl TaskDef for HalfCheetah {
    const ID: &'static str = "HalfCheetah-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "planar cheetah, run forward";
    type Args = HalfCheetahArgs;

    fn make(id: String, args: HalfCheetahArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qpos values", sim.init_qpos.len(), 1)?;
            Ok(HalfCheetah { args })
        })?))
    }

    fn xml_file(args: &HalfCheetahArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

impl Task for HalfCheetah {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let s = self.args.reset_noise_scale;
        let qpos = add_uniform(&sim.init_qpos, s, rng);
        (qpos, add_normal(&sim.init_qvel, s, rng))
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

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let x_after = sim.qpos()[0];
        let x_velocity = (x_after - before[0]) / dt;
        let forward_reward = self.args.forward_reward_weight * x_velocity;
        let ctrl_cost = self.args.ctrl_cost_weight * sum_of_squares(action);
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
