//! `weld bench`: throughput figures, one per line as `name value unit`.
//!
//! Method: one warm-up iteration, then three timed runs of `-i` iterations each; the
//! median run gives the rates. Event counts (rays, sub-paths, stored vertices, merge
//! candidates) come from one more run through a counting observer and are turned into
//! rates with the median time. The speed-up from one thread to all is the ratio of the
//! median times.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use crate::cli::options::BenchArgs;
use weld::error::{Error, Result};
use weld::render::Budget;
use weld::request::{Hooks, Options, RenderRequest};
use weld::scene::Scene;
use weld::transport::observer::{Contribution, Event, Observer};
use weld::transport::{Algorithm, VcmMix};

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
            Event::MergeCandidates { examined, .. } => (&self.candidates, examined as u64),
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
    request: &RenderRequest,
    iterations: u64,
    threads: usize,
) -> Result<(f64, Option<f64>)> {
    let run = |threads: usize, n: u64| -> Result<f64> {
        let mut r = request.clone().with_budget(Budget::Iterations(n));
        r.threads = Some(threads);
        Ok(r.run(scene, Hooks::default())?.seconds)
    };
    run(threads, 1)?;
    if threads > 1 {
        run(1, 1)?;
    }
    let (mut t_all, mut t_one) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        t_all.push(run(threads, iterations)?);
        if threads > 1 {
            t_one.push(run(1, iterations)?);
        }
    }
    let median = |mut t: Vec<f64>| {
        t.sort_by(f64::total_cmp);
        t.get(1).copied()
    };
    let all_s = median(t_all).unwrap_or(f64::NAN);
    Ok((all_s, median(t_one)))
}

/// The options of a bench: the scene, `-i` (default 8), the threads, and `extra`.
fn bench_options(a: &BenchArgs, extra: &[(&str, &str)]) -> Result<Options> {
    let mut o = Options::new();
    o.set("scene", a.scene.as_deref().unwrap_or("smallvcm-0"))?;
    o.set("iterations", a.iterations.as_deref().unwrap_or("8"))?;
    if let Some(t) = &a.threads {
        o.set("threads", t)?;
    }
    for (name, v) in extra {
        o.set(name, v)?;
    }
    Ok(o)
}

/// `weld bench --efficiency`: relMSE against the reference, seconds, and their product
/// (the efficiency figure: lower is better) for each algorithm of `-a`, at `-i`
/// iterations, with the scene's default settings (a scene file's path length, light
/// sampler, roulette and radius rule) unless `--light-sampler` or `--rr` say otherwise.
fn efficiency(a: &BenchArgs, reference: &std::path::Path) -> Result<()> {
    let algorithms = a
        .algorithm
        .as_deref()
        .unwrap_or("pt")
        .split(',')
        .map(Algorithm::parse)
        .collect::<Result<Vec<_>>>()?;
    let reference = weld::image_io::read_image(reference)?;
    let resolution = format!("{}x{}", reference.width, reference.height);
    let mut extra = vec![("resolution", resolution.as_str())];
    if let Some(name) = a.light_sampler.as_deref() {
        extra.push(("light-sampler", name));
    }
    if let Some(name) = a.rr.as_deref() {
        extra.push(("rr", name));
    }
    let mut options = bench_options(a, &extra)?;
    if let Some(t) = a.time.as_deref() {
        options.iterations = None;
        options.set("time", t)?;
    }
    let request = RenderRequest::new(&options)?;
    let scene = request.load_scene()?;
    println!("scene {} -", scene.name);
    println!("threads {} -", request.threads.unwrap_or(1));
    println!("light_sampler {} -", request.settings.light_sampler.name());
    println!("rr {} -", request.settings.roulette.name());
    // Each algorithm, `vcm` with both mixes where `--mix` asks.
    let mut runs: Vec<(String, RenderRequest)> = Vec::new();
    for algorithm in algorithms {
        let mut r = RenderRequest {
            algorithm,
            ..request.clone()
        };
        if a.mix && algorithm == Algorithm::Vcm {
            for mix in [VcmMix::Full, VcmMix::Adaptive] {
                r.settings.vcm_mix = mix;
                runs.push((format!("vcm-{}", mix.name()), r.clone()));
            }
        } else {
            runs.push((algorithm.name().to_string(), r));
        }
    }
    for (name, request) in runs {
        let r = request.run(&scene, Hooks::default())?;
        let e = weld::image_io::rel_mse(&r.image, &reference)?;
        let mix = r
            .mix
            .as_ref()
            .map(|p| format!(" ({})", p.describe()))
            .unwrap_or_default();
        println!(
            "efficiency {name} relmse {:.6} seconds {:.3} relmse_x_seconds {:.6} iterations {}{mix}",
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
    let mut extra = vec![("resolution", a.resolution.as_deref().unwrap_or("512x512"))];
    if let Some(name) = a.algorithm.as_deref() {
        extra.push(("algorithm", name));
    }
    let request = RenderRequest::new(&bench_options(a, &extra)?)?;
    let algorithm = request.algorithm;
    let iterations = match request.budget {
        Budget::Iterations(n) => n,
        Budget::Time(_) => 8,
    };
    let threads = request.threads.unwrap_or(1);
    let (width, height) = (request.camera.width, request.camera.height);
    let t0 = Instant::now();
    let scene = request.load_scene()?;
    let build_s = t0.elapsed().as_secs_f64();
    if a.rays {
        return pool(threads)?.install(|| crate::ray_bench::run(&scene, threads));
    }

    let (all, one) = median_seconds(&scene, &request, iterations, threads)?;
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
        let hooks = Hooks {
            observer: &counter,
            control: Default::default(),
            progress: None,
        };
        request.run(&scene, hooks)?;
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
            std::mem::size_of::<weld::transport::vcm::CompactVertex>()
        );
        println!(
            "bytes_per_stored_light_vertex_memory_efficient_media {} bytes",
            std::mem::size_of::<weld::transport::vcm::CompactMediaVertex>()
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
