//! One-sided analytic disk lights: uniform positions on the disk (the concentric mapping)
//! for both next event estimation and light sub-paths, cosine-weighted emission about the
//! normal, radiance only on the front side. Apart from where its points lie, a disk is an
//! area light: the queries are [`super::area`]'s.

use super::{area, Emission, Illumination, Light};
use crate::math::sampling::concentric_disc;
use crate::math::{Frame, Rgb, Vec2, Vec3, PI};

impl Light {
    /// A disk light of `radiance` about `center`, emitting on the side of the unit
    /// `normal`.
    pub fn disk(center: Vec3, normal: Vec3, radius: f32, radiance: Rgb) -> Light {
        Light::Disk {
            center,
            frame: Frame::from_z(normal),
            radius,
            inv_area: 1.0 / (PI * radius * radius),
            radiance,
        }
    }
}

/// The point of the disk that the concentric mapping takes `u` to (area density
/// `1 / area`).
#[inline]
pub(super) fn point_on(center: Vec3, frame: &Frame, radius: f32, u: Vec2) -> Vec3 {
    let d = concentric_disc(u) * radius;
    center + frame.x * d.x + frame.y * d.y
}

/// Next event estimation towards a uniform point of the disk.
#[inline]
pub(super) fn illuminate(
    center: Vec3,
    frame: &Frame,
    radius: f32,
    inv_area: f32,
    radiance: Rgb,
    receiver: Vec3,
    u: Vec2,
) -> Option<Illumination> {
    let point = point_on(center, frame, radius, u);
    area::illuminate(point, frame, inv_area, radiance, receiver)
}

/// A light sub-path leaving a uniform point of the disk.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn emit(
    center: Vec3,
    frame: &Frame,
    radius: f32,
    inv_area: f32,
    radiance: Rgb,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let position = point_on(center, frame, radius, u_pos);
    area::emit(position, frame, inv_area, radiance, u_dir)
}

#[cfg(test)]
mod tests {
    use super::super::testing::{mean_and_sigma, rel_close, sphere};
    use super::*;
    use crate::geometry::{intersect_disk, Ray};
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    const CENTER: Vec3 = Vec3::new(0.1, 0.2, 1.2);
    const RADIUS: f32 = 0.3;

    fn normal() -> Vec3 {
        Vec3::new(0.1, -0.2, -1.0).normalize()
    }

    /// `illuminate` from a receiver on the axis: the mean of 1 / direct_pdf_w is the
    /// disk's solid angle 2 pi (1 - h / sqrt(h^2 + R^2)); off the axis its direct_pdf_w
    /// integrates to 1 over directions uniform on the sphere cast against the disk
    /// (`intersect_disk`); 5 standard errors, 200k samples each.
    #[test]
    fn direct_pdf_integrates_to_one() {
        let s = sphere();
        let n = normal();
        let light = Light::disk(CENTER, n, RADIUS, Rgb::ONE);
        let mut rng = Rng::new(51, 0, 0);
        let h = 0.7f32;
        let on_axis = CENTER + n * h;
        let inv: Vec<f64> = (0..200_000)
            .map(|_| {
                1.0 / light
                    .illuminate(&s, on_axis, rng.next_vec2())
                    .unwrap()
                    .direct_pdf_w as f64
            })
            .collect();
        let (mean, sigma) = mean_and_sigma(&inv);
        let (h, r) = (h as f64, RADIUS as f64);
        let omega = 2.0 * std::f64::consts::PI * (1.0 - h / (h * h + r * r).sqrt());
        assert!(
            (mean - omega).abs() <= 5.0 * sigma + 1e-6 * omega,
            "{mean} vs {omega}"
        );
        let frame = Frame::from_z(n);
        for receiver in [
            CENTER + n * 0.2 + frame.x * 0.5,
            CENTER + n * 1.5 - frame.y * 0.2,
        ] {
            let values: Vec<f64> = (0..200_000)
                .map(|_| {
                    let w = uniform_sphere(rng.next_vec2()).0;
                    let Some(t) = intersect_disk(&Ray::new(receiver, w), CENTER, n, RADIUS, 1e9)
                    else {
                        return 0.0;
                    };
                    let cos = n.dot(-w) as f64;
                    light.direct_pdf_a(receiver, receiver + w * t) as f64 * (t as f64).powi(2) / cos
                        * 4.0
                        * std::f64::consts::PI
                })
                .collect();
            let (mean, sigma) = mean_and_sigma(&values);
            assert!(
                (mean - 1.0).abs() <= 5.0 * sigma,
                "{receiver}: {mean} +- {sigma}"
            );
        }
    }

    /// Emission: positions uniform on the disk (mean offset 0, mean squared radius R^2 / 2,
    /// 5 standard errors), in its plane; directions on the normal's side; `radiance` of a
    /// ray from a receiver on the emitted ray back to the point gives emit's emission pdf
    /// and 1 / area; the back side gives `None`; power is pi L area.
    #[test]
    fn emit_and_queries_agree() {
        let s = sphere();
        let n = normal();
        let light = Light::disk(CENTER, n, RADIUS, Rgb::new(1.0, 2.0, 3.0));
        assert!(!light.has_receiver_dependent_pdf() && light.is_finite());
        let area = PI * RADIUS * RADIUS;
        assert!(rel_close(light.power(&s), PI * 2.0 * area, 1e-5));
        let mut rng = Rng::new(52, 0, 0);
        let count = 100_000;
        let (mut off, mut r2) = (Vec3::ZERO, 0.0f64);
        for _ in 0..count {
            let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
            let d = e.position - CENTER;
            assert!(d.dot(n).abs() < 1e-5 && d.length() <= RADIUS * (1.0 + 1e-5));
            off += d;
            r2 += d.length_squared() as f64;
            assert!(e.dir.dot(n) > 0.0 && rel_close(e.direct_pdf_a, 1.0 / area, 1e-5));
            if e.cos_at_light < 0.02 {
                continue;
            }
            let x = e.position + e.dir * 0.8;
            let hit = light.radiance(&s, x, e.position, -e.dir).expect("front");
            assert!(rel_close(hit.emission_pdf_w, e.emission_pdf_w, 1e-3));
            assert!(rel_close(hit.direct_pdf_a, 1.0 / area, 1e-5));
            assert!(light.radiance(&s, x, e.position, e.dir).is_none());
            let ill = light.illuminate(&s, x, rng.next_vec2()).expect("front");
            let p = x + ill.dir_to_light * ill.distance;
            assert!((p - CENTER).dot(n).abs() < 1e-5);
            let d2 = ill.distance * ill.distance;
            assert!(rel_close(
                ill.direct_pdf_w,
                d2 / (area * ill.cos_at_light),
                1e-4
            ));
        }
        let c = count as f64;
        let r = RADIUS as f64;
        assert!((off / count as f32).length() < 5.0 * (r * r / 2.0 / c).sqrt() as f32);
        assert!((r2 / c - r * r / 2.0).abs() < 5.0 * (r.powi(4) / 12.0 / c).sqrt());
    }
}
