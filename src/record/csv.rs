//! `trajectory.csv`: one row per sample, the columns of [`super::columns::COLUMNS`] after `t`
//! (docs/architecture.md 4); an undefined value (a controller internal in open loop) is an empty field.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::columns::{Column, COLUMNS};
use super::AtomicFile;
use super::{Recorder, Sample};

/// Streams samples to `trajectory.csv`, renamed into place by [`CsvRecorder::finish`].
pub struct CsvRecorder {
    file: AtomicFile,
    path: PathBuf,
    columns: Vec<&'static Column>,
}

impl CsvRecorder {
    /// Starts `path` with the standard [`COLUMNS`] and writes the header.
    pub fn create(path: &Path) -> anyhow::Result<Self> {
        Self::create_with(path, COLUMNS.iter().collect())
    }

    /// Starts `path` with these columns (after `t`) and writes the header.
    pub fn create_with(path: &Path, columns: Vec<&'static Column>) -> anyhow::Result<Self> {
        let mut file = AtomicFile::create(path)?;
        let header: Vec<&str> = std::iter::once("t")
            .chain(columns.iter().map(|c| c.csv))
            .collect();
        writeln!(file.writer(), "{}", header.join(","))
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self {
            file,
            path: path.to_path_buf(),
            columns,
        })
    }

    /// Completes the file.
    pub fn finish(self) -> anyhow::Result<PathBuf> {
        self.file.finish()
    }
}

impl Recorder for CsvRecorder {
    fn record(&mut self, s: &Sample) -> anyhow::Result<()> {
        if !s.on_grid {
            return Ok(());
        }
        let w = self.file.writer();
        let mut row = String::with_capacity(1600);
        use std::fmt::Write as _;
        let _ = write!(row, "{}", s.time);
        for c in &self.columns {
            match (c.value)(s) {
                Some(v) => {
                    let _ = write!(row, ",{v}");
                }
                None => row.push(','),
            }
        }
        row.push('\n');
        w.write_all(row.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}
