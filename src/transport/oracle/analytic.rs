//! The oracle on scenes with analytic sphere and disk lights: a sphere seen from outside
//! (cone sampling, p_connect depending on the receiver), a disk (and a diffuse open
//! cylinder that paths scatter on, outside and inside), both with and without the box's
//! ceiling light, and the box inside a large sphere that emits inwards (area
//! sampling from inside, the camera inside it).

use crate::camera::Projection;
use crate::geometry::{Primitive, Shape};
use crate::light::Light;
use crate::math::{Rgb, Vec3};
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::transport::observer::Technique;
use crate::transport::techniques::{EmitterHit, Techniques};
use crate::transport::{Algorithm, Settings};

use super::check::check_scene;
use super::Coverage;

/// The box with a mirror ball and a glossy floor; its ceiling light kept (`others`) or
/// turned into plain geometry.
pub(super) fn base(projection: Projection, others: bool) -> Scene {
    let mut s = SceneSpec::parse("cornell:light-ceiling+small-mirror+glossy-floor")
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection,
        })
        .unwrap();
    if !others {
        s.lights.clear();
        for p in &mut s.primitives {
            p.light = None;
        }
    }
    s
}

/// Adds `light` as a shape and a light. Black, as the box's ceiling light: the explicit
/// paths have no vertex that both emits and scatters.
pub(super) fn add(s: &mut Scene, shape: Shape, light: Light) {
    s.materials.push(crate::bsdf::Material::black());
    s.primitives.push(Primitive {
        shape,
        material: s.materials.len() as u32 - 1,
        light: Some(s.lights.len() as u32),
    });
    s.lights.push(light);
}

/// An outward sphere and a disk light inside the box.
fn sphere_and_disk(projection: Projection, others: bool) -> Scene {
    let mut s = base(projection, others);
    let (center, radius) = (Vec3::new(0.1, 0.3, 0.6), 0.2);
    add(
        &mut s,
        Shape::Sphere { center, radius },
        Light::sphere(center, radius, false, Rgb::new(30.0, 25.0, 20.0)),
    );
    let (center, normal, radius) = (
        Vec3::new(-0.6, 0.6, 0.2),
        Vec3::new(0.5, -0.3, -0.4).normalize(),
        0.25,
    );
    add(
        &mut s,
        Shape::Disk {
            center,
            normal,
            radius,
        },
        Light::disk(center, normal, radius, Rgb::new(10.0, 15.0, 20.0)),
    );
    let wall = s.primitives[0].material;
    s.primitives.push(Primitive {
        shape: Shape::Cylinder {
            base: Vec3::new(0.5, -0.9, -0.3),
            axis: Vec3::new(0.1, 1.0, 0.2).normalize(),
            radius: 0.2,
            length: 0.8,
            inward: false,
        },
        material: wall,
        light: None,
    });
    Scene::new(s.name, s.primitives, s.materials, s.lights, s.camera).unwrap()
}

/// The open box and the camera inside a sphere of radius 6 that emits inwards.
fn inside_sphere(projection: Projection, others: bool) -> Scene {
    let mut s = base(projection, others);
    let (center, radius) = (Vec3::ZERO, 6.0);
    assert!((s.camera.position - center).length() < radius * 0.9);
    add(
        &mut s,
        Shape::Sphere { center, radius },
        Light::sphere(center, radius, true, Rgb::new(0.5, 0.7, 1.0)),
    );
    Scene::new(s.name, s.primitives, s.materials, s.lights, s.camera).unwrap()
}

fn settings() -> Settings {
    Settings {
        max_path_length: 6,
        radius_factor: 0.05,
        ..Settings::default()
    }
}

/// Runs the oracle on both scenes, with and without the ceiling light, for both
/// cameras, and requires every technique of the algorithm to have been checked on paths
/// from the sphere and from the disk.
fn run(algorithm: Algorithm, settings: &Settings) {
    let mut all = Coverage::default();
    for others in [false, true] {
        for projection in [Projection::Perspective, Projection::Orthographic] {
            for s in [
                sphere_and_disk(projection, others),
                inside_sphere(projection, others),
            ] {
                let c = check_scene(&s, algorithm, settings, 40);
                assert!(c.checked > 0, "{}: nothing checked", s.name);
                all.checked += c.checked;
                all.add_merges(&c);
                all.analytic.extend(c.analytic);
            }
        }
    }
    eprintln!(
        "{algorithm:?}: {} paths checked, {} merges skipped, analytic {:?}",
        all.checked, all.skipped_merges, all.analytic
    );
    let t = Techniques::of(algorithm).unwrap();
    for x in Technique::ALL {
        let used = match x {
            Technique::EmitterHit => t.emitter_hit == EmitterHit::Weighted,
            Technique::NextEvent => t.next_event,
            Technique::LightToCamera => t.light_to_camera,
            Technique::Connection => t.connection,
            Technique::Merge => t.vertex_merging(),
        };
        for sphere in [true, false] {
            assert!(
                !used || all.analytic.contains(&(x, sphere)),
                "{algorithm:?}: no {x:?} path from the {} light checked",
                if sphere { "sphere" } else { "disk" }
            );
        }
    }
    all.assert_merges_covered(&format!("{algorithm:?} analytic lights"));
}

#[test]
fn oracle_analytic_lights_bpt() {
    run(Algorithm::Bpt, &settings());
}

#[test]
fn oracle_analytic_lights_bpm() {
    run(Algorithm::Bpm, &settings());
}

#[test]
fn oracle_analytic_lights_vcm() {
    run(Algorithm::Vcm, &settings());
}

#[test]
fn oracle_analytic_lights_vcm_power_heuristic() {
    run(
        Algorithm::Vcm,
        &Settings {
            mis_power: 2.0,
            ..settings()
        },
    );
}
