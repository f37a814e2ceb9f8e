//! The users' scene files of `../shared/scenes` (a sibling of the repository, not part of
//! it): the Cornell box file against Mitsuba 3's reference render, and the `cbox` and
//! `spaceship` scenes rendered with every algorithm and compared between path tracing and
//! VCM. Each test prints a line and returns when `../shared` (or the file it needs) is
//! absent, so a fresh clone passes without it.
//!
//! Tolerances come from the measured noise, as in `agreement.rs`: the standard error of
//! block (8 x 8 pixel) and image means estimated from the spread of the per-iteration
//! estimates, times 5, plus a small relative allowance for the bias of merging and for the
//! fireflies that the spread of a few iterations underestimates.

mod support;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use support::*;
use weld::camera::{Camera, Projection};
use weld::image_io::{read_pfm, rel_mse, Image};
use weld::math::Rgb;
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared");

/// Every algorithm of the family, as `-a` names them.
const ALGORITHMS: [Algorithm; 7] = [
    Algorithm::EyeLight,
    Algorithm::PathTracing,
    Algorithm::LightTracing,
    Algorithm::Ppm,
    Algorithm::Bpm,
    Algorithm::Bpt,
    Algorithm::Vcm,
];

/// `../shared/REL` when it exists; otherwise prints why the caller skips and gives `None`.
fn shared(rel: &str) -> Option<PathBuf> {
    if !Path::new(SHARED).exists() {
        println!(
            "skipping: ../shared is absent (the shared scenes are not part of the repository)"
        );
        return None;
    }
    let p = Path::new(SHARED).join(rel);
    if !p.exists() {
        println!("skipping: {} is absent", p.display());
        return None;
    }
    Some(p)
}

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

/// What the tests use of a scene file, loaded once per test process (the spaceship's
/// meshes take a while to parse) and shared by the tests that render it. (A
/// [`SceneFile`] itself cannot be shared between test threads.)
struct Loaded {
    name: String,
    primitives: Vec<weld::geometry::Primitive>,
    materials: Vec<weld::bsdf::Material>,
    lights: Vec<weld::light::Light>,
    max_path_length: u32,
    /// The file's camera at each resolution the tests render.
    cameras: Vec<((u32, u32), Camera)>,
}

/// Resolutions each shared scene is rendered at.
fn resolutions(rel: &str) -> &'static [(u32, u32)] {
    match rel {
        "scenes/cornell/cornell.xml" => &[(CORNELL_RES, CORNELL_RES)],
        "scenes/cbox/cbox.xml" => &[CBOX_TINY, CBOX_RES],
        "scenes/spaceship/spaceship.xml" => &[SPACESHIP_TINY, SPACESHIP_RES],
        _ => panic!("unknown shared scene {rel}"),
    }
}

fn load(rel: &str) -> Option<Loaded> {
    let path = shared(rel)?;
    let file: SceneFile = mitsuba::load(&path, &quiet()).unwrap_or_else(|e| panic!("{e}"));
    let cameras = resolutions(rel)
        .iter()
        .map(|&(w, h)| {
            let cam = CameraSettings {
                width: w,
                height: h,
                projection: Projection::Perspective,
            };
            ((w, h), file.camera(cam).unwrap_or_else(|e| panic!("{e}")))
        })
        .collect();
    Some(Loaded {
        name: path.display().to_string(),
        max_path_length: file.settings().max_path_length,
        primitives: file.primitives,
        materials: file.materials,
        lights: file.lights,
        cameras,
    })
}

fn loaded(rel: &'static str) -> Option<&'static Loaded> {
    static CORNELL: OnceLock<Option<Loaded>> = OnceLock::new();
    static CBOX: OnceLock<Option<Loaded>> = OnceLock::new();
    static SPACESHIP: OnceLock<Option<Loaded>> = OnceLock::new();
    let cell = match rel {
        "scenes/cornell/cornell.xml" => &CORNELL,
        "scenes/cbox/cbox.xml" => &CBOX,
        "scenes/spaceship/spaceship.xml" => &SPACESHIP,
        _ => panic!("unknown shared scene {rel}"),
    };
    cell.get_or_init(|| load(rel)).as_ref()
}

/// The renderable scene of a loaded file at `w` x `h` pixels.
fn scene_of(file: &Loaded, w: u32, h: u32) -> Scene {
    let camera = file
        .cameras
        .iter()
        .find(|(r, _)| *r == (w, h))
        .map(|(_, c)| c.clone())
        .unwrap_or_else(|| panic!("{}: no camera for {w}x{h}", file.name));
    Scene::new(
        file.name.clone(),
        file.primitives.clone(),
        file.materials.clone(),
        file.lights.clone(),
        camera,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// What the command line uses for a scene file without options: default settings with
/// the file's path length (`max_depth`) and the scene files' merging radius (the camera's
/// footprint).
fn settings_of(file: &Loaded) -> Settings {
    Settings {
        max_path_length: file.max_path_length,
        radius_mode: Settings::defaults_for(weld::scene::SceneKind::File).radius_mode,
        ..Settings::default()
    }
}

/// Sizes of the every-algorithm renders and of the pt-vs-vcm comparisons (the
/// spaceship's film is 16:9).
const CBOX_TINY: (u32, u32) = (16, 16);
const CBOX_RES: (u32, u32) = (64, 64);
const SPACESHIP_TINY: (u32, u32) = (32, 18);
const SPACESHIP_RES: (u32, u32) = (64, 40);

// ---------------------------------------------------------------- cornell.xml vs Mitsuba

/// Resolution of the comparison with the Mitsuba reference: each pixel of a 64 x 64 render
/// integrates the same area (box filter) as an 8 x 8 block of the 512 x 512 reference, so
/// the reference is block-averaged by 8.
const CORNELL_RES: u32 = 64;

/// The Mitsuba 3 reference (8192 spp at 512 x 512) block-averaged to the test resolution.
fn mitsuba_reference() -> Option<Image> {
    let path = shared("refs/cornell-mitsuba.pfm")?;
    let full = read_pfm(&path).unwrap_or_else(|e| panic!("{e}"));
    Some(
        full.downsample(full.width / CORNELL_RES as usize)
            .unwrap_or_else(|e| panic!("{e}")),
    )
}

/// The image mean must be within 1 % of Mitsuba's. The test is meaningful only when the
/// render's own noise is well below that: its measured standard error must be at most
/// 0.2 % of the mean, so that 1 % is a 5-sigma bound (the reference's own error, about
/// 2.4 % per pixel / 512, is negligible). RelMSE against the reference must fall with
/// the iteration count: for an unbiased (pt) or consistent (vcm) estimator dominated by
/// variance it scales like 1 / iterations, so four times the iterations must at least
/// halve it (expected: a quarter, plus the reference's small noise floor).
fn check_against_mitsuba(algorithm: Algorithm, short: usize, long: usize) {
    let (Some(file), Some(reference)) = (loaded("scenes/cornell/cornell.xml"), mitsuba_reference())
    else {
        return;
    };
    let scene = scene_of(file, CORNELL_RES, CORNELL_RES);
    let settings = settings_of(file);
    let rm = image_mean(&reference);
    let s_short = render_stats(&scene, algorithm, &settings, short);
    let s = render_stats(&scene, algorithm, &settings, long);
    println!(
        "{algorithm:?}: mean {} +- {} vs Mitsuba {rm} ({:+.3} %)",
        s.mean,
        s.mean_se,
        100.0 * (s.mean - rm) / rm
    );
    assert!(
        s.mean_se <= 0.002 * rm,
        "{algorithm:?}: too noisy for a 1 % test: standard error {} of mean {}",
        s.mean_se,
        s.mean
    );
    assert!(
        (s.mean - rm).abs() <= 0.01 * rm,
        "{algorithm:?}: mean {} +- {} vs Mitsuba {rm}",
        s.mean,
        s.mean_se
    );
    let e_short = rel_mse(&s_short.image, &reference).unwrap();
    let e_long = rel_mse(&s.image, &reference).unwrap();
    println!("{algorithm:?}: relMSE {short} iterations {e_short}, {long} iterations {e_long}");
    assert!(
        e_long < 0.5 * e_short,
        "{algorithm:?}: relMSE must fall with iterations: {e_short} ({short}) -> {e_long} ({long})"
    );
}

#[test]
#[ignore = "slow tier: convergence over 1024 iterations"]
fn cornell_file_pt_converges_to_the_mitsuba_reference() {
    check_against_mitsuba(Algorithm::PathTracing, 256, 1024);
}

#[test]
#[ignore = "slow tier: convergence over 512 iterations"]
fn cornell_file_vcm_converges_to_the_mitsuba_reference() {
    check_against_mitsuba(Algorithm::Vcm, 128, 512);
}

// ---------------------------------------------------------------- every algorithm

/// One iteration of every algorithm at a tiny resolution: the image is finite and
/// non-negative everywhere and not black (every algorithm sees some light in these scenes).
fn every_algorithm_renders(rel: &'static str, (w, h): (u32, u32)) {
    let Some(file) = loaded(rel) else { return };
    let scene = scene_of(file, w, h);
    // At a tiny size a pixel spans a large part of the scene: a merging radius of 5 % of
    // the scene's radius and sixteen light sub-paths per pixel let photon mapping find
    // light in two iterations.
    let settings = Settings {
        radius_mode: weld::transport::RadiusMode::Scene,
        radius_factor: 0.05,
        light_paths: Some(16 * w * h),
        ..settings_of(file)
    };
    let mut pixels = vec![Rgb::ZERO; (w * h) as usize];
    for a in ALGORITHMS {
        let mut sum = 0.0f64;
        for i in 0..2 {
            render_iteration(&scene, a, &settings, i, &mut pixels);
            for (j, p) in pixels.iter().enumerate() {
                assert!(
                    p.is_finite() && p.min_element() >= 0.0,
                    "{rel} {a:?}: pixel {j} is {p}"
                );
                sum += (p.x + p.y + p.z) as f64;
            }
        }
        assert!(sum > 0.0, "{rel} {a:?}: black image");
    }
}

#[test]
fn cbox_renders_with_every_algorithm() {
    every_algorithm_renders("scenes/cbox/cbox.xml", CBOX_TINY);
}

#[test]
fn spaceship_renders_with_every_algorithm() {
    every_algorithm_renders("scenes/spaceship/spaceship.xml", SPACESHIP_TINY);
}

// ---------------------------------------------------------------- pt vs vcm

/// Path tracing and bidirectional path tracing against VCM on a scene file, with the
/// command line's default options: only area lights, so path tracing samples every path
/// VCM does, and all three converge to the same image. Image means and 8 x 8 block means
/// within 5 standard errors (from the spread of the per-iteration estimates) + 1 % of the
/// larger mean.
fn pt_agrees_with_vcm(
    rel: &'static str,
    (w, h): (u32, u32),
    pt_iterations: usize,
    vcm_iterations: usize,
) {
    let Some(file) = loaded(rel) else { return };
    assert!(
        file.lights.iter().all(|l| !l.is_delta()),
        "{rel}: a delta light (path tracing could miss its caustics)"
    );
    let scene = scene_of(file, w, h);
    let settings = settings_of(file);
    assert_eq!(settings.radius_mode, weld::transport::RadiusMode::Camera);
    let pt = render_stats(&scene, Algorithm::PathTracing, &settings, pt_iterations);
    let bpt = render_stats(&scene, Algorithm::Bpt, &settings, vcm_iterations);
    let vcm = render_stats(&scene, Algorithm::Vcm, &settings, vcm_iterations);
    println!(
        "{rel}: pt {} +- {}, bpt {} +- {}, vcm {} +- {}",
        pt.mean, pt.mean_se, bpt.mean, bpt.mean_se, vcm.mean, vcm.mean_se
    );
    assert!(pt.mean > 0.0 && vcm.mean > 0.0);
    for (label, other) in [("vcm", &vcm), ("bpt", &bpt)] {
        let label = format!("{rel} pt vs {label}");
        assert_means_agree(&label, &pt, other, 5.0, 0.01);
        let n = assert_blocks_agree(&label, &pt, other, 5.0, 0.01, None);
        assert_eq!(n, ((w as usize) / BLOCK) * ((h as usize) / BLOCK));
    }
}

#[test]
fn cbox_pt_agrees_with_vcm() {
    pt_agrees_with_vcm("scenes/cbox/cbox.xml", CBOX_RES, 128, 48);
}

#[test]
fn spaceship_pt_agrees_with_vcm() {
    pt_agrees_with_vcm("scenes/spaceship/spaceship.xml", SPACESHIP_RES, 128, 48);
}
