//! What Humanoid and HumanoidStandup share: the model's requirements, the
//! body observation with its switches, the derived quantities it reads,
//! and the tendon terms of the step info.

use crate::env::EnvError;
use crate::env::StepInfo;
use crate::env::mujoco::{Derived, Sim};
use crate::env::mujoco_env::Model;

/// The observation switches Humanoid and HumanoidStandup share.
#[derive(Debug, Clone, Copy)]
pub struct BodyObservation {
    /// `exclude_current_positions_from_observation`.
    pub exclude_positions: bool,
    /// `include_cinert_in_observation`.
    pub cinert: bool,
    /// `include_cvel_in_observation`.
    pub cvel: bool,
    /// `include_qfrc_actuator_in_observation`.
    pub qfrc_actuator: bool,
    /// `include_cfrc_ext_in_observation`.
    pub cfrc_ext: bool,
}

/// What `humanoid_task_args!` adds to a humanoid's arguments.
pub trait BodyArgs {
    /// The observation switches.
    fn body_observation(&self) -> BodyObservation;
    /// `reset_noise_scale`: qpos + U(±s), qvel + U(±s).
    fn reset_noise_scale(&self) -> f64;
}

/// [`mujoco_task_args!`](crate::env::args::mujoco_task_args) for a humanoid:
/// the task's own arguments, then the reset noise and the observation
/// switches both humanoids take (Gymnasium's order), and [`BodyArgs`].
macro_rules! humanoid_task_args {
    ($(#[$meta:meta])* pub struct $name:ident (xml_file = $xml:literal) { $($fields:tt)* }) => {
        $crate::env::args::mujoco_task_args! {
            $(#[$meta])*
            pub struct $name(xml_file = $xml, frame_skip = 5) {
                $($fields)*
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

        impl $crate::env::tasks::humanoid_body::BodyArgs for $name {
            fn body_observation(&self) -> $crate::env::tasks::humanoid_body::BodyObservation {
                $crate::env::tasks::humanoid_body::BodyObservation {
                    exclude_positions: self.exclude_current_positions_from_observation,
                    cinert: self.include_cinert_in_observation,
                    cvel: self.include_cvel_in_observation,
                    qfrc_actuator: self.include_qfrc_actuator_in_observation,
                    cfrc_ext: self.include_cfrc_ext_in_observation,
                }
            }
            fn reset_noise_scale(&self) -> f64 {
                self.reset_noise_scale
            }
        }
    };
}
pub(crate) use humanoid_task_args;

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

/// The humanoids' code reads a free joint's 6 velocities and x, y, z.
///
/// # Errors
/// [`EnvError::ModelLacks`].
pub(crate) fn require_free_body(model: &Model<'_>) -> Result<(), EnvError> {
    model.require_qvel("a free joint", 6)?;
    model.require_qpos("x, y, z", 3)
}

/// `info` with `tendon_length` and `tendon_velocity`, which both humanoids'
/// step info carry.
pub(crate) fn with_tendons(sim: &Sim, info: StepInfo) -> StepInfo {
    StepInfo { tendon_length: Some(sim.ten_length().to_vec()), tendon_velocity: Some(sim.ten_velocity().to_vec()), ..info }
}
