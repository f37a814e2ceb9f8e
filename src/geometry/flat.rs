//! Scenes of a few dozen primitives tested without a tree.
//!
//! For a box of a few walls nearly every ray overlaps nearly every node's bounds, so a
//! tree only adds traversal (box tests, child ordering, a stack, unpredictable branches)
//! to the primitive tests. [`Flat`] keeps the triangles in packets of [`LANES`] in
//! structure-of-arrays form and tests each packet with one branch-free lane loop, which
//! LLVM turns into 8-wide SIMD; spheres are tested one by one after the triangles.
//!
//! Each lane computes exactly what [`super::intersect_triangle_edges`] computes, in the
//! same operation order (no contraction into fused multiply-adds: Rust never contracts),
//! so distances are bit-identical to the tree's and the scalar test's.

use super::{intersect_sphere, Aabb, Hit, Ray, Shape};
use crate::math::Vec3;

/// Triangles per packet (one AVX register of `f32`).
pub const LANES: usize = 8;

/// Scenes with at most this many hittable primitives are tested flat instead of through
/// the 4-wide tree (measured on random scenes: see `flat_vs_tree_timing`).
pub const FLAT_MAX: usize = 48;

/// Up to [`LANES`] triangles as vertex `a` and edges `e1 = b - a`, `e2 = c - a`, one array
/// per coordinate. Unused lanes are all zero (a zero determinant: never hit).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
struct Packet {
    a: [[f32; LANES]; 3],
    e1: [[f32; LANES]; 3],
    e2: [[f32; LANES]; 3],
}

/// The hittable primitives of a small scene, flat.
#[derive(Clone, Debug, PartialEq)]
pub struct Flat {
    packets: Vec<Packet>,
    /// Per packet: conservative bounds of its triangles, `[min, max]` per axis, so that a
    /// ray passing beside them skips the packet.
    bounds: Vec<[[f32; 2]; 3]>,
    /// The caller's index of each lane's triangle (unused lanes: `u32::MAX`).
    ids: Vec<[u32; LANES]>,
    /// Centre, radius and the caller's index of each sphere.
    spheres: Vec<(Vec3, f32, u32)>,
}

impl Flat {
    /// The shapes `shapes[i]` for every `i` in `hittable` (indices into `shapes`), given in
    /// a spatially coherent order (the tree's leaf order), so that neighbours share packets;
    /// `bounds(i)` gives conservative bounds of shape `i`.
    pub fn new(
        shapes: &[Shape],
        hittable: impl Iterator<Item = u32>,
        bounds: impl Fn(u32) -> Aabb,
    ) -> Flat {
        let mut flat = Flat {
            packets: Vec::new(),
            bounds: Vec::new(),
            ids: Vec::new(),
            spheres: Vec::new(),
        };
        let mut lane = LANES;
        for i in hittable {
            match shapes[i as usize] {
                Shape::Triangle { a, b, c } => {
                    if lane == LANES {
                        flat.packets.push(Packet {
                            a: [[0.0; LANES]; 3],
                            e1: [[0.0; LANES]; 3],
                            e2: [[0.0; LANES]; 3],
                        });
                        flat.ids.push([u32::MAX; LANES]);
                        flat.bounds.push([[f32::INFINITY, -f32::INFINITY]; 3]);
                        lane = 0;
                    }
                    if let Some(pb) = flat.bounds.last_mut() {
                        let b = bounds(i);
                        for (k, axis) in pb.iter_mut().enumerate() {
                            axis[0] = axis[0].min(b.min[k]);
                            axis[1] = axis[1].max(b.max[k]);
                        }
                    }
                    let (e1, e2) = (b - a, c - a);
                    let (p, ids) = (flat.packets.last_mut(), flat.ids.last_mut());
                    if let (Some(p), Some(ids)) = (p, ids) {
                        for k in 0..3 {
                            p.a[k][lane] = a[k];
                            p.e1[k][lane] = e1[k];
                            p.e2[k][lane] = e2[k];
                        }
                        ids[lane] = i;
                    }
                    lane += 1;
                }
                Shape::Sphere { center, radius } => flat.spheres.push((center, radius, i)),
            }
        }
        flat
    }

    /// The closest hit with `t` in `(0, t_max)`, as [`super::bvh::Bvh::intersect`].
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let (o, d) = (ray.origin.to_array(), ray.dir.to_array());
        // Per lane: the closest distance found so far and whose it is.
        let mut best = [t_max; LANES];
        let mut best_id = [u32::MAX; LANES];
        let inv = super::reciprocal(ray.dir).to_array();
        // Culling by the closest hit so far instead of `t_max` was measured slower (the
        // horizontal minimum serialises the packets).
        for ((p, ids), b) in self.packets.iter().zip(&self.ids).zip(&self.bounds) {
            if !overlaps(b, o, inv, t_max) {
                continue;
            }
            let t = p.hits(o, d, &best);
            for i in 0..LANES {
                // Bit masks rather than `if`, so that the update stays a vector blend.
                let closer = 0u32.wrapping_sub((t[i] < best[i]) as u32);
                best[i] = f32::from_bits(t[i].to_bits() & closer | best[i].to_bits() & !closer);
                best_id[i] = ids[i] & closer | best_id[i] & !closer;
            }
        }
        let mut prim = u32::MAX;
        let mut closest = t_max;
        for i in 0..LANES {
            if best[i] < closest {
                closest = best[i];
                prim = best_id[i];
            }
        }
        for &(center, radius, id) in &self.spheres {
            if let Some(t) = intersect_sphere(ray, center, radius, closest) {
                closest = t;
                prim = id;
            }
        }
        (prim != u32::MAX).then_some(Hit { t: closest, prim })
    }

    /// Whether anything is hit with `t` in `(0, t_max)`, as [`super::bvh::Bvh::occluded`].
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let (o, d) = (ray.origin.to_array(), ray.dir.to_array());
        let limit = [t_max; LANES];
        let inv = super::reciprocal(ray.dir).to_array();
        for (p, b) in self.packets.iter().zip(&self.bounds) {
            if !overlaps(b, o, inv, t_max) {
                continue;
            }
            let t = p.hits(o, d, &limit);
            let mut any = false;
            for &ti in &t {
                any |= ti < f32::INFINITY;
            }
            if any {
                return true;
            }
        }
        self.spheres
            .iter()
            .any(|&(c, r, _)| intersect_sphere(ray, c, r, t_max).is_some())
    }
}

/// Whether the ray `o + t d` (`inv = 1 / d`) may meet box `b` for some `t` in
/// `[0, t_max]`: the tree's slab test (NaN from a ray in a slab plane ignored, the far
/// distance scaled up so that rounding never rejects a box the ray touches).
#[inline(always)]
fn overlaps(b: &[[f32; 2]; 3], o: [f32; 3], inv: [f32; 3], t_max: f32) -> bool {
    let mut t0 = 0.0f32;
    let mut t1 = t_max * super::bvh::FAR_SCALE;
    for a in 0..3 {
        let near = inv[a].is_sign_negative() as usize;
        let tn = (b[a][near] - o[a]) * inv[a];
        let tf = (b[a][1 - near] - o[a]) * inv[a] * super::bvh::FAR_SCALE;
        t0 = if tn > t0 { tn } else { t0 };
        t1 = if tf < t1 { tf } else { t1 };
    }
    t0 <= t1
}

impl Packet {
    /// Per lane: the distance of the hit with `t` in `(0, t_max[lane])`, `+inf` if none.
    /// The operations of `intersect_triangle_edges` (glam's `cross` and `dot` orders).
    #[inline(always)]
    fn hits(&self, o: [f32; 3], d: [f32; 3], t_max: &[f32; LANES]) -> [f32; LANES] {
        let mut out = [f32::INFINITY; LANES];
        for i in 0..LANES {
            let (e1x, e1y, e1z) = (self.e1[0][i], self.e1[1][i], self.e1[2][i]);
            let (e2x, e2y, e2z) = (self.e2[0][i], self.e2[1][i], self.e2[2][i]);
            // p = dir x e2
            let px = d[1] * e2z - e2y * d[2];
            let py = d[2] * e2x - e2z * d[0];
            let pz = d[0] * e2y - e2x * d[1];
            let det = e1x * px + e1y * py + e1z * pz;
            let inv = 1.0 / det;
            let sx = o[0] - self.a[0][i];
            let sy = o[1] - self.a[1][i];
            let sz = o[2] - self.a[2][i];
            let u = (sx * px + sy * py + sz * pz) * inv;
            // q = s x e1
            let qx = sy * e1z - e1y * sz;
            let qy = sz * e1x - e1z * sx;
            let qz = sx * e1y - e1x * sy;
            let v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv;
            let t = (e2x * qx + e2y * qy + e2z * qz) * inv;
            // Non-short-circuiting `&` keeps the lane loop branch-free.
            let ok = (det != 0.0)
                & (det.abs() < f32::INFINITY)
                & (0.0..=1.0).contains(&u)
                & !((v < 0.0) | (u + v > 1.0))
                & (t > 0.0)
                & (t < t_max[i]);
            out[i] = if ok { t } else { f32::INFINITY };
        }
        out
    }
}
