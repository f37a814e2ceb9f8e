//! Tracking along a ray through a grid medium: the tentative collisions against the
//! majorant, spectral tracking (free flight) and ratio tracking (transmittance) on them,
//! and the closed-form flight of a constant sigma_t. The estimators and their weights
//! are derived in the parent module's documentation.

use crate::math::rng::Rng;
use crate::math::{max_channel, Rgb, Vec3};

use super::field::Field;
use super::majorant::{clip, MajorantKind};
use super::{beer_lambert, Flight, GridMedium};

/// Most tentative collisions of one call (a guard against hostile majorants).
pub const MAX_STEPS: u32 = 1_000_000;

/// Ratio tracking plays Russian roulette once every channel is below this.
const ROULETTE_BELOW: f32 = 0.1;

/// How a run of tentative collisions ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Track {
    /// Past the end of the span.
    Passed,
    /// The collision callback stopped it.
    Stopped,
    /// [`MAX_STEPS`] collisions were reached.
    Capped,
}

impl GridMedium {
    /// Draws the tentative collisions along `origin + t dir`, t in [0, t_end], clipped to
    /// the `sigma_t` grid's world box, against the majorant of [`GridMedium::majorant_kind`],
    /// and calls `collide(t, mu, rng)` at each (mu: the bound there); `collide` returns
    /// false to stop.
    pub(super) fn track(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_end: f32,
        rng: &mut Rng,
        mut collide: impl FnMut(f32, f32, &mut Rng) -> bool,
    ) -> Track {
        let Field::Grid {
            to_unit,
            world_min,
            world_max,
            ..
        } = &self.sigma_t
        else {
            return Track::Passed;
        };
        let Some((t0, t1)) = clip(origin, dir, *world_min, *world_max, 0.0, t_end) else {
            return Track::Passed;
        };
        let (mut steps, mut end) = (0u32, Track::Passed);
        // Exponential steps of rate `mu` over [a, b]; false once the run has ended.
        let mut run = |a: f32, b: f32, mu: f32| -> bool {
            if !(mu > 0.0) {
                return true;
            }
            let mut t = a;
            loop {
                t -= (1.0 - rng.next_f32()).ln() / mu;
                if !(t < b) {
                    return true;
                }
                steps += 1;
                if steps > MAX_STEPS {
                    end = Track::Capped;
                    return false;
                }
                if !collide(t, mu, rng) {
                    end = Track::Stopped;
                    return false;
                }
            }
        };
        match (self.kind, &self.grid) {
            (MajorantKind::Grid, Some(grid)) => {
                let (o, d) = (
                    to_unit.transform_point3(origin),
                    to_unit.transform_vector3(dir),
                );
                match clip(o, d, Vec3::ZERO, Vec3::ONE, t0, t1) {
                    None => {
                        run(t0, t1, self.global);
                    }
                    Some((u0, u1)) => {
                        let _ = (u0 <= t0 || run(t0, u0, self.global))
                            && grid.walk(o, d, u0, u1, &mut run)
                            && (u1 >= t1 || run(u1, t1, self.global));
                    }
                }
            }
            _ => {
                run(t0, t1, self.global);
            }
        }
        end
    }

    /// sigma_t inside the grid's box (after `scale`).
    #[inline]
    fn sigma_inside(&self, p: Vec3) -> Rgb {
        self.sigma_t.eval(p) * self.scale
    }

    /// Free flight by spectral tracking (a grid `sigma_t` that scatters).
    pub(super) fn spectral_tracking(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        rng: &mut Rng,
    ) -> Flight {
        let mut weight = Rgb::ONE;
        let mut hit = None;
        let end = self.track(origin, dir, t_max, rng, |t, mu, rng| {
            let sigma = self.sigma_inside(origin + dir * t);
            let avg = sigma.element_sum() / 3.0;
            // Real with P_r = avg / mu; a null collision has avg < mu.
            if rng.next_f32() < avg / mu {
                hit = Some((t, sigma, avg));
                return false;
            }
            weight *= (Rgb::splat(mu) - sigma).max(Rgb::ZERO) / (mu - avg);
            true
        });
        match (end, hit) {
            (Track::Stopped, Some((t, sigma, avg))) => {
                let albedo = self.albedo.eval(origin + dir * t);
                Flight::scatter(
                    t,
                    weight / avg,
                    albedo * sigma,
                    max_channel(albedo).min(1.0),
                )
            }
            (Track::Capped, _) => Flight::pass(t_max, Rgb::ZERO),
            _ => Flight::pass(t_max, weight),
        }
    }

    /// Transmittance by ratio tracking (a grid `sigma_t`).
    pub(super) fn ratio_tracking(&self, origin: Vec3, dir: Vec3, t: f32, rng: &mut Rng) -> Rgb {
        let mut tr = Rgb::ONE;
        self.track(origin, dir, t, rng, |s, mu, rng| {
            let sigma = self.sigma_inside(origin + dir * s);
            tr *= (Rgb::splat(mu) - sigma).max(Rgb::ZERO) / mu;
            let q = max_channel(tr);
            if q < ROULETTE_BELOW {
                if !(rng.next_f32() < q) {
                    tr = Rgb::ZERO;
                    return false;
                }
                tr /= q;
            }
            true
        });
        tr
    }

    /// Free flight through a constant `sigma` (after `scale`) with a varying albedo: the
    /// homogeneous medium's chromatic sampling ([`super::super::Homogeneous`]).
    pub(super) fn constant_flight(
        &self,
        sigma: Rgb,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        rng: &mut Rng,
    ) -> Flight {
        let u_channel = rng.next_f32();
        let u = rng.next_f32();
        let c = ((u_channel * 3.0) as usize).min(2);
        let t = if sigma[c] > 0.0 {
            -(1.0 - u).ln() / sigma[c]
        } else {
            f32::INFINITY
        };
        if t < t_max {
            let tr = beer_lambert(sigma, t);
            let pdf = (sigma * tr).element_sum() / 3.0;
            let albedo = self.albedo.eval(origin + dir * t);
            let weight = if pdf > 0.0 { tr / pdf } else { Rgb::ZERO };
            Flight::scatter(t, weight, albedo * sigma, max_channel(albedo).min(1.0))
        } else {
            let tr = beer_lambert(sigma, t_max);
            let pdf = tr.element_sum() / 3.0;
            let weight = if pdf > 0.0 { tr / pdf } else { Rgb::ZERO };
            Flight::pass(t_max, weight)
        }
    }
}
