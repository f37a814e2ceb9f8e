//! What the light tests share: a scene sphere, the test triangles and statistics.

use super::{Light, SceneSphere};
use crate::math::{Rgb, Vec3};

pub(super) const L_CEILING: f32 = 25.033_298;

pub(super) fn sphere() -> SceneSphere {
    SceneSphere {
        center: Vec3::new(0.01, 0.02, 0.0),
        radius: 1.8,
    }
}

/// The spec's ceiling light triangle (l0, l5, l4); it emits downwards.
pub(super) fn ceiling_tri() -> [Vec3; 3] {
    [
        Vec3::new(-0.25, 0.25, 1.26002),
        Vec3::new(0.25, -0.25, 1.26002),
        Vec3::new(-0.25, -0.25, 1.26002),
    ]
}

/// A tilted triangle with a generic normal (about (0.02, -0.66, 0.82)).
pub(super) fn tilted_tri() -> [Vec3; 3] {
    [
        Vec3::new(0.2, -0.3, 0.5),
        Vec3::new(1.1, 0.1, 0.8),
        Vec3::new(0.4, 0.7, 1.3),
    ]
}

pub(super) fn area_light(t: &[Vec3; 3], radiance: Rgb) -> Light {
    Light::area(t[0], t[1], t[2], radiance)
}

pub(super) fn tri_area(t: &[Vec3; 3]) -> f32 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
}

pub(super) fn tri_normal(t: &[Vec3; 3]) -> Vec3 {
    (t[1] - t[0]).cross(t[2] - t[0]).normalize()
}

/// Mean and standard error of a sample.
pub(super) fn mean_and_sigma(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

pub(super) fn rel_close(a: f32, b: f32, rel: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}
