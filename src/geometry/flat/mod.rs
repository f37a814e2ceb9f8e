//! Scenes of a few dozen primitives tested without a tree.
//!
//! For a box of a few walls nearly every ray overlaps nearly every node's bounds, so a
//! tree only adds traversal (box tests, child ordering, a stack, unpredictable branches)
//! to the primitive tests. [`Flat`] keeps the triangles in packets of [`LANES`] in
//! structure-of-arrays form and tests each packet with one branch-free lane loop, which
//! LLVM turns into 8-wide SIMD; spheres (and disks and cylinders) are tested one by one
//! after the triangles (before them for bounded shadow segments, which spheres block far
//! more often than walls). One
//! vector slab test over the packets' boxes tells which packets a ray may meet, and only
//! those are tested. The walls of a room (the triangles on the faces of the bounding box)
//! get packets of their own, one face each: such a packet's box is flat and tight, and a
//! ray from inside the room overlaps only the wall it leaves through.
//!
//! A wall that is one axis-aligned rectangle split into two triangles (each wall of the
//! built-in boxes) is tested by the slab test alone: its packet's box is the rectangle
//! itself, so a ray that overlaps it hits it, at the plane distance the slab test computed
//! (see [`Rect`]; the closest-hit query's triangle test for the walls was a fifth of its
//! cost). Every other lane computes exactly what [`super::intersect_triangle_edges`]
//! computes, in the same operation order (no contraction into fused multiply-adds: Rust
//! never contracts), so its distances are bit-identical to the tree's and the scalar
//! test's; a rectangle's differ from its triangles' by a few units in the last place.

use super::cylinder::intersect_cylinder;
use super::{intersect_disk, intersect_sphere, Aabb, Hit, Ray, Shape};
use crate::math::Vec3;
#[cfg(target_arch = "x86_64")]
use crate::platform::isa;

/// Triangles per packet (one AVX register of `f32`).
pub const LANES: usize = 8;

/// Scenes with at most this many hittable primitives are tested flat instead of through
/// the 4-wide tree: where the two cost the same on random scenes (`flat_vs_tree_timing`
/// measures it; docs/performance.md has the figures).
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

/// Bounds of up to [`LANES`] packets, one lane per packet, `[min, max]` per axis. Unused
/// lanes are empty (`+inf` minimum, `-inf` maximum): no ray meets them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
struct PacketBounds {
    lo: [[f32; LANES]; 3],
    hi: [[f32; LANES]; 3],
    /// Per axis, all bits set in the lanes of rectangle packets (see [`Rect`]) that lie
    /// in a plane normal to that axis; zero elsewhere.
    plane_axis: [[f32; LANES]; 3],
    /// Bit `j` set if packet `j` is a rectangle: its box is the rectangle itself, flat in
    /// one axis, and a ray overlapping it hits it.
    rects: u32,
}

impl PacketBounds {
    const EMPTY: PacketBounds = PacketBounds {
        lo: [[f32::INFINITY; LANES]; 3],
        hi: [[f32::NEG_INFINITY; LANES]; 3],
        plane_axis: [[0.0; LANES]; 3],
        rects: 0,
    };

    /// [`PacketBounds::overlapping`], and per lane the distance of the hit if the lane is a
    /// rectangle that the ray overlaps within `(0, t_max)`: its plane's, the slab test's own
    /// near distance in the flat axis (`+inf` in the other lanes).
    #[inline(always)]
    fn overlapping_planes<L: Lanes>(
        &self,
        o: [f32; 3],
        inv: [f32; 3],
        t_max: f32,
    ) -> (u32, [f32; LANES]) {
        let mut t0 = [0.0f32; LANES];
        let mut t1 = [t_max * super::FAR_SCALE; LANES];
        let mut plane = [f32::INFINITY; LANES];
        for a in 0..3 {
            let (near, far) = if inv[a].is_sign_negative() {
                (&self.hi[a], &self.lo[a])
            } else {
                (&self.lo[a], &self.hi[a])
            };
            let tn = L::scaled_distance(near, o[a], inv[a], 1.0);
            let tf = L::scaled_distance(far, o[a], inv[a], super::FAR_SCALE);
            t0 = L::larger(tn, t0);
            t1 = L::smaller(tf, t1);
            plane = L::select(&self.plane_axis[a], tn, plane);
        }
        (L::le_mask(t0, t1), L::hits_within(t0, t1, plane, t_max))
    }

    /// Bit `j` set if the ray `o + t d` (`inv = 1 / d`) may meet box `j` for some `t` in
    /// `[0, t_max]`: per lane the tree's slab test (NaN from a ray in a slab plane ignored,
    /// the far distance scaled up so that rounding never rejects a box the ray touches).
    #[inline(always)]
    fn overlapping<L: Lanes>(&self, o: [f32; 3], inv: [f32; 3], t_max: f32) -> u32 {
        let mut t0 = [0.0f32; LANES];
        let mut t1 = [t_max * super::FAR_SCALE; LANES];
        for a in 0..3 {
            // The near and far planes depend only on the ray's direction.
            let (near, far) = if inv[a].is_sign_negative() {
                (&self.hi[a], &self.lo[a])
            } else {
                (&self.lo[a], &self.hi[a])
            };
            let tn = L::scaled_distance(near, o[a], inv[a], 1.0);
            let tf = L::scaled_distance(far, o[a], inv[a], super::FAR_SCALE);
            t0 = L::larger(tn, t0);
            t1 = L::smaller(tf, t1);
        }
        L::le_mask(t0, t1)
    }
}

mod lanes;

use lanes::{Lanes, Portable};

/// `hittable` in packet order, each with whether it starts a new group: first, per face
/// of the triangles' bounding box, the triangles that lie on that face (the walls of a
/// room), then the others in the given order.
///
/// A packet of one wall's triangles has flat, tight bounds, and a ray from inside a closed
/// room overlaps only the wall it leaves through (the others lie behind it, at negative
/// distances): one packet test where walls mixed with other triangles in the tree's leaf
/// order overlap nearly every ray.
fn by_bounding_face(shapes: &[Shape], hittable: &[u32]) -> Vec<(u32, bool)> {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &i in hittable {
        if let Shape::Triangle { a, b, c } = shapes[i as usize] {
            lo = lo.min(a.min(b).min(c));
            hi = hi.max(a.max(b).max(c));
        }
    }
    let face = |i: u32| match shapes[i as usize] {
        Shape::Triangle { a, b, c } => (0..3).find_map(|k| {
            let on = |plane: f32| a[k] == plane && b[k] == plane && c[k] == plane;
            if on(lo[k]) {
                Some(2 * k)
            } else if on(hi[k]) {
                Some(2 * k + 1)
            } else {
                None
            }
        }),
        Shape::Sphere { .. } | Shape::Disk { .. } | Shape::Cylinder { .. } => None,
    };
    let faces: Vec<Option<usize>> = hittable.iter().map(|&i| face(i)).collect();
    let mut out = Vec::with_capacity(hittable.len());
    for group in (0..6).map(Some).chain([None]) {
        let mut first = true;
        for (&i, &f) in hittable.iter().zip(&faces) {
            if f == group {
                out.push((i, first));
                first = false;
            }
        }
    }
    out
}

/// The hittable primitives of a small scene, flat.
#[derive(Clone, Debug, PartialEq)]
pub struct Flat {
    packets: Vec<Packet>,
    /// Conservative bounds of the packets' triangles, [`LANES`] packets to a group (lane
    /// `j` of group `g` bounds packet `LANES * g + j`), so that one vector slab test tells
    /// which packets a ray may meet and a ray passing beside a packet skips it.
    bounds: Vec<PacketBounds>,
    /// The caller's index of each lane's triangle (unused lanes: `u32::MAX`).
    ids: Vec<[u32; LANES]>,
    /// Per packet, the rectangle it is (see [`Rect`]), if it is one.
    rects: Vec<Option<Rect>>,
    /// Centre, radius and the caller's index of each sphere.
    spheres: Vec<(Vec3, f32, u32)>,
    /// Centre, normal, radius and the caller's index of each disk.
    disks: Vec<(Vec3, Vec3, f32, u32)>,
    /// Base, axis, radius, length and the caller's index of each cylinder.
    cylinders: Vec<(Vec3, Vec3, f32, f32, u32)>,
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
            rects: Vec::new(),
            spheres: Vec::new(),
            disks: Vec::new(),
            cylinders: Vec::new(),
        };
        let mut lane = LANES;
        let hittable: Vec<u32> = hittable.collect();
        for (i, first) in by_bounding_face(shapes, &hittable) {
            if first {
                // Each group starts a packet of its own.
                lane = LANES;
            }
            match shapes[i as usize] {
                Shape::Triangle { a, b, c } => {
                    if lane == LANES {
                        flat.packets.push(Packet {
                            a: [[0.0; LANES]; 3],
                            e1: [[0.0; LANES]; 3],
                            e2: [[0.0; LANES]; 3],
                        });
                        flat.ids.push([u32::MAX; LANES]);
                        if (flat.packets.len() - 1) % LANES == 0 {
                            flat.bounds.push(PacketBounds::EMPTY);
                        }
                        lane = 0;
                    }
                    let j = (flat.packets.len() - 1) % LANES;
                    if let Some(pb) = flat.bounds.last_mut() {
                        let b = bounds(i);
                        for k in 0..3 {
                            pb.lo[k][j] = pb.lo[k][j].min(b.min[k]);
                            pb.hi[k][j] = pb.hi[k][j].max(b.max[k]);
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
                Shape::Disk {
                    center,
                    normal,
                    radius,
                } => flat.disks.push((center, normal, radius, i)),
                Shape::Cylinder {
                    base,
                    axis,
                    radius,
                    length,
                    ..
                } => flat.cylinders.push((base, axis, radius, length, i)),
            }
        }
        flat.rects = vec![None; flat.packets.len()];
        for (k, ids) in flat.ids.iter().enumerate() {
            let &[i0, i1, i2, ..] = ids;
            let triangle = |i: u32| match shapes.get(i as usize) {
                Some(&Shape::Triangle { a, b, c }) => Some([a, b, c]),
                _ => None,
            };
            let (Some(t0), Some(t1), true) = (triangle(i0), triangle(i1), i2 == u32::MAX) else {
                continue;
            };
            let (Some((rect, axis, lo, hi)), Some(pb)) =
                (Rect::of([t0, t1], [i0, i1]), flat.bounds.get_mut(k / LANES))
            else {
                continue;
            };
            // The rectangle's exact box (the caller's bounds are padded): the slab test is
            // then the rectangle's intersection test.
            let j = k % LANES;
            for a in 0..3 {
                pb.lo[a][j] = lo[a];
                pb.hi[a][j] = hi[a];
            }
            pb.plane_axis[axis][j] = f32::from_bits(u32::MAX);
            pb.rects |= 1 << j;
            flat.rects[k] = Some(rect);
        }
        flat
    }

    /// The closest hit with `t` in `(0, t_max)`, as [`super::bvh::Bvh::intersect`].
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if isa::has_x86_64_v3() {
            // The processor has AVX (see `lanes::Avx`).
            return self.intersect_with::<lanes::Avx>(ray, t_max);
        }
        self.intersect_portable(ray, t_max)
    }

    /// [`Flat::intersect`] with the portable lane operations: out of line on x86-64, so that
    /// the walks' x86-64-v3 copies, which never take it, hold only the AVX version inline.
    #[cfg_attr(target_arch = "x86_64", inline(never))]
    #[cfg_attr(not(target_arch = "x86_64"), inline(always))]
    fn intersect_portable(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        self.intersect_with::<Portable>(ray, t_max)
    }

    /// [`Flat::intersect`] with the lane operations of `L`.
    #[inline(always)]
    fn intersect_with<L: Lanes>(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let (o, d) = (ray.origin.to_array(), ray.dir.to_array());
        // Per lane: the closest distance found so far and whose it is.
        let mut best = [t_max; LANES];
        let mut best_id = [u32::MAX; LANES];
        let inv = super::reciprocal(ray.dir).to_array();
        // Culled by `t_max`, not by the closest hit so far: that needs a horizontal minimum
        // between packets, which serialises them.
        // Only the packets whose bit is set, by index from the mask (with the walls in
        // packets of their own usually one of five), not a branch per packet (see
        // docs/performance.md).
        // The closest rectangle and its packet: a rectangle overlapping the ray is hit at
        // its plane's distance, which the slab test has computed (no triangle test).
        let (mut rect_t, mut rect_k) = (t_max, usize::MAX);
        for (g, b) in self.bounds.iter().enumerate() {
            // Without a branch on whether any is hit (a ray leaving through the room's
            // open side hits none): the closest of the lanes, kept by selection.
            let (overlap, hit) = b.overlapping_planes::<L>(o, inv, t_max);
            let m = L::min_lane(hit);
            let k = LANES * g + (L::eq_mask(hit, m).trailing_zeros() as usize).min(LANES - 1);
            let closer = m < rect_t;
            rect_k = if closer { k } else { rect_k };
            rect_t = if closer { m } else { rect_t };
            let mut todo = overlap & !b.rects;
            while todo != 0 {
                let k = LANES * g + todo.trailing_zeros() as usize;
                todo &= todo - 1;
                let (Some(p), Some(ids)) = (self.packets.get(k), self.ids.get(k)) else {
                    break;
                };
                let t = p.hits(o, d, &best);
                for i in 0..LANES {
                    // Bit masks rather than `if`, so that the update stays a vector blend.
                    let closer = 0u32.wrapping_sub((t[i] < best[i]) as u32);
                    best[i] = f32::from_bits(t[i].to_bits() & closer | best[i].to_bits() & !closer);
                    best_id[i] = ids[i] & closer | best_id[i] & !closer;
                }
            }
        }
        // The smallest distance and the first lane holding it, which is what a scan keeping
        // the first strictly smaller one finds. A lane still at `t_max` found nothing (hits
        // are strictly closer than `t_max`).
        let closest_lane = L::min_lane(best);
        let mut prim = u32::MAX;
        let mut closest = t_max;
        if closest_lane < t_max {
            closest = closest_lane;
            prim = best_id[L::eq_mask(best, closest_lane).trailing_zeros() as usize];
        }
        if rect_t < closest {
            if let Some(Some(r)) = self.rects.get(rect_k) {
                closest = rect_t;
                prim = r.id_at(ray.at(rect_t));
            }
        }
        for &(center, radius, id) in &self.spheres {
            if let Some(t) = intersect_sphere(ray, center, radius, closest) {
                closest = t;
                prim = id;
            }
        }
        for &(center, normal, radius, id) in &self.disks {
            if let Some(t) = intersect_disk(ray, center, normal, radius, closest) {
                closest = t;
                prim = id;
            }
        }
        for &(base, axis, radius, length, id) in &self.cylinders {
            if let Some(t) = intersect_cylinder(ray, base, axis, radius, length, closest) {
                closest = t;
                prim = id;
            }
        }
        (prim != u32::MAX).then_some(Hit { t: closest, prim })
    }

    /// Whether anything is hit with `t` in `(0, t_max)`, as [`super::bvh::Bvh::occluded`].
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        #[cfg(target_arch = "x86_64")]
        if isa::has_x86_64_v3() {
            // The processor has AVX (see `lanes::Avx`).
            return self.occluded_with::<lanes::Avx>(ray, t_max);
        }
        self.occluded_portable(ray, t_max)
    }

    /// [`Flat::occluded`] with the portable lane operations: out of line on x86-64, so that
    /// the walks' x86-64-v3 copies, which never take it, hold only the AVX version inline.
    #[cfg_attr(target_arch = "x86_64", inline(never))]
    #[cfg_attr(not(target_arch = "x86_64"), inline(always))]
    fn occluded_portable(&self, ray: &Ray, t_max: f32) -> bool {
        self.occluded_with::<Portable>(ray, t_max)
    }

    /// Whether a sphere or a disk is hit with `t` in `(0, t_max)`. Plain loops, always
    /// inlined, so that they are compiled into the walks' instruction-set copies.
    #[inline(always)]
    fn sphere_blocks(&self, ray: &Ray, t_max: f32) -> bool {
        for &(c, r, _) in &self.spheres {
            if intersect_sphere(ray, c, r, t_max).is_some() {
                return true;
            }
        }
        for &(c, n, r, _) in &self.disks {
            if intersect_disk(ray, c, n, r, t_max).is_some() {
                return true;
            }
        }
        for &(b, a, r, l, _) in &self.cylinders {
            if intersect_cylinder(ray, b, a, r, l, t_max).is_some() {
                return true;
            }
        }
        false
    }

    /// [`Flat::occluded`] with the lane operations of `L`.
    #[inline(always)]
    fn occluded_with<L: Lanes>(&self, ray: &Ray, t_max: f32) -> bool {
        // A segment between two points of a closed room crosses no wall, so what blocks it
        // is mostly an object in the room: spheres first. An unbounded ray leaves through a
        // wall: triangles first.
        if t_max < f32::INFINITY && self.sphere_blocks(ray, t_max) {
            return true;
        }
        let (o, d) = (ray.origin.to_array(), ray.dir.to_array());
        let limit = [t_max; LANES];
        let inv = super::reciprocal(ray.dir).to_array();
        for (g, b) in self.bounds.iter().enumerate() {
            let mut todo = if t_max == f32::INFINITY {
                // An unbounded ray overlapping a rectangle ahead of it is blocked. (A bounded
                // one takes the triangle test, whose distances the caller's `t_max` may have
                // come from, so that a hit at exactly `t_max` is not counted.)
                let (overlap, hit) = b.overlapping_planes::<L>(o, inv, t_max);
                if L::lt_mask(hit, [f32::INFINITY; LANES]) != 0 {
                    return true;
                }
                overlap & !b.rects
            } else {
                b.overlapping::<L>(o, inv, t_max)
            };
            while todo != 0 {
                let k = LANES * g + todo.trailing_zeros() as usize;
                todo &= todo - 1;
                let Some(p) = self.packets.get(k) else {
                    break;
                };
                let t = p.hits(o, d, &limit);
                let mut any = false;
                for &ti in &t {
                    any |= ti < f32::INFINITY;
                }
                if any {
                    return true;
                }
            }
        }
        t_max == f32::INFINITY && self.sphere_blocks(ray, t_max)
    }
}

/// A packet of two triangles that split an axis-aligned rectangle along a diagonal (the
/// wall of a box). Its box in [`PacketBounds`] is the rectangle itself, so the slab test
/// is its intersection test: overlap means a hit at the plane's distance (rounded
/// differently from the triangle test's distance, by a few units in the last place, and
/// with the slab test's margin of a few units at the edges).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    /// A normal of the diagonal in the rectangle's plane, and its offset: a point `x` of
    /// the rectangle lies on its positive side where `side . x > offset`.
    side: Vec3,
    offset: f32,
    /// The caller's index of the triangle on the positive side of the diagonal, then of
    /// the other.
    ids: [u32; 2],
}

impl Rect {
    /// The rectangle that triangles `t` (indices `ids`) form, with its plane's axis and
    /// its exact box; `None` unless every vertex is a corner of the triangles' bounding
    /// box, flat in exactly one axis, and the triangles share a diagonal.
    fn of(t: [[Vec3; 3]; 2], ids: [u32; 2]) -> Option<(Rect, usize, Vec3, Vec3)> {
        let all = t.iter().flatten();
        let lo = all
            .clone()
            .fold(Vec3::splat(f32::INFINITY), |m, &x| m.min(x));
        let hi = all.fold(Vec3::splat(f32::NEG_INFINITY), |m, &x| m.max(x));
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        let flat: Vec<usize> = (0..3).filter(|&a| lo[a] == hi[a]).collect();
        let &[axis] = flat.as_slice() else {
            return None;
        };
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        // Corner number: bit 0 for hi in u, bit 1 for hi in v.
        let corner = |x: Vec3| -> Option<u8> {
            let cu = if x[u] == lo[u] {
                0
            } else if x[u] == hi[u] {
                1
            } else {
                return None;
            };
            let cv = if x[v] == lo[v] {
                0
            } else if x[v] == hi[v] {
                2
            } else {
                return None;
            };
            Some(cu | cv)
        };
        let mut sets = [0u8; 2];
        for (set, tri) in sets.iter_mut().zip(&t) {
            for &x in tri {
                *set |= 1 << corner(x)?;
            }
            if set.count_ones() != 3 {
                return None;
            }
        }
        let shared = sets[0] & sets[1];
        if sets[0] | sets[1] != 0b1111 || !(shared == 0b1001 || shared == 0b0110) {
            return None;
        }
        let at = |c: u32| {
            [
                if c & 1 == 0 { lo[u] } else { hi[u] },
                if c & 2 == 0 { lo[v] } else { hi[v] },
            ]
        };
        let (p, q) = (at(shared.trailing_zeros()), at(7 - shared.leading_zeros()));
        let r0 = at((sets[0] & !shared).trailing_zeros());
        // (d_u, d_v) turned by a right angle, in 3D (no component along the plane's axis,
        // so that the test needs no indexing by axis).
        let mut side = Vec3::ZERO;
        side[u] = -(q[1] - p[1]);
        side[v] = q[0] - p[0];
        let mut p3 = lo;
        (p3[u], p3[v]) = (p[0], p[1]);
        let mut r3 = lo;
        (r3[u], r3[v]) = (r0[0], r0[1]);
        let offset = side.dot(p3);
        let ids = if side.dot(r3) > offset {
            ids
        } else {
            [ids[1], ids[0]]
        };
        Some((Rect { side, offset, ids }, axis, lo, hi))
    }

    /// The caller's index of the triangle holding point `x` of the rectangle (either one
    /// on the diagonal, within rounding).
    #[inline(always)]
    fn id_at(&self, x: Vec3) -> u32 {
        self.ids[usize::from(self.side.dot(x) <= self.offset)]
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    /// The two triangles of the quad `o`, `o + u`, `o + u + v`, `o + v`.
    fn quad(o: Vec3, u: Vec3, v: Vec3) -> [Shape; 2] {
        [
            Shape::Triangle {
                a: o,
                b: o + u,
                c: o + u + v,
            },
            Shape::Triangle {
                a: o,
                b: o + u + v,
                c: o + v,
            },
        ]
    }

    /// An open box (no front wall at y = -1) whose back wall is tiled 3 x 4 (more triangles
    /// than a packet holds), with a lamp's quad in the ceiling's plane and spheres, disks,
    /// cylinders and small triangles inside.
    fn room(rng: &mut Rng) -> Vec<Shape> {
        let (x, y, z) = (Vec3::X * 2.0, Vec3::Y * 2.0, Vec3::Z * 2.0);
        let c = Vec3::splat(-1.0);
        let mut shapes = Vec::new();
        shapes.extend(quad(c, x, y)); // floor
        shapes.extend(quad(c + z, x, y)); // ceiling
        shapes.extend(quad(c, y, z)); // left
        shapes.extend(quad(c + x, y, z)); // right
        for i in 0..3 {
            for j in 0..4 {
                let o = c + y + x * (i as f32 / 3.0) + z * (j as f32 / 4.0);
                shapes.extend(quad(o, x / 3.0, z / 4.0)); // back, tiled
            }
        }
        shapes.extend(quad(
            Vec3::new(-0.2, -0.2, 1.0),
            Vec3::X * 0.4,
            Vec3::Y * 0.4,
        ));
        for _ in 0..6 {
            let centre = (rng.next_vec3() * 2.0 - Vec3::ONE) * 0.7;
            let kind = rng.next_f32();
            if kind < 0.35 {
                shapes.push(Shape::Sphere {
                    center: centre,
                    radius: 0.2,
                });
            } else if kind < 0.5 {
                shapes.push(Shape::Disk {
                    center: centre,
                    normal: uniform_sphere(rng.next_vec2()).0,
                    radius: 0.25,
                });
            } else if kind < 0.65 {
                shapes.push(Shape::Cylinder {
                    base: centre,
                    axis: uniform_sphere(rng.next_vec2()).0,
                    radius: 0.15,
                    length: 0.4,
                    inward: false,
                });
            } else {
                let mut v = || centre + uniform_sphere(rng.next_vec2()).0 * 0.3;
                shapes.push(Shape::Triangle {
                    a: v(),
                    b: v(),
                    c: v(),
                });
            }
        }
        shapes
    }

    #[test]
    fn walls_get_packets_of_their_own() {
        let mut rng = Rng::new(3, 1, 4);
        let shapes = room(&mut rng);
        let all: Vec<u32> = (0..shapes.len() as u32).collect();
        let order = by_bounding_face(&shapes, &all);
        assert_eq!(order.len(), shapes.len());
        let mut seen: Vec<u32> = order.iter().map(|&(i, _)| i).collect();
        seen.sort_unstable();
        assert_eq!(seen, all, "every shape once");
        // Groups: left, right, back (24 triangles), floor, ceiling (with the lamp's quad in
        // its plane), the rest.
        let starts: Vec<usize> = order
            .iter()
            .enumerate()
            .filter(|(_, &(_, first))| first)
            .map(|(k, _)| k)
            .collect();
        assert_eq!(starts, [0, 2, 4, 28, 30, 34]);
        let flat = Flat::new(&shapes, all.iter().copied(), |i| {
            shapes[i as usize].bounds()
        });
        // 1 + 1 + 3 + 1 + 1 wall packets, then the small triangles'.
        let triangles = shapes
            .iter()
            .filter(|s| matches!(s, Shape::Triangle { .. }))
            .count();
        assert_eq!(flat.packets.len(), 7 + (triangles - 34).div_ceil(LANES));
    }

    /// The room's single-quad walls become rectangles (not the tiled back wall, nor the
    /// ceiling with the lamp's quad in its plane), and the rectangle test finds the
    /// triangle each hit lies in at the triangle test's distance (within a few units in
    /// the last place), or misses only at an edge.
    #[test]
    fn quad_walls_are_rectangles_hit_like_their_triangles() {
        let mut rng = Rng::new(4, 4, 4);
        let shapes = room(&mut rng);
        let all: Vec<u32> = (0..shapes.len() as u32).collect();
        let flat = Flat::new(&shapes, all.iter().copied(), |i| {
            shapes[i as usize].bounds()
        });
        let rect_ids: Vec<u32> = flat.rects.iter().flatten().flat_map(|r| r.ids).collect();
        let mut sorted = rect_ids.clone();
        sorted.sort_unstable();
        // floor 0-1, left 4-5, right 6-7 (`room`'s order).
        assert_eq!(sorted, [0, 1, 4, 5, 6, 7]);
        let mut hits = [0usize; 2];
        for k in 0..40_000 {
            let origin = (rng.next_vec3() * 2.0 - Vec3::ONE) * 0.99;
            let dir = uniform_sphere(rng.next_vec2()).0;
            let ray = Ray::new(origin, dir);
            let t_max = if k % 3 == 0 { 0.5 } else { f32::INFINITY };
            let expect = shapes
                .iter()
                .enumerate()
                .filter_map(|(i, s)| s.intersect(&ray, t_max).map(|t| (t, i as u32)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let got = flat.intersect(&ray, t_max);
            match (expect, got) {
                (Some((t, id)), Some(h)) if rect_ids.contains(&id) => {
                    assert!(
                        (t - h.t).abs() <= 4.0 * f32::EPSILON * t,
                        "{ray:?}: {t} vs {h:?}"
                    );
                    assert_eq!(id, h.prim, "{ray:?}: {t}");
                    hits[0] += 1;
                }
                (Some((t, id)), Some(h)) => {
                    assert_eq!((t, id), (h.t, h.prim), "{ray:?}");
                    hits[1] += 1;
                }
                (None, None) => {}
                (e, g) => panic!("expected {e:?}, got {g:?}: {ray:?} {t_max}"),
            }
            if t_max == f32::INFINITY {
                // Unbounded rays take the rectangle test in `occluded` too.
                assert_eq!(flat.occluded(&ray, t_max), expect.is_some(), "{ray:?}");
            }
        }
        assert!(hits[0] > 10_000 && hits[1] > 5_000, "{hits:?}");
    }

    #[test]
    fn rooms_match_brute_force() {
        let mut rng = Rng::new(9, 2, 6);
        let mut hits = 0;
        for _ in 0..40 {
            let shapes = room(&mut rng);
            let flat = Flat::new(&shapes, 0..shapes.len() as u32, |i| {
                shapes[i as usize].bounds()
            });
            for k in 0..500 {
                // Mostly from inside the room, some from in front of its open side and
                // from outside its walls; axis-parallel directions too.
                let origin = match k % 4 {
                    0 => Vec3::new(0.0, -3.0, 0.0) + (rng.next_vec3() - 0.5) * 0.5,
                    1 => (rng.next_vec3() * 2.0 - Vec3::ONE) * 1.5,
                    _ => (rng.next_vec3() * 2.0 - Vec3::ONE) * 0.99,
                };
                let dir = if k % 7 == 0 {
                    [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z][k / 7 % 6]
                } else {
                    uniform_sphere(rng.next_vec2()).0
                };
                let ray = Ray::new(origin, dir);
                let t_max = if k % 3 == 0 { 1.0 } else { f32::INFINITY };
                let expect = shapes
                    .iter()
                    .enumerate()
                    .filter_map(|(i, s)| s.intersect(&ray, t_max).map(|t| (t, i as u32)))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let got = flat.intersect(&ray, t_max);
                match (expect, got) {
                    (None, None) => {}
                    (Some((t, _)), Some(h)) => {
                        assert_eq!(t, h.t, "{ray:?} {t_max}");
                        hits += 1;
                    }
                    (e, g) => panic!("expected {e:?}, got {g:?}: {ray:?} {t_max}"),
                }
                assert_eq!(
                    flat.occluded(&ray, t_max),
                    expect.is_some(),
                    "{ray:?} {t_max}"
                );
            }
        }
        assert!(hits > 8_000, "only {hits} hits");
    }
}
