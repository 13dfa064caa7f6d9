//! Conjugate gradient for the TRPO step direction.

/// Solves `A x = b` for symmetric positive-definite `A`, given only the
/// product `x ↦ A x`, by at most `iters` conjugate-gradient iterations
/// (stopping early once ‖r‖² ≤ `tol`), starting from x = 0.
pub fn conjugate_gradient(mut apply: impl FnMut(&[f64]) -> Vec<f64>, b: &[f64], iters: usize, tol: f64) -> Vec<f64> {
    let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
    let mut x = vec![0.0; b.len()];
    let mut r = b.to_vec();
    let mut p = b.to_vec();
    let mut rr = dot(&r, &r);
    for _ in 0..iters {
        if rr <= tol || rr == 0.0 {
            break;
        }
        let ap = apply(&p);
        let pap = dot(&p, &ap);
        if !(pap > 0.0) {
            // Not positive definite along p (or NaN): stop with what we have.
            break;
        }
        let alpha = rr / pap;
        for i in 0..x.len() {
            x[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
        }
        let rr_new = dot(&r, &r);
        let beta = rr_new / rr;
        for i in 0..p.len() {
            p[i] = r[i] + beta * p[i];
        }
        rr = rr_new;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_spd_system() {
        // A = [[4, 1, 0], [1, 3, 1], [0, 1, 2]], x* = [1, −2, 3] → b = A x*.
        let a = [[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]];
        let mul = |x: &[f64]| -> Vec<f64> { a.iter().map(|row| row.iter().zip(x).map(|(r, v)| r * v).sum()).collect() };
        let b = mul(&[1.0, -2.0, 3.0]);
        // n iterations are exact in exact arithmetic for an n×n system.
        let x = conjugate_gradient(mul, &b, 3, 0.0);
        for (xi, e) in x.iter().zip([1.0, -2.0, 3.0]) {
            assert!((xi - e).abs() < 1e-10, "{x:?}");
        }
    }

    #[test]
    fn stops_when_the_residual_is_small() {
        let mut calls = 0;
        let x = conjugate_gradient(
            |v| {
                calls += 1;
                v.iter().map(|x| 2.0 * x).collect()
            },
            &[2.0, 4.0],
            10,
            1e-20,
        );
        assert_eq!(calls, 1, "A = 2I is solved in one step");
        assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] - 2.0).abs() < 1e-12);
    }
}
