//! What merging reads of a stored light vertex ([`MergeVertex`]) and the two forms it is
//! stored in: the two-stage variant's [`MergeRecord`], at full precision, and the
//! memory-efficient variant's [`CompactVertex`] [tech. rep. 6.2].
//!
//! A [`CompactVertex`] is what merging needs of a stored light vertex, and nothing else,
//! in 40 bytes. Merging evaluates the *camera* vertex's BSDF with the light vertex's
//! incoming direction, so a stored light vertex needs no BSDF: its position, throughput,
//! incoming direction, path length and the three radius-independent MIS quantities
//! (`d_vcm`, `c_vc`, `c_vm`, from which `d_vc`/`d_vm` follow for the merging radius
//! [tech. rep. (62), (63)]). The surface normal is not needed either: merging reads the
//! camera vertex's normal, and the Russian-roulette probability of the light walk's
//! reverse continuation is the camera vertex's (the same value whenever both vertices lie
//! on one material, the only case a merged path is a path of a single surface; the
//! default mode uses the light vertex's own, as SmallVCM does).
//!
//! Layout: position (12 bytes), throughput (12), `d_vcm`, `c_vc`, `c_vm` (12), incoming
//! direction as an octahedral pair of 16-bit integers (4; about 5e-5 rad of error). The
//! path length (up to 63) lives in the sign bits of the six non-negative floats.

use crate::accel::hash_grid::GridPoint;
use crate::math::{Rgb, Vec3};
use crate::transport::mis::{Site, SubPathMis};

use super::light_pass::LightVertex;

/// Memory per stored light vertex of the two-stage variant: the vertex with its BSDF (for
/// connections and, through the grid build, merging), and the grid's sorted record,
/// position copy and two build keys (the bucket by input index, then by partition slot).
pub fn bytes_per_stored_vertex() -> usize {
    std::mem::size_of::<LightVertex>()
        + std::mem::size_of::<MergeRecord>()
        + std::mem::size_of::<Vec3>()
        + 2 * std::mem::size_of::<u32>()
}

/// A stored light vertex as merging sees it.
pub trait MergeVertex {
    fn throughput(&self) -> Rgb;
    /// Segments from the light.
    fn length(&self) -> u32;
    /// Unit direction towards the previous light vertex.
    fn dir_fix(&self) -> Vec3;
    fn mis(&self) -> SubPathMis;
    /// Russian-roulette probability of the light walk continuing from here (a compact
    /// vertex, which has no BSDF, takes the camera vertex's).
    fn continuation(&self, camera_continuation: f32) -> f32;
    /// A surface photon or a medium photon (a [`CompactVertex`]: surfaces only, it serves
    /// scenes without media).
    fn site(&self) -> Site;
}

/// What merging needs of a light vertex of this iteration, at full precision, stored
/// sorted by grid cell (48 bytes instead of the vertex's BSDF-carrying 152).
#[derive(Clone, Copy, Debug)]
pub struct MergeRecord {
    throughput: Rgb,
    dir_fix: Vec3,
    mis: SubPathMis,
    pub(super) length: u32,
    continuation: f32,
    /// Index of the full vertex (for recorded paths).
    pub(super) vertex: u32,
    site: Site,
}

impl MergeRecord {
    pub(super) fn new(v: &LightVertex, vertex: u32) -> MergeRecord {
        MergeRecord {
            throughput: v.throughput,
            dir_fix: v.bsdf.world_dir_fix(),
            mis: v.mis,
            length: v.length,
            continuation: v.bsdf.continuation_prob(),
            vertex,
            site: v.bsdf.site(),
        }
    }
}

impl MergeVertex for MergeRecord {
    #[inline]
    fn throughput(&self) -> Rgb {
        self.throughput
    }
    #[inline]
    fn length(&self) -> u32 {
        self.length
    }
    #[inline]
    fn dir_fix(&self) -> Vec3 {
        self.dir_fix
    }
    #[inline]
    fn mis(&self) -> SubPathMis {
        self.mis
    }
    #[inline]
    fn continuation(&self, _: f32) -> f32 {
        self.continuation
    }
    #[inline]
    fn site(&self) -> Site {
        self.site
    }
}

impl MergeVertex for CompactVertex {
    #[inline]
    fn throughput(&self) -> Rgb {
        CompactVertex::throughput(self)
    }
    #[inline]
    fn length(&self) -> u32 {
        CompactVertex::length(self)
    }
    #[inline]
    fn dir_fix(&self) -> Vec3 {
        CompactVertex::dir_fix(self)
    }
    #[inline]
    fn mis(&self) -> SubPathMis {
        CompactVertex::mis(self)
    }
    #[inline]
    fn continuation(&self, camera_continuation: f32) -> f32 {
        camera_continuation
    }
    #[inline]
    fn site(&self) -> Site {
        Site::Surface
    }
}

/// Longest light sub-path whose vertices a [`CompactVertex`] can store.
pub const MAX_COMPACT_LENGTH: u32 = 63;

/// A stored light vertex without its BSDF (40 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct CompactVertex {
    position: [f32; 3],
    throughput: [f32; 3],
    mis: [f32; 3],
    dir: [u16; 2],
}

impl CompactVertex {
    /// Packs a light vertex. `dir_fix` is the unit direction towards the previous vertex;
    /// `length` (segments from the light) must be at most [`MAX_COMPACT_LENGTH`].
    pub fn new(
        position: Vec3,
        throughput: Rgb,
        dir_fix: Vec3,
        length: u32,
        mis: &SubPathMis,
    ) -> CompactVertex {
        debug_assert!(length <= MAX_COMPACT_LENGTH);
        let mut floats = [
            throughput.x.abs(),
            throughput.y.abs(),
            throughput.z.abs(),
            mis.d_vcm.abs(),
            mis.c_vc.abs(),
            mis.c_vm.abs(),
        ];
        for (bit, v) in floats.iter_mut().enumerate() {
            if (length >> bit) & 1 == 1 {
                *v = f32::from_bits(v.to_bits() | 0x8000_0000);
            }
        }
        CompactVertex {
            position: position.to_array(),
            throughput: [floats[0], floats[1], floats[2]],
            mis: [floats[3], floats[4], floats[5]],
            dir: oct_encode(dir_fix),
        }
    }

    #[inline]
    pub fn throughput(&self) -> Rgb {
        Rgb::new(
            self.throughput[0].abs(),
            self.throughput[1].abs(),
            self.throughput[2].abs(),
        )
    }

    #[inline]
    pub fn mis(&self) -> SubPathMis {
        SubPathMis {
            d_vcm: self.mis[0].abs(),
            c_vc: self.mis[1].abs(),
            c_vm: self.mis[2].abs(),
            c_vm_vol: 0.0,
        }
    }

    /// Segments from the light to this vertex.
    #[inline]
    pub fn length(&self) -> u32 {
        let f = [
            self.throughput[0],
            self.throughput[1],
            self.throughput[2],
            self.mis[0],
            self.mis[1],
            self.mis[2],
        ];
        f.iter()
            .enumerate()
            .map(|(bit, v)| (v.to_bits() >> 31) << bit)
            .sum()
    }

    /// Unit direction towards the previous vertex of the light sub-path.
    #[inline]
    pub fn dir_fix(&self) -> Vec3 {
        oct_decode(self.dir)
    }
}

impl GridPoint for CompactVertex {
    #[inline(always)]
    fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }
}

/// A stored light vertex without its BSDF, in a scene with media (48 bytes): a
/// [`CompactVertex`] with the medium merging sum `c_vm_vol` (a surface photon's d_VM
/// reads it too once the sub-path passed a medium vertex [tech. rep. (63)]), the vertex's
/// kind, and its own continuation probability (in heterogeneous media the albedo, and so
/// the roulette, varies from point to point; the two-stage variant reads the light
/// vertex's too).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct CompactMediaVertex {
    base: CompactVertex,
    c_vm_vol: f32,
    /// The continuation probability (at most 1), negated at a medium vertex.
    continuation: f32,
}

impl CompactMediaVertex {
    /// Packs a light vertex of `site` that continues with probability `continuation`.
    pub fn new(
        position: Vec3,
        throughput: Rgb,
        dir_fix: Vec3,
        length: u32,
        mis: &SubPathMis,
        continuation: f32,
        site: Site,
    ) -> CompactMediaVertex {
        let continuation = continuation.abs();
        CompactMediaVertex {
            base: CompactVertex::new(position, throughput, dir_fix, length, mis),
            c_vm_vol: mis.c_vm_vol,
            continuation: match site {
                Site::Surface => continuation,
                Site::Medium => -continuation,
            },
        }
    }
}

impl MergeVertex for CompactMediaVertex {
    #[inline]
    fn throughput(&self) -> Rgb {
        self.base.throughput()
    }
    #[inline]
    fn length(&self) -> u32 {
        self.base.length()
    }
    #[inline]
    fn dir_fix(&self) -> Vec3 {
        self.base.dir_fix()
    }
    #[inline]
    fn mis(&self) -> SubPathMis {
        SubPathMis {
            c_vm_vol: self.c_vm_vol,
            ..self.base.mis()
        }
    }
    #[inline]
    fn continuation(&self, _: f32) -> f32 {
        self.continuation.abs()
    }
    #[inline]
    fn site(&self) -> Site {
        if self.continuation.is_sign_negative() {
            Site::Medium
        } else {
            Site::Surface
        }
    }
}

impl GridPoint for CompactMediaVertex {
    #[inline(always)]
    fn position(&self) -> Vec3 {
        self.base.position()
    }
}

/// What the memory-efficient variant keeps of a light vertex: [`CompactVertex`] in scenes
/// without media, [`CompactMediaVertex`] in scenes with them.
pub trait Compacted: MergeVertex + GridPoint + Copy + Send + Sync {
    /// The compact copy of `v`.
    fn of(v: &LightVertex) -> Self;
}

impl Compacted for CompactVertex {
    #[inline]
    fn of(v: &LightVertex) -> Self {
        v.compact()
    }
}

impl Compacted for CompactMediaVertex {
    #[inline]
    fn of(v: &LightVertex) -> Self {
        CompactMediaVertex::new(
            v.position,
            v.throughput,
            v.bsdf.world_dir_fix(),
            v.length,
            &v.mis,
            v.bsdf.continuation_prob(),
            v.bsdf.site(),
        )
    }
}

/// Octahedral encoding of a unit vector into two 16-bit integers.
fn oct_encode(v: Vec3) -> [u16; 2] {
    let l1 = v.x.abs() + v.y.abs() + v.z.abs();
    let (mut x, mut y) = if l1 > 0.0 {
        (v.x / l1, v.y / l1)
    } else {
        (0.0, 0.0)
    };
    if v.z < 0.0 {
        let (ox, oy) = (x, y);
        x = (1.0 - oy.abs()) * ox.signum();
        y = (1.0 - ox.abs()) * oy.signum();
    }
    let q = |t: f32| (((t.clamp(-1.0, 1.0) * 0.5 + 0.5) * 65535.0).round()) as u16;
    [q(x), q(y)]
}

fn oct_decode(e: [u16; 2]) -> Vec3 {
    let x = e[0] as f32 / 65535.0 * 2.0 - 1.0;
    let y = e[1] as f32 / 65535.0 * 2.0 - 1.0;
    let z = 1.0 - x.abs() - y.abs();
    let (x, y) = if z < 0.0 {
        ((1.0 - y.abs()) * x.signum(), (1.0 - x.abs()) * y.signum())
    } else {
        (x, y)
    };
    Vec3::new(x, y, z).normalize()
}

impl LightVertex<'_> {
    /// The compact copy of this vertex for merging.
    pub fn compact(&self) -> CompactVertex {
        CompactVertex::new(
            self.position,
            self.throughput,
            self.bsdf.world_dir_fix(),
            self.length,
            &self.mis,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    #[test]
    fn compact_vertex_is_40_bytes() {
        assert_eq!(std::mem::size_of::<CompactVertex>(), 40);
        assert_eq!(std::mem::size_of::<CompactMediaVertex>(), 48);
    }

    #[test]
    fn media_vertex_keeps_kind_continuation_and_volume_sum() {
        let mis = SubPathMis {
            d_vcm: 2.0,
            c_vc: 0.5,
            c_vm: 0.25,
            c_vm_vol: 7.0,
        };
        for (site, cont) in [
            (Site::Surface, 0.75),
            (Site::Medium, 0.5),
            (Site::Medium, 1.0),
        ] {
            let v = CompactMediaVertex::new(Vec3::X, Rgb::ONE, Vec3::Z, 9, &mis, cont, site);
            assert_eq!(v.site(), site);
            assert_eq!(v.continuation(0.1), cont);
            assert_eq!(MergeVertex::mis(&v), mis);
            assert_eq!(MergeVertex::length(&v), 9);
        }
    }

    #[test]
    fn round_trip_keeps_everything() {
        let mut rng = Rng::new(5, 0, 0);
        for length in 0..=MAX_COMPACT_LENGTH {
            let dir = uniform_sphere(rng.next_vec2()).0;
            let mis = SubPathMis {
                d_vcm: rng.next_f32() * 10.0,
                c_vc: rng.next_f32(),
                c_vm: 0.0,
                c_vm_vol: 0.0,
            };
            let p = Vec3::new(rng.next_f32(), -rng.next_f32(), 3.0);
            let t = Rgb::new(rng.next_f32(), 0.0, 25.0);
            let v = CompactVertex::new(p, t, dir, length, &mis);
            assert_eq!(v.length(), length);
            assert_eq!(v.position(), p);
            assert_eq!(v.throughput(), t);
            assert_eq!(v.mis(), mis);
            let back = v.dir_fix();
            assert!((back - dir).length() < 1e-4, "{dir:?} -> {back:?}");
        }
    }
}
