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
//! A leaf's primitives are tested one at a time. Testing its triangles as one SoA packet
//! (4 lanes, SSE Möller-Trumbore in the scalar operation order, so bit-identical) was
//! measured and dropped: within noise (-1 to +6 % task-clock) on the SmallVCM presets,
//! where traversal and not the leaf tests dominates `intersect`, and 17 % slower on
//! `bench-mesh` (the extra leaf-to-packet lookup and 70 MB more data). 8-lane AVX
//! packets with leaves of up to 8 were 3 to 13 % slower on `smallvcm-1`.
//!
//! Scenes of at most [`FLAT_MAX`] hittable primitives (the SmallVCM boxes) are queried
//! without the tree: [`super::flat`] tests all their triangles in 8-lane packets, which
//! costs fewer cycles than traversal when every ray overlaps nearly every box. The tree
//! is still built (cheap at that size) and [`Bvh::build_tree`] gives one that always
//! traverses it.
//!
//! The build is deterministic: large subtrees are built in parallel with rayon, but each
//! subtree depends only on its own primitives and the pieces are joined in a fixed
//! order, so the nodes are identical whatever the thread count.

use super::flat::{Flat, FLAT_MAX};
use super::{intersect_sphere, intersect_triangle_edges, Aabb, Hit, Ray, Shape};
use crate::math::Vec3;

/// Most primitives in a leaf.
const MAX_LEAF: usize = 4;
/// Most SAH bins per axis (large nodes; small ones use [`SMALL_BINS`]).
const MAX_BINS: usize = 32;
/// Bins per axis for nodes with fewer than [`MANY_PRIMS`] primitives.
const SMALL_BINS: usize = 16;
const MANY_PRIMS: usize = 1024;
/// Cost of visiting an interior node relative to one primitive test.
const TRAVERSAL_COST: f64 = 1.0;
/// Below this depth the split is chosen by SAH; from it on by the object median, which
/// halves the node, so the tree depth stays below `SAH_MAX_DEPTH + 31 <= STACK_SIZE - 1`
/// for any primitive count that fits the index range.
const SAH_MAX_DEPTH: u32 = 32;
/// Bound on the tree depth (binary, hence also 4-wide); see [`STACK4`].
const STACK_SIZE: usize = 64;
/// Subtrees with at least this many primitives are built with `rayon::join`.
const PAR_THRESHOLD: usize = 4096;
/// Most primitives indexed (node offsets are `u32`).
const MAX_PRIMS: usize = (u32::MAX / 2) as usize;
/// Relative padding of primitive boxes: covers rounding in the primitive tests, which may
/// accept a hit a few ulps outside the exact bounds.
const PAD_REL: f32 = 1.0 / (1u32 << 20) as f32;

/// pbrt's `gamma(3)` with the unit roundoff `2^-24`.
const GAMMA3: f32 = 3.0 * (f32::EPSILON * 0.5) / (1.0 - 3.0 * (f32::EPSILON * 0.5));
/// Scale of the far slab distance that keeps the box test conservative under rounding.
pub(super) const FAR_SCALE: f32 = 1.0 + 2.0 * GAMMA3;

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

impl Node {
    const EMPTY: Node = Node {
        min: [f32::INFINITY; 3],
        offset: 0,
        max: [f32::NEG_INFINITY; 3],
        count: 0,
    };

    fn leaf(info: &NodeInfo, first: usize, count: usize) -> Node {
        Node {
            min: info.lo.to_array(),
            offset: first as u32,
            max: info.hi.to_array(),
            count: count as u32,
        }
    }

    fn interior(info: &NodeInfo, pair: usize) -> Node {
        Node {
            min: info.lo.to_array(),
            offset: pair as u32,
            max: info.hi.to_array(),
            count: 0,
        }
    }
}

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
    /// Scenes of at most [`FLAT_MAX`] hittable primitives: all of them in SIMD packets,
    /// tested without the tree (see [`super::flat`]).
    flat: Option<Flat>,
}

/// A primitive during the build: its padded bounds and original index.
#[derive(Clone, Copy, Debug)]
struct PrimRef {
    lo: Vec3,
    hi: Vec3,
    idx: u32,
}

impl PrimRef {
    #[inline(always)]
    fn centroid(&self) -> Vec3 {
        // Halves first so that boxes near +-f32::MAX do not overflow.
        self.lo * 0.5 + self.hi * 0.5
    }
}

/// Whether `Shape::intersect` can ever report a hit on `s` (it cannot when a coordinate is
/// NaN or infinite: the determinant or discriminant is then not finite).
fn hittable(s: &Shape) -> bool {
    match *s {
        Shape::Triangle { a, b, c } => a.is_finite() && b.is_finite() && c.is_finite(),
        Shape::Sphere { center, radius } => center.is_finite() && radius.is_finite(),
    }
}

/// Exact bounds of a hittable shape with `min <= max` (negative radii flipped), clamped
/// to the finite range.
fn tight_bounds(s: &Shape) -> Aabb {
    let b = s.bounds();
    let big = Vec3::splat(f32::MAX);
    Aabb {
        min: b.min.min(b.max).clamp(-big, big),
        max: b.min.max(b.max).clamp(-big, big),
    }
}

fn prim_ref(i: usize, s: &Shape) -> Option<PrimRef> {
    if !hittable(s) {
        return None;
    }
    let b = tight_bounds(s);
    let big = Vec3::splat(f32::MAX);
    let pad = b.min.abs().max(b.max.abs()) * PAD_REL;
    Some(PrimRef {
        lo: (b.min - pad).max(-big),
        hi: (b.max + pad).min(big),
        idx: i as u32,
    })
}

/// Bounds and centroid bounds of a node's primitives.
struct NodeInfo {
    lo: Vec3,
    hi: Vec3,
    clo: Vec3,
    chi: Vec3,
}

fn measure(refs: &[PrimRef]) -> NodeInfo {
    let mut info = NodeInfo {
        lo: Vec3::splat(f32::INFINITY),
        hi: Vec3::splat(f32::NEG_INFINITY),
        clo: Vec3::splat(f32::INFINITY),
        chi: Vec3::splat(f32::NEG_INFINITY),
    };
    for r in refs {
        let c = r.centroid();
        info.lo = info.lo.min(r.lo);
        info.hi = info.hi.max(r.hi);
        info.clo = info.clo.min(c);
        info.chi = info.chi.max(c);
    }
    info
}

/// Surface area in f64 (no overflow and no `inf * 0` for huge flat boxes); 0 if empty.
#[inline]
fn area64(lo: Vec3, hi: Vec3) -> f64 {
    let dx = (f64::from(hi.x) - f64::from(lo.x)).max(0.0);
    let dy = (f64::from(hi.y) - f64::from(lo.y)).max(0.0);
    let dz = (f64::from(hi.z) - f64::from(lo.z)).max(0.0);
    2.0 * (dx * dy + dy * dz + dz * dx)
}

#[derive(Clone, Copy)]
struct Bin {
    lo: Vec3,
    hi: Vec3,
    count: u32,
}

impl Bin {
    const EMPTY: Bin = Bin {
        lo: Vec3::splat(f32::INFINITY),
        hi: Vec3::splat(f32::NEG_INFINITY),
        count: 0,
    };

    #[inline(always)]
    fn merge(&mut self, o: &Bin) {
        self.lo = self.lo.min(o.lo);
        self.hi = self.hi.max(o.hi);
        self.count += o.count;
    }

    #[inline(always)]
    fn cost(&self) -> f64 {
        area64(self.lo, self.hi) * f64::from(self.count)
    }
}

/// The bin of centroid coordinate `c` (saturating cast: NaN and negatives go to bin 0).
#[inline(always)]
fn bin_of(c: f32, lo: f32, scale: f32, bins: usize) -> usize {
    (((c - lo) * scale) as usize).min(bins - 1)
}

enum Split {
    Leaf,
    /// `refs[..mid]` go left, `refs[mid..]` right.
    At(usize),
}

/// In-place partition; returns the number of elements satisfying `pred` (moved first).
fn partition(refs: &mut [PrimRef], pred: impl Fn(&PrimRef) -> bool) -> usize {
    let (mut i, mut j) = (0, refs.len());
    while i < j {
        if pred(&refs[i]) {
            i += 1;
        } else {
            j -= 1;
            refs.swap(i, j);
        }
    }
    i
}

/// Object-median split on the axis of largest centroid extent (ties broken by original
/// index, so identical centroids still split in halves, deterministically).
fn median_split(refs: &mut [PrimRef], info: &NodeInfo) -> Split {
    let n = refs.len();
    if n <= MAX_LEAF {
        return Split::Leaf;
    }
    let ext = info.chi - info.clo;
    let mut axis = 0;
    if ext.y > ext[axis] {
        axis = 1;
    }
    if ext.z > ext[axis] {
        axis = 2;
    }
    let mid = n / 2;
    refs.select_nth_unstable_by(mid, |a, b| {
        a.centroid()[axis]
            .total_cmp(&b.centroid()[axis])
            .then(a.idx.cmp(&b.idx))
    });
    Split::At(mid)
}

/// Chooses how to split a node (binned SAH) and partitions `refs` accordingly.
fn split(refs: &mut [PrimRef], info: &NodeInfo, depth: u32) -> Split {
    let n = refs.len();
    if n <= 1 {
        return Split::Leaf;
    }
    if depth >= SAH_MAX_DEPTH {
        return median_split(refs, info);
    }
    let nb = if n >= MANY_PRIMS {
        MAX_BINS
    } else {
        SMALL_BINS
    };
    let ext = info.chi - info.clo;
    let clo = info.clo.to_array();
    let mut scale = [0.0f32; 3];
    for a in 0..3 {
        // A zero (or non-finite) extent cannot be split on this axis.
        if ext[a] > 0.0 && ext[a].is_finite() {
            scale[a] = nb as f32 / ext[a];
        }
    }

    let mut bins = [[Bin::EMPTY; MAX_BINS]; 3];
    for r in refs.iter() {
        let c = r.centroid();
        for a in 0..3 {
            let b = &mut bins[a][bin_of(c[a], clo[a], scale[a], nb)];
            b.lo = b.lo.min(r.lo);
            b.hi = b.hi.max(r.hi);
            b.count += 1;
        }
    }

    // Best split: (cost, axis, last bin on the left); the first minimum wins.
    let mut best: Option<(f64, usize, usize)> = None;
    for (a, axis_bins) in bins.iter().enumerate() {
        if scale[a] == 0.0 {
            continue;
        }
        let axis_bins = &axis_bins[..nb];
        // right[i]: the bins i.. merged.
        let mut right = [Bin::EMPTY; MAX_BINS];
        let mut acc = Bin::EMPTY;
        for i in (1..nb).rev() {
            acc.merge(&axis_bins[i]);
            right[i] = acc;
        }
        let mut left = Bin::EMPTY;
        for i in 0..nb - 1 {
            left.merge(&axis_bins[i]);
            let r = &right[i + 1];
            if left.count == 0 || r.count == 0 {
                continue;
            }
            let cost = left.cost() + r.cost();
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, a, i));
            }
        }
    }

    let Some((cost, axis, last)) = best else {
        return median_split(refs, info);
    };
    let node_area = area64(info.lo, info.hi);
    let split_cost = TRAVERSAL_COST * node_area + cost;
    let leaf_cost = n as f64 * node_area;
    if n <= MAX_LEAF && leaf_cost <= split_cost {
        return Split::Leaf;
    }
    let (lo, s) = (clo[axis], scale[axis]);
    let mid = partition(refs, |r| bin_of(r.centroid()[axis], lo, s, nb) <= last);
    if mid == 0 || mid == n {
        // Cannot happen (both sides were counted non-empty), but never loop forever.
        return median_split(refs, info);
    }
    Split::At(mid)
}

/// Builds the subtree over `refs` (whose first element is primitive `first` of the final
/// order), appending the child pairs of its interior nodes to `pairs` depth-first, and
/// returns its root. Pair offsets are relative to the start of `pairs`.
fn build_seq(refs: &mut [PrimRef], first: usize, depth: u32, pairs: &mut Vec<NodePair>) -> Node {
    let info = measure(refs);
    match split(refs, &info, depth) {
        Split::Leaf => Node::leaf(&info, first, refs.len()),
        Split::At(mid) => {
            let at = pairs.len();
            pairs.push(NodePair([Node::EMPTY; 2]));
            let (l, r) = refs.split_at_mut(mid);
            let left = build_seq(l, first, depth + 1, pairs);
            let right = build_seq(r, first + mid, depth + 1, pairs);
            pairs[at] = NodePair([left, right]);
            Node::interior(&info, at)
        }
    }
}

/// The top of the tree, built in parallel; flattened afterwards in a fixed order.
enum Subtree {
    /// A finished subtree: its root and its pairs, with offsets relative to its first pair.
    Flat(Node, Vec<NodePair>),
    /// An interior node whose children were built independently.
    Split(NodeInfo, Box<(Subtree, Subtree)>),
}

fn build_par(refs: &mut [PrimRef], first: usize, depth: u32) -> Subtree {
    if refs.len() < PAR_THRESHOLD {
        let mut pairs = Vec::with_capacity(refs.len() / 2);
        let root = build_seq(refs, first, depth, &mut pairs);
        return Subtree::Flat(root, pairs);
    }
    let info = measure(refs);
    match split(refs, &info, depth) {
        Split::Leaf => Subtree::Flat(Node::leaf(&info, first, refs.len()), Vec::new()),
        Split::At(mid) => {
            let (l, r) = refs.split_at_mut(mid);
            let children = rayon::join(
                || build_par(l, first, depth + 1),
                || build_par(r, first + mid, depth + 1),
            );
            Subtree::Split(info, Box::new(children))
        }
    }
}

/// Appends the pairs of `t` to `out` and returns its root with absolute offsets.
fn flatten(t: Subtree, out: &mut Vec<NodePair>) -> Node {
    let rebase = |mut n: Node, base: u32| {
        if n.count == 0 {
            n.offset += base;
        }
        n
    };
    match t {
        Subtree::Flat(root, pairs) => {
            let base = out.len() as u32;
            out.extend(
                pairs
                    .into_iter()
                    .map(|p| NodePair([rebase(p.0[0], base), rebase(p.0[1], base)])),
            );
            rebase(root, base)
        }
        Subtree::Split(info, children) => {
            let at = out.len();
            out.push(NodePair([Node::EMPTY; 2]));
            let (l, r) = *children;
            let left = flatten(l, out);
            let right = flatten(r, out);
            out[at] = NodePair([left, right]);
            Node::interior(&info, at)
        }
    }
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
/// Traversal stack entries of the 4-wide BVH: a visit pushes at most 3, and the 4-wide
/// depth is at most the binary depth (below `STACK_SIZE`).
const STACK4: usize = 3 * STACK_SIZE;

impl Node4 {
    const EMPTY: Node4 = Node4 {
        bounds: [[[f32::INFINITY; 4], [f32::NEG_INFINITY; 4]]; 3],
        child: [0; 4],
        count: [0; 4],
    };

    fn set_lane(&mut self, lane: usize, n: &Node, child: u32, count: u32) {
        for a in 0..3 {
            self.bounds[a][0][lane] = n.min[a];
            self.bounds[a][1][lane] = n.max[a];
        }
        self.child[lane] = child;
        self.count[lane] = count;
    }
}

/// Collapses the binary subtree under interior node `n` into 4-wide nodes appended to
/// `out` (depth first, parent before children); returns the index of its top node.
///
/// The children of `n` are expanded greedily, largest surface area first (ties: the
/// first), until there are four or only leaves are left; the order is deterministic.
fn collapse(n: &Node, pairs: &[NodePair], out: &mut Vec<Node4>) -> u32 {
    let mut kids: Vec<Node> = pairs[n.offset as usize].0.to_vec();
    while kids.len() < 4 {
        let mut best: Option<(f64, usize)> = None;
        for (i, k) in kids.iter().enumerate() {
            if k.count == 0 {
                let area = area64(Vec3::from(k.min), Vec3::from(k.max));
                if best.is_none_or(|(b, _)| area > b) {
                    best = Some((area, i));
                }
            }
        }
        let Some((_, i)) = best else { break };
        let [l, r] = pairs[kids[i].offset as usize].0;
        kids[i] = l;
        kids.insert(i + 1, r);
    }
    let at = out.len();
    out.push(Node4::EMPTY);
    let mut node = Node4::EMPTY;
    for (lane, k) in kids.iter().enumerate() {
        if k.count == 0 {
            let child = collapse(k, pairs, out);
            node.set_lane(lane, k, child, INTERIOR);
        } else {
            node.set_lane(lane, k, k.offset, k.count);
        }
    }
    out[at] = node;
    at as u32
}

/// A primitive in the BVH's leaf order, with what its intersection test needs
/// precomputed (triangle edges: the values `Shape::intersect` computes on the fly).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Prim {
    Triangle { a: Vec3, e1: Vec3, e2: Vec3 },
    Sphere { center: Vec3, radius: f32 },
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
        }
    }

    /// Exactly [`Shape::intersect`] of the shape this was made from.
    #[inline(always)]
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<f32> {
        match *self {
            Prim::Triangle { a, e1, e2 } => intersect_triangle_edges(ray, a, e1, e2, t_max),
            Prim::Sphere { center, radius } => intersect_sphere(ray, center, radius, t_max),
        }
    }
}

/// Per-ray data for the slab test.
struct RayPre {
    origin: [f32; 3],
    inv_dir: [f32; 3],
    /// Per axis: 1 if the direction is negative (the max plane is entered first), else 0.
    near: [usize; 3],
}

impl RayPre {
    #[inline(always)]
    fn new(ray: &Ray) -> RayPre {
        // 1 / +-0 = +-inf: the sign of zero picks which slab plane is "near".
        let inv = super::reciprocal(ray.dir);
        RayPre {
            origin: ray.origin.to_array(),
            inv_dir: inv.to_array(),
            near: [
                inv.x.is_sign_negative() as usize,
                inv.y.is_sign_negative() as usize,
                inv.z.is_sign_negative() as usize,
            ],
        }
    }

    /// Per lane of `n`: the entry distance of the ray into the child's box if it overlaps
    /// it somewhere in `[0, t_max]` (conservatively), `+inf` otherwise. Plain lane loops,
    /// which LLVM turns into 4-wide SIMD.
    #[inline(always)]
    fn enter4(&self, n: &Node4, t_max: f32) -> [f32; 4] {
        let mut t0 = [0.0f32; 4];
        let mut t1 = [t_max * FAR_SCALE; 4];
        for a in 0..3 {
            let near = &n.bounds[a][self.near[a]];
            let far = &n.bounds[a][1 - self.near[a]];
            let (o, inv) = (self.origin[a], self.inv_dir[a]);
            for i in 0..4 {
                let tn = (near[i] - o) * inv;
                let tf = (far[i] - o) * inv * FAR_SCALE;
                // Written so that a NaN (ray in the slab plane, 0 * inf) leaves t0/t1 as is.
                t0[i] = if tn > t0[i] { tn } else { t0[i] };
                t1[i] = if tf < t1[i] { tf } else { t1[i] };
            }
        }
        // An entry at +inf (box beside a ray with a zero direction component) is a miss.
        let mut out = [f32::INFINITY; 4];
        for i in 0..4 {
            if t0[i] <= t1[i] {
                out[i] = t0[i];
            }
        }
        out
    }
}

/// A child still to visit: `child` and `count` as in [`Node4`], `t` its entry distance.
#[derive(Clone, Copy)]
struct Entry {
    child: u32,
    count: u32,
    t: f32,
}

/// A fixed-size traversal stack that is not initialised up front (it is set up for every
/// ray, and most rays use a few entries of it).
struct Stack {
    items: [std::mem::MaybeUninit<Entry>; STACK4],
    len: usize,
}

impl Stack {
    #[inline(always)]
    fn new() -> Stack {
        Stack {
            items: [const { std::mem::MaybeUninit::uninit() }; STACK4],
            len: 0,
        }
    }

    /// Pushes `e`; beyond the capacity (impossible for trees built here) it is dropped.
    #[inline(always)]
    fn push(&mut self, e: Entry) {
        if let Some(slot) = self.items.get_mut(self.len) {
            *slot = std::mem::MaybeUninit::new(e);
            self.len += 1;
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: `len <= STACK4` always, and `items[..len]` were all written by `push`
        // (it increments `len` only after writing the slot).
        Some(unsafe { self.items.get_unchecked(self.len).assume_init() })
    }
}

impl Bvh {
    /// Builds a BVH over `shapes` with a binned SAH (32 bins per axis for large nodes, 16
    /// for small ones) and leaves of at most 4 primitives, collapsed into 4-wide nodes.
    ///
    /// Handles any input without panicking: no primitives, one, identical centroids
    /// (split at the object median), zero-area or degenerate shapes, and non-finite
    /// coordinates (see the type's documentation). Subtrees of 4096 or more primitives
    /// are built in parallel; the result does not depend on the thread count.
    pub fn build(shapes: &[Shape]) -> Bvh {
        let mut bvh = Bvh::build_tree(shapes);
        if bvh.orig.len() <= FLAT_MAX {
            // In leaf order: neighbours share packets, whose bounds then cull more rays.
            let bounds = |i: u32| {
                let r = prim_ref(i as usize, &shapes[i as usize]);
                r.map_or(Aabb::EMPTY, |r| Aabb {
                    min: r.lo,
                    max: r.hi,
                })
            };
            bvh.flat = Some(Flat::new(shapes, bvh.orig.iter().copied(), bounds));
        }
        bvh
    }

    /// [`Bvh::build`] without the flat variant for small scenes: queries always traverse
    /// the tree.
    pub fn build_tree(shapes: &[Shape]) -> Bvh {
        let len = shapes.len();
        let indexed = &shapes[..len.min(MAX_PRIMS)];
        let mut refs: Vec<PrimRef> = if indexed.len() >= PAR_THRESHOLD {
            use rayon::prelude::*;
            indexed
                .par_iter()
                .enumerate()
                .filter_map(|(i, s)| prim_ref(i, s))
                .collect()
        } else {
            indexed
                .iter()
                .enumerate()
                .filter_map(|(i, s)| prim_ref(i, s))
                .collect()
        };
        let bounds = indexed
            .iter()
            .filter(|s| hittable(s))
            .fold(Aabb::EMPTY, |b, s| b.union(tight_bounds(s)));

        let mut nodes = Vec::new();
        if !refs.is_empty() {
            let top = build_par(&mut refs, 0, 0);
            let mut pairs = Vec::with_capacity(refs.len());
            let root = flatten(top, &mut pairs);
            nodes.reserve(pairs.len() / 2 + 1);
            if root.count == 0 {
                collapse(&root, &pairs, &mut nodes);
            } else {
                // A single leaf: a 4-wide root with one lane.
                let mut n = Node4::EMPTY;
                n.set_lane(0, &root, root.offset, root.count);
                nodes.push(n);
            }
            nodes.shrink_to_fit();
        }
        Bvh {
            nodes,
            prims: refs
                .iter()
                .map(|r| Prim::new(&indexed[r.idx as usize]))
                .collect(),
            orig: refs.iter().map(|r| r.idx).collect(),
            bounds,
            len,
            flat: None,
        }
    }

    /// The closest hit along `ray` with distance `t` in `(0, t_max)`, or `None`.
    ///
    /// `Hit::t` is the distance as [`Shape::intersect`] computes it and `Hit::prim` the
    /// index of the hit shape in the slice given to [`Bvh::build`]. When several shapes
    /// are hit at exactly the same distance, any one of them may be returned. A NaN
    /// `t_max` finds nothing.
    ///
    /// Always inlined, the tree traversal never: the walks' small scenes take the flat test
    /// inline whatever the inliner's budget (a profile-guided build once left this whole
    /// function out of line in both walks, 6 % more instructions on smallvcm-2).
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        if let Some(flat) = &self.flat {
            return flat.intersect(ray, t_max);
        }
        self.intersect_tree(ray, t_max)
    }

    /// [`Bvh::intersect`] through the tree.
    #[inline(never)]
    fn intersect_tree(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        let pre = RayPre::new(ray);
        let mut closest = t_max;
        let mut hit: Option<usize> = None;
        let mut stack = Stack::new();
        let mut cur = Entry {
            child: 0,
            count: INTERIOR,
            t: 0.0,
        };
        loop {
            if cur.count == INTERIOR {
                let node = self.nodes.get(cur.child as usize)?;
                let t = pre.enter4(node, closest);
                // The lanes hit, sorted far to near (insertion sort of at most 4).
                let mut hits = [cur; 4];
                let mut k = 0;
                for (i, &ti) in t.iter().enumerate() {
                    if ti < f32::INFINITY {
                        let e = Entry {
                            child: node.child[i],
                            count: node.count[i],
                            t: ti,
                        };
                        let mut j = k;
                        while j > 0 && hits[j - 1].t < e.t {
                            hits[j] = hits[j - 1];
                            j -= 1;
                        }
                        hits[j] = e;
                        k += 1;
                    }
                }
                if k > 0 {
                    for &e in &hits[..k - 1] {
                        stack.push(e);
                    }
                    cur = hits[k - 1];
                    continue;
                }
            } else {
                let first = cur.child as usize;
                let end = first + cur.count as usize;
                if let Some(prims) = self.prims.get(first..end) {
                    for (i, p) in prims.iter().enumerate() {
                        if let Some(t) = p.intersect(ray, closest) {
                            closest = t;
                            hit = Some(first + i);
                        }
                    }
                }
            }
            // Pop the nearest pending child that can still hold a closer hit.
            loop {
                let Some(e) = stack.pop() else {
                    return hit.map(|i| Hit {
                        t: closest,
                        prim: self.orig[i],
                    });
                };
                if e.t <= closest * FAR_SCALE {
                    cur = e;
                    break;
                }
            }
        }
    }

    /// Whether anything is hit along `ray` at a distance `t` in `(0, t_max)` (shadow
    /// rays); stops at the first hit found.
    /// Inlined as [`Bvh::intersect`] is.
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        // Small scenes flat, unbounded rays and bounded segments alike (the flat test orders
        // its spheres and packets by which is likelier to block: see `Flat::occluded`).
        if let Some(flat) = &self.flat {
            return flat.occluded(ray, t_max);
        }
        self.occluded_tree(ray, t_max)
    }

    /// [`Bvh::occluded`] through the tree.
    #[inline(never)]
    fn occluded_tree(&self, ray: &Ray, t_max: f32) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let pre = RayPre::new(ray);
        let mut stack = Stack::new();
        let mut cur = Entry {
            child: 0,
            count: INTERIOR,
            t: 0.0,
        };
        loop {
            if cur.count == INTERIOR {
                let Some(node) = self.nodes.get(cur.child as usize) else {
                    return false;
                };
                let t = pre.enter4(node, t_max);
                for (i, &ti) in t.iter().enumerate() {
                    if ti < f32::INFINITY {
                        stack.push(Entry {
                            child: node.child[i],
                            count: node.count[i],
                            t: ti,
                        });
                    }
                }
            } else {
                let first = cur.child as usize;
                let end = first + cur.count as usize;
                if let Some(prims) = self.prims.get(first..end) {
                    if prims.iter().any(|p| p.intersect(ray, t_max).is_some()) {
                        return true;
                    }
                }
            }
            match stack.pop() {
                Some(e) => cur = e,
                None => return false,
            }
        }
    }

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
mod tests {
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    fn brute_intersect(shapes: &[Shape], ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut closest = t_max;
        for (i, s) in shapes.iter().enumerate() {
            if let Some(t) = s.intersect(ray, closest) {
                closest = t;
                best = Some(Hit { t, prim: i as u32 });
            }
        }
        best
    }

    fn brute_occluded(shapes: &[Shape], ray: &Ray, t_max: f32) -> bool {
        shapes.iter().any(|s| s.intersect(ray, t_max).is_some())
    }

    fn range(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * rng.next_f32()
    }

    fn in_box(rng: &mut Rng, half: f32) -> Vec3 {
        (rng.next_vec3() * 2.0 - Vec3::ONE) * half
    }

    /// Mixed triangles and spheres from tiny to large, plus axis-aligned "room" quads with
    /// exactly representable coordinates.
    fn random_scene(rng: &mut Rng, n: usize) -> Vec<Shape> {
        let mut shapes = Vec::with_capacity(n + 12);
        for _ in 0..n {
            let center = in_box(rng, 10.0);
            let size = 10f32.powf(range(rng, -4.0, 1.0));
            if rng.next_f32() < 0.7 {
                let mut v = || center + uniform_sphere(rng.next_vec2()).0 * size;
                shapes.push(Shape::Triangle {
                    a: v(),
                    b: v(),
                    c: v(),
                });
            } else {
                shapes.push(Shape::Sphere {
                    center,
                    radius: size,
                });
            }
        }
        let quad = |shapes: &mut Vec<Shape>, o: Vec3, u: Vec3, v: Vec3| {
            shapes.push(Shape::Triangle {
                a: o,
                b: o + u,
                c: o + u + v,
            });
            shapes.push(Shape::Triangle {
                a: o,
                b: o + u + v,
                c: o + v,
            });
        };
        // Floor, a wall and a small tile at 0.
        quad(
            &mut shapes,
            Vec3::new(-8.0, -8.0, -8.0),
            Vec3::X * 16.0,
            Vec3::Z * 16.0,
        );
        quad(
            &mut shapes,
            Vec3::new(-8.0, -8.0, -8.0),
            Vec3::Y * 16.0,
            Vec3::Z * 16.0,
        );
        quad(&mut shapes, Vec3::new(0.0, 0.0, 0.0), Vec3::X, Vec3::Y);
        shapes
    }

    const AXES: [Vec3; 6] = [
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::Z,
        Vec3::NEG_Z,
    ];

    fn random_ray(rng: &mut Rng, shapes: &[Shape]) -> Ray {
        let pick = |rng: &mut Rng| shapes[(rng.next_u32() as usize) % shapes.len()];
        let origin = match rng.next_u32() % 5 {
            0 | 1 => in_box(rng, 12.0),
            // Inside (or right at) a primitive's box.
            2 => {
                let b = pick(rng).bounds();
                b.min + (b.max - b.min) * rng.next_vec3()
            }
            // Far outside.
            3 => in_box(rng, 60.0),
            // On a vertex of a triangle / a sphere's box corner: coordinates equal to bounds.
            _ => match pick(rng) {
                Shape::Triangle { a, .. } => a,
                Shape::Sphere { center, radius } => center + Vec3::splat(radius),
            },
        };
        let dir = match rng.next_u32() % 3 {
            0 => uniform_sphere(rng.next_vec2()).0,
            1 => AXES[(rng.next_u32() % 6) as usize],
            _ => {
                // One exactly-zero component (+0.0 or -0.0).
                let d = uniform_sphere(rng.next_vec2()).0;
                let zero = if rng.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
                let mut a = d.to_array();
                a[(rng.next_u32() % 3) as usize] = zero;
                let d = Vec3::from(a);
                if d.length() > 1e-3 {
                    d.normalize()
                } else {
                    Vec3::Y
                }
            }
        };
        Ray::new(origin, dir)
    }

    fn check_ray(bvh: &Bvh, shapes: &[Shape], ray: &Ray, t_max: f32) {
        let expect = brute_intersect(shapes, ray, t_max);
        let got = bvh.intersect(ray, t_max);
        match (expect, got) {
            (None, None) => {}
            (Some(e), Some(g)) => {
                assert!(g.t > 0.0 && g.t < t_max, "t out of range: {g:?} {ray:?}");
                if e.prim == g.prim {
                    assert_eq!(e.t, g.t, "same prim, different t: {ray:?}");
                } else {
                    let rel = (e.t - g.t).abs() / e.t.abs().max(1e-30);
                    assert!(
                        rel <= 1e-5,
                        "different prims: expected {e:?} got {g:?} ray {ray:?} t_max {t_max}"
                    );
                }
            }
            (e, g) => panic!("mismatch: expected {e:?} got {g:?} ray {ray:?} t_max {t_max}"),
        }
        let occ_t = match expect {
            Some(h) if ray.dir.x > 0.5 => h.t, // boundary: strictly less must not count it
            _ => t_max,
        };
        assert_eq!(
            bvh.occluded(ray, occ_t),
            brute_occluded(shapes, ray, occ_t),
            "occluded mismatch: ray {ray:?} t_max {occ_t}"
        );
    }

    fn random_t_max(rng: &mut Rng) -> f32 {
        match rng.next_u32() % 4 {
            0 => f32::INFINITY,
            1 => f32::MAX,
            _ => 10f32.powf(range(rng, -3.0, 2.0)),
        }
    }

    /// Checks the structural invariants of the 4-wide tree built over `shapes`; returns
    /// its depth (root: 0; a leaf lane counts one level below its node).
    fn validate(bvh: &Bvh, shapes: &[Shape]) -> usize {
        if bvh.prims.is_empty() {
            assert!(bvh.nodes.is_empty() && bvh.orig.is_empty());
            return 0;
        }
        assert_eq!(bvh.prims.len(), bvh.orig.len());
        for (p, &o) in bvh.prims.iter().zip(&bvh.orig) {
            assert_eq!(*p, Prim::new(&shapes[o as usize]), "prim data");
        }
        let mut covered = vec![0u32; bvh.prims.len()];
        let mut node_refs = vec![0u32; bvh.nodes.len()];
        node_refs[0] = 1;
        let mut max_depth = 0;
        // (node, depth, parent box)
        let mut todo = vec![(0usize, 0usize, None::<([f32; 3], [f32; 3])>)];
        while let Some((ni, depth, parent)) = todo.pop() {
            max_depth = max_depth.max(depth + 1);
            let n = &bvh.nodes[ni];
            let mut used = 0;
            for lane in 0..4 {
                let min: [f32; 3] = std::array::from_fn(|a| n.bounds[a][0][lane]);
                let max: [f32; 3] = std::array::from_fn(|a| n.bounds[a][1][lane]);
                let count = n.count[lane];
                if count == 0 {
                    // An empty lane: inverted box.
                    assert!((0..3).all(|a| min[a] == f32::INFINITY && max[a] == -f32::INFINITY));
                    continue;
                }
                used += 1;
                for a in 0..3 {
                    assert!(min[a].is_finite() && max[a].is_finite() && min[a] <= max[a]);
                    if let Some((pmin, pmax)) = parent {
                        assert!(
                            pmin[a] <= min[a] && max[a] <= pmax[a],
                            "child outside parent"
                        );
                    }
                }
                if count == INTERIOR {
                    let c = n.child[lane] as usize;
                    assert!(c > ni, "children after their parent");
                    node_refs[c] += 1;
                    todo.push((c, depth + 1, Some((min, max))));
                } else {
                    let count = count as usize;
                    assert!(count <= MAX_LEAF, "leaf with {count} prims");
                    let range = n.child[lane] as usize..n.child[lane] as usize + count;
                    for (c, &o) in covered[range.clone()].iter_mut().zip(&bvh.orig[range]) {
                        *c += 1;
                        let b = tight_bounds(&shapes[o as usize]);
                        for a in 0..3 {
                            assert!(
                                min[a] <= b.min[a] && b.max[a] <= max[a],
                                "prim outside leaf"
                            );
                        }
                    }
                }
            }
            // Only a root that is a single leaf has one child.
            assert!(used >= 2 || (ni == 0 && bvh.nodes.len() == 1 && used == 1));
        }
        assert!(
            covered.iter().all(|&c| c == 1),
            "prims not covered exactly once"
        );
        assert!(
            node_refs.iter().all(|&c| c == 1),
            "nodes not used exactly once"
        );
        let mut seen = bvh.orig.clone();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), bvh.orig.len(), "duplicate original indices");
        assert!(max_depth < STACK_SIZE, "depth {max_depth}");
        max_depth
    }

    #[test]
    fn matches_brute_force_on_random_scenes() {
        let mut rng = Rng::new(17, 1, 2);
        let sizes = [1usize, 2, 3, 5, 9, 40, 300, 2000, 5000];
        let mut rays = 0;
        for &n in &sizes {
            let shapes = random_scene(&mut rng, n);
            let bvh = Bvh::build(&shapes);
            assert_eq!(bvh.len(), shapes.len());
            validate(&bvh, &shapes);
            let count = if n >= 2000 { 6000 } else { 1500 };
            for k in 0..count {
                let ray = random_ray(&mut rng, &shapes);
                let t_max = if k % 2 == 0 {
                    f32::INFINITY
                } else {
                    random_t_max(&mut rng)
                };
                check_ray(&bvh, &shapes, &ray, t_max);
                rays += 1;
            }
        }
        assert!(rays >= 20_000);
    }

    #[test]
    fn wide_nodes_match_brute_force_on_small_scenes() {
        // Every size from 1 to 200 primitives: 4-wide roots with 1 to 4 lanes used, leaf
        // and interior lanes mixed, partly empty nodes; both queries are checked.
        let mut rng = Rng::new(47, 5, 6);
        for n in 1..=200 {
            let mut shapes = random_scene(&mut rng, n);
            // Without the room quads too, so that the smallest trees occur.
            shapes.truncate(n);
            let bvh = Bvh::build(&shapes);
            validate(&bvh, &shapes);
            // Small scenes are tested flat by default; the tree is checked for them too.
            assert_eq!(bvh.flat.is_some(), bvh.orig.len() <= FLAT_MAX, "n {n}");
            let tree = Bvh::build_tree(&shapes);
            assert!(tree.flat.is_none());
            for k in 0..400 {
                let ray = random_ray(&mut rng, &shapes);
                let t_max = if k % 3 == 0 {
                    f32::INFINITY
                } else {
                    random_t_max(&mut rng)
                };
                for b in [&bvh, &tree] {
                    check_ray(b, &shapes, &ray, t_max);
                    assert_eq!(
                        b.occluded(&ray, t_max),
                        brute_occluded(&shapes, &ray, t_max),
                        "occluded mismatch: n {n} ray {ray:?} t_max {t_max}"
                    );
                }
            }
        }
    }

    #[test]
    fn hits_are_found_in_dense_scenes() {
        // Guards against a vacuous brute-force comparison: most rays must hit something.
        let mut rng = Rng::new(5, 0, 0);
        let shapes = random_scene(&mut rng, 3000);
        let bvh = Bvh::build(&shapes);
        let mut hits = 0;
        for _ in 0..2000 {
            let ray = Ray::new(in_box(&mut rng, 5.0), uniform_sphere(rng.next_vec2()).0);
            let h = bvh.intersect(&ray, f32::INFINITY);
            assert_eq!(h.is_some(), bvh.occluded(&ray, f32::INFINITY));
            check_ray(&bvh, &shapes, &ray, f32::INFINITY);
            hits += h.is_some() as u32;
        }
        assert!(hits > 1500, "only {hits} hits");
    }

    #[test]
    fn empty_bvh() {
        let bvh = Bvh::build(&[]);
        assert!(bvh.is_empty());
        assert_eq!(bvh.len(), 0);
        assert_eq!(bvh.bounds(), Aabb::EMPTY);
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        assert!(bvh.intersect(&ray, f32::INFINITY).is_none());
        assert!(!bvh.occluded(&ray, f32::INFINITY));
    }

    #[test]
    fn single_primitive() {
        let tri = Shape::Triangle {
            a: Vec3::ZERO,
            b: Vec3::X,
            c: Vec3::Y,
        };
        let bvh = Bvh::build(&[tri]);
        assert_eq!(bvh.len(), 1);
        assert!(!bvh.is_empty());
        assert_eq!(bvh.bounds(), tri.bounds());
        let down = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z);
        let h = bvh.intersect(&down, f32::INFINITY).expect("hit");
        assert_eq!(h.prim, 0);
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!(bvh.intersect(&down, 0.5).is_none());
        assert!(bvh.occluded(&down, 2.0));
        assert!(!bvh.occluded(&down, 1.0 - 1e-4));
        let miss = Ray::new(Vec3::new(0.8, 0.8, 1.0), -Vec3::Z);
        assert!(bvh.intersect(&miss, f32::INFINITY).is_none());
        assert!(!bvh.occluded(&miss, f32::INFINITY));
        // A flat box (z = 0) hit straight on and a ray travelling in its plane.
        let along = Ray::new(Vec3::new(-1.0, 0.25, 0.0), Vec3::X);
        assert!(bvh.intersect(&along, f32::INFINITY).is_none());

        let sphere = Shape::Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
        };
        let bvh = Bvh::build(&[sphere]);
        let h = bvh
            .intersect(&Ray::new(Vec3::ZERO, Vec3::Z), f32::INFINITY)
            .expect("hit");
        assert_eq!(h.prim, 0);
        assert!((h.t - 4.0).abs() < 1e-5);
        // From inside: the far side.
        let h = bvh
            .intersect(
                &Ray::new(sphere_center(&sphere), Vec3::NEG_Y),
                f32::INFINITY,
            )
            .expect("hit from inside");
        assert!((h.t - 1.0).abs() < 1e-5);
    }

    fn sphere_center(s: &Shape) -> Vec3 {
        match *s {
            Shape::Sphere { center, .. } => center,
            Shape::Triangle { a, b, c } => (a + b + c) / 3.0,
        }
    }

    fn check_many(shapes: &[Shape], seed: u64, n_rays: usize) {
        let bvh = Bvh::build(shapes);
        validate(&bvh, shapes);
        let mut rng = Rng::new(seed, 3, 4);
        for _ in 0..n_rays {
            let ray = random_ray(&mut rng, shapes);
            let t_max = random_t_max(&mut rng);
            check_ray(&bvh, shapes, &ray, t_max);
        }
    }

    #[test]
    fn identical_triangles() {
        let tri = Shape::Triangle {
            a: Vec3::new(-1.0, -1.0, 2.0),
            b: Vec3::new(1.0, -1.0, 2.0),
            c: Vec3::new(0.0, 1.0, 2.5),
        };
        let shapes = vec![tri; 1000];
        let bvh = Bvh::build(&shapes);
        let depth = validate(&bvh, &shapes);
        assert!(depth <= 10, "depth {depth} for 1000 identical prims");
        let up = Ray::new(Vec3::ZERO, Vec3::Z);
        let h = bvh.intersect(&up, f32::INFINITY).expect("hit");
        assert!((h.t - 2.25).abs() < 1e-5 && (h.prim as usize) < 1000);
        assert!(bvh.occluded(&up, 3.0) && !bvh.occluded(&up, 2.0));
        check_many(&shapes, 11, 2000);
    }

    #[test]
    fn triangles_sharing_a_centroid() {
        let mut rng = Rng::new(23, 0, 0);
        let c = Vec3::new(0.5, -0.25, 1.0);
        let shapes: Vec<Shape> = (0..1000)
            .map(|_| {
                let s = 10f32.powf(range(&mut rng, -3.0, 0.5));
                let u = uniform_sphere(rng.next_vec2()).0 * s;
                let v = uniform_sphere(rng.next_vec2()).0 * s;
                // Centroid (a + b + c) / 3 = c exactly up to rounding.
                Shape::Triangle {
                    a: c + u,
                    b: c + v,
                    c: c - u - v,
                }
            })
            .collect();
        check_many(&shapes, 12, 4000);
    }

    #[test]
    fn degenerate_and_non_finite_shapes() {
        let mut rng = Rng::new(29, 0, 0);
        let mut shapes = random_scene(&mut rng, 500);
        let p = Vec3::new(1.0, 2.0, 3.0);
        let nan = f32::NAN;
        let inf = f32::INFINITY;
        shapes.extend([
            // Zero-area triangles: a point and a segment.
            Shape::Triangle { a: p, b: p, c: p },
            Shape::Triangle {
                a: p,
                b: p + Vec3::X,
                c: p + Vec3::X * 2.0,
            },
            // Zero and negative radii.
            Shape::Sphere {
                center: p,
                radius: 0.0,
            },
            Shape::Sphere {
                center: -p,
                radius: -0.75,
            },
            // Non-finite coordinates.
            Shape::Triangle {
                a: Vec3::splat(nan),
                b: p,
                c: Vec3::ZERO,
            },
            Shape::Triangle {
                a: Vec3::new(inf, 0.0, 0.0),
                b: Vec3::Y,
                c: Vec3::Z,
            },
            Shape::Sphere {
                center: Vec3::new(0.0, nan, 0.0),
                radius: 1.0,
            },
            Shape::Sphere {
                center: Vec3::ZERO,
                radius: inf,
            },
            Shape::Sphere {
                center: Vec3::ZERO,
                radius: nan,
            },
            // Huge but finite.
            Shape::Sphere {
                center: Vec3::new(3e38, 0.0, 0.0),
                radius: 1e38,
            },
            Shape::Triangle {
                a: Vec3::splat(-f32::MAX),
                b: Vec3::new(f32::MAX, -f32::MAX, 0.0),
                c: Vec3::new(0.0, f32::MAX, f32::MAX),
            },
        ]);
        check_many(&shapes, 13, 5000);
        // Only non-finite shapes: nothing in the tree, nothing hit, no panic.
        let bad = [
            Shape::Sphere {
                center: Vec3::splat(nan),
                radius: nan,
            },
            Shape::Triangle {
                a: Vec3::splat(inf),
                b: Vec3::splat(-inf),
                c: Vec3::splat(nan),
            },
        ];
        let bvh = Bvh::build(&bad);
        assert_eq!(bvh.len(), 2);
        assert_eq!(bvh.bounds(), Aabb::EMPTY);
        assert!(bvh
            .intersect(&Ray::new(Vec3::ZERO, Vec3::X), f32::INFINITY)
            .is_none());
        // Non-finite rays and t_max must not panic either.
        let bvh = Bvh::build(&shapes);
        for ray in [
            Ray::new(Vec3::splat(nan), Vec3::X),
            Ray::new(Vec3::ZERO, Vec3::splat(nan)),
            Ray::new(Vec3::splat(inf), Vec3::NEG_X),
            Ray::new(Vec3::ZERO, Vec3::ZERO),
        ] {
            assert_eq!(
                bvh.intersect(&ray, f32::INFINITY).map(|h| h.prim),
                brute_intersect(&shapes, &ray, f32::INFINITY).map(|h| h.prim)
            );
            bvh.occluded(&ray, f32::INFINITY);
        }
        assert!(bvh.intersect(&Ray::new(Vec3::ZERO, Vec3::X), nan).is_none());
        assert!(!bvh.occluded(&Ray::new(Vec3::ZERO, Vec3::X), nan));
    }

    #[test]
    fn rays_lying_in_slab_planes() {
        // Zero-radius spheres have boxes that are flat in the axes where their centre is
        // 0 (no relative padding there); an axis ray through them lies in those slab
        // planes, where the slab test computes 0 * inf = NaN and must not cull.
        let mut shapes = Vec::new();
        for i in 0..64 {
            let x = i as f32 * 0.5 - 16.0;
            let point = |center| Shape::Sphere {
                center,
                radius: 0.0,
            };
            shapes.push(point(Vec3::new(x, 0.0, 0.0)));
            shapes.push(point(Vec3::new(0.0, x, 0.0)));
            shapes.push(point(Vec3::new(x, 1.0, -2.0)));
        }
        let bvh = Bvh::build(&shapes);
        validate(&bvh, &shapes);
        let mut rng = Rng::new(43, 0, 0);
        let mut hits = 0;
        for _ in 0..4000 {
            let along = rng.next_u32() % 3;
            let s = if rng.next_u32() % 2 == 0 { 1.0 } else { -1.0 };
            let z = if rng.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
            let start = range(&mut rng, -20.0, 20.0);
            let (origin, dir) = match along {
                0 => (Vec3::new(start, 0.0, z), Vec3::new(s, z, z)),
                1 => (Vec3::new(z, start, 0.0), Vec3::new(z, s, -z)),
                _ => (Vec3::new(start, 1.0, -2.0), Vec3::new(s, z, z)),
            };
            let ray = Ray::new(origin, dir);
            check_ray(&bvh, &shapes, &ray, f32::INFINITY);
            hits += bvh.intersect(&ray, f32::INFINITY).is_some() as u32;
        }
        assert!(hits > 2500, "only {hits} hits");
    }

    #[test]
    fn exponential_spacing_stays_within_stack_depth() {
        // SAH peels a few primitives off per level here; the depth limit must kick in.
        let shapes: Vec<Shape> = (0..400)
            .map(|i| {
                let x = 1.25f32.powi(i - 200);
                Shape::Sphere {
                    center: Vec3::new(x, 0.0, 0.0),
                    radius: x * 0.01,
                }
            })
            .collect();
        let bvh = Bvh::build(&shapes);
        let depth = validate(&bvh, &shapes);
        assert!(depth < STACK_SIZE);
        let mut rng = Rng::new(31, 0, 0);
        for _ in 0..2000 {
            let i = (rng.next_u32() % 400) as usize;
            let target = sphere_center(&shapes[i]);
            let origin = Vec3::new(target.x, -1.0, 0.0);
            let ray = Ray::new(origin, Vec3::Y);
            check_ray(&bvh, &shapes, &ray, f32::INFINITY);
            let ray = Ray::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::X);
            check_ray(&bvh, &shapes, &ray, random_t_max(&mut rng));
        }
    }

    #[test]
    fn large_build_is_deterministic_and_correct() {
        let mut rng = Rng::new(37, 0, 0);
        let shapes = random_scene(&mut rng, 60_000);
        let build_with = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool")
                .install(|| Bvh::build(&shapes))
        };
        let a = build_with(1);
        let b = build_with(4);
        assert_eq!(a.nodes, b.nodes);
        assert_eq!(a.prims, b.prims);
        assert_eq!(a.orig, b.orig);
        validate(&a, &shapes);
        for _ in 0..300 {
            let ray = random_ray(&mut rng, &shapes);
            check_ray(&a, &shapes, &ray, random_t_max(&mut rng));
        }
    }

    /// Timing of a 1M-triangle build: `cargo test --release --lib bvh -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn build_one_million_triangles() {
        let mut rng = Rng::new(41, 0, 0);
        let shapes: Vec<Shape> = (0..1_000_000)
            .map(|_| {
                let c = in_box(&mut rng, 100.0);
                let mut v = || c + uniform_sphere(rng.next_vec2()).0 * 0.3;
                Shape::Triangle {
                    a: v(),
                    b: v(),
                    c: v(),
                }
            })
            .collect();
        let start = std::time::Instant::now();
        let bvh = Bvh::build(&shapes);
        let build = start.elapsed();
        let depth = validate(&bvh, &shapes);
        let start = std::time::Instant::now();
        let mut hits = 0u32;
        let n_rays = 1_000_000;
        for _ in 0..n_rays {
            let ray = Ray::new(in_box(&mut rng, 100.0), uniform_sphere(rng.next_vec2()).0);
            hits += bvh.intersect(&ray, f32::INFINITY).is_some() as u32;
        }
        let trace = start.elapsed();
        println!(
            "1M triangles: build {build:?}, {} nodes, depth {depth}; {n_rays} rays in {trace:?} ({hits} hits)",
            bvh.nodes.len()
        );
    }
}

/// Timing of the flat and tree queries on the SmallVCM boxes (not a test of speed: it only
/// prints). `cargo test --release --lib flat_vs_tree_timing -- --ignored --nocapture`.
#[cfg(test)]
mod timing {
    use super::*;
    use crate::camera::Projection;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;
    use crate::scene::{cornell, CameraSettings};
    use std::time::Instant;

    fn min_time(mut f: impl FnMut() -> u32) -> (f64, u32) {
        let mut best = f64::INFINITY;
        let mut sink = 0;
        for _ in 0..7 {
            let t = Instant::now();
            sink = f();
            best = best.min(t.elapsed().as_secs_f64());
        }
        (best, sink)
    }

    #[test]
    #[ignore]
    fn flat_vs_tree_timing() {
        for preset in 0..4 {
            let cam = CameraSettings {
                width: 64,
                height: 64,
                projection: Projection::Perspective,
            };
            let scene = cornell::build(&format!("smallvcm-{preset}"), cam).unwrap();
            let shapes: Vec<Shape> = scene.primitives.iter().map(|p| p.shape).collect();
            let (flat, tree) = (Bvh::build(&shapes), Bvh::build_tree(&shapes));
            let b = tree.bounds();
            let mut rng = Rng::new(3, 0, 0);
            // Origins on surfaces (hit points of random rays from inside the box), rays in
            // random directions, and segments between two such points.
            let inside = |rng: &mut Rng| {
                let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                b.min + (b.max - b.min) * (u * 0.9 + 0.05)
            };
            let mut points = Vec::new();
            while points.len() < 100_000 {
                let ray = Ray::new(inside(&mut rng), uniform_sphere(rng.next_vec2()).0);
                if let Some(h) = tree.intersect(&ray, f32::INFINITY) {
                    points.push(ray.at(h.t * 0.9999));
                }
            }
            let rays: Vec<Ray> = points
                .iter()
                .map(|&p| Ray::new(p, uniform_sphere(rng.next_vec2()).0))
                .collect();
            let segments: Vec<(Ray, f32)> = points
                .windows(2)
                .map(|w| {
                    let d = w[1] - w[0];
                    let len = d.length();
                    (Ray::new(w[0], d / len), len * 0.999)
                })
                .collect();
            if let Some(f) = &flat.flat {
                let (ts, hs) =
                    min_time(|| segments.iter().filter(|(r, t)| f.occluded(r, *t)).count() as u32);
                println!(
                    "smallvcm-{preset} flat only: segments {:.1} ns ({hs})",
                    ts * 1e9 / segments.len() as f64
                );
            }
            for (name, bvh) in [("tree", &tree), ("flat", &flat)] {
                let (tc, hc) = min_time(|| {
                    rays.iter()
                        .filter(|r| bvh.intersect(r, f32::INFINITY).is_some())
                        .count() as u32
                });
                let (to, ho) = min_time(|| {
                    rays.iter()
                        .filter(|r| bvh.occluded(r, f32::INFINITY))
                        .count() as u32
                });
                let (ts, hs) = min_time(|| {
                    segments.iter().filter(|(r, t)| bvh.occluded(r, *t)).count() as u32
                });
                println!(
                    "smallvcm-{preset} {name}: closest {:.1} ns ({hc} hits), unbounded any-hit {:.1} ns ({ho}), segments {:.1} ns ({hs})",
                    tc * 1e9 / rays.len() as f64,
                    to * 1e9 / rays.len() as f64,
                    ts * 1e9 / segments.len() as f64,
                );
            }
        }
    }
}
