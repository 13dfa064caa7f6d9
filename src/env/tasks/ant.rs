//! `Ant-v5`: a four-legged ant rewarded for walking forward (along x) and
//! for staying healthy, charged for its controls and its contact forces.

use super::{planar_info, velocity};
use crate::env::args::{BodyRef, Range, mujoco_task_args, range};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{Model, MujocoTask, QvelNoise, Task, gate, noisy_reset};
use crate::env::numpy::{Action, clip, sum_of_squares};
use crate::env::{EnvError, ResetNoise, StepInfo};

mujoco_task_args! {
    /// `Ant-v5`'s keyword arguments.
    pub struct AntArgs(xml_file = "ant.xml", frame_skip = 5) {
        /// Weight of the forward velocity in the reward.
        forward_reward_weight: f64 = 1.0,
        /// Weight of the squared action in the cost.
        ctrl_cost_weight: f64 = 0.5,
        /// Weight of the squared clipped contact forces in the cost.
        contact_cost_weight: f64 = 5e-4,
        /// Reward for each step the ant is healthy.
        healthy_reward: f64 = 1.0,
        /// The body whose x/y velocity is rewarded (index or name).
        main_body: BodyRef = BodyRef::Index(1),
        /// End the episode when the ant is unhealthy.
        terminate_when_unhealthy: bool = true,
        /// Healthy while the state is finite and the torso's height is inside (inclusive).
        healthy_z_range: Range = range(0.2, 1.0),
        /// Contact forces are clipped to this range (cost and observation).
        contact_force_range: Range = range(-1.0, 1.0),
        /// Reset noise: qpos + U(±s), qvel + s·N(0, 1).
        reset_noise_scale: f64 = 0.1,
        /// Leave the root's x and y out of the observation.
        exclude_current_positions_from_observation: bool = true,
        /// Append the clipped contact forces of every body but the world.
        include_cfrc_ext_in_observation: bool = true,
    }
}

/// The task: observation `qpos[2:] ++ qvel ++ clip(cfrc_ext[1:])` (13 + 14 +
/// 78 = 105); the reset leaves the quaternion unnormalised, as Gymnasium
/// does.
pub struct Ant {
    args: AntArgs,
    main_body: usize,
}

impl MujocoTask for Ant {
    const ID: &'static str = "Ant-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "four-legged ant, walk forward";
    type Args = AntArgs;

    fn build(model: &Model<'_>, args: AntArgs) -> Result<Self, EnvError> {
        model.require_qpos("x, y, z", 3)?;
        let main_body = model.body_ref(&args.main_body)?;
        Ok(Ant { args, main_body })
    }
}

impl Ant {
    /// `np.clip(cfrc_ext, *contact_force_range)`, every body's 6 values.
    fn clipped_forces(&self, sim: &Sim) -> Vec<f64> {
        let r = self.args.contact_force_range;
        sim.cfrc_ext().iter().flatten().map(|&f| clip(f, r.low, r.high)).collect()
    }
}

impl Task for Ant {
    fn contact_forces(&self) -> bool {
        true
    }

    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        noisy_reset(sim, self.args.reset_noise_scale, QvelNoise::Normal, rng)
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        planar_info(sim.qpos(), None)
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        let mut obs = super::positions_and_velocities(sim, self.args.exclude_current_positions_from_observation, 2, None);
        if self.args.include_cfrc_ext_in_observation {
            obs.extend_from_slice(&self.clipped_forces(sim)[6..]);
        }
        obs
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        let p = sim.xpos(self.main_body);
        [p[0], p[1]]
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: Action<'_>, dt: f64) -> (f64, StepInfo, bool) {
        let a = &self.args;
        let v = velocity(before, self.before(sim), dt);
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        let z = a.healthy_z_range;
        let healthy = qpos.iter().chain(qvel).all(|s| s.is_finite()) && z.low <= qpos[2] && qpos[2] <= z.high;
        let forward_reward = v[0] * a.forward_reward_weight;
        let healthy_reward = gate(healthy, a.healthy_reward);
        let rewards = forward_reward + healthy_reward;
        let ctrl_cost = action.ctrl_cost(a.ctrl_cost_weight);
        let forces = self.clipped_forces(sim);
        let contact_cost = a.contact_cost_weight * sum_of_squares(&forces);
        let costs = ctrl_cost + contact_cost;
        let reward = rewards - costs;
        let info = StepInfo {
            reward_forward: Some(forward_reward),
            reward_ctrl: Some(-ctrl_cost),
            reward_contact: Some(-contact_cost),
            reward_survive: Some(healthy_reward),
            ..planar_info(qpos, Some(v))
        };
        (reward, info, !healthy && a.terminate_when_unhealthy)
    }
}
