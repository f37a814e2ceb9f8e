//! The only place where tests call the library's render entry points: every test renders
//! through these functions, so that a change of the library's render interface changes
//! this file alone.

use weld::error::Error;
use weld::film::Accumulator;
use weld::math::Rgb;
use weld::render::{no_progress, Budget, Job, Rendered};
use weld::scene::Scene;
use weld::transport::observer::{NoObserver, Observer};
use weld::transport::{Algorithm, Settings};

/// Renders `iterations` iterations from iteration 0 on the current rayon pool.
pub fn render(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iterations: u64,
) -> Rendered {
    render_observed(scene, algorithm, settings, iterations, &NoObserver)
}

/// [`render`] reporting every contribution of every iteration to `obs`.
pub fn render_observed<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iterations: u64,
    obs: &O,
) -> Rendered {
    weld::render::render_observed(
        scene,
        algorithm,
        settings,
        Budget::Iterations(iterations),
        &mut no_progress,
        obs,
    )
}

/// Runs `job` (a range of iterations, sums to continue, a control), without progress
/// reports or an observer.
pub fn render_job(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    job: Job,
) -> Result<Rendered, Error> {
    weld::render::render_job(
        scene,
        algorithm,
        settings,
        job,
        &mut no_progress,
        &NoObserver,
    )
}

/// The sums of the `n` global iterations from `first` on, with the default settings.
pub fn render_range(scene: &Scene, algorithm: Algorithm, first: u64, n: u64) -> Accumulator {
    let job = Job {
        first_iteration: first,
        ..Job::new(Budget::Iterations(n))
    };
    render_job(scene, algorithm, &Settings::default(), job)
        .unwrap()
        .accumulator
}

/// Renders iteration `iteration` alone into `pixels` (overwritten); returns how many
/// estimates were dropped as non-finite or negative.
pub fn render_iteration(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iteration: u32,
    pixels: &mut [Rgb],
) -> u64 {
    render_iteration_observed(scene, algorithm, settings, iteration, pixels, &NoObserver)
}

/// [`render_iteration`] reporting every contribution to `obs`.
pub fn render_iteration_observed<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iteration: u32,
    pixels: &mut [Rgb],
    obs: &O,
) -> u64 {
    weld::render::render_iteration_observed(scene, algorithm, settings, iteration, pixels, obs)
}
