//! The light BVH's selection mass, sum over lights of P_sel(l | p, n), on random receivers
//! (points in a scene's bounds with random normals, and points on its surfaces with their
//! normals): what it is, a lower bound that the tests check, and the measurement
//! `light_bvh_mass_report` prints for the built-in scenes, the scene files and synthetic
//! scenes of many lights, with the median-split tree beside the default one
//! (`cargo test --release --lib light_bvh_mass_report -- --ignored --nocapture`).
//!
//! A receiver is *illuminable* when some light can send it light, occlusion aside: a
//! point of the light lies off the receiver's tangent plane (receivers take light on
//! both sides, as the BVH's |cos| does) and the receiver lies on the light's emitting
//! side (in front of a one-sided surface, outside an outward sphere, inside a spot's
//! cone). Lights at infinity illuminate every receiver.

use super::tests::many_lights;
use super::*;
use crate::camera::Projection;
use crate::geometry::Ray;
use crate::light::testing::sphere;
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec2};
use crate::scene::{CameraSettings, Scene, SceneSpec};

/// Whether `light` can send light to receiver `p` with normal `n` (module
/// documentation; `n = 0`: a receiver without a surface).
fn can_illuminate(light: &Light, scene_sphere: &SceneSphere, p: Vec3, n: Vec3) -> bool {
    let off_plane =
        |points: &[Vec3]| n == Vec3::ZERO || points.iter().any(|q| (*q - p).dot(n) != 0.0);
    let triangle = |p0: Vec3, e1: Vec3, e2: Vec3, normal: Vec3| {
        (p - p0).dot(normal) > 0.0 && off_plane(&[p0, p0 + e1, p0 + e2])
    };
    match *light {
        Light::Area {
            p0, e1, e2, frame, ..
        } => triangle(p0, e1, e2, frame.z),
        Light::TexturedArea(ref t) => triangle(t.p0, t.e1, t.e2, t.frame.z),
        Light::Disk {
            center,
            frame,
            radius,
            ..
        } => {
            let (x, y) = (frame.x * radius, frame.y * radius);
            (p - center).dot(frame.z) > 0.0
                && off_plane(&[center + x, center - x, center + y, center - y])
        }
        Light::Sphere {
            center,
            radius,
            inward,
            ..
        } => {
            let d = p.distance(center);
            if inward {
                d < radius
            } else {
                d > radius
            }
        }
        Light::Point { position, .. } => p != position && off_plane(&[position]),
        Light::Spot {
            position,
            frame,
            cos_cutoff,
            ..
        } => {
            p != position
                && (p - position).normalize().dot(frame.z) > cos_cutoff
                && off_plane(&[position])
        }
        Light::Projector(_) => {
            light
                .illuminate(scene_sphere, p, Vec2::splat(0.5))
                .is_some()
                && off_plane(&[light_position(light)])
        }
        Light::Directional { .. } | Light::Background { .. } | Light::EnvMap(_) => true,
    }
}

fn light_position(light: &Light) -> Vec3 {
    match light {
        Light::Projector(p) => p.position,
        _ => Vec3::ZERO,
    }
}

/// What a set of receivers shows of a tree's mass.
#[derive(Clone, Copy, Debug)]
struct MassStats {
    receivers: usize,
    illuminable: usize,
    /// Illuminable receivers whose mass is below 1 - 1e-5.
    lossy: usize,
    /// The smallest mass of an illuminable receiver.
    min_mass: f64,
    /// The mean of 1 - mass over the illuminable receivers.
    mean_loss: f64,
    /// The largest mass of any receiver (at most 1 but for rounding).
    max_mass: f64,
}

fn mass_stats(
    bvh: &LightBvh,
    lights: &[Light],
    s: &SceneSphere,
    receivers: &[(Vec3, Vec3)],
) -> MassStats {
    let mut st = MassStats {
        receivers: receivers.len(),
        illuminable: 0,
        lossy: 0,
        min_mass: 1.0,
        mean_loss: 0.0,
        max_mass: 0.0,
    };
    for &(p, n) in receivers {
        let mass = bvh.mass(p, n);
        st.max_mass = st.max_mass.max(mass);
        if !lights.iter().any(|l| can_illuminate(l, s, p, n)) {
            continue;
        }
        st.illuminable += 1;
        st.lossy += usize::from(mass < 1.0 - 1e-5);
        st.min_mass = st.min_mass.min(mass);
        st.mean_loss += 1.0 - mass;
    }
    st.mean_loss /= st.illuminable.max(1) as f64;
    st
}

/// `count` receivers in `bounds`: half at random points with random normals (one in ten
/// of those without a surface), half where random rays from random points meet `scene`'s
/// surfaces, with their geometric normals.
fn receivers(
    rng: &mut Rng,
    bounds: Aabb,
    scene: Option<&Scene>,
    count: usize,
) -> Vec<(Vec3, Vec3)> {
    let mut out = Vec::with_capacity(count);
    let extent = bounds.max - bounds.min;
    let mut tries = 0;
    while out.len() < count && tries < 20 * count {
        tries += 1;
        let p = bounds.min + rng.next_vec3() * extent;
        let n = loop {
            let v = rng.next_vec3() * 2.0 - Vec3::ONE;
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                break v.normalize();
            }
        };
        match scene {
            Some(scene) if out.len() % 2 == 1 => {
                if let Some(hit) = scene.intersect(&Ray::new(p, n)) {
                    out.push((hit.point.position, hit.point.normal));
                }
            }
            _ => out.push((p, if rng.next_f32() < 0.1 { Vec3::ZERO } else { n })),
        }
    }
    out
}

/// `count` small one-sided triangles (edges 0.005 to 0.05) at random points of the cube
/// [-1, 1]^3, facing random directions, their radiances over two decades.
fn random_emitters(rng: &mut Rng, count: usize) -> Vec<Light> {
    (0..count)
        .map(|_| {
            let c = rng.next_vec3() * 2.0 - Vec3::ONE;
            let size = 0.005 * 10f32.powf(rng.next_f32());
            let a = c + (rng.next_vec3() - Vec3::splat(0.5)) * size;
            let b = c + (rng.next_vec3() - Vec3::splat(0.5)) * size;
            Light::area(c, a, b, Rgb::splat(10f32.powf(2.0 * rng.next_f32())))
        })
        .collect()
}

/// A lamp: a sphere of radius 0.5 tessellated into `rings` x 2 `rings` quads (two
/// triangles each), every triangle emitting outwards.
fn lamp(rings: usize) -> Vec<Light> {
    let at = |i: usize, j: usize| {
        let theta = PI * i as f32 / rings as f32;
        let phi = PI * j as f32 / rings as f32;
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        ) * 0.5
    };
    let mut lights = Vec::new();
    for i in 0..rings {
        for j in 0..2 * rings {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            for t in [[a, b, c], [a, c, d]] {
                if (t[1] - t[0]).cross(t[2] - t[0]).length_squared() > 1e-12 {
                    lights.push(Light::area(t[0], t[1], t[2], Rgb::splat(5.0)));
                }
            }
        }
    }
    lights
}

/// The lights, scene sphere, receiver bounds and scene (for surface receivers) of a test
/// scene by name: a built-in scene or a scene file (`None` where the file is absent), or
/// one of the synthetic ones (`random-COUNT`: [`random_emitters`], `lamp-RINGS`: [`lamp`],
/// `many-lights`: the sampling tests' lights).
struct MassScene {
    name: String,
    lights: Vec<Light>,
    sphere: SceneSphere,
    bounds: Aabb,
    scene: Option<Scene>,
}

fn load(name: &str) -> Option<MassScene> {
    let cube = |r: f32| Aabb {
        min: Vec3::splat(-r),
        max: Vec3::splat(r),
    };
    let synthetic = |lights: Vec<Light>, bounds: Aabb| MassScene {
        name: name.to_string(),
        lights,
        sphere: SceneSphere {
            center: Vec3::ZERO,
            radius: 2.0,
        },
        bounds,
        scene: None,
    };
    if let Some(count) = name.strip_prefix("random-").and_then(|c| c.parse().ok()) {
        let lights = random_emitters(&mut Rng::new(0x37, 1, 0), count);
        return Some(synthetic(lights, cube(1.2)));
    }
    if let Some(rings) = name.strip_prefix("lamp-").and_then(|c| c.parse().ok()) {
        return Some(synthetic(lamp(rings), cube(1.5)));
    }
    if name == "many-lights" {
        let lights = many_lights(&mut Rng::new(0x25, 0, 0));
        return Some(synthetic(lights, cube(3.0)));
    }
    let spec = SceneSpec::parse(name).ok()?;
    if let SceneSpec::File(path) = &spec {
        if !path.exists() {
            return None;
        }
    }
    let cam = CameraSettings {
        width: 8,
        height: 8,
        projection: Projection::Perspective,
    };
    let scene = spec.build(cam).ok()?;
    let bounds = scene
        .primitives
        .iter()
        .fold(Aabb::EMPTY, |b, p| b.union(p.shape.bounds()));
    Some(MassScene {
        name: name.to_string(),
        lights: scene.lights.clone(),
        sphere: scene.sphere,
        bounds,
        scene: Some(scene),
    })
}

fn data(rel: &str) -> String {
    format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"))
}

/// The scenes the fast test checks: every kind of light, one to a few hundred of them.
fn fast_scenes() -> Vec<String> {
    let mut names: Vec<String> = [
        "random-300",
        "lamp-8",
        "many-lights",
        "cornell:light-ceiling+light-sun+light-point+light-background+large-glass",
        "smallvcm-2",
    ]
    .map(String::from)
    .to_vec();
    names.push(data("tests/data/veach-mis.xml"));
    names
}

/// The lower bound on the mass of every illuminable receiver that the descent which
/// looks ahead without limit guarantees, and that pbrt-v4's descent (the default) meets on
/// scenes of at most [`FEW_LIGHTS`] lights (module documentation, docs/algorithms.md).
const MASS_BOUND: f64 = 1.0 - 1e-5;

/// The scenes on which the default descent keeps [`MASS_BOUND`].
const FEW_LIGHTS: usize = 12;

/// For seeded random receivers on the fast scenes: every illuminable receiver's mass is at
/// least [`MASS_BOUND`] with the unlimited lookahead, and with the default descent where
/// the scene has at most [`FEW_LIGHTS`] lights; no receiver's mass exceeds one but for
/// rounding.
#[test]
fn mass_of_illuminable_receivers_is_at_least_the_bound() {
    for name in fast_scenes() {
        let Some(sc) = load(&name) else {
            continue;
        };
        let mut rng = Rng::new(0x37, 2, 0);
        let count = if sc.lights.len() > 100 { 60 } else { 300 };
        let rs = receivers(&mut rng, sc.bounds, sc.scene.as_ref(), count);
        let default = LightBvh::build(&sc.lights, &sc.sphere);
        let exact = default.clone().with_lookahead(u32::MAX);
        for (bvh, bounded) in [(&default, sc.lights.len() <= FEW_LIGHTS), (&exact, true)] {
            let st = mass_stats(bvh, &sc.lights, &sc.sphere, &rs);
            assert!(st.illuminable > rs.len() / 4, "{}: {st:?}", sc.name);
            assert!(st.max_mass <= 1.0 + 1e-5, "{}: {st:?}", sc.name);
            // Looking ahead, the sampled probability is still the pdf.
            for (k, &(p, n)) in rs.iter().enumerate().take(20) {
                if let Some((l, pmf)) = bvh.sample(p, n, (k as f32 + 0.5) / 20.0) {
                    assert_eq!(pmf, bvh.pdf(l, p, n), "{} light {l}", sc.name);
                }
            }
            if bounded {
                let look = bvh.lookahead;
                assert!(
                    st.min_mass >= MASS_BOUND,
                    "{} (lookahead {look}): {st:?}",
                    sc.name
                );
            }
        }
    }
}

/// Prints, per scene and build, the receivers, the illuminable ones, those of them whose
/// mass is below 1 - 1e-5, the smallest mass among them and their mean loss.
#[test]
#[ignore]
fn light_bvh_mass_report() {
    let mut names: Vec<String> = ["random-1000", "lamp-16"].map(String::from).to_vec();
    names.extend(fast_scenes());
    for rel in [
        "tests/data/cornell-scene/cornell.xml",
        "../shared/scenes/cornell/cornell.xml",
        "../shared/scenes/cbox/cbox.xml",
        "../shared/scenes/spaceship/spaceship.xml",
    ] {
        names.push(data(rel));
    }
    for n in [
        "cornell",
        "smallvcm-0",
        "smallvcm-1",
        "smallvcm-3",
        "furnace",
    ] {
        names.push(n.to_string());
    }
    println!("| scene | lights | build | receivers | illuminable | mass < 1 - 1e-5 | min mass | mean loss | ns per choice |");
    println!("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    for name in names {
        let Some(sc) = load(&name) else {
            println!("| {name} | absent |");
            continue;
        };
        let mut rng = Rng::new(0x37, 3, 0);
        let rs = receivers(&mut rng, sc.bounds, sc.scene.as_ref(), 4000);
        for (split, lookahead) in [
            (Split::Median, 0),
            (Split::SahOrientation, 0),
            (Split::SahOrientation, 16),
            (Split::SahOrientation, 64),
            (Split::SahOrientation, u32::MAX),
        ] {
            let bvh = LightBvh::build_with(&sc.lights, &sc.sphere, split).with_lookahead(lookahead);
            let st = mass_stats(&bvh, &sc.lights, &sc.sphere, &rs);
            // The time of a choice, over 50 per receiver.
            let start = std::time::Instant::now();
            let mut chosen = 0u32;
            for (k, &(p, n)) in rs.iter().enumerate() {
                for j in 0..50 {
                    let u = ((k * 50 + j) as f32 * 0.618_034).fract();
                    chosen = chosen.wrapping_add(bvh.sample(p, n, u).map_or(0, |c| c.0));
                }
            }
            let ns = start.elapsed().as_nanos() as f64 / (rs.len() * 50) as f64;
            std::hint::black_box(chosen);
            println!(
                "| {} | {} | {split:?}, lookahead {lookahead} | {} | {} | {} ({:.2} %) | {:.6} | {:.2e} | {ns:.0} |",
                sc.name.replace(env!("CARGO_MANIFEST_DIR"), "."),
                sc.lights.len(),
                st.receivers,
                st.illuminable,
                st.lossy,
                100.0 * st.lossy as f64 / st.illuminable.max(1) as f64,
                st.min_mass,
                st.mean_loss
            );
        }
    }
}

/// The test can fail: with an importance that bounds a node's lights too loosely, a
/// descent that does not look ahead enters subtrees that reach nothing, and the bound is
/// violated on the lamp; looking ahead without limit keeps it.
#[test]
fn a_tree_that_loses_mass_fails_the_bound() {
    let lights = lamp(8);
    let s = sphere();
    let mut bvh = LightBvh::build(&lights, &s).with_lookahead(0);
    // Every interior node claims every direction: its importance never vanishes.
    for node in bvh.nodes.iter_mut().filter(|n| !n.leaf) {
        node.bounds.cone = Cone::SPHERE;
    }
    let mut rng = Rng::new(0x37, 4, 0);
    let cube = Aabb {
        min: Vec3::splat(-1.5),
        max: Vec3::splat(1.5),
    };
    let rs = receivers(&mut rng, cube, None, 200);
    let st = mass_stats(&bvh, &lights, &s, &rs);
    assert!(st.min_mass < MASS_BOUND && st.lossy > 10, "{st:?}");
    let st = mass_stats(&bvh.with_lookahead(u32::MAX), &lights, &s, &rs);
    assert!(st.min_mass >= MASS_BOUND, "{st:?}");
}
