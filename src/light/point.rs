//! Lights at a point: the isotropic point light and the spot light (uniform directions
//! in its cone, Mitsuba's falloff). Both are delta in position: `illuminate` reports
//! `direct_pdf_w = distance^2`, the factor that turns intensity into irradiance.

use super::falloff::spot_falloff;
use super::{Emission, Illumination, Light, SpotTexture};
use crate::math::sampling::{uniform_sphere, uniform_sphere_pdf_w};
use crate::math::{Frame, Rgb, Vec2, Vec3};

impl Light {
    /// A spot light at `position` shining towards `direction`, with Mitsuba's
    /// `cutoff_angle` and `beam_width` (degrees).
    pub fn spot(
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        cutoff_deg: f32,
        beam_width_deg: f32,
    ) -> Light {
        let cutoff = cutoff_deg.to_radians().clamp(1e-4, crate::math::PI);
        let beam = beam_width_deg.to_radians().clamp(0.0, cutoff);
        Light::Spot {
            position,
            frame: Frame::from_z(direction.normalize()),
            intensity,
            cos_cutoff: cutoff.cos(),
            cos_falloff_start: beam.cos(),
            texture: None,
        }
    }

    /// A spot light as [`Light::spot`] whose local frame is `frame` (its `to_world`'s
    /// rotation), projecting `texture` ([`SpotTexture`]).
    pub fn textured_spot(
        position: Vec3,
        frame: Frame,
        intensity: Rgb,
        cutoff_deg: f32,
        beam_width_deg: f32,
        texture: std::sync::Arc<crate::texture::Texture>,
    ) -> Light {
        let Light::Spot {
            cos_cutoff,
            cos_falloff_start,
            ..
        } = Light::spot(position, frame.z, intensity, cutoff_deg, beam_width_deg)
        else {
            unreachable!("Light::spot makes a spot")
        };
        Light::Spot {
            position,
            frame,
            intensity,
            cos_cutoff,
            cos_falloff_start,
            texture: Some(std::sync::Arc::new(SpotTexture::new(
                texture,
                cos_cutoff,
                cos_falloff_start,
            ))),
        }
    }
}

/// Solid-angle pdf of directions uniform in a cone of cosine `cos_cutoff`.
#[inline]
pub fn cone_pdf_w(cos_cutoff: f32) -> f32 {
    1.0 / (2.0 * crate::math::PI * (1.0 - cos_cutoff))
}

/// Solid angle of the spot's cone weighted by its falloff: 2 pi times the integral of
/// the falloff times `sin theta` over `theta` (closed form for the linear ramp in angle).
/// The spot's power is its intensity times this.
pub(super) fn spot_solid_angle(cos_cutoff: f32, cos_falloff_start: f32) -> f32 {
    let c = cos_cutoff.clamp(-1.0, 1.0).acos() as f64;
    let b = cos_falloff_start.clamp(-1.0, 1.0).acos() as f64;
    let solid = if c - b > 1e-6 {
        1.0 - (c.sin() - b.sin()) / (c - b)
    } else {
        1.0 - c.cos()
    };
    (2.0 * std::f64::consts::PI * solid) as f32
}

/// The offset from `receiver` to the light at `position`, its length and squared
/// length; `None` when the receiver is on the light or the distance is not finite.
#[inline]
fn towards(position: Vec3, receiver: Vec3) -> Option<(Vec3, f32, f32)> {
    let to_light = position - receiver;
    let dist_sqr = to_light.length_squared();
    let distance = dist_sqr.sqrt();
    if distance == 0.0 || !distance.is_finite() {
        return None;
    }
    Some((to_light, distance, dist_sqr))
}

/// Next event estimation of the point light at `position` from `receiver`.
#[inline]
pub(super) fn illuminate_point(
    position: Vec3,
    intensity: Rgb,
    receiver: Vec3,
) -> Option<Illumination> {
    let (to_light, distance, dist_sqr) = towards(position, receiver)?;
    Some(Illumination {
        radiance: intensity,
        dir_to_light: to_light * (1.0 / distance),
        distance,
        direct_pdf_w: dist_sqr,
        emission_pdf_w: uniform_sphere_pdf_w(),
        cos_at_light: 1.0,
    })
}

/// A light sub-path leaving the point light in a uniform direction.
#[inline]
pub(super) fn emit_point(position: Vec3, intensity: Rgb, u_dir: Vec2) -> Emission {
    let (dir, pdf_w) = uniform_sphere(u_dir);
    Emission {
        energy: intensity,
        position,
        dir,
        emission_pdf_w: pdf_w,
        direct_pdf_a: 1.0,
        cos_at_light: 1.0,
    }
}

/// Next event estimation of the spot at `position` (axis `frame.z`) from `receiver`:
/// `None` outside its cone.
#[inline]
pub(super) fn illuminate_spot(
    position: Vec3,
    frame: &Frame,
    intensity: Rgb,
    (cos_cutoff, cos_falloff_start): (f32, f32),
    texture: Option<&SpotTexture>,
    receiver: Vec3,
) -> Option<Illumination> {
    let (to_light, distance, dist_sqr) = towards(position, receiver)?;
    let dir_to_light = to_light / distance;
    let falloff = spot_falloff(frame.z.dot(-dir_to_light), cos_cutoff, cos_falloff_start);
    if falloff.is_nan() || falloff <= 0.0 {
        return None;
    }
    let mut radiance = intensity * falloff;
    if let Some(t) = texture {
        radiance *= t.eval(frame.to_local(-dir_to_light));
    }
    Some(Illumination {
        radiance,
        dir_to_light,
        distance,
        direct_pdf_w: dist_sqr,
        emission_pdf_w: cone_pdf_w(cos_cutoff),
        cos_at_light: 1.0,
    })
}

/// A light sub-path leaving the spot in a direction uniform in its cone, carrying the
/// falloff of that direction.
#[inline]
pub(super) fn emit_spot(
    position: Vec3,
    frame: &Frame,
    intensity: Rgb,
    (cos_cutoff, cos_falloff_start): (f32, f32),
    texture: Option<&SpotTexture>,
    u_dir: Vec2,
) -> Emission {
    let cos_t = 1.0 - u_dir.x * (1.0 - cos_cutoff);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let (sp, cp) = (2.0 * crate::math::PI * u_dir.y).sin_cos();
    let local = Vec3::new(cp * sin_t, sp * sin_t, cos_t);
    let dir = frame.to_world(local);
    let mut energy = intensity * spot_falloff(cos_t, cos_cutoff, cos_falloff_start);
    if let Some(t) = texture {
        energy *= t.eval(local);
    }
    Emission {
        energy,
        position,
        dir,
        emission_pdf_w: cone_pdf_w(cos_cutoff),
        direct_pdf_a: 1.0,
        cos_at_light: 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{mean_and_sigma, rel_close, sphere};
    use super::*;
    use crate::math::rng::Rng;

    fn test_spot() -> Light {
        Light::spot(
            Vec3::new(0.1, -0.2, 1.0),
            Vec3::new(0.2, 0.1, -1.0),
            Rgb::new(3.0, 2.0, 1.0),
            30.0,
            15.0,
        )
    }

    /// Spot: falloff 1 on the axis and inside the beam, 1/2 half way (in angle) between
    /// beam width and cutoff, 0 at and beyond the cutoff; Mitsuba's default beam width is
    /// 3/4 of the cutoff (in the Mitsuba test). The emission pdf integrates to 1 over the
    /// cone (uniform directions on the sphere, 5 sigma), emitted directions stay in the
    /// cone with mean cosine (1 + cos_cutoff) / 2, illuminate from a receiver on an emitted
    /// ray reports the same emission pdf, radiance intensity * falloff and dist^2; the
    /// power equals the Monte Carlo flux of emit samples (5 sigma).
    #[test]
    fn spot_light() {
        let s = sphere();
        let light = test_spot();
        let Light::Spot {
            position,
            frame,
            intensity,
            cos_cutoff,
            cos_falloff_start,
            ..
        } = light.clone()
        else {
            unreachable!()
        };
        assert!(light.is_delta() && light.is_finite());
        let (c, b) = (30f32.to_radians(), 15f32.to_radians());
        assert!(rel_close(cos_cutoff, c.cos(), 1e-6));
        assert_eq!(spot_falloff(1.0, cos_cutoff, cos_falloff_start), 1.0);
        assert_eq!(
            spot_falloff((0.9 * b).cos(), cos_cutoff, cos_falloff_start),
            1.0
        );
        let half = spot_falloff((0.5 * (b + c)).cos(), cos_cutoff, cos_falloff_start);
        assert!((half - 0.5).abs() < 1e-3, "{half}");
        assert_eq!(spot_falloff(c.cos(), cos_cutoff, cos_falloff_start), 0.0);
        assert_eq!(
            spot_falloff((1.1 * c).cos(), cos_cutoff, cos_falloff_start),
            0.0
        );
        let mut rng = Rng::new(31, 0, 0);
        let n = 200_000;
        // emission pdf over the sphere: pdf inside the cone, 0 outside
        let values: Vec<f64> = (0..n)
            .map(|_| {
                let (d, pdf) = uniform_sphere(rng.next_vec2());
                let inside = frame.z.dot(d) > cos_cutoff;
                if inside {
                    cone_pdf_w(cos_cutoff) as f64 / pdf as f64
                } else {
                    0.0
                }
            })
            .collect();
        let (mean, sigma) = mean_and_sigma(&values);
        assert!((mean - 1.0).abs() < 5.0 * sigma, "{mean} +- {sigma}");
        let mut sum_cos = 0.0f64;
        let mut flux = Vec::with_capacity(n);
        for _ in 0..n {
            let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
            let cos = frame.z.dot(e.dir);
            assert!(cos >= cos_cutoff - 1e-5);
            assert_eq!(e.position, position);
            sum_cos += cos as f64;
            let f = e.energy / e.emission_pdf_w;
            flux.push(((f.x + f.y + f.z) / 3.0) as f64);
            if cos > cos_cutoff + 1e-3 {
                let dist = 0.2 + rng.next_f32();
                let receiver = e.position + e.dir * dist;
                let ill = light.illuminate(&s, receiver, rng.next_vec2()).unwrap();
                assert!((ill.dir_to_light + e.dir).length() < 1e-4);
                assert!(rel_close(ill.direct_pdf_w, dist * dist, 1e-4));
                assert!(rel_close(ill.emission_pdf_w, e.emission_pdf_w, 1e-6));
                assert!((ill.radiance - e.energy).abs().max_element() < 1e-3 * intensity.x);
                assert!(light
                    .radiance(&s, Vec3::ZERO, Vec3::ZERO, -ill.dir_to_light)
                    .is_none());
            }
        }
        let mean_cos = sum_cos / n as f64;
        let expect = (1.0 + cos_cutoff as f64) / 2.0;
        let var = (1.0 - cos_cutoff as f64).powi(2) / 12.0;
        assert!((mean_cos - expect).abs() < 5.0 * (var / n as f64).sqrt());
        let (mean, sigma) = mean_and_sigma(&flux);
        let power = light.power(&s) as f64;
        assert!(
            (mean - power).abs() < 5.0 * sigma + 1e-5 * power,
            "{mean} vs {power}"
        );
        // behind the spot: no light
        assert!(light
            .illuminate(&s, position + frame.z * -0.5, Vec2::ZERO)
            .is_none());
        assert!(light
            .illuminate(&s, position + frame.z * 0.5, Vec2::ZERO)
            .is_some());
    }
}
