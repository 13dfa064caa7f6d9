//! Minari interoperability: a dataset written by Minari 0.5.4 itself
//! (tests/fixtures/minari, made by tools/minari_check.py) imports with the
//! facts Minari reported, and our export imports back to the same data.

mod common;

use std::path::Path;

use common::{TempDir, mgail};

use mgail::data::{minari, npz};
use serde::Deserialize;

#[derive(Deserialize)]
struct Expected {
    length: usize,
    reward_sum: f64,
    first_obs: Vec<f64>,
    last_obs: Vec<f64>,
    truncated_last: bool,
}

fn fixture() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/minari/pendulum-fixture-v0")
}

#[test]
fn imports_what_minari_wrote() {
    let d = minari::import(&fixture()).unwrap();
    let expected: Vec<Expected> = serde_json::from_str(&std::fs::read_to_string(fixture().join("expected.json")).unwrap()).unwrap();
    assert_eq!(d.meta.env_id, "Pendulum-v1");
    assert_eq!(d.meta.role, "imported");
    let episodes = d.episodes();
    assert_eq!(episodes.len(), expected.len());
    for ((_, rows), e) in episodes.iter().zip(&expected) {
        assert_eq!(rows.len(), e.length);
        let sum: f64 = d.rewards[rows.clone()].iter().sum();
        assert!((sum - e.reward_sum).abs() < 1e-9 * e.reward_sum.abs().max(1.0));
        assert_eq!(d.obs(rows.start), &e.first_obs[..]);
        assert_eq!(&d.next_observations[(rows.end - 1) * 3..rows.end * 3], &e.last_obs[..]);
        assert_eq!(d.truncated[rows.end - 1], e.truncated_last);
    }
}

#[test]
fn cli_round_trip_through_minari() {
    let dir = TempDir::new("minari-cli");
    let npz_path = dir.join("imported.npz");
    assert!(mgail().args(["data", "import-minari"]).arg(fixture()).arg("--out").arg(&npz_path).status().unwrap().success());
    let exported = dir.join("exported");
    assert!(mgail().args(["data", "export-minari"]).arg(&npz_path).arg("--out").arg(&exported).status().unwrap().success());
    let again = minari::import(&exported).unwrap();
    let first = npz::load(&npz_path).unwrap();
    assert_eq!(again, first, "export → import reproduces the dataset, metadata included");
    // A directory that is not a Minari dataset is an error naming the file.
    let out = mgail().args(["data", "import-minari"]).arg(dir.path()).arg("--out").arg(dir.join("x.npz")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("metadata.json"));
}
