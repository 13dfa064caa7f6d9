//! `mgail demo`: the whole pipeline at a small budget, with progress.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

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
    let bar = super::progress::Bar::stages(24);
    let start = std::time::Instant::now();
    let report = demo(&config, &args.out, &mut |event| match event {
        DemoEvent::Stage(name, steps) => bar.stage(name, steps),
        DemoEvent::Step => bar.step(),
        DemoEvent::Build(e) => bar.build_event(&e),
    })?;
    bar.finish();
    println!("{}", std::fs::read_to_string(&report)?);
    println!(
        "done in {:.0} s; report: {} (figure: {})",
        start.elapsed().as_secs_f64(),
        report.display(),
        args.out.join("learning-curves.svg").display()
    );
    Ok(())
}
