//! The memory-efficient single-stage VCM [tech. rep. 6.2] in scenes with participating
//! media: it keeps medium photons (with their merging sums, kind and continuation) from
//! one iteration to the next, converges to the two-stage variant's image (block and image
//! means within 5 standard errors plus the allowance of `tests/modes.rs` for merging bias),
//! is deterministic across thread counts, and a render split into parts (which re-traces
//! the previous iteration's light pass at every part's start) merges to the whole
//! render's bits.

mod support;

use support::*;
use weld::scene::{Scene, SceneKind};
use weld::transport::{Algorithm, Settings};

fn scene(name: &str, size: u32) -> Scene {
    media_scene(name, size)
}

fn settings(memory_efficient: bool) -> Settings {
    Settings {
        max_path_length: 10,
        memory_efficient,
        ..Settings::defaults_for(SceneKind::File)
    }
}

/// vcm and bpm, memory-efficient against two-stage, on one media scene.
fn assert_variants_agree(name: &str, iterations: usize) {
    let s = scene(name, 32);
    assert!(s.has_media(), "{name}: no media loaded");
    let two_stage = render_stats(&s, Algorithm::Vcm, &settings(false), iterations);
    let single = render_stats(&s, Algorithm::Vcm, &settings(true), iterations);
    assert!(
        single.mean > 0.0 && single.mean.is_finite(),
        "{name}: {}",
        single.mean
    );
    let label = format!("{name}: vcm memory-efficient vs two-stage");
    assert_means_agree(&label, &single, &two_stage, 5.0, 0.01);
    assert_blocks_agree(&label, &single, &two_stage, 5.0, 0.03, None);
    // Merging alone (surface and medium photons of the previous iteration).
    let n = 32 * 32;
    let bpm = |memory_efficient: bool| Settings {
        light_paths: (!memory_efficient).then_some(n),
        ..settings(memory_efficient)
    };
    let a = render_stats(&s, Algorithm::Bpm, &bpm(false), iterations);
    let b = render_stats(&s, Algorithm::Bpm, &bpm(true), iterations);
    let label = format!("{name}: bpm memory-efficient vs two-stage");
    assert_means_agree(&label, &b, &a, 5.0, 0.02);
    assert_blocks_agree(&label, &b, &a, 5.0, 0.05, None);
}

#[test]
fn memory_efficient_vcm_agrees_in_the_fog_box() {
    assert_variants_agree("fog_box.xml", 96);
}

#[test]
fn memory_efficient_vcm_agrees_in_the_glass_holding_a_liquid() {
    assert_variants_agree("glass_liquid.xml", 96);
}

#[test]
fn memory_efficient_vcm_agrees_with_the_camera_in_fog() {
    assert_variants_agree("camera_in_fog.xml", 96);
}

#[test]
#[ignore = "slow tier: the heterogeneous cloud, 96 iterations of four renders"]
fn memory_efficient_vcm_agrees_in_the_cloud() {
    assert_variants_agree("cloud.xml", 96);
}

#[test]
fn memory_efficient_media_render_is_deterministic_across_threads() {
    let s = scene("fog_box.xml", 24);
    let st = settings(true);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| render(&s, Algorithm::Vcm, &st, 3)).image
    };
    let one = run(1);
    assert!(one.data.iter().all(|v| v.is_finite()));
    assert_eq!(one.data, run(2).data);
}

#[test]
fn memory_efficient_media_parts_merge_to_the_whole_render() {
    let d = TempDir::new("me-media-parts");
    let file = media_scene_path("fog_box.xml");
    let file = file.to_str().unwrap();
    let base = [
        "render",
        file,
        "-r",
        "24x24",
        "-a",
        "vcm",
        "--memory-efficient",
        "-i",
        "5",
    ];
    let mut whole = base.to_vec();
    whole.extend(["-o", "whole.exr"]);
    ok(&d, &whole);
    let mut states = Vec::new();
    for k in 0..3 {
        let part = format!("{k}/3");
        let out = format!("part{k}.exr");
        let mut args = base.to_vec();
        args.extend(["--part", &part, "-o", &out]);
        ok(&d, &args);
        states.push(format!("{out}.state"));
    }
    let mut merge: Vec<&str> = vec!["merge"];
    merge.extend(states.iter().map(String::as_str));
    merge.extend(["-o", "merged.exr"]);
    ok(&d, &merge);
    let read = |n: &str| std::fs::read(d.path().join(n)).unwrap();
    assert_eq!(read("merged.exr"), read("whole.exr"));
}
