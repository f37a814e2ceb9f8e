//! Textured emitters as Mitsuba 3 renders them: an area emitter with a bitmap and a
//! checkerboard radiance, a spot light's projected `texture`, and the `projector`, on
//! small scenes (tests/data/mitsuba36/textured_emitters) where `pt`, `bpt` and `vcm`
//! agree block by block (5 standard errors plus 1 %), and where Weld's `pt` matches the
//! committed Mitsuba 3.9.1 reference of each scene (`NAME-mitsuba.pfm`, `scalar_rgb`,
//! 4096 samples per pixel, rendered with tools/mitsuba_render.py; never a dependency of
//! the tests) block by block within 5 standard errors of Weld's noise plus 3 % of the
//! block (the reference's own noise and the filters' difference at 32 x 32).

mod support;

use std::path::{Path, PathBuf};

use support::*;
use weld::light::Light;
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::{CameraSettings, Scene, SceneKind};
use weld::transport::{Algorithm, Settings};

const DIR: &str = "tests/data/mitsuba36/textured_emitters";

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(DIR).join(name)
}

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

/// The scene at its film's size, and the settings its integrator asks for.
fn scene(name: &str) -> (Scene, Settings) {
    let fs = mitsuba::settings(&path(name), &quiet()).unwrap_or_else(|e| panic!("{name}: {e}"));
    let file = mitsuba::load(&path(name), &quiet()).unwrap_or_else(|e| panic!("{name}: {e}"));
    let cam = CameraSettings {
        width: fs.width,
        height: fs.height,
        projection: fs.projection,
    };
    let scene = file
        .into_scene(name.into(), cam)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let settings = Settings {
        max_path_length: fs.max_path_length,
        ..Settings::defaults_for(SceneKind::File)
    };
    (scene, settings)
}

/// pt, bpt and vcm agree block by block on `name`.
fn agree(name: &str, iterations: usize) {
    let (scene, settings) = scene(name);
    let stats: Vec<(Algorithm, Stats)> = [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm]
        .into_iter()
        .map(|a| (a, render_stats(&scene, a, &settings, iterations)))
        .collect();
    assert!(stats[0].1.mean > 0.0, "{name}: black image");
    for i in 0..stats.len() {
        for j in i + 1..stats.len() {
            let label = format!("{name}: {:?} vs {:?}", stats[i].0, stats[j].0);
            assert_blocks_agree(&label, &stats[i].1, &stats[j].1, 5.0, 0.01, None);
        }
    }
}

/// Weld's pt on `name` against the Mitsuba reference, block by block.
fn matches_mitsuba(name: &str, iterations: usize) {
    let (scene, settings) = scene(name);
    let stem = name.trim_end_matches(".xml");
    let refimg = reference(&format!("mitsuba36/textured_emitters/{stem}-mitsuba.pfm"));
    let weld = render_stats(&scene, Algorithm::PathTracing, &settings, iterations);
    let refs = block_means(&refimg);
    assert_eq!(refs.len(), weld.block_mean.len());
    let scale = weld.mean.max(image_mean(&refimg));
    for (b, (r, w)) in refs.iter().zip(&weld.block_mean).enumerate() {
        let tol = 5.0 * weld.block_se[b] + 0.03 * r.max(*w) + 1e-3 * scale;
        assert!(
            (r - w).abs() <= tol,
            "{name}: block {b}: Weld {w} +- {} vs Mitsuba {r} (tolerance {tol})",
            weld.block_se[b]
        );
    }
}

#[test]
fn textured_area_scene_agrees() {
    agree("area.xml", 48);
}

#[test]
fn textured_spot_scene_agrees() {
    agree("spot.xml", 48);
}

#[test]
fn projector_scene_agrees() {
    agree("projector.xml", 48);
}

#[test]
fn textured_area_matches_mitsuba() {
    matches_mitsuba("area.xml", 512);
}

#[test]
fn textured_spot_matches_mitsuba() {
    matches_mitsuba("spot.xml", 512);
}

#[test]
fn projector_matches_mitsuba() {
    matches_mitsuba("projector.xml", 512);
}

/// The loaded lights: every triangle of the bitmap rectangle and of the checkerboard one
/// is a textured light with more than one cell per edge, the spot has its texture and the
/// projector is one light.
#[test]
fn textured_emitters_load_as_such() {
    let area = mitsuba::load(&path("area.xml"), &quiet()).unwrap();
    let textured: Vec<_> = area
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::TexturedArea(t) => Some(t.cells_per_edge()),
            _ => None,
        })
        .collect();
    assert_eq!(textured.len(), 4, "{} lights", area.lights.len());
    assert!(textured.iter().all(|&n| n > 1), "{textured:?}");
    let spot = mitsuba::load(&path("spot.xml"), &quiet()).unwrap();
    assert!(matches!(
        spot.lights[..],
        [Light::Spot {
            texture: Some(_),
            ..
        }]
    ));
    let projector = mitsuba::load(&path("projector.xml"), &quiet()).unwrap();
    assert!(matches!(projector.lights[..], [Light::Projector(_)]));
}

fn load_err(text: &str) -> String {
    match mitsuba::load_str(text, Path::new("inline.xml"), &quiet()) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// What stays refused, in strict mode, naming the file and line: a textured radiance on
/// an analytic sphere or disk, a spot's texture with a cutoff of 90 degrees or more, a
/// projector with a checkerboard, a scaled to_world or an unsupported fov_axis.
#[test]
fn unsupported_textured_emitters_are_refused() {
    let checker = r#"<texture type="checkerboard" name="radiance"/>"#;
    for shape in ["sphere", "disk"] {
        let text = format!(
            "<scene version=\"3.0.0\">\n<shape type=\"{shape}\"><emitter type=\"area\">{checker}\
             </emitter></shape></scene>"
        );
        let e = load_err(&text);
        assert!(e.contains("inline.xml:2") && e.contains(shape), "{e}");
    }
    let spot = r#"<scene version="3.0.0"><emitter type="spot"><float name="cutoff_angle" value="95"/>
        <texture type="checkerboard" name="texture"/></emitter></scene>"#;
    assert!(load_err(spot).contains("90 degrees"));
    let proj = |body: &str| {
        format!(r#"<scene version="3.0.0"><emitter type="projector">{body}</emitter></scene>"#)
    };
    let e = load_err(&proj(r#"<texture type="checkerboard" name="irradiance"/>"#));
    assert!(e.contains("bitmap"), "{e}");
    let e = load_err(&proj(
        r#"<transform name="to_world"><scale value="2"/></transform>"#,
    ));
    assert!(e.contains("rotation"), "{e}");
    let e = load_err(&proj(r#"<string name="fov_axis" value="diagonal"/>"#));
    assert!(e.contains("fov_axis"), "{e}");
    // a constant irradiance is a 1 x 1 image
    let s = mitsuba::load_str(
        &proj(r#"<rgb name="irradiance" value="1, 2, 3"/><float name="fov" value="40"/>"#),
        Path::new("inline.xml"),
        &quiet(),
    )
    .unwrap();
    assert!(matches!(s.lights[..], [Light::Projector(_)]));
    // Without a fov, Mitsuba 3.9.1's default: 42.3117 degrees across the 2 : 1 image.
    let s = mitsuba::load_str(
        &proj(r#"<texture type="bitmap" name="irradiance"><string name="filename" value="pattern.png"/></texture>"#),
        &path("inline.xml"),
        &quiet(),
    )
    .unwrap();
    let [Light::Projector(p)] = &s.lights[..] else {
        panic!("{} lights", s.lights.len())
    };
    let expect = (0.5 * 42.3117f32).to_radians().tan();
    assert!((p.tan_x - expect).abs() < 1e-4, "{} vs {expect}", p.tan_x);
}
