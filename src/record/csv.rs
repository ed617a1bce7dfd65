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

/// Appends `x` in the shortest text that reads back to the same `f64`: Rust's positional
/// shortest round-trip form, or ryu's exponent form when that is shorter (`1.5e-26` rather than
/// 26 zeros). Both are exact, so the file parses to the same bits either way; ties keep the
/// positional form, so whole numbers stay `3`, not `3.0`.
pub fn push_number(out: &mut String, x: f64) {
    use std::fmt::Write as _;
    let start = out.len();
    let _ = write!(out, "{x}");
    if x.is_finite() && out.len() - start > 6 {
        let mut b = ryu::Buffer::new();
        let e = b.format_finite(x);
        if e.len() < out.len() - start {
            out.truncate(start);
            out.push_str(e);
        }
    }
}

impl Recorder for CsvRecorder {
    fn record(&mut self, s: &Sample) -> anyhow::Result<()> {
        if !s.on_grid {
            return Ok(());
        }
        let w = self.file.writer();
        let mut row = String::with_capacity(1600);
        push_number(&mut row, s.time);
        for c in &self.columns {
            row.push(',');
            if let Some(v) = (c.value)(s) {
                push_number(&mut row, v);
            }
        }
        row.push('\n');
        w.write_all(row.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}
