//! The writing rules, through the real binary: a symbolic link to a FIFO or a device is
//! written through (the node stays what it is), other nodes are refused; one render never
//! writes two things to one file nor over one of its inputs (scene file, include, mesh,
//! texture, environment map, the states `weld merge` reads); a state file that exists is
//! only resumed or replaced with `--overwrite`; a 250-byte output name renders, a state
//! name the file system refuses is reported before any work; `-D NAME` is given once.
//!
//! Every refusal is checked for exit status 2, one line on stderr, every file of the
//! directory unchanged (bytes, inode, type) and no image written. Device nodes are made
//! inside the test's own temporary directory, and only as root; elsewhere those cases
//! are skipped, saying so.

mod support;

use std::fs;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};

use support::{ok, refused, run, TempDir};

/// Every entry of `dir` (recursively) with its type, inode and bytes (for regular files).
fn snapshot(dir: &Path) -> Vec<(PathBuf, String, u64, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let m = fs::symlink_metadata(&p).unwrap();
            let t = m.file_type();
            let kind = format!("{t:?}");
            let bytes = if t.is_file() {
                fs::read(&p).unwrap()
            } else if t.is_symlink() {
                fs::read_link(&p)
                    .unwrap()
                    .into_os_string()
                    .into_encoded_bytes()
            } else {
                Vec::new()
            };
            if t.is_dir() {
                stack.push(p.clone());
            }
            out.push((p, kind, m.ino(), bytes));
        }
    }
    out.sort();
    out
}

/// `weld ARGS` in `dir` must be refused: status 2, no panic, nothing on stdout, one line
/// on stderr after the scene loader's warnings, containing every needle; and the
/// directory exactly as it was. Returns the line.
fn refused_untouched(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = snapshot(dir);
    let r = run(dir, args);
    let what = r.describe();
    assert_eq!(r.code, Some(2), "{what}");
    assert!(
        !r.stderr.contains("panicked") && r.stdout.is_empty(),
        "{what}"
    );
    let lines: Vec<&str> = r
        .stderr
        .lines()
        .filter(|l| !l.starts_with("weld: warning: "))
        .collect();
    assert_eq!(lines.len(), 1, "one line: {what}");
    let line = lines[0].to_string();
    assert!(line.starts_with("weld: "), "{what}");
    for n in needles {
        assert!(line.contains(n), "'{n}' missing: {line}");
    }
    assert_eq!(
        snapshot(dir),
        before,
        "files changed by: weld {}",
        args.join(" ")
    );
    line
}

/// A small scene file with an include, an OBJ mesh, a texture and an environment map,
/// all in `dir`.
fn scene_with_inputs(dir: &TempDir) -> PathBuf {
    dir.write("tri.obj", "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n");
    // A 2x1 PFM: the texture and the environment map.
    let mut pfm = b"PF\n2 1\n-1\n".to_vec();
    for _ in 0..6 {
        pfm.extend(0.5f32.to_le_bytes());
    }
    dir.write("tex.pfm", &pfm);
    dir.write("sky.pfm", &pfm);
    dir.write(
        "inc.xml",
        r#"<scene version="3.0.0">
  <shape type="obj">
    <string name="filename" value="tri.obj"/>
    <bsdf type="diffuse">
      <texture type="bitmap" name="reflectance"><string name="filename" value="tex.pfm"/></texture>
    </bsdf>
  </shape>
</scene>"#,
    );
    dir.write(
        "scene.xml",
        r#"<scene version="3.0.0">
  <sensor type="perspective">
    <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
  </sensor>
  <include filename="inc.xml"/>
  <emitter type="envmap"><string name="filename" value="sky.pfm"/></emitter>
</scene>"#,
    )
}

/// Whether the test runs as root (needed for `mknod` of a device).
fn root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

/// Makes the node `path` (`mknod`, or `mkfifo` for a FIFO) inside a test's directory;
/// false (said on stderr) where even root may not make device nodes (a container
/// without the capability), so that the caller skips.
fn make_node(path: &Path, mode: libc::mode_t, dev: libc::dev_t) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path; mknod creates that node only.
    if unsafe { libc::mknod(c.as_ptr(), mode, dev) } == 0 {
        return true;
    }
    let e = std::io::Error::last_os_error();
    assert_eq!(e.raw_os_error(), Some(libc::EPERM), "mknod {path:?}: {e}");
    eprintln!("skipped the device nodes: mknod {path:?} is not permitted here ({e})");
    false
}

const RENDER: [&str; 5] = ["render", "-r", "8x8", "-i", "1"];

/// `RENDER` followed by `more`.
fn render<'a>(more: &[&'a str]) -> Vec<&'a str> {
    RENDER.iter().copied().chain(more.iter().copied()).collect()
}

/// A FIFO behind a link with an image's name is written through, with a reader; the FIFO
/// stays a FIFO. Without a reader it is an error, never a hang, and nothing is replaced.
#[test]
fn a_fifo_behind_a_link_is_written_in_place() {
    let d = TempDir::new("fifo");
    assert!(make_node(&d.join("pipe.pfm"), libc::S_IFIFO | 0o600, 0));
    std::os::unix::fs::symlink("pipe.pfm", d.join("out.pfm")).unwrap();
    for out in ["out.pfm", "pipe.pfm"] {
        let reader = {
            let pipe = d.join("pipe.pfm");
            std::thread::spawn(move || fs::read(pipe).unwrap())
        };
        // The reader's open and the render race: the binary refuses a FIFO without a
        // reader, so a run that comes first is repeated.
        let mut tries = 0;
        loop {
            let r = run(&d, &render(&["-o", out]));
            if r.success() {
                break;
            }
            assert!(
                r.stderr.contains("no reader") && tries < 100,
                "{}",
                r.describe()
            );
            tries += 1;
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let bytes = reader.join().unwrap();
        assert!(
            bytes.starts_with(b"PF\n8 8\n"),
            "{:?}",
            &bytes[..8.min(bytes.len())]
        );
        let t = fs::symlink_metadata(d.join("pipe.pfm"))
            .unwrap()
            .file_type();
        assert!(t.is_fifo());
        assert!(fs::symlink_metadata(d.join("out.pfm"))
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(d.entries(), ["out.pfm", "pipe.pfm"]);
    }
    let t = std::time::Instant::now();
    let line = refused(&d, &render(&["-o", "out.pfm"]));
    assert!(line.contains("no reader"), "{line}");
    assert!(t.elapsed().as_secs() < 30);
    assert!(fs::symlink_metadata(d.join("pipe.pfm"))
        .unwrap()
        .file_type()
        .is_fifo());
}

/// A character device of this test's own (`/dev/null`'s numbers, made with mknod), and a
/// link to it, take the image, the state and the output variables in place: the node is
/// still a device afterwards. A block device and a directory are refused, untouched.
#[test]
fn a_device_behind_a_link_is_written_in_place_and_other_nodes_refused() {
    let d = TempDir::new("device");
    fs::create_dir(d.join("dir.pfm")).unwrap();
    refused_untouched(&d, &render(&["-o", "dir.pfm"]), &["directory"]);
    refused_untouched(
        &d,
        &render(&["-o", "a.pfm", "--checkpoint", "dir.pfm"]),
        &["directory"],
    );
    if !root() {
        eprintln!("skipped the device nodes: mknod needs root");
        return;
    }
    if !make_node(
        &d.join("null.pfm"),
        libc::S_IFCHR | 0o666,
        libc::makedev(1, 3),
    ) {
        return;
    }
    // A device cgroup may forbid opening the node made.
    if let Err(e) = fs::OpenOptions::new().write(true).open(d.join("null.pfm")) {
        eprintln!("skipped the device nodes: the null device made here cannot be opened ({e})");
        return;
    }
    std::os::unix::fs::symlink("null.pfm", d.join("out.pfm")).unwrap();
    std::os::unix::fs::symlink("null.pfm", d.join("state")).unwrap();
    ok(&d, &render(&["-o", "out.pfm"]));
    ok(&d, &render(&["-o", "null.pfm", "--aov", "depth"]));
    assert!(d.join("null.depth.pfm").is_file());
    ok(&d, &render(&["-o", "x.exr", "--checkpoint", "state"]));
    ok(&d, &render(&["-o", "x.exr", "--checkpoint", "state"]));
    for p in ["null.pfm", "out.pfm", "state"] {
        let m = fs::metadata(d.join(p)).unwrap();
        assert!(m.file_type().is_char_device(), "{p}");
        assert_eq!(m.rdev(), libc::makedev(1, 3));
    }
    if !make_node(&d.join("block"), libc::S_IFBLK | 0o600, libc::makedev(7, 0)) {
        return;
    }
    std::os::unix::fs::symlink("block", d.join("b.pfm")).unwrap();
    refused_untouched(&d, &render(&["-o", "b.pfm"]), &["block device"]);
    refused_untouched(
        &d,
        &render(&["-o", "c.exr", "--checkpoint", "b.pfm"]),
        &["block device"],
    );
}

/// One render, two things on one file: the image and the state, an output variable's or
/// the denoised sibling and another output, also through links.
#[test]
fn a_render_writes_each_file_once() {
    let d = TempDir::new("twice");
    refused_untouched(
        &d,
        &render(&["-o", "x.exr", "--checkpoint", "x.exr"]),
        &["-o", "--checkpoint"],
    );
    std::os::unix::fs::symlink("x.exr", d.join("l.state")).unwrap();
    refused_untouched(
        &d,
        &render(&["-o", "x.exr", "--checkpoint", "l.state"]),
        &["one file"],
    );
    refused_untouched(
        &d,
        &render(&["-o", "./x.exr", "--checkpoint", "x.exr"]),
        &["one file"],
    );
    refused_untouched(
        &d,
        &render(&[
            "-o",
            "a.png",
            "--aov",
            "albedo",
            "--checkpoint",
            "a.albedo.png",
        ]),
        &["albedo", "one file"],
    );
    // A range's default state beside an output variable of the same name.
    refused_untouched(
        &d,
        &[
            "render",
            "-r",
            "8x8",
            "-i",
            "0..1",
            "-o",
            "a.pfm",
            "--aov",
            "samples",
            "--checkpoint",
            "a.samples.pfm",
        ],
        &["one file"],
    );
    // The denoised file (checked before the build's denoiser is asked for).
    let line = refused(
        &d,
        &render(&["-o", "a.exr", "--denoise", "--checkpoint", "a.denoised.exr"]),
    );
    assert!(
        line.contains("one file") || line.contains("Open Image Denoise"),
        "{line}"
    );
    assert_eq!(d.entries(), ["l.state"]);
}

/// An output (the image, the state, an output variable's file) that is one of the scene's
/// files is refused before rendering, also through a link, and the file is unchanged.
#[test]
fn an_output_never_replaces_a_scene_input() {
    let d = TempDir::new("inputs");
    scene_with_inputs(&d);
    std::os::unix::fs::symlink("tex.pfm", d.join("link.pfm")).unwrap();
    // The scene renders (all its files are readable) to a file of its own.
    ok(&d, &["render", "scene.xml", "-i", "1", "-o", "fine.pfm"]);
    fs::remove_file(d.join("fine.pfm")).unwrap();
    let scene = ["render", "scene.xml", "-i", "1"];
    let with = |more: &[&'static str]| -> Vec<&'static str> {
        scene.iter().copied().chain(more.iter().copied()).collect()
    };
    for (args, what) in [
        (with(&["-o", "scene.xml"]), "the scene file"),
        (with(&["-o", "inc.xml"]), "inc.xml"),
        (
            with(&["-o", "a.exr", "--overwrite", "--checkpoint", "inc.xml"]),
            "scene's files",
        ),
        (
            with(&["-o", "a.exr", "--overwrite", "--checkpoint", "tri.obj"]),
            "scene's files",
        ),
        (
            with(&["-o", "a.exr", "--overwrite", "--checkpoint", "sky.pfm"]),
            "scene's files",
        ),
        (with(&["-o", "tex.pfm"]), "scene's files"),
        (with(&["-o", "sky.pfm"]), "scene's files"),
        (with(&["-o", "link.pfm"]), "scene's files"),
        (
            with(&["-o", "a.exr", "--overwrite", "--checkpoint", "tex.pfm"]),
            "scene's files",
        ),
        (
            with(&["-o", "a.exr", "--overwrite", "--checkpoint", "scene.xml"]),
            "the scene file",
        ),
        (
            with(&["-o", "tex.pfm", "--overwrite", "--checkpoint", "n.state"]),
            "scene's files",
        ),
        // Without --overwrite an input as the state is refused as a file that exists.
        (
            with(&["-o", "a.exr", "--checkpoint", "tex.pfm"]),
            "--overwrite",
        ),
    ] {
        refused_untouched(&d, &args, &[what]);
    }
    // An output variable's sibling file that is a scene's texture.
    fs::copy(d.join("tex.pfm"), d.join("o.albedo.pfm")).unwrap();
    let inc = fs::read_to_string(d.join("inc.xml")).unwrap();
    fs::write(d.join("inc.xml"), inc.replace("tex.pfm", "o.albedo.pfm")).unwrap();
    refused_untouched(
        &d,
        &with(&["-o", "o.pfm", "--aov", "albedo"]),
        &["albedo", "scene's files"],
    );
    assert!(!d.join("o.pfm").exists());
}

/// `weld compare` never writes its page's files over an input: a
/// reference image inside the output directory under the name of a page file, or a
/// scene's texture there, is refused before anything is rendered or written.
#[test]
fn pages_never_replace_an_input() {
    let d = TempDir::new("pages");
    fs::create_dir(d.join("out")).unwrap();
    ok(
        &d,
        &[
            "render",
            "cornell",
            "-i",
            "1",
            "-r",
            "16x12",
            "-o",
            "out/reference.png",
        ],
    );
    refused_untouched(
        &d,
        &[
            "compare",
            "cornell",
            "-a",
            "pt",
            "-t",
            "0.1",
            "-r",
            "16x12",
            "--reference",
            "out/reference.png",
            "-o",
            "out",
        ],
        &["out/reference.png", "never writes over its inputs"],
    );
    // A scene whose texture has the name of a page file in the output directory.
    scene_with_inputs(&d);
    let inc = fs::read_to_string(d.join("inc.xml")).unwrap();
    fs::copy(d.join("out/reference.png"), d.join("out/pt.png")).unwrap();
    fs::write(d.join("inc.xml"), inc.replace("tex.pfm", "out/pt.png")).unwrap();
    refused_untouched(
        &d,
        &["compare", "scene.xml", "-a", "pt", "-t", "0.1", "-o", "out"],
        &["out/pt.png"],
    );
}

/// `weld merge` never writes its image or state over one of the states it merges, nor
/// both on one file.
#[test]
fn a_merge_never_replaces_its_inputs() {
    let d = TempDir::new("merge");
    ok(&d, &["render", "-r", "8x8", "-i", "0..1", "-o", "a.exr"]);
    ok(&d, &["render", "-r", "8x8", "-i", "1..2", "-o", "b.exr"]);
    std::os::unix::fs::symlink("a.exr.state", d.join("l.state")).unwrap();
    let merge = |more: &[&'static str]| -> Vec<&'static str> {
        ["merge", "a.exr.state", "b.exr.state"]
            .iter()
            .copied()
            .chain(more.iter().copied())
            .collect()
    };
    refused_untouched(
        &d,
        &merge(&["-o", "m.exr", "--state", "a.exr.state"]),
        &["--state", "states merged"],
    );
    refused_untouched(
        &d,
        &merge(&["-o", "m.exr", "--state", "l.state"]),
        &["states merged"],
    );
    refused_untouched(
        &d,
        &merge(&["-o", "m.exr", "--state", "m.exr"]),
        &["one file"],
    );
    refused_untouched(
        &d,
        &merge(&["-o", "a.exr.state.pfm", "--state", "./b.exr.state"]),
        &["states merged"],
    );
    ok(&d, &merge(&["-o", "m.exr", "--state", "m.state"]));
}

/// A state file that exists is refused without `--resume` (naming it and `--overwrite`):
/// `--checkpoint F`, and the default `OUTPUT.state` of a range and of a part; replaced with
/// `--overwrite`; continued with `--resume`.
#[test]
fn a_state_is_never_truncated_by_surprise() {
    let d = TempDir::new("state");
    ok(&d, &render(&["-o", "a.exr", "--checkpoint", "s.state"]));
    refused_untouched(
        &d,
        &render(&["-o", "b.exr", "--checkpoint", "s.state"]),
        &["--resume", "--overwrite"],
    );
    // Any file there, a state or not, is kept.
    d.write("notes.txt", "not a state");
    refused_untouched(
        &d,
        &render(&["-o", "b.exr", "--checkpoint", "notes.txt"]),
        &["--overwrite"],
    );
    // The default state of a range and of a part.
    ok(&d, &["render", "-r", "8x8", "-i", "0..2", "-o", "r.exr"]);
    refused_untouched(
        &d,
        &["render", "-r", "8x8", "-i", "0..2", "-o", "r.exr"],
        &["r.exr.state", "--resume", "--overwrite"],
    );
    refused_untouched(
        &d,
        &[
            "render", "-r", "8x8", "-i", "4", "--part", "0/2", "-o", "r.exr",
        ],
        &["--overwrite"],
    );
    ok(
        &d,
        &[
            "render", "-r", "8x8", "-i", "4", "--part", "1/2", "-o", "p.exr",
        ],
    );
    refused_untouched(
        &d,
        &[
            "render", "-r", "8x8", "-i", "4", "--part", "1/2", "-o", "p.exr",
        ],
        &["--overwrite"],
    );
    // Through a link to the state.
    std::os::unix::fs::symlink("s.state", d.join("l.state")).unwrap();
    refused_untouched(
        &d,
        &render(&["-o", "b.exr", "--checkpoint", "l.state"]),
        &["--overwrite"],
    );
    // Replaced on request; continued with --resume (the default state of a resume is its
    // own file).
    let before = fs::read(d.join("s.state")).unwrap();
    ok(
        &d,
        &[
            "render",
            "-r",
            "8x8",
            "-i",
            "2",
            "-o",
            "b.exr",
            "--checkpoint",
            "s.state",
            "--overwrite",
        ],
    );
    assert_ne!(fs::read(d.join("s.state")).unwrap(), before);
    ok(
        &d,
        &[
            "render", "-r", "8x8", "-i", "3", "-o", "b.exr", "--resume", "s.state",
        ],
    );
    ok(
        &d,
        &[
            "render",
            "-r",
            "8x8",
            "-i",
            "4",
            "-o",
            "b.exr",
            "--resume",
            "s.state",
            "--checkpoint",
            "s.state",
        ],
    );
    ok(
        &d,
        &[
            "render",
            "-r",
            "8x8",
            "-i",
            "0..2",
            "-o",
            "r.exr",
            "--overwrite",
        ],
    );
    // --overwrite without a state file to replace is refused.
    refused_untouched(
        &d,
        &render(&["-o", "b.exr", "--overwrite"]),
        &["--overwrite"],
    );
}

/// A 250-byte file name renders (its temporary file's name fits 255 bytes); a state name
/// over the limit is refused before rendering; nothing is left behind.
#[test]
fn long_names_render_or_are_refused_before_any_work() {
    let d = TempDir::new("long");
    let name = format!("{}.pfm", "n".repeat(246));
    assert_eq!(name.len(), 250);
    ok(&d, &render(&["-o", &name]));
    assert_eq!(d.entries(), std::slice::from_ref(&name));
    // OUTPUT.state of a range is 256 bytes: refused before the render.
    let t = std::time::Instant::now();
    refused_untouched(
        &d,
        &["render", "-r", "64x64", "-i", "0..10000", "-o", &name],
        &["too long"],
    );
    assert!(t.elapsed().as_secs() < 20);
    let state = "s".repeat(256);
    refused_untouched(
        &d,
        &render(&["-o", "a.exr", "--checkpoint", &state]),
        &["too long"],
    );
    // An output variable's sibling name over the limit (`NAME.samples.pfm`).
    refused_untouched(
        &d,
        &render(&["-o", &name, "--aov", "samples"]),
        &["too long"],
    );
    assert_eq!(d.entries(), [name]);
}

/// `-D NAME=...` twice is refused naming the parameter (no warning that it is unused).
#[test]
fn a_scene_parameter_given_twice_is_refused() {
    let d = TempDir::new("define");
    scene_with_inputs(&d);
    let line = refused_untouched(
        &d,
        &[
            "render",
            "scene.xml",
            "-i",
            "1",
            "-o",
            "x.pfm",
            "-D",
            "a=1",
            "-D",
            "a=2",
        ],
        &["'a'", "twice"],
    );
    assert!(line.starts_with("weld: -D"), "{line}");
    refused_untouched(
        &d,
        &[
            "render",
            "scene.xml",
            "-i",
            "1",
            "-o",
            "x.pfm",
            "-D",
            "a=1",
            "--define",
            " a =2",
        ],
        &["twice"],
    );
    ok(
        &d,
        &[
            "render",
            "scene.xml",
            "-i",
            "1",
            "-o",
            "x.pfm",
            "-D",
            "a=1",
            "-D",
            "b=1",
        ],
    );
}
