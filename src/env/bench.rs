//! Environment throughput: our step against the bare physics it wraps, and
//! random-policy rollouts.
//!
//! [`bench()`] times `steps` environment steps under uniformly random actions
//! (resetting at episode ends), then replays exactly the same physics —
//! same actions, same reset states — as bare `mj_step` calls on a second
//! copy of the model. The ratio shows what our layer (observation, reward,
//! health check, `mj_rnePostConstraint`) costs on top of
//! `frame_skip × mj_step`.

use std::time::Instant;

use rand::RngExt;
use serde::Serialize;

use super::{Env, EnvError, make};
use crate::rng::{self as seeding, SeededRng};

/// Throughput of one environment.
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    /// Gymnasium id.
    pub env_id: String,
    /// Environment steps timed.
    pub steps: usize,
    /// Physics steps per environment step (1 for Pendulum).
    pub frame_skip: usize,
    /// Environment steps per second.
    pub env_steps_per_sec: f64,
    /// Bare `mj_step` calls per second on the same trajectory (`None` for
    /// environments without a physics engine).
    pub mj_steps_per_sec: Option<f64>,
    /// Environment steps per second of this thread's CPU time: on a shared
    /// machine, the rate without the time other processes held the core.
    pub env_cpu_steps_per_sec: f64,
    /// Bare `mj_step` calls per second of CPU time.
    pub mj_cpu_steps_per_sec: Option<f64>,
}

impl BenchResult {
    /// `env rate × frame_skip ÷ mj_step rate`: 1.0 means no overhead.
    pub fn efficiency(&self) -> Option<f64> {
        self.mj_steps_per_sec.map(|raw| self.env_steps_per_sec * self.frame_skip as f64 / raw)
    }
}

/// This thread's CPU time in seconds (`CLOCK_THREAD_CPUTIME_ID`).
fn thread_cpu_secs() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the struct we pass, which is plain
    // data; the clock id is a constant Linux defines.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    if rc != 0 {
        return f64::NAN;
    }
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Wall and CPU seconds since it was started.
struct Stopwatch {
    wall: Instant,
    cpu: f64,
}

impl Stopwatch {
    fn start() -> Self {
        Self { wall: Instant::now(), cpu: thread_cpu_secs() }
    }

    /// `[wall, cpu]` seconds elapsed.
    fn elapsed(&self) -> [f64; 2] {
        [self.wall.elapsed().as_secs_f64(), thread_cpu_secs() - self.cpu]
    }
}

/// Uniform random actions within the spec's bounds, `steps × action_dim`.
fn random_actions(env: &dyn Env, steps: usize, rng: &mut SeededRng) -> Vec<Vec<f64>> {
    let spec = env.spec();
    (0..steps)
        .map(|_| spec.action_low.iter().zip(&spec.action_high).map(|(&lo, &hi)| lo + (hi - lo) * rng.random::<f64>()).collect())
        .collect()
}

/// Benchmarks the environment `env_id` over `steps` steps: against bare
/// `mj_step` calls for MuJoCo tasks, alone for the others.
///
/// # Errors
/// The errors of [`make`].
pub fn bench(env_id: &str, steps: usize, seed: u64) -> Result<BenchResult, EnvError> {
    let mut env = make(env_id)?;
    if env.sim().is_some() {
        return bench_mujoco(env, steps, seed);
    }
    let mut rng = seeding::derive(seed, 0);
    let actions = random_actions(env.as_ref(), steps, &mut rng);
    env.reset(&mut rng);
    let start = Stopwatch::start();
    for action in &actions {
        let step = env.step(action)?;
        if step.terminated || step.truncated {
            env.reset(&mut rng);
        }
    }
    let [secs, cpu] = start.elapsed();
    Ok(BenchResult {
        env_id: env.spec().id.clone(),
        steps,
        frame_skip: 1,
        env_steps_per_sec: steps as f64 / secs,
        mj_steps_per_sec: None,
        env_cpu_steps_per_sec: steps as f64 / cpu,
        mj_cpu_steps_per_sec: None,
    })
}

fn bench_mujoco(mut env: Box<dyn Env>, steps: usize, seed: u64) -> Result<BenchResult, EnvError> {
    let mut sim = env.sim().map(|s| s.twin()).ok_or_else(|| EnvError::Mujoco("no simulator".into()))?;
    let frame_skip = sim.frame_skip();
    let actions = random_actions(env.as_ref(), steps, &mut seeding::derive(seed, 0));
    let mut rng = seeding::derive(seed, 1);
    env.reset(&mut rng);
    // The two kinds of pass alternate in short chunks, each bare chunk
    // starting from the state the environment chunk started from and
    // resetting where it reset: same physics, and frequency drift or a busy
    // neighbour core biases neither side.
    let (mut env_secs, mut mj_secs) = ([0.0; 2], [0.0; 2]);
    for chunk in actions.chunks(CHUNK) {
        let start_state = env.save_state();
        let mut resets = Vec::new();
        let start = Stopwatch::start();
        for (i, action) in chunk.iter().enumerate() {
            let step = env.step(action)?;
            if step.terminated || step.truncated {
                env.reset(&mut rng);
                resets.push((i + 1, env.qpos_qvel()));
            }
        }
        add(&mut env_secs, start.elapsed());

        // Bare steps read no derived quantity: the integration state is all.
        sim.set_physics(&start_state.physics).map_err(|e| EnvError::Mujoco(e.to_string()))?;
        let mut next_reset = resets.iter().peekable();
        let start = Stopwatch::start();
        for (i, action) in chunk.iter().enumerate() {
            if let Some((_, (qpos, qvel))) = next_reset.next_if(|(at, _)| *at == i) {
                sim.reset_data();
                sim.set_qpos_qvel(qpos, qvel);
            }
            sim.set_ctrl(action);
            for _ in 0..frame_skip {
                sim.raw_step();
            }
        }
        add(&mut mj_secs, start.elapsed());
    }
    let mj_steps = (steps * frame_skip) as f64;
    Ok(BenchResult {
        env_id: env.spec().id.clone(),
        steps,
        frame_skip,
        env_steps_per_sec: steps as f64 / env_secs[0],
        mj_steps_per_sec: Some(mj_steps / mj_secs[0]),
        env_cpu_steps_per_sec: steps as f64 / env_secs[1],
        mj_cpu_steps_per_sec: Some(mj_steps / mj_secs[1]),
    })
}

fn add(total: &mut [f64; 2], secs: [f64; 2]) {
    total[0] += secs[0];
    total[1] += secs[1];
}

/// Environment steps per alternating chunk.
const CHUNK: usize = 250;

/// Statistics of random-policy episodes.
#[derive(Debug, Clone, Serialize)]
pub struct RolloutStats {
    /// Gymnasium id.
    pub env_id: String,
    /// Episodes that ended (terminated or truncated) within the budget.
    pub episodes: usize,
    /// Mean undiscounted return of those episodes.
    pub mean_return: f64,
    /// Standard deviation of their returns.
    pub std_return: f64,
    /// Mean episode length in steps.
    pub mean_length: f64,
    /// Fraction of ended episodes that terminated (rather than truncated).
    pub terminated_fraction: f64,
    /// Environment steps per second of the rollout.
    pub steps_per_sec: f64,
}

/// Runs a uniformly random policy for `steps` steps.
///
/// # Errors
/// The errors of [`make`].
pub fn random_rollout(env_id: &str, steps: usize, seed: u64) -> Result<RolloutStats, EnvError> {
    let mut env = make(env_id)?;
    let mut rng = seeding::derive(seed, 1);
    let actions = random_actions(env.as_ref(), steps, &mut rng);
    env.reset(&mut rng);
    let (mut returns, mut lengths, mut terminated) = (Vec::new(), Vec::new(), 0usize);
    let (mut ret, mut len) = (0.0, 0usize);
    let start = Instant::now();
    for action in &actions {
        let step = env.step(action)?;
        ret += step.reward;
        len += 1;
        if step.terminated || step.truncated {
            returns.push(ret);
            lengths.push(len as f64);
            terminated += usize::from(step.terminated);
            (ret, len) = (0.0, 0);
            env.reset(&mut rng);
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let n = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
    Ok(RolloutStats {
        env_id: env.spec().id.clone(),
        episodes: returns.len(),
        mean_return: mean,
        std_return: var.sqrt(),
        mean_length: lengths.iter().sum::<f64>() / n,
        terminated_fraction: terminated as f64 / n,
        steps_per_sec: steps as f64 / secs,
    })
}
