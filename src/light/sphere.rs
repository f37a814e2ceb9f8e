//! One-sided analytic sphere lights: emission on the outside (or, for spheres that emit
//! inwards, Mitsuba's `flip_normals`, on the inside), uniform positions on the sphere and
//! cosine-weighted directions for light sub-paths, and for next event estimation from a
//! receiver outside an outward-emitting sphere uniform directions in the cone of the cap
//! it sees; from anywhere else uniform positions on the whole sphere.
//!
//! With cone sampling the probability that next event estimation picks a point y0 of the
//! sphere depends on the receiver: p_connect(y0 | x) = p_cone(x) |cos_y0| / |x - y0|^2
//! per unit area, where p_cone(x) = 1 / (2 pi (1 - cos_max(x))) per unit solid angle and
//! sin_max(x) = radius / |x - center|. [`direct_pdf_a`] evaluates it for any receiver: the
//! MIS weights take it from the previous camera vertex when a camera sub-path hits the
//! sphere, and from y1 when a light sub-path leaves it (see
//! [`crate::transport::mis::SubPathMis::light_start_deferred`]).

use super::{Emission, HitRadiance, Illumination, Light};
use crate::math::sampling::{cos_hemisphere_pdf_w, uniform_sphere};
use crate::math::{Frame, Rgb, Vec2, Vec3, EPS_COSINE, PI};

/// A receiver sees the sphere's cap by cone sampling when its squared distance from the
/// centre exceeds the squared radius by this factor: points on the surface (up to
/// rounding) and inside take area sampling, which is valid from anywhere. Both the
/// sampling and every pdf evaluation decide with [`cone_of`], from the same receiver, so
/// they always agree on the technique.
pub const OUTSIDE_FACTOR: f32 = 1.0 + 1e-3;

impl Light {
    /// A sphere light of `radiance` about `center`; `inward`: it emits towards its inside
    /// (Mitsuba's `flip_normals`), else towards its outside.
    pub fn sphere(center: Vec3, radius: f32, inward: bool, radiance: Rgb) -> Light {
        Light::Sphere {
            center,
            radius,
            inward,
            inv_area: 1.0 / (4.0 * PI * radius * radius),
            radiance,
        }
    }
}

/// The cone of directions in which a receiver sees an outward-emitting sphere: `Some((1 -
/// cos_max, distance to the centre))` when the receiver is outside it (beyond
/// [`OUTSIDE_FACTOR`]), `None` where area sampling is used (inside, on the surface, and
/// for spheres that emit inwards, which a receiver outside never sees lit).
#[inline]
pub fn cone_of(center: Vec3, radius: f32, inward: bool, receiver: Vec3) -> Option<(f32, f32)> {
    let d2 = (center - receiver).length_squared();
    let r2 = radius * radius;
    if inward || !(d2 > r2 * OUTSIDE_FACTOR) {
        return None;
    }
    let sin2_max = r2 / d2;
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    // 1 - cos_max without cancellation for small caps.
    Some((sin2_max / (1.0 + cos_max), d2.sqrt()))
}

/// The unit normal at `point` of the sphere on its emitting side.
#[inline]
pub fn emitting_normal(center: Vec3, inward: bool, point: Vec3) -> Vec3 {
    let n = (point - center).normalize();
    if inward {
        -n
    } else {
        n
    }
}

/// p_connect(y0 | receiver) per unit area [tech. rep. (56)]: the density with which
/// [`illuminate`] from `receiver` picks `point` of the sphere (without the light-selection
/// probability). Cone sampling: p_cone |cos_y0| / dist^2; area sampling: 1 / area.
#[inline]
pub fn direct_pdf_a(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    receiver: Vec3,
    point: Vec3,
) -> f32 {
    match cone_of(center, radius, inward, receiver) {
        None => inv_area,
        Some((one_minus_cos_max, _)) => {
            let to = receiver - point;
            let dist2 = to.length_squared();
            let cos = emitting_normal(center, inward, point).dot(to).abs() / dist2.sqrt();
            cos / (2.0 * PI * one_minus_cos_max * dist2)
        }
    }
}

/// Next event estimation from `receiver` (see the module documentation). `None` where
/// the chosen point faces away (from inside an outward sphere, from outside an inward
/// one), at grazing angles and at zero distance.
#[inline]
pub(super) fn illuminate(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    radiance: Rgb,
    receiver: Vec3,
    u: Vec2,
) -> Option<Illumination> {
    let (point, direct_pdf_w_cone) = match cone_of(center, radius, inward, receiver) {
        Some((one_minus_cos_max, dc)) => {
            // A direction uniform in the cone about the axis to the centre, and the first
            // point of the sphere along it.
            let axis = Frame::from_z((center - receiver) / dc);
            let cos_t = 1.0 - u.y * one_minus_cos_max;
            let sin2_t = (u.y * one_minus_cos_max * (1.0 + cos_t)).max(0.0);
            let (sin_phi, cos_phi) = (2.0 * PI * u.x).sin_cos();
            let sin_t = sin2_t.sqrt();
            let dir = axis.to_world(Vec3::new(sin_t * cos_phi, sin_t * sin_phi, cos_t));
            // Distance along dir to the near intersection: dc cos_t - sqrt(r^2 - dc^2 sin^2).
            let disc = (radius * radius - dc * dc * sin2_t).max(0.0);
            let t = dc * cos_t - disc.sqrt();
            let n = (receiver + dir * t - center).normalize();
            (
                center + n * radius,
                Some(1.0 / (2.0 * PI * one_minus_cos_max)),
            )
        }
        None => (center + uniform_sphere(u).0 * radius, None),
    };
    let to_light = point - receiver;
    let dist_sqr = to_light.length_squared();
    let distance = dist_sqr.sqrt();
    let dir_to_light = to_light / distance;
    let cos_at_light = emitting_normal(center, inward, point).dot(-dir_to_light);
    if cos_at_light < EPS_COSINE || !distance.is_finite() || distance == 0.0 {
        return None;
    }
    Some(Illumination {
        radiance,
        dir_to_light,
        distance,
        direct_pdf_w: direct_pdf_w_cone.unwrap_or(inv_area * dist_sqr / cos_at_light),
        emission_pdf_w: inv_area * cos_hemisphere_pdf_w(cos_at_light),
        cos_at_light,
    })
}

/// A light sub-path leaving a uniform point of the sphere in a cosine-weighted direction
/// about its emitting normal. Its `direct_pdf_a` is the area sampling's 1 / area; the
/// light walk replaces it by p_connect seen from y1 ([`Light::has_receiver_dependent_pdf`]).
#[inline]
pub(super) fn emit(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    radiance: Rgb,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let out = uniform_sphere(u_pos).0;
    let position = center + out * radius;
    let frame = Frame::from_z(if inward { -out } else { out });
    // From there on, what a flat area light does at that point.
    super::area::emit(position, &frame, inv_area, radiance, u_dir)
}

/// What a ray from `from` along `ray_dir` receives where it hits the sphere at `hit`;
/// `None` from the back.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn radiance(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    radiance: Rgb,
    from: Vec3,
    hit: Vec3,
    ray_dir: Vec3,
) -> Option<HitRadiance> {
    let cos = emitting_normal(center, inward, hit).dot(-ray_dir);
    if cos <= 0.0 {
        return None;
    }
    Some(HitRadiance {
        radiance,
        direct_pdf_a: direct_pdf_a(center, radius, inward, inv_area, from, hit),
        emission_pdf_w: cos_hemisphere_pdf_w(cos) * inv_area,
    })
}

#[cfg(test)]
mod tests {
    use super::super::testing::{mean_and_sigma, rel_close, sphere};
    use super::*;
    use crate::geometry::{intersect_sphere, Ray};
    use crate::math::rng::Rng;

    const CENTER: Vec3 = Vec3::new(0.3, -0.2, 0.5);
    const RADIUS: f32 = 0.4;

    /// Receivers and orientations: outside near and far (cone sampling), inside and on the
    /// surface (area sampling; only the inward sphere lights them).
    fn cases() -> [(Vec3, bool); 5] {
        [
            (CENTER + Vec3::new(0.0, 0.0, 0.9), false),
            (CENTER + Vec3::new(3.0, -2.0, 1.0), false),
            (CENTER + Vec3::new(0.0, 1.0, 0.0) * RADIUS * 1.01, false),
            (CENTER + Vec3::new(0.1, -0.2, 0.15), true),
            (CENTER + Vec3::new(0.0, 0.6, 0.8) * RADIUS, true),
        ]
    }

    /// Next event estimation's solid-angle pdf integrates to 1 over the directions in which
    /// the receiver sees the lit side: directions uniform on the whole sphere of directions,
    /// cast against the sphere, weighted by p_connect (as [`direct_pdf_a`] gives it, turned
    /// into solid angle) over 1 / (4 pi); 5 standard errors, 200k samples. Conversely the
    /// mean of 1 / direct_pdf_w over `illuminate`'s own samples is that solid angle
    /// (2 pi (1 - cos_max) from outside, computed in f64; from inside the estimate of the
    /// first part must agree with it). Every sample lies on the sphere and faces the
    /// receiver.
    #[test]
    fn direct_pdf_integrates_to_one() {
        let s = sphere();
        for (ci, (r, inward)) in cases().into_iter().enumerate() {
            let light = Light::sphere(CENTER, RADIUS, inward, Rgb::ONE);
            let mut rng = Rng::new(41, ci as u64, 0);
            let n = 200_000;
            let mut values = Vec::with_capacity(n);
            let mut lit = Vec::with_capacity(n);
            for _ in 0..n {
                let w = uniform_sphere(rng.next_vec2()).0;
                // The first point of the sphere along w (the only one an unblocked ray sees),
                // from just off the receiver (which may lie on the sphere).
                let ray = Ray::new(r + w * 1e-4, w);
                let Some(t) = intersect_sphere(&ray, CENTER, RADIUS, f32::INFINITY) else {
                    values.push(0.0);
                    lit.push(0.0);
                    continue;
                };
                let p = CENTER + (ray.at(t) - CENTER).normalize() * RADIUS;
                let t = (p - r).length();
                let cos = emitting_normal(CENTER, inward, p).dot(-w);
                if cos <= 0.0 {
                    values.push(0.0);
                    lit.push(0.0);
                    continue;
                }
                let pdf_w = light.direct_pdf_a(r, p) as f64 * (t as f64).powi(2) / cos as f64;
                values.push(pdf_w * 4.0 * std::f64::consts::PI);
                lit.push(4.0 * std::f64::consts::PI);
            }
            let (mean, sigma) = mean_and_sigma(&values);
            assert!(
                (mean - 1.0).abs() <= 5.0 * sigma,
                "case {ci}: {mean} +- {sigma}"
            );
            let (omega, omega_sigma) = mean_and_sigma(&lit);
            let inv: Vec<f64> = (0..n)
                .map(|_| {
                    let ill = light.illuminate(&s, r, rng.next_vec2()).expect("lit side");
                    let p = r + ill.dir_to_light * ill.distance;
                    assert!(((p - CENTER).length() - RADIUS).abs() < 1e-4);
                    assert!(ill.cos_at_light > 0.0);
                    1.0 / ill.direct_pdf_w as f64
                })
                .collect();
            let (m, sg) = mean_and_sigma(&inv);
            if let Some((one_minus_cos, _)) = cone_of(CENTER, RADIUS, inward, r) {
                let d2 = (CENTER - r).length_squared() as f64;
                let exact = 2.0
                    * std::f64::consts::PI
                    * (1.0 - (1.0 - (RADIUS as f64).powi(2) / d2).sqrt());
                assert!(rel_close(
                    one_minus_cos,
                    (exact / (2.0 * std::f64::consts::PI)) as f32,
                    1e-4
                ));
                assert!(
                    (m - exact).abs() < 1e-4 * exact,
                    "case {ci}: {m} vs {exact}"
                );
                assert!(
                    (omega - exact).abs() <= 5.0 * omega_sigma,
                    "case {ci}: {omega} vs {exact}"
                );
            } else {
                let tol = 5.0 * (sg * sg + omega_sigma * omega_sigma).sqrt();
                assert!((m - omega).abs() <= tol, "case {ci}: {m} vs {omega}");
            }
        }
    }

    /// Cone sampling draws what its pdf claims: the cosine to the axis is uniform on
    /// [cos_max, 1] (mean and variance within 5 standard errors), the azimuth's sine and
    /// cosine have mean 0. A 20-bin histogram of the cosine is flat (chi-square below 60
    /// with 19 degrees of freedom: far in the tail).
    #[test]
    fn cone_samples_are_uniform_in_the_cone() {
        let s = sphere();
        let light = Light::sphere(CENTER, RADIUS, false, Rgb::ONE);
        let r = CENTER + Vec3::new(0.5, 0.2, -0.7);
        let (one_minus_cos, dc) = cone_of(CENTER, RADIUS, false, r).unwrap();
        let axis = Frame::from_z((CENTER - r) / dc);
        let mut rng = Rng::new(42, 0, 0);
        let n = 100_000;
        let mut bins = [0usize; 20];
        let (mut sum_x, mut sum_y) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let ill = light.illuminate(&s, r, rng.next_vec2()).unwrap();
            let local = axis.to_local(ill.dir_to_light);
            let v = ((1.0 - local.z) / one_minus_cos).clamp(0.0, 0.999_999);
            bins[(v * 20.0) as usize] += 1;
            let sin = (local.x * local.x + local.y * local.y).sqrt().max(1e-12);
            sum_x += (local.x / sin) as f64;
            sum_y += (local.y / sin) as f64;
            assert!(rel_close(
                ill.direct_pdf_w,
                1.0 / (2.0 * PI * one_minus_cos),
                1e-5
            ));
        }
        let expect = n as f64 / 20.0;
        let chi2: f64 = bins
            .iter()
            .map(|&b| (b as f64 - expect).powi(2) / expect)
            .sum();
        assert!(chi2 < 60.0, "chi-square {chi2}: {bins:?}");
        let tol = 5.0 * (0.5 / n as f64).sqrt();
        assert!((sum_x / n as f64).abs() < tol && (sum_y / n as f64).abs() < tol);
    }

    /// `illuminate`, `radiance` (a ray from the receiver hitting the chosen point) and
    /// `emit` agree on every pdf of the same point and direction: direct_pdf_w ==
    /// direct_pdf_a dist^2 / cos, equal emission pdfs (1e-4 relative); the emitted point
    /// and direction seen from a receiver on the emitted ray give the same emission pdf and
    /// p_connect through `radiance` and [`Light::direct_pdf_a`]. Back sides give `None`.
    #[test]
    fn queries_agree() {
        let s = sphere();
        for (ci, (r, inward)) in cases().into_iter().enumerate() {
            let light = Light::sphere(CENTER, RADIUS, inward, Rgb::new(1.0, 2.0, 3.0));
            assert!(!light.is_delta() && light.is_finite() && light.has_receiver_dependent_pdf());
            let mut rng = Rng::new(43, ci as u64, 0);
            for _ in 0..20_000 {
                let ill = light.illuminate(&s, r, rng.next_vec2()).unwrap();
                let p = r + ill.dir_to_light * ill.distance;
                let hit = light
                    .radiance(&s, r, p, ill.dir_to_light)
                    .expect("lit side");
                let d2 = ill.distance * ill.distance;
                let from_a = hit.direct_pdf_a * d2 / ill.cos_at_light;
                if ill.cos_at_light > 0.02 {
                    assert!(
                        rel_close(ill.direct_pdf_w, from_a, 1e-3),
                        "{} vs {from_a}",
                        ill.direct_pdf_w
                    );
                    assert!(rel_close(hit.emission_pdf_w, ill.emission_pdf_w, 1e-3));
                }
                assert_eq!(hit.radiance, Rgb::new(1.0, 2.0, 3.0));
                assert!(light.radiance(&s, r, p, -ill.dir_to_light).is_none());
                let n = light.surface_normal(p);
                assert!((n - emitting_normal(CENTER, inward, p)).length() < 1e-6);

                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                assert!(((e.position - CENTER).length() - RADIUS).abs() < 1e-5);
                let n = light.surface_normal(e.position);
                assert!((e.dir.dot(n) - e.cos_at_light).abs() < 1e-5);
                assert!(rel_close(
                    e.direct_pdf_a,
                    1.0 / (4.0 * PI * RADIUS * RADIUS),
                    1e-5
                ));
                if e.cos_at_light < 0.02 {
                    continue;
                }
                // A receiver on the emitted ray, before it meets the sphere again.
                let far = intersect_sphere(
                    &Ray::new(crate::geometry::offset_origin(e.position, n, e.dir), e.dir),
                    CENTER,
                    RADIUS,
                    f32::INFINITY,
                )
                .unwrap_or(10.0);
                let x = e.position + e.dir * (far * rng.next_f32()).max(1e-3);
                let hit = light.radiance(&s, x, e.position, -e.dir).expect("front");
                assert!(rel_close(hit.emission_pdf_w, e.emission_pdf_w, 1e-3));
                assert_eq!(hit.direct_pdf_a, light.direct_pdf_a(x, e.position));
            }
        }
    }

    /// Emission: positions uniform on the sphere (mean offset 0, mean squared coordinate
    /// R^2 / 3), directions cosine-weighted about the emitting normal (mean cosine 2/3);
    /// each within 5 standard errors of 100k samples. The power is pi L area, and every
    /// emitted sample's energy / pdf equals it (a zero-variance estimator of the flux).
    #[test]
    fn emit_distribution_and_power() {
        let s = sphere();
        for inward in [false, true] {
            let light = Light::sphere(CENTER, RADIUS, inward, Rgb::new(1.0, 2.0, 3.0));
            let power = light.power(&s);
            assert!(rel_close(
                power,
                PI * 2.0 * 4.0 * PI * RADIUS * RADIUS,
                1e-5
            ));
            let mut rng = Rng::new(44, inward as u64, 0);
            let n = 100_000;
            let (mut off, mut z2, mut cos) = (Vec3::ZERO, 0.0f64, 0.0f64);
            for _ in 0..n {
                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                let d = (e.position - CENTER) / RADIUS;
                off += d;
                z2 += (d.z * d.z) as f64;
                cos += e.cos_at_light as f64;
                if e.cos_at_light > 1e-3 {
                    let flux = e.energy / e.emission_pdf_w;
                    assert!(rel_close((flux.x + flux.y + flux.z) / 3.0, power, 1e-4));
                }
            }
            let n = n as f64;
            assert!(((off / n as f32).abs().max_element() as f64) < 5.0 * (1.0 / 3.0 / n).sqrt());
            assert!((z2 / n - 1.0 / 3.0).abs() < 5.0 * (4.0 / 45.0 / n).sqrt());
            assert!((cos / n - 2.0 / 3.0).abs() < 5.0 * (1.0 / 18.0 / n).sqrt());
        }
    }
}
