//! Experiments: pipelines that chain the stages (data, imitation,
//! evaluation) and report on them. For now, the demo.

pub mod demo;
pub mod grid;

pub use demo::{DemoConfig, demo};
