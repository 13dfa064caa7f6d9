//! `Reacher-v5`: a two-link arm reaching for a random target in the plane.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{skip, task_args};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{MujocoEnv, Task, require_body, require_len, uniform};
use crate::env::numpy::{norm, sum_of_squares};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `Reacher-v5`'s keyword arguments.
    pub struct ReacherArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "reacher.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(2),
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

impl TaskDef for Reacher {
    const ID: &'static str = "Reacher-v5";
    const MAX_EPISODE_STEPS: usize = 50;
    const SUMMARY: &'static str = "two-link arm, reach a random target";
    type Args = ReacherArgs;

    fn make(id: String, args: ReacherArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qpos values (two joints, target x and y)", sim.init_qpos.len(), 4)?;
            let fingertip = require_body(sim, Self::ID, &xml, "fingertip")?;
            let target = require_body(sim, Self::ID, &xml, "target")?;
            Ok(Reacher { fingertip, target, args })
        })?))
    }

    fn xml_file(args: &ReacherArgs) -> Option<&str> {
        Some(&args.xml_file)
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
        let goal = loop {
            let goal = [uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2)];
            if norm(&goal) < 0.2 {
                break goal;
            }
        };
        let n = qpos.len();
        qpos[n - 2..].copy_from_slice(&goal);
        let mut qvel: Vec<f64> = sim.init_qvel.iter().map(|&v| v + uniform(rng, -0.005, 0.005)).collect();
        let m = qvel.len();
        qvel[m - 2..].fill(0.0);
        (qpos, qvel)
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

    fn outcome(&self, sim: &Sim, _before: [f64; 2], action: &[f64], _dt: f64) -> (f64, StepInfo, bool) {
        let reward_dist = -norm(&self.to_target(sim)) * self.args.reward_dist_weight;
        let reward_ctrl = -sum_of_squares(action) * self.args.reward_control_weight;
        let reward = reward_dist + reward_ctrl;
        (reward, StepInfo { reward_dist: Some(reward_dist), reward_ctrl: Some(reward_ctrl), ..StepInfo::default() }, false)
    }
}
