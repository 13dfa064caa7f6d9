//! Small dense networks: an MLP with its reverse and forward modes, and
//! Adam. Nothing here knows about reinforcement learning.
//!
//! Why an explicit implementation over a GEMM crate rather than a general
//! framework: the networks are tiny (2×100 tanh, inputs 3–105), so
//! per-operation overhead dominates and frameworks pay it on every op;
//! TRPO needs an exact Fisher-vector product, which wants forward mode
//! (the R-op) that e.g. candle does not have; and a build of seconds rather
//! than minutes. The measurements behind the choice are in
//! `mgail bench nn` and docs/performance.md.
//!
//! Networks run in `f32` ([`Scalar`] also covers `f64`, which the gradient
//! checks use): GEMM throughput doubles and the policy's noise dwarfs the
//! rounding; sums over a batch (losses, KL, surrogate) accumulate in `f64`.

pub mod adam;
pub mod bench;
pub mod mlp;
mod net;
mod scalar;

pub use adam::{Adam, AdamConfig};
pub use mlp::{MlpError, MlpShape, Scratch, Tape, backward, forward, input_backward, jvp};
pub use net::Net;

/// Checks the hidden widths of a network in a config (`field` names it):
/// no zero width, and within [`mlp::MAX_PARAMS`] with an input and an
/// output of one (the real ones are the task's, known later; a network of
/// hidden widths this large is refused whatever they are).
pub fn check_hidden(field: &str, hidden: &[usize]) -> Result<(), HiddenError> {
    let mut sizes = vec![1];
    sizes.extend_from_slice(hidden);
    sizes.push(1);
    mlp::validate_sizes(&sizes).map_err(|error| HiddenError { field: field.to_owned(), hidden: hidden.to_vec(), error })
}

/// Hidden widths of a config that no network can have ([`check_hidden`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {hidden:?}: {error}")]
pub struct HiddenError {
    /// The config field.
    pub field: String,
    /// Its value.
    pub hidden: Vec<usize>,
    /// What is wrong with it.
    pub error: MlpError,
}
pub use scalar::Scalar;
