//! Recorders: they listen to samples and write files; they never change the run.

pub mod columns;
pub mod csv;
pub mod output;
pub mod plots;
pub mod rrd;
mod sample;
mod team;

pub use sample::{shared, Recorder, Sample, Tee, Trajectory};
pub use team::{team_columns, team_row, write_team_csv, TeamSample};

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;

/// A file written under a temporary name and renamed into place only when complete, so a
/// half-written output is never presented as finished.
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts writing `dest` (through `.<name>.<pid>.partial` beside it).
    pub fn create(dest: &Path) -> anyhow::Result<Self> {
        let tmp = partial_path(dest)?;
        let file =
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        Ok(Self {
            tmp,
            dest: dest.to_path_buf(),
            writer: Some(BufWriter::new(file)),
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("file already finished")
    }

    /// Flushes and renames into place.
    pub fn finish(mut self) -> anyhow::Result<PathBuf> {
        let mut w = self.writer.take().expect("file already finished");
        w.flush()
            .and_then(|_| w.get_ref().sync_all())
            .with_context(|| format!("cannot write {}", self.tmp.display()))?;
        drop(w);
        rename_into_place(&self.tmp, &self.dest)?;
        Ok(self.dest.clone())
    }
}

/// The temporary name of `dest` while it is written: `.<name>.<pid>.partial` beside it, one
/// per process, so concurrent runs into one directory cannot collide. Temporary files of `dest`
/// left by uosl processes that are gone (killed) are removed on the way.
pub fn partial_path(dest: &Path) -> anyhow::Result<PathBuf> {
    check_file_target(dest)?;
    let name = dest
        .file_name()
        .with_context(|| format!("{}: not a file name", dest.display()))?
        .to_string_lossy()
        .into_owned();
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if let Ok(entries) = std::fs::read_dir(&dir) {
        let prefix = format!(".{name}.");
        for e in entries.flatten() {
            let file = e.file_name();
            let Some(pid) = file
                .to_str()
                .and_then(|f| f.strip_prefix(&prefix))
                .and_then(|f| f.strip_suffix(".partial"))
                .and_then(|p| p.parse::<u32>().ok())
            else {
                continue;
            };
            if pid != std::process::id() && !output::alive(pid) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    Ok(dir.join(format!(".{name}.{}.partial", std::process::id())))
}

/// Refuses to write `dest` when something other than a regular file is there: an output
/// replaces only a file (uosl's own earlier output, or one the user named), never a directory,
/// a symbolic link (whose target would be left or replaced), a device, a FIFO or a socket.
pub fn check_file_target(dest: &Path) -> anyhow::Result<()> {
    match std::fs::symlink_metadata(dest) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(anyhow::anyhow!(
            "{}: cannot check the output path: {e}",
            dest.display()
        )),
        Ok(m) if m.file_type().is_file() => Ok(()),
        Ok(m) => anyhow::bail!(
            "{}: the output path exists and is {}; uosl replaces only regular files (choose another path)",
            dest.display(),
            file_kind(&m.file_type())
        ),
    }
}

/// What kind of file system object `t` is, in words.
pub(crate) fn file_kind(t: &std::fs::FileType) -> &'static str {
    if t.is_symlink() {
        return "a symbolic link";
    } else if t.is_dir() {
        return "a directory";
    } else if t.is_file() {
        return "a regular file";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        } else if t.is_block_device() {
            return "a block device";
        } else if t.is_fifo() {
            return "a FIFO";
        } else if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// Renames a finished temporary file to its final name.
pub fn rename_into_place(tmp: &Path, dest: &Path) -> anyhow::Result<()> {
    std::fs::rename(tmp, dest)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), dest.display()))
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            // Not finished: remove the partial file.
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes a whole file atomically.
pub fn write_atomic(dest: &Path, bytes: &[u8]) -> anyhow::Result<PathBuf> {
    let mut f = AtomicFile::create(dest)?;
    f.writer()
        .write_all(bytes)
        .with_context(|| format!("cannot write {}", dest.display()))?;
    f.finish()
}

/// Creates the output directory, with a clear error if it cannot be.
pub fn ensure_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}
