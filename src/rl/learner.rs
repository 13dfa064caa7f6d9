//! The policy learner of every method in the paper: TRPO on GAE
//! advantages, with a value function fitted to λ-returns (Appendix D).
//! It takes rewards as a slice, so the same learner serves the expert
//! (environment reward) and the GAIL family (discriminator reward).

use serde::{Deserialize, Serialize};

use super::checkpoint::{CheckpointError, TensorFile};
use super::gae::{gae, standardize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use super::rollout::{Worker, collect, collect_idle};
use super::value::Fit;
use super::{Batch, GaussianPolicy, TrpoConfig, TrpoStats, ValueFunction, trpo};
use crate::env::EnvError;
use crate::nn::AdamConfig;
use crate::rng::{self, SeededRng};

/// The policy network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    /// Hidden layer widths of the mean network (tanh units); see
    /// [`crate::nn::check_hidden`] for the limits.
    pub hidden: Vec<usize>,
    /// Initial log standard deviation of every action component. Range
    /// [-10, 10].
    pub init_log_std: f32,
}

impl crate::config::Validate for PolicyConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        use crate::config::Bound::Closed;
        c.hidden("hidden", &self.hidden);
        c.real("init_log_std", f64::from(self.init_log_std), Closed(-10.0), Closed(10.0));
    }
}

impl crate::config::Validate for ValueConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        c.hidden("hidden", &self.hidden);
        c.nest("adam", |c| self.adam.check(c));
        c.count("epochs", self.epochs as u64, 1, 1000);
        c.count("minibatch", self.minibatch as u64, 1, crate::config::MAX_SAMPLES_PER_ITERATION);
    }
}

impl crate::config::Validate for GaeConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        use crate::config::Bound::{Closed, Open};
        c.real("gamma", self.gamma, Open(0.0), Closed(1.0));
        c.real("lambda", self.lambda, Closed(0.0), Closed(1.0));
    }
}

impl Default for PolicyConfig {
    /// Two hidden layers of 100 tanh units (Ho & Ermon's architecture), σ = 1.
    fn default() -> Self {
        Self { hidden: vec![100, 100], init_log_std: 0.0 }
    }
}

/// The value function and how it is fitted each iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ValueConfig {
    /// Hidden layer widths (tanh units).
    pub hidden: Vec<usize>,
    /// Adam's settings, L2 term included.
    pub adam: AdamConfig,
    /// Passes over the batch per iteration, 1 to 1000.
    pub epochs: usize,
    /// Minibatch size, at least 1.
    pub minibatch: usize,
}

impl Default for ValueConfig {
    /// The paper's: 2×100 tanh, Adam 3e-4 with β = (0.9, 0.999) and L2
    /// 1e-3, 3 epochs of minibatches of 128.
    fn default() -> Self {
        Self { hidden: vec![100, 100], adam: AdamConfig { l2: 1e-3, ..AdamConfig::default() }, epochs: 3, minibatch: 128 }
    }
}

/// Generalised advantage estimation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GaeConfig {
    /// Discount γ. Range (0, 1].
    pub gamma: f64,
    /// GAE's λ. Range [0, 1].
    pub lambda: f64,
    /// Standardise the advantages to zero mean and unit variance before
    /// the TRPO step.
    pub standardize: bool,
}

impl Default for GaeConfig {
    /// γ = 0.995, λ = 0.97, standardised (the paper's).
    fn default() -> Self {
        Self { gamma: 0.995, lambda: 0.97, standardize: true }
    }
}

/// Everything the learner needs to know.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerConfig {
    /// Policy network.
    pub policy: PolicyConfig,
    /// Value function.
    pub value: ValueConfig,
    /// Advantage estimation.
    pub gae: GaeConfig,
    /// Policy step.
    pub trpo: TrpoConfig,
}

impl crate::config::Validate for LearnerConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        c.nest("policy", |c| self.policy.check(c));
        c.nest("value", |c| self.value.check(c));
        c.nest("gae", |c| self.gae.check(c));
        c.nest("trpo", |c| self.trpo.check(c));
    }
}

/// What one update did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    /// Mean squared error of the value function on the batch's λ-returns,
    /// before it was fitted to them.
    pub value_loss: f64,
    /// The TRPO step.
    pub trpo: TrpoStats,
}

/// A value fit that is due: the batch's observations and λ-returns, and
/// how far the fit has gone. It only has to be done before the next
/// update's advantages, and it shares nothing with the collection, the
/// discriminator or the policy step, so where it runs (and which thread
/// runs which of its minibatch steps) changes no number, only which core
/// would otherwise idle.
#[derive(Debug, Clone, PartialEq)]
struct PendingFit {
    obs: Vec<f32>,
    returns: Vec<f64>,
    fit: Fit,
}

impl PendingFit {
    fn new(obs: Vec<f32>, returns: Vec<f64>, config: &ValueConfig) -> Self {
        let fit = Fit::new(returns.len(), config.epochs, config.minibatch);
        Self { obs, returns, fit }
    }

    /// One minibatch step of the fit of `value` (shuffles from `rng`);
    /// `false` once done.
    fn step(&mut self, value: &mut ValueFunction, rng: &mut SeededRng) -> bool {
        self.fit.step(value, &self.obs, &self.returns, rng)
    }

    /// The steps left.
    fn run(mut self, value: &mut ValueFunction, rng: &mut SeededRng) {
        while self.step(value, rng) {}
    }
}

/// Runs `work` on this thread while `fit`, if any, runs on another.
fn beside<R>(fit: Option<PendingFit>, value: &mut ValueFunction, rng: &mut SeededRng, work: impl FnOnce() -> R) -> R {
    let Some(fit) = fit else { return work() };
    std::thread::scope(|scope| {
        let handle = scope.spawn(move || fit.run(value, rng));
        let out = work();
        handle.join().expect("value fit thread panicked");
        out
    })
}

/// The non-tensor part of a learner's checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerState {
    /// Adam's step count of the value function.
    pub value_adam_t: u64,
    /// The value fit's generator.
    pub rng: SeededRng,
}

/// Policy, value function, the generator of the value fit's shuffles, and
/// the value fit still to run, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct Learner {
    /// The policy being learned.
    pub policy: GaussianPolicy,
    /// Its value function (call [`Learner::finish_fit`] before reading it
    /// between iterations).
    pub value: ValueFunction,
    /// Draws of the value fit.
    pub rng: SeededRng,
    pending: Option<PendingFit>,
}

impl Learner {
    /// Fresh networks for `obs_dim → act_dim`, initialised from `seed`
    /// (each network and the fit from a stream of its own).
    pub fn new(obs_dim: usize, act_dim: usize, config: &LearnerConfig, seed: u64) -> Self {
        let policy = GaussianPolicy::new(obs_dim, &config.policy.hidden, act_dim, config.policy.init_log_std, &mut rng::derive(seed, 3));
        let value = ValueFunction::new(obs_dim, &config.value.hidden, config.value.adam, &mut rng::derive(seed, 4));
        Self { policy, value, rng: rng::derive(seed, 5), pending: None }
    }

    /// Runs the pending value fit, if any.
    pub fn finish_fit(&mut self) {
        if let Some(fit) = self.pending.take() {
            fit.run(&mut self.value, &mut self.rng);
        }
    }

    /// The learner's tensors for a checkpoint, by name (after
    /// [`Learner::finish_fit`]).
    pub fn tensors(&self) -> [(&'static str, &[f32]); 4] {
        assert!(self.pending.is_none(), "checkpoint taken with a value fit pending");
        let v = &self.value;
        [("policy", &self.policy.params), ("value", &v.net.params), ("value_adam_m", &v.net.adam.m), ("value_adam_v", &v.net.adam.v)]
    }

    /// The rest of the learner's checkpoint (after [`Learner::finish_fit`]).
    pub fn state(&self) -> LearnerState {
        assert!(self.pending.is_none(), "checkpoint taken with a value fit pending");
        LearnerState { value_adam_t: self.value.net.adam.t, rng: self.rng.clone() }
    }

    /// Restores what [`Learner::tensors`] and [`Learner::state`] saved.
    pub fn restore(&mut self, file: &TensorFile, state: LearnerState) -> Result<(), CheckpointError> {
        self.policy.params = file.tensor("policy", self.policy.params.len())?;
        let n = self.value.net.params.len();
        self.value.net.params = file.tensor("value", n)?;
        self.value.net.adam.m = file.tensor("value_adam_m", n)?;
        self.value.net.adam.v = file.tensor("value_adam_v", n)?;
        self.value.net.adam.t = state.value_adam_t;
        self.rng = state.rng;
        self.pending = None;
        Ok(())
    }

    /// Collects `k` transitions with the policy on `workers`. With a single
    /// worker the pending value fit runs beside it on another thread. With
    /// several, a fit beside them would delay one, and the batch waits for
    /// the slowest; so a worker that finishes its share first advances the
    /// fit, a minibatch at a time, until the last one finishes, and the
    /// rest stays pending.
    pub fn collect(&mut self, workers: &mut [Worker], k: usize) -> Result<Batch, EnvError> {
        if workers.len() == 1 {
            let fit = self.pending.take();
            let Learner { policy, value, rng, .. } = self;
            return beside(fit, value, rng, || collect(workers, policy, k));
        }
        let Learner { policy, value, rng, pending } = self;
        let Some(fit) = pending.take() else { return collect(workers, policy, k) };
        let shared = Mutex::new((fit, value, rng));
        let batch = collect_idle(workers, policy, k, &|done: &AtomicBool| {
            // Another idle worker may hold it: then there is nothing to do.
            let Ok(mut guard) = shared.try_lock() else { return };
            let (fit, value, rng) = &mut *guard;
            while !done.load(Ordering::SeqCst) && fit.step(value, rng) {}
        });
        let (fit, _, _) = shared.into_inner().expect("no fit step panicked");
        if !fit.fit.is_done() {
            *pending = Some(fit);
        }
        batch
    }

    /// Runs `work` on this thread while the pending value fit, if any, runs
    /// on another (e.g. the discriminator's steps, which leave the second
    /// core idle).
    pub fn beside_fit<R>(&mut self, work: impl FnOnce() -> R) -> R {
        beside(self.pending.take(), &mut self.value, &mut self.rng, work)
    }

    /// One iteration of learning on `batch` with per-step `rewards`: the
    /// value fit still pending, if any (advantages need it), GAE from the
    /// value function, the TRPO step (its batch split over `threads`). This
    /// batch's value fit is left pending: it runs beside the next
    /// collection if that has a single worker (in the idle time of its
    /// workers if it has several), beside what the trainer passes to
    /// [`Learner::beside_fit`], or at the start of the next update. (Beside
    /// the policy step itself it gained nothing on two cores: the step uses
    /// both.)
    pub fn update(&mut self, batch: &Batch, rewards: &[f64], config: &LearnerConfig, threads: usize) -> UpdateStats {
        assert_eq!(rewards.len(), batch.len(), "one reward per transition");
        self.finish_fit();
        let values = self.value.predict(&batch.obs, batch.len());
        let bootstrap = self.value.predict(&batch.bootstrap_obs, batch.bootstrap_index.len());
        let next_values = batch.next_values(&values, &bootstrap);
        let (mut adv, returns) = gae(rewards, &values, &next_values, &batch.terminated, &batch.end, config.gae.gamma, config.gae.lambda);
        let value_loss = values.iter().zip(&returns).map(|(v, r)| (v - r) * (v - r)).sum::<f64>() / returns.len().max(1) as f64;
        if config.gae.standardize {
            standardize(&mut adv);
        }
        let trpo = trpo::update(&mut self.policy, &batch.obs, &batch.actions, &adv, &config.trpo, threads);
        self.pending = Some(PendingFit::new(batch.obs.clone(), returns, &config.value));
        UpdateStats { value_loss, trpo }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// However the pending fit is spread (beside one worker, in the idle
    /// time of several, beside other work, or all at the next update), the
    /// learner ends in the same state as one that fits at once after each
    /// update.
    #[test]
    fn where_the_value_fit_runs_changes_nothing() {
        let config = LearnerConfig { value: ValueConfig { minibatch: 16, ..ValueConfig::default() }, ..LearnerConfig::default() };
        for workers in [1, 2, 3] {
            let make = || -> (Learner, Vec<Worker>) {
                let ws = (0..workers).map(|i| Worker::new("Pendulum-v1", 9, i).unwrap()).collect();
                (Learner::new(3, 1, &config, 9), ws)
            };
            let ((mut spread, mut ws_a), (mut at_once, mut ws_b)) = (make(), make());
            for it in 0..4 {
                let a = spread.collect(&mut ws_a, 300).unwrap();
                if it % 2 == 1 {
                    spread.beside_fit(|| ());
                }
                spread.update(&a, &a.rewards, &config, 2);
                at_once.finish_fit();
                let b = at_once.collect(&mut ws_b, 300).unwrap();
                at_once.update(&b, &b.rewards, &config, 2);
                at_once.finish_fit();
                assert_eq!(a, b, "{workers} workers, iteration {it}");
            }
            spread.finish_fit();
            assert_eq!(spread, at_once, "{workers} workers");
        }
    }
}
