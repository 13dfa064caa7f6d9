//! `Swimmer-v5`: a three-link swimmer in a viscous fluid, rewarded for
//! swimming forward; it never terminates.

use super::{forward_minus_ctrl, planar_info, velocity};
use crate::env::args::mujoco_task_args;
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{Model, MujocoTask, QvelNoise, Task, noisy_reset};
use crate::env::numpy::Action;
use crate::env::{EnvError, ResetNoise, StepInfo};

mujoco_task_args! {
    /// `Swimmer-v5`'s keyword arguments.
    pub struct SwimmerArgs(xml_file = "swimmer.xml", frame_skip = 4) {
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

impl MujocoTask for Swimmer {
    const ID: &'static str = "Swimmer-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "three-link swimmer, swim forward";
    type Args = SwimmerArgs;

    fn build(model: &Model<'_>, args: SwimmerArgs) -> Result<Self, EnvError> {
        model.require_qpos("x, y", 2)?;
        Ok(Swimmer { args })
    }
}

impl Task for Swimmer {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        noisy_reset(sim, self.args.reset_noise_scale, QvelNoise::Uniform, rng)
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        planar_info(sim.qpos(), None)
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, self.args.exclude_current_positions_from_observation, 2, None)
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], sim.qpos()[1]]
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: Action<'_>, dt: f64) -> (f64, StepInfo, bool) {
        let v = velocity(before, self.before(sim), dt);
        let a = &self.args;
        let (reward, info) =
            forward_minus_ctrl([a.forward_reward_weight, a.ctrl_cost_weight], v[0], action, planar_info(sim.qpos(), Some(v)));
        (reward, info, false)
    }
}
