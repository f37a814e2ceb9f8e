//! The oracle with the bilinear environment map: its direction pdf re-derived here from
//! the texels' sampling weights (the interpolant normalised over the square, divided by
//! `2 pi^2 sin theta`), and a map whose pdf is deliberately off by a factor, which the
//! oracle must reject.

use crate::camera::Projection;
use crate::light::{EnvMap, Light};
use crate::math::Vec3;
use crate::scene::Scene;
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;

/// The solid-angle pdf with which `map` samples the world direction `dir`, in f64 and
/// independently of the map's own evaluation: Mitsuba's (u, v), texel centres at
/// `u = (c + 1/2) / W` (periodic), rows at `v = r / (H - 1)`, the bilinear interpolant of
/// the weights over the integral of that interpolant.
pub(super) fn pdf_w(map: &EnvMap, dir: Vec3) -> f64 {
    let (weight, frame) = map.sampling_parts();
    let (w, h) = (map.width(), map.height());
    let d = frame.to_local(dir).as_dvec3().normalize();
    let pi = std::f64::consts::PI;
    let u = d.x.atan2(-d.z) / (2.0 * pi);
    let v = d.y.clamp(-1.0, 1.0).acos() / pi;
    let x = (u * w as f64 - 0.5).rem_euclid(w as f64);
    let y = v * (h - 1) as f64;
    let (c, r) = ((x as usize).min(w - 1), (y as usize).min(h - 2));
    let (fx, fy) = (x - c as f64, y - r as f64);
    let at = |c: usize, r: usize| weight[r * w + c % w] as f64;
    let f = (1.0 - fy) * ((1.0 - fx) * at(c, r) + fx * at(c + 1, r))
        + fy * ((1.0 - fx) * at(c, r + 1) + fx * at(c + 1, r + 1));
    // the interpolant's integral over [0, 1]^2: the mean of each cell's corners
    let mut integral = 0.0;
    for r in 0..h - 1 {
        for c in 0..w {
            integral += 0.25 * (at(c, r) + at(c + 1, r) + at(c, r + 1) + at(c + 1, r + 1));
        }
    }
    integral /= (w * (h - 1)) as f64;
    let sin_t = (d.x * d.x + d.z * d.z).sqrt();
    if sin_t > 0.0 {
        f / integral / (2.0 * pi * pi * sin_t)
    } else {
        0.0
    }
}

/// The spot-and-environment-map scene with its map replaced by `f(map)`.
fn with_map(projection: Projection, f: impl Fn(&EnvMap) -> EnvMap) -> Scene {
    let s = super::cases::spot_envmap_scene(projection);
    let lights = s
        .lights
        .iter()
        .map(|l| match l {
            Light::EnvMap(m) => Light::EnvMap(std::sync::Arc::new(f(m))),
            l => l.clone(),
        })
        .collect();
    Scene::new(s.name, s.primitives, s.materials, lights, s.camera).unwrap()
}

fn settings() -> Settings {
    Settings {
        max_path_length: 5,
        radius_factor: 0.05,
        ..Settings::default()
    }
}

#[test]
fn oracle_bilinear_envmap() {
    for algorithm in [Algorithm::Bpt, Algorithm::Vcm] {
        let s = with_map(Projection::Perspective, EnvMap::clone);
        let c = check_scene(&s, algorithm, &settings(), 40);
        assert!(c.envmap_paths > 0, "{algorithm:?}: no envmap path: {c:?}");
    }
}

/// The same scene with the renderer's envmap pdf 1.25 times what it samples: the weights
/// the renderer computes no longer match the explicit ones.
#[test]
#[should_panic(expected = "vs explicit")]
fn oracle_rejects_a_wrong_envmap_pdf() {
    let s = with_map(Projection::Perspective, |m| m.with_wrong_pdf(1.25));
    check_scene(&s, Algorithm::Vcm, &settings(), 40);
}
