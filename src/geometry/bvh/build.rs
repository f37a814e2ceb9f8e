//! The build: a binned surface-area-heuristic split of the primitives into a binary tree
//! of [`Node`] pairs (subtrees built in parallel, joined in a fixed order), then the
//! collapse of that tree into the 4-wide [`Node4`]s the traversal reads.

use super::super::flat::{Flat, FLAT_MAX};
use super::{Bvh, Node, Node4, NodePair, Prim, INTERIOR};
use crate::geometry::{Aabb, Shape};
use crate::math::Vec3;

/// Most primitives in a leaf.
pub(super) const MAX_LEAF: usize = 4;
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
/// Subtrees with at least this many primitives are built with `rayon::join`.
const PAR_THRESHOLD: usize = 4096;
/// Most primitives indexed (node offsets are `u32`).
const MAX_PRIMS: usize = (u32::MAX / 2) as usize;
/// Relative padding of primitive boxes: covers rounding in the primitive tests, which may
/// accept a hit a few ulps outside the exact bounds.
const PAD_REL: f32 = 1.0 / (1u32 << 20) as f32;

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
        Shape::Disk {
            center,
            normal,
            radius,
        } => center.is_finite() && normal.is_finite() && radius.is_finite(),
        Shape::Cylinder {
            base,
            axis,
            radius,
            length,
            ..
        } => base.is_finite() && axis.is_finite() && radius.is_finite() && length.is_finite(),
    }
}

/// Exact bounds of a hittable shape with `min <= max` (negative radii flipped), clamped
/// to the finite range.
pub(super) fn tight_bounds(s: &Shape) -> Aabb {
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
}
