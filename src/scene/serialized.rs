//! Mitsuba's `serialized` mesh files (versions 3 and 4), decompressed with `flate2`.
//!
//! A file is a sequence of shapes followed by an offset dictionary. Each shape starts with
//! an uncompressed header (u16 format identifier 0x041C, u16 version 3 or 4), then a zlib
//! stream holding: u32 flags ([`HAS_NORMALS`], [`HAS_TEXCOORDS`], [`HAS_COLORS`],
//! [`FACE_NORMALS`], [`SINGLE_PRECISION`], [`DOUBLE_PRECISION`]), in version 4 the shape's
//! name (UTF-8, null-terminated), u64 vertex and triangle counts, the positions, the
//! normals, texture coordinates and colours when the flags say so (3, 2 and 3 reals per
//! vertex, f32 or f64), and the triangles (three u32 indices each; u64 when the vertex
//! count does not fit in 32 bits, which Weld refuses). The file ends with one offset per
//! shape (u64 in version 4, u32 in version 3) and the u32 shape count. All numbers are
//! little-endian.
//!
//! Hostile files are bounded before anything is allocated: the dictionary must fit in the
//! file and its offsets point inside it; the counts must fit in what the compressed bytes
//! that follow can decompress to (zlib expands at most about 1032 : 1) and in
//! [`MAX_DECOMPRESSED_BYTES`]; arrays grow only as decompressed data arrives, and no more
//! is decompressed than the counts call for. Indices must be below the vertex count, and
//! positions, normals and texture coordinates finite. Vertex colours are read and dropped.
//! Errors are one-line messages; the scene loader adds the file and the element.

use std::io::Read;
use std::path::Path;

use flate2::read::ZlibDecoder;

use super::mesh::TriMesh;
use crate::math::{Vec2, Vec3};

/// The format identifier every shape starts with.
pub const FORMAT_ID: u16 = 0x041C;
/// Flag: the shape has per-vertex normals.
pub const HAS_NORMALS: u32 = 0x0001;
/// Flag: the shape has per-vertex texture coordinates.
pub const HAS_TEXCOORDS: u32 = 0x0002;
/// Flag: the shape has per-vertex colours (read and dropped).
pub const HAS_COLORS: u32 = 0x0008;
/// Flag: shade with face normals (as the plugin's `face_normals`).
pub const FACE_NORMALS: u32 = 0x0010;
/// Flag: reals are f32.
pub const SINGLE_PRECISION: u32 = 0x1000;
/// Flag: reals are f64.
pub const DOUBLE_PRECISION: u32 = 0x2000;

/// Most bytes one shape's stream may decompress to.
pub const MAX_DECOMPRESSED_BYTES: u64 = 4 << 30;
/// Most bytes zlib can expand one compressed byte to, with a margin (deflate's limit is
/// 1032 : 1).
const MAX_ZLIB_RATIO: u64 = 1100;
/// Longest shape name read (version 4).
const MAX_NAME_BYTES: usize = 4096;
/// Reals or indices converted per read from the decompressor.
const CHUNK: usize = 1 << 14;

/// One shape of a serialized file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SerializedShape {
    /// Positions, normals (unless the file asks for face normals) and texture coordinates.
    pub mesh: TriMesh,
    /// The shape's name (version 4; empty in version 3).
    pub name: String,
    /// The file's face-normals flag.
    pub face_normals: bool,
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Checks a shape header at `at` and returns its version.
fn header(bytes: &[u8], at: usize) -> Result<u16, String> {
    let (Some(id), Some(version)) = (u16_at(bytes, at), u16_at(bytes, at + 2)) else {
        return Err(format!("truncated shape header at byte {at}"));
    };
    if id != FORMAT_ID {
        return Err(format!(
            "not a serialized mesh: format identifier 0x{id:04X} at byte {at} (expected 0x{FORMAT_ID:04X})"
        ));
    }
    if version != 3 && version != 4 {
        return Err(format!(
            "serialized format version {version} at byte {at} is not supported (3 or 4)"
        ));
    }
    Ok(version)
}

/// The byte offset of shape `index` and where the offset dictionary begins, from the end of
/// the file.
fn locate(bytes: &[u8], version: u16, index: u32) -> Result<(usize, usize), String> {
    let len = bytes.len();
    let count = len
        .checked_sub(4)
        .and_then(|at| u32_at(bytes, at))
        .ok_or("the file is too short to hold the shape count")?;
    let entry = if version == 4 { 8 } else { 4 };
    let dict = (count as u64) * entry as u64 + 4;
    if count == 0 || dict > len as u64 - 4 {
        return Err(format!(
            "the end-of-file dictionary claims {count} shapes, which a file of {len} bytes cannot hold"
        ));
    }
    let dict_start = len - dict as usize;
    if index >= count {
        return Err(format!(
            "shape_index {index} is out of range (the file holds {count} shapes)"
        ));
    }
    let at = dict_start + index as usize * entry;
    let offset = if version == 4 {
        u64_at(bytes, at)
    } else {
        u32_at(bytes, at).map(u64::from)
    }
    .ok_or("truncated offset dictionary")?;
    if offset.saturating_add(4) > dict_start as u64 {
        return Err(format!(
            "the offset {offset} of shape {index} lies outside the shapes' data (which ends at byte {dict_start})"
        ));
    }
    Ok((offset as usize, dict_start))
}

/// The decompressed stream of one shape, reading exactly what is asked for.
struct Stream<'a> {
    z: ZlibDecoder<&'a [u8]>,
}

impl Stream<'_> {
    fn exact(&mut self, buf: &mut [u8], what: &str) -> Result<(), String> {
        self.z.read_exact(buf).map_err(|e| match e.kind() {
            std::io::ErrorKind::UnexpectedEof => {
                format!("truncated data: the stream ends in the {what}")
            }
            _ => format!("corrupt compressed data in the {what}: {e}"),
        })
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let mut b = [0u8; 4];
        self.exact(&mut b, what)?;
        Ok(u32::from_le_bytes(b))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let mut b = [0u8; 8];
        self.exact(&mut b, what)?;
        Ok(u64::from_le_bytes(b))
    }

    /// Reads `count` reals (f32, or f64 with `double`) in chunks, handing each to `f`.
    fn reals(
        &mut self,
        count: u64,
        double: bool,
        what: &str,
        mut f: impl FnMut(f64) -> Result<(), String>,
    ) -> Result<(), String> {
        let size = if double { 8 } else { 4 };
        let mut buf = vec![0u8; CHUNK * size];
        let mut left = count;
        while left > 0 {
            let n = left.min(CHUNK as u64) as usize;
            let chunk = &mut buf[..n * size];
            self.exact(chunk, what)?;
            for b in chunk.chunks_exact(size) {
                let x = if double {
                    f64::from_le_bytes(b.try_into().unwrap_or_default())
                } else {
                    f32::from_le_bytes(b.try_into().unwrap_or_default()) as f64
                };
                f(x)?;
            }
            left -= n as u64;
        }
        Ok(())
    }

    /// Reads `count` u32 indices in chunks, handing each to `f`.
    fn indices(
        &mut self,
        count: u64,
        mut f: impl FnMut(u32) -> Result<(), String>,
    ) -> Result<(), String> {
        let mut buf = vec![0u8; CHUNK * 4];
        let mut left = count;
        while left > 0 {
            let n = left.min(CHUNK as u64) as usize;
            let chunk = &mut buf[..n * 4];
            self.exact(chunk, "triangle indices")?;
            for b in chunk.chunks_exact(4) {
                f(u32::from_le_bytes(b.try_into().unwrap_or_default()))?;
            }
            left -= n as u64;
        }
        Ok(())
    }
}

/// Gathers reals into 3-vectors (or 2-vectors with `dim` 2), refusing non-finite ones.
struct Gather {
    dim: usize,
    part: [f64; 3],
    k: usize,
    index: u64,
}

impl Gather {
    fn new(dim: usize) -> Gather {
        Gather {
            dim,
            part: [0.0; 3],
            k: 0,
            index: 0,
        }
    }

    /// Adds one real; returns the finished vector when `dim` have been added.
    fn push(&mut self, x: f64, what: &str) -> Result<Option<[f64; 3]>, String> {
        if !x.is_finite() || !(x as f32).is_finite() {
            return Err(format!(
                "{what} of vertex {} is not finite ({x})",
                self.index
            ));
        }
        self.part[self.k] = x;
        self.k += 1;
        if self.k < self.dim {
            return Ok(None);
        }
        self.k = 0;
        self.index += 1;
        Ok(Some(self.part))
    }
}

/// Grows a vector towards `count` elements as data arrives (never trusting the count for
/// more than one chunk ahead).
fn reserve_some<T>(v: &mut Vec<T>, count: u64) {
    if v.len() == v.capacity() {
        let left = count.saturating_sub(v.len() as u64);
        v.reserve(left.min(CHUNK as u64) as usize);
    }
}

/// Loads shape `shape_index` of a serialized file.
pub fn load_serialized(path: &Path, shape_index: u32) -> Result<SerializedShape, String> {
    parse_serialized(&super::mesh::read_bounded(path)?, shape_index)
}

/// Parses shape `shape_index` of a serialized file.
pub fn parse_serialized(bytes: &[u8], shape_index: u32) -> Result<SerializedShape, String> {
    // The first header decides the dictionary's format; the shape's own header is checked.
    let version = header(bytes, 0)?;
    let (offset, end) = if shape_index == 0 {
        // As Mitsuba: the first shape starts the file (the dictionary is still checked).
        let (_, end) = locate(bytes, version, 0)?;
        (0, end)
    } else {
        locate(bytes, version, shape_index)?
    };
    let version = header(bytes, offset)?;
    let compressed = &bytes[offset + 4..end];
    let mut s = Stream {
        z: ZlibDecoder::new(compressed),
    };

    // Flags, name and counts.
    let flags = s.u32("flags")?;
    if flags & SINGLE_PRECISION != 0 && flags & DOUBLE_PRECISION != 0 {
        return Err(format!(
            "the flags 0x{flags:04X} ask for both single and double precision"
        ));
    }
    let double = flags & DOUBLE_PRECISION != 0;
    let mut name = Vec::new();
    if version == 4 {
        loop {
            let mut c = [0u8];
            s.exact(&mut c, "shape name")?;
            if c[0] == 0 {
                break;
            }
            if name.len() == MAX_NAME_BYTES {
                return Err(format!(
                    "the shape name is longer than {MAX_NAME_BYTES} bytes (no terminating null)"
                ));
            }
            name.push(c[0]);
        }
    }
    let name =
        String::from_utf8(name).map_err(|_| "the shape name is not valid UTF-8".to_string())?;
    let vertices = s.u64("vertex count")?;
    let triangles = s.u64("triangle count")?;
    if vertices > u32::MAX as u64 {
        return Err(format!(
            "{vertices} vertices: more than Weld's 32-bit indices address"
        ));
    }

    // What the counts call for, against what the compressed bytes can hold.
    let real = if double { 8u64 } else { 4 };
    let per_vertex = real
        * (3 + 3 * (flags & HAS_NORMALS != 0) as u64
            + 2 * (flags & HAS_TEXCOORDS != 0) as u64
            + 3 * (flags & HAS_COLORS != 0) as u64);
    let needed = vertices
        .checked_mul(per_vertex)
        .and_then(|v| triangles.checked_mul(12).and_then(|t| v.checked_add(t)));
    let possible = (compressed.len() as u64)
        .saturating_mul(MAX_ZLIB_RATIO)
        .min(MAX_DECOMPRESSED_BYTES);
    match needed {
        Some(n) if n <= possible => {}
        _ => {
            return Err(format!(
                "the counts ({vertices} vertices, {triangles} triangles) need more data than {} compressed bytes can hold (at most {MAX_DECOMPRESSED_BYTES} bytes decompressed)",
                compressed.len()
            ))
        }
    }

    // Vertex arrays.
    let mut mesh = TriMesh::default();
    let mut g = Gather::new(3);
    s.reals(3 * vertices, double, "positions", |x| {
        if let Some([a, b, c]) = g.push(x, "the position")? {
            reserve_some(&mut mesh.positions, vertices);
            mesh.positions.push(Vec3::new(a as f32, b as f32, c as f32));
        }
        Ok(())
    })?;
    let face_normals = flags & FACE_NORMALS != 0;
    if flags & HAS_NORMALS != 0 {
        let mut normals = Vec::new();
        let mut g = Gather::new(3);
        s.reals(3 * vertices, double, "normals", |x| {
            if let Some([a, b, c]) = g.push(x, "the normal")? {
                reserve_some(&mut normals, vertices);
                normals.push(Vec3::new(a as f32, b as f32, c as f32));
            }
            Ok(())
        })?;
        mesh.normals = (!face_normals).then_some(normals);
    }
    if flags & HAS_TEXCOORDS != 0 {
        let mut uvs = Vec::new();
        let mut g = Gather::new(2);
        s.reals(2 * vertices, double, "texture coordinates", |x| {
            if let Some([u, v, _]) = g.push(x, "the texture coordinate")? {
                reserve_some(&mut uvs, vertices);
                uvs.push(Vec2::new(u as f32, v as f32));
            }
            Ok(())
        })?;
        mesh.uvs = Some(uvs);
    }
    if flags & HAS_COLORS != 0 {
        s.reals(3 * vertices, double, "vertex colours", |_| Ok(()))?;
    }

    // Triangles.
    let mut tri = [0u32; 3];
    let mut k = 0;
    s.indices(3 * triangles, |i| {
        if i as u64 >= vertices {
            return Err(format!(
                "triangle {}: vertex index {i} is out of range ({vertices} vertices)",
                mesh.triangles.len()
            ));
        }
        tri[k] = i;
        k += 1;
        if k == 3 {
            k = 0;
            reserve_some(&mut mesh.triangles, triangles);
            mesh.triangles.push(tri);
        }
        Ok(())
    })?;
    Ok(SerializedShape {
        mesh,
        name,
        face_normals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-shape version-4 file with a single triangle (f32, no optional arrays).
    fn one_triangle(flags: u32, payload_tail: &[u8]) -> Vec<u8> {
        use std::io::Write;
        let mut raw = Vec::new();
        raw.extend_from_slice(&flags.to_le_bytes());
        raw.extend_from_slice(b"tri\0");
        raw.extend_from_slice(&3u64.to_le_bytes());
        raw.extend_from_slice(&1u64.to_le_bytes());
        for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
            raw.extend_from_slice(&x.to_le_bytes());
        }
        raw.extend_from_slice(payload_tail);
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(&raw).unwrap();
        let mut f = Vec::new();
        f.extend_from_slice(&FORMAT_ID.to_le_bytes());
        f.extend_from_slice(&4u16.to_le_bytes());
        f.extend_from_slice(&z.finish().unwrap());
        f.extend_from_slice(&0u64.to_le_bytes());
        f.extend_from_slice(&1u32.to_le_bytes());
        f
    }

    fn indices(ix: [u32; 3]) -> Vec<u8> {
        ix.iter().flat_map(|i| i.to_le_bytes()).collect()
    }

    #[test]
    fn reads_a_triangle_and_refuses_a_bad_index() {
        let s = parse_serialized(&one_triangle(SINGLE_PRECISION, &indices([0, 1, 2])), 0).unwrap();
        assert_eq!(s.name, "tri");
        assert_eq!(s.mesh.triangles, vec![[0, 1, 2]]);
        assert_eq!(s.mesh.positions[1], Vec3::X);
        let e = parse_serialized(&one_triangle(SINGLE_PRECISION, &indices([0, 1, 3])), 0);
        assert!(e.unwrap_err().contains("out of range"));
        let e = parse_serialized(&one_triangle(SINGLE_PRECISION, &[0, 0]), 0);
        assert!(e.unwrap_err().contains("truncated"));
    }
}
