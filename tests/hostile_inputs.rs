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

/// Renders `s.xml` (from `xml`), which must be refused; besides `refused`'s checks, no
/// warning may come before the error (a warning for the same cause would mislead).
fn scene_refused_alone(d: &TempDir, xml: &str, needles: &[&str]) -> String {
    d.write("s.xml", xml.as_bytes());
    let out = run(d, &RENDER);
    assert!(
        !out.stderr.contains("weld: warning: "),
        "a warning before the refusal: {}",
        out.stderr
    );
    refused(d, &RENDER, needles)
}

/// A point light and `shape`.
fn lit(shape: &str) -> String {
    scene(&format!(
        r#"<emitter type="point"><point name="position" x="0" y="0" z="-3"/></emitter>
{shape}"#
    ))
}

/// Each radiometric quantity, BSDF parameter and transform of a scene file, given as
/// `VALUE`: 1e39 (finite in f64, infinite in f32) is refused exactly as `inf` is.
#[test]
fn values_beyond_single_precision_are_refused_like_infinite_ones() {
    let d = TempDir::new("single");
    d.write("ok.pfm", pfm_with(0.25));
    let cases = [
        r#"<emitter type="point"><rgb name="intensity" value="VALUE"/></emitter><shape type="rectangle"/>"#,
        r#"<emitter type="point"><float name="intensity" value="VALUE"/></emitter><shape type="rectangle"/>"#,
        r#"<emitter type="spot"><spectrum name="intensity" value="VALUE"/></emitter><shape type="rectangle"/>"#,
        r#"<emitter type="directional"><rgb name="irradiance" value="1, VALUE, 1"/></emitter><shape type="rectangle"/>"#,
        r#"<emitter type="constant"><rgb name="radiance" value="VALUE"/></emitter><shape type="rectangle"/>"#,
        r#"<shape type="rectangle"><emitter type="area"><rgb name="radiance" value="VALUE"/></emitter></shape>"#,
        r#"<emitter type="envmap"><string name="filename" value="ok.pfm"/><float name="scale" value="VALUE"/></emitter><shape type="rectangle"/>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><bsdf type="dielectric"><float name="int_ior" value="VALUE"/></bsdf></shape>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><bsdf type="roughconductor"><float name="alpha" value="VALUE"/></bsdf></shape>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><bsdf type="roughconductor"><rgb name="eta" value="VALUE"/><rgb name="k" value="1"/></bsdf></shape>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><bsdf type="phong"><float name="exponent" value="VALUE"/></bsdf></shape>"#,
        r#"<emitter type="constant"/><shape type="sphere"><float name="radius" value="VALUE"/></shape>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><transform name="to_world"><scale value="VALUE"/></transform></shape>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><transform name="to_world"><translate y="VALUE"/></transform></shape>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><transform name="to_world"><matrix value="1 0 0 0 0 1 0 0 0 0 1 VALUE 0 0 0 1"/></transform></shape>"#,
        r#"<emitter type="constant"/><shape type="rectangle"><transform name="to_world"><rotate y="1" angle="VALUE"/></transform></shape>"#,
    ];
    for case in cases {
        let inf = scene_refused(&d, &scene(&case.replace("VALUE", "inf")), &[], &["s.xml"]);
        let big = scene_refused(&d, &scene(&case.replace("VALUE", "1e39")), &[], &["s.xml"]);
        assert_eq!(big.replace("1e39", "inf"), inf, "{case}");
    }
    // Products of values that each fit: refused, naming what overflows.
    for (body, needle) in [
        (
            r#"<emitter type="constant"/><shape type="rectangle"><transform name="to_world"><scale value="1e30"/><scale value="1e30"/></transform></shape>"#,
            "single precision",
        ),
        (
            r#"<emitter type="constant"><rgb name="radiance" value="3e38"/></emitter><emitter type="constant"><rgb name="radiance" value="3e38"/></emitter><shape type="rectangle"/>"#,
            "single precision",
        ),
        (
            r#"<emitter type="constant"/><shape type="rectangle"><bsdf type="dielectric"><float name="int_ior" value="3e38"/><float name="ext_ior" value="1e-30"/></bsdf></shape>"#,
            "index of refraction",
        ),
        (
            r#"<emitter type="point"><spectrum name="intensity" value="3e38"/></emitter><shape type="rectangle"/>"#,
            "single precision",
        ),
    ] {
        scene_refused(&d, &scene(body), &[], &["s.xml", needle]);
    }
}

/// A 1 x 1 colour PFM holding `v` in every channel.
fn pfm_of(v: f32) -> Vec<u8> {
    let mut b = b"PF\n1 1\n-1.0\n".to_vec();
    for _ in 0..3 {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

#[test]
fn environment_maps_whose_texels_times_their_scale_overflow_or_whose_scale_is_negative_are_refused()
{
    let d = TempDir::new("envscale");
    d.write("big.pfm", pfm_of(3e38));
    d.write("mid.pfm", pfm_of(1e38));
    let env = |file: &str, scale: &str| {
        scene(&format!(
            r#"<emitter type="envmap"><string name="filename" value="{file}"/><float name="scale" value="{scale}"/></emitter>
<shape type="rectangle"/>"#
        ))
    };
    // A texel times the scale, and the sum of a texel's channels (the map's integral).
    for (file, scale) in [("big.pfm", "2"), ("mid.pfm", "10"), ("big.pfm", "1")] {
        scene_refused(
            &d,
            &env(file, scale),
            &[],
            &["s.xml", file, "texel (0, 0)", "single precision"],
        );
    }
    for scale in ["-1", "-1e-3", "-inf"] {
        scene_refused(&d, &env("mid.pfm", scale), &[], &["s.xml"]);
    }
    scene_refused(&d, &env("mid.pfm", "-1"), &[], &["scale", "negative"]);
    // Texels in range whose map's power overflows (1e38 over the scene's sphere) are
    // refused for that; a bright map within range, and a zero scale, render.
    scene_refused(
        &d,
        &env("mid.pfm", "1"),
        &[],
        &["s.xml", "power", "environment map"],
    );
    d.write("low.pfm", pfm_of(1e30));
    d.write("s.xml", env("low.pfm", "1").as_bytes());
    ok(&d, &RENDER);
    d.write("s.xml", env("mid.pfm", "0").as_bytes());
    ok(
        &d,
        &["render", "s.xml", "-a", "pt", "-i", "1", "-o", "zero.pfm"],
    );
}

/// Every path a coordinate can take into world space: refused beyond 1e18 at the
/// element, and never as a shape that silently vanishes with a "degenerate triangles"
/// warning.
#[test]
fn coordinates_beyond_1e18_are_refused_on_every_path() {
    let d = TempDir::new("far");
    d.write(
        "unit.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0 1 0\n1 0 0\n3 0 1 2\n",
    );
    let shape = |ty: &str, transform: &str| {
        let file = if ty == "ply" {
            r#"<string name="filename" value="unit.ply"/>"#
        } else {
            ""
        };
        format!(
            r#"<shape type="{ty}">{file}<transform name="to_world">{transform}</transform></shape>"#
        )
    };
    let transforms = [
        r#"<translate x="1e19"/>"#,
        r#"<translate value="0 -2e18 0"/>"#,
        r#"<scale value="1e19"/>"#,
        r#"<scale value="1e9"/><scale value="1e10"/>"#,
        r#"<matrix value="1 0 0 1e19 0 1 0 0 0 0 1 0 0 0 0 1"/>"#,
        r#"<matrix value="1e19 0 0 0 1 0 0 0 1"/>"#,
        r#"<lookat origin="1e19, 0, 0" target="0, 0, 0"/>"#,
        r#"<lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/><translate z="-5e18"/>"#,
    ];
    for ty in ["rectangle", "cube", "sphere", "disk", "ply"] {
        for t in transforms {
            let xml = scene(&format!(r#"<emitter type="constant"/>{}"#, shape(ty, t)));
            scene_refused_alone(&d, &xml, &["s.xml:6:", "beyond 1e18"]);
        }
    }
    // A sphere's centre and radius, a light's position.
    for body in [
        r#"<emitter type="constant"/><shape type="sphere"><float name="radius" value="2e18"/></shape>"#,
        r#"<emitter type="constant"/><shape type="sphere"><point name="center" x="0" y="1e19" z="0"/></shape>"#,
        r#"<emitter type="point"><point name="position" x="0" y="0" z="2e18"/></emitter><shape type="rectangle"/>"#,
        r#"<emitter type="spot"><transform name="to_world"><translate x="1e19"/></transform></emitter><shape type="rectangle"/>"#,
    ] {
        scene_refused_alone(&d, &scene(body), &["s.xml:6:", "beyond 1e18"]);
    }
    // The camera's lookat.
    let camera =
        lit(r#"<shape type="rectangle"/>"#).replace("origin=\"0,0,-5\"", "origin=\"0,0,-1e19\"");
    scene_refused_alone(&d, &camera, &["s.xml:3:", "camera", "beyond 1e18"]);
}

/// An emitter too small for single precision is refused with that cause, not warned
/// about as something else first and then refused for having no emitter.
#[test]
fn emitters_too_small_for_single_precision_are_refused_with_their_cause() {
    let d = TempDir::new("tiny");
    for body in [
        r#"<shape type="sphere"><float name="radius" value="1e-30"/><emitter type="area"/></shape>"#,
        r#"<shape type="sphere"><transform name="to_world"><scale value="1e-25"/></transform><emitter type="area"/></shape>"#,
        r#"<shape type="disk"><transform name="to_world"><scale value="1e-30"/></transform><emitter type="area"/></shape>"#,
    ] {
        scene_refused_alone(
            &d,
            &scene(body),
            &["s.xml:6:", "too small for single precision"],
        );
    }
    let flat = scene(
        r#"<shape type="rectangle"><transform name="to_world"><scale value="1e-30"/></transform><emitter type="area"/></shape>"#,
    );
    scene_refused_alone(&d, &flat, &["s.xml:6:", "degenerate", "cannot emit"]);
    // A tiny sphere that does not emit is skipped, with a warning that says why.
    d.write(
        "s.xml",
        lit(r#"<shape type="sphere"><float name="radius" value="1e-30"/></shape>"#).as_bytes(),
    );
    let out = ok(&d, &RENDER);
    assert!(
        out.stderr.contains("too small for single precision"),
        "{}",
        out.stderr
    );
    assert!(!out.stderr.contains("non-uniform"), "{}", out.stderr);
}

/// An emitter whose every value fits f32 but whose power (what light selection weighs
/// it by, and what a light path starts with) does not is refused, for each kind of
/// emitter, rather than rendered black or infinite.
#[test]
fn emitters_whose_power_overflows_single_precision_are_refused() {
    let d = TempDir::new("power");
    for body in [
        r#"<emitter type="point"><point name="position" x="0" y="0" z="-3"/><rgb name="intensity" value="3e38"/></emitter><shape type="rectangle"/>"#,
        r#"<emitter type="spot"><transform name="to_world"><lookat origin="0,0,-3" target="0,0,0"/></transform><float name="cutoff_angle" value="90"/><rgb name="intensity" value="3e38"/></emitter><shape type="rectangle"/>"#,
        r#"<shape type="rectangle"><transform name="to_world"><scale value="1e3"/></transform><emitter type="area"><rgb name="radiance" value="3e38"/></emitter></shape>"#,
        r#"<emitter type="constant"><rgb name="radiance" value="1e38"/></emitter><shape type="rectangle"/>"#,
    ] {
        scene_refused_alone(&d, &scene(body), &["power", "overflows single precision"]);
    }
}

/// Mitsuba 3 refuses a plugin of unknown type wherever it stands: also an object at the
/// top of the file that nothing references, and one inside an include.
#[test]
fn unknown_plugins_are_errors_at_their_line() {
    let d = TempDir::new("plugins");
    for body in [
        r#"<bsdf type="no_such" id="x"/>"#,
        r#"<texture type="no_such" id="t"/>"#,
        r#"<bsdf type="diffuse" id="x"><texture type="no_such" name="reflectance"/></bsdf>"#,
        r#"<shape type="rectangle"><bsdf type="twosided"><bsdf type="no_such"/></bsdf></shape>"#,
        r#"<emitter type="no_such"/>"#,
        r#"<shape type="no_such"/>"#,
    ] {
        let xml = lit(&format!("<shape type=\"rectangle\"/>\n{body}"));
        scene_refused(&d, &xml, &[], &["s.xml:8:", "unknown", "'no_such'"]);
    }
    d.write(
        "inc.xml",
        "<scene version=\"3.0.0\">\n\n<bsdf type=\"no_such\" id=\"y\"/>\n</scene>\n",
    );
    let xml = lit(r#"<shape type="rectangle"/><include filename="inc.xml"/>"#);
    scene_refused(&d, &xml, &[], &["inc.xml:3:", "'no_such'"]);
    // A known plugin that nothing references still loads, and so does any integrator.
    let xml = lit(
        r#"<shape type="rectangle"/><bsdf type="roughplastic" id="unused"/><integrator type="guided_path"/>"#,
    );
    d.write("s.xml", xml.as_bytes());
    ok(&d, &RENDER);
}

#[test]
fn includes_and_textures_that_are_directories_say_so() {
    let d = TempDir::new("dirs");
    for dir in ["sub", "tex.png", "env.exr", "plain"] {
        fs::create_dir(d.join(dir)).unwrap();
    }
    let include = lit(r#"<shape type="rectangle"/><include filename="sub"/>"#);
    let err = scene_refused(&d, &include, &[], &["s.xml:7:", "sub", "is a directory"]);
    assert!(!err.contains("not found"), "{err}");
    for xml in [
        textured("tex.png"),
        textured("plain"),
        env_lit("env.exr"),
        env_lit("plain"),
    ] {
        let err = scene_refused(&d, &xml, &[], &["is a directory"]);
        assert!(
            !err.contains("not found") && !err.contains("format"),
            "{err}"
        );
    }
}

/// A file that is not what its name says is named by its kind; its bytes never reach
/// the terminal (they may be anything: another format, a secret, control characters).
#[test]
fn the_content_of_a_file_that_is_not_what_it_claims_is_not_echoed() {
    let d = TempDir::new("magic");
    let secret = b"SECRET-0123456789abcdefghijklmnopqrstuvwxyz-SECRET\n".repeat(3);
    let mut binary = b"\x1b[31mXY".to_vec();
    binary.extend((0..64u8).map(|i| i.wrapping_mul(37)));
    for (name, bytes) in [
        ("a.pfm", secret.clone()),
        ("b.pfm", binary.clone()),
        ("c.pfm", b"P6\n1 1\n255\n\0\0\0".to_vec()),
        ("d.pfm", b"PF\nSECRETSECRETSECRETSECRET 1\n-1\n".to_vec()),
        ("e.ply", secret.clone()),
        ("f.ply", binary.clone()),
    ] {
        d.write(name, &bytes);
        let xmls = if name.ends_with(".ply") {
            vec![lit(&format!(
                r#"<shape type="ply"><string name="filename" value="{name}"/></shape>"#
            ))]
        } else {
            vec![textured(name), env_lit(name)]
        };
        for xml in xmls {
            let err = scene_refused(&d, &xml, &[], &[name]);
            assert!(!err.contains("SECRET"), "{name}: {err}");
            assert!(!err.contains("XY") && !err.contains("P6"), "{name}: {err}");
            assert!(
                err.trim_end().chars().all(|c| !c.is_control()),
                "{name}: {err:?}"
            );
        }
    }
    let err = scene_refused(&d, &textured("a.pfm"), &[], &["not a PFM file", "text"]);
    assert!(err.len() < 300, "{err}");
    scene_refused(&d, &textured("c.pfm"), &[], &["not a PFM file", "Netpbm"]);
    scene_refused(&d, &env_lit("b.pfm"), &[], &["not a PFM file", "binary"]);
}

/// Loading is linear in the size of the scene file: 20,000 shapes, each with a
/// transform (and in the second file, each with its own `<default>`, BSDF and `<ref>`),
/// load and render in a few seconds (quadratic loading would take minutes).
#[test]
fn scene_files_load_in_time_linear_in_their_size() {
    let d = TempDir::new("linear");
    let n = 20_000;
    let mut plain = String::new();
    let mut named = String::new();
    for i in 0..n {
        plain.push_str(&format!(
            "<shape type=\"sphere\"><float name=\"radius\" value=\"0.1\"/><transform name=\"to_world\"><translate x=\"{i}\"/></transform></shape>\n"
        ));
        named.push_str(&format!(
            "<default name=\"x{i}\" value=\"{i}\"/><bsdf type=\"diffuse\" id=\"b{i}\"/>\n"
        ));
    }
    for i in 0..n {
        named.push_str(&format!(
            "<shape type=\"rectangle\"><ref id=\"b{i}\"/><transform name=\"to_world\"><translate x=\"$x{i}\"/></transform></shape>\n"
        ));
    }
    for body in [plain, named] {
        d.write("s.xml", lit(&body).as_bytes());
        let t = Instant::now();
        ok(
            &d,
            &[
                "render", "s.xml", "-a", "pt", "-i", "1", "-r", "4x4", "-o", "out.pfm",
            ],
        );
        let took = t.elapsed();
        assert!(took < Duration::from_secs(20), "{n} shapes took {took:?}");
    }
}
