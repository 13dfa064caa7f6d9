//! The floating-point types the networks run in, with the two kernels that
//! dominate their cost: matrix products and tanh.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A network number type: `f32` for training (twice the GEMM throughput),
/// `f64` for the gradient checks (finite differences need the precision).
pub trait Scalar:
    Copy
    + Default
    + Debug
    + PartialOrd
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// Zero.
    const ZERO: Self;
    /// One.
    const ONE: Self;
    /// Conversion from `f64` (rounding).
    fn from_f64(x: f64) -> Self;
    /// Conversion to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;

    /// `C ← α·A·B + β·C` for row-major `A` (m×k), `B` (k×n), `C` (m×n);
    /// `a_t`/`b_t` read `A`/`B` transposed from their stored layout
    /// (k×m, resp. n×k).
    #[allow(clippy::too_many_arguments)]
    fn gemm(m: usize, k: usize, n: usize, alpha: Self, a: &[Self], a_t: bool, b: &[Self], b_t: bool, beta: Self, c: &mut [Self]);

    /// `x ← tanh(x)` for every element, by a branch-free formula that the
    /// compiler vectorises (libm's scalar tanh would dominate a forward
    /// pass). Absolute error within a few units in the last place of 1.
    fn tanh_in_place(xs: &mut [Self]);
}

/// Rows of `A` up to which [`small_gemm`] beats packing for the GEMM kernel
/// (acting on one observation is the hot case).
const SMALL_M: usize = 4;

/// `C ← α·A·B + β·C` for a few rows of `A`, `B` not transposed: each row of
/// C is a sum of rows of B (contiguous, so it vectorises). The arguments
/// are BLAS's, in BLAS's order.
#[allow(clippy::too_many_arguments)]
fn small_gemm<T: Scalar>(m: usize, k: usize, n: usize, alpha: T, a: &[T], a_t: bool, b: &[T], beta: T, c: &mut [T]) {
    for r in 0..m {
        let row = &mut c[r * n..(r + 1) * n];
        if beta == T::ZERO {
            row.fill(T::ZERO);
        } else if beta != T::ONE {
            for x in row.iter_mut() {
                *x *= beta;
            }
        }
        for i in 0..k {
            let coef = alpha * if a_t { a[i * m + r] } else { a[r * k + i] };
            for (x, &bv) in row.iter_mut().zip(&b[i * n..(i + 1) * n]) {
                *x += coef * bv;
            }
        }
    }
}

macro_rules! gemm_impl {
    ($f:path, $m:ident, $k:ident, $n:ident, $alpha:ident, $a:ident, $a_t:ident, $b:ident, $b_t:ident, $beta:ident, $c:ident) => {{
        assert!($a.len() >= $m * $k && $b.len() >= $k * $n && $c.len() >= $m * $n, "gemm: buffers too small");
        if $m <= SMALL_M && !$b_t {
            return small_gemm($m, $k, $n, $alpha, $a, $a_t, $b, $beta, $c);
        }
        // Row-major strides: A is m×k (or stored k×m when transposed).
        let (rsa, csa) = if $a_t { (1, $m as isize) } else { ($k as isize, 1) };
        let (rsb, csb) = if $b_t { (1, $k as isize) } else { ($n as isize, 1) };
        // SAFETY: the asserts above bound every index the strides reach.
        unsafe {
            $f($m, $k, $n, $alpha, $a.as_ptr(), rsa, csa, $b.as_ptr(), rsb, csb, $beta, $c.as_mut_ptr(), $n as isize, 1);
        }
    }};
}

impl Scalar for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    fn gemm(m: usize, k: usize, n: usize, alpha: Self, a: &[Self], a_t: bool, b: &[Self], b_t: bool, beta: Self, c: &mut [Self]) {
        gemm_impl!(matrixmultiply::sgemm, m, k, n, alpha, a, a_t, b, b_t, beta, c)
    }
    fn tanh_in_place(xs: &mut [Self]) {
        for x in xs {
            *x = tanh_f32(*x);
        }
    }
}

impl Scalar for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn from_f64(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn gemm(m: usize, k: usize, n: usize, alpha: Self, a: &[Self], a_t: bool, b: &[Self], b_t: bool, beta: Self, c: &mut [Self]) {
        gemm_impl!(matrixmultiply::dgemm, m, k, n, alpha, a, a_t, b, b_t, beta, c)
    }
    fn tanh_in_place(xs: &mut [Self]) {
        for x in xs {
            *x = tanh_f64(*x);
        }
    }
}

/// tanh(x) = sign(x)·(1 − e)/(1 + e) with e = exp(−2|x|), |x| clamped
/// where tanh rounds to ±1 anyway.
#[inline(always)]
fn tanh_f32(x: f32) -> f32 {
    // A comparison, not `min`: NaN must propagate (min would return 9).
    let ax = x.abs();
    let ax = if ax > 9.0 { 9.0 } else { ax };
    let e = exp_neg_f32(-2.0 * ax);
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

#[inline(always)]
fn tanh_f64(x: f64) -> f64 {
    let ax = x.abs();
    let ax = if ax > 19.5 { 19.5 } else { ax };
    let e = exp_neg_f64(-2.0 * ax);
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// exp(y) for y ∈ [−18, 0]: y = n·ln2 + r with |r| ≤ ln2/2 (Cody–Waite
/// split of ln2), e^r by its Taylor polynomial to degree 7 (relative error
/// below 2e-8), 2^n assembled in the exponent bits.
#[inline(always)]
fn exp_neg_f32(y: f32) -> f32 {
    const ROUND: f32 = 12_582_912.0; // 1.5·2^23: adding it rounds to an integer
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
    p * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// As [`exp_neg_f32`] for y ∈ [−39, 0], Taylor to degree 13 (relative
/// error below 1e-16).
#[inline(always)]
fn exp_neg_f64(y: f64) -> f64 {
    const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5·2^52
    // fdlibm's split of ln 2 (its high part has zeros in the low bits, so
    // n·LN2_HI is exact); written as the f64 values themselves.
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let n = (y * std::f64::consts::LOG2_E + ROUND) - ROUND;
    let r = (y - n * LN2_HI) - n * LN2_LO;
    // Horner over 1/k!, k = 13 down to 0.
    let mut p = 1.0 / 6_227_020_800.0;
    for inv_fact in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + inv_fact;
    }
    p * f64::from_bits(((n as i64 + 1023) as u64) << 52)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_tanh_is_accurate() {
        let mut worst32: f64 = 0.0;
        let mut worst64: f64 = 0.0;
        for i in -40_000..=40_000 {
            let x = i as f64 * 5e-4;
            let mut a = [x as f32];
            f32::tanh_in_place(&mut a);
            worst32 = worst32.max((f64::from(a[0]) - x.tanh()).abs());
            let mut b = [x];
            f64::tanh_in_place(&mut b);
            worst64 = worst64.max((b[0] - x.tanh()).abs());
        }
        assert!(worst32 < 3e-7, "f32 tanh error {worst32:e}");
        assert!(worst64 < 1e-15, "f64 tanh error {worst64:e}");
        let mut nan = [f32::NAN];
        f32::tanh_in_place(&mut nan);
        assert!(nan[0].is_nan(), "NaN propagates");
        let mut nan64 = [f64::NAN];
        f64::tanh_in_place(&mut nan64);
        assert!(nan64[0].is_nan(), "NaN propagates");
        let mut big = [1e30_f32, -1e30, 0.0, -0.0];
        f32::tanh_in_place(&mut big);
        assert_eq!(big[..2], [1.0, -1.0]);
        assert_eq!(big[2].to_bits(), 0.0_f32.to_bits());
        assert_eq!(big[3].to_bits(), (-0.0_f32).to_bits());
    }

    #[test]
    fn gemm_handles_transposes() {
        // A = [[1,2,3],[4,5,6]] (2×3), B = [[1,0],[0,1],[1,1]] (3×2).
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut c = [0.0; 4];
        f64::gemm(2, 3, 2, 1.0, &a, false, &b, false, 0.0, &mut c);
        assert_eq!(c, [4.0, 5.0, 10.0, 11.0]);
        // Aᵀ stored as 3×2, Bᵀ stored as 2×3.
        let at = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
        let bt = [1.0, 0.0, 1.0, 0.0, 1.0, 1.0];
        let mut c2 = [1.0; 4];
        f64::gemm(2, 3, 2, 1.0, &at, true, &bt, true, 1.0, &mut c2);
        assert_eq!(c2, [5.0, 6.0, 11.0, 12.0]);
        // The small-row path (m ≤ 4, B not transposed) with and without Aᵀ.
        let mut c3 = [1.0; 4];
        f64::gemm(2, 3, 2, 2.0, &at, true, &b, false, 0.5, &mut c3);
        assert_eq!(c3, [8.5, 10.5, 20.5, 22.5]);
        // A large case through the kernel agrees with the naive product.
        let (m, k, n) = (9, 7, 5);
        let a: Vec<f64> = (0..m * k).map(|i| (i as f64 * 0.37).sin()).collect();
        let b: Vec<f64> = (0..k * n).map(|i| (i as f64 * 0.11).cos()).collect();
        let mut c = vec![0.0; m * n];
        f64::gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut c);
        for r in 0..m {
            for j in 0..n {
                let e: f64 = (0..k).map(|i| a[r * k + i] * b[i * n + j]).sum();
                assert!((c[r * n + j] - e).abs() < 1e-12);
            }
        }
    }
}
