//! A constant environment map renders like the constant background of the same radiance
//! (image means within 5 standard errors plus 1 %), with the path tracer and with VCM.

mod support;

use support::*;
use weld::camera::Projection;
use weld::light::{EnvMap, Light};
use weld::scene::Scene;
use weld::transport::{Algorithm, Settings};

#[test]
fn constant_envmap_renders_like_background() {
    let name = "cornell:light-background+small-mirror+glossy-floor";
    let base = build(name, 24, 20, Projection::Perspective);
    let with_map = build(name, 24, 20, Projection::Perspective);
    let lights: Vec<Light> = with_map
        .lights
        .iter()
        .map(|l| match l {
            Light::Background { radiance } => {
                Light::EnvMap(std::sync::Arc::new(EnvMap::constant(8, 4, *radiance)))
            }
            l => l.clone(),
        })
        .collect();
    assert!(lights.iter().any(|l| matches!(l, Light::EnvMap(_))));
    let map_scene = Scene::new(
        with_map.name,
        with_map.primitives,
        with_map.materials,
        lights,
        with_map.camera,
    )
    .unwrap();
    assert!(map_scene.background.is_some());
    let settings = Settings::default();
    for algorithm in [Algorithm::PathTracing, Algorithm::Vcm] {
        let a = render_stats(&base, algorithm, &settings, 24);
        let b = render_stats(&map_scene, algorithm, &settings, 24);
        assert!(b.mean > 0.0);
        assert_means_agree(&format!("{algorithm:?}"), &a, &b, 5.0, 0.01);
    }
}
