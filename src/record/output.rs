//! Output directories written as a whole: a command writes every file under a temporary name
//! beside the destination (`.NAME.partial-PID`), writes `manifest.json` last, and renames the
//! directory into place. A failure or a kill leaves no directory that looks finished: the
//! destination is either absent, or the previous complete output, untouched. Readers (e.g.
//! `sweep-merge`) check for the manifest.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::Serialize;

/// The file a complete output directory holds, written last.
pub const MANIFEST: &str = "manifest.json";

/// True when `dir` is a complete uosl output (it has its manifest).
pub fn is_complete(dir: &Path) -> bool {
    dir.join(MANIFEST).is_file()
}

/// A name made safe to be one path component: letters, digits, `-`, `_` and `.` kept, anything
/// else (separators, `..`, spaces, control characters) replaced by `_`, no leading dot, at most
/// 64 characters, never empty. Scenario and sweep names go through this before they name a
/// directory.
pub fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .take(64)
        .collect();
    let s = s.trim_start_matches('.').to_string();
    if s.is_empty() || s.chars().all(|c| c == '.') {
        "unnamed".into()
    } else {
        s
    }
}

/// What `manifest.json` records.
#[derive(Serialize)]
struct Manifest<'a> {
    /// The program and its version.
    program: String,
    /// The command that wrote the directory.
    command: &'a str,
    /// Its input file.
    input: String,
    /// Every file, relative to the directory, with its size in bytes, sorted.
    files: Vec<(String, u64)>,
}

/// An output directory being written (see the module doc).
pub struct OutputDir {
    dest: PathBuf,
    tmp: PathBuf,
    done: bool,
}

/// True when process `pid` is running (Linux: /proc; elsewhere assume it is, and leave its
/// files alone).
pub(crate) fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

impl OutputDir {
    /// Starts writing `dest`. It may not exist, be empty, or be an earlier complete uosl output
    /// (which is replaced as a whole when this one completes); anything else is refused, so no
    /// run deletes what it did not create. Temporary directories of dead uosl processes beside
    /// it are removed.
    pub fn create(dest: &Path) -> Result<Self> {
        if dest.exists() {
            if !dest.is_dir() {
                bail!(
                    "{}: the output exists and is not a directory",
                    dest.display()
                );
            }
            let empty = std::fs::read_dir(dest)
                .with_context(|| format!("cannot read output directory {}", dest.display()))?
                .next()
                .is_none();
            if !empty && !is_complete(dest) {
                bail!(
                    "{}: the output directory exists and was not written by uosl (it has no {MANIFEST}); choose another --out or empty it",
                    dest.display()
                );
            }
        }
        let name = dest
            .file_name()
            .and_then(|n| n.to_str())
            .with_context(|| format!("{}: not a directory name", dest.display()))?
            .to_string();
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create output directory {}", parent.display()))?;
        Self::remove_stale(&parent, &name);
        let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp)
                .with_context(|| format!("cannot clear {}", tmp.display()))?;
        }
        std::fs::create_dir(&tmp)
            .with_context(|| format!("cannot create output directory {}", tmp.display()))?;
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp,
            done: false,
        })
    }

    /// Removes `.NAME.partial-PID` and `.NAME.old-PID` beside the destination whose process is
    /// gone: what an earlier uosl run left when it was killed.
    fn remove_stale(parent: &Path, name: &str) {
        let Ok(entries) = std::fs::read_dir(parent) else {
            return;
        };
        for e in entries.flatten() {
            let file = e.file_name();
            let Some(f) = file.to_str() else { continue };
            let pid = [".partial-", ".old-"].iter().find_map(|tag| {
                f.strip_prefix(&format!(".{name}{tag}"))
                    .and_then(|p| p.parse::<u32>().ok())
            });
            if let Some(pid) = pid {
                if pid != std::process::id() && !alive(pid) {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
    }

    /// Where the files go while the directory is written.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Where the directory will be when complete.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Writes the manifest (listing every file) and renames the directory into place,
    /// replacing an earlier complete output as a whole. `command` and `input` describe what
    /// wrote it.
    pub fn finish(mut self, command: &str, input: &Path) -> Result<PathBuf> {
        let mut files = Vec::new();
        list_files(&self.tmp, &self.tmp, &mut files)?;
        files.sort();
        let m = Manifest {
            program: format!("uosl {}", env!("CARGO_PKG_VERSION")),
            command,
            input: input.display().to_string(),
            files,
        };
        super::write_atomic(
            &self.tmp.join(MANIFEST),
            serde_json::to_string_pretty(&m)?.as_bytes(),
        )?;
        if self.dest.exists() {
            let old = self.tmp.with_file_name(
                self.tmp
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or_default()
                    .replace(".partial-", ".old-"),
            );
            std::fs::rename(&self.dest, &old)
                .with_context(|| format!("cannot move the old {} aside", self.dest.display()))?;
            std::fs::rename(&self.tmp, &self.dest)
                .with_context(|| format!("cannot rename into {}", self.dest.display()))?;
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("cannot remove the old output {}", old.display()))?;
        } else {
            std::fs::rename(&self.tmp, &self.dest)
                .with_context(|| format!("cannot rename into {}", self.dest.display()))?;
        }
        self.done = true;
        Ok(self.dest.clone())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.done {
            // Not finished: the partial directory is ours alone.
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

fn list_files(root: &Path, dir: &Path, out: &mut Vec<(String, u64)>) -> Result<()> {
    for e in std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))? {
        let e = e?;
        let p = e.path();
        let meta = e.metadata()?;
        if meta.is_dir() {
            list_files(root, &p, out)?;
        } else {
            let rel = p.strip_prefix(root).unwrap_or(&p);
            out.push((rel.display().to_string(), meta.len()));
        }
    }
    Ok(())
}
