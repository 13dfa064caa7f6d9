//! A method's runs against a reference's (GAIL's, in the report): every
//! figure a verdict needs, in one struct.

use serde::Serialize;

use super::bootstrap::{DRAWS, diff_of_means_ci};
use super::permutation::{min_attainable_p, permutation_p};
use super::power::{Tost, mde, pooled_sd, tost_welch};
use super::robust::{probability_of_improvement, probability_of_improvement_ci};
use super::{mean, mean_se};

/// Levels and seeds of a comparison. `Default`: α = 0.05, 80 % power,
/// margin 10 % of the expert–random span, 10 000 resamples, and fixed seeds
/// per statistic (the same for every comparison, so that a cell's figures
/// do not depend on which other cells the grid holds).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareConfig {
    /// Level of every test.
    pub alpha: f64,
    /// Power of the minimum detectable effect.
    pub power: f64,
    /// Equivalence margin as a fraction of the expert–random span.
    pub margin_fraction: f64,
    /// Bootstrap resamples.
    pub draws: usize,
    /// Seed of the permutation test (when it samples relabellings): 11, as
    /// the report's p against GAIL has always used.
    pub permutation_seed: u64,
    /// Seed of the interval of the difference of means.
    pub diff_seed: u64,
    /// Seed of the interval of the probability of improvement.
    pub poi_seed: u64,
}

impl Default for CompareConfig {
    fn default() -> Self {
        CompareConfig { alpha: 0.05, power: 0.8, margin_fraction: 0.1, draws: DRAWS, permutation_seed: 11, diff_seed: 17, poi_seed: 23 }
    }
}

/// Runs `x` of a method against runs `y` of the reference, on one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Level of the tests (from the config).
    pub alpha: f64,
    /// `nₓ`.
    pub n: usize,
    /// `n_y`.
    pub n_reference: usize,
    /// `x̄`.
    pub mean: f64,
    /// `ȳ`.
    pub reference_mean: f64,
    /// `Δ = x̄ − ȳ`.
    pub diff: f64,
    /// 95 % percentile-bootstrap interval of `Δ` (each side resampled
    /// within itself); `None` below 2 runs a side.
    pub diff_ci: Option<(f64, f64)>,
    /// Two-sided exact permutation p of equal means.
    pub p: Option<f64>,
    /// Benjamini–Hochberg q over the family the caller tests together
    /// (`None` until set; [`Comparison::q_or_p`] then falls back on `p`).
    pub q: Option<f64>,
    /// Smallest p the exact test can give with these group sizes.
    pub min_p: f64,
    /// `P(X > Y) + ½ P(X = Y)`.
    pub poi: f64,
    /// Its 95 % stratified-bootstrap interval.
    pub poi_ci: Option<(f64, f64)>,
    /// Minimum detectable effect (two-sided t, α, the config's power,
    /// pooled SD); `None` below 2 runs a side.
    pub mde: Option<f64>,
    /// The expert-minus-random span the scores are normalised by, if known.
    pub span: Option<f64>,
    /// Welch TOST with margin `margin_fraction · span`; `None` without a
    /// span or below 2 runs a side.
    pub tost: Option<Tost>,
}

impl Comparison {
    /// q when set, else p.
    pub fn q_or_p(&self) -> Option<f64> {
        self.q.or(self.p)
    }

    /// `Δ / span`, the difference in expert-normalised units.
    pub fn normalised_diff(&self) -> Option<f64> {
        self.span.map(|s| self.diff / s)
    }
}

/// Compares `x` with `y` (see [`Comparison`]); `span` is the expert's
/// return less the random policy's, for the equivalence margin. `None`
/// when either side is empty.
pub fn compare(x: &[f64], y: &[f64], span: Option<f64>, config: &CompareConfig) -> Option<Comparison> {
    if x.is_empty() || y.is_empty() {
        return None;
    }
    let span = span.filter(|s| s.is_finite() && *s > 0.0);
    Some(Comparison {
        alpha: config.alpha,
        n: x.len(),
        n_reference: y.len(),
        mean: mean_se(x).0,
        reference_mean: mean_se(y).0,
        diff: mean(x) - mean(y),
        diff_ci: diff_of_means_ci(x, y, config.draws, config.diff_seed),
        p: permutation_p(x, y, config.permutation_seed),
        q: None,
        min_p: min_attainable_p(x.len(), y.len()),
        poi: probability_of_improvement(x, y),
        poi_ci: probability_of_improvement_ci(x, y, config.draws, config.poi_seed),
        mde: pooled_sd(x, y).and_then(|sd| mde(x.len(), y.len(), sd, config.alpha, config.power)),
        span,
        tost: span.and_then(|s| tost_welch(x, y, config.margin_fraction * s)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The figures agree with the functions they come from.
    #[test]
    fn gathers_the_statistics() {
        let x = [10.0, 12.0, 11.0, 13.0, 14.0];
        let y = [9.0, 11.0, 10.0, 10.0, 12.0];
        let c = compare(&x, &y, Some(20.0), &CompareConfig::default()).unwrap();
        assert!((c.diff - 1.6).abs() < 1e-12);
        assert_eq!(c.p, permutation_p(&x, &y, 11));
        assert_eq!(c.q_or_p(), c.p);
        assert!((c.mde.unwrap() - 2.7852437137321813).abs() < 1e-7);
        assert_eq!(c.tost.unwrap().p, tost_welch(&x, &y, 2.0).unwrap().p);
        assert!((c.normalised_diff().unwrap() - 0.08).abs() < 1e-15);
        let (lo, hi) = c.diff_ci.unwrap();
        assert!(lo < 1.6 && 1.6 < hi);
        // A span of 0 or none: no TOST.
        assert_eq!(compare(&x, &y, Some(0.0), &CompareConfig::default()).unwrap().tost, None);
        assert_eq!(compare(&x, &[], None, &CompareConfig::default()), None);
    }
}
