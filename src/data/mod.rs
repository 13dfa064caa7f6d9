//! Demonstration data: validated transition datasets, their files, and
//! the pipeline that makes them (collection from a policy, sub-trajectory
//! sampling).

pub mod build;
pub mod collect;
pub mod dataset;
pub mod minari;
pub mod npz;
pub mod subsample;

use std::path::{Path, PathBuf};

pub use dataset::{Arrays, Dataset, DatasetMeta, FORMAT, PolicySource, ReturnStats};

/// Errors of the data layer; each names the file (when there is one) and
/// the field.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum DataError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
    #[error("{path}: {field}: {message}")]
    InFile { path: PathBuf, field: String, message: String },
}

impl DataError {
    /// Attaches the file to an [`DataError::Invalid`].
    pub fn in_file(self, path: &Path) -> Self {
        match self {
            DataError::Invalid { field, message } => DataError::InFile { path: path.to_owned(), field, message },
            other => other,
        }
    }
}
