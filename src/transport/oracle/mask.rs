//! The oracle with opacity masks (Mitsuba's `mask`): the box's mirror ball becomes a
//! half-transparent diffuse ball and its glass ball a rough gold ball of opacity 0.3, so
//! that paths pass straight through masked surfaces (a delta vertex) on camera and light
//! sub-paths, around connections and merges. The explicit pdfs re-derive a mask's lobe
//! selection ([`opacity`], used by `pdfs::lobes`); a test shows that a wrong pass-through
//! probability there makes the oracle fail.

use std::cell::Cell;

use crate::bsdf::{combine, Distribution, Material};
use crate::camera::Projection;
use crate::math::Rgb;
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;

thread_local! {
    /// Test hook: a factor on the pass-through albedo the oracle derives (1: the spec's).
    static WRONG_PASS_FACTOR: Cell<f32> = const { Cell::new(1.0) };
}

/// A mask's opacity and pass-through albedo, re-derived from the spec: (alpha, 1 - alpha)
/// for a masked material, (1, 0) otherwise.
pub(super) fn opacity(m: &Material) -> (f32, f32) {
    match m.opacity {
        None => (1.0, 0.0),
        Some(a) => (a, (1.0 - a) * WRONG_PASS_FACTOR.with(Cell::get)),
    }
}

fn mask_scene(projection: Projection) -> Scene {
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
    s.materials[5] = combine::mask(&ball, 0.5).unwrap();
    let gold = Material::rough_conductor(
        Distribution::Ggx,
        0.3,
        Rgb::new(0.143, 0.374, 1.442),
        Rgb::new(3.983, 2.385, 1.603),
    );
    s.materials[6] = combine::mask(&gold, 0.3).unwrap();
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
    let mut through = 0;
    for projection in [Projection::Perspective, Projection::Orthographic] {
        let s = mask_scene(projection);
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
