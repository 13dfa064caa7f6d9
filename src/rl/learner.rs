//! The policy learner of every method in the paper: TRPO on GAE
//! advantages, with a value function fitted to λ-returns (Appendix D).
//! It takes rewards as a slice, so the same learner serves the expert
//! (environment reward) and the GAIL family (discriminator reward).

use serde::{Deserialize, Serialize};

use super::checkpoint::{CheckpointError, TensorFile};
use super::gae::{gae, standardize};
use super::rollout::{Worker, collect};
use super::{Batch, GaussianPolicy, TrpoConfig, TrpoStats, ValueFunction, trpo};
use crate::env::EnvError;
use crate::nn::AdamConfig;
use crate::rng::{self, SeededRng};

/// The policy network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    /// Hidden layer widths of the mean network (tanh units).
    pub hidden: Vec<usize>,
    /// Initial log standard deviation of every action component.
    pub init_log_std: f32,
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
    /// Passes over the batch per iteration.
    pub epochs: usize,
    /// Minibatch size.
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
    /// Discount γ.
    pub gamma: f64,
    /// GAE's λ.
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

/// What one update did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    /// Mean squared error of the value function on the batch's λ-returns,
    /// before it was fitted to them.
    pub value_loss: f64,
    /// The TRPO step.
    pub trpo: TrpoStats,
}

/// A value fit that is due: the batch's observations and λ-returns. It
/// only has to be done before the next update's advantages, so a trainer
/// may run it while the next batch is collected (the collection reads only
/// the policy), which changes no number.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PendingFit {
    obs: Vec<f32>,
    returns: Vec<f64>,
}

impl PendingFit {
    /// Fits `value` (epochs and minibatches of `config`, shuffles from
    /// `rng`).
    pub fn run(self, value: &mut ValueFunction, rng: &mut SeededRng, config: &ValueConfig) {
        value.fit(&self.obs, &self.returns, config.epochs, config.minibatch, rng);
    }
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

/// Policy, value function and the generator of the value fit's shuffles.
#[derive(Debug, Clone, PartialEq)]
pub struct Learner {
    /// The policy being learned.
    pub policy: GaussianPolicy,
    /// Its value function.
    pub value: ValueFunction,
    /// Draws of the value fit.
    pub rng: SeededRng,
}

impl Learner {
    /// Fresh networks for `obs_dim → act_dim`, initialised from `seed`
    /// (each network and the fit from a stream of its own).
    pub fn new(obs_dim: usize, act_dim: usize, config: &LearnerConfig, seed: u64) -> Self {
        let policy = GaussianPolicy::new(obs_dim, &config.policy.hidden, act_dim, config.policy.init_log_std, &mut rng::derive(seed, 3));
        let value = ValueFunction::new(obs_dim, &config.value.hidden, config.value.adam, &mut rng::derive(seed, 4));
        Self { policy, value, rng: rng::derive(seed, 5) }
    }

    /// The learner's tensors for a checkpoint, by name.
    pub fn tensors(&self) -> [(&'static str, &[f32]); 4] {
        let v = &self.value;
        [("policy", &self.policy.params), ("value", &v.params), ("value_adam_m", &v.adam.m), ("value_adam_v", &v.adam.v)]
    }

    /// The rest of the learner's checkpoint.
    pub fn state(&self) -> LearnerState {
        LearnerState { value_adam_t: self.value.adam.t, rng: self.rng.clone() }
    }

    /// Restores what [`Learner::tensors`] and [`Learner::state`] saved.
    pub fn restore(&mut self, file: &TensorFile, state: LearnerState) -> Result<(), CheckpointError> {
        self.policy.params = file.tensor("policy", self.policy.params.len())?;
        let n = self.value.params.len();
        self.value.params = file.tensor("value", n)?;
        self.value.adam.m = file.tensor("value_adam_m", n)?;
        self.value.adam.v = file.tensor("value_adam_v", n)?;
        self.value.adam.t = state.value_adam_t;
        self.rng = state.rng;
        Ok(())
    }

    /// Collects `k` transitions with the policy on `workers`, and runs the
    /// previous iteration's value fit, if any: beside a single worker on
    /// another thread, before several (which occupy the cores; a fit beside
    /// them delays one, and the batch waits for the slowest). The
    /// collection reads only the policy, so this changes no number.
    pub fn collect_while_fitting(
        &mut self,
        workers: &mut [Worker],
        k: usize,
        pending: Option<PendingFit>,
        value_config: &ValueConfig,
    ) -> Result<Batch, EnvError> {
        let Learner { policy, value, rng } = self;
        if workers.len() > 1 {
            // The workers use the cores already: a fit beside them would
            // only delay one of them (and the batch waits for the slowest),
            // so fit first. The numbers are the same either way.
            if let Some(fit) = pending {
                fit.run(value, rng, value_config);
            }
            return collect(workers, policy, k);
        }
        std::thread::scope(|scope| {
            let fit = pending.map(|fit| scope.spawn(move || fit.run(value, rng, value_config)));
            let batch = collect(workers, policy, k);
            if let Some(handle) = fit {
                handle.join().expect("value fit thread panicked");
            }
            batch
        })
    }

    /// One iteration of learning on `batch` with per-step `rewards`:
    /// GAE from the current value function, the TRPO step, the value fit.
    /// The batch is split over `threads` inside the TRPO step.
    pub fn update(&mut self, batch: &Batch, rewards: &[f64], config: &LearnerConfig, threads: usize) -> UpdateStats {
        let (stats, fit) = self.update_policy(batch, rewards, config, threads);
        fit.run(&mut self.value, &mut self.rng, &config.value);
        stats
    }

    /// [`Learner::update`] without the value fit, which is returned to be
    /// run before the next update.
    pub fn update_policy(&mut self, batch: &Batch, rewards: &[f64], config: &LearnerConfig, threads: usize) -> (UpdateStats, PendingFit) {
        assert_eq!(rewards.len(), batch.len(), "one reward per transition");
        let values = self.value.predict(&batch.obs, batch.len());
        let bootstrap = self.value.predict(&batch.bootstrap_obs, batch.bootstrap_index.len());
        let next_values = batch.next_values(&values, &bootstrap);
        let (mut adv, returns) = gae(rewards, &values, &next_values, &batch.terminated, &batch.end, config.gae.gamma, config.gae.lambda);
        let value_loss = values.iter().zip(&returns).map(|(v, r)| (v - r) * (v - r)).sum::<f64>() / returns.len().max(1) as f64;
        if config.gae.standardize {
            standardize(&mut adv);
        }
        let trpo = trpo::update(&mut self.policy, &batch.obs, &batch.actions, &adv, &config.trpo, threads);
        (UpdateStats { value_loss, trpo }, PendingFit { obs: batch.obs.clone(), returns })
    }
}
