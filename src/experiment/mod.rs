//! Experiments: pipelines that chain the stages (data, imitation,
//! evaluation) and report on them: the demo, grid files and their plans,
//! the local runner, Slurm scripts, exports and reports.

pub mod demo;
pub mod export;
pub mod grid;
pub mod layout;
pub mod report;
pub mod runner;
pub mod slurm;

pub use demo::{DemoConfig, demo};
