//! Agreement of `pt`, `bpt` and `vcm` on a scene with many lights of very different size
//! and power (`tests/data/veach-mis.xml`, after Veach's MIS figure), block by block, with
//! the light BVH, the other samplers and both roulettes. Tolerances as in
//! `tests/agreement.rs`: 5 standard errors of the block means, estimated from the spread
//! of the per-iteration estimates, plus 3 % of the image mean for merging's bias and for
//! fireflies few iterations underestimate.

mod support;

use support::*;
use weld::light::{EmissionSamplerKind, LightSamplerKind};
use weld::scene::{CameraSettings, SceneSpec};
use weld::transport::{Algorithm, Roulette, Settings};

fn stats(a: Algorithm, settings: &Settings, iterations: usize) -> Stats {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/veach-mis.xml");
    let scene = SceneSpec::parse(path.to_str().unwrap())
        .unwrap()
        .build(CameraSettings {
            width: 64,
            height: 40,
            projection: weld::camera::Projection::Perspective,
        })
        .unwrap();
    render_stats(&scene, a, settings, iterations)
}

fn settings(sampler: LightSamplerKind, roulette: Roulette) -> Settings {
    Settings {
        max_path_length: 6,
        light_sampler: sampler,
        roulette,
        ..Settings::default()
    }
}

#[test]
fn pt_bpt_and_vcm_agree_on_many_lights_with_the_light_bvh() {
    let s = settings(LightSamplerKind::Bvh, Roulette::SmallVcm);
    let pt = stats(Algorithm::PathTracing, &s, 256);
    for a in [Algorithm::Bpt, Algorithm::Vcm] {
        let x = stats(a, &s, 96);
        assert_means_agree(&format!("{a:?} vs pt"), &x, &pt, 5.0, 0.01);
        assert_blocks_agree(&format!("{a:?} vs pt"), &x, &pt, 5.0, 0.03, None);
    }
}

#[test]
fn samplers_and_roulettes_agree_on_many_lights() {
    let reference = stats(
        Algorithm::PathTracing,
        &settings(LightSamplerKind::Bvh, Roulette::SmallVcm),
        256,
    );
    let throughput = Roulette::Throughput { start: 2 };
    for (a, sampler, roulette, emission) in [
        (
            Algorithm::PathTracing,
            LightSamplerKind::Power,
            throughput,
            EmissionSamplerKind::Power,
        ),
        (
            Algorithm::PathTracing,
            LightSamplerKind::Uniform,
            Roulette::SmallVcm,
            EmissionSamplerKind::Power,
        ),
        (
            Algorithm::Bpt,
            LightSamplerKind::Bvh,
            throughput,
            EmissionSamplerKind::Uniform,
        ),
        (
            Algorithm::Vcm,
            LightSamplerKind::Uniform,
            throughput,
            EmissionSamplerKind::Power,
        ),
    ] {
        let s = Settings {
            emission_sampler: emission,
            ..settings(sampler, roulette)
        };
        let x = stats(a, &s, 96);
        let label = format!("{a:?} {sampler:?} {roulette:?} {emission:?} vs pt bvh");
        assert_means_agree(&label, &x, &reference, 5.0, 0.01);
        assert_blocks_agree(&label, &x, &reference, 5.0, 0.03, None);
    }
}
