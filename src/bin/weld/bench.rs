//! `weld bench`: throughput figures, one per line as `name value unit`.
//!
//! Method: one warm-up iteration, then three timed runs of `-i` iterations each; the
//! median run gives the rates. Event counts (rays, sub-paths, stored vertices, merge
//! candidates) come from one more run through a counting observer and are turned into
//! rates with the median time. The speed-up from one thread to all is the ratio of the
//! median times.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use crate::cli::options::{parse_count, parse_resolution, parse_threads, BenchArgs};
use weld::error::{Error, Result};
use weld::render::{no_progress, render, render_observed, Budget};
use weld::scene::{CameraSettings, Scene, SceneSpec};
use weld::transport::observer::{Contribution, Event, Observer};
use weld::transport::{Algorithm, Settings};

/// Peak resident memory of this process in bytes (Linux `VmHWM`), if known.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Counts the walks' events.
#[derive(Default)]
struct Counter {
    closest: AtomicU64,
    shadow: AtomicU64,
    light_paths: AtomicU64,
    camera_paths: AtomicU64,
    stored: AtomicU64,
    candidates: AtomicU64,
    accepted: AtomicU64,
}

impl Observer for Counter {
    const COUNT_EVENTS: bool = true;

    fn contribution(&self, _: &Contribution) {}

    fn event(&self, e: Event) {
        let (c, n) = match e {
            Event::ClosestRay => (&self.closest, 1),
            Event::ShadowRay => (&self.shadow, 1),
            Event::LightPath => (&self.light_paths, 1),
            Event::CameraPath => (&self.camera_paths, 1),
            Event::StoredVertex => (&self.stored, 1),
            Event::MergeCandidates(n) => (&self.candidates, n as u64),
            Event::MergeAccepted(n) => (&self.accepted, n as u64),
        };
        c.fetch_add(n, Ordering::Relaxed);
    }
}

fn pool(n: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| Error::usage(format!("cannot start {n} threads: {e}")))
}

/// Median wall times of three runs of `iterations` iterations after one warm-up, on
/// `threads` threads and (when `threads > 1`) on one thread. The runs of the two thread
/// counts alternate, so that a machine whose speed drifts (shared hosts do) slows both
/// alike instead of biasing their ratio, the 1 -> N speed-up.
fn median_seconds(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iterations: u64,
    threads: usize,
) -> Result<(f64, Option<f64>)> {
    let all = pool(threads)?;
    let one = if threads > 1 { Some(pool(1)?) } else { None };
    let run = |pool: &rayon::ThreadPool, budget| {
        pool.install(|| render(scene, algorithm, settings, budget, &mut no_progress))
            .seconds
    };
    run(&all, Budget::Iterations(1));
    if let Some(one) = &one {
        run(one, Budget::Iterations(1));
    }
    let (mut t_all, mut t_one) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        t_all.push(run(&all, Budget::Iterations(iterations)));
        if let Some(one) = &one {
            t_one.push(run(one, Budget::Iterations(iterations)));
        }
    }
    let median = |mut t: Vec<f64>| {
        t.sort_by(f64::total_cmp);
        t.get(1).copied()
    };
    let all_s = median(t_all).unwrap_or(f64::NAN);
    Ok((all_s, median(t_one)))
}

/// `weld bench --efficiency`: relMSE against the reference, seconds, and their product
/// (the efficiency figure: lower is better) for each algorithm of `-a`, at `-i`
/// iterations, with the scene's default settings (a scene file's path length, light
/// sampler, roulette and radius rule) unless `--light-sampler` or `--rr` say otherwise.
fn efficiency(a: &BenchArgs, reference: &std::path::Path) -> Result<()> {
    let spec = SceneSpec::parse(a.scene.as_deref().unwrap_or("smallvcm-0"))?;
    let algorithms = a
        .algorithm
        .as_deref()
        .unwrap_or("pt")
        .split(',')
        .map(Algorithm::parse)
        .collect::<Result<Vec<_>>>()?;
    let iterations = a
        .iterations
        .as_ref()
        .map(|v| parse_count("-i", v, 1))
        .transpose()?
        .unwrap_or(8);
    let threads = parse_threads(a.threads.as_ref())?;
    let reference = weld::image_io::read_image(reference)?;
    let cam = CameraSettings {
        width: reference.width as u32,
        height: reference.height as u32,
        projection: weld::camera::Projection::Perspective,
    };
    let opts = weld::scene::mitsuba::FileOptions::default();
    let file = spec.file_settings(&opts)?;
    let scene = spec.build_with(cam, &opts)?;
    let mut settings = Settings::defaults_for(spec.kind());
    if let Some(f) = &file {
        settings.max_path_length = f.max_path_length;
    }
    if let Some(name) = a.light_sampler.as_deref() {
        settings.light_sampler = weld::light::LightSamplerKind::parse(name)?;
    }
    if let Some(name) = a.rr.as_deref() {
        settings.roulette = weld::transport::Roulette::parse(name)?;
    }
    println!("scene {} -", scene.name);
    println!("threads {} -", threads);
    println!("light_sampler {} -", settings.light_sampler.name());
    println!("rr {} -", settings.roulette.name());
    let pool = pool(threads)?;
    for algorithm in algorithms {
        let r = pool.install(|| {
            render(
                &scene,
                algorithm,
                &settings,
                Budget::Iterations(iterations),
                &mut no_progress,
            )
        });
        let e = weld::image_io::rel_mse(&r.image, &reference)?;
        println!(
            "efficiency {} relmse {:.6} seconds {:.3} relmse_x_seconds {:.6} iterations {}",
            algorithm.name(),
            e,
            r.seconds,
            e * r.seconds,
            r.iterations
        );
    }
    Ok(())
}

pub fn run(a: &BenchArgs) -> Result<()> {
    if a.efficiency {
        let Some(reference) = &a.reference else {
            return Err(Error::usage("--efficiency needs --reference REF"));
        };
        return efficiency(a, reference);
    }
    let spec = SceneSpec::parse(a.scene.as_deref().unwrap_or("smallvcm-0"))?;
    let algorithm = Algorithm::parse(a.algorithm.as_deref().unwrap_or("vcm"))?;
    let iterations = a
        .iterations
        .as_ref()
        .map(|v| parse_count("-i", v, 1))
        .transpose()?
        .unwrap_or(8);
    let (width, height) = parse_resolution(a.resolution.as_deref().unwrap_or("512x512"))?;
    let threads = parse_threads(a.threads.as_ref())?;
    let cam = CameraSettings {
        width,
        height,
        projection: weld::camera::Projection::Perspective,
    };
    let t0 = Instant::now();
    let scene = spec.build(cam)?;
    let build_s = t0.elapsed().as_secs_f64();
    if a.rays {
        return pool(threads)?.install(|| crate::ray_bench::run(&scene, threads));
    }
    let settings = Settings::default();

    let (all, one) = median_seconds(&scene, algorithm, &settings, iterations, threads)?;
    let its = iterations as f64 / all;
    println!("scene {} -", scene.name);
    println!("algorithm {} -", algorithm.name());
    println!("resolution {}x{} -", width, height);
    println!("threads {} -", threads);
    println!("isa {} -", weld::platform::isa::selected().name());
    println!("primitives {} count", scene.primitives.len());
    println!(
        "walls_left_out_of_shadow_segments {} count",
        scene.segment_culled()
    );
    println!("scene_build {:.4} s", build_s);
    println!("iterations_per_second {:.4} it/s", its);
    println!("seconds_per_iteration {:.4} s", 1.0 / its);
    let pixels = (width * height) as f64;

    if matches!(algorithm, Algorithm::EyeLight | Algorithm::PathTracing) {
        println!("camera_paths_per_second {:.0} paths/s", its * pixels);
    } else {
        let counter = Counter::default();
        pool(threads)?.install(|| {
            render_observed(
                &scene,
                algorithm,
                &settings,
                Budget::Iterations(iterations),
                &mut no_progress,
                &counter,
            )
        });
        let rate = |c: &AtomicU64| c.load(Ordering::Relaxed) as f64 / all;
        println!(
            "camera_paths_per_second {:.0} paths/s",
            rate(&counter.camera_paths)
        );
        println!(
            "light_paths_per_second {:.0} paths/s",
            rate(&counter.light_paths)
        );
        println!(
            "closest_hit_rays_per_second {:.0} rays/s",
            rate(&counter.closest)
        );
        println!("shadow_rays_per_second {:.0} rays/s", rate(&counter.shadow));
        println!(
            "rays_per_second {:.0} rays/s",
            rate(&counter.closest) + rate(&counter.shadow)
        );
        println!(
            "light_vertices_stored_per_second {:.0} vertices/s",
            rate(&counter.stored)
        );
        println!(
            "merge_candidates_examined_per_second {:.0} candidates/s",
            rate(&counter.candidates)
        );
        println!(
            "merge_candidates_accepted_per_second {:.0} candidates/s",
            rate(&counter.accepted)
        );
        println!(
            "bytes_per_stored_light_vertex {} bytes",
            weld::transport::vcm::bytes_per_stored_vertex()
        );
        println!(
            "bytes_per_stored_light_vertex_memory_efficient {} bytes",
            std::mem::size_of::<weld::transport::photon::CompactVertex>()
        );
    }
    if let Some(one) = one {
        println!("speedup_1_to_{} {:.3} x", threads, one / all);
    }
    if let Some(p) = peak_rss() {
        println!("peak_resident_memory {} bytes", p);
    }
    Ok(())
}
