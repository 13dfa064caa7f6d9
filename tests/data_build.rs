//! The whole data build on Pendulum-v1 at a small budget, and the
//! invariants of what it writes.

mod common;

use std::path::Path;

use common::{TempDir, mgail};

use mgail::data::build::{DataBuildConfig, build};
use mgail::data::npz;
use mgail::data::subsample::Piece;

fn config() -> DataBuildConfig {
    let mut c = DataBuildConfig::paper("Pendulum-v1");
    c.expert_seeds = vec![0, 1];
    c.checkpoint_episodes = 5;
    c.non_expert_transitions = 3000;
    c.expert_episodes = 4;
    c.demo_sizes = vec![100, 300, 500, 600];
    c.subsample.whole_trajectories_from = 600;
    c.expert = common::pendulum_expert(30, 1000);
    c.expert.checkpoint_every = 2;
    c.expert.eval_episodes = 3;
    c
}

fn python() -> String {
    std::env::var("MGAIL_PYTHON").unwrap_or_else(|_| "python3".into())
}

#[test]
fn pendulum_build_has_the_papers_invariants() {
    let tmp = TempDir::new("build");
    let out = tmp.path();
    let s = build(&config(), out, &mut |_| {}).unwrap();

    // Built: a second build with the same config returns the summary
    // without measuring or collecting again; another config, or a missing
    // data file, builds again.
    let mut stages = Vec::new();
    let again = build(&config(), out, &mut |e| {
        if let mgail::data::build::BuildEvent::Stage { name, .. } = e {
            stages.push(name);
        }
    })
    .unwrap();
    assert_eq!(again, s);
    assert!(stages.is_empty(), "{stages:?}");
    let demo = out.join(s.demos.values().next().unwrap());
    let bytes = std::fs::read(&demo).unwrap();
    std::fs::remove_file(&demo).unwrap();
    let rebuilt = build(&config(), out, &mut |_| {}).unwrap();
    assert_eq!(rebuilt, s);
    assert_eq!(std::fs::read(&demo).unwrap(), bytes, "rebuilt to the same bytes");

    // The best candidate was chosen.
    let best = s.candidates.values().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(s.candidates[&s.expert_seed], best);
    // Non-experts lie between the random policy and the expert, near
    // their targets.
    assert!(s.random.mean < s.expert.mean, "{s:?}");
    for n in &s.non_experts {
        assert!(n.checkpoint.mean > s.random.mean && n.checkpoint.mean < s.expert.mean, "{n:?}");
        assert!((n.fraction_above_random - n.target).abs() < 0.25, "{n:?}");
    }
    assert!(s.non_experts[0].checkpoint.mean < s.non_experts[1].checkpoint.mean, "50 % below 70 %");
    // Each non-expert's mean-action return is its policy's, on the chosen
    // expert's selection episodes, and the summary.md shows it.
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for n in &s.non_experts {
        let policy = mgail::rl::checkpoint::PolicyFile::load(&out.join(&n.checkpoint.path)).unwrap().policy;
        let c = config();
        let want = mgail::rl::evaluate(&policy, "Pendulum-v1", c.selection_episodes, false, 1_000_000 + s.expert_seed, 1).unwrap().mean();
        assert_eq!(n.deterministic_return, Some(want), "{n:?}");
        assert!(md.contains(&format!("| {want:.1} |")), "{md}");
    }

    let trajectories = npz::load(&out.join(&s.expert_trajectories)).unwrap();
    assert_eq!(trajectories.episodes().len(), 4);
    assert!(trajectories.episodes().iter().all(|(_, r)| r.len() == 200), "full-length episodes");
    for ne in &s.non_experts {
        let d = npz::load(&out.join(&ne.file)).unwrap();
        assert_eq!(d.len(), 3000);
        assert_eq!(d.meta.role, "non-expert");
    }
    for (&n, file) in &s.demos {
        let path = out.join(file);
        let demo = npz::load(&path).unwrap();
        assert_eq!(demo.len(), n, "N is exact");
        let pieces: Vec<Piece> = serde_json::from_value(demo.meta.sampling["pieces"].clone()).unwrap();
        let episodes = trajectories.episodes();
        for ((_, rows), p) in demo.episodes().iter().zip(&pieces) {
            if n < 600 {
                assert_eq!(p.length, 50);
            }
            let src = &episodes.iter().find(|(e, _)| *e == p.episode).unwrap().1;
            let s0 = src.start + p.start;
            assert!(s0 + p.length <= src.end, "inside its trajectory");
            assert_eq!(demo.observations[rows.start * 3..rows.end * 3], trajectories.observations[s0 * 3..(s0 + p.length) * 3]);
            assert_eq!(demo.actions[rows.clone()], trajectories.actions[s0..s0 + p.length]);
        }
        // Bit-for-bit round trip: saving what was loaded gives the same bytes.
        let copy = out.join(format!("copy-{file}"));
        npz::save(&demo, &copy).unwrap();
        assert_eq!(std::fs::read(&copy).unwrap(), std::fs::read(&path).unwrap());
        // numpy alone reads it and finds the invariants.
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/read_dataset.py");
        let py = std::process::Command::new(python())
            .arg(&script)
            .arg(&path)
            .arg("--check")
            .output()
            .unwrap_or_else(|e| panic!("cannot run {} ({e}); `cargo xtask test` provides a Python with numpy", python()));
        assert!(py.status.success(), "{}", String::from_utf8_lossy(&py.stderr));
        assert!(String::from_utf8_lossy(&py.stdout).contains(&format!("ok: {n} transitions")));
    }
}

#[test]
fn mismatched_files_are_rejected_with_the_file_named() {
    let dir = TempDir::new("mismatch");
    let out = mgail().args(["data", "info"]).arg(dir.join("nope.npz")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.npz"));
    std::fs::write(dir.join("junk.npz"), b"PK\x03\x04 not really").unwrap();
    let out = mgail().args(["data", "info"]).arg(dir.join("junk.npz")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("junk.npz"), "{err}");
}

/// A finished build's chosen policies (what `grid export` commits) are
/// enough to rebuild its datasets bit for bit, through the CLI, without
/// training; a summary whose recorded expert return the policy does not
/// give is refused.
#[test]
fn recollect_rebuilds_the_datasets_bit_for_bit_from_the_chosen_policies() {
    let root = TempDir::new("recollect");
    let mut c = config();
    c.expert.iterations = 6;
    c.demo_sizes = vec![100, 600];
    let built = root.join("built");
    let summary = build(&c, &built, &mut |_| {}).unwrap();
    // What an export keeps: no expert run directories, only these files.
    let kept = root.join("kept");
    for rel in mgail::data::build::recollect_files(&summary) {
        std::fs::create_dir_all(kept.join(&rel).parent().unwrap()).unwrap();
        std::fs::copy(built.join(&rel), kept.join(&rel)).unwrap();
    }
    let again = root.join("again");
    let out = mgail().args(["data", "recollect"]).arg(&kept).arg("--out").arg(&again).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!again.join("experts/seed-0/state.safetensors").exists(), "nothing was trained");
    for file in summary.files() {
        assert!(std::fs::read(built.join(&file)).unwrap() == std::fs::read(again.join(&file)).unwrap(), "{file} differs");
    }
    assert_eq!(std::fs::read_to_string(built.join("summary.json")).unwrap(), std::fs::read_to_string(again.join("summary.json")).unwrap());
    assert!(mgail::data::build::completed(&c, &again).is_some(), "a grid would take the folder as built");
    // A results folder without the policies: refused, with the way out;
    // with --train-expert the chosen expert alone is trained again, to the
    // same files.
    let bare = root.join("bare");
    for rel in ["config.toml", "summary.json", "checkpoint-returns.csv"] {
        std::fs::create_dir_all(&bare).unwrap();
        std::fs::copy(built.join(rel), bare.join(rel)).unwrap();
    }
    let out = mgail().args(["data", "recollect"]).arg(&bare).arg("--out").arg(root.join("bare-out")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("is missing") && err.contains("--train-expert"), "{err}");
    let retrained = root.join("retrained");
    let out = mgail().args(["data", "recollect", "--train-expert"]).arg(&bare).arg("--out").arg(&retrained).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let seed = summary.expert_seed;
    assert!(retrained.join(format!("experts/seed-{seed}/state.safetensors")).exists(), "the chosen expert was trained");
    let others: Vec<u64> = c.expert_seeds.iter().copied().filter(|&s| s != seed).collect();
    assert!(others.iter().all(|s| !retrained.join(format!("experts/seed-{s}")).exists()), "only the chosen one");
    for file in summary.files() {
        assert!(std::fs::read(built.join(&file)).unwrap() == std::fs::read(retrained.join(&file)).unwrap(), "{file} differs");
    }
    // A build made before the non-experts' mean-action returns were
    // recorded (no `deterministic_return`): recollected, with them measured.
    let mut old: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(kept.join("summary.json")).unwrap()).unwrap();
    for n in old["non_experts"].as_array_mut().unwrap() {
        assert!(n.as_object_mut().unwrap().remove("deterministic_return").is_some());
    }
    let older = root.join("older");
    std::fs::create_dir_all(&older).unwrap();
    for rel in mgail::data::build::recollect_files(&summary) {
        std::fs::create_dir_all(older.join(&rel).parent().unwrap()).unwrap();
        std::fs::copy(kept.join(&rel), older.join(&rel)).unwrap();
    }
    std::fs::write(older.join("summary.json"), serde_json::to_string_pretty(&old).unwrap()).unwrap();
    let out = mgail().args(["data", "recollect"]).arg(&older).arg("--out").arg(root.join("older-out")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        std::fs::read_to_string(built.join("summary.json")).unwrap(),
        std::fs::read_to_string(root.join("older-out/summary.json")).unwrap()
    );
    // A recorded mean-action return the policy does not give is refused.
    let mut wrong = old.clone();
    wrong["non_experts"][0]["deterministic_return"] = serde_json::json!(-1.5);
    std::fs::write(older.join("summary.json"), serde_json::to_string_pretty(&wrong).unwrap()).unwrap();
    let out = mgail().args(["data", "recollect"]).arg(&older).arg("--out").arg(root.join("older-wrong")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("summary differs from the one recorded"), "{err}");
    // A summary that records another expert return is refused.
    let text = std::fs::read_to_string(kept.join("summary.json")).unwrap();
    let recorded = format!("\"expert_deterministic_return\": {}", summary.expert_deterministic_return);
    assert!(text.contains(&recorded), "{text}");
    std::fs::write(kept.join("summary.json"), text.replace(&recorded, "\"expert_deterministic_return\": 1.5")).unwrap();
    let out = mgail().args(["data", "recollect"]).arg(&kept).arg("--out").arg(root.join("refused")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("not the build's policies"), "{err}");
}
