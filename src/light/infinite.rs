//! Lights at infinity that surround the scene: the constant background and the
//! image-based environment map ([`EnvMap`], in [`super::envmap`]), both sampled by direction, plus what every
//! light at infinity shares (the emission disc of the scene's bounding-sphere radius).

use super::envmap::EnvMap;
use super::{Emission, HitRadiance, Illumination, SceneSphere};
use crate::math::sampling::{
    concentric_disc, concentric_disc_pdf_a, uniform_sphere, uniform_sphere_pdf_w,
};
use crate::math::{Frame, Rgb, Vec2, Vec3};

/// The point of the disc of radius R perpendicular to `frame.z`, at distance R upstream
/// of the scene sphere's centre, that the concentric map takes `u_pos` to: where a light
/// sub-path from a light at infinity travelling along `frame.z` starts.
#[inline]
pub(super) fn disc_point(sphere: &SceneSphere, frame: &Frame, u_pos: Vec2) -> Vec3 {
    let xy = concentric_disc(u_pos);
    sphere.center + (-frame.z + frame.x * xy.x + frame.y * xy.y) * sphere.radius
}

/// Emission pdf of a light at infinity: the direction's solid-angle pdf `pdf_w` times
/// the uniform density on the disc.
#[inline]
fn emission_pdf_w(sphere: &SceneSphere, pdf_w: f32) -> f32 {
    pdf_w * concentric_disc_pdf_a() * sphere.inv_radius_sqr()
}

/// Next event estimation result for the direction `dir` towards the environment,
/// chosen with solid-angle pdf `pdf_w`.
#[inline]
fn illumination(sphere: &SceneSphere, radiance: Rgb, dir: Vec3, pdf_w: f32) -> Illumination {
    Illumination {
        radiance,
        dir_to_light: dir,
        distance: f32::INFINITY,
        direct_pdf_w: pdf_w,
        emission_pdf_w: emission_pdf_w(sphere, pdf_w),
        cos_at_light: 1.0,
    }
}

/// A light sub-path coming from the direction `d` towards the environment (chosen with
/// solid-angle pdf `pdf_w`): it travels along `-d` from a point of the disc.
#[inline]
fn emission(sphere: &SceneSphere, energy: Rgb, d: Vec3, pdf_w: f32, u_pos: Vec2) -> Emission {
    let dir = -d;
    Emission {
        energy,
        position: disc_point(sphere, &Frame::from_z(dir), u_pos),
        dir,
        emission_pdf_w: emission_pdf_w(sphere, pdf_w),
        direct_pdf_a: pdf_w,
        cos_at_light: 1.0,
    }
}

/// What an escaping ray receives, with the pdfs of the direction it left along.
#[inline]
fn hit(sphere: &SceneSphere, radiance: Rgb, pdf_w: f32) -> HitRadiance {
    HitRadiance {
        radiance,
        direct_pdf_a: pdf_w,
        emission_pdf_w: emission_pdf_w(sphere, pdf_w),
    }
}

/// Next event estimation of the constant background: a uniform direction.
#[inline]
pub(super) fn illuminate_background(sphere: &SceneSphere, radiance: Rgb, u: Vec2) -> Illumination {
    let (dir, pdf_w) = uniform_sphere(u);
    illumination(sphere, radiance, dir, pdf_w)
}

/// A light sub-path from the constant background: uniform direction, uniform disc point.
#[inline]
pub(super) fn emit_background(
    sphere: &SceneSphere,
    radiance: Rgb,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let (d, pdf_w) = uniform_sphere(u_dir);
    emission(sphere, radiance, d, pdf_w, u_pos)
}

/// What an escaping ray receives from the constant background.
#[inline]
pub(super) fn radiance_background(sphere: &SceneSphere, radiance: Rgb) -> HitRadiance {
    hit(sphere, radiance, uniform_sphere_pdf_w())
}

/// Next event estimation of the environment map: a direction from its distribution;
/// `None` where its pdf is zero (the poles).
#[inline]
pub(super) fn illuminate_envmap(
    sphere: &SceneSphere,
    map: &EnvMap,
    u: Vec2,
) -> Option<Illumination> {
    let dir = map.sample(u);
    // pdf and radiance from the direction, exactly as `radiance` reports them
    let (radiance, pdf_w) = map.eval(dir);
    if pdf_w.is_nan() || pdf_w <= 0.0 {
        return None;
    }
    Some(illumination(sphere, radiance, dir, pdf_w))
}

/// A light sub-path from the environment map: a direction from its distribution, a
/// uniform disc point.
#[inline]
pub(super) fn emit_envmap(
    sphere: &SceneSphere,
    map: &EnvMap,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let d = map.sample(u_dir);
    let (radiance, pdf_w) = map.eval(d);
    emission(sphere, radiance, d, pdf_w, u_pos)
}

/// What an escaping ray along `ray_dir` receives from the environment map.
#[inline]
pub(super) fn radiance_envmap(sphere: &SceneSphere, map: &EnvMap, ray_dir: Vec3) -> HitRadiance {
    let (radiance, pdf_w) = map.eval(ray_dir);
    hit(sphere, radiance, pdf_w)
}

#[cfg(test)]
mod tests {
    use super::super::testing::{mean_and_sigma, rel_close, sphere};
    use super::super::Light;
    use super::*;
    use crate::math::rng::Rng;

    /// A 16 x 8 map: dim gradient with one bright texel (column 11, row 2), rotated.
    fn test_envmap() -> (EnvMap, Frame) {
        let (w, h) = (16, 8);
        let px: Vec<Rgb> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if (x, y) == (11, 2) {
                    Rgb::new(400.0, 300.0, 200.0)
                } else {
                    Rgb::new(0.1 + 0.05 * x as f32, 0.2, 0.05 * y as f32)
                }
            })
            .collect();
        let frame = Frame::from_z(Vec3::new(0.3, -0.4, 1.0).normalize());
        (EnvMap::new(w, h, px.clone(), 2.0, frame).unwrap(), frame)
    }

    /// Envmap as a light: the direction pdf integrates to 1 over the sphere (uniform
    /// directions, 5 sigma); emit, illuminate and radiance report the same radiance and
    /// pdfs; the power is what emission delivers (the map's own lookup and sampling are
    /// tested in `light::envmap`).
    #[test]
    fn envmap_light() {
        let s = sphere();
        let (map, _) = test_envmap();
        let light = Light::EnvMap(std::sync::Arc::new(map.clone()));
        assert!(!light.is_delta() && !light.is_finite());
        let mut rng = Rng::new(32, 0, 0);
        let n = 400_000;
        let values: Vec<f64> = (0..n)
            .map(|_| {
                let (d, pdf) = uniform_sphere(rng.next_vec2());
                map.pdf_w(d) as f64 / pdf as f64
            })
            .collect();
        let (mean, sigma) = mean_and_sigma(&values);
        assert!(
            (mean - 1.0).abs() < 5.0 * sigma,
            "integral {mean} +- {sigma}"
        );
        let close = |a: f32, b: f32| assert!(rel_close(a, b, 1e-5), "{a} vs {b}");
        for _ in 0..20_000 {
            let receiver = rng.next_vec3() * 2.0 - Vec3::ONE;
            let (ud, up) = (rng.next_vec2(), rng.next_vec2());
            let e = light.emit(&s, ud, up);
            let ill = light.illuminate(&s, receiver, ud).unwrap();
            assert!((ill.dir_to_light + e.dir).length() < 1e-5);
            assert!(ill.distance.is_infinite());
            close(ill.direct_pdf_w, e.direct_pdf_a);
            close(ill.emission_pdf_w, e.emission_pdf_w);
            assert_eq!(ill.radiance, e.energy);
            let hit = light
                .radiance(&s, Vec3::ZERO, Vec3::ZERO, ill.dir_to_light)
                .unwrap();
            assert_eq!(hit.radiance, ill.radiance);
            assert_eq!(hit.radiance, map.lookup(ill.dir_to_light));
            close(hit.direct_pdf_a, ill.direct_pdf_w);
            close(hit.emission_pdf_w, ill.emission_pdf_w);
            close(
                e.emission_pdf_w,
                e.direct_pdf_a * concentric_disc_pdf_a() * s.inv_radius_sqr(),
            );
            let d = e.position - s.center;
            assert!((d.dot(e.dir) + s.radius).abs() < 1e-4 * s.radius);
        }
        // power = pi R^2 * integral of the mean radiance = E[energy / pdf] (5 sigma)
        let flux: Vec<f64> = (0..n / 4)
            .map(|_| {
                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                if e.emission_pdf_w.is_nan() || e.emission_pdf_w <= 0.0 {
                    return 0.0; // the pole (sin theta = 0): the renderer skips it
                }
                let f = e.energy / e.emission_pdf_w;
                ((f.x + f.y + f.z) / 3.0) as f64
            })
            .collect();
        let (mean, sigma) = mean_and_sigma(&flux);
        let power = light.power(&s) as f64;
        assert!(
            (mean - power).abs() < 5.0 * sigma + 1e-4 * power,
            "{mean} vs {power}"
        );
    }

    /// A constant envmap is the constant background: same radiance and the same pdfs
    /// and power, and every direction has a positive pdf.
    #[test]
    fn constant_envmap_matches_background() {
        let s = sphere();
        let c = Rgb::new(0.5, 0.8, 1.0);
        let light = Light::EnvMap(std::sync::Arc::new(EnvMap::constant(8, 4, c)));
        let bg = Light::Background { radiance: c };
        assert!(rel_close(light.power(&s), bg.power(&s), 1e-4));
        let mut rng = Rng::new(33, 0, 0);
        for _ in 0..1000 {
            let (d, _) = uniform_sphere(rng.next_vec2());
            let h = light.radiance(&s, Vec3::ZERO, Vec3::ZERO, d).unwrap();
            assert_eq!(h.radiance, c);
            assert!(h.direct_pdf_a > 0.0);
        }
    }
}
