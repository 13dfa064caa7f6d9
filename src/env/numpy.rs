//! numpy's floating-point reduction order, so that reward terms computed
//! from the same doubles round exactly as Gymnasium's do.

use std::ops::{Add, AddAssign};

use super::ActionDtype;

/// `np.sum` of a contiguous float64 array: numpy's pairwise summation
/// (8 accumulators up to 128 elements, recursive halving beyond), added to
/// the reduction's initial value 0.0. Checked against numpy 2.4 on random
/// arrays of lengths 1–1000 (tools/README.md).
pub(crate) fn pairwise_sum(a: &[f64]) -> f64 {
    0.0 + pairwise(a)
}

/// The same summation in the array's own type (numpy sums a float32 array
/// in float32).
fn pairwise<T: Copy + Default + Add<Output = T> + AddAssign>(a: &[T]) -> T {
    let n = a.len();
    if n < 8 {
        let mut res = T::default();
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]];
        let whole = n - n % 8;
        let mut i = 8;
        while i < whole {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &x in &a[whole..] {
            res += x;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise(&a[..n2]) + pairwise(&a[n2..])
    }
}

/// An action as the task's reward sees it: its values and the numpy dtype
/// it came in. mgail's trainers step with float64 actions; the drop-in
/// Python environments pass float32 ones (`action_space.sample()`'s) as
/// float32, so that the terms Gymnasium computes from the action itself
/// round as numpy rounds them for a float32 array.
#[derive(Clone, Copy, Debug)]
pub struct Action<'a> {
    /// The values, widened exactly when the action was float32.
    pub values: &'a [f64],
    /// The dtype it came in.
    pub dtype: ActionDtype,
}

impl Action<'_> {
    /// `weight * np.sum(np.square(action))` in numpy's arithmetic: float64
    /// for a float64 action; for a float32 one float32 throughout (the
    /// squares, the pairwise sum, and the product with the weight, a
    /// Python float that numpy 2 casts to float32), widened when it meets
    /// the float64 reward terms.
    pub fn ctrl_cost(&self, weight: f64) -> f64 {
        match self.dtype {
            ActionDtype::F64 => weight * sum_of_squares(self.values),
            ActionDtype::F32 => {
                let mut buf = [0.0f32; 128];
                assert!(self.values.len() <= buf.len(), "ctrl_cost: {} > 128 values", self.values.len());
                for (b, &x) in buf.iter_mut().zip(self.values) {
                    let x = x as f32;
                    *b = x * x;
                }
                f64::from(weight as f32 * (0.0 + pairwise(&buf[..self.values.len()])))
            }
        }
    }
}

/// `np.sum(np.square(a))`.
pub(crate) fn sum_of_squares(a: &[f64]) -> f64 {
    // Squares of up to 128 numbers fit on the stack; longer inputs are not
    // used by any task.
    let mut buf = [0.0; 128];
    assert!(a.len() <= buf.len(), "sum_of_squares: {} > 128 values", a.len());
    for (b, &x) in buf.iter_mut().zip(a) {
        *b = x * x;
    }
    pairwise_sum(&buf[..a.len()])
}

/// `np.linalg.norm` of a short vector: `sqrt(x·x)`, where numpy's
/// OpenBLAS `ddot` sums the squares of a vector shorter than its 32-element
/// block in its scalar tail, one fused multiply-add after the first square
/// (checked against numpy 2.4.6 on random 2- and 3-vectors).
pub(crate) fn norm(x: &[f64]) -> f64 {
    assert!(x.len() < 32, "norm: {} values, the kernel's block path is not reproduced", x.len());
    let Some((first, rest)) = x.split_first() else { return 0.0 };
    rest.iter().fold(first * first, |acc, &v| v.mul_add(v, acc)).sqrt()
}

/// Python's `x ** 2` of a float (or numpy float64 scalar): C's `pow(x,
/// 2.0)`, which glibc rounds differently from `x * x` for about 1 input in
/// 1300. The exponent goes through `black_box` so that the compiler does
/// not turn the call into `x * x`.
pub(crate) fn py_square(x: f64) -> f64 {
    // Rust's `powf` is the C library's `pow` (glibc's, as CPython's).
    x.powf(std::hint::black_box(2.0))
}

/// numpy's `np.clip(x, low, high)` of a number (NaN stays NaN; the bounds
/// may be infinite).
pub(crate) fn clip(x: f64, low: f64, high: f64) -> f64 {
    if x < low {
        low
    } else if x > high {
        high
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_squares_are_pow_not_products() {
        // One of the inputs where glibc's pow(x, 2) and x·x differ (found
        // with numpy: 77 of 100000 normal draws).
        let differ = (0..100_000).map(|i| 1.0 + i as f64 * 1e-5).filter(|&x| py_square(x) != x * x).count();
        assert!(differ > 0, "pow(x, 2) was turned into x * x");
        assert_eq!(py_square(3.0), 9.0);
    }

    #[test]
    fn short_arrays_add_left_to_right() {
        let a = [1e16, 1.0, -1e16];
        assert_eq!(pairwise_sum(&a), (1e16 + 1.0) - 1e16);
    }

    #[test]
    fn eight_accumulators_change_the_rounding() {
        // Left to right, the 1.0s are lost against 1e16; with numpy's eight
        // accumulators, seven of them meet each other first.
        let mut a = vec![1e16];
        a.extend([1.0; 15]);
        let left_to_right = a.iter().fold(0.0, |s, x| s + x);
        let r: Vec<f64> = (0..8).map(|j| a[j] + a[j + 8]).collect();
        let numpy_order = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        assert_eq!(pairwise_sum(&a), numpy_order);
        assert_ne!(numpy_order, left_to_right);
    }

    #[test]
    fn long_arrays_are_halved_on_multiples_of_eight() {
        let a: Vec<f64> = (0..300).map(|i| 1.0 / (i as f64 + 1.0)).collect();
        // 300 → 144 + 156; 144 → 72 + 72; 156 → 72 + 84.
        let expect = (pairwise(&a[..72]) + pairwise(&a[72..144])) + (pairwise(&a[144..216]) + pairwise(&a[216..]));
        assert_eq!(pairwise_sum(&a), expect);
        assert!((pairwise_sum(&a) - a.iter().sum::<f64>()).abs() < 1e-12);
    }
}
