//! Participating media: what a walk meets between two surfaces.
//!
//! - [`Phase`]: phase functions (`isotropic`, `hg`);
//! - [`Homogeneous`]: constant coefficients, in closed form;
//! - [`grid`]: heterogeneous media on Mitsuba `gridvolume` grids (`.vol` files), tracked
//!   against a majorant;
//! - [`Medium`]: the closed set of media, with the three operations the walks need:
//!   [`Medium::sample_flight`] (free-flight distance sampling), [`Medium::transmittance`]
//!   (an unbiased estimate of the transmittance of a segment) and [`Medium::mis_sigma`]
//!   (the deterministic extinction the MIS weights use for its distance pdfs).
//!
//! # Conventions
//! A medium vertex scatters with f = sigma_s(x) p(fix, gen), playing the BSDF's part (no
//! cosine: volume measure). A walk arriving at one carries the factor T(t) / p_stop(t)
//! (without sigma_s), and T(t) / p_pass(t) when it reaches the surface at t: see
//! [`Flight`]. The MIS weights use distance pdfs of the form of the homogeneous medium's
//! with the extinction [`Medium::mis_sigma`]: exact for homogeneous media; for
//! heterogeneous media a deterministic stand-in, which keeps the weights a partition of
//! unity (every technique evaluates the same function of the path) and the estimators
//! unbiased (they divide by what they sampled); see `transport::mis`, "Media".

pub mod grid;
mod homogeneous;
mod phase;

pub use homogeneous::Homogeneous;
pub use phase::Phase;

use crate::math::rng::Rng;
use crate::math::{Rgb, Vec3};

/// More boundaries than this on one segment end it (a hostile scene of many nested
/// boundaries costs bounded time; the walk ends there, as at a black surface).
pub const MAX_CROSSINGS: u32 = 256;

/// A medium of the scene, referred to by its index in `Scene::media`.
#[derive(Clone, Debug)]
pub enum Medium {
    Homogeneous(Homogeneous),
    Grid(Box<grid::GridMedium>),
}

/// The outcome of free-flight sampling along a ray.
#[derive(Clone, Copy, Debug)]
pub struct Flight {
    /// Distance travelled: to the scattering point, or `t_max`.
    pub t: f32,
    /// The factor of the walk's throughput: T / p_stop at a scattering point, T / p_pass
    /// on reaching `t_max` (per channel; an unbiased estimate of these where the medium
    /// is tracked).
    pub weight: Rgb,
    /// `Some` when the walk scatters in the medium at `t`.
    pub scatter: Option<MediumPoint>,
}

/// What a medium vertex needs of its medium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MediumPoint {
    /// The scattering coefficient at the point.
    pub sigma_s: Rgb,
    /// SmallVCM-style roulette: the largest channel of the albedo at the point (at most 1).
    pub continuation: f32,
}

impl Flight {
    pub fn pass(t: f32, weight: Rgb) -> Flight {
        Flight {
            t,
            weight,
            scatter: None,
        }
    }

    pub fn scatter(t: f32, weight: Rgb, sigma_s: Rgb, continuation: f32) -> Flight {
        Flight {
            t,
            weight,
            scatter: Some(MediumPoint {
                sigma_s,
                continuation,
            }),
        }
    }
}

impl Medium {
    pub fn phase(&self) -> Phase {
        match self {
            Medium::Homogeneous(h) => h.phase,
            Medium::Grid(g) => g.phase(),
        }
    }

    /// Whether a walk can scatter in the medium. One that cannot only absorbs: walks
    /// pass with the transmittance and [`Medium::mis_sigma`] is zero.
    pub fn scatters(&self) -> bool {
        match self {
            Medium::Homogeneous(h) => h.scatters(),
            Medium::Grid(g) => g.scatters(),
        }
    }

    /// Samples a free flight from `origin` along unit `dir`, at most `t_max` far.
    #[inline]
    pub fn sample_flight(&self, origin: Vec3, dir: Vec3, t_max: f32, rng: &mut Rng) -> Flight {
        match self {
            Medium::Homogeneous(h) => h.sample_flight(t_max, rng),
            Medium::Grid(g) => g.sample_flight(origin, dir, t_max, rng),
        }
    }

    /// The transmittance from `origin` along unit `dir` over `t` (exact, or an unbiased
    /// estimate by ratio tracking).
    #[inline]
    pub fn transmittance(&self, origin: Vec3, dir: Vec3, t: f32, rng: &mut Rng) -> Rgb {
        match self {
            Medium::Homogeneous(h) => h.transmittance(t),
            Medium::Grid(g) => g.transmittance(origin, dir, t, rng),
        }
    }

    /// The extinction of the distance pdfs in the MIS weights (0 where the medium does not
    /// scatter).
    #[inline]
    pub fn mis_sigma(&self) -> Rgb {
        if !self.scatters() {
            return Rgb::ZERO;
        }
        match self {
            Medium::Homogeneous(h) => h.sigma_t,
            Medium::Grid(g) => g.mis_sigma(),
        }
    }
}

/// The MIS weights' distance pdfs for a run of length `t` in a medium of extinction
/// `sigma` (from [`Medium::mis_sigma`]): the homogeneous medium's channel-averaged
/// densities.
#[derive(Clone, Copy, Debug)]
pub struct DistancePdf;

impl DistancePdf {
    /// The density of stopping at `t`, (1/3) sum_c sigma_c exp(-sigma_c t).
    #[inline]
    pub fn stop(sigma: Rgb, t: f32) -> f32 {
        (sigma * (-sigma * t).exp()).element_sum() / 3.0
    }

    /// The probability of passing `t` without an event, (1/3) sum_c exp(-sigma_c t).
    #[inline]
    pub fn pass(sigma: Rgb, t: f32) -> f32 {
        if sigma == Rgb::ZERO {
            return 1.0;
        }
        (-sigma * t).exp().element_sum() / 3.0
    }
}

/// Which media a surface separates: a shape's Mitsuba `interior` and `exterior`
/// (`None`: vacuum). A surface without one keeps the walk's medium on both sides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Transition {
    pub interior: Option<u32>,
    pub exterior: Option<u32>,
}

impl Transition {
    /// The medium a ray leaving the surface along `dir` is in, for the surface's
    /// geometric normal `n` (Mitsuba's `target_medium`).
    #[inline]
    pub fn towards(&self, dir: Vec3, n: Vec3) -> Option<u32> {
        if dir.dot(n) > 0.0 {
            self.exterior
        } else {
            self.interior
        }
    }
}

/// The media of a scene: the media themselves, the transitions of its surfaces (per
/// material: the loader gives each combination of BSDF and media its own material) and
/// the camera's medium.
#[derive(Clone, Debug, Default)]
pub struct SceneMedia {
    pub media: Vec<Medium>,
    /// Indexed by material; empty, or as long as the scene's materials.
    pub transitions: Vec<Option<Transition>>,
    /// The sensor's medium (Mitsuba's `medium` of the sensor).
    pub camera: Option<u32>,
    /// The medium of points outside every medium transition: the camera's where the
    /// camera is outside them too, vacuum otherwise (set by `Scene::with_media`).
    pub ambient: Option<u32>,
    /// Per light: the transition of its emitting shape, where that shape separates media
    /// (set by `Scene::with_media`; a light sub-path starts on the side it emits to).
    pub lights: Vec<Option<Transition>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The homogeneous medium's sampler draws distances with the pdf `DistancePdf` states:
    /// the weights average to the transmittance integrals.
    #[test]
    fn homogeneous_flight_is_unbiased() {
        let sigma_t = Rgb::new(0.5, 1.0, 2.0);
        let albedo = Rgb::new(0.9, 0.5, 0.2);
        let h = Homogeneous::new(sigma_t, albedo, Phase::Isotropic).unwrap();
        let m = Medium::Homogeneous(h);
        let t_max = 1.3;
        let mut rng = Rng::new(1, 2, 3);
        let n = 400_000;
        // E[weight * sigma_s over scatter events] = integral_0^t_max T sigma_s dt
        // = albedo (1 - T(t_max)); E[weight over passes] = T(t_max).
        let (mut scat, mut pass) = (Rgb::ZERO, Rgb::ZERO);
        for _ in 0..n {
            let f = m.sample_flight(Vec3::ZERO, Vec3::X, t_max, &mut rng);
            match f.scatter {
                Some(p) => {
                    scat += f.weight * p.sigma_s;
                    assert!((DistancePdf::stop(sigma_t, f.t) > 0.0) && f.t < t_max);
                }
                None => pass += f.weight,
            }
        }
        let tr = h.transmittance(t_max);
        let want_scat = albedo * (Rgb::ONE - tr);
        for c in 0..3 {
            let s = scat[c] / n as f32;
            let p = pass[c] / n as f32;
            assert!(
                (s - want_scat[c]).abs() < 0.01 * want_scat[c] + 2e-3,
                "{c} {s}"
            );
            assert!((p - tr[c]).abs() < 0.01 * tr[c] + 2e-3, "{c} {p}");
        }
    }

    #[test]
    fn distance_pdf_integrates_to_one() {
        let sigma = Rgb::new(0.3, 1.0, 3.0);
        let (t_max, n) = (4.0f32, 100_000);
        let dt = t_max / n as f32;
        let stop: f32 = (0..n)
            .map(|i| DistancePdf::stop(sigma, (i as f32 + 0.5) * dt) * dt)
            .sum();
        let total = stop + DistancePdf::pass(sigma, t_max);
        assert!((total - 1.0).abs() < 1e-3, "{total}");
    }

    #[test]
    fn absorbing_media_pass_with_the_transmittance() {
        let h = Homogeneous::new(Rgb::splat(2.0), Rgb::ZERO, Phase::Isotropic).unwrap();
        let m = Medium::Homogeneous(h);
        let mut rng = Rng::new(1, 2, 3);
        let f = m.sample_flight(Vec3::ZERO, Vec3::X, 0.5, &mut rng);
        assert!(f.scatter.is_none());
        assert!((f.weight.x - (-1.0f32).exp()).abs() < 1e-6);
        assert_eq!(m.mis_sigma(), Rgb::ZERO);
    }

    #[test]
    fn bad_coefficients_are_refused() {
        let p = Phase::Isotropic;
        assert!(Homogeneous::new(Rgb::splat(-1.0), Rgb::ONE, p).is_err());
        assert!(Homogeneous::new(Rgb::splat(f32::NAN), Rgb::ONE, p).is_err());
        assert!(Homogeneous::new(Rgb::ONE, Rgb::splat(1.5), p).is_err());
        assert!(Homogeneous::new(Rgb::ONE, Rgb::ONE, Phase::HenyeyGreenstein { g: 1.0 }).is_err());
    }
}
