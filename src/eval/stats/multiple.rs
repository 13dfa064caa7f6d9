//! Multiple comparisons: Benjamini–Hochberg q-values.

/// Benjamini–Hochberg (1995) q-values of `m` p-values, in their order:
/// with `p₍₁₎ ≤ … ≤ p₍ₘ₎` sorted,
/// `q₍ᵢ₎ = min_{j ≥ i} min(1, m p₍ⱼ₎ / j)`.
/// Rejecting every test with `q < α` controls the false discovery rate at
/// `α` for independent (or positively dependent) tests. Ties get the same
/// q. Empty in, empty out.
pub fn benjamini_hochberg(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| p[i].total_cmp(&p[j]));
    let mut q = vec![0.0; m];
    let mut running = 1.0f64;
    for (rank, &i) in order.iter().enumerate().rev() {
        running = running.min(p[i] * m as f64 / (rank + 1) as f64);
        q[i] = running.min(1.0);
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// By hand, m = 5: sorted p 0.01, 0.02, 0.03, 0.04, 0.5 give m p / i =
    /// 0.05, 0.05, 0.05, 0.05, 0.5; the running minimum from the top keeps
    /// them. scipy.stats.false_discovery_control agrees (tools/stats_check.py).
    #[test]
    fn q_values_by_hand() {
        let q = benjamini_hochberg(&[0.04, 0.5, 0.01, 0.03, 0.02]);
        let want = [0.05, 0.5, 0.05, 0.05, 0.05];
        for (a, b) in q.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{q:?}");
        }
    }

    /// The step-up minimum matters: 0.01, 0.04, 0.045 (m = 3) give m p / i
    /// = 0.03, 0.06, 0.045, so the second q is lowered to 0.045.
    #[test]
    fn q_values_step_up() {
        let q = benjamini_hochberg(&[0.045, 0.01, 0.04]);
        let want = [0.045, 0.03, 0.045];
        for (a, b) in q.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{q:?}");
        }
        assert!(benjamini_hochberg(&[]).is_empty());
        assert_eq!(benjamini_hochberg(&[0.9, 0.8]), vec![0.9, 0.9]);
    }
}
