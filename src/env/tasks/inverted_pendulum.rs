//! `InvertedPendulum-v5`: a cart balancing a pole; reward 1 per step while
//! the pole stays within ±0.2 rad.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{skip, task_args};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{MujocoEnv, Task, add_uniform, require_len};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `InvertedPendulum-v5`'s keyword arguments.
    pub struct InvertedPendulumArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "inverted_pendulum.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(2),
        /// Reset noise: qpos + U(±s), qvel + U(±s).
        reset_noise_scale: f64 = 0.01,
    }
}

/// The task: observation `qpos ++ qvel` (4); terminated once the
/// observation is not finite or |obs[1]| (the pole's angle) > 0.2; reward
/// `1` while not terminated, else `0`.
pub struct InvertedPendulum {
    args: InvertedPendulumArgs,
}

impl TaskDef for InvertedPendulum {
    const ID: &'static str = "InvertedPendulum-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "cart-pole, keep the pole up";
    type Args = InvertedPendulumArgs;

    fn make(id: String, args: InvertedPendulumArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qpos values (cart, pole)", sim.init_qpos.len(), 2)?;
            Ok(InvertedPendulum { args })
        })?))
    }

    fn xml_file(args: &InvertedPendulumArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

impl Task for InvertedPendulum {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let s = self.args.reset_noise_scale;
        let qpos = add_uniform(&sim.init_qpos, s, rng);
        (qpos, add_uniform(&sim.init_qvel, s, rng))
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, false, 0, None)
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], _action: &[f64], _dt: f64) -> (f64, StepInfo, bool) {
        let obs = self.observe(sim);
        let terminated = !obs.iter().all(|x| x.is_finite()) || obs[1].abs() > 0.2;
        let reward = if terminated { 0.0 } else { 1.0 };
        (reward, StepInfo { reward_survive: Some(reward), ..StepInfo::default() }, terminated)
    }
}
