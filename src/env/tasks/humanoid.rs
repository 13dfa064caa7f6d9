//! `Humanoid-v5`: a 3D humanoid rewarded for walking forward (its centre
//! of mass along x) and for staying up; its observation includes the
//! bodies' inertias, velocities, actuator and contact forces (the parts it
//! shares with HumanoidStandup are in [`super::humanoid_body`]).

use super::humanoid_body::{BodyArgs, BodyObservation, HUMANOID_DERIVED, humanoid_task_args, require_free_body, with_tendons};
use super::{planar_info, velocity};
use crate::env::ResetNoise;
use crate::env::args::{Range, range};
use crate::env::mujoco::{Derived, Sim};
use crate::env::mujoco_env::{Model, MujocoTask, QvelNoise, Task, gate, noisy_reset};
use crate::env::numpy::{Action, clip, pairwise_sum, sum_of_squares};
use crate::env::{EnvError, StepInfo};

humanoid_task_args! {
    /// `Humanoid-v5`'s keyword arguments.
    pub struct HumanoidArgs(xml_file = "humanoid.xml") {
        /// Weight of the centre of mass's forward velocity in the reward.
        forward_reward_weight: f64 = 1.25,
        /// Weight of the squared controls in the cost.
        ctrl_cost_weight: f64 = 0.1,
        /// Weight of the squared contact forces in the cost.
        contact_cost_weight: f64 = 5e-7,
        /// The contact cost is clipped to this range.
        contact_cost_range: Range = range(f64::NEG_INFINITY, 10.0),
        /// Reward for each step the humanoid is healthy.
        healthy_reward: f64 = 5.0,
        /// End the episode when the humanoid is unhealthy.
        terminate_when_unhealthy: bool = true,
        /// Healthy while the torso's height is inside (strictly).
        healthy_z_range: Range = range(1.0, 2.0),
    }
}

/// The task: reward `w_f·ẋ_com + healthy·w_h − w_c·Σctrl² −
/// clip(w_k·Σcfrc_ext², range)`, healthy while z ∈ (1, 2).
pub struct Humanoid {
    args: HumanoidArgs,
    obs: BodyObservation,
}

impl MujocoTask for Humanoid {
    const ID: &'static str = "Humanoid-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "3D humanoid, walk forward";
    type Args = HumanoidArgs;

    fn build(model: &Model<'_>, args: HumanoidArgs) -> Result<Self, EnvError> {
        require_free_body(model)?;
        Ok(Humanoid { obs: args.body_observation(), args })
    }
}

/// Gymnasium's `mass_center`: `einsum("b,bj->j", body_mass, xipos) /
/// body_mass.sum()`, x and y. The einsum adds the bodies in order, one
/// product at a time; the sum is numpy's pairwise one.
fn mass_center(sim: &Sim) -> [f64; 2] {
    let mass = sim.body_mass();
    let mut num = [0.0; 3];
    for (m, x) in mass.iter().zip(sim.xipos()) {
        for j in 0..3 {
            num[j] += m * x[j];
        }
    }
    let denom = pairwise_sum(mass);
    [num[0] / denom, num[1] / denom]
}

impl Task for Humanoid {
    fn contact_forces(&self) -> bool {
        true
    }

    fn derived(&self) -> &'static [Derived] {
        HUMANOID_DERIVED
    }

    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        noisy_reset(sim, self.args.reset_noise_scale, QvelNoise::Uniform, rng)
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        with_tendons(sim, planar_info(sim.qpos(), None))
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        self.obs.observe(sim)
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        mass_center(sim)
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], _action: Action<'_>, dt: f64) -> (f64, StepInfo, bool) {
        let a = &self.args;
        let after = mass_center(sim);
        let v = velocity(before, after, dt);
        let qpos = sim.qpos();
        let healthy = a.healthy_z_range.low < qpos[2] && qpos[2] < a.healthy_z_range.high;
        let forward_reward = a.forward_reward_weight * v[0];
        let healthy_reward = gate(healthy, a.healthy_reward);
        let rewards = forward_reward + healthy_reward;
        let ctrl_cost = a.ctrl_cost_weight * sum_of_squares(sim.ctrl());
        let contact_cost = clip(
            a.contact_cost_weight * sum_of_squares(sim.cfrc_ext().as_flattened()),
            a.contact_cost_range.low,
            a.contact_cost_range.high,
        );
        let costs = ctrl_cost + contact_cost;
        let reward = rewards - costs;
        let info = StepInfo {
            reward_survive: Some(healthy_reward),
            reward_forward: Some(forward_reward),
            reward_ctrl: Some(-ctrl_cost),
            reward_contact: Some(-contact_cost),
            ..with_tendons(sim, planar_info(qpos, Some(v)))
        };
        (reward, info, !healthy && a.terminate_when_unhealthy)
    }
}
