//! The rendering loop under [`crate::request::RenderRequest::run`]: iterations or a time
//! budget, progress reports, the mean image; and [`IterationRenderer`], one iteration of
//! any algorithm (what the statistical tests and the oracle sample from).

use std::time::Instant;

use rayon::prelude::*;

pub use crate::control::Control;
use crate::error::{Error, Result};
use crate::film::{admit_filtered, Accumulator};
use crate::image_io::Image;
use crate::math::Rgb;
use crate::scene::Scene;
use crate::transport::mix::MixChoice;
use crate::transport::observer::Observer;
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
    /// Camera samples of this job: pixels times the iterations it rendered (what
    /// [`Rendered::check_dropped`] measures `dropped` against).
    pub samples: u64,
    /// The sums the image is the mean of: a checkpoint's content, or a part to merge.
    pub accumulator: Accumulator,
    /// The global index of the first iteration this render did not do.
    pub next_iteration: u64,
    /// Whether a [`Control`] stopped the render before its budget was spent.
    pub interrupted: bool,
    /// The adaptive mix's plan the render followed, if it had one
    /// ([`crate::transport::mix`]); its pilot's time is in `seconds`.
    pub mix: Option<std::sync::Arc<crate::transport::MixPlan>>,
}

/// Most estimates a render may drop ([`Rendered::dropped`]), as a fraction of its camera
/// samples ([`Rendered::samples`]), before its image is refused as meaningless.
pub const MAX_DROPPED_FRACTION: f64 = 0.5;

impl Rendered {
    /// `Ok` unless the image is made of dropped estimates: every estimate of the render
    /// was dropped (the image is black and something was dropped), or more than
    /// [`MAX_DROPPED_FRACTION`] of its camera samples' worth. Clients call it before
    /// writing or returning the image, so that a scene whose estimates are all non-finite
    /// or negative is an error, not a black image; a partial drop under the fraction is
    /// only counted ([`Rendered::dropped`]).
    ///
    /// # Errors
    /// [`Error::Scene`] saying how many estimates were dropped.
    pub fn check_dropped(&self) -> Result<()> {
        if self.dropped == 0 || self.samples == 0 {
            return Ok(());
        }
        let black = self.image.data.iter().all(|p| *p == Rgb::ZERO);
        let fraction = self.dropped as f64 / self.samples as f64;
        if black {
            return Err(Error::scene(format!(
                "the image is black and {} estimates were dropped as non-finite or negative ({} camera samples): the scene gives no valid estimate, no image written",
                self.dropped, self.samples
            )));
        }
        if fraction > MAX_DROPPED_FRACTION {
            return Err(Error::scene(format!(
                "{} estimates were dropped as non-finite or negative, {:.0} % of the {} camera samples (at most {:.0} % are allowed): no image written",
                self.dropped,
                (100.0 * fraction).min(1e6),
                self.samples,
                100.0 * MAX_DROPPED_FRACTION
            )));
        }
        Ok(())
    }
}

/// The loop's part of a request: where its iterations start, what it continues, when it
/// stops.
#[derive(Clone, Debug)]
pub(crate) struct Job {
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
        // The adaptive mix may render `vcm`'s iterations by path tracing.
        let samples = match (algorithm, settings.mix_plan.as_deref()) {
            (Algorithm::Vcm, Some(plan)) => match plan.choice {
                MixChoice::PathTracing { samples } => Some(samples),
                MixChoice::Vcm => None,
            },
            _ => None,
        };
        if let Some(samples) = samples {
            return self.path_traced_iteration(scene, settings, iteration, samples, pixels);
        }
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

impl<'s> IterationRenderer<'s> {
    /// An iteration of `samples` path-traced samples per pixel (their mean): sample k of
    /// iteration i is the path tracer's sample of index i * samples + k, so iterations
    /// never share random numbers.
    fn path_traced_iteration(
        &mut self,
        scene: &'s Scene,
        settings: &'s Settings,
        iteration: u32,
        samples: u32,
        pixels: &mut [Rgb],
    ) -> u64 {
        let is_for = |t: &path_tracer::PathTracer| t.is_for(scene, settings);
        if !self.path_tracer.as_ref().is_some_and(is_for) {
            self.path_tracer = Some(path_tracer::PathTracer::new(scene, settings));
        }
        let Some(tracer) = self.path_tracer.as_ref() else {
            return 0;
        };
        let w = scene.camera.width as usize;
        let negative_lobes = scene.camera.filter.has_negative_lobes();
        let scale = 1.0 / samples as f32;
        pixels
            .par_chunks_mut(w)
            .with_max_len(1)
            .enumerate()
            .map(|(y, row)| {
                if self.control.abandon_requested() {
                    return 0;
                }
                let mut dropped = 0;
                for (x, px) in row.iter_mut().enumerate() {
                    let mut sum = Rgb::ZERO;
                    for k in 0..samples {
                        let index = iteration.wrapping_mul(samples).wrapping_add(k);
                        let estimate = tracer.sample_pixel(settings, index, x as u32, y as u32);
                        sum += admit_filtered(estimate, negative_lobes, &mut dropped);
                    }
                    *px = sum * scale;
                }
                dropped
            })
            .sum()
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

/// Runs `job`: global iterations from `job.first_iteration` on, added to its accumulator,
/// until the budget is spent or `job.control` asks to stop. An iteration abandoned at a
/// request is not added (the image holds whole iterations only). After every finished
/// iteration, `sums` is handed the accumulator and the global index of the next
/// iteration, then `progress` is called with the iterations in the accumulator. `sums` is what a
/// checkpoint stores, and where per-iteration passes of other channels (the AOVs of
/// [`crate::aov`]) add their sums, so that every channel holds the same iterations. The
/// accumulator is borrowed for the call only; a checkpoint that writes in the background
/// clones it.
///
/// For the memory-efficient VCM, a job that starts at iteration i > 0 rebuilds the light
/// vertices iteration i merges with by re-tracing iteration i - 1's light pass (the
/// restart rule of [`crate::transport::vcm::VcmRenderer`]), so that any split of a render
/// into jobs gives the image of the whole, bit for bit.
pub(crate) fn run_loop<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    job: Job,
    progress: &mut dyn FnMut(&Progress),
    obs: &O,
    sums: &mut dyn FnMut(&mut Accumulator, u64),
) -> Result<Rendered> {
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
        samples: (w * h) as u64 * rendered_here,
        accumulator: acc,
        next_iteration: next,
        interrupted,
        mix: settings.mix_plan.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rendered(pixel: Rgb, dropped: u64, samples: u64) -> Rendered {
        let mut acc = Accumulator::new(2, 1);
        acc.add_iteration(&[pixel, Rgb::ZERO]);
        Rendered {
            image: acc.image(),
            iterations: 1,
            seconds: 0.0,
            dropped,
            samples,
            accumulator: acc,
            next_iteration: 1,
            interrupted: false,
            mix: None,
        }
    }

    /// A black image of dropped estimates, or more drops than the fraction allows, is an
    /// error; a partial drop and a healthy render are not.
    #[test]
    fn renders_made_of_dropped_estimates_are_errors() {
        assert!(rendered(Rgb::ZERO, 0, 2).check_dropped().is_ok());
        assert!(rendered(Rgb::ONE, 1, 2).check_dropped().is_ok());
        let e = rendered(Rgb::ZERO, 1, 2).check_dropped().unwrap_err();
        assert!(
            e.to_string()
                .contains("the image is black and 1 estimates were dropped"),
            "{e}"
        );
        let e = rendered(Rgb::ONE, 3, 4).check_dropped().unwrap_err();
        assert!(e.to_string().contains("75 %"), "{e}");
        // Nothing rendered (an interruption before the first iteration): nothing to judge.
        assert!(rendered(Rgb::ZERO, 1, 0).check_dropped().is_ok());
    }
}
