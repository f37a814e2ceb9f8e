//! The media scene files of tests/data/media/ rendered: `pt`, `bpt` and `vcm` agree
//! image-wide and in 8 x 8 block means within 5 standard errors plus 1 % on the fog box
//! (a `null` boundary), the glass holding a scattering liquid (volumetric caustics), the
//! heterogeneous cloud (a `.vol` grid), the camera inside fog and the nested media, and
//! `lt`, `bpm` and `ppm` where they apply; the Beer-Lambert slab renders its analytic
//! transmittance; every image is finite.

mod support;

use support::*;
use weld::scene::{Scene, SceneKind};
use weld::transport::{Algorithm, Settings};

fn scene(name: &str, size: u32) -> Scene {
    media_scene(name, size)
}

fn settings() -> Settings {
    Settings {
        max_path_length: 10,
        ..Settings::defaults_for(SceneKind::File)
    }
}

fn assert_agree(name: &str, iterations: usize) {
    let s = scene(name, 32);
    assert!(s.has_media(), "{name}: no media loaded");
    let st = settings();
    let pt = render_stats(&s, Algorithm::PathTracing, &st, iterations);
    assert!(
        pt.mean > 0.0 && pt.mean.is_finite(),
        "{name}: pt mean {}",
        pt.mean
    );
    for algo in [Algorithm::Bpt, Algorithm::Vcm] {
        let other = render_stats(&s, algo, &st, iterations);
        assert!(
            other.image.data.iter().all(|p| p.is_finite()),
            "{name}: {} not finite",
            algo.name()
        );
        let label = format!("{name}: pt vs {}", algo.name());
        assert_means_agree(&label, &pt, &other, 5.0, 0.01);
        assert_blocks_agree(&label, &pt, &other, 5.0, 0.01, None);
    }
}

/// Light tracing and bidirectional photon mapping (scenes whose surfaces are all
/// diffuse: light tracing sees no specular surface), and progressive photon mapping
/// (consistent, not unbiased: its radius's blur within 3 %), agree with `pt` too.
#[test]
fn light_tracing_and_photon_mapping_agree_in_fog() {
    for name in ["fog_box.xml", "camera_in_fog.xml", "cloud.xml"] {
        let s = scene(name, 32);
        // Light tracing renders no directly visible emitter: paths of two segments or
        // more for all.
        let st = Settings {
            min_path_length: 2,
            ..settings()
        };
        let pt = render_stats(&s, Algorithm::PathTracing, &st, 64);
        for (algo, rel) in [
            (Algorithm::LightTracing, 0.01),
            (Algorithm::Bpm, 0.01),
            (Algorithm::Ppm, 0.03),
        ] {
            let other = render_stats(&s, algo, &st, 64);
            let label = format!("{name}: pt vs {}", algo.name());
            assert_means_agree(&label, &pt, &other, 5.0, rel);
            assert_blocks_agree(&label, &pt, &other, 5.0, rel, None);
        }
    }
}

#[test]
fn fog_box_agrees() {
    assert_agree("fog_box.xml", 64);
}

#[test]
fn glass_liquid_agrees() {
    assert_agree("glass_liquid.xml", 64);
}

#[test]
fn cloud_agrees() {
    assert_agree("cloud.xml", 64);
}

#[test]
fn camera_in_fog_agrees() {
    assert_agree("camera_in_fog.xml", 64);
}

#[test]
fn nested_media_agree() {
    assert_agree("nested.xml", 64);
}

/// The left half sees the emitter through 0.5 of absorber: exp(-sigma_t 0.5) per channel;
/// the right half sees it directly.
#[test]
fn beer_lambert_slab_is_analytic() {
    let s = scene("beer_lambert.xml", 32);
    let want = [0.7788f32, 0.6065, 0.3679];
    for algo in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        let st = render_stats(&s, algo, &settings(), 4);
        for y in 2..30 {
            for (x, expect) in [(4usize, want), (28, [1.0; 3])] {
                let p = st.image.get(x, y);
                for c in 0..3 {
                    assert!(
                        (p[c] - expect[c]).abs() < 2e-3,
                        "{}: pixel ({x}, {y}) channel {c}: {} vs {}",
                        algo.name(),
                        p[c],
                        expect[c]
                    );
                }
            }
        }
    }
}
