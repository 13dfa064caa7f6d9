//! A scalar-output network (tanh MLP, one linear output) for the offline
//! methods' discriminators (DWBC's d, ISW-BC's and DemoDICE's cost c) and
//! DemoDICE's ν(s), with the input-gradient penalties of ISW-BC's and
//! DemoDICE's code.
//!
//! A penalty on ‖∇_x f(x)‖ needs the gradient, with respect to the
//! parameters θ, of a gradient with respect to the input. For a fixed unit
//! direction u, uᵀ∇_x f = D_u f, the input-space directional derivative,
//! which a forward pass carrying tangents computes; its θ-gradient is a
//! reverse pass through that pass ([`tangent_backward`]). So
//! ∇_θ ‖∇_x f‖ = ∇_θ D_u f with u = ∇_x f / ‖∇_x f‖ held fixed.

use crate::nn::{self, MlpShape, Scalar, Scratch, Tape};

/// The network of a discriminator, cost or ν: one output, with its
/// optimiser.
pub type Critic = crate::nn::Net;

/// The pass of the network `(shape, params)` on `rows`, recorded (for
/// [`tangent_backward`]), with its outputs f(x_i) and input gradients
/// ∇_x f(x_i) (`n × input`).
pub fn input_gradients<T: Scalar>(shape: &MlpShape, params: &[T], rows: &[T]) -> (Tape<T>, Vec<T>, Vec<T>) {
    let n = rows.len() / shape.n_in();
    let mut tape = Tape::default();
    nn::forward(shape, params, rows, n, &mut tape);
    let out = tape.output().to_vec();
    let mut dx = vec![T::ZERO; rows.len()];
    nn::input_backward(shape, params, &tape, &vec![T::ONE; n], &mut dx, &mut Scratch::default());
    (tape, out, dx)
}

/// `∇_θ Σ_i (α_i f(x_i) + β_i D_{u_i} f(x_i))` on the rows of the pass on
/// `tape` (`n × input`; the tape must be a pass of this `(shape, params)`),
/// with the input directions `dirs` (`n × input`) held fixed, added into
/// `grad`.
///
/// The forward pass carries tangents: z = a·W + b, ż = ȧ·W (ȧ₀ = u);
/// a' = tanh z, ȧ' = (1 − a'²)·ż (the activations a are the tape's). The
/// reverse pass, with adjoints z̄, ż̄: W̄ += aᵀz̄ + ȧᵀż̄, b̄ += Σ z̄,
/// ā = z̄Wᵀ, ǡ = ż̄Wᵀ, then through tanh ż̄ = (1 − a'²)·ǡ and
/// z̄ = (1 − a'²)·ā − 2a'·ȧ'·ǡ.
pub fn tangent_backward<T: Scalar>(shape: &MlpShape, params: &[T], tape: &Tape<T>, dirs: &[T], alpha: &[T], beta: &[T], grad: &mut [T]) {
    let sizes = shape.sizes();
    let layers = sizes.len() - 1;
    let n = alpha.len();
    assert_eq!(tape.batch(), n, "one α per row of the pass");
    for (l, &size) in sizes.iter().enumerate() {
        assert_eq!(tape.activations(l).len(), n * size, "the tape is not a pass of this shape (layer {l})");
    }
    assert_eq!(dirs.len(), n * sizes[0], "one direction per row");
    assert_eq!(*sizes.last().expect("sizes"), 1, "a scalar network");
    let mut offsets = vec![0usize];
    for w in sizes.windows(2) {
        offsets.push(offsets.last().expect("offset") + w[0] * w[1] + w[1]);
    }
    let w_of = |l: usize| offsets[l]..offsets[l] + sizes[l] * sizes[l + 1];
    let b_of = |l: usize| offsets[l] + sizes[l] * sizes[l + 1]..offsets[l + 1];
    let acts = |l: usize| tape.activations(l);
    // Tangents: tans[l] is the tangent of layer l's input (the output's
    // tangent is not needed).
    let mut tans = vec![dirs.to_vec()];
    for l in 0..layers - 1 {
        let (ni, no) = (sizes[l], sizes[l + 1]);
        let mut zt = vec![T::ZERO; n * no];
        T::gemm(n, ni, no, T::ONE, &tans[l], false, &params[w_of(l)], false, T::ZERO, &mut zt);
        for (t, &a) in zt.iter_mut().zip(acts(l + 1)) {
            *t *= T::ONE - a * a;
        }
        tans.push(zt);
    }
    // Reverse.
    let mut zbar = alpha.to_vec();
    let mut ztbar = beta.to_vec();
    for l in (0..layers).rev() {
        let (ni, no) = (sizes[l], sizes[l + 1]);
        let gw = &mut grad[w_of(l)];
        T::gemm(ni, n, no, T::ONE, acts(l), true, &zbar, false, T::ONE, gw);
        T::gemm(ni, n, no, T::ONE, &tans[l], true, &ztbar, false, T::ONE, gw);
        let gb = &mut grad[b_of(l)];
        for row in zbar.chunks_exact(no) {
            for (g, &d) in gb.iter_mut().zip(row) {
                *g += d;
            }
        }
        if l == 0 {
            break;
        }
        let mut abar = vec![T::ZERO; n * ni];
        let mut atbar = vec![T::ZERO; n * ni];
        T::gemm(n, no, ni, T::ONE, &zbar, false, &params[w_of(l)], true, T::ZERO, &mut abar);
        T::gemm(n, no, ni, T::ONE, &ztbar, false, &params[w_of(l)], true, T::ZERO, &mut atbar);
        let (a, at) = (acts(l), &tans[l]);
        let two = T::ONE + T::ONE;
        zbar = (0..n * ni).map(|i| (T::ONE - a[i] * a[i]) * abar[i] - two * a[i] * at[i] * atbar[i]).collect();
        ztbar = (0..n * ni).map(|i| (T::ONE - a[i] * a[i]) * atbar[i]).collect();
    }
}

/// How a penalised input gradient is formed and scored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Penalty {
    /// mean (‖∇_x s(f(x))‖ − 1)² with the cost transform
    /// s(f) = log(1/(σ(f) + ε₂) − 1 + ε₂), ε₂ = 10⁻³ (ISW-BC's and
    /// DemoDICE's cost penalty; s ≈ −f).
    UnitCost,
    /// mean ‖∇_x f(x)‖² (DemoDICE's penalty on ν).
    Squared,
}

/// ε₂ of the cost transform in ISW-BC's and DemoDICE's code.
pub const EPS2: f64 = 1e-3;

/// s(f) = log(1/(σ(f) + ε₂) − 1 + ε₂) and its first two derivatives.
pub fn cost_transform(f: f64) -> (f64, f64, f64) {
    let s = 1.0 / (1.0 + (-f).exp());
    let (ds, d2s) = (s * (1.0 - s), s * (1.0 - s) * (1.0 - 2.0 * s));
    let p = s + EPS2;
    let q = 1.0 / p - 1.0 + EPS2;
    let dq = -ds / (p * p);
    let d2q = -d2s / (p * p) + 2.0 * ds * ds / (p * p * p);
    (q.ln(), dq / q, (d2q * q - dq * dq) / (q * q))
}

/// The penalty on `rows` (`n × input`) of the network `(shape, params)` and
/// its θ-gradient, added into `grad`. (The code adds ε = 1.2·10⁻⁷ to
/// the input gradient before the norm; we do not, which changes nothing
/// but the gradient at an exactly zero input gradient.)
pub fn penalty<T: Scalar>(shape: &MlpShape, params: &[T], rows: &[T], kind: Penalty, grad: &mut [T]) -> f64 {
    let d = shape.n_in();
    let n = rows.len() / d;
    if n == 0 {
        return 0.0;
    }
    let (tape, out, dx) = input_gradients(shape, params, rows);
    let (mut value, mut alpha, mut beta, mut dirs) = (0.0, vec![T::ZERO; n], vec![T::ZERO; n], vec![T::ZERO; n * d]);
    for i in 0..n {
        let g = &dx[i * d..(i + 1) * d];
        let norm = g.iter().map(|x| x.to_f64() * x.to_f64()).sum::<f64>().sqrt();
        match kind {
            Penalty::Squared => {
                // ∇_θ ‖g‖² = ∇_θ D_{2g} f.
                value += norm * norm / n as f64;
                beta[i] = T::from_f64(2.0 / n as f64);
                dirs[i * d..(i + 1) * d].copy_from_slice(g);
            }
            Penalty::UnitCost => {
                // ‖∇_x s(f)‖ = |s'(f)|·‖g‖; its θ-gradient is
                // sign(s')·s''·‖g‖·∇_θ f + |s'|·∇_θ D_u f, u = g/‖g‖.
                let (_, s1, s2) = cost_transform(out[i].to_f64());
                let m = s1.abs() * norm;
                value += (m - 1.0) * (m - 1.0) / n as f64;
                let k = 2.0 * (m - 1.0) / n as f64;
                alpha[i] = T::from_f64(k * s1.signum() * s2 * norm);
                beta[i] = T::from_f64(k * s1.abs());
                if norm > 0.0 {
                    for (u, &x) in dirs[i * d..(i + 1) * d].iter_mut().zip(g) {
                        *u = T::from_f64(x.to_f64() / norm);
                    }
                }
            }
        }
    }
    tangent_backward(shape, params, &tape, &dirs, &alpha, &beta, grad);
    value
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::RngExt;

    fn setup() -> (MlpShape, Vec<f64>, Vec<f64>) {
        let shape = MlpShape::new(&[3, 5, 4, 1]);
        let mut g = rng::from_seed(11);
        let params: Vec<f64> = shape.init(1.0, &mut g);
        let rows: Vec<f64> = (0..4 * 3).map(|_| g.random::<f64>() * 2.0 - 1.0).collect();
        (shape, params, rows)
    }

    fn fd_check(shape: &MlpShape, params: &[f64], f: impl Fn(&[f64]) -> f64, grad: &[f64]) {
        let h = 1e-6;
        for i in 0..params.len() {
            let (mut a, mut b) = (params.to_vec(), params.to_vec());
            a[i] += h;
            b[i] -= h;
            let fd = (f(&a) - f(&b)) / (2.0 * h);
            assert!((fd - grad[i]).abs() < 1e-6 * (1.0 + fd.abs()), "param {i} of {:?}: fd {fd} vs {}", shape.sizes(), grad[i]);
        }
    }

    #[test]
    fn tangent_backward_matches_finite_differences_of_the_directional_derivative() {
        let (shape, params, rows) = setup();
        let mut g = rng::from_seed(12);
        let dirs: Vec<f64> = (0..rows.len()).map(|_| g.random::<f64>() - 0.5).collect();
        let (alpha, beta) = (vec![0.3, -1.0, 0.0, 2.0], vec![1.5, 0.5, -2.0, 0.25]);
        // Σ α f + β uᵀ∇_x f, with ∇_x f from the reverse pass.
        let objective = |p: &[f64]| {
            let (_, out, dx) = input_gradients(&shape, p, &rows);
            (0..4).map(|i| alpha[i] * out[i] + beta[i] * (0..3).map(|j| dirs[i * 3 + j] * dx[i * 3 + j]).sum::<f64>()).sum()
        };
        let mut grad = vec![0.0; params.len()];
        let (tape, _, _) = input_gradients(&shape, &params, &rows);
        tangent_backward(&shape, &params, &tape, &dirs, &alpha, &beta, &mut grad);
        fd_check(&shape, &params, objective, &grad);
    }

    #[test]
    fn penalties_by_hand_and_by_finite_differences() {
        let (shape, params, rows) = setup();
        for kind in [Penalty::UnitCost, Penalty::Squared] {
            let value = |p: &[f64]| penalty(&shape, p, &rows, kind, &mut vec![0.0; p.len()]);
            let mut grad = vec![0.0; params.len()];
            penalty(&shape, &params, &rows, kind, &mut grad);
            fd_check(&shape, &params, value, &grad);
        }
        // A linear network f(x) = w·x + b: ∇_x f = w everywhere.
        let lin = MlpShape::new(&[2, 1]);
        let p = vec![3.0, 4.0, 0.0];
        let x = vec![0.2, -0.1, 0.5, 0.5];
        assert!((penalty(&lin, &p, &x, Penalty::Squared, &mut [0.0; 3]) - 25.0).abs() < 1e-12);
        // s'(f) by hand at f = w·x: −σ(1−σ)/((σ+ε₂)² q).
        let mut want = 0.0;
        for r in x.chunks(2) {
            let f: f64 = 3.0 * r[0] + 4.0 * r[1];
            let s = 1.0 / (1.0 + (-f).exp());
            let q = 1.0 / (s + EPS2) - 1.0 + EPS2;
            let ds = -s * (1.0 - s) / ((s + EPS2) * (s + EPS2) * q);
            want += (ds.abs() * 5.0 - 1.0).powi(2) / 2.0;
        }
        assert!((penalty(&lin, &p, &x, Penalty::UnitCost, &mut [0.0; 3]) - want).abs() < 1e-12);
    }

    #[test]
    fn cost_transform_derivatives_match_finite_differences() {
        for f in [-3.0, -0.5, 0.0, 0.7, 4.0] {
            let (s, s1, s2) = cost_transform(f);
            let h = 1e-5;
            let (sp, s1p, _) = cost_transform(f + h);
            let (sm, s1m, _) = cost_transform(f - h);
            assert!(((sp - sm) / (2.0 * h) - s1).abs() < 1e-6, "s' at {f}");
            assert!(((s1p - s1m) / (2.0 * h) - s2).abs() < 1e-6, "s'' at {f}");
            // s ≈ −f away from the ε₂ corners.
            if f.abs() < 1.0 {
                assert!((s + f).abs() < 0.01, "s({f}) = {s}");
            }
        }
    }
}
