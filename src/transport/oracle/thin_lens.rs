//! The oracle on scenes seen through a thin lens: the camera vertex z_0 is a point of the
//! aperture disk, sampled anew for each camera sub-path and for each light-to-camera
//! connection, with the area pdf the oracle derives from the lens radius
//! ([`super::Oracle::lens_pdfs`]). Covered: the box with a mirror ball and glossy floor
//! (area light), the spot light and environment map variant, and the microfacet
//! variant, for bpt, bpm and vcm; and a lens pdf factor of 2 on light tracing's side,
//! which the check must reject.

use crate::camera::Projection;
use crate::scene::Scene;
use crate::transport::observer::Technique;
use crate::transport::techniques::Techniques;
use crate::transport::{Algorithm, Settings};

use super::check::{check_scene, check_scene_with_lens_factor};
use super::Coverage;

/// `s` seen through a thin lens of radius 0.15 focused at depth 2.5 (the box's centre
/// region is in focus, its front and back are not).
fn through_lens(s: Scene) -> Scene {
    let camera = s.camera.clone().with_thin_lens(0.15, 2.5);
    Scene::new(s.name, s.primitives, s.materials, s.lights, camera).unwrap()
}

fn scenes() -> Vec<Scene> {
    vec![
        through_lens(super::analytic::base(Projection::Perspective, true)),
        through_lens(super::cases::spot_envmap_scene(Projection::Perspective)),
        through_lens(super::cases::microfacet_scene(
            Projection::Perspective,
            false,
        )),
    ]
}

fn settings() -> Settings {
    Settings {
        max_path_length: 6,
        ..super::cases::settings(1.0)
    }
}

/// Runs the oracle on every thin-lens scene and requires each technique of the
/// algorithm, light-to-camera connections to lens points included, to be checked.
fn run(algorithm: Algorithm, settings: &Settings) {
    let mut all = Coverage::default();
    for s in scenes() {
        assert!(s.camera.lens.is_some());
        let c = check_scene(&s, algorithm, settings, 40);
        assert!(c.checked > 0, "{}: nothing checked", s.name);
        all.checked += c.checked;
        all.add_merges(&c);
        all.techniques.extend(c.techniques);
    }
    eprintln!(
        "{algorithm:?} thin lens: {} paths checked, {} merges skipped",
        all.checked, all.skipped_merges
    );
    let t = Techniques::of(algorithm).unwrap();
    let used = |x: &Technique| match x {
        Technique::EmitterHit => t.emitter_hit != crate::transport::techniques::EmitterHit::Off,
        Technique::NextEvent => t.next_event,
        Technique::LightToCamera => t.light_to_camera,
        Technique::Connection => t.connection,
        Technique::Merge => t.vertex_merging(),
    };
    for x in Technique::ALL.iter().filter(|x| used(x)) {
        assert!(
            all.techniques.iter().any(|(y, _)| y == x),
            "{algorithm:?}: no {x:?} path checked through the lens"
        );
    }
    all.assert_merges_covered(&format!("{algorithm:?} thin lens"));
}

#[test]
fn oracle_thin_lens_bpt() {
    run(Algorithm::Bpt, &settings());
}

#[test]
fn oracle_thin_lens_bpm() {
    run(Algorithm::Bpm, &settings());
}

#[test]
fn oracle_thin_lens_vcm() {
    run(Algorithm::Vcm, &settings());
}

#[test]
fn oracle_thin_lens_vcm_power_heuristic() {
    run(
        Algorithm::Vcm,
        &Settings {
            mis_power: 2.0,
            ..settings()
        },
    );
}

#[test]
fn oracle_rejects_a_wrong_lens_connection_pdf() {
    // Light tracing's lens point taken as twice as likely as a camera sub-path's: the
    // weights of every path that light tracing can also make change, and the check
    // must fail on them (the same pdf for both is what the renderer's weights assume).
    let s = through_lens(super::analytic::base(Projection::Perspective, true));
    for algorithm in [Algorithm::Bpt, Algorithm::Vcm] {
        let wrong = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            check_scene_with_lens_factor(&s, algorithm, &settings(), 40, 2.0)
        }));
        assert!(
            wrong.is_err(),
            "{algorithm:?}: a lens connection pdf off by 2 passed the oracle"
        );
        // The right factor passes on the same scene.
        let c = check_scene_with_lens_factor(&s, algorithm, &settings(), 40, 1.0);
        assert!(c.checked > 0);
    }
}
