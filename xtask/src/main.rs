//! Project automation: `cargo xtask <task>`.
//!
//! mgail links MuJoCo 3.17.0 dynamically through `mujoco-rs`, whose build
//! script runs before anything of ours and needs the library in place. This
//! small binary has no MuJoCo dependency, so it can build and run first: it
//! fetches the pinned wheels with pip (hash-checked), unpacks the library and
//! the Gymnasium model files into `.deps/`, installs the system packages the
//! tests need, and then hands over to cargo.
//!
//! Tasks:
//! - `setup`: provision `.deps/` (idempotent).
//! - `test [ARGS]`: setup, system packages, then `cargo test --release --workspace ARGS`,
//!   then the Python package: built into a virtual environment
//!   (`target/python-venv`, made once) and its pytest suite (`python/tests`).
//! - `demo [ARGS]`: setup, then `cargo run --release -- demo ARGS`.
//! - `lint`: setup, then what a change must pass besides the tests:
//!   `cargo fmt --check`, clippy with warnings as errors, and the library's
//!   documentation with warnings (broken or private links) as errors.

use std::ffi::OsString;
use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use anyhow::{Context, Result, bail};

const MUJOCO_VERSION: &str = "3.17.0";
const GYMNASIUM_VERSION: &str = "1.4.0";
/// Debian packages the build needs beyond the toolchain, by a command each
/// provides: pkg-config (how mujoco-rs finds MuJoCo), HDF5 (Minari files).
/// (command on PATH, or absolute path of a file, that the package provides;
/// the Debian package).
const TEST_SYSTEM_PACKAGES: &[(&str, &str)] = &[
    ("pkg-config", "pkg-config"),
    ("h5cc", "libhdf5-dev"),
    // The PNG figures' text.
    ("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "fonts-dejavu-core"),
];

/// The single-node Slurm cluster the grid tests submit to (see
/// `tools/slurm/cluster.sh`).
const SLURM_PACKAGES: &[(&str, &str)] =
    &[("slurmctld", "slurmctld"), ("slurmd", "slurmd"), ("sbatch", "slurm-client"), ("munged", "munge")];

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(err) => {
            eprintln!("xtask: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<ExitCode> {
    let mut args = std::env::args_os().skip(1);
    let task = args.next().and_then(|a| a.into_string().ok()).unwrap_or_default();
    let rest: Vec<OsString> = args.collect();
    let root = workspace_root();
    match task.as_str() {
        "setup" => {
            ensure_system_packages(TEST_SYSTEM_PACKAGES)?;
            provision(&root)?;
            Ok(ExitCode::SUCCESS)
        }
        "test" => {
            ensure_system_packages(TEST_SYSTEM_PACKAGES)?;
            provision(&root)?;
            let python_path = provision_numpy(&root)?;
            // SAFETY: single-threaded here; the variable is read by the child
            // processes only (the tests check files with numpy).
            unsafe { std::env::set_var("PYTHONPATH", python_path) };
            // The grid tests run a grid on a real Slurm cluster: start one on
            // this machine (MGAIL_SKIP_SLURM=1 skips that test instead).
            let slurm = std::env::var_os("MGAIL_SKIP_SLURM").is_none();
            if slurm {
                ensure_system_packages(SLURM_PACKAGES)
                    .context("the Slurm test needs a local cluster (MGAIL_SKIP_SLURM=1 skips that test)")?;
                let dir = root.join(".deps/slurm");
                slurm_cluster(&root, "start", &dir)?;
                // SAFETY: as above.
                unsafe {
                    std::env::set_var("SLURM_CONF", dir.join("slurm.conf"));
                    std::env::set_var("MGAIL_REQUIRE_SLURM", "1");
                }
            }
            // The bindings crate is tested by its pytest suite, below (a
            // test harness of its own would need libpython).
            let code = cargo(&root, &["test", "--release", "--workspace", "--exclude", "mgail-python"], &rest);
            if slurm && let Err(e) = slurm_cluster(&root, "stop", &root.join(".deps/slurm")) {
                eprintln!("xtask: warning: stopping the test cluster: {e:#}");
            }
            let python = python_tests(&root);
            match (code?, python?) {
                (c, _) if c != ExitCode::SUCCESS => Ok(c),
                (_, p) => Ok(p),
            }
        }
        "demo" => {
            ensure_system_packages(TEST_SYSTEM_PACKAGES)?;
            provision(&root)?;
            cargo(&root, &["run", "--release", "--bin", "mgail", "--", "demo"], &rest)
        }
        "lint" => {
            provision(&root)?;
            let steps: [&[&str]; 3] = [
                &["fmt", "--all", "--check"],
                &["clippy", "--release", "--workspace", "--all-targets", "--", "-D", "warnings"],
                &["doc", "--release", "--no-deps", "--lib", "-p", "mgail"],
            ];
            // SAFETY: single-threaded here; read by the cargo children.
            unsafe { std::env::set_var("RUSTDOCFLAGS", "-D warnings") };
            for step in steps {
                let code = cargo(&root, step, &[])?;
                if code != ExitCode::SUCCESS {
                    return Ok(code);
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        other => {
            eprintln!("usage: cargo xtask <setup|test|demo|lint> [ARGS...]");
            if other.is_empty() { Ok(ExitCode::from(2)) } else { bail!("unknown task `{other}`") }
        }
    }
}

/// `tools/slurm/cluster.sh start|stop DIR`.
fn slurm_cluster(root: &Path, action: &str, dir: &Path) -> Result<()> {
    let status = Command::new("bash")
        .arg(root.join("tools/slurm/cluster.sh"))
        .arg(action)
        .arg(dir)
        .status()
        .context("running tools/slurm/cluster.sh")?;
    if !status.success() {
        bail!("tools/slurm/cluster.sh {action} failed ({status}); set MGAIL_SKIP_SLURM=1 to run the tests without the Slurm test");
    }
    Ok(())
}

fn workspace_root() -> PathBuf {
    // xtask/Cargo.toml lives one level below the workspace root.
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask has a parent").to_path_buf()
}

fn cargo(root: &Path, fixed: &[&str], rest: &[OsString]) -> Result<ExitCode> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo).current_dir(root).args(fixed).args(rest).status().context("running cargo")?;
    Ok(match status.code() {
        Some(0) => ExitCode::SUCCESS,
        Some(c) => ExitCode::from(u8::try_from(c).unwrap_or(1)),
        None => ExitCode::FAILURE,
    })
}

/// Installs the missing Debian packages (by the command they provide) when we
/// can (root with apt-get); otherwise says what to install.
fn ensure_system_packages(packages: &[(&str, &str)]) -> Result<()> {
    let present = |what: &str| if what.starts_with('/') { Path::new(what).is_file() } else { on_path(what) };
    let missing: Vec<&str> = packages.iter().filter(|(what, _)| !present(what)).map(|(_, package)| *package).collect();
    if missing.is_empty() {
        return Ok(());
    }
    let is_root = Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.starts_with(b"0"));
    if !is_root || !on_path("apt-get") {
        bail!("missing system packages: {} (install them, e.g. `sudo apt-get install {}`)", missing.join(" "), missing.join(" "));
    }
    eprintln!("xtask: installing {}", missing.join(" "));
    let ok = Command::new("apt-get").arg("update").arg("-qq").status()?.success()
        && Command::new("apt-get")
            .args(["install", "-y", "-qq", "--no-install-recommends"])
            .args(&missing)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()?
            .success();
    if !ok {
        bail!("apt-get could not install {}", missing.join(" "));
    }
    Ok(())
}

fn on_path(command: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(command).is_file()))
}

/// Layout of `.deps/` (all of it derived from the pinned wheels):
/// - `mujoco-3.17.0/lib/libmujoco.so.3.17.0` and the link `libmujoco.so`;
/// - `gymnasium-1.4.0/assets/*.xml`, Gymnasium's MuJoCo model files;
/// - `READY`, written last, naming the versions.
fn provision(root: &Path) -> Result<()> {
    let deps = root.join(".deps");
    let stamp = deps.join("READY");
    let expected = format!("mujoco {MUJOCO_VERSION}\ngymnasium {GYMNASIUM_VERSION}\n");
    if fs::read_to_string(&stamp).is_ok_and(|s| s == expected) {
        return Ok(());
    }
    eprintln!("xtask: fetching MuJoCo {MUJOCO_VERSION} and Gymnasium {GYMNASIUM_VERSION} model files (pip, hash-checked)");
    fs::create_dir_all(&deps)?;
    let wheels = deps.join("wheels");
    fs::create_dir_all(&wheels)?;
    pip_download(root, &wheels)?;

    let mujoco_wheel = find_wheel(&wheels, &format!("mujoco-{MUJOCO_VERSION}-"))?;
    let gym_wheel = find_wheel(&wheels, &format!("gymnasium-{GYMNASIUM_VERSION}-"))?;

    // Unpack into a scratch folder, then rename into place, so that an
    // interrupted setup never leaves a half-written library behind.
    let scratch = deps.join("unpack.tmp");
    let _ = fs::remove_dir_all(&scratch);
    let lib_name = format!("libmujoco.so.{MUJOCO_VERSION}");
    let lib_dir = scratch.join(format!("mujoco-{MUJOCO_VERSION}/lib"));
    fs::create_dir_all(&lib_dir)?;
    let mut archive = open_zip(&mujoco_wheel)?;
    extract(&mut archive, &format!("mujoco/{lib_name}"), &lib_dir.join(&lib_name))?;
    std::os::unix::fs::symlink(&lib_name, lib_dir.join("libmujoco.so"))?;

    let asset_dir = scratch.join(format!("gymnasium-{GYMNASIUM_VERSION}/assets"));
    fs::create_dir_all(&asset_dir)?;
    let mut archive = open_zip(&gym_wheel)?;
    let prefix = "gymnasium/envs/mujoco/assets/";
    let mut names = Vec::new();
    for name in archive.file_names() {
        let name = name.with_context(|| format!("reading {}", gym_wheel.display()))?;
        if name.starts_with(prefix) && name.ends_with(".xml") {
            names.push(name.into_owned());
        }
    }
    if names.is_empty() {
        bail!("{}: no model files under {prefix}", gym_wheel.display());
    }
    for name in &names {
        extract(&mut archive, name, &asset_dir.join(&name[prefix.len()..]))?;
    }

    for part in [format!("mujoco-{MUJOCO_VERSION}"), format!("gymnasium-{GYMNASIUM_VERSION}")] {
        let target = deps.join(&part);
        let _ = fs::remove_dir_all(&target);
        fs::rename(scratch.join(&part), &target)?;
    }
    fs::remove_dir_all(&scratch)?;
    let tmp = deps.join("READY.tmp");
    fs::write(&tmp, expected)?;
    fs::rename(tmp, stamp)?;
    eprintln!("xtask: MuJoCo {MUJOCO_VERSION} ready in {}", deps.display());
    Ok(())
}

/// numpy for the tests that check our files with numpy alone, installed
/// with pip into `.deps/python` (no virtual environment needed); returns
/// the PYTHONPATH that finds it.
fn provision_numpy(root: &Path) -> Result<OsString> {
    const NUMPY: &str = "numpy==2.4.6";
    let dir = root.join(".deps/python");
    let stamp = dir.join(format!("READY-{NUMPY}"));
    if !stamp.exists() {
        eprintln!("xtask: installing {NUMPY} into {} for the tests", dir.display());
        let _ = fs::remove_dir_all(&dir);
        let python = std::env::var_os("PYTHON").unwrap_or_else(|| "python3".into());
        let status = Command::new(&python)
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--only-binary=:all:", "--target"])
            .arg(&dir)
            .arg(NUMPY)
            .env("PIP_ROOT_USER_ACTION", "ignore")
            .status()
            .context("running pip to install numpy")?;
        if !status.success() {
            bail!("pip could not install {NUMPY}");
        }
        fs::write(&stamp, "")?;
    }
    let mut paths = vec![dir];
    if let Some(existing) = std::env::var_os("PYTHONPATH") {
        paths.extend(std::env::split_paths(&existing));
    }
    Ok(std::env::join_paths(paths)?)
}

/// What the Python tests need beside the package's own dependencies:
/// the build backend (used without build isolation, so that the cargo
/// build is cached between runs), pytest, Gymnasium's MuJoCo extra (the
/// reference environments), matplotlib (the docs' example) and the
/// package's `video` extra (imageio, imageio-ffmpeg: `record_video`).
const PYTHON_TEST_PACKAGES: &[&str] = &[
    "maturin>=1.9,<2",
    "pytest>=8",
    "gymnasium[mujoco]==1.4.0",
    "mujoco==3.17.0",
    "matplotlib>=3.8",
    "numpy>=1.26",
    "imageio>=2.31",
    "imageio-ffmpeg>=0.5",
];

/// Builds the Python package (`python/`) into `target/python-venv` (made
/// once, with [`PYTHON_TEST_PACKAGES`]) and runs its pytest suite with
/// the CLI beside it (`MGAIL_BIN`, for the tests that compare the two).
fn python_tests(root: &Path) -> Result<ExitCode> {
    let venv = root.join("target/python-venv");
    let bin = venv.join("bin");
    let stamp = venv.join(format!("READY-{}", PYTHON_TEST_PACKAGES.join(" ").replace(['>', '<', '=', ',', '[', ']'], "_")));
    // As if the environment were activated: the build backend runs the
    // venv's `maturin` from PATH.
    let mut path = vec![bin.clone()];
    path.extend(std::env::var_os("PATH").map(|p| std::env::split_paths(&p).collect::<Vec<_>>()).unwrap_or_default());
    let path = std::env::join_paths(path)?;
    let run = |cmd: &mut Command, what: &str| -> Result<()> {
        let status = cmd
            .current_dir(root)
            .env_remove("PYTHONPATH")
            .env("PATH", &path)
            .env("VIRTUAL_ENV", &venv)
            .status()
            .with_context(|| what.to_owned())?;
        if !status.success() {
            bail!("{what} failed ({status})");
        }
        Ok(())
    };
    if !stamp.exists() {
        eprintln!("xtask: making {} for the Python tests", venv.display());
        let _ = fs::remove_dir_all(&venv);
        let python = std::env::var_os("PYTHON").unwrap_or_else(|| "python3".into());
        run(Command::new(&python).args(["-m", "venv"]).arg(&venv), "python3 -m venv (apt-get install python3-venv)")?;
        run(
            Command::new(bin.join("pip")).args(["install", "--quiet", "--disable-pip-version-check"]).args(PYTHON_TEST_PACKAGES),
            "pip install (the Python test packages)",
        )?;
        fs::write(&stamp, "")?;
    }
    eprintln!("xtask: building the Python package into {}", venv.display());
    run(
        Command::new(bin.join("pip"))
            .args(["install", "--quiet", "--disable-pip-version-check", "--no-build-isolation", "--no-deps", "--force-reinstall"])
            .arg(root.join("python")),
        "pip install ./python",
    )?;
    let status = Command::new(bin.join("python"))
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("python/tests"))
        .env("MGAIL_BIN", root.join("target/release/mgail"))
        .env_remove("PYTHONPATH")
        .env("PATH", &path)
        .env("VIRTUAL_ENV", &venv)
        .current_dir(root)
        .status()
        .context("running pytest")?;
    Ok(if status.success() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

fn pip_download(root: &Path, dest: &Path) -> Result<()> {
    let platform = match std::env::consts::ARCH {
        "x86_64" => "manylinux_2_28_x86_64",
        "aarch64" => "manylinux_2_28_aarch64",
        other => bail!("no pinned MuJoCo wheel for architecture {other} (x86_64 and aarch64 Linux are supported)"),
    };
    let python = std::env::var_os("PYTHON").unwrap_or_else(|| "python3".into());
    // The wheel tag is fixed (CPython 3.11) so that the same file, with the
    // same hash, is fetched whatever Python runs pip; only the library and
    // the XML files are used, never the Python code.
    let status = Command::new(&python)
        .args(["-m", "pip", "download", "--quiet", "--disable-pip-version-check", "--no-deps"])
        .args(["--only-binary=:all:", "--implementation", "cp", "--python-version", "3.11"])
        .args(["--platform", platform, "--require-hashes", "-r"])
        .arg(root.join("tools/deps/wheels.txt"))
        .arg("-d")
        .arg(dest)
        .status()
        .with_context(|| {
            format!("running `{} -m pip`: fetching MuJoCo needs Python 3 with pip (apt-get install python3-pip)", python.to_string_lossy())
        })?;
    if !status.success() {
        bail!("pip could not fetch the wheels listed in tools/deps/wheels.txt");
    }
    Ok(())
}

fn find_wheel(dir: &Path, prefix: &str) -> Result<PathBuf> {
    for entry in fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if name.starts_with(prefix) && name.ends_with(".whl") {
            return Ok(path);
        }
    }
    bail!("no wheel {prefix}*.whl in {}", dir.display())
}

fn open_zip(path: &Path) -> Result<zip::ZipArchive<fs::File>> {
    let file = fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    zip::ZipArchive::new(file).with_context(|| format!("reading {}", path.display()))
}

fn extract(archive: &mut zip::ZipArchive<fs::File>, name: &str, dest: &Path) -> Result<()> {
    let mut entry = archive.by_name(name).with_context(|| format!("{name} not in wheel"))?;
    let mut bytes = Vec::with_capacity(entry.size() as usize);
    entry.read_to_end(&mut bytes)?;
    fs::write(dest, bytes).with_context(|| format!("writing {}", dest.display()))
}
