//! `Swimmer-v5`: a three-link swimmer in a viscous fluid, rewarded for
//! swimming forward; it never terminates.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{skip, task_args};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{MujocoEnv, Task, add_uniform, require_len};
use crate::env::numpy::{norm, sum_of_squares};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `Swimmer-v5`'s keyword arguments.
    pub struct SwimmerArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "swimmer.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(4),
        /// Weight of the forward velocity in the reward.
        forward_reward_weight: f64 = 1.0,
        /// Weight of the squared action in the cost.
        ctrl_cost_weight: f64 = 1e-4,
        /// Reset noise: qpos + U(±s), qvel + U(±s).
        reset_noise_scale: f64 = 0.1,
        /// Leave the root's x and y out of the observation.
        exclude_current_positions_from_observation: bool = true,
    }
}

/// The task: observation `qpos[2:] ++ qvel` (8), velocity from the root's
/// x and y, reward `w_f·ẋ − w_c·Σa²`.
pub struct Swimmer {
    args: SwimmerArgs,
}

impl TaskDef for Swimmer {
    const ID: &'static str = "Swimmer-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "three-link swimmer, swim forward";
    type Args = SwimmerArgs;

    fn make(id: String, args: SwimmerArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qpos values (x, y)", sim.init_qpos.len(), 2)?;
            Ok(Swimmer { args })
        })?))
    }

    fn xml_file(args: &SwimmerArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

impl Task for Swimmer {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let s = self.args.reset_noise_scale;
        let qpos = add_uniform(&sim.init_qpos, s, rng);
        (qpos, add_uniform(&sim.init_qvel, s, rng))
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        let qpos = sim.qpos();
        StepInfo {
            x_position: Some(qpos[0]),
            y_position: Some(qpos[1]),
            distance_from_origin: Some(norm(&qpos[..2])),
            ..StepInfo::default()
        }
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, self.args.exclude_current_positions_from_observation, 2, None)
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], sim.qpos()[1]]
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let after = self.before(sim);
        let x_velocity = (after[0] - before[0]) / dt;
        let y_velocity = (after[1] - before[1]) / dt;
        let forward_reward = self.args.forward_reward_weight * x_velocity;
        let ctrl_cost = self.args.ctrl_cost_weight * sum_of_squares(action);
        let reward = forward_reward - ctrl_cost;
        let info = StepInfo {
            reward_forward: Some(forward_reward),
            reward_ctrl: Some(-ctrl_cost),
            x_position: Some(after[0]),
            y_position: Some(after[1]),
            distance_from_origin: Some(norm(&after)),
            x_velocity: Some(x_velocity),
            y_velocity: Some(y_velocity),
            ..StepInfo::default()
        };
        (reward, info, false)
    }
}
