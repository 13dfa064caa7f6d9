//! The paper's evaluation metrics (Appendix E): a run's learning curve
//! gives its *total return* (area under the curve per iteration) and its
//! *final return* (mean of the last evaluations); across runs, mean and
//! standard error, and the statistics that compare groups of runs
//! ([`stats`]).

use serde::Serialize;

pub mod stats;

pub use stats::{mean_se, median};

/// Area under the learning curve by the trapezoid rule over the evaluated
/// iterations, divided by the span of iterations it covers (the number of
/// iterations when the curve starts at iteration 0, as mgail's runs do:
/// their first point is the evaluation before training). `curve` is
/// `(iteration, return)` in strictly increasing iteration order (`None`
/// otherwise, or when empty).
pub fn total_return(curve: &[(u64, f64)]) -> Option<f64> {
    let (first, last) = (curve.first()?, curve.last()?);
    if curve.windows(2).any(|w| w[1].0 <= w[0].0) {
        return None; // not in increasing iteration order
    }
    if curve.len() == 1 {
        return Some(first.1);
    }
    let area: f64 = curve.windows(2).map(|w| (w[1].0 - w[0].0) as f64 * (w[0].1 + w[1].1) / 2.0).sum();
    Some(area / (last.0 - first.0) as f64)
}

/// The final return and the window it was taken over.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FinalReturn {
    /// Mean of the evaluations in the window.
    pub value: f64,
    /// The window: evaluations at iterations greater than this.
    pub after_iteration: u64,
    /// How the window was chosen, for the output.
    pub rule: &'static str,
}

/// Mean of the evaluations within the last 500 iterations of a run of
/// `iterations` (the paper's rule), or within the last 5 % when the run has
/// fewer than 10 000 iterations; if no evaluation falls in the window, the
/// last one.
pub fn final_return(curve: &[(u64, f64)], iterations: u64) -> Option<FinalReturn> {
    let (after, rule) = if iterations >= 10_000 {
        (iterations - 500, "last 500 iterations")
    } else {
        (iterations - iterations.div_ceil(20), "last 5 % of iterations")
    };
    let window: Vec<f64> = curve.iter().filter(|(i, _)| *i > after).map(|(_, r)| *r).collect();
    if window.is_empty() {
        let (i, r) = *curve.last()?;
        return Some(FinalReturn { value: r, after_iteration: i.saturating_sub(1), rule: "last evaluation (none in the window)" });
    }
    Some(FinalReturn { value: window.iter().sum::<f64>() / window.len() as f64, after_iteration: after, rule })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_return_is_the_trapezoid_area_per_iteration() {
        // 0 → 100 linearly over 10 iterations, then flat: area 500 + 1000.
        let curve = [(0, 0.0), (10, 100.0), (20, 100.0)];
        assert_eq!(total_return(&curve), Some(1500.0 / 20.0));
        assert_eq!(total_return(&[(5, 3.0)]), Some(3.0));
        assert_eq!(total_return(&[]), None);
        assert_eq!(total_return(&[(0, 1.0), (0, 2.0)]), None, "repeated iteration");
    }

    #[test]
    fn final_return_windows() {
        let curve: Vec<(u64, f64)> = (0..=100).map(|i| (i * 10, i as f64)).collect(); // 1000 iterations
        let f = final_return(&curve, 1000).unwrap();
        assert_eq!(f.after_iteration, 950);
        assert_eq!(f.value, (96.0 + 97.0 + 98.0 + 99.0 + 100.0) / 5.0);
        let long: Vec<(u64, f64)> = (0..=200).map(|i| (i * 100, i as f64)).collect(); // 20000
        let f = final_return(&long, 20_000).unwrap();
        assert_eq!((f.after_iteration, f.rule), (19_500, "last 500 iterations"));
        assert_eq!(f.value, (196.0 + 197.0 + 198.0 + 199.0 + 200.0) / 5.0);
        let sparse = [(0, 1.0), (500, 2.0)];
        assert_eq!(final_return(&sparse, 1000).unwrap().value, 2.0);
    }
}
