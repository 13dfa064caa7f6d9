//! Checks that `cargo xtask setup` has provisioned MuJoCo, bakes its folder
//! into the binaries' rpath (no LD_LIBRARY_PATH needed) and points the crate
//! at Gymnasium's model files, which are embedded at compile time.

use std::path::Path;

const MUJOCO_VERSION: &str = "3.17.0";
const GYMNASIUM_VERSION: &str = "1.4.0";

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let deps = root.join(".deps");
    let lib_dir = deps.join(format!("mujoco-{MUJOCO_VERSION}/lib"));
    let assets = deps.join(format!("gymnasium-{GYMNASIUM_VERSION}/assets"));
    let stamp = deps.join("READY");
    println!("cargo::rerun-if-changed={}", stamp.display());
    println!("cargo::rerun-if-changed=build.rs");

    let ready = lib_dir.join(format!("libmujoco.so.{MUJOCO_VERSION}")).is_file() && assets.join("hopper.xml").is_file() && stamp.is_file();
    if !ready {
        println!(
            "cargo::error=MuJoCo {MUJOCO_VERSION} is not set up in {}: run `cargo xtask setup` once (the README's commands do it for you)",
            deps.display()
        );
        return;
    }
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", lib_dir.display());
    // The code revision recorded in every run directory: the commit, with
    // `-dirty` when tracked files differ from it. Not `git describe
    // --dirty`, which rewrites the index when its stat data are stale (a
    // fresh worktree or clone, files touched): the index is watched below,
    // so that write made the next build rerun this script and recompile
    // the crate. `status --no-optional-locks` refreshes in memory only.
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    let revision = match (
        git(&["describe", "--always", "--abbrev=12"]),
        git(&["--no-optional-locks", "status", "--porcelain", "--untracked-files=no"]),
    ) {
        (Some(commit), Some(changes)) if changes.is_empty() => commit,
        (Some(commit), Some(_)) => format!("{commit}-dirty"),
        _ => "unknown".to_owned(),
    };
    println!("cargo::rustc-env=MGAIL_GIT_REVISION={revision}");
    // The git directory is `.git/` in a clone, elsewhere in a worktree
    // (where `.git` is a file and `.git/HEAD`, missing, would make cargo
    // rebuild the crate every time).
    let git_dir = git(&["rev-parse", "--absolute-git-dir"]).map(std::path::PathBuf::from).unwrap_or_else(|| root.join(".git"));
    println!("cargo::rerun-if-changed={}", git_dir.join("HEAD").display());
    println!("cargo::rerun-if-changed={}", git_dir.join("index").display());
    println!("cargo::rustc-env=MGAIL_GYMNASIUM_ASSETS={}", assets.display());
}
