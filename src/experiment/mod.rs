//! Experiments: pipelines that chain the stages (data, imitation,
//! evaluation) and report on them: the demo, grid files and their plans,
//! the local runner.

pub mod demo;
pub mod grid;
pub mod report;
pub mod runner;

pub use demo::{DemoConfig, demo};
