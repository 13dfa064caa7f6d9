//! Policy and trainer files: safetensors (readable by numpy and PyTorch
//! without our code) with the context as string metadata, written
//! atomically.
//!
//! Integrity: every file written records two SHA-256 digests in its
//! metadata, checked on load, so that a flipped bit cannot silently change
//! a resumed run or a policy. `tensors_sha256` ([`tensors_sha256`]) covers
//! the tensors, by name in sorted order: for each, the name, the dtype
//! (safetensors' string, `F32`), the shape and the data bytes, each
//! length-prefixed. `metadata_sha256` covers the other metadata entries,
//! by key in sorted order, each key and value length-prefixed. A file
//! without them (written before they existed) still loads, with a warning.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use sha2::{Digest, Sha256};

use super::GaussianPolicy;
use crate::io::write_atomic;
use crate::nn::MlpShape;

/// Errors reading or writing checkpoint files; each names the file.
#[derive(Debug, thiserror::Error)]
#[allow(missing_docs)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a safetensors file: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: field `{field}`: {message}")]
    Field { path: PathBuf, field: String, message: String },
    #[error("{path}: the {what} do not match their SHA-256 `{key}` (recorded {recorded}, computed {computed}): the file is corrupt")]
    Checksum { path: PathBuf, what: &'static str, key: &'static str, recorded: String, computed: String },
}

/// Metadata key of the tensors' digest.
pub const TENSORS_SHA256: &str = "tensors_sha256";
/// Metadata key of the other metadata entries' digest.
pub const METADATA_SHA256: &str = "metadata_sha256";

/// Feeds `bytes` to `h` after its length (u64, little-endian), so that no
/// two sequences of fields hash alike.
fn feed(h: &mut Sha256, bytes: &[u8]) {
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(bytes);
}

/// SHA-256 (hex) of `tensors` = `(name, dtype, shape, little-endian data)`,
/// taken in name order: per tensor the name, the dtype string, the number
/// of dimensions and each dimension (u64 LE), and the data.
pub fn tensors_sha256<'a>(tensors: impl IntoIterator<Item = (&'a str, Dtype, &'a [usize], &'a [u8])>) -> String {
    let mut sorted: Vec<_> = tensors.into_iter().collect();
    sorted.sort_by(|a, b| a.0.cmp(b.0));
    let mut h = Sha256::new();
    for (name, dtype, shape, data) in sorted {
        feed(&mut h, name.as_bytes());
        feed(&mut h, dtype.to_string().as_bytes());
        h.update((shape.len() as u64).to_le_bytes());
        for &d in shape {
            h.update((d as u64).to_le_bytes());
        }
        feed(&mut h, data);
    }
    hex(&h.finalize())
}

/// SHA-256 (hex) of the metadata entries other than the two digests, by
/// key: each key and value, length-prefixed.
fn metadata_sha256<'a>(metadata: impl IntoIterator<Item = (&'a String, &'a String)>) -> String {
    let mut sorted: Vec<_> = metadata.into_iter().filter(|(k, _)| *k != TENSORS_SHA256 && *k != METADATA_SHA256).collect();
    sorted.sort();
    let mut h = Sha256::new();
    for (k, v) in sorted {
        feed(&mut h, k.as_bytes());
        feed(&mut h, v.as_bytes());
    }
    hex(&h.finalize())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Format tag of policy files.
pub const POLICY_FORMAT: &str = "mgail-policy/1";

/// Writes named f32 tensors (1-D) and metadata to `path`, atomically,
/// with the digests of both (module doc) added to the metadata.
pub fn save_tensors(path: &Path, tensors: &[(&str, &[f32])], mut metadata: BTreeMap<String, String>) -> Result<(), CheckpointError> {
    let bytes: Vec<(String, Vec<u8>, usize)> =
        tensors.iter().map(|(name, data)| (name.to_string(), data.iter().flat_map(|x| x.to_le_bytes()).collect(), data.len())).collect();
    let shapes: Vec<[usize; 1]> = bytes.iter().map(|(_, _, n)| [*n]).collect();
    let digest = tensors_sha256(bytes.iter().zip(&shapes).map(|((name, b, _), shape)| (name.as_str(), Dtype::F32, &shape[..], &b[..])));
    let meta_digest = metadata_sha256(&metadata);
    metadata.insert(TENSORS_SHA256.into(), digest);
    metadata.insert(METADATA_SHA256.into(), meta_digest);
    let views: Vec<(String, TensorView<'_>)> =
        bytes.iter().map(|(name, b, n)| (name.clone(), TensorView::new(Dtype::F32, vec![*n], b).expect("sizes agree"))).collect();
    let info: HashMap<String, String> = metadata.into_iter().collect();
    let mut data =
        safetensors::serialize(views, Some(info)).map_err(|e| CheckpointError::Format { path: path.into(), message: e.to_string() })?;
    sort_header(&mut data);
    write_atomic(path, &data).map_err(|source| CheckpointError::Io { path: path.into(), source })
}

/// Rewrites a safetensors file's JSON header with its keys in sorted order,
/// in place. safetensors writes the metadata from a `HashMap`, whose order
/// changes from one map to the next, so the same state gave files that
/// differed in their header bytes; sorted, the same content gives the same
/// bytes. The header's length, and so every data offset, is unchanged: the
/// same entries in another order serialise to as many bytes (any slack is
/// padding, which the format allows as trailing spaces).
fn sort_header(data: &mut [u8]) {
    let Some(len) = data.get(..8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize) else { return };
    let Some(header) = data.get(8..8 + len) else { return };
    // serde_json's map is ordered by key (the crate's `preserve_order` is off).
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(header) else { return };
    let sorted = serde_json::to_vec(&value).expect("serialises");
    if sorted.len() <= len {
        data[8..8 + sorted.len()].copy_from_slice(&sorted);
        data[8 + sorted.len()..8 + len].fill(b' ');
    }
}

/// A tensor file read back.
pub struct TensorFile {
    path: PathBuf,
    tensors: HashMap<String, Vec<f32>>,
    /// The string metadata.
    pub metadata: HashMap<String, String>,
    /// Whether the file recorded its digests (and they matched; a mismatch
    /// is an error). `false` for files written before digests existed.
    pub verified: bool,
}

impl TensorFile {
    /// Reads `path`; every tensor must be f32, and the digests recorded in
    /// the metadata must match (module doc). A file without digests loads
    /// with a one-line warning on stderr and `verified == false`.
    pub fn read(path: &Path) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io { path: path.into(), source })?;
        let format = |message: String| CheckpointError::Format { path: path.into(), message };
        let (_, meta) = SafeTensors::read_metadata(&bytes).map_err(|e| format(e.to_string()))?;
        let st = SafeTensors::deserialize(&bytes).map_err(|e| format(e.to_string()))?;
        let metadata = meta.metadata().clone().unwrap_or_default();
        let views = st.tensors();
        let computed = [
            (TENSORS_SHA256, "tensors", tensors_sha256(views.iter().map(|(n, v)| (n.as_str(), v.dtype(), v.shape(), v.data())))),
            (METADATA_SHA256, "metadata entries", metadata_sha256(&metadata)),
        ];
        let mut verified = true;
        for (key, what, computed) in computed {
            match metadata.get(key) {
                Some(recorded) if *recorded == computed => {}
                Some(recorded) => {
                    return Err(CheckpointError::Checksum { path: path.into(), what, key, recorded: recorded.clone(), computed });
                }
                None => verified = false,
            }
        }
        if !verified {
            eprintln!(
                "warning: {}: no {TENSORS_SHA256} / {METADATA_SHA256} in its metadata (written by an older mgail); loaded without an integrity check",
                path.display()
            );
        }
        let mut tensors = HashMap::new();
        for name in st.names() {
            let view = st.tensor(name).map_err(|e| format(e.to_string()))?;
            if view.dtype() != Dtype::F32 {
                return Err(CheckpointError::Field {
                    path: path.into(),
                    field: name.into(),
                    message: format!("dtype {:?}, expected F32", view.dtype()),
                });
            }
            let data = view.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            tensors.insert(name.to_string(), data);
        }
        Ok(Self { path: path.into(), tensors, metadata, verified })
    }

    fn field_error(&self, field: &str, message: impl Into<String>) -> CheckpointError {
        CheckpointError::Field { path: self.path.clone(), field: field.into(), message: message.into() }
    }

    /// The tensor `name`, which must have `len` finite values.
    pub fn tensor(&self, name: &str, len: usize) -> Result<Vec<f32>, CheckpointError> {
        let t = self.tensors.get(name).ok_or_else(|| self.field_error(name, "missing tensor"))?;
        if t.len() != len {
            return Err(self.field_error(name, format!("{} values, expected {len}", t.len())));
        }
        if let Some(i) = t.iter().position(|x| !x.is_finite()) {
            return Err(self.field_error(name, format!("value {i} is not finite ({})", t[i])));
        }
        Ok(t.clone())
    }

    /// Checks that the file's `format` entry is `expected` (a file of
    /// another kind or version is an error naming both).
    pub fn expect_format(&self, expected: &str) -> Result<(), CheckpointError> {
        let format: String = self.meta("format")?;
        if format != expected {
            return Err(self.field_error("format", format!("`{format}`, expected `{expected}`")));
        }
        Ok(())
    }

    /// Metadata entry `key`, parsed as JSON into `T`.
    pub fn meta<T: serde::de::DeserializeOwned>(&self, key: &str) -> Result<T, CheckpointError> {
        let text = self.metadata.get(key).ok_or_else(|| self.field_error(key, "missing metadata entry"))?;
        serde_json::from_str(text).map_err(|e| self.field_error(key, e.to_string()))
    }
}

/// A policy together with what it is a policy for.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyFile {
    /// The environment the policy acts in.
    pub env_id: String,
    /// The policy.
    pub policy: GaussianPolicy,
    /// Training iteration it was saved at.
    pub iteration: u64,
    /// Free-form facts recorded with it (returns, seed, ...), JSON values.
    pub info: BTreeMap<String, serde_json::Value>,
}

impl PolicyFile {
    /// Writes the policy to `path` (safetensors: tensor `params`, metadata
    /// `format`, `env_id`, `sizes`, `iteration`, `info`, `mgail_version`).
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        let mut meta = BTreeMap::new();
        meta.insert("format".into(), serde_json::to_string(POLICY_FORMAT).unwrap());
        meta.insert("env_id".into(), serde_json::to_string(&self.env_id).unwrap());
        meta.insert("sizes".into(), serde_json::to_string(self.policy.shape.sizes()).unwrap());
        meta.insert("iteration".into(), self.iteration.to_string());
        meta.insert("info".into(), serde_json::to_string(&self.info).unwrap());
        meta.insert("mgail_version".into(), serde_json::to_string(crate::VERSION).unwrap());
        save_tensors(path, &[("params", &self.policy.params)], meta)
    }

    /// Reads and validates a policy file.
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let file = TensorFile::read(path)?;
        file.expect_format(POLICY_FORMAT)?;
        let sizes: Vec<usize> = file.meta("sizes")?;
        let shape = MlpShape::try_new(&sizes).map_err(|e| file.field_error("sizes", e.to_string()))?;
        let params = file.tensor("params", shape.n_params() + shape.n_out())?;
        let env_id: String = file.meta("env_id")?;
        // A policy for an environment of other widths would panic in the
        // first forward pass; an unknown id is left to whoever makes the
        // environment (it says which ids exist).
        if let Ok(env) = crate::env::make(&env_id) {
            let spec = env.spec();
            if (shape.n_in(), shape.n_out()) != (spec.obs_dim, spec.action_dim()) {
                return Err(file.field_error(
                    "sizes",
                    format!(
                        "{sizes:?} maps {} observations to {} actions, but {env_id} has {} and {}",
                        shape.n_in(),
                        shape.n_out(),
                        spec.obs_dim,
                        spec.action_dim()
                    ),
                ));
            }
        }
        Ok(Self { env_id, policy: GaussianPolicy { shape, params }, iteration: file.meta("iteration")?, info: file.meta("info")? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    #[test]
    fn policy_files_round_trip_and_bad_ones_name_the_field() {
        let dir = std::env::temp_dir().join(format!("mgail-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let policy = GaussianPolicy::new(11, &[16, 16], 3, -0.5, &mut rng::from_seed(0));
        let mut info = BTreeMap::new();
        info.insert("eval_return".to_string(), serde_json::json!(123.5));
        let file = PolicyFile { env_id: "Hopper-v5".into(), policy, iteration: 40, info };
        let path = dir.join("p.safetensors");
        file.save(&path).unwrap();
        assert_eq!(PolicyFile::load(&path).unwrap(), file);

        let mut meta = BTreeMap::new();
        meta.insert("format".to_string(), format!("{POLICY_FORMAT:?}"));
        meta.insert("sizes".to_string(), "[11, 16, 3]".to_string());
        let bad = dir.join("bad.safetensors");
        save_tensors(&bad, &[("params", &[0.0; 5])], meta).unwrap();
        let err = PolicyFile::load(&bad).unwrap_err().to_string();
        assert!(err.contains("bad.safetensors") && err.contains("params"), "{err}");
        std::fs::write(&bad, b"garbage").unwrap();
        let err = PolicyFile::load(&bad).unwrap_err().to_string();
        assert!(err.contains("bad.safetensors"), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// Issue #16, item 7: a flipped bit in a tensor or in the metadata of a
    /// policy or state file is an error naming the file and the digest; a
    /// file written without digests (by an older mgail) still loads,
    /// marked unverified.
    #[test]
    fn a_flipped_bit_in_a_tensor_or_the_metadata_is_an_error() {
        let dir = std::env::temp_dir().join(format!("mgail-ckpt-flip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let policy = GaussianPolicy::new(3, &[4], 1, -0.5, &mut rng::from_seed(1));
        let file = PolicyFile { env_id: "Pendulum-v1".into(), policy, iteration: 40, info: BTreeMap::new() };
        let path = dir.join("policy.safetensors");
        file.save(&path).unwrap();
        let good = std::fs::read(&path).unwrap();
        assert!(TensorFile::read(&path).unwrap().verified);

        // The last byte is the high byte of the last f32 (log σ = -0.5):
        // flipping its low bit gives another finite value.
        let mut bad = good.clone();
        *bad.last_mut().unwrap() ^= 1;
        std::fs::write(&path, &bad).unwrap();
        let err = PolicyFile::load(&path).unwrap_err().to_string();
        assert!(err.contains("policy.safetensors") && err.contains(TENSORS_SHA256), "{err}");

        // "iteration":"40" → "41" in the JSON header.
        let at = good.windows(4).position(|w| w == b"\"40\"").expect("the iteration in the header");
        let mut bad = good.clone();
        bad[at + 2] = b'1';
        std::fs::write(&path, &bad).unwrap();
        let err = PolicyFile::load(&path).unwrap_err().to_string();
        assert!(err.contains("policy.safetensors") && err.contains(METADATA_SHA256), "{err}");

        // The same file as an older mgail wrote it: no digests.
        let params: Vec<u8> = file.policy.params.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = TensorView::new(Dtype::F32, vec![file.policy.params.len()], &params).unwrap();
        let st = SafeTensors::deserialize(&good).unwrap();
        let (_, meta) = SafeTensors::read_metadata(&good).unwrap();
        let mut old_meta = meta.metadata().clone().unwrap();
        old_meta.retain(|k, _| k != TENSORS_SHA256 && k != METADATA_SHA256);
        assert_eq!(st.names().len(), 1);
        std::fs::write(&path, safetensors::serialize([("params", view)], Some(old_meta)).unwrap()).unwrap();
        assert!(!TensorFile::read(&path).unwrap().verified);
        assert_eq!(PolicyFile::load(&path).unwrap(), file);
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// Issue #16, item 6: a policy file whose sizes are not a network, or
    /// do not fit its environment, is an error naming the file and
    /// `sizes` (it panicked in `nn/mlp.rs` at evaluation).
    #[test]
    fn policy_sizes_are_checked_against_the_network_rules_and_the_env() {
        let dir = std::env::temp_dir().join(format!("mgail-ckpt-sizes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("other-env.safetensors");
        // A Hopper-v5 policy (11 → 3) relabelled as Pendulum-v1 (3 → 1).
        let policy = GaussianPolicy::new(11, &[8], 3, -0.5, &mut rng::from_seed(0));
        PolicyFile { env_id: "Pendulum-v1".into(), policy, iteration: 0, info: BTreeMap::new() }.save(&path).unwrap();
        let err = PolicyFile::load(&path).unwrap_err().to_string();
        assert!(err.contains("other-env.safetensors") && err.contains("sizes") && err.contains("Pendulum-v1"), "{err}");
        for sizes in ["[11, 0, 3]", "[11]", "[11, 100000, 100000, 3]"] {
            let mut meta = BTreeMap::new();
            meta.insert("format".to_string(), format!("{POLICY_FORMAT:?}"));
            meta.insert("env_id".to_string(), "\"Hopper-v5\"".to_string());
            meta.insert("sizes".to_string(), sizes.to_string());
            let bad = dir.join("bad-sizes.safetensors");
            save_tensors(&bad, &[("params", &[0.0; 5])], meta).unwrap();
            let err = PolicyFile::load(&bad).unwrap_err().to_string();
            assert!(err.contains("bad-sizes.safetensors") && err.contains("`sizes`"), "{sizes}: {err}");
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// The same tensors and metadata give the same bytes (the metadata's
    /// order in the header would otherwise follow a `HashMap`'s).
    #[test]
    fn same_content_same_bytes() {
        let dir = std::env::temp_dir().join(format!("mgail-ckpt-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let meta: BTreeMap<String, String> = (0..12).map(|i| (format!("key{i}"), format!("\"value {i}\""))).collect();
        let tensors: [(&str, &[f32]); 3] = [("b", &[1.0, 2.0]), ("a", &[3.0]), ("c", &[4.0, 5.0, 6.0])];
        let files: Vec<Vec<u8>> = (0..4)
            .map(|i| {
                let path = dir.join(format!("{i}.safetensors"));
                save_tensors(&path, &tensors, meta.clone()).unwrap();
                std::fs::read(path).unwrap()
            })
            .collect();
        assert!(files.iter().all(|f| f == &files[0]), "files of the same content differ");
        let back = TensorFile::read(&dir.join("0.safetensors")).unwrap();
        assert_eq!(back.tensor("c", 3).unwrap(), vec![4.0, 5.0, 6.0]);
        assert_eq!(back.metadata.len(), 14, "12 entries and the two digests");
        assert_eq!(back.metadata["key7"], "\"value 7\"");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
