//! Triangle meshes from Wavefront OBJ (through `tobj`) and PLY (through `ply-rs-bw`) files,
//! (Mitsuba's serialized files are read by `super::serialized` into the same [`TriMesh`]).
//!
//! Only what the renderer needs is kept: positions, per-vertex normals when the file has
//! them (they decide the orientation of a face the way Mitsuba's shading normals do, and
//! are the shading normals; a mesh without them gets Mitsuba 3's smooth normals,
//! [`angle_weighted_normals`]), per-vertex texture coordinates when the file has them (OBJ
//! `vt`; PLY `u, v`, `s, t`, `texture_u, texture_v` or `texture_s, texture_t`), and
//! triangles. Polygons are split into triangle fans.
//!
//! Malformed input is an error, never a panic: sizes are checked against the file size
//! before anything is allocated, indices are range-checked, and coordinates must be finite.
//! Errors are plain messages (with a line number where the format has lines); the scene
//! loader adds the file and the XML element.

use std::io::{BufReader, Cursor};
use std::path::Path;

use glam::DVec3;

use crate::error::quote;
use crate::math::{Vec2, Vec3};
use crate::scene::MAX_COORDINATE;

/// Largest mesh file read (bytes).
pub const MAX_MESH_FILE_BYTES: u64 = 4 << 30;

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex normals, as many as positions, when the file has them for every vertex.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates as the file stores them (OBJ: v = 0 at the image's
    /// bottom), as many as positions, when the file has them for every vertex.
    pub uvs: Option<Vec<Vec2>>,
    /// Vertex indices, each below `positions.len()`.
    pub triangles: Vec<[u32; 3]>,
}

/// Reads a whole mesh file, refusing anything but a regular file and files above
/// [`MAX_MESH_FILE_BYTES`] ([`crate::input::read_bounded`]).
pub(crate) fn read_bounded(path: &Path) -> Result<Vec<u8>, String> {
    crate::input::read_bounded(path, MAX_MESH_FILE_BYTES)
}

/// Loads an OBJ file.
pub fn load_obj(path: &Path) -> Result<TriMesh, String> {
    parse_obj(&read_bounded(path)?)
}

/// Loads a PLY file (ASCII or binary).
pub fn load_ply(path: &Path) -> Result<TriMesh, String> {
    parse_ply(&read_bounded(path)?)
}

/// Largest magnitude accepted for an OBJ index (keeps tobj's index arithmetic far from
/// overflow).
const MAX_OBJ_INDEX: i64 = 1 << 31;

/// Checks what `tobj` does not report with a line number (encoding, face indices) and
/// keeps its index arithmetic in range.
fn check_obj_text(bytes: &[u8]) -> Result<&str, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        format!("line {line}: not valid UTF-8")
    })?;
    let mut total = [0i64; 3];
    for raw in text.split('\n') {
        match raw.split_whitespace().next() {
            Some("v") => total[0] += 1,
            Some("vt") => total[1] += 1,
            Some("vn") => total[2] += 1,
            _ => {}
        }
    }
    let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
    for (i, raw) in text.split('\n').enumerate() {
        let line_no = i + 1;
        let mut words = raw.split_whitespace();
        match words.next() {
            Some("v") => nv += 1,
            Some("vt") => nt += 1,
            Some("vn") => nn += 1,
            Some("f") | Some("l") | Some("p") => {
                for w in words {
                    for (k, part) in w.split('/').enumerate() {
                        if part.is_empty() {
                            if k == 0 {
                                return Err(format!(
                                    "line {line_no}: face vertex '{}' has no position index",
                                    quote(w)
                                ));
                            }
                            continue;
                        }
                        if k > 2 {
                            return Err(format!(
                                "line {line_no}: malformed face vertex '{}'",
                                quote(w)
                            ));
                        }
                        let x: i64 = part.parse().map_err(|_| {
                            format!("line {line_no}: '{}' is not a vertex index", quote(part))
                        })?;
                        let count = [nv, nt, nn][k];
                        // unsigned_abs: i64::MIN has no positive counterpart
                        if x == 0
                            || x.unsigned_abs() > MAX_OBJ_INDEX as u64
                            || (x < 0 && x.unsigned_abs() > count as u64)
                            || x > total[k]
                        {
                            return Err(format!(
                                "line {line_no}: vertex index {x} is out of range"
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(text)
}

/// Parses OBJ bytes: all objects and groups become one mesh; points and lines are dropped.
pub fn parse_obj(bytes: &[u8]) -> Result<TriMesh, String> {
    let text = check_obj_text(bytes)?;
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut reader = BufReader::new(Cursor::new(text.as_bytes()));
    let (models, _materials) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| format!("malformed OBJ: {e}"))?;
    let mut mesh = TriMesh::default();
    let mut normals = Some(Vec::new());
    let mut uvs = Some(Vec::new());
    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 || m.indices.len() % 3 != 0 {
            return Err("malformed OBJ: inconsistent vertex data".into());
        }
        let base = mesh.positions.len();
        let count = m.positions.len() / 3;
        for p in m.positions.chunks_exact(3) {
            mesh.positions
                .push(finite_vec(p[0] as f64, p[1] as f64, p[2] as f64)?);
        }
        match (&mut normals, m.normals.len() == m.positions.len()) {
            (Some(ns), true) => {
                for n in m.normals.chunks_exact(3) {
                    ns.push(Vec3::new(n[0], n[1], n[2]));
                }
            }
            _ => normals = None,
        }
        match (&mut uvs, m.texcoords.len() == 2 * count) {
            (Some(ts), true) => {
                for t in m.texcoords.chunks_exact(2) {
                    ts.push(Vec2::new(t[0], t[1]));
                }
            }
            _ => uvs = None,
        }
        for t in m.indices.chunks_exact(3) {
            let mut tri = [0u32; 3];
            for (dst, &i) in tri.iter_mut().zip(t) {
                if i as usize >= count {
                    return Err(format!("malformed OBJ: vertex index {i} is out of range"));
                }
                *dst = u32::try_from(base + i as usize)
                    .map_err(|_| "malformed OBJ: too many vertices".to_string())?;
            }
            mesh.triangles.push(tri);
        }
    }
    mesh.normals = normals.filter(|n| !n.is_empty() && n.len() == mesh.positions.len());
    mesh.uvs = uvs.filter(|t| !t.is_empty() && t.len() == mesh.positions.len());
    check_normals(&mesh)?;
    Ok(mesh)
}

/// Smooth vertex normals as Mitsuba 3 computes them for a mesh that has none (its
/// `Mesh::recompute_vertex_normals`, after Thürmer and Wüthrich, "Computing vertex normals
/// from polygonal facets", JGT 1998): every triangle adds its unit face normal (from its
/// winding) weighted by its angle at the vertex, and the sums are normalised. Mitsuba does
/// this in world space (after `to_world`), so `positions` should be world positions.
/// Triangles of zero area add nothing; a vertex whose sum is zero (used by no triangle of
/// positive area, or by faces that cancel) gets the zero vector, which the shading reads
/// as "use the geometric normal" (Mitsuba stores an arbitrary (1, 0, 0) there).
/// `triangles` must index `positions`.
pub fn angle_weighted_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut sums = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let v = t.map(|i| positions[i as usize]);
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
        if n == DVec3::ZERO {
            continue;
        }
        for j in 0..3 {
            // The interior angle at vertex j, from the sine and cosine of its two edges
            // (accurate for small and for nearly straight angles alike).
            let (e1, e2) = (v[(j + 1) % 3] - v[j], v[(j + 2) % 3] - v[j]);
            let angle = e1.cross(e2).length().atan2(e1.dot(e2));
            sums[t[j] as usize] += n * angle;
        }
    }
    sums.iter().map(|s| s.normalize_or_zero()).collect()
}

/// Refuses vertex normals that are not finite (they would become NaN shading frames).
fn check_normals(mesh: &TriMesh) -> Result<(), String> {
    let bad = mesh
        .normals
        .as_deref()
        .and_then(|ns| ns.iter().position(|n| !n.is_finite()));
    match bad {
        Some(i) => Err(format!("the normal of vertex {i} is not finite")),
        None => Ok(()),
    }
}

/// A vertex position, refused unless finite and within [`MAX_COORDINATE`] (object space;
/// the scene checks world space again, [`crate::scene::Scene::new`]).
fn finite_vec(x: f64, y: f64, z: f64) -> Result<Vec3, String> {
    let v = Vec3::new(x as f32, y as f32, z as f32);
    if !v.is_finite() {
        Err(format!("vertex ({x}, {y}, {z}) is not finite"))
    } else if v.abs().max_element() > MAX_COORDINATE {
        Err(format!(
            "vertex ({x:e}, {y:e}, {z:e}) lies beyond {MAX_COORDINATE:e}, the largest coordinate a finite image allows"
        ))
    } else {
        Ok(v)
    }
}

/// A message of `ply-rs-bw` on one line: its lines (a summary, then the offending text
/// and a debug dump of the cause) each cut by [`quote`] and joined by "; ".
fn ply_message(e: &ply_rs_bw::parser::ParseError) -> String {
    e.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(quote)
        .collect::<Vec<_>>()
        .join("; ")
}

/// A PLY vertex: position, optional normal and texture coordinates.
#[derive(Clone, Copy, Debug, Default)]
struct PlyVertex {
    p: [f64; 3],
    n: [f64; 3],
    uv: [f64; 2],
    /// Bit i set: coordinate i of `p` was given; bit 3 + i: normal coordinate i; bit 6 + i:
    /// texture coordinate i.
    given: u8,
}

/// Names of a PLY vertex's texture coordinates (u then v), as Mitsuba reads them.
const PLY_UV_NAMES: [[&str; 2]; 4] = [
    ["u", "v"],
    ["s", "t"],
    ["texture_u", "texture_v"],
    ["texture_s", "texture_t"],
];

fn scalar(p: &ply_rs_bw::ply::Property) -> Option<f64> {
    use ply_rs_bw::ply::Property as P;
    Some(match *p {
        P::Char(v) => v as f64,
        P::UChar(v) => v as f64,
        P::Short(v) => v as f64,
        P::UShort(v) => v as f64,
        P::Int(v) => v as f64,
        P::UInt(v) => v as f64,
        P::Float(v) => v as f64,
        P::Double(v) => v,
        _ => return None,
    })
}

impl ply_rs_bw::ply::PropertyAccess for PlyVertex {
    fn new() -> Self {
        PlyVertex::default()
    }

    fn set_property(
        &mut self,
        name: &str,
        property: ply_rs_bw::ply::Property,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult as R;
        let slot = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            "nx" => 3,
            "ny" => 4,
            "nz" => 5,
            _ => match PLY_UV_NAMES
                .iter()
                .find_map(|p| p.iter().position(|n| *n == name))
            {
                Some(k) => 6 + k,
                None => return R::Ignored,
            },
        };
        let Some(v) = scalar(&property) else {
            return R::Ignored;
        };
        match slot {
            0..=2 => self.p[slot] = v,
            3..=5 => self.n[slot - 3] = v,
            _ => self.uv[slot - 6] = v,
        }
        self.given |= 1 << slot;
        R::Set
    }
}

/// A PLY face: its vertex indices.
#[derive(Clone, Debug, Default)]
struct PlyFace {
    indices: Vec<i64>,
}

impl ply_rs_bw::ply::PropertyAccess for PlyFace {
    fn new() -> Self {
        PlyFace::default()
    }

    fn set_property(
        &mut self,
        name: &str,
        property: ply_rs_bw::ply::Property,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::Property as P;
        use ply_rs_bw::ply::PropertyAccessResult as R;
        if name != "vertex_indices" && name != "vertex_index" {
            return R::Ignored;
        }
        self.indices = match property {
            P::ListChar(v) => v.into_iter().map(i64::from).collect(),
            P::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            P::ListShort(v) => v.into_iter().map(i64::from).collect(),
            P::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            P::ListInt(v) => v.into_iter().map(i64::from).collect(),
            P::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            _ => return R::UnsupportedType,
        };
        R::Set
    }
}

/// An element the mesh does not need (edges, materials, ...): read and dropped.
#[derive(Clone, Copy, Debug, Default)]
struct PlySkip;

impl ply_rs_bw::ply::PropertyAccess for PlySkip {
    fn new() -> Self {
        PlySkip
    }
}

/// Parses PLY bytes: the `vertex` element (x, y, z, optional nx, ny, nz) and the `face`
/// element (`vertex_indices` or `vertex_index` lists, fan-triangulated).
pub fn parse_ply(bytes: &[u8]) -> Result<TriMesh, String> {
    use ply_rs_bw::parser::{Parser, Reader};
    use ply_rs_bw::ply::PropertyType;

    // What a file that is not a PLY holds is named by its kind, never echoed.
    if !(bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n")) {
        return Err(format!(
            "not a PLY file (it does not start with a line 'ply'; it looks like {})",
            crate::image_io::content_kind(bytes)
        ));
    }
    let mut reader = Reader::new(BufReader::new(Cursor::new(bytes)));
    let header = Parser::<PlySkip>::new()
        .read_header(&mut reader)
        .map_err(|e| format!("malformed PLY header: {}", ply_message(&e)))?;
    let size = bytes.len();
    for (name, el) in &header.elements {
        if el.count > size {
            return Err(format!(
                "PLY element '{}' claims {} entries, more than the file's {size} bytes can hold",
                quote(name),
                el.count
            ));
        }
    }
    let vdef = header
        .elements
        .get("vertex")
        .ok_or_else(|| "PLY file has no 'vertex' element".to_string())?;
    for c in ["x", "y", "z"] {
        match vdef.properties.get(c).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            _ => return Err(format!("PLY vertex element has no scalar property '{c}'")),
        }
    }
    let has_normals = ["nx", "ny", "nz"].iter().all(|c| {
        matches!(
            vdef.properties.get(*c).map(|p| &p.data_type),
            Some(PropertyType::Scalar(_))
        )
    });
    let has_uvs = PLY_UV_NAMES.iter().any(|pair| {
        pair.iter().all(|c| {
            matches!(
                vdef.properties.get(*c).map(|p| &p.data_type),
                Some(PropertyType::Scalar(_))
            )
        })
    });
    let mut verts: Vec<PlyVertex> = Vec::new();
    let mut faces: Vec<PlyFace> = Vec::new();
    let mut have_faces = false;
    for (name, el) in &header.elements {
        let err = |e: ply_rs_bw::parser::ParseError| {
            format!("malformed PLY '{}' data: {}", quote(name), ply_message(&e))
        };
        match name.as_str() {
            "vertex" => {
                verts = Parser::<PlyVertex>::new()
                    .read_payload_for_element(&mut reader, el, &header)
                    .map_err(err)?
            }
            "face" => {
                have_faces = true;
                faces = Parser::<PlyFace>::new()
                    .read_payload_for_element(&mut reader, el, &header)
                    .map_err(err)?
            }
            _ => {
                Parser::<PlySkip>::new()
                    .read_payload_for_element(&mut reader, el, &header)
                    .map_err(err)?;
            }
        }
    }
    if !have_faces {
        return Err("PLY file has no 'face' element".into());
    }
    let mut mesh = TriMesh::default();
    mesh.positions.reserve(verts.len());
    for (i, v) in verts.iter().enumerate() {
        if v.given & 7 != 7 {
            return Err(format!("PLY vertex {i} lacks a coordinate"));
        }
        mesh.positions
            .push(finite_vec(v.p[0], v.p[1], v.p[2]).map_err(|e| format!("PLY vertex {i}: {e}"))?);
    }
    if has_normals {
        mesh.normals = Some(
            verts
                .iter()
                .map(|v| Vec3::new(v.n[0] as f32, v.n[1] as f32, v.n[2] as f32))
                .collect(),
        );
    }
    if has_uvs {
        let uvs: Vec<Vec2> = verts
            .iter()
            .map(|v| Vec2::new(v.uv[0] as f32, v.uv[1] as f32))
            .collect();
        if uvs.iter().any(|t| !t.is_finite()) {
            return Err("PLY texture coordinates are not finite".into());
        }
        mesh.uvs = Some(uvs);
    }
    let n = mesh.positions.len() as i64;
    for (fi, f) in faces.iter().enumerate() {
        if f.indices.len() < 3 {
            return Err(format!(
                "PLY face {fi} has {} vertices (at least 3 needed)",
                f.indices.len()
            ));
        }
        for &i in &f.indices {
            if i < 0 || i >= n {
                return Err(format!("PLY face {fi}: vertex index {i} is out of range"));
            }
        }
        for k in 1..f.indices.len() - 1 {
            mesh.triangles.push([
                f.indices[0] as u32,
                f.indices[k] as u32,
                f.indices[k + 1] as u32,
            ]);
        }
    }
    check_normals(&mesh)?;
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_quads_are_fans_and_groups_merge() {
        let m = parse_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\ng two\nf -4 -2 -1\n")
            .unwrap();
        assert_eq!(m.triangles.len(), 3);
        let tri = |t: [u32; 3]| t.map(|i| m.positions[i as usize]);
        assert_eq!(
            tri(m.triangles[1]),
            [
                Vec3::ZERO,
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0)
            ]
        );
        assert!(m.normals.is_none());
    }

    #[test]
    fn obj_normals_follow_single_index() {
        let m = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 -1\nf 1//1 2//1 3//1\n").unwrap();
        let n = m.normals.unwrap();
        assert_eq!(n.len(), 3);
        assert_eq!(n[0], Vec3::new(0.0, 0.0, -1.0));
    }

    /// `vt` coordinates follow tobj's single index, as stored in the file (no flip here).
    #[test]
    fn obj_texture_coordinates() {
        let m = parse_obj(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 0.25\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n",
        )
        .unwrap();
        assert_eq!(m.uvs.unwrap()[2], Vec2::new(0.0, 0.25));
        assert_eq!(m.normals.unwrap().len(), 3);
        let m = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert!(m.uvs.is_none());
    }

    /// PLY texture coordinates under each of Mitsuba's property names.
    #[test]
    fn ply_texture_coordinates() {
        for [u, v] in PLY_UV_NAMES {
            let text = PLY_ASCII
                .replace(
                    "property float z\n",
                    &format!("property float z\nproperty float {u}\nproperty float {v}\n"),
                )
                .replace("1 1 0\n", "1 1 0 0.5 0.75\n")
                .replace("0 0 0\n", "0 0 0 0 0\n")
                .replace("1 0 0\n", "1 0 0 1 0\n")
                .replace("0 1 0\n", "0 1 0 0 1\n");
            let m = parse_ply(text.as_bytes()).unwrap();
            assert_eq!(m.uvs.unwrap()[2], Vec2::new(0.5, 0.75), "{u} {v}");
        }
        assert!(parse_ply(PLY_ASCII.as_bytes()).unwrap().uvs.is_none());
    }

    /// A corner of a cube (three unit squares meeting at the origin, split into
    /// triangles unevenly) and a tetrahedron against hand-computed angle-weighted normals.
    #[test]
    fn angle_weighted_vertex_normals() {
        // The corner: faces x = 0 (normal -x), y = 0 (-y), z = 0 (-z) wound outwards of the
        // cube [0, 1]^3; the z = 0 quad is split at the origin into two triangles, x = 0
        // and y = 0 are one triangle each. Each face's angle at the origin is pi / 2, so
        // the normal there is -(1, 1, 1) / sqrt 3 (weighted by area, z = 0 would count
        // double).
        let p = [
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        let tris = [[0, 4, 1], [0, 2, 4], [0, 3, 2], [0, 1, 3]];
        let n = angle_weighted_normals(&p, &tris);
        let want = -DVec3::ONE.normalize();
        assert!((n[0] - want).length() < 1e-12, "{:?}", n[0]);
        // Vertex 4 only touches the z = 0 face.
        assert!((n[4] - -DVec3::Z).length() < 1e-12);
        // Vertex 1 (on the x axis): pi / 2 in [0, 4, 1] (-z), pi / 4 in [0, 1, 3] (-y).
        let want = -(DVec3::Z * 2.0 + DVec3::Y).normalize();
        assert!((n[1] - want).length() < 1e-12, "{:?}", n[1]);
        // Vertex 2 (on the y axis): pi / 2 in [0, 2, 4] (-z), pi / 4 in [0, 3, 2] (-x).
        let want = -(DVec3::Z * 2.0 + DVec3::X).normalize();
        assert!((n[2] - want).length() < 1e-12, "{:?}", n[2]);
        // Unused vertices get zero.
        assert_eq!(n[5], DVec3::ZERO);

        // Two triangles at the origin: angle pi / 2 and area 1/2 in the z = 0 plane
        // (normal +z), angle atan(1/10) and area 5 in the x = 0 plane (normal +x).
        let p = [
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::new(0.0, 10.0, 1.0),
            DVec3::new(0.0, 10.0, 0.0),
        ];
        let tris = [[0, 1, 2], [0, 4, 3]];
        let n = angle_weighted_normals(&p, &tris);
        let small = (1.0f64).atan2(10.0);
        let want = (DVec3::Z * std::f64::consts::FRAC_PI_2 + DVec3::X * small).normalize();
        assert!((n[0] - want).length() < 1e-12, "{:?} vs {want:?}", n[0]);
        // An area weighting would lean towards +x (area 5 against 1/2): the test fails
        // for it.
        let by_area = (DVec3::Z * 0.5 + DVec3::X * 5.0).normalize();
        assert!((n[0] - by_area).length() > 0.5);

        // A zero-area triangle adds nothing.
        let p = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(2.0, 0.0, 0.0)];
        let n = angle_weighted_normals(&p, &[[0, 1, 2], [0, 1, 3]]);
        assert!((n[0] - DVec3::Z).length() < 1e-12);
        assert_eq!(n[3], DVec3::ZERO);
    }

    #[test]
    fn bad_obj_is_an_error_with_a_line() {
        for (text, needle) in [
            ("v 0 0 0\nf 1 2 3\n", "out of range"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "line 4"),
            ("v 0 0 0\nf 1/99999999999999999999 1 1\n", "line 2"),
            ("v 0 0\n", "malformed OBJ"),
            ("v 0 0 0\nf -2 1 1\n", "line 2"),
            ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "not finite"),
        ] {
            let e = parse_obj(text.as_bytes()).unwrap_err();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
        assert!(parse_obj(b"v 0 0 0\n\xff\n")
            .unwrap_err()
            .contains("line 2"));
    }

    const PLY_ASCII: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";

    #[test]
    fn ply_ascii_quad() {
        let m = parse_ply(PLY_ASCII.as_bytes()).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn ply_binary_with_normals_and_extra_element() {
        let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement edge 1\nproperty int a\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
        for v in [
            [0f32, 0., 0., 0., 0., 1.],
            [1., 0., 0., 0., 0., 1.],
            [0., 1., 0., 0., 0., 1.],
        ] {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&7i32.to_le_bytes());
        b.push(3);
        for i in [0u32, 1, 2] {
            b.extend_from_slice(&i.to_le_bytes());
        }
        let m = parse_ply(&b).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.normals.unwrap()[2], Vec3::Z);
    }

    #[test]
    fn bad_ply_is_an_error() {
        let huge = PLY_ASCII.replace("element vertex 4", "element vertex 4000000000000");
        assert!(parse_ply(huge.as_bytes()).unwrap_err().contains("claims"));
        let oob = PLY_ASCII.replace("4 0 1 2 3", "4 0 1 2 9");
        assert!(parse_ply(oob.as_bytes())
            .unwrap_err()
            .contains("out of range"));
        let short = PLY_ASCII.replace("0 1 0\n4 0 1 2 3\n", "");
        assert!(parse_ply(short.as_bytes()).is_err());
        let nox = PLY_ASCII.replace("property float x\n", "");
        assert!(parse_ply(nox.as_bytes()).is_err());
        assert!(parse_ply(b"ply\nformat ascii 1.0\n").is_err());
        assert!(parse_ply(b"").is_err());
    }
}
