//! The registry: one list of tasks ([`TASKS`]), and what derives from it —
//! [`make`], [`canonical_id`], [`model_hash`], the Gymnasium call of an id
//! and back.
//!
//! A canonical id is the task's Gymnasium id, then, if any argument differs
//! from Gymnasium's default, `:` and those arguments as `key=value` sorted
//! by key, each value as Python's `repr` writes it (floats always with a
//! point or exponent, tuples without spaces, strings as given). Two ids
//! with the same canonical id make the same environment.

use super::args::{ArgInfo, TaskArgs};
use super::id::{self, Literal, ParsedId};
use super::model::ModelSource;
use super::tasks::{
    ant::Ant, half_cheetah::HalfCheetah, hopper::Hopper, humanoid::Humanoid, humanoid_standup::HumanoidStandup,
    inverted_double_pendulum::InvertedDoublePendulum, inverted_pendulum::InvertedPendulum, pusher::Pusher, reacher::Reacher,
    swimmer::Swimmer, walker2d::Walker2d,
};
use super::{Env, EnvError, pendulum::Pendulum};

/// A task: its Gymnasium id, time limit, argument struct and constructor.
/// Adding a task is one file implementing this and a line in [`TASKS`].
pub trait TaskDef {
    /// Gymnasium's id, e.g. `"Hopper-v5"`.
    const ID: &'static str;
    /// Gymnasium's registered `max_episode_steps`.
    const MAX_EPISODE_STEPS: usize;
    /// A few words on the task, for listings.
    const SUMMARY: &'static str;
    /// The keyword arguments with Gymnasium's defaults.
    type Args: TaskArgs;
    /// Makes the environment; `id` is its canonical id.
    ///
    /// # Errors
    /// What loading the model and checking it against the task raise.
    fn make(id: String, args: Self::Args) -> Result<Box<dyn Env>, EnvError>;
    /// The model file the arguments name, for MuJoCo tasks.
    fn xml_file(_args: &Self::Args) -> Option<&str> {
        None
    }
}

/// A task's keyword arguments that differ from their defaults, by name.
type NonDefaultFn = fn(&ParsedId) -> Result<Vec<(&'static str, Literal)>, EnvError>;
/// Makes a task's environment from its parsed id and its canonical id.
type MakeFn = fn(&ParsedId, String) -> Result<Box<dyn Env>, EnvError>;

/// A task in the registry: its [`TaskDef`] as values.
pub struct Registration {
    /// Gymnasium's id.
    pub id: &'static str,
    /// Time limit in steps.
    pub max_episode_steps: usize,
    /// A few words on the task.
    pub summary: &'static str,
    describe: fn() -> Vec<ArgInfo>,
    non_default: NonDefaultFn,
    make: MakeFn,
    xml_file: fn(&ParsedId) -> Result<Option<String>, EnvError>,
}

impl Registration {
    /// The registration of task `T`.
    pub const fn of<T: TaskDef>() -> Self {
        Self {
            id: T::ID,
            max_episode_steps: T::MAX_EPISODE_STEPS,
            summary: T::SUMMARY,
            describe: T::Args::describe,
            non_default: |p| Ok(T::Args::from_kwargs(&p.task, &p.args)?.non_default()),
            make: |p, id| T::make(id, T::Args::from_kwargs(&p.task, &p.args)?),
            xml_file: |p| Ok(T::xml_file(&T::Args::from_kwargs(&p.task, &p.args)?).map(str::to_owned)),
        }
    }

    /// Every keyword argument with its type, default and doc.
    pub fn arguments(&self) -> Vec<ArgInfo> {
        (self.describe)()
    }
}

/// Every task, in the order listings show them.
pub const TASKS: &[Registration] = &[
    Registration::of::<Pendulum>(),
    Registration::of::<HalfCheetah>(),
    Registration::of::<Hopper>(),
    Registration::of::<Walker2d>(),
    Registration::of::<Ant>(),
    Registration::of::<InvertedPendulum>(),
    Registration::of::<InvertedDoublePendulum>(),
    Registration::of::<Reacher>(),
    Registration::of::<Swimmer>(),
    Registration::of::<Pusher>(),
    Registration::of::<Humanoid>(),
    Registration::of::<HumanoidStandup>(),
];

/// Ant-v5 made with `include_cfrc_ext_in_observation=False`: the
/// observation without the 78 contact-force components.
pub const ANT_NO_CONTACT_OBS: &str = "Ant-v5:include_cfrc_ext_in_observation=False";

/// Walker2d-v5 made with `forward_reward_weight=-1.0`: rewarded for walking
/// backward (to train a non-expert that walks the other way).
pub const WALKER_BACKWARD: &str = "Walker2d-v5:forward_reward_weight=-1.0";

/// Walker2d-v5 made with `forward_reward_weight=-0.2`: surviving is worth
/// most, walking backward a little more (a non-expert that stays up and
/// drifts backward).
pub const WALKER_SLOW_BACKWARD: &str = "Walker2d-v5:forward_reward_weight=-0.2";

/// Variants with keyword arguments that mgail's experiments use by name.
pub const VARIANTS: &[&str] = &[ANT_NO_CONTACT_OBS, WALKER_BACKWARD, WALKER_SLOW_BACKWARD];

/// Every task's default id, then the [`VARIANTS`].
pub fn env_ids() -> Vec<&'static str> {
    TASKS.iter().map(|t| t.id).chain(VARIANTS.iter().copied()).collect()
}

/// The registration of task `name` (an id without arguments).
pub fn task(name: &str) -> Option<&'static Registration> {
    TASKS.iter().find(|t| t.id == name)
}

fn lookup(p: &ParsedId, id: &str) -> Result<&'static Registration, EnvError> {
    task(&p.task).ok_or_else(|| EnvError::UnknownEnv { id: id.to_owned(), known: TASKS.iter().map(|t| t.id).collect() })
}

fn canonical(p: &ParsedId, reg: &Registration) -> Result<String, EnvError> {
    let args = (reg.non_default)(p)?;
    if args.is_empty() {
        return Ok(reg.id.to_owned());
    }
    let pairs: Vec<String> = args.iter().map(|(k, v)| format!("{k}={}", v.repr())).collect();
    Ok(format!("{}:{}", reg.id, pairs.join(",")))
}

/// The canonical id of `id` (see the module doc): e.g.
/// `Hopper-v5:ctrl_cost_weight=0.001` → `Hopper-v5` (the default), and
/// `Hopper-v5:healthy_z_range=( 0.5, 3 )` →
/// `Hopper-v5:healthy_z_range=(0.5,3.0)`.
///
/// # Errors
/// [`EnvError::BadId`], [`EnvError::UnknownEnv`] and the argument errors
/// (unknown key, wrong type, out of range).
pub fn canonical_id(id: &str) -> Result<String, EnvError> {
    let p = id::parse(id)?;
    canonical(&p, lookup(&p, id)?)
}

/// Makes the environment `id`: a Gymnasium id, optionally with keyword
/// arguments (`ID:key=value,...`); its spec carries the canonical id.
///
/// # Errors
/// Those of [`canonical_id`]; [`EnvError::Model`] or
/// [`EnvError::ModelLacks`] for a model file that cannot be read or lacks
/// what the task needs; [`EnvError::Mujoco`] if the MuJoCo library is not
/// the pinned version or the model does not compile.
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    let p = id::parse(id)?;
    let reg = lookup(&p, id)?;
    (reg.make)(&p, canonical(&p, reg)?)
}

/// SHA-256 (hex) of the MJCF text environment `id` is compiled from, or
/// `None` for a task without a model file (Pendulum): what identifies an
/// environment made from the user's own `xml_file`, whose content the id
/// does not pin.
///
/// # Errors
/// Those of [`canonical_id`] and [`EnvError::Model`].
pub fn model_hash(id: &str) -> Result<Option<String>, EnvError> {
    let p = id::parse(id)?;
    let reg = lookup(&p, id)?;
    match (reg.xml_file)(&p)? {
        Some(file) => Ok(Some(ModelSource::resolve(reg.id, &file)?.hash())),
        None => Ok(None),
    }
}

/// SHA-256 (hex) of the model file if `id` names one with `xml_file=...`
/// (the user's own model, whose content the id does not pin), else `None`:
/// the ids without it use Gymnasium's bundled assets, which the pinned
/// versions fix, so that the identities of existing runs stay as they were.
///
/// # Errors
/// Those of [`model_hash`] (e.g. the file cannot be read).
pub fn xml_file_sha256(id: &str) -> Result<Option<String>, EnvError> {
    if !id::parse(id)?.args.contains_key("xml_file") {
        return Ok(None);
    }
    model_hash(id)
}

/// What a run's identity records of environment `id` beside its config:
/// `{"xml_file": {"sha256": ...}}` when the id names its own model file
/// (see [`xml_file_sha256`]), else nothing. A run whose model file has
/// changed is then another run, as one whose data has changed is.
///
/// # Errors
/// Those of [`xml_file_sha256`].
pub fn identity_files(id: &str) -> Result<serde_json::Map<String, serde_json::Value>, EnvError> {
    let mut files = serde_json::Map::new();
    if let Some(sha256) = xml_file_sha256(id)? {
        files.insert("xml_file".into(), serde_json::json!({ "sha256": sha256 }));
    }
    Ok(files)
}

/// The Gymnasium call that makes our environment `id`: Gymnasium's id and
/// the keyword arguments as a JSON object (empty for the defaults; tuples
/// as arrays). An id that does not parse is passed on with no arguments.
pub fn gymnasium_call(id: &str) -> (&str, serde_json::Value) {
    let base = id.split_once(':').map_or(id, |(b, _)| b);
    let kwargs = match id::parse(id) {
        Ok(p) => p.args.iter().map(|(k, v)| (k.clone(), v.to_json())).collect(),
        Err(_) => serde_json::Map::new(),
    };
    (base, serde_json::Value::Object(kwargs))
}

/// Our canonical id for Gymnasium's `gym_id` made with `kwargs` (a JSON
/// object, or null for none), if we have that task and take those
/// arguments: the inverse of [`gymnasium_call`].
pub fn from_gymnasium_call(gym_id: &str, kwargs: &serde_json::Value) -> Option<String> {
    let reg = task(gym_id)?;
    let args = match kwargs {
        serde_json::Value::Null => Default::default(),
        serde_json::Value::Object(map) => map.iter().map(|(k, v)| Some((k.clone(), Literal::from_json(v)?))).collect::<Option<_>>()?,
        _ => return None,
    };
    canonical(&ParsedId { task: reg.id.to_owned(), args }, reg).ok()
}

/// If environment `to` is environment `from` observed through the first k
/// components of `from`'s observation (same physics, reward, termination
/// and resets), k: a dataset of `from` is then one of `to` once its
/// observations are cut to k components. That holds where `to` is `from`
/// with `include_cfrc_ext_in_observation=False` (the contact forces come
/// last in the observation).
pub fn observation_prefix(from: &str, to: &str) -> Option<usize> {
    let (from_c, to_c) = (canonical_id(from).ok()?, canonical_id(to).ok()?);
    let mut p = id::parse(&from_c).ok()?;
    let key = "include_cfrc_ext_in_observation";
    if p.args.contains_key(key) {
        return None;
    }
    p.args.insert(key.to_owned(), Literal::Bool(false));
    let reg = lookup(&p, from).ok()?;
    if canonical(&p, reg).ok()? != to_c || to_c == from_c {
        return None;
    }
    make(&to_c).ok().map(|env| env.spec().obs_dim)
}
