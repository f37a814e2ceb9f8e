//! Heterogeneous media on grids: Mitsuba 3's `heterogeneous` medium with `gridvolume`
//! (binary `.vol`, [`vol_file`]) or constant volumes for `sigma_t` and `albedo`, looked
//! up as Mitsuba does ([`field`]: trilinear, clamped, voxel centres at (i + 0.5) / n),
//! tracked against a majorant ([`majorant`]: one global bound, or a coarse grid walked
//! along the ray).
//!
//! sigma_t(x) = `scale` * the `sigma_t` volume at x; sigma_s(x) = albedo(x) sigma_t(x),
//! per channel. The medium is bounded by its `sigma_t` grid's world box (Mitsuba's
//! `intersect_aabb`): outside it sigma_t is zero. A constant `sigma_t` fills all space
//! here and is sampled in closed form like [`super::Homogeneous`]. Mitsuba bounds even
//! that by the volume's box (a `constvolume`'s `to_world` applied to the unit cube,
//! [0, 1]^3 by default): a loader that wants that bound places [`GridVolume::constant`]
//! with the `constvolume`'s `to_world` instead.
//!
//! # Free flight: spectral tracking
//! Let mu be a bound of every channel of sigma_t along the ray (the majorant, one number
//! per piece of the ray). Tentative collisions form a Poisson process of rate mu. With
//! sigma_n,c = mu - sigma_t,c >= 0 the null part, the radiance arriving at the origin
//! from a segment of length s obeys, per channel c,
//!
//!   L_c = int_0^s mu e^{-mu t} [ (sigma_t,c(x_t) / mu) S_c(x_t)
//!                               + (sigma_n,c(x_t) / mu) L_c(x_t) ] dt + e^{-mu s} L_c(s),
//!
//! where S_c is what a real collision contributes. At each tentative collision the walk
//! takes it as real with a probability shared by the channels,
//!
//!   P_r(x) = avg_c sigma_t,c(x) / mu,
//!
//! and as null otherwise. Dividing each branch's factor by its probability gives the
//! weights
//!
//!   real: (sigma_t,c / mu) / P_r = sigma_t,c(x) / avg_c sigma_t,c(x),
//!   null: (sigma_n,c / mu) / (1 - P_r) = (mu - sigma_t,c(x)) / (mu - avg_c sigma_t,c(x)),
//!
//! and reaching s (probability e^{-mu s}, factor e^{-mu s}) weighs 1. A real collision
//! scatters: S_c = albedo_c(x) (in-scattered radiance), so its full factor is
//! sigma_s,c(x) / avg sigma_t(x) times the null weights before it. The walk's vertex
//! multiplies sigma_s,c(x) in itself (the convention of [`super::Flight`]), so the
//! flight's weight is
//!
//!   scatter at t: prod(null weights before t) / avg_c sigma_t,c(x_t)   (T / p_stop),
//!   pass:         prod(null weights)                                    (T / p_pass),
//!
//! unbiased estimates of T_c(t) / p_stop(t) and T_c(s) / p_pass(s) in the sense that
//! their expectations integrate like the homogeneous medium's closed forms (the tests
//! check this against an analytic ramp). The null weights of the three channels lie in
//! [0, 3] and sum to 3 (mu bounds every channel), so they average 1 at every collision;
//! for grey media they are all 1 and this is delta tracking. With a majorant per piece the
//! process restarts at each piece's start (the exponential is memoryless).
//!
//! # Transmittance: ratio tracking
//! T_c(s) = E[prod over tentative collisions of (1 - sigma_t,c(x) / mu)], with unbiased
//! Russian roulette once every channel falls below 0.1.
//!
//! # Bounded work
//! The expected number of tentative collisions is mu times the length. A call stops
//! after [`MAX_STEPS`]: ratio tracking returns the product so far, free flight passes
//! with weight zero. Weights that are not finite come out as zero.
//!
//! # MIS
//! [`GridMedium::mis_sigma`] is the mean of sigma_t over the grid's voxels (per
//! channel), or the constant: a deterministic stand-in for the distance pdfs
//! ([`super::DistancePdf`]).

pub mod field;
pub mod majorant;
mod tracking;
pub mod vol_file;

#[cfg(test)]
mod tests;

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::math::rng::Rng;
use crate::math::{max_channel, Rgb, Vec3};

use super::{Flight, Phase};
use field::Field;
use majorant::MajorantGrid;
pub use majorant::MajorantKind;
pub use tracking::MAX_STEPS;

/// A voxel grid as Mitsuba's `.vol` file holds it: `channels` (1 or 3) floats per voxel,
/// x fastest, and the bounding box the file states. Its `Debug` form (which the state
/// files' scene fingerprint hashes) shows the voxels as a 64-bit hash of their bits, not
/// one by one: a large grid would otherwise cost seconds and megabytes per fingerprint.
#[derive(Clone)]
pub struct GridVolume {
    pub resolution: [u32; 3],
    pub channels: u32,
    pub data: Vec<f32>,
    pub bbox_min: Vec3,
    pub bbox_max: Vec3,
}

impl std::fmt::Debug for GridVolume {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // FNV-1a over the voxels' bits: a function of every value, in order.
        let hash = self.data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
            (h ^ u64::from(v.to_bits())).wrapping_mul(0x0000_0100_0000_01b3)
        });
        f.debug_struct("GridVolume")
            .field("resolution", &self.resolution)
            .field("channels", &self.channels)
            .field("data_hash", &format_args!("{hash:016x}"))
            .field("bbox_min", &self.bbox_min)
            .field("bbox_max", &self.bbox_max)
            .finish()
    }
}

/// A volume: a constant, or a grid placed in the world.
#[derive(Clone, Debug)]
pub enum Volume {
    Constant(Rgb),
    Grid {
        grid: Arc<GridVolume>,
        /// World to the grid's unit cube [0, 1]^3 (the inverse of Mitsuba's `to_world`
        /// composed with the file's bounding box, as Mitsuba places it), row-major 4x4:
        /// see [`Volume::placed`].
        to_unit: [[f64; 4]; 4],
    },
}

/// A heterogeneous medium: sigma_t(x) = scale * sigma_t volume, albedo(x) from its volume.
#[derive(Clone, Debug)]
pub struct GridMedium {
    phase: Phase,
    /// The `sigma_t` volume, before `scale`.
    sigma_t: Field,
    albedo: Field,
    scale: f32,
    /// `scale` times a constant `sigma_t` (sampled in closed form).
    constant_sigma: Option<Rgb>,
    /// The global bound of every channel of sigma_t.
    global: f32,
    grid: Option<Arc<MajorantGrid>>,
    kind: MajorantKind,
    mean_sigma: Rgb,
    scatters: bool,
}

impl GridMedium {
    /// Checks the volumes (finite, non-negative; albedo at most 1) and builds the
    /// majorant.
    ///
    /// # Errors
    /// [`Error::Scene`] saying which parameter is wrong.
    pub fn new(sigma_t: Volume, albedo: Volume, scale: f32, phase: Phase) -> Result<GridMedium> {
        let bad =
            |what: &str, e: String| Error::scene(format!("heterogeneous medium: {what}: {e}"));
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(bad(
                "scale",
                format!(
                    "{} must be finite and non-negative",
                    crate::error::number(scale)
                ),
            ));
        }
        if let Phase::HenyeyGreenstein { g } = phase {
            if !(g.abs() < 1.0) {
                return Err(Error::scene(format!(
                    "phase hg: g must lie in (-1, 1) (got {g})"
                )));
            }
        }
        let sigma_t = Field::new(&sigma_t).map_err(|e| bad("sigma_t", e))?;
        let albedo = Field::new(&albedo).map_err(|e| bad("albedo", e))?;
        let (max_sigma, mean_sigma) = sigma_t.max_and_mean();
        let (max_sigma, mean_sigma) = (max_sigma * scale, mean_sigma * scale);
        if !max_sigma.is_finite() {
            return Err(bad(
                "sigma_t",
                format!("scale times the largest value overflows ({max_sigma})"),
            ));
        }
        let (max_albedo, _) = albedo.max_and_mean();
        if max_channel(max_albedo) > 1.0 {
            return Err(bad(
                "albedo",
                format!("values must lie in [0, 1] (the largest is {max_albedo})"),
            ));
        }
        let constant_sigma = match sigma_t {
            Field::Constant(c) => Some(c * scale),
            Field::Grid { .. } => None,
        };
        let grid = match &sigma_t {
            Field::Grid { grid, .. } => Some(Arc::new(MajorantGrid::build(grid, scale))),
            Field::Constant(_) => None,
        };
        Ok(GridMedium {
            phase,
            sigma_t,
            albedo,
            scale,
            constant_sigma,
            global: majorant::margin(max_channel(max_sigma)),
            grid,
            kind: MajorantKind::Grid,
            mean_sigma,
            scatters: max_channel(max_sigma) > 0.0 && max_channel(max_albedo) > 0.0,
        })
    }

    /// The same medium tracked against another majorant (both are unbiased; the global
    /// one is the readable reference, the grid the faster on sparse media).
    pub fn with_majorant(mut self, kind: MajorantKind) -> GridMedium {
        self.kind = kind;
        self
    }

    pub fn majorant_kind(&self) -> MajorantKind {
        self.kind
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Whether a walk can scatter in it: false where the albedo or sigma_t is zero
    /// everywhere.
    pub fn scatters(&self) -> bool {
        self.scatters
    }

    /// sigma_t at world point `p` (after `scale`; zero outside the medium's box).
    pub fn sigma_t(&self, p: Vec3) -> Rgb {
        match &self.sigma_t {
            Field::Constant(c) => *c * self.scale,
            Field::Grid {
                world_min,
                world_max,
                ..
            } => {
                if p.cmpge(*world_min).all() && p.cmple(*world_max).all() {
                    self.sigma_t.eval(p) * self.scale
                } else {
                    Rgb::ZERO
                }
            }
        }
    }

    /// The albedo at world point `p`.
    pub fn albedo(&self, p: Vec3) -> Rgb {
        self.albedo.eval(p)
    }

    /// Free flight by spectral tracking against the majorant (see the module
    /// documentation): see [`super::Flight`] for the weight.
    pub fn sample_flight(&self, origin: Vec3, dir: Vec3, t_max: f32, rng: &mut Rng) -> Flight {
        let f = if !self.scatters {
            Flight::pass(t_max, self.transmittance(origin, dir, t_max, rng))
        } else if let Some(sigma) = self.constant_sigma {
            self.constant_flight(sigma, origin, dir, t_max, rng)
        } else {
            self.spectral_tracking(origin, dir, t_max, rng)
        };
        if f.weight.is_finite() {
            f
        } else {
            Flight::pass(t_max, Rgb::ZERO)
        }
    }

    /// Ratio tracking: an unbiased estimate of the transmittance (exact for a constant
    /// sigma_t).
    pub fn transmittance(&self, origin: Vec3, dir: Vec3, t: f32, rng: &mut Rng) -> Rgb {
        let tr = match self.constant_sigma {
            Some(sigma) => beer_lambert(sigma, t),
            None => self.ratio_tracking(origin, dir, t, rng),
        };
        if tr.is_finite() {
            tr
        } else {
            Rgb::ZERO
        }
    }

    /// The deterministic extinction of the MIS weights' distance pdfs: the mean of
    /// sigma_t over the grid's voxels (the constant for a constant), zero where the
    /// medium does not scatter.
    pub fn mis_sigma(&self) -> Rgb {
        if self.scatters {
            self.mean_sigma
        } else {
            Rgb::ZERO
        }
    }
}

/// exp(-sigma t) per channel, 1 where sigma is zero (also for an infinite t).
#[inline]
fn beer_lambert(sigma: Rgb, t: f32) -> Rgb {
    let ch = |s: f32| if s > 0.0 { (-s * t).exp() } else { 1.0 };
    Rgb::new(ch(sigma.x), ch(sigma.y), ch(sigma.z))
}
