//! `Reacher-v5`: a two-link arm reaching for a random target in the plane.

use super::{arm_qvel, draw_point};
use crate::env::args::mujoco_task_args;
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{Model, MujocoTask, Task, uniform};
use crate::env::numpy::{Action, norm};
use crate::env::{EnvError, ResetNoise, StepInfo};

mujoco_task_args! {
    /// `Reacher-v5`'s keyword arguments.
    pub struct ReacherArgs(xml_file = "reacher.xml", frame_skip = 2) {
        /// Weight of the fingertip's distance to the target in the reward.
        reward_dist_weight: f64 = 1.0,
        /// Weight of the squared action in the reward.
        reward_control_weight: f64 = 1.0,
    }
}

/// The task: observation `cos(qpos[:2]) ++ sin(qpos[:2]) ++ qpos[2:] ++
/// qvel[:2] ++ (fingertip − target)[:2]` (10); reward `−‖fingertip −
/// target‖·w_d − Σa²·w_c`; it never terminates. The reset puts the target
/// (the last two qpos) uniformly in the disc of radius 0.2 by rejection.
pub struct Reacher {
    fingertip: usize,
    target: usize,
    args: ReacherArgs,
}

impl MujocoTask for Reacher {
    const ID: &'static str = "Reacher-v5";
    const MAX_EPISODE_STEPS: usize = 50;
    const SUMMARY: &'static str = "two-link arm, reach a random target";
    type Args = ReacherArgs;

    fn build(model: &Model<'_>, args: ReacherArgs) -> Result<Self, EnvError> {
        model.require_qpos("two joints, target x and y", 4)?;
        Ok(Reacher { fingertip: model.body("fingertip")?, target: model.body("target")?, args })
    }
}

impl Reacher {
    fn to_target(&self, sim: &Sim) -> [f64; 3] {
        let (f, t) = (sim.xpos(self.fingertip), sim.xpos(self.target));
        [f[0] - t[0], f[1] - t[1], f[2] - t[2]]
    }
}

impl Task for Reacher {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let mut qpos: Vec<f64> = sim.init_qpos.iter().map(|&q| uniform(rng, -0.1, 0.1) + q).collect();
        let goal = draw_point(rng, (-0.2, 0.2), (-0.2, 0.2), |r| r < 0.2);
        let n = qpos.len();
        qpos[n - 2..].copy_from_slice(&goal);
        (qpos, arm_qvel(sim, 2, rng))
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        let mut obs: Vec<f64> = qpos[..2].iter().map(|q| q.cos()).collect();
        obs.extend(qpos[..2].iter().map(|q| q.sin()));
        obs.extend_from_slice(&qpos[2..]);
        obs.extend_from_slice(&qvel[..2]);
        obs.extend_from_slice(&self.to_target(sim)[..2]);
        obs
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], action: Action<'_>, _dt: f64) -> (f64, StepInfo, bool) {
        let reward_dist = -norm(&self.to_target(sim)) * self.args.reward_dist_weight;
        let reward_ctrl = -action.ctrl_cost(self.args.reward_control_weight);
        let reward = reward_dist + reward_ctrl;
        (reward, StepInfo { reward_dist: Some(reward_dist), reward_ctrl: Some(reward_ctrl), ..StepInfo::default() }, false)
    }
}
