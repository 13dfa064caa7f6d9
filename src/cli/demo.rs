//! `mgail demo`: the whole pipeline at a small budget, with progress.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use mgail::data::build::BuildEvent;
use mgail::experiment::demo::{DemoConfig, DemoEvent, demo};

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Environment id.
    #[arg(long, default_value = "Hopper-v5")]
    env: String,
    /// Output folder.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    /// A seconds-long run on Pendulum-v1 (what the tests run).
    #[arg(long)]
    tiny: bool,
}

pub fn run(args: DemoArgs) -> Result<()> {
    let config = if args.tiny { DemoConfig::tiny() } else { DemoConfig::small(&args.env) };
    println!("mgail demo on {}: expert → datasets → GAIL, U-GAIL, M-GAIL × {} seeds → report", config.env_id, config.seeds.len());
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>24} {bar:30} {pos}/{len} [{elapsed_precise} < {eta_precise}] {msg}")
            .expect("valid template"),
    );
    let start = std::time::Instant::now();
    let report = demo(&config, &args.out, &mut |event| match event {
        DemoEvent::Stage(name, steps) | DemoEvent::Build(BuildEvent::Stage { name, steps }) => {
            // Without a terminal the bar is hidden: say the stage in the log.
            if bar.is_hidden() {
                eprintln!("{name}");
            }
            bar.reset();
            bar.set_length(steps);
            bar.set_prefix(name);
            bar.set_message("");
        }
        DemoEvent::Step | DemoEvent::Build(BuildEvent::Step) => bar.inc(1),
        DemoEvent::Build(BuildEvent::Expert { progress, .. }) => {
            bar.set_position(progress.iteration);
            if let Some(e) = progress.eval_return {
                bar.set_message(format!("eval {e:.1}"));
            }
        }
    })?;
    bar.finish_and_clear();
    println!("{}", std::fs::read_to_string(&report)?);
    println!(
        "done in {:.0} s; report: {} (figure: {})",
        start.elapsed().as_secs_f64(),
        report.display(),
        args.out.join("learning-curves.svg").display()
    );
    Ok(())
}
