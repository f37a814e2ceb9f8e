//! One-sided triangle area lights: uniform positions on the triangle, cosine-weighted
//! emission about its normal, radiance only on the front side.

use super::{Emission, HitRadiance, Illumination, Light};
use crate::math::sampling::{cos_hemisphere, cos_hemisphere_pdf_w, uniform_triangle};
use crate::math::{Frame, Rgb, Vec2, Vec3, EPS_COSINE};

impl Light {
    /// A one-sided triangle area light (a, b, c) emitting on the side of
    /// `normalize(cross(b - a, c - a))`.
    pub fn area(a: Vec3, b: Vec3, c: Vec3, radiance: Rgb) -> Light {
        let e1 = b - a;
        let e2 = c - a;
        let n = e1.cross(e2);
        let area = 0.5 * n.length();
        Light::Area {
            p0: a,
            e1,
            e2,
            frame: Frame::from_z(n.normalize()),
            inv_area: 1.0 / area,
            radiance,
        }
    }
}

/// The point of the triangle `p0, p0 + e1, p0 + e2` that [`uniform_triangle`] maps `u`
/// to (area measure, density `1 / area`); `illuminate` and `emit` both draw it.
#[inline]
pub(super) fn point_on(p0: Vec3, e1: Vec3, e2: Vec3, u: Vec2) -> Vec3 {
    let b = uniform_triangle(u);
    p0 + e1 * b.x + e2 * b.y
}

/// Next event estimation towards `point` on the light (normal `frame.z`) from `receiver`:
/// `None` from behind, at grazing angles or at zero distance.
#[inline]
pub(super) fn illuminate(
    point: Vec3,
    frame: &Frame,
    inv_area: f32,
    radiance: Rgb,
    receiver: Vec3,
) -> Option<Illumination> {
    let to_light = point - receiver;
    let dist_sqr = to_light.length_squared();
    let distance = dist_sqr.sqrt();
    let dir_to_light = to_light / distance;
    let cos_at_light = frame.z.dot(-dir_to_light);
    if cos_at_light < EPS_COSINE || !distance.is_finite() || distance == 0.0 {
        return None;
    }
    Some(Illumination {
        radiance,
        dir_to_light,
        distance,
        direct_pdf_w: inv_area * dist_sqr / cos_at_light,
        emission_pdf_w: inv_area * cos_hemisphere_pdf_w(cos_at_light),
        cos_at_light,
    })
}

/// A light sub-path leaving `position` in a cosine-weighted direction about `frame.z`.
#[inline]
pub(super) fn emit(
    position: Vec3,
    frame: &Frame,
    inv_area: f32,
    radiance: Rgb,
    u_dir: Vec2,
) -> Emission {
    let (mut local, pdf_w) = cos_hemisphere(u_dir);
    // The walk must leave the surface: bias grazing samples to the threshold.
    local.z = local.z.max(EPS_COSINE);
    Emission {
        energy: radiance * local.z,
        position,
        dir: frame.to_world(local),
        emission_pdf_w: pdf_w * inv_area,
        direct_pdf_a: inv_area,
        cos_at_light: local.z,
    }
}

/// What a ray along `ray_dir` receives from the light it hits; `None` from behind.
#[inline]
pub(super) fn radiance(
    frame: &Frame,
    inv_area: f32,
    radiance: Rgb,
    ray_dir: Vec3,
) -> Option<HitRadiance> {
    let cos = frame.z.dot(-ray_dir);
    if cos <= 0.0 {
        return None;
    }
    Some(HitRadiance {
        radiance,
        direct_pdf_a: inv_area,
        emission_pdf_w: cos_hemisphere_pdf_w(cos) * inv_area,
    })
}

#[cfg(test)]
mod tests {
    use super::super::testing::{
        area_light, ceiling_tri, mean_and_sigma, rel_close, sphere, tilted_tri, tri_area,
        tri_normal, L_CEILING,
    };
    use super::*;
    use crate::geometry::{intersect_triangle, Ray};
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;
    use crate::math::PI;

    /// Receivers on the emitting side of a triangle: near, far, off axis.
    fn receivers(t: &[Vec3; 3]) -> [Vec3; 3] {
        let c = (t[0] + t[1] + t[2]) / 3.0;
        let n = tri_normal(t);
        let side = (t[1] - t[0]).normalize();
        [
            c + n * 0.15,
            c + n * 1.2 + side * 0.3,
            c + n * 0.5 - side * 0.9,
        ]
    }

    /// The `u` for which `uniform_triangle(u)` gives barycentrics (b1, b2) (the weights
    /// of e1 and e2).
    fn inverse_uniform_triangle(b1: f32, b2: f32) -> Vec2 {
        let t = 1.0 - b1;
        Vec2::new(t * t, if t > 0.0 { (b2 / t).min(1.0) } else { 0.0 })
    }

    /// Barycentrics (weights of e1 = b - a, e2 = c - a) of a point in the triangle's plane.
    fn barycentrics(t: &[Vec3; 3], x: Vec3) -> (f32, f32) {
        let (e1, e2, d) = (t[1] - t[0], t[2] - t[0], x - t[0]);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d1, d2) = (d.dot(e1), d.dot(e2));
        let den = d11 * d22 - d12 * d12;
        let b1 = ((d22 * d1 - d12 * d2) / den).clamp(0.0, 1.0);
        let b2 = ((d11 * d2 - d12 * d1) / den).clamp(0.0, 1.0 - b1);
        (b1, b2)
    }

    /// Solid angle of a triangle seen from `r` (Van Oosterom and Strackee), in f64.
    fn solid_angle(t: &[Vec3; 3], r: Vec3) -> f64 {
        let v = |p: Vec3| {
            let d = p - r;
            [d.x as f64, d.y as f64, d.z as f64]
        };
        let (a, b, c) = (v(t[0]), v(t[1]), v(t[2]));
        let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let cross = |x: [f64; 3], y: [f64; 3]| {
            [
                x[1] * y[2] - x[2] * y[1],
                x[2] * y[0] - x[0] * y[2],
                x[0] * y[1] - x[1] * y[0],
            ]
        };
        let len = |x: [f64; 3]| dot(x, x).sqrt();
        let num = dot(a, cross(b, c)).abs();
        let den =
            len(a) * len(b) * len(c) + dot(a, b) * len(c) + dot(a, c) * len(b) + dot(b, c) * len(a);
        2.0 * num.atan2(den)
    }

    /// Area light: the emission pdf reported by `illuminate` and by `radiance` integrates
    /// to 1 over (triangle x sphere of directions). Positions are drawn uniformly on the
    /// triangle and directions uniformly on the sphere, independently of the light's own
    /// sampling; `illuminate` is driven to the drawn position by inverting
    /// `uniform_triangle`, from a receiver 0.75 along the drawn direction. The estimator
    /// pdf * A * 4 pi has mean 1; tolerance 5 standard errors (sample variance, 200k).
    /// Both queries must agree (1e-4 relative) and see no emission from the back side.
    #[test]
    fn area_emission_pdf_integrates_to_one() {
        let s = sphere();
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, Rgb::splat(L_CEILING));
            let n = tri_normal(tri);
            let scale = (tri_area(tri) * 4.0 * PI) as f64;
            let mut rng = Rng::new(21, ti as u64, 0);
            let count = 200_000;
            let mut values = Vec::with_capacity(count);
            for _ in 0..count {
                let (mut b1, mut b2) = (rng.next_f32(), rng.next_f32());
                if b1 + b2 > 1.0 {
                    (b1, b2) = (1.0 - b1, 1.0 - b2);
                }
                let x = tri[0] + (tri[1] - tri[0]) * b1 + (tri[2] - tri[0]) * b2;
                let w = uniform_sphere(rng.next_vec2()).0;
                let receiver = x + w * 0.75;
                let ill = light.illuminate(&s, receiver, inverse_uniform_triangle(b1, b2));
                let hit = light.radiance(&s, Vec3::ZERO, Vec3::ZERO, -w);
                let cos = n.dot(w);
                let value = match (ill, hit) {
                    (Some(ill), Some(hit)) => {
                        let back = receiver + ill.dir_to_light * ill.distance;
                        assert!(
                            (back - x).length() < 1e-4,
                            "illuminate chose {back}, not {x}"
                        );
                        // Both are inv_area * cos / pi; the cosines differ by the f32
                        // error of the reconstructed direction (~1e-6 absolute).
                        let (a, b) = (ill.emission_pdf_w, hit.emission_pdf_w);
                        assert!((a - b).abs() <= 1e-4 * a.max(b) + 1e-5, "{a} vs {b}");
                        ill.emission_pdf_w as f64 * scale
                    }
                    (None, None) => {
                        assert!(cos <= 1e-4, "no emission at cos {cos}");
                        0.0
                    }
                    _ => {
                        assert!(
                            cos.abs() < 1e-4,
                            "illuminate/radiance disagree at cos {cos}"
                        );
                        0.0
                    }
                };
                values.push(value);
            }
            let (mean, sigma) = mean_and_sigma(&values);
            assert!(
                (mean - 1.0).abs() <= 5.0 * sigma,
                "integral {mean} +- {sigma}"
            );
        }
    }

    /// Area light: `illuminate`'s direct_pdf_w integrates to 1 over the solid angle the
    /// triangle subtends from a receiver. Directions are drawn uniformly in a cone around
    /// the triangle (it contains the triangle: a cone is convex and holds the vertices),
    /// ray-cast against the triangle with `intersect_triangle`; `illuminate` is driven to
    /// the hit point and its pdf divided by the cone pdf. Conversely the mean of
    /// 1 / direct_pdf_w over `illuminate`'s own samples is the triangle's solid angle
    /// (Van Oosterom-Strackee). Tolerances: 5 standard errors, 100k samples each.
    #[test]
    fn area_direct_pdf_integrates_to_one() {
        let s = sphere();
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, Rgb::splat(L_CEILING));
            for (ri, r) in receivers(tri).into_iter().enumerate() {
                let mut rng = Rng::new(22, ti as u64, ri as u64);
                let centroid = (tri[0] + tri[1] + tri[2]) / 3.0;
                let axis = (centroid - r).normalize();
                let cos_max = tri
                    .iter()
                    .map(|&v| axis.dot((v - r).normalize()))
                    .fold(1.0f32, f32::min)
                    - 1e-4;
                assert!(cos_max > 0.0);
                let cone = Frame::from_z(axis);
                let pdf_cone = 1.0 / (2.0 * std::f64::consts::PI * (1.0 - cos_max as f64));
                let count = 100_000;
                let mut values = Vec::with_capacity(count);
                let mut hits = 0;
                for _ in 0..count {
                    let u = rng.next_vec2();
                    let z = 1.0 - u.y * (1.0 - cos_max);
                    let sr = (1.0 - z * z).max(0.0).sqrt();
                    let phi = 2.0 * PI * u.x;
                    let w = cone
                        .to_world(Vec3::new(sr * phi.cos(), sr * phi.sin(), z))
                        .normalize();
                    let Some(t) = intersect_triangle(&Ray::new(r, w), tri[0], tri[1], tri[2], 1e9)
                    else {
                        values.push(0.0);
                        continue;
                    };
                    hits += 1;
                    let (b1, b2) = barycentrics(tri, r + w * t);
                    let ill = light
                        .illuminate(&s, r, inverse_uniform_triangle(b1, b2))
                        .expect("front side");
                    assert!((ill.dir_to_light - w).length() < 1e-3);
                    assert!((ill.distance - t).abs() < 1e-3 * t);
                    values.push(ill.direct_pdf_w as f64 / pdf_cone);
                }
                assert!(hits > count / 10);
                let (mean, sigma) = mean_and_sigma(&values);
                assert!(
                    (mean - 1.0).abs() <= 5.0 * sigma,
                    "receiver {r}: integral {mean} +- {sigma}"
                );
                let inv: Vec<f64> = (0..count)
                    .map(|_| {
                        let ill = light.illuminate(&s, r, rng.next_vec2()).unwrap();
                        1.0 / ill.direct_pdf_w as f64
                    })
                    .collect();
                let (mean, sigma) = mean_and_sigma(&inv);
                let omega = solid_angle(tri, r);
                assert!(
                    (mean - omega).abs() <= 5.0 * sigma,
                    "receiver {r}: E[1/pdf] {mean} +- {sigma}, solid angle {omega}"
                );
            }
        }
    }

    /// Area light: `emit` samples what its pdf (cos / pi per unit area) claims: positions
    /// uniform on the triangle (mean barycentrics 1/3, variance 1/18), directions cosine
    /// weighted around the normal (mean cosine 2/3, variance 1/18; tangential components
    /// mean 0, variance 1/4). 100k samples, each mean within 5 standard errors.
    #[test]
    fn area_emit_distribution() {
        let s = sphere();
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, Rgb::ONE);
            let frame = Frame::from_z(tri_normal(tri));
            let mut rng = Rng::new(27, ti as u64, 0);
            let n = 100_000;
            let mut sums = [0.0f64; 5];
            for _ in 0..n {
                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                let (b1, b2) = barycentrics(tri, e.position);
                let local = frame.to_local(e.dir);
                for (acc, v) in sums.iter_mut().zip([b1, b2, local.z, local.x, local.y]) {
                    *acc += v as f64;
                }
            }
            let expect = [1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0, 0.0, 0.0];
            let var = [1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 0.25, 0.25];
            for k in 0..5 {
                let mean = sums[k] / n as f64;
                let tol = 5.0 * (var[k] / n as f64).sqrt();
                assert!(
                    (mean - expect[k]).abs() < tol,
                    "moment {k}: {mean} vs {}",
                    expect[k]
                );
            }
        }
    }

    /// Area light: for the same point and direction, `emit`, `illuminate` (from a receiver
    /// on the emitted ray) and `radiance` (a ray from that receiver hitting the light)
    /// agree: same point and cosine, illuminate's direct_pdf_w == direct_pdf_a * dist^2 /
    /// cos for both emit's and radiance's area pdf, equal emission pdfs, radiance L
    /// everywhere and energy == L * cos at the light (1e-4 relative; samples with cos <
    /// 0.02 skipped, where f32 reconstruction of the cosine loses that accuracy). The ray
    /// from the receiver hits the triangle at that distance. Back-side queries give None.
    #[test]
    fn area_queries_agree() {
        let s = sphere();
        let radiance = Rgb::new(1.0, 2.0, 3.0);
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, radiance);
            assert!(!light.is_delta() && light.is_finite());
            let n = tri_normal(tri);
            let mut rng = Rng::new(24, ti as u64, 0);
            for _ in 0..20_000 {
                let (ud, up) = (rng.next_vec2(), rng.next_vec2());
                let e = light.emit(&s, ud, up);
                assert!((e.dir.dot(n) - e.cos_at_light).abs() < 1e-5);
                assert!(rel_close(e.direct_pdf_a, 1.0 / tri_area(tri), 1e-5));
                assert!((e.energy - radiance * e.cos_at_light).abs().max_element() < 1e-5);
                if e.cos_at_light < 0.02 {
                    continue;
                }
                let dist = 0.1 + 2.0 * rng.next_f32();
                let receiver = e.position + e.dir * dist;
                let ill = light.illuminate(&s, receiver, up).expect("front side");
                assert!((ill.dir_to_light + e.dir).length() < 1e-4);
                assert!((ill.distance - dist).abs() < 1e-4 * dist);
                assert!(rel_close(ill.cos_at_light, e.cos_at_light, 1e-4));
                assert!(rel_close(ill.emission_pdf_w, e.emission_pdf_w, 1e-4));
                let from_a = e.direct_pdf_a * dist * dist / e.cos_at_light;
                assert!(rel_close(ill.direct_pdf_w, from_a, 1e-4));
                assert_eq!(ill.radiance, radiance);
                let hit = light
                    .radiance(&s, Vec3::ZERO, Vec3::ZERO, ill.dir_to_light)
                    .expect("front side");
                assert_eq!(hit.radiance, radiance);
                let from_hit = hit.direct_pdf_a * ill.distance * ill.distance / ill.cos_at_light;
                assert!(rel_close(ill.direct_pdf_w, from_hit, 1e-4));
                assert!(rel_close(hit.emission_pdf_w, ill.emission_pdf_w, 1e-4));
                let t = intersect_triangle(
                    &Ray::new(receiver, ill.dir_to_light),
                    tri[0],
                    tri[1],
                    tri[2],
                    1e9,
                );
                if let Some(t) = t {
                    assert!((t - dist).abs() < 1e-3 * dist);
                }
                // The same point seen from behind the light.
                let behind = e.position - e.dir * dist;
                assert!(light.illuminate(&s, behind, up).is_none());
                assert!(light
                    .radiance(&s, Vec3::ZERO, Vec3::ZERO, -ill.dir_to_light)
                    .is_none());
            }
        }
    }
}
