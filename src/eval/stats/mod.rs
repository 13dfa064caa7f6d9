//! Statistics over groups of runs (one value per seed): location and spread
//! ([`mean_se`], [`robust::iqm`]), seeded bootstrap intervals
//! ([`bootstrap`]), the exact permutation test ([`permutation`]),
//! Benjamini–Hochberg q-values ([`multiple`]), the probability of
//! improvement ([`robust::probability_of_improvement`]), Welch's TOST and
//! the minimum detectable effect ([`power`]), and the comparison of a method
//! with a reference that gathers them ([`compare`]) with its verdict on a
//! claim ([`verdict`]).
//!
//! Every function is pure: the same inputs (and seed) give the same output,
//! and the report and `mgail summarize --against` take them from here.
//!
//! ```
//! use mgail::eval::stats::{compare::{compare, CompareConfig}, verdict::{verdict, Claim}};
//! let gail = [100.0, 110.0, 95.0, 105.0, 98.0];
//! let method = [150.0, 160.0, 148.0, 155.0, 162.0];
//! let c = compare(&method, &gail, Some(30.0), &CompareConfig::default()).unwrap();
//! assert!(c.diff > 0.0 && c.p.unwrap() < 0.01);
//! assert_eq!(verdict(&c, Claim::Greater).kind, mgail::eval::stats::verdict::VerdictKind::Reproduced);
//! ```

pub mod bootstrap;
pub mod compare;
pub mod multiple;
pub mod permutation;
pub mod power;
pub mod robust;
pub mod verdict;

pub use bootstrap::bootstrap_ci;
pub use multiple::benjamini_hochberg;
pub use permutation::permutation_p;

/// The median of `xs` (the mean of the middle two for an even count).
///
/// # Panics
/// If `xs` is empty.
pub fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let m = xs.len() / 2;
    if xs.len() % 2 == 1 { xs[m] } else { 0.5 * (xs[m - 1] + xs[m]) }
}

/// The arithmetic mean `Σ xᵢ / n` (NaN for none), summed in order.
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Sample variance `s² = Σ (xᵢ − x̄)² / (n − 1)` (`None` below 2 values).
pub fn variance(xs: &[f64]) -> Option<f64> {
    if xs.len() < 2 {
        return None;
    }
    let m = mean(xs);
    Some(xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (xs.len() - 1) as f64)
}

/// Mean and standard error of the mean (sample standard deviation / √n;
/// 0 for a single value; NaN for none).
pub fn mean_se(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_standard_error() {
        let (m, se) = mean_se(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        assert!((se - (1.666_666_666_666_666_7f64 / 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_se(&[7.0]), (7.0, 0.0));
    }

    #[test]
    fn variance_and_median() {
        // Σ (x − 2.5)² = 5 over n − 1 = 3.
        assert!((variance(&[1.0, 2.0, 3.0, 4.0]).unwrap() - 5.0 / 3.0).abs() < 1e-15);
        assert_eq!(variance(&[1.0]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
