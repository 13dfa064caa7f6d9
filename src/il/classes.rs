//! The softmax over (expert, non-expert sets, agent) of Appendix D, as
//! pure functions of the network outputs.
//!
//! With f ≡ 0 and network outputs o = (g_1, …, g_m, h), class c has logit
//! ℓ_E = 0, ℓ_{N_j} = g_j, ℓ_A = h and prior weight w_E = 1, w_{N_j} = λ_j,
//! w_A = 1: P(c | s, a) = w_c e^{ℓ_c} / Z with Z = Σ_c w_c e^{ℓ_c}
//! (eq. 4, F = 1/Z, G = λe^g/Z, H = e^h/Z). A class of weight 0 is absent:
//! it does not enter Z, and it contributes nothing, not even a zero, to any
//! sum, so λ = 0 reproduces GAIL's numbers bit for bit. Everything goes
//! through log-sum-exp: no logit, however large, gives inf or NaN.

/// Which class a sample is labelled with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// Expert demonstrations (logit f ≡ 0).
    Expert,
    /// Non-expert set j (logit g_j = output j).
    NonExpert(usize),
    /// The agent's samples (logit h = the last output).
    Agent,
}

/// `t_c = log w_c + ℓ_c` for the present classes, in the order expert,
/// non-experts (those with weight > 0), agent; with the index of each in
/// the output vector (`None` for the expert's constant logit).
fn terms(outputs: &[f64], weights: &[f64], buf: &mut Vec<(Option<usize>, f64)>) {
    let m = outputs.len() - 1;
    debug_assert_eq!(weights.len(), m, "one weight per non-expert output");
    buf.clear();
    buf.push((None, 0.0));
    for (j, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            buf.push((Some(j), w.ln() + outputs[j]));
        }
    }
    buf.push((Some(m), outputs[m]));
}

fn log_sum_exp(t: &[(Option<usize>, f64)]) -> f64 {
    let max = t.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
    let sum: f64 = t.iter().map(|x| (x.1 - max).exp()).sum();
    max + sum.ln()
}

/// log P(class | outputs) under non-expert class weights `weights`
/// (−∞ for an absent class).
pub fn log_posterior(outputs: &[f64], weights: &[f64], class: Class) -> f64 {
    debug_assert!(!matches!(class, Class::NonExpert(j) if j + 1 >= outputs.len()), "no output for {class:?}");
    let mut t = Vec::with_capacity(outputs.len() + 1);
    terms(outputs, weights, &mut t);
    let lse = log_sum_exp(&t);
    let m = outputs.len() - 1;
    let idx = match class {
        Class::Expert => None,
        Class::NonExpert(j) => Some(j),
        Class::Agent => Some(m),
    };
    t.iter().find(|x| x.0 == idx).map_or(f64::NEG_INFINITY, |x| x.1 - lse)
}

/// The posteriors of every class: `[P_E, P_{N_1}, …, P_{N_m}, P_A]`
/// (0 for absent classes).
pub fn posteriors(outputs: &[f64], weights: &[f64]) -> Vec<f64> {
    let m = outputs.len() - 1;
    let mut t = Vec::with_capacity(m + 2);
    terms(outputs, weights, &mut t);
    let lse = log_sum_exp(&t);
    let mut p = vec![0.0; m + 2];
    for &(idx, v) in &t {
        let slot = match idx {
            None => 0,
            Some(j) => j + 1,
        };
        p[slot] = (v - lse).exp();
    }
    p
}

/// −log P(class | outputs) and its gradient with respect to the outputs,
/// added into `grad` scaled by `scale`: ∂/∂o_k = P_k − [k = class] for the
/// present classes (the expert's logit is constant, so it has no output).
/// Returns the loss.
pub fn nll_and_grad(outputs: &[f64], weights: &[f64], class: Class, scale: f64, grad: &mut [f64]) -> f64 {
    debug_assert!(!matches!(class, Class::NonExpert(j) if j + 1 >= outputs.len()), "no output for {class:?}");
    let m = outputs.len() - 1;
    let mut t = Vec::with_capacity(m + 2);
    terms(outputs, weights, &mut t);
    let lse = log_sum_exp(&t);
    let target = match class {
        Class::Expert => None,
        Class::NonExpert(j) => Some(j),
        Class::Agent => Some(m),
    };
    let mut loss = f64::INFINITY;
    for &(idx, v) in &t {
        let log_p = v - lse;
        if idx == target {
            loss = -log_p;
        }
        if let Some(k) = idx {
            let indicator = if idx == target { 1.0 } else { 0.0 };
            grad[k] += scale * (log_p.exp() - indicator);
        }
    }
    loss
}

/// The policy's reward r = −log(e^h / (e^0 + Σ_j ω_j e^{g_j} + e^h))
/// (eq. 8 with all ω_j = 0, eq. 9 for MM-GAIL); always finite and ≥ 0.
pub fn reward(outputs: &[f64], omegas: &[f64]) -> f64 {
    -log_posterior(outputs, omegas, Class::Agent)
}

/// −log P(class | class ∈ {E, A}), the expert-vs-agent log-loss of one row
/// whatever the non-expert classes (section 4.2's "classification
/// accuracy", GAIL's D for GAIL): with f ≡ 0 the expert's two-class
/// posterior is F / (F + H) = 1 / (1 + e^h) = σ(−h), so the loss is
/// softplus(h) for an expert row and softplus(−h) for an agent row.
///
/// # Panics
/// (In debug builds) for a non-expert class.
pub fn expert_vs_agent_nll(outputs: &[f64], class: Class) -> f64 {
    let h = outputs[outputs.len() - 1];
    let x = match class {
        Class::Expert => h,
        Class::Agent => -h,
        Class::NonExpert(_) => {
            debug_assert!(false, "two classes only");
            f64::NAN
        }
    };
    // softplus(x) = log(1 + e^x) without overflow.
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expert_vs_agent_loss_is_the_two_class_posterior() {
        // h = ln 3, g = ln 2 with λ = 0.5: F = 0.2, H = 0.6, F / (F + H) = 0.25.
        let o = [2f64.ln(), 3f64.ln()];
        assert!((expert_vs_agent_nll(&o, Class::Expert) - -(0.25f64.ln())).abs() < 1e-15);
        assert!((expert_vs_agent_nll(&o, Class::Agent) - -(0.75f64.ln())).abs() < 1e-15);
        // The non-expert logit does not enter.
        assert_eq!(expert_vs_agent_nll(&[50.0, 3f64.ln()], Class::Agent), expert_vs_agent_nll(&o, Class::Agent));
        // Large logits stay finite: softplus(800) = 800.
        assert_eq!(expert_vs_agent_nll(&[0.0, 800.0], Class::Expert), 800.0);
        assert!(expert_vs_agent_nll(&[0.0, 800.0], Class::Agent) < 1e-300);
    }

    #[test]
    fn posteriors_match_hand_computation() {
        // g = ln 2, h = ln 3, λ = 0.5: Z = 1 + 0.5·2 + 3 = 5.
        let o = [2f64.ln(), 3f64.ln()];
        let p = posteriors(&o, &[0.5]);
        for (a, b) in p.iter().zip([0.2, 0.2, 0.6]) {
            assert!((a - b).abs() < 1e-15, "{p:?}");
        }
        assert!((log_posterior(&o, &[0.5], Class::NonExpert(0)) - 0.2f64.ln()).abs() < 1e-15);
        // λ = 0: binary F vs H, Z = 1 + 3.
        let p0 = posteriors(&o, &[0.0]);
        assert_eq!(p0[1], 0.0);
        assert!((p0[0] - 0.25).abs() < 1e-15 && (p0[2] - 0.75).abs() < 1e-15);
        assert_eq!(log_posterior(&o, &[0.0], Class::NonExpert(0)), f64::NEG_INFINITY);
    }

    #[test]
    fn rewards_match_hand_computation() {
        let o = [2f64.ln(), 3f64.ln()];
        // GAIL / M-GAIL: r = −log(3 / (1 + 3)).
        assert!((reward(&o, &[0.0]) - (4.0f64 / 3.0).ln()).abs() < 1e-15);
        // MM-GAIL, ω = 0.25: r = −log(3 / (1 + 0.5 + 3)).
        assert!((reward(&o, &[0.25]) - (4.5f64 / 3.0).ln()).abs() < 1e-15);
    }

    #[test]
    fn huge_logits_stay_finite() {
        for o in [[100.0, -100.0], [-100.0, 100.0], [1e6, 1e6], [-1e6, -1e6], [0.0, 1000.0]] {
            for w in [0.0, 0.01, 0.5, 1.0] {
                let p = posteriors(&o, &[w]);
                assert!(p.iter().all(|x| x.is_finite() && *x >= 0.0), "{o:?} {w}: {p:?}");
                // Logits of 1e6 carry ~1e-10 of absolute rounding.
                assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{o:?} {w}: {p:?}");
                for c in [Class::Expert, Class::Agent] {
                    let mut g = [0.0; 2];
                    let l = nll_and_grad(&o, &[w], c, 1.0, &mut g);
                    assert!(l.is_finite() && g.iter().all(|x| x.is_finite()), "{o:?} {w} {c:?}");
                }
                let r = reward(&o, &[w]);
                assert!(r.is_finite() && r >= 0.0, "{o:?}: {r}");
            }
        }
        // h = −100: the agent's samples look expert, the reward is ≈ 100.
        assert!((reward(&[0.0, -100.0], &[0.0]) - 100.0).abs() < 1e-9);
        // h = +100: the exact reward log(1 + e^{−100}) ≈ 4e-44 rounds to 0.
        let r = reward(&[0.0, 100.0], &[0.0]);
        assert!((0.0..1e-40).contains(&r), "{r}");
    }

    #[test]
    fn gradients_match_finite_differences() {
        let o = [0.3, -0.7, 1.1];
        let w = [0.5, 0.2];
        for class in [Class::Expert, Class::NonExpert(0), Class::NonExpert(1), Class::Agent] {
            let mut g = [0.0; 3];
            nll_and_grad(&o, &w, class, 2.0, &mut g);
            for k in 0..3 {
                let h = 1e-6;
                let (mut a, mut b) = (o, o);
                a[k] += h;
                b[k] -= h;
                let fd = 2.0 * (-log_posterior(&a, &w, class) + log_posterior(&b, &w, class)) / (2.0 * h);
                assert!((fd - g[k]).abs() < 1e-8, "{class:?} output {k}: {fd} vs {}", g[k]);
            }
        }
    }

    #[test]
    fn weight_zero_is_exactly_the_binary_case() {
        // Same outputs, λ = 0 versus no non-expert weight at all: identical bits.
        let o = [0.37, -1.25];
        let mut g1 = [0.0; 2];
        let mut g2 = [0.0; 2];
        let l1 = nll_and_grad(&o, &[0.0], Class::Agent, 0.5, &mut g1);
        let l2 = -(o[1] - (1.0f64 + o[1].exp()).ln());
        nll_and_grad(&o, &[0.0], Class::Agent, 0.5, &mut g2);
        assert_eq!(l1.to_bits(), (-log_posterior(&o, &[0.0], Class::Agent)).to_bits());
        assert!((l1 - l2).abs() < 1e-15);
        assert_eq!(g1[0], 0.0, "an absent class gets no gradient");
        assert_eq!(g1, g2);
    }
}
