//! Replays of Gymnasium 1.4.0 + MuJoCo 3.17.0 reference trajectories
//! (tests/fixtures/replay, written by tools/gym_reference.py) must agree to
//! the last bit (max |Δ| = 0).

use std::path::{Path, PathBuf};
mod common;

use common::{TempDir, mgail};

use mgail::env::replay::{ReplayOutput, parse_input, replay};
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    expected: Expected,
}

#[derive(Deserialize)]
struct Expected {
    obs0: Vec<f64>,
    steps: Vec<ExpectedStep>,
}

#[derive(Deserialize)]
struct ExpectedStep {
    obs: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: std::collections::BTreeMap<String, serde_json::Value>,
    qpos: Vec<f64>,
    qvel: Vec<f64>,
}

/// Bit for bit: same MuJoCo binary, same inputs, same expression order.
const TOLERANCE: f64 = 0.0;

fn fixtures() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/replay");
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "json")).collect();
    files.sort();
    files
}

/// Largest |a − b| over two equally long slices.
fn max_diff(what: &str, a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn compare(name: &str, got: &ReplayOutput, expected: &Expected) -> f64 {
    let mut worst = max_diff(&format!("{name} obs0"), &got.obs0, &expected.obs0);
    assert_eq!(got.steps.len(), expected.steps.len(), "{name}: step count");
    for (t, (g, e)) in got.steps.iter().zip(&expected.steps).enumerate() {
        let at = format!("{name} step {t}");
        worst = worst
            .max(max_diff(&format!("{at} obs"), &g.obs, &e.obs))
            .max(max_diff(&format!("{at} qpos"), &g.qpos, &e.qpos))
            .max(max_diff(&format!("{at} qvel"), &g.qvel, &e.qvel))
            .max((g.reward - e.reward).abs());
        assert_eq!(g.terminated, e.terminated, "{at}: terminated");
        assert_eq!(g.truncated, e.truncated, "{at}: truncated");
        let info = serde_json::to_value(&g.info).unwrap();
        let info = info.as_object().unwrap();
        let keys: Vec<&String> = info.keys().collect();
        assert_eq!(keys, e.info.keys().collect::<Vec<_>>(), "{at}: info keys");
        for (k, v) in &e.info {
            // Numbers, or arrays of them (Humanoid's tendon lengths).
            let numbers = |v: &serde_json::Value| -> Vec<f64> {
                match v {
                    serde_json::Value::Array(items) => items.iter().map(|x| x.as_f64().unwrap()).collect(),
                    x => vec![x.as_f64().unwrap()],
                }
            };
            let (got, want) = (numbers(&info[k]), numbers(v));
            worst = worst.max(max_diff(&format!("{at} info.{k}"), &got, &want));
        }
    }
    worst
}

#[test]
fn replays_match_gymnasium() {
    let files = fixtures();
    let mut envs_seen = std::collections::BTreeSet::new();
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let input = parse_input(&text).unwrap();
        let fixture: Fixture = serde_json::from_str(&text).unwrap();
        let got = replay(&input).unwrap();
        let name = path.file_name().unwrap().to_string_lossy();
        let worst = compare(&name, &got, &fixture.expected);
        assert!(worst <= TOLERANCE, "{name}: max difference {worst:e}");
        // The fixtures' ids are written canonically by hand (keys sorted,
        // Python's repr): the canonicaliser must agree.
        assert_eq!(mgail::env::canonical_id(&input.env_id).unwrap(), input.env_id, "{name}: id not canonical");
        eprintln!("{:<100} max|Δ| {worst:e}", input.env_id);
        envs_seen.insert(input.env_id.clone());
    }
    for id in mgail::env::env_ids() {
        assert!(envs_seen.contains(id), "no reference trajectory of {id}");
    }
}

/// Tasks without a termination rule.
const NEVER_TERMINATE: &[&str] = &["Pendulum-v1", "HalfCheetah-v5", "Swimmer-v5", "Reacher-v5", "Pusher-v5", "HumanoidStandup-v5"];

/// The fixtures exercise what is easy to get wrong: out-of-bounds actions,
/// steps after termination, truncation.
#[test]
fn fixtures_cover_the_hard_cases() {
    let mut covered = std::collections::BTreeSet::new();
    for path in fixtures() {
        let text = std::fs::read_to_string(&path).unwrap();
        let input = parse_input(&text).unwrap();
        let fixture: Fixture = serde_json::from_str(&text).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let env = mgail::env::make(&input.env_id).unwrap();
        let spec = env.spec();
        let out_of_bounds = input.actions.iter().flatten().enumerate().filter(|(i, a)| {
            let j = i % spec.action_dim();
            **a < spec.action_low[j] || **a > spec.action_high[j]
        });
        assert!(out_of_bounds.count() > 10, "{name}: too few out-of-bounds actions");
        let steps = &fixture.expected.steps;
        let task = input.env_id.split(':').next().unwrap();
        let limit = mgail::env::task(task).unwrap().max_episode_steps;
        if steps.len() > limit {
            assert!(steps[limit - 1].truncated && steps[..limit - 1].iter().all(|s| !s.truncated), "{name}: truncation at {limit}");
        }
        match steps.iter().position(|s| s.terminated) {
            Some(first) => assert!(steps.len() > first + 20, "{name}: too few steps after termination"),
            None => assert!(
                NEVER_TERMINATE.contains(&task) || input.env_id.contains("terminate_when_unhealthy=False"),
                "{name}: {task} can terminate but its trajectory does not"
            ),
        }
        covered.insert(input.env_id.clone());
    }
    for id in mgail::env::env_ids() {
        assert!(covered.contains(id), "no reference trajectory of {id} (tools/gym_reference.py generate)");
    }
}

#[test]
fn cli_replay_writes_the_same_numbers() {
    let path = fixtures().into_iter().find(|p| p.to_string_lossy().contains("Hopper")).unwrap();
    let tmp = TempDir::new("replay");
    let out = tmp.join("replay.json");
    let status = mgail().args(["env", "replay"]).arg(&path).arg("--output").arg(&out).status().unwrap();
    assert!(status.success());
    let got: ReplayOutput = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let fixture: Fixture = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert!(compare("cli", &got, &fixture.expected) <= TOLERANCE);
}

#[test]
fn cli_reports_bad_input_by_file_and_field() {
    let dir = TempDir::new("bad-replay");
    let cases = [
        ("missing.json", r#"{"env_id": "Hopper-v5", "qpos0": [], "qvel0": []}"#, "actions"),
        (
            "type.json",
            r#"{"env_id": "Hopper-v5", "qpos0": [0,0,0,0,0,0], "qvel0": [0,0,0,0,0,0], "actions": [[0,0,"a"]]}"#,
            "actions[0][2]",
        ),
        ("syntax.json", r#"{"env_id": "Hopper-v5", "#, "line 1"),
        ("unknown.json", r#"{"env_id": "Hopper-v9", "qpos0": [], "qvel0": [], "actions": []}"#, "Walker2d-v5"),
        (
            "length.json",
            r#"{"env_id": "Hopper-v5", "qpos0": [0,0,0,0,0,0], "qvel0": [0,0,0,0,0,0], "actions": [[0,0,0],[0,0]]}"#,
            "actions[1]",
        ),
        ("state.json", r#"{"env_id": "Hopper-v5", "qpos0": [0,0,0], "qvel0": [0,0,0,0,0,0], "actions": []}"#, "qpos0"),
    ];
    for (file, json, needle) in cases {
        let path = dir.join(file);
        std::fs::write(&path, json).unwrap();
        let out = mgail().args(["env", "replay"]).arg(&path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{file}: accepted");
        assert!(stderr.contains(file) && stderr.contains(needle), "{file}: `{stderr}` lacks `{needle}`");
    }
}

#[test]
fn cli_list_and_bench_run() {
    let out = mgail().args(["env", "list"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for id in mgail::env::env_ids() {
        assert!(text.contains(id), "list lacks {id}");
    }
    // Every task's arguments, with their defaults.
    for needle in ["healthy_z_range", "(0.7,inf)", "include_cfrc_ext_in_observation", "contact_force_range"] {
        assert!(text.contains(needle), "list lacks {needle}");
    }
    let out = mgail().args(["env", "bench", "--env", "Hopper-v5", "--steps", "300"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("Hopper-v5"));
}
