//! The oracle with participating media: medium vertices (volume measure, the phase
//! function's pdf with the albedo's roulette) and every segment's distance pdfs,
//! re-derived here from the scene: the runs between `null` boundaries found by tracing
//! the segment again, each run's medium found from the boundaries around it, and the
//! channel-averaged free-flight densities written out in f64. Cases: the box filled with
//! fog (the camera inside a medium), a fog ball behind a `null` boundary, a glass ball
//! holding a scattering medium, a heterogeneous cloud on a grid; a test shows that a reverse distance pdf left out of the
//! explicit densities fails the check.

use std::cell::Cell;

use crate::bsdf::Material;
use crate::camera::Projection;
use crate::geometry::crossings::Crossings;
use crate::geometry::{Primitive, Ray, Shape};
use crate::math::{max_channel, Rgb, Vec3};
use crate::medium::{Homogeneous, Medium, Phase, SceneMedia, Transition};
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::transport::observer::VertexKind;
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;
use super::{FullPath, Ov};

thread_local! {
    /// Test hook: a factor on the reverse distance pdfs the oracle derives (1: right).
    static WRONG_REVERSE_FACTOR: Cell<f64> = const { Cell::new(1.0) };
}

/// The medium of a medium vertex.
pub(super) fn medium_of(x: &Ov) -> Option<u32> {
    match x.kind {
        VertexKind::Medium { medium } => Some(medium),
        _ => None,
    }
}

/// Roulette at point `p` of a medium, from the spec: the albedo's largest channel there,
/// at most 1 (the grid's albedo lookup is the renderer's, tested on its own).
pub(super) fn medium_continuation(scene: &Scene, medium: u32, p: Vec3) -> f32 {
    let albedo = match &scene.media.media[medium as usize] {
        Medium::Homogeneous(h) => h.albedo,
        Medium::Grid(g) => g.albedo(p),
    };
    max_channel(albedo).min(1.0)
}

/// Solid-angle pdf (with roulette) of a walk at medium vertex `x` arrived along `in_dir`
/// sampling `out_dir`: Henyey-Greenstein or isotropic, re-derived.
pub(super) fn medium_scatter_pdf_w(
    scene: &Scene,
    x: &Ov,
    medium: u32,
    in_dir: Vec3,
    out_dir: Vec3,
) -> f64 {
    let cont = medium_continuation(scene, medium, x.position) as f64;
    let inv_4pi = 0.25 / std::f64::consts::PI;
    let p = match scene.media.media[medium as usize].phase() {
        Phase::Isotropic => inv_4pi,
        Phase::HenyeyGreenstein { g } => {
            let (g, c) = (g as f64, in_dir.dot(out_dir) as f64);
            inv_4pi * (1.0 - g * g) / (1.0 + g * g - 2.0 * g * c).powf(1.5)
        }
    };
    p * cont
}

/// The channel-averaged densities of a run of length t in extinction sigma: stopping at
/// its end, and passing it.
fn stop(sigma: Rgb, t: f64) -> f64 {
    (0..3)
        .map(|c| sigma[c] as f64 * (-(sigma[c] as f64) * t).exp())
        .sum::<f64>()
        / 3.0
}

fn pass(sigma: Rgb, t: f64) -> f64 {
    if sigma == Rgb::ZERO {
        return 1.0;
    }
    (0..3).map(|c| (-(sigma[c] as f64) * t).exp()).sum::<f64>() / 3.0
}

/// The medium a ray from vertex `x` along `dir` starts in, found from the scene: a
/// medium vertex's own, a transition surface's side towards `dir`, the camera's, or the
/// side facing `x` of the first transition along `dir`.
fn medium_from(scene: &Scene, x: &Ov, dir: Vec3) -> Option<u32> {
    if let Some(m) = medium_of(x) {
        return Some(m);
    }
    if x.kind == VertexKind::Camera {
        return scene.media.camera;
    }
    if let VertexKind::Light { light } = x.kind {
        if let Some(t) = scene.media.lights.get(light as usize).copied().flatten() {
            let outward = match scene.lights[light as usize] {
                crate::light::Light::Sphere { center, .. } => (x.position - center).normalize(),
                _ => x.n_l,
            };
            return t.towards(dir, outward);
        }
    }
    if let Some(t) = x.material.and_then(|m| scene.transition(m)) {
        return t.towards(dir, x.n_l);
    }
    let mut ray = Scene::spawn_ray(x.position, x.n_l, dir);
    for _ in 0..1000 {
        let Some(h) = scene.intersect(&ray) else {
            return scene.media.ambient;
        };
        if let Some(t) = scene.transition(h.material) {
            return t.towards(-dir, h.point.normal);
        }
        ray = Scene::spawn_ray(h.point.position, h.point.normal, dir);
    }
    scene.media.ambient
}

/// The runs (extinction, length) of the straight segment from `a` along `dir` over
/// `dist` (infinite: to the scene's end), in order from `a`.
fn runs(scene: &Scene, a: &Ov, dir: Vec3, dist: f32) -> Vec<(Rgb, f64)> {
    let mut out = Vec::new();
    let mut medium = medium_from(scene, a, dir);
    // The camera is on no surface: no offset (the renderer's rays leave it from its
    // point).
    let n = if a.kind == VertexKind::Camera {
        Vec3::ZERO
    } else {
        a.n_l
    };
    let origin = crate::geometry::offset_origin(a.position, n, dir);
    let mut last = a.position;
    let mut left = dist as f64;
    let sigma = |m: Option<u32>| m.map_or(Rgb::ZERO, |m| scene.media.media[m as usize].mis_sigma());
    let far = a.position + dir * dist;
    // One ray aimed at the far end from the offset origin, as the renderer's; every
    // boundary along it (the traversal is checked against Beer-Lambert along analytic
    // crossings in `segment`'s tests), the runs measured between the boundary points.
    let aim = if dist.is_finite() {
        (far - origin).normalize()
    } else {
        dir
    };
    let ray = Ray::new(origin, aim);
    let reach = if dist.is_finite() {
        (far - origin).length() * (1.0 - 1e-4)
    } else {
        f32::INFINITY
    };
    let mut crossings = Crossings::default();
    loop {
        let stop = scene.intersect_crossing(&ray, reach, &mut crossings);
        let stop_t = stop.map_or(reach, |h| h.t);
        for b in crossings.hits() {
            let h = scene.crossing_point(&ray, *b);
            let run = (h.point.position - last).length() as f64;
            out.push((sigma(medium), run));
            left -= run;
            last = h.point.position;
            medium = scene
                .transition(h.material)
                .and_then(|t| t.towards(dir, h.point.normal));
        }
        if crossings.complete(stop_t) {
            break;
        }
        crossings.next_batch();
    }
    out.push((sigma(medium), left));
    out
}

/// (fwd, rev) of every segment i of `p` (x_i to x_{i+1}): the light walk's distance pdf
/// of reaching x_{i+1} from x_i, and the camera walk's of reaching x_i from x_{i+1}.
/// Ones in scenes without media.
pub(super) fn distance_pdfs(scene: &Scene, p: &FullPath) -> Vec<(f64, f64)> {
    let wrong = WRONG_REVERSE_FACTOR.with(Cell::get);
    (0..p.seg.len())
        .map(|i| {
            if !scene.has_media() {
                return (1.0, 1.0);
            }
            let (a, b, s) = (&p.v[i], &p.v[i + 1], p.seg[i]);
            // Traced back from x_{i+1}: it is always finite (x_0 may lie at infinity), and
            // a merged vertex x_i stands at the light vertex while the camera walk's
            // segment to it ends at the camera vertex.
            let mut r = runs(scene, b, -s.dir, s.dist);
            r.reverse();
            if r.is_empty() {
                r.push((Rgb::ZERO, 0.0));
            }
            let n = r.len();
            let end = |run: (Rgb, f64), stops: bool| {
                if stops {
                    stop(run.0, run.1)
                } else {
                    pass(run.0, run.1)
                }
            };
            let inner: f64 = r[1..n.saturating_sub(1).max(1)]
                .iter()
                .map(|&(sg, t)| pass(sg, t))
                .product();
            let (a_med, b_med) = (medium_of(a).is_some(), medium_of(b).is_some());
            if n == 1 {
                (end(r[0], b_med), end(r[0], a_med) * wrong)
            } else {
                (
                    pass(r[0].0, r[0].1) * inner * end(r[n - 1], b_med),
                    end(r[0], a_med) * inner * pass(r[n - 1].0, r[n - 1].1) * wrong,
                )
            }
        })
        .collect()
}

/// A smooth cloud on a 16^3 grid filling [-0.6, 0.6]^3, albedo 0.9, scale `scale`.
pub(super) fn cloud(scale: f32) -> Medium {
    use crate::medium::grid::{GridMedium, GridVolume, Volume};
    let to_world = glam::DMat4::from_scale_rotation_translation(
        glam::DVec3::splat(1.2),
        glam::DQuat::IDENTITY,
        glam::DVec3::splat(-0.6),
    );
    let sigma_t = Volume::placed(std::sync::Arc::new(GridVolume::cloud(16)), to_world, false);
    let albedo = Volume::Constant(Rgb::splat(0.9));
    let phase = Phase::HenyeyGreenstein { g: 0.3 };
    Medium::Grid(Box::new(
        GridMedium::new(sigma_t.unwrap(), albedo, scale, phase).unwrap(),
    ))
}

fn fog(sigma: f32, albedo: f32, g: f32) -> Medium {
    let phase = if g == 0.0 {
        Phase::Isotropic
    } else {
        Phase::HenyeyGreenstein { g }
    };
    Medium::Homogeneous(Homogeneous::new(Rgb::splat(sigma), Rgb::splat(albedo), phase).unwrap())
}

/// The box with a ball of `material` (interior `interior`), the camera in `camera`.
fn media_scene(
    name: &str,
    projection: Projection,
    ball: Option<(Material, Vec3, f32)>,
    media: Vec<Medium>,
    camera: Option<u32>,
) -> Scene {
    let base = SceneSpec::parse("cornell")
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection,
        })
        .unwrap();
    let mut primitives = base.primitives.clone();
    let mut materials = base.materials.clone();
    let mut transitions = vec![None; materials.len()];
    if let Some((m, center, radius)) = ball {
        primitives.push(Primitive {
            shape: Shape::Sphere { center, radius },
            material: materials.len() as u32,
            light: None,
        });
        materials.push(m);
        transitions.push(Some(Transition {
            interior: Some(0),
            exterior: None,
        }));
    }
    Scene::new(
        format!("oracle-media-{name}"),
        primitives,
        materials,
        base.lights.clone(),
        base.camera.clone(),
    )
    .unwrap()
    .with_media(SceneMedia {
        media,
        transitions,
        camera,
        ambient: None,
        lights: Vec::new(),
    })
    .unwrap()
}

fn settings() -> Settings {
    Settings {
        max_path_length: 6,
        radius_factor: 0.05,
        ..Settings::default()
    }
}

/// The three media scenes through the oracle; returns the paths checked that have a
/// medium vertex.
fn run(algorithm: Algorithm) -> usize {
    let mut with_medium = 0;
    let scenes = [
        media_scene(
            "fog",
            Projection::Perspective,
            None,
            vec![fog(0.6, 0.8, 0.4)],
            Some(0),
        ),
        media_scene(
            "null-ball",
            Projection::Perspective,
            Some((Material::null(), Vec3::new(0.0, 0.0, 0.0), 0.45)),
            vec![fog(3.0, 0.9, 0.0)],
            None,
        ),
        media_scene(
            "glass",
            Projection::Orthographic,
            Some((Material::glass(1.33), Vec3::new(0.1, -0.3, 0.1), 0.4)),
            vec![fog(2.0, 0.95, -0.3)],
            None,
        ),
        media_scene(
            "cloud",
            Projection::Perspective,
            None,
            vec![cloud(4.0)],
            Some(0),
        ),
    ];
    for s in &scenes {
        let c = check_scene(s, algorithm, &settings(), 30);
        assert!(c.checked > 0, "{algorithm:?}: nothing checked");
        with_medium += c.medium_paths;
    }
    with_medium
}

#[test]
fn oracle_media_bpt_bpm_vcm() {
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        let n = run(algorithm);
        assert!(n > 20, "{algorithm:?}: only {n} paths with a medium vertex");
    }
}

/// The oracle sees the reverse distance pdfs: scaled by 0.8 in the explicit densities,
/// the check fails.
#[test]
fn oracle_media_fails_with_a_wrong_reverse_distance_pdf() {
    WRONG_REVERSE_FACTOR.with(|f| f.set(0.8));
    let r = std::panic::catch_unwind(|| run(Algorithm::Vcm));
    WRONG_REVERSE_FACTOR.with(|f| f.set(1.0));
    assert!(
        r.is_err(),
        "the oracle accepted a wrong reverse distance pdf"
    );
}
