//! Where a reset draws its noise from.
//!
//! Every reset distribution of the tasks is written with two primitives,
//! numpy's `Generator.random()` (a double in [0, 1)) and
//! `Generator.standard_normal()`, drawn in numpy's order. mgail's
//! trainers pass their own [`SeededRng`]; the Python package passes the
//! environment's numpy generator itself (`env.np_random`), so that a reset
//! with the same seed gives Gymnasium's initial state bit for bit.

use rand::RngExt;
use rand_distr::StandardNormal;

use crate::rng::SeededRng;

/// A source of reset noise: numpy's two primitives.
pub trait ResetNoise {
    /// A uniform double in [0, 1) (numpy's `random()`).
    fn uniform01(&mut self) -> f64;

    /// A standard normal draw (numpy's `standard_normal()`).
    fn standard_normal(&mut self) -> f64;

    /// `out.len()` uniform doubles in order, as `random(size=n)` draws
    /// them (one call for a source that is costly to call).
    fn fill_uniform01(&mut self, out: &mut [f64]) {
        for x in out {
            *x = self.uniform01();
        }
    }

    /// `out.len()` standard normal draws in order (`standard_normal(size=n)`).
    fn fill_standard_normal(&mut self, out: &mut [f64]) {
        for x in out {
            *x = self.standard_normal();
        }
    }
}

/// mgail's own generator: `random::<f64>()` is numpy's formula, `(u64 >>
/// 11) · 2⁻⁵³`; the normals are rand_distr's ziggurat, not numpy's.
impl ResetNoise for SeededRng {
    fn uniform01(&mut self) -> f64 {
        self.random::<f64>()
    }

    fn standard_normal(&mut self) -> f64 {
        self.sample::<f64, _>(StandardNormal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batch methods draw the same numbers as single calls.
    #[test]
    fn fills_draw_in_order() {
        let (mut a, mut b) = (crate::rng::from_seed(5), crate::rng::from_seed(5));
        let mut buf = [0.0; 4];
        a.fill_uniform01(&mut buf);
        let singles: Vec<f64> = (0..4).map(|_| b.uniform01()).collect();
        assert_eq!(buf.to_vec(), singles);
        a.fill_standard_normal(&mut buf);
        let singles: Vec<f64> = (0..4).map(|_| b.standard_normal()).collect();
        assert_eq!(buf.to_vec(), singles);
    }
}
