//! Participating media in every algorithm: known answers (Beer-Lambert through an
//! absorbing medium; scenes without media unchanged by the media code) and agreement of
//! the algorithms block by block on small scenes with fog everywhere, a fog ball behind a
//! `null` boundary, a glass ball holding a scattering medium (volumetric caustics) and a
//! heterogeneous-free absorbing slab.

mod support;

use std::path::Path;

use support::*;
use weld::bsdf::Material;
use weld::camera::Projection;
use weld::geometry::{Primitive, Shape};
use weld::math::{Rgb, Vec3};
use weld::medium::{Homogeneous, Medium, Phase, SceneMedia, Transition};
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

fn fog(sigma: f32, albedo: f32, g: f32) -> Medium {
    let phase = if g == 0.0 {
        Phase::Isotropic
    } else {
        Phase::HenyeyGreenstein { g }
    };
    Medium::Homogeneous(Homogeneous::new(Rgb::splat(sigma), Rgb::splat(albedo), phase).unwrap())
}

/// The default box at `size` x `size` with `extra` (shape, material) added, and media.
fn cornell_with(
    size: u32,
    extra: Vec<(Shape, Material, Option<Transition>)>,
    media: Vec<Medium>,
    camera: Option<u32>,
) -> Scene {
    let base = build("cornell", size, size, Projection::Perspective);
    let mut primitives = base.primitives.clone();
    let mut materials = base.materials.clone();
    let mut transitions = vec![None; materials.len()];
    for (shape, m, t) in extra {
        primitives.push(Primitive {
            shape,
            material: materials.len() as u32,
            light: None,
        });
        materials.push(m);
        transitions.push(t);
    }
    let scene = Scene::new(
        "media-test".into(),
        primitives,
        materials,
        base.lights.clone(),
        base.camera.clone(),
    )
    .unwrap();
    scene
        .with_media(SceneMedia {
            media,
            transitions,
            camera,
            ambient: None,
            lights: Vec::new(),
        })
        .unwrap()
}

/// A merging radius of 3 % of the scene's: volume merging needs photons in a ball, and
/// smaller radii leave bpm's estimate in fog too noisy to compare in a test.
fn settings() -> Settings {
    Settings {
        max_path_length: 8,
        radius_factor: 0.03,
        ..Settings::default()
    }
}

/// pt, bpt, vcm and bpm agree block by block within 5 standard errors plus 1 % (light
/// tracing cannot see the box's mirror and glass balls: left out).
fn assert_algorithms_agree(label: &str, scene: &Scene, iterations: usize) {
    let s = settings();
    let pt = render_stats(scene, Algorithm::PathTracing, &s, iterations);
    assert!(
        pt.mean > 0.0 && pt.mean.is_finite(),
        "{label}: pt mean {}",
        pt.mean
    );
    for algo in [Algorithm::Bpt, Algorithm::Vcm, Algorithm::Bpm] {
        let other = render_stats(scene, algo, &s, iterations);
        let name = format!("{label}: pt vs {}", algo.name());
        assert_means_agree(&name, &pt, &other, 5.0, 0.01);
        assert_blocks_agree(&name, &pt, &other, 5.0, 0.01, None);
    }
}

#[test]
fn fog_everywhere_agrees_across_algorithms() {
    let scene = cornell_with(32, vec![], vec![fog(0.4, 0.8, 0.3)], Some(0));
    assert_eq!(scene.media.ambient, Some(0));
    assert_algorithms_agree("fog everywhere", &scene, 96);
}

#[test]
fn fog_ball_behind_a_null_boundary_agrees_across_algorithms() {
    let ball = Shape::Sphere {
        center: Vec3::new(0.0, 0.0, 0.0),
        radius: 0.45,
    };
    let t = Transition {
        interior: Some(0),
        exterior: None,
    };
    let scene = cornell_with(
        32,
        vec![(ball, Material::null(), Some(t))],
        vec![fog(3.0, 0.9, 0.0)],
        None,
    );
    assert_eq!(scene.media.ambient, None);
    assert_algorithms_agree("fog ball", &scene, 96);
}

#[test]
fn glass_holding_a_medium_agrees_across_algorithms() {
    let ball = Shape::Sphere {
        center: Vec3::new(0.1, -0.3, 0.1),
        radius: 0.4,
    };
    let t = Transition {
        interior: Some(0),
        exterior: None,
    };
    let scene = cornell_with(
        32,
        vec![(ball, Material::glass(1.33), Some(t))],
        vec![fog(2.0, 0.95, 0.5)],
        None,
    );
    assert_algorithms_agree("glass with a medium", &scene, 96);
}

/// An orthographic camera looks through an absorbing medium (albedo 0) at an emitter d
/// away: every pixel is L exp(-sigma d), with no noise at all for pt (no scattering).
#[test]
fn absorbing_medium_is_beer_lambert() {
    let text = r#"<scene version="3.0.0">
        <sensor type="orthographic">
            <transform name="to_world"><lookat origin="0,0,0" target="0,0,-1" up="0,1,0"/></transform>
            <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
        </sensor>
        <shape type="rectangle">
            <transform name="to_world"><scale value="5"/><translate value="0,0,-2"/></transform>
            <emitter type="area"><rgb name="radiance" value="1,2,3"/></emitter>
        </shape>
    </scene>"#;
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let file = mitsuba::load_str(text, Path::new("beer.xml"), &opts).unwrap();
    let cam = CameraSettings {
        width: 8,
        height: 8,
        projection: Projection::Orthographic,
    };
    let sigma = Rgb::new(0.2, 0.5, 1.0);
    let absorbing = Homogeneous::new(sigma, Rgb::ZERO, Phase::Isotropic).unwrap();
    let scene = file
        .into_scene("beer".into(), cam)
        .unwrap()
        .with_media(SceneMedia {
            media: vec![Medium::Homogeneous(absorbing)],
            transitions: vec![],
            camera: Some(0),
            ambient: None,
            lights: Vec::new(),
        })
        .unwrap();
    let want = Rgb::new(1.0, 2.0, 3.0) * (-sigma * 2.0).exp();
    for algo in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        let st = render_stats(&scene, algo, &settings(), 4);
        let m = st.image.mean();
        for c in 0..3 {
            assert!(
                (m[c] - want[c]).abs() <= 1e-3 * want[c],
                "{}: channel {c}: {} vs Beer-Lambert {}",
                algo.name(),
                m[c],
                want[c]
            );
        }
    }
}

/// A scattering ball of albedo 1 in a uniform environment of radiance 1 (a white
/// furnace): a medium that does not absorb leaves a uniform radiance field as it is, so
/// every pixel is 1 (paths long enough that truncation does not show: 64 segments, and
/// the ball's optical radius is 0.75).
#[test]
fn non_absorbing_ball_in_a_furnace_conserves_energy() {
    let text = r#"<scene version="3.0.0">
        <sensor type="perspective">
            <float name="fov" value="30"/>
            <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
            <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
        </sensor>
        <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
        <medium type="homogeneous" id="white">
            <rgb name="sigma_t" value="1.0, 1.5, 2.0"/>
            <float name="albedo" value="1"/>
            <phase type="hg"><float name="g" value="0.5"/></phase>
        </medium>
        <shape type="sphere">
            <float name="radius" value="0.5"/>
            <bsdf type="null"/>
            <ref name="interior" id="white"/>
        </shape>
    </scene>"#;
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let file = mitsuba::load_str(text, Path::new("furnace.xml"), &opts).unwrap();
    let cam = CameraSettings {
        width: 16,
        height: 16,
        projection: Projection::Perspective,
    };
    let scene = file.into_scene("furnace".into(), cam).unwrap();
    assert!(scene.has_media());
    let s = Settings {
        max_path_length: 64,
        radius_factor: 0.03,
        ..Settings::default()
    };
    for algo in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        let st = render_stats(&scene, algo, &s, 64);
        let tol = 5.0 * st.mean_se + 0.01;
        assert!(
            (st.mean - 1.0).abs() <= tol,
            "{}: furnace mean {} +- {} (want 1)",
            algo.name(),
            st.mean,
            st.mean_se
        );
        for (b, (m, se)) in st.block_mean.iter().zip(&st.block_se).enumerate() {
            assert!(
                (m - 1.0).abs() <= 5.0 * se + 0.01,
                "{}: block {b}: {m} +- {se}",
                algo.name()
            );
        }
    }
}
