//! The robust summaries of Agarwal et al., "Deep Reinforcement Learning at
//! the Edge of the Statistical Precipice" (NeurIPS 2021): the interquartile
//! mean and the probability of improvement, per cell and aggregated over
//! tasks, with stratified-bootstrap intervals.

use super::bootstrap::bootstrap_groups;

/// Interquartile mean: the mean of the middle 50 % of the values, each
/// value holding a unit of rank mass. With `x₍₁₎ ≤ … ≤ x₍ₙ₎` sorted, value
/// `i` covers the rank interval `[i − 1, i]`; the IQM is
/// `Σᵢ wᵢ x₍ᵢ₎ / (n/2)` with `wᵢ = |[i − 1, i] ∩ [n/4, 3n/4]|`, so when `n`
/// is not divisible by 4 the two boundary values count with a fraction
/// (n = 5: weights 0, ¾, 1, ¾, 0 over 2.5). For `n` divisible by 4 this is
/// the 25 %-trimmed mean that rliable computes with
/// `scipy.stats.trim_mean(x, 0.25)`; for other `n` scipy trims `⌊n/4⌋`
/// whole values from each end instead (n = 5: the mean of the middle
/// three), which is not the middle 50 %. NaN for no values.
pub fn iqm(xs: &[f64]) -> f64 {
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len() as f64;
    let (lo, hi) = (n / 4.0, 3.0 * n / 4.0);
    let mut sum = 0.0;
    for (i, x) in s.iter().enumerate() {
        let w = (hi.min((i + 1) as f64) - lo.max(i as f64)).max(0.0);
        if w > 0.0 {
            sum += w * x;
        }
    }
    sum / (n / 2.0)
}

/// Probability of improvement of `x` over `y`:
/// `P(X > Y) + ½ P(X = Y)` over all `nₓ n_y` pairs of runs, i.e. the
/// Mann–Whitney `U` statistic of `x` divided by `nₓ n_y`. 0.5: neither
/// tends to score higher. NaN when either is empty.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    let mut u = 0.0;
    for a in x {
        for b in y {
            u += if a > b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    u / (x.len() * y.len()) as f64
}

/// 95 % bootstrap interval of the IQM of `xs` (`draws` resamples seeded
/// with `seed`; `None` below 2 values).
pub fn iqm_ci(xs: &[f64], draws: usize, seed: u64) -> Option<(f64, f64)> {
    bootstrap_groups(&[xs], draws, seed, |g| iqm(&g[0]))
}

/// 95 % stratified-bootstrap interval of the probability of improvement of
/// `x` over `y`, each resampled within itself.
pub fn probability_of_improvement_ci(x: &[f64], y: &[f64], draws: usize, seed: u64) -> Option<(f64, f64)> {
    bootstrap_groups(&[x, y], draws, seed, |g| probability_of_improvement(&g[0], &g[1]))
}

/// A method against a reference over several tasks (rliable's aggregate
/// metrics): the IQM of each side's runs pooled over the tasks, and the
/// probability of improvement averaged over the tasks, with 95 %
/// stratified-bootstrap intervals (runs resampled within each task and
/// side). Scores should be normalised per task for the IQM to pool
/// comparable numbers; the probability of improvement does not need it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Aggregate {
    /// Tasks in the aggregate.
    pub tasks: usize,
    /// Runs of the method, over all tasks.
    pub runs: usize,
    /// IQM of the method's pooled scores.
    pub iqm: f64,
    /// Its interval.
    pub iqm_ci: Option<(f64, f64)>,
    /// IQM of the reference's pooled scores on the same tasks.
    pub reference_iqm: f64,
    /// Its interval.
    pub reference_iqm_ci: Option<(f64, f64)>,
    /// `(1/T) Σₜ P(Xₜ > Yₜ)`.
    pub poi: f64,
    /// Its interval.
    pub poi_ci: Option<(f64, f64)>,
}

/// The [`Aggregate`] of `tasks`, each `(method scores, reference scores)`;
/// `None` when there is no task or a side of one is empty. The three
/// intervals use `seed`, `seed + 1` and `seed + 2`.
pub fn aggregate(tasks: &[(Vec<f64>, Vec<f64>)], draws: usize, seed: u64) -> Option<Aggregate> {
    if tasks.is_empty() || tasks.iter().any(|(x, y)| x.is_empty() || y.is_empty()) {
        return None;
    }
    let pooled = |gs: &[Vec<f64>]| iqm(&gs.concat());
    let xs: Vec<&[f64]> = tasks.iter().map(|(x, _)| x.as_slice()).collect();
    let ys: Vec<&[f64]> = tasks.iter().map(|(_, y)| y.as_slice()).collect();
    // Groups interleaved x₁, y₁, x₂, y₂, …: one stratum per task and side.
    let both: Vec<&[f64]> = tasks.iter().flat_map(|(x, y)| [x.as_slice(), y.as_slice()]).collect();
    let mean_poi = |gs: &[Vec<f64>]| gs.chunks(2).map(|p| probability_of_improvement(&p[0], &p[1])).sum::<f64>() / (gs.len() / 2) as f64;
    let owned: Vec<Vec<f64>> = both.iter().map(|g| g.to_vec()).collect();
    Some(Aggregate {
        tasks: tasks.len(),
        runs: xs.iter().map(|x| x.len()).sum(),
        iqm: pooled(&tasks.iter().map(|(x, _)| x.clone()).collect::<Vec<_>>()),
        iqm_ci: bootstrap_groups(&xs, draws, seed, pooled),
        reference_iqm: pooled(&tasks.iter().map(|(_, y)| y.clone()).collect::<Vec<_>>()),
        reference_iqm_ci: bootstrap_groups(&ys, draws, seed + 1, pooled),
        poi: mean_poi(&owned),
        poi_ci: bootstrap_groups(&both, draws, seed + 2, mean_poi),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// n = 4: the middle two. n = 5: (¾·2 + 3 + ¾·4) / 2.5 = 7.5 / 2.5 = 3
    /// for 1..5, and (¾·2 + 3 + ¾·10) / 2.5 = 4.8 for 1, 2, 3, 10, 100.
    /// n = 6: ranks [1.5, 4.5]: (½·2 + 3 + 4 + ½·5)/3 = 10.5/3 = 3.5 for 1..6,
    /// and for 1, 2, 3, 4, 5, 60: (1 + 3 + 4 + 2.5)/3 = 3.5 (the outlier
    /// drops out). n = 1: the value.
    #[test]
    fn interquartile_mean_by_hand() {
        assert!(close(iqm(&[4.0, 1.0, 3.0, 2.0]), 2.5));
        assert!(close(iqm(&[5.0, 4.0, 3.0, 2.0, 1.0]), 3.0));
        assert!(close(iqm(&[100.0, 1.0, 2.0, 3.0, 10.0]), 4.8));
        assert!(close(iqm(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), 3.5));
        assert!(close(iqm(&[1.0, 2.0, 3.0, 4.0, 5.0, 60.0]), 3.5));
        assert!(close(iqm(&[7.0]), 7.0));
        // n = 8 equals scipy.stats.trim_mean(x, 0.25): mean of x₍₃₎..x₍₆₎.
        assert!(close(iqm(&[8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 40.0]), (3.0 + 5.0 + 6.0 + 7.0) / 4.0));
    }

    /// x = {3, 5, 5}, y = {1, 5}: pairs (3>1), (3<5), (5>1), (5=5),
    /// (5>1), (5=5): (3 + 2·½) / 6 = 2/3.
    #[test]
    fn probability_of_improvement_by_hand() {
        assert!(close(probability_of_improvement(&[3.0, 5.0, 5.0], &[1.0, 5.0]), 2.0 / 3.0));
        assert!(close(probability_of_improvement(&[1.0, 5.0], &[3.0, 5.0, 5.0]), 1.0 / 3.0));
        assert!(close(probability_of_improvement(&[2.0], &[2.0]), 0.5));
    }

    /// Complete separation: every resample keeps P = 1; the IQM interval
    /// stays within the range of the values.
    #[test]
    fn intervals() {
        let x = [10.0, 11.0, 12.0, 13.0, 14.0];
        let y = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(probability_of_improvement_ci(&x, &y, 1000, 4), Some((1.0, 1.0)));
        let (lo, hi) = iqm_ci(&x, 1000, 4).unwrap();
        assert!(lo >= 10.0 && hi <= 14.0 && lo < 12.0 && hi > 12.0, "{lo} {hi}");
    }

    /// Two tasks: the mean of per-task probabilities (1 and ½) and the IQM
    /// of the pooled runs.
    #[test]
    fn aggregate_over_tasks() {
        let tasks = vec![(vec![0.9, 1.0], vec![0.1, 0.2]), (vec![0.5, 0.6], vec![0.5, 0.6])];
        let a = aggregate(&tasks, 500, 1).unwrap();
        assert_eq!((a.tasks, a.runs), (2, 4));
        assert!(close(a.poi, 0.75));
        assert!(close(a.iqm, iqm(&[0.9, 1.0, 0.5, 0.6])));
        assert!(close(a.reference_iqm, iqm(&[0.1, 0.2, 0.5, 0.6])));
        let (lo, hi) = a.poi_ci.unwrap();
        assert!((0.5..=0.75).contains(&lo) && (0.75..=1.0).contains(&hi), "{lo} {hi}");
        assert_eq!(aggregate(&[], 10, 1), None);
    }
}

#[cfg(test)]
mod pinned {
    use super::*;

    /// Pinned: the IQM interval of fixed values with a fixed seed (a change
    /// of the resampling order or of the generator shows here). The point
    /// IQM by hand: sorted 1, 2, 4, 7, 11 give (¾·2 + 4 + ¾·7)/2.5 = 4.3.
    #[test]
    fn iqm_interval_is_pinned() {
        let xs = [4.0, 11.0, 1.0, 7.0, 2.0];
        assert!((iqm(&xs) - 4.3).abs() < 1e-12);
        let (lo, hi) = iqm_ci(&xs, 10_000, 19).unwrap();
        // Both ends are IQMs of resamples: (¾·1 + 1 + ¾·2)/2.5 = 1.3 and
        // (¾·7 + 11 + ¾·11)/2.5 = 9.8.
        assert_eq!((lo, hi), (1.3, 9.8));
    }
}
