//! Reading input files (scene files and their includes, meshes, textures, environment
//! maps, reference images): regular files only, read whole, up to a size cap.
//!
//! A device file (`/dev/zero`), a FIFO or a directory named as an input is refused, never
//! read: the file is opened without blocking (a FIFO without a writer would otherwise
//! block the open), and the *opened* file's metadata decides, so a path swapped between
//! the check and the open cannot slip through. The read itself is limited to one byte
//! more than the cap, so a file that grows while it is read is refused too.

use std::fs::{File, OpenOptions};
use std::io::Read;
use std::path::Path;

/// Reads the regular file at `path`, refusing anything else and files of more than `cap`
/// bytes. The error is a short message without the path (the caller names the file and
/// what it was for).
///
/// # Errors
/// The file cannot be opened or read, is not a regular file, or is larger than `cap`.
pub fn read_bounded(path: &Path, cap: u64) -> Result<Vec<u8>, String> {
    let file = open_regular(path)?;
    let len = file
        .metadata()
        .map_err(|e| format!("cannot read: {e}"))?
        .len();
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
