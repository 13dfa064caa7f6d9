//! The run directory's tables as typed records, written and read by column
//! name with the `csv` crate.
//!
//! Numbers are written with Rust's shortest round-trip `Display` ([`Decimal`]),
//! as every mgail file has been, so that a file written through these
//! records is byte for byte the file written before them.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize, Serializer};

use super::RunError;

/// An `f64` written with a fixed number of decimals (`{:.N}`), for
/// timings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fixed<const N: usize>(pub f64);

impl<const N: usize> Serialize for Fixed<N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{:.*}", N, self.0))
    }
}

/// An `f64` written in Rust's `Display` form (`1`, `0.25`, `-3e-7` is
/// `-0.0000003`), not the `csv` crate's `ryu` form (`1.0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decimal(pub f64);

impl Serialize for Decimal {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&self.0)
    }
}

/// The timing columns every progress row ends with: work items per second
/// of the iteration, and wall seconds since this process started the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    samples_per_sec: Option<Fixed<1>>,
    wall_sec: Option<Fixed<3>>,
}

impl Timing {
    /// The timings of one iteration (`{:.1}` and `{:.3}`).
    pub fn new(samples_per_sec: f64, wall_sec: f64) -> Self {
        Self { samples_per_sec: Some(Fixed(samples_per_sec)), wall_sec: Some(Fixed(wall_sec)) }
    }

    /// No timings (row 0, the evaluation before training).
    pub fn blank() -> Self {
        Self { samples_per_sec: None, wall_sec: None }
    }
}

/// A row of `checkpoints.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IndexRow {
    /// Iteration of the checkpoint.
    pub iteration: u64,
    /// The policy file, relative to the run directory.
    pub path: String,
    /// Its evaluation return, when evaluated.
    pub eval_return: Option<Decimal>,
}

/// A row of `checkpoints.csv`, read back.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct IndexEntry {
    /// Iteration of the checkpoint.
    pub iteration: u64,
    /// The policy file, relative to the run directory.
    pub path: String,
    /// Its evaluation return, when evaluated.
    pub eval_return: Option<f64>,
}

/// Appends serialised records to a CSV file, writing the header first if
/// the file is new. Rows reach the file at [`Appender::flush`] or when
/// the appender is dropped.
pub struct Appender {
    path: PathBuf,
    writer: csv::Writer<std::fs::File>,
}

impl Appender {
    /// Opens `path` for appending; a missing or empty file is given
    /// `header`. An existing file must have exactly these columns
    /// (`check_columns`).
    pub fn open<S: AsRef<str>>(path: &Path, header: &[S]) -> Result<Self, RunError> {
        let io = |source| RunError::Io { path: path.to_owned(), source };
        if !check_columns(path, header)? {
            let mut line = header.iter().map(|h| h.as_ref()).collect::<Vec<_>>().join(",");
            line.push('\n');
            crate::io::write_atomic(path, line.as_bytes()).map_err(io)?;
        }
        let file = std::fs::OpenOptions::new().append(true).open(path).map_err(io)?;
        let writer = csv::WriterBuilder::new().has_headers(false).from_writer(file);
        Ok(Self { path: path.to_owned(), writer })
    }

    /// Appends one record (a struct, or a tuple of structs written side by
    /// side).
    pub fn append(&mut self, record: &impl Serialize) -> Result<(), RunError> {
        self.writer.serialize(record).map_err(|e| csv_error(&self.path, e))
    }

    /// Writes the buffered rows to the file.
    pub fn flush(&mut self) -> Result<(), RunError> {
        // Flushes the csv buffer, then the file.
        self.writer.flush().map_err(|source| RunError::Io { path: self.path.clone(), source })
    }
}

/// Whether the CSV file at `path` has a header, which must be `header`:
/// `Ok(false)` for a missing or empty file, an error naming both column
/// lists for a log with other columns (the log of another version of
/// mgail, whose rows would not line up with those this one appends).
pub fn check_columns<S: AsRef<str>>(path: &Path, header: &[S]) -> Result<bool, RunError> {
    let want = header.iter().map(|h| h.as_ref()).collect::<Vec<_>>().join(",");
    // The first line only: a log can be long.
    let first = std::fs::File::open(path).and_then(|f| {
        let mut first = String::new();
        std::io::BufRead::read_line(&mut std::io::BufReader::new(f), &mut first).map(|_| first)
    });
    match first {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(source) => Err(RunError::Io { path: path.to_owned(), source }),
        Ok(first) if first.is_empty() => Ok(false),
        Ok(first) => {
            let found = first.trim_end_matches(['\n', '\r']);
            if found == want {
                return Ok(true);
            }
            Err(RunError::Resume {
                path: path.to_owned(),
                message: format!(
                    "has the columns {found:?}, this mgail writes {want:?}: the log of another version of mgail \
                     (run.json names the one that ran here). Continue it with that version, or remove the run's \
                     directory to start it afresh"
                ),
            })
        }
    }
}

fn csv_error(path: &Path, e: csv::Error) -> RunError {
    RunError::Io { path: path.to_owned(), source: std::io::Error::other(e.to_string()) }
}

/// Reads every row of the CSV file at `path` into `R`, by column name
/// (columns `R` does not name are ignored; an empty field is `None`).
pub fn read_rows<R: for<'de> Deserialize<'de>>(path: &Path) -> Result<Vec<R>, RunError> {
    let mut reader = csv::Reader::from_path(path).map_err(|e| csv_error(path, e))?;
    reader.deserialize().enumerate().map(|(n, row)| row.map_err(|e| bad_row(path, n, e))).collect()
}

fn bad_row(path: &Path, n: usize, e: csv::Error) -> RunError {
    RunError::Resume { path: path.to_owned(), message: format!("line {}: {e}", n + 2) }
}

#[derive(Deserialize)]
struct CurvePoint {
    iteration: u64,
    eval_return: Option<f64>,
}

/// `(iteration, eval_return)` of the evaluated rows of a `progress.csv`.
pub fn read_curve(path: &Path) -> Result<Vec<(u64, f64)>, RunError> {
    let rows: Vec<CurvePoint> = read_rows(path)?;
    Ok(rows.into_iter().filter_map(|r| Some((r.iteration, r.eval_return?))).collect())
}

/// The rows of a `checkpoints.csv`.
pub fn read_index(path: &Path) -> Result<Vec<IndexEntry>, RunError> {
    read_rows(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Row {
        iteration: u64,
        eval_return: Option<Decimal>,
        posteriors: Vec<Decimal>,
    }

    #[test]
    fn records_write_as_the_hand_formatted_rows_did_and_read_back_by_name() {
        let dir = std::env::temp_dir().join(format!("mgail-records-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("progress.csv");
        let _ = std::fs::remove_file(&path);
        let header = ["iteration", "eval_return", "p1", "p2", "samples_per_sec", "wall_sec"];
        let mut a = Appender::open(&path, &header).unwrap();
        a.append(&(Row { iteration: 0, eval_return: Some(Decimal(-1.0)), posteriors: vec![Decimal(0.5), Decimal(1e-7)] }, Timing::blank()))
            .unwrap();
        a.append(&(Row { iteration: 1, eval_return: None, posteriors: vec![Decimal(1e16), Decimal(0.25)] }, Timing::new(1234.56, 0.5)))
            .unwrap();
        a.flush().unwrap();
        drop(a);
        let text = std::fs::read_to_string(&path).unwrap();
        let by_hand = format!(
            "iteration,eval_return,p1,p2,samples_per_sec,wall_sec\n0,{},{},{},,\n1,,{},{},{:.1},{:.3}\n",
            -1.0f64, 0.5f64, 1e-7f64, 1e16f64, 0.25f64, 1234.56f64, 0.5f64
        );
        assert_eq!(text, by_hand);
        assert_eq!(read_curve(&path).unwrap(), vec![(0, -1.0)]);
        // Reopening appends after the existing rows, without a second header.
        let mut a = Appender::open(&path, &header).unwrap();
        a.append(&(Row { iteration: 2, eval_return: Some(Decimal(3.5)), posteriors: vec![Decimal(0.0), Decimal(1.0)] }, Timing::blank()))
            .unwrap();
        a.flush().unwrap();
        assert_eq!(read_curve(&path).unwrap(), vec![(0, -1.0), (2, 3.5)]);
        // A log with other columns is not continued: nothing is appended.
        let other = ["iteration", "eval_return", "p1", "samples_per_sec", "wall_sec"];
        let before = std::fs::read_to_string(&path).unwrap();
        let e = Appender::open(&path, &other).err().expect("other columns are refused").to_string();
        assert!(e.contains("progress.csv") && e.contains("p2") && e.contains("another version"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
        // An empty file gets the header.
        std::fs::write(&path, "").unwrap();
        drop(Appender::open(&path, &header).unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{}\n", header.join(",")));
        std::fs::write(&path, "iteration,eval_return\n0,1\nx,2\n").unwrap();
        let e = read_curve(&path).unwrap_err().to_string();
        assert!(e.contains("progress.csv") && e.contains("line 3"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
