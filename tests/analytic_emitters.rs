//! Analytic sphere and disk emitters in scene files: how the loader builds them, and
//! renders of each against the same shape finely tessellated into triangle lights (an OBJ
//! mesh): the same image within the noise and the tessellation's area difference, and
//! for the sphere seen from outside (cone sampling against uniform sampling of its
//! triangles) a clearly lower variance.

mod support;

use std::fs;
use std::path::Path;

use support::{render_iteration, TempDir};
use weld::camera::Projection;
use weld::geometry::Shape;
use weld::light::Light;
use weld::math::{Rgb, Vec3};
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

/// Loads scene text as the file `path` (meshes resolve against its directory).
fn load_at(text: &str, path: &Path) -> SceneFile {
    mitsuba::load_str(text, path, &quiet()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load(body: &str) -> SceneFile {
    load_at(
        &format!("<scene version=\"3.0.0\">{body}</scene>"),
        Path::new("inline.xml"),
    )
}

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).length() <= eps
}

// ---------------------------------------------------------------- the loader

#[test]
fn emitting_spheres_and_disks_are_analytic() {
    let s = load(
        r#"<shape type="sphere"><point name="center" value="1, 0, 0"/><float name="radius" value="0.5"/>
             <transform name="to_world"><scale value="2"/><translate y="1"/></transform>
             <emitter type="area"><rgb name="radiance" value="3"/></emitter></shape>
           <shape type="sphere"><boolean name="flip_normals" value="true"/>
             <transform name="to_world"><scale value="100"/></transform>
             <emitter type="area"><rgb name="radiance" value="0.3"/></emitter></shape>
           <shape type="disk">
             <transform name="to_world"><scale x="0.5" y="0.5" z="7"/><rotate x="1" angle="90"/><translate z="2"/></transform>
             <emitter type="area"><rgb name="radiance" value="4"/></emitter></shape>
           <shape type="disk"><boolean name="flip_normals" value="true"/>
             <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#,
    );
    assert_eq!(s.primitives.len(), 4);
    assert_eq!(s.lights.len(), 4);
    let other = |w: &&String| !w.contains("no <sensor>");
    assert!(
        s.warnings.iter().filter(other).count() == 0,
        "{:?}",
        s.warnings
    );
    // to_world applies after the centre and radius: centre (2, 1, 0), radius 1.
    match (s.primitives[0].shape, &s.lights[0]) {
        (Shape::Sphere { center, radius }, Light::Sphere { inward: false, .. }) => {
            assert!(close(center, Vec3::new(2.0, 1.0, 0.0), 1e-6) && (radius - 1.0).abs() < 1e-6);
        }
        other => panic!("{other:?}"),
    }
    match (s.primitives[1].shape, &s.lights[1]) {
        (Shape::Sphere { radius, .. }, Light::Sphere { inward: true, .. }) => {
            assert!((radius - 100.0).abs() < 1e-4)
        }
        other => panic!("{other:?}"),
    }
    // The disk rotated +90 degrees about x (+z to -y), moved up by 2; the scale along its
    // normal does not matter.
    match (s.primitives[2].shape, &s.lights[2]) {
        (
            Shape::Disk {
                center,
                normal,
                radius,
            },
            Light::Disk { frame, .. },
        ) => {
            assert!(close(center, Vec3::new(0.0, 0.0, 2.0), 1e-6));
            assert!(close(normal, -Vec3::Y, 1e-6) && close(frame.z, normal, 1e-6));
            assert!((radius - 0.5).abs() < 1e-6);
        }
        other => panic!("{other:?}"),
    }
    match s.primitives[3].shape {
        Shape::Disk { normal, .. } => assert!(close(normal, -Vec3::Z, 1e-6)),
        other => panic!("{other:?}"),
    }
    for (p, id) in s.primitives.iter().zip(0..) {
        assert_eq!(p.light, Some(id));
    }
}

#[test]
fn shapes_a_transform_deforms_stay_tessellated_with_a_warning() {
    let s = load(
        r#"<shape type="sphere"><transform name="to_world"><scale x="2" y="1" z="1"/></transform>
             <emitter type="area"/></shape>
           <shape type="disk"><transform name="to_world"><scale x="2" y="1" z="1"/></transform>
             <emitter type="area"/></shape>
           <shape type="sphere"><transform name="to_world"><scale x="1" y="3" z="1"/></transform></shape>"#,
    );
    let deformed = s
        .warnings
        .iter()
        .filter(|w| !w.contains("no <sensor>"))
        .count();
    assert_eq!(deformed, 3, "{:?}", s.warnings);
    assert!(
        s.warnings
            .iter()
            .all(|w| w.contains("tessellated") || w.contains("no <sensor>")),
        "{:?}",
        s.warnings
    );
    assert!(s
        .primitives
        .iter()
        .all(|p| matches!(p.shape, Shape::Triangle { .. })));
    assert!(s.lights.iter().all(|l| matches!(l, Light::Area { .. })));
    // The emitting sphere's and disk's triangles are lights, the other sphere's are not.
    let emitting = s.primitives.iter().filter(|p| p.light.is_some()).count();
    assert_eq!(emitting, s.lights.len());
    assert!(emitting < s.primitives.len());
}

// ---------------------------------------------------------------- analytic vs tessellated

/// A triangle mesh as OBJ text and its total area (f64).
struct Mesh {
    obj: String,
    area: f64,
}

fn obj(vertices: &[[f64; 3]], faces: &[[usize; 3]]) -> Mesh {
    let mut text = String::new();
    for v in vertices {
        text += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    let mut area = 0.0;
    for f in faces {
        text += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
        let [a, b, c] = f.map(|i| glam::DVec3::from(vertices[i]));
        area += 0.5 * (b - a).cross(c - a).length();
    }
    Mesh { obj: text, area }
}

/// The unit sphere as a UV grid of `rings` x `segments`, wound outwards.
fn sphere_mesh(rings: usize, segments: usize) -> Mesh {
    let mut v = vec![[0.0, 0.0, 1.0]];
    for i in 1..rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let ph = std::f64::consts::TAU * j as f64 / segments as f64;
            v.push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
        }
    }
    v.push([0.0, 0.0, -1.0]);
    let ring = |i: usize, j: usize| 1 + (i - 1) * segments + j % segments;
    let south = v.len() - 1;
    let mut f = Vec::new();
    for j in 0..segments {
        f.push([0, ring(1, j), ring(1, j + 1)]);
        f.push([south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
        for i in 1..rings - 1 {
            f.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            f.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    obj(&v, &f)
}

/// The unit disk in z = 0 as a fan of `segments` triangles, wound towards +z.
fn disk_mesh(segments: usize) -> Mesh {
    let mut v = vec![[0.0, 0.0, 0.0]];
    for j in 0..segments {
        let ph = std::f64::consts::TAU * j as f64 / segments as f64;
        v.push([ph.cos(), ph.sin(), 0.0]);
    }
    let f: Vec<[usize; 3]> = (0..segments)
        .map(|j| [0, 1 + j, 1 + (j + 1) % segments])
        .collect();
    obj(&v, &f)
}

/// A scene around an emitter given as `EMITTER_SHAPE` (its opening tag's type and the
/// parameters before the transform) and `to_world`: a diffuse floor and back wall seen
/// by a camera; `inside`: all of it inside the emitter (a sphere that emits inwards).
struct Case {
    name: &'static str,
    /// The emitter as an analytic shape (its `<shape>` element).
    analytic: String,
    /// The same as a mesh (`MESH` stands for the OBJ's file name).
    tessellated: String,
    /// Analytic area over the mesh's (the emitted power's ratio).
    area_ratio: f64,
    /// Whether the analytic light samples differently from its triangles (cone sampling),
    /// so that its variance must be lower.
    lower_variance: bool,
}

const EMITTER: &str = r#"<emitter type="area"><rgb name="radiance" value="RADIANCE"/></emitter>"#;

fn scene_text(emitter_shape: &str, camera_origin: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="{camera_origin}" target="0, 0, 0.3" up="0, 0, 1"/></transform>
    <film type="hdrfilm"><integer name="width" value="40"/><integer name="height" value="32"/><rfilter type="box"/></film>
  </sensor>
  <bsdf type="diffuse" id="grey"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
  <shape type="rectangle"><transform name="to_world"><scale value="2"/></transform><ref id="grey"/></shape>
  <shape type="rectangle"><transform name="to_world"><scale value="2"/><rotate x="1" angle="90"/><translate y="1.5" z="1"/></transform><ref id="grey"/></shape>
  {emitter_shape}
</scene>"#
    )
}

fn cases() -> Vec<Case> {
    let sphere = sphere_mesh(128, 256);
    let disk = disk_mesh(512);
    let sphere_at = "<transform name=\"to_world\"><scale value=\"0.3\"/><translate x=\"0.2\" z=\"0.7\"/></transform>";
    let big = "<transform name=\"to_world\"><scale value=\"6\"/></transform><boolean name=\"flip_normals\" value=\"true\"/>";
    let disk_at = "<transform name=\"to_world\"><scale value=\"0.35\"/><rotate x=\"1\" angle=\"150\"/><translate x=\"-0.3\" y=\"0.4\" z=\"1.2\"/></transform>";
    let e = |r: &str| EMITTER.replace("RADIANCE", r);
    let mesh = |t: &str, r: &str| {
        format!(
            "<shape type=\"obj\"><string name=\"filename\" value=\"MESH\"/>{t}{}</shape>",
            e(r)
        )
    };
    vec![
        Case {
            name: "sphere seen from outside",
            analytic: format!("<shape type=\"sphere\">{sphere_at}{}</shape>", e("6")),
            tessellated: mesh(sphere_at, "6"),
            area_ratio: 4.0 * std::f64::consts::PI / sphere.area,
            lower_variance: true,
        },
        Case {
            name: "inside an inward-emitting sphere",
            analytic: format!("<shape type=\"sphere\">{big}{}</shape>", e("0.8")),
            tessellated: mesh(big, "0.8"),
            area_ratio: 4.0 * std::f64::consts::PI / sphere.area,
            lower_variance: false,
        },
        Case {
            name: "disk",
            analytic: format!("<shape type=\"disk\">{disk_at}{}</shape>", e("8")),
            tessellated: mesh(disk_at, "8"),
            area_ratio: std::f64::consts::PI / disk.area,
            lower_variance: false,
        },
    ]
    .into_iter()
    .zip([sphere.obj.clone(), sphere.obj, disk.obj])
    .map(|(mut c, obj)| {
        c.tessellated = c.tessellated.replace("MESH", &obj_name(&obj));
        MESHES.with(|m| m.borrow_mut().push(obj));
        c
    })
    .collect()
}

thread_local! {
    /// The OBJ texts of [`cases`], written next to the scene by [`build`].
    static MESHES: std::cell::RefCell<Vec<String>> = const { std::cell::RefCell::new(Vec::new()) };
}

fn obj_name(obj: &str) -> String {
    format!("mesh-{}.obj", obj.len())
}

/// Builds the scene text with the camera at `camera` in `dir`, writing the meshes there.
fn build(dir: &Path, emitter_shape: &str, camera: &str) -> Scene {
    MESHES.with(|m| {
        for obj in m.borrow().iter() {
            fs::write(dir.join(obj_name(obj)), obj).unwrap();
        }
    });
    let path = dir.join("scene.xml");
    load_at(&scene_text(emitter_shape, camera), &path)
        .into_scene(
            "analytic".into(),
            CameraSettings {
                width: 40,
                height: 32,
                projection: Projection::Perspective,
            },
        )
        .unwrap()
}

/// Image mean (channel average) with its standard error from the spread of the
/// per-iteration means, and the mean over pixels of each pixel's per-iteration variance.
struct Noise {
    mean: f64,
    se: f64,
    pixel_variance: f64,
}

fn render(scene: &Scene, algorithm: Algorithm, iterations: u32) -> Noise {
    let n = (scene.camera.width * scene.camera.height) as usize;
    let settings = Settings {
        max_path_length: 4,
        ..Settings::default()
    };
    let mut pixels = vec![Rgb::ZERO; n];
    let (mut sum, mut sum2) = (vec![0.0f64; n], vec![0.0f64; n]);
    let (mut m1, mut m2) = (0.0f64, 0.0f64);
    for i in 0..iterations {
        render_iteration(scene, algorithm, &settings, i, &mut pixels);
        let mut m = 0.0;
        for (j, p) in pixels.iter().enumerate() {
            let v = (p.x as f64 + p.y as f64 + p.z as f64) / 3.0;
            assert!(v.is_finite() && v >= 0.0, "pixel {j}: {p:?}");
            sum[j] += v;
            sum2[j] += v * v;
            m += v / n as f64;
        }
        m1 += m;
        m2 += m * m;
    }
    let k = iterations as f64;
    let var = |s: f64, s2: f64| (s2 / k - (s / k).powi(2)).max(0.0) * k / (k - 1.0);
    Noise {
        mean: m1 / k,
        se: (var(m1, m2) / k).sqrt(),
        pixel_variance: sum
            .iter()
            .zip(&sum2)
            .map(|(s, s2)| var(*s, *s2))
            .sum::<f64>()
            / n as f64,
    }
}

/// Each emitter rendered analytically and tessellated by pt, bpt and vcm: the image means
/// agree within 5 standard errors plus the power the tessellation lacks (its area is
/// smaller than the shape's by `area_ratio - 1`, about 1e-4 here; the light it emits is
/// as much lower); for the sphere seen from outside the mean per-pixel variance of the
/// analytic render is below 0.75 times the tessellated one's with path tracing (measured
/// 0.61) and below 0.97 times with bpt and vcm (measured 0.91 for bpt; from 24 iterations
/// over 1280 pixels the estimate is good to a few per cent, and the seeds are fixed); for
/// the other two, whose analytic sampling is the same uniform area sampling as their
/// triangles', within 25 % of it.
#[test]
fn analytic_emitters_match_their_tessellation_with_less_noise() {
    let dir = TempDir::new("compare");
    for case in cases() {
        let camera = if case.lower_variance || case.name == "disk" {
            "0.3, -3.5, 1.6"
        } else {
            "0.3, -3, 1.4"
        };
        let analytic = build(&dir, &case.analytic, camera);
        let tessellated = build(&dir, &case.tessellated, camera);
        assert_eq!(analytic.lights.len(), 1, "{}", case.name);
        assert!(tessellated.lights.len() > 500, "{}", case.name);
        for algorithm in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
            let a = render(&analytic, algorithm, 24);
            let t = render(&tessellated, algorithm, 24);
            let power_gap = (case.area_ratio - 1.0).abs() * a.mean;
            let tol = 5.0 * (a.se * a.se + t.se * t.se).sqrt() + power_gap;
            let ratio = a.pixel_variance / t.pixel_variance;
            eprintln!(
                "{} {algorithm:?}: analytic {:.5} +- {:.5}, tessellated {:.5} +- {:.5} (tolerance {tol:.5}); pixel variance ratio {ratio:.3}",
                case.name, a.mean, a.se, t.mean, t.se
            );
            assert!(a.mean > 0.01, "{}: black image", case.name);
            assert!(
                (a.mean - t.mean).abs() <= tol,
                "{} {algorithm:?}: {} vs {} (tolerance {tol})",
                case.name,
                a.mean,
                t.mean
            );
            if case.lower_variance {
                // Path tracing relies on next event estimation alone; the bidirectional
                // algorithms weigh it against techniques the analytic light leaves alone.
                let bound = if algorithm == Algorithm::PathTracing {
                    0.75
                } else {
                    0.97
                };
                assert!(
                    ratio < bound,
                    "{} {algorithm:?}: variance ratio {ratio}",
                    case.name
                );
            } else {
                assert!(
                    (0.75..1.25).contains(&ratio),
                    "{} {algorithm:?}: variance ratio {ratio}",
                    case.name
                );
            }
        }
    }
}
