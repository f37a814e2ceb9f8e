//! Rendering with the materials and surface attributes of scene files: a thin dielectric
//! sheet inside the white furnace (every algorithm), shading normals (a flat mesh with
//! vertex normals equal to its geometric normal renders exactly as without them; with
//! strongly tilted vertex normals path tracing, light tracing, bidirectional path tracing
//! and VCM agree, which is what the adjoint correction of light sub-paths is for).

mod support;

use support::*;
use weld::bsdf::Material;
use weld::camera::{Camera, Projection};
use weld::geometry::{Primitive, Shape, SurfaceAttributes};
use weld::light::Light;
use weld::math::{Rgb, Vec3};
use weld::scene::cornell::{FURNACE_ALBEDO, FURNACE_RADIANCE};
use weld::scene::Scene;
use weld::transport::{Algorithm, Settings};

/// The furnace with a thin dielectric sheet (ior 1.5, the plane y = 0.2, |x|, |z| < 0.6)
/// in front of the camera.
fn furnace_with_sheet() -> Scene {
    let s = build("furnace", 32, 32, Projection::Perspective);
    let mut prims = s.primitives.clone();
    let mut materials = s.materials.clone();
    materials.push(Material::thin_dielectric(1.5));
    let m = materials.len() as u32 - 1;
    let p = |x: f32, z: f32| Vec3::new(x, 0.2, z);
    let (a, b, c, d) = (p(-0.6, -0.6), p(0.6, -0.6), p(0.6, 0.6), p(-0.6, 0.6));
    for (a, b, c) in [(a, b, c), (a, c, d)] {
        prims.push(Primitive {
            shape: Shape::Triangle { a, b, c },
            material: m,
            light: None,
        });
    }
    Scene::new(
        "sheet".into(),
        prims,
        materials,
        s.lights.clone(),
        s.camera.clone(),
    )
    .unwrap()
}

/// A lossless sheet keeps the furnace's answer L / (1 - a) = 2 (paths of up to 40
/// segments: at least every other one meets a wall, so the truncation is below 1e-5) for
/// every algorithm whose techniques can see it; light tracing cannot sample the emission
/// and the diffuse walls seen through the sheet (a delta surface next to the camera), so
/// it stays below 2 - L; eye light runs. Tolerance: 5 standard errors of the image
/// means, plus the furnace test's merging allowance (1.5 %) for ppm, bpm and vcm.
#[test]
fn thin_dielectric_sheet_in_the_furnace() {
    let scene = furnace_with_sheet();
    let want = (FURNACE_RADIANCE / (1.0 - FURNACE_ALBEDO)) as f64;
    let settings = Settings {
        max_path_length: 40,
        light_paths: Some(16 * 32 * 32),
        radius_factor: 0.01,
        ..Settings::default()
    };
    for (a, iterations) in [
        (Algorithm::PathTracing, 32),
        (Algorithm::Bpt, 12),
        (Algorithm::Vcm, 12),
        (Algorithm::Bpm, 12),
        (Algorithm::Ppm, 12),
    ] {
        let s = render_stats(&scene, a, &settings, iterations);
        let bias = if matches!(a, Algorithm::Ppm | Algorithm::Bpm | Algorithm::Vcm) {
            0.015
        } else {
            0.0
        };
        let tol = 5.0 * s.mean_se + bias * want + 1e-5;
        assert!(
            (s.mean - want).abs() <= tol,
            "{a:?}: mean {} +- {} (want {want}, tolerance {tol})",
            s.mean,
            s.mean_se
        );
    }
    let lt = render_stats(&scene, Algorithm::LightTracing, &settings, 4);
    assert!(lt.mean > 0.3 && lt.mean < want - 0.9, "lt mean {}", lt.mean);
    let el = render_stats(&scene, Algorithm::EyeLight, &settings, 1);
    assert!(el.mean > 0.0 && el.mean.is_finite());
}

/// The whole floor scene is turned by this rotation (about x and z), so that no normal is
/// axis-aligned and interpolated normals carry rounding errors.
fn tilt(v: Vec3) -> Vec3 {
    let (s, c) = 0.35f32.sin_cos();
    let v = Vec3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z);
    let (s, c) = 0.6f32.sin_cos();
    Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// A grid of `n` x `n` quads over [-1, 1]^2 at z = 0 (two triangles each, normal +z),
/// with vertex normals `normal(x, y)` (`None`: flat), a square area light of side 0.8 at
/// height 1.2 facing down (radiance 4), diffuse 0.7, seen from above at an angle; the
/// floor and the camera turned by [`tilt`].
fn floor_scene(n: usize, normal: Option<&dyn Fn(f32, f32) -> Vec3>) -> Scene {
    let mut prims = Vec::new();
    let mut attrs = Vec::new();
    let materials = vec![Material::lambert(Rgb::splat(0.7)), Material::black()];
    let at = |i: usize, j: usize| {
        Vec3::new(
            -1.0 + 2.0 * i as f32 / n as f32,
            -1.0 + 2.0 * j as f32 / n as f32,
            0.0,
        )
    };
    let untilt = |p: Vec3| {
        // the floor coordinates of a tilted point (the inverse rotation)
        let (s, c) = 0.6f32.sin_cos();
        let p = Vec3::new(c * p.x + s * p.y, -s * p.x + c * p.y, p.z);
        let (s, c) = 0.35f32.sin_cos();
        Vec3::new(p.x, c * p.y + s * p.z, -s * p.y + c * p.z)
    };
    for i in 0..n {
        for j in 0..n {
            let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)].map(tilt);
            for [a, b, c] in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                prims.push(Primitive {
                    shape: Shape::Triangle { a, b, c },
                    material: 0,
                    light: None,
                });
                attrs.push(match normal {
                    None => SurfaceAttributes::None,
                    Some(f) => SurfaceAttributes::Triangle {
                        normals: Some([a, b, c].map(|p| {
                            let p = untilt(p);
                            tilt(f(p.x, p.y)).normalize()
                        })),
                        uvs: None,
                    },
                });
            }
        }
    }
    let mut lights = Vec::new();
    // The light stays horizontal: light sub-paths start without a ray offset (see the
    // report), which loses paths on tilted area lights.
    let l = |x: f32, y: f32| Vec3::new(x, y, 1.2);
    let (a, b, c, d) = (l(-0.4, -0.4), l(0.4, -0.4), l(0.4, 0.4), l(-0.4, 0.4));
    for (a, b, c) in [(a, c, b), (a, d, c)] {
        lights.push(Light::area(a, b, c, Rgb::splat(4.0)));
        prims.push(Primitive {
            shape: Shape::Triangle { a, b, c },
            material: 1,
            light: Some(lights.len() as u32 - 1),
        });
        attrs.push(SurfaceAttributes::None);
    }
    let camera = Camera::perspective(
        tilt(Vec3::new(0.0, -2.4, 1.0)),
        tilt(Vec3::new(0.0, 2.4, -1.0)),
        tilt(Vec3::Z),
        32,
        32,
        50.0,
    );
    Scene::new("floor".into(), prims, materials, lights, camera)
        .unwrap()
        .with_attributes(attrs)
        .unwrap()
}

/// Vertex normals equal to the geometric normal (up to rounding: the tilted +z) change
/// nothing: pt, lt and vcm images are bit-identical to the flat floor's.
#[test]
fn flat_vertex_normals_render_as_without() {
    let flat = floor_scene(3, None);
    let f = |_: f32, _: f32| Vec3::Z;
    let smooth = floor_scene(3, Some(&f));
    assert!(!smooth.attributes.is_empty());
    let settings = Settings::default();
    for a in [
        Algorithm::PathTracing,
        Algorithm::LightTracing,
        Algorithm::Vcm,
    ] {
        let x = render_stats(&flat, a, &settings, 2);
        let y = render_stats(&smooth, a, &settings, 2);
        assert!(x.mean > 0.01);
        assert_eq!(x.image.data, y.image.data, "{a:?}");
    }
}

/// Strongly tilted shading normals (up to ~35 degrees, tilted towards the camera and
/// varying over the floor): the image mean of light tracing, bidirectional path tracing
/// and VCM (paths of exactly two segments: light - floor - camera, where only the
/// shading-normal factors differ between the sub-paths) agree with path tracing within 5
/// standard errors (VCM: plus 1 % for merging's bias). Without the adjoint correction
/// (light sub-paths using the radiance form) light tracing is ~20 % off.
#[test]
fn strong_shading_normals_pt_lt_bpt_vcm_agree() {
    let f = |x: f32, y: f32| Vec3::new(0.3 * (2.0 * x).sin(), -0.55 + 0.2 * y, 1.0).normalize();
    let scene = floor_scene(6, Some(&f));
    let settings = Settings {
        min_path_length: 2,
        max_path_length: 2,
        radius_factor: 0.01,
        ..Settings::default()
    };
    let pt = render_stats(&scene, Algorithm::PathTracing, &settings, 48);
    let flat = render_stats(&floor_scene(6, None), Algorithm::PathTracing, &settings, 48);
    assert!(
        (pt.mean - flat.mean).abs() > 0.1 * flat.mean,
        "the shading normals must matter: {} vs {}",
        pt.mean,
        flat.mean
    );
    let flat_lt = render_stats(
        &floor_scene(6, None),
        Algorithm::LightTracing,
        &settings,
        48,
    );
    assert_means_agree("flat floor: lt vs pt", &flat_lt, &flat, 5.0, 0.0);
    for (a, rel) in [
        (Algorithm::LightTracing, 0.0),
        (Algorithm::Bpt, 0.0),
        (Algorithm::Vcm, 0.01),
    ] {
        let s = render_stats(&scene, a, &settings, 48);
        assert_means_agree(&format!("{a:?} vs pt"), &s, &pt, 5.0, rel);
    }
}
