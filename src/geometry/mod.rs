//! Shapes (triangles, analytic spheres, disks and cylinders), rays, hits and robust ray
//! offsets.
//!
//! The BVH over all primitives lives in [`bvh`]; [`instance`] places shape groups by
//! instances under a top-level BVH; [`supporting`] finds the walls that no shadow segment
//! inside the scene can cross.

pub mod bvh;
pub mod crossings;
pub mod cylinder;
#[cfg(feature = "embree")]
pub mod embree;
mod flat;
pub mod instance;
pub mod supporting;
mod tangents;

use crate::math::{Vec2, Vec3};

/// pbrt's `gamma(3)` with the unit roundoff `2^-24`.
const GAMMA3: f32 = 3.0 * (f32::EPSILON * 0.5) / (1.0 - 3.0 * (f32::EPSILON * 0.5));
/// Scale of the far slab distance that keeps a box test conservative under rounding (the
/// tree's and the flat packets' slab tests).
pub(crate) const FAR_SCALE: f32 = 1.0 + 2.0 * GAMMA3;

/// A ray `origin + t * dir`, `t` in `(0, t_max)`. `dir` is unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
}

impl Ray {
    #[inline]
    pub fn new(origin: Vec3, dir: Vec3) -> Ray {
        Ray { origin, dir }
    }

    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// `1 / d` per component, in one 4-wide division instead of three scalar ones (the same
/// IEEE quotients; the unused fourth lane divides by zero, harmlessly).
#[inline(always)]
pub(crate) fn reciprocal(d: Vec3) -> Vec3 {
    Vec3::from(glam::Vec3A::ONE / glam::Vec3A::from(d))
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    #[inline]
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    #[inline]
    pub fn grow(self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    #[inline]
    pub fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Surface area (0 for an empty box).
    #[inline]
    pub fn area(&self) -> f32 {
        let d = (self.max - self.min).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }
}

/// A geometric primitive. Triangles are one-sided for lights and diffuse/Phong surfaces
/// only through the material's use of the geometric normal; intersection is two-sided.
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// Triangle (a, b, c); geometric normal `normalize(cross(b - a, c - a))`.
    Triangle { a: Vec3, b: Vec3, c: Vec3 },
    /// Sphere; geometric normal points outwards (a scene may turn it inwards for a sphere
    /// that emits inwards, see `Scene::intersect`).
    Sphere { center: Vec3, radius: f32 },
    /// Flat disk of `radius` about `center` in the plane through it perpendicular to the
    /// unit `normal`, which is its geometric normal (its front side).
    Disk {
        center: Vec3,
        normal: Vec3,
        radius: f32,
    },
    /// Mitsuba's open tube (no caps) of `radius` about the segment from `base` to
    /// `base + length * axis` (`axis` unit); geometric normal away from the axis, towards
    /// it when `inward` ([`cylinder`]).
    Cylinder {
        base: Vec3,
        axis: Vec3,
        radius: f32,
        length: f32,
        inward: bool,
    },
}

/// A shape with its material and, if it emits, the index of its light.
#[derive(Clone, Copy, Debug)]
pub struct Primitive {
    pub shape: Shape,
    pub material: u32,
    /// Index into the scene's light list, if this primitive is an area light.
    pub light: Option<u32>,
}

/// The closest intersection along a ray.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
}

/// Where a ray hit, with everything shading needs.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub position: Vec3,
    /// Unit geometric normal (triangle winding / sphere outward).
    pub normal: Vec3,
}

/// What shading needs of a primitive beyond its shape, kept in an array beside the
/// primitives (indexed like them; the BVH never sees it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfaceAttributes {
    /// The geometric normal shades; texture coordinates are (0, 0).
    None,
    /// A triangle's unit vertex normals (`None`: flat) and vertex texture coordinates, in
    /// the order of the shape's vertices a, b, c; both interpolated with barycentrics.
    Triangle {
        normals: Option<[Vec3; 3]>,
        uvs: Option<[Vec2; 3]>,
    },
    /// Mitsuba's sphere parameterisation: u = phi / (2 pi), v = theta / pi of the point
    /// in the sphere's local frame (unit `axes` x, y, z about `center`).
    Sphere { center: Vec3, axes: [Vec3; 3] },
    /// Mitsuba's disk parameterisation: u = r / `radius`, v = phi / (2 pi) of the point in
    /// the disk's local frame (unit `axes` x, y in its plane about `center`).
    Disk {
        center: Vec3,
        axes: [Vec3; 2],
        radius: f32,
    },
    /// Mitsuba's cylinder parameterisation: u = phi / (2 pi), v = z / `length` of the
    /// point in the tube's local frame (unit `axes` x, y, z about `base`, z its axis).
    Cylinder {
        base: Vec3,
        axes: [Vec3; 3],
        length: f32,
    },
}

/// Interpolated shading normals closer than this (squared distance) to the geometric
/// normal are replaced by it, so that flat meshes with vertex normals shade exactly as
/// without them.
const SHADING_NORMAL_EPS2: f32 = 1e-10;

impl SurfaceAttributes {
    /// Shading normal and texture coordinates at point `p` of `shape`, whose geometric
    /// normal there is `normal`. The shading normal is the normalised barycentric blend of
    /// the vertex normals, or `normal` when that is degenerate or on the other side.
    pub fn shading(&self, shape: &Shape, p: Vec3, normal: Vec3) -> (Vec3, Vec2) {
        match (*self, *shape) {
            (SurfaceAttributes::Triangle { normals, uvs }, Shape::Triangle { a, b, c }) => {
                let (e1, e2, q) = (b - a, c - a, p - a);
                let n = e1.cross(e2);
                let inv = 1.0 / n.length_squared();
                let w1 = q.cross(e2).dot(n) * inv;
                let w2 = e1.cross(q).dot(n) * inv;
                let w0 = 1.0 - w1 - w2;
                let shading = match normals {
                    None => normal,
                    Some([n0, n1, n2]) => {
                        let s = (n0 * w0 + n1 * w1 + n2 * w2).normalize_or_zero();
                        if !(s.dot(normal) > 0.0)
                            || (s - normal).length_squared() < SHADING_NORMAL_EPS2
                        {
                            normal
                        } else {
                            s
                        }
                    }
                };
                let uv = match uvs {
                    None => Vec2::ZERO,
                    Some([t0, t1, t2]) => t0 * w0 + t1 * w1 + t2 * w2,
                };
                (shading, if uv.is_finite() { uv } else { Vec2::ZERO })
            }
            (SurfaceAttributes::Sphere { center, axes }, _) => {
                let d = p - center;
                let l = Vec3::new(d.dot(axes[0]), d.dot(axes[1]), d.dot(axes[2]));
                let r = l.length();
                if !(r > 0.0) {
                    return (normal, Vec2::ZERO);
                }
                let theta = (l.z / r).clamp(-1.0, 1.0).acos();
                let mut phi = l.y.atan2(l.x);
                if phi < 0.0 {
                    phi += 2.0 * std::f32::consts::PI;
                }
                let uv = Vec2::new(
                    phi * (0.5 * std::f32::consts::FRAC_1_PI),
                    theta * std::f32::consts::FRAC_1_PI,
                );
                (normal, uv)
            }
            (
                SurfaceAttributes::Disk {
                    center,
                    axes,
                    radius,
                },
                _,
            ) => {
                let d = p - center;
                let (x, y) = (d.dot(axes[0]), d.dot(axes[1]));
                let mut phi = y.atan2(x);
                if phi < 0.0 {
                    phi += 2.0 * std::f32::consts::PI;
                }
                let uv = Vec2::new(
                    ((x * x + y * y).sqrt() / radius).min(1.0),
                    phi * (0.5 * std::f32::consts::FRAC_1_PI),
                );
                (normal, if uv.is_finite() { uv } else { Vec2::ZERO })
            }
            (SurfaceAttributes::Cylinder { base, axes, length }, _) => {
                let d = p - base;
                let mut phi = d.dot(axes[1]).atan2(d.dot(axes[0]));
                if phi < 0.0 {
                    phi += 2.0 * std::f32::consts::PI;
                }
                let uv = Vec2::new(
                    phi * (0.5 * std::f32::consts::FRAC_1_PI),
                    d.dot(axes[2]) / length,
                );
                (normal, if uv.is_finite() { uv } else { Vec2::ZERO })
            }
            _ => (normal, Vec2::ZERO),
        }
    }
}

impl Shape {
    pub fn bounds(&self) -> Aabb {
        match *self {
            Shape::Triangle { a, b, c } => Aabb::EMPTY.grow(a).grow(b).grow(c),
            Shape::Sphere { center, radius } => Aabb {
                min: center - Vec3::splat(radius),
                max: center + Vec3::splat(radius),
            },
            Shape::Disk {
                center,
                normal,
                radius,
            } => {
                // Per axis, the disk reaches radius * sin(angle between the axis and normal).
                let reach = (Vec3::ONE - normal * normal).max(Vec3::ZERO).sqrt() * radius;
                Aabb {
                    min: center - reach,
                    max: center + reach,
                }
            }
            Shape::Cylinder {
                base,
                axis,
                radius,
                length,
                ..
            } => cylinder::cylinder_bounds(base, axis, radius, length),
        }
    }

    /// Distance along `ray` to the nearest intersection in `(t_min, t_max)`, if any.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<f32> {
        match *self {
            Shape::Triangle { a, b, c } => intersect_triangle(ray, a, b, c, t_max),
            Shape::Sphere { center, radius } => intersect_sphere(ray, center, radius, t_max),
            Shape::Disk {
                center,
                normal,
                radius,
            } => intersect_disk(ray, center, normal, radius, t_max),
            Shape::Cylinder {
                base,
                axis,
                radius,
                length,
                ..
            } => cylinder::intersect_cylinder(ray, base, axis, radius, length, t_max),
        }
    }

    /// Position and geometric normal of the hit at distance `t` along `ray`.
    #[inline]
    pub fn surface_point(&self, ray: &Ray, t: f32) -> SurfacePoint {
        match *self {
            Shape::Triangle { a, b, c } => SurfacePoint {
                position: ray.at(t),
                normal: (b - a).cross(c - a).normalize(),
            },
            Shape::Sphere { center, radius } => {
                // Re-project onto the sphere to cancel the error of the quadratic solve.
                let n = (ray.at(t) - center).normalize();
                SurfacePoint {
                    position: center + n * radius,
                    normal: n,
                }
            }
            Shape::Disk { center, normal, .. } => {
                // Projected onto the plane, which cancels the error of the ray's distance.
                let p = ray.at(t);
                SurfacePoint {
                    position: p - normal * (p - center).dot(normal),
                    normal,
                }
            }
            Shape::Cylinder {
                base,
                axis,
                radius,
                inward,
                ..
            } => cylinder::cylinder_point(ray, t, base, axis, radius, inward),
        }
    }
}

/// Möller-Trumbore ray/triangle test (two-sided).
#[inline]
pub fn intersect_triangle(ray: &Ray, a: Vec3, b: Vec3, c: Vec3, t_max: f32) -> Option<f32> {
    intersect_triangle_edges(ray, a, b - a, c - a, t_max)
}

/// [`intersect_triangle`] with the edges `e1 = b - a` and `e2 = c - a` given (the BVH
/// stores them): the same arithmetic, so the same distances bit for bit.
#[inline(always)]
pub fn intersect_triangle_edges(ray: &Ray, a: Vec3, e1: Vec3, e2: Vec3, t_max: f32) -> Option<f32> {
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = ray.dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > 0.0 && t < t_max).then_some(t)
}

/// Ray/sphere test in the numerically stable form (pbrt's discriminant via
/// the distance from the centre to the ray).
#[inline(always)]
pub fn intersect_sphere(ray: &Ray, center: Vec3, radius: f32, t_max: f32) -> Option<f32> {
    let [near, far] = sphere_hits(ray, center, radius, t_max);
    near.or(far)
}

/// Both distances in `(0, t_max)` at which `ray` meets the sphere, near to far (a ray
/// crossing a `null` sphere passes both: [`crossings`]). [`intersect_sphere`] is the first.
#[inline(always)]
pub fn sphere_hits(ray: &Ray, center: Vec3, radius: f32, t_max: f32) -> [Option<f32>; 2] {
    let oc = ray.origin - center;
    let b = oc.dot(ray.dir);
    // Distance of the centre from the ray line, squared, computed without cancellation.
    let perp = oc - ray.dir * b;
    let disc = radius * radius - perp.length_squared();
    if disc < 0.0 {
        return [None, None];
    }
    let sq = disc.sqrt();
    // q has the sign of -b; the two roots are q and c / q.
    let q = if b > 0.0 { -b - sq } else { -b + sq };
    let c = oc.length_squared() - radius * radius;
    let (t0, t1) = if q == 0.0 {
        (0.0, 0.0)
    } else {
        let r0 = c / q;
        (r0.min(q), r0.max(q))
    };
    let within = |t: f32| (t > 0.0 && t < t_max).then_some(t);
    [within(t0), within(t1)]
}

/// Ray/disk test (two-sided): the distance to the disk's plane, and whether the point
/// there lies within `radius` of the centre (the rim included). Rays parallel to the plane
/// never hit it.
#[inline(always)]
pub fn intersect_disk(
    ray: &Ray,
    center: Vec3,
    normal: Vec3,
    radius: f32,
    t_max: f32,
) -> Option<f32> {
    let denom = ray.dir.dot(normal);
    if denom == 0.0 || !denom.is_finite() {
        return None;
    }
    let t = (center - ray.origin).dot(normal) / denom;
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    let d = ray.at(t) - center;
    // The in-plane offset: d's part along the normal is rounding error only.
    let in_plane = d - normal * d.dot(normal);
    (in_plane.length_squared() <= radius * radius).then_some(t)
}

/// Scale of the offset that moves a ray origin off the surface it starts on: relative to
/// the magnitude of the coordinates, so it stays above the rounding error of the hit point.
#[inline]
pub fn offset_scale(p: Vec3) -> f32 {
    1e-4 * (1.0 + p.abs().max_element())
}

/// Moves `p` off its surface (normal `n`) to the side that `dir` leaves into.
#[inline]
pub fn offset_origin(p: Vec3, n: Vec3, dir: Vec3) -> Vec3 {
    let e = offset_scale(p);
    if n.dot(dir) >= 0.0 {
        p + n * e
    } else {
        p - n * e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_hit_from_outside_and_inside() {
        let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        let t = intersect_sphere(&r, Vec3::ZERO, 1.0, f32::INFINITY).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        let r = Ray::new(Vec3::ZERO, Vec3::Z);
        let t = intersect_sphere(&r, Vec3::ZERO, 1.0, f32::INFINITY).unwrap();
        assert!((t - 1.0).abs() < 1e-5);
        assert!(intersect_sphere(&r, Vec3::new(0.0, 0.0, -3.0), 1.0, f32::INFINITY).is_none());
    }

    /// Ray/disk: hits from both sides at the plane's distance, misses beyond the rim, along
    /// the plane and behind the origin; hit points lie on the disk's plane; the bounds hold
    /// every rim point; rays leaving the disk from offset origins never re-hit it.
    #[test]
    fn disk_hit_miss_bounds_and_offsets() {
        let center = Vec3::new(0.3, -0.2, 1.5);
        let normal = Vec3::new(0.2, -0.5, 0.8).normalize();
        let radius = 0.7;
        let disk = Shape::Disk {
            center,
            normal,
            radius,
        };
        let frame = crate::math::Frame::from_z(normal);
        let mut rng = crate::math::rng::Rng::new(10, 0, 0);
        let b = disk.bounds();
        for k in 0..20_000 {
            let phi = 2.0 * std::f32::consts::PI * rng.next_f32();
            let rim = center + (frame.x * phi.cos() + frame.y * phi.sin()) * radius;
            assert!(rim.cmpge(b.min - 1e-5).all() && rim.cmple(b.max + 1e-5).all());
            // A target inside (r < 0.95 R) or outside (r > 1.05 R) the disk.
            let r = radius
                * if k % 2 == 0 {
                    0.95 * rng.next_f32().sqrt()
                } else {
                    1.05 + rng.next_f32()
                };
            let target = center + (frame.x * phi.cos() + frame.y * phi.sin()) * r;
            let w = crate::math::sampling::uniform_sphere(rng.next_vec2()).0;
            if w.dot(normal).abs() < 1e-2 {
                continue;
            }
            let origin = target + w * (0.1 + 3.0 * rng.next_f32());
            let ray = Ray::new(origin, (target - origin).normalize());
            let dist = (target - origin).length();
            let hit = disk.intersect(&ray, f32::INFINITY);
            if k % 2 == 0 {
                let t = hit.expect("a ray aimed inside the disk hits it");
                assert!((t - dist).abs() < 1e-4 * dist.max(1.0));
                let sp = disk.surface_point(&ray, t);
                assert!((sp.position - center).dot(normal).abs() < 1e-6);
                assert_eq!(sp.normal, normal);
                assert!(disk.intersect(&ray, t * 0.999).is_none(), "t_max excludes");
                // Leaving from the hit, on either side, never hits the disk again.
                let d = crate::math::sampling::uniform_sphere(rng.next_vec2()).0;
                let o = offset_origin(sp.position, normal, d);
                assert!(disk.intersect(&Ray::new(o, d), f32::INFINITY).is_none());
            } else {
                assert!(hit.is_none(), "beyond the rim");
            }
            // The reverse ray (the disk behind its origin) misses.
            assert!(disk
                .intersect(&Ray::new(origin, -ray.dir), f32::INFINITY)
                .is_none());
        }
        // Along the plane: no hit.
        let along = Ray::new(center - frame.x * 2.0, frame.x);
        assert!(disk.intersect(&along, f32::INFINITY).is_none());
    }

    #[test]
    fn triangle_hit_and_miss() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let r = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z);
        assert!((intersect_triangle(&r, a, b, c, 10.0).unwrap() - 1.0).abs() < 1e-6);
        let r = Ray::new(Vec3::new(0.8, 0.8, 1.0), -Vec3::Z);
        assert!(intersect_triangle(&r, a, b, c, 10.0).is_none());
    }

    #[test]
    fn offsets_avoid_self_intersection_on_spheres() {
        // Rays leaving a sphere from points on it must not hit it again (outward), and
        // inward rays must hit the far side, not the start point.
        let mut rng = crate::math::rng::Rng::new(9, 0, 0);
        let center = Vec3::new(0.55831, 0.02453, -0.78002);
        let s = Shape::Sphere {
            center,
            radius: 0.5,
        };
        for _ in 0..20_000 {
            let n = crate::math::sampling::uniform_sphere(rng.next_vec2()).0;
            let p = center + n * 0.5;
            let d = crate::math::sampling::uniform_sphere(rng.next_vec2()).0;
            let o = offset_origin(p, n, d);
            let hit = s.intersect(&Ray::new(o, d), f32::INFINITY);
            if d.dot(n) > 1e-3 {
                assert!(hit.is_none(), "outward ray re-hit its sphere");
            } else if d.dot(n) < -1e-3 {
                let t = hit.expect("inward ray must hit the far side");
                assert!(t > 1e-3);
            }
        }
    }
}
