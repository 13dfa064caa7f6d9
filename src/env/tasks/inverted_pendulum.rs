//! `InvertedPendulum-v5`: a cart balancing a pole; reward 1 per step while
//! the pole stays within ±0.2 rad.

use crate::env::args::mujoco_task_args;
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{Model, MujocoTask, QvelNoise, Task, noisy_reset};
use crate::env::numpy::Action;
use crate::env::{EnvError, ResetNoise, StepInfo};

mujoco_task_args! {
    /// `InvertedPendulum-v5`'s keyword arguments.
    pub struct InvertedPendulumArgs(xml_file = "inverted_pendulum.xml", frame_skip = 2) {
        /// Reset noise: qpos + U(±s), qvel + U(±s).
        reset_noise_scale: f64 = 0.01,
    }
}

/// The task: observation `qpos ++ qvel` (4); terminated once the
/// observation is not finite or `|obs[1]|` (the pole's angle) > 0.2; reward
/// `1` while not terminated, else `0`.
pub struct InvertedPendulum {
    args: InvertedPendulumArgs,
}

impl MujocoTask for InvertedPendulum {
    const ID: &'static str = "InvertedPendulum-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "cart-pole, keep the pole up";
    type Args = InvertedPendulumArgs;

    fn build(model: &Model<'_>, args: InvertedPendulumArgs) -> Result<Self, EnvError> {
        model.require_qpos("cart, pole", 2)?;
        Ok(InvertedPendulum { args })
    }
}

impl Task for InvertedPendulum {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        noisy_reset(sim, self.args.reset_noise_scale, QvelNoise::Uniform, rng)
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, false, 0, None)
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], _action: Action<'_>, _dt: f64) -> (f64, StepInfo, bool) {
        let obs = self.observe(sim);
        let terminated = !obs.iter().all(|x| x.is_finite()) || obs[1].abs() > 0.2;
        let reward = if terminated { 0.0 } else { 1.0 };
        (reward, StepInfo { reward_survive: Some(reward), ..StepInfo::default() }, terminated)
    }
}
