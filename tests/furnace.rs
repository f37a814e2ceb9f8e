//! White furnace: a closed box whose walls emit radiance L = 1 and reflect with albedo
//! a = 0.5. Every pixel converges to L (1 - a^k) / (1 - a) for paths of at most k
//! segments, with every algorithm (light tracing lacks the directly visible emission,
//! k = 1, and progressive photon mapping merges at the first vertex only).

mod support;

use support::*;
use weld::camera::Projection;
use weld::scene::cornell::{FURNACE_ALBEDO, FURNACE_RADIANCE};
use weld::transport::{Algorithm, Settings};

fn expected(algorithm: Algorithm, max_len: u32) -> f64 {
    let a = FURNACE_ALBEDO as f64;
    let l = FURNACE_RADIANCE as f64;
    let full = l * (1.0 - a.powi(max_len as i32)) / (1.0 - a);
    match algorithm {
        // no technique for the directly visible emission
        Algorithm::LightTracing => full - l,
        Algorithm::EyeLight => f64::NAN,
        _ => full,
    }
}

fn check(algorithm: Algorithm, projection: Projection, max_len: u32, iterations: usize) {
    let scene = build("furnace", 32, 32, projection);
    // Sixteen light sub-paths per pixel and a larger radius, so that merging finds
    // photons at this small resolution.
    let settings = Settings {
        max_path_length: max_len,
        light_paths: Some(16 * 32 * 32),
        radius_factor: 0.01,
        ..Settings::default()
    };
    let s = render_stats(&scene, algorithm, &settings, iterations);
    let want = expected(algorithm, max_len);
    // Noise-derived tolerance: 5 standard errors of the per-iteration image means; merging
    // adds a small bias near the box's edges, where the merging disc reaches the
    // neighbouring wall (about 3 % of the wall area lies within r of an edge here).
    let bias = if matches!(algorithm, Algorithm::Ppm | Algorithm::Bpm | Algorithm::Vcm) {
        0.015
    } else {
        0.0
    };
    let tol = 5.0 * s.mean_se + bias * want + 1e-6;
    assert!(
        (s.mean - want).abs() <= tol,
        "{algorithm:?} {projection:?}: furnace mean {} +- {} (want {want}, tolerance {tol})",
        s.mean,
        s.mean_se
    );
    // every block, too
    for (i, (m, se)) in s.block_mean.iter().zip(&s.block_se).enumerate() {
        let tol = 5.0 * se + 0.02 * want + bias * want;
        assert!(
            (m - want).abs() <= tol,
            "{algorithm:?}: block {i} mean {m} +- {se} (want {want})"
        );
    }
}

#[test]
fn furnace_path_tracing() {
    check(Algorithm::PathTracing, Projection::Perspective, 10, 64);
    check(Algorithm::PathTracing, Projection::Orthographic, 10, 64);
    check(Algorithm::PathTracing, Projection::Perspective, 3, 64);
}

#[test]
fn furnace_every_bidirectional_algorithm() {
    for a in [
        Algorithm::LightTracing,
        Algorithm::Ppm,
        Algorithm::Bpm,
        Algorithm::Bpt,
        Algorithm::Vcm,
    ] {
        check(a, Projection::Perspective, 10, 16);
    }
    check(Algorithm::Vcm, Projection::Orthographic, 10, 16);
    check(Algorithm::Bpt, Projection::Perspective, 4, 16);
}
