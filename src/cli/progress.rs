//! The command line's one rendering of the library's progress events: a
//! bar with its stage, position, rate-based ETA and a message, hidden when
//! stderr is not a terminal (then stage names and messages go to stderr as
//! log lines instead).

use indicatif::{ProgressBar, ProgressStyle};
use mgail::data::build::BuildEvent;

/// A progress bar over the stages of a long command.
pub struct Bar {
    bar: ProgressBar,
}

impl Bar {
    /// A bar over named stages (data builds, grids, the demo); the stage
    /// name is shown in a column `width` wide.
    pub fn stages(width: usize) -> Self {
        let bar = ProgressBar::new(0);
        let template = format!("{{prefix:>{width}}} {{bar:30}} {{pos}}/{{len}} [{{elapsed_precise}} < {{eta_precise}}] {{msg}}");
        bar.set_style(ProgressStyle::with_template(&template).expect("valid template"));
        Self { bar }
    }

    /// A bar over the `iterations` of one training run.
    pub fn iterations(iterations: u64) -> Self {
        let bar = ProgressBar::new(iterations);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} it [{elapsed_precise} < {eta_precise}] {msg}").expect("valid template"),
        );
        Self { bar }
    }

    /// A new stage of `steps` steps (its name logged when the bar is hidden).
    pub fn stage(&self, name: impl Into<String>, steps: u64) {
        let name = name.into();
        if self.bar.is_hidden() {
            eprintln!("{name}");
        }
        self.bar.reset();
        self.bar.set_length(steps);
        self.bar.set_prefix(name);
        self.bar.set_message("");
    }

    /// One step of the stage done.
    pub fn step(&self) {
        self.bar.inc(1);
    }

    /// `steps` steps of the stage done.
    pub fn set_position(&self, steps: u64) {
        self.bar.set_position(steps);
    }

    /// The text after the bar.
    pub fn message(&self, message: impl Into<String>) {
        self.bar.set_message(message.into());
    }

    /// A line above the bar (or on stderr when it is hidden).
    pub fn say(&self, line: String) {
        if self.bar.is_hidden() { eprintln!("{line}") } else { self.bar.println(line) }
    }

    /// A data build's event: its stages, steps and expert iterations.
    pub fn build_event(&self, event: &BuildEvent<'_>) {
        match event {
            BuildEvent::Stage { name, steps } => self.stage(name.clone(), *steps),
            BuildEvent::Step => self.step(),
            BuildEvent::Expert { progress, .. } => {
                self.set_position(progress.iteration);
                if let Some(e) = progress.eval_return {
                    self.message(format!("eval {e:.1}"));
                }
            }
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
