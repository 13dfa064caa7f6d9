//! File output that never leaves a half-written file behind.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: into a temporary file in the same
/// folder, flushed to disk, then renamed over `path`. A reader sees either
/// the old file or the new one, never a mix, even if the process dies.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| std::io::Error::other(format!("{} is not a file path", path.display())))?;
    let tmp = dir.join(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Rewrites the CSV file at `path` (atomically) keeping its header and the
/// complete rows whose first column is an integer at most `max_first`; a
/// missing file is left missing. Used to cut a run's logs back to its last
/// saved state on resume.
pub fn truncate_csv_rows(path: &Path, max_first: u64) -> std::io::Result<()> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    let mut kept = String::new();
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let complete = line.ends_with('\n');
        let keep = i == 0 || (complete && line.split(',').next().and_then(|c| c.parse::<u64>().ok()).is_some_and(|it| it <= max_first));
        if keep {
            kept.push_str(line);
        }
    }
    write_atomic(path, kept.as_bytes())
}

/// The first column of the last row of CSV `text`, as an integer: the last
/// iteration a run's `progress.csv` logged (None for a header alone or an
/// unreadable row).
pub fn last_iteration(text: &str) -> Option<u64> {
    text.lines().last()?.split(',').next()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn last_iteration_reads_the_last_row() {
        assert_eq!(last_iteration("iteration,x\n1,0.5\n12,0.25\n"), Some(12));
        assert_eq!(last_iteration("iteration,x\n"), None);
        assert_eq!(last_iteration(""), None);
    }

    #[test]
    fn replaces_the_whole_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("mgail-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.json");
        write_atomic(&path, b"first, long content").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().filter(|e| e.as_ref().unwrap().path() != path).collect();
        assert!(leftovers.is_empty());
        assert!(write_atomic(&dir.join("missing/x"), b"y").is_err());
        let csv = dir.join("p.csv");
        std::fs::write(&csv, "it,x\n1,a\n2,b\n3,c\n4,torn").unwrap();
        truncate_csv_rows(&csv, 2).unwrap();
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), "it,x\n1,a\n2,b\n");
        std::fs::remove_file(&csv).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
