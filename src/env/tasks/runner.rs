//! Hopper's and Walker2d's shared rules: observation `qpos[1:] ++
//! clip(qvel, ±10)`, reward `w_f·ẋ + healthy·w_h − w_c·Σa²`, termination
//! when unhealthy, reset `qpos + U(±s)`, `qvel + U(±s)`. The two differ
//! only in their arguments, their model and their health check
//! ([`Health`]).

use std::marker::PhantomData;

use crate::env::args::Range;
use crate::env::mujoco::Sim;
use crate::env::mujoco_env::{QvelNoise, Task, gate, noisy_reset};
use crate::env::numpy::Action;
use crate::env::{ResetNoise, StepInfo};

/// When a planar runner is healthy: every ordinate strictly inside its
/// range.
#[derive(Debug, Clone, Copy)]
pub struct Health {
    /// Range of every value of `qpos[2:] ++ qvel` (Hopper's
    /// `healthy_state_range`; Walker2d checks none).
    pub state: Option<Range>,
    /// Range of the torso's height `qpos[1]`.
    pub z: Range,
    /// Range of the torso's angle `qpos[2]`.
    pub angle: Range,
}

impl Health {
    /// Gymnasium's `is_healthy`.
    fn check(&self, sim: &Sim) -> bool {
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        let (z, angle) = (qpos[1], qpos[2]);
        let inside = |r: Range, x: f64| r.low < x && x < r.high;
        let healthy_state = self.state.is_none_or(|s| qpos[2..].iter().chain(qvel).all(|&x| inside(s, x)));
        healthy_state && inside(self.z, z) && inside(self.angle, angle)
    }
}

/// The arguments the shared rules read, copied from Hopper's or Walker2d's
/// argument struct (the same names in both).
#[derive(Debug, Clone, Copy)]
pub struct Rules {
    /// `forward_reward_weight`.
    pub forward_reward_weight: f64,
    /// `ctrl_cost_weight`.
    pub ctrl_cost_weight: f64,
    /// `healthy_reward`.
    pub healthy_reward: f64,
    /// `terminate_when_unhealthy`.
    pub terminate_when_unhealthy: bool,
    /// `reset_noise_scale`.
    pub reset_noise_scale: f64,
    /// `exclude_current_positions_from_observation`.
    pub exclude_positions: bool,
}

/// [`Rules`] from an argument struct with Hopper's and Walker2d's field
/// names.
macro_rules! rules_of {
    ($args:expr) => {
        $crate::env::tasks::runner::Rules {
            forward_reward_weight: $args.forward_reward_weight,
            ctrl_cost_weight: $args.ctrl_cost_weight,
            healthy_reward: $args.healthy_reward,
            terminate_when_unhealthy: $args.terminate_when_unhealthy,
            reset_noise_scale: $args.reset_noise_scale,
            exclude_positions: $args.exclude_current_positions_from_observation,
        }
    };
}
pub(crate) use rules_of;

/// A planar runner; `A`, its argument struct, tells Hopper from Walker2d.
pub struct Runner<A> {
    rules: Rules,
    health: Health,
    task: PhantomData<fn() -> A>,
}

impl<A> Runner<A> {
    /// The runner with these rules and this health check.
    pub fn new(rules: Rules, health: Health) -> Self {
        Self { rules, health, task: PhantomData }
    }
}

impl<A: 'static> Task for Runner<A> {
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
        noisy_reset(sim, self.rules.reset_noise_scale, QvelNoise::Uniform, rng)
    }

    /// `x_position` and `z_distance_from_origin`.
    fn reset_info(&self, sim: &Sim) -> StepInfo {
        StepInfo { x_position: Some(sim.qpos()[0]), z_distance_from_origin: Some(sim.qpos()[1] - sim.init_qpos[1]), ..StepInfo::default() }
    }

    fn observe(&self, sim: &Sim) -> Vec<f64> {
        super::positions_and_velocities(sim, self.rules.exclude_positions, 1, Some(10.0))
    }

    fn before(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], 0.0]
    }

    fn outcome(&self, sim: &Sim, before: [f64; 2], action: Action<'_>, dt: f64) -> (f64, StepInfo, bool) {
        let r = &self.rules;
        let healthy = self.health.check(sim);
        let x_after = sim.qpos()[0];
        let x_velocity = (x_after - before[0]) / dt;
        let forward_reward = r.forward_reward_weight * x_velocity;
        let healthy_reward = gate(healthy, r.healthy_reward);
        let rewards = forward_reward + healthy_reward;
        let ctrl_cost = action.ctrl_cost(r.ctrl_cost_weight);
        let reward = rewards - ctrl_cost;
        let info = StepInfo {
            reward_forward: Some(forward_reward),
            reward_ctrl: Some(-ctrl_cost),
            reward_survive: Some(healthy_reward),
            x_velocity: Some(x_velocity),
            ..self.reset_info(sim)
        };
        (reward, info, !healthy && r.terminate_when_unhealthy)
    }
}
