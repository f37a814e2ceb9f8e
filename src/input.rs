//! Reading input files (scene files and their includes, meshes, textures, environment
//! maps, reference images): regular files only, read whole, up to a size cap.
//!
//! A device file (`/dev/zero`), a FIFO or a directory named as an input is refused, never
//! read: the file is opened without blocking (a FIFO without a writer would otherwise
//! block the open), and the *opened* file's metadata decides, so a path swapped between
//! the check and the open cannot slip through. The read itself is limited to one byte
//! more than the cap, so a file that grows while it is read is refused too.
//!
//! Every file read here is remembered for the life of the process ([`was_read`]), so that
//! no write of this process ever replaces one of its inputs, whichever command or client
//! writes it ([`crate::fs::write_file_atomic`] asks). State files, which a resumed render
//! replaces by design, are read without being remembered ([`read_bounded_replaceable`]);
//! the request and `merge` keep their own rules for them.

use std::fs::{File, OpenOptions};
use std::io::Read;
use std::path::Path;
use std::sync::Mutex;

/// What tells the files read apart: device, inode and the time of the inode's last
/// change where there are such (an inode freed and reused by a new file is another
/// file), else the canonical path.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum ReadId {
    #[cfg(unix)]
    Node(u64, u64, i64, i64),
    #[cfg(not(unix))]
    Path(std::path::PathBuf),
}

/// The files this process has read as inputs ([`read_bounded`]): a set to look them up,
/// and their order, to forget the oldest beyond [`MAX_REMEMBERED`].
#[derive(Default)]
struct Remembered {
    ids: std::collections::HashSet<ReadId>,
    order: std::collections::VecDeque<ReadId>,
}

static READ: std::sync::LazyLock<Mutex<Remembered>> =
    std::sync::LazyLock::new(|| Mutex::new(Remembered::default()));

/// Most files remembered: beyond it the oldest are forgotten (a long-lived Python
/// process that loads scene after scene stays bounded).
const MAX_REMEMBERED: usize = 1 << 16;

fn id_of(path: &Path, meta: &std::fs::Metadata) -> Option<ReadId> {
    #[cfg(unix)]
    {
        let _ = path;
        use std::os::unix::fs::MetadataExt;
        Some(ReadId::Node(
            meta.dev(),
            meta.ino(),
            meta.ctime(),
            meta.ctime_nsec(),
        ))
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        std::fs::canonicalize(path).ok().map(ReadId::Path)
    }
}

fn remember(path: &Path, meta: &std::fs::Metadata) {
    let Some(id) = id_of(path, meta) else { return };
    if let Ok(mut read) = READ.lock() {
        if read.ids.insert(id.clone()) {
            read.order.push_back(id);
            if read.order.len() > MAX_REMEMBERED {
                if let Some(oldest) = read.order.pop_front() {
                    read.ids.remove(&oldest);
                }
            }
        }
    }
}

/// Whether the file `path` names (after its links) is one this process has read as an
/// input ([`read_bounded`]): a file no write of this process may replace.
pub fn was_read(path: &Path) -> bool {
    let Ok(meta) = std::fs::metadata(path) else {
        return false;
    };
    let Some(id) = id_of(path, &meta) else {
        return false;
    };
    READ.lock().map(|r| r.ids.contains(&id)).unwrap_or(false)
}

/// Reads the regular file at `path`, refusing anything else and files of more than `cap`
/// bytes. The error is a short message without the path (the caller names the file and
/// what it was for).
///
/// # Errors
/// The file cannot be opened or read, is not a regular file, or is larger than `cap`.
pub fn read_bounded(path: &Path, cap: u64) -> Result<Vec<u8>, String> {
    read(path, cap, true)
}

/// [`read_bounded`] for a file this process may replace afterwards (a state file that a
/// resumed render continues): read the same way, not remembered as an input.
///
/// # Errors
/// As [`read_bounded`].
pub fn read_bounded_replaceable(path: &Path, cap: u64) -> Result<Vec<u8>, String> {
    read(path, cap, false)
}

fn read(path: &Path, cap: u64, protect: bool) -> Result<Vec<u8>, String> {
    let file = open_regular(path)?;
    let meta = file.metadata().map_err(|e| format!("cannot read: {e}"))?;
    if protect {
        remember(path, &meta);
    }
    let len = meta.len();
    if len > cap {
        return Err(too_large(len, cap));
    }
    let mut bytes = Vec::new();
    // The length is a hint only (the file may change): the limit is what bounds the read.
    bytes
        .try_reserve_exact(len as usize)
        .map_err(|_| format!("cannot read: {len} bytes do not fit in memory"))?;
    file.take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() as u64 > cap {
        return Err(too_large(bytes.len() as u64, cap));
    }
    Ok(bytes)
}

fn too_large(len: u64, cap: u64) -> String {
    format!("file is too large ({len} bytes or more, at most {cap})")
}

/// Opens `path` for reading if, once open, it is a regular file.
fn open_regular(path: &Path) -> Result<File, String> {
    let mut options = OpenOptions::new();
    options.read(true);
    // Opening a FIFO for reading blocks until a writer comes; non-blocking, it returns at
    // once (and the check below refuses it). Regular files ignore the flag.
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    // Elsewhere, a path that is not a regular file before the open is not opened at all.
    #[cfg(not(target_os = "linux"))]
    {
        let meta = std::fs::metadata(path).map_err(|e| format!("cannot open: {e}"))?;
        if !meta.is_file() {
            return Err(not_regular(&meta));
        }
    }
    let file = options
        .open(path)
        .map_err(|e| format!("cannot open: {e}"))?;
    let meta = file.metadata().map_err(|e| format!("cannot open: {e}"))?;
    if !meta.is_file() {
        return Err(not_regular(&meta));
    }
    Ok(file)
}

fn not_regular(meta: &std::fs::Metadata) -> String {
    let what = if meta.is_dir() {
        "it is a directory"
    } else {
        "it is a device, FIFO or socket"
    };
    format!("not a regular file ({what})")
}

/// Refuses a path that names a directory, with the message [`read_bounded`] gives:
/// for the callers that look at a name (its extension) before they read, so that a
/// directory is reported as one rather than as a name of the wrong kind.
///
/// # Errors
/// `path` is a directory (or a link to one).
pub fn refuse_directory(path: &Path) -> Result<(), String> {
    match std::fs::metadata(path) {
        Ok(meta) if meta.is_dir() => Err(not_regular(&meta)),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn temp_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("weld-input-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn reads_regular_files_up_to_the_cap() {
        let dir = temp_dir("cap");
        let p = dir.join("a.bin");
        std::fs::write(&p, b"0123456789").unwrap();
        assert_eq!(read_bounded(&p, 10).unwrap(), b"0123456789");
        let e = read_bounded(&p, 9).unwrap_err();
        assert!(e.contains("too large"), "{e}");
        // Through a symbolic link to a regular file.
        #[cfg(unix)]
        {
            let l = dir.join("link.bin");
            std::os::unix::fs::symlink(&p, &l).unwrap();
            assert_eq!(read_bounded(&l, 10).unwrap(), b"0123456789");
        }
        let e = read_bounded(&dir.join("missing"), 10).unwrap_err();
        assert!(e.starts_with("cannot open"), "{e}");
        let e = read_bounded(&dir, 10).unwrap_err();
        assert!(e.contains("not a regular file (it is a directory)"), "{e}");
        assert_eq!(refuse_directory(&dir).unwrap_err(), e);
        assert!(refuse_directory(&p).is_ok());
        assert!(refuse_directory(&dir.join("missing")).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Device files and FIFOs are refused at once (never read, never waited on), also
    /// behind a symbolic link with an innocent name.
    #[cfg(target_os = "linux")]
    #[test]
    fn devices_and_fifos_are_refused_without_blocking() {
        let dir = temp_dir("dev");
        let fifo = dir.join("fifo.png");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo touches nothing else.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let zero = dir.join("zero.exr");
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        for p in [fifo.as_path(), zero.as_path(), Path::new("/dev/zero")] {
            let t = std::time::Instant::now();
            let e = read_bounded(p, 1 << 40).unwrap_err();
            assert!(e.contains("not a regular file"), "{}: {e}", p.display());
            assert!(t.elapsed().as_secs() < 5);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
