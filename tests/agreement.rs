//! Agreement between algorithms and with reference images rendered elsewhere.
//!
//! Tolerances come from the measured noise: the standard error of block (8 x 8 pixel)
//! and image means, estimated from the spread of the per-iteration estimates, times 5,
//! plus a small relative allowance for the bias of merging (consistent, not unbiased)
//! and for fireflies the spread of few iterations underestimates.

mod support;

use support::*;
use weld::bsdf::Bsdf;
use weld::camera::Projection;
use weld::image_io::rel_mse;
use weld::math::Vec2;
use weld::transport::{Algorithm, Settings};

const RES: u32 = 64;

fn stats(name: &str, a: Algorithm, iterations: usize) -> Stats {
    let scene = build(name, RES, RES, Projection::Perspective);
    // At this small resolution a pixel spans about 0.04 scene units: a merging radius of
    // 0.01 scene radii (0.018) stays below it and keeps the merged caustics seen through
    // the spheres from dominating the noise. Progressive photon mapping merges once,
    // unweighted, and bidirectional photon mapping has no other technique for directly lit
    // glossy surfaces: both get sixteen light sub-paths per pixel.
    let settings = match a {
        Algorithm::Ppm | Algorithm::Bpm => Settings {
            light_paths: Some(16 * RES * RES),
            radius_factor: 0.01,
            ..Settings::default()
        },
        _ => Settings {
            radius_factor: 0.01,
            ..Settings::default()
        },
    };
    render_stats(&scene, a, &settings, iterations)
}

/// Blocks whose every pixel sees a non-specular, non-emitting surface first: the region
/// light tracing can render.
fn lt_mask(name: &str) -> Vec<bool> {
    let scene = build(name, RES, RES, Projection::Perspective);
    let n = (RES as usize) / BLOCK;
    let mut mask = vec![true; n * n];
    for y in 0..RES {
        for x in 0..RES {
            for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)] {
                let ray = scene
                    .camera
                    .generate_ray(Vec2::new(x as f32 + dx, y as f32 + dy));
                let ok = scene.intersect(&ray).is_some_and(|h| {
                    h.light.is_none()
                        && Bsdf::new(
                            &scene.materials[h.material as usize],
                            ray.dir,
                            h.point.normal,
                            weld::bsdf::Transport::Radiance,
                        )
                        .is_some_and(|b| b.delta_probability() == 0.0)
                });
                if !ok {
                    mask[(y as usize / BLOCK) * n + x as usize / BLOCK] = false;
                }
            }
        }
    }
    mask
}

#[test]
#[ignore = "slow tier: four presets, three algorithms, 96 iterations each"]
fn bidirectional_algorithms_agree_on_every_preset() {
    for p in 0..4 {
        let name = format!("smallvcm-{p}");
        let vcm = stats(&name, Algorithm::Vcm, 96);
        let mask = lt_mask(&name);
        for a in [Algorithm::Bpm, Algorithm::Ppm] {
            let s = stats(&name, a, 32);
            assert_means_agree(&format!("{name} {a:?} vs vcm"), &s, &vcm, 5.0, 0.01);
            assert_blocks_agree(&format!("{name} {a:?} vs vcm"), &s, &vcm, 5.0, 0.03, None);
        }
        // Without merging, paths from a delta light through a specular vertex to a diffuse
        // one seen through another specular vertex (L S+ D S+ E) cannot be sampled: with the
        // sun and the point light, bidirectional path tracing is compared where the camera
        // sees diffuse surfaces directly.
        let bpt = stats(&name, Algorithm::Bpt, 96);
        let delta_light = p == 0 || p == 2;
        assert_blocks_agree(
            &format!("{name} bpt vs vcm"),
            &bpt,
            &vcm,
            5.0,
            0.03,
            delta_light.then_some(&mask[..]),
        );
        if !delta_light {
            assert_means_agree(&format!("{name} bpt vs vcm"), &bpt, &vcm, 5.0, 0.01);
        }
        let lt = stats(&name, Algorithm::LightTracing, 96);
        let n = assert_blocks_agree(
            &format!("{name} lt vs vcm"),
            &lt,
            &vcm,
            5.0,
            0.03,
            Some(&mask),
        );
        assert!(
            n >= 16,
            "{name}: only {n} blocks where light tracing can be compared"
        );
    }
}

#[test]
fn path_tracing_agrees_where_it_can_sample_every_path() {
    // Path tracing cannot sample caustics of delta lights (LS+DE paths), so presets 0 and 2
    // are compared on boxes without specular spheres.
    for name in [
        "smallvcm-1",
        "smallvcm-3",
        "cornell:light-sun",
        "cornell:light-point",
        "cornell:light-background+glossy-floor",
    ] {
        let pt = stats(name, Algorithm::PathTracing, 128);
        let vcm = stats(name, Algorithm::Vcm, 48);
        assert_means_agree(&format!("{name} pt vs vcm"), &pt, &vcm, 5.0, 0.01);
        assert_blocks_agree(&format!("{name} pt vs vcm"), &pt, &vcm, 5.0, 0.03, None);
    }
}

#[test]
fn vcm_matches_the_reference_renders() {
    // References: the reference implementation's VCM (256 iterations at 512 x 512, range
    // search corrected), block-averaged to 128 x 128.
    for (name, file) in [
        ("smallvcm-1", "smallvcm-1-vcm-128.pfm"),
        ("smallvcm-2", "smallvcm-2-vcm-128.pfm"),
    ] {
        let scene = build(name, 128, 128, Projection::Perspective);
        let s = render_stats(&scene, Algorithm::Vcm, &Settings::default(), 24);
        let reference = reference(file);
        let rm = image_mean(&reference);
        assert!(
            (s.mean - rm).abs() <= 0.01 * rm,
            "{name}: mean {} vs reference {rm}",
            s.mean
        );
        let rb = block_means(&reference);
        for (i, (m, se)) in s.block_mean.iter().zip(&s.block_se).enumerate() {
            let tol = 5.0 * se + 0.03 * rm;
            assert!(
                (m - rb[i]).abs() <= tol,
                "{name}: block {i}: {m} +- {se} vs reference {}",
                rb[i]
            );
        }
    }
}

#[test]
#[ignore = "slow tier: convergence over 256 iterations of path tracing"]
fn path_tracing_and_vcm_converge_to_the_mitsuba_reference() {
    // Mitsuba 3, 8192 spp at 512 x 512, block-averaged to 128 x 128.
    let reference = reference("cornell-mitsuba.pfm").downsample(4).unwrap();
    let rm = image_mean(&reference);
    let scene = build(
        "cornell:light-ceiling+small-mirror+small-glass",
        128,
        128,
        Projection::Perspective,
    );
    let settings = Settings::default();
    let pt_short = render_stats(&scene, Algorithm::PathTracing, &settings, 16);
    let pt = render_stats(&scene, Algorithm::PathTracing, &settings, 256);
    assert!(
        (pt.mean - rm).abs() <= 0.01 * rm,
        "pt mean {} vs Mitsuba {rm}",
        pt.mean
    );
    let e_short = rel_mse(&pt_short.image, &reference).unwrap();
    let e_long = rel_mse(&pt.image, &reference).unwrap();
    assert!(
        e_long < 0.5 * e_short,
        "relMSE must fall with iterations: {e_short} -> {e_long}"
    );
    let vcm = render_stats(&scene, Algorithm::Vcm, &settings, 32);
    assert!(
        (vcm.mean - rm).abs() <= 0.01 * rm,
        "vcm mean {} vs Mitsuba {rm}",
        vcm.mean
    );
    let rb = block_means(&reference);
    for (i, (m, se)) in vcm.block_mean.iter().zip(&vcm.block_se).enumerate() {
        let tol = 5.0 * se + 0.03 * rm;
        assert!(
            (m - rb[i]).abs() <= tol,
            "vcm block {i}: {m} +- {se} vs Mitsuba {}",
            rb[i]
        );
    }
}

#[test]
fn orthographic_camera_gives_the_same_mean_with_pt_and_vcm() {
    let scene = build("cornell", RES, RES, Projection::Orthographic);
    let pt = render_stats(&scene, Algorithm::PathTracing, &Settings::default(), 128);
    let vcm = render_stats(&scene, Algorithm::Vcm, &Settings::default(), 48);
    assert_means_agree("orthographic pt vs vcm", &pt, &vcm, 5.0, 0.01);
    assert_blocks_agree("orthographic pt vs vcm", &pt, &vcm, 5.0, 0.03, None);
}

#[test]
fn ppm_handles_mixed_materials_without_switching_algorithm() {
    // Walls that mix a diffuse and a mirror part: progressive photon mapping merges with the
    // diffuse part and follows the mirror part; it must agree with VCM.
    let mut scene = build(
        "cornell:light-ceiling+small-glass",
        RES,
        RES,
        Projection::Perspective,
    );
    scene.materials[0] = weld::bsdf::Material {
        mirror: weld::math::Rgb::splat(0.4),
        ..weld::bsdf::Material::lambert(weld::math::Rgb::splat(0.45))
    };
    let s = Settings {
        radius_factor: 0.01,
        ..Settings::default()
    };
    let vcm = render_stats(&scene, Algorithm::Vcm, &s, 96);
    let ppm = render_stats(
        &scene,
        Algorithm::Ppm,
        &Settings {
            light_paths: Some(16 * RES * RES),
            ..s.clone()
        },
        32,
    );
    assert_means_agree("mixed materials ppm vs vcm", &ppm, &vcm, 5.0, 0.01);
    assert_blocks_agree("mixed materials ppm vs vcm", &ppm, &vcm, 5.0, 0.03, None);
}
