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
    let bytes = archive(dataset, zip::CompressionMethod::Deflated, None).map_err(io)?;
    write_atomic(path, &bytes).map_err(io)
}

/// The `.npz` bytes of `dataset`, its members compressed with `method` at
/// `level` (the zip crate's default when `None`). [`save`] writes deflated
/// members at the default level; the tests also make stored members and
/// deflate's stored blocks (level 0), in which a flipped bit stays a valid
/// stream.
fn archive(dataset: &Dataset, method: zip::CompressionMethod, level: Option<i64>) -> std::io::Result<Vec<u8>> {
    let n = dataset.len() as u64;
    let (d, k) = (dataset.obs_dim() as u64, dataset.act_dim() as u64);
    let meta = serde_json::to_vec(&dataset.meta).expect("metadata serialises");
    let entries: Vec<(&str, Vec<u8>)> = vec![
        ("observations", npy_bytes(&dataset.observations, &[n, d])?),
        ("actions", npy_bytes(&dataset.actions, &[n, k])?),
        ("rewards", npy_bytes(&dataset.rewards, &[n])?),
        ("next_observations", npy_bytes(&dataset.next_observations, &[n, d])?),
        ("terminated", npy_bytes(&dataset.terminated, &[n])?),
        ("truncated", npy_bytes(&dataset.truncated, &[n])?),
        ("episode_id", npy_bytes(&dataset.episode_id, &[n])?),
        ("metadata", npy_bytes(&meta, &[meta.len() as u64])?),
    ];
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(method)
        .compression_level(level)
        .large_file(n * d * 8 > u32::MAX as u64 / 2);
    for (name, bytes) in entries {
        zip.start_file(format!("{name}.npy"), options).map_err(std::io::Error::other)?;
        zip.write_all(&bytes)?;
    }
    Ok(zip.finish().map_err(std::io::Error::other)?.into_inner())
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
        let stored_crc = f.crc32();
        let mut data = Vec::with_capacity(size as usize);
        f.take(size).read_to_end(&mut data).map_err(|e| bad(name, format!("unreadable: {e}")))?;
        // Reading stops at the declared size, before the zip reader's own
        // check at end of stream; without this a flipped bit in a stored
        // (or a valid but altered deflated) member loads silently.
        let crc = crc32fast::hash(&data);
        if crc != stored_crc {
            return Err(bad(name, format!("CRC-32 {crc:08x} of the member differs from the archive's {stored_crc:08x}: the file is corrupt")));
        }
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

    /// A flipped bit in a member's data that leaves a readable archive is
    /// found by the member's CRC-32 and named (issue #16, item 4): a stored
    /// member with a flipped action, and a deflated one whose recorded
    /// CRC-32 (in the local and the central header) no longer matches its
    /// data, the same mismatch seen from the other side.
    #[test]
    fn a_flipped_bit_in_any_member_fails_its_crc() {
        let d = Dataset::new(meta("Toy-v0"), arrays()).unwrap();
        let stored = archive(&d, zip::CompressionMethod::Stored, None).unwrap();
        assert_eq!(from_bytes(&stored).unwrap(), d);
        // The actions are all 0.5, a value no other member holds.
        let at = stored.windows(8).position(|w| w == 0.5f64.to_le_bytes()).expect("actions are stored uncompressed");
        let mut flipped = stored.clone();
        flipped[at + 6] ^= 1; // 0.5 → 0.500030517578125: still a valid float
        let deflated = archive(&d, zip::CompressionMethod::Deflated, None).unwrap();
        let mut bad_crc = deflated.clone();
        for (sig, crc_at) in [(b"PK\x03\x04", 14), (b"PK\x01\x02", 16)] {
            let name_at = if sig[2] == 3 { 30 } else { 46 };
            let header = (0..bad_crc.len() - name_at)
                .find(|&i| bad_crc[i..].starts_with(sig) && bad_crc[i + name_at..].starts_with(b"actions.npy"))
                .expect("a header of actions.npy");
            bad_crc[header + crc_at] ^= 1;
        }
        let dir = std::env::temp_dir().join(format!("mgail-npz-crc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (what, bad) in [("stored", flipped), ("deflated", bad_crc)] {
            let err = from_bytes(&bad).expect_err("a corrupt member must not load").to_string();
            assert!(err.contains("actions") && err.contains("CRC-32"), "{what}: {err}");
            let path = dir.join("flipped.npz");
            std::fs::write(&path, &bad).unwrap();
            let err = load(&path).unwrap_err().to_string();
            assert!(err.contains("flipped.npz") && err.contains("actions"), "{what}: {err}");
        }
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
