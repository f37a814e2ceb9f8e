//! Mitsuba XML scene files: every element the loader supports on small inline scenes,
//! transform composition, `<default>` / `$name` / `-D`, `<ref>`, `<include>`, the upgrade of
//! version 0.5 files, one failing input per kind of error (each naming `file:line:column`
//! and the element), the Cornell box file against the built-in box, the public scenes of
//! `../shared` when present, and random / mutated input for the parsers.

#[path = "../support/mod.rs"]
mod support;

mod elements;
mod files;
mod robustness;
mod textures;

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use support::{ok, refused, TempDir};
use weld::camera::Projection;
use weld::geometry::Shape;
use weld::light::Light;
use weld::math::rng::Rng;
use weld::math::{Rgb, Vec3};
use weld::scene::mesh;
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, SceneSpec};
use weld::transport::{Algorithm, Settings};

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

fn lenient() -> FileOptions {
    FileOptions {
        quiet: true,
        lenient: true,
        ..Default::default()
    }
}

/// Loads inline scene text (as the file `inline.xml` of the current directory).
fn load(text: &str) -> SceneFile {
    mitsuba::load_str(text, Path::new("inline.xml"), &quiet())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load_err(text: &str, opts: &FileOptions) -> String {
    match mitsuba::load_str(text, Path::new("inline.xml"), opts) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// `<scene version="3.0.0">BODY</scene>`.
fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">{body}</scene>")
}

fn tri_normal(s: &Shape) -> Vec3 {
    match *s {
        Shape::Triangle { a, b, c } => (b - a).cross(c - a).normalize(),
        _ => panic!("not a triangle"),
    }
}

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).length() <= eps
}

fn cam(w: u32, h: u32) -> CameraSettings {
    CameraSettings {
        width: w,
        height: h,
        projection: Projection::Perspective,
    }
}

const CORNELL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/cornell-scene/cornell.xml"
);
const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared");

/// The material of a rectangle holding `body` (its BSDF).
fn material_of(body: &str) -> weld::bsdf::Material {
    let s = load(&scene(&format!("<shape type=\"rectangle\">{body}</shape>")));
    s.materials[s.primitives[0].material as usize].clone()
}
