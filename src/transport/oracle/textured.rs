//! The oracle with textured emitters: triangles whose radiance is a texture (positions
//! sampled in proportion to it), a projector (directions sampled in proportion to its
//! image) and a spot light with a projected texture. The emitters' pdfs are re-derived
//! here in f64 from their cells' probabilities and the geometry (the cell a point or a
//! direction falls in, the cell's measure); tests show that a light whose pdf is off by
//! a factor makes the oracle fail.

use std::sync::Arc;

use crate::camera::Projection;
use crate::image_io::Image;
use crate::light::{Light, Projector, TexturedTriangle};
use crate::math::{Frame, Rgb, Vec2, Vec3};
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::texture::{Bitmap, Filter, Texture, UvTransform, Wrap};
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;

/// The area pdf with which `t` samples its point `x`, from the spec of
/// `light/textured_area.rs`: barycentrics (b1, b2) of x, the sub-triangle of the `n x n`
/// subdivision holding them (upright or inverted), its probability times n^2 / area.
pub(super) fn area_pdf_a(t: &TexturedTriangle, x: Vec3) -> f64 {
    let (cells, n) = t.sampling_parts();
    let v = |p: Vec3| p.as_dvec3();
    let (e1, e2, q) = (v(t.e1), v(t.e2), v(x) - v(t.p0));
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let den = d11 * d22 - d12 * d12;
    let (q1, q2) = (q.dot(e1), q.dot(e2));
    let b1 = (d22 * q1 - d12 * q2) / den;
    let b2 = (d11 * q2 - d12 * q1) / den;
    let nf = n as f64;
    let (x, y) = ((b1 * nf).clamp(0.0, nf), (b2 * nf).clamp(0.0, nf));
    let i = (x.floor() as usize).min(n - 1);
    let j = (y.floor() as usize).min(n - 1 - i);
    let inverted = (x - i as f64) + (y - j as f64) > 1.0 && i + j + 1 < n;
    // rows before i hold (2 (n - r) - 1) cells each
    let before: usize = (0..i).map(|r| 2 * (n - r) - 1).sum();
    let k = before + 2 * j + inverted as usize;
    let area = 0.5 * e1.cross(e2).length();
    cells.pmf(k) as f64 * nf * nf / area
}

/// The solid-angle pdf with which `p` emits along world direction `dir`, from the spec
/// of `light/projection.rs`: the texel cell the direction's image point falls in, its
/// probability over the cell's area on the plane z = 1, times the plane-to-solid-angle
/// Jacobian 1 / cos^3.
pub(super) fn projector_pdf_w(p: &Projector, dir: Vec3) -> f64 {
    let (cells, w, h) = p.sampling_parts();
    let d = p.frame.to_local(dir).as_dvec3().normalize();
    if d.z <= 0.0 {
        return 0.0;
    }
    let (tx, ty) = (p.tan_x as f64, p.tan_y as f64);
    let u = 0.5 - 0.5 * d.x / (d.z * tx);
    let v = 0.5 - 0.5 * d.y / (d.z * ty);
    if !((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)) {
        return 0.0;
    }
    let (cx, cy) = (
        ((u * w as f64) as usize).min(w - 1),
        ((v * h as f64) as usize).min(h - 1),
    );
    let cell_area = 4.0 * tx * ty / (w * h) as f64;
    cells.pmf(cy * w + cx) as f64 / cell_area / (d.z * d.z * d.z)
}

/// An 8 x 4 texture: a ramp along u, a dark corner and one bright texel.
fn texture() -> Arc<Texture> {
    let mut image = Image::new(8, 4);
    for (k, px) in image.data.iter_mut().enumerate() {
        let (x, y) = (k % 8, k / 8);
        *px = if (x, y) == (6, 2) {
            Rgb::new(40.0, 30.0, 20.0)
        } else if x < 2 && y < 2 {
            Rgb::ZERO
        } else {
            Rgb::new(0.5 + x as f32, 0.3 + 0.5 * x as f32, 0.4 + y as f32)
        };
    }
    Arc::new(Texture::Bitmap(Bitmap {
        image,
        filter: Filter::Bilinear,
        wrap: Wrap::Repeat,
        to_uv: UvTransform::IDENTITY,
    }))
}

fn scene(name: &str) -> Scene {
    SceneSpec::parse(name)
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection: Projection::Perspective,
        })
        .unwrap()
}

/// The box with its ceiling light's triangles textured (texture coordinates spanning
/// the image), each pdf `factor` times what it samples.
fn textured_ceiling(factor: f32) -> Scene {
    let s = scene("cornell:light-ceiling+small-glass+glossy-floor");
    let tex = texture();
    let uv = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
    ];
    let lights = s
        .lights
        .iter()
        .map(|l| match *l {
            Light::Area { p0, e1, e2, .. } => {
                let t = TexturedTriangle::new(p0, p0 + e1, p0 + e2, uv, tex.clone()).unwrap();
                Light::TexturedArea(Arc::new(t.with_wrong_pdf(factor)))
            }
            ref l => l.clone(),
        })
        .collect();
    Scene::new(s.name, s.primitives, s.materials, lights, s.camera).unwrap()
}

/// The box with its point light replaced by a projector pointing down (its pdf `factor`
/// times what it samples) and a textured spot light.
fn projector_box(factor: f32) -> Scene {
    let s = scene("cornell:light-point+small-glass+glossy-floor");
    let down = Frame::from_z(Vec3::new(0.1, 0.05, -1.0).normalize());
    let mut lights: Vec<Light> = s
        .lights
        .iter()
        .map(|l| match *l {
            Light::Point { position, .. } => {
                let p = Projector::new(position, down, texture(), (8, 4), 70.0, 0.05);
                Light::Projector(Arc::new(p.with_wrong_pdf(factor)))
            }
            ref l => l.clone(),
        })
        .collect();
    lights.push(Light::textured_spot(
        Vec3::new(0.3, 0.2, 1.1),
        Frame::from_z(Vec3::new(-0.2, -0.1, -1.0).normalize()),
        Rgb::new(2.0, 1.5, 1.0),
        35.0,
        20.0,
        texture(),
    ));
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
fn oracle_textured_area_light() {
    for algorithm in [Algorithm::Bpt, Algorithm::Vcm] {
        let c = check_scene(&textured_ceiling(1.0), algorithm, &settings(), 40);
        assert!(c.checked > 0, "{algorithm:?}: nothing checked: {c:?}");
    }
}

#[test]
fn oracle_projector_and_textured_spot() {
    for algorithm in [Algorithm::Bpt, Algorithm::Vcm] {
        let s = projector_box(1.0);
        assert!(s.lights.iter().any(|l| matches!(l, Light::Projector(_))));
        let c = check_scene(&s, algorithm, &settings(), 40);
        assert!(c.checked > 0 && c.spot_paths > 0, "{algorithm:?}: {c:?}");
    }
}

/// Textured triangles whose pdf is 1.25 times what they sample: the renderer's weights
/// no longer match the explicit ones.
#[test]
#[should_panic(expected = "vs explicit")]
fn oracle_rejects_a_wrong_textured_area_pdf() {
    check_scene(&textured_ceiling(1.25), Algorithm::Vcm, &settings(), 40);
}

/// A projector whose direction pdf is 1.25 times what it samples: the oracle fails.
#[test]
#[should_panic(expected = "vs explicit")]
fn oracle_rejects_a_wrong_projector_pdf() {
    check_scene(&projector_box(1.25), Algorithm::Vcm, &settings(), 40);
}
