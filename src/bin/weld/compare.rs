//! `weld compare`: one scene rendered by several algorithms for the same time, as an HTML
//! page (`DIR/index.html`) with the images, false-colour relative-error maps against a
//! reference, and a log-log plot of relMSE against time (`DIR/relmse.svg`).
//!
//! The curves are sampled during the render at powers of two of the iterations: the
//! render runs in ranges 0..1, 1..2, 2..4, 4..8, ..., each continuing the sums of the one
//! before ([`RenderRequest::accumulator`]), so the image after each range is the accumulator's
//! image at iteration 2^k, the same as an uninterrupted render's. The last point is where
//! the time ran out. Without `--reference` the reference is the run's most converged image
//! (the lowest mean relative standard error), which the page and stderr say.

use std::path::PathBuf;
use std::time::Instant;

use weld::error::{quote, Error, Result};
use weld::film::Accumulator;
use weld::image_io::{read_image, rel_mse, Image};
use weld::render::{Budget, Control, Progress};
use weld::request::{Hooks, RenderRequest};
use weld::scene::Scene;
use weld::transport::observer::NoObserver;
use weld::transport::Algorithm;

use crate::cli::options::{parse_float, CompareArgs, RenderArgs};
use crate::pages::compare::{write_page, ReferenceSource, Run};
use crate::text::count;

/// One point of a convergence curve: the image `seconds` into the render (after a power
/// of two of the iterations, or at its end).
pub struct Point {
    pub seconds: f64,
    pub image: Image,
}

/// A render sampled at powers of two of the iterations.
pub struct Sampled {
    pub points: Vec<Point>,
    pub accumulator: Accumulator,
    pub seconds: f64,
}

impl Sampled {
    /// The final image.
    pub fn image(&self) -> Image {
        self.accumulator.image()
    }
}

/// Renders `request` to `budget`, keeping the image at every power of two of the
/// iterations and at the end ([`Point`]).
pub fn sample_curve(scene: &Scene, request: &RenderRequest, budget: Budget) -> Result<Sampled> {
    let start = Instant::now();
    let mut points = Vec::new();
    let mut accumulator: Option<Accumulator> = None;
    let mut target = 1u64;
    loop {
        let control = Control::new();
        let stop = control.clone();
        let limit = match budget {
            Budget::Iterations(n) => target.min(n),
            Budget::Time(_) => target,
        };
        // A time budget ends the range in progress once the time is spent.
        let mut progress = |_: &Progress| {
            if let Budget::Time(t) = budget {
                if start.elapsed().as_secs_f64() >= t {
                    stop.request_stop();
                }
            }
        };
        let mut range = request.clone().with_budget(Budget::Iterations(limit));
        range.accumulator = accumulator.take();
        let hooks = Hooks {
            control,
            progress: Some(&mut progress),
            observer: &NoObserver,
        };
        let r = range.run(scene, hooks)?;
        let seconds = start.elapsed().as_secs_f64();
        points.push(Point {
            seconds,
            image: r.image,
        });
        let done = r.interrupted
            || match budget {
                Budget::Iterations(n) => r.iterations >= n,
                Budget::Time(t) => seconds >= t,
            };
        accumulator = Some(r.accumulator);
        if done {
            break;
        }
        target = target.saturating_mul(2);
    }
    let accumulator = accumulator.ok_or_else(|| Error::usage("compare: nothing was rendered"))?;
    Ok(Sampled {
        points,
        accumulator,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// One algorithm's curve of (seconds, relMSE) against a reference (points with a relMSE of
/// 0, the reference itself, are left out: a log scale cannot show them).
pub fn rel_mse_curve(s: &Sampled, reference: &Image) -> Result<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    for p in &s.points {
        let e = rel_mse(&p.image, reference)?;
        if e > 0.0 && e.is_finite() {
            out.push((p.seconds.max(1e-6), e));
        }
    }
    Ok(out)
}

/// The most converged run (lowest mean relative standard error; the most iterations when
/// none can be estimated).
pub fn most_converged(runs: &[(Algorithm, Sampled)]) -> Option<usize> {
    let key = |s: &Sampled| {
        weld::aov::mean_relative_standard_error(&s.accumulator).unwrap_or(f64::INFINITY)
    };
    (0..runs.len()).min_by(|&a, &b| {
        key(&runs[a].1).total_cmp(&key(&runs[b].1)).then(
            runs[b]
                .1
                .accumulator
                .iterations()
                .cmp(&runs[a].1.accumulator.iterations()),
        )
    })
}

/// Parses `-a pt,bpt,vcm`.
fn parse_algorithms(list: &str) -> Result<Vec<Algorithm>> {
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim) {
        let a = Algorithm::parse(name)?;
        if out.contains(&a) {
            return Err(Error::usage(format!(
                "-a: '{}' is given twice",
                quote(name)
            )));
        }
        out.push(a);
    }
    Ok(out)
}

pub fn run(a: &CompareArgs) -> Result<()> {
    let algorithms = parse_algorithms(a.algorithms.as_deref().unwrap_or("pt,bpt,vcm"))?;
    let seconds = match &a.time {
        Some(t) => parse_float("-t", t, 0.0, 1e9, true)?,
        None => 10.0,
    };
    let dir = a.output.clone().unwrap_or_else(|| PathBuf::from("compare"));
    if dir.exists() && !dir.is_dir() {
        return Err(Error::io(&dir, "-o: not a directory"));
    }
    let base = RenderArgs {
        scene: a.scene.clone(),
        resolution: a.resolution.clone(),
        threads: a.threads.clone(),
        ..RenderArgs::default()
    };
    let jobs = algorithms
        .iter()
        .map(|alg| {
            RenderArgs {
                algorithm: Some(alg.name().to_string()),
                ..base.clone()
            }
            .options()
            .and_then(|o| RenderRequest::new(&o))
        })
        .collect::<Result<Vec<_>>>()?;
    let first = &jobs[0];
    let scene = first.load_scene()?;
    let reference_file = match &a.reference {
        Some(p) => {
            let img = read_image(p)?;
            if (img.width, img.height)
                != (first.camera.width as usize, first.camera.height as usize)
            {
                return Err(Error::image(
                    p,
                    format!(
                        "the reference is {}x{}, the renders {}x{}",
                        img.width, img.height, first.camera.width, first.camera.height
                    ),
                ));
            }
            Some(img)
        }
        None => None,
    };
    // The page's files are checked before any render: none may be an input (the
    // reference, the scene's files) nor a node Weld does not write.
    if dir.is_dir() {
        for file in crate::pages::compare::page_files(&algorithms) {
            let path = dir.join(file);
            weld::fs::check_writable(&path)?;
            weld::fs::check_not_input(&path)?;
        }
    }
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut runs = Vec::new();
    for job in &jobs {
        let s = sample_curve(&scene, job, Budget::Time(seconds))?;
        eprintln!(
            "{}: {} in {:.2} s",
            job.algorithm.name(),
            count(s.accumulator.iterations(), "iteration"),
            s.seconds
        );
        runs.push((job.algorithm, s));
    }
    let (reference, source) = match reference_file {
        Some(img) => (
            img,
            ReferenceSource::File(a.reference.clone().unwrap_or_default()),
        ),
        None => {
            let i = most_converged(&runs).ok_or_else(|| Error::usage("-a: no algorithm"))?;
            eprintln!(
                "compare: no --reference: the reference is the most converged image of the run ({}); errors are relative to it",
                runs[i].0.name()
            );
            (runs[i].1.image(), ReferenceSource::MostConverged(runs[i].0))
        }
    };
    let title = format!(
        "{} {}x{}, {seconds} s each",
        scene.name, scene.camera.width, scene.camera.height
    );
    let pages = runs
        .iter()
        .map(|(algorithm, s)| {
            Ok(Run {
                algorithm: *algorithm,
                image: s.image(),
                iterations: s.accumulator.iterations(),
                seconds: s.seconds,
                mrse: weld::aov::mean_relative_standard_error(&s.accumulator),
                curve: rel_mse_curve(s, &reference)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let index = write_page(&dir, &title, &pages, &reference, &source)?;
    eprintln!("comparison written to {}", index.display());
    Ok(())
}
