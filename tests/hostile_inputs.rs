//! Inputs and options that cannot give a finite image, or that are not files at all, run
//! through the real binary: each is refused with exit status 2 and exactly one short line
//! on stderr that names what is wrong, quickly, and leaves no output behind. Besides: an
//! output path that is a symbolic link is written through to its target.
//!
//! Every case runs in its own fresh temporary directory.

mod support;

use std::fs;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use support::{entries, ok, run, TempDir};

/// Most bytes an error line may have (values are cut to 40 characters where quoted).
const SHORT: usize = 600;

/// Runs `weld ARGS` in `dir`, which must fail with status 2 within a few seconds, with one
/// short line on stderr containing every needle, and without writing `out.pfm`.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let t = Instant::now();
    let out = run(dir, args);
    let took = t.elapsed();
    // Warnings may come before the error (a scene file's loader reports them as it
    // goes); the error itself is one line.
    let err: String = out
        .stderr
        .lines()
        .filter(|l| !l.starts_with("weld: warning: "))
        .map(|l| format!("{l}\n"))
        .collect();
    let shown: Vec<String> = args.iter().map(|a| a.chars().take(60).collect()).collect();
    let what = format!("weld {}: {:?}: {err:?}", shown.join(" "), out.code);
    assert_eq!(out.code, Some(2), "{what}");
    assert_eq!(err.lines().count(), 1, "one line: {what}");
    assert!(err.len() < SHORT, "short: {what}");
    assert!(err.starts_with("weld: "), "{what}");
    for n in needles {
        assert!(err.contains(n), "{what}: should contain {n:?}");
    }
    assert!(took < Duration::from_secs(20), "{what}: took {took:?}");
    assert!(!dir.join("out.pfm").exists(), "{what}: wrote an image");
    err
}

/// A scene file: an 8 x 8 camera looking at a unit rectangle, and `body`.
fn scene(body: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
<sensor type="perspective">
  <transform name="to_world"><lookat origin="0,0,-5" target="0,0,0" up="0,1,0"/></transform>
  <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
</sensor>
{body}
</scene>
"#
    )
}

/// A point light and a rectangle whose diffuse reflectance is the bitmap `file`.
fn textured(file: &str) -> String {
    scene(&format!(
        r#"<emitter type="point"><point name="position" x="0" y="0" z="-3"/></emitter>
<shape type="rectangle"><bsdf type="diffuse">
  <texture type="bitmap" name="reflectance"><string name="filename" value="{file}"/></texture>
</bsdf></shape>"#
    ))
}

/// An environment map `file` lighting a rectangle.
fn env_lit(file: &str) -> String {
    scene(&format!(
        r#"<emitter type="envmap"><string name="filename" value="{file}"/></emitter>
<shape type="rectangle"/>"#
    ))
}

/// A 2 x 1 colour PFM (little-endian); the second texel is `bad`.
fn pfm_with(bad: f32) -> Vec<u8> {
    let mut b = b"PF\n2 1\n-1.0\n".to_vec();
    for v in [0.5f32, 0.5, 0.5, bad, 0.5, 0.5] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

const RENDER: [&str; 8] = ["render", "s.xml", "-a", "pt", "-i", "1", "-o", "out.pfm"];

/// Renders `s.xml` (written from `xml`) with `extra` options; must be refused.
fn scene_refused(d: &TempDir, xml: &str, extra: &[&str], needles: &[&str]) -> String {
    d.write("s.xml", xml.as_bytes());
    let mut args = RENDER.to_vec();
    args.extend_from_slice(extra);
    refused(d, &args, needles)
}

#[test]
fn textures_and_environment_maps_with_nan_infinite_or_negative_texels_are_refused() {
    let d = TempDir::new("texels");
    for (name, bad, what) in [
        ("nan.pfm", f32::NAN, "NaN"),
        ("inf.pfm", f32::INFINITY, "infinite"),
        ("neg.pfm", -0.25, "negative"),
    ] {
        d.write(name, pfm_with(bad));
        for xml in [textured(name), env_lit(name)] {
            scene_refused(&d, &xml, &[], &[name, "texel (1, 0)", what]);
        }
    }
    // The same files, healthy, render.
    d.write("ok.pfm", pfm_with(0.25));
    d.write("s.xml", textured("ok.pfm").as_bytes());
    ok(&d, &RENDER);
}

#[cfg(unix)]
#[test]
fn inputs_that_are_devices_fifos_or_directories_are_never_read() {
    let d = TempDir::new("devices");
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.png")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.exr")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.obj")).unwrap();
    fs::create_dir(d.join("dir.pfm")).unwrap();
    let fifo = Command::new("mkfifo")
        .arg(d.join("fifo.png"))
        .status()
        .is_ok_and(|s| s.success());
    let mut cases = vec![
        textured("zero.png"),
        env_lit("zero.exr"),
        textured("dir.pfm"),
        scene(
            r#"<emitter type="constant"/><shape type="obj"><string name="filename" value="zero.obj"/></shape>"#,
        ),
    ];
    if fifo {
        cases.push(textured("fifo.png"));
        cases.push(env_lit("fifo.png"));
    } else {
        eprintln!("skipping the FIFO cases: mkfifo failed");
    }
    for xml in cases {
        scene_refused(&d, &xml, &[], &["not a regular file"]);
    }
    // An include that is a device is not taken for a scene file.
    let include = scene(r#"<emitter type="constant"/><include filename="zero.png"/>"#);
    scene_refused(&d, &include, &[], &["zero.png"]);
}

#[test]
fn coordinates_that_cannot_give_a_finite_image_are_refused() {
    let d = TempDir::new("coords");
    // In a mesh file (object space) ...
    d.write("far.obj", b"v 0 0 0\nv 1e20 0 0\nv 0 1 0\nf 1 2 3\n");
    let mesh = scene(
        r#"<emitter type="constant"/><shape type="obj"><string name="filename" value="far.obj"/></shape>"#,
    );
    scene_refused(&d, &mesh, &[], &["far.obj", "beyond 1e18"]);
    d.write(
        "far.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0 -3e19 0\n1 0 0\n3 0 1 2\n",
    );
    let ply = scene(
        r#"<emitter type="constant"/><shape type="ply"><string name="filename" value="far.ply"/></shape>"#,
    );
    scene_refused(&d, &ply, &[], &["far.ply", "beyond 1e18"]);
    // ... and in world space, after a transform, naming the scene file.
    let scaled = scene(
        r#"<emitter type="constant"/><shape type="rectangle"><transform name="to_world"><scale value="1e19"/></transform></shape>"#,
    );
    scene_refused(&d, &scaled, &[], &["s.xml", "triangle"]);
    let camera = scene(r#"<emitter type="constant"/><shape type="rectangle"/>"#)
        .replace("origin=\"0,0,-5\"", "origin=\"0,0,-5e19\"");
    scene_refused(&d, &camera, &[], &["s.xml", "camera"]);
}

#[test]
fn malformed_ply_is_one_line_naming_the_file() {
    let d = TempDir::new("ply");
    let long = "x".repeat(100_000);
    d.write(
        "bad.ply",
        format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 {long}\n1 0 0\n0 1 0\n3 0 1 2\n"
        )
        .as_bytes(),
    );
    d.write(
        "bad-header.ply",
        b"ply\nformat ascii 1.0\nelement vertex\nend_header\n",
    );
    for f in ["bad.ply", "bad-header.ply"] {
        let xml = scene(&format!(
            r#"<emitter type="constant"/><shape type="ply"><string name="filename" value="{f}"/></shape>"#
        ));
        scene_refused(&d, &xml, &[], &[f, "PLY"]);
    }
}

#[test]
fn options_that_cannot_give_an_image_are_refused() {
    let d = TempDir::new("options");
    fn with<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        [&["render", "-r", "8x8", "-o", "out.pfm"][..], extra].concat()
    }
    // Today's abort on a 25 GB allocation: the memory check of -r.
    refused(
        &d,
        &with(&["--light-paths", "100000000"]),
        &["--light-paths", "too large", "MiB"],
    );
    refused(
        &d,
        &with(&["--light-paths", &(1u64 << 40).to_string()]),
        &["--light-paths", "too large"],
    );
    // A merging radius whose disc area overflows, in a scene of radius 1e17.
    d.write(
        "s.xml",
        scene(r#"<emitter type="constant"/><shape type="rectangle"><transform name="to_world"><scale value="1e17"/></transform></shape>"#)
            .as_bytes(),
    );
    refused(
        &d,
        &["render", "s.xml", "--radius-factor", "1e6", "-o", "out.pfm"],
        &["--radius-factor", "too large"],
    );
    // Long and multi-line values are cut and escaped.
    let long = "9".repeat(100_000);
    let err = refused(&d, &with(&["-i", &long]), &["-i", "(100000 bytes)"]);
    assert!(err.len() < 200, "{err}");
    refused(&d, &with(&["-a", "v\ncm"]), &["v\\ncm"]);
    refused(&d, &with(&["--seed", "1\n2"]), &["1\\n2"]);
    refused(
        &d,
        &["render", "-o", "no-such-dir/a\nb.pfm"],
        &["a\\nb.pfm"],
    );
    refused(
        &d,
        &["render", &format!("cornell:{long}")],
        &["(100000 bytes)"],
    );
}

#[cfg(unix)]
#[test]
fn an_output_that_is_a_symbolic_link_is_written_through_to_its_target() {
    let d = TempDir::new("symlink");
    fs::create_dir(d.join("images")).unwrap();
    d.write("images/target.pfm", b"old");
    std::os::unix::fs::symlink("images/target.pfm", d.join("link.pfm")).unwrap();
    // A dangling link: its target is created.
    std::os::unix::fs::symlink("images/new.pfm", d.join("dangling.pfm")).unwrap();
    for link in ["link.pfm", "dangling.pfm"] {
        ok(&d, &["render", "-r", "4x4", "-a", "el", "-o", link]);
        let meta = fs::symlink_metadata(d.join(link)).unwrap();
        assert!(
            meta.file_type().is_symlink(),
            "{link}: the link was replaced"
        );
    }
    for target in ["images/target.pfm", "images/new.pfm"] {
        let img = weld::image_io::read_image(&d.join(target)).unwrap();
        assert_eq!((img.width, img.height), (4, 4), "{target}");
    }
    // Nothing else is left behind (no temporary file beside the link or the target).
    assert_eq!(entries(&d.join("images")), ["new.pfm", "target.pfm"]);
    assert_eq!(d.entries().len(), 3);
    // A cycle of links is an error, not a hang.
    std::os::unix::fs::symlink("b.pfm", d.join("a.pfm")).unwrap();
    std::os::unix::fs::symlink("a.pfm", d.join("b.pfm")).unwrap();
    refused(
        &d,
        &["render", "-r", "4x4", "-o", "a.pfm"],
        &["a.pfm", "symbolic links"],
    );
}
