//! DWBC (Xu et al., ICML 2022, *Discriminator-Weighted Offline Imitation
//! Learning from Suboptimal Demonstrations*): a discriminator d(s, a,
//! log π(a|s)) trained positive-unlabelled on D_E against the union D_O,
//! and BC weighted with it. The losses are those of the authors' code
//! (`algos/DWBC.py`, setting 2 with `--pu_learning`), which the paper's
//! eq. 8 and 9 are the simplified form of.

use super::sigmoid;

/// DWBC's settings: those of the authors' last published code (commit
/// a1e9d8a of `ryanxhr/DWBC`, whose `run_dwbc.sh` the README names as the
/// paper's): α = 7.5, η = 0.5, log π rescaled to [0, 1], one
/// discriminator step every 100 policy steps, Adam 10⁻⁴ (policy L2
/// 5·10⁻³, [`super::OfflineConfig::paper`]). An earlier version of that
/// code (α = 10, a discriminator step every step, raw log π, Adam
/// 3·10⁻⁴) is `alpha = 10, normalize_log_pi = false, disc_every = 1` with
/// those learning rates.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DwbcConfig {
    /// α, the weight of the plain BC term on D_E (paper eq. 9; code 7.5).
    /// At least 1 + η/(d(1 − d)) at d's clip end farthest from 1/2 (6.56 at
    /// the defaults), so that no expert row's weight is negative.
    pub alpha: f64,
    /// η, the class prior of expert data in the unlabelled set (eq. 8; 0.5).
    /// Range [0, 1).
    pub eta: f64,
    /// d is clipped to [d_min, d_max] (code: 0.1).
    pub d_min: f64,
    /// Upper clip of d (code: 0.9).
    pub d_max: f64,
    /// Union rows with d below this get weight 0 (code: 0.5).
    pub union_threshold: f64,
    /// The discriminator's log π(a|s) input is clipped below at this.
    pub log_pi_min: f64,
    /// The upper clip of that input.
    pub log_pi_max: f64,
    /// Rescale the clipped log π to [0, 1], (log π − log_pi_min) /
    /// (log_pi_max − log_pi_min), before the discriminator sees it.
    pub normalize_log_pi: bool,
    /// The discriminator takes one Adam step every this many gradient
    /// steps of the policy (the code's `d_update_num`).
    pub disc_every: u64,
}

impl Default for DwbcConfig {
    fn default() -> Self {
        Self {
            alpha: 7.5,
            eta: 0.5,
            d_min: 0.1,
            d_max: 0.9,
            union_threshold: 0.5,
            log_pi_min: -20.0,
            log_pi_max: 10.0,
            normalize_log_pi: true,
            disc_every: 100,
        }
    }
}

impl crate::config::Validate for DwbcConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        use crate::config::Bound::{Closed, Open};
        c.real("alpha", self.alpha, Open(f64::NEG_INFINITY), Open(f64::INFINITY));
        // A prior: the share of D_O's rows that are expert.
        c.real("eta", self.eta, Closed(0.0), Open(1.0));
        c.real("d_min", self.d_min, Open(0.0), Open(1.0));
        c.real("d_max", self.d_max, Open(0.0), Open(1.0));
        c.require("d_max", self.d_max, self.d_max > self.d_min, &format!("greater than d_min ({})", self.d_min));
        // An expert row's weight α − 1 − η/(d(1 − d)) is least at the clip's
        // end farthest from 1/2; below 0 there, the policy loss rewards a
        // lower likelihood of those rows and has no minimum.
        let least = self.alpha - 1.0 - self.eta / (self.d_min * (1.0 - self.d_min)).min(self.d_max * (1.0 - self.d_max));
        if self.alpha.is_finite() && (0.0..1.0).contains(&self.eta) && self.d_min > 0.0 && self.d_max < 1.0 {
            c.require(
                "alpha",
                self.alpha,
                least >= 0.0,
                &format!(
                    "at least 1 + η/(d(1 − d)) = {:.4} at d = {} (d's clip [{}, {}], η = {}), else an expert row's policy weight is negative",
                    self.alpha - least,
                    if self.d_min * (1.0 - self.d_min) <= self.d_max * (1.0 - self.d_max) { self.d_min } else { self.d_max },
                    self.d_min,
                    self.d_max,
                    self.eta
                ),
            );
        }
        c.real("union_threshold", self.union_threshold, Closed(0.0), Open(1.0));
        c.real("log_pi_min", self.log_pi_min, Open(f64::NEG_INFINITY), Open(f64::INFINITY));
        c.real("log_pi_max", self.log_pi_max, Open(f64::NEG_INFINITY), Open(f64::INFINITY));
        c.require(
            "log_pi_max",
            self.log_pi_max,
            self.log_pi_max > self.log_pi_min,
            &format!("greater than log_pi_min ({})", self.log_pi_min),
        );
        c.count("disc_every", self.disc_every, 1, crate::config::MAX_ITERATIONS);
    }
}

/// d = clip(σ(logit), d_min, d_max), and whether the clip is inactive (the
/// gradient passes).
fn clipped(logit: f64, c: &DwbcConfig) -> (f64, bool) {
    let s = sigmoid(logit);
    (s.clamp(c.d_min, c.d_max), s > c.d_min && s < c.d_max)
}

/// The positive-unlabelled discriminator loss on the logits of an expert
/// minibatch and a union minibatch (eq. 8 as coded):
/// L_d = η·mean_E(−log d + log(1 − d)) + mean_O(−log(1 − d)),
/// with its gradients with respect to each logit. Returns
/// `(L_d, ∂L/∂logit_E, ∂L/∂logit_O)`.
pub fn disc_loss(logits_e: &[f64], logits_o: &[f64], c: &DwbcConfig) -> (f64, Vec<f64>, Vec<f64>) {
    let (ne, no) = (logits_e.len() as f64, logits_o.len() as f64);
    let mut loss = 0.0;
    // d/dx (−log σ + log(1 − σ)) = −1; d/dx (−log(1 − σ)) = σ.
    let ge = logits_e
        .iter()
        .map(|&x| {
            let (d, pass) = clipped(x, c);
            loss += c.eta * (-d.ln() + (1.0 - d).ln()) / ne;
            if pass { -c.eta / ne } else { 0.0 }
        })
        .collect();
    let go = logits_o
        .iter()
        .map(|&x| {
            let (d, pass) = clipped(x, c);
            loss += -(1.0 - d).ln() / no;
            if pass { d / no } else { 0.0 }
        })
        .collect();
    (loss, ge, go)
}

/// The policy's per-row weights from the (clipped) discriminator outputs
/// d_E on the expert minibatch and d_O on the union minibatch (eq. 9 as
/// coded): the loss is mean_E(w_E·(−log π)) + mean_O(w_O·(−log π)) with
/// w_E = α − 1 − η/(d_E(1 − d_E)) and w_O = d'/(1 − d'), d' = 0 where
/// d_O < the threshold, else d_O.
pub fn policy_weights(d_e: &[f64], d_o: &[f64], c: &DwbcConfig) -> (Vec<f64>, Vec<f64>) {
    let we = d_e.iter().map(|&d| c.alpha - 1.0 - c.eta / (d * (1.0 - d))).collect();
    let wo = d_o
        .iter()
        .map(|&d| {
            let d = if d < c.union_threshold { 0.0 } else { d };
            1.0 / (1.0 - d) - 1.0
        })
        .collect();
    (we, wo)
}

/// The clipped discriminator outputs of `logits`.
pub fn outputs(logits: &[f64], c: &DwbcConfig) -> Vec<f64> {
    logits.iter().map(|&x| clipped(x, c).0).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discriminator_loss_by_hand_and_by_finite_differences() {
        let c = DwbcConfig::default();
        let (le, lo) = (vec![0.3, -1.0, 4.0], vec![0.5, -3.0]);
        let (loss, ge, go) = disc_loss(&le, &lo, &c);
        // By hand: σ(0.3) = 0.574443, σ(−1) = 0.268941, σ(4) = 0.982014 → 0.9;
        // σ(0.5) = 0.622459, σ(−3) = 0.047426 → 0.1.
        let pu = |d: f64| -f64::ln(d) + f64::ln(1.0 - d);
        let want = 0.5 * (pu(0.574_442_516_811_659_9) + pu(0.268_941_421_369_995_1) + pu(0.9)) / 3.0
            + (-(1.0f64 - 0.622_459_331_201_854_6).ln() - (1.0f64 - 0.1).ln()) / 2.0;
        assert!((loss - want).abs() < 1e-12, "{loss} vs {want}");
        let h = 1e-6;
        for (i, g) in ge.iter().enumerate() {
            let (mut a, mut b) = (le.clone(), le.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (disc_loss(&a, &lo, &c).0 - disc_loss(&b, &lo, &c).0) / (2.0 * h);
            assert!((fd - g).abs() < 1e-7, "e {i}: {fd} vs {g}");
        }
        for (i, g) in go.iter().enumerate() {
            let (mut a, mut b) = (lo.clone(), lo.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (disc_loss(&le, &a, &c).0 - disc_loss(&le, &b, &c).0) / (2.0 * h);
            assert!((fd - g).abs() < 1e-7, "o {i}: {fd} vs {g}");
        }
        // The clipped rows pass no gradient.
        assert_eq!((ge[2], go[1]), (0.0, 0.0));
    }

    #[test]
    fn settings_that_make_an_expert_weight_negative_are_refused() {
        use crate::config::Validate;
        let problems = |c: DwbcConfig| c.validate().err().map(|e| e.problems).unwrap_or_default();
        assert!(problems(DwbcConfig::default()).is_empty());
        // The least weight at the defaults: 6.5 − 0.5/0.09 = 0.944; α = 6.6 is
        // the boundary's other side (1 + 0.5/0.09 = 6.556 needed).
        assert!(problems(DwbcConfig { alpha: 6.6, ..Default::default() }).is_empty());
        let p = problems(DwbcConfig { alpha: 6.5, ..Default::default() });
        assert!(p.len() == 1 && p[0].starts_with("`alpha` = 6.5: must be at least 1 + η/(d(1 − d)) = 6.5556 at d = 0.9"), "{p:?}");
        let p = problems(DwbcConfig { eta: 1000.0, ..Default::default() });
        assert!(p.len() == 1 && p[0].contains("`eta` = 1000"), "{p:?}");
        // An asymmetric clip: its end farthest from 1/2 counts.
        let p = problems(DwbcConfig { d_min: 0.4, d_max: 0.99, alpha: 10.0, ..Default::default() });
        assert!(p.len() == 1 && p[0].contains("at d = 0.99"), "{p:?}");
    }

    #[test]
    fn policy_weights_by_hand() {
        let c = DwbcConfig::default();
        let (we, wo) = policy_weights(&[0.5, 0.9], &[0.4, 0.5, 0.8], &c);
        // 7.5 − 1 − 0.5/0.25 = 4.5; 7.5 − 1 − 0.5/0.09.
        assert_eq!(we[0], 4.5);
        assert!((we[1] - (6.5 - 0.5 / 0.09)).abs() < 1e-12);
        // Below the threshold: 0; else d/(1 − d).
        assert_eq!(wo[0], 0.0);
        assert!((wo[1] - 1.0).abs() < 1e-12 && (wo[2] - 4.0).abs() < 1e-12, "{wo:?}");
    }
}
