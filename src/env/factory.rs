//! Where a run's environments come from: an [`EnvFactory`].
//!
//! A trainer makes one environment per rollout worker and more for its
//! evaluation episodes, so it takes a factory rather than one environment.
//! An id of the registry (a `String`) is the factory of mgail's own
//! environments; the Python package implements the trait for a Gymnasium
//! environment of the user's.

use super::{Env, EnvError};

/// Makes the environments of a run, each independent of the others.
pub trait EnvFactory: Send + Sync {
    /// The id that the run records and that datasets are matched by.
    fn id(&self) -> &str;

    /// A new environment, to be reset before its first step.
    ///
    /// # Errors
    /// Whatever making the environment raises.
    fn make(&self) -> Result<Box<dyn Env>, EnvError>;

    /// What identifies the environments beyond their id, recorded in the
    /// run's identity so that a run resumes only on the same kind of
    /// environment (e.g. the Python class of a user's environment); `None`
    /// for the registry's, which the id identifies.
    fn source(&self) -> Option<serde_json::Value> {
        None
    }
}

/// The registry's environment of this id ([`super::make`]).
impl EnvFactory for String {
    fn id(&self) -> &str {
        self
    }

    fn make(&self) -> Result<Box<dyn Env>, EnvError> {
        super::make(self)
    }
}
