//! `HumanoidStandup-v5`: the humanoid starts lying down and is rewarded
//! for raising its torso; it never terminates (the parts it shares with
//! Humanoid are in [`super::humanoid_body`]).

use super::humanoid_body::{BodyArgs, BodyObservation, HUMANOID_DERIVED, humanoid_task_args, require_free_body, with_tendons};
use crate::env::ResetNoise;
use crate::env::args::{Range, range};
use crate::env::mujoco::{Derived, Sim};
use crate::env::mujoco_env::{Model, MujocoTask, QvelNoise, Task, noisy_reset};
use crate::env::numpy::{Action, clip, sum_of_squares};
use crate::env::{EnvError, StepInfo};

humanoid_task_args! {
    /// `HumanoidStandup-v5`'s keyword arguments.
    pub struct HumanoidStandupArgs(xml_file = "humanoidstandup.xml") {
        /// Accepted as Gymnasium 1.4.0 accepts it; its reward does not use it.
        uph_cost_weight: f64 = 1.0,
        /// Weight of the squared controls in the cost.
        ctrl_cost_weight: f64 = 0.1,
        /// Weight of the squared contact forces in the cost.
        impact_cost_weight: f64 = 0.5e-6,
        /// The impact cost is clipped to this range.
        impact_cost_range: Range = range(f64::NEG_INFINITY, 10.0),
    }
}

/// The task: Humanoid's observation; reward `z / timestep − w_c·Σctrl² −
/// clip(w_i·Σcfrc_ext², range) + 1`.
pub struct HumanoidStandup {
    args: HumanoidStandupArgs,
    obs: BodyObservation,
}

impl MujocoTask for HumanoidStandup {
    const ID: &'static str = "HumanoidStandup-v5";
    const MAX_EPISODE_STEPS: usize = 1000;
    const SUMMARY: &'static str = "3D humanoid lying down, stand up";
    type Args = HumanoidStandupArgs;

    fn build(model: &Model<'_>, args: HumanoidStandupArgs) -> Result<Self, EnvError> {
        require_free_body(model)?;
        Ok(HumanoidStandup { obs: args.body_observation(), args })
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
        noisy_reset(sim, self.args.reset_noise_scale, QvelNoise::Uniform, rng)
    }

    /// `x_position`, `y_position`, `z_distance_from_origin` and the tendons.
    fn reset_info(&self, sim: &Sim) -> StepInfo {
        let qpos = sim.qpos();
        let info = StepInfo {
            x_position: Some(qpos[0]),
            y_position: Some(qpos[1]),
            z_distance_from_origin: Some(qpos[2] - sim.init_qpos[2]),
            ..StepInfo::default()
        };
        with_tendons(sim, info)
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        self.obs.observe(sim)
    }

    fn outcome(&self, sim: &Sim, _before: [f64; 2], _action: Action<'_>, _dt: f64) -> (f64, StepInfo, bool) {
        let a = &self.args;
        let uph_cost = (sim.qpos()[2] - 0.0) / sim.timestep();
        let quad_ctrl_cost = a.ctrl_cost_weight * sum_of_squares(sim.ctrl());
        let r = a.impact_cost_range;
        let quad_impact_cost = clip(a.impact_cost_weight * sum_of_squares(sim.cfrc_ext().as_flattened()), r.low, r.high);
        let reward = uph_cost - quad_ctrl_cost - quad_impact_cost + 1.0;
        let info = StepInfo {
            reward_linup: Some(uph_cost),
            reward_quadctrl: Some(-quad_ctrl_cost),
            reward_impact: Some(-quad_impact_cost),
            ..self.reset_info(sim)
        };
        (reward, info, false)
    }
}
