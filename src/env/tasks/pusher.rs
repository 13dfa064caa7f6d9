//! `Pusher-v5`: a seven-joint arm pushing a cylinder to a goal.

use super::{arm_qvel, draw_point};
use crate::env::args::mujoco_task_args;
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{Model, MujocoTask, Task};
use crate::env::numpy::{Action, norm};
use crate::env::{EnvError, ResetNoise, StepInfo};

mujoco_task_args! {
    /// `Pusher-v5`'s keyword arguments.
    pub struct PusherArgs(xml_file = "pusher_v5.xml", frame_skip = 5) {
        /// Weight of the arm tip's distance to the object in the reward.
        reward_near_weight: f64 = 0.5,
        /// Weight of the object's distance to the goal in the reward.
        reward_dist_weight: f64 = 1.0,
        /// Weight of the squared action in the reward.
        reward_control_weight: f64 = 0.1,
    }
}

/// The task: observation `qpos[:7] ++ qvel[:7] ++ tips_arm ++ object ++
/// goal` (23, body positions); reward `−‖object − goal‖·w_d − Σa²·w_c −
/// ‖object − tips_arm‖·w_n`; it never terminates. The reset keeps the arm
/// at its initial pose, puts the object at x ∈ U(−0.3, 0), y ∈ U(±0.2)
/// more than 0.17 from the goal (rejection), the goal at the origin.
pub struct Pusher {
    bodies: [usize; 3],
    args: PusherArgs,
}

impl MujocoTask for Pusher {
    const ID: &'static str = "Pusher-v5";
    const MAX_EPISODE_STEPS: usize = 100;
    const SUMMARY: &'static str = "seven-joint arm, push a cylinder to a goal";
    type Args = PusherArgs;

    fn build(model: &Model<'_>, args: PusherArgs) -> Result<Self, EnvError> {
        model.require_qpos("7 joints, object and goal x, y", 11)?;
        model.require("qvel values", model.sim.init_qvel.len(), 11)?;
        let mut bodies = [0; 3];
        for (b, name) in bodies.iter_mut().zip(["tips_arm", "object", "goal"]) {
            *b = model.body(name)?;
        }
        Ok(Pusher { bodies, args })
    }
}

fn minus(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl Task for Pusher {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let mut qpos = sim.init_qpos.clone();
        let cylinder = draw_point(rng, (-0.3, 0.0), (-0.2, 0.2), |r| r > 0.17);
        let n = qpos.len();
        qpos[n - 4..n - 2].copy_from_slice(&cylinder);
        qpos[n - 2..].fill(0.0);
        (qpos, arm_qvel(sim, 4, rng))
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        let mut obs = sim.qpos()[..7].to_vec();
        obs.extend_from_slice(&sim.qvel()[..7]);
        for b in self.bodies {
            obs.extend_from_slice(&sim.xpos(b));
        }
        obs
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], action: Action<'_>, _dt: f64) -> (f64, StepInfo, bool) {
        let [tips, object, goal] = self.bodies.map(|b| sim.xpos(b));
        let a = &self.args;
        let reward_near = -norm(&minus(object, tips)) * a.reward_near_weight;
        let reward_dist = -norm(&minus(object, goal)) * a.reward_dist_weight;
        let reward_ctrl = -action.ctrl_cost(a.reward_control_weight);
        let reward = reward_dist + reward_ctrl + reward_near;
        let info = StepInfo {
            reward_dist: Some(reward_dist),
            reward_ctrl: Some(reward_ctrl),
            reward_near: Some(reward_near),
            ..StepInfo::default()
        };
        (reward, info, false)
    }
}
