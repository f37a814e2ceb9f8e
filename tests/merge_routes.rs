//! The two ways a camera pass runs its merges give the same images, bit for bit: the
//! reference route (each range search at its camera vertex, the grid's plain query) and
//! the pipelined route renders use (queued searches, the staged search with its
//! prefetches and vector scan). On several scenes, with every merging algorithm, the
//! memory-efficient variant, per-pixel radii and on several thread counts.

mod support;

use std::sync::Mutex;

use weld::camera::Projection;
use weld::math::Rgb;
use weld::scene::Scene;
use weld::transport::observer::{Contribution, Event, NoObserver, Observer};
use weld::transport::vcm::{MergeRoute, VcmRenderer};
use weld::transport::{Algorithm, RadiusMode, Settings};

const ITERATIONS: u32 = 3;

fn scene(name: &str) -> Scene {
    support::build(name, 40, 32, Projection::Perspective)
}

/// The bits of every pixel of every iteration of a render by `route`.
fn render(scene: &Scene, algorithm: Algorithm, settings: &Settings, route: MergeRoute) -> Vec<u32> {
    render_observed(scene, algorithm, settings, route, ITERATIONS, &NoObserver)
}

/// The bits of every pixel of `iterations` iterations rendered by `route`, reporting to
/// `obs`.
fn render_observed<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    route: MergeRoute,
    iterations: u32,
    obs: &O,
) -> Vec<u32> {
    let mut renderer = VcmRenderer::with_route(route);
    let n = (scene.camera.width * scene.camera.height) as usize;
    let mut pixels = vec![Rgb::ZERO; n];
    let mut bits = Vec::new();
    for iteration in 0..iterations {
        renderer.render_iteration(scene, algorithm, settings, iteration, &mut pixels, obs);
        bits.extend(
            pixels
                .iter()
                .flat_map(|p| [p.x, p.y, p.z].map(f32::to_bits)),
        );
    }
    bits
}

fn variants() -> Vec<(&'static str, Settings)> {
    let d = Settings::default;
    vec![
        ("default", d()),
        (
            "memory-efficient",
            Settings {
                memory_efficient: true,
                ..d()
            },
        ),
        (
            "pixel-radius",
            Settings {
                radius_mode: RadiusMode::Pixel,
                radius_scale: 2.0,
                ..d()
            },
        ),
        (
            "memory-efficient pixel-radius",
            Settings {
                memory_efficient: true,
                radius_mode: RadiusMode::Pixel,
                ..d()
            },
        ),
        (
            "large radius, limits",
            Settings {
                radius_factor: 0.05,
                max_path_length: 5,
                min_path_length: 2,
                light_paths: Some(700),
                ..d()
            },
        ),
    ]
}

#[test]
fn immediate_and_pipelined_merges_give_bit_identical_images() {
    let scenes = [
        "smallvcm-0",
        "smallvcm-1",
        "smallvcm-2",
        "smallvcm-3",
        "cornell",
        "furnace",
    ];
    let mut merged = 0;
    for name in scenes {
        let scene = scene(name);
        for algorithm in [Algorithm::Vcm, Algorithm::Bpm, Algorithm::Ppm] {
            for (label, settings) in variants() {
                if settings.memory_efficient && algorithm == Algorithm::Ppm {
                    continue;
                }
                let pipelined = render(&scene, algorithm, &settings, MergeRoute::Pipelined);
                let immediate = render(&scene, algorithm, &settings, MergeRoute::Immediate);
                assert!(
                    pipelined == immediate,
                    "{name} {algorithm:?} {label}: the merge routes' images differ"
                );
                merged += usize::from(pipelined.iter().any(|&b| b != 0));
            }
        }
    }
    assert!(
        merged > 50,
        "too few non-black renders ({merged}) to test anything"
    );
}

/// Both routes on one and on three threads: the same bits everywhere.
#[test]
fn merge_routes_agree_whatever_the_thread_count() {
    let scene = scene("smallvcm-2");
    let settings = Settings::default();
    let on = |threads: usize, route: MergeRoute| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&scene, Algorithm::Vcm, &settings, route))
    };
    let reference = on(1, MergeRoute::Immediate);
    for threads in [1, 3] {
        assert!(
            on(threads, MergeRoute::Pipelined) == reference,
            "pipelined, {threads} threads"
        );
    }
    assert!(
        on(3, MergeRoute::Immediate) == reference,
        "immediate, 3 threads"
    );
}

/// Records every contribution, with its paths, and every event, as text (`{:?}` of an
/// `f32` names its bits: the shortest decimal that reads back as them).
#[derive(Default)]
struct Recorder {
    contributions: Mutex<Vec<String>>,
    events: Mutex<Vec<String>>,
}

impl Observer for Recorder {
    const RECORD_PATHS: bool = true;
    const COUNT_EVENTS: bool = true;

    fn contribution(&self, c: &Contribution) {
        self.contributions.lock().unwrap().push(format!("{c:?}"));
    }

    fn event(&self, e: Event) {
        self.events.lock().unwrap().push(format!("{e:?}"));
    }
}

/// What a render by `route` with a [`Recorder`] reports, sorted (threads report in any
/// order), and its image.
fn recorded(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    route: MergeRoute,
) -> (Vec<String>, Vec<String>, Vec<u32>) {
    let rec = Recorder::default();
    let bits = render_observed(scene, algorithm, settings, route, 2, &rec);
    let mut contributions = rec.contributions.into_inner().unwrap();
    let mut events = rec.events.into_inner().unwrap();
    contributions.sort_unstable();
    events.sort_unstable();
    (contributions, events, bits)
}

/// Observers that record paths (the MIS oracle's) see the route renders use: the
/// pipelined route reports the same merges, with the same paths, and the same events as
/// the reference route, and its image is the one rendered without an observer.
#[test]
fn recording_observers_see_the_pipelined_route_unchanged() {
    for name in ["smallvcm-2", "cornell"] {
        let scene = support::build(name, 24, 20, Projection::Perspective);
        for algorithm in [Algorithm::Vcm, Algorithm::Bpm] {
            for (label, settings) in &variants()[..2] {
                let pipelined = recorded(&scene, algorithm, settings, MergeRoute::Pipelined);
                let immediate = recorded(&scene, algorithm, settings, MergeRoute::Immediate);
                let what = format!("{name} {algorithm:?} {label}");
                let merges = |r: &[String]| r.iter().filter(|c| c.contains("Merge,")).count();
                assert!(merges(&pipelined.0) > 0, "{what}: no merge recorded");
                assert!(pipelined.0 == immediate.0, "{what}: contributions differ");
                assert!(pipelined.1 == immediate.1, "{what}: events differ");
                let unobserved = render_observed(
                    &scene,
                    algorithm,
                    settings,
                    MergeRoute::Pipelined,
                    2,
                    &NoObserver,
                );
                assert!(
                    pipelined.2 == unobserved,
                    "{what}: observing changed the image"
                );
                assert!(
                    immediate.2 == unobserved,
                    "{what}: reference route's image differs"
                );
            }
        }
    }
}
