//! Mitsuba's `serialized` meshes on files written here: several shapes and `shape_index`,
//! version 3 and 4 headers, f32 and f64 reals, normals, texture coordinates and colours
//! present or not, the face-normals flag, through the reader and through a scene file
//! (`to_world`, `face_normals`, `flip_normals`); and hostile files (bad headers and
//! dictionaries, counts no data can back, zip bombs, bad indices, non-finite values), each
//! a one-line error naming what is wrong, in bounded memory.

mod support;

use std::fs;
use std::io::Write;
use std::path::Path;

use support::alloc::{largest_allocation, Recording};
use support::TempDir;

use weld::geometry::{Shape, SurfaceAttributes};
use weld::math::{Vec2, Vec3};
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::serialized::{
    parse_serialized, DOUBLE_PRECISION, FACE_NORMALS, FORMAT_ID, HAS_COLORS, HAS_NORMALS,
    HAS_TEXCOORDS, SINGLE_PRECISION,
};

// The largest single allocation of this thread, to bound what hostile files ask for.
#[global_allocator]
static ALLOCATOR: Recording = Recording;

/// The error of parsing `bytes` (which must fail), checked to be one line and to have
/// asked for at most 1 MiB at once.
fn bounded_error(bytes: &[u8], index: u32) -> String {
    let (r, largest) = largest_allocation(|| parse_serialized(bytes, index));
    let e = match r {
        Ok(s) => panic!(
            "expected an error, read {} triangles",
            s.mesh.triangles.len()
        ),
        Err(e) => e,
    };
    assert!(!e.contains('\n'), "{e}");
    assert!(largest <= 1 << 20, "{e}: asked for {largest} bytes at once");
    e
}

/// One shape to write.
#[derive(Clone)]
struct Spec {
    name: &'static str,
    positions: Vec<[f64; 3]>,
    normals: Option<Vec<[f64; 3]>>,
    uvs: Option<Vec<[f64; 2]>>,
    colors: Option<Vec<[f64; 3]>>,
    triangles: Vec<[u32; 3]>,
    face_normals: bool,
}

/// A quad in the plane z = `z`, two triangles, normals +z.
fn quad(name: &'static str, z: f64) -> Spec {
    Spec {
        name,
        positions: vec![[0., 0., z], [1., 0., z], [1., 1., z], [0., 1., z]],
        normals: Some(vec![[0., 0., 1.]; 4]),
        uvs: Some(vec![[0., 0.], [1., 0.], [1., 1.], [0., 1.]]),
        colors: None,
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        face_normals: false,
    }
}

fn triangle(name: &'static str) -> Spec {
    Spec {
        name,
        positions: vec![[0., 0., 0.], [2., 0., 0.], [0., 2., 0.]],
        normals: None,
        uvs: None,
        colors: None,
        triangles: vec![[0, 1, 2]],
        face_normals: false,
    }
}

fn zlib(raw: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(raw).unwrap();
    z.finish().unwrap()
}

/// The decompressed payload of one shape.
fn payload(s: &Spec, version: u16, double: bool) -> Vec<u8> {
    let mut flags = if double {
        DOUBLE_PRECISION
    } else {
        SINGLE_PRECISION
    };
    flags |= s.normals.as_ref().map_or(0, |_| HAS_NORMALS);
    flags |= s.uvs.as_ref().map_or(0, |_| HAS_TEXCOORDS);
    flags |= s.colors.as_ref().map_or(0, |_| HAS_COLORS);
    flags |= if s.face_normals { FACE_NORMALS } else { 0 };
    let mut raw = Vec::new();
    raw.extend_from_slice(&flags.to_le_bytes());
    if version == 4 {
        raw.extend_from_slice(s.name.as_bytes());
        raw.push(0);
    }
    raw.extend_from_slice(&(s.positions.len() as u64).to_le_bytes());
    raw.extend_from_slice(&(s.triangles.len() as u64).to_le_bytes());
    let real = |raw: &mut Vec<u8>, x: f64| {
        if double {
            raw.extend_from_slice(&x.to_le_bytes())
        } else {
            raw.extend_from_slice(&(x as f32).to_le_bytes())
        }
    };
    for p in &s.positions {
        p.iter().for_each(|&x| real(&mut raw, x));
    }
    for n in s.normals.iter().flatten() {
        n.iter().for_each(|&x| real(&mut raw, x));
    }
    for t in s.uvs.iter().flatten() {
        t.iter().for_each(|&x| real(&mut raw, x));
    }
    for c in s.colors.iter().flatten() {
        c.iter().for_each(|&x| real(&mut raw, x));
    }
    for t in &s.triangles {
        t.iter()
            .for_each(|i| raw.extend_from_slice(&i.to_le_bytes()));
    }
    raw
}

fn shape_header(version: u16) -> Vec<u8> {
    let mut h = FORMAT_ID.to_le_bytes().to_vec();
    h.extend_from_slice(&version.to_le_bytes());
    h
}

/// A serialized file of the compressed shape streams `streams` with its dictionary.
fn file_of(streams: &[Vec<u8>], version: u16) -> Vec<u8> {
    let mut f = Vec::new();
    let mut offsets = Vec::new();
    for z in streams {
        offsets.push(f.len() as u64);
        f.extend_from_slice(&shape_header(version));
        f.extend_from_slice(z);
    }
    for o in offsets {
        if version == 4 {
            f.extend_from_slice(&o.to_le_bytes());
        } else {
            f.extend_from_slice(&(o as u32).to_le_bytes());
        }
    }
    f.extend_from_slice(&(streams.len() as u32).to_le_bytes());
    f
}

fn write_file(shapes: &[Spec], version: u16, double: bool) -> Vec<u8> {
    let streams: Vec<Vec<u8>> = shapes
        .iter()
        .map(|s| zlib(&payload(s, version, double)))
        .collect();
    file_of(&streams, version)
}

fn v3(p: [f64; 3]) -> Vec3 {
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

#[test]
fn every_shape_of_a_file_in_both_versions_and_precisions() {
    let mut a = quad("first", 0.0);
    a.colors = Some(vec![[0.5, 0.25, 1.0]; 4]);
    let b = triangle("second");
    let mut c = quad("third", 3.0);
    c.normals = None;
    c.uvs = None;
    c.positions[2] = [1.0 / 3.0, 0.1, 3.0];
    let shapes = [a, b, c];
    for version in [3u16, 4] {
        for double in [false, true] {
            let bytes = write_file(&shapes, version, double);
            for (i, s) in shapes.iter().enumerate() {
                let r = parse_serialized(&bytes, i as u32).unwrap();
                let what = format!("version {version}, double {double}, shape {i}");
                assert_eq!(r.name, if version == 4 { s.name } else { "" }, "{what}");
                let want: Vec<Vec3> = s.positions.iter().map(|&p| v3(p)).collect();
                assert_eq!(r.mesh.positions, want, "{what}");
                assert_eq!(r.mesh.triangles, s.triangles, "{what}");
                assert_eq!(
                    r.mesh.normals,
                    s.normals
                        .as_ref()
                        .map(|n| n.iter().map(|&p| v3(p)).collect()),
                    "{what}"
                );
                assert_eq!(
                    r.mesh.uvs,
                    s.uvs.as_ref().map(|t| t
                        .iter()
                        .map(|t| Vec2::new(t[0] as f32, t[1] as f32))
                        .collect()),
                    "{what}"
                );
                assert!(!r.face_normals);
            }
            let e = bounded_error(&bytes, 3);
            assert!(e.contains("shape_index 3 is out of range"), "{e}");
            assert!(e.contains("3 shapes"), "{e}");
        }
    }
}

/// f64 values are rounded to f32 once (not through an f32 file).
#[test]
fn double_precision_keeps_the_nearest_f32() {
    let mut s = triangle("d");
    s.positions[1] = [1.0 + 1e-12, 0.0, 0.0];
    s.positions[2] = [0.0, 0.1, 0.0];
    let r = parse_serialized(&write_file(&[s], 4, true), 0).unwrap();
    assert_eq!(r.mesh.positions[2].y, 0.1f32);
    assert_eq!(r.mesh.positions[1].x, 1.0f32);
}

#[test]
fn the_face_normals_flag_drops_the_vertex_normals() {
    let mut s = quad("flat", 0.0);
    s.face_normals = true;
    let r = parse_serialized(&write_file(&[s], 4, false), 0).unwrap();
    assert!(r.face_normals);
    assert!(r.mesh.normals.is_none());
    assert!(r.mesh.uvs.is_some());
}

fn scene_with(shape: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <emitter type="point"><point name="position" x="0" y="0" z="5"/></emitter>
    {shape}
</scene>"#
    )
}

fn load(dir: &TempDir, text: &str) -> Result<mitsuba::SceneFile, String> {
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    mitsuba::load_str(text, &dir.join("scene.xml"), &opts).map_err(|e| e.to_string())
}

fn triangles(f: &mitsuba::SceneFile) -> Vec<[Vec3; 3]> {
    f.primitives
        .iter()
        .map(|p| match p.shape {
            Shape::Triangle { a, b, c } => [a, b, c],
            _ => panic!("not a triangle"),
        })
        .collect()
}

#[test]
fn scene_files_pick_a_shape_and_place_it() {
    let dir = TempDir::new("scene");
    dir.write(
        "two.serialized",
        write_file(&[quad("a", 0.0), triangle("b")], 4, false),
    );
    // shape_index 1 with a translation.
    let f = load(
        &dir,
        &scene_with(
            r#"<shape type="serialized">
        <string name="filename" value="two.serialized"/>
        <integer name="shape_index" value="1"/>
        <transform name="to_world"><translate x="10"/></transform>
    </shape>"#,
        ),
    )
    .unwrap();
    assert!(
        f.warnings.iter().all(|w| w.contains("no <sensor>")),
        "{:?}",
        f.warnings
    );
    let t = triangles(&f);
    assert_eq!(t.len(), 1);
    assert_eq!(t[0][0], Vec3::new(10.0, 0.0, 0.0));
    assert_eq!(t[0][1], Vec3::new(12.0, 0.0, 0.0));
    // The default index is 0: the quad, with its normals as shading normals.
    let f = load(
        &dir,
        &scene_with(
            r#"<shape type="serialized"><string name="filename" value="two.serialized"/></shape>"#,
        ),
    )
    .unwrap();
    assert_eq!(triangles(&f).len(), 2);
    assert!(f.attributes.iter().all(|a| matches!(
        a,
        SurfaceAttributes::Triangle {
            normals: Some(_),
            uvs: Some(_)
        }
    )));
    // face_normals drops them; flip_normals turns the winding round.
    let f = load(
        &dir,
        &scene_with(
            r#"<shape type="serialized"><string name="filename" value="two.serialized"/>
            <boolean name="face_normals" value="true"/><boolean name="flip_normals" value="true"/></shape>"#,
        ),
    )
    .unwrap();
    for (tri, a) in triangles(&f).iter().zip(&f.attributes) {
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        assert!(n.z < 0.0, "{n}");
        assert!(matches!(
            a,
            SurfaceAttributes::Triangle { normals: None, .. }
        ));
    }
    // An index past the end, and a negative one, name the element and the file.
    for (index, needle) in [
        ("2", "shape_index 2 is out of range"),
        ("-1", "shape_index must be"),
    ] {
        let e = load(
            &dir,
            &scene_with(&format!(
                r#"<shape type="serialized"><string name="filename" value="two.serialized"/>
            <integer name="shape_index" value="{index}"/></shape>"#
            )),
        )
        .unwrap_err();
        assert!(e.contains(needle), "{e}");
        assert!(e.contains("scene.xml:"), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

#[test]
fn hostile_headers_and_dictionaries_are_errors() {
    let good = write_file(&[triangle("t")], 4, false);
    let mut bad_id = good.clone();
    bad_id[0] = 0x1D;
    assert!(bounded_error(&bad_id, 0).contains("format identifier"));
    let mut bad_version = good.clone();
    bad_version[2] = 5;
    assert!(bounded_error(&bad_version, 0).contains("version 5"));
    assert!(bounded_error(&good[..3], 0).contains("truncated"));
    // A shape count that the file cannot hold.
    let mut count = good.clone();
    let n = count.len();
    count[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(bounded_error(&count, 0).contains("cannot hold"));
    let mut zero = good.clone();
    zero[n - 4..].copy_from_slice(&0u32.to_le_bytes());
    assert!(bounded_error(&zero, 0).contains("cannot hold"));
    // An offset past the shapes' data.
    let two = write_file(&[triangle("a"), triangle("b")], 4, false);
    let mut off = two.clone();
    let m = off.len();
    off[m - 12..m - 4].copy_from_slice(&(u64::MAX - 2).to_le_bytes());
    assert!(bounded_error(&off, 1).contains("outside"));
    // An offset that points at something other than a header.
    let mut mid = two.clone();
    mid[m - 12..m - 4].copy_from_slice(&5u64.to_le_bytes());
    assert!(bounded_error(&mid, 1).contains("format identifier"));
    // The version-3 dictionary has 32-bit offsets.
    let mut v3 = write_file(&[triangle("a"), triangle("b")], 3, false);
    let k = v3.len();
    v3[k - 8..k - 4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(bounded_error(&v3, 1).contains("outside"));
}

/// A payload whose counts are `vertices` and `triangles` followed by `data`.
fn claims(vertices: u64, triangles: u64, data: &[u8]) -> Vec<u8> {
    let mut raw = SINGLE_PRECISION.to_le_bytes().to_vec();
    raw.extend_from_slice(b"bomb\0");
    raw.extend_from_slice(&vertices.to_le_bytes());
    raw.extend_from_slice(&triangles.to_le_bytes());
    raw.extend_from_slice(data);
    raw
}

#[test]
fn counts_no_data_can_back_and_zip_bombs_are_refused_in_bounded_memory() {
    // Counts far beyond the compressed bytes.
    for (v, t) in [
        (1u64 << 40, 1u64),
        (3, u64::MAX),
        (u64::MAX, u64::MAX),
        (1 << 32, 0),
    ] {
        let f = file_of(&[zlib(&claims(v, t, &[]))], 4);
        let e = bounded_error(&f, 0);
        assert!(e.contains("vertices"), "{v} {t}: {e}");
    }
    // A zip bomb: 64 MiB of zeros (about 64 KiB compressed) behind counts that ask for
    // 4 GiB: refused from the counts, before anything is decompressed.
    let zeros = vec![0u8; 64 << 20];
    let f = file_of(&[zlib(&claims(1 << 28, 1 << 26, &zeros))], 4);
    let e = bounded_error(&f, 0);
    assert!(e.contains("compressed bytes can hold"), "{e}");
    // Counts the compressed size could back but the stream does not: the arrays grow only
    // with the data that arrives, then the stream ends.
    // (Finite reals with random mantissas, which zlib hardly compresses.)
    let mut state = 1u32;
    let data: Vec<u8> = (0..8000)
        .flat_map(|_| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (1.0 + (state >> 9) as f32 / (1u32 << 23) as f32).to_le_bytes()
        })
        .collect();
    let f = file_of(&[zlib(&claims(1 << 20, 0, &data))], 4);
    let e = bounded_error(&f, 0);
    assert!(
        e.contains("truncated data") && e.contains("positions"),
        "{e}"
    );
    // Corrupt compressed bytes.
    let mut z = zlib(&payload(&triangle("t"), 4, false));
    let l = z.len();
    z[2..l - 4].iter_mut().for_each(|b| *b = 0xFF);
    let e = bounded_error(&file_of(&[z], 4), 0);
    assert!(e.contains("corrupt") || e.contains("truncated"), "{e}");
}

#[test]
fn bad_indices_values_and_names_are_errors() {
    let mut s = triangle("t");
    s.triangles = vec![[0, 1, 3]];
    let e = bounded_error(&write_file(&[s], 4, false), 0);
    assert!(e.contains("vertex index 3 is out of range"), "{e}");
    for bad in [f64::NAN, f64::INFINITY, 1e300] {
        let mut s = triangle("t");
        s.positions[1][2] = bad;
        let e = bounded_error(&write_file(&[s], 4, true), 0);
        assert!(e.contains("position of vertex 1 is not finite"), "{e}");
    }
    let mut s = quad("q", 0.0);
    s.uvs.as_mut().unwrap()[3][0] = f64::NAN;
    let e = bounded_error(&write_file(&[s], 4, false), 0);
    assert!(e.contains("texture coordinate of vertex 3"), "{e}");
    // Both precisions at once.
    let mut raw = payload(&triangle("t"), 4, false);
    raw[1] |= (DOUBLE_PRECISION >> 8) as u8;
    let e = bounded_error(&file_of(&[zlib(&raw)], 4), 0);
    assert!(e.contains("both single and double"), "{e}");
    // A name without its terminating null runs into the length limit.
    let mut raw = SINGLE_PRECISION.to_le_bytes().to_vec();
    raw.extend(std::iter::repeat_n(b'x', 10_000));
    let e = bounded_error(&file_of(&[zlib(&raw)], 4), 0);
    assert!(e.contains("name is longer"), "{e}");
}

/// The loader's own file reading: a missing file and a directory are one-line errors
/// naming the file.
#[test]
fn unreadable_files_name_the_file() {
    let dir = TempDir::new("scene");
    fs::create_dir_all(dir.join("d.serialized")).unwrap();
    for name in ["missing.serialized", "d.serialized"] {
        let e = load(
            &dir,
            &scene_with(&format!(
                r#"<shape type="serialized"><string name="filename" value="{name}"/></shape>"#
            )),
        )
        .unwrap_err();
        assert!(e.contains(name) && e.contains("scene.xml:"), "{e}");
        assert!(!e.contains('\n'));
    }
    assert!(
        weld::scene::serialized::load_serialized(Path::new("/nonexistent/x.serialized"), 0)
            .is_err()
    );
}
