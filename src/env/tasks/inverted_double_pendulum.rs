//! `InvertedDoublePendulum-v5`: a cart balancing two stacked poles;
//! rewarded for keeping the tip high and still.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{skip, task_args};
use crate::env::mujoco::{Derived, Sim};
use crate::env::mujoco_env::{MujocoEnv, Task, add_normal, add_uniform, gate, require_len};
use crate::env::numpy::{clip, py_square};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `InvertedDoublePendulum-v5`'s keyword arguments.
    pub struct InvertedDoublePendulumArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "inverted_double_pendulum.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(5),
        /// Reward for each step not terminated.
        healthy_reward: f64 = 10.0,
        /// Reset noise: qpos + U(±s), qvel + s·N(0, 1).
        reset_noise_scale: f64 = 0.1,
    }
}

/// The task: observation `qpos[:1] ++ sin(qpos[1:]) ++ cos(qpos[1:]) ++
/// clip(qvel, ±10) ++ clip(qfrc_constraint, ±10)[:1]` (9); terminated once
/// the tip (site 0) is at height y ≤ 1; reward `alive − (0.01 x² + (y −
/// 2)²) − (1e-3 ω₁² + 5e-3 ω₂²)`.
pub struct InvertedDoublePendulum {
    args: InvertedDoublePendulumArgs,
}

impl TaskDef for InvertedDoublePendulum {
    const ID: &'static str = "InvertedDoublePendulum-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "cart with two poles, keep the tip up";
    type Args = InvertedDoublePendulumArgs;

    fn make(id: String, args: InvertedDoublePendulumArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qvel values (cart, two hinges)", sim.init_qvel.len(), 3)?;
            require_len(Self::ID, &xml, "site (the tip)", sim.site_xpos().len(), 1)?;
            Ok(InvertedDoublePendulum { args })
        })?))
    }

    fn xml_file(args: &InvertedDoublePendulumArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

impl Task for InvertedDoublePendulum {
    fn derived(&self) -> &'static [Derived] {
        &[Derived::QfrcConstraint]
    }

    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let s = self.args.reset_noise_scale;
        let qpos = add_uniform(&sim.init_qpos, s, rng);
        (qpos, add_normal(&sim.init_qvel, s, rng))
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        let qpos = sim.qpos();
        let mut obs = vec![qpos[0]];
        obs.extend(qpos[1..].iter().map(|q| q.sin()));
        obs.extend(qpos[1..].iter().map(|q| q.cos()));
        obs.extend(sim.qvel().iter().map(|&v| clip(v, -10.0, 10.0)));
        obs.push(clip(sim.qfrc_constraint()[0], -10.0, 10.0));
        obs
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], _action: &[f64], _dt: f64) -> (f64, StepInfo, bool) {
        let [x, _, y] = sim.site_xpos()[0];
        let terminated = y <= 1.0;
        let (v1, v2) = (sim.qvel()[1], sim.qvel()[2]);
        let dist_penalty = 0.01 * py_square(x) + py_square(y - 2.0);
        let vel_penalty = 1e-3 * py_square(v1) + 5e-3 * py_square(v2);
        let alive_bonus = gate(!terminated, self.args.healthy_reward);
        let reward = alive_bonus - dist_penalty - vel_penalty;
        let info = StepInfo {
            reward_survive: Some(alive_bonus),
            distance_penalty: Some(-dist_penalty),
            velocity_penalty: Some(-vel_penalty),
            ..StepInfo::default()
        };
        (reward, info, terminated)
    }
}
