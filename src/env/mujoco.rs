//! The one wrapper around a MuJoCo model and its data that every MuJoCo task
//! shares: loading, Gymnasium's `MujocoEnv` stepping rule, state get/set.

use std::collections::BTreeSet;
use std::ffi::CStr;
use std::sync::{Arc, Mutex, OnceLock};

use mujoco_rs::mujoco_c::{mj_versionString, mjtState};
use mujoco_rs::prelude::{MjData, MjLogMessage, MjModel, MjtLogLevel};

use super::EnvError;

/// The MuJoCo version mgail is pinned to (and the bindings are made for).
pub const MUJOCO_VERSION: &str = "3.17.0";

/// `mjSTATE_INTEGRATION`: everything `mj_step` reads that is not derived
/// (time, qpos, qvel, act, warm-start, ctrl, applied forces, mocap, ...).
const INTEGRATION_STATE: u32 = mjtState::mjSTATE_INTEGRATION as u32;

/// Checks that the MuJoCo library loaded at run time is the pinned version.
///
/// # Errors
/// [`EnvError::Mujoco`] naming the version found.
pub fn check_mujoco_version() -> Result<(), EnvError> {
    static FOUND: OnceLock<String> = OnceLock::new();
    let found = FOUND.get_or_init(|| {
        // SAFETY: every use of MuJoCo in mgail starts with this check (Sim::load
        // calls it), and OnceLock holds other threads until it returns, so
        // no other thread uses MuJoCo while the handler is installed.
        unsafe { mujoco_rs::prelude::set_log_handler(log_handler) };
        // SAFETY: mj_versionString returns a pointer to a static C string.
        unsafe { CStr::from_ptr(mj_versionString()) }.to_string_lossy().into_owned()
    });
    if found == MUJOCO_VERSION {
        Ok(())
    } else {
        Err(EnvError::Mujoco(format!("the loaded MuJoCo library is {found}, mgail needs {MUJOCO_VERSION} (run `cargo xtask setup`)")))
    }
}

/// MuJoCo's warnings go to standard error, each distinct one once (every
/// load of Gymnasium's half_cheetah.xml repeats a deprecation notice), and
/// not to MuJoCo's default MUJOCO_LOG.TXT in the working directory.
fn log_handler(message: &MjLogMessage) {
    static SEEN: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());
    let level = message.level();
    if (level as u32) < (MjtLogLevel::mjLOG_WARNING as u32) {
        return;
    }
    let text = message.subject().trim().to_owned();
    let first = SEEN.lock().map(|mut seen| seen.insert(text.clone())).unwrap_or(true);
    if first {
        let kind = if level == MjtLogLevel::mjLOG_WARNING { "warning" } else { "error" };
        eprintln!("MuJoCo {kind}: {text}");
    }
}

/// A MuJoCo model with its data, stepped as Gymnasium's `MujocoEnv` does.
pub struct Sim {
    data: MjData<Arc<MjModel>>,
    frame_skip: usize,
    /// `qpos` right after `mj_makeData` (the model's `qpos0`): the centre of
    /// the reset distribution, Gymnasium's `init_qpos`.
    pub init_qpos: Vec<f64>,
    /// `qvel` right after `mj_makeData` (zeros): Gymnasium's `init_qvel`.
    pub init_qvel: Vec<f64>,
}

impl Sim {
    /// Compiles the model from its XML text.
    pub fn load(xml: &str, frame_skip: usize) -> Result<Self, EnvError> {
        check_mujoco_version()?;
        let model = MjModel::from_xml_string(xml).map_err(|e| EnvError::Mujoco(format!("loading model: {e}")))?;
        let data = MjData::try_new(Arc::new(model)).map_err(|e| EnvError::Mujoco(format!("making data: {e}")))?;
        let init_qpos = data.qpos().to_vec();
        let init_qvel = data.qvel().to_vec();
        Ok(Self { data, frame_skip, init_qpos, init_qvel })
    }

    /// The compiled model.
    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// Seconds per environment step: `timestep × frame_skip`, computed as
    /// Gymnasium computes it (the same product of the same doubles).
    pub fn dt(&self) -> f64 {
        self.model().opt().timestep * self.frame_skip as f64
    }

    /// Physics steps per environment step.
    pub fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    /// Actuator control ranges as (low, high).
    pub fn ctrl_range(&self) -> (Vec<f64>, Vec<f64>) {
        let range = self.model().actuator_ctrlrange();
        (range.iter().map(|r| r[0]).collect(), range.iter().map(|r| r[1]).collect())
    }

    /// `mj_resetData`.
    pub fn reset_data(&mut self) {
        self.data.reset();
    }

    /// Gymnasium's `set_state`: writes qpos and qvel, then `mj_forward`.
    ///
    /// # Panics
    /// If the lengths are not `nq` and `nv` (the [`Env`](super::Env)
    /// implementations check them first).
    pub fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
    }

    /// Gymnasium's `do_simulation`: `ctrl ← action` (length `nu`),
    /// `frame_skip` calls of `mj_step`, then, if `contact_forces`,
    /// `mj_rnePostConstraint` (which fills `cfrc_ext`).
    pub fn step(&mut self, ctrl: &[f64], contact_forces: bool) {
        self.data.ctrl_mut().copy_from_slice(ctrl);
        for _ in 0..self.frame_skip {
            self.data.step();
        }
        if contact_forces {
            self.data.rne_post_constraint();
        }
    }

    /// Writes `ctrl` (length `nu`), for benchmarks.
    pub fn set_ctrl(&mut self, ctrl: &[f64]) {
        self.data.ctrl_mut().copy_from_slice(ctrl);
    }

    /// One bare `mj_step`, for benchmarks.
    pub fn raw_step(&mut self) {
        self.data.step();
    }

    /// Generalised positions.
    pub fn qpos(&self) -> &[f64] {
        self.data.qpos()
    }

    /// Generalised velocities.
    pub fn qvel(&self) -> &[f64] {
        self.data.qvel()
    }

    /// Cartesian position of a body frame, as of the last kinematics pass.
    pub fn xpos(&self, body: usize) -> [f64; 3] {
        self.data.xpos()[body]
    }

    /// Com-based external force on each body (6 numbers a body, world first).
    pub fn cfrc_ext(&self) -> &[[f64; 6]] {
        self.data.cfrc_ext()
    }

    /// The integration state, and the derived quantities the tasks read
    /// between steps (`xpos`, `cfrc_ext`), which `mj_setState` does not
    /// restore.
    pub fn save(&self) -> (Vec<f64>, Vec<f64>) {
        let physics = self.data.state(INTEGRATION_STATE).into_vec();
        let mut derived: Vec<f64> = self.data.xpos().iter().flatten().copied().collect();
        derived.extend(self.data.cfrc_ext().iter().flatten());
        (physics, derived)
    }

    /// Inverse of [`Sim::save`].
    pub fn restore(&mut self, physics: &[f64], derived: &[f64]) -> Result<(), String> {
        let nphysics = self.model().state_size(INTEGRATION_STATE);
        let nbody = self.data.xpos().len();
        if physics.len() != nphysics {
            return Err(format!("physics has {} values, expected {nphysics}", physics.len()));
        }
        if derived.len() != nbody * 9 {
            return Err(format!("derived has {} values, expected {}", derived.len(), nbody * 9));
        }
        self.data.set_state(physics, INTEGRATION_STATE).map_err(|e| e.to_string())?;
        let (xpos, cfrc) = derived.split_at(nbody * 3);
        for (dst, src) in self.data.xpos_mut().iter_mut().zip(xpos.chunks_exact(3)) {
            dst.copy_from_slice(src);
        }
        for (dst, src) in self.data.cfrc_ext_mut().iter_mut().zip(cfrc.chunks_exact(6)) {
            dst.copy_from_slice(src);
        }
        Ok(())
    }
}
