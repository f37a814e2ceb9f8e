//! Mitsuba's `shapegroup` and `instance`: a scene with four instances of a group renders
//! as the same scene with the group's shapes copied per instance (flattened), with `pt`,
//! `bpt` and `vcm`, and the three algorithms agree on it; rays of every kind find the same
//! surfaces in both; what Mitsuba refuses is refused.

mod support;

use std::path::{Path, PathBuf};

use support::*;
use weld::camera::Projection;
use weld::geometry::Ray;
use weld::math::rng::Rng;
use weld::math::sampling::uniform_sphere;
use weld::math::Vec3;
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::{CameraSettings, Scene, SceneSpec};
use weld::transport::{Algorithm, Settings};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mitsuba36/instances")
        .join(name)
}

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

const CAM: CameraSettings = CameraSettings {
    width: 32,
    height: 32,
    projection: Projection::Perspective,
};

fn scene(name: &str) -> Scene {
    SceneSpec::File(data(name))
        .build_with(CAM, &quiet())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn stats(scene: &Scene, a: Algorithm, iterations: usize) -> Stats {
    let settings = Settings {
        max_path_length: 5,
        ..Settings::default()
    };
    render_stats(scene, a, &settings, iterations)
}

/// The instanced scene holds its four instances and no copy of the group's shapes; the
/// flattened one holds the copies.
#[test]
fn the_instanced_scene_holds_instances_not_copies() {
    let inst = scene("instanced.xml");
    let flat = scene("flattened.xml");
    let instances = inst.instances().expect("instances");
    assert_eq!(instances.len(), 4);
    // Floor and light: two triangles each; the copies: a cube, a sphere, a rectangle.
    assert_eq!(inst.primitives.len(), 4);
    assert_eq!(flat.primitives.len(), 4 + 4 * (12 + 1 + 2));
    assert!(flat.instances().is_none());
    assert!((inst.sphere.radius - flat.sphere.radius).abs() < 1e-3 * flat.sphere.radius);
}

/// Camera-like rays from everywhere (closest hits) and shadow segments between the hits
/// (bounded) and towards the sky (unbounded): the same answers in both scenes, within
/// rounding.
#[test]
fn rays_of_every_kind_see_the_same_surfaces() {
    let inst = scene("instanced.xml");
    let flat = scene("flattened.xml");
    let mut rng = Rng::new(36, 7, 0);
    let (mut hits, mut differ, n) = (0, 0, 20_000);
    let mut points = Vec::new();
    for _ in 0..n {
        let o = Vec3::new(0.0, 0.0, 1.0) + (rng.next_vec3() - 0.5) * Vec3::new(6.0, 6.0, 2.0);
        let d = uniform_sphere(rng.next_vec2()).0;
        let ray = Ray::new(o, d);
        match (inst.intersect(&ray), flat.intersect(&ray)) {
            (Some(a), Some(b)) => {
                if (a.t - b.t).abs() > 1e-3 * (1.0 + b.t) || a.material != b.material {
                    differ += 1;
                    continue;
                }
                hits += 1;
                assert!((a.point.position - b.point.position).length() < 1e-3);
                assert!(
                    (a.point.normal - b.point.normal).length() < 1e-3,
                    "{} vs {}",
                    a.point.normal,
                    b.point.normal
                );
                assert!((a.shading_normal - b.shading_normal).length() < 1e-3);
                assert_eq!(a.light, b.light);
                points.push((a.point.position, a.point.normal));
            }
            (None, None) => {}
            _ => differ += 1,
        }
    }
    assert!(hits > n / 4, "{hits} hits");
    assert!(differ <= n / 1000, "{differ} of {n} rays differ");
    let (mut blocked, mut differ) = (0, 0);
    for pair in points.windows(2) {
        let ((p, np), (q, _)) = (pair[0], pair[1]);
        let v = q - p;
        let dist = v.length();
        if np.dot(v).abs() < 1e-3 * dist {
            continue;
        }
        let a = inst.occluded(p, np, v / dist, dist);
        blocked += usize::from(a);
        differ += usize::from(a != flat.occluded(p, np, v / dist, dist));
        let up = Vec3::new(0.1, 0.2, 1.0).normalize();
        let sky = inst.occluded(p, np, up, f32::INFINITY);
        differ += usize::from(sky != flat.occluded(p, np, up, f32::INFINITY));
    }
    assert!(blocked > points.len() / 20, "{blocked} blocked");
    assert!(
        differ <= points.len() / 500,
        "{differ} shadow answers differ"
    );
}

/// The instanced-versus-flattened check: every block within one standard error plus
/// 0.5 % of the image mean.
fn same_image(label: &str, a: &Stats, b: &Stats) {
    assert_blocks_agree(label, a, b, 1.0, 0.005, None);
}

/// Instanced and flattened images agree block by block with `pt`, `bpt` and `vcm`, and
/// the three algorithms agree on the instanced scene. The two scenes are rendered with the
/// same seeds and only rounding separates their paths, so their blocks must agree within
/// one standard error (plus 0.5 % of the mean), far tighter than independent renders.
#[test]
fn instanced_renders_as_flattened_with_every_algorithm() {
    let inst = scene("instanced.xml");
    let flat = scene("flattened.xml");
    let mut by_algorithm = Vec::new();
    for a in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        let si = stats(&inst, a, 24);
        let sf = stats(&flat, a, 24);
        assert!(si.mean > 0.01, "{a:?}: the image is lit");
        same_image(&format!("{a:?}: instanced vs flattened"), &si, &sf);
        by_algorithm.push((a, si));
    }
    let (_, pt) = &by_algorithm[0];
    for (a, s) in &by_algorithm[1..] {
        assert_blocks_agree(&format!("{a:?} vs pt (instanced)"), s, pt, 5.0, 0.01, None);
    }
}

/// A wrong instance (a shifted transform) is told apart from the flattened copy: the
/// comparison above can fail.
#[test]
fn a_misplaced_instance_is_detected() {
    let text = std::fs::read_to_string(data("instanced.xml")).unwrap();
    let moved = text.replacen(
        r#"<translate x="-1.4" y="0.2"/>"#,
        r#"<translate x="-1.1" y="0.2"/>"#,
        1,
    );
    assert_ne!(moved, text);
    let inst = mitsuba::load_str(&moved, &data("moved.xml"), &quiet())
        .unwrap()
        .into_scene("moved".into(), CAM)
        .unwrap();
    let flat = scene("flattened.xml");
    let si = stats(&inst, Algorithm::PathTracing, 24);
    let sf = stats(&flat, Algorithm::PathTracing, 24);
    let r = std::panic::catch_unwind(|| same_image("moved", &si, &sf));
    assert!(r.is_err(), "a moved instance must make some block differ");
}

fn refusal(body: &str) -> String {
    let text = format!(
        r#"<scene version="3.0.0">
  <emitter type="constant"/>
  <bsdf type="diffuse" id="grey"/>
  {body}
</scene>"#
    );
    match mitsuba::load_str(&text, Path::new("inline.xml"), &quiet()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// Mitsuba refuses emitters in shape groups, nested instancing, other objects in a
/// group or an instance, and an instance without (or with two) shape groups; so does
/// Weld, saying why.
#[test]
fn what_mitsuba_refuses_is_refused() {
    let cube = r#"<shape type="cube"><ref id="grey"/></shape>"#;
    let cases = [
        (
            r#"<shape type="shapegroup" id="g"><shape type="sphere"><emitter type="area"/></shape></shape>"#.to_string(),
            "instancing of emitters is not supported",
        ),
        (
            r#"<shape type="shapegroup" id="g"><emitter type="point"/></shape>"#.to_string(),
            "a shape group holds shapes only",
        ),
        (
            format!(r#"<shape type="shapegroup" id="a">{cube}</shape>
               <shape type="shapegroup" id="g"><shape type="instance"><ref id="a"/></shape></shape>"#),
            "nested instancing is not permitted",
        ),
        (
            format!(r#"<shape type="shapegroup" id="g"><shape type="shapegroup">{cube}</shape></shape>"#),
            "nested instancing is not permitted",
        ),
        (
            r#"<shape type="instance"><transform name="to_world"><translate x="1"/></transform></shape>"#.to_string(),
            "an instance needs a shapegroup",
        ),
        (
            format!(r#"<shape type="shapegroup" id="g">{cube}</shape>
               <shape type="instance"><ref id="g"/><ref id="g"/></shape>"#),
            "more than one shapegroup",
        ),
        (
            format!(r#"<shape type="shapegroup" id="g">{cube}</shape>
               <shape type="instance"><ref id="g"/><ref id="grey"/></shape>"#),
            "only a shapegroup can be placed by an instance",
        ),
        (
            format!(r#"<shape type="shapegroup" id="g">{cube}</shape>
               <shape type="instance"><ref id="g"/><transform name="to_world"><scale x="0"/></transform></shape>"#),
            "invertible affine",
        ),
        (
            format!(r#"<shape type="shapegroup" id="g">{cube}</shape>
               <shape type="instance"><ref id="g"/><transform name="to_world"><scale value="1e17"/><translate x="1e18"/></transform></shape>"#),
            "extent",
        ),
    ];
    for (body, want) in cases {
        let e = refusal(&body);
        assert!(e.contains(want), "{body}\n-> {e}\n(expected '{want}')");
    }
}

/// A group read once serves every instance, and a group without instances draws nothing.
#[test]
fn groups_are_shared_and_invisible_alone() {
    let text = r#"<scene version="3.0.0">
  <emitter type="constant"/>
  <shape type="shapegroup" id="g"><shape type="cube"/><shape type="sphere"/></shape>
  <shape type="shapegroup" id="unused"><shape type="cube"/></shape>
  <shape type="instance"><ref id="g"/></shape>
  <shape type="instance"><ref id="g"/><transform name="to_world"><translate x="3"/></transform></shape>
</scene>"#;
    let s = mitsuba::load_str(text, Path::new("inline.xml"), &quiet()).unwrap();
    assert!(
        s.primitives.is_empty(),
        "a group's shapes are not the scene's own"
    );
    let scene = s.into_scene("g".into(), CAM).unwrap();
    let i = scene.instances().unwrap();
    assert_eq!(i.len(), 2);
    let hit = scene
        .intersect(&Ray::new(Vec3::new(3.0, -5.0, 0.0), Vec3::Y))
        .unwrap();
    assert!((hit.t - 4.0).abs() < 1e-4, "{}", hit.t);
    assert!(scene
        .intersect(&Ray::new(Vec3::new(6.0, -5.0, 0.0), Vec3::Y))
        .is_none());
}
