//! The homogeneous medium: constant coefficients, sampled and evaluated in closed form.
//!
//! Free-flight sampling is chromatic in Mitsuba 3's way: a colour channel c is chosen
//! uniformly and a distance drawn from sigma_t[c] exp(-sigma_t[c] t); the estimator
//! divides by the pdf averaged over the channels (one-sample MIS over the channels,
//! the balance heuristic), so
//!
//!   p_stop(t) = (1/3) sum_c sigma_t[c] exp(-sigma_t[c] t)      (scattering at t),
//!   p_pass(t) = (1/3) sum_c exp(-sigma_t[c] t)                 (no event before t),
//!
//! and the weights are T(t) / p_stop(t) and T(t) / p_pass(t) per channel. These are
//! exactly the densities [`super::DistancePdf`] gives the MIS weights.

use crate::error::{Error, Result};
use crate::math::rng::Rng;
use crate::math::{max_channel, Rgb};

use super::{Flight, Phase};

/// Coefficients in inverse scene units, after Mitsuba's `scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homogeneous {
    pub sigma_t: Rgb,
    pub albedo: Rgb,
    pub phase: Phase,
}

impl Homogeneous {
    /// Checks the coefficients: finite, sigma_t >= 0, albedo in [0, 1].
    pub fn new(sigma_t: Rgb, albedo: Rgb, phase: Phase) -> Result<Homogeneous> {
        let bad = |c: Rgb| !(c.is_finite() && c.min_element() >= 0.0);
        if bad(sigma_t) {
            return Err(Error::scene(format!(
                "medium: sigma_t must be finite and non-negative (got {sigma_t})"
            )));
        }
        if bad(albedo) || albedo.max_element() > 1.0 {
            return Err(Error::scene(format!(
                "medium: albedo must lie in [0, 1] (got {albedo})"
            )));
        }
        if let Phase::HenyeyGreenstein { g } = phase {
            if !(g.abs() < 1.0) {
                return Err(Error::scene(format!(
                    "phase hg: g must lie in (-1, 1) (got {g})"
                )));
            }
        }
        Ok(Homogeneous {
            sigma_t,
            albedo,
            phase,
        })
    }

    pub fn sigma_s(&self) -> Rgb {
        self.sigma_t * self.albedo
    }

    /// Whether light can scatter in it (otherwise it only absorbs: walks pass through
    /// with the transmittance, and no medium vertex exists).
    pub fn scatters(&self) -> bool {
        max_channel(self.sigma_s()) > 0.0
    }

    pub fn transmittance(&self, t: f32) -> Rgb {
        (-self.sigma_t * t).exp()
    }

    /// Samples a free flight up to `t_max` (the next surface; infinite where none).
    pub fn sample_flight(&self, t_max: f32, rng: &mut Rng) -> Flight {
        let u_channel = rng.next_f32();
        let u = rng.next_f32();
        if !self.scatters() {
            return Flight::pass(t_max, self.transmittance(t_max));
        }
        let c = ((u_channel * 3.0) as usize).min(2);
        let sigma = self.sigma_t[c];
        let t = if sigma > 0.0 {
            -(1.0 - u).ln() / sigma
        } else {
            f32::INFINITY
        };
        if t < t_max {
            let tr = self.transmittance(t);
            let pdf = (self.sigma_t * tr).element_sum() / 3.0;
            Flight::scatter(t, tr * (1.0 / pdf), self.sigma_s(), self.continuation())
        } else {
            let tr = self.transmittance(t_max);
            let pdf = tr.element_sum() / 3.0;
            Flight::pass(t_max, tr * (1.0 / pdf))
        }
    }

    /// SmallVCM-style roulette at a vertex of this medium: the largest channel of the
    /// albedo.
    pub fn continuation(&self) -> f32 {
        max_channel(self.albedo).min(1.0)
    }
}
