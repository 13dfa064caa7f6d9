//! Grid files and their expansion into cells.
//!
//! A grid names the axes of an experiment (environments, non-expert sets,
//! N, K, methods with their λ and ω, seeds) and the shared settings; its
//! plan is the list of cells (one imitation run each, of the GAIL family or
//! an offline baseline) with ids derived
//! from each cell's resolved config, so that the same cell has the same id
//! in any grid and a re-planned grid finds its finished cells again. The
//! data each environment needs is built once and shared by its cells.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::data::build::DataBuildConfig;
use crate::il::offline::{OfflineConfig, OfflineMethod};
use crate::il::{AnyConfig, AnyMethod, GailConfig, Method, MethodConfig, MethodSetting};

/// One method of a grid with the weights to try.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MethodAxis {
    /// The method: of the GAIL family, or an offline baseline (`bc`,
    /// `bc-all`, `dwbc`, `isw-bc`, `demodice`).
    pub method: AnyMethod,
    /// λ values (default: the paper's for the method; given for GAIL or an
    /// offline method, an error: they read none).
    #[serde(default)]
    pub lambdas: Vec<f64>,
    /// ω values (MM-GAIL only, an error for the others; default 0.01).
    #[serde(default)]
    pub omegas: Vec<f64>,
}

/// PU-GAIL's own settings in a grid (`[pu_gail]`), over its paper config
/// (η = 0.25, β = 0, the prior weighting), for every PU-GAIL cell; its λ
/// is the methods axis'. A report's column shows λ only: one setting per
/// grid reads unambiguously.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PuGailSettings {
    /// η, the expert share assumed in the unlabelled data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<f64>,
    /// β, how far below zero the estimated non-expert risk may go.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// The class weights, `prior` or `balanced`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pu_weighting: Option<crate::il::pu::PuWeighting>,
}

/// A grid file (TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// A name for reports.
    pub name: String,
    /// Environments.
    pub envs: Vec<String>,
    /// Non-expert sets, as target fractions of the expert's return (each a
    /// set the data build makes, e.g. 0.5 and 0.7).
    pub non_expert: Vec<f64>,
    /// Numbers of expert transitions N (with `k`, `iterations` and
    /// `eval_every`: the grid's one scenario, unless `scenarios` is given).
    #[serde(default)]
    pub n: Vec<usize>,
    /// Agent transitions per iteration K.
    #[serde(default)]
    pub k: Vec<usize>,
    /// Methods with their weights.
    pub methods: Vec<MethodAxis>,
    /// Seeds of the imitation runs.
    pub seeds: Vec<u64>,
    /// Iterations of every run.
    #[serde(default)]
    pub iterations: Option<u64>,
    /// Evaluation interval of every run.
    #[serde(default)]
    pub eval_every: Option<u64>,
    /// Blocks with N, K and a budget of their own, instead of the top-level
    /// `n`, `k`, `iterations` and `eval_every` (the paper's two scenarios:
    /// N ≤ 500 with K = 1000, N ≥ 1000 with K = 2000); the data build
    /// serves all of them.
    #[serde(default)]
    pub scenarios: Vec<Scenario>,
    /// Settings shared by all runs of the GAIL family (its env, seed,
    /// method, K, iterations and eval_every are set per cell: one of them
    /// here is an error; PU-GAIL's η, β and weighting go in `[pu_gail]`).
    #[serde(default)]
    pub imitation: Option<GailConfig>,
    /// Changes to the offline methods' runs, over each method's paper
    /// config (`OfflineConfig::paper`): a table names only the fields it
    /// changes, e.g. `iterations = 20`. Their env, seed and method are set
    /// per cell; N comes from the scenarios, whose K, `iterations` and
    /// `eval_every` do not apply (an offline run's budget is its own:
    /// 100 × 1000 gradient steps by default). Reports show an offline cell
    /// in the row of every K of its N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "Option<OfflineConfig>")]
    pub offline: Option<toml::Table>,
    /// PU-GAIL's η, β and class weights for every PU-GAIL cell of the grid,
    /// over its paper config (η = 0.25, β = 0, `prior`), e.g. `[pu_gail]`
    /// with `eta = 0.5`; its λ is the methods axis'.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pu_gail: Option<PuGailSettings>,
    /// Changes to an environment's data build, over the paper's build for
    /// that environment: a table names only the fields it changes, e.g.
    /// `[data."Ant-v5".expert]` with `iterations = 1500`. Its
    /// `non_expert_fractions` are set from the axis `non_expert` and its
    /// `demo_sizes` from the N values, unless the table lists them: a list
    /// that holds every N of the grid and more makes the same data build,
    /// and so the same cell ids, as a grid with those N values in that
    /// order (e.g. an ablation that shares the data and cells of a larger
    /// grid).
    #[serde(default)]
    #[schemars(with = "BTreeMap<String, DataBuildConfig>")]
    pub data: BTreeMap<String, toml::Table>,
    /// Cluster settings of `grid slurm` (account, qos, mem, time, extra
    /// `#SBATCH` lines, setup commands such as `module load`); the command
    /// line's options replace them (docs/experiments.md).
    #[serde(default, skip_serializing_if = "super::slurm::GridSlurm::is_unset")]
    pub slurm: super::slurm::GridSlurm,
}

/// A block of a grid: N × K at one budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Numbers of expert transitions N.
    pub n: Vec<usize>,
    /// Agent transitions per iteration K.
    pub k: Vec<usize>,
    /// Iterations of every run.
    pub iterations: u64,
    /// Evaluation interval of every run.
    pub eval_every: u64,
}

/// One cell: an imitation run and the data it reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Stable id: a readable prefix and a hash of the resolved config.
    pub id: String,
    /// Environment.
    pub env_id: String,
    /// Target fraction of the non-expert set.
    pub non_expert: f64,
    /// N.
    pub n: usize,
    /// The run's resolved config.
    pub config: AnyConfig,
}

/// Version of `plan.json`'s layout. Plans written before it was recorded
/// read as this version (nothing in them changed).
pub const PLAN_FORMAT: &str = "mgail-plan/1";

fn plan_format() -> String {
    PLAN_FORMAT.into()
}

/// The expansion of a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// [`PLAN_FORMAT`].
    #[serde(default = "plan_format")]
    pub format: String,
    /// The grid it came from.
    pub grid: Grid,
    /// Data builds, one per environment.
    pub data: BTreeMap<String, DataBuildConfig>,
    /// Cells in a stable order.
    pub cells: Vec<Cell>,
}

/// Why a grid file cannot be planned: the axis, key or cell at fault.
#[derive(Debug, thiserror::Error)]
pub enum GridError {
    /// The axes do not make a grid (an empty axis, scenarios that overlap).
    #[error("{0}")]
    Axes(String),
    /// A key's value is refused: `KEY: why`.
    #[error("{key}: {reason}")]
    Key {
        /// The key, as in the grid file (`envs`, `data.Hopper-v5`).
        key: String,
        /// Why.
        reason: String,
    },
    /// A key the plan sets itself, given in a table.
    #[error("{key} is set by the grid ({by}), not in {table}")]
    SetByGrid {
        /// The key (`offline.seed`).
        key: String,
        /// What sets it.
        by: &'static str,
        /// Where it was given.
        table: &'static str,
    },
    /// A task's `demo_sizes` lacks one of the grid's N values.
    #[error("data.{env}.demo_sizes = {demo_sizes:?} lacks N = {n}, one of the grid's N values")]
    MissingN {
        /// The task.
        env: String,
        /// Its `demo_sizes`.
        demo_sizes: Vec<usize>,
        /// The N it lacks.
        n: usize,
    },
    /// A cell's resolved config is invalid: `ENV METHOD: why`.
    #[error("{env} {method}: {reason}")]
    Cell {
        /// The cell's task.
        env: String,
        /// Its method.
        method: String,
        /// Why.
        reason: String,
    },
    /// Two cells resolve to the same run.
    #[error("two cells resolve to the same run ({0}); an axis repeats a value")]
    Duplicate(String),
    /// The `[slurm]` table.
    #[error(transparent)]
    Slurm(#[from] super::slurm::SlurmError),
}

impl GridError {
    fn key(key: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        Self::Key { key: key.into(), reason: reason.to_string() }
    }
}

impl Grid {
    /// The grid's scenarios: `scenarios`, or the one the top-level `n`, `k`,
    /// `iterations` and `eval_every` make.
    pub fn resolved_scenarios(&self) -> Result<Vec<Scenario>, GridError> {
        let top = !self.n.is_empty() || !self.k.is_empty() || self.iterations.is_some() || self.eval_every.is_some();
        let hint = if self.methods.iter().all(|m| m.method.is_offline()) {
            " (a grid of offline methods only needs one K, `iterations` and `eval_every` too: they key its report's rows; its cells do not read them)"
        } else {
            ""
        };
        let scenarios = match (top, self.scenarios.is_empty()) {
            (true, false) => {
                return Err(GridError::Axes("give either `n`, `k`, `iterations`, `eval_every` or `[[scenarios]]`, not both".into()));
            }
            (_, true) => vec![Scenario {
                n: self.n.clone(),
                k: self.k.clone(),
                iterations: self.iterations.ok_or_else(|| GridError::Axes(format!("`iterations` is missing{hint}")))?,
                eval_every: self.eval_every.ok_or_else(|| GridError::Axes(format!("`eval_every` is missing{hint}")))?,
            }],
            (false, false) => self.scenarios.clone(),
        };
        let mut seen = std::collections::BTreeMap::new();
        for (i, s) in scenarios.iter().enumerate() {
            let at = if self.scenarios.is_empty() { String::new() } else { format!("scenarios[{i}].") };
            if s.n.is_empty() {
                return Err(GridError::Axes(format!("axis `{at}n` is empty")));
            }
            if s.k.is_empty() {
                return Err(GridError::Axes(format!("axis `{at}k` is empty{hint}")));
            }
            // A report row is (task, set, N, K): two budgets must not share one.
            for &n in &s.n {
                for &k in &s.k {
                    if let Some(j) = seen.insert((n, k), i) {
                        return Err(GridError::Axes(format!("scenarios[{j}] and scenarios[{i}] both have N = {n} with K = {k}")));
                    }
                }
            }
        }
        Ok(scenarios)
    }

    /// Checks the axes.
    pub fn validate(&self) -> Result<(), GridError> {
        let empty = [("envs", self.envs.is_empty()), ("methods", self.methods.is_empty()), ("seeds", self.seeds.is_empty())];
        if let Some((axis, _)) = empty.iter().find(|(_, e)| *e) {
            return Err(GridError::Axes(format!("axis `{axis}` is empty")));
        }
        self.resolved_scenarios()?;
        if let Some(m) = self.methods.iter().find(|m| self.non_expert.is_empty() && m.method.uses_non_experts()) {
            return Err(GridError::Axes(format!("axis `non_expert` is empty, but {} needs a non-expert set", m.method.name())));
        }
        if let Some(m) = self.methods.iter().find(|m| m.method.is_offline() && !(m.lambdas.is_empty() && m.omegas.is_empty())) {
            return Err(GridError::Key {
                key: "methods".into(),
                reason: format!("{} has no λ or ω (its settings go in the `[offline]` table)", m.method.name()),
            });
        }
        if self.pu_gail.is_some() && !self.methods.iter().any(|m| m.method == AnyMethod::Gail(Method::PuGail)) {
            return Err(GridError::key("pu_gail", "the grid has no pu-gail method for these settings"));
        }
        // `[imitation]` is a whole config whose unnamed fields take their
        // defaults: a field the plan sets per cell that differs from its
        // default was given, and would be overwritten without a word
        // ([`plan_file`] also refuses one given at its default value).
        if let Some(c) = &self.imitation {
            let d = GailConfig::default();
            let differs = [
                c.env_id != d.env_id,
                c.seed != d.seed,
                c.method != d.method,
                c.samples_per_iteration != d.samples_per_iteration,
                c.iterations != d.iterations,
                c.eval_every != d.eval_every,
            ];
            if let Some(((key, by), _)) = IMITATION_SET_PER_CELL.into_iter().zip(differs).find(|g| g.1) {
                return Err(set_per_cell(key, by));
            }
        }
        // An axis of values the method does not read (`Method::reads`).
        for m in &self.methods {
            let AnyMethod::Gail(g) = m.method else { continue };
            let unread = [(MethodSetting::Lambda, m.lambdas.is_empty(), "λ"), (MethodSetting::Omega, m.omegas.is_empty(), "ω (MM-GAIL's)")];
            if let Some((_, _, what)) = unread.into_iter().find(|&(setting, empty, _)| !empty && !g.reads(setting)) {
                return Err(GridError::key("methods", format!("{} reads no {what}: its values would be dropped", m.method.name())));
            }
        }
        if let Some(key) = self.offline.iter().flat_map(|t| ["env_id", "seed", "method"].into_iter().filter(|k| t.contains_key(*k))).next()
        {
            return Err(GridError::SetByGrid {
                key: format!("offline.{key}"),
                by: "its axes envs, seeds and methods",
                table: "the `[offline]` table",
            });
        }
        for env in &self.envs {
            // An env names the task's data folder and prefixes its cell ids
            // through `env::folder_name` and `env::file_name`, which make
            // any id (`xml_file=./my.xml` too) one plain path component.
            crate::env::canonical_id(env).map_err(|e| GridError::key("envs", e))?;
        }
        if let Some(env) = self.data.keys().find(|e| !self.envs.contains(e)) {
            return Err(GridError::key(format!("data.{env}"), "not one of the grid's envs"));
        }
        self.slurm.validate()?;
        Ok(())
    }

    /// Expands the grid into its cells (env × non-expert set × scenario
    /// (N × K) × method × λ × ω × seed), GAIL's with the first non-expert
    /// set only (it does not learn from that set; reports show its cells in
    /// every set's row).
    pub fn plan(&self) -> Result<Plan, GridError> {
        self.validate()?;
        let scenarios = self.resolved_scenarios()?;
        // Every N once, in the order of first appearance (a one-scenario
        // grid's `n` as written: the data build's config is part of each
        // cell's id).
        let mut demo_sizes: Vec<usize> = Vec::new();
        for &n in scenarios.iter().flat_map(|s| &s.n) {
            if !demo_sizes.contains(&n) {
                demo_sizes.push(n);
            }
        }
        let mut data = BTreeMap::new();
        for env in &self.envs {
            data.insert(env.clone(), self.data_build(env, &demo_sizes)?);
        }
        let sets: Vec<f64> = if self.non_expert.is_empty() { vec![0.5] } else { self.non_expert.clone() };
        let (settings, offline) = self.method_settings();
        let blocks: Vec<(&Scenario, usize, usize)> =
            scenarios.iter().flat_map(|s| s.n.iter().flat_map(move |&n| s.k.iter().map(move |&k| (s, n, k)))).collect();
        let mut cells = Vec::new();
        for env in &self.envs {
            let model = crate::env::xml_file_sha256(env).map_err(|e| GridError::key("envs", e))?;
            for (set_index, &ne) in sets.iter().enumerate() {
                for &(s, n, k) in &blocks {
                    // GAIL trains on the expert set alone: with any non-expert
                    // set its returns are the same (only the discriminator's
                    // logged posteriors on that set differ), so it runs once,
                    // with the first set, and reports use it in every set's row.
                    for method in settings.iter().filter(|m| set_index == 0 || m.method != Method::Gail) {
                        for &seed in &self.seeds {
                            let mut c = self.imitation.clone().unwrap_or_else(|| GailConfig::paper(env, method.method));
                            c.env_id.clone_from(env);
                            c.seed = seed;
                            c.samples_per_iteration = k;
                            c.iterations = s.iterations;
                            c.eval_every = s.eval_every;
                            c.method = method.clone();
                            c.validate_for(1).map_err(|e| GridError::Cell {
                                env: env.clone(),
                                method: method.method.to_string(),
                                reason: e.to_string(),
                            })?;
                            let config = AnyConfig::Gail(c);
                            let id = cell_id(env, ne, n, &config, &data[env], model.as_deref());
                            cells.push(Cell { id, env_id: env.clone(), non_expert: ne, n, config });
                        }
                    }
                }
                // An offline run reads no K: one cell per N. BC, which does
                // not read D_N, runs with the first set only, as GAIL does.
                for &n in &demo_sizes {
                    for &method in offline.iter().filter(|m| set_index == 0 || m.uses_non_experts()) {
                        for &seed in &self.seeds {
                            let config = self.offline_config(env, method, seed)?;
                            let id = cell_id(env, ne, n, &config, &data[env], model.as_deref());
                            cells.push(Cell { id, env_id: env.clone(), non_expert: ne, n, config });
                        }
                    }
                }
            }
        }
        let mut seen = std::collections::BTreeSet::new();
        if let Some(dup) = cells.iter().find(|c| !seen.insert(c.id.clone())) {
            return Err(GridError::Duplicate(dup.id.clone()));
        }
        Ok(Plan { format: PLAN_FORMAT.into(), grid: self.clone(), data, cells })
    }
}

impl Grid {
    /// The data build of `env`: the paper's, with the grid's `[data.ENV]`
    /// changes, the grid's N values (`demo_sizes`) and non-expert sets.
    fn data_build(&self, env: &str, demo_sizes: &[usize]) -> Result<DataBuildConfig, GridError> {
        let paper = DataBuildConfig::paper(env);
        if let Some(changes) = self.data.get(env) {
            // What the plan sets itself would be overwritten silently.
            let expert = changes.get("expert").and_then(|e| e.as_table());
            let set = ["env_id", "non_expert_fractions"].into_iter().find(|k| changes.contains_key(*k)).map(str::to_owned).or_else(|| {
                ["env_id", "seed"].into_iter().find(|k| expert.is_some_and(|e| e.contains_key(*k))).map(|k| format!("expert.{k}"))
            });
            if let Some(field) = set {
                return Err(GridError::SetByGrid {
                    key: format!("data.{env}.{field}"),
                    by: "the task, its axes n and non_expert, and expert_seeds",
                    table: "a data table",
                });
            }
        }
        let mut d = match self.data.get(env) {
            Some(changes) => crate::config::overlay(&paper, changes.clone()).map_err(|e| GridError::key(format!("data.{env}"), e))?,
            None => paper,
        };
        d.env_id = env.to_owned();
        d.expert.env_id = env.to_owned();
        if self.data.get(env).is_some_and(|t| t.contains_key("demo_sizes")) {
            if let Some(n) = demo_sizes.iter().find(|n| !d.demo_sizes.contains(n)) {
                return Err(GridError::MissingN { env: env.to_owned(), demo_sizes: d.demo_sizes.clone(), n: *n });
            }
        } else {
            d.demo_sizes = demo_sizes.to_vec();
        }
        d.non_expert_fractions = if self.non_expert.is_empty() { vec![0.5] } else { self.non_expert.clone() };
        crate::config::Validate::validate(&d).map_err(|e| GridError::key(format!("data.{env}"), e))?;
        Ok(d)
    }

    /// Every (method, λ, ω) setting the GAIL family's method axes name, and
    /// the offline methods.
    fn method_settings(&self) -> (Vec<MethodConfig>, Vec<OfflineMethod>) {
        let mut settings = Vec::new();
        let mut offline = Vec::new();
        for axis in &self.methods {
            let method = match axis.method {
                AnyMethod::Gail(m) => m,
                AnyMethod::Offline(m) => {
                    offline.push(m);
                    continue;
                }
            };
            let mut paper = MethodConfig::paper(method);
            if let (Method::PuGail, Some(p)) = (method, &self.pu_gail) {
                paper.eta = p.eta.unwrap_or(paper.eta);
                paper.beta = p.beta.unwrap_or(paper.beta);
                paper.pu_weighting = p.pu_weighting.unwrap_or(paper.pu_weighting);
            }
            let lambdas = if method == Method::Gail || axis.lambdas.is_empty() { vec![paper.lambda] } else { axis.lambdas.clone() };
            let omegas = if method != Method::MmGail || axis.omegas.is_empty() { vec![paper.omega] } else { axis.omegas.clone() };
            for &lambda in &lambdas {
                for &omega in &omegas {
                    settings.push(MethodConfig { lambda, omega, ..paper.clone() });
                }
            }
        }
        (settings, offline)
    }

    /// The resolved config of an offline cell: `method`'s paper config with
    /// the `[offline]` table's changes.
    fn offline_config(&self, env: &str, method: OfflineMethod, seed: u64) -> Result<AnyConfig, GridError> {
        let paper = OfflineConfig::paper(env, method);
        let mut c = match &self.offline {
            Some(changes) => crate::config::overlay(&paper, changes.clone()).map_err(|e| GridError::key("offline", e))?,
            None => paper,
        };
        c.env_id = env.to_owned();
        c.seed = seed;
        c.method = method;
        let config = AnyConfig::Offline(c);
        config.validate_for(1).map_err(|e| GridError::Cell {
            env: env.to_owned(),
            method: method.name().to_string(),
            reason: format!("the `[offline]` table (every offline method reads it): {e}"),
        })?;
        Ok(config)
    }
}

/// `hopper-v5_ne50_n1000_k1000_mgail_l0.5_s0_<hash>` (an offline cell:
/// `hopper-v5_ne50_n1000_dwbc_s0_<hash>`, no K; the env as
/// [`crate::env::file_name`] writes it); the hash covers the cell's
/// resolved run config (a GAIL family's as it serialised before offline
/// cells existed), its data build and data choice, and the SHA-256 of the
/// env's own model file (`model`, when its id has `xml_file`), so any
/// change to what the cell computes changes its id.
fn cell_id(env: &str, ne: f64, n: usize, config: &AnyConfig, data: &DataBuildConfig, model: Option<&str>) -> String {
    let mut identity = serde_json::json!({ "config": config, "data": data, "non_expert": ne, "n": n });
    if let Some(sha256) = model {
        identity["model_sha256"] = sha256.into();
    }
    let digest = Sha256::digest(serde_json::to_vec(&identity).expect("serialises"));
    let hash: String = digest.iter().take(4).map(|b| format!("{b:02x}")).collect();
    let prefix = format!("{}_ne{}_n{n}", crate::env::file_name(env), (ne * 100.0).round());
    let c = match config {
        AnyConfig::Gail(c) => c,
        AnyConfig::Offline(c) => return format!("{prefix}_{}_s{}_{hash}", c.method.slug(), c.seed),
    };
    let mut id = format!("{prefix}_k{}_{}", c.samples_per_iteration, c.method.method.slug());
    if c.method.method != Method::Gail {
        id.push_str(&format!("_l{}", c.method.lambda));
    }
    if c.method.method == Method::MmGail {
        id.push_str(&format!("_w{}", c.method.omega));
    }
    id.push_str(&format!("_s{}_{hash}", c.seed));
    id
}

/// Why [`plan_file`] could not plan a grid file.
#[derive(Debug, thiserror::Error)]
pub enum PlanFileError {
    /// The grid file or the plan could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The grid file is not a grid (TOML, unknown keys).
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The grid's values do not make a plan.
    #[error("{path}: {source}")]
    Grid {
        /// The file.
        path: std::path::PathBuf,
        /// Why (boxed: a grid error is large, and this one is rare).
        source: Box<GridError>,
    },
}

/// The `[imitation]` fields the plan sets per cell, with what sets them.
const IMITATION_SET_PER_CELL: [(&str, &str); 6] = [
    ("env_id", "its axis envs"),
    ("seed", "its axis seeds"),
    ("method", "its methods, lambdas and omegas; PU-GAIL's η, β and weighting: `[pu_gail]`"),
    ("samples_per_iteration", "its k"),
    ("iterations", "its iterations"),
    ("eval_every", "its eval_every"),
];

fn set_per_cell(key: &str, by: &'static str) -> GridError {
    GridError::SetByGrid { key: format!("imitation.{key}"), by, table: "the `[imitation]` table" }
}

/// Plans the grid file `grid` into the folder `out` (made if missing):
/// `out/plan.json`, written atomically. What `mgail grid plan` and the
/// Python package's `grid_plan` do.
pub fn plan_file(grid: &std::path::Path, out: &std::path::Path) -> Result<(Grid, Plan), PlanFileError> {
    let io = |path: &std::path::Path| {
        let path = path.to_owned();
        move |source| PlanFileError::Io { path, source }
    };
    let text = std::fs::read_to_string(grid).map_err(io(grid))?;
    let g: Grid = toml::from_str(&text).map_err(|e| PlanFileError::Parse { path: grid.to_owned(), message: e.to_string() })?;
    let grid_error = |source| PlanFileError::Grid { path: grid.to_owned(), source: Box::new(source) };
    // A field the plan sets per cell, given in `[imitation]` even at its
    // default value (the typed config cannot tell that from absent).
    let raw: Option<toml::Table> = toml::from_str::<toml::Table>(&text).ok().and_then(|t| t.get("imitation")?.as_table().cloned());
    if let Some((key, by)) = raw.and_then(|t| IMITATION_SET_PER_CELL.into_iter().find(|(k, _)| t.contains_key(*k))) {
        return Err(grid_error(set_per_cell(key, by)));
    }
    let plan = g.plan().map_err(grid_error)?;
    std::fs::create_dir_all(out).map_err(io(out))?;
    let path = super::layout::GridDir::new(out).plan();
    let json = serde_json::to_string_pretty(&plan).expect("a plan serialises");
    crate::io::write_atomic(&path, json.as_bytes()).map_err(io(&path))?;
    Ok((g, plan))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        toml::from_str(
            r#"
            name = "t"
            envs = ["Hopper-v5"]
            non_expert = [0.5, 0.7]
            n = [100, 1000]
            k = [1000]
            seeds = [0, 1]
            iterations = 100
            eval_every = 10
            [[methods]]
            method = "gail"
            [[methods]]
            method = "m-gail"
            lambdas = [0.1, 0.5]
            [[methods]]
            method = "mm-gail"
            omegas = [0.01, 0.1]
            "#,
        )
        .unwrap()
    }

    #[test]
    fn data_tables_change_only_their_task_over_its_paper_build() {
        let base = r#"
            name = "d"
            envs = ["Hopper-v5", "Walker2d-v5"]
            non_expert = [0.5]
            n = [100]
            k = [1000]
            seeds = [0]
            iterations = 10
            eval_every = 5
            [[methods]]
            method = "gail"
        "#;
        let plain: Grid = toml::from_str(base).unwrap();
        let tuned: Grid = toml::from_str(&format!("{base}\n[data.\"Walker2d-v5\".expert]\niterations = 7\n")).unwrap();
        let (p, q) = (plain.plan().unwrap(), tuned.plan().unwrap());
        assert_eq!(q.data["Walker2d-v5"].expert.iterations, 7);
        // The rest of Walker2d's paper build stays, its entropy bonus included.
        assert_eq!(q.data["Walker2d-v5"].expert.trpo.entropy_coef, 1e-4);
        assert_eq!(q.data["Hopper-v5"], p.data["Hopper-v5"]);
        let ids = |p: &Plan, env: &str| p.cells.iter().filter(|c| c.env_id == env).map(|c| c.id.clone()).collect::<Vec<_>>();
        assert_eq!(ids(&q, "Hopper-v5"), ids(&p, "Hopper-v5"));
        assert_ne!(ids(&q, "Walker2d-v5"), ids(&p, "Walker2d-v5"));
        // A plan with tables survives its JSON round trip.
        let back: Plan = serde_json::from_str(&serde_json::to_string(&q).unwrap()).unwrap();
        assert_eq!(back, q);
        let typo: Grid = toml::from_str(&format!("{base}\n[data.\"Walker2d-v5\".expert]\niteration = 7\n")).unwrap();
        let e = typo.plan().unwrap_err().to_string();
        assert!(e.contains("data.Walker2d-v5") && e.contains("unknown field `iteration`") && !e.contains('\n'), "{e}");
        for (table, field) in [("", "non_expert_fractions = [0.3]"), (".expert", "seed = 3"), (".expert", "env_id = \"Ant-v5\"")] {
            let g: Grid = toml::from_str(&format!("{base}\n[data.\"Walker2d-v5\"{table}]\n{field}\n")).unwrap();
            let e = g.plan().unwrap_err().to_string();
            let name = field.split(' ').next().unwrap();
            assert!(e.contains(&format!("data.Walker2d-v5{table}.{name} is set by the grid")), "{e}");
        }
    }

    /// A grid that lists more demonstration sizes than its N values shares
    /// the data build and the cell ids of a grid with those N values.
    #[test]
    fn a_data_table_can_name_more_demo_sizes() {
        let base = r#"
            name = "d"
            envs = ["Hopper-v5"]
            non_expert = [0.5]
            k = [1000]
            seeds = [0, 1]
            iterations = 10
            eval_every = 5
            [[methods]]
            method = "gail"
            [[methods]]
            method = "m-gail"
        "#;
        let large: Grid = toml::from_str(&format!("n = [100, 1000]\n{base}")).unwrap();
        let slice: Grid = toml::from_str(&format!("n = [100]\n{base}\n[data.\"Hopper-v5\"]\ndemo_sizes = [100, 1000]\n")).unwrap();
        let plain: Grid = toml::from_str(&format!("n = [100]\n{base}")).unwrap();
        let (large, slice, plain) = (large.plan().unwrap(), slice.plan().unwrap(), plain.plan().unwrap());
        assert_eq!(slice.data, large.data);
        let ids = |p: &Plan| p.cells.iter().filter(|c| c.n == 100).map(|c| c.id.clone()).collect::<Vec<_>>();
        assert_eq!(slice.cells.len(), 4);
        assert_eq!(ids(&slice), ids(&large));
        assert_ne!(ids(&slice), ids(&plain), "the data build is part of a cell's id");
        let short: Grid = toml::from_str(&format!("n = [100]\n{base}\n[data.\"Hopper-v5\"]\ndemo_sizes = [1000]\n")).unwrap();
        let e = short.plan().unwrap_err().to_string();
        assert!(e.contains("data.Hopper-v5.demo_sizes = [1000] lacks N = 100"), "{e}");
    }

    #[test]
    fn expands_the_product_with_stable_unique_ids() {
        let p = grid().plan().unwrap();
        // 2 N × 1 K × (GAIL 1 + 2 sets × (M-GAIL 2 + MM-GAIL 2)) × 2 seeds.
        assert_eq!(p.cells.len(), 2 * (1 + 2 * 4) * 2);
        let again = grid().plan().unwrap();
        assert_eq!(p.cells.iter().map(|c| &c.id).collect::<Vec<_>>(), again.cells.iter().map(|c| &c.id).collect::<Vec<_>>());
        assert!(p.cells.iter().any(|c| c.id.starts_with("hopper-v5_ne50_n100_k1000_mgail_l0.1_s0_")));
        assert_eq!(p.data["Hopper-v5"].demo_sizes, vec![100, 1000]);
        // A cell's id depends on what it computes, not on the rest of the grid.
        let mut smaller = grid();
        smaller.seeds = vec![1];
        let ids: std::collections::BTreeSet<_> = p.cells.iter().map(|c| c.id.clone()).collect();
        assert!(smaller.plan().unwrap().cells.iter().all(|c| ids.contains(&c.id)));
        let mut longer = grid();
        longer.iterations = Some(200);
        assert!(longer.plan().unwrap().cells.iter().all(|c| !ids.contains(&c.id)));
    }

    #[test]
    fn shipped_presets_plan() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("grids");
        let mut count = BTreeMap::new();
        for path in std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "toml")) {
            let name = path.file_stem().unwrap().to_string_lossy().into_owned();
            let g: Grid = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"));
            count.insert(name.clone(), g.plan().unwrap_or_else(|e| panic!("{name}: {e}")).cells.len());
        }
        // tasks × N values × (2 sets × the method settings other than GAIL,
        // + GAIL once) × 5 seeds.
        let expected = [
            ("ablation-lambda", (2 * 4 + 1) * 5),
            ("ant-3m", (2 * 4 + 1) * 5),
            // GAIL and M-GAIL, 3 seeds.
            ("ant-clipping", (2 + 1) * 3),
            // The reproduction's three tasks, and as many offline cells.
            ("baselines", 2 * 3 * 2 * (2 * 4 + 1) * 5 + 3 * 2 * 2 * 5),
            ("laptop", 6),
            ("paper-budget-halfcheetah", (2 * 4 + 1) * 5),
            ("paper-budget-halfcheetah-10-seeds", (2 * 4 + 1) * 10),
            // GAIL and M-GAIL with one discriminator step, 2 seeds.
            ("paper-budget-halfcheetah-disc1", (2 + 1) * 2),
            ("paper-large", 4 * 2 * (2 * 10 + 1) * 5),
            ("paper-small", 4 * 3 * (2 * 10 + 1) * 5),
            ("reproduction", 4 * 2 * (2 * 4 + 1) * 5),
        ];
        assert_eq!(count, expected.into_iter().map(|(n, c)| (n.to_string(), c)).collect(), "every preset, with its cell count");
    }

    /// Finished cells are found by id: a code change must not change the id
    /// of an unchanged cell (these are the laptop grid's, planned in an
    /// earlier version and committed with its results).
    #[test]
    fn cell_ids_are_stable_across_versions() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("grids");
        let g: Grid = toml::from_str(&std::fs::read_to_string(dir.join("laptop.toml")).unwrap()).unwrap();
        let ids: Vec<String> = g.plan().unwrap().cells.into_iter().map(|c| c.id).collect();
        let expected = [
            "hopper-v5_ne50_n100_k1000_gail_s0_aae9742f",
            "hopper-v5_ne50_n100_k1000_gail_s1_1b5fda04",
            "hopper-v5_ne50_n100_k1000_ugail_l0.01_s0_1c082970",
            "hopper-v5_ne50_n100_k1000_ugail_l0.01_s1_388c4621",
            "hopper-v5_ne50_n100_k1000_mgail_l0.5_s0_6e92046d",
            "hopper-v5_ne50_n100_k1000_mgail_l0.5_s1_a4e75adf",
        ];
        assert_eq!(ids, expected);
    }

    /// A code change must not orphan committed results: every finished
    /// cell in docs/results/reproduction is a cell of today's plan of
    /// grids/reproduction.toml (GAIL's cells of the second non-expert set,
    /// from the version that ran GAIL with every set, were dropped there
    /// when the plan stopped making them).
    #[test]
    fn the_committed_reproduction_cells_keep_their_ids() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let g: Grid = toml::from_str(&std::fs::read_to_string(root.join("grids/reproduction.toml")).unwrap()).unwrap();
        let planned: std::collections::BTreeSet<String> = g.plan().unwrap().cells.into_iter().map(|c| c.id).collect();
        assert_eq!(planned.len(), 360);
        let committed: Vec<String> = std::fs::read_dir(root.join("docs/results/reproduction/cells"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(committed.len() >= 235, "{}", committed.len());
        let orphans: Vec<&String> = committed.iter().filter(|id| !planned.contains(*id)).collect();
        assert!(orphans.is_empty(), "committed cells the plan no longer has: {orphans:?}");
    }

    /// The online cells of grids/baselines.toml are the reproduction's
    /// (same ids), so that its report tests the offline methods against the
    /// committed GAIL-family runs of the same data.
    #[test]
    fn the_baselines_grid_shares_the_reproductions_online_cells() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let plan = |name: &str| {
            let g: Grid = toml::from_str(&std::fs::read_to_string(root.join(format!("grids/{name}.toml"))).unwrap()).unwrap();
            g.plan().unwrap()
        };
        let (baselines, reproduction) = (plan("baselines"), plan("reproduction"));
        // The paper's methods: the reproduction's cells; PU-GAIL's are new.
        let pu = AnyMethod::Gail(Method::PuGail);
        let online: std::collections::BTreeSet<&str> =
            baselines.cells.iter().filter(|c| !c.config.method().is_offline() && c.config.method() != pu).map(|c| c.id.as_str()).collect();
        assert_eq!(baselines.cells.iter().filter(|c| c.config.method() == pu).count(), 60);
        let shared: std::collections::BTreeSet<&str> =
            reproduction.cells.iter().filter(|c| c.env_id != "Ant-v5").map(|c| c.id.as_str()).collect();
        assert_eq!(online, shared);
        for (env, build) in &baselines.data {
            assert_eq!(build, &reproduction.data[env], "{env}: the reproduction's data build");
        }
    }

    fn with_offline(extra: &str) -> Result<Plan, String> {
        let text = format!(
            r#"
            name = "o"
            envs = ["Hopper-v5"]
            non_expert = [0.5, 0.7]
            seeds = [0, 1]
            [[scenarios]]
            n = [100]
            k = [1000, 2000]
            iterations = 10
            eval_every = 5
            [[methods]]
            method = "gail"
            [[methods]]
            method = "bc"
            [[methods]]
            method = "dwbc"
            {extra}
        "#
        );
        toml::from_str::<Grid>(&text).map_err(|e| e.to_string())?.plan().map_err(|e| e.to_string())
    }

    #[test]
    fn offline_cells_have_no_k_and_their_own_budget() {
        let p = with_offline("").unwrap();
        let ids: Vec<&str> = p.cells.iter().map(|c| c.id.as_str()).collect();
        // GAIL: 2 K × 2 seeds with the first set; BC once per N and seed
        // (first set), DWBC per set: no K in them.
        assert_eq!(p.cells.len(), 4 + 2 + 2 * 2, "{ids:?}");
        let bc: Vec<&Cell> = p.cells.iter().filter(|c| c.config.method() == AnyMethod::Offline(OfflineMethod::Bc)).collect();
        assert_eq!(bc.iter().map(|c| c.non_expert).collect::<Vec<_>>(), [0.5, 0.5]);
        assert!(bc[0].id.starts_with("hopper-v5_ne50_n100_bc_s0_"), "{}", bc[0].id);
        let dwbc: Vec<&Cell> = p.cells.iter().filter(|c| c.config.method() == AnyMethod::Offline(OfflineMethod::Dwbc)).collect();
        assert_eq!(dwbc.iter().map(|c| c.non_expert).collect::<Vec<_>>(), [0.5, 0.5, 0.7, 0.7]);
        // The scenario's iterations are the online cells'; DWBC keeps its
        // paper learning rate.
        let AnyConfig::Offline(c) = &dwbc[0].config else { panic!("offline") };
        assert_eq!((c.iterations, c.eval_every, c.policy_adam.lr), (100, 5, 1e-4));
        // The online cells' ids do not depend on the offline methods.
        let plain = {
            let mut g = p.grid.clone();
            g.methods.retain(|m| !m.method.is_offline());
            g.plan().unwrap()
        };
        let online: Vec<&str> = p.cells.iter().filter(|c| !c.config.method().is_offline()).map(|c| c.id.as_str()).collect();
        assert_eq!(online, plain.cells.iter().map(|c| c.id.as_str()).collect::<Vec<_>>());
        // An [offline] table changes every offline cell over its method's
        // paper config, and so their ids.
        let q = with_offline("[offline]\niterations = 3\n").unwrap();
        let AnyConfig::Offline(c) = &q.cells.iter().find(|c| c.id.contains("_dwbc_")).unwrap().config else { panic!("offline") };
        assert_eq!((c.iterations, c.policy_adam.lr), (3, 1e-4));
        assert!(q.cells.iter().filter(|c| c.config.method().is_offline()).all(|c| !ids.contains(&c.id.as_str())));
        // A plan with offline cells survives its JSON round trip.
        let back: Plan = serde_json::from_str(&serde_json::to_string(&q).unwrap()).unwrap();
        assert_eq!(back, q);
    }

    #[test]
    fn bad_offline_settings_are_errors() {
        let e = with_offline("[offline]\nseed = 3\n").unwrap_err();
        assert!(e.contains("offline.seed is set by the grid"), "{e}");
        let e = with_offline("[offline]\nminibach = 3\n").unwrap_err();
        assert!(e.contains("offline") && e.contains("minibach"), "{e}");
        let e = with_offline("[offline]\nminibatch = 0\n").unwrap_err();
        assert!(e.contains("offline") && e.contains("minibatch"), "{e}");
        let e = with_offline("[[methods]]\nmethod = \"isw-bc\"\nlambdas = [0.1]\n").unwrap_err();
        assert!(e.contains("isw-bc has no λ"), "{e}");
        let e = with_offline("[[methods]]\nmethod = \"iswbc\"\n").unwrap_err();
        assert!(e.contains("unknown method `iswbc`"), "{e}");
    }

    /// What the plan sets per cell is an error in `[imitation]` too (it
    /// was overwritten without a word), the rest of the table is kept.
    #[test]
    fn imitation_fields_the_grid_sets_are_errors() {
        assert!(with_offline("[imitation]\neval_episodes = 3\n").is_ok());
        for (field, by) in [
            ("seed = 3", "its axis seeds"),
            ("method = { method = \"pu-gail\", eta = 0.5 }", "its methods, lambdas and omegas; PU-GAIL's η, β and weighting: `[pu_gail]`"),
            ("eval_every = 3", "its eval_every"),
            ("iterations = 7", "its iterations"),
            ("samples_per_iteration = 500", "its k"),
            ("env_id = \"Ant-v5\"", "its axis envs"),
        ] {
            let e = with_offline(&format!("[imitation]\n{field}\n")).unwrap_err();
            let key = field.split(' ').next().unwrap();
            assert_eq!(e, format!("imitation.{key} is set by the grid ({by}), not in the `[imitation]` table"));
        }
        // A grid file's field at its default value is refused too.
        let dir = std::env::temp_dir().join(format!("mgail-imitation-keys-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("g.toml");
        let text = "name = \"g\"\nenvs = [\"Hopper-v5\"]\nnon_expert = [0.5]\nn = [100]\nk = [1000]\nseeds = [0]\niterations = 10\neval_every = 5\n[[methods]]\nmethod = \"gail\"\n[imitation]\n";
        std::fs::write(&file, format!("{text}eval_episodes = 3\n")).unwrap();
        assert!(plan_file(&file, &dir.join("ok")).is_ok());
        std::fs::write(&file, format!("{text}seed = 0\n")).unwrap();
        let e = plan_file(&file, &dir.join("bad")).unwrap_err().to_string();
        assert!(e.ends_with("imitation.seed is set by the grid (its axis seeds), not in the `[imitation]` table"), "{e}");
        assert!(!dir.join("bad").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A method axis' values the method does not read are refused.
    #[test]
    fn method_axes_a_method_does_not_read_are_errors() {
        assert!(grid().validate().is_ok());
        let mut g = grid();
        g.methods[0].lambdas = vec![0.1];
        assert_eq!(g.validate().unwrap_err().to_string(), "methods: gail reads no λ: its values would be dropped");
        let mut g = grid();
        g.methods[1].omegas = vec![0.1];
        assert_eq!(g.validate().unwrap_err().to_string(), "methods: m-gail reads no ω (MM-GAIL's): its values would be dropped");
    }

    /// `[pu_gail]` sets PU-GAIL's η, β and weighting for its cells, and
    /// changes no other cell.
    #[test]
    fn pu_gail_settings_change_its_cells_only() {
        let pu = "[[methods]]\nmethod = \"pu-gail\"\n";
        let base = with_offline(pu).unwrap();
        let set = with_offline(&format!("{pu}[pu_gail]\neta = 0.5\npu_weighting = \"balanced\"\n")).unwrap();
        assert_eq!(base.cells.len(), set.cells.len());
        let mut changed = 0;
        for (a, b) in base.cells.iter().zip(&set.cells) {
            if let AnyConfig::Gail(c) = &b.config
                && c.method.method == Method::PuGail
            {
                assert_eq!((c.method.eta, c.method.beta, c.method.pu_weighting), (0.5, 0.0, crate::il::pu::PuWeighting::Balanced));
                assert_ne!(a.id, b.id);
                assert_eq!(a.id.rsplit_once('_').unwrap().0, b.id.rsplit_once('_').unwrap().0, "only the hash differs");
                changed += 1;
            } else {
                assert_eq!(a, b);
            }
        }
        assert_eq!(changed, 8);
        let AnyConfig::Gail(c) = &base.cells.iter().find(|c| c.config.method() == AnyMethod::Gail(Method::PuGail)).unwrap().config else {
            panic!("pu-gail")
        };
        assert_eq!(c.method.eta, 0.25);
        let e = with_offline(&format!("{pu}[pu_gail]\nlambda = 0.1\n")).unwrap_err();
        assert!(e.contains("unknown field `lambda`"), "{e}");
        let e = with_offline("[pu_gail]\neta = 0.5\n").unwrap_err();
        assert_eq!(e, "pu_gail: the grid has no pu-gail method for these settings");
        let e = with_offline(&format!("{pu}[pu_gail]\neta = 1.5\n")).unwrap_err();
        assert!(e.contains("method.eta") && e.contains("1.5"), "{e}");
    }

    #[test]
    fn an_offline_only_grid_is_told_why_it_needs_k() {
        let grid = |extra: &str| {
            toml::from_str::<Grid>(&format!(
                "name = \"o\"\nenvs = [\"Hopper-v5\"]\nnon_expert = [0.5]\nseeds = [0]\nn = [100]\n{extra}[[methods]]\nmethod = \"bc\"\n"
            ))
            .unwrap()
            .plan()
            .unwrap_err()
            .to_string()
        };
        let e = grid("iterations = 1\neval_every = 1\n");
        assert!(e.contains("axis `k` is empty (a grid of offline methods only needs one K"), "{e}");
        let e = grid("k = [1000]\n");
        assert!(e.contains("`iterations` is missing (a grid of offline methods only"), "{e}");
        assert!(grid("k = [1000]\niterations = 1\neval_every = 1\n[offline]\nminibatch = 0\n").contains("minibatch"));
    }

    #[test]
    fn gail_runs_once_per_scenario_and_seed() {
        let g: Grid = toml::from_str(
            r#"
            name = "g"
            envs = ["Hopper-v5"]
            non_expert = [0.7, 0.5]
            n = [100]
            k = [1000]
            seeds = [0, 1]
            iterations = 10
            eval_every = 5
            [[methods]]
            method = "gail"
            [[methods]]
            method = "m-gail"
        "#,
        )
        .unwrap();
        let cells = g.plan().unwrap().cells;
        let gail: Vec<f64> = cells.iter().filter(|c| c.config.method() == AnyMethod::Gail(Method::Gail)).map(|c| c.non_expert).collect();
        let mgail: Vec<f64> = cells.iter().filter(|c| c.config.method() == AnyMethod::Gail(Method::MGail)).map(|c| c.non_expert).collect();
        assert_eq!(gail, [0.7, 0.7], "GAIL once per seed, with the first set");
        assert_eq!(mgail, [0.7, 0.7, 0.5, 0.5]);
    }

    #[test]
    fn scenarios_pair_their_n_with_their_k_and_budget() {
        let text = r#"
            name = "s"
            envs = ["Hopper-v5"]
            non_expert = [0.5]
            seeds = [0]
            [[methods]]
            method = "gail"
            [[scenarios]]
            n = [100, 300]
            k = [1000]
            iterations = 100
            eval_every = 10
            [[scenarios]]
            n = [1000]
            k = [2000]
            iterations = 50
            eval_every = 5
        "#;
        let g: Grid = toml::from_str(text).unwrap();
        let p = g.plan().unwrap();
        let got: Vec<(usize, usize, u64, u64)> =
            p.cells.iter().map(|c| (c.n, c.config.x_per_iteration().0 as usize, c.config.iterations(), c.config.eval_every())).collect();
        assert_eq!(got, vec![(100, 1000, 100, 10), (300, 1000, 100, 10), (1000, 2000, 50, 5)]);
        assert_eq!(p.data["Hopper-v5"].demo_sizes, vec![100, 300, 1000]);
        // A cell of a scenario is the cell of the equivalent one-scenario grid.
        let mut single = grid();
        single.non_expert = vec![0.5];
        single.k = vec![2000];
        single.iterations = Some(50);
        single.eval_every = Some(5);
        single.seeds = vec![0];
        single.methods.truncate(1);
        // Same data build (N values) ⇒ same id.
        single.n = vec![100, 300, 1000];
        let ids: Vec<String> = single.plan().unwrap().cells.into_iter().filter(|c| c.n == 1000).map(|c| c.id).collect();
        assert_eq!(ids, vec![p.cells[2].id.clone()]);
        // Mixing the two forms, or leaving a scenario's axis empty, is an error.
        let mut mixed = g.clone();
        mixed.iterations = Some(10);
        assert!(mixed.plan().unwrap_err().to_string().contains("not both"));
        let mut empty = g.clone();
        empty.scenarios[1].k.clear();
        assert!(empty.plan().unwrap_err().to_string().contains("scenarios[1].k"));
        let mut overlapping = g;
        overlapping.scenarios[1].n = vec![300];
        overlapping.scenarios[1].k = vec![1000];
        assert!(overlapping.plan().unwrap_err().to_string().contains("both have N = 300 with K = 1000"));
    }

    #[test]
    fn bad_grids_are_errors() {
        let mut g = grid();
        g.seeds.clear();
        assert!(g.plan().unwrap_err().to_string().contains("seeds"));
        let mut g = grid();
        g.seeds = vec![0, 0];
        assert!(g.plan().unwrap_err().to_string().contains("same run"));
        let mut g = grid();
        g.methods[2].omegas = vec![2.0];
        assert!(g.plan().unwrap_err().to_string().contains("method.omega"));
        assert!(toml::from_str::<Grid>("name = 1").is_err());
    }

    #[test]
    fn an_env_with_its_own_model_file_names_plain_folders_and_its_content_is_in_the_cell_ids() {
        let dir = std::env::temp_dir().join(format!("mgail-grid-xml-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".deps/gymnasium-1.4.0/assets");
        let xml = std::fs::read_to_string(assets.join("swimmer.xml")).unwrap();
        let path = dir.join("swimmer.xml");
        std::fs::write(&path, &xml).unwrap();
        let env = format!("Swimmer-v5:xml_file={}", path.display());
        let mut g = grid();
        g.envs = vec![env.clone()];
        let plan = g.plan().unwrap();
        let layout = crate::experiment::layout::GridDir::new(&dir);
        assert_eq!(layout.data(&env).parent(), Some(dir.join("data").as_path()));
        for c in &plan.cells {
            crate::io::check_component("cell id", &c.id).unwrap();
            assert!(!c.id.contains(':') && !c.id.contains('=') && c.id.starts_with("swimmer-v5_xml_file-"), "{}", c.id);
        }
        // Another content of the same file: other cells.
        std::fs::write(&path, xml + "<!-- edited -->\n").unwrap();
        let edited = g.plan().unwrap();
        assert!(plan.cells.iter().zip(&edited.cells).all(|(a, b)| a.id != b.id));
        // Ids without arguments keep their names.
        assert!(grid().plan().unwrap().cells.iter().all(|c| c.id.starts_with("hopper-v5_ne")));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
