//! The invariants: with the discriminator fixed to the true set
//! labels (expert 1, non-expert 0) and the papers' weight clipping, DWBC's
//! and ISW-BC's policy updates are BC on the expert rows, up to the
//! clipped weights; BC-all on D_E alone is BC.

use super::nll::weighted_nll;
use super::{cost, dwbc};
use crate::nn::{Adam, AdamConfig};
use crate::rl::GaussianPolicy;
use crate::rng;
use rand::RngExt;

/// B rows of 3-d observations and 1-d actions; `expert[i]` says which
/// rows are expert rows (the rest non-expert).
fn rows(b: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut r = rng::from_seed(seed);
    let obs = (0..3 * b).map(|_| r.random::<f32>() * 2.0 - 1.0).collect();
    let act = (0..b).map(|_| r.random::<f32>() * 4.0 - 2.0).collect();
    (obs, act)
}

fn grad(p: &GaussianPolicy, obs: &[f32], act: &[f32], coef: &[f64]) -> Vec<f32> {
    let mut g = vec![0.0; p.n_params()];
    weighted_nll(p, obs, act, coef, &mut g);
    g
}

fn select(obs: &[f32], act: &[f32], keep: &[bool]) -> (Vec<f32>, Vec<f32>) {
    let o = obs.chunks(3).zip(keep).filter(|(_, k)| **k).flat_map(|(r, _)| r.to_vec()).collect();
    let a = act.iter().zip(keep).filter(|(_, k)| **k).map(|(a, _)| *a).collect();
    (o, a)
}

fn close(a: &[f32], b: &[f32], tol: f32) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol * (1.0 + x.abs().max(y.abs())), "component {i}: {x} vs {y}");
    }
}

/// The first Adam step along `g` (Adam is invariant to a positive scale of
/// the gradient, up to ε).
fn adam_step(p: &GaussianPolicy, g: &[f32]) -> Vec<f32> {
    let mut q = p.params.clone();
    Adam::<f32>::new(AdamConfig::default(), q.len()).step(&mut q, g);
    q
}

#[test]
fn dwbc_with_the_true_labels_is_bc_on_the_expert_rows() {
    let c = dwbc::DwbcConfig::default();
    let p = GaussianPolicy::new(3, &[8], 1, -0.2, &mut rng::from_seed(1));
    let b = 16;
    let (eo, ea) = rows(b, 2);
    let (uo, ua) = rows(b, 3);
    let expert: Vec<bool> = (0..b).map(|i| i % 3 == 0).collect();
    // d = the label, clipped to [0.1, 0.9] as the code clips it.
    let label = |e: bool| if e { c.d_max } else { c.d_min };
    let (we, wo) = dwbc::policy_weights(&vec![label(true); b], &expert.iter().map(|&e| label(e)).collect::<Vec<_>>(), &c);
    // D_E rows: α − 1 − η/(0.9·0.1); union expert rows 0.9/0.1 = 9;
    // non-expert rows 0 (d = 0.1 is below the 0.5 threshold).
    let w_e = c.alpha - 1.0 - c.eta / (0.9 * 0.1);
    assert!(we.iter().all(|&w| (w - w_e).abs() < 1e-12));
    for (w, &e) in wo.iter().zip(&expert) {
        assert_eq!(*w == 0.0, !e);
        assert!(!e || (w - 9.0).abs() < 1e-9, "{w}");
    }
    let obs: Vec<f32> = eo.iter().chain(&uo).copied().collect();
    let act: Vec<f32> = ea.iter().chain(&ua).copied().collect();
    let coef: Vec<f64> = we.iter().chain(&wo).map(|w| w / b as f64).collect();
    let dwbc = grad(&p, &obs, &act, &coef);
    // BC on the expert rows alone, each with its clipped weight.
    let (xo, xa) = select(&uo, &ua, &expert);
    let n_x = xa.len();
    let bc_obs: Vec<f32> = eo.iter().chain(&xo).copied().collect();
    let bc_act: Vec<f32> = ea.iter().chain(&xa).copied().collect();
    let bc_coef: Vec<f64> = std::iter::repeat_n(w_e / b as f64, b).chain(std::iter::repeat_n(9.0 / b as f64, n_x)).collect();
    close(&dwbc, &grad(&p, &bc_obs, &bc_act, &bc_coef), 1e-5);
    // With no expert row in the union minibatch, the update is BC's on D_E:
    // one weight w_e > 0, which Adam's step does not see.
    let none = vec![false; b];
    let (_, wo) = dwbc::policy_weights(&[], &none.iter().map(|&e| label(e)).collect::<Vec<_>>(), &c);
    let coef: Vec<f64> = std::iter::repeat_n(w_e / b as f64, b).chain(wo.iter().map(|w| w / b as f64)).collect();
    let step = adam_step(&p, &grad(&p, &obs, &act, &coef));
    let bc = adam_step(&p, &grad(&p, &eo, &ea, &vec![1.0 / b as f64; b]));
    close(&step, &bc, 1e-5);
    // And a wrong label (one non-expert row weighted 1) changes the
    // gradient by far more than the tolerance: the check can fail.
    let mut bad = coef.clone();
    bad[b + 1] = 1.0 / b as f64;
    let (g0, g1) = (grad(&p, &obs, &act, &coef), grad(&p, &obs, &act, &bad));
    assert!(g0.iter().zip(&g1).any(|(x, y)| (x - y).abs() > 1e-3 * (1.0 + x.abs())));
}

#[test]
fn isw_bc_with_the_true_labels_is_bc_on_the_expert_rows_up_to_eps2() {
    let p = GaussianPolicy::new(3, &[8], 1, -0.2, &mut rng::from_seed(4));
    let b = 24;
    let (uo, ua) = rows(b, 5);
    let expert: Vec<bool> = (0..b).map(|i| i % 4 == 1).collect();
    let (w_e, w_n) = (cost::weight_of_probability(1.0), cost::weight_of_probability(0.0));
    // The ε₂ = 10⁻³ of the code bounds the weights: ≈ 1.001·10⁶ and 1.001·10⁻³.
    assert!((w_e - 1.001e6).abs() < 1.0 && (w_n - 1.001e-3).abs() < 1e-6, "{w_e} {w_n}");
    let weights = |delta: f64| -> Vec<f64> {
        expert
            .iter()
            .map(|&e| {
                let w = if e { w_e } else { w_n };
                if w >= delta { w / b as f64 } else { 0.0 }
            })
            .collect()
    };
    let (xo, xa) = select(&uo, &ua, &expert);
    let n_x = xa.len();
    let bc = grad(&p, &xo, &xa, &vec![w_e / b as f64; n_x]);
    // δ between the two weights: exactly BC on the expert rows, weight w_E.
    close(&grad(&p, &uo, &ua, &weights(1.0)), &bc, 1e-5);
    let bc_step = adam_step(&p, &grad(&p, &xo, &xa, &vec![1.0 / n_x as f64; n_x]));
    close(&adam_step(&p, &grad(&p, &uo, &ua, &weights(1.0))), &bc_step, 1e-5);
    // δ = 0 (the code's default): the non-expert rows stay in with weight
    // w_N, 10⁻⁹ of the expert rows': BC plus exactly that term.
    let (no, na) = select(&uo, &ua, &expert.iter().map(|e| !e).collect::<Vec<_>>());
    let rest = grad(&p, &no, &na, &vec![w_n / b as f64; b - n_x]);
    let sum: Vec<f32> = bc.iter().zip(&rest).map(|(a, b)| a + b).collect();
    close(&grad(&p, &uo, &ua, &weights(0.0)), &sum, 1e-5);
    close(&adam_step(&p, &grad(&p, &uo, &ua, &weights(0.0))), &bc_step, 1e-5);
}
