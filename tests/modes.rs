//! The per-pixel merging radius and the memory-efficient single-stage VCM converge to the
//! same image as the default two-stage VCM with one global radius (block and image means
//! within noise-derived tolerances: 5 standard errors plus a 3 % allowance for the
//! different merging bias of different radii).

mod support;

use support::*;
use weld::camera::Projection;
use weld::transport::{Algorithm, RadiusMode, Settings};

const RES: u32 = 64;

fn settings(mode: RadiusMode, memory_efficient: bool) -> Settings {
    Settings {
        radius_factor: 0.01,
        radius_mode: mode,
        memory_efficient,
        ..Settings::default()
    }
}

fn check(name: &str) {
    let scene = build(name, RES, RES, Projection::Perspective);
    let reference = render_stats(
        &scene,
        Algorithm::Vcm,
        &settings(RadiusMode::Scene, false),
        96,
    );
    for (label, s) in [
        ("pixel radius", settings(RadiusMode::Pixel, false)),
        ("memory-efficient", settings(RadiusMode::Scene, true)),
        (
            "memory-efficient + pixel radius",
            settings(RadiusMode::Pixel, true),
        ),
    ] {
        let st = render_stats(&scene, Algorithm::Vcm, &s, 96);
        assert_means_agree(&format!("{name} {label}"), &st, &reference, 5.0, 0.01);
        assert_blocks_agree(&format!("{name} {label}"), &st, &reference, 5.0, 0.03, None);
    }
    // Bidirectional photon mapping exercises merging alone.
    let bpm = |s: &Settings| {
        render_stats(
            &scene,
            Algorithm::Bpm,
            &Settings {
                light_paths: if s.memory_efficient {
                    None
                } else {
                    Some(RES * RES)
                },
                ..s.clone()
            },
            96,
        )
    };
    let a = bpm(&settings(RadiusMode::Scene, false));
    let b = bpm(&settings(RadiusMode::Scene, true));
    assert_means_agree(&format!("{name} bpm memory-efficient"), &b, &a, 5.0, 0.02);
}

#[test]
fn modes_agree_on_smallvcm_1() {
    check("smallvcm-1");
}

#[test]
#[ignore = "slow tier: every radius mode against a reference, 96 iterations each"]
fn modes_agree_on_smallvcm_2() {
    check("smallvcm-2");
}

#[test]
fn memory_efficient_mode_is_deterministic() {
    // Two renders of two iterations (the second merges with the first's light vertices)
    // give identical images whatever the thread count.
    let scene = build("smallvcm-0", 32, 24, Projection::Perspective);
    let s = settings(RadiusMode::Pixel, true);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| render(&scene, Algorithm::Vcm, &s, 2)).image
    };
    assert_eq!(run(1).data, run(2).data);
}
