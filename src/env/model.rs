//! Where a task's MJCF model comes from: `xml_file` as Gymnasium reads it.
//!
//! A name without a leading `.`, `/` or `~` is one of Gymnasium 1.4.0's
//! asset files, embedded at build time (e.g. `walker2d.xml`, Walker2d-v4's
//! model, for `Walker2d-v5:xml_file=walker2d.xml`); anything else is a path
//! to the user's own file, read when the environment is made (relative to
//! the working directory, `~` expanded), so that a model's includes and
//! meshes resolve as MuJoCo resolves them.

use std::path::PathBuf;

use sha2::{Digest, Sha256};

use super::EnvError;

macro_rules! gym_assets {
    ($($file:literal),* $(,)?) => {
        &[$(($file, include_str!(concat!(env!("MGAIL_GYMNASIUM_ASSETS"), "/", $file)))),*]
    };
}

/// Gymnasium 1.4.0's MuJoCo asset files, by name.
const ASSETS: &[(&str, &str)] = gym_assets!(
    "ant.xml",
    "half_cheetah.xml",
    "hopper.xml",
    "humanoid.xml",
    "humanoidstandup.xml",
    "inverted_double_pendulum.xml",
    "inverted_pendulum.xml",
    "point.xml",
    "pusher.xml",
    "pusher_v5.xml",
    "reacher.xml",
    "swimmer.xml",
    "walker2d.xml",
    "walker2d_v5.xml",
);

/// A model's XML text and where it came from.
#[derive(Debug, Clone)]
pub struct ModelSource {
    /// `xml_file` as given.
    pub given: String,
    /// The file read, for the user's own models (`None` for assets).
    pub path: Option<PathBuf>,
    /// The XML text.
    pub xml: String,
}

impl ModelSource {
    /// Resolves `xml_file` for `task` (see the module doc) and reads it.
    ///
    /// # Errors
    /// [`EnvError::Model`] if the asset is unknown or the file unreadable.
    pub fn resolve(task: &str, xml_file: &str) -> Result<Self, EnvError> {
        let error = |reason: String| EnvError::Model { task: task.to_owned(), file: xml_file.to_owned(), reason };
        if !xml_file.starts_with(['.', '/', '~']) {
            let Some((_, xml)) = ASSETS.iter().find(|(name, _)| *name == xml_file) else {
                let names: Vec<&str> = ASSETS.iter().map(|(n, _)| *n).collect();
                return Err(error(format!(
                    "not one of Gymnasium's asset files ({}); start a path to your own file with `./` or `/`",
                    names.join(", ")
                )));
            };
            return Ok(Self { given: xml_file.to_owned(), path: None, xml: (*xml).to_owned() });
        }
        let path = match xml_file.strip_prefix('~') {
            Some(rest) => {
                let home = std::env::var_os("HOME").ok_or_else(|| error("`~` but HOME is not set".into()))?;
                PathBuf::from(home).join(rest.trim_start_matches('/'))
            }
            None => PathBuf::from(xml_file),
        };
        let xml = std::fs::read_to_string(&path).map_err(|e| error(format!("reading {}: {e}", path.display())))?;
        Ok(Self { given: xml_file.to_owned(), path: Some(path), xml })
    }

    /// SHA-256 of the XML text, as 64 hex digits: what identifies the model
    /// of an id whose `xml_file` is the user's (its path alone does not).
    pub fn hash(&self) -> String {
        Sha256::digest(self.xml.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assets_and_paths_resolve_as_gymnasium_resolves_them() {
        let a = ModelSource::resolve("Hopper-v5", "hopper.xml").unwrap();
        assert!(a.path.is_none() && a.xml.contains("<mujoco"));
        assert_eq!(a.hash().len(), 64);
        assert_ne!(a.hash(), ModelSource::resolve("Walker2d-v5", "walker2d.xml").unwrap().hash());
        let err = ModelSource::resolve("Hopper-v5", "hoper.xml").unwrap_err().to_string();
        assert!(err.contains("hoper.xml") && err.contains("hopper.xml") && err.contains("./"), "{err}");
        let err = ModelSource::resolve("Hopper-v5", "./no/such.xml").unwrap_err().to_string();
        assert!(err.contains("./no/such.xml") && err.contains("Hopper-v5"), "{err}");
    }
}
