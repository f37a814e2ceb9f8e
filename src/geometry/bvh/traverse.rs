//! The queries: closest hit and any hit through the 4-wide nodes, with a slab test four
//! children at a time and a fixed-size stack.

use super::{Bvh, Node4, INTERIOR, STACK_SIZE};
use crate::geometry::crossings::Crossings;
use crate::geometry::{Hit, Ray, FAR_SCALE};

/// What the closest-hit traversal does with a primitive it hits: [`Stops`] for every
/// primitive (the plain query), or [`PassThrough`], which sets aside the hits on
/// primitives a ray crosses.
trait Visit {
    /// False when no primitive is crossed (the test then compiles away).
    const CROSSES: bool;
    /// Whether the ray crosses primitive `prim` (the caller's index) instead of stopping.
    fn crosses(&self, prim: u32) -> bool;
    /// A crossed primitive's hit.
    fn crossed(&mut self, hit: Hit);
}

/// Every hit stops the ray.
struct Stops;

impl Visit for Stops {
    const CROSSES: bool = false;
    #[inline(always)]
    fn crosses(&self, _: u32) -> bool {
        false
    }
    #[inline(always)]
    fn crossed(&mut self, _: Hit) {}
}

/// Rays cross the primitives `crossable` marks; their hits go to `out`.
struct PassThrough<'a> {
    crossable: &'a [bool],
    out: &'a mut Crossings,
}

impl Visit for PassThrough<'_> {
    const CROSSES: bool = true;
    #[inline(always)]
    fn crosses(&self, prim: u32) -> bool {
        self.crossable.get(prim as usize).copied().unwrap_or(false)
    }
    #[inline(always)]
    fn crossed(&mut self, hit: Hit) {
        self.out.offer(hit);
    }
}

/// Traversal stack entries of the 4-wide BVH: a visit pushes at most 3, and the 4-wide
/// depth is at most the binary depth (below `STACK_SIZE`).
const STACK4: usize = 3 * STACK_SIZE;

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
        let inv = crate::geometry::reciprocal(ray.dir);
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

impl Entry {
    /// Where every walk starts: the root node, entered at distance 0.
    const ROOT: Entry = Entry {
        child: 0,
        count: INTERIOR,
        t: 0.0,
    };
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
    /// The closest hit along `ray` with distance `t` in `(0, t_max)`, or `None`.
    ///
    /// `Hit::t` is the distance as [`Shape::intersect`] computes it and `Hit::prim` the
    /// index of the hit shape in the slice given to [`Bvh::build`]. When several shapes
    /// are hit at exactly the same distance, any one of them may be returned. A NaN
    /// `t_max` finds nothing.
    ///
    /// Always inlined, the tree traversal never: the walks' small scenes take the flat test
    /// inline whatever the inliner's budget (left to the inliner, a profile-guided build
    /// can put this whole function out of line in the walks).
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        if let Some(flat) = &self.flat {
            return flat.intersect(ray, t_max);
        }
        self.intersect_tree(ray, t_max)
    }

    /// [`Bvh::intersect`] through the tree, in the copy for the selected instruction set
    /// ([`crate::platform::isa`]).
    #[inline(never)]
    fn intersect_tree(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        crate::platform::isa::dispatch(
            #[inline(always)]
            || self.intersect_tree_in(ray, t_max, &mut Stops),
        )
    }

    /// The closest hit along `ray` in `(0, t_max)` on a primitive that `crossable` (by the
    /// caller's index; missing entries are false) does not mark, and in `out` the hits on
    /// marked primitives nearer than it, after those `out` handed out before
    /// ([`Crossings::next_batch`]; [`Crossings::finish`] applied). One traversal of the
    /// tree, whatever the number of marked primitives hit.
    pub fn intersect_crossing(
        &self,
        ray: &Ray,
        t_max: f32,
        crossable: &[bool],
        out: &mut Crossings,
    ) -> Option<Hit> {
        let mut visit = PassThrough { crossable, out };
        let hit = crate::platform::isa::dispatch(
            #[inline(always)]
            || self.intersect_tree_in(ray, t_max, &mut visit),
        );
        out.finish(hit.map_or(t_max, |h| h.t));
        hit
    }

    /// [`Bvh::intersect_tree`] itself, with hits on crossed primitives handed to `visit`.
    #[inline(always)]
    fn intersect_tree_in<V: Visit>(&self, ray: &Ray, t_max: f32, visit: &mut V) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        let pre = RayPre::new(ray);
        let mut closest = t_max;
        let mut hit: Option<usize> = None;
        let mut stack = Stack::new();
        let mut cur = Entry::ROOT;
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
                            if V::CROSSES {
                                let prim = self.orig.get(first + i).copied().unwrap_or(u32::MAX);
                                if visit.crosses(prim) {
                                    // A crossed sphere or tube: its far side too.
                                    for t in p.hits(ray, closest).into_iter().flatten() {
                                        visit.crossed(Hit { t, prim });
                                    }
                                    continue;
                                }
                            }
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

    /// [`Bvh::occluded`] through the tree, in the copy for the selected instruction set
    /// ([`crate::platform::isa`]).
    #[inline(never)]
    fn occluded_tree(&self, ray: &Ray, t_max: f32) -> bool {
        crate::platform::isa::dispatch(
            #[inline(always)]
            || self.occluded_tree_in(ray, t_max),
        )
    }

    /// [`Bvh::occluded_tree`] itself.
    #[inline(always)]
    fn occluded_tree_in(&self, ray: &Ray, t_max: f32) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let pre = RayPre::new(ray);
        let mut stack = Stack::new();
        let mut cur = Entry::ROOT;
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
}
