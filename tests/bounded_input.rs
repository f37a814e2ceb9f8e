//! Bad scene and mesh input fails fast and in bounded memory: sizes claimed by headers,
//! huge indices, deep nesting and exponential expansion (entities, parameters, includes)
//! are errors, never a panic, a hang or an allocation out of proportion to the input.
//!
//! The recording allocator ([`support::alloc`]) notes the largest single allocation
//! request of the current thread, so each case can state how much memory it may ask for
//! at once (the input is a few hundred bytes; a loader that trusted a header would ask
//! for gigabytes).

mod support;

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use support::alloc::{largest_allocation, Recording};
use support::TempDir;

use weld::scene::mesh;
use weld::scene::mitsuba::{self, FileOptions};

#[global_allocator]
static ALLOCATOR: Recording = Recording;

/// Runs `f` on this thread and returns its result, the largest single allocation it asked
/// for, and how long it took.
fn measured<T>(f: impl FnOnce() -> T) -> (T, usize, Duration) {
    let t = Instant::now();
    let (r, largest) = largest_allocation(f);
    (r, largest, t.elapsed())
}

/// At most this much at once for inputs of a few hundred bytes (or a few files of them).
const SMALL: usize = 4 << 20;

fn assert_bounded<T: std::fmt::Debug>(
    label: &str,
    f: impl FnOnce() -> Result<T, String>,
) -> String {
    assert_bounded_by(label, SMALL, f)
}

/// As [`assert_bounded`], with at most `limit` bytes at once.
fn assert_bounded_by<T: std::fmt::Debug>(
    label: &str,
    limit: usize,
    f: impl FnOnce() -> Result<T, String>,
) -> String {
    let (r, largest, elapsed) = measured(f);
    assert!(
        largest <= limit,
        "{label}: allocated {largest} bytes at once"
    );
    assert!(
        elapsed < Duration::from_secs(2),
        "{label}: took {elapsed:?}"
    );
    match r {
        Ok(v) => panic!("{label}: expected an error, got {v:?}"),
        Err(e) => e,
    }
}

fn ply(format: &str, vertices: &str, faces: &str, list: &str, body: &[u8]) -> Vec<u8> {
    let mut v = format!(
        "ply\nformat {format} 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\nelement face {faces}\nproperty list {list} vertex_indices\nend_header\n"
    )
    .into_bytes();
    v.extend_from_slice(body);
    v
}

#[test]
fn ply_headers_claiming_huge_counts_do_not_allocate_them() {
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        for count in ["2147483648", "4294967295", "18446744073709551615"] {
            let bytes = ply(format, count, "0", "uchar int", b"0 0 0\n");
            assert_bounded(&format!("{format} {count} vertices"), || {
                mesh::parse_ply(&bytes)
            });
            let bytes = ply(format, "3", count, "uchar int", b"0 0 0\n1 0 0\n0 1 0\n");
            assert_bounded(&format!("{format} {count} faces"), || {
                mesh::parse_ply(&bytes)
            });
        }
    }
}

#[test]
fn ply_face_lists_claiming_huge_lengths_do_not_allocate_them() {
    // ASCII: a face that claims 2^32 - 1 indices
    let bytes = ply(
        "ascii",
        "3",
        "1",
        "uint int",
        b"0 0 0\n1 0 0\n0 1 0\n4294967295 0 1 2\n",
    );
    assert_bounded("ascii list", || mesh::parse_ply(&bytes));
    // binary: the same claim in the list's length field
    let mut body = Vec::new();
    for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        body.extend_from_slice(&x.to_le_bytes());
    }
    body.extend_from_slice(&u32::MAX.to_le_bytes());
    for i in [0i32, 1, 2] {
        body.extend_from_slice(&i.to_le_bytes());
    }
    let bytes = ply("binary_little_endian", "3", "1", "uint int", &body);
    assert_bounded("binary list", || mesh::parse_ply(&bytes));
}

#[test]
fn obj_faces_with_huge_indices_are_errors() {
    let base = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for face in [
        "f 1 2 2147483647",
        "f 1 2 2147483648",
        "f 1 2 4294967296",
        "f 1 2 99999999999999999999",
        "f -2147483648 1 2",
        "f -9223372036854775808 1 2",
        "f 1/2147483647 2 3",
        "f 1//4294967295 2 3",
        "f 1 2 3 4",
    ] {
        let text = format!("{base}{face}\n");
        let e = assert_bounded(face, || mesh::parse_obj(text.as_bytes()));
        assert!(e.contains("line 4"), "{face}: {e}");
    }
    // many faces referring to the last vertex are fine, and proportionate
    let text = format!("{base}{}", "f 1 2 -1\n".repeat(1000));
    let (r, largest, _) = measured(|| mesh::parse_obj(text.as_bytes()));
    assert_eq!(r.unwrap().triangles.len(), 1000);
    assert!(largest <= SMALL);
}

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

fn load_str(text: &str, path: &Path) -> Result<mitsuba::SceneFile, String> {
    mitsuba::load_str(text, path, &quiet()).map_err(|e| e.to_string())
}

#[test]
fn exponential_xml_expansion_is_bounded() {
    let inline = Path::new("inline.xml");
    // "billion laughs": nested entities
    let mut dtd = String::from("<!DOCTYPE scene [<!ENTITY l0 \"lol\">");
    for i in 1..12 {
        let prev = format!("&l{};", i - 1);
        dtd += &format!("<!ENTITY l{i} \"{}\">", prev.repeat(10));
    }
    dtd += "]>";
    let text =
        format!("{dtd}<scene version=\"3.0.0\"><string name=\"x\" value=\"&l11;\"/></scene>");
    assert_bounded("entities", || load_str(&text, inline));
    // deep element nesting: an error, not a stack overflow
    let depth = 100_000;
    let text = format!(
        "<scene version=\"3.0.0\">{}{}</scene>",
        "<bsdf type=\"twosided\">".repeat(depth),
        "</bsdf>".repeat(depth)
    );
    // (the input is 2.6 MB: the XML tree may take a few times that)
    let e = assert_bounded_by("nesting", 8 * text.len(), || load_str(&text, inline));
    assert!(e.contains("inline.xml:"), "{e}");
    // defaults that double the previous one: 8 * 2^39 bytes if nothing stopped them
    let mut defaults = String::from("<default name=\"p0\" value=\"xxxxxxxx\"/>");
    for i in 1..40 {
        defaults += &format!("<default name=\"p{i}\" value=\"$p{0}$p{0}\"/>", i - 1);
    }
    let text = format!(
        "<scene version=\"3.0.0\">{defaults}<integer name=\"spp\" value=\"$p39\"/></scene>"
    );
    let e = assert_bounded_by("parameters", 2 * (64 << 20), || load_str(&text, inline));
    assert!(e.contains("substitution"), "{e}");
}

#[test]
fn include_bombs_and_cycles_are_bounded() {
    let d = TempDir::new("includes");
    // each file includes the next one four times: 4^16 expansions if nothing stopped it
    let levels = 16;
    for i in 0..levels {
        let body = if i + 1 < levels {
            format!("<include filename=\"f{}.xml\"/>", i + 1).repeat(4)
        } else {
            "<shape type=\"sphere\"/><shape type=\"sphere\"/>".to_string()
        };
        fs::write(
            d.join(format!("f{i}.xml")),
            format!("<scene version=\"3.0.0\">{body}</scene>"),
        )
        .unwrap();
    }
    let top = d.join("top.xml");
    let t = Instant::now();
    let text = "<scene version=\"3.0.0\"><include filename=\"f0.xml\"/></scene>";
    let (r, largest, elapsed) = measured(|| load_str(text, &top));
    assert!(
        elapsed < Duration::from_secs(2),
        "include bomb took {elapsed:?}"
    );
    assert!(largest <= SMALL, "include bomb: {largest} bytes at once");
    let e = r.expect_err("an include bomb must be refused");
    assert!(
        e.contains(".xml:") && e.contains("includes expanded"),
        "{e}"
    );
    // a cycle through three files
    for (a, b) in [("c0", "c1"), ("c1", "c2"), ("c2", "c0")] {
        fs::write(
            d.join(format!("{a}.xml")),
            format!("<scene version=\"3.0.0\"><include filename=\"{b}.xml\"/></scene>"),
        )
        .unwrap();
    }
    let e = assert_bounded("cycle", || {
        mitsuba::load(&d.join("c0.xml"), &quiet()).map_err(|e| e.to_string())
    });
    assert!(e.contains("cycle"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(4));
}
