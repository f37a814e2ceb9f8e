//! The Mitsuba loader's participating media: the scenes of `tests/data/media/` load with
//! the media, transitions and camera medium they describe; shapes with media get
//! materials of their own and invisible boundaries stay in the geometry; the scene
//! fingerprint covers media only where there are media; and hostile media are refused
//! at their file position.
//!
//! Tests that read `.vol` grids run once `GridVolume::read` is implemented (until then
//! they say that they are skipped, see [`grid_reading_works`]).

mod support;

use std::path::{Path, PathBuf};

use support::vol::{cloud_vol, vol_bytes};
use support::TempDir;

use weld::camera::Projection;
use weld::math::Rgb;
use weld::medium::{Medium, Phase, Transition};
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, Scene};

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/media")
        .join(name)
}

fn load_file(name: &str) -> SceneFile {
    mitsuba::load(&data(name), &quiet()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn load(text: &str) -> SceneFile {
    mitsuba::load_str(text, Path::new("inline.xml"), &quiet())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load_err(text: &str) -> String {
    match mitsuba::load_str(text, Path::new("inline.xml"), &quiet()) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn scene_of(f: SceneFile) -> Scene {
    f.into_scene(
        "t".into(),
        CameraSettings {
            width: 16,
            height: 16,
            projection: Projection::Perspective,
        },
    )
    .unwrap()
}

/// The 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text.find(needle).expect("needle in text");
    text[..at].matches('\n').count() + 1
}

/// Asserts that `err` is located at `inline.xml`, on the line of `needle`, and says `says`.
fn assert_at(err: &str, text: &str, needle: &str, says: &str) {
    let prefix = format!("inline.xml:{}:", line_of(text, needle));
    assert!(err.starts_with(&prefix), "want {prefix}..., got: {err}");
    assert!(err.contains(says), "want '{says}' in: {err}");
}

/// Whether `GridVolume::read` works in this build: it is the grid work's, and panics
/// with `todo!` until that is merged. Tests that read grids skip (saying so) until then.
fn grid_reading_works() -> bool {
    let dir = TempDir::new("probe");
    let p = dir.write(
        "probe.vol",
        vol_bytes([1, 1, 1], 1, [0.0; 3], [1.0; 3], &[0.5]),
    );
    match std::panic::catch_unwind(|| weld::medium::grid::GridVolume::read(&p)) {
        Ok(_) => true,
        Err(e) => {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            if msg.contains("not yet implemented") {
                eprintln!("skipped: GridVolume::read is not implemented in this build");
                false
            } else {
                std::panic::resume_unwind(e)
            }
        }
    }
}

fn homogeneous(m: &Medium) -> weld::medium::Homogeneous {
    match m {
        Medium::Homogeneous(h) => *h,
        Medium::Grid(_) => panic!("expected a homogeneous medium"),
    }
}

fn close(a: Rgb, b: Rgb) -> bool {
    (a - b).abs().max_element() <= 1e-6 * b.abs().max_element().max(1.0)
}

/// The materials with a transition, with their transitions.
fn transitions(f: &SceneFile) -> Vec<(u32, Transition)> {
    let t = &f.media.transitions;
    assert!(t.is_empty() || t.len() == f.materials.len());
    t.iter()
        .enumerate()
        .filter_map(|(i, t)| t.map(|t| (i as u32, t)))
        .collect()
}

fn primitives_of(f: &SceneFile, material: u32) -> usize {
    f.primitives
        .iter()
        .filter(|p| p.material == material)
        .count()
}

#[test]
fn fog_box_is_a_null_boundary_around_homogeneous_fog() {
    let f = load_file("fog_box.xml");
    assert_eq!(f.media.media.len(), 1);
    let h = homogeneous(&f.media.media[0]);
    assert!(close(h.sigma_t, Rgb::new(1.5, 2.0, 2.5)), "{h:?}");
    assert!(close(h.albedo, Rgb::splat(0.8)));
    assert_eq!(h.phase, Phase::Isotropic);
    assert_eq!(f.media.camera, None);
    let t = transitions(&f);
    assert_eq!(t.len(), 1, "{t:?}");
    let (m, tr) = t[0];
    assert_eq!(
        tr,
        Transition {
            interior: Some(0),
            exterior: None
        }
    );
    // The null cube stays in the geometry: its 12 triangles carry the boundary.
    assert!(f.materials[m as usize].is_null());
    assert_eq!(primitives_of(&f, m), 12);
    assert_eq!(f.integrator.max_depth, 12);
    assert!(f.inputs.iter().any(|p| p.ends_with("room.xml")));
    let scene = scene_of(f);
    assert!(scene.has_media());
    assert_eq!(scene.transition(m), Some(tr));
    assert_eq!(scene.transition(0), None);
}

#[test]
fn glass_liquid_is_a_dielectric_holding_a_scattering_medium() {
    let f = load_file("glass_liquid.xml");
    assert_eq!(f.media.media.len(), 1);
    let h = homogeneous(&f.media.media[0]);
    assert!(close(h.sigma_t, Rgb::splat(2.0)));
    assert!(close(h.albedo, Rgb::new(0.95, 0.9, 0.7)));
    assert_eq!(h.phase, Phase::HenyeyGreenstein { g: 0.3 });
    let t = transitions(&f);
    assert_eq!(t.len(), 1);
    let (m, tr) = t[0];
    assert_eq!(tr.interior, Some(0));
    assert_eq!(tr.exterior, None);
    assert!(!f.materials[m as usize].is_null());
    assert_eq!(primitives_of(&f, m), 1, "the sphere stays analytic");
}

#[test]
fn camera_in_fog_has_the_sensors_medium() {
    let f = load_file("camera_in_fog.xml");
    assert_eq!(f.media.camera, Some(0));
    assert_eq!(f.media.media.len(), 1);
    let h = homogeneous(&f.media.media[0]);
    assert!(close(h.sigma_t, Rgb::splat(0.25)));
    assert_eq!(h.phase, Phase::HenyeyGreenstein { g: 0.2 });
    let t = transitions(&f);
    assert_eq!(t.len(), 1, "only the big null sphere separates media");
    assert_eq!(primitives_of(&f, t[0].0), 1);
    // volpathmis: its parameters are read as for path.
    assert_eq!(f.integrator.max_depth, 12);
    assert_eq!(f.integrator.rr_depth, Some(5));
    let scene = scene_of(f);
    assert_eq!(scene.media.camera, Some(0));
}

#[test]
fn nested_media_separate_glass_and_liquid() {
    let f = load_file("nested.xml");
    assert_eq!(f.media.media.len(), 3);
    let (glass, liquid, fog) = (0, 1, 2);
    let g = homogeneous(&f.media.media[glass]);
    assert!(close(g.sigma_t, Rgb::new(0.1, 0.05, 0.1)));
    assert_eq!(g.albedo, Rgb::ZERO);
    let l = homogeneous(&f.media.media[liquid]);
    // Mitsuba 3's hg default.
    assert_eq!(l.phase, Phase::HenyeyGreenstein { g: 0.8 });
    // The extinction falls with the wavelength: red is the least.
    assert!(
        l.sigma_t.x < l.sigma_t.y && l.sigma_t.y < l.sigma_t.z,
        "{:?}",
        l.sigma_t
    );
    assert!(homogeneous(&f.media.media[fog]).scatters());
    let mut t: Vec<Transition> = transitions(&f).into_iter().map(|(_, t)| t).collect();
    t.sort_by_key(|t| (t.interior, t.exterior));
    assert_eq!(
        t,
        vec![
            Transition {
                interior: Some(glass as u32),
                exterior: None
            },
            Transition {
                interior: Some(liquid as u32),
                exterior: Some(glass as u32)
            },
            Transition {
                interior: Some(fog as u32),
                exterior: None
            },
        ]
    );
    scene_of(f);
}

#[test]
fn beer_lambert_slab_only_absorbs() {
    let f = load_file("beer_lambert.xml");
    assert_eq!(f.media.media.len(), 1);
    let m = &f.media.media[0];
    let h = homogeneous(m);
    assert!(close(h.sigma_t, Rgb::new(0.5, 1.0, 2.0)));
    assert!(!m.scatters());
    let (mat, _) = transitions(&f)[0];
    assert_eq!(primitives_of(&f, mat), 12);
    assert_eq!(
        f.sensor.as_ref().map(|s| s.projection),
        Some(Projection::Orthographic)
    );
}

#[test]
fn cloud_vol_is_made_by_its_generator() {
    let committed = std::fs::read(data("cloud.vol")).unwrap();
    assert_eq!(
        committed,
        cloud_vol(),
        "regenerate: cargo test --release --test media_loader -- --ignored write_cloud_vol"
    );
    assert!(committed.len() < 100_000);
}

/// Writes `tests/data/media/cloud.vol` from its generator (run by hand with `--ignored`).
#[test]
#[ignore]
fn write_cloud_vol() {
    std::fs::write(data("cloud.vol"), cloud_vol()).unwrap();
}

#[test]
fn cloud_reads_its_grid() {
    if !grid_reading_works() {
        return;
    }
    let f = load_file("cloud.xml");
    assert_eq!(f.media.media.len(), 1);
    match &f.media.media[0] {
        Medium::Grid(g) => assert_eq!(g.phase(), Phase::HenyeyGreenstein { g: 0.5 }),
        Medium::Homogeneous(_) => panic!("expected a grid medium"),
    }
    let vol = std::fs::canonicalize(data("cloud.vol")).unwrap();
    assert!(f.inputs.contains(&vol), "{:?}", f.inputs);
    let (m, _) = transitions(&f)[0];
    assert_eq!(primitives_of(&f, m), 12);
    scene_of(f);
}

/// Reading a file's settings interprets no medium: no grid is read.
#[test]
fn settings_read_no_media() {
    for name in ["cloud.xml", "camera_in_fog.xml"] {
        let s = mitsuba::settings(&data(name), &quiet()).unwrap();
        assert_eq!((s.width, s.height), (48, 48));
        assert_eq!(s.max_path_length, 12);
    }
}

const SENSOR: &str = r#"<sensor type="perspective"><transform name="to_world"><lookat origin="0 0 5" target="0 0 0" up="0 1 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>
    <emitter type="point"><point name="position" x="0" y="2" z="2"/><rgb name="intensity" value="5"/></emitter>"#;

fn with_medium(medium: &str) -> String {
    format!(
        "<scene version=\"3.0.0\">{SENSOR}\n<shape type=\"sphere\"><bsdf type=\"null\"/>\n{medium}\n</shape>\n</scene>"
    )
}

#[test]
fn shapes_with_media_get_their_own_materials() {
    let text = format!(
        r#"<scene version="3.0.0">{SENSOR}
    <bsdf type="diffuse" id="d"/>
    <medium type="homogeneous" id="fog"/>
    <shape type="rectangle"><ref id="d"/></shape>
    <shape type="rectangle"><ref id="d"/><ref name="exterior" id="fog"/></shape>
    <shape type="rectangle"><ref id="d"/><ref name="exterior" id="fog"/></shape>
    <shape type="rectangle"><ref id="d"/><ref name="interior" id="fog"/></shape>
    <shape type="rectangle"><bsdf type="null"/></shape>
</scene>"#
    );
    let f = load(&text);
    // Mitsuba 3's defaults.
    let h = homogeneous(&f.media.media[0]);
    assert_eq!((h.sigma_t, h.albedo), (Rgb::ONE, Rgb::splat(0.75)));
    assert_eq!(h.phase, Phase::Isotropic);
    let mats: Vec<u32> = f.primitives.iter().map(|p| p.material).collect();
    // Two triangles a rectangle; the null rectangle without a medium is left out.
    assert_eq!(mats.len(), 8, "{mats:?}");
    let (plain, ext_a, ext_b, int) = (mats[0], mats[2], mats[4], mats[6]);
    assert_eq!(ext_a, ext_b, "one material per combination");
    assert!(plain != ext_a && ext_a != int && plain != int);
    let t = &f.media.transitions;
    assert_eq!(t[plain as usize], None);
    assert_eq!(
        t[ext_a as usize],
        Some(Transition {
            interior: None,
            exterior: Some(0)
        })
    );
    assert_eq!(
        t[int as usize],
        Some(Transition {
            interior: Some(0),
            exterior: None
        })
    );
    assert_eq!(
        format!("{:?}", f.materials[plain as usize]),
        format!("{:?}", f.materials[int as usize]),
        "a copy of the same BSDF"
    );
}

/// The fingerprint's content: media are written where there are media, and only there,
/// and a change of coefficient changes it.
#[test]
fn scene_content_covers_media() {
    let content = |s: &Scene| {
        let mut out = String::new();
        s.write_content(&mut out).unwrap();
        out
    };
    let plain = format!(r#"<scene version="3.0.0">{SENSOR}<shape type="sphere"/></scene>"#);
    let a = content(&scene_of(load(&plain)));
    assert!(!a.contains("media"));
    let fog = |s: &str| {
        with_medium(&format!(
            r#"<medium type="homogeneous" name="interior"><float name="sigma_t" value="{s}"/></medium>"#
        ))
    };
    let b = content(&scene_of(load(&fog("1"))));
    let c = content(&scene_of(load(&fog("1.5"))));
    assert!(b.contains("media"));
    assert_ne!(b, c);
}

#[test]
fn hostile_media_are_refused_at_their_position() {
    let cases: &[(&str, &str, &str)] = &[
        (
            r#"<medium type="homogeneous" name="interior"><rgb name="sigma_t" value="1, -1, 1"/></medium>"#,
            "<rgb name=\"sigma_t\"",
            "sigma_t must be finite and non-negative",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><float name="albedo" value="nan"/></medium>"#,
            "<float name=\"albedo\"",
            "is not a (finite) number",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><rgb name="albedo" value="0.5, 1.2, 0.5"/></medium>"#,
            "<rgb name=\"albedo\"",
            "albedo must lie in [0, 1]",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><phase type="hg"><float name="g" value="1"/></phase></medium>"#,
            "<float name=\"g\"",
            "g must lie in (-1, 1)",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><float name="sigma_t" value="3e38"/><float name="scale" value="10"/></medium>"#,
            "<float name=\"sigma_t\"",
            "not finite in single precision",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><float name="scale" value="-1"/></medium>"#,
            "<float name=\"scale\"",
            "negative",
        ),
        (
            r#"<medium type="fancy" name="interior"/>"#,
            "<medium type=\"fancy\"",
            "unknown medium plugin 'fancy'",
        ),
        (
            r#"<ref name="interior" id="nowhere"/>"#,
            "<ref name=\"interior\"",
            "reference to unknown id 'nowhere'",
        ),
        (
            r#"<medium type="homogeneous" name="inside"/>"#,
            "<medium type=\"homogeneous\" name=\"inside\"",
            "must be named 'interior' or 'exterior'",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><float name="density" value="1"/></medium>"#,
            "<float name=\"density\"",
            "parameter 'density' of <medium type=\"homogeneous\"> is not supported",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><volume type="gridvolume" name="albedo"><string name="filename" value="a.vol"/></volume></medium>"#,
            "<volume type=\"gridvolume\"",
            "use a 'heterogeneous' medium for grids",
        ),
        (
            r#"<medium type="heterogeneous" name="interior"><volume type="gridvolume" name="sigma_t"><string name="filename" value="a.vol"/><string name="filter_type" value="nearest"/></volume></medium>"#,
            "<string name=\"filter_type\"",
            "filter_type 'nearest' is not supported",
        ),
        (
            r#"<medium type="heterogeneous" name="interior"><volume type="gridvolume" name="sigma_t"><string name="filename" value="a.vol"/><string name="wrap_mode" value="repeat"/></volume></medium>"#,
            "<string name=\"wrap_mode\"",
            "wrap_mode 'repeat' is not supported",
        ),
        (
            r#"<medium type="heterogeneous" name="interior"><volume type="fieldvolume" name="sigma_t"/></medium>"#,
            "<volume type=\"fieldvolume\"",
            "unknown volume plugin",
        ),
        (
            r#"<medium type="homogeneous" name="interior"><phase type="rayleigh"/></medium>"#,
            "<phase type=\"rayleigh\"",
            "Weld's phase functions are 'isotropic' and 'hg'",
        ),
    ];
    for (medium, needle, says) in cases {
        let text = with_medium(medium);
        let err = load_err(&text);
        assert_at(&err, &text, needle, says);
    }
    // A second interior medium is refused at its own line.
    let text = with_medium(
        "<medium type=\"homogeneous\" name=\"interior\"/>\n<medium type=\"homogeneous\" name=\"interior\" id=\"second\"/>",
    );
    let err = load_err(&text);
    assert_at(
        &err,
        &text,
        "id=\"second\"",
        "more than one interior medium",
    );
}

#[test]
fn media_in_shape_groups_are_refused() {
    let text = format!(
        r#"<scene version="3.0.0">{SENSOR}
    <shape type="shapegroup" id="g">
        <shape type="sphere">
            <medium type="homogeneous" name="interior"/>
        </shape>
    </shape>
    <shape type="instance"><ref id="g"/></shape>
</scene>"#
    );
    let err = load_err(&text);
    assert_at(
        &err,
        &text,
        "<medium",
        "media on the shapes of a shape group are not supported",
    );
}

#[test]
fn lenient_skips_unsupported_media_with_warnings() {
    let text = with_medium(
        r#"<medium type="homogeneous" name="interior"><float name="density" value="1"/><phase type="rayleigh"/></medium>"#,
    );
    let f = mitsuba::load_str(
        &text,
        Path::new("inline.xml"),
        &FileOptions {
            lenient: true,
            ..quiet()
        },
    )
    .unwrap();
    assert_eq!(f.media.media.len(), 1);
    assert_eq!(homogeneous(&f.media.media[0]).phase, Phase::Isotropic);
    assert!(
        f.warnings.iter().any(|w| w.contains("density")),
        "{:?}",
        f.warnings
    );
    assert!(
        f.warnings.iter().any(|w| w.contains("rayleigh")),
        "{:?}",
        f.warnings
    );
    // A medium of an unknown type is left out: the null sphere is no boundary then.
    let text = with_medium(r#"<medium type="fancy" name="interior"/>"#);
    let f = mitsuba::load_str(
        &text,
        Path::new("inline.xml"),
        &FileOptions {
            lenient: true,
            ..quiet()
        },
    )
    .unwrap();
    assert!(f.media.media.is_empty());
    assert!(f.primitives.is_empty());
    assert!(
        f.warnings.iter().any(|w| w.contains("fancy")),
        "{:?}",
        f.warnings
    );
}

#[test]
fn subsurface_stays_refused() {
    let text = format!(r#"<scene version="3.0.0">{SENSOR}<subsurface type="dipole"/></scene>"#);
    let err = load_err(&text);
    assert_at(
        &err,
        &text,
        "<subsurface",
        "subsurface scattering is not supported",
    );
}

#[test]
fn a_missing_vol_file_is_refused_at_its_filename() {
    if !grid_reading_works() {
        return;
    }
    let text = with_medium(
        r#"<medium type="heterogeneous" name="interior"><volume type="gridvolume" name="sigma_t"><string name="filename" value="no-such.vol"/></volume></medium>"#,
    );
    let err = load_err(&text);
    assert_at(
        &err,
        &text,
        "<string name=\"filename\"",
        "cannot load volume 'no-such.vol'",
    );
}

/// A grid file with a header that claims more voxels than it holds is refused, located.
#[test]
fn a_truncated_vol_file_is_refused() {
    if !grid_reading_works() {
        return;
    }
    let dir = TempDir::new("truncated");
    let mut bytes = vol_bytes([4, 4, 4], 1, [0.0; 3], [1.0; 3], &[0.5; 64]);
    bytes.truncate(bytes.len() - 8);
    dir.write("t.vol", bytes);
    let text = with_medium(
        r#"<medium type="heterogeneous" name="interior"><volume type="gridvolume" name="sigma_t"><string name="filename" value="t.vol"/></volume></medium>"#,
    );
    let path = dir.join("scene.xml");
    let err = mitsuba::load_str(&text, &path, &quiet())
        .unwrap_err()
        .to_string();
    let line = line_of(&text, "<string name=\"filename\"");
    assert!(
        err.starts_with(&format!("{}:{line}:", path.display())),
        "{err}"
    );
    assert!(err.contains("cannot load volume 't.vol'"), "{err}");
}

/// An emitting shape may separate media (it stays an emitter, with its own material);
/// a point light's nested medium is refused as an object Weld cannot place.
#[test]
fn emitters_with_media() {
    let text = format!(
        r#"<scene version="3.0.0">{SENSOR}
    <medium type="homogeneous" id="fog"/>
    <shape type="rectangle">
        <emitter type="area"><rgb name="radiance" value="2"/></emitter>
        <ref name="exterior" id="fog"/>
    </shape>
</scene>"#
    );
    let f = load(&text);
    assert_eq!(
        f.lights.len(),
        3,
        "the point light and the rectangle's two triangles"
    );
    let (m, tr) = transitions(&f)[0];
    assert_eq!(tr.exterior, Some(0));
    assert_eq!(primitives_of(&f, m), 2);
    let text = format!(
        r#"<scene version="3.0.0">{SENSOR}
    <medium type="homogeneous" id="fog"/>
    <emitter type="point"><ref name="medium" id="fog"/></emitter>
</scene>"#
    );
    let err = load_err(&text);
    assert_at(&err, &text, "<ref name=\"medium\"", "not supported there");
}

/// Mitsuba 3's RGB variants read a `<spectrum>` extinction as a reflectance: weighted,
/// clamped to [0, 1] with a warning (measured with Mitsuba 3.9: this spectrum renders as
/// an extinction of (0.848, 1.001, 1.001) in a Beer-Lambert scene).
#[test]
fn extinction_spectra_are_read_as_mitsuba_reads_them() {
    let f = load(
        r#"<scene version="3.0.0">
            <medium type="homogeneous" id="m">
                <spectrum name="sigma_t" value="400:3.0, 550:1.5, 700:0.5"/>
                <float name="albedo" value="0.5"/>
            </medium>
            <shape type="sphere"><bsdf type="null"/><ref name="interior" id="m"/></shape>
            <shape type="rectangle"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
        </scene>"#,
    );
    let h = homogeneous(&f.media.media[0]);
    let want = Rgb::new(0.848, 1.0, 1.0);
    assert!(
        (h.sigma_t - want).abs().max_element() < 0.01,
        "sigma_t {} (Mitsuba: {want})",
        h.sigma_t
    );
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("read as a reflectance")),
        "{:?}",
        f.warnings
    );
}
