//! What TRPO training costs against raw physics (`mgail bench train`):
//! interleaved rounds that time the environment alone, then the expert
//! trainer with one and with two workers, so that drift of the machine's
//! speed biases no ratio.

use std::time::Instant;

use super::expert::{ExpertConfig, ExpertTrainer};
use super::rollout::{Worker, collect};
use crate::env::EnvError;
use crate::env::bench::bench;

/// The settings of a training benchmark.
#[derive(Debug, Clone)]
pub struct TrainBenchConfig {
    /// The expert config timed (its `workers` is set to 1 and 2 in turn,
    /// its `samples_per_iteration` to [`Self::samples_per_iteration`]).
    pub config: ExpertConfig,
    /// Transitions per iteration (K).
    pub samples_per_iteration: usize,
    /// Timed iterations per worker count and round.
    pub iterations: u64,
    /// Interleaved rounds (physics, 1 worker, 2 workers in each).
    pub rounds: usize,
}

/// The best round of one worker count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkerTiming {
    /// Training samples per second (evaluation excluded).
    pub samples_per_sec: f64,
    /// Mean collection time per iteration, ms.
    pub collect_ms: f64,
    /// Mean update time per iteration, ms.
    pub update_ms: f64,
}

/// What [`train_bench`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainBench {
    /// Best rate of the environment alone (random actions, one core).
    pub physics_steps_per_sec: f64,
    /// Best round of 1 and of 2 workers, in that order.
    pub workers: Vec<WorkerTiming>,
    /// Per round: the physics rate, then each worker count's rate.
    pub rounds: Vec<Vec<f64>>,
    /// Best time (ms) of two workers collecting K/2 steps each in parallel.
    pub parallel_collect_ms: f64,
    /// Best time (ms) of the same collections one after the other.
    pub serial_collect_ms: f64,
}

/// Times the expert trainer of `bench.config` with 1 and 2 workers against
/// the physics alone, best of `bench.rounds` interleaved rounds (after one
/// warm-up iteration each), then two workers' collection alone in
/// parallel and in series (how far two cores scale before any learning).
pub fn train_bench(bench_config: &TrainBenchConfig) -> Result<TrainBench, EnvError> {
    let k = bench_config.samples_per_iteration;
    let env = &bench_config.config.env_id;
    let mut trainers = Vec::new();
    for workers in [1, 2] {
        let config = ExpertConfig { samples_per_iteration: k, workers, ..bench_config.config.clone() };
        let mut trainer = ExpertTrainer::new(config)?;
        trainer.iterate()?; // warm-up
        trainers.push(trainer);
    }
    let mut physics: f64 = 0.0;
    let zero = WorkerTiming { samples_per_sec: 0.0, collect_ms: 0.0, update_ms: 0.0 };
    let mut best = vec![zero; trainers.len()];
    let mut rounds = Vec::new();
    for _ in 0..bench_config.rounds {
        let raw = bench(env, 5_000, 0)?.env_steps_per_sec;
        physics = physics.max(raw);
        let mut round = vec![raw];
        for (trainer, b) in trainers.iter_mut().zip(&mut best) {
            let start = Instant::now();
            let (mut collect_s, mut update_s) = (0.0, 0.0);
            for _ in 0..bench_config.iterations {
                let s = trainer.iterate()?;
                collect_s += s.seconds.0;
                update_s += s.seconds.1;
            }
            let rate = (bench_config.iterations as usize * k) as f64 / start.elapsed().as_secs_f64();
            round.push(rate);
            if rate > b.samples_per_sec {
                let n = bench_config.iterations as f64;
                *b = WorkerTiming { samples_per_sec: rate, collect_ms: collect_s / n * 1e3, update_ms: update_s / n * 1e3 };
            }
        }
        rounds.push(round);
    }
    let (parallel_collect_ms, serial_collect_ms) = parallel_collection(&bench_config.config, k, bench_config.rounds)?;
    Ok(TrainBench { physics_steps_per_sec: physics, workers: best, rounds, parallel_collect_ms, serial_collect_ms })
}

/// Best times (ms) of two workers collecting `k / 2` steps each with a
/// fresh policy of the config's shape, in parallel and one after the
/// other, over `5 × rounds` interleaved tries.
fn parallel_collection(config: &ExpertConfig, k: usize, rounds: usize) -> Result<(f64, f64), EnvError> {
    let mut workers = vec![Worker::new(&config.env_id, 0, 0)?, Worker::new(&config.env_id, 0, 1)?];
    let spec = workers[0].spec().clone();
    let policy = super::GaussianPolicy::new(
        spec.obs_dim,
        &config.policy.hidden,
        spec.action_dim(),
        config.policy.init_log_std,
        &mut crate::rng::from_seed(0),
    );
    let (mut parallel, mut serial) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 * rounds {
        let t = Instant::now();
        collect(&mut workers, &policy, k)?;
        parallel = parallel.min(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        collect(&mut workers[..1], &policy, k / 2)?;
        collect(&mut workers[1..], &policy, k - k / 2)?;
        serial = serial.min(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok((parallel, serial))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tiny_bench_reports_every_round_and_worker_count() {
        let mut config = ExpertConfig::paper("Pendulum-v1");
        config.policy.hidden = vec![8];
        config.value.hidden = vec![8];
        let bench = TrainBenchConfig { config, samples_per_iteration: 200, iterations: 1, rounds: 2 };
        let result = train_bench(&bench).unwrap();
        assert_eq!(result.rounds.len(), 2);
        assert!(result.rounds.iter().all(|r| r.len() == 3 && r.iter().all(|&x| x.is_finite() && x > 0.0)));
        assert_eq!(result.workers.len(), 2);
        for (i, w) in result.workers.iter().enumerate() {
            let best = result.rounds.iter().map(|r| r[i + 1]).fold(0.0, f64::max);
            assert_eq!(w.samples_per_sec, best, "worker count {}: the best round is reported", i + 1);
        }
        assert!(result.physics_steps_per_sec > 0.0 && result.parallel_collect_ms > 0.0 && result.serial_collect_ms > 0.0);
    }
}
