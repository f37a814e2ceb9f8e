//! Bitmap and procedural textures, texture coordinates and normals of meshes, thin
//! dielectrics, and texture errors.

#[allow(unused_imports)]
use super::*;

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
    // the checkerboard is shared; plastic keeps its internal-scattering normalisation
    let norm = 1.0 / (1.0 - weld::bsdf::fresnel_diffuse_reflectance(1.000277 / 1.49));
    let (c1, c2) = (
        mat(1).textures.diffuse.clone().unwrap(),
        mat(2).textures.diffuse.clone().unwrap(),
    );
    assert!(std::sync::Arc::ptr_eq(&c1, &c2));
    assert!(matches!(*c1, Texture::Checkerboard { color0, to_uv, .. }
        if color0 == Rgb::splat(0.9) && to_uv.m == [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]));
    assert!(
        (mat(1).diffuse.x - norm).abs() < 1e-5,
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
    // seen and evaluated along the normal: both coat transmissions (1 - F0) and 1 / eta^2
    let eta = 1.49f32 / 1.000277;
    let t = 1.0 - ((eta - 1.0) / (eta + 1.0)).powi(2);
    let f = norm * t * t / (eta * eta);
    // uv (0.125, 0.125) -> (0.25, 0.25): color0; uv (0.375, 0.125) -> (0.75, 0.25): color1
    let v = diffuse_at(&sc, -0.75, -0.75);
    assert!((v.x - 0.9 * f).abs() < 1e-4, "{v}");
    let v = diffuse_at(&sc, -0.25, -0.75);
    assert!((v.x - 0.1 * f).abs() < 1e-4, "{v}");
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
    let m = material_of(
        r#"<bsdf type="thindielectric"><rgb name="specular_transmittance" value="0.5"/></bsdf>"#,
    );
    assert_eq!(m.exact.transmittance, Some(Rgb::splat(0.5)));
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
    // A textured radiance on an analytic sphere (meshes only).
    let xml = "<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n<emitter type=\"area\">\n<texture type=\"checkerboard\" name=\"radiance\"/></emitter></shape></scene>";
    let e = load_err(xml, &quiet());
    assert!(e.starts_with("inline.xml:"), "{e}");
}
