//! What makes a step unusable for learning, and the strict check that
//! mgail's own loops (rollouts, evaluation, collection, `env replay`) run
//! on every step.
//!
//! [`Env::step`](super::Env::step) behaves as Gymnasium does: it returns a
//! non-finite reward as it is, and when MuJoCo finds a diverged state it
//! resets the simulation (MuJoCo's `mj_checkPos`/`mj_checkVel`/
//! `mj_checkAcc`) and the step continues from there. The step then carries
//! an [`Instability`] in [`Step::unstable`], so that a Gymnasium-style
//! caller can see it. [`check_step`] turns both into an error naming the
//! environment, the step and the value, so that no run learns from (or
//! writes) a NaN, an infinity or a silently reset episode.

use super::{EnvError, Step};

/// MuJoCo's `mjMAXVAL`: a position, velocity, acceleration or control
/// beyond ±this (or NaN) is "bad", and a step meeting one resets the
/// simulation (or, for a control, zeroes all controls).
pub const MUJOCO_MAX_VALUE: f64 = 1e10;

/// Which of MuJoCo's state checks fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// `mjWARN_BADQPOS`: a position; the simulation was reset.
    Qpos,
    /// `mjWARN_BADQVEL`: a velocity; the simulation was reset.
    Qvel,
    /// `mjWARN_BADQACC`: an acceleration; the simulation was reset.
    Qacc,
    /// `mjWARN_BADCTRL`: a control; all controls were set to 0.
    Ctrl,
}

/// MuJoCo found a NaN, an infinity or a value beyond
/// [`MUJOCO_MAX_VALUE`] during a step, and changed the simulation to go on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Instability {
    /// The checked quantity.
    pub quantity: Quantity,
    /// The degree of freedom (or actuator, for [`Quantity::Ctrl`]) MuJoCo
    /// names (its warning's `lastinfo`).
    pub index: usize,
}

impl std::fmt::Display for Instability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (what, at, done) = match self.quantity {
            Quantity::Qpos => ("qpos", "DOF", "reset the simulation"),
            Quantity::Qvel => ("qvel", "DOF", "reset the simulation"),
            Quantity::Qacc => ("qacc", "DOF", "reset the simulation"),
            Quantity::Ctrl => ("ctrl", "actuator", "set every control to 0"),
        };
        write!(
            f,
            "the physics diverged: MuJoCo found a NaN, infinite or huge (beyond ±{MUJOCO_MAX_VALUE:e}) value in {what} at {at} {} and {done}",
            self.index
        )
    }
}

/// Why a step cannot be learned from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepProblem {
    /// The reward is NaN or infinite.
    #[error("the reward is not finite ({0})")]
    Reward(f64),
    /// An observation component is NaN or infinite.
    #[error("observation component {index} is not finite ({value})")]
    Observation {
        /// The component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// MuJoCo changed the simulation mid-step (see [`Instability`]).
    #[error("{0}")]
    Unstable(Instability),
}

/// Checks a step that is step `step` (1-based) of an episode of `env`: no
/// [`Instability`], a finite reward, a finite observation.
///
/// # Errors
/// [`EnvError::BadStep`] naming the environment, the step and the problem
/// (the instability first: after a reset the values are finite but wrong).
pub fn check_step(env: &str, step: usize, outcome: &Step) -> Result<(), EnvError> {
    let bad = |problem| Err(EnvError::BadStep { env: env.to_owned(), step, problem });
    if let Some(instability) = outcome.unstable {
        return bad(StepProblem::Unstable(instability));
    }
    if !outcome.reward.is_finite() {
        return bad(StepProblem::Reward(outcome.reward));
    }
    if let Some((index, &value)) = outcome.obs.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return bad(StepProblem::Observation { index, value });
    }
    Ok(())
}

/// Checks positions and velocities given to a MuJoCo task against
/// [`MUJOCO_MAX_VALUE`]: MuJoCo would reset the simulation at the next
/// step from such a state.
///
/// # Errors
/// [`EnvError::StateBeyondMujocoMax`] naming the field and component.
pub fn check_mujoco_state(env: &str, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
    for (field, values) in [("qpos", qpos), ("qvel", qvel)] {
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, x)| x.abs() > MUJOCO_MAX_VALUE) {
            return Err(EnvError::StateBeyondMujocoMax { env: env.to_owned(), field, index, value });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::make;
    use crate::rng;

    /// A velocity of 1e9 (below MuJoCo's bound, so not refused on input)
    /// makes Hopper's accelerations blow up: MuJoCo resets, the step says
    /// so, and the check names the step and the quantity.
    #[test]
    fn a_diverged_mujoco_step_is_marked_and_refused() {
        let mut env = make("Hopper-v5").unwrap();
        env.reset(&mut rng::from_seed(0));
        let (qpos, mut qvel) = env.qpos_qvel();
        let step = env.step(&[0.0; 3]).unwrap();
        assert_eq!(step.unstable, None);
        check_step("Hopper-v5", 1, &step).unwrap();
        qvel[2] = 1e9;
        env.set_qpos_qvel(&qpos, &qvel).unwrap();
        let step = env.step(&[0.0; 3]).unwrap();
        assert_eq!(step.unstable.map(|u| u.quantity), Some(Quantity::Qacc));
        let err = check_step("Hopper-v5", 2, &step).unwrap_err().to_string();
        assert!(err.starts_with("Hopper-v5: step 2 of the episode: the physics diverged") && err.contains("qacc at DOF"), "{err}");
        // The next step is clean again (the counters are compared per step).
        assert_eq!(env.step(&[0.0; 3]).unwrap().unstable, None);
    }

    #[test]
    fn non_finite_rewards_and_observations_are_refused() {
        let mut env = make("Hopper-v5:ctrl_cost_weight=1e308").unwrap();
        env.reset(&mut rng::from_seed(0));
        let step = env.step(&[2.0, 0.0, 0.0]).unwrap();
        assert_eq!(step.reward, f64::NEG_INFINITY, "Gymnasium's arithmetic: the step itself goes on");
        let err = check_step("H", 7, &step).unwrap_err().to_string();
        assert_eq!(err, "H: step 7 of the episode: the reward is not finite (-inf)");
        let mut step = env.step(&[0.0; 3]).unwrap();
        step.obs[4] = f64::NAN;
        let err = check_step("H", 8, &step).unwrap_err().to_string();
        assert_eq!(err, "H: step 8 of the episode: observation component 4 is not finite (NaN)");
    }

    #[test]
    fn states_beyond_mujocos_bound_are_named() {
        assert!(check_mujoco_state("H", &[1e10, -1e10], &[0.0]).is_ok());
        let err = check_mujoco_state("H", &[0.0], &[0.0, -1e300]).unwrap_err().to_string();
        assert!(err.starts_with("H: qvel[1] = -1e+300 is beyond"), "{err}");
    }
}
