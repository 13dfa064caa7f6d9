//! Generalised advantage estimation (Schulman et al., 2016).

/// GAE over one contiguous stream of transitions (several episodes may sit
/// in it, and its end may cut one).
///
/// For step t with reward r_t, value V_t = `values[t]` and bootstrap value
/// V'_t = `next_values[t]` (the value of the state the step led to):
///   δ_t = r_t + γ·(1 − terminated_t)·V'_t − V_t,
///   A_t = δ_t + γλ·(1 − end_t)·A_{t+1},
/// where `end_t` marks an episode boundary after step t (terminated,
/// truncated by the time limit, or cut by the batch). A truncated or cut
/// step still bootstraps from V'_t; only termination zeroes it.
/// Returns `(advantages, returns)` with the λ-return `A_t + V_t` as the
/// value target. All slices have the same length.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    next_values: &[f64],
    terminated: &[bool],
    end: &[bool],
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = rewards.len();
    assert!(values.len() == n && next_values.len() == n && terminated.len() == n && end.len() == n, "gae: lengths differ");
    let mut adv = vec![0.0; n];
    let mut next_adv = 0.0;
    for t in (0..n).rev() {
        let bootstrap = if terminated[t] { 0.0 } else { gamma * next_values[t] };
        let delta = rewards[t] + bootstrap - values[t];
        let carry = if end[t] { 0.0 } else { gamma * lambda * next_adv };
        adv[t] = delta + carry;
        next_adv = adv[t];
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// Rescales `x` to zero mean and unit variance (population variance; a
/// constant input becomes zeros).
pub fn standardize(x: &mut [f64]) {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    let scale = if var > 0.0 { 1.0 / var.sqrt() } else { 0.0 };
    for v in x {
        *v = (*v - mean) * scale;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Worked by hand: γ = 0.9, λ = 0.5, five steps: an episode that
    /// terminates after step 1, then one truncated after step 3, then one
    /// cut by the batch after step 4.
    #[test]
    fn hand_worked_example() {
        let rewards = [1.0, 2.0, 0.5, -1.0, 3.0];
        let values = [0.5, 1.0, 2.0, 1.5, 1.0];
        // V' of steps 0, 2 are the next step's values; steps 3, 4 bootstrap
        // from states not in the stream (V' = 4 and 2); step 1 terminates.
        let next_values = [1.0, 9.9, 1.5, 4.0, 2.0];
        let terminated = [false, true, false, false, false];
        let end = [false, true, false, true, true];
        let (adv, ret) = gae(&rewards, &values, &next_values, &terminated, &end, 0.9, 0.5);
        // δ: 1 + .9·1 − .5 = 1.4; 2 − 1 = 1; .5 + .9·1.5 − 2 = −.15;
        //    −1 + .9·4 − 1.5 = 1.1; 3 + .9·2 − 1 = 3.8.
        // A4 = 3.8; A3 = 1.1; A2 = −.15 + .45·1.1 = .345; A1 = 1; A0 = 1.4 + .45·1 = 1.85.
        let expect = [1.85, 1.0, 0.345, 1.1, 3.8];
        for (a, e) in adv.iter().zip(expect) {
            assert!((a - e).abs() < 1e-12, "{adv:?}");
        }
        for i in 0..5 {
            assert!((ret[i] - (expect[i] + values[i])).abs() < 1e-12);
        }
    }

    #[test]
    fn lambda_one_gives_discounted_returns_minus_values() {
        let rewards = [1.0, 1.0, 1.0];
        let values = [0.3, 0.2, 0.1];
        let next = [0.2, 0.1, 0.0];
        let (adv, _) = gae(&rewards, &values, &next, &[false, false, true], &[false, false, true], 0.5, 1.0);
        assert!((adv[0] - (1.0 + 0.5 + 0.25 - 0.3)).abs() < 1e-12);
    }

    #[test]
    fn standardize_gives_zero_mean_unit_variance() {
        let mut x = vec![1.0, 2.0, 3.0, 10.0];
        standardize(&mut x);
        let mean: f64 = x.iter().sum::<f64>() / 4.0;
        let var: f64 = x.iter().map(|v| v * v).sum::<f64>() / 4.0;
        assert!(mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-12);
        let mut c = vec![5.0; 3];
        standardize(&mut c);
        assert_eq!(c, vec![0.0; 3]);
    }
}
