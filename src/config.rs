//! Overlaying partial TOML tables on complete configs: a file or a grid
//! table names only the fields it changes, over defaults that may depend on
//! the task (e.g. the paper's Walker2d experts have an entropy bonus).
//!
//! **Fields added later.** A config is serialised into identities: a cell's
//! id hashes its run and data-build configs, a data build compares its
//! `config.toml` text, an imitation run compares its config on resume.
//! A field added after runs were made must not change those identities
//! while it has its neutral default, or committed results would lose their
//! ids and runs in progress could not resume. Such a field is declared
//! `#[serde(default, skip_serializing_if = "crate::config::is_default")]`:
//! at its default it is left out of every serialisation (and so of every
//! identity), and reading an older file gives it the default.

/// Whether `value` is its type's default: the `skip_serializing_if` of
/// fields added after a format's first release (see the module doc).
pub fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

/// Overlays `top` on `base`, table by table: a field of `top` replaces the
/// same field of `base`, a table is merged into the same table.
pub fn merge(base: &mut toml::Table, top: toml::Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// `defaults` with the fields of `changes` overlaid. Unknown or ill-typed
/// fields are errors that name them (the configs deny unknown fields).
pub fn overlay<T: serde::Serialize + serde::de::DeserializeOwned>(defaults: &T, changes: toml::Table) -> Result<T, String> {
    let mut base: toml::Table =
        toml::to_string(defaults).map_err(|e| e.to_string())?.parse().map_err(|e: toml::de::Error| e.to_string())?;
    merge(&mut base, changes);
    // toml's messages span lines ("unknown field ...\nin `expert`"): one line.
    toml::Value::Table(base).try_into::<T>().map_err(|e| e.to_string().split_whitespace().collect::<Vec<_>>().join(" "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::build::DataBuildConfig;

    #[test]
    fn overlays_keep_the_task_defaults_they_do_not_name() {
        let changes: toml::Table = "[expert]\niterations = 1500\n".parse().unwrap();
        let walker = overlay(&DataBuildConfig::paper("Walker2d-v5"), changes).unwrap();
        assert_eq!(walker.expert.iterations, 1500);
        // Walker2d's entropy bonus survives (a plain serde default would be Hopper's 0).
        assert_eq!(walker.expert.trpo.entropy_coef, 1e-4);
        assert_eq!(walker.expert.samples_per_iteration, DataBuildConfig::paper("Walker2d-v5").expert.samples_per_iteration);
        let bad: toml::Table = "[expert]\niteration = 1500\n".parse().unwrap();
        let e = overlay(&DataBuildConfig::paper("Ant-v5"), bad).unwrap_err();
        assert!(e.contains("iteration"), "{e}");
    }
}
