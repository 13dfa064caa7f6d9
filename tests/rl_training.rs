//! The TRPO learner end to end: it solves Pendulum, runs are reproducible,
//! and an interrupted run resumes to the numbers of an uninterrupted one.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

use mgail::rl::expert::{self, ExpertConfig};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mgail-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

use common::pendulum_expert as pendulum;

/// progress.csv without the timing columns (samples_per_sec, wall_sec).
fn deterministic_progress(dir: &Path) -> Vec<String> {
    common::without_timings(&dir.join("progress.csv"))
}

#[test]
fn trpo_learns_pendulum() {
    let dir = temp_dir("pendulum-learns");
    let summary = expert::run(&pendulum(40, 2000), &dir, &mut |_| {}).unwrap();
    assert!(summary.final_eval_return > -400.0, "final return {}", summary.final_eval_return);
    // The learner improved on the initial policy by a wide margin.
    let first = common::column(&dir.join("progress.csv"), "mean_return")[0].unwrap();
    assert!(first < -700.0, "the initial policy was already good? {first}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn same_seed_and_workers_give_identical_progress() {
    let (a, b) = (temp_dir("repro-a"), temp_dir("repro-b"));
    let mut config = ExpertConfig::paper("Hopper-v5");
    config.iterations = 3;
    config.samples_per_iteration = 300;
    config.eval_episodes = 2;
    config.checkpoint_every = 2;
    expert::run(&config, &a, &mut |_| {}).unwrap();
    expert::run(&config, &b, &mut |_| {}).unwrap();
    let rows = deterministic_progress(&a);
    assert_eq!(rows.len(), 4);
    assert_eq!(rows, deterministic_progress(&b));
    // A different seed gives different numbers.
    let c = temp_dir("repro-c");
    config.seed = 1;
    expert::run(&config, &c, &mut |_| {}).unwrap();
    assert_ne!(rows, deterministic_progress(&c));
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn resume_after_interruption_gives_identical_progress() {
    let mut config = ExpertConfig::paper("Hopper-v5");
    config.samples_per_iteration = 250;
    config.eval_episodes = 2;
    config.eval_every = 2;
    config.checkpoint_every = 3;
    config.iterations = 7;
    let straight = temp_dir("resume-straight");
    expert::run(&config, &straight, &mut |_| {}).unwrap();

    // A run killed during iteration 5: the state on disk is iteration 3's,
    // progress.csv has rows 4 and a torn row 5.
    let broken = temp_dir("resume-broken");
    expert::run(&ExpertConfig { iterations: 3, ..config.clone() }, &broken, &mut |_| {}).unwrap();
    let straight_rows = std::fs::read_to_string(straight.join("progress.csv")).unwrap();
    let row4 = straight_rows.lines().nth(4).unwrap();
    let mut f = std::fs::OpenOptions::new().append(true).open(broken.join("progress.csv")).unwrap();
    std::io::Write::write_all(&mut f, format!("{row4}\n5,1250,3,12").as_bytes()).unwrap();
    drop(f);
    let summary = expert::run(&config, &broken, &mut |_| {}).unwrap();
    assert_eq!(summary.resumed_from, Some(3));
    assert_eq!(deterministic_progress(&broken), deterministic_progress(&straight));
    // The resumed run's files are the uninterrupted run's, byte for byte.
    for file in ["checkpoints/policy-000007.safetensors", "state.safetensors"] {
        let (pa, pb) = (std::fs::read(straight.join(file)).unwrap(), std::fs::read(broken.join(file)).unwrap());
        assert!(pa == pb, "{file} differs after the resume");
    }
    for d in [straight, broken] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn resume_refuses_a_different_config() {
    let dir = temp_dir("resume-refuse");
    let config = pendulum(2, 200);
    expert::run(&config, &dir, &mut |_| {}).unwrap();
    let err = expert::run(&ExpertConfig { samples_per_iteration: 300, ..config }, &dir, &mut |_| {}).unwrap_err();
    // The field that differs is named, with both values.
    assert!(err.to_string().contains("another config or other data (`samples_per_iteration` = 200 there, 300 now)"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

fn mgail() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mgail"))
}

#[test]
fn cli_trains_evaluates_and_rejects_bad_configs() {
    let dir = temp_dir("cli-train");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "checkpoint_every = 1\neval_episodes = 2\n[trpo]\nmax_kl = 0.02\n").unwrap();
    let out = dir.join("run");
    let status = mgail()
        .args(["expert", "train", "--env", "Pendulum-v1", "--iterations", "2", "--samples-per-iteration", "200", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let resolved = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(resolved.contains("max_kl = 0.02") && resolved.contains("gamma = 0.995"), "{resolved}");
    assert!(out.join("checkpoints/policy-000001.safetensors").exists());
    let index = std::fs::read_to_string(out.join("checkpoints.csv")).unwrap();
    assert_eq!(index.lines().count(), 4, "{index}"); // header, iterations 0, 1, 2

    let eval = mgail()
        .args(["policy", "eval", "--episodes", "3", "--checkpoint"])
        .arg(out.join("checkpoints/policy-000002.safetensors"))
        .output()
        .unwrap();
    assert!(eval.status.success());
    let text = String::from_utf8_lossy(&eval.stdout);
    assert!(text.contains("Pendulum-v1") && text.contains("over 3 episodes"), "{text}");

    std::fs::write(&cfg, "[trpo]\nmax_kl = 0.02\ncg_dampning = 0.1\n").unwrap();
    let bad = mgail()
        .args(["expert", "train", "--env", "Pendulum-v1", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("run2"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("cg_dampning") && err.contains("c.toml"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// `policy eval --clip-actions` steps HalfCheetah on the clipped actions,
/// which gives a higher return by the control cost of the sampled actions
/// outside the box: the expert trainer's policy starts with std 1
/// (`init_log_std = 0`, pinned in the config), so about
/// 0.1 · 6 · E[a² − min(a², 1)] ≈ 0.29 a step, 290 an episode.
#[test]
fn policy_eval_clips_actions_when_asked() {
    let dir = temp_dir("cli-eval-clip");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("c.toml"), "[policy]\ninit_log_std = 0.0\n").unwrap();
    let out = dir.join("run");
    let status = mgail()
        .args(["expert", "train", "--env", "HalfCheetah-v5", "--iterations", "1", "--samples-per-iteration", "200", "--config"])
        .arg(dir.join("c.toml"))
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let eval = |clip: bool| {
        let mut cmd = mgail();
        cmd.args(["policy", "eval", "--episodes", "2", "--stochastic", "--checkpoint"])
            .arg(out.join("checkpoints/policy-000000.safetensors"));
        if clip {
            cmd.arg("--clip-actions");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let num = |after: &str| -> f64 {
            let rest = &text[text.find(after).unwrap_or_else(|| panic!("{after} in {text}")) + after.len()..];
            rest.split_whitespace().next().unwrap().trim_end_matches(')').parse().unwrap()
        };
        (num("return "), num("mean length "), text.contains("actions clipped"))
    };
    let ((raw, raw_len, raw_says), (clipped, clipped_len, clipped_says)) = (eval(false), eval(true));
    assert!(!raw_says && clipped_says);
    assert_eq!(raw_len, clipped_len);
    assert!(clipped > raw + 150.0, "clipped {clipped} vs raw {raw}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// The registry's id as the run's [`mgail::env::EnvFactory`] is the run of
/// that id; a factory of another environment than the config names is
/// refused before anything is written.
#[test]
fn a_run_on_its_ids_factory_is_the_run_of_the_id() {
    let (a, b, c) = (temp_dir("factory-a"), temp_dir("factory-b"), temp_dir("factory-c"));
    let mut config = pendulum(3, 300);
    config.workers = 1;
    config.eval_episodes = 2;
    expert::run(&config, &a, &mut |_| {}).unwrap();
    expert::run_in(&config, std::sync::Arc::new("Pendulum-v1".to_string()), &b, &mut |_| {}).unwrap();
    assert_eq!(deterministic_progress(&a), deterministic_progress(&b));
    assert_eq!(std::fs::read_to_string(a.join("run.json")).unwrap(), std::fs::read_to_string(b.join("run.json")).unwrap());
    let err = expert::run_in(&config, std::sync::Arc::new("Hopper-v5".to_string()), &c, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("its environments are `Hopper-v5`"), "{err}");
    assert!(!c.exists());
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// With `obs_norm`, the policy and value function learn on standardised
/// observations; the statistics are those of every observation collected,
/// they resume with the run, and the saved policy files take raw
/// observations (the evaluation of a file read back is the run's own).
#[test]
fn obs_norm_statistics_resume_and_the_saved_policy_takes_raw_observations() {
    let mut config = ExpertConfig::paper("Hopper-v5");
    config.samples_per_iteration = 250;
    config.eval_episodes = 2;
    config.eval_every = 2;
    config.checkpoint_every = 2;
    config.iterations = 4;
    config.obs_norm = true;
    let straight = temp_dir("obsnorm-straight");
    expert::run(&config, &straight, &mut |_| {}).unwrap();
    assert!(std::fs::read_to_string(straight.join("config.toml")).unwrap().contains("obs_norm = true"));
    let plain = temp_dir("obsnorm-plain");
    expert::run(&ExpertConfig { obs_norm: false, ..config.clone() }, &plain, &mut |_| {}).unwrap();
    assert!(!std::fs::read_to_string(plain.join("config.toml")).unwrap().contains("obs_norm"));
    // The first iteration collects with the identity, so it is the plain
    // run's; the standardisation changes what follows.
    let (a, b) = (deterministic_progress(&straight), deterministic_progress(&plain));
    assert_eq!(a[1], b[1]);
    assert_ne!(a[2..], b[2..]);

    let resumed = temp_dir("obsnorm-resumed");
    expert::run(&ExpertConfig { iterations: 2, ..config.clone() }, &resumed, &mut |_| {}).unwrap();
    assert_eq!(expert::run(&config, &resumed, &mut |_| {}).unwrap().resumed_from, Some(2));
    assert_eq!(deterministic_progress(&resumed), a);
    for file in ["checkpoints/policy-000004.safetensors", "state.safetensors"] {
        assert!(std::fs::read(straight.join(file)).unwrap() == std::fs::read(resumed.join(file)).unwrap(), "{file}");
    }

    // The saved policy, on raw observations, evaluates to the run's last
    // evaluation and acts as the trained network on standardised ones.
    let file = mgail::rl::checkpoint::PolicyFile::load(&straight.join("checkpoints/policy-000004.safetensors")).unwrap();
    let seed = rand::Rng::next_u64(&mut mgail::rng::derive(config.seed, 6));
    let eval = mgail::rl::evaluate(&file.policy, "Hopper-v5", 2, false, seed, config.workers).unwrap();
    let last = common::column(&straight.join("progress.csv"), "eval_return").into_iter().flatten().last().unwrap();
    assert_eq!(eval.mean(), last);
    let mut trainer = expert::ExpertTrainer::new(config.clone()).unwrap();
    for _ in 0..3 {
        trainer.iterate().unwrap();
    }
    let norm = trainer.obs_norm().unwrap().clone();
    assert_eq!(norm.count, 3 * 250);
    assert!(norm.scale().iter().any(|&s| (s - 1.0).abs() > 0.1), "statistics not gathered");
    let raw: Vec<f32> = (0..2 * 11).map(|i| (i as f32 * 0.7).sin() * 2.0).collect();
    let mut standardised = raw.clone();
    norm.apply(&mut standardised);
    let (mut t1, mut t2) = (mgail::nn::Tape::default(), mgail::nn::Tape::default());
    trainer.learner().policy.forward(&standardised, 2, &mut t1);
    trainer.policy().forward(&raw, 2, &mut t2);
    for (x, y) in t1.output().iter().zip(t2.output()) {
        assert!((x - y).abs() < 1e-4 * x.abs().max(1.0), "{x} vs {y}");
    }
    for d in [straight, plain, resumed] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
