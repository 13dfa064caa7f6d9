//! `HumanoidStandup-v5`: the humanoid starts lying down and is rewarded
//! for raising its torso; it never terminates.

use std::num::NonZeroUsize;

use super::humanoid::{BodyObservation, HUMANOID_DERIVED};
use crate::env::ResetNoise;
use crate::env::args::{Range, range, skip, task_args};
use crate::env::mujoco::{Derived, Sim};
use crate::env::mujoco_env::{MujocoEnv, Task, add_uniform, require_len};
use crate::env::numpy::{clip, sum_of_squares};
use crate::env::registry::TaskDef;
use crate::env::{Env, EnvError, StepInfo};

task_args! {
    /// `HumanoidStandup-v5`'s keyword arguments.
    pub struct HumanoidStandupArgs {
        /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
        xml_file: String = "humanoidstandup.xml".into(),
        /// Physics steps per environment step.
        frame_skip: NonZeroUsize = skip(5),
        /// Accepted as Gymnasium 1.4.0 accepts it; its reward does not use it.
        uph_cost_weight: f64 = 1.0,
        /// Weight of the squared controls in the cost.
        ctrl_cost_weight: f64 = 0.1,
        /// Weight of the squared contact forces in the cost.
        impact_cost_weight: f64 = 0.5e-6,
        /// The impact cost is clipped to this range.
        impact_cost_range: Range = range(f64::NEG_INFINITY, 10.0),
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

/// The task: Humanoid's observation; reward `z / timestep − w_c·Σctrl² −
/// clip(w_i·Σcfrc_ext², range) + 1`.
pub struct HumanoidStandup {
    args: HumanoidStandupArgs,
    obs: BodyObservation,
}

impl TaskDef for HumanoidStandup {
    const ID: &'static str = "HumanoidStandup-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "3D humanoid lying down, stand up";
    type Args = HumanoidStandupArgs;

    fn make(id: String, args: HumanoidStandupArgs) -> Result<Box<dyn Env>, EnvError> {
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
            Ok(HumanoidStandup { args, obs })
        })?))
    }

    fn xml_file(args: &HumanoidStandupArgs) -> Option<&str> {
        Some(&args.xml_file)
    }
}

impl Task for HumanoidStandup {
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
            z_distance_from_origin: Some(qpos[2] - sim.init_qpos[2]),
            tendon_length: Some(sim.ten_length().to_vec()),
            tendon_velocity: Some(sim.ten_velocity().to_vec()),
            ..StepInfo::default()
        }
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        self.obs.observe(sim)
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], _action: &[f64], _dt: f64) -> (f64, StepInfo, bool) {
        let a = &self.args;
        let qpos = sim.qpos();
        let uph_cost = (qpos[2] - 0.0) / sim.timestep();
        let quad_ctrl_cost = a.ctrl_cost_weight * sum_of_squares(sim.ctrl());
        let r = a.impact_cost_range;
        let quad_impact_cost = clip(a.impact_cost_weight * sum_of_squares(sim.cfrc_ext().as_flattened()), r.low, r.high);
        let reward = uph_cost - quad_ctrl_cost - quad_impact_cost + 1.0;
        let info = StepInfo {
            x_position: Some(qpos[0]),
            y_position: Some(qpos[1]),
            z_distance_from_origin: Some(qpos[2] - sim.init_qpos[2]),
            tendon_length: Some(sim.ten_length().to_vec()),
            tendon_velocity: Some(sim.ten_velocity().to_vec()),
            reward_linup: Some(uph_cost),
            reward_quadctrl: Some(-quad_ctrl_cost),
            reward_impact: Some(-quad_impact_cost),
            ..StepInfo::default()
        };
        (reward, info, false)
    }
}
