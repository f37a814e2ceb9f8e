//! What makes a file: `<default>`, `$name` and `-D`, `<ref>`, `<include>`, the upgrade of
//! version 0.5 files, one failing input per kind of error, the Cornell box file against
//! the built-in box, and the public scenes of `../shared` when present.

#[allow(unused_imports)]
use super::*;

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
    // the same names in a version 3 file are not upgraded: they are parameters nobody
    // reads, refused (lenient: warned)
    let text = scene(r#"<sensor type="perspective"><float name="nearClip" value="1"/></sensor>"#);
    let e = load_err(&text, &FileOptions::default());
    assert!(e.contains("parameter 'nearClip'"), "{e}");
    let s = mitsuba::load_str(&text, Path::new("inline.xml"), &lenient()).unwrap();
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
            "<shape type=\"heightfield\"/>",
            "2:1: <shape type=\"heightfield\">",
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
