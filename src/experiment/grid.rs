//! Grid files and their expansion into cells.
//!
//! A grid names the axes of an experiment (environments, non-expert sets,
//! N, K, methods with their λ and ω, seeds) and the shared settings; its
//! plan is the list of cells (one imitation run each) with ids derived
//! from each cell's resolved config, so that the same cell has the same id
//! in any grid and a re-planned grid finds its finished cells again. The
//! data each environment needs is built once and shared by its cells.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::data::build::DataBuildConfig;
use crate::il::{GailConfig, Method, MethodConfig};

/// One method of a grid with the weights to try.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodAxis {
    /// The method.
    pub method: Method,
    /// λ values (ignored by GAIL; default: the paper's for the method).
    #[serde(default)]
    pub lambdas: Vec<f64>,
    /// ω values (MM-GAIL only; default 0.01).
    #[serde(default)]
    pub omegas: Vec<f64>,
}

/// A grid file (TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// A name for reports.
    pub name: String,
    /// Environments.
    pub envs: Vec<String>,
    /// Non-expert sets, as target fractions of the expert's return (each a
    /// set the data build makes, e.g. 0.5 and 0.7).
    pub non_expert: Vec<f64>,
    /// Numbers of expert transitions N.
    pub n: Vec<usize>,
    /// Agent transitions per iteration K.
    pub k: Vec<usize>,
    /// Methods with their weights.
    pub methods: Vec<MethodAxis>,
    /// Seeds of the imitation runs.
    pub seeds: Vec<u64>,
    /// Iterations of every run.
    pub iterations: u64,
    /// Evaluation interval of every run.
    pub eval_every: u64,
    /// Settings shared by all runs (its env, seed, method, K, iterations and
    /// eval_every are set per cell).
    #[serde(default)]
    pub imitation: Option<GailConfig>,
    /// Data build per environment (default: the paper's for the env); its
    /// `demo_sizes` and `non_expert_fractions` are set from the axes.
    #[serde(default)]
    pub data: BTreeMap<String, DataBuildConfig>,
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
    pub config: GailConfig,
}

/// The expansion of a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The grid it came from.
    pub grid: Grid,
    /// Data builds, one per environment.
    pub data: BTreeMap<String, DataBuildConfig>,
    /// Cells in a stable order.
    pub cells: Vec<Cell>,
}

fn method_slug(m: Method) -> &'static str {
    match m {
        Method::Gail => "gail",
        Method::UGail => "ugail",
        Method::VGail => "vgail",
        Method::MGail => "mgail",
        Method::MmGail => "mmgail",
    }
}

impl Grid {
    /// Checks the axes.
    pub fn validate(&self) -> Result<(), String> {
        let empty = [
            ("envs", self.envs.is_empty()),
            ("n", self.n.is_empty()),
            ("k", self.k.is_empty()),
            ("methods", self.methods.is_empty()),
            ("seeds", self.seeds.is_empty()),
        ];
        if let Some((axis, _)) = empty.iter().find(|(_, e)| *e) {
            return Err(format!("axis `{axis}` is empty"));
        }
        if self.non_expert.is_empty() && self.methods.iter().any(|m| m.method != Method::Gail) {
            return Err("axis `non_expert` is empty, but methods other than GAIL need a non-expert set".into());
        }
        if let Some(env) = self.data.keys().find(|e| !self.envs.contains(e)) {
            return Err(format!("data.{env}: not one of the grid's envs"));
        }
        Ok(())
    }

    /// Expands the grid into its cells (env × non-expert set × N × K ×
    /// method × λ × ω × seed).
    pub fn plan(&self) -> Result<Plan, String> {
        self.validate()?;
        let mut data = BTreeMap::new();
        for env in &self.envs {
            let mut d = self.data.get(env).cloned().unwrap_or_else(|| DataBuildConfig::paper(env));
            d.env_id.clone_from(env);
            d.expert.env_id.clone_from(env);
            d.demo_sizes = self.n.clone();
            d.non_expert_fractions = if self.non_expert.is_empty() { vec![0.5] } else { self.non_expert.clone() };
            data.insert(env.clone(), d);
        }
        let sets: Vec<f64> = if self.non_expert.is_empty() { vec![0.5] } else { self.non_expert.clone() };
        let mut cells = Vec::new();
        for env in &self.envs {
            for &ne in &sets {
                for &n in &self.n {
                    for &k in &self.k {
                        for axis in &self.methods {
                            let paper = MethodConfig::paper(axis.method);
                            let lambdas = if axis.method == Method::Gail || axis.lambdas.is_empty() {
                                vec![paper.lambda]
                            } else {
                                axis.lambdas.clone()
                            };
                            let omegas = if axis.method != Method::MmGail || axis.omegas.is_empty() {
                                vec![paper.omega]
                            } else {
                                axis.omegas.clone()
                            };
                            for &lambda in &lambdas {
                                for &omega in &omegas {
                                    for &seed in &self.seeds {
                                        let mut c = self.imitation.clone().unwrap_or_else(|| GailConfig::paper(env, axis.method));
                                        c.env_id.clone_from(env);
                                        c.seed = seed;
                                        c.samples_per_iteration = k;
                                        c.iterations = self.iterations;
                                        c.eval_every = self.eval_every;
                                        c.method = MethodConfig { method: axis.method, lambda, lambdas: None, omega };
                                        c.method.validate(1).map_err(|e| format!("{env} {:?}: {e}", axis.method))?;
                                        let id = cell_id(env, ne, n, &c, &data[env]);
                                        cells.push(Cell { id, env_id: env.clone(), non_expert: ne, n, config: c });
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        let mut seen = std::collections::BTreeSet::new();
        if let Some(dup) = cells.iter().find(|c| !seen.insert(c.id.clone())) {
            return Err(format!("two cells resolve to the same run ({}); an axis repeats a value", dup.id));
        }
        Ok(Plan { grid: self.clone(), data, cells })
    }
}

/// `hopper-v5_ne50_n1000_k1000_mgail_l0.5_s0_<hash>`; the hash covers the
/// cell's resolved run config, its data build and data choice, so any
/// change to what the cell computes changes its id.
fn cell_id(env: &str, ne: f64, n: usize, c: &GailConfig, data: &DataBuildConfig) -> String {
    let identity = serde_json::json!({ "config": c, "data": data, "non_expert": ne, "n": n });
    let digest = Sha256::digest(serde_json::to_vec(&identity).expect("serialises"));
    let hash: String = digest.iter().take(4).map(|b| format!("{b:02x}")).collect();
    let mut id =
        format!("{}_ne{}_n{n}_k{}_{}", env.to_lowercase(), (ne * 100.0).round(), c.samples_per_iteration, method_slug(c.method.method));
    if c.method.method != Method::Gail {
        id.push_str(&format!("_l{}", c.method.lambda));
    }
    if c.method.method == Method::MmGail {
        id.push_str(&format!("_w{}", c.method.omega));
    }
    id.push_str(&format!("_s{}_{hash}", c.seed));
    id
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
    fn expands_the_product_with_stable_unique_ids() {
        let p = grid().plan().unwrap();
        // 2 sets × 2 N × 1 K × (GAIL 1 + M-GAIL 2 + MM-GAIL 2) × 2 seeds.
        assert_eq!(p.cells.len(), 2 * 2 * 5 * 2);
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
        longer.iterations = 200;
        assert!(longer.plan().unwrap().cells.iter().all(|c| !ids.contains(&c.id)));
    }

    #[test]
    fn shipped_presets_plan() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("grids");
        let mut count = BTreeMap::new();
        for name in ["paper-small", "paper-large", "laptop"] {
            let text = std::fs::read_to_string(dir.join(format!("{name}.toml"))).unwrap();
            let g: Grid = toml::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
            count.insert(name, g.plan().unwrap_or_else(|e| panic!("{name}: {e}")).cells.len());
        }
        // 4 tasks × 2 sets × N values × 11 method settings × 5 seeds.
        assert_eq!(count["paper-small"], 4 * 2 * 3 * 11 * 5);
        assert_eq!(count["paper-large"], 4 * 2 * 2 * 11 * 5);
        assert_eq!(count["laptop"], 6);
    }

    #[test]
    fn bad_grids_are_errors() {
        let mut g = grid();
        g.seeds.clear();
        assert!(g.plan().unwrap_err().contains("seeds"));
        let mut g = grid();
        g.seeds = vec![0, 0];
        assert!(g.plan().unwrap_err().contains("same run"));
        let mut g = grid();
        g.methods[2].omegas = vec![2.0];
        assert!(g.plan().unwrap_err().contains("ω"));
        assert!(toml::from_str::<Grid>("name = 1").is_err());
    }
}
