//! What the integration tests share: the CLI under test, temporary folders
//! that are removed even when a test fails, the Pendulum TRPO preset, and
//! the columns of a log that are a function of the config and seeds.
#![allow(dead_code)] // each test binary uses part of it

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `mgail` binary of this build.
pub fn mgail() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mgail"))
}

/// A fresh folder under the system's temporary folder, unique to this
/// process and `tag`, removed when dropped (also when the test panics).
pub struct TempDir(PathBuf);

impl TempDir {
    /// Creates it (empty).
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("mgail-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    /// Its path.
    pub fn path(&self) -> &Path {
        &self.0
    }

    /// `path()/rel`.
    pub fn join(&self, rel: impl AsRef<Path>) -> PathBuf {
        self.0.join(rel)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The rows of a CSV log without its timing columns (`samples_per_sec`,
/// `wall_sec`, found by name): every value left is a function of the config
/// and seeds, so two runs that must agree give equal rows.
pub fn without_timings(path: &Path) -> Vec<String> {
    without_columns(path, &["samples_per_sec", "wall_sec"])
}

/// The lines of a CSV file (header included) without the columns `drop`.
pub fn without_columns(path: &Path, drop: &[&str]) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !drop.contains(&header[i])).collect();
    let pick = |l: &str| {
        let f: Vec<&str> = l.split(',').collect();
        keep.iter().map(|&i| f.get(i).copied().unwrap_or("?")).collect::<Vec<_>>().join(",")
    };
    std::iter::once(pick(&header.join(","))).chain(lines.map(pick)).collect()
}

/// The values of column `name` of a CSV log (empty fields as `None`).
pub fn column(path: &Path, name: &str) -> Vec<Option<f64>> {
    let mut reader = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let col = reader.headers().unwrap().iter().position(|h| h == name).unwrap_or_else(|| panic!("{}: no column {name}", path.display()));
    reader.records().map(|r| r.unwrap().get(col).filter(|v| !v.is_empty()).map(|v| v.parse().unwrap())).collect()
}

/// The GAIL family's Pendulum-v1 config of the imitation tests: the paper's,
/// with `method`, the expert's shorter horizon and faster value fit, and
/// 20 evaluation episodes.
pub fn pendulum_gail(method: mgail::il::MethodConfig, iterations: u64) -> mgail::il::GailConfig {
    let mut c = mgail::il::GailConfig::paper("Pendulum-v1", method.method);
    c.method = method;
    c.iterations = iterations;
    c.gae.gamma = 0.95;
    c.gae.lambda = 0.95;
    c.value.epochs = 10;
    c.value.adam.lr = 1e-3;
    c.eval_episodes = 20;
    c
}

/// The paper's TRPO expert on Pendulum-v1, with the shorter horizon
/// (γ = λ = 0.95) and faster value fit it needs to learn in a few
/// iterations; `iterations` of `k` transitions, no periodic evaluation.
pub fn pendulum_expert(iterations: u64, k: usize) -> mgail::rl::expert::ExpertConfig {
    let mut c = mgail::rl::expert::ExpertConfig::paper("Pendulum-v1");
    c.iterations = iterations;
    c.samples_per_iteration = k;
    c.gae.gamma = 0.95;
    c.gae.lambda = 0.95;
    c.value.epochs = 10;
    c.value.adam.lr = 1e-3;
    c.eval_every = 0;
    c
}

/// What [`gail_data`] makes.
pub struct GailData {
    pub expert: mgail::data::Dataset,
    pub non_expert: mgail::data::Dataset,
    pub expert_return: f64,
    pub random_return: f64,
}

fn meta(role: &str) -> mgail::data::DatasetMeta {
    mgail::data::DatasetMeta::new("Pendulum-v1", role, 0, serde_json::json!({}))
}

/// The GAIL family's Pendulum data (`tests/il_gail.rs`, `tests/il_pu_gail.rs`):
/// a Pendulum expert (TRPO, 40 × 2000 samples), 1000 expert transitions
/// (5 episodes) and 4000 non-expert ones from its 7th iteration, with
/// the expert's and the random policy's evaluation returns. Made once per
/// test binary.
pub fn gail_data() -> &'static GailData {
    use mgail::data::Dataset;
    use mgail::data::collect::{Budget, collect};
    use mgail::rl::expert::{ExpertConfig, ExpertTrainer};
    use mgail::rl::{GaussianPolicy, evaluate};
    static DATA: std::sync::OnceLock<GailData> = std::sync::OnceLock::new();
    DATA.get_or_init(|| {
        let mut c = ExpertConfig::paper("Pendulum-v1");
        c.samples_per_iteration = 2000;
        c.gae.gamma = 0.95;
        c.gae.lambda = 0.95;
        c.value.epochs = 10;
        c.value.adam.lr = 1e-3;
        let mut t = ExpertTrainer::new(c).unwrap();
        let random: GaussianPolicy = t.policy().clone();
        let mut halfway = None;
        for i in 0..40 {
            t.iterate().unwrap();
            if i == 6 {
                halfway = Some(t.policy().clone());
            }
        }
        let expert_policy = t.policy().clone();
        let eval = |p: &GaussianPolicy| evaluate(p, "Pendulum-v1", 20, false, 77, 2).unwrap().mean();
        let expert = Dataset::new(meta("expert"), collect(&expert_policy, "Pendulum-v1", Budget::Episodes(5), true, 1).unwrap()).unwrap();
        let non_expert = Dataset::new(
            meta("non-expert"),
            collect(halfway.as_ref().unwrap(), "Pendulum-v1", Budget::Transitions(4000), true, 2).unwrap(),
        )
        .unwrap();
        GailData { expert, non_expert, expert_return: eval(&expert_policy), random_return: eval(&random) }
    })
}
