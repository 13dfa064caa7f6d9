//! `Pendulum-v1`, Gymnasium's classic-control swing-up task, in pure Rust.
//!
//! State `[θ, θ̇]`, observation `[cos θ, sin θ, θ̇]` rounded to `f32` (as
//! Gymnasium's float32 observation), action the torque clipped to ±2,
//! reward `−(normalize(θ)² + 0.1 θ̇² + 0.001 u²)`, θ̇ clipped to ±8, dt 0.05,
//! g = 10, time limit 200 steps, reset θ ~ U(±π), θ̇ ~ U(±1). It never
//! terminates. In [`Env::qpos_qvel`] terms, qpos = `[θ]` and qvel = `[θ̇]`.

use std::f64::consts::PI;

use super::args::task_args;
use super::registry::TaskDef;
use super::{ActionDtype, Env, EnvError, EnvSpec, EnvState, ResetNoise, Step, StepInfo, check_action, check_qpos_qvel};

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f64 = 2.0;
const DT: f64 = 0.05;
const M: f64 = 1.0;
const L: f64 = 1.0;

task_args! {
    /// `Pendulum-v1`'s keyword arguments.
    pub struct PendulumArgs {
        /// Gravitational acceleration.
        g: f64 = 10.0,
    }
}

/// Gymnasium's `Pendulum-v1`.
pub struct Pendulum {
    spec: EnvSpec,
    g: f64,
    theta: f64,
    theta_dot: f64,
    elapsed_steps: usize,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self::new()
    }
}

impl Pendulum {
    /// A pendulum hanging down at rest, default arguments (call
    /// [`Env::reset`] to start).
    pub fn new() -> Self {
        Self::with_args(Self::ID.to_owned(), &PendulumArgs::default())
    }

    /// A pendulum of the (canonical) id `id` with arguments `args`.
    pub fn with_args(id: String, args: &PendulumArgs) -> Self {
        let spec = EnvSpec {
            id,
            obs_dim: 3,
            action_low: vec![-MAX_TORQUE],
            action_high: vec![MAX_TORQUE],
            dt: DT,
            max_episode_steps: <Self as TaskDef>::MAX_EPISODE_STEPS,
            nq: 1,
            nv: 1,
        };
        Self { spec, g: args.g, theta: 0.0, theta_dot: 0.0, elapsed_steps: 0 }
    }
}

impl TaskDef for Pendulum {
    const ID: &'static str = "Pendulum-v1";
    const MAX_EPISODE_STEPS: usize = 200;
    const SUMMARY: &'static str = "classic-control swing-up, pure Rust";
    type Args = PendulumArgs;

    fn make(id: String, args: PendulumArgs) -> Result<Box<dyn Env>, EnvError> {
        Ok(Box::new(Self::with_args(id, &args)))
    }
}

/// numpy's float remainder (`np.remainder`): the result has the sign of
/// the divisor.
fn py_mod(a: f64, b: f64) -> f64 {
    let m = a % b;
    if m != 0.0 { if (b < 0.0) != (m < 0.0) { m + b } else { m } } else { 0.0_f64.copysign(b) }
}

/// `((θ + π) mod 2π) − π`.
fn angle_normalize(x: f64) -> f64 {
    py_mod(x + PI, 2.0 * PI) - PI
}

impl Env for Pendulum {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset_with(&mut self, rng: &mut dyn ResetNoise) -> Vec<f64> {
        // numpy's uniform(low, high): low + (high − low)·U[0, 1), θ first.
        let mut u = [0.0; 2];
        rng.fill_uniform01(&mut u);
        self.theta = -PI + (PI - -PI) * u[0];
        self.theta_dot = -1.0 + (1.0 - -1.0) * u[1];
        self.elapsed_steps = 0;
        self.observation()
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        self.step_as(action, ActionDtype::F64)
    }

    fn step_as(&mut self, action: &[f64], dtype: ActionDtype) -> Result<Step, EnvError> {
        check_action(&self.spec, action)?;
        let (th, thdot) = (self.theta, self.theta_dot);
        // The torque's terms, `0.001 * u**2` and `3.0 / (m * l**2) * u`,
        // in the action's type: numpy keeps a float32 `u` in float32 (the
        // Python floats cast to it, `u**2` through `powf`) until it meets
        // the float64 state.
        let (u_cost, u_accel) = match dtype {
            ActionDtype::F64 => {
                let u = action[0].clamp(-MAX_TORQUE, MAX_TORQUE);
                (0.001 * u.powi(2), 3.0 / (M * L.powi(2)) * u)
            }
            ActionDtype::F32 => {
                let u = (action[0] as f32).clamp(-MAX_TORQUE as f32, MAX_TORQUE as f32);
                (f64::from(0.001f32 * u.powf(std::hint::black_box(2.0))), f64::from((3.0 / (M * L.powi(2))) as f32 * u))
            }
        };
        let costs = angle_normalize(th).powi(2) + 0.1 * thdot.powi(2) + u_cost;
        let new_thdot = thdot + (3.0 * self.g / (2.0 * L) * th.sin() + u_accel) * DT;
        let new_thdot = new_thdot.clamp(-MAX_SPEED, MAX_SPEED);
        self.theta = th + new_thdot * DT;
        self.theta_dot = new_thdot;
        self.elapsed_steps += 1;
        Ok(Step {
            obs: self.observation(),
            reward: -costs,
            info: StepInfo::default(),
            terminated: false,
            truncated: self.elapsed_steps >= self.spec.max_episode_steps,
            unstable: None,
        })
    }

    fn observation(&self) -> Vec<f64> {
        [self.theta.cos(), self.theta.sin(), self.theta_dot].iter().map(|&x| f64::from(x as f32)).collect()
    }

    fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![self.theta], vec![self.theta_dot])
    }

    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
        check_qpos_qvel(&self.spec, qpos, qvel)?;
        self.theta = qpos[0];
        self.theta_dot = qvel[0];
        Ok(())
    }

    fn save_state(&self) -> EnvState {
        EnvState {
            env_id: self.spec.id.clone(),
            elapsed_steps: self.elapsed_steps as u64,
            physics: vec![self.theta, self.theta_dot],
            derived: Vec::new(),
        }
    }

    fn restore_state(&mut self, state: &EnvState) -> Result<(), EnvError> {
        if state.env_id != self.spec.id || state.physics.len() != 2 || !state.derived.is_empty() {
            return Err(EnvError::StateMismatch {
                env: self.spec.id.clone(),
                reason: format!(
                    "expected a {} state with 2 physics values, got {} with {}",
                    self.spec.id,
                    state.env_id,
                    state.physics.len()
                ),
            });
        }
        self.theta = state.physics[0];
        self.theta_dot = state.physics[1];
        self.elapsed_steps = state.elapsed_steps as usize;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remainder_follows_numpy_sign_rules() {
        assert_eq!(py_mod(5.5, 2.0), 1.5);
        assert_eq!(py_mod(-5.5, 2.0), 0.5);
        assert_eq!(py_mod(5.5, -2.0), -0.5);
        assert_eq!(py_mod(-4.0, 2.0).to_bits(), 0.0_f64.to_bits());
        assert!((angle_normalize(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((angle_normalize(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn upright_and_still_costs_nothing() {
        let mut env = Pendulum::new();
        env.set_qpos_qvel(&[0.0], &[0.0]).unwrap();
        let step = env.step(&[0.0]).unwrap();
        assert_eq!(step.reward, 0.0);
        assert_eq!(step.obs, vec![1.0, 0.0, 0.0]);
    }

    #[test]
    fn torque_is_clipped_in_dynamics_and_cost() {
        let mut a = Pendulum::new();
        let mut b = Pendulum::new();
        a.set_qpos_qvel(&[0.3], &[0.1]).unwrap();
        b.set_qpos_qvel(&[0.3], &[0.1]).unwrap();
        assert_eq!(a.step(&[5.0]).unwrap(), b.step(&[2.0]).unwrap());
    }

    #[test]
    fn truncates_after_200_steps() {
        let mut env = Pendulum::new();
        env.reset(&mut crate::rng::from_seed(0));
        for i in 1..=200 {
            let step = env.step(&[0.0]).unwrap();
            assert_eq!(step.truncated, i == 200);
        }
    }
}
