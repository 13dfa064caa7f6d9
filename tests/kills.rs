//! Fault injection by kills (issue #16): a tiny Pendulum grid whose runner
//! (with its whole process group: the cells and the data build) is killed
//! with SIGKILL at seeded random moments, then started again until it
//! finishes, ends with exactly the results of an uninterrupted run: every
//! log without its timings, every summary, every dataset byte for byte.

mod common;

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{TempDir, mgail, without_timings};

/// Small enough for a loaded two-core machine (a few seconds): one expert
/// of 8 iterations, two cells of 4.
const GRID: &str = r#"
name = "kills"
envs = ["Pendulum-v1"]
non_expert = [0.5]
n = [200]
k = [300]
seeds = [0]
iterations = 4
eval_every = 1

[[methods]]
method = "gail"
[[methods]]
method = "m-gail"
lambdas = [0.5]

[imitation]
eval_episodes = 2
[imitation.gae]
gamma = 0.95
lambda = 0.95

[data."Pendulum-v1"]
expert_seeds = [0]
checkpoint_episodes = 2
selection_episodes = 2
non_expert_transitions = 600
expert_episodes = 2
[data."Pendulum-v1".subsample]
whole_trajectories_from = 200
[data."Pendulum-v1".expert]
iterations = 8
samples_per_iteration = 1000
checkpoint_every = 2
eval_every = 2
eval_episodes = 2
[data."Pendulum-v1".expert.gae]
gamma = 0.95
lambda = 0.95
"#;

/// Plans the grid into `dir`.
fn plan(root: &TempDir, dir: &Path) {
    let file = root.join("kills.toml");
    std::fs::write(&file, GRID).unwrap();
    let out = mgail().args(["grid", "plan"]).arg(&file).arg("--out").arg(dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `grid run` on `dir` in a process group of its own (its pid is the
/// group's id), so that one signal reaches every process it started.
fn start_runner(dir: &Path) -> std::process::Child {
    mgail()
        .args(["grid", "run", "--jobs", "2"])
        .arg(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap()
}

/// Every file of `dir` whose content is a function of the config and
/// seeds, by relative path: CSV logs without their timing columns,
/// summaries and datasets as they are. Timings, locks, usage records and
/// logs of the cells' output are left out; checkpoints and states are
/// checked through the logs and data they lead to.
fn results(dir: &Path) -> Vec<(PathBuf, Vec<String>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let rel = path.strip_prefix(dir).unwrap().to_owned();
            let content = match name.as_str() {
                "usage.csv" => continue,
                n if n.ends_with(".csv") => without_timings(&path),
                // `resumed_from` records where a run was resumed: the
                // one field that differs after a kill by design.
                "summary.json" => {
                    let mut summary: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
                    summary.as_object_mut().unwrap().remove("resumed_from");
                    vec![summary.to_string()]
                }
                n if n.ends_with(".npz") => {
                    let bytes = std::fs::read(&path).unwrap();
                    vec![format!("{} bytes, sha256 {:x}", bytes.len(), <sha2::Sha256 as sha2::Digest>::digest(&bytes))]
                }
                _ => continue,
            };
            files.push((rel, content));
        }
    }
    files.sort();
    files
}

#[test]
fn a_grid_killed_at_seeded_random_moments_finishes_with_the_uninterrupted_results() {
    let root = TempDir::new("kills");
    let reference = root.join("reference");
    plan(&root, &reference);
    let t0 = Instant::now();
    let status = start_runner(&reference).wait().unwrap();
    let duration = t0.elapsed();
    assert!(status.success(), "the uninterrupted run failed");
    let expected = results(&reference);
    assert!(expected.iter().filter(|(p, _)| p.ends_with("summary.json")).count() >= 2, "{expected:?}");
    assert!(expected.iter().any(|(p, _)| p.extension().is_some_and(|e| e == "npz")), "{expected:?}");

    for seed in [1u64, 2, 3] {
        let dir = root.join(format!("killed-{seed}"));
        plan(&root, &dir);
        // Two kills at moments drawn from the seed's generator, as
        // fractions of the uninterrupted run's wall time (the first
        // within the run, the second within what a resumed run has left).
        let mut rng = mgail::rng::from_seed(seed);
        let mut kills = Vec::new();
        for _ in 0..2 {
            let fraction: f64 = rand::RngExt::random_range(&mut rng, 0.05..0.9);
            let mut runner = start_runner(&dir);
            let at = duration.mul_f64(fraction);
            let started = Instant::now();
            while started.elapsed() < at && runner.try_wait().unwrap().is_none() {
                std::thread::sleep(Duration::from_millis(5));
            }
            // SAFETY: a signal to the process group this test started.
            let group = -i32::try_from(runner.id()).unwrap();
            unsafe { libc::kill(group, libc::SIGKILL) };
            runner.wait().unwrap();
            kills.push(format!("{:.2} s", at.as_secs_f64()));
        }
        // The group's last processes may take a moment to go (their locks
        // with them); the rerun leaves a held directory to its holder, so
        // run until nothing is left.
        let mut finished = false;
        for _ in 0..5 {
            std::thread::sleep(Duration::from_millis(200));
            if start_runner(&dir).wait().unwrap().success() && results(&dir).len() == expected.len() {
                finished = true;
                break;
            }
        }
        assert!(finished, "seed {seed}: the grid did not finish after kills at {kills:?}");
        let got = results(&dir);
        for ((path, want), (got_path, have)) in expected.iter().zip(&got) {
            assert_eq!(path, got_path, "seed {seed}, kills at {kills:?}: other files");
            assert_eq!(want, have, "seed {seed}, kills at {kills:?}: {} differs", path.display());
        }
        assert_eq!(expected.len(), got.len(), "seed {seed}: other files");
    }
}
