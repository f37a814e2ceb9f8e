//! Emitters as Mitsuba 3 renders them: the bilinear environment map and black-body
//! radiance on small scenes where `pt`, `bpt` and `vcm` agree block by block (5 standard
//! errors plus 1 %), and the emitter parts Weld does not support refused in strict mode.

mod support;

use std::path::Path;

use support::*;
use weld::light::Light;
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::CameraSettings;
use weld::transport::{Algorithm, Settings};

const DIR: &str = "tests/data/mitsuba36/emitters";

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

/// Loads `DIR/name` and renders it with pt, bpt and vcm; every pair agrees block by block.
fn agree(name: &str, iterations: usize) {
    let path = Path::new(DIR).join(name);
    let file = mitsuba::load(&path, &quiet()).unwrap_or_else(|e| panic!("{e}"));
    let settings = Settings {
        max_path_length: 4,
        ..Settings::default()
    };
    let cam = CameraSettings {
        width: 32,
        height: 32,
        projection: weld::camera::Projection::Perspective,
    };
    let scene = file.into_scene(name.into(), cam).unwrap();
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

#[test]
fn bilinear_envmap_scene_agrees() {
    agree("envmap.xml", 24);
}

#[test]
fn blackbody_scene_agrees() {
    agree("blackbody.xml", 24);
}

/// The black bodies' colours: 3000 K is orange (red > green > blue), 6500 K near white,
/// both with luminances of Planck's law (W m^-2 sr^-1 nm^-1 averaged under y-bar).
#[test]
fn blackbody_colours() {
    let file = mitsuba::load(&Path::new(DIR).join("blackbody.xml"), &quiet()).unwrap();
    let radiances: Vec<_> = file
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Area { radiance, .. } => Some(*radiance),
            Light::Sphere { radiance, .. } => Some(*radiance),
            _ => None,
        })
        .collect();
    assert!(radiances.len() >= 2, "{:?}", file.lights.len());
    let warm = radiances[0];
    assert!(warm.x > warm.y && warm.y > warm.z, "{warm}");
    let white = *radiances.last().unwrap();
    let lum = |c: weld::math::Rgb| 0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z;
    // 6500 K: about 4.2e4, times the scale 0.1
    assert!((lum(white) / 4.2e3 - 1.0).abs() < 0.05, "{white}");
    assert!((white.x / white.z - 1.0).abs() < 0.1, "{white}");
}

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">{body}<shape type=\"rectangle\"/></scene>")
}

fn load_err(text: &str, opts: &FileOptions) -> String {
    match mitsuba::load_str(text, Path::new("inline.xml"), opts) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn unsupported_emitter_parts_are_refused_in_strict_mode() {
    // A spot's texture that is not a bitmap or checkerboard (tests/textured_emitters.rs
    // holds the supported ones and the other refusals).
    let spot = scene(r#"<emitter type="spot"><texture type="uniform" name="texture"/></emitter>"#);
    let e = load_err(&spot, &quiet());
    assert!(e.contains("texture") && e.contains("spot"), "{e}");
    let lenient = FileOptions {
        lenient: true,
        ..quiet()
    };
    let s = mitsuba::load_str(&spot, Path::new("inline.xml"), &lenient).unwrap();
    assert_eq!(s.lights.len(), 1);
    let area = r#"<scene version="3.0.0"><shape type="sphere"><emitter type="area">
        <texture type="checkerboard" name="radiance"/></emitter></shape></scene>"#;
    assert!(load_err(area, &quiet()).contains("sphere"));
    // a black body is an emission only
    let bsdf = r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="diffuse">
        <spectrum type="blackbody" name="reflectance"><float name="temperature" value="3000"/></spectrum>
        </bsdf></shape></scene>"#;
    assert!(load_err(bsdf, &quiet()).contains("blackbody"));
}
