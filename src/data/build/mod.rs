//! The data build of the paper (Appendix D): train S experts, keep the best,
//! pick its checkpoints at about 50 % and 70 % of its return as non-expert
//! policies, collect expert trajectories and non-expert transitions, and
//! cut expert demonstrations of each size N.
//!
//! Output folder:
//! - `experts/seed-S/`: each expert's run directory (resumable);
//! - `checkpoint-returns.csv`: every checkpoint of the chosen expert with
//!   its return under exploration noise (the paper's Figure 3);
//! - `expert-trajectories.npz`, `expert-N{n}.npz`, `non-expert-{p}.npz`;
//! - `summary.json` and `summary.md`;
//! - `figure3.svg`: the experts' curves with the chosen policies marked
//!   (the paper's Figure 3).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod files;
mod recollect;

pub use files::{collect_file, collect_file_in, collect_file_with, subsample_file};
pub use recollect::{recollect, recollect_files};

use super::collect::Budget;
use super::subsample::SubsampleConfig;
use super::{DataError, ReturnStats};
use crate::env::EnvError;
use crate::io::write_atomic;
use crate::rl::checkpoint::{CheckpointError, PolicyFile};
use crate::rl::evaluate;
use crate::rl::expert::{self, ExpertConfig, TrainError};

/// Everything that defines a data build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DataBuildConfig {
    /// Environment id.
    pub env_id: String,
    /// Seeds of the expert candidates.
    pub expert_seeds: Vec<u64>,
    /// How each candidate is trained (its `env_id` and `seed` are set per
    /// candidate).
    pub expert: ExpertConfig,
    /// Episodes of the fresh evaluation (mean action) that picks the best
    /// candidate; the chosen non-experts' mean-action returns are measured
    /// on the chosen expert's same episodes.
    pub selection_episodes: usize,
    /// Episodes (with exploration noise) measuring each checkpoint's return.
    pub checkpoint_episodes: usize,
    /// Target fractions of the expert's return for the non-expert policies.
    pub non_expert_fractions: Vec<f64>,
    /// How a target fraction is read: `"from_random"` (of the way from the
    /// random policy's return to the expert's) or `"plain"` (of the
    /// expert's return, as the paper's Figure 3).
    #[serde(default, skip_serializing_if = "crate::config::is_default")]
    pub non_expert_definition: NonExpertDefinition,
    /// Transitions in each non-expert set (M).
    pub non_expert_transitions: usize,
    /// Full expert trajectories collected.
    pub expert_episodes: usize,
    /// Sizes N of the expert demonstration sets.
    pub demo_sizes: Vec<usize>,
    /// How demonstrations are cut.
    pub subsample: SubsampleConfig,
    /// Seed of the collections and the sub-sampling.
    pub seed: u64,
}

impl crate::config::Validate for DataBuildConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        use crate::config::Bound::Closed;
        use crate::config::MAX_EPISODES;
        c.require("expert_seeds", format!("{:?}", self.expert_seeds), !self.expert_seeds.is_empty(), "at least one seed");
        c.nest("expert", |c| self.expert.check(c));
        // The non-expert policies are chosen among the expert's checkpoints.
        c.require("expert.checkpoint_every", self.expert.checkpoint_every, self.expert.checkpoint_every >= 1, "at least 1 in a data build");
        c.count("selection_episodes", self.selection_episodes as u64, 1, MAX_EPISODES);
        c.count("checkpoint_episodes", self.checkpoint_episodes as u64, 1, MAX_EPISODES);
        for (j, &f) in self.non_expert_fractions.iter().enumerate() {
            c.real(&format!("non_expert_fractions[{j}]"), f, Closed(0.0), Closed(1.0));
        }
        c.count("non_expert_transitions", self.non_expert_transitions as u64, 1, 1_000_000_000);
        c.count("expert_episodes", self.expert_episodes as u64, 1, MAX_EPISODES);
        for (j, &n) in self.demo_sizes.iter().enumerate() {
            c.count(&format!("demo_sizes[{j}]"), n as u64, 1, 1_000_000_000);
        }
        c.nest("subsample", |c| self.subsample.check(c));
    }
}

/// How the target fraction f of a non-expert set is read, both on returns
/// under exploration noise measured by the build (R_random: the initial
/// policy's, R_E: the chosen expert's final checkpoint's).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NonExpertDefinition {
    /// The checkpoint nearest (R − R_random) / (R_E − R_random) = f: a
    /// fraction of the way from the random policy to the expert (mgail's
    /// first builds; the reproduction's data).
    #[default]
    FromRandom,
    /// The checkpoint nearest R / R_E = f: a fraction of the expert's
    /// return, the paper's definition (section 5, Figure 3). Needs R_E > 0
    /// and f·R_E ≥ R_random.
    Plain,
}

impl NonExpertDefinition {
    /// The fraction `c` stands at under this definition.
    fn fraction(self, c: &CheckpointReturn, random: &CheckpointReturn, expert: &CheckpointReturn) -> f64 {
        match self {
            Self::FromRandom => {
                let span = expert.mean - random.mean;
                if span != 0.0 { (c.mean - random.mean) / span } else { 0.0 }
            }
            Self::Plain => c.mean / expert.mean,
        }
    }

    /// Its name in configs and summaries.
    pub fn name(self) -> &'static str {
        match self {
            Self::FromRandom => "from_random",
            Self::Plain => "plain",
        }
    }
}

/// The measured checkpoint whose fraction under `definition` is nearest
/// `target` (the first of equally near ones).
///
/// # Errors
/// Naming the returns, when `definition` is [`NonExpertDefinition::Plain`]
/// and the expert's return is not positive, or the target return f·R_E lies
/// below the random policy's return (no non-expert between the two).
pub fn choose_non_expert<'a>(
    measured: &'a [CheckpointReturn],
    random: &CheckpointReturn,
    expert: &CheckpointReturn,
    target: f64,
    definition: NonExpertDefinition,
) -> Result<&'a CheckpointReturn, NonExpertError> {
    if definition == NonExpertDefinition::Plain {
        if !(expert.mean > 0.0) {
            return Err(NonExpertError::ExpertNotPositive { expert: expert.mean });
        }
        if target * expert.mean < random.mean {
            return Err(NonExpertError::BelowRandom { target, expert: expert.mean, random: random.mean });
        }
    }
    let gap = |c: &CheckpointReturn| (definition.fraction(c, random, expert) - target).abs();
    measured.iter().min_by(|a, b| gap(a).total_cmp(&gap(b))).ok_or(NonExpertError::NoCheckpoint)
}

/// Why [`choose_non_expert`] finds no non-expert.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NonExpertError {
    /// A plain fraction of a return that is not positive.
    #[error("non_expert_definition = \"plain\" needs a positive expert return; the expert's is {expert:.1}")]
    ExpertNotPositive {
        /// The expert's return.
        expert: f64,
    },
    /// The target return lies below the random policy's.
    #[error(
        "non-expert target {} % of the expert's return {expert:.1} is {:.1}, below the random policy's {random:.1}: \
         no checkpoint lies between them (non_expert_definition = \"plain\")",
        target * 100.0,
        target * expert
    )]
    BelowRandom {
        /// The fraction of the expert's return.
        target: f64,
        /// The expert's return.
        expert: f64,
        /// The random policy's return.
        random: f64,
    },
    /// No checkpoint was measured.
    #[error("the expert has no checkpoint")]
    NoCheckpoint,
}

impl Default for DataBuildConfig {
    fn default() -> Self {
        Self::paper("Hopper-v5")
    }
}

impl DataBuildConfig {
    /// The paper's build for `env_id`: 5 experts with the paper's TRPO
    /// settings, non-experts at 50 % and 70 %, M = 100 000, N ∈ {100, 300,
    /// 500, 1000, 10000} from 10 expert trajectories.
    pub fn paper(env_id: &str) -> Self {
        Self {
            env_id: env_id.to_owned(),
            expert_seeds: (0..5).collect(),
            expert: ExpertConfig::paper(env_id),
            selection_episodes: 10,
            checkpoint_episodes: 10,
            non_expert_fractions: vec![0.5, 0.7],
            non_expert_definition: NonExpertDefinition::FromRandom,
            non_expert_transitions: 100_000,
            expert_episodes: 10,
            demo_sizes: vec![100, 300, 500, 1000, 10_000],
            subsample: SubsampleConfig::default(),
            seed: 0,
        }
    }
}

/// Errors of a build.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum BuildError {
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Data(#[from] DataError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("{0}")]
    Config(String),
    #[error(transparent)]
    Locked(#[from] crate::io::LockError),
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
}

impl BuildError {
    /// Whether the build stopped because another process holds its folder
    /// or one of its experts' run directories.
    pub fn is_locked(&self) -> bool {
        matches!(self, BuildError::Locked(_) | BuildError::Train(TrainError::Run(crate::run::RunError::Locked(_))))
    }
}

/// What the observer of [`build`] is told.
#[derive(Debug, Clone)]
#[allow(missing_docs)]
pub enum BuildEvent<'a> {
    /// A new stage starts, with its number of steps.
    Stage { name: String, steps: u64 },
    /// One step of the current stage is done.
    Step,
    /// An expert candidate's training progress.
    Expert { seed: u64, progress: &'a expert::Progress<'a> },
}

/// A measured checkpoint of the chosen expert.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointReturn {
    /// Training iteration.
    pub iteration: u64,
    /// File, relative to the build folder.
    pub path: String,
    /// Mean return with exploration noise.
    pub mean: f64,
    /// Its standard deviation.
    pub std: f64,
}

/// A chosen non-expert policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NonExpertChoice {
    /// Target fraction.
    pub target: f64,
    /// The checkpoint.
    pub checkpoint: CheckpointReturn,
    /// (R − R_random) / (R_expert − R_random).
    pub fraction_above_random: f64,
    /// R / R_expert, the paper's plain ratio.
    pub plain_fraction: f64,
    /// Dataset file.
    pub file: String,
    /// Its return with its mean action, on the episodes of the chosen
    /// expert's selection evaluation (`selection_episodes`, the same reset
    /// seeds): the level the methods' deterministic evaluations compare
    /// with, since a policy's exploration noise can cost it most of its
    /// return (HalfCheetah's 50 % set of the reproduction: 179 with it,
    /// 681 without). Absent in builds made before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deterministic_return: Option<f64>,
}

/// The result of a build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuildSummary {
    /// Environment id.
    pub env_id: String,
    /// Fresh evaluation (mean action) of each candidate, by seed.
    pub candidates: BTreeMap<u64, f64>,
    /// Seed of the chosen expert.
    pub expert_seed: u64,
    /// The expert's final checkpoint with its return under exploration noise.
    pub expert: CheckpointReturn,
    /// Its deterministic return in the selection evaluation.
    pub expert_deterministic_return: f64,
    /// The initial (random) policy's return under exploration noise.
    pub random: CheckpointReturn,
    /// The non-expert policies.
    pub non_experts: Vec<NonExpertChoice>,
    /// How their targets were read.
    #[serde(default, skip_serializing_if = "crate::config::is_default")]
    pub non_expert_definition: NonExpertDefinition,
    /// Episodes behind each checkpoint return.
    pub checkpoint_episodes: usize,
    /// Expert trajectories file.
    pub expert_trajectories: String,
    /// Expert demonstration files by N.
    pub demos: BTreeMap<usize, String>,
}

impl BuildSummary {
    /// The data files the build wrote (relative to its folder).
    pub fn files(&self) -> Vec<String> {
        let mut f = vec![self.expert_trajectories.clone()];
        f.extend(self.non_experts.iter().map(|n| n.file.clone()));
        f.extend(self.demos.values().cloned());
        f
    }
}

/// The summary of a build of `config` that completed in `out`, if there is
/// one: `summary.json` is written last and removed when a build starts, so
/// with the same `config.toml` and every file it names it says the build is
/// complete.
pub fn completed(config: &DataBuildConfig, out: &Path) -> Option<BuildSummary> {
    let config_text = toml::to_string(config).expect("config serialises");
    if !std::fs::read_to_string(out.join("config.toml")).is_ok_and(|t| t == config_text) {
        return None;
    }
    let summary = std::fs::read_to_string(out.join("summary.json")).ok().and_then(|t| serde_json::from_str::<BuildSummary>(&t).ok())?;
    summary.files().iter().all(|f| out.join(f).is_file()).then_some(summary)
}

/// Runs the whole build into `out` (see the module doc). Expert training
/// resumes where a previous build left off; a build that completed with
/// the same config returns its summary at once.
pub fn build(config: &DataBuildConfig, out: &Path, observer: &mut dyn FnMut(BuildEvent<'_>)) -> Result<BuildSummary, BuildError> {
    crate::config::Validate::validate(config).map_err(|e| BuildError::Config(e.to_string()))?;
    let names: std::collections::BTreeSet<String> = config.non_expert_fractions.iter().map(|t| non_expert_file(*t)).collect();
    if names.len() != config.non_expert_fractions.len() {
        return Err(BuildError::Config("non_expert_fractions must differ by at least 0.1 percentage point (they name the files)".into()));
    }
    let env_id = &config.env_id;
    let threads = config.expert.workers.max(1);
    std::fs::create_dir_all(out).map_err(|source| DataError::Io { path: out.to_owned(), source })?;
    // Held until the build returns: a second builder (another grid runner)
    // gets an error naming this process instead of interleaving its files.
    let _lock = crate::io::DirLock::try_acquire(out)?;
    if let Some(s) = completed(config, out) {
        return Ok(s);
    }
    let config_path = out.join("config.toml");
    let config_text = toml::to_string(config).expect("config serialises");
    let summary_path = out.join("summary.json");
    match std::fs::remove_file(&summary_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(DataError::Io { path: summary_path, source: e }.into()),
        _ => {}
    }
    write_atomic(&config_path, config_text.as_bytes()).map_err(|source| DataError::Io { path: config_path, source })?;

    // 1. Candidates, and a fresh deterministic evaluation of each.
    let mut candidates = BTreeMap::new();
    for &seed in &config.expert_seeds {
        let run_dir = out.join(format!("experts/seed-{seed}"));
        let c = ExpertConfig { env_id: env_id.clone(), seed, ..config.expert.clone() };
        observer(BuildEvent::Stage { name: format!("expert seed {seed}"), steps: c.iterations });
        expert::run(&c, &run_dir, &mut |p| observer(BuildEvent::Expert { seed, progress: p }))?;
        let last = PolicyFile::load(&run_dir.join(format!("checkpoints/policy-{:06}.safetensors", c.iterations)))?;
        let r = evaluate(&last.policy, env_id, config.selection_episodes, false, selection_seed(seed), threads)?;
        candidates.insert(seed, r.mean());
    }
    let (&expert_seed, &expert_deterministic_return) = candidates.iter().max_by(|a, b| a.1.total_cmp(b.1)).expect("at least one candidate");
    let expert_dir = out.join(format!("experts/seed-{expert_seed}"));

    // 2. Every checkpoint of the chosen expert, under exploration noise.
    let rows: Vec<(u64, String)> =
        crate::run::read_index(&expert_dir.join("checkpoints.csv"))?.into_iter().map(|r| (r.iteration, r.path)).collect();
    observer(BuildEvent::Stage { name: "checkpoint returns".into(), steps: rows.len() as u64 });
    let mut measured = Vec::new();
    for (iteration, rel) in &rows {
        let path = expert_dir.join(rel);
        let file = PolicyFile::load(&path)?;
        let r = evaluate(&file.policy, env_id, config.checkpoint_episodes, true, 2_000_000 + config.seed, threads)?;
        measured.push(CheckpointReturn {
            iteration: *iteration,
            path: format!("experts/seed-{expert_seed}/{rel}"),
            mean: r.mean(),
            std: r.std(),
        });
        observer(BuildEvent::Step);
    }
    write_checkpoint_returns(&out.join("checkpoint-returns.csv"), &measured)?;
    let random = measured.first().cloned().ok_or_else(|| BuildError::Config("the expert has no checkpoint".into()))?;
    let expert = measured.last().cloned().expect("non-empty");
    if random.iteration != 0 {
        return Err(BuildError::Config(format!("{}: no iteration-0 checkpoint for the random policy", expert_dir.display())));
    }
    let chosen = Chosen { candidates, expert_seed, expert_deterministic_return, measured, random, expert };
    let summary = collect_sets(config, out, chosen, observer)?;
    draw_figure(
        config,
        out,
        &summary.measured_for_figure,
        &summary_markers(&summary.summary.random, &summary.summary.non_experts, &summary.summary.expert),
    )?;
    write_summary(out, &summary.summary, config.selection_episodes)?;
    Ok(summary.summary)
}

/// The reset seed of candidate `seed`'s selection evaluation; the chosen
/// non-experts' mean-action returns are measured on the chosen expert's
/// same episodes.
fn selection_seed(seed: u64) -> u64 {
    1_000_000 + seed
}

/// What steps 1 and 2 of a build decide: the candidates' returns, the
/// chosen expert and every measured checkpoint of it.
struct Chosen {
    candidates: BTreeMap<u64, f64>,
    expert_seed: u64,
    expert_deterministic_return: f64,
    measured: Vec<CheckpointReturn>,
    random: CheckpointReturn,
    expert: CheckpointReturn,
}

/// A summary with the measurements its figure draws.
struct Collected {
    summary: BuildSummary,
    measured_for_figure: Vec<CheckpointReturn>,
}

/// Steps 3 to 5 of a build: the expert trajectories, the non-expert sets
/// and the demonstrations, collected from the chosen policies (which must
/// be at their paths under `out`).
fn collect_sets(
    config: &DataBuildConfig,
    out: &Path,
    chosen: Chosen,
    observer: &mut dyn FnMut(BuildEvent<'_>),
) -> Result<Collected, BuildError> {
    let Chosen { candidates, expert_seed, expert_deterministic_return, measured, random, expert } = chosen;
    let env_id = &config.env_id;
    let threads = config.expert.workers.max(1);

    // 3. Expert trajectories.
    let traj_path = out.join(EXPERT_TRAJECTORIES);
    observer(BuildEvent::Stage { name: "expert trajectories".into(), steps: 1 });
    let expert_stats = ReturnStats { mean: expert.mean, std: expert.std, episodes: config.checkpoint_episodes, stochastic: true };
    let largest = config.demo_sizes.iter().copied().max().unwrap_or(0);
    let budget = Budget::AtLeast { episodes: config.expert_episodes, transitions: largest };
    let trajectories = collect_file(&out.join(&expert.path), budget, config.seed, "expert", Some(expert_stats), &traj_path)?;
    observer(BuildEvent::Step);

    // 4. Non-expert sets.
    let mut non_experts = Vec::new();
    observer(BuildEvent::Stage { name: "non-expert sets".into(), steps: config.non_expert_fractions.len() as u64 });
    let definition = config.non_expert_definition;
    for (j, &target) in config.non_expert_fractions.iter().enumerate() {
        let chosen =
            choose_non_expert(&measured, &random, &expert, target, definition).map_err(|e| BuildError::Config(e.to_string()))?.clone();
        let file = non_expert_file(target);
        let r = ReturnStats { mean: chosen.mean, std: chosen.std, episodes: config.checkpoint_episodes, stochastic: true };
        // The default definition's files keep the metadata they always had.
        let mut extra = serde_json::Map::new();
        if definition != NonExpertDefinition::FromRandom {
            extra.insert("non_expert".into(), serde_json::json!({ "definition": definition.name(), "target": target }));
        }
        collect_file_in(
            &out.join(&chosen.path),
            None,
            Budget::Transitions(config.non_expert_transitions),
            config.seed + 1 + j as u64,
            "non-expert",
            Some(r),
            extra,
            &out.join(&file),
        )?;
        let policy = PolicyFile::load(&out.join(&chosen.path))?.policy;
        let deterministic = evaluate(&policy, env_id, config.selection_episodes, false, selection_seed(expert_seed), threads)?.mean();
        non_experts.push(NonExpertChoice {
            target,
            fraction_above_random: NonExpertDefinition::FromRandom.fraction(&chosen, &random, &expert),
            plain_fraction: if expert.mean != 0.0 { chosen.mean / expert.mean } else { f64::NAN },
            checkpoint: chosen,
            file,
            deterministic_return: Some(deterministic),
        });
        observer(BuildEvent::Step);
    }

    // 5. Expert demonstrations of each size.
    let mut demos = BTreeMap::new();
    observer(BuildEvent::Stage { name: "expert demonstrations".into(), steps: config.demo_sizes.len() as u64 });
    for &n in &config.demo_sizes {
        let file = demo_file(n);
        subsample_file(&trajectories, &traj_path, n, &config.subsample, config.seed, &out.join(&file))?;
        demos.insert(n, file);
        observer(BuildEvent::Step);
    }

    let summary = BuildSummary {
        env_id: env_id.clone(),
        candidates,
        expert_seed,
        expert,
        expert_deterministic_return,
        random,
        non_experts,
        non_expert_definition: definition,
        checkpoint_episodes: config.checkpoint_episodes,
        expert_trajectories: EXPERT_TRAJECTORIES.into(),
        demos,
    };
    Ok(Collected { summary, measured_for_figure: measured })
}

fn summary_markers(random: &CheckpointReturn, non_experts: &[NonExpertChoice], expert: &CheckpointReturn) -> Vec<crate::plot::Marker> {
    let mut m = vec![crate::plot::Marker { label: "random".into(), at: (0.0, random.mean) }];
    for n in non_experts {
        m.push(crate::plot::Marker {
            label: format!("non-expert {:.0} % (target {:.0} %)", n.fraction_above_random * 100.0, n.target * 100.0),
            at: (n.checkpoint.iteration as f64, n.checkpoint.mean),
        });
    }
    m.push(crate::plot::Marker { label: "expert".into(), at: (expert.iteration as f64, expert.mean) });
    m
}

/// `figure3.svg`, like the paper's Figure 3: every candidate's return under
/// exploration noise per iteration (the mean of its last ten training
/// episodes), the chosen expert's checkpoints as measured here, and the
/// chosen policies marked.
fn draw_figure(
    config: &DataBuildConfig,
    out: &Path,
    measured: &[CheckpointReturn],
    markers: &[crate::plot::Marker],
) -> Result<(), BuildError> {
    use crate::plot::{Series, line_chart};
    let mut series = Vec::new();
    for &seed in &config.expert_seeds {
        let path = out.join(format!("experts/seed-{seed}/progress.csv"));
        let points: Vec<(f64, f64)> = crate::run::read_rows::<TrainingReturn>(&path)?
            .into_iter()
            .filter_map(|r| Some((r.iteration as f64, r.mean_return?)))
            .collect();
        series.push(Series::line(format!("seed {seed} (training episodes)"), points));
    }
    series.push(Series::line(
        format!("chosen expert's checkpoints ({} episodes)", config.checkpoint_episodes),
        measured.iter().map(|m| (m.iteration as f64, m.mean)).collect(),
    ));
    let title = format!("{}: TRPO experts, returns with exploration noise", config.env_id);
    line_chart(&out.join("figure3.svg"), &title, "iteration", "return", &series, markers, &[])
        .map_err(|e| BuildError::Config(e.to_string()))
}

/// An expert's training return, as its `progress.csv` logs it.
#[derive(Deserialize)]
struct TrainingReturn {
    iteration: u64,
    mean_return: Option<f64>,
}

/// A row of `checkpoint-returns.csv`.
#[derive(Serialize)]
struct CheckpointReturnRow<'a> {
    iteration: u64,
    path: &'a str,
    stochastic_return_mean: crate::run::Decimal,
    stochastic_return_std: crate::run::Decimal,
}

fn write_checkpoint_returns(path: &Path, measured: &[CheckpointReturn]) -> Result<(), BuildError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for m in measured {
        let row = CheckpointReturnRow {
            iteration: m.iteration,
            path: &m.path,
            stochastic_return_mean: crate::run::Decimal(m.mean),
            stochastic_return_std: crate::run::Decimal(m.std),
        };
        w.serialize(row).map_err(|e| BuildError::Config(format!("{}: {e}", path.display())))?;
    }
    let bytes = w.into_inner().map_err(|e| BuildError::Config(format!("{}: {e}", path.display())))?;
    write_atomic(path, &bytes).map_err(|source| DataError::Io { path: path.to_owned(), source })?;
    Ok(())
}

/// The full expert trajectories of a build.
pub const EXPERT_TRAJECTORIES: &str = "expert-trajectories.npz";

/// The expert demonstrations of size `n`: `expert-N100.npz`.
pub fn demo_file(n: usize) -> String {
    format!("expert-N{n}.npz")
}

/// `non-expert-50.npz` for 0.5, `non-expert-72.5.npz` for 0.725.
pub fn non_expert_file(target: f64) -> String {
    let pct = format!("{:.1}", target * 100.0);
    format!("non-expert-{}.npz", pct.trim_end_matches(".0"))
}

fn write_summary(out: &Path, s: &BuildSummary, selection_episodes: usize) -> Result<(), DataError> {
    let json_path = out.join("summary.json");
    write_atomic(&json_path, serde_json::to_string_pretty(s).expect("serialises").as_bytes())
        .map_err(|source| DataError::Io { path: json_path, source })?;
    let mut md = format!("# Data build: {}\n\n", s.env_id);
    md.push_str("| expert candidate (seed) | deterministic return |\n|---|---|\n");
    for (seed, r) in &s.candidates {
        md.push_str(&format!("| {seed}{} | {r:.1} |\n", if *seed == s.expert_seed { " (chosen)" } else { "" }));
    }
    md.push_str(&format!("\nReturns under exploration noise, {} episodes each.", s.checkpoint_episodes));
    md.push_str(match s.non_expert_definition {
        NonExpertDefinition::FromRandom => " Non-expert targets are fractions of the way from the random policy to the expert.\n\n",
        NonExpertDefinition::Plain => " Non-expert targets are fractions of the expert's return (the paper's definition).\n\n",
    });
    md.push_str(
        "| policy | iteration | return | mean-action return | % of expert above random | plain % of expert | file |\n\
         |---|---|---|---|---|---|---|\n",
    );
    md.push_str(&format!("| random (initial) | 0 | {:.1} ± {:.1} | - | 0 | - | - |\n", s.random.mean, s.random.std));
    for n in &s.non_experts {
        md.push_str(&format!(
            "| non-expert (target {:.0} %) | {} | {:.1} ± {:.1} | {} | {:.1} | {:.1} | {} |\n",
            n.target * 100.0,
            n.checkpoint.iteration,
            n.checkpoint.mean,
            n.checkpoint.std,
            n.deterministic_return.map_or("-".into(), |r| format!("{r:.1}")),
            n.fraction_above_random * 100.0,
            n.plain_fraction * 100.0,
            n.file
        ));
    }
    md.push_str(&format!(
        "| expert | {} | {:.1} ± {:.1} | {:.1} | 100 | 100 | {} |\n",
        s.expert.iteration, s.expert.mean, s.expert.std, s.expert_deterministic_return, s.expert_trajectories
    ));
    md.push_str(&format!(
        "\nMean-action returns: {} episodes each, on the reset seeds of the chosen expert's selection evaluation.\n",
        selection_episodes
    ));
    md.push_str("\nExpert demonstrations: ");
    md.push_str(&s.demos.iter().map(|(n, f)| format!("N = {n} → {f}")).collect::<Vec<_>>().join(", "));
    md.push('\n');
    let md_path: PathBuf = out.join("summary.md");
    write_atomic(&md_path, md.as_bytes()).map_err(|source| DataError::Io { path: md_path, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(iteration: u64, mean: f64) -> CheckpointReturn {
        CheckpointReturn { iteration, path: format!("p{iteration}"), mean, std: 0.0 }
    }

    /// Both definitions on returns worked out by hand: random −300, expert
    /// 5000. "From random" 50 % is −300 + 0.5·5300 = 2350; plain 50 % is
    /// 2500, 70 % is 3500.
    #[test]
    fn non_expert_definitions_pick_the_nearest_checkpoint_by_hand() {
        let measured = [at(0, -300.0), at(1, 1000.0), at(2, 2300.0), at(3, 2600.0), at(4, 3400.0), at(5, 5000.0)];
        let (random, expert) = (&measured[0], &measured[5]);
        let pick = |t, d| choose_non_expert(&measured, random, expert, t, d).unwrap().iteration;
        assert_eq!(pick(0.5, NonExpertDefinition::FromRandom), 2, "|2300 − 2350| < |2600 − 2350|");
        assert_eq!(pick(0.5, NonExpertDefinition::Plain), 3, "|2600 − 2500| < |2300 − 2500|");
        assert_eq!(pick(0.7, NonExpertDefinition::Plain), 4);
        // From random, 70 % is 3410: the same checkpoint.
        assert_eq!(pick(0.7, NonExpertDefinition::FromRandom), 4);
        // Ties go to the earlier checkpoint.
        let tie = [at(0, 0.0), at(1, 40.0), at(2, 60.0), at(3, 100.0)];
        assert_eq!(choose_non_expert(&tie, &tie[0], &tie[3], 0.5, NonExpertDefinition::Plain).unwrap().iteration, 1);
    }

    #[test]
    fn unreachable_plain_targets_are_errors_that_say_why() {
        let measured = [at(0, 400.0), at(1, 700.0), at(2, 1000.0)];
        let e = choose_non_expert(&measured, &measured[0], &measured[2], 0.3, NonExpertDefinition::Plain).unwrap_err().to_string();
        assert!(e.contains("30 %") && e.contains("300.0") && e.contains("below the random policy's 400.0"), "{e}");
        // The other definition has no such limit: 400 + 0.3·600 = 580 is nearest 700.
        assert_eq!(choose_non_expert(&measured, &measured[0], &measured[2], 0.3, NonExpertDefinition::FromRandom).unwrap().iteration, 1);
        let negative = [at(0, -1200.0), at(1, -150.0)];
        let e = choose_non_expert(&negative, &negative[0], &negative[1], 0.5, NonExpertDefinition::Plain).unwrap_err().to_string();
        assert!(e.contains("positive expert return") && e.contains("-150.0"), "{e}");
    }

    /// A config at the default definition serialises as before the field
    /// existed (cell ids and `config.toml` comparisons hash this text);
    /// `plain` is written and read back.
    #[test]
    fn the_default_definition_leaves_serialisations_unchanged() {
        let c = DataBuildConfig::paper("Hopper-v5");
        let text = toml::to_string(&c).unwrap();
        assert!(!text.contains("non_expert_definition"), "{text}");
        assert!(!serde_json::to_string(&c).unwrap().contains("non_expert_definition"));
        let plain = DataBuildConfig { non_expert_definition: NonExpertDefinition::Plain, ..c.clone() };
        let text = toml::to_string(&plain).unwrap();
        assert!(text.contains("non_expert_definition = \"plain\""), "{text}");
        assert_eq!(toml::from_str::<DataBuildConfig>(&text).unwrap(), plain);
        let e = toml::from_str::<DataBuildConfig>("non_expert_definition = \"half\"").unwrap_err().to_string();
        assert!(e.contains("half") && e.contains("plain"), "{e}");
    }
}
