//! The rendering loop: iterations or a time budget, all cores, progress reports, the mean
//! image.

use std::time::Instant;

use rayon::prelude::*;

pub use crate::control::Control;
use crate::error::Error;
use crate::film::{admit_filtered, Accumulator};
use crate::image_io::Image;
use crate::math::Rgb;
use crate::scene::Scene;
use crate::transport::observer::{NoObserver, Observer};
use crate::transport::{eye_light, path_tracer, vcm, Algorithm, Settings};

/// When to stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    Iterations(u64),
    /// Wall-clock seconds; at least one iteration is always rendered.
    Time(f64),
}

/// What a render produced.
pub struct Rendered {
    pub image: Image,
    /// Iterations in the image (with those of a resumed accumulator).
    pub iterations: u64,
    pub seconds: f64,
    /// Estimates dropped over all iterations because they were not finite or had a
    /// negative channel ([`crate::film::admit`]); 0 for a healthy scene. The same for a
    /// seed whatever the thread count. (Those of this job only.)
    pub dropped: u64,
    /// The sums the image is the mean of: a checkpoint's content, or a part to merge.
    pub accumulator: Accumulator,
    /// The global index of the first iteration this render did not do.
    pub next_iteration: u64,
    /// Whether a [`Control`] stopped the render before its budget was spent.
    pub interrupted: bool,
}

/// A render as the library runs it: where its iterations start, what it continues, when
/// it stops.
#[derive(Clone, Debug)]
pub struct Job {
    /// When to stop. With [`Budget::Iterations`] the count includes the iterations of a
    /// resumed `accumulator`; a time budget counts this job's seconds.
    pub budget: Budget,
    /// The global index of the first iteration: random streams and the radius schedule
    /// depend only on it, so disjoint ranges rendered anywhere add up to the whole.
    pub first_iteration: u64,
    /// Sums to continue (a resumed render); `None` starts from zero.
    pub accumulator: Option<Accumulator>,
    /// Stop requests from outside ([`Control`]); the default never stops.
    pub control: Control,
}

impl Job {
    /// A job of `budget` from iteration 0, from zero, never stopped from outside.
    pub fn new(budget: Budget) -> Job {
        Job {
            budget,
            first_iteration: 0,
            accumulator: None,
            control: Control::default(),
        }
    }
}

/// Renders one iteration (one estimate per pixel) into `pixels`; returns how many
/// estimates were dropped as non-finite or negative ([`crate::film::admit`]).
pub fn render_iteration(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iteration: u32,
    pixels: &mut [Rgb],
) -> u64 {
    render_iteration_observed(scene, algorithm, settings, iteration, pixels, &NoObserver)
}

/// [`render_iteration`] reporting every contribution of the VCM-family algorithms (lt ppm
/// bpm bpt vcm) to `obs`; the unidirectional previews (el, pt) report nothing. `pixels`
/// is the same as without an observer.
pub fn render_iteration_observed<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iteration: u32,
    pixels: &mut [Rgb],
    obs: &O,
) -> u64 {
    IterationRenderer::default().render(scene, algorithm, settings, iteration, pixels, obs)
}

/// Renders iterations one after the other, keeping what an iteration hands to the next
/// (the memory-efficient VCM merges with the previous iteration's light vertices).
#[derive(Default)]
pub struct IterationRenderer<'s> {
    vcm: vcm::VcmRenderer<'s>,
    /// The path tracer, built at the render's first path-traced iteration.
    path_tracer: Option<path_tracer::PathTracer<'s>>,
    control: Control,
}

impl<'s> IterationRenderer<'s> {
    /// A renderer that stops tracing an iteration when `control` asks to abandon it (the
    /// iteration's image is then incomplete; see [`Control`]).
    pub fn with_control(control: Control) -> IterationRenderer<'s> {
        let mut vcm = vcm::VcmRenderer::default();
        vcm.set_control(control.clone());
        IterationRenderer {
            vcm,
            path_tracer: None,
            control,
        }
    }

    /// Renders iteration `iteration` into `pixels` (overwritten); returns how many
    /// estimates were dropped as non-finite or negative ([`crate::film::admit`]).
    pub fn render<O: Observer>(
        &mut self,
        scene: &'s Scene,
        algorithm: Algorithm,
        settings: &'s Settings,
        iteration: u32,
        pixels: &mut [Rgb],
        obs: &O,
    ) -> u64 {
        let w = scene.camera.width;
        match algorithm {
            Algorithm::EyeLight | Algorithm::PathTracing => {
                let pt = algorithm == Algorithm::PathTracing;
                let is_for = |t: &path_tracer::PathTracer| t.is_for(scene, settings);
                if pt && !self.path_tracer.as_ref().is_some_and(is_for) {
                    self.path_tracer = Some(path_tracer::PathTracer::new(scene, settings));
                }
                let tracer = self.path_tracer.as_ref().filter(|_| pt);
                let f = |scene, settings, iteration, x, y| match tracer {
                    Some(t) => t.sample_pixel(settings, iteration, x, y),
                    None => eye_light::sample_pixel(scene, settings, iteration, x, y),
                };
                pixels
                    .par_chunks_mut(w as usize)
                    // One row a task, so that the threads finish together (rayon's default
                    // leaves of many rows can leave a thread idle at the end).
                    .with_max_len(1)
                    .enumerate()
                    .map(|(y, row)| {
                        if self.control.abandon_requested() {
                            return 0;
                        }
                        let negative_lobes = scene.camera.filter.has_negative_lobes();
                        let mut dropped = 0;
                        for (x, px) in row.iter_mut().enumerate() {
                            let estimate = f(scene, settings, iteration, x as u32, y as u32);
                            *px = admit_filtered(estimate, negative_lobes, &mut dropped);
                        }
                        dropped
                    })
                    .sum()
            }
            Algorithm::LightTracing
            | Algorithm::Ppm
            | Algorithm::Bpm
            | Algorithm::Bpt
            | Algorithm::Vcm => self
                .vcm
                .render_iteration(scene, algorithm, settings, iteration, pixels, obs),
        }
    }
}

/// How far a render has come: handed to the progress callback after every iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Iterations finished so far.
    pub iterations: u64,
    /// Wall-clock seconds since the render started.
    pub seconds: f64,
    /// The budget the render runs to.
    pub budget: Budget,
    /// Estimates dropped so far as non-finite or negative ([`Rendered::dropped`]).
    pub dropped: u64,
}

/// A progress callback that ignores what it is told.
pub fn no_progress(_: &Progress) {}

/// Renders until the budget is spent, calling `progress` after every iteration (the
/// command line draws its progress bar from it). Runs on the current rayon pool.
pub fn render(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    budget: Budget,
    progress: &mut dyn FnMut(&Progress),
) -> Rendered {
    render_observed(scene, algorithm, settings, budget, progress, &NoObserver)
}

/// [`render`] reporting every contribution of every iteration to `obs` (see
/// [`render_iteration_observed`]). The image is the same as without an observer; the
/// observer sees each iteration's contributions as added to that iteration's pixels,
/// before the mean over [`Rendered::iterations`].
pub fn render_observed<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    budget: Budget,
    progress: &mut dyn FnMut(&Progress),
    obs: &O,
) -> Rendered {
    render_job(scene, algorithm, settings, Job::new(budget), progress, obs)
        .expect("a fresh accumulator fits the image")
}

/// Runs `job`: global iterations from `job.first_iteration` on, added to its accumulator,
/// until the budget is spent or `job.control` asks to stop. An iteration abandoned at a
/// request is not added (the image holds whole iterations only). `progress` is called
/// after every finished iteration, with the iterations in the accumulator.
pub fn render_job<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    job: Job,
    progress: &mut dyn FnMut(&Progress),
    obs: &O,
) -> Result<Rendered, Error> {
    render_job_with_sums(
        scene,
        algorithm,
        settings,
        job,
        progress,
        obs,
        &mut |_, _| {},
    )
}

/// [`render_job`] that also hands `sums` the accumulator and the global index of the next
/// iteration after every finished iteration (before `progress`): what a checkpoint
/// stores, and where per-iteration passes of other channels (the AOVs of
/// [`crate::aov`]) add their sums, so that every channel holds the same iterations. The
/// accumulator is borrowed for the call only; a checkpoint that writes in the background
/// clones it.
///
/// For the memory-efficient VCM, a job that starts at iteration i > 0 rebuilds the light
/// vertices iteration i merges with by re-tracing iteration i - 1's light pass (the
/// restart rule of [`crate::transport::vcm::VcmRenderer`]), so that any split of a render
/// into jobs gives the image of the whole, bit for bit.
pub fn render_job_with_sums<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    job: Job,
    progress: &mut dyn FnMut(&Progress),
    obs: &O,
    sums: &mut dyn FnMut(&mut Accumulator, u64),
) -> Result<Rendered, Error> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let mut acc = match job.accumulator {
        Some(a) if (a.width, a.height) != (w, h) => {
            return Err(Error::usage(format!(
                "the sums to continue are {} x {} pixels, the image {w} x {h}",
                a.width, a.height
            )))
        }
        Some(a) => a,
        None => Accumulator::new(w, h),
    };
    let control = job.control;
    let budget = job.budget;
    let mut renderer = IterationRenderer::with_control(control.clone());
    let mut pixels = vec![Rgb::ZERO; w * h];
    let start = Instant::now();
    let mut next = job.first_iteration;
    let mut dropped = 0u64;
    let mut rendered_here = 0u64;
    let mut interrupted = false;
    loop {
        let done = match budget {
            Budget::Iterations(n) => acc.iterations() >= n,
            Budget::Time(t) => rendered_here > 0 && start.elapsed().as_secs_f64() >= t,
        };
        if done {
            break;
        }
        if control.stop_requested() {
            interrupted = true;
            break;
        }
        // The streams take the index modulo 2^32 (as they always have).
        let d = renderer.render(scene, algorithm, settings, next as u32, &mut pixels, obs);
        if control.abandon_requested() {
            interrupted = true;
            break;
        }
        dropped += d;
        acc.add_iteration(&pixels);
        next += 1;
        rendered_here += 1;
        sums(&mut acc, next);
        progress(&Progress {
            iterations: acc.iterations(),
            seconds: start.elapsed().as_secs_f64(),
            budget,
            dropped,
        });
    }
    Ok(Rendered {
        image: acc.image(),
        iterations: acc.iterations(),
        seconds: start.elapsed().as_secs_f64(),
        dropped,
        accumulator: acc,
        next_iteration: next,
        interrupted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Projection;
    use crate::scene::{CameraSettings, SceneSpec};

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

    fn job(budget: u64, first: u64, acc: Option<Accumulator>) -> Job {
        Job {
            first_iteration: first,
            accumulator: acc,
            ..Job::new(Budget::Iterations(budget))
        }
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
            let run = |job| render_job(&scene, a, &settings, job, &mut no_progress, &NoObserver);
            let whole = run(job(4, 0, None)).unwrap();
            assert_eq!((whole.iterations, whole.next_iteration), (4, 4));
            assert!(!whole.interrupted);
            // Resumed: 0..2, then on to 4 from its sums. (The memory-efficient variant
            // rebuilds iteration 1's light vertices by its restart rule.)
            let first = run(job(2, 0, None)).unwrap();
            assert_eq!(first.next_iteration, 2);
            let resumed = run(job(4, 2, Some(first.accumulator.clone()))).unwrap();
            assert_eq!(resumed.image, whole.image, "{a:?}: resumed");
            // Merged: 2..4 alone, added to 0..2.
            let second = run(job(2, 2, None)).unwrap();
            let mut merged = first.accumulator.clone();
            merged.merge(&second.accumulator).unwrap();
            assert_eq!(merged.image(), whole.image, "{a:?}: merged");
            assert_eq!(merged.iterations(), 4);
        }
        let wrong = Accumulator::new(3, 3);
        let r = render_job(
            &scene,
            Algorithm::PathTracing,
            &Settings::default(),
            job(2, 0, Some(wrong)),
            &mut no_progress,
            &NoObserver,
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
                let r = render_job(
                    &scene,
                    a,
                    &Settings::default(),
                    Job {
                        control,
                        ..Job::new(Budget::Iterations(100))
                    },
                    &mut |p| {
                        if p.iterations == 3 {
                            if abandon {
                                c.request_abandon()
                            } else {
                                c.request_stop()
                            }
                        }
                    },
                    &NoObserver,
                )
                .unwrap();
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
        let r = render_job(
            &scene,
            Algorithm::Vcm,
            &Settings::default(),
            Job {
                control,
                ..Job::new(Budget::Iterations(1_000_000))
            },
            &mut no_progress,
            &NoObserver,
        )
        .unwrap();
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
}
