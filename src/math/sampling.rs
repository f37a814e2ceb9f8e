//! Warping functions from the unit square to directions and shapes, with their pdfs.
//!
//! Directions are in a local frame whose `z` axis is the normal. Solid-angle pdfs carry a
//! `_w` suffix, area pdfs `_a`.

use super::{Vec2, Vec3, INV_PI, PI};

/// Cosine-weighted hemisphere sample around +z; returns (direction, pdf_w).
#[inline]
pub fn cos_hemisphere(u: Vec2) -> (Vec3, f32) {
    let term1 = 2.0 * PI * u.x;
    let term2 = (1.0 - u.y).max(0.0).sqrt();
    let z = u.y.sqrt();
    let d = Vec3::new(term1.cos() * term2, term1.sin() * term2, z);
    (d, z * INV_PI)
}

/// Pdf (solid angle) of [`cos_hemisphere`] for a direction with cosine `cos_theta` to +z.
#[inline]
pub fn cos_hemisphere_pdf_w(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * INV_PI
}

/// Sample of the cos^n lobe around +z (not normalised to the hemisphere of a surface).
#[inline]
pub fn power_cos_hemisphere(u: Vec2, n: f32) -> Vec3 {
    let term1 = 2.0 * PI * u.x;
    let term2 = u.y.powf(1.0 / (n + 1.0));
    let term3 = (1.0 - term2 * term2).max(0.0).sqrt();
    Vec3::new(term1.cos() * term3, term1.sin() * term3, term2)
}

/// Pdf (solid angle) of the cos^n lobe for a direction with cosine `cos_theta` to its axis.
#[inline]
pub fn power_cos_hemisphere_pdf_w(cos_theta: f32, n: f32) -> f32 {
    let c = cos_theta.max(0.0);
    (n + 1.0) * c.powf(n) * (0.5 * INV_PI)
}

/// Uniform direction on the unit sphere; returns (direction, pdf_w = 1 / 4 pi).
#[inline]
pub fn uniform_sphere(u: Vec2) -> (Vec3, f32) {
    let phi = 2.0 * PI * u.x;
    let z = 1.0 - 2.0 * u.y;
    let r = (1.0 - z * z).max(0.0).sqrt();
    (
        Vec3::new(r * phi.cos(), r * phi.sin(), z),
        uniform_sphere_pdf_w(),
    )
}

#[inline]
pub fn uniform_sphere_pdf_w() -> f32 {
    0.25 * INV_PI
}

/// Uniform barycentric coordinates (u, v) on a triangle (Osada et al.).
#[inline]
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    let t = u.x.sqrt();
    Vec2::new(1.0 - t, u.y * t)
}

/// Concentric (Shirley-Chiu) mapping to the unit disc.
#[inline]
pub fn concentric_disc(u: Vec2) -> Vec2 {
    let a = 2.0 * u.x - 1.0;
    let b = 2.0 * u.y - 1.0;
    if a == 0.0 && b == 0.0 {
        return Vec2::ZERO;
    }
    let (r, phi) = if a * a > b * b {
        (a, (PI / 4.0) * (b / a))
    } else {
        (b, (PI / 2.0) - (PI / 4.0) * (a / b))
    };
    Vec2::new(r * phi.cos(), r * phi.sin())
}

/// Area pdf of [`concentric_disc`] on the unit disc.
#[inline]
pub fn concentric_disc_pdf_a() -> f32 {
    INV_PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    #[test]
    fn cos_hemisphere_pdf_matches() {
        let mut r = Rng::new(3, 0, 0);
        for _ in 0..100 {
            let (d, pdf) = cos_hemisphere(r.next_vec2());
            assert!((d.length() - 1.0).abs() < 1e-4);
            assert!((pdf - cos_hemisphere_pdf_w(d.z)).abs() < 1e-5);
        }
    }

    #[test]
    fn disc_and_triangle_stay_inside() {
        let mut r = Rng::new(4, 0, 0);
        for _ in 0..1000 {
            assert!(concentric_disc(r.next_vec2()).length() <= 1.0 + 1e-5);
            let b = uniform_triangle(r.next_vec2());
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }
}
