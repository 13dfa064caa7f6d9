//! Trust-region policy optimisation (Schulman et al., 2015) for the
//! Gaussian policy, with an exact Fisher-vector product.
//!
//! One update maximises the surrogate
//!   L(θ) = (1/N) Σ_i exp(log π_θ(a_i|s_i) − log π_old(a_i|s_i))·Â_i + β·H(π_θ)
//! subject to mean KL(π_old ‖ π_θ) ≤ δ: the step direction solves
//! (F + c·I) x = ∇L by conjugate gradient, is scaled to the quadratic KL
//! model's boundary, and is shrunk by a backtracking line search until the
//! true KL is within δ and L improves.
//!
//! For a diagonal Gaussian with state-independent σ the Fisher matrix of
//! the mean KL is block-diagonal: F_μ = (1/N) Σ_i J_iᵀ diag(σ⁻²) J_i for the
//! mean network (J_i the Jacobian of μ(s_i)), and 2·I for log σ. F_μ·v is
//! computed exactly, as one R-op pass (J v) and one backward pass (Jᵀ u).
//! The batch is split over `threads` parts that run in parallel.

use serde::{Deserialize, Serialize};

use super::cg::conjugate_gradient;
use super::gaussian::{GaussianPolicy, entropy, kl, log_prob};
use super::parallel::{par_map, split};
use crate::nn::{self, Scratch, Tape};

/// TRPO's hyper-parameters (defaults: the paper's Appendix D).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TrpoConfig {
    /// KL bound δ on the mean KL(π_old ‖ π_new) of a step. Range (0, 1].
    pub max_kl: f64,
    /// Damping c added to the Fisher matrix. Range [0, 1e6].
    pub cg_damping: f64,
    /// Conjugate-gradient iterations, 1 to 1000.
    pub cg_iters: usize,
    /// Line-search trials, 1 to 100; trial k scales the step by
    /// `line_search_shrink`^k.
    pub line_search_steps: usize,
    /// Step shrink factor of the line search. Range (0, 1).
    pub line_search_shrink: f64,
    /// Entropy bonus β (the paper uses 1e-4 for the Walker2d expert only).
    /// Range [0, 1].
    pub entropy_coef: f64,
    /// Fraction of the batch used in Fisher-vector products (every k-th
    /// sample, k = round(1/fraction)); 1 uses all. Range (0, 1].
    pub fisher_fraction: f64,
}

impl crate::config::Validate for TrpoConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        use crate::config::Bound::{Closed, Open};
        c.real("max_kl", self.max_kl, Open(0.0), Closed(1.0));
        c.real("cg_damping", self.cg_damping, Closed(0.0), Closed(1e6));
        c.count("cg_iters", self.cg_iters as u64, 1, 1000);
        c.count("line_search_steps", self.line_search_steps as u64, 1, 100);
        c.real("line_search_shrink", self.line_search_shrink, Open(0.0), Open(1.0));
        c.real("entropy_coef", self.entropy_coef, Closed(0.0), Closed(1.0));
        c.real("fisher_fraction", self.fisher_fraction, Open(0.0), Closed(1.0));
    }
}

impl Default for TrpoConfig {
    fn default() -> Self {
        Self {
            max_kl: 0.01,
            cg_damping: 0.1,
            cg_iters: 10,
            line_search_steps: 10,
            line_search_shrink: 0.5,
            entropy_coef: 0.0,
            fisher_fraction: 1.0,
        }
    }
}

/// What one update did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrpoStats {
    /// Mean KL(π_old ‖ π_new) of the accepted step (0 if none).
    pub kl: f64,
    /// Entropy of π_new.
    pub entropy: f64,
    /// Surrogate gain L(θ_new) − L(θ_old).
    pub improvement: f64,
    /// Line-search trial accepted (`None`: the policy was left unchanged).
    pub accepted_trial: Option<usize>,
}

/// One part of the batch with what the update keeps of it.
struct Part {
    rows: std::ops::Range<usize>,
    tape: Tape<f32>,
    scratch: Scratch<f32>,
    /// Means under π_old.
    mu_old: Vec<f32>,
    /// Rows used by Fisher-vector products and their tape.
    fisher_rows: Vec<usize>,
    fisher_tape: Tape<f32>,
}

/// The surrogate problem around π_old on one batch: its gradient, the
/// Fisher-vector product and the evaluation of candidates, each split over
/// the same parts of the batch.
pub struct Linearisation<'a> {
    old: GaussianPolicy,
    obs: &'a [f32],
    actions: &'a [f32],
    advantages: &'a [f64],
    parts: Vec<Part>,
    subsampled: bool,
    n_fisher: usize,
    inv_var: Vec<f32>,
}

impl<'a> Linearisation<'a> {
    /// Records π_old's forward pass on `obs` (`n × obs_dim`) in `threads`
    /// parts; `fisher_fraction` < 1 keeps every k-th row for the Fisher
    /// products.
    pub fn new(
        policy: &GaussianPolicy,
        obs: &'a [f32],
        actions: &'a [f32],
        advantages: &'a [f64],
        threads: usize,
        fisher_fraction: f64,
    ) -> Self {
        let n = advantages.len();
        let (d_obs, d_act) = (policy.obs_dim(), policy.act_dim());
        assert_eq!(obs.len(), n * d_obs, "observations are not n × obs_dim");
        assert_eq!(actions.len(), n * d_act, "actions are not n × act_dim");
        let stride = (1.0 / fisher_fraction.clamp(1e-6, 1.0)).round().max(1.0) as usize;
        let old = policy.clone();
        let inv_var = old.log_std().iter().map(|&l| (-2.0 * l).exp()).collect();
        let mut parts: Vec<Part> = split(n, threads)
            .into_iter()
            .map(|rows| Part {
                fisher_rows: rows.clone().filter(|i| i % stride == 0).collect(),
                rows,
                tape: Tape::default(),
                scratch: Scratch::default(),
                mu_old: Vec::new(),
                fisher_tape: Tape::default(),
            })
            .collect();
        let subsampled = stride > 1;
        par_map(&mut parts, |p| {
            old.forward(&obs[p.rows.start * d_obs..p.rows.end * d_obs], p.rows.len(), &mut p.tape);
            p.mu_old = p.tape.output().to_vec();
            if subsampled {
                let x: Vec<f32> = p.fisher_rows.iter().flat_map(|&i| obs[i * d_obs..(i + 1) * d_obs].iter().copied()).collect();
                old.forward(&x, p.fisher_rows.len(), &mut p.fisher_tape);
            }
        });
        let n_fisher = parts.iter().map(|p| p.fisher_rows.len()).sum();
        Self { old, obs, actions, advantages, parts, subsampled, n_fisher, inv_var }
    }

    /// ∇L at θ_old (where every ratio is 1):
    /// ∂L/∂μ_i = Â_i (a_i − μ_i)/σ² / N, ∂L/∂log σ = Σ_i Â_i ((a_i − μ_i)²/σ² − 1)/N + β.
    pub fn gradient(&mut self, entropy_coef: f64) -> Vec<f64> {
        let (old, actions, advantages, inv_var) = (&self.old, self.actions, self.advantages, &self.inv_var);
        let n = advantages.len() as f64;
        let d_act = old.act_dim();
        let grads = par_map(&mut self.parts, |p| {
            let mut dmu = vec![0.0f32; p.rows.len() * d_act];
            let mut dls = vec![0.0f64; d_act];
            for (k, i) in p.rows.clone().enumerate() {
                let adv = advantages[i] / n;
                for j in 0..d_act {
                    let diff = f64::from(actions[i * d_act + j]) - f64::from(p.mu_old[k * d_act + j]);
                    let iv = f64::from(inv_var[j]);
                    dmu[k * d_act + j] = (adv * diff * iv) as f32;
                    dls[j] += adv * (diff * diff * iv - 1.0);
                }
            }
            let dls32: Vec<f32> = dls.iter().map(|&x| x as f32).collect();
            let mut g = vec![0.0f32; old.n_params()];
            old.backward(&p.tape, &dmu, &dls32, &mut g, &mut p.scratch);
            g
        });
        let mut grad = sum_parts(&grads);
        for g in &mut grad[old.shape.n_params()..] {
            *g += entropy_coef;
        }
        grad
    }

    /// (F + c·I)·v, exact, over the Fisher rows.
    pub fn fvp(&mut self, v: &[f64], damping: f64) -> Vec<f64> {
        let old = &self.old;
        let n_mean = old.shape.n_params();
        let (d_act, subsampled, inv_var) = (old.act_dim(), self.subsampled, &self.inv_var);
        let scale = 1.0 / self.n_fisher as f32;
        let v32: Vec<f32> = v[..n_mean].iter().map(|&x| x as f32).collect();
        let outs = par_map(&mut self.parts, |p| {
            let tape = if subsampled { &p.fisher_tape } else { &p.tape };
            let mut jv = Vec::new();
            nn::jvp(&old.shape, old.mean_params(), tape, &v32, &mut jv, &mut p.scratch);
            for row in jv.chunks_exact_mut(d_act) {
                for (x, &iv) in row.iter_mut().zip(inv_var) {
                    *x *= iv * scale;
                }
            }
            let mut out = vec![0.0f32; n_mean];
            nn::backward(&old.shape, old.mean_params(), tape, &jv, &mut out, None, &mut p.scratch);
            out
        });
        let mut fv = sum_parts(&outs);
        fv.extend(v[n_mean..].iter().map(|&x| 2.0 * x));
        for (f, &x) in fv.iter_mut().zip(v) {
            *f += damping * x;
        }
        fv
    }

    /// `(L(candidate), mean KL(π_old ‖ candidate))`.
    pub fn evaluate(&mut self, candidate: &GaussianPolicy, entropy_coef: f64) -> (f64, f64) {
        let (obs, actions, advantages) = (self.obs, self.actions, self.advantages);
        let (d_obs, d_act) = (candidate.obs_dim(), candidate.act_dim());
        let log_std_old = self.old.log_std();
        let sums = par_map(&mut self.parts, |p| {
            let mut tape = Tape::default();
            candidate.forward(&obs[p.rows.start * d_obs..p.rows.end * d_obs], p.rows.len(), &mut tape);
            let (mut surr, mut kl_sum) = (0.0, 0.0);
            for (k, i) in p.rows.clone().enumerate() {
                let a = &actions[i * d_act..(i + 1) * d_act];
                let mu_new = &tape.output()[k * d_act..(k + 1) * d_act];
                let mu_old = &p.mu_old[k * d_act..(k + 1) * d_act];
                let ratio = (log_prob(a, mu_new, candidate.log_std()) - log_prob(a, mu_old, log_std_old)).exp();
                surr += ratio * advantages[i];
                kl_sum += kl(mu_old, log_std_old, mu_new, candidate.log_std());
            }
            (surr, kl_sum)
        });
        let n = advantages.len() as f64;
        let surrogate = sums.iter().map(|s| s.0).sum::<f64>() / n + entropy_coef * entropy(candidate.log_std());
        (surrogate, sums.iter().map(|s| s.1).sum::<f64>() / n)
    }
}

/// One TRPO update of `policy` on observations `obs` (`n × obs_dim`),
/// actions (`n × act_dim`) and advantages (length n, already
/// standardised if wanted), with the batch split over `threads`.
pub fn update(
    policy: &mut GaussianPolicy,
    obs: &[f32],
    actions: &[f32],
    advantages: &[f64],
    config: &TrpoConfig,
    threads: usize,
) -> TrpoStats {
    let mut lin = Linearisation::new(policy, obs, actions, advantages, threads, config.fisher_fraction);
    let grad = lin.gradient(config.entropy_coef);
    let step_dir = conjugate_gradient(|v| lin.fvp(v, config.cg_damping), &grad, config.cg_iters, 1e-10);
    let f_step = lin.fvp(&step_dir, config.cg_damping);
    let shs: f64 = step_dir.iter().zip(&f_step).map(|(a, b)| a * b).sum();
    let entropy_old = entropy(policy.log_std());
    let unchanged = TrpoStats { kl: 0.0, entropy: entropy_old, improvement: 0.0, accepted_trial: None };
    if !(shs > 0.0 && shs.is_finite()) {
        return unchanged;
    }
    // Scale to the boundary of the quadratic model: ½ sᵀF s = δ.
    let full_step: Vec<f64> = step_dir.iter().map(|x| x * (2.0 * config.max_kl / shs).sqrt()).collect();
    // At θ_old every ratio is exactly 1.
    let surrogate_old = advantages.iter().sum::<f64>() / advantages.len() as f64 + config.entropy_coef * entropy_old;
    let theta_old: Vec<f64> = policy.params.iter().map(|&p| f64::from(p)).collect();
    let mut candidate = policy.clone();
    for trial in 0..config.line_search_steps {
        let frac = config.line_search_shrink.powi(trial as i32);
        for ((p, &t), &s) in candidate.params.iter_mut().zip(&theta_old).zip(&full_step) {
            *p = (t + frac * s) as f32;
        }
        let (surrogate, mean_kl) = lin.evaluate(&candidate, config.entropy_coef);
        let improvement = surrogate - surrogate_old;
        if mean_kl <= config.max_kl && improvement > 0.0 && improvement.is_finite() {
            policy.params = candidate.params;
            return TrpoStats { kl: mean_kl, entropy: entropy(policy.log_std()), improvement, accepted_trial: Some(trial) };
        }
    }
    unchanged
}

/// Sums per-part vectors in part order, in f64.
fn sum_parts(parts: &[Vec<f32>]) -> Vec<f64> {
    let mut total = vec![0.0f64; parts.first().map_or(0, Vec::len)];
    for p in parts {
        for (t, &x) in total.iter_mut().zip(p) {
            *t += f64::from(x);
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::RngExt;

    fn problem(n: usize) -> (GaussianPolicy, Vec<f32>, Vec<f32>, Vec<f64>) {
        let mut g = rng::from_seed(4);
        let policy = GaussianPolicy::new(3, &[6, 5], 2, -0.3, &mut g);
        let obs: Vec<f32> = (0..n * 3).map(|_| g.random::<f32>() * 2.0 - 1.0).collect();
        let actions: Vec<f32> = (0..n * 2).map(|_| g.random::<f32>() * 2.0 - 1.0).collect();
        let adv: Vec<f64> = (0..n).map(|_| g.random::<f64>() * 2.0 - 1.0).collect();
        (policy, obs, actions, adv)
    }

    /// Mean KL(π_θ₀ ‖ π_θ) and the surrogate as f64 functions of θ, for
    /// finite differences.
    fn mean_kl_and_surrogate(p0: &GaussianPolicy, theta: &[f64], obs: &[f32], actions: &[f32], adv: &[f64]) -> (f64, f64) {
        let n = adv.len();
        let shape = &p0.shape;
        let nm = shape.n_params();
        let o64: Vec<f64> = obs.iter().map(|&x| f64::from(x)).collect();
        let t0: Vec<f64> = p0.params.iter().map(|&x| f64::from(x)).collect();
        let (mut tape0, mut tape1) = (Tape::default(), Tape::default());
        nn::forward(shape, &t0[..nm], &o64, n, &mut tape0);
        nn::forward(shape, &theta[..nm], &o64, n, &mut tape1);
        let d = p0.act_dim();
        let (ls0, ls1) = (&t0[nm..], &theta[nm..]);
        let (mut kl_sum, mut surr) = (0.0, 0.0);
        for i in 0..n {
            for j in 0..d {
                let (m0, m1) = (tape0.output()[i * d + j], tape1.output()[i * d + j]);
                let (v0, v1) = ((2.0 * ls0[j]).exp(), (2.0 * ls1[j]).exp());
                kl_sum += ls1[j] - ls0[j] + (v0 + (m0 - m1).powi(2)) / (2.0 * v1) - 0.5;
            }
            let lp = |m: &[f64], ls: &[f64]| -> f64 {
                (0..d)
                    .map(|j| {
                        let z = (f64::from(actions[i * d + j]) - m[j]) / ls[j].exp();
                        -0.5 * z * z - ls[j]
                    })
                    .sum()
            };
            let ratio = (lp(&tape1.output()[i * d..(i + 1) * d], ls1) - lp(&tape0.output()[i * d..(i + 1) * d], ls0)).exp();
            surr += ratio * adv[i];
        }
        (kl_sum / n as f64, surr / n as f64)
    }

    #[test]
    fn fisher_vector_product_matches_the_kl_hessian() {
        let (policy, obs, actions, adv) = problem(40);
        let theta0: Vec<f64> = policy.params.iter().map(|&x| f64::from(x)).collect();
        let np = theta0.len();
        let mut g = rng::from_seed(9);
        let mut lin = Linearisation::new(&policy, &obs, &actions, &adv, 3, 1.0);
        // The KL is 0 with zero gradient at θ₀, so along a direction u its
        // Hessian form is uᵀHu = (KL(θ₀+hu) + KL(θ₀−hu))/h² + O(h²); the
        // polarisation identity gives vᵀHw from three such forms.
        let h = 1e-2;
        let kl_form = |u: &[f64]| {
            let at = |s: f64| -> f64 {
                let t: Vec<f64> = theta0.iter().zip(u).map(|(t, u)| t + s * u).collect();
                mean_kl_and_surrogate(&policy, &t, &obs, &actions, &adv).0
            };
            (at(h) + at(-h)) / (h * h)
        };
        for _ in 0..3 {
            let v: Vec<f64> = (0..np).map(|_| g.random::<f64>() - 0.5).collect();
            let w: Vec<f64> = (0..np).map(|_| g.random::<f64>() - 0.5).collect();
            let sum: Vec<f64> = v.iter().zip(&w).map(|(a, b)| a + b).collect();
            let vhw = 0.5 * (kl_form(&sum) - kl_form(&v) - kl_form(&w));
            let fw = lin.fvp(&w, 0.0);
            let vfw: f64 = v.iter().zip(&fw).map(|(a, b)| a * b).sum();
            assert!((vfw - vhw).abs() < 1e-3 * (vhw.abs() + kl_form(&v)), "vᵀFw {vfw} vs vᵀHw {vhw}");
            // Damping adds c·w.
            let fw_damped = lin.fvp(&w, 0.1);
            assert!(fw_damped.iter().zip(&fw).zip(&w).all(|((d, f), w)| (d - f - 0.1 * w).abs() < 1e-9));
        }
    }

    #[test]
    fn surrogate_gradient_and_evaluation_match_finite_differences() {
        let (policy, obs, actions, adv) = problem(30);
        let theta0: Vec<f64> = policy.params.iter().map(|&x| f64::from(x)).collect();
        let mut lin = Linearisation::new(&policy, &obs, &actions, &adv, 2, 1.0);
        let beta = 0.05;
        let grad = lin.gradient(beta);
        let d = policy.act_dim();
        let surrogate = |t: &[f64]| {
            let ls: Vec<f32> = t[t.len() - d..].iter().map(|&x| x as f32).collect();
            mean_kl_and_surrogate(&policy, t, &obs, &actions, &adv).1 + beta * entropy(&ls)
        };
        let h = 1e-5;
        for i in (0..theta0.len()).step_by(7).chain(theta0.len() - d..theta0.len()) {
            let (mut a, mut b) = (theta0.clone(), theta0.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (surrogate(&a) - surrogate(&b)) / (2.0 * h);
            assert!((fd - grad[i]).abs() < 1e-4 * (1.0 + fd.abs()), "param {i}: {fd} vs {}", grad[i]);
        }
        // evaluate() agrees with the f64 reference at another point.
        let mut cand = policy.clone();
        for (k, p) in cand.params.iter_mut().enumerate() {
            *p += 0.01 * ((k % 5) as f32 - 2.0);
        }
        let t: Vec<f64> = cand.params.iter().map(|&x| f64::from(x)).collect();
        let (kl_ref, surr_ref) = mean_kl_and_surrogate(&policy, &t, &obs, &actions, &adv);
        let (surr, kl_got) = lin.evaluate(&cand, 0.0);
        assert!((surr - surr_ref).abs() < 1e-5 && (kl_got - kl_ref).abs() < 1e-6, "{surr} {surr_ref} {kl_got} {kl_ref}");
    }

    #[test]
    fn update_respects_the_kl_bound_and_improves_the_surrogate() {
        let (mut policy, obs, actions, adv) = problem(200);
        let before = policy.clone();
        let stats = update(&mut policy, &obs, &actions, &adv, &TrpoConfig::default(), 2);
        let trial = stats.accepted_trial.expect("a step is accepted");
        assert!(stats.kl <= 0.01 && stats.kl > 0.0, "{stats:?}");
        assert!(stats.improvement > 0.0);
        let theta: Vec<f64> = policy.params.iter().map(|&x| f64::from(x)).collect();
        let (kl_check, _) = mean_kl_and_surrogate(&before, &theta, &obs, &actions, &adv);
        assert!((kl_check - stats.kl).abs() < 1e-5, "{kl_check} vs {}", stats.kl);
        assert!(trial < 10);
    }

    #[test]
    fn thread_count_changes_no_decision_of_consequence() {
        // Sums over parts round differently, so parameters may differ in the
        // last bits; the accepted trial and the KL must agree closely.
        let (policy, obs, actions, adv) = problem(301);
        let (mut a, mut b) = (policy.clone(), policy.clone());
        let sa = update(&mut a, &obs, &actions, &adv, &TrpoConfig::default(), 1);
        let sb = update(&mut b, &obs, &actions, &adv, &TrpoConfig::default(), 3);
        assert_eq!(sa.accepted_trial, sb.accepted_trial);
        assert!((sa.kl - sb.kl).abs() < 1e-6);
        // Same thread count, same numbers, bit for bit.
        let mut c = policy.clone();
        let sc = update(&mut c, &obs, &actions, &adv, &TrpoConfig::default(), 3);
        assert_eq!(sc, sb);
        assert_eq!(c.params, b.params);
    }
}
