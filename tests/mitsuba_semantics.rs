//! Mitsuba 3's meaning of scene files where a reader could differ from it silently: an emitter
//! without a BSDF is black (as an explicit black diffuse BSDF, bit for bit), `max_depth` 0
//! is refused, `near_clip` / `far_clip` are warned when geometry lies where Mitsuba clips,
//! versions Weld cannot read are refused, user values in messages are quoted (a 60 MB
//! attribute never reaches the terminal), and approximations and unsupported parameters
//! that change the image are warned, each approximation once per scene.

mod support;

use std::path::Path;

use support::TempDir;

use weld::camera::Projection;
use weld::math::Rgb;
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::CameraSettings;
use weld::transport::{Algorithm, Settings};

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

fn load(text: &str) -> SceneFile {
    mitsuba::load_str(text, Path::new("inline.xml"), &quiet())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load_lenient(text: &str) -> SceneFile {
    let opts = FileOptions {
        lenient: true,
        ..quiet()
    };
    mitsuba::load_str(text, Path::new("inline.xml"), &opts)
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load_err(text: &str) -> String {
    match mitsuba::load_str(text, Path::new("inline.xml"), &quiet()) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

const SENSOR: &str = r#"<sensor type="perspective">
    <float name="fov" value="60"/>
    <transform name="to_world"><lookat origin="0 0 4" target="0 0 0" up="0 1 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/></film>
</sensor>"#;

/// A floor lit by an emitting sphere that the camera sees, with `bsdf` inside the emitter's
/// shape.
fn lit_room(bsdf: &str) -> String {
    format!(
        r#"<scene version="3.0.0">{SENSOR}
    <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf></shape>
    <shape type="sphere"><point name="center" x="0.3" y="0.2" z="1"/><float name="radius" value="0.4"/>
        {bsdf}<emitter type="area"><rgb name="radiance" value="2"/></emitter></shape>
    <emitter type="point"><point name="position" x="0" y="2" z="3"/><rgb name="intensity" value="5"/></emitter>
</scene>"#
    )
}

fn render(text: &str) -> Vec<Rgb> {
    let scene = load(text)
        .into_scene(
            "t".into(),
            CameraSettings {
                width: 24,
                height: 24,
                projection: Projection::Perspective,
            },
        )
        .unwrap();
    let mut sum = vec![Rgb::ZERO; 24 * 24];
    let mut pixels = vec![Rgb::ZERO; 24 * 24];
    for i in 0..2 {
        support::render_iteration(&scene, Algorithm::Vcm, &Settings::default(), i, &mut pixels);
        for (s, p) in sum.iter_mut().zip(&pixels) {
            *s += *p;
        }
    }
    sum
}

#[test]
fn an_emitter_without_a_bsdf_is_black() {
    let none = render(&lit_room(""));
    let black = render(&lit_room(
        r#"<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>"#,
    ));
    assert!(none.iter().zip(&black).all(|(a, b)| a == b));
    // The test can fail: Mitsuba's default diffuse 0.5 on the emitter gives another image
    // (light reflected off the sphere).
    let grey = render(&lit_room(
        r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>"#,
    ));
    assert!(none.iter().zip(&grey).any(|(a, b)| a != b));
    // The material itself: reflectance 0; shapes without an emitter keep diffuse 0.5.
    let f = load(&lit_room(""));
    let emitting = f.primitives.iter().find(|p| p.light.is_some()).unwrap();
    assert_eq!(f.materials[emitting.material as usize].diffuse, Rgb::ZERO);
    let f = load(
        r#"<scene version="3.0.0"><shape type="rectangle"/>
        <emitter type="point"><point name="position" x="0" y="0" z="1"/></emitter></scene>"#,
    );
    assert_eq!(
        f.materials[f.primitives[0].material as usize].diffuse,
        Rgb::splat(0.5)
    );
}

#[test]
fn max_depth_zero_is_refused_and_one_is_direct_emission() {
    let text = |d: &str| {
        format!(
            "<scene version=\"3.0.0\">\n<integrator type=\"path\">\n<integer name=\"max_depth\" value=\"{d}\"/></integrator>\n<emitter type=\"constant\"/></scene>"
        )
    };
    let e = load_err(&text("0"));
    assert!(e.starts_with("inline.xml:3:"), "{e}");
    assert!(e.contains("max_depth 0") && e.contains("no light"), "{e}");
    // The settings route (what -r/-i/--max-path-length defaults come from) refuses it too.
    let dir = TempDir::new("depth");
    let path = dir.write("depth0.xml", text("0"));
    let e = mitsuba::settings(&path, &quiet()).unwrap_err().to_string();
    assert!(
        e.contains("depth0.xml:3:") && e.contains("max_depth 0"),
        "{e}"
    );
    assert_eq!(load(&text("1")).settings().max_path_length, 1);
    assert_eq!(load(&text("-1")).settings().max_path_length, 64);
    assert!(load_err(&text("-2")).contains("at least 1"));
}

fn clip_scene(params: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
<sensor type="perspective">
    <float name="fov" value="40"/>{params}
    <transform name="to_world"><lookat origin="0 0 10" target="0 0 0" up="0 1 0"/></transform>
</sensor>
<shape type="rectangle"/>
<emitter type="point"><point name="position" x="0" y="0" z="5"/></emitter>
</scene>"#
    )
}

fn clip_warnings(f: &SceneFile) -> Vec<&String> {
    f.warnings.iter().filter(|w| w.contains("_clip")).collect()
}

#[test]
fn clipping_planes_are_warned_where_they_would_clip() {
    // The rectangle is 10 away: the defaults (0.01, 10000) and planes around it clip nothing.
    for params in [
        "",
        r#"<float name="near_clip" value="5"/><float name="far_clip" value="20"/>"#,
    ] {
        let f = load(&clip_scene(params));
        assert!(clip_warnings(&f).is_empty(), "{params}: {:?}", f.warnings);
    }
    // A far plane in front of it, a near plane behind it: warned, naming the parameter at
    // its line.
    let f = load(&clip_scene(r#"<float name="far_clip" value="9"/>"#));
    let w = clip_warnings(&f);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("inline.xml:3:") && w[0].contains("far_clip = 9"),
        "{}",
        w[0]
    );
    let f = load(&clip_scene(
        r#"<float name="near_clip" value="11"/><float name="far_clip" value="100"/>"#,
    ));
    let w = clip_warnings(&f);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("near_clip = 11"), "{}", w[0]);
    // Geometry beyond the default far plane: warned as Mitsuba's default.
    let far = clip_scene("").replace(
        r#"<shape type="rectangle"/>"#,
        r#"<shape type="rectangle"><transform name="to_world"><translate z="-20000"/></transform></shape>"#,
    );
    let w = load(&far).warnings;
    assert!(
        w.iter()
            .any(|w| w.contains("far_clip = 10000 (Mitsuba's default)")),
        "{w:?}"
    );
    // Invalid planes are errors.
    let e = load_err(&clip_scene(r#"<float name="near_clip" value="0"/>"#));
    assert!(e.contains("near_clip must be positive"), "{e}");
    let e = load_err(&clip_scene(
        r#"<float name="near_clip" value="2"/><float name="far_clip" value="1"/>"#,
    ));
    assert!(e.contains("must be greater than near_clip"), "{e}");
}

#[test]
fn versions_weld_cannot_read_are_refused() {
    let e = load_err("<scene version=\"99\">\n</scene>");
    assert!(e.starts_with("inline.xml:1:1:"), "{e}");
    assert!(e.contains("version '99' is not supported"), "{e}");
    assert!(!e.contains('\n'));
    let e = load_err("<scene version=\"4.0.0\"/>");
    assert!(e.contains("not supported"), "{e}");
    for ok in ["3.0.0", "3.5", "2.1.0", "0.6.0", "0.5.0"] {
        load(&format!(
            "<scene version=\"{ok}\"><emitter type=\"constant\"/></scene>"
        ));
    }
    // An included file of a later version is refused too, naming it.
    let dir = TempDir::new("version");
    dir.write("inc.xml", "<scene version=\"99.0\">\n</scene>");
    let r = mitsuba::load_str(
        "<scene version=\"3.0.0\"><include filename=\"inc.xml\"/></scene>",
        &dir.join("main.xml"),
        &quiet(),
    );
    let e = r.unwrap_err().to_string();
    assert!(
        e.contains("inc.xml:1:1:") && e.contains("'99.0' is not supported"),
        "{e}"
    );
}

#[test]
fn huge_values_are_quoted_not_echoed() {
    let huge = "x".repeat(60_000_000);
    let mid = "y".repeat(100_000);
    let cases = [
        format!(
            r#"<scene version="3.0.0"><shape type="rectangle"><float name="a" value="1"/><bsdf type="diffuse"><float name="reflectance" value="{huge}"/></bsdf></shape></scene>"#
        ),
        format!(r#"<scene version="3.0.0"><shape type="{mid}"/></scene>"#),
        format!(
            r#"<scene version="3.0.0"><shape type="rectangle"><ref id="{mid}"/></shape></scene>"#
        ),
        format!(r#"<scene version="3.0.0"><integer name="{mid}" value="$nothing{mid}"/></scene>"#),
        format!(r#"<scene version="{mid}"/>"#),
        format!(
            r#"<scene version="3.0.0"><shape type="obj"><string name="filename" value="{mid}.obj"/></shape></scene>"#
        ),
        format!(
            r#"<scene version="3.0.0"><bsdf type="diffuse" id="{mid}"/><bsdf type="diffuse" id="{mid}"/></scene>"#
        ),
        format!(
            r#"<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="40"/><string name="fov_axis" value="{mid}"/></sensor></scene>"#
        ),
        format!(
            r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="roughconductor"><string name="distribution" value="{mid}"/></bsdf></shape></scene>"#
        ),
        format!(
            r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="diffuse"><spectrum name="reflectance" value="{mid}"/></bsdf></shape></scene>"#
        ),
        format!(r#"<scene version="3.0.0"><{mid}/></scene>"#),
        format!(r#"<scene version="3.0.0"><float name="a" value="&{mid};"/></scene>"#),
    ];
    for text in &cases {
        let e = load_err(text);
        assert!(e.len() < 400, "{} bytes: {}", e.len(), &e[..400]);
        assert!(!e.contains('\n'), "{e}");
        assert!(e.starts_with("inline.xml:1:"), "{e}");
    }
    // Warnings too (lenient): an unused parameter with a long name.
    let f = load_lenient(&format!(
        r#"<scene version="3.0.0"><shape type="rectangle"><float name="{mid}" value="1"/></shape><emitter type="constant"/></scene>"#
    ));
    assert!(
        f.warnings.iter().all(|w| w.len() < 400),
        "{:?}",
        f.warnings.iter().map(|w| w.len()).collect::<Vec<_>>()
    );
}

fn warnings_of(body: &str) -> Vec<String> {
    load(&format!(
        r#"<scene version="3.0.0"><emitter type="constant"/>{body}</scene>"#
    ))
    .warnings
}

fn count(w: &[String], needle: &str) -> usize {
    w.iter().filter(|w| w.contains(needle)).count()
}

#[test]
fn approximations_are_warned_once_per_scene() {
    let two = |bsdf: &str| {
        format!(r#"<shape type="rectangle">{bsdf}</shape><shape type="cube">{bsdf}</shape>"#)
    };
    // Exact cases are not warned: conductors, plastics (nonlinear or not), null.
    for bsdf in [
        r#"<bsdf type="null"/>"#,
        r#"<bsdf type="conductor"/>"#,
        r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#,
        r#"<bsdf type="plastic"><boolean name="nonlinear" value="true"/></bsdf>"#,
        r#"<bsdf type="roughplastic"/>"#,
    ] {
        let w = warnings_of(&two(bsdf));
        assert_eq!(count(&w, "approximation"), 0, "{w:?}");
    }
    let w = warnings_of(&two(
        r#"<bsdf type="roughplastic"><boolean name="nonlinear" value="false"/></bsdf>"#,
    ));
    assert_eq!(count(&w, "nonlinear"), 0, "{w:?}");
}

#[test]
fn unsupported_parameters_that_change_the_image_are_named() {
    let film = |params: &str| {
        warnings_of(&format!(
            r#"<sensor type="perspective"><film type="hdrfilm">{params}</film></sensor>"#
        ))
    };
    let w = film(r#"<string name="pixel_format" value="luminance"/>"#);
    assert_eq!(count(&w, "'pixel_format'"), 1, "{w:?}");
    let w = film(
        r#"<string name="pixel_format" value="rgba"/><string name="component_format" value="float16"/>"#,
    );
    assert!(w.iter().all(|w| !w.contains("format")), "{w:?}");
    let w = film(r#"<boolean name="high_quality_edges" value="true"/>"#);
    assert_eq!(count(&w, "'high_quality_edges'"), 1, "{w:?}");
    // Integrators: `direct` is paths of two segments (exact), `path` is not warned, and
    // the parameters that change the image are read.
    let w = warnings_of(r#"<integrator type="direct"/>"#);
    assert!(w.iter().all(|w| !w.contains("integrator")), "{w:?}");
    let w = warnings_of(r#"<integrator type="path"/>"#);
    assert!(w.iter().all(|w| !w.contains("integrator")), "{w:?}");
    let w = warnings_of(
        r#"<integrator type="path"><boolean name="hide_emitters" value="true"/></integrator>"#,
    );
    assert!(w.iter().all(|w| !w.contains("hide_emitters")), "{w:?}");
}

/// The shared spaceship scene: its emitting sphere has no BSDF and is black, as in
/// Mitsuba 3 (an emitter with a default white BSDF would make the image about 24 %
/// brighter than Mitsuba 3's).
#[test]
fn spaceship_emitter_is_black() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes/spaceship/spaceship.xml");
    if !path.exists() {
        println!("skipping: ../shared is absent");
        return;
    }
    let f = mitsuba::load(&path, &quiet()).unwrap_or_else(|e| panic!("{e}"));
    let emitting: Vec<_> = f.primitives.iter().filter(|p| p.light.is_some()).collect();
    assert!(!emitting.is_empty());
    assert!(emitting
        .iter()
        .all(|p| f.materials[p.material as usize].diffuse == Rgb::ZERO));
}

/// Meshes without vertex normals get smooth ones, as in Mitsuba 3, with no warning: a
/// curved mesh shades with vertex normals, a planar one and `face_normals` flat.
#[test]
fn meshes_without_normals_are_shaded_smoothly() {
    use weld::geometry::SurfaceAttributes;
    let dir = TempDir::new("smooth");
    let tetra = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    dir.write("tetra.obj", tetra);
    dir.write("quad.obj", quad);
    let smooth = |shape: &str| {
        let f = mitsuba::load_str(
            &format!(r#"<scene version="3.0.0"><emitter type="constant"/>{shape}</scene>"#),
            &dir.join("main.xml"),
            &quiet(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            !f.warnings.iter().any(|w| w.contains("approximation")),
            "{:?}",
            f.warnings
        );
        f.attributes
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
            .count()
    };
    let obj = |name: &str, extra: &str| {
        format!(r#"<shape type="obj"><string name="filename" value="{name}"/>{extra}</shape>"#)
    };
    let curved = smooth(&obj("tetra.obj", ""));
    let flat = smooth(&obj("quad.obj", ""));
    let faceted = smooth(&obj(
        "tetra.obj",
        r#"<boolean name="face_normals" value="true"/>"#,
    ));
    assert_eq!((curved, flat, faceted), (4, 0, 0));
}
