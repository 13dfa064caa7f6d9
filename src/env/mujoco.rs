//! The one wrapper around a MuJoCo model and its data that every MuJoCo task
//! shares: loading, Gymnasium's `MujocoEnv` stepping rule, state get/set.

use std::collections::BTreeSet;
use std::ffi::CStr;
use std::sync::{Arc, Mutex, OnceLock};

use mujoco_rs::mujoco_c::{_mjtObjBase, mj_versionString, mjtState, mjtWarning};
use mujoco_rs::prelude::{MjData, MjLogMessage, MjModel, MjtLogLevel};

use super::EnvError;
use super::check::{Instability, Quantity};
use super::model::ModelSource;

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
    ///
    /// # Errors
    /// [`EnvError::Mujoco`] if the library is not the pinned version or the
    /// model does not compile.
    pub fn load(xml: &str, frame_skip: usize) -> Result<Self, EnvError> {
        check_mujoco_version()?;
        let model = MjModel::from_xml_string(xml).map_err(|e| EnvError::Mujoco(format!("loading model: {e}")))?;
        Self::with_model(Arc::new(model), frame_skip)
    }

    /// Compiles a resolved `xml_file`: a user's file from its path, so
    /// that its includes and meshes resolve next to it.
    ///
    /// # Errors
    /// As [`Sim::load`], the message naming the file.
    pub fn from_source(source: &ModelSource, frame_skip: usize) -> Result<Self, EnvError> {
        check_mujoco_version()?;
        let model = match &source.path {
            Some(path) => MjModel::from_xml(path),
            None => MjModel::from_xml_string(&source.xml),
        }
        .map_err(|e| EnvError::Mujoco(format!("loading {}: {e}", source.given)))?;
        Self::with_model(Arc::new(model), frame_skip)
    }

    fn with_model(model: Arc<MjModel>, frame_skip: usize) -> Result<Self, EnvError> {
        let data = MjData::try_new(model).map_err(|e| EnvError::Mujoco(format!("making data: {e}")))?;
        let init_qpos = data.qpos().to_vec();
        let init_qvel = data.qvel().to_vec();
        Ok(Self { data, frame_skip, init_qpos, init_qvel })
    }

    /// A second simulator on the same compiled model, in its initial state
    /// (for benchmarks that replay the same physics bare).
    pub fn twin(&self) -> Self {
        let mut data = self.data.clone();
        data.reset();
        Self { data, frame_skip: self.frame_skip, init_qpos: self.init_qpos.clone(), init_qvel: self.init_qvel.clone() }
    }

    /// The index of the body named `name`.
    pub fn body_id(&self, name: &str) -> Option<usize> {
        self.model().name_to_id(_mjtObjBase::mjOBJ_BODY, name)
    }

    /// Number of bodies, the world (body 0) included.
    pub fn nbody(&self) -> usize {
        self.data.xpos().len()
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
    ///
    /// Returns the first of MuJoCo's bad-value checks (positions,
    /// velocities, controls, accelerations) that fired during these
    /// physics steps, if any (see `Sim::take_instability`).
    pub fn step(&mut self, ctrl: &[f64], contact_forces: bool) -> Option<Instability> {
        self.data.ctrl_mut().copy_from_slice(ctrl);
        // A count left from before (`mj_forward` checks controls too) is
        // not this step's.
        self.take_instability();
        let mut unstable = None;
        for _ in 0..self.frame_skip {
            self.data.step();
            unstable = unstable.or(self.take_instability());
        }
        if contact_forces {
            self.data.rne_post_constraint();
        }
        unstable
    }

    /// MuJoCo's bad-value warnings in the order `mj_step` checks them.
    const BAD_VALUE_WARNINGS: [(mjtWarning, Quantity); 4] = [
        (mjtWarning::mjWARN_BADQPOS, Quantity::Qpos),
        (mjtWarning::mjWARN_BADQVEL, Quantity::Qvel),
        (mjtWarning::mjWARN_BADCTRL, Quantity::Ctrl),
        (mjtWarning::mjWARN_BADQACC, Quantity::Qacc),
    ];

    /// The first bad-value warning MuJoCo has counted in `mjData.warning`
    /// since the last call, whose counts it then clears. Counts are the
    /// only reliable sign: after a reset MuJoCo clears them and counts
    /// the warning again, so a second reset would leave a count of 1 as
    /// the first did; cleared after each, every one shows. The counts
    /// are diagnostics that no physics step reads: no number changes.
    fn take_instability(&mut self) -> Option<Instability> {
        let warnings = self.data.warning();
        let found = Self::BAD_VALUE_WARNINGS.iter().find_map(|&(w, quantity)| {
            let stat = &warnings[w as usize];
            (stat.number != 0).then(|| Instability { quantity, index: usize::try_from(stat.lastinfo).unwrap_or(0) })
        });
        if found.is_some() {
            // SAFETY: only the warning counters are written, plain
            // integers that MuJoCo reads for nothing but its messages.
            let data = unsafe { self.data.ffi_mut() };
            for (w, _) in Self::BAD_VALUE_WARNINGS {
                data.warning[w as usize].number = 0;
            }
        }
        found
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

    /// Cartesian position of each body's centre of mass.
    pub fn xipos(&self) -> &[[f64; 3]] {
        self.data.xipos()
    }

    /// Cartesian position of each site.
    pub fn site_xpos(&self) -> &[[f64; 3]] {
        self.data.site_xpos()
    }

    /// Com-based inertia and mass of each body (10 numbers a body).
    pub fn cinert(&self) -> &[[f64; 10]] {
        self.data.cinert()
    }

    /// Com-based velocity of each body (6 numbers a body).
    pub fn cvel(&self) -> &[[f64; 6]] {
        self.data.cvel()
    }

    /// Actuator force in joint space.
    pub fn qfrc_actuator(&self) -> &[f64] {
        self.data.qfrc_actuator()
    }

    /// Constraint force in joint space.
    pub fn qfrc_constraint(&self) -> &[f64] {
        self.data.qfrc_constraint()
    }

    /// The controls as last written (the raw action; MuJoCo clamps copies).
    pub fn ctrl(&self) -> &[f64] {
        self.data.ctrl()
    }

    /// Tendon lengths.
    pub fn ten_length(&self) -> &[f64] {
        self.data.ten_length()
    }

    /// Tendon velocities.
    pub fn ten_velocity(&self) -> &[f64] {
        self.data.ten_velocity()
    }

    /// Each body's mass.
    pub fn body_mass(&self) -> &[f64] {
        self.model().body_mass()
    }

    /// The physics time step (`opt.timestep`).
    pub fn timestep(&self) -> f64 {
        self.model().opt().timestep
    }

    /// Com-based external force on each body (6 numbers a body, world first).
    pub fn cfrc_ext(&self) -> &[[f64; 6]] {
        self.data.cfrc_ext()
    }

    /// The integration state, and the derived quantities the tasks read
    /// between steps, which `mj_setState` does not restore: `xpos` and
    /// `cfrc_ext` always, then `extra` in order.
    pub fn save(&self, extra: &[Derived]) -> (Vec<f64>, Vec<f64>) {
        let physics = self.data.state(INTEGRATION_STATE).into_vec();
        let mut derived: Vec<f64> = self.data.xpos().iter().flatten().copied().collect();
        derived.extend(self.data.cfrc_ext().iter().flatten());
        for field in extra {
            derived.extend_from_slice(self.derived(*field));
        }
        (physics, derived)
    }

    fn derived(&self, field: Derived) -> &[f64] {
        match field {
            Derived::Xipos => self.data.xipos().as_flattened(),
            Derived::SiteXpos => self.data.site_xpos().as_flattened(),
            Derived::Cinert => self.data.cinert().as_flattened(),
            Derived::Cvel => self.data.cvel().as_flattened(),
            Derived::QfrcActuator => self.data.qfrc_actuator(),
            Derived::QfrcConstraint => self.data.qfrc_constraint(),
        }
    }

    fn derived_mut(&mut self, field: Derived) -> &mut [f64] {
        match field {
            Derived::Xipos => self.data.xipos_mut().as_flattened_mut(),
            Derived::SiteXpos => self.data.site_xpos_mut().as_flattened_mut(),
            Derived::Cinert => self.data.cinert_mut().as_flattened_mut(),
            Derived::Cvel => self.data.cvel_mut().as_flattened_mut(),
            Derived::QfrcActuator => self.data.qfrc_actuator_mut(),
            Derived::QfrcConstraint => self.data.qfrc_constraint_mut(),
        }
    }

    /// Sets the integration state alone (what bare `mj_step`s need).
    pub fn set_physics(&mut self, physics: &[f64]) -> Result<(), StateError> {
        let nphysics = self.model().state_size(INTEGRATION_STATE);
        if physics.len() != nphysics {
            return Err(StateError::Size { what: "physics", got: physics.len(), expected: nphysics });
        }
        self.data.set_state(physics, INTEGRATION_STATE).map_err(|e| StateError::Mujoco(e.to_string()))
    }

    /// Inverse of [`Sim::save`] with the same `extra`.
    pub fn restore(&mut self, physics: &[f64], derived: &[f64], extra: &[Derived]) -> Result<(), StateError> {
        let nphysics = self.model().state_size(INTEGRATION_STATE);
        let nbody = self.nbody();
        let nderived = nbody * 9 + extra.iter().map(|f| self.derived(*f).len()).sum::<usize>();
        if physics.len() != nphysics {
            return Err(StateError::Size { what: "physics", got: physics.len(), expected: nphysics });
        }
        if derived.len() != nderived {
            return Err(StateError::Size { what: "derived", got: derived.len(), expected: nderived });
        }
        self.data.set_state(physics, INTEGRATION_STATE).map_err(|e| StateError::Mujoco(e.to_string()))?;
        let (xpos, rest) = derived.split_at(nbody * 3);
        let (cfrc, mut rest) = rest.split_at(nbody * 6);
        self.data.xpos_mut().as_flattened_mut().copy_from_slice(xpos);
        self.data.cfrc_ext_mut().as_flattened_mut().copy_from_slice(cfrc);
        for field in extra {
            let dst = self.derived_mut(*field);
            let (src, tail) = rest.split_at(dst.len());
            dst.copy_from_slice(src);
            rest = tail;
        }
        Ok(())
    }
}

/// A derived quantity beyond `xpos` and `cfrc_ext` that a task reads
/// before the next physics step recomputes it, and which an
/// [`EnvState`](super::EnvState) must therefore carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derived {
    /// Bodies' centres of mass.
    Xipos,
    /// Site positions.
    SiteXpos,
    /// Com-based inertias.
    Cinert,
    /// Com-based velocities.
    Cvel,
    /// Actuator forces in joint space.
    QfrcActuator,
    /// Constraint forces in joint space.
    QfrcConstraint,
}

/// A saved state that does not fit the simulation ([`Sim::restore`],
/// [`Sim::set_physics`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateError {
    /// An array of the wrong length.
    #[error("{what} has {got} values, expected {expected}")]
    Size {
        /// `physics` or `derived`.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The model's.
        expected: usize,
    },
    /// MuJoCo refused the state.
    #[error("{0}")]
    Mujoco(String),
}
