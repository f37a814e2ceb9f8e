//! The oracle with opacity masks (Mitsuba's `mask`): the box's mirror ball becomes a
//! half-transparent diffuse ball and its glass ball a rough gold ball of opacity 0.3, so
//! that paths pass straight through masked surfaces (a delta vertex) on camera and light
//! sub-paths, around connections and merges. The explicit pdfs re-derive a mask's lobe
//! selection ([`opacity`], used by `pdfs::lobes`); a test shows that a wrong pass-through
//! probability there makes the oracle fail.
//!
//! The same balls under textured opacities (checkerboards): the built-in box has no
//! texture coordinates, so every hit (the walks' and the oracle's, whose BSDFs are built
//! at uv (0, 0)) reads the checkerboard's colour0, and the explicit pdfs re-derive alpha
//! from the texture there; a test shows that a textured alpha 20 % off makes the oracle
//! fail.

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
    /// Test hook: a factor on the pass-through albedo the oracle derives (1: the spec's).
    static WRONG_PASS_FACTOR: Cell<f32> = const { Cell::new(1.0) };
    /// Test hook: a factor on a textured opacity's value the oracle derives (1: the spec's).
    static WRONG_TEXTURED_FACTOR: Cell<f32> = const { Cell::new(1.0) };
}

/// A mask's opacity and pass-through albedo, re-derived from the spec: (alpha, 1 - alpha)
/// for a masked material, (1, 0) otherwise. A textured opacity multiplies alpha by the
/// texture's luminance at uv (0, 0) clamped to [0, 1] (Mitsuba's `eval_1`, clamped).
pub(super) fn opacity(m: &Material) -> (f32, f32) {
    let Some(mut a) = m.opacity else {
        return (1.0, 0.0);
    };
    if let Some(t) = &m.textures.opacity {
        let v = luminance(t.eval(Vec2::ZERO)) * WRONG_TEXTURED_FACTOR.with(Cell::get);
        a *= v.clamp(0.0, 1.0);
    }
    (a, (1.0 - a) * WRONG_PASS_FACTOR.with(Cell::get))
}

/// The box with the masked balls; `textured`: their opacities are checkerboards whose
/// colour0 has luminance about 0.45 and 0.3 (the constant masks' 0.5 and 0.3 otherwise).
fn mask_scene_of(projection: Projection, textured: bool) -> Scene {
    let mut s = SceneSpec::parse("cornell:light-ceiling+small-mirror+small-glass+glossy-floor")
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection,
        })
        .unwrap();
    let ball = Material {
        two_sided: true,
        ..Material::lambert(Rgb::new(0.7, 0.5, 0.3))
    };
    let checker = |c0: Rgb| {
        Arc::new(Texture::Checkerboard {
            color0: c0,
            color1: Rgb::new(0.9, 0.8, 0.7),
            to_uv: UvTransform::IDENTITY,
        })
    };
    let masked = |m: &Material, alpha: f32, c0: Rgb| {
        if textured {
            combine::mask_textured(m, checker(c0)).unwrap()
        } else {
            combine::mask(m, alpha).unwrap()
        }
    };
    s.materials[5] = masked(&ball, 0.5, Rgb::new(0.3, 0.5, 0.4));
    let gold = Material::rough_conductor(
        Distribution::Ggx,
        0.3,
        Rgb::new(0.143, 0.374, 1.442),
        Rgb::new(3.983, 2.385, 1.603),
    );
    s.materials[6] = masked(&gold, 0.3, Rgb::new(0.3, 0.3, 0.3));
    s
}

fn settings() -> Settings {
    Settings {
        max_path_length: 7,
        radius_factor: 0.05,
        ..Settings::default()
    }
}

/// Runs the oracle on the mask scene; returns the number of checked paths with a vertex
/// on a masked material that passed straight through.
fn run(algorithm: Algorithm) -> usize {
    run_on(algorithm, false)
}

/// [`run`] on the constant (`textured` false) or the textured masks.
fn run_on(algorithm: Algorithm, textured: bool) -> usize {
    let mut through = 0;
    for projection in [Projection::Perspective, Projection::Orthographic] {
        let s = mask_scene_of(projection, textured);
        let c = check_scene(&s, algorithm, &settings(), 40);
        assert!(c.checked > 0, "{algorithm:?}: nothing checked");
        through += c.through_specular;
    }
    through
}

#[test]
fn oracle_mask_bpt_bpm_vcm() {
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        let through = run(algorithm);
        assert!(through > 0, "{algorithm:?}: no path through a delta vertex");
    }
}

/// The oracle is sensitive to the mask: a pass-through albedo 20 % too large in the
/// explicit pdfs (the selection probabilities of every masked vertex change) fails it.
#[test]
fn oracle_mask_fails_with_a_wrong_pass_through_factor() {
    WRONG_PASS_FACTOR.with(|f| f.set(1.2));
    let r = std::panic::catch_unwind(|| run(Algorithm::Vcm));
    WRONG_PASS_FACTOR.with(|f| f.set(1.0));
    assert!(
        r.is_err(),
        "the oracle accepted a wrong pass-through factor"
    );
}

#[test]
fn oracle_textured_mask_bpt_bpm_vcm() {
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        let through = run_on(algorithm, true);
        assert!(through > 0, "{algorithm:?}: no path through a delta vertex");
    }
}

/// The oracle reads the textured opacity: its value 20 % too large in the explicit pdfs
/// (alpha and the pass-through of every masked vertex change) fails it.
#[test]
fn oracle_textured_mask_fails_with_a_wrong_opacity_factor() {
    WRONG_TEXTURED_FACTOR.with(|f| f.set(1.2));
    let r = std::panic::catch_unwind(|| run_on(Algorithm::Vcm, true));
    WRONG_TEXTURED_FACTOR.with(|f| f.set(1.0));
    assert!(r.is_err(), "the oracle accepted a wrong textured opacity");
}
