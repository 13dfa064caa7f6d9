//! Bad input at the command line: each is refused with an error naming the
//! option and the value, before any file is written (issue #16).

use std::process::Command;

/// `grid slurm` with a value that would inject a shell command into the
/// job scripts, in each option that goes into a directive.
#[test]
fn grid_slurm_refuses_values_that_would_inject_commands() {
    let dir = std::env::temp_dir().join(format!("mgail-faults-slurm-{}", std::process::id()));
    for (option, value) in [
        ("--time", "1:00:00\ntouch X"),
        ("--partition", "debug\ntouch X"),
        ("--account", "$(touch X)"),
        ("--qos", "`touch X`"),
        ("--mem", "4G'"),
        ("--cpus-per-task", "0"),
        ("--max-array-size", "0"),
        ("--sbatch-line", "--x=1\ntouch X"),
        ("--setup-command", "module load x\ntouch X"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_mgail")).args(["grid", "slurm"]).arg(&dir).args([option, value]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{option} {value:?} was accepted");
        assert!(err.contains(option), "{option} {value:?}: {err}");
        assert!(!dir.exists(), "{option}: nothing may be written");
    }
    // A directive's value starts with `--` by rule, and is taken as one.
    let out = Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["grid", "slurm"])
        .arg(&dir)
        .args(["--sbatch-line", "--constraint=avx2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("unexpected argument") && err.contains("plan.json"), "{err}");
}

/// Issue #16 item 6: network sizes in a config are errors naming the field,
/// not panics or a 40 GB allocation.
#[test]
fn network_sizes_in_configs_are_validated() {
    let dir = std::env::temp_dir().join(format!("mgail-faults-sizes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (toml, field) in [("[policy]\nhidden = [0, 100]\n", "policy.hidden"), ("[policy]\nhidden = [100000, 100000]\n", "policy.hidden")] {
        let cfg = dir.join("c.toml");
        std::fs::write(&cfg, toml).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_mgail"))
            .args(["expert", "train", "--env", "Pendulum-v1", "--iterations", "1", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(dir.join("run"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(field) && !err.contains("panicked"), "{toml}: {err}");
    }
    let mut c = mgail::il::GailConfig::paper("Pendulum-v1", mgail::il::Method::MGail);
    c.discriminator.hidden = vec![0];
    let e = c.validate(1).unwrap_err();
    assert!(e.contains("discriminator.hidden = [0]"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue #16 item 3: a cell id edited to leave the grid, or an env name
/// that would, is refused before anything is written outside the grid.
#[test]
fn ids_and_env_names_cannot_leave_the_grid() {
    let root = std::env::temp_dir().join(format!("mgail-faults-paths-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let mgail = || std::process::Command::new(env!("CARGO_BIN_EXE_mgail"));
    let grid = root.join("g.toml");
    let text = |env: &str| {
        format!(
            "name = \"t\"\nenvs = [\"{env}\"]\nnon_expert = [0.5]\nn = [100]\nk = [300]\nseeds = [0]\niterations = 2\neval_every = 1\n[[methods]]\nmethod = \"gail\"\n"
        )
    };
    std::fs::write(&grid, text("../../x")).unwrap();
    let out = mgail().args(["grid", "plan"]).arg(&grid).arg("--out").arg(root.join("a/grid")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("environment `../../x`"), "{err}");
    assert!(!root.join("x").exists() && !root.join("a/grid/plan.json").exists());
    std::fs::write(&grid, text("Bogus-v0")).unwrap();
    let out = mgail().args(["grid", "plan"]).arg(&grid).arg("--out").arg(root.join("b")).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("Bogus-v0"));
    // A plan edited by hand.
    std::fs::write(&grid, text("Pendulum-v1")).unwrap();
    let dir = root.join("c/grid");
    assert!(mgail().args(["grid", "plan"]).arg(&grid).arg("--out").arg(&dir).status().unwrap().success());
    let plan = std::fs::read_to_string(dir.join("plan.json")).unwrap();
    let id = plan.split("\"id\": \"").nth(1).unwrap().split('"').next().unwrap().to_owned();
    std::fs::write(dir.join("plan.json"), plan.replace(&id, "../../escaped_cell")).unwrap();
    for cmd in [&["grid", "run"][..], &["grid", "status"][..]] {
        let out = mgail().args(cmd).arg(&dir).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains("plan.json") && err.contains("../../escaped_cell"), "{cmd:?}: {err}");
    }
    assert!(!root.join("escaped_cell").exists() && !root.join("c/escaped_cell").exists());
    std::fs::remove_dir_all(&root).unwrap();
}
