//! Heterogeneous media on grids: Mitsuba 3's `heterogeneous` medium with `gridvolume`
//! (binary `.vol`) or constant volumes for `sigma_t` and `albedo`.
//!
//! INTERFACE SKELETON: the types and signatures the loader and the walks use; the
//! bodies are filled in by the grid work (see the helper brief).

use std::path::Path;
use std::sync::Arc;

use crate::error::Result;
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec3};

use super::{Flight, Phase};

/// A voxel grid as Mitsuba's `.vol` file holds it: `channels` (1 or 3) floats per voxel,
/// x fastest, and the bounding box the file states.
#[derive(Clone, Debug)]
pub struct GridVolume {
    pub resolution: [u32; 3],
    pub channels: u32,
    pub data: Vec<f32>,
    pub bbox_min: Vec3,
    pub bbox_max: Vec3,
}

impl GridVolume {
    /// Reads a `.vol` file, its header checked against the file's size.
    pub fn read(path: &Path) -> Result<GridVolume> {
        let _ = path;
        todo!("grid work")
    }
}

/// A volume: a constant, or a grid placed in the world.
#[derive(Clone, Debug)]
pub enum Volume {
    Constant(Rgb),
    Grid {
        grid: Arc<GridVolume>,
        /// World to the grid's unit cube [0, 1]^3 (the inverse of Mitsuba's `to_world`
        /// composed with the file's bounding box, as Mitsuba places it), row-major 4x4.
        to_unit: [[f64; 4]; 4],
    },
}

/// A heterogeneous medium: sigma_t(x) = scale * sigma_t volume, albedo(x) from its volume.
#[derive(Clone, Debug)]
pub struct GridMedium {
    phase: Phase,
}

impl GridMedium {
    /// Checks the volumes (finite, non-negative; albedo at most 1) and builds the
    /// majorant.
    pub fn new(sigma_t: Volume, albedo: Volume, scale: f32, phase: Phase) -> Result<GridMedium> {
        let _ = (sigma_t, albedo, scale);
        Ok(GridMedium { phase })
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn scatters(&self) -> bool {
        todo!("grid work")
    }

    /// Free flight by delta (spectral) tracking against the majorant: see
    /// [`super::Flight`] for the weight.
    pub fn sample_flight(&self, origin: Vec3, dir: Vec3, t_max: f32, rng: &mut Rng) -> Flight {
        let _ = (origin, dir, t_max, rng);
        todo!("grid work")
    }

    /// Ratio tracking: an unbiased estimate of the transmittance.
    pub fn transmittance(&self, origin: Vec3, dir: Vec3, t: f32, rng: &mut Rng) -> Rgb {
        let _ = (origin, dir, t, rng);
        todo!("grid work")
    }

    /// The deterministic extinction of the MIS weights' distance pdfs.
    pub fn mis_sigma(&self) -> Rgb {
        todo!("grid work")
    }
}
