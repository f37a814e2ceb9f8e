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
}

impl LightBvh {
    /// Builds the tree over `lights`: median splits along the widest axis of the centres,
    /// so that the depth stays below 64 (the bit trail's length) for any count of lights.
    pub fn build(lights: &[Light], sphere: &SceneSphere) -> LightBvh {
        let mut bvh = LightBvh {
            nodes: Vec::new(),
            infinite: Vec::new(),
            trail: vec![None; lights.len()],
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
            bvh.build_node(&mut leaves, 0, 0);
        }
        bvh
    }

    fn build_node(&mut self, leaves: &mut [(u32, LightBounds)], depth: u32, trail: u64) -> usize {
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
        let centres = leaves
            .iter()
            .fold(Aabb::EMPTY, |a, (_, b)| a.grow(b.bounds.centroid()));
        let extent = centres.max - centres.min;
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
        let mid = leaves.len() / 2;
        let bounds = leaves[1..]
            .iter()
            .fold(leaves[0].1, |a, (_, b)| LightBounds::union(&a, b));
        self.nodes.push(Node {
            bounds,
            second: 0,
            leaf: false,
        });
        let (left, right) = leaves.split_at_mut(mid);
        self.build_node(left, depth + 1, trail);
        let second = self.build_node(right, depth + 1, trail | (1u64 << depth));
        self.nodes[index].second = second as u32;
        index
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

    /// The two children's probabilities at interior node `i` for receiver (p, n): the
    /// same arithmetic for sampling and for the pdf.
    #[inline]
    fn child_probs(&self, i: usize, p: Vec3, n: Vec3) -> Option<[f32; 2]> {
        let a = self.nodes[i + 1].bounds.importance(p, n);
        let b = self.nodes[self.nodes[i].second as usize]
            .bounds
            .importance(p, n);
        let mut sum = a + b;
        let (mut a, mut b) = (a, b);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::testing::sphere;
    use crate::math::rng::Rng;
    use crate::math::Rgb;

    /// Many lights of very different size and power: 40 random triangles (areas over four
    /// decades, radiances over five), a sphere, a disk, a point and a spot light, and a
    /// background beside the tree.
    fn many_lights(rng: &mut Rng) -> Vec<Light> {
        let mut lights = Vec::new();
        for _ in 0..40 {
            let c = rng.next_vec3() * 4.0 - Vec3::splat(2.0);
            let size = 10f32.powf(rng.next_f32() * 2.0 - 2.0);
            let a = c + (rng.next_vec3() - Vec3::splat(0.5)) * size;
            let b = c + (rng.next_vec3() - Vec3::splat(0.5)) * size;
            let l = 10f32.powf(rng.next_f32() * 5.0 - 2.0);
            lights.push(Light::area(c, a, b, Rgb::new(l, 0.5 * l, 0.2 * l)));
        }
        lights.push(Light::sphere(
            Vec3::new(0.5, 0.2, 1.0),
            0.3,
            false,
            Rgb::splat(4.0),
        ));
        lights.push(Light::disk(
            Vec3::new(-1.0, 0.5, 0.0),
            Vec3::new(0.3, -0.2, 0.9).normalize(),
            0.2,
            Rgb::splat(20.0),
        ));
        lights.push(Light::Point {
            position: Vec3::new(0.0, -1.5, 0.5),
            intensity: Rgb::splat(3.0),
        });
        lights.push(Light::Spot {
            position: Vec3::new(1.0, 1.0, 1.0),
            frame: crate::math::Frame::from_z(Vec3::new(-1.0, -1.0, -1.0).normalize()),
            intensity: Rgb::splat(30.0),
            cos_cutoff: 0.8,
            cos_falloff_start: 0.9,
            texture: None,
        });
        lights.push(Light::Background {
            radiance: Rgb::splat(0.1),
        });
        lights
    }

    fn receiver(rng: &mut Rng) -> (Vec3, Vec3) {
        let p = rng.next_vec3() * 6.0 - Vec3::splat(3.0);
        let n = (rng.next_vec3() - Vec3::splat(0.5)).normalize();
        (p, n)
    }

    /// For random receivers and random numbers, the pmf `sample` returns is `pdf` of the
    /// light it returns, bit for bit, the pdf sums to at most one over the lights (1e-5),
    /// and to one for most receivers (what is missing is the probability of `None`, which
    /// [`choices_follow_the_pdf`] tests).
    #[test]
    fn pdf_is_the_sampling_probability_and_sums_to_one() {
        let mut rng = Rng::new(0x25, 0, 0);
        let s = sphere();
        let lights = many_lights(&mut rng);
        let bvh = LightBvh::build(&lights, &s);
        let (mut returned, mut whole) = (0, 0);
        for _ in 0..2000 {
            let (p, n) = receiver(&mut rng);
            let sum: f64 = (0..lights.len() as u32)
                .map(|l| bvh.pdf(l, p, n) as f64)
                .sum();
            assert!(sum <= 1.0 + 1e-5, "pdfs from {p} sum to {sum}");
            whole += usize::from((sum - 1.0).abs() < 1e-5);
            for _ in 0..20 {
                match bvh.sample(p, n, rng.next_f32()) {
                    Some((l, pmf)) => {
                        assert!(pmf > 0.0);
                        assert_eq!(pmf, bvh.pdf(l, p, n), "light {l} from {p}");
                        returned += 1;
                    }
                    None => assert!(sum < 1.0 - 1e-6),
                }
            }
        }
        assert!(returned > 30_000 && whole > 200, "{returned} {whole}");
    }

    /// Chi-square test of the frequencies of `sample`'s choices against `pdf` for fixed
    /// receivers (with a bin for `None`, expected 1 - the sum of the pdfs; lights with
    /// fewer than 5 expected choices pooled), at a significance
    /// of 1e-4 for each of the 8 receivers (Wilson-Hilferty's approximation of the
    /// chi-square quantile).
    #[test]
    fn choices_follow_the_pdf() {
        let mut rng = Rng::new(0x25, 1, 0);
        let s = sphere();
        let lights = many_lights(&mut rng);
        let bvh = LightBvh::build(&lights, &s);
        let n_samples = 200_000;
        for _ in 0..8 {
            let (p, n) = receiver(&mut rng);
            let mut counts = vec![0u32; lights.len() + 1];
            for _ in 0..n_samples {
                match bvh.sample(p, n, rng.next_f32()) {
                    Some((l, _)) => counts[l as usize] += 1,
                    None => counts[lights.len()] += 1,
                }
            }
            let mut pdfs: Vec<f64> = (0..lights.len() as u32)
                .map(|l| bvh.pdf(l, p, n) as f64)
                .collect();
            let none = (1.0 - pdfs.iter().sum::<f64>()).max(0.0);
            pdfs.push(if none < 1e-6 { 0.0 } else { none });
            let (mut chi2, mut dof) = (0.0f64, 0i32);
            let (mut pooled_o, mut pooled_e) = (0.0f64, 0.0f64);
            for (l, &c) in counts.iter().enumerate() {
                let e = pdfs[l] * n_samples as f64;
                if e == 0.0 {
                    assert_eq!(c, 0, "light {l} chosen with pdf 0");
                } else if e < 5.0 {
                    pooled_o += c as f64;
                    pooled_e += e;
                } else {
                    chi2 += (c as f64 - e).powi(2) / e;
                    dof += 1;
                }
            }
            if pooled_e > 0.0 {
                chi2 += (pooled_o - pooled_e).powi(2) / pooled_e.max(1e-9);
                dof += 1;
            }
            let k = (dof - 1).max(1) as f64;
            // the 1 - 1e-4 quantile: z = 3.719
            let quantile = k * (1.0 - 2.0 / (9.0 * k) + 3.719 * (2.0 / (9.0 * k)).sqrt()).powi(3);
            assert!(
                chi2 < quantile,
                "receiver {p}: chi2 {chi2} with {k} dof (limit {quantile})"
            );
        }
    }

    /// The importance is zero behind a one-sided light and positive in front of it.
    #[test]
    fn importance_is_zero_behind_a_light() {
        let s = sphere();
        let l = Light::area(
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Rgb::ONE,
        );
        let b = LightBounds::of(&l, &s).unwrap();
        let front = Vec3::new(0.3, 0.3, 2.0);
        assert!(b.importance(front, Vec3::Z) > 0.0);
        assert_eq!(b.importance(Vec3::new(0.3, 0.3, -2.0), Vec3::Z), 0.0);
    }

    /// A spot whose beam width equals its cutoff (a hard edge) still lights what its cone
    /// holds, on the axis and near the edge.
    #[test]
    fn hard_edged_spot_is_choosable_inside_its_cone() {
        let s = sphere();
        let l = Light::spot(Vec3::ZERO, Vec3::Z, Rgb::ONE, 20.0, 20.0);
        let b = LightBounds::of(&l, &s).unwrap();
        assert!(b.importance(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z) > 0.0);
        let near_edge = Vec3::new(19.5f32.to_radians().sin(), 0.0, 19.5f32.to_radians().cos());
        assert!(b.importance(near_edge * 2.0, -Vec3::Z) > 0.0);
        let outside = Vec3::new(25f32.to_radians().sin(), 0.0, 25f32.to_radians().cos());
        assert_eq!(b.importance(outside * 2.0, -Vec3::Z), 0.0);
    }

    /// Lights whose power fits f32 but whose importance seen from very near does not stay
    /// choosable: every light is chosen with a positive probability, the sampled
    /// probability is the pdf, and the pdfs sum to one.
    #[test]
    fn importances_beyond_single_precision_keep_every_light_choosable() {
        let s = sphere();
        let bright = Rgb::splat(2e37);
        let lights = [
            Light::Point {
                position: Vec3::new(0.0, 0.0, 1e-3),
                intensity: bright,
            },
            Light::Point {
                position: Vec3::new(2e-3, 0.0, 1e-3),
                intensity: bright,
            },
            Light::Point {
                position: Vec3::new(0.5, 0.5, 0.5),
                intensity: Rgb::ONE,
            },
        ];
        let bvh = LightBvh::build(&lights, &s);
        let (p, n) = (Vec3::new(1e-3, 0.0, 0.0), Vec3::Z);
        let sum: f32 = (0..3).map(|l| bvh.pdf(l, p, n)).sum();
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
        for l in 0..2 {
            assert!(bvh.pdf(l, p, n) > 0.1, "light {l}: {}", bvh.pdf(l, p, n));
        }
        for k in 0..64 {
            let (l, pmf) = bvh.sample(p, n, (k as f32 + 0.5) / 64.0).expect("a light");
            assert_eq!(pmf, bvh.pdf(l, p, n));
        }
    }
}
