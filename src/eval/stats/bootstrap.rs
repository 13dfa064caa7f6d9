//! Seeded percentile bootstrap: resample every group with replacement, each
//! within itself (a *stratified* bootstrap when there are several groups,
//! as in Agarwal et al. 2021, where the strata are tasks), compute a
//! statistic of the resampled groups, and read the 95 % interval off the
//! sorted statistics.

use rand::RngExt;

use super::mean;
use crate::rng;

/// Resamples of the intervals the report adds to the paper's tables (the
/// older per-cell interval of the mean keeps its 2 000).
pub const DRAWS: usize = 10_000;

/// The 95 % percentile interval of `sorted` statistics of `B` resamples:
/// the order statistics at positions `round(0.025 (B − 1))` and
/// `round(0.975 (B − 1))` (0-based).
///
/// # Panics
/// If `sorted` is empty.
pub fn percentile_95(sorted: &[f64]) -> (f64, f64) {
    let b = sorted.len();
    let at = |q: f64| sorted[((q * (b - 1) as f64).round() as usize).min(b - 1)];
    (at(0.025), at(0.975))
}

/// 95 % percentile-bootstrap interval of `stat` over the `groups`: each of
/// the `draws` resamples draws `nᵍ` values with replacement from each
/// group `g` in turn (index by index, from one generator seeded with
/// `seed`) and evaluates `stat(resampled groups)`. `None` when a group has
/// fewer than 2 values (no spread to resample) or `draws` is 0.
pub fn bootstrap_groups(groups: &[&[f64]], draws: usize, seed: u64, stat: impl Fn(&[Vec<f64>]) -> f64) -> Option<(f64, f64)> {
    if draws == 0 || groups.is_empty() || groups.iter().any(|g| g.len() < 2) {
        return None;
    }
    let mut r = rng::from_seed(seed);
    let mut buffers: Vec<Vec<f64>> = groups.iter().map(|g| Vec::with_capacity(g.len())).collect();
    let mut stats = Vec::with_capacity(draws);
    for _ in 0..draws {
        for (g, buf) in groups.iter().zip(&mut buffers) {
            buf.clear();
            buf.extend((0..g.len()).map(|_| g[r.random_range(0..g.len())]));
        }
        stats.push(stat(&buffers));
    }
    stats.sort_by(f64::total_cmp);
    Some(percentile_95(&stats))
}

/// 95 % bootstrap interval of the mean (percentile method, `draws`
/// resamples from a generator seeded with `seed`): the mean `Σ xᵢ*/n` of
/// each resample `x*` of `xs`. `None` below 2 values.
pub fn bootstrap_ci(xs: &[f64], draws: usize, seed: u64) -> Option<(f64, f64)> {
    bootstrap_groups(&[xs], draws, seed, |g| mean(&g[0]))
}

/// 95 % bootstrap interval of the difference of means `x̄* − ȳ*`, `x` and
/// `y` resampled independently (two strata), `draws` resamples seeded with
/// `seed`. `None` when either has fewer than 2 values.
pub fn diff_of_means_ci(x: &[f64], y: &[f64], draws: usize, seed: u64) -> Option<(f64, f64)> {
    bootstrap_groups(&[x, y], draws, seed, |g| mean(&g[0]) - mean(&g[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bootstrap_interval_brackets_the_mean() {
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        let (lo, hi) = bootstrap_ci(&xs, 4000, 1).unwrap();
        assert!(lo < 3.0 && hi > 3.0 && lo >= 1.0 && hi <= 5.0, "{lo} {hi}");
        assert_eq!(bootstrap_ci(&[2.0], 100, 0), None);
    }

    #[test]
    fn percentile_positions() {
        // B = 201: positions round(5.0) = 5 and round(195.0) = 195.
        let sorted: Vec<f64> = (0..201).map(f64::from).collect();
        assert_eq!(percentile_95(&sorted), (5.0, 195.0));
        // B = 2000: round(49.975) = 50, round(1949.025) = 1949.
        let sorted: Vec<f64> = (0..2000).map(f64::from).collect();
        assert_eq!(percentile_95(&sorted), (50.0, 1949.0));
    }

    /// Two values: each resampled mean is 1, 1.5 or 2 with probabilities
    /// ¼, ½, ¼, so the 2.5 % and 97.5 % points are 1 and 2; a constant
    /// group's difference is that of the other group alone.
    #[test]
    fn intervals_of_tiny_samples() {
        assert_eq!(bootstrap_ci(&[1.0, 2.0], 2000, 3), Some((1.0, 2.0)));
        let (lo, hi) = diff_of_means_ci(&[1.0, 2.0], &[5.0, 5.0], 2000, 3).unwrap();
        assert_eq!((lo, hi), (-4.0, -3.0));
        assert_eq!(diff_of_means_ci(&[1.0, 2.0], &[5.0], 100, 3), None);
    }

    /// Same seed, same interval; another seed, (almost surely) another one.
    #[test]
    fn seeded() {
        let x = [3.1, 4.7, 1.2, 9.9, 5.5, 6.0];
        let y = [2.0, 2.5, 8.0, 1.0, 0.5];
        assert_eq!(diff_of_means_ci(&x, &y, 500, 9), diff_of_means_ci(&x, &y, 500, 9));
        assert_ne!(diff_of_means_ci(&x, &y, 500, 9), diff_of_means_ci(&x, &y, 500, 10));
    }
}
