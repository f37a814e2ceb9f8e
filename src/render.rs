//! The rendering loop: iterations or a time budget, all cores, progress reports, the mean
//! image.

use std::time::Instant;

use rayon::prelude::*;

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
    pub iterations: u64,
    pub seconds: f64,
    /// Estimates dropped over all iterations because they were not finite or had a
    /// negative channel ([`crate::film::admit`]); 0 for a healthy scene. The same for a
    /// seed whatever the thread count.
    pub dropped: u64,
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
}

impl<'s> IterationRenderer<'s> {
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
                let f = match algorithm {
                    Algorithm::EyeLight => eye_light::sample_pixel,
                    _ => path_tracer::sample_pixel,
                };
                pixels
                    .par_chunks_mut(w as usize)
                    // One row a task, so that the threads finish together (rayon's default
                    // leaves of many rows can leave a thread idle at the end).
                    .with_max_len(1)
                    .enumerate()
                    .map(|(y, row)| {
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
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let mut acc = Accumulator::new(w, h);
    let mut renderer = IterationRenderer::default();
    let mut pixels = vec![Rgb::ZERO; w * h];
    let start = Instant::now();
    let mut iteration: u32 = 0;
    let mut dropped = 0u64;
    loop {
        let done = match budget {
            Budget::Iterations(n) => acc.iterations() >= n,
            Budget::Time(t) => acc.iterations() > 0 && start.elapsed().as_secs_f64() >= t,
        };
        if done {
            break;
        }
        dropped += renderer.render(scene, algorithm, settings, iteration, &mut pixels, obs);
        acc.add_iteration(&pixels);
        iteration = iteration.wrapping_add(1);
        progress(&Progress {
            iterations: acc.iterations(),
            seconds: start.elapsed().as_secs_f64(),
            budget,
            dropped,
        });
    }
    Rendered {
        image: acc.image(),
        iterations: acc.iterations(),
        seconds: start.elapsed().as_secs_f64(),
        dropped,
    }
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
