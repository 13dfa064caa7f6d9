//! `InvertedDoublePendulum-v5`: a cart balancing two stacked poles;
//! rewarded for keeping the tip high and still.

use crate::env::args::mujoco_task_args;
use crate::env::mujoco::{Derived, Sim};
use crate::env::mujoco_env::{Model, MujocoTask, QvelNoise, Task, gate, noisy_reset};
use crate::env::numpy::{Action, clip, py_square};
use crate::env::{EnvError, ResetNoise, StepInfo};

mujoco_task_args! {
    /// `InvertedDoublePendulum-v5`'s keyword arguments.
    pub struct InvertedDoublePendulumArgs(xml_file = "inverted_double_pendulum.xml", frame_skip = 5) {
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

impl MujocoTask for InvertedDoublePendulum {
    const ID: &'static str = "InvertedDoublePendulum-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "cart with two poles, keep the tip up";
    type Args = InvertedDoublePendulumArgs;

    fn build(model: &Model<'_>, args: InvertedDoublePendulumArgs) -> Result<Self, EnvError> {
        model.require_qvel("cart, two hinges", 3)?;
        model.require("site (the tip)", model.sim.site_xpos().len(), 1)?;
        Ok(InvertedDoublePendulum { args })
    }
}

impl Task for InvertedDoublePendulum {
    fn derived(&self) -> &'static [Derived] {
        &[Derived::QfrcConstraint]
    }

    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        noisy_reset(sim, self.args.reset_noise_scale, QvelNoise::Normal, rng)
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

    fn outcome(&self, sim: &Sim, _before: [f64; 2], _action: Action<'_>, _dt: f64) -> (f64, StepInfo, bool) {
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
