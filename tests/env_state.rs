//! Environment state: exact checkpoints, reset distributions, time limits.

use mgail::env::{self, Env, EnvState};
use mgail::rng;
use rand::RngExt;

fn random_action(env: &dyn Env, seeded: &mut rng::SeededRng) -> Vec<f64> {
    let s = env.spec();
    s.action_low.iter().zip(&s.action_high).map(|(lo, hi)| lo + (hi - lo) * seeded.random_range(-0.2..1.2)).collect()
}

/// Saving mid-episode (and after termination) and restoring into a fresh
/// instance continues with identical numbers, also through JSON.
#[test]
fn save_and_restore_continue_bit_for_bit() {
    for id in env::env_ids() {
        let mut seeded = rng::from_seed(11);
        let mut a = env::make(id).unwrap();
        a.reset(&mut seeded);
        for _ in 0..37 {
            let action = random_action(a.as_ref(), &mut seeded);
            a.step(&action).unwrap();
        }
        let saved: EnvState = serde_json::from_str(&serde_json::to_string(&a.save_state()).unwrap()).unwrap();
        let actions: Vec<Vec<f64>> = (0..60).map(|_| random_action(a.as_ref(), &mut seeded)).collect();
        let expected: Vec<_> = actions.iter().map(|x| a.step(x).unwrap()).collect();

        let mut b = env::make(id).unwrap();
        b.reset(&mut rng::from_seed(999));
        b.restore_state(&saved).unwrap();
        let got: Vec<_> = actions.iter().map(|x| b.step(x).unwrap()).collect();
        assert_eq!(got, expected, "{id}: restored run diverged");
    }
}

#[test]
fn restore_rejects_a_state_of_another_env() {
    let hopper = env::make("Hopper-v5").unwrap();
    let mut walker = env::make("Walker2d-v5").unwrap();
    let err = walker.restore_state(&hopper.save_state()).unwrap_err();
    assert!(err.to_string().contains("Hopper-v5"), "{err}");
    let mut bad = walker.save_state();
    bad.physics.pop();
    assert!(walker.restore_state(&bad).is_err());
}

#[test]
fn same_seed_same_reset_and_different_seeds_differ() {
    for id in env::env_ids() {
        let mut e = env::make(id).unwrap();
        let a = e.reset(&mut rng::from_seed(5));
        let b = e.reset(&mut rng::from_seed(5));
        let c = e.reset(&mut rng::from_seed(6));
        assert_eq!(a, b, "{id}");
        assert_ne!(a, c, "{id}");
    }
}

/// Mean and standard deviation of reset − init per component, over `n`
/// resets, against the task's noise: U(±s) has sd s/√3, s·N(0,1) has sd s.
fn check_reset_noise(id: &str, scale: f64, qvel_normal: bool) {
    let n = 4000;
    let mut e = env::make(id).unwrap();
    let sim = e.sim().unwrap();
    let (init_qpos, init_qvel) = (sim.init_qpos.clone(), sim.init_qvel.clone());
    let mut seeded = rng::from_seed(3);
    let (nq, nv) = (init_qpos.len(), init_qvel.len());
    let mut sum = vec![0.0; nq + nv];
    let mut sum_sq = vec![0.0; nq + nv];
    let mut max_abs_qpos: f64 = 0.0;
    for _ in 0..n {
        e.reset(&mut seeded);
        let (qpos, qvel) = e.qpos_qvel();
        for (i, d) in qpos.iter().zip(&init_qpos).map(|(x, y)| x - y).chain(qvel.iter().zip(&init_qvel).map(|(x, y)| x - y)).enumerate() {
            sum[i] += d;
            sum_sq[i] += d * d;
            if i < nq {
                max_abs_qpos = max_abs_qpos.max(d.abs());
            }
        }
    }
    assert!(max_abs_qpos <= scale, "{}: qpos noise {max_abs_qpos} beyond ±{scale}", id);
    for i in 0..nq + nv {
        let sd_expected = if i >= nq && qvel_normal { scale } else { scale / 3f64.sqrt() };
        let mean = sum[i] / n as f64;
        let sd = (sum_sq[i] / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 4.0 * sd_expected / (n as f64).sqrt(), "{} component {i}: mean {mean}", id);
        assert!((sd / sd_expected - 1.0).abs() < 0.06, "{} component {i}: sd {sd} vs {sd_expected}", id);
    }
}

#[test]
fn reset_distributions_match_gymnasium() {
    check_reset_noise("Hopper-v5", 0.005, false);
    check_reset_noise("Walker2d-v5", 0.005, false);
    check_reset_noise("HalfCheetah-v5", 0.1, true);
    check_reset_noise("Ant-v5", 0.1, true);
    check_reset_noise("InvertedPendulum-v5", 0.01, false);
    check_reset_noise("InvertedDoublePendulum-v5", 0.1, true);
    check_reset_noise("Swimmer-v5", 0.1, false);
    check_reset_noise("Humanoid-v5", 0.01, false);
    check_reset_noise("HumanoidStandup-v5", 0.01, false);
    // The scale is an argument.
    check_reset_noise("Hopper-v5:reset_noise_scale=0.05", 0.05, false);
    check_reset_noise("Ant-v5:reset_noise_scale=0.02", 0.02, true);
}

#[test]
fn pendulum_reset_is_uniform_over_its_box() {
    let mut e = env::make("Pendulum-v1").unwrap();
    let mut seeded = rng::from_seed(4);
    let n = 4000;
    let (mut th, mut thdot) = (Vec::new(), Vec::new());
    for _ in 0..n {
        e.reset(&mut seeded);
        let (q, v) = e.qpos_qvel();
        th.push(q[0]);
        thdot.push(v[0]);
    }
    let pi = std::f64::consts::PI;
    assert!(th.iter().all(|x| x.abs() <= pi) && thdot.iter().all(|x| x.abs() <= 1.0));
    let var = |xs: &[f64]| xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
    assert!((var(&th) / (pi * pi / 3.0) - 1.0).abs() < 0.06);
    assert!((var(&thdot) / (1.0 / 3.0) - 1.0).abs() < 0.06);
}

#[test]
fn ant_reset_has_no_contact_forces_and_an_unnormalised_quaternion() {
    let mut e = env::make("Ant-v5").unwrap();
    let obs = e.reset(&mut rng::from_seed(8));
    assert_eq!(obs.len(), 105);
    assert!(obs[27..].iter().all(|&f| f == 0.0), "cfrc_ext must be zero right after reset");
    let (qpos, _) = e.qpos_qvel();
    let norm: f64 = qpos[3..7].iter().map(|q| q * q).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() > 1e-6, "quaternion was normalised");
    let touches = (0..100).any(|_| e.step(&[0.0; 8]).unwrap().obs[27..].iter().any(|&f| f != 0.0));
    assert!(touches, "contact forces appear once it touches the floor");
}

#[test]
fn mujoco_time_limit_is_1000_steps() {
    let mut e = env::make("HalfCheetah-v5").unwrap();
    e.reset(&mut rng::from_seed(0));
    for t in 1..=1001 {
        let step = e.step(&[0.0; 6]).unwrap();
        assert!(!step.terminated);
        assert_eq!(step.truncated, t >= 1000, "step {t}");
    }
    e.reset(&mut rng::from_seed(0));
    assert!(!e.step(&[0.0; 6]).unwrap().truncated, "reset restarts the clock");
}

/// Reacher and Pusher: the target in its disc, the object away from the
/// goal, both drawn by rejection; and their short time limits.
#[test]
fn goal_resets_and_short_time_limits() {
    let mut seeded = rng::from_seed(9);
    let mut reacher = env::make("Reacher-v5").unwrap();
    let mut pusher = env::make("Pusher-v5").unwrap();
    for _ in 0..500 {
        reacher.reset(&mut seeded);
        let (q, v) = reacher.qpos_qvel();
        let (gx, gy) = (q[q.len() - 2], q[q.len() - 1]);
        assert!(gx.hypot(gy) < 0.2 && v[v.len() - 2..] == [0.0, 0.0]);
        pusher.reset(&mut seeded);
        let (q, v) = pusher.qpos_qvel();
        let n = q.len();
        assert!(q[n - 4].hypot(q[n - 3]) > 0.17 && (-0.3..=0.0).contains(&q[n - 4]) && q[n - 2..] == [0.0, 0.0]);
        assert!(v[v.len() - 4..].iter().all(|&x| x == 0.0));
    }
    for (e, limit) in [(&mut reacher, 50), (&mut pusher, 100)] {
        e.reset(&mut seeded);
        let n = e.spec().action_dim();
        for t in 1..=limit + 1 {
            let step = e.step(&vec![0.0; n]).unwrap();
            assert_eq!(step.truncated, t >= limit, "step {t}");
        }
    }
}

#[test]
fn mujoco_library_is_the_pinned_version() {
    env::check_mujoco_version().unwrap();
    assert_eq!(env::MUJOCO_VERSION, "3.17.0");
}
