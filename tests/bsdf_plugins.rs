//! Mitsuba's wrapper BSDFs in scene files: `null` (invisible), `mask` (opacity, constant
//! or textured: a texture of one colour renders bit for bit as the constant mask),
//! `blendbsdf` (weighted sum), `normalmap` and `bumpmap` (perturbed shading normals): how
//! the loader builds them and what it refuses, known answers (a mask of opacity 0.5 in
//! front of an emitter shows half its radiance; flat normal and bump maps render bit for
//! bit as the nested BSDF alone; a tilted normal map scales a diffuse plane's radiance
//! under a directional light by the cosine ratio), and agreement of `pt`, `bpt` and `vcm`
//! block by block on the small scenes under tests/data/mitsuba36/bsdf_plugins/.

mod support;

use std::path::Path;

use support::*;
use weld::camera::Projection;
use weld::math::Rgb;
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

fn quiet() -> FileOptions {
    FileOptions {
        quiet: true,
        ..Default::default()
    }
}

fn load(body: &str) -> SceneFile {
    let text = format!("<scene version=\"3.0.0\">{body}</scene>");
    mitsuba::load_str(&text, Path::new("inline.xml"), &quiet())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load_err(body: &str) -> String {
    let text = format!("<scene version=\"3.0.0\">{body}</scene>");
    match mitsuba::load_str(&text, Path::new("inline.xml"), &quiet()) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn material_of(bsdf: &str) -> weld::bsdf::Material {
    let s = load(&format!("<shape type=\"rectangle\">{bsdf}</shape>"));
    s.materials[s.primitives[0].material as usize].clone()
}

const DIFFUSE: &str = r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>"#;

#[test]
fn null_shapes_without_emitters_are_left_out() {
    let s = load(
        r#"<shape type="sphere"><bsdf type="null"/></shape>
           <shape type="rectangle"><bsdf type="null"/></shape>
           <shape type="cube"><bsdf type="mask"><float name="opacity" value="0"/><bsdf type="diffuse"/></bsdf></shape>
           <shape type="rectangle"><bsdf type="null"/>
             <emitter type="area"><rgb name="radiance" value="2"/></emitter></shape>"#,
    );
    // Only the emitting rectangle's two triangles are kept, with the invisible material.
    assert_eq!(s.primitives.len(), 2, "{:?}", s.primitives);
    assert_eq!(s.lights.len(), 2);
    let m = &s.materials[s.primitives[0].material as usize];
    assert!(m.is_null(), "{m:?}");
    assert!(
        !s.warnings.iter().any(|w| w.contains("null")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn masks_and_blends_build_their_materials() {
    let m = material_of(&format!(
        r#"<bsdf type="mask"><float name="opacity" value="0.3"/>{DIFFUSE}</bsdf>"#
    ));
    assert_eq!(m.opacity, Some(0.3));
    assert_eq!(m.diffuse, Rgb::splat(0.5));
    // Mitsuba's default opacity is 0.5.
    assert_eq!(
        material_of(&format!(r#"<bsdf type="mask">{DIFFUSE}</bsdf>"#)).opacity,
        Some(0.5)
    );
    let m = material_of(&format!(
        r#"<bsdf type="blendbsdf"><float name="weight" value="0.25"/>{DIFFUSE}
             <bsdf type="conductor"/></bsdf>"#
    ));
    assert!(
        (m.diffuse.x - 0.375).abs() < 1e-6 && (m.mirror.x - 0.25).abs() < 1e-6,
        "{m:?}"
    );
    assert_eq!(m.opacity, None);
    let m = material_of(&format!(
        r#"<bsdf type="blendbsdf"><float name="weight" value="0.6"/><bsdf type="null"/>{DIFFUSE}</bsdf>"#
    ));
    assert_eq!(m.opacity, Some(0.6));
    assert!((m.diffuse.x - 0.5).abs() < 1e-6, "{m:?}");
}

#[test]
fn what_cannot_be_built_is_refused() {
    let shape = |b: &str| format!("<shape type=\"rectangle\">{b}</shape>");
    for (bsdf, needle) in [
        (
            r#"<bsdf type="mask"><bsdf type="dielectric"/></bsdf>"#.to_string(),
            "dielectric",
        ),
        (
            r#"<bsdf type="mask"><texture name="opacity" type="checkerboard"/><bsdf type="plastic"/></bsdf>"#
                .to_string(),
            "textured 'opacity'",
        ),
        (
            r#"<bsdf type="blendbsdf"><bsdf type="roughconductor"/><bsdf type="roughplastic"/></bsdf>"#
                .to_string(),
            "microfacet",
        ),
        (
            format!(r#"<bsdf type="blendbsdf"><texture name="weight" type="checkerboard"/>{DIFFUSE}{DIFFUSE}</bsdf>"#),
            "textured 'weight'",
        ),
        (
            format!(r#"<bsdf type="blendbsdf">{DIFFUSE}</bsdf>"#),
            "exactly 2 nested",
        ),
        (r#"<bsdf type="mask"/>"#.to_string(), "exactly 1 nested"),
        (
            format!(r#"<bsdf type="bumpmap">{DIFFUSE}</bsdf>"#),
            "exactly 1 nested <texture>",
        ),
        (
            format!(r#"<bsdf type="bumpmap"><texture type="checkerboard"/>{DIFFUSE}</bsdf>"#),
            "must be a 'bitmap'",
        ),
        (
            format!(r#"<bsdf type="normalmap">{DIFFUSE}</bsdf>"#),
            "missing texture 'normalmap'",
        ),
        (
            format!(
                r#"<bsdf type="normalmap"><rgb name="normalmap" value="0.5, 0.5, 1"/>
                     <bsdf type="normalmap"><rgb name="normalmap" value="0.5, 0.5, 1"/>{DIFFUSE}</bsdf></bsdf>"#
            ),
            "over another normal or bump map",
        ),
    ] {
        let e = load_err(&shape(&bsdf));
        assert!(e.contains(needle), "{bsdf}: {e}");
    }
}

fn scene_of(body: &str, width: u32, height: u32) -> Scene {
    load(body)
        .into_scene(
            "inline".into(),
            CameraSettings {
                width,
                height,
                projection: Projection::Perspective,
            },
        )
        .unwrap()
}

/// A black card masked with opacity 0.5 covers the whole view of an emitter of radiance
/// (1, 2, 3): the image shows half of it, (0.5, 1, 1.5) (channel average 1), in every
/// algorithm, within 5 standard errors plus 0.5 % (the only path is the pass-through;
/// the noise is Russian roulette's); each pixel's mean is 0.5 times the radiance within
/// the same noise.
#[test]
fn mask_of_opacity_half_shows_half_the_radiance() {
    let s = scene_of(
        r#"<sensor type="perspective"><float name="fov" value="30"/>
             <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform></sensor>
           <shape type="rectangle"><transform name="to_world"><scale value="10"/><translate z="-1"/></transform>
             <emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter></shape>
           <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform>
             <bsdf type="mask"><float name="opacity" value="0.5"/>
               <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf></bsdf></shape>"#,
        16,
        16,
    );
    for a in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        let st = render_stats(&s, a, &Settings::default(), 64);
        let tol = 5.0 * st.mean_se + 0.005;
        assert!(
            (st.mean - 1.0).abs() <= tol,
            "{a:?}: mean {} +- {}",
            st.mean,
            st.mean_se
        );
        let m = st.image.mean();
        assert!(
            (m.x as f64 - 0.5).abs() <= 0.5 * tol && (m.z as f64 - 1.5).abs() <= 1.5 * tol,
            "{a:?}: {m}"
        );
    }
}

fn file_scene(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mitsuba36/bsdf_plugins")
        .join(name);
    build(path.to_str().unwrap(), 32, 32, Projection::Perspective)
}

/// `pt`, `bpt` and `vcm` agree block by block (5 standard errors plus 1 % of the image
/// mean) on the scene `name`.
fn agree(name: &str) {
    let s = file_scene(name);
    let settings = Settings {
        max_path_length: 6,
        ..Settings::default()
    };
    let pt = render_stats(&s, Algorithm::PathTracing, &settings, 96);
    assert!(pt.mean > 0.01, "{name}: black image");
    for a in [Algorithm::Bpt, Algorithm::Vcm] {
        let other = render_stats(&s, a, &settings, 64);
        let n = assert_blocks_agree(&format!("{name} {a:?} vs pt"), &other, &pt, 5.0, 0.01, None);
        assert_eq!(n, 16);
        assert_means_agree(&format!("{name} {a:?} vs pt"), &other, &pt, 5.0, 0.01);
    }
}

#[test]
fn algorithms_agree_on_null() {
    agree("null.xml");
}

#[test]
fn algorithms_agree_on_mask() {
    agree("mask.xml");
}

#[test]
fn algorithms_agree_on_blend() {
    agree("blend.xml");
}

#[test]
fn algorithms_agree_on_normalmap() {
    agree("normalmap.xml");
}

#[test]
fn algorithms_agree_on_bumpmap() {
    agree("bumpmap.xml");
}

#[test]
fn algorithms_agree_on_blend_textured() {
    agree("blend_textured.xml");
}

/// A `blendbsdf` with a textured weight keeps the texture, scaling the group of each
/// side per hit; where the sides' parts share a group it is refused, naming the file
/// and line.
#[test]
fn textured_blend_weight_is_loaded_or_refused() {
    let m = material_of(&format!(
        r#"<bsdf type="blendbsdf"><texture name="weight" type="checkerboard"/>{DIFFUSE}<bsdf type="roughconductor"/></bsdf>"#
    ));
    let w = m.textures.weight.expect("a textured weight");
    assert!(!w.diffuse_is_second);
    assert_eq!(m.diffuse, Rgb::splat(0.5));
    assert!(m.rough.is_some());
    let e = load_err(&format!(
        "<shape type=\"rectangle\">\n<bsdf type=\"blendbsdf\"><texture name=\"weight\" type=\"checkerboard\"/>{DIFFUSE}{DIFFUSE}</bsdf></shape>"
    ));
    assert!(
        e.contains("inline.xml:2") && e.contains("only a diffuse part"),
        "{e}"
    );
}

#[test]
fn algorithms_agree_on_mask_textured() {
    agree("mask_textured.xml");
}

/// A mask whose opacity is a checkerboard of one colour (luminance 0.4) renders bit for
/// bit as the constant mask 0.4, in `pt`, `bpt` and `vcm`: a grey card in front of an
/// emitter (the pass-through and the nested BSDF lit through the card) and a grey plane
/// under a directional light; the images are not black.
#[test]
fn textured_mask_of_one_colour_renders_as_the_constant_mask() {
    let constant = r#"<float name="opacity" value="0.4"/>"#;
    let textured = r#"<texture name="opacity" type="checkerboard">
        <rgb name="color0" value="0.4"/><rgb name="color1" value="0.4"/></texture>"#;
    let card = |opacity: &str| {
        scene_of(
            &format!(
                r#"<sensor type="perspective"><float name="fov" value="30"/>
                     <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform></sensor>
                   <shape type="rectangle"><transform name="to_world"><scale value="10"/><translate z="-1"/></transform>
                     <emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter></shape>
                   <shape type="sphere"><point name="center" value="0, 0, 3"/><float name="radius" value="0.2"/>
                     <emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
                   <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform>
                     <bsdf type="mask">{opacity}{GREY}</bsdf></shape>"#
            ),
            8,
            8,
        )
    };
    let plane = |opacity: &str| lit_plane(&format!(r#"<bsdf type="mask">{opacity}{GREY}</bsdf>"#));
    for (name, a, b) in [
        ("card", card(constant), card(textured)),
        ("plane", plane(constant), plane(textured)),
    ] {
        let m = &b.materials[b.primitives.last().unwrap().material as usize];
        assert!(m.textures.opacity.is_some(), "{name}: not textured");
        for alg in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
            for it in 0..2 {
                let (x, y) = (pixels(&a, alg, it), pixels(&b, alg, it));
                let bits = |p: &[Rgb]| -> Vec<[u32; 3]> {
                    p.iter()
                        .map(|c| [c.x, c.y, c.z].map(f32::to_bits))
                        .collect()
                };
                assert_eq!(bits(&x), bits(&y), "{name} {alg:?} {it}");
                assert!(image_mean_of(&x) > 0.0, "{name} {alg:?}: black");
            }
        }
    }
}

/// A `mask` with a `bitmap` or `checkerboard` opacity keeps the texture (alpha per hit,
/// its constant factor 1); over what it cannot scale it is refused, naming the file and
/// line.
#[test]
fn textured_mask_opacity_is_loaded_or_refused() {
    let m = material_of(&format!(
        r#"<bsdf type="mask"><texture name="opacity" type="checkerboard"/>{DIFFUSE}</bsdf>"#
    ));
    assert!(m.textures.opacity.is_some());
    assert_eq!(m.opacity, Some(1.0));
    assert_eq!(m.diffuse, Rgb::splat(0.5));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba36/bsdf_plugins");
    let m = material_of(&format!(
        r#"<bsdf type="mask"><texture name="opacity" type="bitmap">
             <string name="filename" value="{}/height_bumps.pfm"/><boolean name="raw" value="true"/></texture>{DIFFUSE}</bsdf>"#,
        dir.display()
    ));
    assert!(m.textures.opacity.is_some());
    let checker = r#"<texture name="opacity" type="checkerboard"/>"#;
    for (inner, needle) in [
        (
            r#"<bsdf type="roughconductor"><float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/></bsdf>"#.to_string(),
            "anisotropic",
        ),
        (r#"<bsdf type="dielectric"/>"#.to_string(), "dielectric"),
        (r#"<bsdf type="plastic"/>"#.to_string(), "plastic"),
        (
            format!(r#"<bsdf type="mask">{checker}{DIFFUSE}</bsdf>"#),
            "another mask",
        ),
    ] {
        let e = load_err(&format!(
            "<shape type=\"rectangle\">\n<bsdf type=\"mask\">{checker}{inner}</bsdf></shape>"
        ));
        assert!(e.contains("inline.xml:2") && e.contains(needle), "{e}");
    }
    let e = load_err(&format!(
        "<shape type=\"rectangle\">\n<bsdf type=\"blendbsdf\"><bsdf type=\"mask\">{checker}{DIFFUSE}</bsdf>{DIFFUSE}</bsdf></shape>"
    ));
    assert!(
        e.contains("inline.xml:2") && e.contains("textured 'opacity'"),
        "{e}"
    );
}

#[test]
fn algorithms_agree_on_anisotropic() {
    agree("anisotropic.xml");
}

/// `alpha_u` and `alpha_v` of `roughconductor` and `roughdielectric` make an anisotropic
/// microfacet part; `roughplastic` (isotropic only, in Mitsuba too) refuses them, naming
/// the file and line.
#[test]
fn anisotropic_roughness_is_loaded_or_refused() {
    for ty in ["roughconductor", "roughdielectric"] {
        let m = material_of(&format!(
            r#"<bsdf type="{ty}"><float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/></bsdf>"#
        ));
        let mf = m.rough.expect("a microfacet part");
        assert_eq!((mf.alpha, mf.alpha_v), (0.05, 0.3), "{ty}");
        assert!(m.anisotropic());
    }
    let e = load_err(
        r#"<shape type="rectangle">
             <bsdf type="roughplastic"><float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/></bsdf></shape>"#,
    );
    assert!(
        e.contains("inline.xml:2") && e.contains("anisotropic"),
        "{e}"
    );
}

/// A plane of size 20 (normal +z, dp/du along +x) with BSDF `bsdf`, seen from above,
/// lit by a directional light of irradiance 2 arriving from (sin 40, 0, cos 40) degrees;
/// textures are read from the test data folder.
fn lit_plane(bsdf: &str) -> Scene {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba36/bsdf_plugins");
    let bsdf = bsdf.replace("DATA/", &format!("{}/", dir.display()));
    let a = 40f32.to_radians();
    scene_of(
        &format!(
            r#"<sensor type="perspective"><float name="fov" value="20"/>
                 <transform name="to_world"><lookat origin="0, 0.5, 5" target="0, 0, 0" up="0, 1, 0"/></transform></sensor>
               <emitter type="directional"><vector name="direction" x="{}" y="0" z="{}"/>
                 <rgb name="irradiance" value="2"/></emitter>
               <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform>{bsdf}</shape>"#,
            -a.sin(),
            -a.cos()
        ),
        8,
        8,
    )
}

fn pixels(s: &Scene, a: Algorithm, iteration: u32) -> Vec<Rgb> {
    let mut p = vec![Rgb::ZERO; (s.camera.width * s.camera.height) as usize];
    render_iteration(s, a, &Settings::default(), iteration, &mut p);
    p
}

const GREY: &str = r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>"#;

/// A normal map of (0.5, 0.5, 1) everywhere and a bump map of uniform height leave the
/// normal as it is: the images are bit for bit those of the nested BSDF alone.
#[test]
fn flat_normal_and_bump_maps_render_as_the_nested_bsdf() {
    let plain = lit_plane(GREY);
    let flat = lit_plane(&format!(
        r#"<bsdf type="normalmap"><texture name="normalmap" type="bitmap">
             <string name="filename" value="DATA/nm_flat.pfm"/><boolean name="raw" value="true"/></texture>{GREY}</bsdf>"#
    ));
    let bump = lit_plane(&format!(
        r#"<bsdf type="bumpmap"><texture type="bitmap">
             <string name="filename" value="DATA/height_flat.pfm"/></texture>
             <float name="scale" value="10"/>{GREY}</bsdf>"#
    ));
    assert!(flat.materials.iter().any(|m| m.normal_map.is_some()));
    for a in [Algorithm::PathTracing, Algorithm::Bpt, Algorithm::Vcm] {
        for it in 0..2 {
            let want = pixels(&plain, a, it);
            assert!(want.iter().any(|p| p.x > 0.0), "{a:?}: black");
            assert_eq!(pixels(&flat, a, it), want, "{a:?}: normal map");
            assert_eq!(pixels(&bump, a, it), want, "{a:?}: bump map");
        }
    }
}

/// A normal map tilting the normal 30 degrees towards dp/du (+x), towards the light
/// arriving 40 degrees from the geometric normal: the diffuse plane's radiance is
/// (0.5 / pi) E cos 10 instead of (0.5 / pi) E cos 40, the ratio cos 10 / cos 40 = 1.2856
/// (a tangent along -x would give cos 70 / cos 40 = 0.4465). The plane sees nothing
/// else, so the path tracer's next-event estimate is exact (1e-4 relative); `bpt` and
/// `vcm` reach the same mean within 5 standard errors plus 1 %.
#[test]
fn tilted_normal_map_scales_a_diffuse_plane_by_the_cosine_ratio() {
    let tilted = lit_plane(&format!(
        r#"<bsdf type="normalmap"><texture name="normalmap" type="bitmap">
             <string name="filename" value="DATA/nm_tilt.pfm"/><boolean name="raw" value="true"/></texture>{GREY}</bsdf>"#
    ));
    let plain = lit_plane(GREY);
    let (a10, a40) = (10f64.to_radians(), 40f64.to_radians());
    // The plain plane's radiance, (0.5 / pi) E cos 40 (the image mean within 3 %: one
    // iteration's Russian roulette noise), and the tilted one's, pixel by pixel (the
    // same random decisions), the ratio times it.
    let base = pixels(&plain, Algorithm::PathTracing, 0);
    let nominal = 0.5 / std::f64::consts::PI * 2.0 * a40.cos();
    let ratio = a10.cos() / a40.cos();
    for (b, t) in base.iter().zip(pixels(&tilted, Algorithm::PathTracing, 0)) {
        let (b, t) = (b.x as f64, t.x as f64);
        assert!(
            (t - b * ratio).abs() <= 1e-4 * b * ratio,
            "{t} vs {}",
            b * ratio
        );
    }
    let mean = image_mean_of(&base);
    assert!(
        (mean - nominal).abs() <= 0.03 * nominal,
        "{mean} vs {nominal}"
    );
    let want = nominal * ratio;
    for a in [Algorithm::Bpt, Algorithm::Vcm] {
        let st = render_stats(&tilted, a, &Settings::default(), 64);
        let tol = 5.0 * st.mean_se + 0.01 * want;
        assert!(
            (st.mean - want).abs() <= tol,
            "{a:?}: {} +- {} vs {want}",
            st.mean,
            st.mean_se
        );
    }
}

fn image_mean_of(p: &[Rgb]) -> f64 {
    p.iter().map(|c| c.x as f64).sum::<f64>() / p.len() as f64
}
