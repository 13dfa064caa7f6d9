//! Dataset files: `.npz` archives that numpy opens without our code.
//!
//! Arrays: `observations` (float64, n × obs_dim), `actions` (float64,
//! n × act_dim), `rewards` (float64, n), `next_observations` (float64,
//! n × obs_dim), `terminated` and `truncated` (bool, n), `episode_id`
//! (int64, n), and `metadata` (uint8: the UTF-8 JSON of [`DatasetMeta`];
//! in Python, `json.loads(d["metadata"].tobytes())`).

use std::io::{Cursor, Read, Write};
use std::path::Path;

use npyz::{NpyFile, WriterBuilder};

use super::DataError;
use super::dataset::{Arrays, Dataset, DatasetMeta};
use crate::io::write_atomic;

/// Largest expansion of a compressed array we accept.
const MAX_RATIO: u64 = 200;

fn npy_bytes<T: npyz::AutoSerialize + Copy>(data: &[T], shape: &[u64]) -> std::io::Result<Vec<u8>> {
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new().default_dtype().shape(shape).writer(&mut buf).begin_nd()?;
    w.extend(data.iter().copied())?;
    w.finish()?;
    Ok(buf)
}

/// Writes `dataset` to `path` atomically.
pub fn save(dataset: &Dataset, path: &Path) -> Result<(), DataError> {
    let io = |source: std::io::Error| DataError::Io { path: path.to_owned(), source };
    let n = dataset.len() as u64;
    let (d, k) = (dataset.obs_dim() as u64, dataset.act_dim() as u64);
    let meta = serde_json::to_vec(&dataset.meta).expect("metadata serialises");
    let entries: Vec<(&str, Vec<u8>)> = vec![
        ("observations", npy_bytes(&dataset.observations, &[n, d]).map_err(io)?),
        ("actions", npy_bytes(&dataset.actions, &[n, k]).map_err(io)?),
        ("rewards", npy_bytes(&dataset.rewards, &[n]).map_err(io)?),
        ("next_observations", npy_bytes(&dataset.next_observations, &[n, d]).map_err(io)?),
        ("terminated", npy_bytes(&dataset.terminated, &[n]).map_err(io)?),
        ("truncated", npy_bytes(&dataset.truncated, &[n]).map_err(io)?),
        ("episode_id", npy_bytes(&dataset.episode_id, &[n]).map_err(io)?),
        ("metadata", npy_bytes(&meta, &[meta.len() as u64]).map_err(io)?),
    ];
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(n * d * 8 > u32::MAX as u64 / 2);
    for (name, bytes) in entries {
        zip.start_file(format!("{name}.npy"), options).map_err(|e| io(std::io::Error::other(e)))?;
        zip.write_all(&bytes).map_err(io)?;
    }
    let bytes = zip.finish().map_err(|e| io(std::io::Error::other(e)))?.into_inner();
    write_atomic(path, &bytes).map_err(io)
}

/// Reads and validates the dataset at `path`; every error names the file
/// and the array or field.
pub fn load(path: &Path) -> Result<Dataset, DataError> {
    let bytes = std::fs::read(path).map_err(|source| DataError::Io { path: path.to_owned(), source })?;
    from_bytes(&bytes).map_err(|e| e.in_file(path))
}

/// [`load`] from the bytes of a file (errors without the file name).
pub fn from_bytes(bytes: &[u8]) -> Result<Dataset, DataError> {
    let bad = |field: &str, message: String| DataError::Invalid { field: field.to_owned(), message };
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| bad("file", format!("not an .npz (zip) archive: {e}")))?;
    let mut entry = |name: &str| -> Result<NpyFile<Cursor<Vec<u8>>>, DataError> {
        let f = zip.by_name(&format!("{name}.npy")).map_err(|_| bad(name, "missing array".into()))?;
        // Our arrays compress by far less than MAX_RATIO; a larger claim is
        // corruption or a decompression bomb, refused before allocating.
        let (size, packed) = (f.size(), f.compressed_size());
        if size > packed.saturating_mul(MAX_RATIO).saturating_add(1 << 20) {
            return Err(bad(name, format!("claims {size} bytes from {packed} compressed")));
        }
        let mut data = Vec::with_capacity(size as usize);
        f.take(size).read_to_end(&mut data).map_err(|e| bad(name, format!("unreadable: {e}")))?;
        NpyFile::new(Cursor::new(data)).map_err(|e| bad(name, format!("not a .npy array: {e}")))
    };
    fn shaped<T: npyz::Deserialize>(name: &str, npy: NpyFile<Cursor<Vec<u8>>>, dims: usize) -> Result<(Vec<u64>, Vec<T>), DataError> {
        let shape = npy.shape().to_vec();
        if shape.len() != dims {
            return Err(DataError::Invalid { field: name.into(), message: format!("shape {shape:?}, expected {dims} dimensions") });
        }
        if npy.order() != npyz::Order::C {
            return Err(DataError::Invalid { field: name.into(), message: "Fortran order is not supported".into() });
        }
        let dtype = npy.dtype();
        let expected = shape.iter().try_fold(1u64, |a, &b| a.checked_mul(b));
        let data: Vec<T> =
            npy.into_vec().map_err(|e| DataError::Invalid { field: name.into(), message: format!("dtype {dtype:?}: {e}") })?;
        if expected != Some(data.len() as u64) {
            return Err(DataError::Invalid { field: name.into(), message: format!("shape {shape:?} but {} values", data.len()) });
        }
        Ok((shape, data))
    }
    let (_, meta_bytes) = shaped::<u8>("metadata", entry("metadata")?, 1)?;
    let meta: DatasetMeta = serde_json::from_slice(&meta_bytes).map_err(|e| bad("metadata", e.to_string()))?;
    let (obs_shape, observations) = shaped::<f64>("observations", entry("observations")?, 2)?;
    let (act_shape, actions) = shaped::<f64>("actions", entry("actions")?, 2)?;
    let (next_shape, next_observations) = shaped::<f64>("next_observations", entry("next_observations")?, 2)?;
    if next_shape != obs_shape {
        return Err(bad("next_observations", format!("shape {next_shape:?} differs from observations' {obs_shape:?}")));
    }
    let (_, rewards) = shaped::<f64>("rewards", entry("rewards")?, 1)?;
    let (_, terminated) = shaped::<bool>("terminated", entry("terminated")?, 1)?;
    let (_, truncated) = shaped::<bool>("truncated", entry("truncated")?, 1)?;
    let (_, episode_id) = shaped::<i64>("episode_id", entry("episode_id")?, 1)?;
    let arrays = Arrays {
        obs_dim: obs_shape[1] as usize,
        act_dim: act_shape[1] as usize,
        observations,
        actions,
        rewards,
        next_observations,
        terminated,
        truncated,
        episode_id,
    };
    Dataset::new(meta, arrays)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::dataset::tests::{arrays, meta};

    #[test]
    fn round_trips_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("mgail-npz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut a = arrays();
        a.rewards[1] = 0.1 + 0.2; // not exactly representable in decimal
        let d = Dataset::new(meta("Toy-v0"), a).unwrap();
        let path = dir.join("d.npz");
        save(&d, &path).unwrap();
        let back = load(&path).unwrap();
        assert_eq!(back, d);
        assert_eq!(back.rewards[1].to_bits(), (0.1f64 + 0.2).to_bits());
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn corrupt_and_truncated_files_are_errors_not_panics() {
        let d = Dataset::new(meta("Toy-v0"), arrays()).unwrap();
        let dir = std::env::temp_dir().join(format!("mgail-npz-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("d.npz");
        save(&d, &path).unwrap();
        let good = std::fs::read(&path).unwrap();
        // Every truncation, and a byte flipped at many positions.
        for cut in (0..good.len()).step_by(7) {
            let _ = from_bytes(&good[..cut]).expect_err("a truncated file must not load");
        }
        let mut rng = crate::rng::from_seed(0);
        for _ in 0..300 {
            let mut b = good.clone();
            let i = rand::RngExt::random_range(&mut rng, 0..b.len());
            b[i] ^= 1 << rand::RngExt::random_range(&mut rng, 0..8);
            let _ = from_bytes(&b); // must return, Ok or Err, without panicking
        }
        let err = load(&dir.join("missing.npz")).unwrap_err().to_string();
        assert!(err.contains("missing.npz"), "{err}");
        std::fs::write(&path, b"not a zip").unwrap();
        let err = load(&path).unwrap_err().to_string();
        assert!(err.contains("d.npz") && err.contains("zip"), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
