//! Welch's two-sample t, the two one-sided tests of equivalence (TOST) and
//! the minimum detectable effect.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

use super::{mean, variance};

/// Welch's difference of two means with its standard error and degrees of
/// freedom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Welch {
    /// `d = x̄ − ȳ`.
    pub diff: f64,
    /// `SE = √(s²ₓ/nₓ + s²ᵧ/n_y)`.
    pub se: f64,
    /// Welch–Satterthwaite
    /// `ν = SE⁴ / ((s²ₓ/nₓ)²/(nₓ − 1) + (s²ᵧ/n_y)²/(n_y − 1))`
    /// (NaN when both variances are 0).
    pub df: f64,
}

/// [`Welch`] of `x` against `y`; `None` when either has fewer than 2 values.
pub fn welch(x: &[f64], y: &[f64]) -> Option<Welch> {
    let (vx, vy) = (variance(x)? / x.len() as f64, variance(y)? / y.len() as f64);
    let se2 = vx + vy;
    let df = se2 * se2 / (vx * vx / (x.len() - 1) as f64 + vy * vy / (y.len() - 1) as f64);
    Some(Welch { diff: mean(x) - mean(y), se: se2.sqrt(), df })
}

/// The result of a TOST.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tost {
    /// The equivalence margin `δ > 0`, in the scores' units.
    pub margin: f64,
    /// p of `H₀: d ≤ −δ` against `d > −δ`: `1 − F_ν((d + δ)/SE)`.
    pub p_lower: f64,
    /// p of `H₀: d ≥ δ` against `d < δ`: `F_ν((d − δ)/SE)`.
    pub p_upper: f64,
    /// `max(p_lower, p_upper)`: equivalence within `±δ` is shown at level
    /// `α` when it is below `α` (the 1 − 2α interval of `d` lies in `(−δ, δ)`).
    pub p: f64,
}

/// Welch-type TOST of `|x̄ − ȳ| < δ` (Schuirmann 1987), `F_ν` the CDF of
/// Student's t with Welch's `ν`.
///
/// Why Welch and not a permutation TOST: a permutation test of a shifted
/// null needs exchangeability after shifting one group by `±δ`, which
/// fails when the groups' spreads differ (a method whose seeds collapse
/// against a steady GAIL, common here); Welch's t allows unequal variances,
/// and with 5 seeds a side its normality assumption is the price (state it
/// with the result). When both groups have no spread (`SE = 0`) the
/// difference is known exactly: `p = 0` if `|d| < δ`, else 1.
/// `None` when either group has fewer than 2 values or `δ ≤ 0`.
pub fn tost_welch(x: &[f64], y: &[f64], margin: f64) -> Option<Tost> {
    if margin <= 0.0 || !margin.is_finite() {
        return None;
    }
    let w = welch(x, y)?;
    if w.se == 0.0 {
        let p = if w.diff.abs() < margin { 0.0 } else { 1.0 };
        return Some(Tost { margin, p_lower: p, p_upper: p, p });
    }
    let t = StudentsT::new(0.0, 1.0, w.df).ok()?;
    let p_lower = t.sf((w.diff + margin) / w.se);
    let p_upper = t.cdf((w.diff - margin) / w.se);
    Some(Tost { margin, p_lower, p_upper, p: p_lower.max(p_upper) })
}

/// Pooled standard deviation
/// `s_p = √(((nₓ − 1) s²ₓ + (n_y − 1) s²ᵧ) / (nₓ + n_y − 2))`;
/// `None` when either group has fewer than 2 values.
pub fn pooled_sd(x: &[f64], y: &[f64]) -> Option<f64> {
    let (nx, ny) = (x.len() as f64, y.len() as f64);
    Some((((nx - 1.0) * variance(x)? + (ny - 1.0) * variance(y)?) / (nx + ny - 2.0)).sqrt())
}

/// The smallest true difference of means that a two-sided two-sample t
/// test at level `alpha` detects with probability `power`, for groups of
/// `nx` and `ny` with pooled SD `sd`:
/// `MDE = (t_{1−α/2, ν} + t_{power, ν}) · s_p · √(1/nₓ + 1/n_y)`,
/// `ν = nₓ + n_y − 2` (Bloom 1995, "Minimum detectable effects"). It takes
/// the noncentral t of the test's statistic to be a shifted central t; for
/// 5 against 5 at α = 0.05 and 80 % the multiplier is 3.195 against the
/// exact noncentral-t 3.201 (79.9 % power at this MDE, tools/stats_check.py).
/// The report's p comes from the exact permutation test, whose power is
/// close to the t test's for 5 seeds against 5 with near-normal returns, but
/// which cannot reject at all when `2/C(nₓ + n_y, nₓ) ≥ α` (3 against 3):
/// read the MDE as the t test's. `None` when `ν < 1`.
pub fn mde(nx: usize, ny: usize, sd: f64, alpha: f64, power: f64) -> Option<f64> {
    let df = (nx + ny).checked_sub(2).filter(|&d| d >= 1)? as f64;
    let t = StudentsT::new(0.0, 1.0, df).ok()?;
    Some((t.inverse_cdf(1.0 - alpha / 2.0) + t.inverse_cdf(power)) * sd * (1.0 / nx as f64 + 1.0 / ny as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: [f64; 5] = [10.0, 12.0, 11.0, 13.0, 14.0];
    const B: [f64; 5] = [9.0, 11.0, 10.0, 10.0, 12.0];

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() < tol
    }

    /// By hand: x̄ = 12, ȳ = 10.4, s²ₓ = 2.5, s²ᵧ = 1.3, SE = √0.76,
    /// ν = 0.76² / ((0.5² + 0.26²)/4) = 7.27456 (scipy's Welch t test too).
    #[test]
    fn welch_by_hand() {
        let w = welch(&A, &B).unwrap();
        assert!(close(w.diff, 1.6, 1e-12) && close(w.se, 0.76f64.sqrt(), 1e-12), "{w:?}");
        assert!(close(w.df, 0.5776 / ((0.25 + 0.0676) / 4.0), 1e-12), "{w:?}");
        assert!(close(w.df, 7.27455919395466, 1e-10));
        assert_eq!(welch(&A, &[1.0]), None);
    }

    /// Margin 2: (d + δ)/SE = 4.1295, (d − δ)/SE = −0.4588; scipy's t with
    /// ν = 7.2746 gives 0.0020272 and 0.3298753, so not equivalent; two
    /// near-identical groups with margin 3 are (p = 1.1767e-4).
    #[test]
    fn tost_against_scipy() {
        let t = tost_welch(&A, &B, 2.0).unwrap();
        assert!(close(t.p_lower, 0.00202724931228853, 1e-8), "{t:?}");
        assert!(close(t.p_upper, 0.32987528274841177, 1e-8), "{t:?}");
        assert_eq!(t.p, t.p_upper);
        let c = [10.0, 11.0, 12.0, 10.5, 11.5];
        let e = [10.2, 11.1, 11.8, 10.9, 11.4];
        let t = tost_welch(&c, &e, 3.0).unwrap();
        assert!(close(t.p, 0.00011766640353866475, 1e-9), "{t:?}");
        assert_eq!(tost_welch(&A, &B, 0.0), None);
        // No spread: decided by |d| against δ.
        assert_eq!(tost_welch(&[1.0, 1.0], &[1.5, 1.5], 1.0).unwrap().p, 0.0);
        assert_eq!(tost_welch(&[1.0, 1.0], &[3.0, 3.0], 1.0).unwrap().p, 1.0);
    }

    /// s_p = √((4·2.5 + 4·1.3)/8) = √1.9; multiplier t_{0.975,8} + t_{0.8,8}
    /// = 2.306004 + 0.888890 = 3.194894; MDE = 3.194894 · √1.9 · √0.4.
    #[test]
    fn minimum_detectable_effect() {
        let sp = pooled_sd(&A, &B).unwrap();
        assert!(close(sp, 1.9f64.sqrt(), 1e-12));
        let m = mde(5, 5, sp, 0.05, 0.8).unwrap();
        assert!(close(m, 2.7852437137321813, 1e-7), "{m}");
        assert!(close(mde(5, 5, 1.0, 0.05, 0.8).unwrap() / 0.4f64.sqrt(), 3.194893652971186, 1e-7));
        assert_eq!(mde(1, 1, 1.0, 0.05, 0.8), None);
    }
}
