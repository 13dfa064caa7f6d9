//! `Humanoid-v5`: a 3D humanoid rewarded for walking forward (its centre
//! of mass along x) and for staying up; its observation includes the
//! bodies' inertias, velocities, actuator and contact forces.

use std::num::NonZeroUsize;

use crate::env::ResetNoise;
use crate::env::args::{Range, range, skip, task_args};
use crate::env::mujoco::{Derived, Sim};
use crate::env::mujoco_env::{MujocoEnv, Task, add_uniform, gate, require_len};
use crate::env::numpy::{clip, norm, pairwise_sum, sum_of_squares};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `Humanoid-v5`'s keyword arguments.
    pub struct HumanoidArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "humanoid.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(5),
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
        /// Reset noise: qpos + U(±s), qvel + U(±s).
        reset_noise_scale: f64 = 1e-2,
        /// Leave the root's x and y out of the observation.
        exclude_current_positions_from_observation: bool = true,
        /// Append `cinert[1:]`.
        include_cinert_in_observation: bool = true,
        /// Append `cvel[1:]`.
        include_cvel_in_observation: bool = true,
        /// Append `qfrc_actuator[6:]`.
        include_qfrc_actuator_in_observation: bool = true,
        /// Append `cfrc_ext[1:]`.
        include_cfrc_ext_in_observation: bool = true,
    }
}

/// The observation switches Humanoid and HumanoidStandup share.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BodyObservation {
    pub exclude_positions: bool,
    pub cinert: bool,
    pub cvel: bool,
    pub qfrc_actuator: bool,
    pub cfrc_ext: bool,
}

impl BodyObservation {
    /// `qpos[2:] ++ qvel ++ cinert[1:] ++ cvel[1:] ++ qfrc_actuator[6:] ++
    /// cfrc_ext[1:]`, each part where switched on (45 + 130 + 78 + 17 + 78 =
    /// 348 for humanoid.xml with every part).
    pub fn observe(&self, sim: &Sim) -> Vec<f64> {
        let mut obs = super::positions_and_velocities(sim, self.exclude_positions, 2, None);
        if self.cinert {
            obs.extend(sim.cinert()[1..].iter().flatten());
        }
        if self.cvel {
            obs.extend(sim.cvel()[1..].iter().flatten());
        }
        if self.qfrc_actuator {
            obs.extend_from_slice(&sim.qfrc_actuator()[6..]);
        }
        if self.cfrc_ext {
            obs.extend(sim.cfrc_ext()[1..].iter().flatten());
        }
        obs
    }
}

/// What the humanoids' observations and rewards read of the last step.
pub(crate) const HUMANOID_DERIVED: &[Derived] = &[Derived::Xipos, Derived::Cinert, Derived::Cvel, Derived::QfrcActuator];

/// The task: reward `w_f·ẋ_com + healthy·w_h − w_c·Σctrl² −
/// clip(w_k·Σcfrc_ext², range)`, healthy while z ∈ (1, 2).
pub struct Humanoid {
    args: HumanoidArgs,
    obs: BodyObservation,
}

impl TaskDef for Humanoid {
    const ID: &'static str = "Humanoid-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "3D humanoid, walk forward";
    type Args = HumanoidArgs;

    fn make(id: String, args: HumanoidArgs) -> Result<Box<dyn Env>, EnvError> {
        let (xml, skip) = (args.xml_file.clone(), args.frame_skip.get());
        Ok(Box::new(MujocoEnv::load(id, &xml, skip, Self::MAX_EPISODE_STEPS, |sim| {
            require_len(Self::ID, &xml, "qvel values (a free joint)", sim.init_qvel.len(), 6)?;
            require_len(Self::ID, &xml, "qpos values (x, y, z)", sim.init_qpos.len(), 3)?;
            let obs = BodyObservation {
                exclude_positions: args.exclude_current_positions_from_observation,
                cinert: args.include_cinert_in_observation,
                cvel: args.include_cvel_in_observation,
                qfrc_actuator: args.include_qfrc_actuator_in_observation,
                cfrc_ext: args.include_cfrc_ext_in_observation,
            };
            Ok(Humanoid { args, obs })
        })?))
    }

    fn xml_file(args: &HumanoidArgs) -> Option<&str> {
        Some(&args.xml_file)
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
        let s = self.args.reset_noise_scale;
        let qpos = add_uniform(&sim.init_qpos, s, rng);
        (qpos, add_uniform(&sim.init_qvel, s, rng))
    }

    fn reset_info(&self, sim: &Sim) -> StepInfo {
        let qpos = sim.qpos();
        StepInfo {
            x_position: Some(qpos[0]),
            y_position: Some(qpos[1]),
            tendon_length: Some(sim.ten_length().to_vec()),
            tendon_velocity: Some(sim.ten_velocity().to_vec()),
            distance_from_origin: Some(norm(&qpos[..2])),
            ..StepInfo::default()
        }
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        self.obs.observe(sim)
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        mass_center(sim)
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], _action: &[f64], dt: f64) -> (f64, StepInfo, bool) {
        let a = &self.args;
        let after = mass_center(sim);
        let x_velocity = (after[0] - before[0]) / dt;
        let y_velocity = (after[1] - before[1]) / dt;
        let qpos = sim.qpos();
        let healthy = a.healthy_z_range.low < qpos[2] && qpos[2] < a.healthy_z_range.high;
        let forward_reward = a.forward_reward_weight * x_velocity;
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
            x_position: Some(qpos[0]),
            y_position: Some(qpos[1]),
            tendon_length: Some(sim.ten_length().to_vec()),
            tendon_velocity: Some(sim.ten_velocity().to_vec()),
            distance_from_origin: Some(norm(&qpos[..2])),
            x_velocity: Some(x_velocity),
            y_velocity: Some(y_velocity),
            ..StepInfo::default()
        };
        (reward, info, !healthy && a.terminate_when_unhealthy)
    }
}
