//! Rollouts: workers that each own an environment and a generator, step in
//! parallel, and hand back one [`Batch`].
//!
//! Episodes continue across batches: a worker's environment is reset only
//! when an episode ends, never at a batch boundary. Where a batch cuts an
//! episode, the state reached is kept so that its value bootstraps the
//! advantage. The batch is the concatenation of the workers' segments in
//! worker order, and each worker draws only from its own generator, so the
//! numbers depend on the worker count (part of the run's config) but not on
//! thread scheduling.

use serde::{Deserialize, Serialize};

use super::gaussian::GaussianPolicy;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::parallel::{par_map, split};
use crate::env::{self, Env, EnvError, EnvState};
use crate::nn::Tape;
use crate::rng::{self, SeededRng};

/// One rollout worker.
pub struct Worker {
    env: Box<dyn Env>,
    rng: SeededRng,
    obs: Vec<f64>,
    episode_return: f64,
    episode_length: usize,
    clip_actions: bool,
}

/// `action` clipped into the box `[low, high]` component by component, as
/// Gymnasium's `ClipAction` wrapper does (`np.clip`).
pub fn clip_into(action: &mut [f64], low: &[f64], high: &[f64]) {
    for ((a, &lo), &hi) in action.iter_mut().zip(low).zip(high) {
        *a = a.clamp(lo, hi);
    }
}

/// What a checkpoint keeps of a worker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkerState {
    /// The environment's full state.
    pub env: EnvState,
    /// The worker's generator.
    pub rng: SeededRng,
    /// The current observation.
    pub obs: Vec<f64>,
    /// Return of the episode in progress so far.
    pub episode_return: f64,
    /// Length of the episode in progress so far.
    pub episode_length: usize,
}

impl Worker {
    /// Worker `index` of a run with `seed`: its own environment, reset with
    /// its own generator.
    pub fn new(env_id: &str, seed: u64, index: usize) -> Result<Self, EnvError> {
        Ok(Self::with_env(env::make(env_id)?, seed, index))
    }

    /// Worker `index` of a run with `seed` on `env` (see [`Worker::new`]).
    pub fn with_env(mut env: Box<dyn Env>, seed: u64, index: usize) -> Self {
        let mut rng = rng::derive(seed, 1000 + index as u64);
        let obs = env.reset(&mut rng);
        Self { env, rng, obs, episode_return: 0.0, episode_length: 0, clip_actions: false }
    }

    /// The worker with the environment stepped on actions clipped to the
    /// action box when `clip` (as SB3 does); the batch keeps the raw
    /// samples, so the policy's log-likelihoods are those of what it drew.
    pub fn clipping(mut self, clip: bool) -> Self {
        self.clip_actions = clip;
        self
    }

    /// The worker's state, for checkpoints.
    pub fn save(&self) -> WorkerState {
        WorkerState {
            env: self.env.save_state(),
            rng: self.rng.clone(),
            obs: self.obs.clone(),
            episode_return: self.episode_return,
            episode_length: self.episode_length,
        }
    }

    /// Restores a state saved by [`Worker::save`]. On an environment that
    /// cannot restore its state ([`Env::saves_state`]) the worker keeps the
    /// saved generator and starts a fresh episode from it: the run goes on,
    /// no longer to the numbers of an uninterrupted one.
    pub fn restore(&mut self, state: &WorkerState) -> Result<(), EnvError> {
        if !self.env.saves_state() {
            self.rng = state.rng.clone();
            self.obs = self.env.reset(&mut self.rng);
            (self.episode_return, self.episode_length) = (0.0, 0);
            return Ok(());
        }
        self.env.restore_state(&state.env)?;
        self.rng = state.rng.clone();
        self.obs = state.obs.clone();
        self.episode_return = state.episode_return;
        self.episode_length = state.episode_length;
        Ok(())
    }

    /// The environment's spec.
    pub fn spec(&self) -> &env::EnvSpec {
        self.env.spec()
    }

    fn collect(&mut self, policy: &GaussianPolicy, steps: usize) -> Result<Batch, EnvError> {
        let (obs_dim, act_dim) = (policy.obs_dim(), policy.act_dim());
        let mut batch = Batch::with_capacity(obs_dim, act_dim, steps);
        let mut tape = Tape::default();
        let mut obs32 = vec![0.0f32; obs_dim];
        let mut action64 = vec![0.0f64; act_dim];
        for t in 0..steps {
            for (o, &x) in obs32.iter_mut().zip(&self.obs) {
                *o = x as f32;
            }
            let action = policy.act(&obs32, 1, true, &mut self.rng, &mut tape);
            for (a, &x) in action64.iter_mut().zip(&action) {
                *a = f64::from(x);
            }
            if self.clip_actions {
                let spec = self.env.spec();
                clip_into(&mut action64, &spec.action_low, &spec.action_high);
            }
            let step = self.env.step(&action64)?;
            // No NaN, infinity or MuJoCo reset reaches a batch (and from it
            // the policy, the logs and the checkpoints).
            env::check_step(&self.env.spec().id, self.episode_length + 1, &step)?;
            batch.obs.extend_from_slice(&obs32);
            batch.actions.extend_from_slice(&action);
            batch.rewards.push(step.reward);
            batch.terminated.push(step.terminated);
            self.episode_return += step.reward;
            self.episode_length += 1;
            let episode_over = step.terminated || step.truncated;
            let cut = t + 1 == steps && !episode_over;
            batch.end.push(episode_over || cut);
            if (step.truncated || cut) && !step.terminated {
                batch.bootstrap_index.push(batch.rewards.len() - 1);
                batch.bootstrap_obs.extend(step.obs.iter().map(|&x| x as f32));
            }
            if episode_over {
                batch.episode_returns.push(self.episode_return);
                batch.episode_lengths.push(self.episode_length);
                self.episode_return = 0.0;
                self.episode_length = 0;
                self.obs = self.env.reset(&mut self.rng);
            } else {
                self.obs = step.obs;
            }
        }
        Ok(batch)
    }
}

/// Transitions collected under one policy.
///
/// Row `t` of `obs` (`len × obs_dim`) and `actions` (`len × act_dim`) is
/// step t; `end[t]` marks an episode boundary after it (terminated,
/// truncated or cut by the batch). For every boundary that is not a
/// termination, `bootstrap_obs` holds the state reached, in the order of
/// `bootstrap_index`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// Observation width.
    pub obs_dim: usize,
    /// Action width.
    pub act_dim: usize,
    /// Observations, `len × obs_dim`.
    pub obs: Vec<f32>,
    /// Actions taken, `len × act_dim` (the environment saw them as `f64`).
    pub actions: Vec<f32>,
    /// Environment rewards. Learners may replace them (GAIL's rewards come
    /// from the discriminator).
    pub rewards: Vec<f64>,
    /// Whether step t ended its episode by termination.
    pub terminated: Vec<bool>,
    /// Whether an episode boundary follows step t.
    pub end: Vec<bool>,
    /// Steps whose successor state is in `bootstrap_obs`.
    pub bootstrap_index: Vec<usize>,
    /// Successor states of those steps, `bootstrap_index.len() × obs_dim`.
    pub bootstrap_obs: Vec<f32>,
    /// Environment returns of the episodes that ended in this batch.
    pub episode_returns: Vec<f64>,
    /// Their lengths.
    pub episode_lengths: Vec<usize>,
}

impl Batch {
    fn with_capacity(obs_dim: usize, act_dim: usize, steps: usize) -> Self {
        Self { obs_dim, act_dim, obs: Vec::with_capacity(steps * obs_dim), actions: Vec::with_capacity(steps * act_dim), ..Self::default() }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    fn append(&mut self, other: Batch) {
        let offset = self.len();
        self.obs.extend(other.obs);
        self.actions.extend(other.actions);
        self.rewards.extend(other.rewards);
        self.terminated.extend(other.terminated);
        self.end.extend(other.end);
        self.bootstrap_index.extend(other.bootstrap_index.into_iter().map(|i| i + offset));
        self.bootstrap_obs.extend(other.bootstrap_obs);
        self.episode_returns.extend(other.episode_returns);
        self.episode_lengths.extend(other.episode_lengths);
    }

    /// V(s') for every step: `values[t + 1]` inside an episode, V of the
    /// kept successor state at truncations and cuts, 0 at terminations.
    /// `values` are V of `obs`; `bootstrap_values` are V of `bootstrap_obs`.
    pub fn next_values(&self, values: &[f64], bootstrap_values: &[f64]) -> Vec<f64> {
        let mut next = vec![0.0; self.len()];
        for t in 0..self.len() {
            if !self.end[t] {
                next[t] = values[t + 1];
            }
        }
        for (&t, &v) in self.bootstrap_index.iter().zip(bootstrap_values) {
            next[t] = v;
        }
        next
    }
}

/// Collects `steps` transitions with `policy`, split over the workers as
/// [`split`] divides them, the workers stepping in parallel.
pub fn collect(workers: &mut [Worker], policy: &GaussianPolicy, steps: usize) -> Result<Batch, EnvError> {
    collect_idle(workers, policy, steps, &|_| {})
}

/// [`collect`], where a worker that finishes its share while others still
/// step (and none waits for a thread) calls `idle(done)` on its thread;
/// `done` turns true when the last worker has finished, and `idle` should
/// return soon after (the batch waits for it). What `idle` does changes
/// nothing in the batch.
pub fn collect_idle(
    workers: &mut [Worker],
    policy: &GaussianPolicy,
    steps: usize,
    idle: &(dyn Fn(&AtomicBool) + Sync),
) -> Result<Batch, EnvError> {
    let shares = split(steps, workers.len());
    let mut jobs: Vec<(&mut Worker, usize)> = workers.iter_mut().zip(shares.iter().map(|r| r.len())).collect();
    let count = jobs.len();
    let (started, running, done) = (AtomicUsize::new(0), AtomicUsize::new(count), AtomicBool::new(false));
    let parts = par_map(&mut jobs, |(worker, n)| {
        started.fetch_add(1, Ordering::SeqCst);
        let part = worker.collect(policy, *n);
        if running.fetch_sub(1, Ordering::SeqCst) == 1 {
            done.store(true, Ordering::SeqCst);
        } else if started.load(Ordering::SeqCst) == count {
            // With more workers than threads, a share may still wait for
            // this thread: then it is not idle.
            idle(&done);
        }
        part
    });
    let mut batch = Batch::with_capacity(policy.obs_dim(), policy.act_dim(), steps);
    for part in parts {
        batch.append(part?);
    }
    Ok(batch)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(seed: u64) -> GaussianPolicy {
        GaussianPolicy::new(3, &[8], 1, 0.0, &mut rng::from_seed(seed))
    }

    /// Hopper's actuators clamp `ctrl` to the box, so clipping changes only
    /// the control cost 10⁻³ Σ a²: the same states, the same raw actions
    /// in the batch, rewards higher by 10⁻³ (Σ a² − Σ clip(a)²).
    #[test]
    fn clipping_changes_what_the_environment_sees_not_the_batch() {
        let p = GaussianPolicy::new(11, &[8], 3, 0.0, &mut rng::from_seed(4));
        let mut raw = [Worker::new("Hopper-v5", 3, 0).unwrap()];
        let mut clipped = [Worker::new("Hopper-v5", 3, 0).unwrap().clipping(true)];
        let (a, b) = (collect(&mut raw, &p, 300).unwrap(), collect(&mut clipped, &p, 300).unwrap());
        assert_eq!((&a.obs, &a.actions, &a.end), (&b.obs, &b.actions, &b.end));
        let mut outside = 0;
        for (t, act) in a.actions.chunks(3).enumerate() {
            let sq = |x: f64| x * x;
            let excess: f64 = act.iter().map(|&x| sq(f64::from(x)) - sq(f64::from(x).clamp(-1.0, 1.0))).sum();
            outside += usize::from(excess > 0.0);
            assert!((b.rewards[t] - a.rewards[t] - 1e-3 * excess).abs() < 1e-12, "step {t}: {} vs {}", b.rewards[t], a.rewards[t]);
        }
        assert!(outside > 100, "the test needs actions outside the box ({outside} of 300)");
        let mut e = [0.5, -3.0, f64::from(f32::MAX)];
        clip_into(&mut e, &[-1.0; 3], &[1.0; 3]);
        assert_eq!(e, [0.5, -1.0, 1.0]);
    }

    #[test]
    fn batches_are_deterministic_and_mark_boundaries() {
        let p = policy(0);
        let make = || (0..2).map(|i| Worker::new("Pendulum-v1", 7, i).unwrap()).collect::<Vec<_>>();
        let (mut a, mut b) = (make(), make());
        let x = collect(&mut a, &p, 450).unwrap();
        let y = collect(&mut b, &p, 450).unwrap();
        assert_eq!(x, y);
        assert_eq!(x.len(), 450);
        // Each worker's 225 steps: truncation after 200, a cut after 225.
        assert_eq!(x.end.iter().filter(|&&e| e).count(), 4);
        assert!(x.end[199] && x.end[224] && x.end[424] && x.end[449]);
        assert_eq!(x.bootstrap_index, vec![199, 224, 424, 449]);
        assert_eq!(x.episode_returns.len(), 2);
        // The next batch continues the episodes (no reset at the boundary).
        let z = collect(&mut a, &p, 450).unwrap();
        assert!(z.end[174], "worker 0's second episode is truncated 175 steps into the next batch");
    }

    /// Only a worker that is not the last to finish is idle, its wait ends
    /// (the last one sets `done`), and with more workers than threads none
    /// is idle while a share still waits for a thread (an idle call that
    /// spins until `done` would then never return: a watchdog fails the
    /// test instead of hanging). The batch is the one [`collect`] gives.
    #[test]
    fn idle_workers_wait_for_the_last() {
        let pool = std::sync::Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
        for n in [1, 2, 6] {
            let (send, receive) = std::sync::mpsc::channel();
            let pool = pool.clone();
            std::thread::spawn(move || {
                let make = || (0..n).map(|i| Worker::new("Pendulum-v1", 5, i).unwrap()).collect::<Vec<_>>();
                let (mut a, mut b) = (make(), make());
                let calls = AtomicUsize::new(0);
                let batch = pool
                    .install(|| {
                        collect_idle(&mut a, &policy(1), 1200, &|done| {
                            calls.fetch_add(1, Ordering::SeqCst);
                            while !done.load(Ordering::SeqCst) {
                                std::thread::yield_now();
                            }
                        })
                    })
                    .unwrap();
                let same = batch == collect(&mut b, &policy(1), 1200).unwrap();
                send.send((calls.load(Ordering::SeqCst), same)).unwrap();
            });
            let (calls, same) = receive.recv_timeout(std::time::Duration::from_secs(60)).expect("an idle worker blocked a share");
            assert!(calls < n.max(1) && same, "{n} workers: {calls} idle calls, same batch {same}");
        }
    }

    #[test]
    fn restored_workers_continue_identically() {
        let p = GaussianPolicy::new(11, &[8], 3, 0.0, &mut rng::from_seed(1));
        let mut a = vec![Worker::new("Hopper-v5", 3, 0).unwrap()];
        collect(&mut a, &p, 137).unwrap();
        let saved: WorkerState = serde_json::from_str(&serde_json::to_string(&a[0].save()).unwrap()).unwrap();
        let expect = collect(&mut a, &GaussianPolicy::new(11, &[8], 3, 0.0, &mut rng::from_seed(2)), 300).unwrap();
        let mut b = vec![Worker::new("Hopper-v5", 99, 0).unwrap()];
        b[0].restore(&saved).unwrap();
        let got = collect(&mut b, &GaussianPolicy::new(11, &[8], 3, 0.0, &mut rng::from_seed(2)), 300).unwrap();
        assert_eq!(got, expect);
    }

    /// Pendulum, as an environment whose state cannot be saved (as a
    /// Python one).
    struct Forgetful(Box<dyn Env>);

    impl Env for Forgetful {
        fn spec(&self) -> &env::EnvSpec {
            self.0.spec()
        }
        fn reset_with(&mut self, noise: &mut dyn crate::env::ResetNoise) -> Vec<f64> {
            self.0.reset_with(noise)
        }
        fn step(&mut self, action: &[f64]) -> Result<env::Step, EnvError> {
            self.0.step(action)
        }
        fn observation(&self) -> Vec<f64> {
            self.0.observation()
        }
        fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
            self.0.qpos_qvel()
        }
        fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
            self.0.set_qpos_qvel(qpos, qvel)
        }
        fn save_state(&self) -> EnvState {
            self.0.save_state()
        }
        fn restore_state(&mut self, _: &EnvState) -> Result<(), EnvError> {
            unreachable!("a worker does not restore an environment that cannot save its state")
        }
        fn saves_state(&self) -> bool {
            false
        }
    }

    /// A worker on such an environment resumes with the saved generator and
    /// a fresh episode drawn from it; on the registry's, exactly.
    #[test]
    fn a_worker_whose_env_cannot_save_restarts_its_episode() {
        let p = policy(3);
        let forgetful = || Worker::with_env(Box::new(Forgetful(env::make("Pendulum-v1").unwrap())), 7, 0);
        let mut a = vec![forgetful()];
        collect(&mut a, &p, 137).unwrap();
        let saved = a[0].save();
        let mut b = vec![Worker::with_env(Box::new(Forgetful(env::make("Pendulum-v1").unwrap())), 99, 0)];
        b[0].restore(&saved).unwrap();
        let mut rng = saved.rng.clone();
        assert_eq!(b[0].obs, env::make("Pendulum-v1").unwrap().reset(&mut rng));
        assert_eq!((b[0].episode_length, b[0].episode_return, &b[0].rng), (0, 0.0, &rng));
        let batch = collect(&mut b, &p, 300).unwrap();
        assert!(batch.end[199] && !batch.end[136], "a whole episode from the restore on");
        // The registry's Pendulum through `with_env` is `Worker::new`'s.
        let (mut x, mut y) = (vec![Worker::new("Pendulum-v1", 7, 0).unwrap()], vec![forgetful()]);
        assert_eq!(collect(&mut x, &p, 300).unwrap(), collect(&mut y, &p, 300).unwrap());
    }

    #[test]
    fn next_values_follow_the_boundaries() {
        let b = Batch {
            obs_dim: 1,
            act_dim: 1,
            rewards: vec![0.0; 4],
            terminated: vec![false, true, false, false],
            end: vec![false, true, false, true],
            bootstrap_index: vec![3],
            ..Batch::default()
        };
        assert_eq!(b.next_values(&[1.0, 2.0, 3.0, 4.0], &[9.0]), vec![2.0, 0.0, 4.0, 9.0]);
    }
}
