//! The oracle with many lights of very different power and size, for every light-selection
//! rule (`uniform`, `power`, `bvh`) and both roulettes: the box with its ceiling light, five
//! sphere lights whose radii span 1.5 decades and whose powers span three, a disk and a
//! point light. With the light BVH, p0_connect depends on the receiver: the explicit pdfs
//! take P_sel from the receiving vertex of each path, as next event estimation from it
//! would have had it.

use crate::camera::Projection;
use crate::geometry::Shape;
use crate::light::{EmissionSamplerKind, Light, LightSamplerKind};
use crate::math::{Rgb, Vec3};
use crate::scene::Scene;
use crate::transport::observer::Technique;
use crate::transport::techniques::{EmitterHit, Techniques};
use crate::transport::{Algorithm, Roulette, Settings};

use super::check::check_scene;
use super::Coverage;

/// The box (glossy floor, mirror ball) with its ceiling light and seven more.
pub(super) fn many_lights_scene(projection: Projection) -> Scene {
    // The analytic-emitter cases' box, its ceiling light kept, and their way of adding one.
    let mut s = super::analytic::base(projection, true);
    let mut add = |shape: Shape, light: Light| super::analytic::add(&mut s, shape, light);
    // Five spheres after Veach's: radii 0.02 to 0.66, powers 10^(0.8 i) (three decades).
    for i in 0..5 {
        let radius = 0.02 * 2.4f32.powi(i);
        let center = Vec3::new(-0.7 + 0.35 * i as f32, 0.6, 0.9);
        let radiance = Rgb::splat(0.5 * 10f32.powf(i as f32 * 0.8) / (radius * radius) * 1e-3);
        add(
            Shape::Sphere { center, radius },
            Light::sphere(center, radius, false, radiance),
        );
    }
    let (center, normal, radius) = (
        Vec3::new(0.6, -0.6, 0.1),
        Vec3::new(-0.5, 0.4, 0.3).normalize(),
        0.15,
    );
    add(
        Shape::Disk {
            center,
            normal,
            radius,
        },
        Light::disk(center, normal, radius, Rgb::new(10.0, 15.0, 20.0)),
    );
    s.lights.push(Light::Point {
        position: Vec3::new(-0.5, -0.5, 0.3),
        intensity: Rgb::splat(0.3),
    });
    Scene::new(s.name, s.primitives, s.materials, s.lights, s.camera).unwrap()
}

fn settings(
    sampler: LightSamplerKind,
    emission: EmissionSamplerKind,
    roulette: Roulette,
) -> Settings {
    Settings {
        max_path_length: 6,
        radius_factor: 0.05,
        light_sampler: sampler,
        emission_sampler: emission,
        roulette,
        ..Settings::default()
    }
}

/// Runs the oracle for `algorithm` with every sampler and both roulettes (the
/// throughput-driven one from the second vertex, so that it plays on these short paths),
/// and requires every technique of the algorithm to have been checked with each sampler.
fn run(algorithm: Algorithm) {
    for sampler in LightSamplerKind::ALL {
        for (emission, roulette) in [
            (EmissionSamplerKind::Power, Roulette::SmallVcm),
            (
                EmissionSamplerKind::Uniform,
                Roulette::Throughput { start: 2 },
            ),
        ] {
            let settings = settings(sampler, emission, roulette);
            let mut all = Coverage::default();
            for projection in [Projection::Perspective, Projection::Orthographic] {
                let c = check_scene(&many_lights_scene(projection), algorithm, &settings, 40);
                assert!(c.checked > 0, "{sampler:?}: nothing checked");
                all.checked += c.checked;
                all.add_merges(&c);
                all.techniques.extend(c.techniques);
            }
            eprintln!(
                "{algorithm:?} {sampler:?} {emission:?} {roulette:?}: {} paths checked",
                all.checked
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
                assert!(
                    !used || all.techniques.iter().any(|(tech, _)| *tech == x),
                    "{algorithm:?} {sampler:?}: no {x:?} path checked"
                );
            }
            all.assert_merges_covered(&format!("{algorithm:?} {sampler:?}"));
        }
    }
}

#[test]
fn oracle_many_lights_bpt() {
    run(Algorithm::Bpt);
}

#[test]
fn oracle_many_lights_bpm() {
    run(Algorithm::Bpm);
}

#[test]
fn oracle_many_lights_vcm() {
    run(Algorithm::Vcm);
}
