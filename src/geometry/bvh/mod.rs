//! Bounding volume hierarchy over all primitives of a scene.
//!
//! [`Bvh::build`] runs a binned surface-area-heuristic (SAH) build into a binary tree of
//! 32-byte nodes (the two children of an interior node side by side in one pair), then
//! collapses it into 4-wide nodes for traversal: each holds the boxes of up to four
//! children in structure-of-arrays form, so one 4-lane slab test (plain lane loops that
//! LLVM vectorises) covers them all. The BVH owns a copy of the primitives reordered so
//! that each leaf's are contiguous, with the triangle edges precomputed (the values
//! `Shape::intersect` computes, so the distances are bit-identical), plus the map back
//! to the caller's indices.
//!
//! Traversal ([`Bvh::intersect`], [`Bvh::occluded`]) uses a precomputed inverse ray
//! direction and a slab test that tolerates zero direction components (the `0 * inf =
//! NaN` produced by a ray lying in a slab plane is ignored instead of poisoning the
//! interval), made conservative with pbrt's `1 + 2 * gamma(3)` factor. The closest-hit
//! search visits the children hit in the order of their entry distances; a fixed-size
//! stack holds the farther ones with their entry distances (skipped on pop once a
//! closer hit is known), and the search interval shrinks as hits are found. The
//! any-hit search returns at the first hit, in no particular order.
//!
//! A leaf's primitives are tested one at a time. Testing a leaf's triangles as one SoA
//! packet (4 lanes, SSE Möller-Trumbore in the scalar operation order, so bit-identical;
//! or 8-lane AVX packets with leaves of up to 8) did not pay: traversal, not the leaf
//! tests, dominates `intersect`, and a packet costs an extra leaf-to-packet lookup and a
//! second copy of the triangles (docs/performance.md has the measurements).
//!
//! Scenes of at most [`FLAT_MAX`](super::flat::FLAT_MAX) hittable primitives (the
//! SmallVCM boxes) are queried without the tree: [`super::flat`] tests all their
//! triangles in 8-lane packets, which costs fewer cycles than traversal when every ray
//! overlaps nearly every box. The tree is still built (cheap at that size) and
//! [`Bvh::build_tree`] gives one that always traverses it.
//!
//! The build is deterministic: large subtrees are built in parallel with rayon, but each
//! subtree depends only on its own primitives and the pieces are joined in a fixed
//! order, so the nodes are identical whatever the thread count.
//!
//! The code is split by what it does: [`build`] makes the tree (binned SAH, then the
//! collapse to 4-wide nodes), [`traverse`] answers the queries; this file holds the
//! layout both share and the type's contract.

mod build;
mod traverse;

use super::cylinder::{cylinder_hits, intersect_cylinder};
use super::flat::Flat;
use super::{
    intersect_disk, intersect_sphere, intersect_triangle_edges, sphere_hits, Aabb, Ray, Shape,
};
use crate::math::Vec3;

/// Bound on the tree depth (binary, hence also 4-wide); see `traverse::STACK4`.
const STACK_SIZE: usize = 64;

/// A flattened BVH node (32 bytes).
///
/// Leaf (`count >= 1`): `offset` is the first of its `count` primitives in
/// `Bvh::shapes`. Interior (`count == 0`): `offset` is the index of the pair holding
/// its two children in `Bvh::pairs`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
struct Node {
    min: [f32; 3],
    offset: u32,
    max: [f32; 3],
    count: u32,
}

/// The two children of an interior node: one cache line.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct NodePair([Node; 2]);

/// A bounding volume hierarchy over a slice of [`Shape`]s.
///
/// Built once with [`Bvh::build`]; queried with [`Bvh::intersect`] (closest hit) and
/// [`Bvh::occluded`] (any hit). Both consider hits at distances `t` with `0 < t < t_max`
/// exactly as [`Shape::intersect`] reports them, so their answers match a loop over all
/// shapes (up to ties between primitives at the same distance).
///
/// Primitives with non-finite coordinates (NaN or infinite vertices, centre or radius)
/// are never hit by [`Shape::intersect`]; they are left out of the tree but still count
/// in [`Bvh::len`]. A negative sphere radius acts as its absolute value, as in
/// [`Shape::intersect`]. At most `u32::MAX / 2` primitives are indexed; any beyond that
/// are ignored.
#[derive(Clone, Debug)]
pub struct Bvh {
    /// The 4-wide nodes; the root is `nodes[0]` (none when no primitive is hittable).
    nodes: Vec<Node4>,
    /// The primitives in leaf order.
    prims: Vec<Prim>,
    /// `orig[i]` is the index in the caller's slice of `prims[i]`.
    orig: Vec<u32>,
    bounds: Aabb,
    len: usize,
    /// Scenes of at most [`FLAT_MAX`](super::flat::FLAT_MAX) hittable primitives: all of
    /// them in SIMD packets, tested without the tree (see [`super::flat`]).
    flat: Option<Flat>,
}

/// A node of the 4-wide BVH used for traversal (128 bytes, two cache lines).
///
/// The binary SAH tree is collapsed into these: each lane holds one child's box in
/// structure-of-arrays form, so one slab test covers all four children. Lane `i` is an
/// interior child (`count[i] == INTERIOR`, `child[i]` its index in `Bvh::nodes`) or a
/// leaf (`count[i]` primitives from `child[i]` in `Bvh::prims`). Unused lanes are empty
/// leaves (`count 0`) with an inverted box, so visiting one (only a NaN ray can) is
/// harmless.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct Node4 {
    /// `bounds[axis][0]` the lanes' minima on `axis`, `bounds[axis][1]` their maxima.
    bounds: [[[f32; 4]; 2]; 3],
    child: [u32; 4],
    count: [u32; 4],
}

/// `Node4::count` of an interior child.
const INTERIOR: u32 = u32::MAX;

/// A primitive in the BVH's leaf order, with what its intersection test needs
/// precomputed (triangle edges: the values `Shape::intersect` computes on the fly).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Prim {
    Triangle {
        a: Vec3,
        e1: Vec3,
        e2: Vec3,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
    Disk {
        center: Vec3,
        normal: Vec3,
        radius: f32,
    },
    Cylinder {
        base: Vec3,
        axis: Vec3,
        radius: f32,
        length: f32,
    },
}

impl Prim {
    fn new(s: &Shape) -> Prim {
        match *s {
            Shape::Triangle { a, b, c } => Prim::Triangle {
                a,
                e1: b - a,
                e2: c - a,
            },
            Shape::Sphere { center, radius } => Prim::Sphere { center, radius },
            Shape::Disk {
                center,
                normal,
                radius,
            } => Prim::Disk {
                center,
                normal,
                radius,
            },
            Shape::Cylinder {
                base,
                axis,
                radius,
                length,
                ..
            } => Prim::Cylinder {
                base,
                axis,
                radius,
                length,
            },
        }
    }

    /// Exactly [`Shape::intersect`] of the shape this was made from.
    #[inline(always)]
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<f32> {
        match *self {
            Prim::Triangle { a, e1, e2 } => intersect_triangle_edges(ray, a, e1, e2, t_max),
            Prim::Sphere { center, radius } => intersect_sphere(ray, center, radius, t_max),
            Prim::Disk {
                center,
                normal,
                radius,
            } => intersect_disk(ray, center, normal, radius, t_max),
            Prim::Cylinder {
                base,
                axis,
                radius,
                length,
            } => intersect_cylinder(ray, base, axis, radius, length, t_max),
        }
    }

    /// Every distance in `(0, t_max)` at which the ray meets the shape, near to far: a
    /// sphere or a tube can be met twice.
    #[inline(always)]
    fn hits(&self, ray: &Ray, t_max: f32) -> [Option<f32>; 2] {
        match *self {
            Prim::Sphere { center, radius } => sphere_hits(ray, center, radius, t_max),
            Prim::Cylinder {
                base,
                axis,
                radius,
                length,
            } => cylinder_hits(ray, base, axis, radius, length, t_max),
            _ => [self.intersect(ray, t_max), None],
        }
    }
}

impl Bvh {
    /// Bounds of all hittable primitives ([`Aabb::EMPTY`] when there are none).
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Number of primitives given to [`Bvh::build`] (including any left out of the tree).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the BVH was built over no primitives.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests;

/// Timing of the flat and tree queries on the SmallVCM boxes (not a test of speed: it only
/// prints). `cargo test --release --lib flat_vs_tree_timing -- --ignored --nocapture`.
#[cfg(test)]
mod timing;
