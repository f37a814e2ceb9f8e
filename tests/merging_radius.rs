//! The camera-aware merging radius (the scene files' default, `--radius-mode camera`):
//! what the camera does not see does not change it, and VCM stays in agreement with path
//! tracing when large stray geometry is added to a scene (with the scene-bound radius of
//! SmallVCM's rule, such geometry inflated the radius and biased VCM by tens of percent).

mod support;

use support::*;
use weld::camera::Projection;
use weld::geometry::{Primitive, Shape};
use weld::scene::{CameraSettings, Scene, SceneSpec};
use weld::transport::vcm::Iteration;
use weld::transport::{Algorithm, RadiusMode, Settings};

fn cornell(w: u32, h: u32) -> Scene {
    box_scene("cornell", w, h)
}

fn box_scene(name: &str, w: u32, h: u32) -> Scene {
    SceneSpec::parse(name)
        .unwrap()
        .build(CameraSettings {
            width: w,
            height: h,
            projection: Projection::Perspective,
        })
        .unwrap()
}

/// `s` with a huge triangle far behind the camera, facing away from the box (the
/// camera never sees it, and its material is the box's first, a diffuse white: it does
/// take part in light transport, but light reaching it through the box's open front only,
/// and it is a hundred units away). The scene's bounding sphere grows a hundredfold.
fn with_stray_triangle(s: Scene) -> Scene {
    let back = s.camera.position - s.camera.forward * 100.0;
    let (r, u) = (s.camera.right * 300.0, s.camera.up * 300.0);
    let mut primitives = s.primitives.clone();
    primitives.push(Primitive {
        shape: Shape::Triangle {
            a: back - r - u,
            b: back - u + r,
            c: back + u,
        },
        material: 0,
        light: None,
    });
    Scene::new(
        s.name.clone(),
        primitives,
        s.materials.clone(),
        s.lights.clone(),
        s.camera.clone(),
    )
    .unwrap()
}

fn camera_settings() -> Settings {
    Settings {
        radius_mode: RadiusMode::Camera,
        ..Settings::default()
    }
}

#[test]
fn unseen_geometry_does_not_change_the_camera_radius() {
    // The box without its mirror and glass spheres: the camera sees only the walls (with
    // the mirror sphere, rays through it reach the triangle behind the camera, which the
    // camera then does see).
    let name = "cornell:light-ceiling";
    let plain = box_scene(name, 48, 48);
    let stray = with_stray_triangle(box_scene(name, 48, 48));
    assert!(stray.sphere.radius > 30.0 * plain.sphere.radius);
    let settings = camera_settings();
    for i in [0u32, 5] {
        let a = Iteration::new(&plain, Algorithm::Vcm, &settings, i).unwrap();
        let b = Iteration::new(&stray, Algorithm::Vcm, &settings, i).unwrap();
        // Equal up to rounding: with the triangle, the walls are not on the faces of the
        // scene's bounds, so they are hit by the triangle test instead of the
        // rectangle slab test, whose distances differ in the last place.
        let close = |x: f32, y: f32| (x / y - 1.0).abs() < 1e-5;
        assert!(
            close(a.radius, b.radius),
            "iteration {i}: {} {}",
            a.radius,
            b.radius
        );
        assert!(close(a.max_radius, b.max_radius), "iteration {i}");
    }
    // SmallVCM's rule follows the bounds (why it is not the scene files' default).
    let scene_mode = Settings::default();
    let a = Iteration::new(&plain, Algorithm::Vcm, &scene_mode, 0).unwrap();
    let b = Iteration::new(&stray, Algorithm::Vcm, &scene_mode, 0).unwrap();
    assert!(b.radius > 30.0 * a.radius, "{} {}", a.radius, b.radius);
}

#[test]
fn camera_radius_is_about_a_pixel_and_halves_with_twice_the_resolution() {
    let settings = camera_settings();
    let a = cornell(40, 40);
    let b = cornell(80, 80);
    let ra = Iteration::new(&a, Algorithm::Vcm, &settings, 0)
        .unwrap()
        .radius;
    let rb = Iteration::new(&b, Algorithm::Vcm, &settings, 0)
        .unwrap()
        .radius;
    assert!((ra / rb - 2.0).abs() < 0.1, "{ra} {rb}");
}

/// VCM with the camera radius agrees with path tracing, with and without the stray
/// triangle: image means within 5 standard errors + 1 %, 8 x 8 blocks within 5 standard
/// errors + 1 % of the larger mean (the radius is about a pixel, so merging's blur is
/// well below the noise at this resolution).
#[test]
fn vcm_agrees_with_pt_with_stray_geometry() {
    let settings = camera_settings();
    for (label, scene) in [
        ("cornell", cornell(32, 32)),
        (
            "cornell + stray triangle",
            with_stray_triangle(cornell(32, 32)),
        ),
    ] {
        let pt = render_stats(&scene, Algorithm::PathTracing, &settings, 256);
        let vcm = render_stats(&scene, Algorithm::Vcm, &settings, 96);
        println!(
            "{label}: pt {} +- {}, vcm {} +- {}",
            pt.mean, pt.mean_se, vcm.mean, vcm.mean_se
        );
        assert_means_agree(&format!("{label} pt vs vcm"), &pt, &vcm, 5.0, 0.01);
        assert_blocks_agree(&format!("{label} pt vs vcm"), &pt, &vcm, 5.0, 0.01, None);
    }
}

#[test]
fn scene_and_pixel_modes_keep_their_meaning() {
    // The presets' rule (scene mode) and the pixel mode's base radius are SmallVCM's
    // r_0 = 0.003 * scene radius, shrinking.
    let s = cornell(32, 32);
    let scene_mode = Settings::default();
    let it = Iteration::new(&s, Algorithm::Vcm, &scene_mode, 3).unwrap();
    let expected = 0.003 * s.sphere.radius / 4f32.powf(0.125);
    assert!((it.radius / expected - 1.0).abs() < 1e-6);
    let pixel = Settings {
        radius_mode: RadiusMode::Pixel,
        ..Settings::default()
    };
    let it = Iteration::new(&s, Algorithm::Vcm, &pixel, 3).unwrap();
    assert!((it.radius / expected - 1.0).abs() < 1e-6);
    assert!((it.max_radius / it.radius - 2.0).abs() < 1e-6);
}

/// On the command line a scene file defaults to the camera radius and a built-in preset
/// to the scene radius; `global` still names the scene radius; `--radius-factor` is in
/// pixel footprints for the camera mode.
#[test]
fn command_line_defaults_and_names() {
    let dir = TempDir::new("cli");
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/cornell-scene/cornell.xml"
    );
    let render = |scene: &str, extra: &[&str], out: &str| -> Vec<u8> {
        let mut args = vec!["render", scene, "-r", "24x24", "-i", "2", "-o", out];
        args.extend(extra);
        ok(&dir, &args);
        std::fs::read(dir.join(out)).unwrap()
    };
    let file_default = render(file, &[], "a.pfm");
    assert_eq!(
        file_default,
        render(file, &["--radius-mode", "camera"], "b.pfm")
    );
    assert_ne!(
        file_default,
        render(file, &["--radius-mode", "scene"], "c.pfm")
    );
    assert_eq!(
        file_default,
        render(
            file,
            &["--radius-mode", "camera", "--radius-factor", "1"],
            "d.pfm"
        )
    );
    assert_ne!(
        file_default,
        render(file, &["--radius-factor", "2"], "e.pfm")
    );
    let preset = render("cornell", &[], "f.pfm");
    assert_eq!(
        preset,
        render("cornell", &["--radius-mode", "scene"], "g.pfm")
    );
    assert_eq!(
        preset,
        render("cornell", &["--radius-mode", "global"], "h.pfm")
    );
    assert_ne!(
        preset,
        render("cornell", &["--radius-mode", "camera"], "i.pfm")
    );
}
