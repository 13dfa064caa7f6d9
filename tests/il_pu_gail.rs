//! PU-GAIL end to end on Pendulum-v1: with η = 0 and λ = 0 it is GAIL bit
//! for bit, η > 0 changes it, and it imitates the expert as GAIL does.

mod common;

use mgail::il::{GailConfig, GailTrainer, Method, MethodConfig};

use common::gail_data as data;

fn config(method: MethodConfig, iterations: u64) -> GailConfig {
    common::pendulum_gail(method, iterations)
}

fn log(method: MethodConfig) -> Vec<String> {
    let d = data();
    let mut t = GailTrainer::new(config(method, 4), &d.expert, std::slice::from_ref(&d.non_expert)).unwrap();
    let mut log: Vec<String> = (0..4).map(|_| format!("{:?}", t.iterate().unwrap())).collect();
    log.push(format!("{:?}", t.evaluate().unwrap()));
    log
}

#[test]
fn eta_and_lambda_zero_reduce_pu_gail_to_gail_bit_for_bit() {
    let gail = log(MethodConfig::paper(Method::Gail));
    let pu = |lambda: f64, eta: f64| log(MethodConfig { lambda, eta, ..MethodConfig::paper(Method::PuGail) });
    assert_eq!(pu(0.0, 0.0), gail, "PU-GAIL with η = 0, λ = 0 differs from GAIL");
    // Either weight changes the first iteration already.
    assert_ne!(pu(0.0, 0.25)[0], gail[0], "η > 0 changes nothing");
    assert_ne!(pu(0.5, 0.0)[0], gail[0], "λ > 0 changes nothing");
}

/// The bar of GAIL's test in `tests/il_gail.rs`: the mean of the last
/// three evaluations (20 episodes each, every 10 of 150 iterations)
/// closes 80 % of the gap between the random and the expert policy.
#[test]
fn pu_gail_imitates_the_pendulum_expert() {
    let d = data();
    let mut t = GailTrainer::new(config(MethodConfig::paper(Method::PuGail), 150), &d.expert, std::slice::from_ref(&d.non_expert)).unwrap();
    let mut curve = Vec::new();
    for i in 0..150 {
        t.iterate().unwrap();
        if (i + 1) % 10 == 0 {
            curve.push(t.evaluate().unwrap().mean());
        }
    }
    let tail = curve[curve.len() - 3..].iter().sum::<f64>() / 3.0;
    let closed = (tail - d.random_return) / (d.expert_return - d.random_return);
    eprintln!("expert {:.1}, random {:.1}; PU-GAIL {curve:.0?} → closes {:.0} %", d.expert_return, d.random_return, closed * 100.0);
    assert!(closed >= 0.8, "PU-GAIL closed {:.0} % of the gap", closed * 100.0);
}
