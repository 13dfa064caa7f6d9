//! The demo's pipeline at a tiny budget (the README's main job runs the
//! same code on Hopper-v5 with a larger one).

mod common;

#[test]
fn tiny_demo_writes_a_report_and_a_figure() {
    let tmp = common::TempDir::new("demo");
    let out = tmp.join("demo");
    let status = common::mgail().args(["demo", "--tiny", "--out"]).arg(&out).status().unwrap();
    assert!(status.success());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in ["GAIL", "U-GAIL", "M-GAIL", "total return", "learning-curves.svg"] {
        assert!(report.contains(needle), "report lacks {needle}:\n{report}");
    }
    let svg = std::fs::read_to_string(out.join("learning-curves.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("M-GAIL"));
    for run in ["gail-s0", "gail-s1", "u-gail-s0", "u-gail-s1", "m-gail-s0", "m-gail-s1"] {
        assert!(out.join("runs").join(run).join("summary.json").exists(), "{run}");
    }
    assert!(out.join("data/figure3.svg").exists());
}
