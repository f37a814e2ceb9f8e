//! Mitsuba 3's `thinlens` sensor and analytic shapes in scene files: how the loader
//! reads them, and renders that must agree (pt, bpt and vcm block by block on a
//! defocused scene and on one of analytic disks and a mesh without vertex normals; a
//! thin lens of aperture 0 bit for bit with the perspective camera, a tiny one within the
//! noise).
//!
//! Tolerance of the agreement tests: 5 standard errors of the 8 x 8 block means (from
//! the spread of the per-iteration estimates) plus 1 % of the image mean.

mod support;

use std::path::{Path, PathBuf};

use support::*;
use weld::math::Rgb;
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mitsuba36")
        .join(name)
}

fn options(defines: &[(&str, &str)]) -> FileOptions {
    FileOptions {
        quiet: true,
        defines: defines
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect(),
        ..Default::default()
    }
}

fn scene_of(file: SceneFile) -> Scene {
    let s = file.settings();
    file.into_scene(
        "test".into(),
        CameraSettings {
            width: s.width,
            height: s.height,
            projection: s.projection,
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The defocused scene with `$aperture` and `$focus` set.
fn defocus(aperture: &str, focus: &str) -> Scene {
    let path = data("camera/defocus.xml");
    let opts = options(&[("aperture", aperture), ("focus", focus)]);
    scene_of(mitsuba::load(&path, &opts).unwrap_or_else(|e| panic!("{e}")))
}

/// The defocused scene's text with the sensor turned into a perspective one.
fn perspective_text() -> String {
    let text = std::fs::read_to_string(data("camera/defocus.xml")).unwrap();
    let text = text.replace("type=\"thinlens\"", "type=\"perspective\"");
    let mut out = String::new();
    for line in text.lines() {
        if !line.contains("aperture_radius") && !line.contains("focus_distance") {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

fn perspective() -> Scene {
    let path = data("camera/perspective.xml");
    scene_of(mitsuba::load_str(&perspective_text(), &path, &options(&[])).unwrap())
}

fn load_err(body: &str) -> String {
    let text = format!("<scene version=\"3.0.0\">{body}<emitter type=\"constant\"/></scene>");
    match mitsuba::load_str(&text, Path::new("inline.xml"), &options(&[])) {
        Ok(_) => panic!("loaded: {body}"),
        Err(e) => e.to_string(),
    }
}

fn settings() -> Settings {
    Settings {
        radius_factor: 0.01,
        ..Settings::default()
    }
}

// ---------------------------------------------------------------- thin lens: loader

#[test]
fn thinlens_reads_its_lens() {
    let s = defocus("0.3", "4");
    let lens = s.camera.lens.expect("a thin lens");
    assert_eq!(lens.radius, 0.3);
    assert_eq!(lens.focus_distance, 4.0);
    let p = perspective();
    assert!(p.camera.lens.is_none());
    // Aperture 0 is the pinhole.
    assert!(defocus("0", "4").camera.lens.is_none());
}

#[test]
fn thinlens_refuses_bad_parameters() {
    let sensor = |params: &str, transform: &str| {
        format!(
            "<sensor type=\"thinlens\">{params}<transform name=\"to_world\">{transform}</transform></sensor>"
        )
    };
    let e = load_err(&sensor("", ""));
    assert!(e.contains("aperture_radius"), "{e}");
    let e = load_err(&sensor(
        "<float name=\"aperture_radius\" value=\"-1\"/>",
        "",
    ));
    assert!(e.contains("aperture_radius"), "{e}");
    let e = load_err(&sensor(
        "<float name=\"aperture_radius\" value=\"0.1\"/><float name=\"focus_distance\" value=\"0\"/>",
        "",
    ));
    assert!(e.contains("focus_distance"), "{e}");
    let e = load_err(&sensor(
        "<float name=\"aperture_radius\" value=\"0.1\"/>",
        "<scale value=\"2\"/>",
    ));
    assert!(e.contains("scale"), "{e}");
    // The telecentric lens stays refused.
    let e = load_err(
        "<sensor type=\"telecentric\"><float name=\"aperture_radius\" value=\"0.1\"/></sensor>",
    );
    assert!(e.contains("telecentric"), "{e}");
}

// ---------------------------------------------------------------- thin lens: renders

#[test]
fn thinlens_with_aperture_zero_renders_as_perspective_bit_for_bit() {
    let (a, b) = (defocus("0", "4"), perspective());
    for algorithm in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        let n = (a.camera.width * a.camera.height) as usize;
        let (mut pa, mut pb) = (vec![Rgb::ZERO; n], vec![Rgb::ZERO; n]);
        for i in 0..2 {
            render_iteration(&a, algorithm, &settings(), i, &mut pa);
            render_iteration(&b, algorithm, &settings(), i, &mut pb);
            let bits = |p: &[Rgb]| -> Vec<[u32; 3]> {
                p.iter()
                    .map(|c| [c.x.to_bits(), c.y.to_bits(), c.z.to_bits()])
                    .collect()
            };
            assert!(bits(&pa) == bits(&pb), "{algorithm:?} iteration {i}");
        }
    }
}

#[test]
fn thinlens_with_a_tiny_aperture_agrees_with_perspective() {
    let (a, b) = (defocus("1e-4", "4"), perspective());
    assert!(a.camera.lens.is_some());
    for algorithm in [Algorithm::Bpt, Algorithm::Vcm] {
        let sa = render_stats(&a, algorithm, &settings(), 48);
        let sb = render_stats(&b, algorithm, &settings(), 48);
        assert_blocks_agree(
            &format!("{algorithm:?} tiny lens vs pinhole"),
            &sa,
            &sb,
            5.0,
            0.01,
            None,
        );
    }
}

#[test]
fn pt_bpt_and_vcm_agree_through_a_thin_lens() {
    let s = defocus("0.3", "4");
    let pt = render_stats(&s, Algorithm::PathTracing, &settings(), 96);
    let bpt = render_stats(&s, Algorithm::Bpt, &settings(), 64);
    let vcm = render_stats(&s, Algorithm::Vcm, &settings(), 64);
    assert_blocks_agree("thin lens pt vs bpt", &pt, &bpt, 5.0, 0.01, None);
    assert_blocks_agree("thin lens pt vs vcm", &pt, &vcm, 5.0, 0.01, None);
    assert_blocks_agree("thin lens bpt vs vcm", &bpt, &vcm, 5.0, 0.01, None);
    // Light tracing alone (every light vertex connected to a lens point) too.
    let lt = render_stats(&s, Algorithm::LightTracing, &settings(), 64);
    assert_blocks_agree("thin lens pt vs light tracing", &pt, &lt, 5.0, 0.01, None);
}

#[test]
fn a_wide_aperture_blurs_what_is_out_of_focus() {
    // The lens is used: focused far behind the scene with a wide aperture, the image
    // differs from the pinhole's by far more than the noise somewhere.
    let blurred = render_stats(
        &defocus("0.4", "40"),
        Algorithm::PathTracing,
        &settings(),
        64,
    );
    let sharp = render_stats(&perspective(), Algorithm::PathTracing, &settings(), 64);
    let worst = (0..blurred.block_mean.len())
        .map(|i| {
            let se = (blurred.block_se[i].powi(2) + sharp.block_se[i].powi(2)).sqrt();
            (blurred.block_mean[i] - sharp.block_mean[i]).abs() / se.max(1e-12)
        })
        .fold(0.0f64, f64::max);
    assert!(
        worst > 10.0,
        "largest block difference {worst} standard errors"
    );
}

// ---------------------------------------------------------------- shapes

/// The scene of analytic non-emitting disks and a mesh without vertex normals.
fn disks_and_smooth_mesh() -> SceneFile {
    mitsuba::load(&data("shapes/disk_smooth.xml"), &options(&[])).unwrap_or_else(|e| panic!("{e}"))
}

/// Non-emitting disks are analytic (the flipped one facing down, towards the camera)
/// and the octahedron without normals shades with computed smooth normals.
#[test]
fn disks_stay_analytic_and_meshes_without_normals_are_smooth() {
    use weld::geometry::{Shape, SurfaceAttributes};
    let f = disks_and_smooth_mesh();
    let disks: Vec<_> = f
        .primitives
        .iter()
        .filter_map(|p| match p.shape {
            Shape::Disk { normal, .. } => Some(normal),
            _ => None,
        })
        .collect();
    assert_eq!(disks.len(), 2, "two analytic disks");
    assert!(disks[0].z < -0.9 && disks[0].y > 0.3, "{:?}", disks[0]);
    assert!(
        disks[1].y < -0.8 && disks[1].z < -0.4,
        "flipped: {:?}",
        disks[1]
    );
    let smooth = f
        .attributes
        .iter()
        .filter(|a| {
            matches!(
                a,
                SurfaceAttributes::Triangle {
                    normals: Some(_),
                    ..
                }
            )
        })
        .count();
    assert_eq!(smooth, 8, "the octahedron's faces shade smoothly");
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
}

#[test]
fn pt_bpt_and_vcm_agree_on_disks_and_smooth_normals() {
    let s = scene_of(disks_and_smooth_mesh());
    let pt = render_stats(&s, Algorithm::PathTracing, &settings(), 96);
    let bpt = render_stats(&s, Algorithm::Bpt, &settings(), 64);
    let vcm = render_stats(&s, Algorithm::Vcm, &settings(), 64);
    assert_blocks_agree("shapes pt vs bpt", &pt, &bpt, 5.0, 0.01, None);
    assert_blocks_agree("shapes pt vs vcm", &pt, &vcm, 5.0, 0.01, None);
    assert_blocks_agree("shapes bpt vs vcm", &bpt, &vcm, 5.0, 0.01, None);
}

/// The scene of two open cylinders.
fn cylinders() -> SceneFile {
    mitsuba::load(&data("shapes/cylinder.xml"), &options(&[])).unwrap_or_else(|e| panic!("{e}"))
}

/// Both tubes are analytic and placed as Mitsuba 3 places them (p0, p1, radius, then
/// to_world; flip_normals turns the normal inwards), with Mitsuba's uv: u = phi / 2 pi
/// from the x axis of its frame of p1 - p0, v the height over the length.
#[test]
fn cylinders_are_analytic_with_mitsubas_placement_and_uv() {
    use weld::geometry::{Ray, Shape};
    let f = cylinders();
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
    let tubes: Vec<_> = f
        .primitives
        .iter()
        .zip(&f.attributes)
        .filter(|(p, _)| matches!(p.shape, Shape::Cylinder { .. }))
        .collect();
    assert_eq!(tubes.len(), 2);
    let close = |a: weld::math::Vec3, b: weld::math::Vec3| (a - b).length() < 1e-5;
    let (upright, attributes) = tubes[0];
    let Shape::Cylinder {
        base,
        axis,
        radius,
        length,
        inward,
    } = upright.shape
    else {
        unreachable!()
    };
    assert!(close(base, weld::math::Vec3::new(-0.7, 0.0, 0.3)) && close(axis, weld::math::Vec3::Y));
    assert!((radius - 0.4).abs() < 1e-6 && (length - 1.2).abs() < 1e-6 && !inward);
    // Mitsuba's frame of +y has x = +x and y = -z: the point towards -z lies at
    // phi = 90 degrees, u = 1/4, halfway up.
    let target = base + weld::math::Vec3::new(0.0, 0.6, -0.4);
    let origin = target - weld::math::Vec3::Z * 2.0;
    let ray = Ray::new(origin, weld::math::Vec3::Z);
    let t = upright.shape.intersect(&ray, f32::INFINITY).expect("hit");
    assert!((t - 2.0).abs() < 1e-5, "{t}");
    let sp = upright.shape.surface_point(&ray, t);
    assert!(close(sp.normal, -weld::math::Vec3::Z), "{:?}", sp.normal);
    let (_, uv) = attributes.shading(&upright.shape, sp.position, sp.normal);
    assert!(
        (uv.x - 0.25).abs() < 1e-5 && (uv.y - 0.5).abs() < 1e-5,
        "{uv:?}"
    );

    let Shape::Cylinder {
        base,
        axis,
        radius,
        length,
        inward,
    } = tubes[1].0.shape
    else {
        unreachable!()
    };
    let s = 0.5f32;
    let c = 0.75f32.sqrt();
    let want_axis = weld::math::Vec3::new(s, 0.0, c);
    let want_base = weld::math::Vec3::new(0.8, 0.3, -0.3) - want_axis * 0.3;
    assert!(
        close(axis, want_axis) && close(base, want_base),
        "{axis:?} {base:?}"
    );
    assert!((radius - 0.3).abs() < 1e-6 && (length - 0.6).abs() < 1e-6 && inward);
}

#[test]
fn cylinders_refuse_what_they_cannot_render() {
    let e = load_err(
        "<shape type=\"cylinder\"><emitter type=\"area\"><rgb name=\"radiance\" value=\"1\"/></emitter></shape>",
    );
    assert!(e.contains("emitting cylinder"), "{e}");
    let e = load_err(
        "<shape type=\"cylinder\"><transform name=\"to_world\"><scale x=\"2\" y=\"1\" z=\"1\"/></transform></shape>",
    );
    assert!(e.contains("circular"), "{e}");
    let e = load_err("<shape type=\"cylinder\"><point name=\"p1\" value=\"0, 0, 0\"/></shape>");
    assert!(e.contains("p0 and p1"), "{e}");
    let e = load_err("<shape type=\"cylinder\"><float name=\"radius\" value=\"-1\"/></shape>");
    assert!(e.contains("radius"), "{e}");
    // A scale along the axis only is allowed: it lengthens the tube.
    let text = "<scene version=\"3.0.0\"><shape type=\"cylinder\"><transform name=\"to_world\"><scale x=\"1\" y=\"1\" z=\"3\"/></transform></shape></scene>";
    let f = mitsuba::load_str(text, Path::new("inline.xml"), &options(&[])).unwrap();
    match f.primitives[0].shape {
        weld::geometry::Shape::Cylinder { length, .. } => assert!((length - 3.0).abs() < 1e-6),
        _ => panic!("not a cylinder"),
    }
}

#[test]
fn pt_bpt_and_vcm_agree_on_cylinders() {
    let s = scene_of(cylinders());
    let pt = render_stats(&s, Algorithm::PathTracing, &settings(), 96);
    let bpt = render_stats(&s, Algorithm::Bpt, &settings(), 64);
    let vcm = render_stats(&s, Algorithm::Vcm, &settings(), 64);
    assert_blocks_agree("cylinders pt vs bpt", &pt, &bpt, 5.0, 0.01, None);
    assert_blocks_agree("cylinders pt vs vcm", &pt, &vcm, 5.0, 0.01, None);
    assert_blocks_agree("cylinders bpt vs vcm", &bpt, &vcm, 5.0, 0.01, None);
}
