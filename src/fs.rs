//! Writing files: every file Weld writes (images, state files, pages) goes through
//! [`write_file_atomic`], so that no reader ever sees half a file, an error leaves
//! nothing behind, and nothing but a regular file is ever replaced.
//!
//! What is at the output path, after following its symbolic links ([`resolve_output`]),
//! decides how it is written ([`output_kind`]):
//!
//! - nothing, or a regular file: a temporary file beside it (`.name.tmp-<pid>-<counter>`,
//!   the name cut short so that it fits the file system's 255 bytes), flushed to disk and
//!   renamed over it. A link stays and the file it points to is replaced;
//! - a FIFO or a character device (`/dev/null`, a terminal, or a link to one): written in
//!   place, the node left as it is. A FIFO must have a reader when the file is written
//!   (it is opened without blocking: no reader is an error, never a hang);
//! - anything else (a directory, a block device, a socket): refused.
//!
//! A file this process read as an input ([`crate::input::was_read`]) is never written,
//! whichever command or client writes: the last guard behind the checks that refuse such
//! an output before any work is spent.
//!
//! The temporary files of the writes in progress are listed, so that a process about to
//! exit in the middle of one can remove them ([`remove_pending_temporaries`]).
//! [`same_file`] tells whether two paths name one file, for the checks that a render
//! never writes two things to one file nor over one of its inputs.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use crate::error::quote;
use crate::{Error, Result};

/// Numbers the temporary files of one process, so that concurrent writes never share one.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Most symbolic links followed from an output path to the file written.
const MAX_OUTPUT_LINKS: usize = 40;

/// Longest file name (in bytes) of the temporary files: the limit of common file
/// systems (ext4, XFS, Btrfs, APFS, NTFS's 255 units).
const MAX_NAME_BYTES: usize = 255;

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

/// What an output path names, after its links: how [`write_file_atomic`] writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// Nothing yet: created atomically.
    Missing,
    /// A regular file: replaced atomically.
    Regular,
    /// A FIFO (named pipe): written in place; it needs a reader.
    Fifo,
    /// A character device (`/dev/null`, a terminal): written in place.
    CharDevice,
}

impl OutputKind {
    /// Written in place (the node stays), not replaced.
    pub fn in_place(self) -> bool {
        matches!(self, OutputKind::Fifo | OutputKind::CharDevice)
    }
}

/// The file `path` names after its links ([`resolve_output`]) and what it is.
///
/// # Errors
/// [`Error::Io`] naming `path`: a directory, a block device, a socket or another kind of
/// node that Weld does not write; a name the file system refuses (too long, a component
/// that is not a directory, no permission to look).
pub fn output_kind(path: &Path) -> Result<(PathBuf, OutputKind)> {
    let target = resolve_output(path)?;
    let meta = match fs::symlink_metadata(&target) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok((target, OutputKind::Missing))
        }
        Err(e) => return Err(Error::io(path, format!("cannot write output: {e}"))),
    };
    let t = meta.file_type();
    if t.is_file() {
        return Ok((target, OutputKind::Regular));
    }
    if t.is_dir() {
        return Err(Error::io(path, "output path is a directory"));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Ok((target, OutputKind::Fifo));
        }
        if t.is_char_device() {
            return Ok((target, OutputKind::CharDevice));
        }
        let what = if t.is_block_device() {
            "a block device"
        } else if t.is_socket() {
            "a socket"
        } else {
            "neither a file, a FIFO nor a character device"
        };
        Err(Error::io(
            path,
            format!("output path is {what}: Weld writes regular files (replaced atomically), FIFOs and character devices (written in place)"),
        ))
    }
    #[cfg(not(unix))]
    Err(Error::io(path, "output path is not a regular file"))
}

/// The directory a file `target` goes into (`.` for a bare file name).
fn directory_of(target: &Path) -> PathBuf {
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The temporary file's name for a target named `file_name`: `.NAME.tmp-<pid>-<n>`, with
/// NAME cut (at a character boundary where it is text) so that the whole fits
/// [`MAX_NAME_BYTES`]. The process id and counter keep it unique.
fn temporary_name(file_name: &std::ffi::OsStr, n: u64) -> std::ffi::OsString {
    let suffix = format!(".tmp-{}-{n}", std::process::id());
    let room = MAX_NAME_BYTES - 1 - suffix.len();
    let mut name = std::ffi::OsString::from(".");
    name.push(cut_name(file_name, room));
    name.push(suffix);
    name
}

/// At most `room` bytes of the start of `name`.
fn cut_name(name: &std::ffi::OsStr, room: usize) -> std::ffi::OsString {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::{OsStrExt, OsStringExt};
        let bytes = name.as_bytes();
        if bytes.len() <= room {
            return name.to_os_string();
        }
        // Cut at a character boundary where the name is UTF-8 (a valid name stays valid).
        let mut end = room;
        if let Ok(s) = std::str::from_utf8(bytes) {
            while !s.is_char_boundary(end) {
                end -= 1;
            }
        }
        std::ffi::OsString::from_vec(bytes[..end].to_vec())
    }
    #[cfg(not(unix))]
    {
        let s = name.to_string_lossy();
        let mut end = room.min(s.len());
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        std::ffi::OsString::from(&s[..end])
    }
}

/// Writes `bytes` to `path`, which names (after its links, [`resolve_output`]) nothing, a
/// regular file, a FIFO or a character device ([`output_kind`]). A file is written
/// through a temporary file beside it (listed for [`remove_pending_temporaries`] while it
/// exists), flushed and renamed over it, so that no reader ever sees half a file; on any
/// error the temporary file is removed and nothing is left behind. A FIFO or a device is
/// written in place.
///
/// # Errors
/// [`Error::Io`] naming `path`: a link that cannot be resolved, a directory, block device
/// or socket, a FIFO without a reader, a directory that does not exist or cannot hold
/// the file, a failed write or rename.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let (target, kind) = output_kind(path)?;
    if kind.in_place() {
        return write_in_place(path, &target, kind, bytes);
    }
    refuse_input(path, &target, kind)?;
    let file_name = target
        .file_name()
        .ok_or_else(|| Error::io(path, "not a file name"))?;
    let dir = directory_of(&target);
    let tmp = dir.join(temporary_name(
        file_name,
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed),
    ));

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

/// Writes `bytes` into the FIFO or character device `target` (named `path`), opened for
/// writing without creating or truncating anything. A FIFO is opened without blocking, so
/// that one without a reader is an error instead of a hang, then written blocking.
fn write_in_place(path: &Path, target: &Path, kind: OutputKind, bytes: &[u8]) -> Result<()> {
    let mut file = open_in_place(path, target, kind)?;
    file.write_all(bytes)
        .and_then(|()| file.flush())
        .map_err(|e| Error::io(path, format!("cannot write: {e}")))
}

/// The FIFO or character device `target`, open for writing (see [`write_in_place`]).
#[cfg(target_os = "linux")]
fn open_in_place(path: &Path, target: &Path, kind: OutputKind) -> Result<fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::AsRawFd;
    let file = fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(target)
        .map_err(|e| {
            if kind == OutputKind::Fifo && e.raw_os_error() == Some(libc::ENXIO) {
                Error::io(path, "a FIFO with no reader: start its reader first")
            } else {
                Error::io(path, format!("cannot open for writing: {e}"))
            }
        })?;
    // Blocking again for the write itself: a reader that reads slowly is waited for.
    let fd = file.as_raw_fd();
    // SAFETY: `fd` is the open descriptor `file` owns; F_GETFL and F_SETFL only read and
    // set its status flags.
    let ok = unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        flags >= 0 && libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) == 0
    };
    if !ok {
        return Err(Error::io(
            path,
            format!("cannot write: {}", std::io::Error::last_os_error()),
        ));
    }
    Ok(file)
}

/// The character device `target`, open for writing; a FIFO is refused (without Linux's
/// non-blocking open, a FIFO without a reader would hang the write).
#[cfg(not(target_os = "linux"))]
fn open_in_place(path: &Path, target: &Path, kind: OutputKind) -> Result<fs::File> {
    if kind == OutputKind::Fifo {
        return Err(Error::io(path, "writing to a FIFO needs Linux"));
    }
    fs::OpenOptions::new()
        .write(true)
        .open(target)
        .map_err(|e| Error::io(path, format!("cannot open for writing: {e}")))
}

/// Checks, without leaving a file, that `path` can be written ([`write_file_atomic`]):
/// for a file, that its directory exists and can hold a new file and that the name is one
/// the file system takes; a FIFO or character device is taken as it is (a FIFO is not
/// opened, which would end its reader's input: whether it has a reader is known when it is
/// written). For commands that check their outputs before a long render.
///
/// # Errors
/// [`Error::Io`] naming `path`: what [`output_kind`] refuses, no such directory, a
/// directory that refuses a new file.
pub fn check_writable(path: &Path) -> Result<()> {
    let (target, kind) = output_kind(path)?;
    if kind.in_place() {
        return Ok(());
    }
    let dir = directory_of(&target);
    if !dir.is_dir() {
        return Err(Error::io(path, "output directory does not exist"));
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

/// Refuses an output `path` that names (after its links) a file this process read as an
/// input ([`crate::input::was_read`]): for commands that check their outputs before a
/// long render.
///
/// # Errors
/// [`Error::Io`] naming `path`, as [`write_file_atomic`] would refuse it.
pub fn check_not_input(path: &Path) -> Result<()> {
    let (target, kind) = output_kind(path)?;
    refuse_input(path, &target, kind)
}

/// Refuses the regular file `target` (named `path`) when this process read it as an
/// input ([`crate::input::was_read`]).
fn refuse_input(path: &Path, target: &Path, kind: OutputKind) -> Result<()> {
    if kind == OutputKind::Regular && crate::input::was_read(target) {
        return Err(Error::io(
            path,
            "is one of the inputs this run read (a scene file, include, mesh, texture, image or environment map): Weld never writes over its inputs",
        ));
    }
    Ok(())
}

/// The file a path names, for comparisons: after its links, made absolute with the
/// canonical form of its directory where that exists (the path itself where nothing of it
/// can be resolved).
pub fn identity(path: &Path) -> PathBuf {
    let target = resolve_output(path).unwrap_or_else(|_| path.to_path_buf());
    if let Ok(c) = fs::canonicalize(&target) {
        return c;
    }
    let dir = directory_of(&target);
    match (fs::canonicalize(&dir), target.file_name()) {
        (Ok(d), Some(name)) => d.join(name),
        _ => std::path::absolute(&target).unwrap_or(target),
    }
}

/// What tells files apart: the [`identity`] of a path and, where it exists, its file
/// system object (device and inode: hard links of one file are one file).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FileId {
    pub path: PathBuf,
    node: Option<(u64, u64)>,
}

impl FileId {
    /// The [`FileId`] of what `path` names.
    pub fn of(path: &Path) -> FileId {
        #[cfg(unix)]
        let node = {
            use std::os::unix::fs::MetadataExt;
            fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
        };
        #[cfg(not(unix))]
        let node = None;
        FileId {
            path: identity(path),
            node,
        }
    }

    /// Whether the two name one file.
    pub fn same(&self, other: &FileId) -> bool {
        self.path == other.path || (self.node.is_some() && self.node == other.node)
    }
}

/// Whether `a` and `b` name one file ([`FileId::same`]).
pub fn same_file(a: &Path, b: &Path) -> bool {
    FileId::of(a).same(&FileId::of(b))
}

/// A path as messages show it, cut short like any value a user gave.
pub fn shown(path: &Path) -> String {
    quote(&path.display().to_string())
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

    /// A file read as an input is never written (nor passes the early check), also
    /// through a link; a state read to be replaced, and other files, are written.
    #[test]
    fn files_read_as_inputs_are_never_written() {
        let dir = temp_dir("inputs");
        let input = dir.join("texture.pfm");
        fs::write(&input, b"input").unwrap();
        crate::input::read_bounded(&input, 100).unwrap();
        let e = write_file_atomic(&input, b"output")
            .unwrap_err()
            .to_string();
        assert!(e.contains("never writes over its inputs"), "{e}");
        assert!(check_not_input(&input).is_err());
        #[cfg(unix)]
        {
            let link = dir.join("out.pfm");
            std::os::unix::fs::symlink(&input, &link).unwrap();
            assert!(write_file_atomic(&link, b"output").is_err());
        }
        assert_eq!(fs::read(&input).unwrap(), b"input");
        let state = dir.join("run.state");
        fs::write(&state, b"state").unwrap();
        crate::input::read_bounded_replaceable(&state, 100).unwrap();
        write_file_atomic(&state, b"next").unwrap();
        assert_eq!(fs::read(&state).unwrap(), b"next");
        fs::remove_dir_all(&dir).unwrap();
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
    #[test]
    fn a_long_name_is_written_and_its_temporary_name_fits() {
        let dir = temp_dir("long");
        let name = format!("{}.pfm", "n".repeat(246));
        assert_eq!(name.len(), 250);
        check_writable(&dir.join(&name)).unwrap();
        write_file_atomic(&dir.join(&name), b"x").unwrap();
        assert_eq!(list(&dir), vec![name.clone()]);
        // Cut at a character boundary, unique by the counter, at most 255 bytes.
        let wide = "\u{e9}".repeat(127);
        for n in [&name, &wide, &"a".repeat(255)] {
            let a = temporary_name(std::ffi::OsStr::new(n), 1);
            let b = temporary_name(std::ffi::OsStr::new(n), 2);
            assert!(a.len() <= MAX_NAME_BYTES, "{}", a.len());
            assert!(a.to_str().is_some());
            assert_ne!(a, b);
        }
        // A name the file system refuses is an error before anything is written.
        let e = check_writable(&dir.join("n".repeat(256))).unwrap_err();
        assert!(e.to_string().contains("too long"), "{e}");
        assert_eq!(list(&dir), vec![name]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_directory_is_refused_and_kept() {
        let dir = temp_dir("dir");
        fs::create_dir(dir.join("d.pfm")).unwrap();
        let e = write_file_atomic(&dir.join("d.pfm"), b"x").unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        assert!(dir.join("d.pfm").is_dir());
        assert_eq!(list(&dir), vec!["d.pfm"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn same_file_sees_through_links_and_missing_names() {
        let dir = temp_dir("same");
        fs::write(dir.join("a"), b"a").unwrap();
        assert!(same_file(&dir.join("a"), &dir.join("./a")));
        assert!(same_file(&dir.join("new"), &dir.join(".").join("new")));
        assert!(!same_file(&dir.join("a"), &dir.join("b")));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("a", dir.join("l")).unwrap();
            std::os::unix::fs::symlink("missing", dir.join("m")).unwrap();
            fs::hard_link(dir.join("a"), dir.join("h")).unwrap();
            assert!(same_file(&dir.join("l"), &dir.join("a")));
            assert!(same_file(&dir.join("m"), &dir.join("missing")));
            assert!(same_file(&dir.join("h"), &dir.join("a")));
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    /// `mkfifo` or `mknod` of `path`.
    #[cfg(target_os = "linux")]
    fn make_node(path: &Path, mode: libc::mode_t, dev: libc::dev_t) -> bool {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(path.as_os_str().as_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path; mknod creates that one node only.
        unsafe { libc::mknod(c.as_ptr(), mode, dev) == 0 }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_fifo_is_written_in_place_and_one_without_reader_refused() {
        use std::os::unix::fs::FileTypeExt;
        let dir = temp_dir("fifo");
        let fifo = dir.join("f");
        assert!(make_node(&fifo, libc::S_IFIFO | 0o600, 0));
        std::os::unix::fs::symlink("f", dir.join("out.pfm")).unwrap();
        // No reader: an error at once, not a hang.
        let t = std::time::Instant::now();
        let e = write_file_atomic(&dir.join("out.pfm"), b"x").unwrap_err();
        assert!(e.to_string().contains("no reader"), "{e}");
        assert!(t.elapsed().as_secs() < 5);
        check_writable(&dir.join("out.pfm")).unwrap();
        // With a reader: every byte arrives, through the link, and the FIFO stays.
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || fs::read(fifo).unwrap())
        };
        let bytes: Vec<u8> = (0..200_000u32).map(|i| i as u8).collect();
        let mut tries = 0;
        loop {
            match write_file_atomic(&dir.join("out.pfm"), &bytes) {
                Ok(()) => break,
                // The reader thread may not have opened its end yet.
                Err(e) if e.to_string().contains("no reader") && tries < 500 => {
                    tries += 1;
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
                Err(e) => panic!("{e}"),
            }
        }
        assert_eq!(reader.join().unwrap(), bytes);
        assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        assert_eq!(list(&dir), vec!["f", "out.pfm"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// A character device node made here (root only: `/dev/null`'s numbers, 1:3), written
    /// in place through a link; a block device (7:0, never opened) and a socket refused.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_device_is_written_in_place_and_other_nodes_refused() {
        use std::os::unix::fs::FileTypeExt;
        let dir = temp_dir("dev");
        let sock = dir.join("s");
        let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
        let e = write_file_atomic(&sock, b"x").unwrap_err();
        assert!(e.to_string().contains("socket"), "{e}");
        assert!(check_writable(&sock).is_err());
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("skipped the device nodes: mknod needs root");
            return;
        }
        let null = dir.join("null");
        assert!(make_node(&null, libc::S_IFCHR | 0o666, libc::makedev(1, 3)));
        std::os::unix::fs::symlink("null", dir.join("out.exr")).unwrap();
        check_writable(&dir.join("out.exr")).unwrap();
        write_file_atomic(&dir.join("out.exr"), b"x").unwrap();
        assert!(fs::symlink_metadata(&null)
            .unwrap()
            .file_type()
            .is_char_device());
        let block = dir.join("b");
        assert!(make_node(
            &block,
            libc::S_IFBLK | 0o600,
            libc::makedev(7, 0)
        ));
        let e = write_file_atomic(&block, b"x").unwrap_err();
        assert!(e.to_string().contains("block device"), "{e}");
        assert!(fs::symlink_metadata(&block)
            .unwrap()
            .file_type()
            .is_block_device());
        fs::remove_dir_all(&dir).unwrap();
    }
}
