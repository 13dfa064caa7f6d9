//! Adam (Kingma & Ba, 2014) on a flat parameter vector, with an L2 term.

use serde::{Deserialize, Serialize};

use super::Scalar;

/// Adam's hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct AdamConfig {
    /// Step size α. Range (0, 1].
    pub lr: f64,
    /// Decay of the first-moment estimate β₁. Range [0, 1).
    pub beta1: f64,
    /// Decay of the second-moment estimate β₂. Range [0, 1).
    pub beta2: f64,
    /// ε in the denominator. Range (0, 1].
    pub eps: f64,
    /// L2 coefficient c: the gradient gains `c·θ`, i.e. the loss gains
    /// `(c/2)·‖θ‖²` (PyTorch's `weight_decay`). Range [0, 1].
    pub l2: f64,
}

impl crate::config::Validate for AdamConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        use crate::config::Bound::{Closed, Open};
        c.real("lr", self.lr, Open(0.0), Closed(1.0));
        c.real("beta1", self.beta1, Closed(0.0), Open(1.0));
        c.real("beta2", self.beta2, Closed(0.0), Open(1.0));
        c.real("eps", self.eps, Open(0.0), Closed(1.0));
        c.real("l2", self.l2, Closed(0.0), Closed(1.0));
    }
}

impl Default for AdamConfig {
    /// The paper's discriminator and value-function optimiser: α = 3e-4,
    /// β = (0.9, 0.999), ε = 1e-8, no L2.
    fn default() -> Self {
        Self { lr: 3e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8, l2: 0.0 }
    }
}

/// Adam's state: moment estimates and the step count.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam<T> {
    /// Hyper-parameters.
    pub config: AdamConfig,
    /// First-moment estimate m.
    pub m: Vec<T>,
    /// Second-moment estimate v.
    pub v: Vec<T>,
    /// Steps taken.
    pub t: u64,
}

impl<T: Scalar> Adam<T> {
    /// Fresh state for `n` parameters.
    pub fn new(config: AdamConfig, n: usize) -> Self {
        Self { config, m: vec![T::ZERO; n], v: vec![T::ZERO; n], t: 0 }
    }

    /// One step of descent on `params` along `grad` (the gradient of the
    /// loss to minimise, without the L2 term):
    /// g ← grad + c·θ; m ← β₁m + (1−β₁)g; v ← β₂v + (1−β₂)g²;
    /// θ ← θ − α·m̂/(√v̂ + ε) with the bias corrections m̂, v̂.
    pub fn step(&mut self, params: &mut [T], grad: &[T]) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grad.len(), self.m.len());
        self.t += 1;
        let c = self.config;
        let t = self.t as i32;
        let bc1 = 1.0 - c.beta1.powi(t);
        let bc2 = 1.0 - c.beta2.powi(t);
        let (b1, b2) = (T::from_f64(c.beta1), T::from_f64(c.beta2));
        let (one_b1, one_b2) = (T::from_f64(1.0 - c.beta1), T::from_f64(1.0 - c.beta2));
        let l2 = T::from_f64(c.l2);
        let step = T::from_f64(c.lr / bc1);
        let sqrt_bc2 = T::from_f64(bc2.sqrt());
        let eps = T::from_f64(c.eps);
        for (((p, &g), m), v) in params.iter_mut().zip(grad).zip(&mut self.m).zip(&mut self.v) {
            let g = g + l2 * *p;
            *m = b1 * *m + one_b1 * g;
            *v = b2 * *v + one_b2 * g * g;
            *p -= step * *m / (v.sqrt() / sqrt_bc2 + eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_lr() {
        // With bias correction, the first step is lr·sign(g) (up to ε).
        let mut adam = Adam::<f64>::new(AdamConfig { lr: 0.1, ..AdamConfig::default() }, 2);
        let mut p = vec![1.0, -1.0];
        adam.step(&mut p, &[3.0, -0.5]);
        assert!((p[0] - 0.9).abs() < 1e-7 && (p[1] + 0.9).abs() < 1e-7, "{p:?}");
    }

    #[test]
    fn minimises_a_quadratic_with_l2() {
        // f(θ) = ½(θ − 3)², plus (c/2)θ² from the L2 term: minimum at 3/(1 + c).
        let c = 0.5;
        let mut adam = Adam::<f64>::new(AdamConfig { lr: 0.05, l2: c, ..AdamConfig::default() }, 1);
        let mut p = vec![0.0];
        for _ in 0..5000 {
            let g = [p[0] - 3.0];
            adam.step(&mut p, &g);
        }
        assert!((p[0] - 3.0 / (1.0 + c)).abs() < 1e-3, "{p:?}");
    }
}
