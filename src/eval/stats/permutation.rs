//! The two-sided permutation test of equal means.

use rand::RngExt;

use crate::rng;

/// Two-sided permutation test of equal means: the fraction of the
/// relabellings of `a ∪ b` (keeping the group sizes) whose
/// `|ā* − b̄*|` is at least the observed `|ā − b̄|` (less 10⁻¹² for
/// rounding). Exact (every one of the `C(nₐ + n_b, nₐ)` splits) when there
/// are at most 20 000 splits, else `20 000` random ones from a generator
/// seeded with `seed`. `None` when either group is empty.
pub fn permutation_p(a: &[f64], b: &[f64], seed: u64) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let all: Vec<f64> = a.iter().chain(b).copied().collect();
    let (n, na) = (all.len(), a.len());
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    let observed = (mean(a) - mean(b)).abs() - 1e-12;
    let diff_of = |mask: &[bool]| {
        let (mut sa, mut sb) = (0.0, 0.0);
        for (x, &in_a) in all.iter().zip(mask) {
            if in_a { sa += x } else { sb += x }
        }
        (sa / na as f64 - sb / (n - na) as f64).abs()
    };
    let splits = splits(n, na);
    let (mut hits, mut total) = (0usize, 0usize);
    if splits <= 20_000.0 && n < 64 {
        for bits in 0u64..(1u64 << n) {
            if bits.count_ones() as usize != na {
                continue;
            }
            let mask: Vec<bool> = (0..n).map(|i| bits >> i & 1 == 1).collect();
            total += 1;
            hits += usize::from(diff_of(&mask) >= observed);
        }
    } else {
        let mut r = rng::from_seed(seed);
        for _ in 0..20_000 {
            let mut idx: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                idx.swap(i, r.random_range(0..=i));
            }
            let mut mask = vec![false; n];
            for &i in &idx[..na] {
                mask[i] = true;
            }
            total += 1;
            hits += usize::from(diff_of(&mask) >= observed);
        }
    }
    Some(hits as f64 / total as f64)
}

/// `C(n, k)`, the number of ways to split `n` values into groups of `k`
/// and `n − k` (as a float: it only gates and scales).
fn splits(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0f64, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The smallest p [`permutation_p`] can return for groups of `na` and `nb`
/// distinct values: the observed split and, when `na = nb`, its mirror are
/// the only ones as extreme, so `2 / C(nₐ + n_b, nₐ)` (`1 / C` when the
/// sizes differ). With 3 seeds against 3 it is 0.1 (the test cannot reach
/// 0.05 whatever the effect); with 5 against 5, 2/252 ≈ 0.0079.
pub fn min_attainable_p(na: usize, nb: usize) -> f64 {
    let c = splits(na + nb, na);
    if na == nb { 2.0 / c } else { 1.0 / c }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_test_on_known_cases() {
        // Identical samples: every relabelling is as extreme, p = 1.
        assert_eq!(permutation_p(&[1.0, 2.0], &[1.0, 2.0], 0), Some(1.0));
        // Complete separation, 3 vs 3: only the 2 extreme splits of 20 reach it.
        let p = permutation_p(&[10.0, 11.0, 12.0], &[1.0, 2.0, 3.0], 0).unwrap();
        assert!((p - 2.0 / 20.0).abs() < 1e-12, "{p}");
        assert_eq!(permutation_p(&[], &[1.0], 0), None);
    }

    /// a = {1, 2, 4}, b = {3, 5, 6}: observed |7/3 − 14/3| = 7/3, i.e. a
    /// sum of 7 (or its mirror 14) among the 20 triples of {1, …, 6}; the
    /// triples summing to ≤ 7 are {1,2,3}, {1,2,4}, and ≥ 14 their
    /// mirrors {4,5,6}, {3,5,6}: p = 4/20.
    #[test]
    fn permutation_p_counted_by_hand() {
        assert_eq!(permutation_p(&[1.0, 2.0, 4.0], &[3.0, 5.0, 6.0], 0), Some(0.2));
    }

    #[test]
    fn smallest_attainable_p() {
        assert!((min_attainable_p(3, 3) - 0.1).abs() < 1e-15);
        assert!((min_attainable_p(5, 5) - 2.0 / 252.0).abs() < 1e-15);
        assert!((min_attainable_p(2, 3) - 0.1).abs() < 1e-15);
        // Reached by a complete separation.
        let p = permutation_p(&[10.0, 11.0, 12.0, 13.0, 14.0], &[1.0, 2.0, 3.0, 4.0, 5.0], 0).unwrap();
        assert!((p - min_attainable_p(5, 5)).abs() < 1e-15);
    }
}
