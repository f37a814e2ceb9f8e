//! The anisotropic scene (tests/data/mitsuba36/bsdf_plugins/anisotropic.xml: a brushed
//! conductor floor, an anisotropic Beckmann conductor sphere and an anisotropic rough
//! glass sphere) rendered by Weld's `pt` matches Mitsuba 3's `path`: the image mean and
//! the 8 x 8 block means (channel average) agree with Mitsuba's reference
//! within 5 standard errors (Weld's, from the spread of its iterations, and the
//! reference's, Weld's scaled to the reference's sample count) plus 1 % of the image mean
//! (2 % per block).
//!
//! The reference (tests/data/mitsuba36/bsdf_plugins/anisotropic_ref.pfm, 64 x 64, linear
//! RGB, 16384 samples per pixel) is the mean of two independent halves of 8192 samples
//! (seeds 0 and 1) rendered with Mitsuba 3.9.1's `scalar_rgb` variant, one thread:
//!
//! ```text
//! cd tests/data/mitsuba36/bsdf_plugins
//! for s in 0 1; do /work/mitsuba-venv/bin/python ../../../../tools/mitsuba_render.py \
//!   --spp 8192 --seed $s --suffix mitsuba-s$s /tmp/aniso_ref anisotropic.xml; done
//! /work/mitsuba-venv/bin/python -c "import numpy as n, sys; sys.path.insert(0, '../../../../tools'); \
//!   import compare_mitsuba_media as c, mitsuba_render as r; \
//!   r.write_pfm('anisotropic_ref.pfm', (c.read_pfm('/tmp/aniso_ref/anisotropic-mitsuba-s0.pfm') \
//!   + c.read_pfm('/tmp/aniso_ref/anisotropic-mitsuba-s1.pfm')) / 2)"
//! ```
//!
//! This test needs no Mitsuba.

mod support;

use std::path::Path;

use support::*;
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::{CameraSettings, SceneKind};
use weld::transport::{Algorithm, Settings};

/// Samples per pixel of the reference.
const REFERENCE_SPP: f64 = 16384.0;

#[test]
fn anisotropic_scene_matches_mitsuba() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mitsuba36/bsdf_plugins/anisotropic.xml");
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let fs = mitsuba::settings(&path, &opts).unwrap_or_else(|e| panic!("{e}"));
    let scene = mitsuba::load(&path, &opts)
        .and_then(|f| {
            f.into_scene(
                "anisotropic".into(),
                CameraSettings {
                    width: fs.width,
                    height: fs.height,
                    projection: fs.projection,
                },
            )
        })
        .unwrap_or_else(|e| panic!("{e}"));
    let settings = Settings {
        max_path_length: fs.max_path_length,
        ..Settings::defaults_for(SceneKind::File)
    };
    let reference = reference("mitsuba36/bsdf_plugins/anisotropic_ref.pfm");
    assert_eq!((reference.width, reference.height), (64, 64));
    let iterations = 384;
    let weld = render_stats(&scene, Algorithm::PathTracing, &settings, iterations);
    let ref_scale = (iterations as f64 / REFERENCE_SPP).sqrt();
    let mean = image_mean(&reference);
    let se = weld.mean_se * (1.0 + ref_scale * ref_scale).sqrt();
    let tol = 5.0 * se + 0.01 * mean;
    assert!(
        (weld.mean - mean).abs() <= tol,
        "image mean: Weld {} vs Mitsuba {mean} (tolerance {tol})",
        weld.mean
    );
    for (k, (w, r)) in weld
        .block_mean
        .iter()
        .zip(block_means(&reference))
        .enumerate()
    {
        let se = weld.block_se[k] * (1.0 + ref_scale * ref_scale).sqrt();
        let tol = 5.0 * se + 0.02 * mean;
        assert!(
            (w - r).abs() <= tol,
            "block {k}: Weld {w} +- {} vs Mitsuba {r} (tolerance {tol})",
            weld.block_se[k]
        );
    }
}
