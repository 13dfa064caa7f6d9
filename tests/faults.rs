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
