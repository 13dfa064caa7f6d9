//! What every MuJoCo task shares: [`MujocoEnv`] holds the simulator, the
//! spec and the time limit and implements [`Env`]; a [`Task`] adds only its
//! observation, reward, termination and reset distribution (one file each
//! under `tasks/`).
//!
//! Every arithmetic step of a task follows Gymnasium's expression order
//! (and numpy's summation order), so that rewards agree bit for bit.

use super::args::{BodyRef, MujocoArgs, TaskArgs};
use super::model::ModelSource;
use super::mujoco::{Derived, Sim};
use super::numpy::Action;
use super::registry::TaskDef;
use super::{ActionDtype, Env, EnvError, EnvSpec, EnvState, ResetNoise, Step, StepInfo, check_action, check_qpos_qvel};

/// The rules that make a MuJoCo model a task.
pub trait Task: Send + 'static {
    /// Whether the task reads `cfrc_ext`, which costs an
    /// `mj_rnePostConstraint` per step. Gymnasium calls it for every task;
    /// it only computes derived quantities (`cacc`, `cfrc_int`,
    /// `cfrc_ext`) that no later physics step reads, so skipping it where
    /// they are not read changes no number.
    fn contact_forces(&self) -> bool {
        false
    }

    /// Derived quantities besides `xpos` and `cfrc_ext` that the
    /// observation or the next step reads (saved in [`EnvState`]).
    fn derived(&self) -> &'static [Derived] {
        &[]
    }

    /// Draws the initial `(qpos, qvel)` (the simulator has just been
    /// reset), in numpy's draw order.
    fn reset_state(&self, sim: &Sim, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>);

    /// Gymnasium's `_get_reset_info()` of the current state (empty for
    /// the tasks whose reset info is).
    fn reset_info(&self, _sim: &Sim) -> StepInfo {
        StepInfo::default()
    }

    /// The observation of the current state.
    fn observe(&self, sim: &Sim) -> Vec<f64>;

    /// What the reward needs from before the physics steps (a position).
    fn before(&self, _sim: &Sim) -> [f64; 2] {
        [0.0; 2]
    }

    /// Reward, its terms, and `terminated`, after the physics steps.
    fn outcome(&self, sim: &Sim, before: [f64; 2], action: Action<'_>, dt: f64) -> (f64, StepInfo, bool);
}

/// A MuJoCo environment: a [`Sim`] stepped by the rules of task `T`.
pub struct MujocoEnv<T: Task> {
    sim: Sim,
    task: T,
    spec: EnvSpec,
    elapsed_steps: usize,
}

impl<T: Task> MujocoEnv<T> {
    /// Loads `xml_file` and makes the task from the model (`task` may look
    /// up bodies and refuse a model that lacks them).
    ///
    /// # Errors
    /// [`EnvError::Model`] for a file that cannot be read or lacks what the
    /// task needs, [`EnvError::Mujoco`] if it does not compile.
    pub fn load(
        id: String,
        xml_file: &str,
        frame_skip: usize,
        max_episode_steps: usize,
        task: impl FnOnce(&Sim) -> Result<T, EnvError>,
    ) -> Result<Self, EnvError> {
        let task_name = id.split(':').next().unwrap_or(&id).to_owned();
        let source = ModelSource::resolve(&task_name, xml_file)?;
        let sim = Sim::from_source(&source, frame_skip)?;
        let task = task(&sim)?;
        let (action_low, action_high) = sim.ctrl_range();
        let spec = EnvSpec {
            id,
            obs_dim: task.observe(&sim).len(),
            action_low,
            action_high,
            dt: sim.dt(),
            max_episode_steps,
            nq: sim.init_qpos.len(),
            nv: sim.init_qvel.len(),
        };
        Ok(Self { sim, task, spec, elapsed_steps: 0 })
    }

    /// The simulator, for benchmarks and diagnostics.
    pub fn sim_mut(&mut self) -> &mut Sim {
        &mut self.sim
    }
}

impl<T: Task> Env for MujocoEnv<T> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset_with(&mut self, rng: &mut dyn ResetNoise) -> Vec<f64> {
        self.sim.reset_data();
        let (qpos, qvel) = self.task.reset_state(&self.sim, rng);
        self.sim.set_qpos_qvel(&qpos, &qvel);
        self.elapsed_steps = 0;
        self.task.observe(&self.sim)
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        self.step_as(action, ActionDtype::F64)
    }

    fn step_as(&mut self, action: &[f64], dtype: ActionDtype) -> Result<Step, EnvError> {
        check_action(&self.spec, action)?;
        let before = self.task.before(&self.sim);
        let unstable = self.sim.step(action, self.task.contact_forces());
        self.elapsed_steps += 1;
        let (reward, info, terminated) = self.task.outcome(&self.sim, before, Action { values: action, dtype }, self.spec.dt);
        Ok(Step {
            obs: self.task.observe(&self.sim),
            reward,
            info,
            terminated,
            truncated: self.elapsed_steps >= self.spec.max_episode_steps,
            unstable,
        })
    }

    fn observation(&self) -> Vec<f64> {
        self.task.observe(&self.sim)
    }

    fn reset_info(&self) -> StepInfo {
        self.task.reset_info(&self.sim)
    }

    fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
        (self.sim.qpos().to_vec(), self.sim.qvel().to_vec())
    }

    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
        check_qpos_qvel(&self.spec, qpos, qvel)?;
        self.sim.set_qpos_qvel(qpos, qvel);
        Ok(())
    }

    fn save_state(&self) -> EnvState {
        let (physics, derived) = self.sim.save(self.task.derived());
        EnvState { env_id: self.spec.id.clone(), elapsed_steps: self.elapsed_steps as u64, physics, derived }
    }

    fn restore_state(&mut self, state: &EnvState) -> Result<(), EnvError> {
        let env = || self.spec.id.clone();
        if state.env_id != self.spec.id {
            return Err(EnvError::StateMismatch { env: env(), reason: format!("the state is of {}", state.env_id) });
        }
        self.sim
            .restore(&state.physics, &state.derived, self.task.derived())
            .map_err(|e| EnvError::StateMismatch { env: env(), reason: e.to_string() })?;
        self.elapsed_steps = state.elapsed_steps as usize;
        Ok(())
    }

    fn sim(&self) -> Option<&Sim> {
        Some(&self.sim)
    }
}

/// numpy's `uniform(low, high)`: `low + (high - low) · U[0, 1)`.
pub(crate) fn uniform(rng: &mut dyn ResetNoise, low: f64, high: f64) -> f64 {
    low + (high - low) * rng.uniform01()
}

/// `init + U(-scale, scale)` for each component (numpy's `init +
/// uniform(-scale, scale, size=n)`: n draws, then the sums).
pub(crate) fn add_uniform(init: &[f64], scale: f64, rng: &mut dyn ResetNoise) -> Vec<f64> {
    let mut u = vec![0.0; init.len()];
    rng.fill_uniform01(&mut u);
    init.iter().zip(u).map(|(&x, u)| x + (-scale + (scale - -scale) * u)).collect()
}

/// How Gymnasium's usual reset perturbs `qvel` (`qpos` always gets
/// `U(±scale)`).
#[derive(Debug, Clone, Copy)]
pub(crate) enum QvelNoise {
    /// `qvel + U(±scale)`.
    Uniform,
    /// `qvel + scale · N(0, 1)`.
    Normal,
}

/// Gymnasium's usual `reset_model`: `init_qpos + U(±scale)`, then `init_qvel`
/// plus `noise` (in that draw order).
pub(crate) fn noisy_reset(sim: &Sim, scale: f64, noise: QvelNoise, rng: &mut dyn ResetNoise) -> (Vec<f64>, Vec<f64>) {
    let qpos = add_uniform(&sim.init_qpos, scale, rng);
    let qvel = match noise {
        QvelNoise::Uniform => add_uniform(&sim.init_qvel, scale, rng),
        QvelNoise::Normal => add_normal(&sim.init_qvel, scale, rng),
    };
    (qpos, qvel)
}

/// `init + scale · N(0, 1)` for each component.
pub(crate) fn add_normal(init: &[f64], scale: f64, rng: &mut dyn ResetNoise) -> Vec<f64> {
    let mut z = vec![0.0; init.len()];
    rng.fill_standard_normal(&mut z);
    init.iter().zip(z).map(|(&x, z)| x + scale * z).collect()
}

/// `bool * x` in Python: `x` if true, `0 * x` (which keeps the sign of x)
/// if false.
pub(crate) fn gate(flag: bool, x: f64) -> f64 {
    f64::from(u8::from(flag)) * x
}

/// A task in the registry that runs on MuJoCo: its registry constants, its
/// arguments (with [`MujocoArgs`]' model file and frame skip), and how it
/// is made from a loaded model. Every such task is a [`TaskDef`]: the
/// model is loaded, checked by [`MujocoTask::build`], and wrapped in a
/// [`MujocoEnv`].
pub trait MujocoTask: Task + Sized {
    /// Gymnasium's id, e.g. `"Hopper-v5"`.
    const ID: &'static str;
    /// Gymnasium's registered `max_episode_steps`.
    const MAX_EPISODE_STEPS: usize;
    /// A few words on the task, for listings.
    const SUMMARY: &'static str;
    /// The keyword arguments with Gymnasium's defaults.
    type Args: TaskArgs + MujocoArgs;
    /// The task on `model`, which it may refuse for lacking a body, joint or
    /// site its code reads.
    ///
    /// # Errors
    /// [`EnvError::ModelLacks`], from [`Model`]'s checks.
    fn build(model: &Model<'_>, args: Self::Args) -> Result<Self, EnvError>;
}

impl<T: MujocoTask> TaskDef for T {
    const ID: &'static str = <T as MujocoTask>::ID;
    const MAX_EPISODE_STEPS: usize = <T as MujocoTask>::MAX_EPISODE_STEPS;
    const SUMMARY: &'static str = <T as MujocoTask>::SUMMARY;
    type Args = <T as MujocoTask>::Args;

    fn make(id: String, args: Self::Args) -> Result<Box<dyn Env>, EnvError> {
        let xml = args.xml_file().to_owned();
        let steps = <T as MujocoTask>::MAX_EPISODE_STEPS;
        let env = MujocoEnv::load(id, &xml, args.frame_skip(), steps, |sim| {
            T::build(&Model { sim, task: <T as MujocoTask>::ID, xml_file: &xml }, args)
        })?;
        Ok(Box::new(env))
    }

    fn xml_file(args: &Self::Args) -> Option<&str> {
        Some(args.xml_file())
    }
}

/// A loaded model a task is being made for, with the checks that name the
/// task, the file and what is missing.
pub struct Model<'a> {
    /// The simulator, at the model's initial state.
    pub sim: &'a Sim,
    task: &'static str,
    xml_file: &'a str,
}

impl Model<'_> {
    /// The index of body `name`.
    ///
    /// # Errors
    /// [`EnvError::ModelLacks`] naming the body.
    pub fn body(&self, name: &str) -> Result<usize, EnvError> {
        self.sim.body_id(name).ok_or_else(|| self.lacks(format!("a body named `{name}`")))
    }

    /// The index of `body` (an index or a name).
    ///
    /// # Errors
    /// [`EnvError::ModelLacks`] for an index past the last body or an
    /// unknown name.
    pub fn body_ref(&self, body: &BodyRef) -> Result<usize, EnvError> {
        match body {
            BodyRef::Index(i) if *i < self.sim.nbody() => Ok(*i),
            BodyRef::Index(i) => Err(self.lacks(format!("a body {i} (it has {})", self.sim.nbody()))),
            BodyRef::Name(name) => self.body(name),
        }
    }

    /// An error unless the model has at least `n` qpos values, which the
    /// task's code indexes (`what` says which, e.g. "x, z, angle").
    ///
    /// # Errors
    /// [`EnvError::ModelLacks`].
    pub fn require_qpos(&self, what: &str, n: usize) -> Result<(), EnvError> {
        self.require(&format!("qpos values ({what})"), self.sim.init_qpos.len(), n)
    }

    /// As [`Self::require_qpos`], for qvel values.
    ///
    /// # Errors
    /// [`EnvError::ModelLacks`].
    pub fn require_qvel(&self, what: &str, n: usize) -> Result<(), EnvError> {
        self.require(&format!("qvel values ({what})"), self.sim.init_qvel.len(), n)
    }

    /// An error unless there are at least `n` entries of `what` (`got`).
    ///
    /// # Errors
    /// [`EnvError::ModelLacks`].
    pub fn require(&self, what: &str, got: usize, n: usize) -> Result<(), EnvError> {
        if got >= n { Ok(()) } else { Err(self.lacks(format!("at least {n} {what} (it has {got})"))) }
    }

    fn lacks(&self, what: String) -> EnvError {
        EnvError::ModelLacks { task: self.task.to_owned(), file: self.xml_file.to_owned(), what }
    }
}
