//! Per-technique images (`weld render --technique-images DIR [--unweighted]`): the
//! weighted technique images sum to the final image, each algorithm produces exactly the
//! technique families it uses, path lengths respect the maximum, and the command line
//! writes the directory and rejects invalid combinations.

mod support;

use std::collections::BTreeSet;
use std::fs;

use support::{entries, ok, refused, render, render_observed, run, TempDir};
use weld::camera::Projection;
use weld::image_io::{read_image, Image};
use weld::math::Rgb;
use weld::scene::Scene;
use weld::transport::technique_images::{Family, TechniqueImage, TechniqueImages};
use weld::transport::{Algorithm, Settings};

fn build(name: &str, w: u32, h: u32) -> Scene {
    support::build(name, w, h, Projection::Perspective)
}

/// Renders 2 iterations through the observer; returns the final image and the technique
/// images (with unweighted ones).
fn render_split(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
) -> (Image, Vec<TechniqueImage>) {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let obs = TechniqueImages::new(w, h, true);
    let r = render_observed(scene, algorithm, settings, 2, &obs);
    assert_eq!(r.iterations, 2);
    (r.image, obs.images(r.iterations))
}

/// Per pixel and channel: |sum of weighted technique images - final| within 1e-4
/// relative + 1e-6 absolute.
fn assert_sums_to_final(label: &str, fin: &Image, images: &[TechniqueImage]) {
    let mut sum = vec![[0.0f64; 3]; fin.data.len()];
    for ti in images {
        assert_eq!(
            (ti.weighted.width, ti.weighted.height),
            (fin.width, fin.height)
        );
        for (s, p) in sum.iter_mut().zip(&ti.weighted.data) {
            s[0] += p.x as f64;
            s[1] += p.y as f64;
            s[2] += p.z as f64;
        }
    }
    let mut worst = 0.0f64;
    for (i, (s, p)) in sum.iter().zip(&fin.data).enumerate() {
        for (c, f) in [p.x, p.y, p.z].into_iter().enumerate() {
            let f = f as f64;
            let err = (s[c] - f).abs();
            assert!(
                err <= 1e-4 * f.abs() + 1e-6,
                "{label}: pixel {i} channel {c}: technique images sum to {}, final image is {f}",
                s[c]
            );
            worst = worst.max(err);
        }
    }
    let total: f64 = sum.iter().map(|s| s[0] + s[1] + s[2]).sum();
    assert!(total > 0.0, "{label}: all technique images are black");
}

fn families(images: &[TechniqueImage]) -> BTreeSet<Family> {
    images.iter().map(|i| i.key.family).collect()
}

fn has(images: &[TechniqueImage], f: impl Fn(&TechniqueImage) -> bool) -> bool {
    images.iter().any(f)
}

#[test]
fn weighted_technique_images_sum_to_the_final_image() {
    let settings = Settings::default();
    for scene_name in ["cornell", "smallvcm-0"] {
        let scene = build(scene_name, 32, 32);
        for algorithm in [
            Algorithm::Vcm,
            Algorithm::Bpt,
            Algorithm::Bpm,
            Algorithm::LightTracing,
            Algorithm::Ppm,
        ] {
            let label = format!("{scene_name} {}", algorithm.name());
            let (fin, images) = render_split(&scene, algorithm, &settings);
            assert_sums_to_final(&label, &fin, &images);
            // The observer does not change the main image.
            let plain = render(&scene, algorithm, &settings, 2);
            assert!(plain.image == fin, "{label}: observing changed the image");
            for ti in &images {
                let k = ti.key.path_length();
                assert!(
                    k >= 1 && k <= settings.max_path_length as i64,
                    "{label}: {:?} has path length {k}",
                    ti.key
                );
                assert!(ti.weighted.data.iter().any(|p| *p != Rgb::ZERO));
            }
        }
    }
}

#[test]
fn each_algorithm_has_its_technique_families() {
    let settings = Settings::default();
    for scene_name in ["cornell", "smallvcm-0"] {
        let scene = build(scene_name, 32, 32);
        let ceiling = scene_name == "cornell";

        let (_, vcm) = render_split(&scene, Algorithm::Vcm, &settings);
        let fam = families(&vcm);
        assert!(fam.contains(&Family::Vc), "{scene_name} vcm: no vc images");
        assert!(fam.contains(&Family::Vm), "{scene_name} vcm: no vm images");
        assert!(has(&vcm, |i| i.key.family == Family::Vc
            && i.key.s > 1
            && i.key.t > 1));
        assert!(has(&vcm, |i| i.key.family == Family::Vc && i.key.s == 1));
        assert!(has(&vcm, |i| i.key.family == Family::Vc && i.key.t == 1));
        if ceiling {
            assert!(
                has(&vcm, |i| i.key.s == 0),
                "{scene_name} vcm: no emitter-hit (s = 0) image"
            );
        }
        // Merges have s, t >= 2.
        for ti in vcm.iter().filter(|i| i.key.family == Family::Vm) {
            assert!(ti.key.s >= 2 && ti.key.t >= 2, "{:?}", ti.key);
        }

        let (_, bpt) = render_split(&scene, Algorithm::Bpt, &settings);
        assert_eq!(
            families(&bpt),
            BTreeSet::from([Family::Vc]),
            "{scene_name} bpt"
        );
        assert!(has(&bpt, |i| i.key.s > 1 && i.key.t > 1));
        if ceiling {
            assert!(has(&bpt, |i| i.key.s == 0), "{scene_name} bpt: no s = 0");
        }
        // MIS weights are at most 1: the unweighted images are at least as bright.
        for ti in &bpt {
            let u = ti.unweighted.as_ref().unwrap();
            for (p, q) in ti.weighted.data.iter().zip(&u.data) {
                for (a, b) in [(p.x, q.x), (p.y, q.y), (p.z, q.z)] {
                    assert!(b >= a * (1.0 - 1e-5), "{:?}: unweighted {b} < {a}", ti.key);
                }
            }
        }

        let (_, bpm) = render_split(&scene, Algorithm::Bpm, &settings);
        assert!(
            families(&bpm).contains(&Family::Vm),
            "{scene_name} bpm: no vm"
        );
        // bpm's only vertex-connection technique is s = 0 on purely specular paths.
        assert!(bpm
            .iter()
            .filter(|i| i.key.family == Family::Vc)
            .all(|i| i.key.s == 0));

        // Light tracing: t = 1 only, unweighted (weight 1), so unweighted == weighted.
        let (_, lt) = render_split(&scene, Algorithm::LightTracing, &settings);
        assert!(!lt.is_empty());
        for ti in &lt {
            assert_eq!((ti.key.family, ti.key.t), (Family::Vc, 1), "{:?}", ti.key);
            assert!(ti.unweighted.as_ref() == Some(&ti.weighted));
        }
    }
}

#[test]
fn path_lengths_stop_at_the_maximum() {
    for max in [2, 4] {
        let settings = Settings {
            max_path_length: max,
            ..Settings::default()
        };
        let scene = build("cornell", 32, 32);
        for algorithm in [Algorithm::Vcm, Algorithm::Bpt, Algorithm::Bpm] {
            let (fin, images) = render_split(&scene, algorithm, &settings);
            let label = format!("max {max} {}", algorithm.name());
            assert_sums_to_final(&label, &fin, &images);
            let longest = images.iter().map(|i| i.key.path_length()).max().unwrap();
            assert!(
                images.iter().all(|i| i.key.path_length() <= max as i64),
                "{label}: {:?}",
                images.iter().map(|i| i.key).collect::<Vec<_>>()
            );
            assert_eq!(longest, max as i64, "{label}: no path reaches the maximum");
        }
    }
}

// ---- command line -------------------------------------------------------------------

#[test]
fn cli_writes_the_technique_directory() {
    let tmp = TempDir::new("ok");
    let args = [
        "render",
        "cornell",
        "-a",
        "vcm",
        "-r",
        "16x16",
        "-i",
        "1",
        "--technique-images",
        "T",
        "-o",
        "x.exr",
    ];
    ok(&tmp, &args);
    let t = tmp.join("T");
    assert!(t.join("index.html").is_file(), "no T/index.html");
    assert!(tmp.join("x.exr").is_file());
    let files = entries(&t);
    let vc: Vec<_> = files
        .iter()
        .filter(|f| f.starts_with("vc-s") && f.ends_with(".exr"))
        .collect();
    let vm: Vec<_> = files
        .iter()
        .filter(|f| f.starts_with("vm-s") && f.ends_with(".exr"))
        .collect();
    assert!(!vc.is_empty(), "no vc- image in {files:?}");
    assert!(!vm.is_empty(), "no vm- image in {files:?}");
    assert!(!files.iter().any(|f| f.contains("unweighted")));
    assert!(
        !files.iter().any(|f| f.starts_with('.')),
        "leftovers: {files:?}"
    );
    // Every EXR has its PNG, and the page shows every PNG.
    let html = fs::read_to_string(t.join("index.html")).unwrap();
    for f in files.iter().filter(|f| f.ends_with(".exr")) {
        let png = f.replace(".exr", ".png");
        assert!(files.contains(&png), "{png} missing");
        assert!(html.contains(&format!("src=\"{png}\"")), "page lacks {png}");
    }
}

#[test]
fn cli_technique_images_sum_to_the_output_and_unweighted_variants_exist() {
    let tmp = TempDir::new("sum");
    let args = [
        "render",
        "cornell",
        "-a",
        "bpt",
        "-r",
        "16x16",
        "-i",
        "3",
        "--technique-images",
        "out/T",
        "--unweighted",
        "-o",
        "x.pfm",
    ];
    ok(&tmp, &args);
    let t = tmp.join("out/T");
    let files = entries(&t);
    let fin = read_image(&tmp.join("x.pfm")).unwrap();
    assert_eq!(read_image(&t.join("final.exr")).unwrap(), fin);
    let mut sum = vec![0.0f64; fin.data.len() * 3];
    let mut n = 0;
    for f in files
        .iter()
        .filter(|f| f.starts_with("vc-") && f.ends_with(".exr"))
    {
        if f.ends_with("-unweighted.exr") {
            continue;
        }
        let unweighted = f.replace(".exr", "-unweighted.exr");
        assert!(files.contains(&unweighted), "{unweighted} missing");
        let img = read_image(&t.join(f)).unwrap();
        for (s, p) in sum.chunks_exact_mut(3).zip(&img.data) {
            s[0] += p.x as f64;
            s[1] += p.y as f64;
            s[2] += p.z as f64;
        }
        n += 1;
    }
    assert!(n > 3, "{files:?}");
    for (s, p) in sum.chunks_exact(3).zip(&fin.data) {
        for (a, b) in s.iter().zip([p.x, p.y, p.z]) {
            let b = b as f64;
            assert!((a - b).abs() <= 1e-4 * b.abs() + 1e-6, "{a} vs {b}");
        }
    }
}

/// Exit status 2, one line on stderr that contains `needle`, nothing written.
fn assert_usage_error(args: &[&str], needle: &str) {
    let tmp = TempDir::new("err");
    let err = refused(&tmp, args);
    assert!(err.contains(needle), "weld {}: {err}", args.join(" "));
    assert!(tmp.entries().is_empty(), "left behind: {:?}", tmp.entries());
}

#[test]
fn cli_rejects_invalid_combinations() {
    assert_usage_error(
        &[
            "render",
            "cornell",
            "-r",
            "16x16",
            "--unweighted",
            "-o",
            "x.exr",
        ],
        "--technique-images",
    );
    for algo in ["pt", "el"] {
        assert_usage_error(
            &[
                "render",
                "cornell",
                "-a",
                algo,
                "-r",
                "16x16",
                "--technique-images",
                "T",
                "-o",
                "x.exr",
            ],
            "lt ppm bpm bpt vcm",
        );
    }
    assert_usage_error(
        &[
            "render",
            "cornell",
            "-r",
            "16x16",
            "--technique-images",
            "",
            "-o",
            "x.exr",
        ],
        "--technique-images",
    );
}

#[test]
fn cli_rejects_a_file_as_the_technique_directory() {
    let tmp = TempDir::new("file");
    fs::write(tmp.join("T"), b"not a directory").unwrap();
    let args = [
        "render",
        "cornell",
        "-r",
        "16x16",
        "--technique-images",
        "T",
        "-o",
        "x.exr",
    ];
    let out = run(&tmp, &args);
    assert_eq!(out.code, Some(2), "{}", out.describe());
    assert_eq!(tmp.entries(), vec!["T".to_string()]);
}

#[test]
fn sums_hold_with_pixel_radii_and_memory_efficient_vcm() {
    use weld::transport::RadiusMode;
    let scene = build("cornell", 32, 32);
    for (radius_mode, memory_efficient) in [
        (RadiusMode::Pixel, false),
        (RadiusMode::Scene, true),
        (RadiusMode::Pixel, true),
    ] {
        let settings = Settings {
            radius_mode,
            memory_efficient,
            ..Settings::default()
        };
        let label = format!("vcm {radius_mode:?} memory-efficient {memory_efficient}");
        let (fin, images) = render_split(&scene, Algorithm::Vcm, &settings);
        assert_sums_to_final(&label, &fin, &images);
        let fam = families(&images);
        assert!(
            fam.contains(&Family::Vc) && fam.contains(&Family::Vm),
            "{label}"
        );
        assert!(images
            .iter()
            .all(|i| i.key.path_length() <= settings.max_path_length as i64));
    }
}
