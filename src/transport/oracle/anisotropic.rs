//! The oracle with anisotropic microfacet lobes: the box's mirror ball becomes an
//! anisotropic GGX gold ball and its glass ball an anisotropic Beckmann rough glass
//! ball, so that connections and merges meet anisotropic vertices on camera and light
//! sub-paths, reflecting and refracting. The oracle rebuilds each vertex's BSDF on a flat
//! surface (`Bsdf::new`: the tangent of `Frame::from_z` of the normal); the balls of the
//! built-in box have no surface parameterisation, so the walks orient their lobes by that
//! same tangent. Both materials are one-sided (the frame is never flipped). A test shows
//! that a reverse pdf 20 % off for anisotropic lobes (a hook in the BSDF) fails the
//! oracle: the forward and reverse pdfs the walks use must be the pdfs the explicit path
//! derives.

use crate::bsdf::{Distribution, Material};
use crate::camera::Projection;
use crate::math::Rgb;
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;

fn anisotropic_scene(projection: Projection) -> Scene {
    let mut s = SceneSpec::parse("cornell:light-ceiling+small-mirror+small-glass+glossy-floor")
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection,
        })
        .unwrap();
    s.materials[5] = Material::rough_conductor(
        Distribution::Ggx,
        0.2,
        Rgb::new(0.143, 0.374, 1.442),
        Rgb::new(3.983, 2.385, 1.603),
    )
    .with_roughness(0.2, 0.5);
    s.materials[6] =
        Material::rough_dielectric(Distribution::Beckmann, 0.1, 1.5).with_roughness(0.1, 0.4);
    assert!(s.materials[5].anisotropic() && s.materials[6].anisotropic());
    s
}

fn settings() -> Settings {
    Settings {
        max_path_length: 7,
        radius_factor: 0.05,
        ..Settings::default()
    }
}

/// Runs the oracle on the anisotropic scene; returns the number of checked paths.
fn run(algorithm: Algorithm) -> usize {
    let mut checked = 0;
    for projection in [Projection::Perspective, Projection::Orthographic] {
        let s = anisotropic_scene(projection);
        let c = check_scene(&s, algorithm, &settings(), 40);
        assert!(c.checked > 0, "{algorithm:?}: nothing checked");
        checked += c.checked;
    }
    checked
}

#[test]
fn oracle_anisotropic_bpt_bpm_vcm() {
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        run(algorithm);
    }
}

/// The oracle is sensitive to the anisotropic lobes' reverse pdfs: scaled by 1.2 in the
/// BSDF (the walks' recursive weights take them, the explicit path the forward pdfs of
/// the swapped pairs) it fails.
#[test]
fn oracle_anisotropic_fails_with_a_wrong_reverse_pdf() {
    crate::bsdf::WRONG_ANISOTROPIC_REVERSE.with(|f| f.set(1.2));
    let r = std::panic::catch_unwind(|| run(Algorithm::Vcm));
    crate::bsdf::WRONG_ANISOTROPIC_REVERSE.with(|f| f.set(1.0));
    assert!(r.is_err(), "the oracle accepted a wrong reverse pdf");
}
