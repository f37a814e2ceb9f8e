//! `weld bench`: throughput figures, one per line as `name value unit`.

use std::time::Instant;

use crate::cli::options::{parse_count, parse_resolution, parse_threads, BenchArgs};
use crate::error::{Error, Result};
use crate::render::{render, Budget};
use crate::scene::{CameraSettings, SceneSpec};
use crate::transport::{Algorithm, Settings};

/// Peak resident memory of this process in bytes (Linux `VmHWM`), if known.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

pub fn run(a: &BenchArgs) -> Result<()> {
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
        projection: crate::camera::Projection::Perspective,
    };
    let t0 = Instant::now();
    let scene = spec.build(cam)?;
    let build_s = t0.elapsed().as_secs_f64();
    let settings = Settings::default();
    let time_with = |n: usize| -> Result<f64> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Error::usage(format!("cannot start {n} threads: {e}")))?;
        // warm-up iteration, then the measured run
        pool.install(|| render(&scene, algorithm, &settings, Budget::Iterations(1), false));
        let r = pool.install(|| {
            render(
                &scene,
                algorithm,
                &settings,
                Budget::Iterations(iterations),
                false,
            )
        });
        Ok(r.seconds)
    };
    let all = time_with(threads)?;
    let its = iterations as f64 / all;
    let pixels = (width * height) as f64;
    println!("scene {} -", scene.name);
    println!("algorithm {} -", algorithm.name());
    println!("resolution {}x{} -", width, height);
    println!("threads {} -", threads);
    println!("primitives {} count", scene.primitives.len());
    println!("scene_build {:.4} s", build_s);
    println!("iterations_per_second {:.4} it/s", its);
    println!("seconds_per_iteration {:.4} s", 1.0 / its);
    println!("camera_paths_per_second {:.0} paths/s", its * pixels);
    if !matches!(algorithm, Algorithm::EyeLight | Algorithm::PathTracing) {
        println!("light_paths_per_second {:.0} paths/s", its * pixels);
    }
    if threads > 1 {
        let one = time_with(1)?;
        println!("speedup_1_to_{} {:.3} x", threads, one / all);
    }
    if let Some(p) = peak_rss() {
        println!("peak_resident_memory {} bytes", p);
    }
    Ok(())
}
