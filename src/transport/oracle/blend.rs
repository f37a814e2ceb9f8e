//! The oracle with a textured `blendbsdf` weight: the box's mirror ball becomes a blend
//! of a diffuse and a rough gold material under a checkerboard weight, and its glass ball
//! the same blend the other way round. The built-in box has no texture coordinates, so
//! every hit (the walks' and the oracle's, whose BSDFs are built at uv (0, 0)) reads the
//! checkerboard's colour0; the explicit pdfs re-derive the weight's scaling of the two
//! groups of reflectances ([`weight_factors`], used by `pdfs::lobes`). A test shows that
//! a weight 20 % off there makes the oracle fail.

use std::cell::Cell;
use std::sync::Arc;

use crate::bsdf::{combine, Distribution, Material};
use crate::camera::Projection;
use crate::math::{luminance, Rgb, Vec2};
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::texture::{Texture, UvTransform};
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;

thread_local! {
    /// Test hook: a factor on the weight the oracle derives (1: the spec's).
    static WRONG_WEIGHT_FACTOR: Cell<f32> = const { Cell::new(1.0) };
}

/// The factors (diffuse group, specular group) of a material's textured blend weight at
/// uv (0, 0), re-derived from Mitsuba's definition (w the texture's luminance clamped to
/// [0, 1]; the second BSDF takes w); (1, 1) without one.
pub(super) fn weight_factors(m: &Material) -> (f32, f32) {
    let Some(bw) = &m.textures.weight else {
        return (1.0, 1.0);
    };
    let w = luminance(bw.texture.eval(Vec2::ZERO)).clamp(0.0, 1.0);
    let w = (w * WRONG_WEIGHT_FACTOR.with(Cell::get)).min(1.0);
    if bw.diffuse_is_second {
        (w, 1.0 - w)
    } else {
        (1.0 - w, w)
    }
}

fn blend_scene(projection: Projection) -> Scene {
    let mut s = SceneSpec::parse("cornell:light-ceiling+small-mirror+small-glass+glossy-floor")
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection,
        })
        .unwrap();
    let checker = Arc::new(Texture::Checkerboard {
        color0: Rgb::new(0.3, 0.4, 0.5),
        color1: Rgb::new(0.9, 0.8, 0.7),
        to_uv: UvTransform::IDENTITY,
    });
    let diffuse = Material::lambert(Rgb::new(0.7, 0.5, 0.3));
    let gold = Material::rough_conductor(
        Distribution::Ggx,
        0.3,
        Rgb::new(0.143, 0.374, 1.442),
        Rgb::new(3.983, 2.385, 1.603),
    );
    s.materials[5] = combine::blend_textured(&diffuse, &gold, checker.clone()).unwrap();
    s.materials[6] = combine::blend_textured(&gold, &diffuse, checker).unwrap();
    s
}

fn settings() -> Settings {
    Settings {
        max_path_length: 7,
        radius_factor: 0.05,
        ..Settings::default()
    }
}

fn run(algorithm: Algorithm) {
    for projection in [Projection::Perspective, Projection::Orthographic] {
        let c = check_scene(&blend_scene(projection), algorithm, &settings(), 40);
        assert!(c.checked > 0, "{algorithm:?}: nothing checked");
    }
}

#[test]
fn oracle_textured_blend_bpt_bpm_vcm() {
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        run(algorithm);
    }
}

/// The oracle is sensitive to the per-hit weight: 20 % too large in the explicit pdfs
/// (the lobe selection and roulette of every blended vertex change) fails it.
#[test]
fn oracle_textured_blend_fails_with_a_wrong_weight() {
    WRONG_WEIGHT_FACTOR.with(|f| f.set(1.2));
    let r = std::panic::catch_unwind(|| run(Algorithm::Vcm));
    WRONG_WEIGHT_FACTOR.with(|f| f.set(1.0));
    assert!(r.is_err(), "the oracle accepted a wrong blend weight");
}
