//! Explicit MLP over a pluggable GEMM (matrixmultiply sgemm/dgemm, or faer).
//! Row-major everywhere. Layer l: W_l is [in x out] row-major, b_l is [out].
//! All parameters live in one flat vector (easy Adam / CG / R-op directions).

use std::ops::{Add, AddAssign, Div, Mul, Sub};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Backend {
    MatrixMultiply,
    Faer,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TanhKind {
    Fast,
    Std,
}

pub trait Float:
    Copy
    + Default
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + AddAssign
    + Send
    + Sync
    + std::fmt::Debug
    + 'static
{
    const ZERO: Self;
    const ONE: Self;
    fn from_f64(x: f64) -> Self;
    fn to_f64(self) -> f64;
    fn sqrt(self) -> Self;
    fn tanh_std(self) -> Self;
    fn tanh_fast(self) -> Self;
    /// C = alpha * A B + beta * C, beta must be 0 or 1. Strides in elements.
    #[allow(clippy::too_many_arguments)]
    unsafe fn gemm(
        backend: Backend,
        m: usize, k: usize, n: usize,
        alpha: Self,
        a: *const Self, rsa: isize, csa: isize,
        b: *const Self, rsb: isize, csb: isize,
        beta: Self,
        c: *mut Self, rsc: isize, csc: isize,
    );
}

// ---------- fast tanh ----------

/// f32: tanh(x) = sign(x)(1 − e)/(1 + e), e = exp(−2|x|), with the same
/// branch-free Cody–Waite exp (degree-7 Taylor) as src/nn/scalar.rs.
#[inline(always)]
pub fn tanh_fast_f32(x: f32) -> f32 {
    let ax = x.abs().min(9.0);
    let y = -2.0 * ax;
    const ROUND: f32 = 12_582_912.0; // 1.5·2^23
    let n = (y * std::f32::consts::LOG2_E + ROUND) - ROUND;
    let r = (y - n * 0.693_145_75) - n * 1.428_606_8e-6;
    let mut p = 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    let e = p * f32::from_bits(((n as i32 + 127) as u32) << 23);
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// f64: tanh(x) = (e-1)/(e+1), e = exp(2x), with a branch-free
/// Cody-Waite exp (degree-13 Taylor on |r| <= ln2/2, 2^n via integer bit ops).
#[inline(always)]
pub fn tanh_fast_f64(x: f64) -> f64 {
    const CLAMP: f64 = 19.0; // tanh(19) == 1.0 in f64 (1 - 6e-17)
    let x = if x > CLAMP { CLAMP } else { x };
    let x = if x < -CLAMP { -CLAMP } else { x };
    let y = 2.0 * x;
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const MAGIC: f64 = 6755399441055744.0; // 1.5 * 2^52
    const LN2_HI: f64 = 6.93147180369123816490e-01;
    const LN2_LO: f64 = 1.90821492927058770002e-10;
    let t = y * LOG2E + MAGIC;
    let n = t - MAGIC;
    let r = y - n * LN2_HI - n * LN2_LO;
    // Horner, 1/k! coefficients k = 13..0
    let mut p = 1.0 / 6227020800.0;
    p = p * r + 1.0 / 479001600.0;
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    let ni = t.to_bits().wrapping_sub(MAGIC.to_bits()); // n as two's complement
    let scale = f64::from_bits(ni.wrapping_add(1023) << 52);
    let e = p * scale;
    (e - 1.0) / (e + 1.0)
}

macro_rules! impl_float {
    ($t:ty, $mm:path, $fast:ident) => {
        impl Float for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            #[inline(always)]
            fn from_f64(x: f64) -> Self { x as $t }
            #[inline(always)]
            fn to_f64(self) -> f64 { self as f64 }
            #[inline(always)]
            fn sqrt(self) -> Self { <$t>::sqrt(self) }
            #[inline(always)]
            fn tanh_std(self) -> Self { <$t>::tanh(self) }
            #[inline(always)]
            fn tanh_fast(self) -> Self { $fast(self) }
            #[inline]
            unsafe fn gemm(
                backend: Backend,
                m: usize, k: usize, n: usize,
                alpha: Self,
                a: *const Self, rsa: isize, csa: isize,
                b: *const Self, rsb: isize, csb: isize,
                beta: Self,
                c: *mut Self, rsc: isize, csc: isize,
            ) {
                unsafe {
                    match backend {
                        Backend::MatrixMultiply => {
                            $mm(m, k, n, alpha, a, rsa, csa, b, rsb, csb, beta, c, rsc, csc)
                        }
                        Backend::Faer => {
                            use faer::{Accum, MatMut, MatRef, Par};
                            let lhs = MatRef::<$t>::from_raw_parts(a, m, k, rsa, csa);
                            let rhs = MatRef::<$t>::from_raw_parts(b, k, n, rsb, csb);
                            let dst = MatMut::<$t>::from_raw_parts_mut(c, m, n, rsc, csc);
                            let acc = if beta == 0.0 { Accum::Replace } else { Accum::Add };
                            faer::linalg::matmul::matmul(dst, acc, lhs, rhs, alpha, Par::Seq);
                        }
                    }
                }
            }
        }
    };
}
impl_float!(f32, matrixmultiply::sgemm, tanh_fast_f32);
impl_float!(f64, matrixmultiply::dgemm, tanh_fast_f64);

#[derive(Clone)]
pub struct Mlp<T: Float> {
    pub sizes: Vec<usize>,
    pub params: Vec<T>,
    /// (w_offset, b_offset) per layer
    pub offs: Vec<(usize, usize)>,
    pub backend: Backend,
    pub tanh: TanhKind,
    /// use a plain axpy loop instead of GEMM when batch == 1
    pub gemv1: bool,
}

/// Workspace: activations and scratch for a fixed max batch.
pub struct Work<T: Float> {
    pub batch: usize,
    /// acts[0] = input, acts[l+1] = output of layer l (tanh applied for hidden)
    pub acts: Vec<Vec<T>>,
    /// R{acts}: r[l+1] = R-op of layer l output (r[0] is zero and unused)
    pub racts: Vec<Vec<T>>,
    /// delta buffers per layer boundary
    pub deltas: Vec<Vec<T>>,
}

impl<T: Float> Mlp<T> {
    pub fn new(sizes: &[usize], backend: Backend, tanh: TanhKind, seed: u64) -> Self {
        let mut offs = Vec::new();
        let mut n = 0;
        for w in sizes.windows(2) {
            offs.push((n, n + w[0] * w[1]));
            n += w[0] * w[1] + w[1];
        }
        let mut rng = crate::Rng(seed);
        let mut params = vec![T::ZERO; n];
        for (l, w) in sizes.windows(2).enumerate() {
            let s = (1.0 / w[0] as f64).sqrt();
            let (wo, bo) = offs[l];
            for i in 0..w[0] * w[1] {
                params[wo + i] = T::from_f64(rng.normal() * s);
            }
            for i in 0..w[1] {
                params[bo + i] = T::from_f64(rng.normal() * 0.1);
            }
        }
        Mlp { sizes: sizes.to_vec(), params, offs, backend, tanh, gemv1: false }
    }

    pub fn nparams(&self) -> usize {
        self.params.len()
    }
    pub fn nlayers(&self) -> usize {
        self.sizes.len() - 1
    }

    pub fn work(&self, batch: usize) -> Work<T> {
        let acts: Vec<Vec<T>> = self.sizes.iter().map(|&s| vec![T::ZERO; batch * s]).collect();
        Work { batch, racts: acts.clone(), deltas: acts.clone(), acts }
    }

    #[inline]
    fn act(&self, s: &mut [T]) {
        match self.tanh {
            TanhKind::Fast => s.iter_mut().for_each(|v| *v = v.tanh_fast()),
            TanhKind::Std => s.iter_mut().for_each(|v| *v = v.tanh_std()),
        }
    }

    /// Forward pass over `batch` rows of `x`; output is `w.acts.last()[..batch*out]`.
    pub fn forward(&self, x: &[T], batch: usize, w: &mut Work<T>) {
        assert!(batch <= w.batch);
        let ni = self.sizes[0];
        w.acts[0][..batch * ni].copy_from_slice(&x[..batch * ni]);
        let nl = self.nlayers();
        for l in 0..nl {
            let (din, dout) = (self.sizes[l], self.sizes[l + 1]);
            let (wo, bo) = self.offs[l];
            let (lo, hi) = w.acts.split_at_mut(l + 1);
            let inp = &lo[l][..batch * din];
            let out = &mut hi[0][..batch * dout];
            let bias = &self.params[bo..bo + dout];
            for row in out.chunks_exact_mut(dout) {
                row.copy_from_slice(bias);
            }
            if batch == 1 && self.gemv1 {
                // out += sum_i x_i * W[i, :]  (axpy over contiguous rows, vectorises)
                let wm = &self.params[wo..wo + din * dout];
                for (&xi, wrow) in inp.iter().zip(wm.chunks_exact(dout)) {
                    for (o, &wv) in out.iter_mut().zip(wrow) {
                        *o += xi * wv;
                    }
                }
            } else {
                unsafe {
                    T::gemm(
                        self.backend, batch, din, dout, T::ONE,
                        inp.as_ptr(), din as isize, 1,
                        self.params[wo..].as_ptr(), dout as isize, 1,
                        T::ONE, out.as_mut_ptr(), dout as isize, 1,
                    );
                }
            }
            if l + 1 < nl {
                self.act(out);
            }
        }
    }

    /// Backward given dL/dy (batch x out). Writes parameter gradient into `grad`
    /// (overwrites) and dL/dx into `dx` (batch x in). Uses activations from forward.
    pub fn backward(&self, dy: &[T], batch: usize, w: &mut Work<T>, grad: &mut [T], dx: &mut [T]) {
        let nl = self.nlayers();
        let nout = self.sizes[nl];
        w.deltas[nl][..batch * nout].copy_from_slice(&dy[..batch * nout]);
        for l in (0..nl).rev() {
            let (din, dout) = (self.sizes[l], self.sizes[l + 1]);
            let (wo, bo) = self.offs[l];
            let (lo, hi) = w.deltas.split_at_mut(l + 1);
            let delta = &hi[0][..batch * dout];
            let inp = &w.acts[l][..batch * din];
            // dW = inp^T delta   [din x dout]
            unsafe {
                T::gemm(
                    self.backend, din, batch, dout, T::ONE,
                    inp.as_ptr(), 1, din as isize,
                    delta.as_ptr(), dout as isize, 1,
                    T::ZERO, grad[wo..].as_mut_ptr(), dout as isize, 1,
                );
            }
            // db = colsum(delta)
            let gb = &mut grad[bo..bo + dout];
            gb.iter_mut().for_each(|v| *v = T::ZERO);
            for row in delta.chunks_exact(dout) {
                for (g, &d) in gb.iter_mut().zip(row) {
                    *g += d;
                }
            }
            // dprev = delta W^T  [batch x din]
            let dprev: &mut [T] = if l > 0 { &mut lo[l][..batch * din] } else { &mut dx[..batch * din] };
            unsafe {
                T::gemm(
                    self.backend, batch, dout, din, T::ONE,
                    delta.as_ptr(), dout as isize, 1,
                    self.params[wo..].as_ptr(), 1, dout as isize,
                    T::ZERO, dprev.as_mut_ptr(), din as isize, 1,
                );
            }
            if l > 0 {
                // through tanh: * (1 - h^2), h = acts[l]
                for (d, &h) in dprev.iter_mut().zip(inp) {
                    *d = *d * (T::ONE - h * h);
                }
            }
        }
    }

    /// R-op (forward-mode JVP w.r.t. parameters): given direction `v` (flat, like params),
    /// computes J v at the outputs into `w.racts.last()`. Uses activations from forward.
    pub fn rop(&self, v: &[T], batch: usize, w: &mut Work<T>) {
        let nl = self.nlayers();
        for l in 0..nl {
            let (din, dout) = (self.sizes[l], self.sizes[l + 1]);
            let (wo, bo) = self.offs[l];
            let (lo, hi) = w.racts.split_at_mut(l + 1);
            let rout = &mut hi[0][..batch * dout];
            let vb = &v[bo..bo + dout];
            for row in rout.chunks_exact_mut(dout) {
                row.copy_from_slice(vb);
            }
            let inp = &w.acts[l][..batch * din];
            unsafe {
                // + inp vW
                T::gemm(
                    self.backend, batch, din, dout, T::ONE,
                    inp.as_ptr(), din as isize, 1,
                    v[wo..].as_ptr(), dout as isize, 1,
                    T::ONE, rout.as_mut_ptr(), dout as isize, 1,
                );
                if l > 0 {
                    // + R{inp} W
                    let rin = &lo[l][..batch * din];
                    T::gemm(
                        self.backend, batch, din, dout, T::ONE,
                        rin.as_ptr(), din as isize, 1,
                        self.params[wo..].as_ptr(), dout as isize, 1,
                        T::ONE, rout.as_mut_ptr(), dout as isize, 1,
                    );
                }
            }
            if l + 1 < nl {
                let h = &w.acts[l + 1][..batch * dout];
                for (r, &h) in rout.iter_mut().zip(h) {
                    *r = *r * (T::ONE - h * h);
                }
            }
        }
    }

    /// Fisher-vector product for a Gaussian policy with fixed std (M = I / (sigma^2 N)):
    /// out = J^T M J v. Forward activations must be current. Scratch `dy`, `dx`.
    pub fn fvp(&self, v: &[T], batch: usize, w: &mut Work<T>, out: &mut [T], dy: &mut [T], dx: &mut [T]) {
        self.rop(v, batch, w);
        let nout = *self.sizes.last().unwrap();
        let scale = T::from_f64(1.0 / batch as f64);
        let jv = &w.racts[self.nlayers()][..batch * nout];
        for (d, &j) in dy.iter_mut().zip(jv) {
            *d = j * scale;
        }
        self.backward(dy, batch, w, out, dx);
    }
}

pub struct Adam<T: Float> {
    m: Vec<T>,
    v: Vec<T>,
    t: i32,
    lr: f64,
}

impl<T: Float> Adam<T> {
    pub fn new(n: usize, lr: f64) -> Self {
        Adam { m: vec![T::ZERO; n], v: vec![T::ZERO; n], t: 0, lr }
    }
    pub fn step(&mut self, p: &mut [T], g: &[T]) {
        self.t += 1;
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8f64);
        let bc1 = 1.0 - b1.powi(self.t);
        let bc2 = 1.0 - b2.powi(self.t);
        let a = T::from_f64(self.lr / bc1);
        let ibc2 = T::from_f64(1.0 / bc2);
        let (b1t, b2t) = (T::from_f64(b1), T::from_f64(b2));
        let (ob1, ob2) = (T::from_f64(1.0 - b1), T::from_f64(1.0 - b2));
        let eps = T::from_f64(eps);
        for (((p, &g), m), v) in p.iter_mut().zip(g).zip(self.m.iter_mut()).zip(self.v.iter_mut()) {
            *m = b1t * *m + ob1 * g;
            *v = b2t * *v + ob2 * g * g;
            *p = *p - a * *m / ((*v * ibc2).sqrt() + eps);
        }
    }
}

/// MSE loss gradient dL/dy for L = mean((y - t)^2)
pub fn mse_grad<T: Float>(y: &[T], t: &[T], dy: &mut [T]) {
    let s = T::from_f64(2.0 / y.len() as f64);
    for ((d, &y), &t) in dy.iter_mut().zip(y).zip(t) {
        *d = (y - t) * s;
    }
}
