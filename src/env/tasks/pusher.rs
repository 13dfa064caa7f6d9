//! `Pusher-v5`: a seven-joint arm pushing a cylinder to a goal.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{skip, task_args};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{MujocoEnv, Task, require_body, require_len, uniform};
use crate::env::numpy::{norm, sum_of_squares};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `Pusher-v5`'s keyword arguments.
    pub struct PusherArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "pusher_v5.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(5),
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

impl TaskDef for Pusher {
    const ID: &'static str = "Pusher-v5";
    const MAX_EPISODE_STEPS: usize = 100;
    const SUMMARY: &'static str = "seven-joint arm, push a cylinder to a goal";
    type Args = PusherArgs;

    fn make(id: String, args: PusherArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qpos values (7 joints, object and goal x, y)", sim.init_qpos.len(), 11)?;
            require_len(Self::ID, &xml, "qvel values", sim.init_qvel.len(), 11)?;
            let mut bodies = [0; 3];
            for (b, name) in bodies.iter_mut().zip(["tips_arm", "object", "goal"]) {
                *b = require_body(sim, Self::ID, &xml, name)?;
            }
            Ok(Pusher { bodies, args })
        })?))
    }

    fn xml_file(args: &PusherArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

fn minus(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl Task for Pusher {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let mut qpos = sim.init_qpos.clone();
        let cylinder = loop {
            let c = [uniform(rng, -0.3, 0.0), uniform(rng, -0.2, 0.2)];
            if norm(&c) > 0.17 {
                break c;
            }
        };
        let n = qpos.len();
        qpos[n - 4..n - 2].copy_from_slice(&cylinder);
        qpos[n - 2..].fill(0.0);
        let mut qvel: Vec<f64> = sim.init_qvel.iter().map(|&v| v + uniform(rng, -0.005, 0.005)).collect();
        let m = qvel.len();
        qvel[m - 4..].fill(0.0);
        (qpos, qvel)
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        let mut obs = sim.qpos()[..7].to_vec();
        obs.extend_from_slice(&sim.qvel()[..7]);
        for b in self.bodies {
            obs.extend_from_slice(&sim.xpos(b));
        }
        obs
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], action: &[f64], _dt: f64) -> (f64, StepInfo, bool) {
        let [tips, object, goal] = self.bodies.map(|b| sim.xpos(b));
        let a = &self.args;
        let reward_near = -norm(&minus(object, tips)) * a.reward_near_weight;
        let reward_dist = -norm(&minus(object, goal)) * a.reward_dist_weight;
        let reward_ctrl = -sum_of_squares(action) * a.reward_control_weight;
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
