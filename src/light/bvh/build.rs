//! How the light BVH is built: pbrt-v4's surface-area-orientation heuristic (the default),
//! or median splits along the widest axis of the centres (kept as the simple reference the
//! mass measurements compare with, and as the fallback where the tree would grow too deep
//! for the 64-bit trail).
//!
//! The heuristic (pbrt-v4's `BVHLightSampler::EvaluateCost`, after Conty Estevez and
//! Kulla 2018, section 4.4): each candidate split of a node is the boundary between two of
//! 12 buckets of the lights' centres along an axis, and costs the sum over its two sides of
//!
//!   K_r * M_Omega * phi * area(box),
//!
//! with phi the side's power, area its box's surface area, K_r = the node box's longest
//! extent over its extent along the split axis (thin slices across a long box are
//! penalised), and M_Omega the orientation measure of the side's cone (theta_o, theta_e):
//!
//!   M_Omega = 2 pi (1 - cos theta_o)
//!           + pi / 2 (2 theta_w sin theta_o - cos(theta_o - 2 theta_w)
//!                     - 2 theta_o sin theta_o + cos theta_o),  theta_w = min(theta_o + theta_e, pi),
//!
//! the cosine-weighted solid angle into which the side's lights emit. Grouping lights that
//! face alike keeps the cones narrow, so that a node's importance is zero where its
//! lights cannot reach a receiver, which is what keeps a descent from entering a subtree
//! whose lights all bound zero (`LightBvh`'s mass, `mass_tests`).

use super::{Cone, LightBounds, LightBvh, Node};
use crate::geometry::Aabb;
use crate::math::PI;

/// How a node's lights are divided between its two children.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Split {
    /// pbrt-v4's surface-area-orientation heuristic (module documentation).
    SahOrientation,
    /// Half the lights on each side of the median centre along the widest axis (renders
    /// build with the heuristic; the mass measurements build this tree beside it).
    #[cfg_attr(not(test), allow(dead_code))]
    Median,
}

/// The number of buckets per axis the heuristic evaluates (pbrt-v4's).
const BUCKETS: usize = 12;

/// The deepest trail the tree may need: a node at `depth` with `n` lights splits by the
/// median once `depth + ceil(log2 n)` would pass it, so every trail fits in 64 bits.
const MAX_DEPTH: u32 = 60;

impl Cone {
    /// theta_o, the cone's half-angle.
    fn theta(&self) -> f32 {
        self.cos_theta.clamp(-1.0, 1.0).acos()
    }
}

impl LightBounds {
    /// M_Omega (module documentation).
    fn orientation_measure(&self) -> f32 {
        let theta_o = self.cone.theta();
        let theta_e = self.cos_theta_e.clamp(-1.0, 1.0).acos();
        let theta_w = (theta_o + theta_e).min(PI);
        let (sin_o, cos_o) = theta_o.sin_cos();
        2.0 * PI * (1.0 - cos_o)
            + PI / 2.0
                * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                    + cos_o)
    }

    /// The heuristic's cost of these lights as one side of a split of a node whose box
    /// has the ratio `k_r` along the split axis.
    fn cost(&self, k_r: f32) -> f32 {
        k_r * self.orientation_measure() * self.phi * self.bounds.area()
    }
}

/// ceil(log2 n) for n >= 1.
fn ceil_log2(n: usize) -> u32 {
    usize::BITS - (n.max(1) - 1).leading_zeros()
}

impl LightBvh {
    /// Appends the subtree of `leaves` (at least one) at `depth`, reached by `trail`, and
    /// returns the index of its root.
    pub(super) fn build_node(
        &mut self,
        leaves: &mut [(u32, LightBounds)],
        depth: u32,
        trail: u64,
        split: Split,
    ) -> usize {
        let index = self.nodes.len();
        if leaves.len() == 1 {
            let (light, bounds) = leaves[0];
            self.nodes.push(Node {
                bounds,
                second: light,
                leaf: true,
            });
            self.trail[light as usize] = Some(trail);
            return index;
        }
        let bounds = leaves[1..]
            .iter()
            .fold(leaves[0].1, |a, (_, b)| LightBounds::union(&a, b));
        let deep = depth + ceil_log2(leaves.len()) >= MAX_DEPTH;
        let mid = match split {
            Split::SahOrientation if !deep => {
                sah_partition(leaves, &bounds).unwrap_or_else(|| median_partition(leaves))
            }
            _ => median_partition(leaves),
        };
        self.nodes.push(Node {
            bounds,
            second: 0,
            leaf: false,
        });
        let (left, right) = leaves.split_at_mut(mid);
        self.build_node(left, depth + 1, trail, split);
        let second = self.build_node(right, depth + 1, trail | (1u64 << depth), split);
        self.nodes[index].second = second as u32;
        index
    }
}

/// The box of the lights' centres.
fn centre_bounds(leaves: &[(u32, LightBounds)]) -> Aabb {
    leaves
        .iter()
        .fold(Aabb::EMPTY, |a, (_, b)| a.grow(b.bounds.centroid()))
}

/// Sorts `leaves` by their centres along the widest axis of the centres (ties by light
/// index) and returns half their count.
fn median_partition(leaves: &mut [(u32, LightBounds)]) -> usize {
    let extent = {
        let c = centre_bounds(leaves);
        c.max - c.min
    };
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    leaves.sort_by(|a, b| {
        let (ca, cb) = (a.1.bounds.centroid()[axis], b.1.bounds.centroid()[axis]);
        ca.total_cmp(&cb).then(a.0.cmp(&b.0))
    });
    leaves.len() / 2
}

/// The bucket of a centre coordinate `c` in `[lo, lo + extent]`.
fn bucket_of(c: f32, lo: f32, extent: f32) -> usize {
    (((c - lo) / extent * BUCKETS as f32) as usize).min(BUCKETS - 1)
}

/// The cheapest split of the heuristic over every axis along which the centres spread:
/// `leaves` reordered so that the first `mid` lie below it (each side in the order of
/// light index), and `mid`; `None` when the centres coincide or no split leaves lights on
/// both sides.
fn sah_partition(leaves: &mut [(u32, LightBounds)], node: &LightBounds) -> Option<usize> {
    let centres = centre_bounds(leaves);
    let diagonal = node.bounds.max - node.bounds.min;
    let longest = diagonal.max_element();
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        let extent = centres.max[axis] - centres.min[axis];
        if !(extent > 0.0) || !(diagonal[axis] > 0.0) {
            continue;
        }
        // The buckets' bounds.
        let mut buckets: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
        for (_, b) in leaves.iter() {
            let k = bucket_of(b.bounds.centroid()[axis], centres.min[axis], extent);
            buckets[k] = Some(match buckets[k] {
                Some(acc) => LightBounds::union(&acc, b),
                None => *b,
            });
        }
        // Each side's bounds at every boundary, swept from both ends.
        let mut below: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
        let mut acc: Option<LightBounds> = None;
        for k in 0..BUCKETS - 1 {
            acc = union_opt(acc, buckets[k]);
            below[k] = acc;
        }
        let k_r = longest / diagonal[axis];
        let mut above: Option<LightBounds> = None;
        for k in (0..BUCKETS - 1).rev() {
            above = union_opt(above, buckets[k + 1]);
            let (Some(lo), Some(hi)) = (below[k], above) else {
                continue;
            };
            let cost = lo.cost(k_r) + hi.cost(k_r);
            let better = match best {
                None => true,
                Some((c, _, _)) => cost < c,
            };
            if cost.is_finite() && better {
                best = Some((cost, axis, k));
            }
        }
    }
    // Every side without area (points on a line): no split is better than another.
    let (cost, axis, k) = best?;
    if !(cost > 0.0) {
        return None;
    }
    let (lo, extent) = (centres.min[axis], centres.max[axis] - centres.min[axis]);
    let side = |b: &LightBounds| bucket_of(b.bounds.centroid()[axis], lo, extent) > k;
    leaves.sort_by(|a, b| side(&a.1).cmp(&side(&b.1)).then(a.0.cmp(&b.0)));
    let mid = leaves
        .iter()
        .position(|(_, b)| side(b))
        .unwrap_or(leaves.len());
    (mid > 0 && mid < leaves.len()).then_some(mid)
}

fn union_opt(a: Option<LightBounds>, b: Option<LightBounds>) -> Option<LightBounds> {
    match (a, b) {
        (Some(a), Some(b)) => Some(LightBounds::union(&a, &b)),
        (a, None) => a,
        (None, b) => b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The orientation measure is pi for a one-sided emitter (theta_o = 0, theta_e = pi/2:
    /// the cosine-weighted hemisphere) and 4 pi for light in every direction.
    #[test]
    fn orientation_measure_of_a_surface_and_of_a_point() {
        let mut b = LightBounds {
            bounds: Aabb::EMPTY.grow(crate::math::Vec3::ZERO),
            cone: Cone {
                w: crate::math::Vec3::Z,
                cos_theta: 1.0,
            },
            cos_theta_e: 0.0,
            phi: 1.0,
            two_sided: false,
        };
        assert!(
            (b.orientation_measure() - PI).abs() < 1e-5,
            "{}",
            b.orientation_measure()
        );
        b.cone = Cone::SPHERE;
        assert!(
            (b.orientation_measure() - 4.0 * PI).abs() < 1e-4,
            "{}",
            b.orientation_measure()
        );
    }

    #[test]
    fn ceil_log2_counts_the_levels() {
        assert_eq!(
            [1, 2, 3, 4, 5, 1024, 1025].map(ceil_log2),
            [0, 1, 2, 2, 3, 10, 11]
        );
    }
}
