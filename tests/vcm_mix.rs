//! `vcm`'s adaptive technique mix from the command line: its decisions (full VCM, a merge
//! mask, no merging, path tracing) give the same bits whatever the thread count and
//! however the render is split into parts; the plan is part of the state's fingerprint;
//! and the adaptive image agrees with the full mix's within noise.

mod support;

use std::path::{Path, PathBuf};

use support::*;

fn data(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(path)
}

/// Scenes whose pilots choose each kind of plan at 48 x 48 pixels, with the plan's text
/// (`weld render`'s last line): full VCM, no merging, a mask, path tracing.
fn scenes() -> Vec<(PathBuf, &'static str)> {
    vec![
        (data("cornell-scene/cornell.xml"), "merging in 9 of 9 tiles"),
        (
            data("mitsuba36/bsdf_plugins/blend.xml"),
            "merging in 0 of 9 tiles",
        ),
        (
            data("mitsuba36/textured_emitters/spot.xml"),
            "merging in 1 of 9 tiles",
        ),
        (data("veach-mis.xml"), "adaptive mix: path tracing"),
    ]
}

#[test]
fn adaptive_renders_are_identical_across_threads_and_parts() {
    let d = TempDir::new("vcm-mix-parts");
    for (k, (scene, plan)) in scenes().iter().enumerate() {
        let scene = scene.to_str().unwrap();
        let base = ["render", scene, "-r", "48x48", "-a", "vcm", "-i", "4"];
        let render = |extra: &[&str], out: &str| {
            let mut args = base.to_vec();
            args.extend(extra);
            args.extend(["-o", out]);
            ok(&d, &args)
        };
        let whole = format!("whole{k}.exr");
        let run = render(&["--threads", "2"], &whole);
        assert!(run.stderr.contains(plan), "{scene}: {}", run.stderr);
        let one = format!("one{k}.exr");
        render(&["--threads", "1"], &one);
        let mut states = Vec::new();
        for p in 0..2 {
            let part = format!("{p}/2");
            let out = format!("part{k}-{p}.exr");
            render(&["--part", &part], &out);
            states.push(format!("{out}.state"));
        }
        let merged = format!("merged{k}.exr");
        let mut merge: Vec<&str> = vec!["merge"];
        merge.extend(states.iter().map(String::as_str));
        merge.extend(["-o", &merged]);
        ok(&d, &merge);
        let read = |n: &str| std::fs::read(d.path().join(n)).unwrap();
        assert_eq!(read(&one), read(&whole), "{scene}: threads");
        assert_eq!(read(&merged), read(&whole), "{scene}: parts");
    }
}

#[test]
fn a_state_of_another_mix_is_refused() {
    let d = TempDir::new("vcm-mix-state");
    let scene = data("cornell-scene/cornell.xml");
    let scene = scene.to_str().unwrap();
    let base = ["render", scene, "-r", "32x32", "-a", "vcm"];
    let mut first = base.to_vec();
    first.extend(["-i", "0..2", "-o", "a.exr", "--vcm-mix", "full"]);
    ok(&d, &first);
    let mut resume = base.to_vec();
    resume.extend(["-i", "4", "--resume", "a.exr.state", "-o", "b.exr"]);
    let line = refused(&d, &resume);
    assert!(line.contains("mix_plan"), "{line}");
    // The same mix resumes.
    resume.extend(["--vcm-mix", "full"]);
    ok(&d, &resume);
}

#[test]
fn an_unknown_mix_is_refused() {
    let d = TempDir::new("vcm-mix-option");
    let line = refused(
        &d,
        &["render", "-a", "vcm", "--vcm-mix", "half", "-o", "x.exr"],
    );
    assert!(line.contains("--vcm-mix"), "{line}");
}

/// Mean of a linear image file's pixels, per channel.
fn mean(path: &Path) -> [f64; 3] {
    let im = weld::image_io::read_image(path).unwrap();
    let n = im.data.len() as f64;
    let mut m = [0f64; 3];
    for p in &im.data {
        m[0] += p.x as f64 / n;
        m[1] += p.y as f64 / n;
        m[2] += p.z as f64 / n;
    }
    m
}

#[test]
fn adaptive_and_full_mixes_agree() {
    // Each image's mean from 4 seeds: the adaptive mixes (a mask on the spot scene, path tracing
    // on the Veach scene) and the full mix estimate the same image. The tolerance is 5
    // standard errors of the difference, from the seeds' spread.
    let d = TempDir::new("vcm-mix-agree");
    for scene in [
        data("mitsuba36/textured_emitters/spot.xml"),
        data("veach-mis.xml"),
    ] {
        let scene = scene.to_str().unwrap();
        let mut means = [Vec::new(), Vec::new()];
        for (m, mix) in ["adaptive", "full"].iter().enumerate() {
            for seed in 1..=4 {
                let out = format!("{mix}{seed}.exr");
                let s = seed.to_string();
                let args = [
                    "render",
                    scene,
                    "-r",
                    "48x48",
                    "-a",
                    "vcm",
                    "-i",
                    "8",
                    "--seed",
                    &s,
                    "--vcm-mix",
                    mix,
                    "-o",
                    &out,
                ];
                ok(&d, &args);
                means[m].push(mean(&d.path().join(&out)));
            }
        }
        for c in 0..3 {
            let stats = |v: &[[f64; 3]]| {
                let n = v.len() as f64;
                let mu = v.iter().map(|x| x[c]).sum::<f64>() / n;
                let var = v.iter().map(|x| (x[c] - mu).powi(2)).sum::<f64>() / (n - 1.0);
                (mu, var / n)
            };
            let (a, va) = stats(&means[0]);
            let (f, vf) = stats(&means[1]);
            let tol = 5.0 * (va + vf).sqrt() + 1e-3 * f.abs();
            assert!(
                (a - f).abs() <= tol,
                "{scene} channel {c}: adaptive {a} full {f} (tolerance {tol})"
            );
        }
    }
}
