//! Mitsuba 3's `cylinder`: an open tube (no caps) of `radius` about the segment from
//! `base` to `base + length * axis`, with its ray test, bounds, hit point and normal.
//!
//! The ray test solves the quadratic in double precision (as Mitsuba 3 does on the CPU),
//! with the discriminant from the distance between the ray and the axis, so that it stays
//! accurate far from the tube; a root counts when its height along the axis lies in
//! `[0, length]`, the nearer first (a ray may pass the near wall beyond an end and hit the
//! inside of the far wall).

use super::{Aabb, Ray, SurfacePoint};
use crate::math::Vec3;

/// Distance along `ray` to the nearest point of the tube with `t` in `(0, t_max)`, if any
/// (two-sided). Rays parallel to the axis never hit it.
#[inline]
pub fn intersect_cylinder(
    ray: &Ray,
    base: Vec3,
    axis: Vec3,
    radius: f32,
    length: f32,
    t_max: f32,
) -> Option<f32> {
    let [near, far] = cylinder_hits(ray, base, axis, radius, length, t_max);
    near.or(far)
}

/// Both distances in `(0, t_max)` at which `ray` meets the tube, near to far (a ray
/// crossing a `null` tube passes both). [`intersect_cylinder`] is the first.
#[inline(always)]
pub fn cylinder_hits(
    ray: &Ray,
    base: Vec3,
    axis: Vec3,
    radius: f32,
    length: f32,
    t_max: f32,
) -> [Option<f32>; 2] {
    let (o, d, a) = (
        (ray.origin - base).as_dvec3(),
        ray.dir.as_dvec3(),
        axis.as_dvec3(),
    );
    let (oz, dz) = (o.dot(a), d.dot(a));
    // The ray projected onto the plane perpendicular to the axis: o_p + t d_p.
    let (op, dp) = (o - a * oz, d - a * dz);
    let aa = dp.length_squared();
    if !(aa > 0.0) {
        return [None, None];
    }
    let half_b = op.dot(dp);
    let r2 = (radius as f64) * (radius as f64);
    // b^2 - a c from the closest approach of the projected ray to the axis, without the
    // cancellation of the textbook form.
    let closest = op - dp * (half_b / aa);
    let disc = (r2 - closest.length_squared()) * aa;
    if !(disc >= 0.0) {
        return [None, None];
    }
    let q = if half_b > 0.0 {
        -half_b - disc.sqrt()
    } else {
        -half_b + disc.sqrt()
    };
    let c = op.length_squared() - r2;
    let (t0, t1) = if q == 0.0 {
        (0.0, 0.0)
    } else {
        let (x, y) = (q / aa, c / q);
        (x.min(y), x.max(y))
    };
    let (length, t_max) = (length as f64, t_max as f64);
    let within = |t: f64| {
        let z = oz + t * dz;
        let tf = t as f32;
        (tf > 0.0 && (tf as f64) < t_max && (0.0..=length).contains(&z)).then_some(tf)
    };
    [within(t0), within(t1)]
}

/// Bounds of the tube: the box of its two end circles (each reaches `radius` times the
/// sine of the angle between an axis of the box and the tube's axis), padded by the
/// rounding of the coordinates.
pub fn cylinder_bounds(base: Vec3, axis: Vec3, radius: f32, length: f32) -> Aabb {
    let top = base + axis * length;
    let reach = (Vec3::ONE - axis * axis).max(Vec3::ZERO).sqrt() * radius.abs();
    let pad = (base.abs().max(top.abs()) + reach) * (4.0 * f32::EPSILON);
    Aabb {
        min: base.min(top) - reach - pad,
        max: base.max(top) + reach + pad,
    }
}

/// The hit at distance `t` along `ray`, moved onto the tube (which cancels the error of
/// the distance), and the tube's normal there: away from the axis, towards it when
/// `inward`.
#[inline]
pub fn cylinder_point(
    ray: &Ray,
    t: f32,
    base: Vec3,
    axis: Vec3,
    radius: f32,
    inward: bool,
) -> SurfacePoint {
    let p = ray.at(t);
    let d = p - base;
    let z = d.dot(axis);
    let radial = (d - axis * z).normalize_or_zero();
    // A hit on the axis itself only happens for a tube of radius zero: any perpendicular.
    let n = if radial == Vec3::ZERO {
        crate::math::Frame::from_z(axis).x
    } else {
        radial
    };
    SurfacePoint {
        position: base + axis * z + n * radius,
        normal: if inward { -n } else { n },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::offset_origin;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    /// The first crossing of the tube along `ray` in `(0, t_end)` found by stepping (and
    /// bisecting each sign change of the squared distance to the axis minus r^2 whose
    /// height lies on the tube), independently of the quadratic.
    fn brute_force(ray: &Ray, base: Vec3, axis: Vec3, r: f32, len: f32, t_end: f64) -> Option<f64> {
        let (o, d, a) = (
            (ray.origin - base).as_dvec3(),
            ray.dir.as_dvec3(),
            axis.as_dvec3(),
        );
        let f = |t: f64| {
            let p = o + d * t;
            (p - a * p.dot(a)).length_squared() - (r as f64).powi(2)
        };
        let steps = 20_000;
        let h = t_end / steps as f64;
        for k in 0..steps {
            let (mut lo, mut hi) = (k as f64 * h, (k + 1) as f64 * h);
            if (f(lo) > 0.0) == (f(hi) > 0.0) {
                continue;
            }
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if (f(lo) > 0.0) == (f(mid) > 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let z = (o + d * lo).dot(a);
            if (0.0..=len as f64).contains(&z) && lo > 0.0 {
                return Some(lo);
            }
        }
        None
    }

    /// Random rays from outside and inside the tube against the brute-force crossing
    /// (rays grazing the tube or passing within 1e-3 of its rims skipped), the hit point
    /// on the tube with its normal, the bounds, and rays leaving the hit from offset
    /// origins.
    #[test]
    fn cylinder_against_brute_force() {
        let base = Vec3::new(0.3, -0.2, 0.5);
        let axis = Vec3::new(0.3, 0.8, -0.4).normalize();
        let (r, len) = (0.6f32, 1.7f32);
        let b = cylinder_bounds(base, axis, r, len);
        let frame = crate::math::Frame::from_z(axis);
        let mut rng = Rng::new(36, 0, 0);
        let (mut hits, mut misses, mut checked) = (0, 0, 0);
        for k in 0..3000 {
            // Origins in a box around the tube (some inside it), random directions.
            let u = rng.next_vec2();
            let v = rng.next_vec2();
            let origin = base
                + axis * (len * (2.0 * u.x - 0.5))
                + frame.x * (3.0 * (u.y - 0.5))
                + frame.y * (3.0 * (v.x - 0.5));
            let dir = uniform_sphere(rng.next_vec2()).0;
            let ray = Ray::new(origin, dir);
            let t_end = 10.0;
            let want = brute_force(&ray, base, axis, r, len, t_end);
            let got = intersect_cylinder(&ray, base, axis, r, len, t_end as f32);
            // Skip near-tangent rays and crossings near a rim, where the two may differ
            // by rounding.
            let (o, d) = ((origin - base).as_dvec3(), dir.as_dvec3());
            let a = axis.as_dvec3();
            let (op, dp) = (o - a * o.dot(a), d - a * d.dot(a));
            let closest = if dp.length_squared() > 0.0 {
                (op - dp * (op.dot(dp) / dp.length_squared())).length()
            } else {
                op.length()
            };
            let near_rim = [want, got.map(f64::from)].iter().flatten().any(|&t| {
                let z = (o + d * t).dot(a);
                z.abs() < 1e-3 || (z - len as f64).abs() < 1e-3 || t < 1e-3
            });
            if (closest - r as f64).abs() < 1e-3 || near_rim {
                continue;
            }
            checked += 1;
            match (want, got) {
                (Some(w), Some(g)) => {
                    hits += 1;
                    assert!(
                        (w - g as f64).abs() < 1e-4 * w.max(1.0),
                        "ray {k}: {w} vs {g}"
                    );
                    let inward = k % 2 == 0;
                    let sp = cylinder_point(&ray, g, base, axis, r, inward);
                    let d = sp.position - base;
                    let radial = d - axis * d.dot(axis);
                    assert!((radial.length() - r).abs() < 1e-5, "on the tube");
                    let out = if inward { -sp.normal } else { sp.normal };
                    assert!((out - radial / r).length() < 1e-4, "normal");
                    assert!(
                        sp.position.cmpge(b.min).all() && sp.position.cmple(b.max).all(),
                        "bounds"
                    );
                    // Leaving from the hit away from the axis (the solid tube is convex),
                    // from the offset origin, never hits the tube again.
                    let d2 = uniform_sphere(rng.next_vec2()).0;
                    if d2.dot(out) > 1e-3 {
                        let o2 = offset_origin(sp.position, sp.normal, d2);
                        let again =
                            intersect_cylinder(&Ray::new(o2, d2), base, axis, r, len, 100.0);
                        assert!(again.is_none(), "ray {k} re-hit its start: {again:?}");
                    }
                }
                (None, None) => misses += 1,
                (w, g) => panic!("ray {k}: brute force {w:?}, quadratic {g:?}"),
            }
        }
        assert!(
            hits > 300 && misses > 300 && checked > 2000,
            "{hits} {misses} {checked}"
        );
        // Along the axis: no hit; t_max excludes.
        let along = Ray::new(base + frame.x * 0.1, axis);
        assert!(intersect_cylinder(&along, base, axis, r, len, 100.0).is_none());
        let at = Ray::new(base + axis * 0.5 - frame.x * 2.0, frame.x);
        let t = intersect_cylinder(&at, base, axis, r, len, 100.0).unwrap();
        assert!((t - 1.4).abs() < 1e-5, "{t}");
        assert!(intersect_cylinder(&at, base, axis, r, len, 1.39).is_none());
        // From inside, the far wall.
        let inside = Ray::new(base + axis * 0.5, frame.x);
        let t = intersect_cylinder(&inside, base, axis, r, len, 100.0).unwrap();
        assert!((t - r).abs() < 1e-6);
        // Through the open top, the inside of the wall (no cap stops it).
        let ray = Ray::new(
            base + axis * (len + 0.2),
            (frame.x - axis * 0.5).normalize(),
        );
        let want = brute_force(&ray, base, axis, r, len, 10.0).unwrap();
        let got = intersect_cylinder(&ray, base, axis, r, len, 10.0).unwrap();
        assert!((want - got as f64).abs() < 1e-5, "{want} vs {got}");
    }
}
