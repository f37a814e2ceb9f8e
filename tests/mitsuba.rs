//! Mitsuba XML scene files: every element the loader supports on small inline scenes,
//! transform composition, `<default>` / `$name` / `-D`, `<ref>`, `<include>`, the upgrade of
//! version 0.5 files, one failing input per kind of error (each naming `file:line:column`
//! and the element), the Cornell box file against the built-in box, the public scenes of
//! `../shared` when present, and random / mutated input for the parsers.

mod support;

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use support::{ok, refused, TempDir};
use weld::camera::Projection;
use weld::geometry::Shape;
use weld::light::Light;
use weld::math::rng::Rng;
use weld::math::{Rgb, Vec3};
use weld::scene::mesh;
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, SceneSpec};
use weld::transport::{Algorithm, Settings};

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

fn lenient() -> FileOptions {
    FileOptions {
        quiet: true,
        lenient: true,
        ..Default::default()
    }
}

/// Loads inline scene text (as the file `inline.xml` of the current directory).
fn load(text: &str) -> SceneFile {
    mitsuba::load_str(text, Path::new("inline.xml"), &quiet())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load_err(text: &str, opts: &FileOptions) -> String {
    match mitsuba::load_str(text, Path::new("inline.xml"), opts) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// `<scene version="3.0.0">BODY</scene>`.
fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">{body}</scene>")
}

fn tri_normal(s: &Shape) -> Vec3 {
    match *s {
        Shape::Triangle { a, b, c } => (b - a).cross(c - a).normalize(),
        _ => panic!("not a triangle"),
    }
}

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).length() <= eps
}

fn cam(w: u32, h: u32) -> CameraSettings {
    CameraSettings {
        width: w,
        height: h,
        projection: Projection::Perspective,
    }
}

const CORNELL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/cornell-scene/cornell.xml"
);
const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared");

// ---------------------------------------------------------------- shapes and transforms

#[test]
fn analytic_shapes_and_their_orientation() {
    let s = load(&scene(
        r#"<shape type="rectangle"/>
           <shape type="cube"/>
           <shape type="disk"><transform name="to_world"><rotate x="1" angle="90"/></transform></shape>
           <shape type="sphere"><point name="center" value="1, 2, 3"/><float name="radius" value="0.5"/></shape>
           <shape type="rectangle"><transform name="to_world"><scale z="-1"/></transform></shape>
           <shape type="rectangle"><boolean name="flip_normals" value="true"/></shape>"#,
    ));
    let p = &s.primitives;
    assert_eq!(p.len(), 2 + 12 + 64 + 1 + 2 + 2);
    // rectangle: the z = 0 square, normal +z
    for t in &p[0..2] {
        assert!(close(tri_normal(&t.shape), Vec3::Z, 1e-6));
        for v in match t.shape {
            Shape::Triangle { a, b, c } => [a, b, c],
            _ => unreachable!(),
        } {
            assert!(v.x.abs() == 1.0 && v.y.abs() == 1.0 && v.z == 0.0);
        }
    }
    // cube: outward normals
    for t in &p[2..14] {
        let Shape::Triangle { a, b, c } = t.shape else {
            unreachable!()
        };
        assert!(tri_normal(&t.shape).dot((a + b + c) / 3.0) > 0.0);
    }
    // disk rotated +90 degrees about x: +z goes to -y
    for t in &p[14..78] {
        assert!(
            close(tri_normal(&t.shape), -Vec3::Y, 1e-5),
            "{:?}",
            tri_normal(&t.shape)
        );
    }
    match p[78].shape {
        Shape::Sphere { center, radius } => {
            assert_eq!(center, Vec3::new(1.0, 2.0, 3.0));
            assert_eq!(radius, 0.5);
        }
        _ => panic!("a non-emitting sphere stays analytic"),
    }
    // a mirroring transform turns the normal with it (inverse transpose): -z
    assert!(close(tri_normal(&p[79].shape), -Vec3::Z, 1e-6));
    assert!(close(tri_normal(&p[81].shape), -Vec3::Z, 1e-6));
    // no bsdf: Mitsuba's default diffuse 0.5, shared
    assert!(p.iter().all(|x| x.material == p[0].material));
    assert_eq!(s.materials[p[0].material as usize].diffuse, Rgb::splat(0.5));
    assert!(s.lights.is_empty());
}

#[test]
fn transforms_compose_in_order() {
    // scale, then rotate 90 degrees about z, then translate: (1, -1, 0) -> (2, -1, 0)
    // -> (1, 2, 0) -> (2, 2, 3)
    let s = load(&scene(
        r#"<shape type="rectangle"><transform name="to_world">
             <scale x="2"/><rotate z="1" angle="90"/><translate value="1 0 3"/>
           </transform></shape>
           <shape type="rectangle"><transform name="to_world">
             <matrix value="0 -1 0 5  1 0 0 6  0 0 1 7  0 0 0 1"/>
           </transform></shape>
           <shape type="rectangle"><transform name="to_world">
             <lookat origin="1, 1, 1" target="1, 1, 2" up="0, 1, 0"/><scale value="3"/>
           </transform></shape>"#,
    ));
    let verts = |i: usize| match s.primitives[i].shape {
        Shape::Triangle { a, b, c } => [a, b, c],
        _ => unreachable!(),
    };
    // first triangle: local (-1,-1,0), (1,-1,0), (1,1,0)
    let v = verts(0);
    assert!(close(v[1], Vec3::new(2.0, 2.0, 3.0), 1e-5), "{v:?}");
    assert!(close(v[0], Vec3::new(2.0, -2.0, 3.0), 1e-5), "{v:?}");
    assert!(close(v[2], Vec3::new(0.0, 2.0, 3.0), 1e-5), "{v:?}");
    // row-major matrix: (x, y) -> (-y + 5, x + 6), z + 7
    let v = verts(2);
    assert!(close(v[0], Vec3::new(6.0, 5.0, 7.0), 1e-6), "{v:?}");
    // lookat (applied first) then scale 3: local x is cross(up, dir) = +x here
    let v = verts(4);
    assert!(close(v[0], Vec3::new(0.0, 0.0, 3.0), 1e-5), "{v:?}");
    assert!(close(v[1], Vec3::new(6.0, 0.0, 3.0), 1e-5), "{v:?}");
}

#[test]
fn obj_and_ply_meshes_with_normals_and_flips() {
    let d = TempDir::new("mesh");
    // The winding of face 1 points -z, but its vertex normals point +z: Mitsuba shades
    // with the vertex normals, so the triangle is turned to +z (unless face_normals).
    d.write(
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 3//1 2//1\nf 2//1 4//1 3//1\n",
    );
    d.write(
        "q.ply",
        b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
    );
    let xml = scene(
        r#"<shape type="obj"><string name="filename" value="m.obj"/></shape>
           <shape type="obj"><string name="filename" value="m.obj"/><boolean name="face_normals" value="true"/></shape>
           <shape type="ply"><string name="filename" value="q.ply"/>
             <transform name="to_world"><translate z="2"/></transform>
             <boolean name="flip_normals" value="true"/></shape>"#,
    );
    let path = d.write("s.xml", xml.as_bytes());
    let s = mitsuba::load(&path, &quiet()).unwrap();
    assert_eq!(s.primitives.len(), 2 + 2 + 2);
    assert!(close(tri_normal(&s.primitives[0].shape), Vec3::Z, 1e-6));
    assert!(close(tri_normal(&s.primitives[1].shape), Vec3::Z, 1e-6));
    assert!(close(tri_normal(&s.primitives[2].shape), -Vec3::Z, 1e-6));
    assert!(close(tri_normal(&s.primitives[3].shape), Vec3::Z, 1e-6));
    // the PLY quad is triangulated, translated and flipped
    for t in &s.primitives[4..6] {
        assert!(close(tri_normal(&t.shape), -Vec3::Z, 1e-6));
        let Shape::Triangle { a, .. } = t.shape else {
            unreachable!()
        };
        assert_eq!(a.z, 2.0);
    }
}

// ---------------------------------------------------------------- materials

fn material_of(body: &str) -> weld::bsdf::Material {
    let s = load(&scene(&format!("<shape type=\"rectangle\">{body}</shape>")));
    s.materials[s.primitives[0].material as usize].clone()
}

#[test]
fn bsdfs() {
    let m = material_of(
        r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.4, 0.6"/></bsdf>"#,
    );
    assert_eq!(m.diffuse, Rgb::new(0.2, 0.4, 0.6));
    assert!(!m.two_sided && m.ior.is_none() && m.mirror == Rgb::ZERO);
    let m = material_of(r#"<bsdf type="diffuse"><float name="reflectance" value="0.3"/></bsdf>"#);
    assert_eq!(m.diffuse, Rgb::splat(0.3));
    let m =
        material_of(r##"<bsdf type="diffuse"><srgb name="reflectance" value="#808080"/></bsdf>"##);
    assert!((m.diffuse.x - 0.2158605).abs() < 1e-5, "{:?}", m.diffuse);
    let m = material_of(
        r#"<bsdf type="diffuse"><spectrum name="reflectance" value="400:0.5, 700:0.5"/></bsdf>"#,
    );
    // a flat spectrum over 400..700 nm: grey, slightly less than 0.5 (tails cut off)
    assert!(m.diffuse.x > 0.4 && m.diffuse.x < 0.51, "{:?}", m.diffuse);
    assert!((m.diffuse.x - m.diffuse.y).abs() < 0.03 && (m.diffuse.y - m.diffuse.z).abs() < 0.05);
    let m =
        material_of(r#"<bsdf type="diffuse"><spectrum name="reflectance" value="0.25"/></bsdf>"#);
    assert_eq!(m.diffuse, Rgb::splat(0.25));
    let m = material_of(
        r#"<bsdf type="twosided"><bsdf type="diffuse"><float name="reflectance" value="0.7"/></bsdf></bsdf>"#,
    );
    assert!(m.two_sided);
    assert_eq!(m.diffuse, Rgb::splat(0.7));

    // conductors: perfect mirror, named metal, eta / k
    let m = material_of(r#"<bsdf type="conductor"/>"#);
    assert_eq!((m.mirror, m.diffuse, m.ior), (Rgb::ONE, Rgb::ZERO, None));
    let m = material_of(
        r#"<bsdf type="conductor"><string name="material" value="none"/><rgb name="specular_reflectance" value="0.5"/></bsdf>"#,
    );
    assert_eq!(m.mirror, Rgb::splat(0.5));
    let au = material_of(r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#);
    assert!(
        au.mirror.x > 0.9 && au.mirror.z < 0.5,
        "gold {:?}",
        au.mirror
    );
    let m = material_of(
        r#"<bsdf type="conductor"><float name="eta" value="2"/><float name="k" value="0"/></bsdf>"#,
    );
    assert!((m.mirror.x - 1.0 / 9.0).abs() < 1e-6, "{:?}", m.mirror);

    // dielectrics: ior = int / ext, names
    let m = material_of(
        r#"<bsdf type="dielectric"><float name="int_ior" value="1.6"/><float name="ext_ior" value="1.0"/></bsdf>"#,
    );
    assert_eq!((m.ior, m.mirror), (Some(1.6), Rgb::ONE));
    let m = material_of(
        r#"<bsdf type="dielectric"><string name="int_ior" value="water"/><string name="ext_ior" value="air"/></bsdf>"#,
    );
    assert!((m.ior.unwrap() - 1.333 / 1.000277).abs() < 1e-5);
    let m = material_of(r#"<bsdf type="dielectric"/>"#);
    assert!(
        (m.ior.unwrap() - 1.5046 / 1.000277).abs() < 1e-5,
        "bk7 in air by default"
    );

    // plastic: diffuse (1 - F0) + mirror F0 at normal incidence
    let m = material_of(
        r#"<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.5"/><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>"#,
    );
    assert!(
        (m.mirror.x - 0.04).abs() < 1e-6 && (m.diffuse.x - 0.48).abs() < 1e-6,
        "{m:?}"
    );

    // null and missing: Mitsuba's default diffuse 0.5
    assert_eq!(
        material_of(r#"<bsdf type="null"/>"#).diffuse,
        Rgb::splat(0.5)
    );
    assert_eq!(material_of("").diffuse, Rgb::splat(0.5));
}

#[test]
fn rough_bsdfs_map_to_microfacets() {
    use weld::bsdf::{Distribution, Microfacet, MicrofacetKind};
    // roughconductor: defaults beckmann, alpha 0.1, material none (F = 1: eta 0, k 1)
    let m = material_of(r#"<bsdf type="roughconductor"/>"#);
    assert_eq!(
        m.rough,
        Some(Microfacet {
            distribution: Distribution::Beckmann,
            alpha: 0.1,
            kind: MicrofacetKind::Conductor {
                eta: Rgb::ZERO,
                k: Rgb::ONE
            },
            specular: Rgb::ONE,
        })
    );
    let m = material_of(
        r#"<bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/><string name="material" value="Au"/><rgb name="specular_reflectance" value="0.5"/></bsdf>"#,
    );
    let r = m.rough.unwrap();
    assert_eq!((r.distribution, r.alpha), (Distribution::Ggx, 0.3));
    assert_eq!(r.specular, Rgb::splat(0.5));
    match r.kind {
        MicrofacetKind::Conductor { eta, k } => {
            assert!((eta.x - 0.1431).abs() < 1e-3 && (k.z - 1.6032).abs() < 1e-3)
        }
        other => panic!("{other:?}"),
    }
    // roughplastic: diffuse 0.5 under a 1.49 / 1.000277 coat
    let m = material_of(r#"<bsdf type="roughplastic"><float name="alpha" value="0.2"/></bsdf>"#);
    assert_eq!(m.diffuse, Rgb::splat(0.5));
    let r = m.rough.unwrap();
    assert_eq!((r.distribution, r.alpha), (Distribution::Beckmann, 0.2));
    match r.kind {
        MicrofacetKind::Plastic { ior } => assert!((ior - 1.49 / 1.000277).abs() < 1e-5),
        other => panic!("{other:?}"),
    }
    // roughdielectric
    let m = material_of(
        r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><float name="int_ior" value="1.7"/><float name="ext_ior" value="1.0"/></bsdf>"#,
    );
    assert!(m.ior.is_none() && m.mirror == Rgb::ZERO);
    assert_eq!(
        m.rough.unwrap().kind,
        MicrofacetKind::Dielectric { ior: 1.7 }
    );
    // anisotropic roughness: an error, lenient uses the mean with a warning
    let text = scene(
        r#"<shape type="rectangle"><bsdf type="roughconductor"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf></shape>"#,
    );
    let e = load_err(&text, &quiet());
    assert!(e.contains("anisotropic"), "{e}");
    let s = mitsuba::load_str(&text, Path::new("inline.xml"), &lenient()).unwrap();
    let r = s.materials[s.primitives[0].material as usize]
        .rough
        .unwrap();
    assert!((r.alpha - 0.2).abs() < 1e-6);
    assert!(
        s.warnings.iter().any(|w| w.contains("anisotropic")),
        "{:?}",
        s.warnings
    );
    // unknown distributions are errors
    let e = load_err(
        &scene(
            r#"<shape type="rectangle"><bsdf type="roughplastic"><string name="distribution" value="phong"/></bsdf></shape>"#,
        ),
        &quiet(),
    );
    assert!(e.contains("distribution 'phong'"), "{e}");
}

#[test]
fn unsupported_bsdfs_are_errors_or_lenient_stand_ins() {
    let text = scene(
        "\n<shape type=\"rectangle\">\n  <bsdf type=\"ward\"><float name=\"alpha_u\" value=\"0.1\"/></bsdf>\n</shape>",
    );
    let e = load_err(&text, &quiet());
    assert!(e.starts_with("inline.xml:3:3: <bsdf type=\"ward\">"), "{e}");
    assert!(e.contains("unsupported"), "{e}");
    let s = mitsuba::load_str(&text, Path::new("inline.xml"), &lenient()).unwrap();
    let m = &s.materials[s.primitives[0].material as usize];
    assert_eq!((m.diffuse, m.mirror), (Rgb::splat(0.5), Rgb::ZERO));
    assert!(
        s.warnings
            .iter()
            .any(|w| w.starts_with("inline.xml:3:3:") && w.contains("stand-in")),
        "{:?}",
        s.warnings
    );
    let ty = "roughcoating";
    let e = load_err(
        &scene(&format!(
            "<shape type=\"rectangle\"><bsdf type=\"{ty}\"/></shape>"
        )),
        &quiet(),
    );
    assert!(e.contains("unsupported") && e.contains(ty), "{e}");
}

// ---------------------------------------------------------------- emitters

#[test]
fn area_emitters_are_one_triangle_light_each_on_the_normal_side() {
    let s = load(&scene(
        r#"<shape type="rectangle"><emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter></shape>
           <shape type="rectangle"><boolean name="flip_normals" value="true"/>
             <transform name="to_world"><translate z="1"/></transform>
             <emitter type="area"><rgb name="radiance" value="4"/></emitter></shape>
           <shape type="sphere"><float name="radius" value="2"/><emitter type="area"/></shape>"#,
    ));
    // The emitting sphere is one analytic sphere light, emitting outwards with Mitsuba's
    // default radiance 1.
    assert_eq!(s.lights.len(), 5);
    assert_eq!(s.primitives.len(), 5);
    match (&s.primitives[4].shape, &s.lights[4]) {
        (
            Shape::Sphere { center, radius },
            Light::Sphere {
                radius: r,
                inward,
                radiance,
                ..
            },
        ) => {
            assert_eq!(
                (*center, *radius, *r, *inward),
                (Vec3::ZERO, 2.0, 2.0, false)
            );
            assert_eq!(*radiance, Rgb::ONE);
        }
        other => panic!("an analytic sphere light: {other:?}"),
    }
    for (i, p) in s.primitives.iter().enumerate().take(4) {
        let id = p.light.expect("every emitting triangle is a light") as usize;
        let Light::Area {
            frame, radiance, ..
        } = &s.lights[id]
        else {
            panic!("area light")
        };
        let n = tri_normal(&p.shape);
        assert!(
            close(frame.z, n, 1e-5),
            "light {i} emits on the side of its normal"
        );
        match i {
            0 | 1 => {
                assert!(close(n, Vec3::Z, 1e-6));
                assert_eq!(*radiance, Rgb::new(1.0, 2.0, 3.0));
            }
            _ => assert!(close(n, -Vec3::Z, 1e-6)),
        }
    }
}

#[test]
fn point_directional_and_constant_emitters() {
    let s = load(&scene(
        r#"<emitter type="point"><point name="position" value="1, 2, 3"/><rgb name="intensity" value="5"/></emitter>
           <emitter type="point"><transform name="to_world"><translate x="-1"/></transform></emitter>
           <emitter type="directional"><vector name="direction" value="0, 0, -2"/><rgb name="irradiance" value="3"/></emitter>
           <emitter type="directional"><transform name="to_world"><rotate y="1" angle="90"/></transform></emitter>
           <emitter type="constant"><rgb name="radiance" value="0.5, 0.25, 1"/></emitter>"#,
    ));
    assert_eq!(s.lights.len(), 5);
    match &s.lights[0] {
        Light::Point {
            position,
            intensity,
        } => {
            assert_eq!(*position, Vec3::new(1.0, 2.0, 3.0));
            assert_eq!(*intensity, Rgb::splat(5.0));
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[1] {
        Light::Point {
            position,
            intensity,
        } => {
            assert_eq!(*position, Vec3::new(-1.0, 0.0, 0.0));
            assert_eq!(*intensity, Rgb::ONE);
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[2] {
        Light::Directional { frame, irradiance } => {
            assert!(close(frame.z, -Vec3::Z, 1e-6));
            assert_eq!(*irradiance, Rgb::splat(3.0));
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[3] {
        // +z rotated 90 degrees about y: +x
        Light::Directional { frame, .. } => assert!(close(frame.z, Vec3::X, 1e-6)),
        l => panic!("{l:?}"),
    }
    match &s.lights[4] {
        Light::Background { radiance } => assert_eq!(*radiance, Rgb::new(0.5, 0.25, 1.0)),
        l => panic!("{l:?}"),
    }
    // unsupported emitters: errors, or skipped with --lenient
    let text = scene("\n  <emitter type=\"projector\"/>");
    assert!(load_err(&text, &quiet()).starts_with("inline.xml:2:3: <emitter type=\"projector\">"));
    let s = mitsuba::load_str(
        &scene(r#"<emitter type="sunsky"/>"#),
        Path::new("inline.xml"),
        &lenient(),
    )
    .unwrap();
    assert!(s.lights.is_empty() && !s.warnings.is_empty());
}

// ---------------------------------------------------------------- sensor, film, sampler, integrator

#[test]
fn sensor_film_sampler_and_integrator() {
    let s = load(&scene(
        r#"<integrator type="path"><integer name="max_depth" value="7"/></integrator>
           <sensor type="perspective">
             <float name="fov" value="30"/><string name="fov_axis" value="y"/>
             <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
             <sampler type="independent"><integer name="sample_count" value="9"/></sampler>
             <film type="hdrfilm"><integer name="width" value="200"/><integer name="height" value="100"/><rfilter type="box"/></film>
           </sensor>"#,
    ));
    let st = s.settings();
    assert_eq!(
        (st.width, st.height, st.sample_count, st.max_path_length),
        (200, 100, 9, 7)
    );
    assert_eq!(st.projection, Projection::Perspective);
    let c = s.camera(cam(200, 100)).unwrap();
    assert!(close(c.position, Vec3::new(0.0, 0.0, 5.0), 1e-6));
    assert!(close(c.forward, -Vec3::Z, 1e-6));
    assert!(close(c.up, Vec3::Y, 1e-6));
    // Mitsuba's image x runs opposite to the camera's local x = cross(up, dir) = (-1,0,0)
    assert!(close(c.right, Vec3::X, 1e-6));
    // 30 degrees vertically on a 2:1 image
    let half_x = (2.0 * (15f32).to_radians().tan()).atan();
    assert!(
        (c.image_plane_dist - 100.0 / half_x.tan()).abs() < 1e-2,
        "{}",
        c.image_plane_dist
    );
    // a point right of the centre (seen from +z looking at -z, +x is on the right)
    let p = c.project(Vec3::new(1.0, 0.0, 0.0)).unwrap();
    assert!(p.raster.x > 100.0 && (p.raster.y - 50.0).abs() < 1e-3);

    // orthographic: the to_world scale maps [-1, 1] across the width
    let s = load(&scene(
        r#"<sensor type="orthographic"><transform name="to_world"><scale value="3"/><lookat origin="0,0,-5" target="0,0,0" up="0,1,0"/></transform>
             <film type="hdrfilm"><integer name="width" value="60"/><integer name="height" value="30"/></film></sensor>"#,
    ));
    assert_eq!(s.settings().projection, Projection::Orthographic);
    let c = s
        .camera(CameraSettings {
            width: 60,
            height: 30,
            projection: Projection::Orthographic,
        })
        .unwrap();
    assert!((c.pixel_size - 6.0 / 60.0).abs() < 1e-6, "{}", c.pixel_size);
    // looking along +z with up +y: world -x is on the right of the image (Mitsuba's x flip)
    let p = c.project(Vec3::new(-2.95, 0.0, 0.0)).unwrap();
    assert!((p.raster.x - 59.5).abs() < 1e-3, "{:?}", p.raster);

    // defaults: no integrator = unlimited depth, no sampler = 4 samples, 768x576 film
    let s = load(&scene(r#"<sensor type="perspective"/>"#));
    assert_eq!(
        s.settings(),
        mitsuba::FileSettings {
            width: 768,
            height: 576,
            sample_count: 4,
            max_path_length: mitsuba::UNLIMITED_PATH_LENGTH,
            projection: Projection::Perspective,
        }
    );
    assert_eq!(mitsuba::max_path_length(-1), 64);
    assert_eq!(mitsuba::max_path_length(10), 10);
}

#[test]
fn unused_parameters_are_warnings() {
    let s = mitsuba::load_str(
        &scene("\n<shape type=\"rectangle\"><bsdf type=\"diffuse\">\n   <float name=\"bogus\" value=\"1\"/></bsdf></shape>"),
        Path::new("inline.xml"),
        &quiet(),
    )
    .unwrap();
    let unused: Vec<&String> = s.warnings.iter().filter(|w| w.contains("unused")).collect();
    assert_eq!(
        unused,
        vec!["inline.xml:3:4: unused parameter 'bogus' in <bsdf type=\"diffuse\">"]
    );
    assert!(s.warnings.iter().any(|w| w.contains("no <sensor>")));
}

// ---------------------------------------------------------------- defaults, refs, includes, upgrade

#[test]
fn defaults_substitution_and_command_line_defines() {
    let text = scene(
        r#"<default name="r" value="0.25"/><default name="r" value="0.9"/>
           <shape type="rectangle"><bsdf type="diffuse"><rgb name="reflectance" value="$r, $r, $r"/></bsdf></shape>"#,
    );
    let s = load(&text);
    assert_eq!(
        s.materials[0].diffuse,
        Rgb::splat(0.25),
        "the first default wins"
    );
    let opts = FileOptions {
        defines: vec![("r".into(), "0.75".into())],
        quiet: true,
        ..Default::default()
    };
    let s = mitsuba::load_str(&text, Path::new("inline.xml"), &opts).unwrap();
    assert_eq!(
        s.materials[0].diffuse,
        Rgb::splat(0.75),
        "-D wins over <default>"
    );
    let e = load_err(
        &scene("\n <float name=\"x\" value=\"$missing\"/>"),
        &quiet(),
    );
    assert!(
        e.starts_with("inline.xml:2:2:") && e.contains("$missing"),
        "{e}"
    );
}

#[test]
fn references_share_objects() {
    let s = load(&scene(
        r#"<shape type="rectangle"><ref id="white"/></shape>
           <bsdf type="diffuse" id="white"><float name="reflectance" value="0.8"/></bsdf>
           <shape type="cube"><ref name="bsdf" id="white"/></shape>
           <bsdf type="twosided" id="both"><ref id="white"/></bsdf>
           <shape type="disk"><ref id="both"/></shape>"#,
    ));
    let (a, b, c) = (
        s.primitives[0].material,
        s.primitives[2].material,
        s.primitives[14].material,
    );
    assert_eq!(a, b);
    assert_eq!(s.materials[a as usize].diffuse, Rgb::splat(0.8));
    assert!(s.materials[c as usize].two_sided && !s.materials[a as usize].two_sided);
    let e = load_err(
        &scene("<shape type=\"rectangle\">\n  <ref id=\"nope\"/></shape>"),
        &quiet(),
    );
    assert!(
        e.starts_with("inline.xml:2:3: <ref id=\"nope\">") && e.contains("unknown id 'nope'"),
        "{e}"
    );
    let e = load_err(
        &scene(
            r#"<bsdf type="twosided" id="a"><ref id="a"/></bsdf><shape type="cube"><ref id="a"/></shape>"#,
        ),
        &quiet(),
    );
    assert!(e.contains("cycle"), "{e}");
}

#[test]
fn includes_resolve_against_the_including_file() {
    let d = TempDir::new("include");
    d.write("parts/tri.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    d.write(
        "parts/materials.xml",
        br#"<scene version="3.0.0"><bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.9, 0.1, 0.1"/></bsdf></scene>"#,
    );
    d.write(
        "parts/geometry.xml",
        br#"<scene version="3.0.0"><include filename="materials.xml"/>
            <shape type="obj"><string name="filename" value="tri.obj"/><ref id="red"/></shape></scene>"#,
    );
    let main = d.write(
        "main.xml",
        scene(r#"<include filename="parts/geometry.xml"/>"#).as_bytes(),
    );
    let s = mitsuba::load(&main, &quiet()).unwrap();
    assert_eq!(s.primitives.len(), 1);
    assert_eq!(s.materials[0].diffuse, Rgb::new(0.9, 0.1, 0.1));

    // a cycle: a.xml -> b.xml -> a.xml
    d.write(
        "a.xml",
        b"<scene version=\"3.0.0\">\n<include filename=\"b.xml\"/></scene>",
    );
    d.write(
        "b.xml",
        b"<scene version=\"3.0.0\">\n\n<include filename=\"a.xml\"/></scene>",
    );
    let e = mitsuba::load(&d.join("a.xml"), &quiet())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("b.xml:3:1: <include>") && e.contains("cycle"),
        "{e}"
    );
    let e = mitsuba::load(
        &d.write(
            "c.xml",
            scene("\n  <include filename=\"none.xml\"/>").as_bytes(),
        ),
        &quiet(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("c.xml:2:3: <include>") && e.contains("not found"),
        "{e}"
    );
}

#[test]
fn version_0_5_files_are_upgraded() {
    let s = load(
        r#"<scene version="0.5.0">
             <integrator type="path"><integer name="maxDepth" value="5"/></integrator>
             <sensor type="perspective">
               <string name="fovAxis" value="y"/><float name="fov" value="40"/>
               <transform name="toWorld"><lookAt origin="0, 0, -3" target="0, 0, 0" up="0, 1, 0"/></transform>
               <sampler type="independent"><integer name="sampleCount" value="16"/></sampler>
               <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="16"/></film>
             </sensor>
             <shape type="rectangle">
               <bsdf type="diffuse"><rgb name="diffuseReflectance" value="0.3"/></bsdf>
               <transform name="toWorld"><translate z="1"/></transform>
               <boolean name="flipNormals" value="true"/>
             </shape>
             <shape type="cube"><bsdf type="dielectric"><float name="intIOR" value="1.5"/><float name="extIOR" value="1.25"/></bsdf></shape>
           </scene>"#,
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let st = s.settings();
    assert_eq!(
        (st.width, st.height, st.sample_count, st.max_path_length),
        (32, 16, 16, 5)
    );
    assert_eq!(s.materials[0].diffuse, Rgb::splat(0.3));
    assert_eq!(s.materials[1].ior, Some(1.2));
    assert!(close(tri_normal(&s.primitives[0].shape), -Vec3::Z, 1e-6));
    let c = s.camera(cam(32, 16)).unwrap();
    assert!(close(c.forward, Vec3::Z, 1e-6));
    // fov 40 along y on a 2:1 image
    let fx = 2.0 * (20f32.to_radians().tan() * 2.0).atan();
    assert!((c.image_plane_dist - 16.0 / (0.5 * fx).tan()).abs() < 1e-3);
    // the same names in a version 3 file are not upgraded: they are unused parameters
    let s = load(&scene(
        r#"<sensor type="perspective"><float name="nearClip" value="1"/></sensor>"#,
    ));
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("unused parameter 'nearClip'")),
        "{:?}",
        s.warnings
    );
}

// ---------------------------------------------------------------- one input per error kind

#[test]
fn every_kind_of_error_names_the_place_and_the_element() {
    let d = TempDir::new("errors");
    d.write("bad.obj", b"v 0 0 0\nv 1 0 0\nf 1 2 7\n");
    d.write(
        "bad.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n",
    );
    let cases: [(&str, &str, &str); 12] = [
        // (body placed on line 2 col 1, expected "line:col: <element>", fragment)
        (
            "<shape type=\"cylinder\"/>",
            "2:1: <shape type=\"cylinder\">",
            "unsupported",
        ),
        (
            "<shape type=\"teapot\"/>",
            "2:1: <shape type=\"teapot\">",
            "unknown shape",
        ),
        (
            "<shape type=\"sphere\"><string name=\"radius\" value=\"1\"/></shape>",
            "2:22: parameter 'radius' of <shape type=\"sphere\">",
            "must be a <float>",
        ),
        (
            "<shape type=\"obj\"><string name=\"filename\" value=\"missing.obj\"/></shape>",
            "2:19: <shape type=\"obj\">",
            "cannot load mesh 'missing.obj'",
        ),
        (
            "<shape type=\"obj\"><string name=\"filename\" value=\"bad.obj\"/></shape>",
            "2:19: <shape type=\"obj\">",
            "line 3",
        ),
        (
            "<shape type=\"ply\"><string name=\"filename\" value=\"bad.ply\"/></shape>",
            "2:19: <shape type=\"ply\">",
            "no scalar property 'y'",
        ),
        (
            "<shape type=\"cube\"><ref id=\"ghost\"/></shape>",
            "2:20: <ref id=\"ghost\">",
            "unknown id",
        ),
        (
            "<sensor type=\"perspective\"><float name=\"fov\" value=\"4O\"/></sensor>",
            "2:28: <float name=\"fov\">",
            "not a (finite) number",
        ),
        (
            "<sensor type=\"perspective\"><float name=\"fov\"/></sensor>",
            "2:28: <float>",
            "missing attribute 'value'",
        ),
        ("<shape type=\"cube\"></shap>", "2:", "malformed XML"),
        (
            "<bsdf type=\"diffuse\" colour=\"red\"/>",
            "2:1: <bsdf>",
            "unexpected attribute 'colour'",
        ),
        (
            "<emitter type=\"area\"/>",
            "2:1: <emitter type=\"area\">",
            "must be nested in a <shape>",
        ),
    ];
    for (body, place, fragment) in cases {
        let text = format!("<scene version=\"3.0.0\">\n{body}\n</scene>\n");
        let path = d.write("case.xml", text.as_bytes());
        let e = match mitsuba::load(&path, &quiet()) {
            Ok(_) => panic!("{body}: no error"),
            Err(e) => e.to_string(),
        };
        let expected = format!("{}:{place}", path.display());
        assert!(
            e.starts_with(&expected),
            "{body}:\n  {e}\n  expected to start with {expected}"
        );
        assert!(e.contains(fragment), "{body}: {e}");
    }
}

#[test]
fn the_command_line_reports_errors_with_status_2() {
    let d = TempDir::new("cli");
    d.write("bad.xml", b"<scene version=\"3.0.0\">\n  <shape type=\"rectangle\"><bsdf type=\"ward\"/></shape>\n</scene>");
    let err = refused(&d, &["render", "bad.xml", "-r", "8x8", "-o", "o.png"]);
    assert!(err.contains("bad.xml:2:27: <bsdf type=\"ward\">"), "{err}");
    assert!(!d.join("o.png").exists());
    // --lenient renders it (with a warning), -D feeds parameters
    d.write(
        "ok.xml",
        scene(r#"<default name="w" value="4"/><sensor type="perspective"><film type="hdrfilm"><integer name="width" value="$w"/><integer name="height" value="2"/></film></sensor>
                 <shape type="rectangle"><transform name="to_world"><translate z="3"/></transform><bsdf type="ward"/></shape>
                 <emitter type="constant"/>"#)
        .as_bytes(),
    );
    let err = ok(
        &d,
        &[
            "render",
            "ok.xml",
            "--lenient",
            "-D",
            "w=6",
            "-a",
            "pt",
            "-o",
            "ok.pfm",
        ],
    )
    .stderr;
    assert!(
        err.contains("weld: warning:") && err.contains("stand-in"),
        "{err}"
    );
    // film size and sample count come from the file unless given
    assert!(err.contains("6x2: 4 iterations"), "{err}");
    let img = weld::image_io::read_image(&d.join("ok.pfm")).unwrap();
    assert_eq!((img.width, img.height), (6, 2));
}

// ---------------------------------------------------------------- the Cornell box file

#[test]
fn cornell_file_matches_the_built_in_box() {
    let file = mitsuba::load(Path::new(CORNELL), &quiet()).unwrap();
    assert!(file.warnings.is_empty(), "{:?}", file.warnings);
    // the two triangles of lightbox_bottom.ply are the only lights, emitting downwards
    assert_eq!(file.lights.len(), 2);
    for l in &file.lights {
        match l {
            Light::Area {
                frame, radiance, ..
            } => {
                assert!(frame.z.z < -0.99);
                assert_eq!(*radiance, Rgb::splat(25.033299));
            }
            _ => panic!("only area lights"),
        }
    }
    let st = file.settings();
    assert_eq!(
        (st.width, st.height, st.sample_count, st.max_path_length),
        (512, 512, 64, 10)
    );

    let builtin = support::build("cornell", 64, 64, Projection::Perspective);
    let bc = &builtin.camera;
    let fc = file.camera(cam(64, 64)).unwrap();
    assert!(
        close(fc.position, bc.position, 1e-4),
        "{} vs {}",
        fc.position,
        bc.position
    );
    assert!(
        close(fc.forward, bc.forward, 1e-4),
        "{} vs {}",
        fc.forward,
        bc.forward
    );
    assert!(close(fc.up, bc.up, 1e-4) && close(fc.right, bc.right, 1e-4));
    assert!((fc.image_plane_dist - bc.image_plane_dist).abs() < 1e-4 * bc.image_plane_dist);
    for p in [
        Vec3::new(-1.27029, 1.30455, -1.28002),
        Vec3::new(1.28975, 1.30455, 1.28002),
        Vec3::new(-0.53885, 0.02453, -0.78002),
        Vec3::new(0.55831, 0.02453, -0.78002),
        Vec3::new(0.0, 0.0, 1.26),
    ] {
        let (a, b) = (fc.project(p).unwrap(), bc.project(p).unwrap());
        assert!(
            (a.raster - b.raster).length() < 1.0,
            "{p}: {} vs {}",
            a.raster,
            b.raster
        );
    }
    // the image is not mirrored: the green wall (x = -1.27) is on the left
    let green = fc.project(Vec3::new(-1.2, 0.5, 0.0)).unwrap();
    assert!(green.raster.x < 16.0);

    // same renders within noise (both path tracing, 64 iterations)
    let scene = SceneSpec::parse(CORNELL)
        .unwrap()
        .build_with(cam(64, 64), &quiet())
        .unwrap();
    let settings = Settings {
        max_path_length: st.max_path_length,
        ..Settings::default()
    };
    let a = support::render_stats(&scene, Algorithm::PathTracing, &settings, 64);
    let b = support::render_stats(&builtin, Algorithm::PathTracing, &settings, 64);
    let rel = (a.mean - b.mean).abs() / b.mean;
    assert!(
        rel < 0.02,
        "image means {} vs {} ({:.2}%)",
        a.mean,
        b.mean,
        100.0 * rel
    );
    support::assert_blocks_agree("cornell.xml vs cornell", &a, &b, 5.0, 0.05, None);
}

// ---------------------------------------------------------------- ../shared scenes

#[test]
fn shared_scenes_load_and_render() {
    let shared = Path::new(SHARED).join("scenes");
    if !Path::new(SHARED).exists() {
        println!("skipping: ../shared not found");
        return;
    }
    for (file, opts) in [
        ("cbox/cbox.xml", quiet()),
        ("spaceship/spaceship.xml", lenient()),
    ] {
        let path = shared.join(file);
        if !path.exists() {
            println!("skipping: {} not found", path.display());
            continue;
        }
        let loaded = mitsuba::load(&path, &opts).unwrap_or_else(|e| panic!("{e}"));
        assert!(!loaded.lights.is_empty() && !loaded.primitives.is_empty());
        let scene = SceneSpec::File(path.clone())
            .build_with(cam(32, 32), &opts)
            .unwrap();
        let mut pixels = vec![Rgb::ZERO; 32 * 32];
        support::render_iteration(
            &scene,
            Algorithm::PathTracing,
            &Settings::default(),
            0,
            &mut pixels,
        );
        let mean: f32 = pixels.iter().map(|p| p.x + p.y + p.z).sum::<f32>() / (3.0 * 1024.0);
        assert!(mean.is_finite() && mean > 0.0, "{file}: mean {mean}");
    }
    // spaceship's microfacet BSDFs (roughconductor, roughplastic, roughdielectric) load
    // without --lenient
    let path = shared.join("spaceship/spaceship.xml");
    if path.exists() {
        let s = mitsuba::load(&path, &quiet()).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.materials.iter().any(|m| m.rough.is_some()));
    }
}

// ---------------------------------------------------------------- robustness

/// Mutates `base`: byte flips, deletions, insertions of interesting tokens, duplicated
/// slices, truncation.
fn mutate(base: &[u8], rng: &mut Rng, tokens: &[&[u8]]) -> Vec<u8> {
    let mut v = base.to_vec();
    let n = 1 + (rng.next_u32() % 8) as usize;
    for _ in 0..n {
        let len = v.len().max(1);
        let at = rng.next_u32() as usize % len;
        match rng.next_u32() % 6 {
            0 => {
                if !v.is_empty() {
                    let i = at.min(v.len() - 1);
                    v[i] = rng.next_u32() as u8;
                }
            }
            1 => {
                let end = (at + 1 + rng.next_u32() as usize % 16).min(v.len());
                if at < end {
                    v.drain(at..end);
                }
            }
            2 => {
                let t = tokens[rng.next_u32() as usize % tokens.len()];
                let at = at.min(v.len());
                v.splice(at..at, t.iter().copied());
            }
            3 => {
                let end = (at + rng.next_u32() as usize % 64).min(v.len());
                let chunk = v[at.min(end)..end].to_vec();
                let to = rng.next_u32() as usize % (v.len() + 1);
                v.splice(to..to, chunk);
            }
            4 => v.truncate(at),
            _ => {
                if !v.is_empty() {
                    let i = at.min(v.len() - 1);
                    let c = b"0123456789-.e<>/\"= \n"[rng.next_u32() as usize % 20];
                    v[i] = c;
                }
            }
        }
    }
    v
}

/// Mutations that keep the XML well formed more often: a token inserted after a '>', a
/// digit replaced, an element removed.
fn mutate_gently(base: &[u8], rng: &mut Rng, tokens: &[&[u8]]) -> Vec<u8> {
    let mut v = base.to_vec();
    let pick = |v: &[u8], rng: &mut Rng, pred: &dyn Fn(u8) -> bool| -> Option<usize> {
        let idx: Vec<usize> = (0..v.len()).filter(|&i| pred(v[i])).collect();
        (!idx.is_empty()).then(|| idx[rng.next_u32() as usize % idx.len()])
    };
    for _ in 0..1 + rng.next_u32() % 3 {
        match rng.next_u32() % 3 {
            0 => {
                if let Some(i) = pick(&v, rng, &|b| b == b'>') {
                    let t = tokens[rng.next_u32() as usize % tokens.len()];
                    v.splice(i + 1..i + 1, t.iter().copied());
                }
            }
            1 => {
                if let Some(i) = pick(&v, rng, &|b| b.is_ascii_digit()) {
                    v[i] = b"0123456789-.e,"[rng.next_u32() as usize % 14];
                }
            }
            _ => {
                // drop one element: from a '<' to the next '>'
                if let Some(i) = pick(&v, rng, &|b| b == b'<') {
                    if let Some(j) = v[i..].iter().position(|&b| b == b'>') {
                        v.drain(i..i + j + 1);
                    }
                }
            }
        }
    }
    v
}

fn random_bytes(rng: &mut Rng, max: usize) -> Vec<u8> {
    let n = rng.next_u32() as usize % max;
    (0..n).map(|_| rng.next_u32() as u8).collect()
}

#[test]
fn random_and_mutated_input_never_panics() {
    let start = Instant::now();
    let mut rng = Rng::new(77, 1, 2);
    let dir = Path::new(CORNELL).parent().unwrap().join("fuzz.xml");
    let xml = fs::read(CORNELL).unwrap();
    let xml_tokens: &[&[u8]] = &[
        b"<include filename=\"fuzz.xml\"/>",
        b"<ref id=\"x\"/>",
        b"$spp",
        b"<shape type=\"sphere\"><emitter type=\"area\"/></shape>",
        b"<transform name=\"to_world\"><scale value=\"0\"/></transform>",
        b"<bsdf type=\"twosided\" id=\"x\"><ref id=\"x\"/></bsdf>",
        b"<float name=\"fov\" value=\"1e40\"/>",
        b"<integer name=\"width\" value=\"99999999999\"/>",
        b"<spectrum name=\"reflectance\" value=\"700:1, 400:2\"/>",
        b"version=\"0.5\"",
        b"&amp;",
        b"&#0;",
        b"<!--",
        b"]]>",
    ];
    let run = |bytes: &[u8]| -> bool {
        let text = String::from_utf8_lossy(bytes).into_owned();
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| {
            // relative mesh names resolve in tests/data/cornell-scene
            let opts = FileOptions {
                quiet: true,
                lenient: true,
                ..Default::default()
            };
            match mitsuba::load_str(&text, &dir, &opts) {
                Ok(f) => f.camera(cam(8, 8)).is_ok(),
                Err(e) => {
                    // every error names a place
                    let s = e.to_string();
                    assert!(s.contains(".xml:") || s.contains("no light"), "{s}");
                    false
                }
            }
        });
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "slow on input:\n{text}"
        );
        r.unwrap_or_else(|_| panic!("panic on input:\n{text}"))
    };
    let mut loaded = 0;
    for i in 0..4000 {
        let ok = match i % 10 {
            0 => run(&random_bytes(&mut rng, 512)),
            1..=5 => run(&mutate_gently(&xml, &mut rng, xml_tokens)),
            _ => run(&mutate(&xml, &mut rng, xml_tokens)),
        };
        loaded += ok as usize;
    }
    // the mutations reach the element layer: some inputs still load, many do not
    assert!(
        (200..3800).contains(&loaded),
        "{loaded} of 4000 mutated scenes loaded"
    );
    let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\ng g\nf -1 -2 -3\no o\nf 1//1 3//1 4//1\n";
    let ply_ascii = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
    let mut ply_bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        ply_bin.extend_from_slice(&x.to_le_bytes());
    }
    ply_bin.push(3);
    for i in [0u32, 1, 2] {
        ply_bin.extend_from_slice(&i.to_le_bytes());
    }
    let mesh_tokens: &[&[u8]] = &[
        b"f 1/9223372036854775807/1 1 1\n",
        b"f -99 1 1\n",
        b"v 1e39 0 0\n",
        b"element vertex 4294967295\n",
        b"element face 18446744073709551615\n",
        b"property list uint uint vertex_indices\n",
        b"\xff\xff\xff\xff",
        b"nan ",
        b"mtllib x.mtl\nusemtl m\n",
    ];
    for i in 0..20000 {
        let bytes = match i % 4 {
            0 => mutate(obj, &mut rng, mesh_tokens),
            1 => mutate(ply_ascii, &mut rng, mesh_tokens),
            2 => mutate(&ply_bin, &mut rng, mesh_tokens),
            _ => random_bytes(&mut rng, 256),
        };
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| {
            let _ = mesh::parse_obj(&bytes);
            let _ = mesh::parse_ply(&bytes);
        });
        assert!(
            r.is_ok(),
            "panic on mesh input {:?}",
            String::from_utf8_lossy(&bytes)
        );
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "slow on {:?}",
            String::from_utf8_lossy(&bytes)
        );
    }
    assert!(
        start.elapsed() < Duration::from_secs(120),
        "took {:?}",
        start.elapsed()
    );
}

#[test]
fn mesh_sizes_are_checked_against_the_file_size() {
    // a header that claims billions of vertices must fail fast, without allocating them
    let t = Instant::now();
    let e = mesh::parse_ply(b"ply\nformat binary_little_endian 1.0\nelement vertex 3000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n").unwrap_err();
    assert!(e.contains("claims"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(1));
}

#[test]
fn spot_and_envmap_emitters() {
    let dir = TempDir::new("envmap");
    let mut img = weld::image_io::Image::new(4, 2);
    for (i, p) in img.data.iter_mut().enumerate() {
        *p = Rgb::new(i as f32 + 1.0, 0.5, 0.25);
    }
    let map = dir.join("sky.pfm");
    weld::image_io::write_image(&map, &img).unwrap();
    let text = scene(&format!(
        r#"<emitter type="spot"><rgb name="intensity" value="7"/><float name="cutoff_angle" value="40"/>
             <transform name="to_world"><lookat origin="1, 2, 3" target="1, 2, 0" up="0, 1, 0"/></transform></emitter>
           <emitter type="spot"/>
           <emitter type="envmap"><string name="filename" value="{}"/><float name="scale" value="2"/>
             <transform name="to_world"><rotate y="1" angle="90"/></transform></emitter>"#,
        map.display()
    ));
    let s = load(&text);
    assert_eq!(s.lights.len(), 3);
    match &s.lights[0] {
        Light::Spot {
            position,
            frame,
            intensity,
            cos_cutoff,
            cos_falloff_start,
        } => {
            assert!(close(*position, Vec3::new(1.0, 2.0, 3.0), 1e-6));
            assert!(close(frame.z, -Vec3::Z, 1e-6));
            assert_eq!(*intensity, Rgb::splat(7.0));
            assert!((cos_cutoff - 40f32.to_radians().cos()).abs() < 1e-6);
            assert!((cos_falloff_start - 30f32.to_radians().cos()).abs() < 1e-6);
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[1] {
        // Mitsuba's defaults: at the origin along +z, cutoff 20, beam width 15 degrees
        Light::Spot {
            position,
            frame,
            intensity,
            cos_cutoff,
            cos_falloff_start,
        } => {
            assert_eq!(*position, Vec3::ZERO);
            assert!(close(frame.z, Vec3::Z, 1e-6));
            assert_eq!(*intensity, Rgb::ONE);
            assert!((cos_cutoff - 20f32.to_radians().cos()).abs() < 1e-6);
            assert!((cos_falloff_start - 15f32.to_radians().cos()).abs() < 1e-6);
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[2] {
        Light::EnvMap(m) => {
            assert_eq!((m.width(), m.height()), (4, 2));
            // local -z (u = 0, column 0, upper row slightly above the horizon) is world
            // -x after the 90 degree rotation about y
            let up = 0.1;
            assert_eq!(
                m.lookup(Vec3::new(-1.0, up, -0.01).normalize()),
                Rgb::new(1.0, 0.5, 0.25) * 2.0
            );
            // local +x is world -z, local +z world +x: u = 3/8 (column 1) is world
            // (1, 0, -1); lower row: column 1 of row 1
            assert_eq!(
                m.lookup(Vec3::new(1.0, -up, -1.0).normalize()),
                Rgb::new(6.0, 0.5, 0.25) * 2.0
            );
        }
        l => panic!("{l:?}"),
    }
    // a constant and an envmap together are rejected
    let both = scene(&format!(
        r#"<emitter type="envmap"><string name="filename" value="{}"/></emitter>
           <emitter type="constant"/>"#,
        map.display()
    ));
    assert!(load_err(&both, &quiet()).contains("cannot be combined"));
}

// ---------------------------------------------------------------- textures and shading

/// Writes an 8-bit sRGB PNG (or JPEG, by the extension) of `w` x `h` pixels.
fn write_rgb8(path: &Path, w: u32, h: u32, pixels: &[[u8; 3]]) {
    let data: Vec<u8> = pixels.iter().flatten().copied().collect();
    image::RgbImage::from_raw(w, h, data)
        .unwrap()
        .save(path)
        .unwrap();
}

fn srgb(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The diffuse value `f` (times pi) of the BSDF where a ray straight down onto (x, y, 1)
/// hits the scene.
fn diffuse_at(scene: &weld::scene::Scene, x: f32, y: f32) -> Rgb {
    use weld::bsdf::{Bsdf, Transport};
    let ray = weld::geometry::Ray::new(Vec3::new(x, y, 1.0), -Vec3::Z);
    let hit = scene.intersect(&ray).expect("hit");
    let m = &scene.materials[hit.material as usize];
    let b = Bsdf::at(m, ray.dir, &hit.shading(), Transport::Radiance).unwrap();
    b.evaluate(Vec3::Z)
        .map_or(Rgb::ZERO, |e| e.f * std::f32::consts::PI)
}

/// `bitmap` (PNG sRGB-decoded, PNG raw, JPEG, EXR linear; filter_type, wrap_mode, to_uv)
/// and `checkerboard` (defaults 0.4 / 0.2, nested or shared by `<ref>` with an id) in
/// every reflectance slot, and the value a hit sees: Mitsuba's rectangle parameterisation
/// ((x + 1) / 2, (y + 1) / 2), nearest and bilinear lookups, the checkerboard's tiles.
#[test]
fn bitmap_and_checkerboard_textures() {
    use weld::texture::{Filter, Texture, Wrap};
    let d = TempDir::new("tex");
    write_rgb8(&d.join("rb.png"), 2, 1, &[[255, 0, 0], [0, 0, 255]]);
    write_rgb8(&d.join("grey.jpg"), 8, 8, &[[128, 128, 128]; 64]);
    let mut exr = weld::image_io::Image::new(2, 1);
    exr.data = vec![Rgb::new(0.25, 0.5, 0.75), Rgb::new(0.1, 0.2, 0.3)];
    weld::image_io::write_image(&d.join("lin.exr"), &exr).unwrap();
    let xml = scene(
        r#"<texture type="checkerboard" id="chk">
             <rgb name="color0" value="0.9"/><rgb name="color1" value="0.1"/>
             <transform name="to_uv"><scale x="2" y="2"/></transform>
           </texture>
           <shape type="rectangle">
             <bsdf type="diffuse"><texture type="bitmap" name="reflectance">
               <string name="filename" value="rb.png"/>
               <string name="filter_type" value="nearest"/>
               <string name="wrap_mode" value="clamp"/>
             </texture></bsdf>
           </shape>
           <shape type="rectangle">
             <transform name="to_world"><translate z="-1"/></transform>
             <bsdf type="plastic"><ref name="diffuse_reflectance" id="chk"/></bsdf>
           </shape>
           <shape type="rectangle">
             <transform name="to_world"><translate z="-2"/></transform>
             <bsdf type="roughplastic"><ref name="diffuse_reflectance" id="chk"/>
               <texture type="checkerboard" name="specular_reflectance"/></bsdf>
           </shape>
           <shape type="rectangle">
             <transform name="to_world"><translate z="-3"/></transform>
             <bsdf type="twosided"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">
               <string name="filename" value="lin.exr"/>
             </texture></bsdf></bsdf>
           </shape>
           <shape type="rectangle">
             <transform name="to_world"><translate z="-4"/></transform>
             <bsdf type="conductor"><texture type="bitmap" name="specular_reflectance">
               <string name="filename" value="grey.jpg"/>
             </texture></bsdf>
           </shape>
           <shape type="rectangle">
             <transform name="to_world"><translate z="-5"/></transform>
             <bsdf type="dielectric"><texture type="bitmap" name="specular_reflectance">
               <string name="filename" value="rb.png"/><boolean name="raw" value="true"/>
               <string name="wrap_mode" value="mirror"/>
             </texture></bsdf>
           </shape>
           <emitter type="constant"/>"#,
    );
    let path = d.write("s.xml", xml.as_bytes());
    let s = mitsuba::load(&path, &quiet()).unwrap();
    assert!(
        s.warnings.iter().all(|w| !w.contains("unused")),
        "{:?}",
        s.warnings
    );
    let mat = |i: usize| &s.materials[s.primitives[2 * i].material as usize];
    // PNG, nearest, clamp: sRGB-decoded texels
    let Some(Texture::Bitmap(b)) = mat(0).textures.diffuse.as_deref() else {
        panic!("{:?}", mat(0));
    };
    assert_eq!((b.filter, b.wrap), (Filter::Nearest, Wrap::Clamp));
    assert_eq!(
        b.image.data,
        vec![Rgb::new(1.0, 0.0, 0.0), Rgb::new(0.0, 0.0, 1.0)]
    );
    assert_eq!(mat(0).diffuse, Rgb::ONE);
    // the checkerboard is shared; plastic keeps its (1 - F0) factor
    let (c1, c2) = (
        mat(1).textures.diffuse.clone().unwrap(),
        mat(2).textures.diffuse.clone().unwrap(),
    );
    assert!(std::sync::Arc::ptr_eq(&c1, &c2));
    assert!(matches!(*c1, Texture::Checkerboard { color0, to_uv, .. }
        if color0 == Rgb::splat(0.9) && to_uv.m == [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]));
    assert!(
        (mat(1).diffuse.x - (1.0 - 0.0387)).abs() < 2e-3,
        "{:?}",
        mat(1).diffuse
    );
    assert!(matches!(mat(2).textures.specular.as_deref(),
        Some(Texture::Checkerboard { color0, color1, .. }) if *color0 == Rgb::splat(0.4) && *color1 == Rgb::splat(0.2)));
    // EXR: linear, bilinear and repeat by default; two-sided keeps the texture
    let Some(Texture::Bitmap(b)) = mat(3).textures.diffuse.as_deref() else {
        panic!()
    };
    assert_eq!(
        (b.filter, b.wrap, &b.image.data),
        (Filter::Bilinear, Wrap::Repeat, &exr.data)
    );
    assert!(mat(3).two_sided);
    // JPEG: sRGB-decoded grey (lossy, but a flat image stays flat)
    let Some(Texture::Bitmap(b)) = mat(4).textures.specular.as_deref() else {
        panic!()
    };
    assert!(
        (b.image.data[9].x - srgb(128)).abs() < 0.01,
        "{:?}",
        b.image.data[9]
    );
    // raw PNG: the encoded values
    let Some(Texture::Bitmap(b)) = mat(5).textures.specular.as_deref() else {
        panic!()
    };
    assert_eq!(
        (b.wrap, b.image.data[0]),
        (Wrap::Mirror, Rgb::new(1.0, 0.0, 0.0))
    );
    assert!(mat(5).ior.is_some());

    // What hits see.
    let sc = s.into_scene("tex".into(), cam(8, 8)).unwrap();
    let close3 = |a: Rgb, b: Rgb| (a - b).abs().max_element() < 1e-5;
    assert!(close3(diffuse_at(&sc, -0.5, 0.3), Rgb::new(1.0, 0.0, 0.0)));
    assert!(close3(diffuse_at(&sc, 0.5, -0.3), Rgb::new(0.0, 0.0, 1.0)));
    assert!(close3(diffuse_at(&sc, 0.99, 0.99), Rgb::new(0.0, 0.0, 1.0)));
    let sc = {
        // the checkerboard plastic alone (the top rectangle removed by a second file)
        let xml = xml.replacen(
            "<shape type=\"rectangle\">",
            "<shape type=\"rectangle\"><transform name=\"to_world\"><translate z=\"-10\"/></transform>",
            1,
        );
        let path = d.write("s2.xml", xml.as_bytes());
        mitsuba::load(&path, &quiet())
            .unwrap()
            .into_scene("tex2".into(), cam(8, 8))
            .unwrap()
    };
    let f = 1.0 - 0.0387;
    // uv (0.125, 0.125) -> (0.25, 0.25): color0; uv (0.375, 0.125) -> (0.75, 0.25): color1
    let v = diffuse_at(&sc, -0.75, -0.75);
    assert!((v.x - 0.9 * f).abs() < 2e-3, "{v}");
    let v = diffuse_at(&sc, -0.25, -0.75);
    assert!((v.x - 0.1 * f).abs() < 1e-3, "{v}");
}

/// OBJ `vt` / `vn` and PLY `u, v` / `nx, ny, nz` become per-primitive attributes in the
/// triangles' (possibly re-wound) vertex order: OBJ v flipped unless flip_tex_coords is
/// false, normals dropped with face_normals, negated with flip_normals; the analytic
/// sphere gets Mitsuba's (phi / 2 pi, theta / pi); shapes without any have none.
#[test]
fn meshes_with_texture_coordinates_and_normals() {
    use weld::geometry::SurfaceAttributes as A;
    let d = TempDir::new("attr");
    d.write(
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 0.25\nvn 0 0 1\nvn 0 0.6 0.8\nvn 0.6 0 0.8\nf 1/1/1 2/2/2 3/3/3\n",
    );
    d.write(
        "m.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n0 1 0 0 0 1 0 0.5\n3 0 1 2\n",
    );
    let xml = scene(
        r#"<shape type="obj"><string name="filename" value="m.obj"/></shape>
           <shape type="obj"><string name="filename" value="m.obj"/><boolean name="flip_tex_coords" value="false"/></shape>
           <shape type="obj"><string name="filename" value="m.obj"/><boolean name="face_normals" value="true"/></shape>
           <shape type="ply"><string name="filename" value="m.ply"/><boolean name="flip_normals" value="true"/></shape>
           <shape type="sphere"><float name="radius" value="2"/></shape>
           <shape type="obj"><string name="filename" value="plain.obj"/></shape>"#,
    );
    d.write("plain.obj", b"v 0 0 5\nv 1 0 5\nv 0 1 5\nf 1 2 3\n");
    let path = d.write("s.xml", xml.as_bytes());
    let s = mitsuba::load(&path, &quiet()).unwrap();
    assert_eq!(s.attributes.len(), s.primitives.len());
    let uv = |u, v| weld::math::Vec2::new(u, v);
    let n1 = Vec3::new(0.0, 0.6, 0.8);
    match s.attributes[0] {
        A::Triangle {
            normals: Some(n),
            uvs: Some(t),
        } => {
            assert!(close(n[1], n1, 1e-6), "{n:?}");
            assert_eq!(t, [uv(0.0, 1.0), uv(1.0, 1.0), uv(0.0, 0.75)]);
        }
        a => panic!("{a:?}"),
    }
    assert!(matches!(s.attributes[1], A::Triangle { uvs: Some(t), .. } if t[2] == uv(0.0, 0.25)));
    assert!(matches!(
        s.attributes[2],
        A::Triangle {
            normals: None,
            uvs: Some(_)
        }
    ));
    // PLY flipped: the winding is reversed (a, c, b) and the normals negated
    match s.attributes[3] {
        A::Triangle {
            normals: Some(n),
            uvs: Some(t),
        } => {
            assert_eq!(n[0], -Vec3::Z);
            assert_eq!(t, [uv(0.0, 0.0), uv(0.0, 0.5), uv(1.0, 0.0)]);
            assert!(close(tri_normal(&s.primitives[3].shape), -Vec3::Z, 1e-6));
        }
        a => panic!("{a:?}"),
    }
    assert!(matches!(s.attributes[4], A::Sphere { .. }));
    assert_eq!(s.attributes[5], A::None);

    // At hits: interpolated unit shading normals, interpolated uvs, the sphere's uv.
    drop(s);
    let xml = xml.replace("</scene>", "<emitter type=\"constant\"/></scene>");
    let path = d.write("s.xml", xml.as_bytes());
    let sc = mitsuba::load(&path, &quiet())
        .unwrap()
        .into_scene("attr".into(), cam(8, 8))
        .unwrap();
    let hit = |o: Vec3, dir: Vec3| sc.intersect(&weld::geometry::Ray::new(o, dir)).unwrap();
    // the sphere of radius 2: +x is phi = 0, theta = 90 degrees; +y is phi = 90 degrees
    let h = hit(Vec3::new(5.0, 0.0, 0.0), -Vec3::X);
    assert!((h.uv - uv(0.0, 0.5)).length() < 1e-5, "{}", h.uv);
    let h = hit(Vec3::new(0.0, 5.0, 0.0), -Vec3::Y);
    assert!((h.uv - uv(0.25, 0.5)).length() < 1e-5, "{}", h.uv);
    assert_eq!(h.shading_normal, h.point.normal);
    // the top of the plain triangle at z = 5: no attributes
    let h = hit(Vec3::new(0.2, 0.2, 9.0), -Vec3::Z);
    assert_eq!((h.shading_normal, h.uv), (h.point.normal, uv(0.0, 0.0)));
}

/// thindielectric maps to the thin sheet (int_ior / ext_ior; its specular_reflectance),
/// and specular_transmittance other than 1 is refused with its place.
#[test]
fn thin_dielectric_mapping() {
    let m = material_of(
        r#"<bsdf type="thindielectric"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/><rgb name="specular_reflectance" value="0.8"/></bsdf>"#,
    );
    assert_eq!(
        (m.thin_ior, m.ior, m.mirror),
        (Some(1.5), None, Rgb::splat(0.8))
    );
    let m = material_of(r#"<bsdf type="thindielectric"/>"#);
    assert!((m.thin_ior.unwrap() - 1.5046 / 1.000277).abs() < 1e-5);
    let e = load_err(
        &scene("<shape type=\"rectangle\"><bsdf type=\"thindielectric\">\n<rgb name=\"specular_transmittance\" value=\"0.5\"/></bsdf></shape>"),
        &quiet(),
    );
    assert!(
        e.starts_with("inline.xml:2:1:") && e.contains("specular_transmittance"),
        "{e}"
    );
}

/// One failing input per new kind of error, each at the offending element's
/// file:line:column: a missing texture file, an unreadable image, an unsupported image
/// format, a parameter of the wrong type, unknown filter_type and wrap_mode values, and
/// a texture where only colours are allowed.
#[test]
fn texture_errors_name_the_place() {
    let d = TempDir::new("texerr");
    d.write("bad.png", b"this is not a PNG file");
    d.write("bad.exr", b"nor an EXR");
    d.write("pic.tga", b"");
    write_rgb8(&d.join("ok.png"), 1, 1, &[[1, 2, 3]]);
    let cases: [(&str, &str); 8] = [
        (
            r#"<string name="filename" value="missing.png"/>"#,
            "cannot load texture 'missing.png'",
        ),
        (
            r#"<string name="filename" value="bad.png"/>"#,
            "cannot load texture 'bad.png'",
        ),
        (
            r#"<string name="filename" value="bad.exr"/>"#,
            "cannot load texture 'bad.exr'",
        ),
        (
            r#"<string name="filename" value="pic.tga"/>"#,
            "unsupported texture format",
        ),
        (
            r#"<float name="filename" value="1"/>"#,
            "must be a <string>",
        ),
        (
            r#"<string name="filename" value="ok.png"/><string name="filter_type" value="cubic"/>"#,
            "filter_type 'cubic'",
        ),
        (
            r#"<string name="filename" value="ok.png"/><string name="wrap_mode" value="tile"/>"#,
            "wrap_mode 'tile'",
        ),
        (
            r#"<string name="filename" value="ok.png"/><float name="raw" value="1"/>"#,
            "must be a <boolean>",
        ),
    ];
    for (i, (param, needle)) in cases.iter().enumerate() {
        let xml = format!(
            "<scene version=\"3.0.0\">\n<shape type=\"rectangle\">\n<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\">\n{param}\n</texture></bsdf></shape></scene>"
        );
        let path = d.write(&format!("e{i}.xml"), xml.as_bytes());
        let e = mitsuba::load(&path, &quiet())
            .err()
            .unwrap_or_else(|| panic!("{param}"))
            .to_string();
        let at = format!("{}:5:", path.display());
        assert!(e.starts_with(&at) && e.contains(needle), "{param}: {e}");
    }
    let xml = "<scene version=\"3.0.0\">\n<shape type=\"rectangle\">\n<emitter type=\"area\">\n<texture type=\"checkerboard\" name=\"radiance\"/></emitter></shape></scene>";
    let e = load_err(xml, &quiet());
    assert!(
        e.starts_with("inline.xml:4:1:") && e.contains("unsupported"),
        "{e}"
    );
}
