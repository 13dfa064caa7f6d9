//! The expert-vs-union cost network of ISW-BC and DemoDICE: a logistic
//! classifier c(s, a) of D_E (label 1) against the union D_U (label 0),
//! trained with the minimax GAN loss and a gradient penalty on the
//! transformed cost (both papers' code, `tfgan minimax_discriminator_loss`).

use super::critic::cost_transform;
use super::sigmoid;

/// −log σ(x), stably.
fn softplus_neg(x: f64) -> f64 {
    if x > 0.0 { (-x).exp().ln_1p() } else { -x + x.exp().ln_1p() }
}

/// The minimax loss on the logits of an expert and a union minibatch,
/// L = mean_E(−log σ(c)) + mean_U(−log(1 − σ(c))), with its gradients
/// `(L, ∂L/∂c_E, ∂L/∂c_U)`. At the optimum σ(c) = ρ_E / (ρ_E + ρ_U).
pub fn minimax_loss(logits_e: &[f64], logits_u: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let (ne, nu) = (logits_e.len() as f64, logits_u.len() as f64);
    let mut loss = 0.0;
    let ge = logits_e
        .iter()
        .map(|&x| {
            loss += softplus_neg(x) / ne;
            -(1.0 - sigmoid(x)) / ne
        })
        .collect();
    let gu = logits_u
        .iter()
        .map(|&x| {
            loss += softplus_neg(-x) / nu;
            sigmoid(x) / nu
        })
        .collect();
    (loss, ge, gu)
}

/// The importance weight of a union row from its logit:
/// exp(−s(c)) = 1/(1/(σ(c) + ε₂) − 1 + ε₂) ≈ σ/(1 − σ) = ρ_E/ρ_U (ISW-BC's
/// code, version v1, as DemoDICE's reward; the ε₂ bound it to [~10⁻³, ~10⁶]).
pub fn weight(logit: f64) -> f64 {
    (-cost_transform(logit).0).exp()
}

/// [`weight`] as a function of the probability p = σ(c), for a
/// discriminator fixed to given outputs (p = 1 on expert rows, 0 on
/// non-expert rows in the invariant tests).
pub fn weight_of_probability(p: f64) -> f64 {
    1.0 / (1.0 / (p + super::critic::EPS2) - 1.0 + super::critic::EPS2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimax_loss_by_hand_and_by_finite_differences() {
        let (le, lu) = (vec![0.0, 2.0], vec![-1.0, 0.5, 30.0]);
        let (loss, ge, gu) = minimax_loss(&le, &lu);
        let want = (2f64.ln() + (1.0 + (-2f64).exp()).ln()) / 2.0
            + ((1.0 + (-1f64).exp()).ln() + (1.0 + 0.5f64.exp()).ln() + (1.0 + 30f64.exp()).ln()) / 3.0;
        assert!((loss - want).abs() < 1e-12, "{loss} vs {want}");
        let h = 1e-6;
        for i in 0..2 {
            let (mut a, mut b) = (le.clone(), le.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (minimax_loss(&a, &lu).0 - minimax_loss(&b, &lu).0) / (2.0 * h);
            assert!((fd - ge[i]).abs() < 1e-7);
        }
        for i in 0..3 {
            let (mut a, mut b) = (lu.clone(), lu.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (minimax_loss(&le, &a).0 - minimax_loss(&le, &b).0) / (2.0 * h);
            assert!((fd - gu[i]).abs() < 1e-7);
        }
    }

    #[test]
    fn weights_are_the_density_ratio_bounded_by_eps2() {
        // σ = ½: 1/(1/0.501 − 1 + 0.001) ≈ 1.
        assert!((weight(0.0) - 1.0 / (1.0 / 0.501 - 0.999)).abs() < 1e-12);
        assert!((weight(2.0) - sigmoid(2.0) / (1.0 - sigmoid(2.0))).abs() < 0.02);
        assert!((weight(1.3) - weight_of_probability(sigmoid(1.3))).abs() < 1e-9);
        // The labels: 1/(1/1.001 − 0.999) ≈ 1.001·10⁶ and 1/999.001.
        assert!((weight_of_probability(1.0) - 1.0 / (1.0 / 1.001 - 0.999)).abs() < 1e-3);
        assert!((weight_of_probability(0.0) - 1.0 / 999.001).abs() < 1e-15);
    }
}
