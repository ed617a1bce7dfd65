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

/// An output directory being written (see the module doc). It holds the destination's lock
/// ([`OutputLock`]) until it is finished or dropped, so two processes never write one output.
pub struct OutputDir {
    dest: PathBuf,
    tmp: PathBuf,
    done: bool,
    _lock: OutputLock,
}

/// The lock of one output destination: `.NAME.lock` beside it, holding the PID of the process
/// that writes it, locked with the operating system's advisory file lock, which dies with its
/// process (a kill included), so a lock is never left behind. A second process (or a second
/// writer in the same one) is refused with the holder's PID.
pub struct OutputLock {
    /// `None` for the placeholder a finished [`OutputDir`] keeps.
    held: Option<(PathBuf, std::fs::File)>,
}

impl OutputLock {
    /// Takes the lock of `dest`, or says which process holds it.
    pub fn take(dest: &Path) -> Result<Self> {
        use std::io::{Read, Seek, Write};
        let name = dest
            .file_name()
            .and_then(|n| n.to_str())
            .with_context(|| format!("{}: not a directory name", dest.display()))?;
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create output directory {}", parent.display()))?;
        let path = parent.join(format!(".{name}.lock"));
        // The lock file is ours to replace only while it is a regular file.
        super::check_file_target(&path)?;
        loop {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .with_context(|| format!("cannot open the lock {}", path.display()))?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut holder = String::new();
                    let _ = file.take(32).read_to_string(&mut holder);
                    let holder = holder.trim();
                    let who = if holder.chars().all(|c| c.is_ascii_digit()) && !holder.is_empty() {
                        format!("uosl process {holder}")
                    } else {
                        "another uosl process".to_string()
                    };
                    bail!(
                        "{}: {who} is writing this output now (it holds {}); wait for it to finish, or choose another --out",
                        dest.display(),
                        path.display()
                    );
                }
                Err(std::fs::TryLockError::Error(e)) => {
                    return Err(e).with_context(|| format!("cannot lock {}", path.display()))
                }
            }
            // The holder before us may have removed the file after we opened it: the lock is
            // good only on the file that is at `path` now.
            if same_file(&file, &path) {
                file.set_len(0)?;
                file.rewind()?;
                write!(file, "{}", std::process::id())?;
                return Ok(Self {
                    held: Some((path, file)),
                });
            }
        }
    }
}

/// True when `file` is the file at `path` (same device and inode).
fn same_file(file: &std::fs::File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        true
    }
}

impl OutputLock {
    /// No lock (what a finished output directory keeps once its lock is handed back).
    fn none() -> Self {
        Self { held: None }
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        if let Some((path, file)) = self.held.take() {
            // Removed while still locked, so whoever opens it next opens a new file (`take`).
            let _ = std::fs::remove_file(&path);
            let _ = file.unlock();
        }
    }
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
    /// Whether `dest` may be an output directory: absent, empty, or one uosl wrote (with its
    /// manifest); not a symbolic link, not a file. What [`OutputDir::create`] checks first, for
    /// a caller that must know before a long run (the ROS node's `--out`).
    pub fn check(dest: &Path) -> Result<()> {
        if let Ok(m) = std::fs::symlink_metadata(dest) {
            if m.file_type().is_symlink() {
                bail!(
                    "{}: the output is a symbolic link; uosl writes only directories it owns (give the path it points to, or another --out)",
                    dest.display()
                );
            }
        }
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
        Ok(())
    }

    /// Starts writing `dest`. It may not exist, be empty, or be an earlier complete uosl output
    /// (which is replaced as a whole when this one completes); anything else is refused, so no
    /// run deletes what it did not create. Temporary directories of dead uosl processes beside
    /// it are removed.
    pub fn create(dest: &Path) -> Result<Self> {
        let lock = OutputLock::take(dest)?;
        Self::check(dest)?;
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
            _lock: lock,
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

    /// Where an extra output file that the user named (`--rrd FILE`) is written. Outside this
    /// directory it is written where named, as a regular file (see
    /// [`super::check_file_target`]). Inside it (however the path is spelt: `./`, `..`,
    /// symbolic links in its parents), it goes into the temporary copy and is renamed into place
    /// with the rest, and it must be a file with the extension `ext` directly or in a
    /// subdirectory, so it cannot collide with a file the command writes (none of which has
    /// it); the directory itself is refused.
    pub fn place_file(&self, named: &Path, what: &str, ext: &str) -> Result<PathBuf> {
        let target = resolved(named);
        let dest = resolved(&self.dest);
        match target.strip_prefix(&dest) {
            Ok(inside) if inside.as_os_str().is_empty() => bail!(
                "{what} {}: that is the output directory itself; name a .{ext} file",
                named.display()
            ),
            Ok(inside) => {
                if inside.extension().and_then(|e| e.to_str()) != Some(ext) {
                    bail!(
                        "{what} {}: inside the output directory {} it would collide with the files the command writes there; inside it, name a .{ext} file",
                        named.display(),
                        self.dest.display()
                    );
                }
                let placed = self.tmp.join(inside);
                if let Some(parent) = placed.parent() {
                    super::ensure_dir(parent)?;
                }
                Ok(placed)
            }
            Err(_) => {
                super::check_file_target(named)?;
                Ok(named.to_path_buf())
            }
        }
    }
}

/// `p` absolute, with `.` and `..` folded and its longest existing ancestor canonicalized
/// (symbolic links resolved), so two spellings of one place compare equal.
fn resolved(p: &Path) -> PathBuf {
    use std::path::Component;
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut lexical = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                lexical.pop();
            }
            other => lexical.push(other),
        }
    }
    let mut rest = Vec::new();
    let mut base = lexical.as_path();
    loop {
        if let Ok(canon) = base.canonicalize() {
            let mut out = canon;
            out.extend(rest.iter().rev());
            return out;
        }
        match (base.parent(), base.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                base = parent;
            }
            _ => return lexical,
        }
    }
}

impl OutputDir {
    /// Writes the manifest (listing every file) and renames the directory into place,
    /// replacing an earlier complete output as a whole. `command` and `input` describe what
    /// wrote it.
    pub fn finish(self, command: &str, input: &Path) -> Result<PathBuf> {
        self.finish_locked(command, input).map(|(dest, _lock)| dest)
    }

    /// [`OutputDir::finish`], handing back the destination's lock, so that the caller can
    /// tidy what belongs to the output (a sweep's journal) before another process may take it.
    pub fn finish_locked(mut self, command: &str, input: &Path) -> Result<(PathBuf, OutputLock)> {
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
        let lock = std::mem::replace(&mut self._lock, OutputLock::none());
        Ok((self.dest.clone(), lock))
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
