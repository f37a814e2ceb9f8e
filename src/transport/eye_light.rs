//! Eye light: a fast preview that shades each visible point by |cos| between the eye ray
//! and the geometric normal.

use crate::math::rng::Rng;
use crate::math::Rgb;
use crate::scene::Scene;

use super::{streams, Settings};

/// One sample for pixel `(x, y)`, its position drawn from the camera's reconstruction
/// filter.
pub fn sample_pixel(scene: &Scene, settings: &Settings, iteration: u32, x: u32, y: u32) -> Rgb {
    let cam = &scene.camera;
    let index = (y * cam.width + x) as u64;
    let mut rng = Rng::new(settings.seed ^ streams::CAMERA, iteration as u64, index);
    let (raster, filter_weight) = cam.filter.sample_raster(x, y, rng.next_vec2());
    let ray = cam.sample_ray(raster, || rng.next_vec2());
    match scene.intersect(&ray) {
        Some(hit) => Rgb::splat(hit.point.normal.dot(-ray.dir).abs()) * filter_weight,
        None => Rgb::ZERO,
    }
}
