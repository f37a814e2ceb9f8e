//! Mitsuba 3's `thinlens` sensor and analytic shapes in scene files: how the loader
//! reads them, and renders that must agree (pt, bpt and vcm block by block on a
//! defocused scene; a thin lens of aperture 0 bit for bit with the perspective camera,
//! a tiny one within the noise).
//!
//! Tolerance of the agreement tests: 5 standard errors of the 8 x 8 block means (from
//! the spread of the per-iteration estimates) plus 1 % of the image mean.

mod support;

use std::path::{Path, PathBuf};

use support::*;
use weld::math::Rgb;
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mitsuba36")
        .join(name)
}

fn options(defines: &[(&str, &str)]) -> FileOptions {
    FileOptions {
        quiet: true,
        defines: defines
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect(),
        ..Default::default()
    }
}

fn scene_of(file: SceneFile) -> Scene {
    let s = file.settings();
    file.into_scene(
        "test".into(),
        CameraSettings {
            width: s.width,
            height: s.height,
            projection: s.projection,
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The defocused scene with `$aperture` and `$focus` set.
fn defocus(aperture: &str, focus: &str) -> Scene {
    let path = data("camera/defocus.xml");
    let opts = options(&[("aperture", aperture), ("focus", focus)]);
    scene_of(mitsuba::load(&path, &opts).unwrap_or_else(|e| panic!("{e}")))
}

/// The defocused scene's text with the sensor turned into a perspective one.
fn perspective_text() -> String {
    let text = std::fs::read_to_string(data("camera/defocus.xml")).unwrap();
    let text = text.replace("type=\"thinlens\"", "type=\"perspective\"");
    let mut out = String::new();
    for line in text.lines() {
        if !line.contains("aperture_radius") && !line.contains("focus_distance") {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

fn perspective() -> Scene {
    let path = data("camera/perspective.xml");
    scene_of(mitsuba::load_str(&perspective_text(), &path, &options(&[])).unwrap())
}

fn load_err(body: &str) -> String {
    let text = format!("<scene version=\"3.0.0\">{body}<emitter type=\"constant\"/></scene>");
    match mitsuba::load_str(&text, Path::new("inline.xml"), &options(&[])) {
        Ok(_) => panic!("loaded: {body}"),
        Err(e) => e.to_string(),
    }
}

fn settings() -> Settings {
    Settings {
        radius_factor: 0.01,
        ..Settings::default()
    }
}

// ---------------------------------------------------------------- thin lens: loader

#[test]
fn thinlens_reads_its_lens() {
    let s = defocus("0.3", "4");
    let lens = s.camera.lens.expect("a thin lens");
    assert_eq!(lens.radius, 0.3);
    assert_eq!(lens.focus_distance, 4.0);
    let p = perspective();
    assert!(p.camera.lens.is_none());
    // Aperture 0 is the pinhole.
    assert!(defocus("0", "4").camera.lens.is_none());
}

#[test]
fn thinlens_refuses_bad_parameters() {
    let sensor = |params: &str, transform: &str| {
        format!(
            "<sensor type=\"thinlens\">{params}<transform name=\"to_world\">{transform}</transform></sensor>"
        )
    };
    let e = load_err(&sensor("", ""));
    assert!(e.contains("aperture_radius"), "{e}");
    let e = load_err(&sensor(
        "<float name=\"aperture_radius\" value=\"-1\"/>",
        "",
    ));
    assert!(e.contains("aperture_radius"), "{e}");
    let e = load_err(&sensor(
        "<float name=\"aperture_radius\" value=\"0.1\"/><float name=\"focus_distance\" value=\"0\"/>",
        "",
    ));
    assert!(e.contains("focus_distance"), "{e}");
    let e = load_err(&sensor(
        "<float name=\"aperture_radius\" value=\"0.1\"/>",
        "<scale value=\"2\"/>",
    ));
    assert!(e.contains("scale"), "{e}");
    // The telecentric lens stays refused.
    let e = load_err(
        "<sensor type=\"telecentric\"><float name=\"aperture_radius\" value=\"0.1\"/></sensor>",
    );
    assert!(e.contains("telecentric"), "{e}");
}

// ---------------------------------------------------------------- thin lens: renders

#[test]
fn thinlens_with_aperture_zero_renders_as_perspective_bit_for_bit() {
    let (a, b) = (defocus("0", "4"), perspective());
    for algorithm in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        let n = (a.camera.width * a.camera.height) as usize;
        let (mut pa, mut pb) = (vec![Rgb::ZERO; n], vec![Rgb::ZERO; n]);
        for i in 0..2 {
            render_iteration(&a, algorithm, &settings(), i, &mut pa);
            render_iteration(&b, algorithm, &settings(), i, &mut pb);
            let bits = |p: &[Rgb]| -> Vec<[u32; 3]> {
                p.iter()
                    .map(|c| [c.x.to_bits(), c.y.to_bits(), c.z.to_bits()])
                    .collect()
            };
            assert!(bits(&pa) == bits(&pb), "{algorithm:?} iteration {i}");
        }
    }
}

#[test]
fn thinlens_with_a_tiny_aperture_agrees_with_perspective() {
    let (a, b) = (defocus("1e-4", "4"), perspective());
    assert!(a.camera.lens.is_some());
    for algorithm in [Algorithm::Bpt, Algorithm::Vcm] {
        let sa = render_stats(&a, algorithm, &settings(), 48);
        let sb = render_stats(&b, algorithm, &settings(), 48);
        assert_blocks_agree(
            &format!("{algorithm:?} tiny lens vs pinhole"),
            &sa,
            &sb,
            5.0,
            0.01,
            None,
        );
    }
}

#[test]
fn pt_bpt_and_vcm_agree_through_a_thin_lens() {
    let s = defocus("0.3", "4");
    let pt = render_stats(&s, Algorithm::PathTracing, &settings(), 96);
    let bpt = render_stats(&s, Algorithm::Bpt, &settings(), 64);
    let vcm = render_stats(&s, Algorithm::Vcm, &settings(), 64);
    assert_blocks_agree("thin lens pt vs bpt", &pt, &bpt, 5.0, 0.01, None);
    assert_blocks_agree("thin lens pt vs vcm", &pt, &vcm, 5.0, 0.01, None);
    assert_blocks_agree("thin lens bpt vs vcm", &bpt, &vcm, 5.0, 0.01, None);
    // Light tracing alone (every light vertex connected to a lens point) too.
    let lt = render_stats(&s, Algorithm::LightTracing, &settings(), 64);
    assert_blocks_agree("thin lens pt vs light tracing", &pt, &lt, 5.0, 0.01, None);
}

#[test]
fn a_wide_aperture_blurs_what_is_out_of_focus() {
    // The lens is used: focused far behind the scene with a wide aperture, the image
    // differs from the pinhole's by far more than the noise somewhere.
    let blurred = render_stats(
        &defocus("0.4", "40"),
        Algorithm::PathTracing,
        &settings(),
        64,
    );
    let sharp = render_stats(&perspective(), Algorithm::PathTracing, &settings(), 64);
    let worst = (0..blurred.block_mean.len())
        .map(|i| {
            let se = (blurred.block_se[i].powi(2) + sharp.block_se[i].powi(2)).sqrt();
            (blurred.block_mean[i] - sharp.block_mean[i]).abs() / se.max(1e-12)
        })
        .fold(0.0f64, f64::max);
    assert!(
        worst > 10.0,
        "largest block difference {worst} standard errors"
    );
}
