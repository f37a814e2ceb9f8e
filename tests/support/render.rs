//! The only place where tests call the library's render entry point
//! ([`RenderRequest::run`]) and its per-iteration building block ([`IterationRenderer`]):
//! every test renders through these functions, so that a change of the library's render
//! interface changes this file alone.

use weld::film::Accumulator;
use weld::math::Rgb;
use weld::render::{Budget, IterationRenderer, Rendered};
use weld::request::{Hooks, RenderRequest};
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
    let request = RenderRequest::of(algorithm, settings.clone(), Budget::Iterations(iterations));
    let hooks = Hooks {
        observer: obs,
        control: Default::default(),
        progress: None,
    };
    request
        .run(scene, hooks)
        .expect("a healthy request renders")
}

/// The sums of the `n` global iterations from `first` on, with the default settings.
pub fn render_range(scene: &Scene, algorithm: Algorithm, first: u64, n: u64) -> Accumulator {
    RenderRequest::of(algorithm, Settings::default(), Budget::Iterations(n))
        .starting_at(first)
        .run(scene, Hooks::default())
        .expect("a healthy request renders")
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
    IterationRenderer::default().render(scene, algorithm, settings, iteration, pixels, obs)
}
