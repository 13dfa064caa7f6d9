//! Faults met while stepping and reading (issue #16, items 10 and 11): a
//! step whose reward or observation is not finite, or at which MuJoCo reset
//! a diverged simulation, stops `env replay` and training with an error
//! naming the environment, the step and the value, and nothing non-finite
//! is written; errors name the unknown environment, the dataset file, and
//! print an OS error once.

mod common;

use common::{TempDir, mgail};

/// Hopper-v5 with a control cost that overflows: any action with Σ a² > 1.8
/// costs −∞, as it would in Gymnasium (whose arithmetic mgail follows).
const OVERFLOWING: &str = "Hopper-v5:ctrl_cost_weight=1e+308";

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn env_replay_refuses_non_finite_rewards_and_mujoco_resets() {
    let dir = TempDir::new("faults-replay");
    let case = |name: &str, qvel2: &str, a1: &str| {
        let input = dir.join(format!("{name}.json"));
        let json = format!(
            r#"{{"env_id": "Hopper-v5", "qpos0": [0, 1.25, 0, 0, 0, 0], "qvel0": [0, 0, {qvel2}, 0, 0, 0], "actions": [[0, 0, 0], [{a1}, 0, 0], [0, 0, 0]]}}"#
        );
        std::fs::write(&input, json).unwrap();
        let output = dir.join(format!("{name}.out.json"));
        let out = mgail().args(["env", "replay"]).arg(&input).arg("--output").arg(&output).output().unwrap();
        (out, output.exists())
    };
    let (out, written) = case("fine", "0", "0.5");
    assert!(out.status.success() && written, "{}", stderr(&out));
    // An action of 1e300: the control cost is −∞ (JSON would write null).
    let (out, written) = case("action", "0", "1e300");
    let err = stderr(&out);
    assert!(!out.status.success() && !written, "{err}");
    assert!(err.contains("actions[1]: Hopper-v5: step 2 of the episode: the reward is not finite (-inf)"), "{err}");
    // A velocity MuJoCo would reset at the first step.
    let (out, written) = case("qvel", "1e300", "0");
    let err = stderr(&out);
    assert!(!out.status.success() && !written && err.contains("qvel0: Hopper-v5: qvel[2] = 1e+300 is beyond MuJoCo's bound"), "{err}");
    // Within the bound, but the accelerations diverge: MuJoCo resets
    // mid-step, and the replay says so instead of continuing from there.
    let (out, written) = case("diverges", "1e9", "0");
    let err = stderr(&out);
    assert!(!out.status.success() && !written, "{err}");
    assert!(
        err.contains("actions[0]: Hopper-v5: step 1 of the episode: the physics diverged") && err.contains("reset the simulation"),
        "{err}"
    );
}

/// No row of a failed iteration is written (only the initial row 0, if
/// any), nothing non-finite, and no summary.
fn assert_no_rows(run: &std::path::Path) {
    let log = std::fs::read_to_string(run.join("progress.csv")).unwrap_or_default();
    for row in log.lines().skip(1) {
        assert!(row.starts_with("0,"), "{}: a row of a failed iteration was written: {row}", run.display());
        assert!(!row.to_lowercase().contains("nan") && !row.contains("inf"), "{row}");
    }
    assert!(!run.join("summary.json").exists(), "{}: a failed run wrote a summary", run.display());
}

#[test]
fn expert_training_stops_at_a_non_finite_reward() {
    let dir = TempDir::new("faults-expert-inf");
    let run = dir.join("run");
    let out = mgail()
        .args(["expert", "train", "--env", OVERFLOWING, "--iterations", "2", "--samples-per-iteration", "200", "--out"])
        .arg(&run)
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(!out.status.success(), "a run learning from −∞ rewards succeeded: {err}");
    assert!(err.contains(&format!("{OVERFLOWING}: step ")) && err.contains("the reward is not finite (-inf)"), "{err}");
    assert_no_rows(&run);
}

#[test]
fn imitation_stops_at_a_non_finite_reward() {
    use mgail::data::{Arrays, Dataset, DatasetMeta, npz};
    let dir = TempDir::new("faults-gail-inf");
    // Two short expert episodes of the right sizes (11 observations, 3
    // actions); their values do not matter, the agent's first steps fail.
    let n = 20;
    let obs: Vec<f64> = (0..n * 11).map(|i| (i as f64 * 0.37).sin()).collect();
    let next: Vec<f64> = (0..n * 11).map(|i| ((i + 11) as f64 * 0.37).sin()).collect();
    let arrays = Arrays {
        obs_dim: 11,
        act_dim: 3,
        observations: obs,
        actions: (0..n * 3).map(|i| (i as f64 * 0.11).cos()).collect(),
        rewards: vec![1.0; n],
        next_observations: next,
        terminated: vec![false; n],
        truncated: (0..n).map(|t| t % 10 == 9).collect(),
        episode_id: (0..n as i64).map(|t| t / 10).collect(),
    };
    let meta = DatasetMeta::new(OVERFLOWING, "expert", 0, serde_json::json!({}));
    let expert = dir.join("expert.npz");
    npz::save(&Dataset::new(meta, arrays).unwrap(), &expert).unwrap();
    let run = dir.join("run");
    let out = mgail()
        .args(["train", "--method", "gail", "--env", OVERFLOWING, "--iterations", "2", "--samples-per-iteration", "200", "--expert"])
        .arg(&expert)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains(&format!("{OVERFLOWING}: step ")) && err.contains("the reward is not finite (-inf)"), "{err}");
    assert_no_rows(&run);
}

/// Item 11: the unknown id is reported as such (with the known ones), a
/// dataset of another environment is named by its file, and an OS error is
/// printed once.
#[test]
fn messages_name_the_environment_the_file_and_the_os_error_once() {
    let dir = TempDir::new("faults-messages");
    let expert = dir.join("pendulum-expert.npz");
    let out = mgail()
        .args(["data", "collect", "--episodes", "1", "--role", "expert", "--checkpoint"])
        .arg(policy(&dir))
        .arg("--out")
        .arg(&expert)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    // An online and an offline method (both through `mgail train`).
    for method in ["gail", "bc"] {
        let command = format!("train --method {method}");
        let run = |env: &str, expert: &std::path::Path| {
            mgail()
                .args(["train", "--method", method, "--env", env, "--expert"])
                .arg(expert)
                .arg("--out")
                .arg(dir.join("run"))
                .output()
                .unwrap()
        };
        let err = stderr(&run("Bogus-v0", &expert));
        assert!(
            err.contains("unknown environment id `Bogus-v0`") && err.contains("Hopper-v5") && !err.contains("dataset"),
            "{command}: {err}"
        );
        let err = stderr(&run("Bogus-v0", &dir.join("missing.npz")));
        assert!(err.contains("unknown environment id `Bogus-v0`"), "{command}: the env comes before the data: {err}");
        let err = stderr(&run("Hopper-v5", &expert));
        assert!(err.contains("pendulum-expert.npz") && err.contains("Pendulum-v1") && err.contains("Hopper-v5"), "{command}: {err}");
        let err = stderr(&run("Pendulum-v1", &dir.join("missing.npz")));
        assert_eq!(err.matches("os error 2").count(), 1, "{command}: {err}");
        assert!(err.contains("missing.npz"), "{command}: {err}");
        assert!(!dir.join("run").exists(), "{command}: a refused run made its directory");
    }
    let out = mgail().args(["data", "info"]).arg(dir.join("missing.npz")).output().unwrap();
    assert_eq!(stderr(&out).matches("os error 2").count(), 1, "{}", stderr(&out));
}

/// A one-iteration Pendulum policy, to collect a dataset with.
fn policy(dir: &TempDir) -> std::path::PathBuf {
    let run = dir.join("expert");
    let out = mgail()
        .args(["expert", "train", "--env", "Pendulum-v1", "--iterations", "1", "--samples-per-iteration", "200", "--out"])
        .arg(&run)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    run.join("checkpoints/policy-000001.safetensors")
}
