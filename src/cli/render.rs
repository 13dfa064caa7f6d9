//! `mgail policy render`: a video of a policy's episodes, made by the
//! Python package's `python -m mgail render` (`mgail.record_video`), the
//! one implementation. MuJoCo's renderer and the video encoders are
//! reached through Python (MuJoCo's own bindings with EGL or OSMesa,
//! imageio-ffmpeg), which the Rust library does not bind; this command
//! passes its arguments on and says clearly when that Python is missing.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::Command;

use anyhow::{Result, bail};
use clap::Args;

/// Interpreter to use when neither `--python` nor `MGAIL_PYTHON` names one.
const DEFAULT_PYTHON: &str = "python3";

/// Exit status of the launcher below when `mgail` is not importable.
const NO_PACKAGE: i32 = 3;

/// Runs `python -m mgail render` with the arguments after the script,
/// after checking that the package is there (exit status [`NO_PACKAGE`]
/// otherwise, which a missing `mgail` would not give).
fn launcher() -> String {
    format!(
        "import importlib.util, sys\nif importlib.util.find_spec('mgail') is None:\n    sys.exit({NO_PACKAGE})\nfrom mgail.__main__ import main\nsys.exit(main())"
    )
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Policy file (checkpoints/policy-*.safetensors).
    #[arg(long)]
    checkpoint: PathBuf,
    /// The video: a .mp4 or .gif file.
    #[arg(long)]
    out: PathBuf,
    /// mgail id to act in (default: the policy's own).
    #[arg(long)]
    env: Option<String>,
    /// Episodes, one after the other in the video.
    #[arg(long, default_value_t = 1)]
    episodes: usize,
    /// Episode i starts from reset(seed = SEED + i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Frames a second (default: real time).
    #[arg(long)]
    fps: Option<f64>,
    /// Draw actions from the Gaussian instead of taking its mean.
    #[arg(long)]
    stochastic: bool,
    /// Frame width in pixels (default: Gymnasium's).
    #[arg(long)]
    width: Option<u32>,
    /// Frame height in pixels (default: Gymnasium's).
    #[arg(long)]
    height: Option<u32>,
    /// Camera name of the model (default: Gymnasium's).
    #[arg(long)]
    camera: Option<String>,
    /// End episodes after this many steps (default: the task's time limit).
    #[arg(long)]
    max_steps: Option<usize>,
    /// Python interpreter with the mgail package and its `video` extra
    /// (default: $MGAIL_PYTHON, else python3).
    #[arg(long)]
    python: Option<PathBuf>,
}

impl RenderArgs {
    /// The arguments of `python -m mgail render` (paths as they are, not
    /// as text: a file name need not be UTF-8).
    fn python_args(&self) -> Vec<OsString> {
        let mut args: Vec<OsString> = vec![
            "render".into(),
            "--checkpoint".into(),
            self.checkpoint.clone().into(),
            "--out".into(),
            self.out.clone().into(),
            "--episodes".into(),
            self.episodes.to_string().into(),
            "--seed".into(),
            self.seed.to_string().into(),
        ];
        let optional = [
            ("--env", self.env.clone()),
            ("--fps", self.fps.map(|f| f.to_string())),
            ("--width", self.width.map(|w| w.to_string())),
            ("--height", self.height.map(|h| h.to_string())),
            ("--camera", self.camera.clone()),
            ("--max-steps", self.max_steps.map(|m| m.to_string())),
        ];
        for (flag, value) in optional {
            if let Some(value) = value {
                args.extend([flag.into(), value.into()]);
            }
        }
        if self.stochastic {
            args.push("--stochastic".into());
        }
        args
    }
}

pub fn render(args: RenderArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let python = args.python.clone().or_else(|| std::env::var_os("MGAIL_PYTHON").map(PathBuf::from)).unwrap_or(DEFAULT_PYTHON.into());
    let install = "install the package with `pip install './python[video]'` from a checkout, or name another interpreter with --python or MGAIL_PYTHON";
    let status = match Command::new(&python).arg("-c").arg(launcher()).args(args.python_args()).status() {
        Ok(status) => status,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            bail!(
                "`mgail policy render` films through the Python package, and the interpreter {} was not found: {install}",
                python.display()
            )
        }
        Err(e) => bail!("running {}: {e}", python.display()),
    };
    match status.code() {
        Some(0) => Ok(()),
        Some(NO_PACKAGE) => {
            bail!("`mgail policy render` films through the Python package, which {} cannot import: {install}", python.display())
        }
        // `python -m mgail render` has printed its error already.
        Some(code) => bail!("python -m mgail render (in {}) failed with exit status {code}", python.display()),
        None => bail!("python -m mgail render (in {}) was killed by a signal", python.display()),
    }
}
