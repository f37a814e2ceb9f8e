//! Writing files: every file Weld writes (images, state files, pages) goes through
//! [`write_file_atomic`], so that no reader ever sees half a file and an error leaves
//! nothing behind.
//!
//! A write goes to a temporary file beside the target (`.name.tmp-<pid>-<counter>`),
//! which is flushed to disk and renamed over the target. An output path that is a
//! symbolic link is written through to the file it names ([`resolve_output`]): the link
//! stays and the file it points to is replaced. The temporary files of the writes in
//! progress are listed, so that a process about to exit in the middle of one can remove
//! them ([`remove_pending_temporaries`]).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use crate::{Error, Result};

/// Numbers the temporary files of one process, so that concurrent writes never share one.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Most symbolic links followed from an output path to the file written.
const MAX_OUTPUT_LINKS: usize = 40;

/// The file an output path names: `path` itself, or, when it is a symbolic link
/// (to a link ...), the file at the end of the chain, which need not exist yet.
/// Writers replace that file and leave the links as they are.
///
/// # Errors
/// A link that cannot be read, or more than 40 links in a row (a cycle).
pub fn resolve_output(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_OUTPUT_LINKS {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = fs::read_link(&p)
                    .map_err(|e| Error::io(path, format!("cannot read the link: {e}")))?;
                // A relative target is relative to the link's directory; an absolute
                // one replaces the path.
                p = match p.parent() {
                    Some(dir) => dir.join(target),
                    None => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(Error::io(
        path,
        format!("more than {MAX_OUTPUT_LINKS} symbolic links in a row"),
    ))
}

/// The directory a file `target` goes into (`.` for a bare file name).
fn directory_of(target: &Path) -> PathBuf {
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes `bytes` to `path` through a temporary file beside the target
/// (`.name.tmp-<pid>-<counter>`), flushed and renamed over it, so that no reader ever sees
/// half a file. The target is `path`, or the file a symbolic link `path` names
/// ([`resolve_output`]). On any error the temporary file is removed and nothing is left
/// behind. While the temporary file exists it is listed for
/// [`remove_pending_temporaries`].
///
/// # Errors
/// [`Error::Io`] naming `path`: a link that cannot be resolved, a directory that does not
/// exist or cannot hold the file, a failed write or rename.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let target = resolve_output(path)?;
    let file_name = target
        .file_name()
        .ok_or_else(|| Error::io(path, "not a file name"))?;
    let dir = directory_of(&target);
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(
        ".tmp-{}-{}",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let tmp = dir.join(tmp_name);

    let pending = Pending::new(&tmp);
    let mut file = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| Error::io(path, format!("cannot create {}: {e}", tmp.display())))?;
    let written = file
        .write_all(bytes)
        .and_then(|()| file.flush())
        .and_then(|()| file.sync_all());
    drop(file);
    let result = written
        .map_err(|e| Error::io(path, format!("cannot write {}: {e}", tmp.display())))
        .and_then(|()| fs::rename(&tmp, &target).map_err(|e| Error::io(path, e)));
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    drop(pending);
    result
}

/// Checks that the directory of the file `path` names (itself, or the target of a
/// symbolic link, [`resolve_output`]) exists and can hold a new file, without leaving
/// one: for commands that check their outputs before a long render.
///
/// # Errors
/// [`Error::Io`] naming `path`: no such directory, a directory as the target, or a
/// directory that refuses a new file.
pub fn check_writable(path: &Path) -> Result<()> {
    let target = resolve_output(path)?;
    let dir = directory_of(&target);
    if !dir.is_dir() {
        return Err(Error::io(path, "output directory does not exist"));
    }
    if target.is_dir() {
        return Err(Error::io(path, "output path is a directory"));
    }
    let probe = dir.join(format!(".weld-probe-{}", std::process::id()));
    match fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Error::io(path, format!("cannot write output: {e}"))),
    }
}

/// The temporary files of the atomic writes in progress (of every thread).
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// A temporary file listed in [`PENDING`] while it lives.
struct Pending(PathBuf);

impl Pending {
    fn new(tmp: &Path) -> Pending {
        if let Ok(mut p) = PENDING.lock() {
            p.push(tmp.to_path_buf());
        }
        Pending(tmp.to_path_buf())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if let Ok(mut p) = PENDING.lock() {
            if let Some(i) = p.iter().position(|q| *q == self.0) {
                p.swap_remove(i);
            }
        }
    }
}

/// Removes the temporary files of the atomic writes in progress ([`write_file_atomic`]):
/// for a process about to exit in the middle of a write (a second interrupt), so that
/// it leaves no partial file behind. The targets are untouched.
pub fn remove_pending_temporaries() {
    let list = match PENDING.lock() {
        Ok(p) => p.clone(),
        Err(p) => p.into_inner().clone(),
    };
    for tmp in list {
        let _ = fs::remove_file(tmp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh, unique, empty directory under the system temp dir.
    fn temp_dir(tag: &str) -> PathBuf {
        static N: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "weld-fs-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn list(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_nothing_else() {
        let dir = temp_dir("write");
        let path = dir.join("a.txt");
        write_file_atomic(&path, b"one").unwrap();
        write_file_atomic(&path, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        assert_eq!(list(&dir), vec!["a.txt"]);
        // A missing directory is an error naming the path, and leaves nothing.
        let err = write_file_atomic(&dir.join("no/b.txt"), b"x").unwrap_err();
        assert!(err.to_string().contains("b.txt"), "{err}");
        assert_eq!(list(&dir), vec!["a.txt"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writable_checks_leave_nothing() {
        let dir = temp_dir("writable");
        check_writable(&dir.join("a.png")).unwrap();
        assert!(check_writable(&dir.join("no/a.png")).is_err());
        assert!(check_writable(&dir).is_err());
        assert!(list(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_link_is_written_through_and_a_cycle_refused() {
        let dir = temp_dir("link");
        fs::create_dir(dir.join("sub")).unwrap();
        std::os::unix::fs::symlink("sub/t.txt", dir.join("l.txt")).unwrap();
        write_file_atomic(&dir.join("l.txt"), b"x").unwrap();
        assert!(fs::symlink_metadata(dir.join("l.txt"))
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(dir.join("sub/t.txt")).unwrap(), b"x");
        std::os::unix::fs::symlink("c2", dir.join("c1")).unwrap();
        std::os::unix::fs::symlink("c1", dir.join("c2")).unwrap();
        assert!(resolve_output(&dir.join("c1")).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
