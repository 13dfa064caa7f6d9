//! `Hopper-v5`: a planar one-legged hopper rewarded for hopping forward
//! and for staying healthy.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{Range, range, skip, task_args};
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{MujocoEnv, Task, add_uniform, gate, require_len};
use crate::env::numpy::sum_of_squares;
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `Hopper-v5`'s keyword arguments.
    pub struct HopperArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "hopper.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(4),
        /// Weight of the forward velocity in the reward.
        forward_reward_weight: f64 = 1.0,
        /// Weight of the squared action in the cost.
        ctrl_cost_weight: f64 = 1e-3,
        /// Reward for each step the hopper is healthy.
        healthy_reward: f64 = 1.0,
        /// End the episode when the hopper is unhealthy.
        terminate_when_unhealthy: bool = true,
        /// Healthy while every value of `qpos[2:] ++ qvel` is inside (strictly).
        healthy_state_range: Range = range(-100.0, 100.0),
        /// Healthy while the torso's height is inside (strictly).
        healthy_z_range: Range = range(0.7, f64::INFINITY),
        /// Healthy while the torso's angle is inside (strictly).
        healthy_angle_range: Range = range(-0.2, 0.2),
        /// Reset noise: qpos + U(±s), qvel + U(±s).
        reset_noise_scale: f64 = 5e-3,
        /// Leave the root's x out of the observation.
        exclude_current_positions_from_observation: bool = true,
    }
}

/// The task: observation `qpos[1:] ++ clip(qvel, ±10)`.
pub struct Hopper {
    args: HopperArgs,
}

impl TaskDef for Hopper {
    const ID: &'static str = "Hopper-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "planar one-legged hopper, hop forward";
    type Args = HopperArgs;

    fn make(id: String, args: HopperArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qpos values (x, z, angle)", sim.init_qpos.len(), 3)?;
            Ok(Hopper { args })
        })?))
    }

    fn xml_file(args: &HopperArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

impl Hopper {
    fn is_healthy(&self, sim: &Sim) -> bool {
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        let (z, angle) = (qpos[1], qpos[2]);
        let (s, zr, ar) = (self.args.healthy_state_range, self.args.healthy_z_range, self.args.healthy_angle_range);
        let healthy_state = qpos[2..].iter().chain(qvel).all(|&x| s.low < x && x < s.high);
        healthy_state && zr.low < z && z < zr.high && ar.low < angle && angle < ar.high
    }
}

impl Task for Hopper {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        let s = self.args.reset_noise_scale;
        let qpos = add_uniform(&sim.init_qpos, s, rng);
        (qpos, add_uniform(&sim.init_qvel, s, rng))
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        runner_reset_info(sim)
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, self.args.exclude_current_positions_from_observation, 1, Some(10.0))
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], 0.0]
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let a = &self.args;
        runner_outcome(
            sim,
            before,
            action,
            dt,
            self.is_healthy(sim),
            [a.forward_reward_weight, a.healthy_reward, a.ctrl_cost_weight],
            a.terminate_when_unhealthy,
        )
    }
}

/// Hopper's and Walker2d's reward: `w_f·ẋ + healthy·w_h − w_c·Σa²`, and
/// `terminated = !healthy && terminate`; `weights` = `[w_f, w_h, w_c]`.
pub(crate) fn runner_outcome(
    sim: &Sim,
    before: [f64; 2],
    action: &[f64],
    dt: f64,
    healthy: bool,
    weights: [f64; 3],
    terminate: bool,
) -> (f64, StepInfo, bool) {
    let [forward_weight, healthy_weight, ctrl_weight] = weights;
    let x_after = sim.qpos()[0];
    let x_velocity = (x_after - before[0]) / dt;
    let forward_reward = forward_weight * x_velocity;
    let healthy_reward = gate(healthy, healthy_weight);
    let rewards = forward_reward + healthy_reward;
    let ctrl_cost = ctrl_weight * sum_of_squares(action);
    let reward = rewards - ctrl_cost;
    let info = StepInfo {
        reward_forward: Some(forward_reward),
        reward_ctrl: Some(-ctrl_cost),
        reward_survive: Some(healthy_reward),
        x_position: Some(x_after),
        x_velocity: Some(x_velocity),
        z_distance_from_origin: Some(sim.qpos()[1] - sim.init_qpos[1]),
        ..StepInfo::default()
    };
    (reward, info, !healthy && terminate)
}

/// Gymnasium's reset info of Hopper and Walker2d: `x_position` and
/// `z_distance_from_origin`.
pub(crate) fn runner_reset_info(sim: &Sim) -> StepInfo {
    StepInfo { x_position: Some(sim.qpos()[0]), z_distance_from_origin: Some(sim.qpos()[1] - sim.init_qpos[1]), ..StepInfo::default() }
}
