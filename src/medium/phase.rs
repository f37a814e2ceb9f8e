//! Phase functions: the angular part of scattering at a medium vertex.
//!
//! Directions follow the walks' convention: `fix` points from the vertex back along the
//! direction the walk arrived from (towards the previous vertex), `gen` is the generated
//! direction. The scattering angle theta is the one between the propagation direction
//! (`-fix`) and `gen`, so cos(theta) = -fix . gen. Both phase functions here are
//! symmetric in the two directions (reciprocal), so forward and reverse pdfs are equal.

use crate::math::{Frame, Vec2, Vec3, PI};

/// 1 / (4 pi): the isotropic phase function.
const INV_FOUR_PI: f32 = 0.25 * std::f32::consts::FRAC_1_PI;

/// A phase function (Mitsuba 3's `isotropic` and `hg`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    Isotropic,
    /// Henyey-Greenstein with mean cosine `g` in (-1, 1): g > 0 scatters forwards.
    HenyeyGreenstein {
        g: f32,
    },
}

impl Phase {
    /// The phase function's value for the pair, which is also the pdf of sampling `gen`
    /// given `fix` (both phase functions are sampled exactly).
    #[inline]
    pub fn eval(self, fix: Vec3, gen: Vec3) -> f32 {
        match self {
            Phase::Isotropic => INV_FOUR_PI,
            Phase::HenyeyGreenstein { g } => hg(g, -fix.dot(gen)),
        }
    }

    /// Samples `gen` given `fix`; returns it with its pdf (= the value).
    #[inline]
    pub fn sample(self, fix: Vec3, u: Vec2) -> (Vec3, f32) {
        match self {
            Phase::Isotropic => {
                let (dir, _) = crate::math::sampling::uniform_sphere(u);
                (dir, INV_FOUR_PI)
            }
            Phase::HenyeyGreenstein { g } => {
                // Inversion of the HG cdf in cos(theta) (pbrt-v4's form, theta measured
                // from the propagation direction).
                let cos = if g.abs() < 1e-3 {
                    1.0 - 2.0 * u.x
                } else {
                    let s = (1.0 - g * g) / (1.0 + g - 2.0 * g * u.x);
                    ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
                };
                let sin = (1.0 - cos * cos).max(0.0).sqrt();
                let phi = 2.0 * PI * u.y;
                let frame = Frame::from_z(-fix);
                let local = Vec3::new(sin * phi.cos(), sin * phi.sin(), cos);
                let gen = frame.to_world(local).normalize();
                (gen, hg(g, cos))
            }
        }
    }

    /// The mean cosine (0 for isotropic).
    pub fn mean_cosine(self) -> f32 {
        match self {
            Phase::Isotropic => 0.0,
            Phase::HenyeyGreenstein { g } => g,
        }
    }
}

/// The Henyey-Greenstein phase function at cos(theta) = `cos`.
#[inline]
fn hg(g: f32, cos: f32) -> f32 {
    let denom = 1.0 + g * g - 2.0 * g * cos;
    INV_FOUR_PI * (1.0 - g * g) / (denom * denom.max(1e-12).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    /// Integrates the phase function over the sphere (stratified): 1 for both kinds.
    fn integral(p: Phase) -> f64 {
        let fix = Vec3::new(0.3, -0.4, 0.866).normalize();
        let n = 400;
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let (d, pdf) = crate::math::sampling::uniform_sphere(u);
                sum += p.eval(fix, d) as f64 / pdf as f64;
            }
        }
        sum / (n * n) as f64
    }

    #[test]
    fn phase_functions_integrate_to_one() {
        for p in [
            Phase::Isotropic,
            Phase::HenyeyGreenstein { g: 0.3 },
            Phase::HenyeyGreenstein { g: -0.6 },
        ] {
            let i = integral(p);
            assert!((i - 1.0).abs() < 2e-3, "{p:?}: {i}");
        }
    }

    /// Sampled directions' mean cosine with the propagation direction is g, and the
    /// returned pdf is the value; a sampler for -g fails the mean.
    #[test]
    fn hg_sampling_matches_its_value() {
        let fix = Vec3::new(0.0, 0.6, -0.8);
        for g in [0.7f32, -0.4, 0.0005] {
            let p = Phase::HenyeyGreenstein { g };
            let mut rng = Rng::new(5, 6, 7);
            let n = 200_000;
            let mut mean = 0.0f64;
            for _ in 0..n {
                let (d, pdf) = p.sample(fix, rng.next_vec2());
                assert!((pdf - p.eval(fix, d)).abs() <= 1e-4 * pdf.max(1.0));
                assert!((d.length() - 1.0).abs() < 1e-4);
                mean += -fix.dot(d) as f64;
            }
            mean /= n as f64;
            let sigma = (1.0f64 / 3.0 / n as f64).sqrt();
            assert!((mean - g as f64).abs() < 5.0 * sigma, "g {g}: mean {mean}");
            assert!(g.abs() < 0.01 || (mean + g as f64).abs() > 5.0 * sigma);
        }
    }

    #[test]
    fn reciprocal() {
        let a = Vec3::new(0.2, 0.3, 0.9).normalize();
        let b = Vec3::new(-0.5, 0.1, 0.4).normalize();
        let p = Phase::HenyeyGreenstein { g: 0.5 };
        assert!((p.eval(a, b) - p.eval(-b, -a)).abs() < 1e-6);
    }
}
