//! The output variables ([`weld::aov`]): EXR layer names and values, the albedo of a
//! diffuse wall, sibling files for other formats, and the variance of the mean (it shrinks
//! as 1 / iterations, and its sums merge exactly).

mod support;

use support::{ok, render_range, TempDir};
use weld::aov::{self, Aov};
use weld::camera::Projection;
use weld::film::Accumulator;
use weld::image_io::{read_exr_channels, read_image};
use weld::math::Rgb;
use weld::scene::Scene;
use weld::transport::{Algorithm, Settings};

fn scene(name: &str, w: u32, h: u32) -> Scene {
    support::build(name, w, h, Projection::Perspective)
}

/// `weld render --aov ...` to EXR: the layers are named as other renderers name them, and
/// hold the library's values bit for bit (the radiance, the AOV means, the variance).
#[test]
fn exr_layers_have_the_conventional_names_and_the_librarys_values() {
    let dir = TempDir::new("exr");
    ok(
        &dir,
        &[
            "render",
            "cornell",
            "-a",
            "pt",
            "-r",
            "24x16",
            "-i",
            "4",
            "--threads",
            "2",
            "--aov",
            "albedo,normal,depth,position,variance,samples",
            "-o",
            "out.exr",
        ],
    );
    let path = dir.join("out.exr");
    let (w, h, channels) = read_exr_channels(&path).unwrap();
    assert_eq!((w, h), (24, 16));
    let mut names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
    names.sort();
    let mut expected = vec![
        "R",
        "G",
        "B",
        "albedo.R",
        "albedo.G",
        "albedo.B",
        "normal.X",
        "normal.Y",
        "normal.Z",
        "depth.Z",
        "position.X",
        "position.Y",
        "position.Z",
        "variance.R",
        "variance.G",
        "variance.B",
        "samples.Y",
    ];
    expected.sort();
    assert_eq!(names, expected);
    let get = |n: &str| &channels.iter().find(|(c, _)| c == n).unwrap().1;
    // The same render in the library.
    let scene = scene("cornell", 24, 16);
    let mut acc = render_range(&scene, Algorithm::PathTracing, 0, 4);
    aov::accumulate(&scene, Settings::default().seed, 0..4, &Aov::ALL, &mut acc);
    let image = acc.image();
    let main = read_image(&path).unwrap();
    assert_eq!(main, image, "R, G, B");
    for layer in aov::layers(&acc, &Aov::ALL) {
        for (k, c) in layer.channels.iter().enumerate() {
            let stored = get(&format!("{}.{c}", layer.name));
            let expected: Vec<f32> = layer
                .data
                .iter()
                .skip(k)
                .step_by(layer.channels.len())
                .copied()
                .collect();
            assert_eq!(stored, &expected, "{}.{c}", layer.name);
        }
    }
    assert!(get("samples.Y").iter().all(|&n| n == 4.0));
    // Every pixel sees the box: positive depth. Normals are means of unit vectors (at
    // most 1 long), zero only where every sample left the open box through a mirror.
    assert!(get("depth.Z").iter().all(|&d| d > 0.0));
    let mut zero = 0;
    for i in 0..w * h {
        let n = Rgb::new(get("normal.X")[i], get("normal.Y")[i], get("normal.Z")[i]);
        assert!(n.length() <= 1.0 + 1e-5, "{n:?}");
        zero += usize::from(n.length() == 0.0);
    }
    assert!(zero < w * h / 20, "{zero} pixels without a normal");
}

/// The albedo of the Cornell box's diffuse walls equals their reflectance (the spec's
/// table), straight and seen in the mirror sphere (a specular surface followed with weight
/// 1); every sample of a diffuse wall gives it, so most of a wall's pixels match exactly.
#[test]
fn the_albedo_of_a_diffuse_wall_is_its_reflectance() {
    let (w, h) = (64u32, 64u32);
    let scene = scene("cornell", w, h);
    let mut acc = Accumulator::new(w as usize, h as usize);
    aov::accumulate(&scene, 1234, 0..1, &[Aov::Albedo], &mut acc);
    // One iteration: the sums are the samples (no mean to take).
    let albedo = aov::layer_image(&aov::layer(&acc, Aov::Albedo).unwrap()).unwrap();
    let green = Rgb::new(0.156863, 0.803922, 0.172549);
    let red = Rgb::new(0.803922, 0.152941, 0.152941);
    let white = Rgb::splat(0.803922);
    let close = |a: Rgb, b: Rgb| (a - b).abs().max_element() <= 1e-5;
    let count = |c: Rgb| albedo.data.iter().filter(|&&p| close(p, c)).count();
    let pixels = (w * h) as usize;
    // The left (green) and right (red) walls fill a strip each; white covers the back
    // wall, floor and ceiling.
    assert!(count(green) > pixels / 20, "green: {}", count(green));
    assert!(count(red) > pixels / 20, "red: {}", count(red));
    assert!(count(white) > pixels / 4, "white: {}", count(white));
    // The left edge's middle is the green wall, the right edge's the red one.
    let mid = h as usize / 2;
    assert!(close(albedo.get(1, mid), green), "{:?}", albedo.get(1, mid));
    assert!(
        close(albedo.get(w as usize - 2, mid), red),
        "{:?}",
        albedo.get(w as usize - 2, mid)
    );
    // No albedo exceeds 1 in any channel except by rounding (no surface gains energy).
    assert!(albedo.data.iter().all(|p| p.max_element() <= 1.0 + 1e-4));
}

/// Sibling files for formats without layers: `out.albedo.png`, ...
#[test]
fn other_formats_get_sibling_files() {
    let dir = TempDir::new("siblings");
    let err = ok(
        &dir,
        &[
            "cornell",
            "-r",
            "16x12",
            "-i",
            "2",
            "--aov",
            "albedo,depth",
            "-o",
            "out.pfm",
        ],
    )
    .stderr;
    assert!(
        err.contains("out.albedo.pfm") && err.contains("out.depth.pfm"),
        "{err}"
    );
    let albedo = read_image(&dir.join("out.albedo.pfm")).unwrap();
    assert_eq!((albedo.width, albedo.height), (16, 12));
    let depth = read_image(&dir.join("out.depth.pfm")).unwrap();
    assert!(depth
        .data
        .iter()
        .all(|p| p.x > 0.0 && p.x == p.y && p.y == p.z));
}

/// The variance of the mean shrinks as 1 / iterations: n times it (the per-iteration
/// variance) estimated from 16 iterations and from 64 disjoint ones agrees, within a
/// tolerance from the spread of the per-pixel differences (path-traced pixels are
/// independent). And the sums of squares of disjoint ranges merge to those of the whole.
#[test]
fn the_variance_of_the_mean_shrinks_as_one_over_the_iterations_and_merges_exactly() {
    let (w, h) = (32u32, 24u32);
    let scene = scene("cornell", w, h);
    let a = render_range(&scene, Algorithm::PathTracing, 0, 16);
    let b = render_range(&scene, Algorithm::PathTracing, 16, 64);
    let (va, vb) = (a.variance_of_mean(), b.variance_of_mean());
    let lum = |c: Rgb| f64::from(c.x + c.y + c.z) / 3.0;
    let d: Vec<f64> = va
        .data
        .iter()
        .zip(&vb.data)
        .map(|(x, y)| 16.0 * lum(*x) - 64.0 * lum(*y))
        .collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = sd / n.sqrt();
    assert!(
        mean.abs() <= 4.0 * se,
        "mean difference {mean} against standard error {se}"
    );
    let (ma, mb) = (
        va.data.iter().map(|c| lum(*c)).sum::<f64>(),
        vb.data.iter().map(|c| lum(*c)).sum::<f64>(),
    );
    // The ratio itself, near 4 (its tolerance follows from the same spread).
    let ratio = ma / mb;
    let tol = 4.0 * n * se / (16.0 * mb);
    assert!((ratio - 4.0).abs() <= tol, "ratio {ratio}, tolerance {tol}");
    // Merged: the whole render's sums of squares and variance, exactly.
    let whole = render_range(&scene, Algorithm::PathTracing, 0, 80);
    let mut merged = b.clone();
    merged.merge(&a).unwrap();
    assert_eq!(merged.variance_of_mean(), whole.variance_of_mean());
    let sq = |acc: &Accumulator| -> Vec<f64> {
        acc.channel(weld::film::RADIANCE_SQUARED)
            .unwrap()
            .data
            .iter()
            .map(|s| s.value())
            .collect()
    };
    assert_eq!(sq(&merged), sq(&whole));
}
