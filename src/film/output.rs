//! Where outputs go: the check that no output destroys an input or another output, and the
//! writer that puts a complete file in place.
//!
//! * An output path that names a regular file, or nothing yet, is written to a temporary file in
//!   the same folder, renamed onto it once complete: the path holds the old file or the whole
//!   new one, never a part. A symlink is followed and its target replaced (the link stays a
//!   link).
//! * A character device, a FIFO, or a file the process already holds open (`/dev/stdout`,
//!   `/dev/fd/N`, `/proc/self/fd/N`) is opened and written in place: renaming a regular file
//!   onto `/dev/null` would replace the device for every other program.
//! * A folder, a block device or a socket is refused.
//!
//! Temporary files in flight are listed in a registry, so that a process that aborts (a second
//! Ctrl-C, a SIGTERM during the write) removes them first: [`abandon_writes`].

use crate::error::{Error, Result};
use std::fs::{self, File, OpenOptions};
use std::io::{Cursor, Seek, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Mutex, MutexGuard};

/// A writer that can also seek (a file, an in-memory buffer): what the encoders write to.
pub trait WriteSeek: Write + Seek {}

impl<T: Write + Seek> WriteSeek for T {}

/// How an output path is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// A regular file, or nothing yet, at this path (symlinks followed, the folder canonical):
    /// written to a temporary file beside it and renamed onto it.
    Replace(PathBuf),
    /// A character device, a FIFO, or a file the process already holds open: opened and
    /// written in place, with no temporary file and no rename.
    Through(PathBuf),
}

/// The most symlinks followed from an output path (Linux's own limit).
const MAX_LINKS: usize = 40;

/// How `path` would be written, or why it cannot be: a folder, a block device, a socket, a
/// missing folder, a loop of symlinks.
pub fn target(path: &Path) -> Result<Target> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        if holds_open_file(&p) {
            return Ok(Target::Through(p));
        }
        match fs::symlink_metadata(&p) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let link = fs::read_link(&p).map_err(|e| Error::io(path, e))?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            Ok(meta) => return existing_target(path, &p, meta.file_type()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return new_target(path, &p),
            Err(e) => return Err(Error::io(path, e)),
        }
    }
    Err(Error::invalid(format!(
        "{}: too many levels of symbolic links",
        path.display()
    )))
}

/// The target of an output whose path (after its symlinks, `resolved`) names an existing file
/// of type `kind`.
fn existing_target(path: &Path, resolved: &Path, kind: fs::FileType) -> Result<Target> {
    if kind.is_file() {
        let canonical = fs::canonicalize(resolved).map_err(|e| Error::io(path, e))?;
        return Ok(Target::Replace(canonical));
    }
    if kind.is_dir() {
        return Err(Error::invalid(format!(
            "{}: is a folder, not a file",
            path.display()
        )));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_char_device() || kind.is_fifo() {
            return Ok(Target::Through(resolved.to_path_buf()));
        }
        if kind.is_block_device() {
            return Err(Error::invalid(format!(
                "{}: is a block device; an output is never written to one",
                path.display()
            )));
        }
        if kind.is_socket() {
            return Err(Error::invalid(format!(
                "{}: is a socket, not a file",
                path.display()
            )));
        }
    }
    Err(Error::invalid(format!(
        "{}: is not a regular file",
        path.display()
    )))
}

/// The target of an output whose path (after its symlinks, `resolved`) names nothing yet: the
/// name in its folder's canonical path.
fn new_target(path: &Path, resolved: &Path) -> Result<Target> {
    let dir = folder_of(resolved);
    let Some(name) = resolved.file_name() else {
        return Err(Error::invalid(format!(
            "{}: is not a file name",
            path.display()
        )));
    };
    match fs::canonicalize(&dir) {
        Ok(d) if d.is_dir() => Ok(Target::Replace(d.join(name))),
        Ok(_) => Err(Error::invalid(format!(
            "{}: {} is not a folder",
            path.display(),
            dir.display()
        ))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(Error::invalid(format!(
            "{}: the folder {} does not exist",
            path.display(),
            dir.display()
        ))),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// The folder of `path` (`.` for a bare name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Whether `path` names a file the process holds open (`/dev/stdout`, `/dev/stderr`,
/// `/dev/fd/N`, `/proc/PID/fd/N`): written through what is open, never resolved and replaced
/// (stdout redirected to a file with `>>` must be appended to).
fn holds_open_file(path: &Path) -> bool {
    let parts: Vec<Component<'_>> = path.components().collect();
    let name = |i: usize| match parts.get(i) {
        Some(Component::Normal(s)) => s.to_str(),
        _ => None,
    };
    if parts.first() != Some(&Component::RootDir) {
        return false;
    }
    let is_fd =
        |s: Option<&str>| s.is_some_and(|s| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()));
    match (name(1), parts.len()) {
        (Some("dev"), 3) => matches!(name(2), Some("stdout" | "stderr")),
        (Some("dev"), 4) => name(2) == Some("fd") && is_fd(name(3)),
        (Some("proc"), 5) => name(3) == Some("fd") && is_fd(name(4)),
        _ => false,
    }
}

/// Which file a path names, for comparing outputs with inputs and with each other: its
/// canonical path (for a file that does not exist yet, its folder's canonical path and its
/// name), and its device and inode where it exists (a hard link has another path, the same
/// inode).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Identity {
    path: Option<PathBuf>,
    inode: Option<(u64, u64)>,
}

impl Identity {
    fn of_input(path: &Path) -> Identity {
        Identity {
            path: fs::canonicalize(path).ok(),
            inode: inode(path),
        }
    }

    fn of_output(path: &Path, target: &Target) -> Identity {
        Identity {
            path: match target {
                Target::Replace(p) => Some(p.clone()),
                Target::Through(p) => fs::canonicalize(p).ok(),
            },
            inode: inode(path),
        }
    }

    fn same_file(&self, other: &Identity) -> bool {
        (self.path.is_some() && self.path == other.path)
            || (self.inode.is_some() && self.inode == other.inode)
    }
}

#[cfg(unix)]
fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_path: &Path) -> Option<(u64, u64)> {
    None
}

/// Checks, before any work is done, that every one of `outputs` can be written and destroys
/// nothing: each is refused if it is one of `inputs` or the same file as another output (by
/// canonical path, or by device and inode: hard links), if it is a folder, a block device or a
/// socket ([`target`]), or if the folder a temporary file would go in cannot be written.
pub fn check_outputs(outputs: &[&Path], inputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<(&PathBuf, Identity)> =
        inputs.iter().map(|p| (p, Identity::of_input(p))).collect();
    let mut seen: Vec<(&Path, Identity)> = Vec::with_capacity(outputs.len());
    for &output in outputs {
        let target = target(output)?;
        let id = Identity::of_output(output, &target);
        if let Some((input, _)) = inputs.iter().find(|(_, i)| i.same_file(&id)) {
            let also = if input.as_path() == output {
                String::new()
            } else {
                format!(" ({})", input.display())
            };
            return Err(Error::invalid(format!(
                "{}: the output file is one of the input files{also}",
                output.display()
            )));
        }
        if let Some((other, _)) = seen.iter().find(|(_, o)| o.same_file(&id)) {
            return Err(Error::invalid(format!(
                "{}: the same file as the output {}: each output needs a file of its own",
                output.display(),
                other.display()
            )));
        }
        if let Target::Replace(p) = &target {
            probe_folder(output, &folder_of(p))?;
        }
        seen.push((output, id));
    }
    Ok(())
}

/// Creates and removes a temporary file in `dir`, where `output`'s would go.
fn probe_folder(output: &Path, dir: &Path) -> Result<()> {
    let (probe, file) = REGISTRY.create(dir, "specula-probe").map_err(|e| {
        Error::invalid(format!(
            "{}: cannot write in {}: {e}",
            output.display(),
            dir.display()
        ))
    })?;
    drop(file);
    REGISTRY.discard(&probe);
    Ok(())
}

/// Writes the output `path` with `write`, which is given the file to write to.
///
/// A [`Target::Replace`] path gets a new temporary file beside it, renamed onto it once
/// `write` has succeeded (with the permissions of the file it replaces); on an error the
/// temporary file is removed and `path` is as it was. A [`Target::Through`] path gets an
/// in-memory buffer, written to the opened path at the end (the encoders seek, devices and
/// FIFOs cannot).
pub fn write_output(
    path: &Path,
    write: impl FnOnce(&mut dyn WriteSeek) -> Result<()>,
) -> Result<()> {
    match target(path)? {
        Target::Through(p) => {
            let mut buffer = Cursor::new(Vec::new());
            write(&mut buffer)?;
            write_through(&p, buffer.get_ref()).map_err(|e| Error::io(path, e))
        }
        Target::Replace(dest) => {
            let dir = folder_of(&dest);
            let name = dest
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let (tmp, mut file) = REGISTRY
                .create(&dir, &name)
                .map_err(|e| Error::io(path, e))?;
            let result = write(&mut file)
                .and_then(|()| file.flush().map_err(|e| Error::io(path, e)))
                .and_then(|()| {
                    drop(file);
                    if let Ok(old) = fs::metadata(&dest) {
                        fs::set_permissions(&tmp, old.permissions())
                            .map_err(|e| Error::io(path, e))?;
                    }
                    REGISTRY.commit(&tmp, &dest).map_err(|e| Error::io(path, e))
                });
            if result.is_err() {
                REGISTRY.discard(&tmp);
            }
            result
        }
    }
}

/// Writes `bytes` to an opened device, FIFO or open file: stdout and stderr through the
/// process's own handles (at their offsets), anything else opened for appending (a regular
/// file behind `/dev/fd/N` keeps what it has).
fn write_through(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let s = path.to_string_lossy();
    match s.as_ref() {
        "/dev/stdout" | "/dev/fd/1" | "/proc/self/fd/1" => {
            let mut out = std::io::stdout().lock();
            out.write_all(bytes)?;
            out.flush()
        }
        "/dev/stderr" | "/dev/fd/2" | "/proc/self/fd/2" => {
            let mut out = std::io::stderr().lock();
            out.write_all(bytes)?;
            out.flush()
        }
        _ => {
            let mut f = OpenOptions::new().append(true).open(path)?;
            f.write_all(bytes)?;
            f.flush()
        }
    }
}

/// Writes `bytes` to the output `path` ([`write_output`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_output(path, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}

/// Removes every temporary file in flight and keeps any write in progress from renaming its
/// file into place or starting another: for a process about to exit on an abort (a second
/// Ctrl-C, a signal during the write). It does not return the registry's lock, so writers on
/// other threads wait until the process exits.
pub fn abandon_writes() {
    REGISTRY.abandon();
}

/// The temporary files of the outputs in flight.
static REGISTRY: Registry = Registry::new();

/// A list of temporary files in flight, under a lock that creating, renaming and removing one
/// takes, so that [`Registry::abandon`] never misses a file that is being created or renames
/// one away.
struct Registry {
    files: Mutex<Vec<PathBuf>>,
}

impl Registry {
    const fn new() -> Registry {
        Registry {
            files: Mutex::new(Vec::new()),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Vec<PathBuf>> {
        // A writer that panicked leaves the list as it was: still usable.
        self.files.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A new, empty temporary file `.NAME.PID.N.tmp` in `dir` (created, never opened over an
    /// existing file or symlink), registered.
    fn create(&self, dir: &Path, name: &str) -> std::io::Result<(PathBuf, File)> {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let mut files = self.lock();
        let mut attempts = 0;
        loop {
            let n = NEXT.fetch_add(1, Ordering::Relaxed);
            let tmp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
            match OpenOptions::new().write(true).create_new(true).open(&tmp) {
                Ok(file) => {
                    files.push(tmp.clone());
                    return Ok((tmp, file));
                }
                // Left by an earlier process of the same id, or planted: another name.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempts < 100 => {
                    attempts += 1;
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// Renames `tmp` onto `dest` and forgets it.
    fn commit(&self, tmp: &Path, dest: &Path) -> std::io::Result<()> {
        let mut files = self.lock();
        fs::rename(tmp, dest)?;
        files.retain(|f| f != tmp);
        Ok(())
    }

    /// Removes `tmp` and forgets it.
    fn discard(&self, tmp: &Path) {
        let mut files = self.lock();
        let _ = fs::remove_file(tmp);
        files.retain(|f| f != tmp);
    }

    /// Removes every registered file and keeps the lock for ever.
    fn abandon(&self) {
        let mut files = self.lock();
        for f in files.drain(..) {
            let _ = fs::remove_file(f);
        }
        std::mem::forget(files);
    }
}

#[cfg(test)]
mod tests;
