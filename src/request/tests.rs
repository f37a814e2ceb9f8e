//! The request's render: progress, resumes and merges of ranges, stop requests, dropped
//! estimates.

use super::*;
use crate::camera::Projection;
use crate::math::Rgb;
use crate::render::Budget;
use crate::scene::{CameraSettings, SceneSpec};
use crate::transport::Algorithm;

/// Renders `budget` of `a` on `scene` on the current pool, telling `progress`.
fn render(
    scene: &Scene,
    a: Algorithm,
    settings: &Settings,
    budget: Budget,
    progress: &mut (dyn FnMut(&Progress) + Send),
) -> Rendered {
    RenderRequest::of(a, settings.clone(), budget)
        .run(
            scene,
            Hooks {
                progress: Some(progress),
                ..Hooks::default()
            },
        )
        .unwrap()
}

fn no_progress(_: &Progress) {}

/// The callback hears of every iteration, in order, with the budget and growing times.
#[test]
fn progress_is_reported_after_every_iteration() {
    let cam = CameraSettings {
        width: 8,
        height: 6,
        projection: Projection::Perspective,
    };
    let scene = SceneSpec::parse("smallvcm-0").unwrap().build(cam).unwrap();
    let budget = Budget::Iterations(3);
    let mut seen = Vec::new();
    let r = render(
        &scene,
        Algorithm::Vcm,
        &Settings::default(),
        budget,
        &mut |p| seen.push(*p),
    );
    assert_eq!(r.iterations, 3);
    assert_eq!(
        seen.iter().map(|p| p.iterations).collect::<Vec<_>>(),
        [1, 2, 3]
    );
    assert!(seen.iter().all(|p| p.budget == budget));
    assert!(seen.windows(2).all(|w| w[0].seconds <= w[1].seconds));
    assert!(seen.last().unwrap().seconds <= r.seconds);
}

fn tiny(name: &str) -> Scene {
    let cam = CameraSettings {
        width: 10,
        height: 8,
        projection: Projection::Perspective,
    };
    SceneSpec::parse(name).unwrap().build(cam).unwrap()
}

/// Runs `budget` iterations (counting those of `acc`) of `a` from global iteration
/// `first`, continuing `acc` (which holds the first of them).
fn job(
    scene: &Scene,
    a: Algorithm,
    settings: &Settings,
    budget: u64,
    first: u64,
    acc: Option<Accumulator>,
) -> Result<Rendered> {
    let mut request =
        RenderRequest::of(a, settings.clone(), Budget::Iterations(budget)).starting_at(first);
    request.accumulator = acc;
    request.run(scene, Hooks::default())
}

/// Runs `budget` iterations of `a` under `control`, telling `progress`.
fn controlled(
    scene: &Scene,
    a: Algorithm,
    budget: u64,
    control: Control,
    progress: &mut (dyn FnMut(&Progress) + Send),
) -> Rendered {
    RenderRequest::of(a, Settings::default(), Budget::Iterations(budget))
        .run(
            scene,
            Hooks {
                control,
                progress: Some(progress),
                observer: &NoObserver,
            },
        )
        .unwrap()
}

/// A render continued from its sums, and disjoint ranges merged, give the image of one
/// uninterrupted render, bit for bit, for every algorithm (memory-efficient VCM too).
#[test]
fn resumed_and_merged_ranges_equal_the_whole_render() {
    let scene = tiny("smallvcm-1");
    let memory_efficient = Settings {
        memory_efficient: true,
        ..Settings::default()
    };
    let cases = Algorithm::ALL
        .iter()
        .map(|&a| (a, Settings::default()))
        .chain([(Algorithm::Vcm, memory_efficient)]);
    for (a, settings) in cases {
        let run = |budget, first, acc| job(&scene, a, &settings, budget, first, acc);
        let whole = run(4, 0, None).unwrap();
        assert_eq!((whole.iterations, whole.next_iteration), (4, 4));
        assert!(!whole.interrupted);
        // Resumed: 0..2, then on to 4 from its sums. (The memory-efficient variant
        // rebuilds iteration 1's light vertices by its restart rule.)
        let first = run(2, 0, None).unwrap();
        assert_eq!(first.next_iteration, 2);
        let resumed = run(4, 0, Some(first.accumulator.clone())).unwrap();
        assert_eq!(resumed.image, whole.image, "{a:?}: resumed");
        // Merged: 2..4 alone, added to 0..2.
        let second = run(2, 2, None).unwrap();
        let mut merged = first.accumulator.clone();
        merged.merge(&second.accumulator).unwrap();
        assert_eq!(merged.image(), whole.image, "{a:?}: merged");
        assert_eq!(merged.iterations(), 4);
    }
    let wrong = Accumulator::new(3, 3);
    let r = job(
        &scene,
        Algorithm::PathTracing,
        &Settings::default(),
        2,
        0,
        Some(wrong),
    );
    assert!(r.is_err());
}

/// A stop request ends the render after the iteration in progress; an abandon request
/// discards it: the image holds whole iterations only.
#[test]
fn stop_and_abandon_requests_end_the_render_with_whole_iterations() {
    let scene = tiny("smallvcm-0");
    for a in [Algorithm::PathTracing, Algorithm::Vcm] {
        for abandon in [false, true] {
            let control = Control::new();
            let c = control.clone();
            let r = controlled(&scene, a, 100, control, &mut |p| {
                if p.iterations == 3 {
                    if abandon {
                        c.request_abandon()
                    } else {
                        c.request_stop()
                    }
                }
            });
            assert!(r.interrupted);
            assert_eq!((r.iterations, r.next_iteration), (3, 3), "{a:?}");
            let three = render(
                &scene,
                a,
                &Settings::default(),
                Budget::Iterations(3),
                &mut no_progress,
            );
            assert_eq!(r.image, three.image);
        }
    }
    // Abandoned mid-iteration: from another thread, while iterations run.
    let scene = tiny("smallvcm-1");
    let control = Control::new();
    let c = control.clone();
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(30));
        c.request_abandon();
    });
    let r = controlled(&scene, Algorithm::Vcm, 1_000_000, control, &mut no_progress);
    stopper.join().unwrap();
    assert!(r.interrupted && r.iterations < 1_000_000);
    let same = render(
        &scene,
        Algorithm::Vcm,
        &Settings::default(),
        Budget::Iterations(r.iterations),
        &mut no_progress,
    );
    assert_eq!(r.image, same.image);
}

/// A scene whose materials give NaN and negative reflectances: every algorithm drops
/// the estimates they spoil (counted, the same count for any thread count) and still
/// makes a finite, non-negative image; the healthy scene drops nothing.
#[test]
fn non_finite_and_negative_estimates_are_dropped_and_counted() {
    let cam = CameraSettings {
        width: 12,
        height: 10,
        projection: Projection::Perspective,
    };
    let healthy = SceneSpec::parse("smallvcm-1").unwrap().build(cam).unwrap();
    let mut broken = SceneSpec::parse("smallvcm-1").unwrap().build(cam).unwrap();
    let n = broken.materials.len();
    for (i, m) in broken.materials.iter_mut().enumerate() {
        m.diffuse = if i % 2 == 0 {
            Rgb::new(f32::NAN, 0.5, 0.5)
        } else {
            Rgb::new(-0.5, 0.5, 0.5)
        };
    }
    assert!(n >= 2);
    let run = |scene: &Scene, algorithm, settings: &Settings, threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut last = 0;
        let r = pool.install(|| {
            render(
                scene,
                algorithm,
                settings,
                Budget::Iterations(2),
                &mut |p| last = p.dropped,
            )
        });
        assert_eq!(last, r.dropped, "{algorithm:?}: the last progress report");
        r
    };
    // A large merging radius, so that the few light vertices of a tiny image merge.
    let settings = Settings {
        radius_factor: 0.1,
        ..Settings::default()
    };
    let memory_efficient = Settings {
        memory_efficient: true,
        ..settings.clone()
    };
    let cases = Algorithm::ALL
        .iter()
        .map(|&a| (a, settings.clone()))
        .chain([(Algorithm::Vcm, memory_efficient)]);
    for (algorithm, settings) in cases {
        let h = run(&healthy, algorithm, &settings, 2);
        assert_eq!(h.dropped, 0, "{algorithm:?}");
        let r = run(&broken, algorithm, &settings, 1);
        let finite = r
            .image
            .data
            .iter()
            .all(|c| c.is_finite() && c.min_element() >= 0.0);
        assert!(
            finite,
            "{algorithm:?}: the image is not finite and non-negative"
        );
        if algorithm != Algorithm::EyeLight {
            // Eye light reads no material.
            assert!(r.dropped > 0, "{algorithm:?}: nothing dropped");
        }
        let again = run(&broken, algorithm, &settings, 3);
        assert_eq!(again.dropped, r.dropped, "{algorithm:?}: thread count");
        assert_eq!(again.image, r.image, "{algorithm:?}: thread count");
    }
}

/// The built-in presets' request, with no option given, renders with the default
/// settings (those the golden images and SmallVCM comparisons are made with), and the
/// options set by name land in the settings.
#[test]
fn a_presets_defaults_are_the_default_settings_and_options_apply() {
    let request = RenderRequest::new(&Options::new()).unwrap();
    assert_eq!(request.settings, Settings::default());
    assert_eq!(request.algorithm, Algorithm::Vcm);
    assert_eq!((request.camera.width, request.camera.height), (512, 512));
    assert_eq!(request.budget, Budget::Iterations(1));
    let o = Options::new()
        .with(&[
            ("scene", "smallvcm-2"),
            ("algorithm", "bpt"),
            ("max-path-length", "4"),
            ("seed", "7"),
            ("resolution", "32x16"),
            ("iterations", "2..6"),
        ])
        .unwrap();
    let r = RenderRequest::new(&o).unwrap();
    assert_eq!(r.settings.max_path_length, 4);
    assert_eq!(r.settings.seed, 7);
    assert_eq!(r.plan.range, Some(2..6));
    assert_eq!(r.plan.budget(r.budget), Budget::Iterations(4));
    // A range's state goes beside the output by default.
    assert_eq!(
        r.plan.checkpoint.as_deref(),
        Some(std::path::Path::new("smallvcm-2_bpt.png.state"))
    );
}

/// Options that contradict each other are refused with the command line's messages.
#[test]
fn contradicting_options_are_refused() {
    let refused = |pairs: &[(&str, &str)]| {
        let o = Options::new().with(pairs).unwrap();
        RenderRequest::new(&o).unwrap_err().to_string()
    };
    assert!(
        refused(&[("min-path-length", "5"), ("max-path-length", "3")])
            .contains("--min-path-length 5 is longer than --max-path-length 3")
    );
    assert!(refused(&[("radius-mode", "scene"), ("radius-scale", "2")])
        .starts_with("--radius-scale: only valid with"));
    assert!(refused(&[("time", "1"), ("iterations", "0..4")]).starts_with("-t: "));
    assert!(refused(&[("unweighted", "true")]).starts_with("--unweighted: "));
    assert!(
        refused(&[("memory-efficient", "true"), ("light-paths", "10")])
            .starts_with("--memory-efficient traces one light sub-path per pixel")
    );
}

/// A request's state written at the end is resumed to the image of one uninterrupted
/// render, and a state of another render is refused.
#[test]
fn a_checkpointed_request_resumes_to_the_whole_render() {
    let dir = std::env::temp_dir().join(format!("weld-request-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let state = dir.join("part.state");
    let base = |its: &str| {
        Options::new()
            .with(&[
                ("scene", "smallvcm-1"),
                ("resolution", "10x8"),
                ("iterations", its),
                ("threads", "2"),
            ])
            .unwrap()
    };
    let whole = RenderRequest::new(&base("4")).unwrap();
    let scene = whole.load_scene().unwrap();
    let whole = whole.run(&scene, Hooks::default()).unwrap();
    let mut first = base("2");
    first.checkpoint = Some(state.clone());
    let first = RenderRequest::new(&first).unwrap();
    first.run(&scene, Hooks::default()).unwrap();
    assert!(state.exists());
    let mut rest = base("4");
    rest.resume = Some(state.clone());
    let rest = RenderRequest::new(&rest).unwrap();
    let resumed = rest.run(&scene, Hooks::default()).unwrap();
    assert_eq!(resumed.image, whole.image);
    let mut other = base("4");
    other.set("seed", "9").unwrap();
    other.resume = Some(state.clone());
    let e = match RenderRequest::new(&other)
        .unwrap()
        .run(&scene, Hooks::default())
    {
        Ok(_) => panic!("a state of another seed was resumed"),
        Err(e) => e.to_string(),
    };
    assert!(e.starts_with("--resume "), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The files a request writes: none twice, none one of its inputs (the scene file, the
/// resumed state, the scene's files), a state file that exists only continued or replaced
/// with `overwrite`; a scene parameter given once.
#[test]
fn outputs_never_collide_nor_replace_inputs_or_states() {
    let dir = std::env::temp_dir().join(format!("weld-request-outputs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let refused = |pairs: &[(&str, &str)]| {
        let o = Options::new().with(pairs).unwrap();
        RenderRequest::new(&o).unwrap_err().to_string()
    };
    let base = [("resolution", "8x8"), ("iterations", "1")];
    let with = |more: &[(&'static str, String)]| {
        let mut o = Options::new().with(&base).unwrap();
        for (n, v) in more {
            o.set(n, v).unwrap();
        }
        o
    };
    // Two outputs on one file.
    let e = refused(&[("output", &p("x.exr")), ("checkpoint", &p("x.exr"))]);
    assert!(
        e.contains("-o") && e.contains("--checkpoint") && e.contains("one file"),
        "{e}"
    );
    let e = refused(&[
        ("output", &p("a.png")),
        ("aov", "albedo"),
        ("checkpoint", &p("a.albedo.png")),
    ]);
    assert!(e.contains("albedo") && e.contains("one file"), "{e}");
    // The scene file as the output.
    let xml = p("s.xml");
    std::fs::write(&xml, "<scene version=\"3.0.0\"/>").unwrap();
    let e = refused(&[("scene", &xml), ("output", &xml)]);
    assert!(e.contains("the scene file"), "{e}");
    // A state that exists: refused, continued, or replaced on request.
    let state = p("s.state");
    std::fs::write(&state, b"a state").unwrap();
    let e = refused(&[("checkpoint", &state)]);
    assert!(e.contains("--resume") && e.contains("--overwrite"), "{e}");
    let e = refused(&[("iterations", "0..2"), ("output", &p("s"))]);
    assert!(
        e.contains("OUTPUT.state") && e.contains("--overwrite"),
        "{e}"
    );
    RenderRequest::new(&with(&[
        ("checkpoint", state.clone()),
        ("overwrite", "true".into()),
    ]))
    .unwrap();
    RenderRequest::new(&with(&[("resume", state.clone())])).unwrap();
    assert!(refused(&[("overwrite", "true")]).starts_with("--overwrite: "));
    // The resumed state is an input of every other output.
    let e = refused(&[
        ("resume", &state),
        ("checkpoint", &p("t.state")),
        ("output", &state),
    ]);
    assert!(e.contains("--resume reads"), "{e}");
    // One of the scene's files as the state or the image: refused before rendering.
    let request = RenderRequest::new(&with(&[
        ("checkpoint", p("new.state")),
        ("output", p("o.pfm")),
    ]))
    .unwrap();
    let mut scene = request.load_scene().unwrap();
    request.check_outputs(&scene).unwrap();
    scene.inputs = vec![dir.join("o.pfm")];
    assert!(request
        .check_outputs(&scene)
        .unwrap_err()
        .to_string()
        .contains("-o"));
    scene.inputs = vec![dir.join("new.state")];
    let e = match request.run(&scene, Hooks::default()) {
        Ok(_) => panic!("a scene's file was written over"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("one of the scene's files"), "{e}");
    assert!(!dir.join("new.state").exists());
    // A scene parameter given twice.
    let e = Options::new()
        .with(&[("define", "a=1"), ("define", "a=2")])
        .unwrap_err()
        .to_string();
    assert_eq!(e, "-D: parameter 'a' is given twice");
    std::fs::remove_dir_all(&dir).unwrap();
}
