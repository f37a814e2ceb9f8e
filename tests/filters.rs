//! Reconstruction filters (`src/filter.rs`) in scene files and renders: the film's
//! `<rfilter>` with Mitsuba 3's parameters and defaults; a known answer for the camera
//! side (the profile of a sharp emitter edge is the filter's normalised integral); a known
//! answer for both sides (a constant-radiance furnace gives the constant in every pixel,
//! border pixels included, under every filter, with path tracing and with light tracing);
//! agreement of pt, lt, bpt and vcm on a file scene with a gaussian and a mitchell
//! filter; the same bits for one and two threads.
//!
//! Tolerances come from the measured noise: standard errors estimated from the spread of
//! the per-iteration estimates, times 5, plus a small relative allowance where merging
//! (consistent, not unbiased) takes part.

mod support;

use std::path::Path;

use support::*;
use weld::camera::Projection;
use weld::filter::{Filter, ImageFilter};
use weld::math::Rgb;
use weld::scene::cornell::{FURNACE_ALBEDO, FURNACE_RADIANCE};
use weld::scene::mitsuba::{self, FileOptions, SceneFile};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

fn quiet(lenient: bool) -> FileOptions {
    FileOptions {
        quiet: true,
        lenient,
        ..Default::default()
    }
}

/// Loads inline scene text (as the file `inline.xml`).
fn load(text: &str) -> SceneFile {
    mitsuba::load_str(text, Path::new("inline.xml"), &quiet(false))
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn load_err(text: &str) -> String {
    match mitsuba::load_str(text, Path::new("inline.xml"), &quiet(false)) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// A scene with a film holding `film` (the rfilter element, or nothing) and a light.
fn film_scene(film: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="8"/><integer name="height" value="8"/>
      {film}
    </film>
  </sensor>
  <shape type="sphere"><emitter type="area"/></shape>
</scene>"#
    )
}

/// The filter of the camera a file scene gets.
fn camera_filter(sf: SceneFile) -> Filter {
    let declared = sf.sensor.as_ref().map(|s| s.filter);
    let scene = sf
        .into_scene(
            "inline".into(),
            CameraSettings {
                width: 8,
                height: 8,
                projection: Projection::Perspective,
            },
        )
        .unwrap();
    let f = scene.camera.filter.filter();
    if let Some(d) = declared {
        assert_eq!(d, f);
    }
    f
}

#[test]
fn rfilters_are_read_with_mitsubas_parameters_and_defaults() {
    let cases: [(&str, Filter); 11] = [
        ("", Filter::Gaussian { stddev: 0.5 }),
        (r#"<rfilter type="box"/>"#, Filter::Box),
        (r#"<rfilter type="tent"/>"#, Filter::Tent { radius: 1.0 }),
        (
            r#"<rfilter type="tent"><float name="radius" value="1.5"/></rfilter>"#,
            Filter::Tent { radius: 1.5 },
        ),
        (
            r#"<rfilter type="gaussian"/>"#,
            Filter::Gaussian { stddev: 0.5 },
        ),
        (
            r#"<rfilter type="gaussian"><float name="stddev" value="0.25"/></rfilter>"#,
            Filter::Gaussian { stddev: 0.25 },
        ),
        (
            r#"<rfilter type="mitchell"/>"#,
            Filter::Mitchell {
                b: 1.0 / 3.0,
                c: 1.0 / 3.0,
            },
        ),
        (
            r#"<rfilter type="mitchell"><float name="B" value="0.25"/><float name="C" value="0.5"/></rfilter>"#,
            Filter::Mitchell { b: 0.25, c: 0.5 },
        ),
        (r#"<rfilter type="catmullrom"/>"#, Filter::CatmullRom),
        (r#"<rfilter type="lanczos"/>"#, Filter::Lanczos { lobes: 3 }),
        (
            r#"<rfilter type="lanczos"><integer name="lobes" value="2"/></rfilter>"#,
            Filter::Lanczos { lobes: 2 },
        ),
    ];
    for (film, want) in cases {
        let sf = load(&film_scene(film));
        assert!(sf.warnings.is_empty(), "{film}: {:?}", sf.warnings);
        assert_eq!(camera_filter(sf), want, "{film}");
    }
    // No sensor at all: Mitsuba's default film, hence its default filter.
    let sf = load(
        r#"<scene version="3.0.0"><shape type="sphere"><emitter type="area"/></shape></scene>"#,
    );
    assert_eq!(camera_filter(sf), Filter::MITSUBA_DEFAULT);
    // Referenced by id.
    let sf = load(
        r#"<scene version="3.0.0">
  <rfilter type="tent" id="f"><float name="radius" value="2"/></rfilter>
  <sensor type="perspective"><film type="hdrfilm"><ref id="f"/></film></sensor>
  <shape type="sphere"><emitter type="area"/></shape>
</scene>"#,
    );
    assert_eq!(camera_filter(sf), Filter::Tent { radius: 2.0 });
}

#[test]
fn bad_rfilters_are_clear_errors_or_warnings() {
    for (film, words) in [
        (
            r#"<rfilter type="gaussian"><float name="stddev" value="-1"/></rfilter>"#,
            "stddev",
        ),
        (
            r#"<rfilter type="gaussian"><float name="stddev" value="100"/></rfilter>"#,
            "stddev",
        ),
        (
            r#"<rfilter type="tent"><float name="radius" value="0"/></rfilter>"#,
            "radius",
        ),
        (
            r#"<rfilter type="lanczos"><integer name="lobes" value="0"/></rfilter>"#,
            "lobes",
        ),
        (
            r#"<rfilter type="lanczos"><float name="lobes" value="2.5"/></rfilter>"#,
            "lobes",
        ),
        (
            r#"<rfilter type="mitchell"><float name="B" value="nan"/></rfilter>"#,
            "B",
        ),
        (r#"<rfilter type="sinc"/>"#, "sinc"),
    ] {
        let e = load_err(&film_scene(film));
        assert!(
            e.starts_with("inline.xml:") && e.contains(words) && !e.contains('\n'),
            "{film}: {e}"
        );
    }
    // With --lenient an unknown filter warns and Mitsuba's default is used.
    let sf = mitsuba::load_str(
        &film_scene(r#"<rfilter type="sinc"/>"#),
        Path::new("inline.xml"),
        &quiet(true),
    )
    .unwrap();
    assert!(sf.warnings.iter().any(|w| w.contains("sinc")));
    assert_eq!(camera_filter(sf), Filter::MITSUBA_DEFAULT);
    // A parameter the filter does not have is refused (lenient: reported).
    let text = film_scene(r#"<rfilter type="box"><float name="radius" value="2"/></rfilter>"#);
    assert!(mitsuba::load_str(&text, Path::new("inline.xml"), &quiet(false)).is_err());
    let sf = mitsuba::load_str(&text, Path::new("inline.xml"), &quiet(true)).unwrap();
    assert!(
        sf.warnings.iter().any(|w| w.contains("radius")),
        "{:?}",
        sf.warnings
    );
}

#[test]
fn built_in_scenes_keep_the_box_filter() {
    for name in [
        "smallvcm-0",
        "cornell",
        "furnace",
        "cornell:light-sun+large-mirror",
    ] {
        let s = build(name, 8, 8, Projection::Perspective);
        assert!(s.camera.filter.is_box(), "{name}");
    }
}

/// Every filter with its defaults, and two with other parameters.
fn filters() -> Vec<Filter> {
    let mut v: Vec<Filter> = Filter::NAMES
        .iter()
        .map(|n| Filter::with_defaults(n).unwrap())
        .collect();
    v.push(Filter::Gaussian { stddev: 0.3 });
    v.push(Filter::Tent { radius: 1.5 });
    v
}

/// Per-pixel mean and standard error (channel average) over `iterations`.
fn pixel_stats(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iterations: usize,
) -> (Vec<f64>, Vec<f64>) {
    let n = (scene.camera.width * scene.camera.height) as usize;
    let mut pixels = vec![Rgb::ZERO; n];
    let (mut s, mut s2) = (vec![0.0f64; n], vec![0.0f64; n]);
    for i in 0..iterations {
        render_iteration(scene, algorithm, settings, i as u32, &mut pixels);
        for (j, p) in pixels.iter().enumerate() {
            let v = (p.x as f64 + p.y as f64 + p.z as f64) / 3.0;
            s[j] += v;
            s2[j] += v * v;
        }
    }
    let k = iterations as f64;
    let mean: Vec<f64> = s.iter().map(|v| v / k).collect();
    let se = s2
        .iter()
        .zip(&mean)
        .map(|(q, m)| ((q / k - m * m).max(0.0) / (k - 1.0)).sqrt())
        .collect();
    (mean, se)
}

#[test]
fn a_constant_radiance_scene_is_constant_in_every_pixel_under_every_filter() {
    // The furnace: every pixel converges to L (1 - a^k) / (1 - a) for paths of at most k
    // segments (light tracing lacks the directly visible L). Border pixels included: a
    // light-tracing splat that lands outside the image still reaches them, and their
    // camera samples leave the image as far.
    let (w, h) = (12u32, 10u32);
    let k = 3;
    let (a, l) = (FURNACE_ALBEDO as f64, FURNACE_RADIANCE as f64);
    let full = l * (1.0 - a.powi(k)) / (1.0 - a);
    for filter in filters() {
        let mut scene = build("furnace", w, h, Projection::Perspective);
        scene.camera.filter = ImageFilter::new(filter).unwrap();
        for (algorithm, want, iterations) in [
            (Algorithm::PathTracing, full, 400),
            (Algorithm::LightTracing, full - l, 48),
        ] {
            let settings = Settings {
                max_path_length: k as u32,
                light_paths: Some(64 * w * h),
                ..Settings::default()
            };
            let (mean, se) = pixel_stats(&scene, algorithm, &settings, iterations);
            let mut border = (0.0, 0.0f64, 0usize);
            for (j, (m, s)) in mean.iter().zip(&se).enumerate() {
                assert!(
                    (m - want).abs() <= 5.0 * s + 1e-6,
                    "{filter:?} {algorithm:?}: pixel ({}, {}) is {m} +- {s}, want {want}",
                    j as u32 % w,
                    j as u32 / w
                );
                let (x, y) = (j as u32 % w, j as u32 / w);
                if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
                    border.0 += m;
                    border.1 += s * s;
                    border.2 += 1;
                }
            }
            // The border ring's mean, more tightly.
            let n = border.2 as f64;
            let (bm, bse) = (border.0 / n, border.1.sqrt() / n);
            assert!(
                (bm - want).abs() <= 5.0 * bse + 1e-6,
                "{filter:?} {algorithm:?}: border pixels' mean {bm} +- {bse}, want {want}"
            );
        }
    }
}

/// A perspective camera at the origin looking along -z at a large emitter covering the
/// left half of the view (x < 0; `vertical`) or its lower half (y < 0), and nothing
/// else: an edge through the image centre.
fn edge_scene(filter: &str, w: u32, h: u32, vertical: bool) -> String {
    let (x, y) = if vertical { (-50, 0) } else { (0, -50) };
    format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 0, 0" target="0, 0, -1" up="0, 1, 0"/></transform>
    <film type="hdrfilm">
      <integer name="width" value="{w}"/><integer name="height" value="{h}"/>
      {filter}
    </film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><scale value="50"/><translate x="{x}" y="{y}" z="-5"/></transform>
    <emitter type="area"><rgb name="radiance" value="1"/></emitter>
  </shape>
</scene>"#
    )
}

fn file_scene(text: &str, w: u32, h: u32) -> Scene {
    load(text)
        .into_scene(
            "inline".into(),
            CameraSettings {
                width: w,
                height: h,
                projection: Projection::Perspective,
            },
        )
        .unwrap()
}

#[test]
fn an_edge_is_the_box_images_step_blurred_by_the_filter() {
    // Directly visible emission only. With the box filter the image of a vertical edge
    // through the centre is a step (1 left of raster x = w / 2, 0 right of it); with a
    // filter f it is that step convolved with the normalised filter: column i, centred at
    // c_i = i + 1/2, has F(w/2 - c_i) = ∫_{-r}^{w/2 - c_i} f / ∫f (mitchell, catmullrom
    // and lanczos overshoot). The same along y for a horizontal edge (the emitter below
    // it: row j has F(c_j - h/2)). Column (row) means over the other axis and the
    // iterations, each within five standard errors of F.
    let n = 16u32;
    for (name, filter) in [
        ("box", Filter::Box),
        ("tent", Filter::Tent { radius: 1.0 }),
        ("gaussian", Filter::MITSUBA_DEFAULT),
        (
            "mitchell",
            Filter::Mitchell {
                b: 1.0 / 3.0,
                c: 1.0 / 3.0,
            },
        ),
        ("catmullrom", Filter::CatmullRom),
        ("lanczos", Filter::Lanczos { lobes: 3 }),
    ] {
        let r = filter.radius() as f64;
        let integral = |hi: f64| -> f64 {
            let m = 100_000;
            let hi = hi.clamp(-r, r);
            let step = (hi + r) / m as f64;
            (0..m)
                .map(|k| filter.eval((-r + (k as f64 + 0.5) * step) as f32) as f64 * step)
                .sum()
        };
        let total = integral(r);
        for vertical in [true, false] {
            let text = edge_scene(&format!(r#"<rfilter type="{name}"/>"#), n, n, vertical);
            let scene = file_scene(&text, n, n);
            assert_eq!(scene.camera.filter.filter(), filter);
            let settings = Settings {
                max_path_length: 1,
                ..Settings::default()
            };
            let (mean, se) = pixel_stats(&scene, Algorithm::PathTracing, &settings, 200);
            let mut overshoot = false;
            for i in 0..n {
                let d = n as f64 / 2.0 - (i as f64 + 0.5);
                let want = integral(if vertical { d } else { -d }) / total;
                overshoot |= want > 1.0 + 1e-3;
                let line: Vec<usize> = (0..n)
                    .map(|k| if vertical { k * n + i } else { i * n + k } as usize)
                    .collect();
                let m = line.iter().map(|&j| mean[j]).sum::<f64>() / n as f64;
                let s = line.iter().map(|&j| se[j] * se[j]).sum::<f64>().sqrt() / n as f64;
                assert!(
                    (m - want).abs() <= 5.0 * s + 2e-3,
                    "{name}, vertical {vertical}: line {i} is {m} +- {s}, want {want}"
                );
            }
            // The test tells the filters apart: the box's profile is a step, the others'
            // reach past the edge, and the negative-lobed ones overshoot.
            let past_the_edge = integral(-0.5) / total;
            assert_eq!(filter == Filter::Box, past_the_edge == 0.0, "{name}");
            let negative_lobes = matches!(
                filter,
                Filter::Mitchell { .. } | Filter::CatmullRom | Filter::Lanczos { .. }
            );
            assert_eq!(overshoot, negative_lobes, "{name}");
        }
    }
}

/// A closed room of diffuse walls, a diffuse sphere and a small ceiling light the camera
/// does not see (so that light tracing can render every pixel).
fn room_scene(filter: &str, res: u32) -> String {
    format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0, 0, 3.5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm">
      <integer name="width" value="{res}"/><integer name="height" value="{res}"/>
      {filter}
    </film>
  </sensor>
  <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
  <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.7, 0.15, 0.1"/></bsdf>
  <shape type="cube">
    <transform name="to_world"><scale value="4"/></transform>
    <boolean name="flip_normals" value="true"/>
    <ref id="white"/>
  </shape>
  <shape type="sphere">
    <point name="center" value="-0.6, -1.2, -1"/><float name="radius" value="1.2"/>
    <ref id="red"/>
  </shape>
  <shape type="rectangle">
    <transform name="to_world">
      <rotate x="1" angle="90"/><scale value="0.8"/><translate x="0" y="3.9" z="0"/>
    </transform>
    <emitter type="area"><rgb name="radiance" value="30"/></emitter>
  </shape>
</scene>"#
    )
}

fn room_stats(filter: &str, a: Algorithm, iterations: usize) -> Stats {
    let res = 32;
    let scene = file_scene(&room_scene(filter, res), res, res);
    let settings = Settings {
        radius_factor: 0.01,
        max_path_length: 6,
        light_paths: Some(4 * res * res),
        ..Settings::default()
    };
    render_stats(&scene, a, &settings, iterations)
}

#[test]
fn algorithms_agree_under_a_gaussian_and_a_mitchell_filter() {
    // The camera's samples (pt, and the camera sub-paths of bpt and vcm) and the
    // light-tracing splats (lt, and t = 1 in bpt and vcm) must estimate the same filtered
    // image: image and 8 x 8 block means within 5 standard errors, plus 1 % (means) and
    // 3 % (blocks, vcm only: merging's bias).
    for filter in [
        r#"<rfilter type="gaussian"/>"#,
        r#"<rfilter type="mitchell"/>"#,
    ] {
        let pt = room_stats(filter, Algorithm::PathTracing, 48);
        for (a, rel) in [
            (Algorithm::LightTracing, 0.01f64),
            (Algorithm::Bpt, 0.01),
            (Algorithm::Vcm, 0.03),
        ] {
            let s = room_stats(filter, a, 48);
            let label = format!("{filter} {a:?} vs pt");
            assert_means_agree(&label, &s, &pt, 5.0, 0.01);
            assert_blocks_agree(&label, &s, &pt, 5.0, rel, None);
        }
    }
}

#[test]
fn the_same_image_for_one_and_two_threads_with_a_gaussian_filter() {
    // Enough light sub-paths that the splats are added by several tasks.
    let res = 32;
    let scene = file_scene(&room_scene(r#"<rfilter type="gaussian"/>"#, res), res, res);
    let settings = Settings {
        light_paths: Some(64 * res * res),
        ..Settings::default()
    };
    for a in [
        Algorithm::PathTracing,
        Algorithm::LightTracing,
        Algorithm::Vcm,
    ] {
        let render = |threads: usize| -> Vec<u32> {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut pixels = vec![Rgb::ZERO; (res * res) as usize];
            let mut bits = Vec::new();
            for i in 0..2 {
                pool.install(|| render_iteration(&scene, a, &settings, i, &mut pixels));
                bits.extend(
                    pixels
                        .iter()
                        .flat_map(|p| [p.x, p.y, p.z].map(f32::to_bits)),
                );
            }
            bits
        };
        assert_eq!(render(1), render(2), "{a:?}");
    }
}

#[test]
fn the_command_line_overrides_the_scenes_filter() {
    let dir = TempDir::new("cli");
    let args = |filter: Option<&'static str>, out: &'static str| {
        let mut args = vec![
            "render", "furnace", "-a", "pt", "-r", "8x6", "-i", "2", "-o", out,
        ];
        if let Some(f) = filter {
            args.extend(["--rfilter", f]);
        }
        args
    };
    let read = |out: &str| weld::image_io::read_pfm(&dir.join(out)).unwrap();
    ok(&dir, &args(None, "box.pfm"));
    ok(&dir, &args(Some("lanczos"), "lanczos.pfm"));
    ok(&dir, &args(Some("box"), "box2.pfm"));
    let (b, l, b2) = (read("box.pfm"), read("lanczos.pfm"), read("box2.pfm"));
    assert_eq!(
        b.data, b2.data,
        "--rfilter box is the built-in scene's filter"
    );
    assert_ne!(b.data, l.data, "--rfilter lanczos changed nothing");
    assert!(l.data.iter().all(|p| p.x.is_finite()));
    let err = refused(&dir, &args(Some("sinc"), "sinc.pfm"));
    assert!(err.contains("--rfilter") && err.contains("sinc"), "{err}");
}
