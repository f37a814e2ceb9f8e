//! Eye light: a fast preview that shades each visible point by |cos| between the eye ray
//! and the geometric normal.

use crate::math::rng::Rng;
use crate::math::{Rgb, Vec2};
use crate::scene::Scene;

use super::{streams, Settings};

/// One jittered sample for pixel `(x, y)`.
pub fn sample_pixel(scene: &Scene, settings: &Settings, iteration: u32, x: u32, y: u32) -> Rgb {
    let cam = &scene.camera;
    let index = (y * cam.width + x) as u64;
    let mut rng = Rng::new(settings.seed ^ streams::CAMERA, iteration as u64, index);
    let raster = Vec2::new(x as f32, y as f32) + rng.next_vec2();
    let ray = cam.generate_ray(raster);
    match scene.intersect(&ray) {
        Some(hit) => Rgb::splat(hit.point.normal.dot(-ray.dir).abs()),
        None => Rgb::ZERO,
    }
}
