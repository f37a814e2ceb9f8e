//! The media scene files of tests/data/media/ rendered by Weld's `pt` and `vcm` match
//! Mitsuba 3's `volpath` (`volpathmis` for camera_in_fog.xml): per channel, the image
//! means and the 8 x 8 pixel block means agree with references rendered by Mitsuba within
//! 5 standard errors (Weld's, from the spread of its iterations, plus the references'
//! own, from their sample count) plus 1 % of the image mean (2 % per block).
//!
//! The references (tests/data/media/refs/NAME.pfm, linear RGB, 32768 samples per pixel)
//! were rendered with Mitsuba 3.9.1's `scalar_rgb` variant, one thread, as the mean of
//! two independent halves of 16384 samples (seeds 0 and 1), at each file's own film size
//! (48 x 48, beer_lambert.xml 32 x 32), from the repository root:
//!
//! ```text
//! python3 -m venv /work/mitsuba-venv && /work/mitsuba-venv/bin/pip install mitsuba numpy
//! cd tests/data/media
//! for seed in 0 1; do
//!   /work/mitsuba-venv/bin/python ../../../tools/mitsuba_render.py --spp 16384 \
//!     --seed $seed --suffix mitsuba-s$seed /tmp/mref fog_box.xml glass_liquid.xml cloud.xml \
//!     camera_in_fog.xml nested.xml beer_lambert.xml
//! done
//! cd ../../..
//! for s in fog_box glass_liquid cloud camera_in_fog nested beer_lambert; do
//!   for seed in 1 2 3 4; do
//!     weld render tests/data/media/$s.xml -a pt -i 1024 --seed $seed -o /tmp/mref/$s-weld-pt-s$seed.pfm
//!     weld render tests/data/media/$s.xml -a vcm -i 512 --seed $seed -o /tmp/mref/$s-weld-vcm-s$seed.pfm
//!   done
//! done
//! python3 tools/compare_mitsuba_media.py --write-refs tests/data/media/refs /tmp/mref \
//!   fog_box glass_liquid cloud camera_in_fog nested beer_lambert
//! ```
//!
//! The last command writes the references and compares the full-length Weld renders with
//! them (per channel, image means and 8 x 8 block means, in standard errors). This test
//! needs no Mitsuba: it renders shorter, at the same size, with the scene's `max_depth`.

mod support;

use std::path::{Path, PathBuf};

use support::*;
use weld::image_io::Image;
use weld::math::Rgb;
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::{CameraSettings, Scene, SceneKind};
use weld::transport::{Algorithm, Settings};

/// Samples per pixel of the references.
const REFERENCE_SPP: f64 = 32768.0;
/// Standard errors allowed.
const Z: f64 = 5.0;
/// Allowance relative to the image mean: for the image mean and per block.
const REL_MEAN: f64 = 0.01;
const REL_BLOCK: f64 = 0.02;

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/media")
        .join(name)
}

/// The scene at its film's size, and the settings its integrator asks for.
fn scene(name: &str) -> (Scene, Settings) {
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let fs = mitsuba::settings(&path(name), &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    let file = mitsuba::load(&path(name), &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    let scene = file
        .into_scene(
            name.into(),
            CameraSettings {
                width: fs.width,
                height: fs.height,
                projection: fs.projection,
            },
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let settings = Settings {
        max_path_length: fs.max_path_length,
        ..Settings::defaults_for(SceneKind::File)
    };
    (scene, settings)
}

/// Per channel: the means of the image and of its blocks (row-major), and for a render
/// their standard errors from the spread of the per-iteration values.
struct ChannelStats {
    mean: [f64; 3],
    mean_se: [f64; 3],
    blocks: Vec<[f64; 3]>,
    blocks_se: Vec<[f64; 3]>,
}

/// Index of pixel (x, y)'s block, or `None` for the pixels past the last whole block.
fn block_of(x: usize, y: usize, w: usize, h: usize) -> Option<usize> {
    let (bw, bh) = (w / BLOCK, h / BLOCK);
    (x / BLOCK < bw && y / BLOCK < bh).then(|| (y / BLOCK) * bw + x / BLOCK)
}

/// Image and block means of one image, per channel.
fn means(pixels: &[Rgb], w: usize, h: usize) -> ([f64; 3], Vec<[f64; 3]>) {
    let mut blocks = vec![[0.0f64; 3]; (w / BLOCK) * (h / BLOCK)];
    let mut mean = [0.0f64; 3];
    for (j, p) in pixels.iter().enumerate() {
        let b = block_of(j % w, j / w, w, h);
        for c in 0..3 {
            mean[c] += p[c] as f64 / (w * h) as f64;
            if let Some(b) = b {
                blocks[b][c] += p[c] as f64 / (BLOCK * BLOCK) as f64;
            }
        }
    }
    (mean, blocks)
}

fn render_channels(scene: &Scene, algo: Algorithm, st: &Settings, n: usize) -> ChannelStats {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let mut pixels = vec![Rgb::ZERO; w * h];
    let nb = (w / BLOCK) * (h / BLOCK);
    let (mut m1, mut m2) = ([0.0f64; 3], [0.0f64; 3]);
    let (mut b1, mut b2) = (vec![[0.0f64; 3]; nb], vec![[0.0f64; 3]; nb]);
    for i in 0..n {
        render_iteration(scene, algo, st, i as u32, &mut pixels);
        assert!(
            pixels.iter().all(|p| p.is_finite()),
            "{}: iteration {i} not finite",
            algo.name()
        );
        let (m, b) = means(&pixels, w, h);
        for c in 0..3 {
            m1[c] += m[c];
            m2[c] += m[c] * m[c];
            for k in 0..nb {
                b1[k][c] += b[k][c];
                b2[k][c] += b[k][c] * b[k][c];
            }
        }
    }
    let nf = n as f64;
    let mean = |s: f64| s / nf;
    let se = |s: f64, s2: f64| ((s2 / nf - (s / nf).powi(2)).max(0.0) / (nf - 1.0)).sqrt();
    ChannelStats {
        mean: m1.map(mean),
        mean_se: std::array::from_fn(|c| se(m1[c], m2[c])),
        blocks: b1.iter().map(|b| b.map(mean)).collect(),
        blocks_se: b1
            .iter()
            .zip(&b2)
            .map(|(s, s2)| std::array::from_fn(|c| se(s[c], s2[c])))
            .collect(),
    }
}

fn image_pixels(img: &Image) -> Vec<Rgb> {
    (0..img.height)
        .flat_map(|y| (0..img.width).map(move |x| img.get(x, y)))
        .collect()
}

/// Renders `name` with `algo` and checks it against its Mitsuba reference. The
/// reference's standard errors are Weld's path tracer's scaled to the reference's sample
/// count (`pt_se`, the same estimator's noise per sample): `None` when `algo` is `pt`.
fn check(
    name: &str,
    algo: Algorithm,
    iterations: usize,
    pt: Option<&ChannelStats>,
) -> ChannelStats {
    let (scene, st) = scene(name);
    assert!(scene.has_media(), "{name}: no media loaded");
    let stem = name.trim_end_matches(".xml");
    let refimg = reference(&format!("media/refs/{stem}.pfm"));
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    assert_eq!(
        (refimg.width, refimg.height),
        (w, h),
        "{name}: reference size"
    );
    let (ref_mean, ref_blocks) = means(&image_pixels(&refimg), w, h);
    let weld = render_channels(&scene, algo, &st, iterations);
    let pt = pt.unwrap_or(&weld);
    let ref_scale = (iterations as f64 / REFERENCE_SPP).sqrt();
    let label = format!("{name}: {} vs Mitsuba", algo.name());
    for c in 0..3 {
        let se_ref = pt.mean_se[c] * ref_scale;
        let d = (weld.mean[c] - ref_mean[c]).abs();
        let tol = Z * (weld.mean_se[c].powi(2) + se_ref.powi(2)).sqrt() + REL_MEAN * ref_mean[c];
        assert!(
            d <= tol,
            "{label}: channel {c} image mean {} +- {} vs {} (tolerance {tol})",
            weld.mean[c],
            weld.mean_se[c],
            ref_mean[c]
        );
        for (k, (wb, rb)) in weld.blocks.iter().zip(&ref_blocks).enumerate() {
            let se_ref = pt.blocks_se[k][c] * ref_scale;
            let d = (wb[c] - rb[c]).abs();
            let tol = Z * (weld.blocks_se[k][c].powi(2) + se_ref.powi(2)).sqrt()
                + REL_BLOCK * ref_mean[c];
            assert!(
                d <= tol,
                "{label}: channel {c} block {k} (column {}, row {}) {} +- {} vs {} (tolerance {tol})",
                k % (w / BLOCK),
                k / (w / BLOCK),
                wb[c],
                weld.blocks_se[k][c],
                rb[c]
            );
        }
    }
    weld
}

fn pt_and_vcm(name: &str, pt_iterations: usize, vcm_iterations: usize) {
    let pt = check(name, Algorithm::PathTracing, pt_iterations, None);
    check(name, Algorithm::Vcm, vcm_iterations, Some(&pt));
}

#[test]
fn fog_box_matches_mitsuba() {
    pt_and_vcm("fog_box.xml", 512, 96);
}

#[test]
fn glass_liquid_matches_mitsuba() {
    pt_and_vcm("glass_liquid.xml", 512, 96);
}

#[test]
fn cloud_matches_mitsuba() {
    pt_and_vcm("cloud.xml", 512, 96);
}

#[test]
fn camera_in_fog_matches_mitsuba() {
    pt_and_vcm("camera_in_fog.xml", 512, 96);
}

#[test]
fn nested_media_match_mitsuba() {
    pt_and_vcm("nested.xml", 512, 96);
}

#[test]
fn beer_lambert_matches_mitsuba() {
    pt_and_vcm("beer_lambert.xml", 64, 64);
}
