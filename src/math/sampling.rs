//! Warping functions from the unit square to directions and shapes, with their pdfs.
//!
//! Directions are in a local frame whose `z` axis is the normal. Solid-angle pdfs carry a
//! `_w` suffix, area pdfs `_a`.

use super::{Vec2, Vec3, INV_PI, PI};

/// `(sin, cos)` of the angle `2 pi u` (`u` in turns; any finite `u`, periodic), within
/// 1e-7 of the exact values (measured over every 2^-24 step of [0, 1]: 9.8e-8; `f32`'s
/// own `sin`/`cos` of the rounded product `2 pi u` err by up to 4.1e-7). Branch-free
/// octant reduction (exact: `8 u` and its fractional part are exact in `f32`) and short
/// Taylor polynomials on [0, pi/4]; several times cheaper than libm's `sincosf`, which the
/// sampling routines below called twice per direction.
#[inline]
pub fn sin_cos_turns(u: f32) -> (f32, f32) {
    use std::f32::consts::FRAC_PI_4;
    let t = u * 8.0;
    let q = t.floor();
    let r = t - q;
    let octant = (q as i32) & 7;
    let odd = (octant & 1) as u32;
    // The distance to the octant's even boundary (a multiple of pi/2), in [0, pi/4].
    // `1 - r` (odd) or `r` (even) as |odd - r|, the same bits for r in [0, 1): LLVM turns
    // any selection here into a branch, which half the octants mispredicted.
    let a = (odd as f32 - r).abs() * FRAC_PI_4;
    let pick = |m: u32, x: f32, y: f32| f32::from_bits(x.to_bits() & m | y.to_bits() & !m);
    let a2 = a * a;
    // Every coefficient a constant factor: `a2 / 362_880.0` would be a division (LLVM
    // keeps divisions by constants that are not powers of two), 25 cycles of latency.
    let sin_a = a
        * (1.0
            + a2 * (-1.0 / 6.0
                + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0)))));
    let cos_a = 1.0
        + a2 * (-0.5
            + a2 * (1.0 / 24.0
                + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40_320.0 - a2 * (1.0 / 3_628_800.0)))));
    // The angle is k pi/2 + a (even octants) or k pi/2 - a (odd ones).
    let sin_off = f32::from_bits(sin_a.to_bits() ^ (odd << 31));
    let k = (((octant + 1) >> 1) & 3) as u32;
    let swap = 0u32.wrapping_sub(k & 1);
    let (x, y) = (pick(swap, cos_a, sin_off), pick(swap, sin_off, cos_a));
    let sin = f32::from_bits(x.to_bits() ^ ((k >> 1) << 31));
    let cos = f32::from_bits(y.to_bits() ^ (((k ^ (k >> 1)) & 1) << 31));
    (sin, cos)
}

/// Cosine-weighted hemisphere sample around +z; returns (direction, pdf_w).
#[inline]
pub fn cos_hemisphere(u: Vec2) -> (Vec3, f32) {
    let (sin, cos) = sin_cos_turns(u.x);
    let term2 = (1.0 - u.y).max(0.0).sqrt();
    let z = u.y.sqrt();
    let d = Vec3::new(cos * term2, sin * term2, z);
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
    let (sin, cos) = sin_cos_turns(u.x);
    let term2 = u.y.powf(1.0 / (n + 1.0));
    let term3 = (1.0 - term2 * term2).max(0.0).sqrt();
    Vec3::new(cos * term3, sin * term3, term2)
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
    let (sin, cos) = sin_cos_turns(u.x);
    let z = 1.0 - 2.0 * u.y;
    let r = (1.0 - z * z).max(0.0).sqrt();
    (Vec3::new(r * cos, r * sin, z), uniform_sphere_pdf_w())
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

    #[test]
    fn sin_cos_turns_is_accurate() {
        // Every 2^-20 step of [0, 1], the octant boundaries and a few periods away.
        let check = |u: f32| {
            let (s, c) = sin_cos_turns(u);
            let a = 2.0 * std::f64::consts::PI * f64::from(u);
            let e = (f64::from(s) - a.sin())
                .abs()
                .max((f64::from(c) - a.cos()).abs());
            assert!(
                e < 1.5e-7,
                "u {u}: ({s}, {c}) vs ({}, {}), error {e:e}",
                a.sin(),
                a.cos()
            );
        };
        let n = 1u32 << 20;
        for i in 0..=n {
            check(i as f32 / n as f32);
        }
        for k in -16..=16 {
            let b = k as f32 / 8.0;
            for u in [b, next_after(b, 1.0), next_after(b, -1.0)] {
                check(u);
            }
        }
        for u in [-0.3f32, -1.75, 2.125, 3.6] {
            check(u);
        }
    }

    /// The float next to `x` towards the sign of `dir`.
    fn next_after(x: f32, dir: f32) -> f32 {
        if x == 0.0 {
            return f32::from_bits(1).copysign(dir);
        }
        let up = (dir > 0.0) == (x > 0.0);
        f32::from_bits(if up { x.to_bits() + 1 } else { x.to_bits() - 1 })
    }
}
