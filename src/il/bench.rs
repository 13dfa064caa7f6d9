//! What the imitation loop costs on top of TRPO (`mgail bench gail`):
//! M-GAIL with one non-expert set against the expert trainer on the
//! environment's reward, same K and workers, in interleaved rounds.

use std::time::Instant;

use super::{GailConfig, GailTrainer, Method, trainer::GailError};
use crate::data::collect::{Budget, collect};
use crate::data::{DataError, Dataset, DatasetMeta};
use crate::env::EnvError;
use crate::rl::GaussianPolicy;
use crate::rl::expert::{ExpertConfig, ExpertTrainer};

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The environment failed.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// The synthetic demonstrations were refused.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The imitation trainer could not be made.
    #[error(transparent)]
    Gail(#[from] GailError),
}

/// What [`gail_bench`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct GailBench {
    /// Best rate of TRPO on the environment reward, samples/s.
    pub trpo_samples_per_sec: f64,
    /// Best rate of M-GAIL, samples/s.
    pub gail_samples_per_sec: f64,
    /// Per round: how much slower M-GAIL was than TRPO, in %.
    pub overhead_per_round: Vec<f64>,
}

impl GailBench {
    /// The imitation overhead, best rate against best rate, in %.
    pub fn overhead(&self) -> f64 {
        (self.trpo_samples_per_sec / self.gail_samples_per_sec - 1.0) * 100.0
    }
}

/// Times `iterations` of the paper's expert trainer and of M-GAIL (paper
/// config, one non-expert set of 10 000 transitions, 1000 expert ones) on
/// `env_id` with K = `k`, alternately, `rounds` times, after one warm-up
/// iteration each. The demonstrations come from an untrained policy: only
/// their shapes matter for timing.
pub fn gail_bench(env_id: &str, k: usize, iterations: u64, rounds: usize) -> Result<GailBench, BenchError> {
    let expert_config = ExpertConfig { env_id: env_id.to_owned(), samples_per_iteration: k, ..ExpertConfig::paper(env_id) };
    let mut expert = ExpertTrainer::new(expert_config)?;
    let spec = crate::env::make(env_id)?.spec().clone();
    let policy = GaussianPolicy::new(spec.obs_dim, &[100, 100], spec.action_dim(), 0.0, &mut crate::rng::from_seed(0));
    let meta = |role: &str| DatasetMeta::new(env_id, role, 0, serde_json::json!({ "kind": "bench" }));
    let e = Dataset::new(meta("expert"), collect(&policy, env_id, Budget::Transitions(1000), true, 1)?)?;
    let n = Dataset::new(meta("non-expert"), collect(&policy, env_id, Budget::Transitions(10_000), true, 2)?)?;
    let mut gail_config = GailConfig::paper(env_id, Method::MGail);
    gail_config.samples_per_iteration = k;
    let mut gail = GailTrainer::new(gail_config, &e, std::slice::from_ref(&n))?;
    expert.iterate()?;
    gail.iterate()?;
    let rate = |start: Instant| (iterations as usize * k) as f64 / start.elapsed().as_secs_f64();
    let mut result = GailBench { trpo_samples_per_sec: 0.0, gail_samples_per_sec: 0.0, overhead_per_round: Vec::new() };
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..iterations {
            expert.iterate()?;
        }
        let rl = rate(t);
        let t = Instant::now();
        for _ in 0..iterations {
            gail.iterate()?;
        }
        let il = rate(t);
        result.trpo_samples_per_sec = result.trpo_samples_per_sec.max(rl);
        result.gail_samples_per_sec = result.gail_samples_per_sec.max(il);
        result.overhead_per_round.push((rl / il - 1.0) * 100.0);
    }
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tiny_bench_reports_every_round() {
        let bench = gail_bench("Pendulum-v1", 200, 1, 2).unwrap();
        assert_eq!(bench.overhead_per_round.len(), 2);
        assert!(bench.trpo_samples_per_sec > 0.0 && bench.gail_samples_per_sec > 0.0);
        assert!(bench.overhead().is_finite() && bench.overhead_per_round.iter().all(|o| o.is_finite()));
    }
}
