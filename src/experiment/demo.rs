//! The demo: the whole pipeline at a small budget. Train a TRPO expert,
//! build the expert and non-expert datasets, run GAIL, U-GAIL and M-GAIL
//! with two seeds each, and write a report with a table and a figure.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::data::build::{self, BuildError, BuildSummary, DataBuildConfig};
use crate::eval::mean_se;
use crate::il::run::{self, RunError, RunSummary};
use crate::il::{GailConfig, Method, MethodConfig};
use crate::io::write_atomic;
use crate::plot::{Series, line_chart};

/// The demo's budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DemoConfig {
    /// Environment id.
    pub env_id: String,
    /// The data build (one expert at a reduced budget).
    pub data: DataBuildConfig,
    /// Expert demonstrations used by the imitation runs (N).
    pub n: usize,
    /// The imitation runs' settings (method and seed set per run).
    pub imitation: GailConfig,
    /// Methods compared.
    pub methods: Vec<Method>,
    /// Seeds per method.
    pub seeds: Vec<u64>,
}

impl DemoConfig {
    /// About five minutes on two cores for Hopper-v5: an expert trained on
    /// 800k samples, N = 1000, D_N at 50 %, 300 imitation iterations of
    /// K = 1000 per run.
    pub fn small(env_id: &str) -> Self {
        let mut data = DataBuildConfig::paper(env_id);
        data.expert_seeds = vec![0];
        data.expert.iterations = 400;
        data.expert.checkpoint_every = 40;
        data.expert.eval_every = 20;
        data.non_expert_fractions = vec![0.5];
        data.non_expert_transitions = 20_000;
        data.expert_episodes = 2;
        data.demo_sizes = vec![1000];
        let mut imitation = GailConfig::paper(env_id, Method::Gail);
        imitation.iterations = 300;
        imitation.eval_every = 15;
        Self {
            env_id: env_id.into(),
            data,
            n: 1000,
            imitation,
            methods: vec![Method::Gail, Method::UGail, Method::MGail],
            seeds: vec![0, 1],
        }
    }

    /// Seconds: Pendulum-v1 with every budget cut to the bone (for tests).
    pub fn tiny() -> Self {
        let mut c = Self::small("Pendulum-v1");
        let d = &mut c.data;
        d.expert.iterations = 20;
        d.expert.samples_per_iteration = 1000;
        d.expert.checkpoint_every = 5;
        d.expert.eval_every = 5;
        d.expert.eval_episodes = 2;
        d.checkpoint_episodes = 3;
        d.selection_episodes = 3;
        d.non_expert_transitions = 1000;
        d.expert_episodes = 2;
        d.demo_sizes = vec![200];
        d.subsample.whole_trajectories_from = 200;
        for g in [&mut d.expert.gae, &mut c.imitation.gae] {
            g.gamma = 0.95;
            g.lambda = 0.95;
        }
        c.n = 200;
        c.imitation.iterations = 6;
        c.imitation.samples_per_iteration = 400;
        c.imitation.eval_every = 3;
        c.imitation.eval_episodes = 2;
        c
    }
}

/// Errors of the demo.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum DemoError {
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("{0}")]
    Other(String),
}

/// What the observer of [`demo`] is told.
pub enum DemoEvent<'a> {
    /// A stage starts, with its number of steps.
    Stage(String, u64),
    /// One step done (an iteration of a run, a step of the build).
    Step,
    /// A data-build event.
    Build(build::BuildEvent<'a>),
}

/// One method's results across seeds.
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// Run directories.
    pub runs: Vec<PathBuf>,
    /// Total return per seed.
    pub total: Vec<f64>,
    /// Final return per seed.
    pub final_: Vec<f64>,
}

/// Runs the demo into `out` and returns the path of its report.
pub fn demo(config: &DemoConfig, out: &Path, observer: &mut dyn FnMut(DemoEvent<'_>)) -> Result<PathBuf, DemoError> {
    let data_dir = out.join("data");
    let summary: BuildSummary = build::build(&config.data, &data_dir, &mut |e| observer(DemoEvent::Build(e)))?;
    let expert =
        data_dir.join(summary.demos.get(&config.n).ok_or_else(|| DemoError::Other(format!("no N = {} demonstrations built", config.n)))?);
    let non_expert = data_dir.join(&summary.non_experts[0].file);

    let mut results = Vec::new();
    let mut curves: Vec<Series> = Vec::new();
    for &method in &config.methods {
        let mut r = MethodResult { method, runs: Vec::new(), total: Vec::new(), final_: Vec::new() };
        // Sum and count per evaluated iteration, so that seeds with
        // different schedules would still average like with like.
        let mut by_iteration: std::collections::BTreeMap<u64, Vec<f64>> = std::collections::BTreeMap::new();
        for &seed in &config.seeds {
            let name = format!("{}-s{seed}", Method::name(method));
            let mut c = config.imitation.clone();
            c.seed = seed;
            c.method = MethodConfig::paper(method);
            let dir = out.join("runs").join(&name);
            observer(DemoEvent::Stage(name, c.iterations));
            let s: RunSummary =
                run::run(&c, &run::RunFiles::new(&expert, std::slice::from_ref(&non_expert)), &dir, &mut |_| observer(DemoEvent::Step))?;
            for &(it, ret) in &s.curve {
                by_iteration.entry(it).or_default().push(ret);
            }
            r.total.push(s.total_return);
            r.final_.push(s.final_return.value);
            r.runs.push(dir);
        }
        let k = config.imitation.samples_per_iteration as f64;
        let values: Vec<(f64, Vec<f64>)> = by_iteration.into_iter().map(|(it, v)| (it as f64 * k, v)).collect();
        curves.push(Series::mean_se(method_label(method), &values));
        results.push(r);
    }
    let figure = out.join("learning-curves.svg");
    let title = format!("{}: mean evaluation return ± SE over {} seeds", config.env_id, config.seeds.len());
    let y_label = format!("return (mean action, {} episodes)", config.imitation.eval_episodes);
    let levels = super::report::figures::reference_levels(
        summary.expert_deterministic_return,
        Some(summary.non_experts[0].checkpoint.mean),
        summary.non_experts[0].deterministic_return,
    );
    line_chart(&figure, &title, "agent samples", &y_label, &curves, &[], &levels).map_err(|e| DemoError::Other(e.to_string()))?;
    let report = out.join("report.md");
    write_atomic(&report, report_text(config, &summary, &results).as_bytes())
        .map_err(|e| DemoError::Other(format!("{}: {e}", report.display())))?;
    Ok(report)
}

/// The method with the demo's weights (the paper's chosen ones).
fn method_label(m: Method) -> &'static str {
    match m {
        Method::Gail => "GAIL",
        Method::UGail => "U-GAIL (λ = 0.01)",
        Method::VGail => "V-GAIL (λ = 0.01)",
        Method::MGail => "M-GAIL (λ = 0.5)",
        Method::MmGail => "MM-GAIL (λ = 0.5, ω = 0.01)",
        Method::PuGail => "PU-GAIL (λ = 0.5, η = 0.25)",
    }
}

fn report_text(config: &DemoConfig, data: &BuildSummary, results: &[MethodResult]) -> String {
    let ne = &data.non_experts[0];
    let mut t = format!("# mgail demo: {}\n\n", config.env_id);
    t.push_str(&format!(
        "Expert (seed {}, {} TRPO iterations of {} samples): {:.1} with the mean action, {:.1} with exploration noise.\n\
         Non-expert: iteration {}, {:.1} with exploration noise{} ({:.0} % of the expert above the random policy's {:.1}).\n\
         Imitation: N = {} expert transitions, {} non-expert transitions, K = {}, {} iterations, seeds {:?}.\n\n",
        data.expert_seed,
        config.data.expert.iterations,
        config.data.expert.samples_per_iteration,
        data.expert_deterministic_return,
        data.expert.mean,
        ne.checkpoint.iteration,
        ne.checkpoint.mean,
        ne.deterministic_return.map_or(String::new(), |r| format!(", {r:.1} with the mean action")),
        ne.fraction_above_random * 100.0,
        data.random.mean,
        config.n,
        config.data.non_expert_transitions,
        config.imitation.samples_per_iteration,
        config.imitation.iterations,
        config.seeds,
    ));
    t.push_str("| method | total return (mean ± SE) | final return (mean ± SE) | runs |\n|---|---|---|---|\n");
    for r in results {
        let (tm, tse) = mean_se(&r.total);
        let (fm, fse) = mean_se(&r.final_);
        let runs: Vec<String> = r.runs.iter().map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned()).collect();
        t.push_str(&format!("| {} | {tm:.1} ± {tse:.1} | {fm:.1} ± {fse:.1} | {} |\n", method_label(r.method), runs.join(", ")));
    }
    let window = config.imitation.iterations.div_ceil(20);
    let points = window.checked_div(config.imitation.eval_every).unwrap_or(0).max(1);
    t.push_str(&format!(
        "\nTotal return: area under the learning curve per iteration; final return: mean of the evaluations in the last 5 % of the iterations (Appendix E), here the last {window} iterations, i.e. {points} evaluation(s) of {} episodes per run.\n\n![learning curves](learning-curves.svg)\n",
        config.imitation.eval_episodes
    ));
    t
}
