//! A multilayer perceptron with tanh hidden layers and a linear output,
//! its reverse mode (backprop) and forward mode (R-op) with respect to the
//! parameters.
//!
//! Parameters live in one flat vector (TRPO's conjugate gradient, Adam and
//! checkpoints all want it flat): for each layer, the weights `W` as an
//! `n_in × n_out` row-major matrix, then the bias `b`. A batch is a
//! row-major `batch × n_in` matrix; layer `l` computes
//! `z = a·W + b`, `a' = tanh(z)` (identity on the last layer).

use rand::RngExt;

use super::Scalar;
use crate::rng::SeededRng;

/// Most parameters (weights and biases) a network may have: 50 million,
/// 200 MB in `f32`, some 400 times the paper's largest network
/// (105 → 100 → 100 → 1). A fixed number rather than a check of the
/// machine's memory, so that a config is valid or not the same everywhere;
/// it turns `hidden = [100000, 100000]` into an error instead of a 40 GB
/// allocation.
pub const MAX_PARAMS: usize = 50_000_000;

/// Invalid layer sizes, each error with the sizes given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MlpError {
    /// Fewer than two sizes (an input and an output).
    #[error("network sizes {sizes:?}: need at least an input and an output size")]
    TooFewSizes {
        /// `[n_in, hidden..., n_out]` as given.
        sizes: Vec<usize>,
    },
    /// A layer of width zero.
    #[error("network sizes {sizes:?}: size {index} is 0; every layer needs at least one unit")]
    ZeroSize {
        /// `[n_in, hidden..., n_out]` as given.
        sizes: Vec<usize>,
        /// Position of the zero in `sizes`.
        index: usize,
    },
    /// More than [`MAX_PARAMS`] parameters.
    #[error("network sizes {sizes:?}: {params} parameters, more than the {max} allowed", max = MAX_PARAMS)]
    TooLarge {
        /// `[n_in, hidden..., n_out]` as given.
        sizes: Vec<usize>,
        /// Parameters the network would have (saturated at `u128::MAX`).
        params: u128,
    },
}

/// Checks `sizes = [n_in, hidden..., n_out]`: at least two entries, none
/// zero, at most [`MAX_PARAMS`] parameters. Config validation calls it so
/// that bad sizes are an error naming them, never a panic or an abort.
pub fn validate_sizes(sizes: &[usize]) -> Result<(), MlpError> {
    if sizes.len() < 2 {
        return Err(MlpError::TooFewSizes { sizes: sizes.to_vec() });
    }
    if let Some(index) = sizes.iter().position(|&s| s == 0) {
        return Err(MlpError::ZeroSize { sizes: sizes.to_vec(), index });
    }
    // u128: a product of two usizes plus a usize cannot overflow it, and
    // the running sum saturates.
    let params = sizes.windows(2).fold(0u128, |a, w| a.saturating_add(w[0] as u128 * w[1] as u128 + w[1] as u128));
    if params > MAX_PARAMS as u128 {
        return Err(MlpError::TooLarge { sizes: sizes.to_vec(), params });
    }
    Ok(())
}

/// Layer sizes and the offsets of their parameters in the flat vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MlpShape {
    sizes: Vec<usize>,
    offsets: Vec<usize>,
}

impl MlpShape {
    /// `sizes = [n_in, hidden..., n_out]`, valid by [`validate_sizes`];
    /// panics otherwise (use [`MlpShape::try_new`] on sizes from a user).
    pub fn new(sizes: &[usize]) -> Self {
        Self::try_new(sizes).unwrap_or_else(|e| panic!("{e}"))
    }

    /// `sizes = [n_in, hidden..., n_out]`, checked by [`validate_sizes`].
    pub fn try_new(sizes: &[usize]) -> Result<Self, MlpError> {
        validate_sizes(sizes)?;
        let mut offsets = vec![0];
        for w in sizes.windows(2) {
            offsets.push(offsets.last().unwrap() + w[0] * w[1] + w[1]);
        }
        Ok(Self { sizes: sizes.to_vec(), offsets })
    }

    /// `[n_in, hidden..., n_out]`.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Input width.
    pub fn n_in(&self) -> usize {
        self.sizes[0]
    }

    /// Output width.
    pub fn n_out(&self) -> usize {
        *self.sizes.last().unwrap()
    }

    /// Number of layers (weight matrices).
    pub fn layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// Length of the flat parameter vector.
    pub fn n_params(&self) -> usize {
        *self.offsets.last().unwrap()
    }

    /// `(W range, b range)` of layer `l` in the flat vector.
    fn ranges(&self, l: usize) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let start = self.offsets[l];
        let w_end = start + self.sizes[l] * self.sizes[l + 1];
        (start..w_end, w_end..self.offsets[l + 1])
    }

    /// PyTorch's default initialisation (weights and biases ~ U(±1/√n_in)),
    /// with the last layer's weights scaled by `last_scale` and its bias
    /// zeroed (the usual choice for policy and value heads: near-zero
    /// initial outputs).
    pub fn init<T: Scalar>(&self, last_scale: f64, rng: &mut SeededRng) -> Vec<T> {
        let mut p = vec![T::ZERO; self.n_params()];
        for l in 0..self.layers() {
            let bound = 1.0 / (self.sizes[l] as f64).sqrt();
            let last = l + 1 == self.layers();
            let (w, b) = self.ranges(l);
            for x in &mut p[w] {
                let u = rng.random::<f64>() * 2.0 * bound - bound;
                *x = T::from_f64(if last { u * last_scale } else { u });
            }
            for x in &mut p[b] {
                let u = rng.random::<f64>() * 2.0 * bound - bound;
                *x = T::from_f64(if last { 0.0 } else { u });
            }
        }
        p
    }
}

/// What a forward pass keeps for the backward and R-op passes: the input
/// and each layer's output (after tanh for hidden layers).
#[derive(Debug, Clone, Default)]
pub struct Tape<T> {
    batch: usize,
    acts: Vec<Vec<T>>,
}

impl<T: Scalar> Tape<T> {
    /// The network output of the recorded pass (`batch × n_out`).
    pub fn output(&self) -> &[T] {
        self.acts.last().map(Vec::as_slice).unwrap_or(&[])
    }

    /// Batch size of the recorded pass.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The input of layer `l` in the recorded pass (`batch × sizes[l]`):
    /// the network's input for `l = 0`, the output of layer `l − 1` (after
    /// tanh for a hidden layer) otherwise; `l = layers` is the output.
    pub fn activations(&self, l: usize) -> &[T] {
        &self.acts[l]
    }
}

/// Scratch buffers for backward and R-op passes, reused across calls.
#[derive(Debug, Clone, Default)]
pub struct Scratch<T> {
    a: Vec<T>,
    b: Vec<T>,
}

fn resize<T: Scalar>(v: &mut Vec<T>, n: usize) {
    v.clear();
    v.resize(n, T::ZERO);
}

/// Forward pass of `x` (`batch × n_in`), recorded on `tape`.
pub fn forward<T: Scalar>(shape: &MlpShape, params: &[T], x: &[T], batch: usize, tape: &mut Tape<T>) {
    assert_eq!(params.len(), shape.n_params(), "parameter vector length");
    assert_eq!(x.len(), batch * shape.n_in(), "input is not batch × n_in");
    tape.batch = batch;
    tape.acts.resize(shape.sizes.len(), Vec::new());
    tape.acts[0].clear();
    tape.acts[0].extend_from_slice(x);
    for l in 0..shape.layers() {
        let (n_in, n_out) = (shape.sizes[l], shape.sizes[l + 1]);
        let (w, b) = shape.ranges(l);
        let (before, after) = tape.acts.split_at_mut(l + 1);
        let (input, out) = (&before[l], &mut after[0]);
        // Broadcast the bias into the output, then accumulate a·W.
        out.clear();
        for _ in 0..batch {
            out.extend_from_slice(&params[b.clone()]);
        }
        T::gemm(batch, n_in, n_out, T::ONE, input, false, &params[w], false, T::ONE, out);
        if l + 1 < shape.layers() {
            T::tanh_in_place(out);
        }
    }
}

/// Reverse pass: given `dy = ∂L/∂output` (`batch × n_out`) of the pass on
/// `tape`, adds `∂L/∂params` into `grad` and, if `dx` is given, writes
/// `∂L/∂input` into it.
pub fn backward<T: Scalar>(
    shape: &MlpShape,
    params: &[T],
    tape: &Tape<T>,
    dy: &[T],
    grad: &mut [T],
    dx: Option<&mut [T]>,
    scratch: &mut Scratch<T>,
) {
    assert_eq!(grad.len(), shape.n_params(), "gradient vector length");
    reverse(shape, params, tape, dy, Some(grad), dx, scratch);
}

/// Reverse pass for the input alone: writes `∂L/∂input` of the pass on
/// `tape` into `dx` (`batch × n_in`), the same numbers as [`backward`]'s
/// `dx`, without forming the parameter gradient (input-gradient penalties
/// need only ∇_x, and the parameter gradient's GEMMs are half of a
/// reverse pass).
pub fn input_backward<T: Scalar>(shape: &MlpShape, params: &[T], tape: &Tape<T>, dy: &[T], dx: &mut [T], scratch: &mut Scratch<T>) {
    reverse(shape, params, tape, dy, None, Some(dx), scratch);
}

/// [`backward`] with the parameter gradient optional.
fn reverse<T: Scalar>(
    shape: &MlpShape,
    params: &[T],
    tape: &Tape<T>,
    dy: &[T],
    mut grad: Option<&mut [T]>,
    dx: Option<&mut [T]>,
    scratch: &mut Scratch<T>,
) {
    let batch = tape.batch;
    assert_eq!(dy.len(), batch * shape.n_out(), "dy is not batch × n_out");
    let Scratch { a: dz, b: da } = scratch;
    dz.clear();
    dz.extend_from_slice(dy);
    let mut dx = dx;
    for l in (0..shape.layers()).rev() {
        let (n_in, n_out) = (shape.sizes[l], shape.sizes[l + 1]);
        let (w, b) = shape.ranges(l);
        let input = &tape.acts[l];
        if let Some(grad) = grad.as_deref_mut() {
            // dW += aᵀ·dz ; db += Σ_batch dz.
            T::gemm(n_in, batch, n_out, T::ONE, input, true, dz, false, T::ONE, &mut grad[w.clone()]);
            let gb = &mut grad[b];
            for row in dz.chunks_exact(n_out) {
                for (g, &d) in gb.iter_mut().zip(row) {
                    *g += d;
                }
            }
        }
        if l == 0 && dx.is_none() {
            break;
        }
        // da = dz·Wᵀ, then through tanh: dz' = da ⊙ (1 − a²).
        resize(da, batch * n_in);
        T::gemm(batch, n_out, n_in, T::ONE, dz, false, &params[w], true, T::ZERO, da);
        if l == 0 {
            if let Some(dx) = dx.take() {
                dx.copy_from_slice(da);
            }
            break;
        }
        for (d, &a) in da.iter_mut().zip(input) {
            *d *= T::ONE - a * a;
        }
        std::mem::swap(dz, da);
    }
}

/// Forward mode in parameter space (the R-op): the directional derivative
/// `J·v` of the output of the pass on `tape` along the parameter direction
/// `v`, written into `jv` (`batch × n_out`).
pub fn jvp<T: Scalar>(shape: &MlpShape, params: &[T], tape: &Tape<T>, v: &[T], jv: &mut Vec<T>, scratch: &mut Scratch<T>) {
    let batch = tape.batch;
    assert_eq!(v.len(), shape.n_params(), "direction vector length");
    let Scratch { a: dot_a, b: dot_z } = scratch;
    // ȧ_0 = 0: the input does not depend on the parameters.
    dot_a.clear();
    for l in 0..shape.layers() {
        let (n_in, n_out) = (shape.sizes[l], shape.sizes[l + 1]);
        let (w, b) = shape.ranges(l);
        // ż = ȧ·W + a·Ẇ + ḃ.
        dot_z.clear();
        for _ in 0..batch {
            dot_z.extend_from_slice(&v[b.clone()]);
        }
        T::gemm(batch, n_in, n_out, T::ONE, &tape.acts[l], false, &v[w.clone()], false, T::ONE, dot_z);
        if l > 0 {
            T::gemm(batch, n_in, n_out, T::ONE, dot_a, false, &params[w], false, T::ONE, dot_z);
        }
        if l + 1 < shape.layers() {
            // ȧ' = (1 − a'²) ⊙ ż.
            for (z, &a) in dot_z.iter_mut().zip(&tape.acts[l + 1]) {
                *z *= T::ONE - a * a;
            }
        }
        std::mem::swap(dot_a, dot_z);
    }
    jv.clear();
    jv.extend_from_slice(dot_a);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    /// Issue #16, item 6: zero widths and oversized networks are errors
    /// naming the sizes (they panicked, or aborted on a 40 GB allocation).
    #[test]
    fn bad_sizes_are_errors_that_name_them() {
        assert_eq!(validate_sizes(&[11, 0, 100, 3]), Err(MlpError::ZeroSize { sizes: vec![11, 0, 100, 3], index: 1 }));
        assert!(matches!(MlpShape::try_new(&[11, 0]), Err(MlpError::ZeroSize { index: 1, .. })));
        assert!(matches!(validate_sizes(&[11]), Err(MlpError::TooFewSizes { .. })));
        let err = MlpShape::try_new(&[11, 100_000, 100_000, 3]).unwrap_err();
        assert!(matches!(err, MlpError::TooLarge { params, .. } if params > 10_000_000_000));
        assert!(err.to_string().contains("[11, 100000, 100000, 3]") && err.to_string().contains("50000000"), "{err}");
        assert!(matches!(validate_sizes(&[usize::MAX, usize::MAX, 1]), Err(MlpError::TooLarge { .. })));
        // The paper's networks, and the cap itself, are fine.
        assert!(validate_sizes(&[105, 100, 100, 8]).is_ok());
        assert!(validate_sizes(&[1, MAX_PARAMS / 3 - 1, 1]).is_ok());
        assert_eq!(MlpShape::try_new(&[4, 7, 3]).unwrap().n_params(), 4 * 7 + 7 + 7 * 3 + 3);
    }

    fn setup() -> (MlpShape, Vec<f64>, Vec<f64>, usize) {
        let shape = MlpShape::new(&[4, 7, 5, 3]);
        let mut g = rng::from_seed(1);
        let params: Vec<f64> = shape.init(1.0, &mut g);
        let batch = 6;
        let x: Vec<f64> = (0..batch * 4).map(|_| g.random::<f64>() * 4.0 - 2.0).collect();
        (shape, params, x, batch)
    }

    /// L = Σ c ⊙ output for fixed weights c, so ∂L/∂output = c.
    fn loss(shape: &MlpShape, p: &[f64], x: &[f64], batch: usize, c: &[f64]) -> f64 {
        let mut tape = Tape::default();
        forward(shape, p, x, batch, &mut tape);
        tape.output().iter().zip(c).map(|(o, c)| o * c).sum()
    }

    #[test]
    fn backward_matches_finite_differences() {
        let (shape, params, x, batch) = setup();
        let c: Vec<f64> = (0..batch * 3).map(|i| ((i * 7) % 5) as f64 - 2.0).collect();
        let mut tape = Tape::default();
        forward(&shape, &params, &x, batch, &mut tape);
        let mut grad = vec![0.0; shape.n_params()];
        let mut dx = vec![0.0; x.len()];
        backward(&shape, &params, &tape, &c, &mut grad, Some(&mut dx), &mut Scratch::default());
        let h = 1e-6;
        for i in 0..shape.n_params() {
            let (mut plus, mut minus) = (params.clone(), params.clone());
            plus[i] += h;
            minus[i] -= h;
            let fd = (loss(&shape, &plus, &x, batch, &c) - loss(&shape, &minus, &x, batch, &c)) / (2.0 * h);
            assert!((fd - grad[i]).abs() < 1e-7 * (1.0 + fd.abs()), "param {i}: {fd} vs {}", grad[i]);
        }
        for i in 0..x.len() {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[i] += h;
            minus[i] -= h;
            let fd = (loss(&shape, &params, &plus, batch, &c) - loss(&shape, &params, &minus, batch, &c)) / (2.0 * h);
            assert!((fd - dx[i]).abs() < 1e-7 * (1.0 + fd.abs()), "input {i}: {fd} vs {}", dx[i]);
        }
    }

    /// The input-only reverse pass gives backward's ∇_x bit for bit, in
    /// f32 on a batch large enough for the packed GEMM.
    #[test]
    fn input_backward_is_backwards_dx() {
        let shape = MlpShape::new(&[14, 100, 100, 1]);
        let mut g = rng::from_seed(5);
        let params: Vec<f32> = shape.init(1.0, &mut g);
        let batch = 64;
        let x: Vec<f32> = (0..batch * 14).map(|i| ((i * 37) % 11) as f32 / 5.0 - 1.0).collect();
        let mut tape = Tape::default();
        forward(&shape, &params, &x, batch, &mut tape);
        let dy: Vec<f32> = (0..batch).map(|i| (i % 3) as f32 - 0.5).collect();
        let (mut dx, mut dx_only) = (vec![0.0f32; x.len()], vec![7.0f32; x.len()]);
        let mut grad = vec![0.0f32; params.len()];
        backward(&shape, &params, &tape, &dy, &mut grad, Some(&mut dx), &mut Scratch::default());
        input_backward(&shape, &params, &tape, &dy, &mut dx_only, &mut Scratch::default());
        assert!(dx.iter().any(|&v| v != 0.0));
        assert_eq!(dx.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), dx_only.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        // The tape's layer inputs: x itself, then batch × 100, batch × 100, batch × 1.
        assert_eq!(tape.activations(0), &x[..]);
        assert_eq!((tape.activations(1).len(), tape.activations(3)), (batch * 100, tape.output()));
    }

    #[test]
    fn jvp_matches_finite_differences_and_is_the_transpose_of_backward() {
        let (shape, params, x, batch) = setup();
        let mut g = rng::from_seed(2);
        let v: Vec<f64> = (0..shape.n_params()).map(|_| g.random::<f64>() - 0.5).collect();
        let mut tape = Tape::default();
        forward(&shape, &params, &x, batch, &mut tape);
        let mut jv = Vec::new();
        jvp(&shape, &params, &tape, &v, &mut jv, &mut Scratch::default());
        let h = 1e-6;
        let shifted = |s: f64| -> Vec<f64> {
            let p: Vec<f64> = params.iter().zip(&v).map(|(p, v)| p + s * v).collect();
            let mut t = Tape::default();
            forward(&shape, &p, &x, batch, &mut t);
            t.output().to_vec()
        };
        let (plus, minus) = (shifted(h), shifted(-h));
        for i in 0..jv.len() {
            let fd = (plus[i] - minus[i]) / (2.0 * h);
            assert!((fd - jv[i]).abs() < 1e-7, "output {i}: {fd} vs {}", jv[i]);
        }
        // ⟨u, J v⟩ = ⟨Jᵀ u, v⟩.
        let u: Vec<f64> = (0..jv.len()).map(|_| g.random::<f64>() - 0.5).collect();
        let mut jtu = vec![0.0; shape.n_params()];
        backward(&shape, &params, &tape, &u, &mut jtu, None, &mut Scratch::default());
        let lhs: f64 = u.iter().zip(&jv).map(|(a, b)| a * b).sum();
        let rhs: f64 = jtu.iter().zip(&v).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-12 * (1.0 + lhs.abs()));
    }

    #[test]
    fn f32_agrees_with_f64() {
        let (shape, params, x, batch) = setup();
        let p32: Vec<f32> = params.iter().map(|&p| p as f32).collect();
        let x32: Vec<f32> = x.iter().map(|&p| p as f32).collect();
        let (mut t64, mut t32) = (Tape::default(), Tape::default());
        forward(&shape, &params, &x, batch, &mut t64);
        forward(&shape, &p32, &x32, batch, &mut t32);
        for (a, b) in t64.output().iter().zip(t32.output()) {
            assert!((a - f64::from(*b)).abs() < 1e-5);
        }
    }

    #[test]
    fn init_scales_the_last_layer() {
        let shape = MlpShape::new(&[3, 10, 2]);
        let p: Vec<f64> = shape.init(0.1, &mut rng::from_seed(0));
        let (w, b) = shape.ranges(1);
        assert!(p[w].iter().all(|x| x.abs() <= 0.1 / 10f64.sqrt()));
        assert!(p[b].iter().all(|&x| x == 0.0));
        let (w0, _) = shape.ranges(0);
        assert!(p[w0].iter().any(|x| x.abs() > 0.1 / 3f64.sqrt()));
    }
}
