//! A light BVH for next event estimation: the many-light sampler of Conty Estevez and
//! Kulla 2018 ("Importance Sampling of Many Lights with Adaptive Tree Splitting"), in the
//! form of pbrt-v4's `BVHLightSampler` (no tree splitting: one light per sample).
//!
//! Every finite light with positive power is a leaf (each triangle of an emitting mesh is
//! its own [`Light::Area`], so its own leaf). A node bounds its lights by a box, a cone of
//! emitting normals (axis `w`, half-angle `theta_o`), the largest angle `theta_e` beyond
//! the normals at which they still emit, and their summed power `phi`. The importance of a
//! node for a receiving point p with normal n ([`LightBounds::importance`]) is
//! phi cos(theta') |cos(theta_i')| / d^2, with d the distance to the box's centre (at
//! least half its diagonal), theta' the smallest angle that the direction from the box
//! to p can make with a normal of the cone, and theta_i' the smallest angle between n
//! and a direction into the box: an upper bound on what the node's lights send to p,
//! zero where they provably send nothing.
//!
//! The tree is built with pbrt-v4's surface-area-orientation heuristic ([`build`]).
//! Sampling descends from the root, choosing a child with probability proportional to its
//! importance and re-using the random number; [`LightBvh::pdf`] follows the stored bit
//! trail of a light down the same nodes and multiplies the same ratios, so that the pdf
//! is bit for bit the probability of the sampling routine. Lights at infinity
//! (directional, background, environment map) sit beside the tree: one of them is chosen
//! with the fixed probability n_inf / (n_inf + 1), uniformly among them.
//!
//! Contract: `sample(p, n, u)` returns `(light, pmf)` with `pmf > 0`, or `None` when no
//! light can reach p (every importance zero); `pdf(light, p, n)` is that pmf for any
//! light (0 for a light the sampler can never return from p). Over all lights the pdf sums
//! to one minus the probability that `sample` returns `None` (a descent can reach a node
//! whose two children both have importance zero, as in pbrt-v4): next event estimation
//! then takes no sample, and the lights of that node, whose pdf is 0, are left to the other
//! techniques, whose weights take the whole path. `n = 0` means a receiver without a
//! surface.
//!
//! Such descents lose part of the selection mass, the pdf summed over the lights
//! (`mass_tests.rs` measures it). A descent that looks ahead (`leads_to_a_light`; off in
//! renders, as it makes a choice several times as expensive) gives a child no
//! probability when no chain of nodes of positive importance leads from it to a light; as
//! every node's importance bounds its lights', the mass is then one, but for rounding,
//! for every receiver that some light can reach.

mod build;
#[cfg(test)]
mod mass_tests;
#[cfg(test)]
mod tests;

pub(crate) use build::Split;

/// How many importances a descent evaluates ahead to learn whether a child leads to a
/// light ([`LightBvh::leads_to_a_light`]): none, as in pbrt-v4. An unbounded lookahead
/// loses no mass but makes a choice 3-7 times as expensive on the scenes of many lights
/// (docs/algorithms.md, "The light BVH's mass").
const LOOKAHEAD: u32 = 0;

use crate::geometry::Aabb;
use crate::light::{Light, SceneSphere};
use crate::math::{Vec3, PI};

/// A cone of directions: unit axis `w` and the cosine of its half-angle.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cone {
    w: Vec3,
    cos_theta: f32,
}

impl Cone {
    /// Every direction.
    const SPHERE: Cone = Cone {
        w: Vec3::Z,
        cos_theta: -1.0,
    };

    /// The smallest cone holding both (pbrt-v4's `DirectionCone::Union`).
    fn union(a: Cone, b: Cone) -> Cone {
        let theta_a = a.cos_theta.clamp(-1.0, 1.0).acos();
        let theta_b = b.cos_theta.clamp(-1.0, 1.0).acos();
        let theta_d = a.w.dot(b.w).clamp(-1.0, 1.0).acos();
        if (theta_d + theta_b).min(PI) <= theta_a {
            return a;
        }
        if (theta_d + theta_a).min(PI) <= theta_b {
            return b;
        }
        let theta_o = 0.5 * (theta_a + theta_d + theta_b);
        if theta_o >= PI {
            return Cone::SPHERE;
        }
        let axis = a.w.cross(b.w);
        if axis.length_squared() < 1e-12 {
            return Cone::SPHERE;
        }
        let rot = glam::Quat::from_axis_angle(axis.normalize(), theta_o - theta_a);
        Cone {
            w: (rot * a.w).normalize(),
            cos_theta: theta_o.cos(),
        }
    }
}

/// What a node knows of its lights (module documentation).
#[derive(Clone, Copy, Debug)]
pub struct LightBounds {
    bounds: Aabb,
    cone: Cone,
    /// cos(theta_e): emission reaches theta_o + theta_e from the cone's axis.
    cos_theta_e: f32,
    phi: f32,
    two_sided: bool,
}

/// cos(max(0, a - b)) from the sines and cosines of a and b.
#[inline]
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// sin(max(0, a - b)) from the sines and cosines of a and b.
#[inline]
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

#[inline]
fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

impl LightBounds {
    /// The bounds of one light, `None` for lights at infinity and lights without power.
    pub fn of(light: &Light, sphere: &SceneSphere) -> Option<LightBounds> {
        let phi = light.power(sphere);
        if !(phi > 0.0 && phi.is_finite()) {
            return None;
        }
        let around = |c: Vec3, r: f32| Aabb {
            min: c - Vec3::splat(r),
            max: c + Vec3::splat(r),
        };
        // Surfaces emit up to 90 degrees from their normal (cos theta_e = 0).
        let (bounds, cone, cos_theta_e) = match *light {
            Light::Area {
                p0, e1, e2, frame, ..
            } => (
                Aabb::EMPTY.grow(p0).grow(p0 + e1).grow(p0 + e2),
                Cone {
                    w: frame.z,
                    cos_theta: 1.0,
                },
                0.0,
            ),
            Light::Disk {
                center,
                frame,
                radius,
                ..
            } => (
                around(center, radius),
                Cone {
                    w: frame.z,
                    cos_theta: 1.0,
                },
                0.0,
            ),
            Light::TexturedArea(ref t) => (
                Aabb::EMPTY.grow(t.p0).grow(t.p0 + t.e1).grow(t.p0 + t.e2),
                Cone {
                    w: t.frame.z,
                    cos_theta: 1.0,
                },
                0.0,
            ),
            // Every projected direction lies within the image's corner angle of the axis;
            // theta_e is a small margin beyond it (with theta_e = 0 the importance test
            // `cos theta' > cos theta_e` would fail everywhere).
            Light::Projector(ref p) => (
                Aabb::EMPTY.grow(p.position),
                Cone {
                    w: p.frame.z,
                    cos_theta: p.cos_spread(),
                },
                0.01f32.cos(),
            ),
            Light::Sphere { center, radius, .. } => (around(center, radius), Cone::SPHERE, 0.0),
            Light::Point { position, .. } => (Aabb::EMPTY.grow(position), Cone::SPHERE, 0.0),
            Light::Spot {
                position,
                frame,
                cos_cutoff,
                cos_falloff_start,
                ..
            } => {
                // Full intensity within the falloff start, none beyond the cutoff. A hard
                // edge (beam width = cutoff) keeps a margin: with theta_e = 0 the importance
                // test `cos_p <= cos_theta_e` would refuse even the points on the axis.
                let theta_o = cos_falloff_start.clamp(-1.0, 1.0).acos();
                let theta_e = (cos_cutoff.clamp(-1.0, 1.0).acos() - theta_o).max(1e-3);
                (
                    Aabb::EMPTY.grow(position),
                    Cone {
                        w: frame.z,
                        cos_theta: theta_o.cos(),
                    },
                    theta_e.cos(),
                )
            }
            Light::Directional { .. } | Light::Background { .. } | Light::EnvMap(_) => return None,
        };
        Some(LightBounds {
            bounds,
            cone,
            cos_theta_e,
            phi,
            two_sided: false,
        })
    }

    fn union(a: &LightBounds, b: &LightBounds) -> LightBounds {
        LightBounds {
            bounds: a.bounds.union(b.bounds),
            cone: Cone::union(a.cone, b.cone),
            cos_theta_e: a.cos_theta_e.min(b.cos_theta_e),
            phi: a.phi + b.phi,
            two_sided: a.two_sided || b.two_sided,
        }
    }

    /// The importance of these lights for receiver `p` with unit normal `n` (zero vector:
    /// no surface); see the module documentation. Non-negative and finite.
    #[inline]
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        let b = &self.bounds;
        let pc = b.centroid();
        let half_diag = 0.5 * (b.max - b.min).length();
        let d2 = p.distance_squared(pc).max(half_diag * half_diag);
        if d2 <= 0.0 {
            // A point light at the receiver: it cannot light it.
            return 0.0;
        }
        // The angle between the cone's axis and the direction from the box to p.
        let wi = if p == pc {
            Vec3::Z
        } else {
            (p - pc).normalize()
        };
        let mut cos_w = self.cone.w.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        // The angles the box subtends at p (its bounding sphere's).
        let radius2 = 0.25 * (b.max - b.min).length_squared();
        let dist2 = p.distance_squared(pc);
        let (sin_b, cos_b) = if dist2 <= radius2 {
            (0.0, -1.0)
        } else {
            let sin2 = radius2 / dist2;
            (safe_sqrt(sin2), safe_sqrt(1.0 - sin2))
        };
        // theta' = max(0, theta_w - theta_o - theta_b).
        let cos_o = self.cone.cos_theta;
        let sin_o = safe_sqrt(1.0 - cos_o * cos_o);
        let cos_x = cos_sub_clamped(sin_w, cos_w, sin_o, cos_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, sin_o, cos_o);
        let cos_p = cos_sub_clamped(sin_x, cos_x, sin_b, cos_b);
        if cos_p <= self.cos_theta_e {
            return 0.0;
        }
        let mut importance = self.phi * cos_p / d2;
        if n != Vec3::ZERO {
            // theta_i' = max(0, theta_i - theta_b), both sides of the surface.
            let cos_i = wi.dot(n).abs();
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            importance *= cos_sub_clamped(sin_i, cos_i, sin_b, cos_b);
        }
        // An importance beyond f32 (a light whose power fits, seen from very near) is the
        // largest finite one, never zero: a light that can reach p must stay choosable.
        if importance.is_finite() {
            importance.max(0.0)
        } else if importance == f32::INFINITY {
            f32::MAX
        } else {
            0.0
        }
    }
}

/// A node: an interior node's first child follows it, `second` is the other; a leaf's
/// `second` is its light.
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: LightBounds,
    second: u32,
    leaf: bool,
}

/// The light BVH of a scene (module documentation).
#[derive(Clone, Debug, Default)]
pub struct LightBvh {
    nodes: Vec<Node>,
    /// The lights at infinity, chosen beside the tree.
    infinite: Vec<u32>,
    /// Per light: the path from the root to its leaf, bit d set where the walk takes the
    /// second child at depth d; `None` for lights outside the tree.
    trail: Vec<Option<u64>>,
    /// How many nodes a descent may visit to learn whether a child whose importance is
    /// positive leads to a light ([`LightBvh::leads_to_a_light`]); 0: it never looks.
    lookahead: u32,
}

impl LightBvh {
    /// Builds the tree over `lights` with pbrt-v4's surface-area-orientation heuristic
    /// ([`build`]).
    pub fn build(lights: &[Light], sphere: &SceneSphere) -> LightBvh {
        LightBvh::build_with(lights, sphere, Split::SahOrientation)
    }

    /// Builds the tree over `lights`, splitting nodes by `split`.
    pub(crate) fn build_with(lights: &[Light], sphere: &SceneSphere, split: Split) -> LightBvh {
        let mut bvh = LightBvh {
            nodes: Vec::new(),
            infinite: Vec::new(),
            trail: vec![None; lights.len()],
            lookahead: LOOKAHEAD,
        };
        let mut leaves: Vec<(u32, LightBounds)> = Vec::new();
        for (i, l) in lights.iter().enumerate() {
            if !l.is_finite() {
                bvh.infinite.push(i as u32);
            } else if let Some(b) = LightBounds::of(l, sphere) {
                leaves.push((i as u32, b));
            }
        }
        if !leaves.is_empty() {
            bvh.build_node(&mut leaves, 0, 0, split);
        }
        bvh
    }

    /// Probability of choosing one of the lights at infinity.
    #[inline]
    fn p_infinite(&self) -> f32 {
        let n = self.infinite.len() as f32;
        let tree = if self.nodes.is_empty() { 0.0 } else { 1.0 };
        if n == 0.0 {
            0.0
        } else {
            n / (n + tree)
        }
    }

    /// Whether a descent from node `i`, whose own importance for (p, n) is positive, can
    /// end at a light: whether a chain of nodes of positive importance leads from it to a
    /// leaf, found depth first, evaluating at most `*budget` importances; `true` when the
    /// budget runs out first (the subtree is then taken as leading to a light).
    fn leads_to_a_light(&self, i: usize, p: Vec3, n: Vec3, budget: &mut u32) -> bool {
        let node = &self.nodes[i];
        if node.leaf {
            return true;
        }
        for child in [i + 1, node.second as usize] {
            if *budget == 0 {
                return true;
            }
            *budget -= 1;
            if self.nodes[child].bounds.importance(p, n) > 0.0
                && self.leads_to_a_light(child, p, n, budget)
            {
                return true;
            }
        }
        false
    }

    /// The two children's probabilities at interior node `i` for receiver (p, n): the
    /// same arithmetic for sampling and for the pdf. A child whose importance is positive
    /// but whose subtree holds no light of positive importance (within the lookahead)
    /// gets none, when the other child has some.
    #[inline]
    fn child_probs(&self, i: usize, p: Vec3, n: Vec3) -> Option<[f32; 2]> {
        let second = self.nodes[i].second as usize;
        let mut a = self.nodes[i + 1].bounds.importance(p, n);
        let mut b = self.nodes[second].bounds.importance(p, n);
        if self.lookahead > 0 && a > 0.0 && b > 0.0 {
            // A node the descent reaches leads to a light, so at most one child does not.
            let (mut budget_a, mut budget_b) = (self.lookahead, self.lookahead);
            if !self.leads_to_a_light(i + 1, p, n, &mut budget_a) {
                a = 0.0;
            } else if !self.leads_to_a_light(second, p, n, &mut budget_b) {
                b = 0.0;
            }
        }
        let mut sum = a + b;
        if sum == f32::INFINITY {
            // Two importances near f32's largest: halved (exactly), their ratio kept.
            (a, b) = (0.5 * a, 0.5 * b);
            sum = a + b;
        }
        if !(sum > 0.0) {
            return None;
        }
        Some([a / sum, b / sum])
    }

    /// Chooses a light for receiver `p` (normal `n`) with `u` in [0, 1): the light and the
    /// probability of choosing it, or `None` when no light can reach `p`.
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<(u32, f32)> {
        let p_inf = self.p_infinite();
        if u < p_inf {
            let m = self.infinite.len();
            let i = ((u / p_inf * m as f32) as usize).min(m - 1);
            return Some((self.infinite[i], p_inf / m as f32));
        }
        if self.nodes.is_empty() {
            return None;
        }
        let mut u = ((u - p_inf) / (1.0 - p_inf)).min(1.0 - f32::EPSILON / 2.0);
        let mut pmf = 1.0 - p_inf;
        let mut i = 0usize;
        loop {
            let node = &self.nodes[i];
            if node.leaf {
                if i == 0 && !(node.bounds.importance(p, n) > 0.0) {
                    return None;
                }
                return Some((node.second, pmf));
            }
            let [a, b] = self.child_probs(i, p, n)?;
            if u < a {
                u = (u / a).min(1.0 - f32::EPSILON / 2.0);
                pmf *= a;
                i += 1;
            } else {
                u = ((u - a) / (1.0 - a)).clamp(0.0, 1.0 - f32::EPSILON / 2.0);
                pmf *= b;
                i = node.second as usize;
            }
        }
    }

    /// This tree with a descent that looks `lookahead` nodes ahead (0: never).
    #[cfg(test)]
    pub(crate) fn with_lookahead(mut self, lookahead: u32) -> LightBvh {
        self.lookahead = lookahead;
        self
    }

    /// The selection mass for receiver `p` (normal `n`): [`LightBvh::pdf`] summed over
    /// every light, in f64. One minus it is the probability that [`LightBvh::sample`]
    /// returns `None`.
    #[cfg(test)]
    pub(crate) fn mass(&self, p: Vec3, n: Vec3) -> f64 {
        (0..self.trail.len() as u32)
            .map(|l| self.pdf(l, p, n) as f64)
            .sum()
    }

    /// The probability that [`LightBvh::sample`] from receiver `p` (normal `n`) chooses
    /// `light` (module documentation).
    pub fn pdf(&self, light: u32, p: Vec3, n: Vec3) -> f32 {
        let p_inf = self.p_infinite();
        let Some(trail) = self.trail.get(light as usize).copied().flatten() else {
            return if self.infinite.contains(&light) {
                p_inf / self.infinite.len() as f32
            } else {
                0.0
            };
        };
        let mut pmf = 1.0 - p_inf;
        let mut i = 0usize;
        let mut depth = 0u32;
        loop {
            let node = &self.nodes[i];
            if node.leaf {
                if i == 0 && !(node.bounds.importance(p, n) > 0.0) {
                    return 0.0;
                }
                return pmf;
            }
            let Some([a, b]) = self.child_probs(i, p, n) else {
                return 0.0;
            };
            if trail >> depth & 1 == 0 {
                pmf *= a;
                i += 1;
            } else {
                pmf *= b;
                i = node.second as usize;
            }
            depth += 1;
        }
    }
}
