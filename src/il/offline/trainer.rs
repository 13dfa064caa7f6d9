//! The offline trainer: one [`crate::run::Trainer`] for every offline
//! method. An iteration is a block of `steps_per_iteration` gradient steps;
//! each step draws its minibatches, updates the method's networks and takes
//! one Adam step on the policy's weighted likelihood.

use std::path::Path;

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::critic::{Critic, Penalty, cost_transform, penalty};
use super::normalize::Normalizer;
use super::{OfflineConfig, OfflineMethod, cost, demodice, dwbc, nll::weighted_nll};
use crate::data::Dataset;
use crate::env::EnvError;
use crate::nn::Adam;
use crate::rl::checkpoint::{CheckpointError, PolicyFile, TensorFile, save_tensors};
use crate::rl::evaluate::evaluate;
use crate::rl::{EvalStats, GaussianPolicy};
use crate::rng::{self, SeededRng};
use crate::run::{Decimal, RunError, Trainer};

/// Errors of an offline run; each names its file or field.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum OfflineError {
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Data(#[from] crate::data::DataError),
    #[error("{0}")]
    Config(String),
}

/// Version of an offline run's `state.safetensors`.
pub const STATE_FORMAT: &str = "mgail-offline-state/1";

/// Generator streams (`rng::derive(seed, stream)`). 3 initialises the
/// policy and 6 seeds the evaluation, as in the GAIL family's learner, so
/// that every method starts from the same policy and is evaluated on the
/// same episodes; 9 is the final evaluation's.
const POLICY_INIT: u64 = 3;
const EVAL_STREAM: u64 = 6;
const CRITIC_INIT: u64 = 7;
const NU_INIT: u64 = 8;
const FINAL_EVAL_STREAM: u64 = 9;
/// The first minibatch of a step: D_E for BC, DWBC, ISW-BC and DemoDICE,
/// D_U for BC-all (so BC-all on D_E alone is BC, draw for draw).
const FIRST_STREAM: u64 = 12;
/// The union minibatch of DWBC, ISW-BC and DemoDICE.
const UNION_STREAM: u64 = 14;
/// DemoDICE's initial states.
const INIT_STREAM: u64 = 16;
/// The gradient penalties' interpolation coefficients and shuffles.
const MIX_STREAM: u64 = 18;

/// Transitions in f32, observations standardised.
#[derive(Debug, Clone)]
struct Rows {
    obs: Vec<f32>,
    actions: Vec<f32>,
    next_obs: Vec<f32>,
    obs_dim: usize,
    act_dim: usize,
}

impl Rows {
    fn new(sets: &[&Dataset], norm: &Normalizer) -> Self {
        let (obs_dim, act_dim) = (sets[0].obs_dim(), sets[0].act_dim());
        let (mut obs, mut actions, mut next_obs) = (Vec::new(), Vec::new(), Vec::new());
        for d in sets {
            obs.extend(norm.apply(&d.observations));
            actions.extend(d.actions.iter().map(|&a| a as f32));
            next_obs.extend(norm.apply(&d.next_observations));
        }
        Self { obs, actions, next_obs, obs_dim, act_dim }
    }

    fn len(&self) -> usize {
        self.actions.len() / self.act_dim
    }

    /// `count` rows drawn uniformly with replacement.
    fn draw(&self, count: usize, rng: &mut SeededRng) -> Minibatch {
        let (d, k, n) = (self.obs_dim, self.act_dim, self.len());
        let mut m = Minibatch {
            obs: Vec::with_capacity(count * d),
            actions: Vec::with_capacity(count * k),
            next_obs: Vec::with_capacity(count * d),
            rows: Vec::with_capacity(count),
        };
        for _ in 0..count {
            let i = rng.random_range(0..n);
            m.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            m.actions.extend_from_slice(&self.actions[i * k..(i + 1) * k]);
            m.next_obs.extend_from_slice(&self.next_obs[i * d..(i + 1) * d]);
            m.rows.push(i);
        }
        m
    }
}

/// Rows drawn from [`Rows`]: observations and next observations (`B × d`),
/// actions (`B × k`) and the index of each row in its set.
struct Minibatch {
    obs: Vec<f32>,
    actions: Vec<f32>,
    next_obs: Vec<f32>,
    rows: Vec<usize>,
}

/// What one gradient step reports. `d_n_weight` and `weight` are the sums
/// of the policy loss's row coefficients c_i over the rows from D_N and
/// over all rows (whose ratio is `nonexpert_weight`).
#[derive(Debug, Clone, Copy, Default)]
struct StepStats {
    policy_loss: f64,
    nll: f64,
    disc_loss: Option<f64>,
    penalty: Option<f64>,
    nu_loss: Option<f64>,
    d_n_weight: f64,
    weight: f64,
}

/// `[s, a]` rows (`n × (d + k)`).
fn pairs(obs: &[f32], actions: &[f32], d: usize, k: usize) -> Vec<f32> {
    obs.chunks_exact(d).zip(actions.chunks_exact(k)).flat_map(|(o, a)| o.iter().chain(a).copied()).collect()
}

/// The random draws of the gradient penalties of one step.
struct Mixing {
    /// Interpolation coefficients of the cost's penalty.
    r: Vec<f32>,
    /// The shuffle of the union rows.
    perm: Vec<usize>,
    /// Interpolation coefficients of ν's penalty (DemoDICE).
    r2: Vec<f32>,
}

/// One iteration's means over its gradient steps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineStats {
    /// Iterations completed, this one included.
    pub iteration: u64,
    /// Gradient steps so far.
    pub gradient_steps: u64,
    /// The policy's (weighted) loss.
    pub policy_loss: f64,
    /// The unweighted mean −log π of the rows the policy loss saw.
    pub nll: f64,
    /// The discriminator's or cost's loss (DWBC, ISW-BC, DemoDICE).
    pub disc_loss: Option<f64>,
    /// The cost's gradient penalty (ISW-BC, DemoDICE), unweighted.
    pub penalty: Option<f64>,
    /// DemoDICE's ν loss.
    pub nu_loss: Option<f64>,
    /// The share of the policy loss's weight on rows from D_N, Σ_{D_N} c_i
    /// / Σ c_i over the iteration's steps (`None` for BC, which has no
    /// D_N rows, or where the weights sum to 0). BC-all's is D_N's share of
    /// the rows it drew; a weighting method below that share leans on D_E.
    /// (Where row weights can be negative, DWBC with α − 1 < η/(d(1 − d)),
    /// outside its papers' settings, the ratio is not a share.)
    pub nonexpert_weight: Option<f64>,
}

/// A `progress.csv` row (before the timings).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineRecord {
    iteration: u64,
    gradient_steps: u64,
    eval_return: Option<Decimal>,
    policy_loss: Option<Decimal>,
    nll: Option<Decimal>,
    disc_loss: Option<Decimal>,
    penalty: Option<Decimal>,
    nu_loss: Option<Decimal>,
    log_std: Decimal,
    nonexpert_weight: Option<Decimal>,
}

const HEADER: [&str; 10] =
    ["iteration", "gradient_steps", "eval_return", "policy_loss", "nll", "disc_loss", "penalty", "nu_loss", "log_std", "nonexpert_weight"];

/// The non-tensor part of a saved state.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedState {
    iteration: u64,
    policy_adam_t: u64,
    critic_adam_t: Option<u64>,
    nu_adam_t: Option<u64>,
    rngs: [SeededRng; 4],
}

/// The state of an offline run.
pub struct OfflineTrainer {
    config: OfflineConfig,
    policy: GaussianPolicy,
    policy_adam: Adam<f32>,
    /// DWBC's d, ISW-BC's and DemoDICE's cost c.
    critic: Option<Critic>,
    /// DemoDICE's ν.
    nu: Option<Critic>,
    norm: Normalizer,
    expert: Rows,
    union: Rows,
    /// The union's episode starts (DemoDICE's s₀), standardised.
    init_states: Vec<f32>,
    /// First, union, initial-state and mixing generators.
    rngs: [SeededRng; 4],
    iteration: u64,
}

impl OfflineTrainer {
    /// A fresh run fitting `expert` (D_E) and the non-expert sets (D_N).
    pub fn new(config: OfflineConfig, expert: &Dataset, non_experts: &[Dataset]) -> Result<Self, OfflineError> {
        crate::config::Validate::validate(&config).map_err(|e| OfflineError::Config(e.to_string()))?;
        let m = config.method;
        if m.uses_non_experts() && m != OfflineMethod::BcAll && non_experts.is_empty() {
            return Err(OfflineError::Config(format!("{m} needs at least one non-expert set")));
        }
        let env = crate::env::make(&config.env_id)?;
        let spec = env.spec();
        for d in std::iter::once(expert).chain(non_experts) {
            if d.meta.env_id != config.env_id {
                return Err(OfflineError::Config(format!("a dataset is of {}, the run of {}", d.meta.env_id, config.env_id)));
            }
            if (d.obs_dim(), d.act_dim()) != (spec.obs_dim, spec.action_dim()) {
                return Err(OfflineError::Config(format!(
                    "a dataset has {} observations and {} actions, {} has {} and {}",
                    d.obs_dim(),
                    d.act_dim(),
                    config.env_id,
                    spec.obs_dim,
                    spec.action_dim()
                )));
            }
        }
        let (d, k) = (spec.obs_dim, spec.action_dim());
        let mut union_sets = vec![expert];
        union_sets.extend(non_experts.iter());
        let fitted: Vec<f64> = if m == OfflineMethod::Bc {
            expert.observations.clone()
        } else {
            union_sets.iter().flat_map(|s| s.observations.iter().copied()).collect()
        };
        let norm = if config.normalize_observations { Normalizer::fit(&fitted, d) } else { Normalizer::identity(d) };
        let expert_rows = Rows::new(&[expert], &norm);
        let union = Rows::new(&union_sets, &norm);
        let starts: Vec<f64> =
            union_sets.iter().flat_map(|s| s.episodes().into_iter().flat_map(|(_, r)| s.obs(r.start).to_vec())).collect();
        let init_states = norm.apply(&starts);
        let policy =
            GaussianPolicy::new(d, &config.policy.hidden, k, config.policy.init_log_std, &mut rng::derive(config.seed, POLICY_INIT));
        let policy_adam = Adam::new(config.policy_adam, policy.n_params());
        let critic_input = match m {
            OfflineMethod::Dwbc => Some(d + 2 * k),
            OfflineMethod::IswBc | OfflineMethod::Demodice => Some(d + k),
            _ => None,
        };
        let critic =
            critic_input.map(|w| Critic::scalar(w, &config.critic_hidden, config.critic_adam, &mut rng::derive(config.seed, CRITIC_INIT)));
        let nu = (m == OfflineMethod::Demodice)
            .then(|| Critic::scalar(d, &config.critic_hidden, config.critic_adam, &mut rng::derive(config.seed, NU_INIT)));
        let s = config.seed;
        let rngs = [FIRST_STREAM, UNION_STREAM, INIT_STREAM, MIX_STREAM].map(|st| rng::derive(s, st));
        Ok(Self { config, policy, policy_adam, critic, nu, norm, expert: expert_rows, union, init_states, rngs, iteration: 0 })
    }

    /// The run's config.
    pub fn config(&self) -> &OfflineConfig {
        &self.config
    }

    /// The current policy on raw observations (the standardisation folded
    /// in): the policy that is evaluated and saved.
    pub fn policy(&self) -> GaussianPolicy {
        self.norm.fold(&self.policy)
    }

    /// The policy's episodes: `episodes` with the mean action from the
    /// reset seed of `stream` (6: the periodic evaluations, the GAIL
    /// family's; 9: the final one).
    fn episodes(&self, episodes: usize, stream: u64) -> Result<EvalStats, EnvError> {
        let c = &self.config;
        let seed = rng::derive(c.seed, stream).next_u64();
        evaluate(&self.policy(), &c.env_id, episodes, false, seed, c.workers)
    }

    /// The dedicated final evaluation (`None` when `final_eval_episodes` is 0).
    pub fn final_evaluation(&self) -> Result<Option<EvalStats>, EnvError> {
        match self.config.final_eval_episodes {
            0 => Ok(None),
            e => self.episodes(e, FINAL_EVAL_STREAM).map(Some),
        }
    }

    /// The sums of `coef` over the rows of `union` that come from D_N (the
    /// union holds D_E's rows first) and over all of them.
    fn weight_sums(&self, union: &Minibatch, coef: &[f64]) -> (f64, f64) {
        let n_e = self.expert.len();
        let d_n = union.rows.iter().zip(coef).filter(|&(&i, _)| i >= n_e).map(|(_, c)| c).sum();
        (d_n, coef.iter().sum())
    }

    /// One gradient step.
    fn step(&mut self) -> StepStats {
        let b = self.config.minibatch;
        let [first, union_rng, init_rng, mix] = &mut self.rngs;
        let mut grad = vec![0.0f32; self.policy.n_params()];
        let out = match self.config.method {
            OfflineMethod::Bc | OfflineMethod::BcAll => {
                let bc = self.config.method == OfflineMethod::Bc;
                let m = if bc { &self.expert } else { &self.union }.draw(b, first);
                let coef = vec![1.0 / b as f64; b];
                let (policy_loss, nll) = weighted_nll(&self.policy, &m.obs, &m.actions, &coef, &mut grad);
                // BC's rows are D_E's: no D_N weight.
                let (d_n_weight, weight) = if bc { (0.0, 1.0) } else { self.weight_sums(&m, &coef) };
                StepStats { policy_loss, nll, d_n_weight, weight, ..StepStats::default() }
            }
            OfflineMethod::Dwbc => {
                let e = self.expert.draw(b, first);
                let u = self.union.draw(b, union_rng);
                self.dwbc_step(&e, &u, &mut grad)
            }
            OfflineMethod::IswBc | OfflineMethod::Demodice => {
                let e = self.expert.draw(b, first);
                let u = self.union.draw(b, union_rng);
                let (d, n) = (self.expert.obs_dim, self.init_states.len() / self.expert.obs_dim);
                let init: Vec<f32> = (0..b)
                    .flat_map(|_| {
                        let i = init_rng.random_range(0..n);
                        self.init_states[i * d..(i + 1) * d].to_vec()
                    })
                    .collect();
                // Interpolation coefficients and the shuffle of the cost's
                // penalty, then ν's coefficients (DemoDICE).
                let r: Vec<f32> = (0..b).map(|_| mix.random::<f32>()).collect();
                let mut perm: Vec<usize> = (0..b).collect();
                for i in (1..b).rev() {
                    perm.swap(i, mix.random_range(0..=i));
                }
                let nu_mix = self.config.method == OfflineMethod::Demodice && self.config.demodice.nu_penalty > 0.0;
                let r2: Vec<f32> = if nu_mix { (0..b).map(|_| mix.random::<f32>()).collect() } else { Vec::new() };
                self.weighted_step(&e, &u, &init, &Mixing { r, perm, r2 }, &mut grad)
            }
        };
        self.policy_adam.step(&mut self.policy.params, &grad);
        out
    }

    /// DWBC: the discriminator step, then the policy's gradient with the
    /// weights of the discriminator before its step (as the code).
    fn dwbc_step(&mut self, e: &Minibatch, u: &Minibatch, grad: &mut [f32]) -> StepStats {
        let c = self.config.dwbc;
        let (d, k) = (self.expert.obs_dim, self.expert.act_dim);
        let inputs = |m: &Minibatch| -> Vec<f32> {
            let (o, a) = (&m.obs, &m.actions);
            let mut lp = log_density(&self.policy, o, a, c.log_pi_min, c.log_pi_max);
            if c.normalize_log_pi {
                let (lo, span) = (c.log_pi_min as f32, (c.log_pi_max - c.log_pi_min) as f32);
                lp.iter_mut().for_each(|x| *x = (*x - lo) / span);
            }
            o.chunks_exact(d)
                .zip(a.chunks_exact(k))
                .zip(lp.chunks_exact(k))
                .flat_map(|((o, a), l)| o.iter().chain(a).chain(l).copied())
                .collect()
        };
        let (xe, xo) = (inputs(e), inputs(u));
        let critic = self.critic.as_mut().expect("DWBC has a discriminator");
        let ((te, le), (to, lo)) = (critic.forward(&xe), critic.forward(&xo));
        let (loss, ge, go) = dwbc::disc_loss(&le, &lo, &c);
        // The code's `total_it % d_update_num == 0`, total_it counting
        // from 1: the policy's Adam count is total_it − 1 here.
        if (self.policy_adam.t + 1).is_multiple_of(c.disc_every) {
            let mut cg = vec![0.0f32; critic.params.len()];
            critic.backprop(&te, &ge, &mut cg);
            critic.backprop(&to, &go, &mut cg);
            critic.step(&cg);
        }
        let (we, wo) = dwbc::policy_weights(&dwbc::outputs(&le, &c), &dwbc::outputs(&lo, &c), &c);
        let b = we.len() as f64;
        let coef: Vec<f64> = we.iter().chain(&wo).map(|w| w / b).collect();
        let obs: Vec<f32> = e.obs.iter().chain(&u.obs).copied().collect();
        let act: Vec<f32> = e.actions.iter().chain(&u.actions).copied().collect();
        let (policy_loss, nll) = weighted_nll(&self.policy, &obs, &act, &coef, grad);
        // The expert minibatch's rows are all D_E's.
        let (d_n_weight, union_weight) = self.weight_sums(u, &coef[we.len()..]);
        let weight = union_weight + coef[..we.len()].iter().sum::<f64>();
        StepStats { policy_loss, nll, disc_loss: Some(loss), d_n_weight, weight, ..StepStats::default() }
    }

    /// ISW-BC and DemoDICE: the cost step (minimax loss + gradient
    /// penalty), DemoDICE's ν step, and the policy's gradient with the
    /// weights of the networks before their steps (as the code).
    fn weighted_step(&mut self, e: &Minibatch, u: &Minibatch, init: &[f32], mixing: &Mixing, grad: &mut [f32]) -> StepStats {
        let (d, k) = (self.expert.obs_dim, self.expert.act_dim);
        let b = u.rows.len();
        let demodice = self.config.method == OfflineMethod::Demodice;
        let gp = if demodice { self.config.demodice.cost_penalty } else { self.config.isw_bc.cost_penalty };
        let (xe, xu) = (pairs(&e.obs, &e.actions, d, k), pairs(&u.obs, &u.actions, d, k));
        let w = d + k;
        // Interpolates: r·x_E + (1−r)·x_U and r·x_U[perm] + (1−r)·x_U.
        let (r, perm) = (&mixing.r, &mixing.perm);
        let mut mixed = Vec::with_capacity(2 * b * w);
        for i in 0..b {
            mixed.extend((0..w).map(|j| r[i] * xe[i * w + j] + (1.0 - r[i]) * xu[i * w + j]));
        }
        for i in 0..b {
            mixed.extend((0..w).map(|j| r[i] * xu[perm[i] * w + j] + (1.0 - r[i]) * xu[i * w + j]));
        }
        let critic = self.critic.as_mut().expect("a cost network");
        let ((te, le), (tu, lu)) = (critic.forward(&xe), critic.forward(&xu));
        let (loss, ge, gu) = cost::minimax_loss(&le, &lu);
        let mut cg = vec![0.0f32; critic.params.len()];
        critic.backprop(&te, &ge, &mut cg);
        critic.backprop(&tu, &gu, &mut cg);
        let mut pg = vec![0.0f32; cg.len()];
        let pen = penalty(&critic.shape, &critic.params, &mixed, Penalty::UnitCost, &mut pg);
        for (g, p) in cg.iter_mut().zip(&pg) {
            *g += (gp as f32) * p;
        }
        critic.step(&cg);
        let (coef, nu_loss) = if demodice {
            let c = self.config.demodice;
            let nu = self.nu.as_mut().expect("DemoDICE has ν");
            let rewards: Vec<f64> = lu.iter().map(|&x| -cost_transform(x).0).collect();
            let ((t0, n0), (ts, ns), (tn, nn)) = (nu.forward(init), nu.forward(&u.obs), nu.forward(&u.next_obs));
            let l = demodice::nu_loss(&n0, &ns, &nn, &rewards, &c);
            let mut g = vec![0.0f32; nu.params.len()];
            nu.backprop(&t0, &l.d_init, &mut g);
            nu.backprop(&ts, &l.d_nu, &mut g);
            nu.backprop(&tn, &l.d_next, &mut g);
            if c.nu_penalty > 0.0 {
                // On s_U and on interpolates of (s_E, s_U) and (s'_E, s'_U).
                let r2 = &mixing.r2;
                let mut rows = u.obs.clone();
                for (src_e, src_u) in [(&e.obs, &u.obs), (&e.next_obs, &u.next_obs)] {
                    for i in 0..b {
                        rows.extend((0..d).map(|j| r2[i] * src_e[i * d + j] + (1.0 - r2[i]) * src_u[i * d + j]));
                    }
                }
                let mut pg = vec![0.0f32; g.len()];
                penalty(&nu.shape, &nu.params, &rows, Penalty::Squared, &mut pg);
                for (g, p) in g.iter_mut().zip(&pg) {
                    *g += (c.nu_penalty as f32) * p;
                }
            }
            nu.step(&g);
            (l.coef, Some(l.loss))
        } else {
            let delta = self.config.isw_bc.delta;
            let coef = lu
                .iter()
                .map(|&x| {
                    let w = cost::weight(x);
                    if w >= delta { w / b as f64 } else { 0.0 }
                })
                .collect();
            (coef, None)
        };
        let (policy_loss, nll) = weighted_nll(&self.policy, &u.obs, &u.actions, &coef, grad);
        let (d_n_weight, weight) = self.weight_sums(u, &coef);
        StepStats { policy_loss, nll, disc_loss: Some(loss), penalty: Some(pen), nu_loss, d_n_weight, weight }
    }
}

/// Per-component log densities log N(a_j; μ_j, σ_j²) (`B × act_dim`),
/// clipped to `[lo, hi]`: DWBC's discriminator input.
pub fn log_density(policy: &GaussianPolicy, obs: &[f32], actions: &[f32], lo: f64, hi: f64) -> Vec<f32> {
    let k = policy.act_dim();
    let b = actions.len() / k;
    let mut tape = crate::nn::Tape::default();
    policy.forward(obs, b, &mut tape);
    let mu = tape.output();
    let ls = policy.log_std();
    (0..b * k)
        .map(|i| {
            let l = f64::from(ls[i % k]);
            let z = (f64::from(actions[i]) - f64::from(mu[i])) / l.exp();
            (-0.5 * z * z - l - 0.918_938_533_204_672_7).clamp(lo, hi) as f32
        })
        .collect()
}

fn opt(x: Option<f64>) -> Option<Decimal> {
    x.map(Decimal)
}

impl Trainer for OfflineTrainer {
    type Error = OfflineError;
    type Step = OfflineStats;
    type Record = OfflineRecord;

    fn iteration(&self) -> u64 {
        self.iteration
    }

    fn samples_per_iteration(&self) -> usize {
        self.config.steps_per_iteration as usize * self.config.minibatch
    }

    fn progress_header(&self) -> Vec<String> {
        HEADER.iter().map(|s| s.to_string()).collect()
    }

    fn iterate(&mut self) -> Result<OfflineStats, OfflineError> {
        let n = self.config.steps_per_iteration;
        let mut sums = [0.0f64; 5];
        let mut seen = [false; 3];
        let (mut d_n_weight, mut weight) = (0.0, 0.0);
        for _ in 0..n {
            let s = self.step();
            sums[0] += s.policy_loss;
            sums[1] += s.nll;
            for (j, x) in [s.disc_loss, s.penalty, s.nu_loss].into_iter().enumerate() {
                if let Some(x) = x {
                    sums[2 + j] += x;
                    seen[j] = true;
                }
            }
            d_n_weight += s.d_n_weight;
            weight += s.weight;
        }
        self.iteration += 1;
        let mean = |j: usize| sums[j] / n as f64;
        Ok(OfflineStats {
            iteration: self.iteration,
            gradient_steps: self.iteration * n,
            policy_loss: mean(0),
            nll: mean(1),
            disc_loss: seen[0].then(|| mean(2)),
            penalty: seen[1].then(|| mean(3)),
            nu_loss: seen[2].then(|| mean(4)),
            nonexpert_weight: (self.config.method != OfflineMethod::Bc && weight != 0.0).then(|| d_n_weight / weight),
        })
    }

    fn evaluate(&mut self) -> Result<f64, OfflineError> {
        Ok(self.episodes(self.config.eval_episodes, EVAL_STREAM)?.mean())
    }

    fn record(&self, s: &OfflineStats, eval_return: Option<f64>) -> OfflineRecord {
        OfflineRecord {
            iteration: s.iteration,
            gradient_steps: s.gradient_steps,
            eval_return: opt(eval_return),
            policy_loss: Some(Decimal(s.policy_loss)),
            nll: Some(Decimal(s.nll)),
            disc_loss: opt(s.disc_loss),
            penalty: opt(s.penalty),
            nu_loss: opt(s.nu_loss),
            log_std: Decimal(self.mean_log_std()),
            nonexpert_weight: opt(s.nonexpert_weight),
        }
    }

    fn initial_record(&self, eval_return: f64) -> Option<OfflineRecord> {
        Some(OfflineRecord {
            iteration: 0,
            gradient_steps: 0,
            eval_return: Some(Decimal(eval_return)),
            policy_loss: None,
            nll: None,
            disc_loss: None,
            penalty: None,
            nu_loss: None,
            log_std: Decimal(self.mean_log_std()),
            nonexpert_weight: None,
        })
    }

    fn save_policy(&self, path: &Path, eval_return: Option<f64>) -> Result<(), OfflineError> {
        let mut info = std::collections::BTreeMap::new();
        info.insert("method".to_string(), serde_json::json!(self.config.method.name()));
        if let Some(e) = eval_return {
            info.insert("eval_return".to_string(), serde_json::json!(e));
        }
        let file = PolicyFile { env_id: self.config.env_id.clone(), policy: self.policy(), iteration: self.iteration, info };
        Ok(file.save(path)?)
    }

    fn save_state(&mut self, path: &Path) -> Result<(), OfflineError> {
        let saved = SavedState {
            iteration: self.iteration,
            policy_adam_t: self.policy_adam.t,
            critic_adam_t: self.critic.as_ref().map(|c| c.adam.t),
            nu_adam_t: self.nu.as_ref().map(|c| c.adam.t),
            rngs: self.rngs.clone(),
        };
        let mut meta = std::collections::BTreeMap::new();
        meta.insert("format".to_string(), serde_json::to_string(STATE_FORMAT).expect("serialises"));
        meta.insert("state".to_string(), serde_json::to_string(&saved).expect("serialises"));
        let mut tensors: Vec<(&str, &[f32])> =
            vec![("policy", &self.policy.params), ("policy_adam_m", &self.policy_adam.m), ("policy_adam_v", &self.policy_adam.v)];
        if let Some(c) = &self.critic {
            tensors.extend([("critic", &c.params[..]), ("critic_adam_m", &c.adam.m[..]), ("critic_adam_v", &c.adam.v[..])]);
        }
        if let Some(c) = &self.nu {
            tensors.extend([("nu", &c.params[..]), ("nu_adam_m", &c.adam.m[..]), ("nu_adam_v", &c.adam.v[..])]);
        }
        Ok(save_tensors(path, &tensors, meta)?)
    }

    fn restore_state(&mut self, path: &Path) -> Result<(), OfflineError> {
        let file = TensorFile::read(path)?;
        file.expect_format(STATE_FORMAT)?;
        let saved: SavedState = file.meta("state")?;
        let n = self.policy.n_params();
        self.policy.params = file.tensor("policy", n)?;
        self.policy_adam.m = file.tensor("policy_adam_m", n)?;
        self.policy_adam.v = file.tensor("policy_adam_v", n)?;
        self.policy_adam.t = saved.policy_adam_t;
        for (net, name, t) in [(&mut self.critic, "critic", saved.critic_adam_t), (&mut self.nu, "nu", saved.nu_adam_t)] {
            if let Some(c) = net {
                let n = c.params.len();
                c.params = file.tensor(name, n)?;
                c.adam.m = file.tensor(&format!("{name}_adam_m"), n)?;
                c.adam.v = file.tensor(&format!("{name}_adam_v"), n)?;
                c.adam.t = t.ok_or_else(|| CheckpointError::Field {
                    path: path.to_owned(),
                    field: format!("state.{name}_adam_t"),
                    message: "missing for a method that has this network".into(),
                })?;
            }
        }
        self.rngs = saved.rngs;
        self.iteration = saved.iteration;
        Ok(())
    }
}

impl OfflineTrainer {
    fn mean_log_std(&self) -> f64 {
        let ls = self.policy.log_std();
        ls.iter().map(|&x| f64::from(x)).sum::<f64>() / ls.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::collect::{Budget, collect};
    use crate::data::{Dataset, DatasetMeta};

    fn data(seed: u64, n: usize) -> Dataset {
        let p = GaussianPolicy::new(3, &[4], 1, 0.0, &mut rng::from_seed(seed));
        let a = collect(&p, "Pendulum-v1", Budget::Transitions(n), true, seed).unwrap();
        Dataset::new(DatasetMeta::new("Pendulum-v1", "test", seed, serde_json::json!({})), a).unwrap()
    }

    fn config(method: OfflineMethod) -> OfflineConfig {
        let mut c = OfflineConfig::paper("Pendulum-v1", method);
        c.steps_per_iteration = 5;
        c.minibatch = 16;
        c.eval_episodes = 1;
        c.critic_hidden = vec![8];
        c.policy.hidden = vec![8];
        c
    }

    #[test]
    fn bc_all_on_the_expert_data_alone_is_bc_draw_for_draw() {
        let e = data(0, 250);
        let mut bc = OfflineTrainer::new(config(OfflineMethod::Bc), &e, &[]).unwrap();
        let mut all = OfflineTrainer::new(config(OfflineMethod::BcAll), &e, &[]).unwrap();
        for _ in 0..3 {
            // The same numbers; BC-all reports its (empty) D_N share.
            let (b, a) = (bc.iterate().unwrap(), all.iterate().unwrap());
            assert_eq!((b.nonexpert_weight, a.nonexpert_weight), (None, Some(0.0)));
            assert_eq!(b, OfflineStats { nonexpert_weight: None, ..a });
        }
        assert_eq!(bc.policy.params, all.policy.params);
        // With a non-expert set, BC-all fits other rows.
        let mut mixed = OfflineTrainer::new(config(OfflineMethod::BcAll), &e, &[data(1, 250)]).unwrap();
        mixed.iterate().unwrap();
        assert_ne!(
            mixed.policy.params,
            OfflineTrainer::new(config(OfflineMethod::Bc), &e, &[])
                .map(|mut t| {
                    t.iterate().unwrap();
                    t.policy.params
                })
                .unwrap()
        );
    }

    #[test]
    fn every_method_is_deterministic_and_resumes_from_its_state_bit_for_bit() {
        let (e, n) = (data(2, 200), data(3, 300));
        let dir = std::env::temp_dir().join(format!("mgail-offline-state-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for m in OfflineMethod::ALL {
            let mut a = OfflineTrainer::new(config(m), &e, std::slice::from_ref(&n)).unwrap();
            let mut b = OfflineTrainer::new(config(m), &e, std::slice::from_ref(&n)).unwrap();
            a.iterate().unwrap();
            b.iterate().unwrap();
            let path = dir.join(format!("{m}.safetensors"));
            a.save_state(&path).unwrap();
            let sa = a.iterate().unwrap();
            // A fresh trainer restored from the state continues as `a` did.
            let mut c = OfflineTrainer::new(config(m), &e, std::slice::from_ref(&n)).unwrap();
            c.restore_state(&path).unwrap();
            assert_eq!(c.iterate().unwrap(), sa, "{m}");
            assert_eq!(c.policy.params, a.policy.params, "{m}");
            assert_eq!(b.iterate().unwrap(), sa, "{m}: same seed, same numbers");
            assert!(sa.policy_loss.is_finite() && sa.nll.is_finite(), "{m}: {sa:?}");
            assert_eq!(sa.disc_loss.is_some(), matches!(m, OfflineMethod::Dwbc | OfflineMethod::IswBc | OfflineMethod::Demodice));
            assert_eq!(sa.nu_loss.is_some(), m == OfflineMethod::Demodice);
        }
        // A state of another method is refused, naming the tensor.
        let mut bc = OfflineTrainer::new(config(OfflineMethod::Demodice), &e, std::slice::from_ref(&n)).unwrap();
        let err = bc.restore_state(&dir.join("bc.safetensors")).unwrap_err().to_string();
        assert!(err.contains("bc.safetensors") && err.contains("critic"), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn the_non_expert_weight_is_the_share_of_the_loss_weight_on_d_n_rows() {
        let (e, n) = (data(5, 200), data(6, 300));
        // By hand: union rows 0 and 2 are D_E's (3 rows), 5, 7 and 3 (the
        // first) D_N's.
        let t = OfflineTrainer::new(config(OfflineMethod::Dwbc), &data(7, 3), std::slice::from_ref(&n)).unwrap();
        let m = Minibatch { obs: vec![], actions: vec![], next_obs: vec![], rows: vec![0, 5, 2, 7, 3] };
        let (d_n, all) = t.weight_sums(&m, &[0.1, 0.2, 0.3, 0.4, 0.5]);
        assert!((d_n - 1.1).abs() < 1e-12 && (all - 1.5).abs() < 1e-12, "{d_n} {all}");
        // BC has none; BC-all's is the share of D_N rows among those drawn,
        // counted here from the same generator's draws.
        let mut bc = OfflineTrainer::new(config(OfflineMethod::Bc), &e, std::slice::from_ref(&n)).unwrap();
        assert_eq!(bc.iterate().unwrap().nonexpert_weight, None);
        let c = config(OfflineMethod::BcAll);
        let (steps, b) = (c.steps_per_iteration as usize, c.minibatch);
        let mut all = OfflineTrainer::new(c, &e, std::slice::from_ref(&n)).unwrap();
        let mut replay = all.rngs[0].clone();
        let drawn: usize = (0..steps).map(|_| all.union.draw(b, &mut replay).rows.iter().filter(|&&i| i >= 200).count()).sum();
        let got = all.iterate().unwrap().nonexpert_weight.unwrap();
        assert!((got - drawn as f64 / (steps * b) as f64).abs() < 1e-12, "{got} vs {drawn}");
        assert!(drawn > 0 && drawn < steps * b, "{drawn}");
        // The weighting methods: a share in [0, 1], in the log as a column.
        for m in [OfflineMethod::Dwbc, OfflineMethod::IswBc, OfflineMethod::Demodice] {
            let mut t = OfflineTrainer::new(config(m), &e, std::slice::from_ref(&n)).unwrap();
            let s = t.iterate().unwrap();
            let w = s.nonexpert_weight.unwrap();
            assert!((0.0..=1.0).contains(&w), "{m}: {w}");
            let row = t.record(&s, None);
            assert_eq!(row.nonexpert_weight, Some(Decimal(w)));
        }
        // DWBC with a union threshold above d's clip gives every union row
        // weight 0: the whole weight is its expert minibatch's, none on D_N
        // (and without the expert part in the total the share would be
        // undefined).
        let mut c = config(OfflineMethod::Dwbc);
        c.dwbc.union_threshold = 0.95;
        let mut t = OfflineTrainer::new(c, &e, std::slice::from_ref(&n)).unwrap();
        assert_eq!(t.iterate().unwrap().nonexpert_weight, Some(0.0));
    }

    #[test]
    fn bad_configs_and_data_are_errors_that_name_them() {
        let e = data(4, 100);
        let err = OfflineTrainer::new(config(OfflineMethod::Dwbc), &e, &[]).err().unwrap().to_string();
        assert!(err.contains("dwbc") && err.contains("non-expert"), "{err}");
        let mut c = config(OfflineMethod::Bc);
        c.minibatch = 0;
        assert!(OfflineTrainer::new(c, &e, &[]).err().unwrap().to_string().contains("minibatch"));
        let mut c = config(OfflineMethod::Bc);
        c.env_id = "Hopper-v5".into();
        let err = OfflineTrainer::new(c, &e, &[]).err().unwrap().to_string();
        assert!(err.contains("Pendulum-v1") && err.contains("Hopper-v5"), "{err}");
    }
}
