//! The test scenes (spot and environment map, microfacets, the shared scenes) and the
//! oracle tests over the algorithms and settings.

use crate::bsdf::Material;
use crate::camera::Projection;
use crate::light::Light;
use crate::math::{Rgb, Vec3};
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::transport::observer::Technique;
use crate::transport::techniques::{EmitterHit, Techniques};
use crate::transport::vcm::Iteration;
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;
use super::Coverage;

pub(super) fn settings(beta: f32) -> Settings {
    Settings {
        max_path_length: 8,
        radius_factor: 0.05,
        mis_power: beta,
        // At large powers a path's weight goes almost all to one technique and the others
        // weigh (and contribute) exactly nothing, so they are not recorded; and a few
        // hundred light sub-paths may miss a small rough sphere altogether. More light
        // sub-paths keep every light's merged paths and every microfacet kind in the
        // sample.
        light_paths: Some(1200),
        ..Settings::default()
    }
}

fn pixel_settings() -> Settings {
    Settings {
        radius_mode: crate::transport::RadiusMode::Pixel,
        // the footprint of a 12 x 10 image is large: scale it so that the clamp to
        // [r/2, 2r] is not reached and radii vary from camera sub-path to camera sub-path
        radius_scale: 0.25,
        ..settings(1.0)
    }
}

/// Oracle scene variant: the constant background replaced by a small synthetic
/// environment map and a spot light added.
const SPOT_ENVMAP: &str = "cornell:light-ceiling+light-background+small-glass+glossy-floor";

pub(super) fn spot_envmap_scene(projection: Projection) -> Scene {
    spot_envmap_variant(SPOT_ENVMAP, projection)
}

/// `name` with its constant background replaced by a small synthetic environment map and a
/// spot light added.
pub(super) fn spot_envmap_variant(name: &str, projection: Projection) -> Scene {
    let s = scene(name, projection, false);
    let (w, h) = (8, 4);
    let pixels: Vec<Rgb> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if (x, y) == (5, 1) {
                Rgb::new(20.0, 15.0, 8.0)
            } else {
                Rgb::new(0.2 + 0.1 * x as f32, 0.3, 0.1 + 0.2 * y as f32)
            }
        })
        .collect();
    let frame = crate::math::Frame::from_z(Vec3::new(0.3, 0.2, 1.0).normalize());
    let map = crate::light::EnvMap::new(w, h, pixels, 0.5, frame).unwrap();
    let mut lights: Vec<Light> = s
        .lights
        .iter()
        .map(|l| match l {
            Light::Background { .. } => Light::EnvMap(std::sync::Arc::new(map.clone())),
            l => l.clone(),
        })
        .collect();
    lights.push(Light::spot(
        Vec3::new(0.3, 0.2, 1.1),
        Vec3::new(-0.2, -0.1, -1.0),
        Rgb::new(8.0, 6.0, 4.0),
        35.0,
        20.0,
    ));
    Scene::new(s.name, s.primitives, s.materials, lights, s.camera).unwrap()
}

/// Oracle scene with microfacet materials, a spot light and an environment map.
pub(super) const MICROFACET: &str =
    "cornell:light-ceiling+light-background+small-mirror+small-glass+glossy-floor";

/// [`MICROFACET`]: the constant background becomes an environment map and a spot light is
/// added; the floor is a rough gold conductor (Beckmann) with a mirror part (microfacet
/// and delta lobes mixed), the back wall a rough plastic (GGX), the left wall a two-sided
/// rough aluminium (GGX) over a diffuse part, the glass sphere a rough dielectric (GGX).
/// Lobe selection depends on the direction for all four (Fresnel terms).
///
/// With `direction_dependent_roulette` false, each material has a channel whose albedos
/// sum to one (or more) from every direction, so that its Russian-roulette probability is
/// 1 whatever the direction; with true, the rough plastic and conductors have physical
/// albedos and their continuation probabilities depend on the fixed direction.
pub(super) fn microfacet_scene(
    projection: Projection,
    direction_dependent_roulette: bool,
) -> Scene {
    use crate::bsdf::Distribution;
    let mut s = spot_envmap_variant(MICROFACET, projection);
    let rgb = Rgb::new;
    let (floor_mirror, plastic_base, wall_base) = if direction_dependent_roulette {
        (
            Rgb::ZERO,
            rgb(0.156863, 0.172549, 0.803922),
            rgb(0.1, 0.3, 0.1),
        )
    } else {
        (rgb(1.0, 0.2, 0.1), rgb(0.2, 0.3, 1.0), rgb(0.1, 1.0, 0.1))
    };
    s.materials[4] = Material {
        mirror: floor_mirror,
        ..Material::rough_conductor(
            Distribution::Beckmann,
            0.2,
            rgb(0.143, 0.374, 1.442),
            rgb(3.983, 2.385, 1.603),
        )
    };
    s.materials[3] = Material::rough_plastic(Distribution::Ggx, 0.3, 1.5, plastic_base);
    s.materials[1] = Material {
        diffuse: wall_base,
        two_sided: true,
        ..Material::rough_conductor(
            Distribution::Ggx,
            0.35,
            rgb(1.66, 0.88, 0.52),
            rgb(9.22, 6.27, 4.84),
        )
    };
    s.materials[6] = Material::rough_dielectric(Distribution::Ggx, 0.3, 1.5);
    Scene::new(s.name, s.primitives, s.materials, s.lights, s.camera).unwrap()
}

fn scene(name: &str, projection: Projection, mixed: bool) -> Scene {
    let mut s = SceneSpec::parse(name)
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection,
        })
        .unwrap();
    if mixed {
        // white becomes diffuse + mirror, the left wall glossy + mirror
        s.materials[0] = Material {
            mirror: Rgb::splat(0.4),
            ..Material::lambert(Rgb::splat(0.45))
        };
        s.materials[1] = Material {
            mirror: Rgb::splat(0.3),
            ..Material::glossy(Rgb::new(0.1, 0.4, 0.1), Rgb::splat(0.3), 20.0)
        };
    }
    s
}

const SCENES: [(&str, bool); 7] = [
    (
        "cornell:light-ceiling+small-mirror+small-glass+glossy-floor",
        false,
    ),
    ("cornell:light-point+large-glass+glossy-floor", false),
    ("cornell:light-sun+small-mirror+small-glass", false),
    (
        "cornell:light-background+small-mirror+small-glass+glossy-floor",
        false,
    ),
    (
        "cornell:light-ceiling+light-point+light-sun+light-background+large-mirror",
        true,
    ),
    (SPOT_ENVMAP, false),
    (MICROFACET, false),
];

fn run(algorithm: Algorithm, beta: f32) {
    run_with(algorithm, &settings(beta));
}

pub(super) fn run_with(algorithm: Algorithm, settings: &Settings) {
    let beta = settings.mis_power;
    let mut all = Coverage::default();
    // Paths checked on the microfacet scene per kind, and rough refractions.
    let mut microfacet = ([0usize; 3], 0usize);
    for (name, mixed) in SCENES {
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let s = match name {
                SPOT_ENVMAP => spot_envmap_scene(projection),
                MICROFACET => microfacet_scene(projection, false),
                _ => scene(name, projection, mixed),
            };
            let c = check_scene(&s, algorithm, settings, 40);
            assert!(c.checked > 0, "{name}: nothing checked");
            if name == SPOT_ENVMAP || name == MICROFACET {
                assert!(
                    c.spot_paths > 0 && c.envmap_paths > 0,
                    "{name}: no spot or envmap path checked: {c:?}"
                );
            }
            if name == MICROFACET {
                eprintln!(
                    "{algorithm:?} {projection:?} microfacet scene: {} checked, {} merges skipped, microfacet paths {:?}, {} rough refractions",
                    c.checked, c.skipped_merges, c.microfacet_paths, c.rough_refractions
                );
                microfacet.0 = [0, 1, 2].map(|i| microfacet.0[i] + c.microfacet_paths[i]);
                microfacet.1 += c.rough_refractions;
            }
            all.negligible_replays += c.negligible_replays;
            all.checked += c.checked;
            all.add_merges(&c);
            all.max_length = all.max_length.max(c.max_length);
            all.through_specular += c.through_specular;
            all.techniques.extend(c.techniques);
        }
    }
    eprintln!(
        "{algorithm:?} beta {beta}: {} paths checked, {} through specular vertices, {} merges checked, {} skipped, lengths up to {}, {} replays below f32's range",
        all.checked, all.through_specular, all.checked_merges, all.skipped_merges, all.max_length, all.negligible_replays
    );
    assert!(
        microfacet.0.iter().all(|&n| n > 0) && microfacet.1 > 0,
        "{algorithm:?}: a microfacet kind (conductor, plastic, dielectric) or a rough refraction not checked: {microfacet:?}"
    );
    assert!(
        all.negligible_replays * 100 <= all.checked,
        "{algorithm:?}: too many techniques not replayed: {all:?}"
    );
    // Coverage: path lengths 1 to 8, specular vertices, every technique of the set.
    assert_eq!(all.max_length, 8, "{algorithm:?}: {all:?}");
    assert!(all.through_specular > 0);
    let t = Techniques::of(algorithm).unwrap();
    let expect: Vec<Technique> = Technique::ALL
        .into_iter()
        .filter(|x| match x {
            Technique::EmitterHit => t.emitter_hit != EmitterHit::Off,
            Technique::NextEvent => t.next_event,
            Technique::LightToCamera => t.light_to_camera,
            Technique::Connection => t.connection,
            Technique::Merge => t.vertex_merging(),
        })
        .collect();
    for x in expect {
        assert!(
            all.techniques.iter().any(|(y, _)| *y == x),
            "{algorithm:?}: no {x:?} path checked"
        );
    }
    all.assert_merges_covered(&format!("{algorithm:?} beta {beta}"));
}

#[test]
fn oracle_microfacet_direction_dependent_roulette() {
    // Rough plastics and conductors continue with a probability that depends on the fixed
    // direction: every reverse pdf must carry the reverse walk's probability
    // (`BsdfEval::continuation_rev`).
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let s = microfacet_scene(projection, true);
            let c = check_scene(&s, algorithm, &settings(1.0), 40);
            assert!(
                c.checked > 0 && c.microfacet_paths.iter().all(|&n| n > 0),
                "{algorithm:?} {projection:?}: {c:?}"
            );
        }
    }
}

#[test]
fn oracle_vertex_connection_only() {
    run(Algorithm::Bpt, 1.0);
}

#[test]
fn oracle_vertex_merging_only() {
    run(Algorithm::Bpm, 1.0);
}

#[test]
fn oracle_full_vcm() {
    run(Algorithm::Vcm, 1.0);
}

#[test]
fn oracle_full_vcm_power_heuristic() {
    run(Algorithm::Vcm, 2.0);
}

#[test]
fn oracle_large_powers() {
    // The powered pdf ratios overflow f32 from beta = 10 on (and f64 at 50): the carried
    // beta-th roots must not.
    for beta in [10.0, 50.0] {
        for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
            run(algorithm, beta);
        }
    }
}

#[test]
fn oracle_power_heuristic_connections_and_merging_alone() {
    run(Algorithm::Bpt, 2.0);
    run(Algorithm::Bpm, 2.0);
}

#[test]
fn oracle_per_pixel_radius() {
    // Camera sub-paths carry different radii; every technique of a path uses its radius.
    run_with(Algorithm::Vcm, &pixel_settings());
    run_with(Algorithm::Bpm, &pixel_settings());
}

#[test]
fn per_pixel_radii_differ_between_paths() {
    // The pixel-radius oracle is only meaningful if radii actually vary.
    let s = scene(SCENES[0].0, Projection::Perspective, false);
    let settings = pixel_settings();
    let it = Iteration::new(&s, Algorithm::Vcm, &settings, 0).unwrap();
    let a = it.pixel_radius(0.2);
    let b = it.pixel_radius(0.4);
    assert!(b > a * 1.5, "{a} {b}");
}

/// The scene files' default: radii follow the footprint, clamped around the median
/// footprint the camera sees.
fn camera_settings() -> Settings {
    Settings {
        radius_mode: crate::transport::RadiusMode::Camera,
        ..settings(1.0)
    }
}

#[test]
fn oracle_camera_radius() {
    run_with(Algorithm::Vcm, &camera_settings());
    run_with(Algorithm::Bpm, &camera_settings());
}

#[test]
fn camera_radii_differ_between_paths() {
    // The camera-radius oracle is only meaningful if radii vary within the clamp.
    let s = scene(SCENES[0].0, Projection::Perspective, false);
    let settings = camera_settings();
    let it = Iteration::new(&s, Algorithm::Vcm, &settings, 0).unwrap();
    let typical = crate::transport::vcm::typical_footprint(&s);
    let a = it.pixel_radius(typical);
    let b = it.pixel_radius(1.5 * typical);
    assert!((a - it.radius).abs() <= 1e-6 * a, "{a} {}", it.radius);
    assert!((b / a - 1.5).abs() < 1e-4, "{a} {b}");
}

#[test]
fn oracle_with_a_wide_reconstruction_filter() {
    // The weights keep the pinhole camera pdf whatever the filter: camera samples drawn
    // from the filter's table and light-to-camera connections that land outside the image
    // (within the filter's reach of a border pixel) are checked like any other.
    for algorithm in [Algorithm::Bpt, Algorithm::Vcm] {
        let mut s = scene(SCENES[0].0, Projection::Perspective, false);
        let lanczos = crate::filter::Filter::Lanczos { lobes: 3 };
        s.camera.filter = crate::filter::ImageFilter::new(lanczos).unwrap();
        let c = check_scene(&s, algorithm, &settings(1.0), 40);
        assert!(c.checked > 0, "{algorithm:?}: nothing checked");
        assert!(
            c.techniques
                .iter()
                .any(|(t, _)| *t == Technique::LightToCamera),
            "{algorithm:?}: no light-to-camera path checked"
        );
    }
}
