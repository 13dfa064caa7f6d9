//! Deterministic data parallelism over a fixed number of parts.
//!
//! Work is split into contiguous parts by a rule that depends only on the
//! sizes (and the configured worker or thread count), the first part runs
//! on the calling thread and the others on a persistent pool, and results
//! come back in part order, so sums over parts are the same whatever the
//! scheduling and however many threads the pool has.

use std::ops::Range;

mod workers;

pub use workers::{Job, SPIN, Workers};

/// Splits `0..n` into `parts` contiguous ranges; the first `n % parts`
/// ranges are one longer. `parts` is at least 1.
pub fn split(n: usize, parts: usize) -> Vec<Range<usize>> {
    let parts = parts.max(1);
    let (base, extra) = (n / parts, n % parts);
    let mut start = 0;
    (0..parts)
        .map(|i| {
            let len = base + usize::from(i < extra);
            let r = start..start + len;
            start += len;
            r
        })
        .collect()
}

/// Sizes the process's pool for `parts` parts at a time (`parts − 1` pool
/// threads beside the caller), unless the pool already exists: the first
/// trainer of a process sizes it (otherwise rayon would start one thread per
/// core of the node in every process, e.g. 128 per cell on a large cluster
/// node). More parts than that still work, some of them in turn.
pub fn reserve(parts: usize) {
    // An error only means that the pool exists already.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(parts.saturating_sub(1).max(1)).build_global();
}

/// Runs `f` on every element of `states`, the first on the calling thread
/// and the others on rayon's pool, and returns the results in order.
///
/// A TRPO update calls this about 15 times (the old policy's forward pass,
/// the gradient, every Fisher-vector product, the line search), a few
/// milliseconds apart: spawning a thread per call cost 60–75 µs on the
/// project's VM, a persistent pool 16–29 µs. Which thread runs which part
/// changes no number: the parts and the order of their results are fixed.
pub fn par_map<S: Send, R: Send>(states: &mut [S], f: impl Fn(&mut S) -> R + Sync) -> Vec<R> {
    if states.len() <= 1 {
        return states.iter_mut().map(&f).collect();
    }
    let mut out: Vec<Option<R>> = std::iter::repeat_with(|| None).take(states.len()).collect();
    rayon::in_place_scope(|scope| {
        let f = &f;
        let mut pairs = states.iter_mut().zip(out.iter_mut());
        let (first, first_out) = pairs.next().expect("non-empty");
        for (s, o) in pairs {
            scope.spawn(move |_| *o = Some(f(s)));
        }
        *first_out = Some(f(first));
    });
    out.into_iter().map(|r| r.expect("every part ran")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_covers_everything_in_order() {
        assert_eq!(split(10, 3), vec![0..4, 4..7, 7..10]);
        assert_eq!(split(2, 4), vec![0..1, 1..2, 2..2, 2..2]);
        assert_eq!(split(5, 0), vec![0..5]);
    }

    #[test]
    fn par_map_keeps_order() {
        let mut xs: Vec<u64> = (0..5).collect();
        let out = par_map(&mut xs, |x| {
            *x *= 10;
            *x + 1
        });
        assert_eq!(out, vec![1, 11, 21, 31, 41]);
        assert_eq!(xs, vec![0, 10, 20, 30, 40]);
    }

    #[test]
    fn par_map_nests_and_takes_more_parts_than_threads() {
        reserve(2);
        // 64 parts, each mapping 8 parts of its own: nested calls from pool
        // threads must neither deadlock nor reorder.
        let mut outer: Vec<u64> = (0..64).collect();
        let out = par_map(&mut outer, |x| {
            let mut inner: Vec<u64> = (0..8).map(|j| *x * 8 + j).collect();
            par_map(&mut inner, |y| *y * *y).into_iter().sum::<u64>()
        });
        let expected: Vec<u64> = (0..64u64).map(|x| (0..8).map(|j| (x * 8 + j) * (x * 8 + j)).sum()).collect();
        assert_eq!(out, expected);
    }

    #[test]
    #[should_panic(expected = "part 3 failed")]
    fn a_panic_in_a_part_reaches_the_caller() {
        let mut xs: Vec<u32> = (0..4).collect();
        par_map(&mut xs, |x| {
            assert!(*x != 3, "part 3 failed");
            *x
        });
    }
}
