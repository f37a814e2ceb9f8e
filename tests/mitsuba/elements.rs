//! Every element the loader supports on small inline scenes: shapes and transforms,
//! materials, emitters, sensor, film, sampler and integrator.

#[allow(unused_imports)]
use super::*;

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
    assert_eq!(p.len(), 2 + 12 + 1 + 1 + 2 + 2);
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
    // disk rotated +90 degrees about x, analytic: +z goes to -y
    match p[14].shape {
        Shape::Disk {
            center,
            normal,
            radius,
        } => {
            assert!(close(normal, -Vec3::Y, 1e-6), "{normal:?}");
            assert!(close(center, Vec3::ZERO, 1e-6) && (radius - 1.0).abs() < 1e-6);
        }
        _ => panic!("a disk that stays circular is analytic"),
    }
    match p[15].shape {
        Shape::Sphere { center, radius } => {
            assert_eq!(center, Vec3::new(1.0, 2.0, 3.0));
            assert_eq!(radius, 0.5);
        }
        _ => panic!("a non-emitting sphere stays analytic"),
    }
    // a mirroring transform turns the normal with it (inverse transpose): -z
    assert!(close(tri_normal(&p[16].shape), -Vec3::Z, 1e-6));
    assert!(close(tri_normal(&p[18].shape), -Vec3::Z, 1e-6));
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
    // named metals and eta / k: Mitsuba's conductor (complex Fresnel per channel)
    let au = material_of(r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#);
    let c = au.exact.conductor.expect("gold is a conductor");
    assert_eq!(au.mirror, Rgb::ONE);
    assert!(
        (c.eta.x - 0.1431).abs() < 1e-3 && (c.k.z - 1.6032).abs() < 1e-3,
        "{c:?}"
    );
    let m = material_of(
        r#"<bsdf type="conductor"><float name="eta" value="2"/><float name="k" value="0"/></bsdf>"#,
    );
    let c = m.exact.conductor.unwrap();
    assert_eq!((c.eta, c.k), (Rgb::splat(2.0), Rgb::ZERO));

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

    // plastic: Mitsuba's coat (diffuse / (1 - fdr_int), mirror weighted by F)
    let m = material_of(
        r#"<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.5"/><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>"#,
    );
    let fdr_int = weld::bsdf::fresnel_diffuse_reflectance(1.0 / 1.5);
    assert!((fdr_int - 0.5968).abs() < 1e-3, "{fdr_int}");
    assert!(
        m.mirror == Rgb::ONE && (m.diffuse.x - 0.5 / (1.0 - fdr_int)).abs() < 1e-6,
        "{m:?}"
    );
    let coat = m.exact.coat.unwrap();
    assert!(
        coat.eta == 1.5 && coat.rough.is_none() && (coat.specular_weight - 2.0 / 3.0).abs() < 1e-6
    );

    // missing: Mitsuba's default diffuse 0.5 (null: see tests/bsdf_plugins.rs)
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
            alpha_v: 0.1,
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
    let table = m.exact.coat.as_ref().unwrap().rough.clone().unwrap();
    let r_int = table.internal_reflectance;
    assert!(r_int > 0.4 && r_int < 0.6, "{r_int}");
    assert_eq!(m.diffuse, Rgb::splat(0.5 / (1.0 - r_int)));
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
    // anisotropic roughness on a rough plastic (Mitsuba refuses it too): an error,
    // lenient uses the mean with a warning
    let text = scene(
        r#"<shape type="rectangle"><bsdf type="roughplastic"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf></shape>"#,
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
    let text = scene("\n  <emitter type=\"sunsky\"/>");
    assert!(load_err(&text, &quiet()).starts_with("inline.xml:2:3: <emitter type=\"sunsky\">"));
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
            min_path_length: None,
            rr_depth: None,
            projection: Projection::Perspective,
        }
    );
    assert_eq!(mitsuba::max_path_length(-1), 64);
    assert_eq!(mitsuba::max_path_length(10), 10);
}

#[test]
fn unused_parameters_are_errors_and_warnings_when_lenient() {
    let text = scene(
        "\n<shape type=\"rectangle\"><bsdf type=\"diffuse\">\n   <float name=\"bogus\" value=\"1\"/></bsdf></shape>",
    );
    let e = mitsuba::load_str(&text, Path::new("inline.xml"), &quiet())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(
            "inline.xml:3:4: parameter 'bogus' of <bsdf type=\"diffuse\"> is not supported"
        ),
        "{e}"
    );
    let s = mitsuba::load_str(&text, Path::new("inline.xml"), &lenient()).unwrap();
    let unused: Vec<&String> = s.warnings.iter().filter(|w| w.contains("unused")).collect();
    assert_eq!(
        unused,
        vec!["inline.xml:3:4: unused parameter 'bogus' in <bsdf type=\"diffuse\">"]
    );
    assert!(s.warnings.iter().any(|w| w.contains("no <sensor>")));
}
