//! The technique mix of `vcm`: the full set of the report, or a mix chosen for the scene
//! from a pilot ([`VcmMix::Adaptive`]).
//!
//! VCM's techniques cost very different amounts, and on a scene without caustics merging
//! adds little but its cost; on a scene that path tracing alone renders well, the whole
//! light pass is overhead. The adaptive mix measures, before the render, what each
//! candidate costs and how noisy it is, and renders the most efficient one
//! (efficiency-aware technique selection in the spirit of Grittmann et al. 2022; the
//! decision rule here is our own and simpler: [`choose`]).
//!
//! Where a scene may hold paths that only merging samples (a point, spot or directional
//! light seen through mirrors or glass: [`pilot::only_merging_samples_some_paths`]), the
//! adaptive mix is full VCM, without a pilot: the other candidates would lose those paths.
//!
//! The candidates:
//! - the vertex-connection family with merging in a chosen set of image tiles ([`TILE`]
//!   by [`TILE`] raster pixels): from none (the techniques of `bpt`) to all (`full`);
//! - path tracing, with as many samples per iteration as make an iteration cost about
//!   what a full VCM iteration costs (so `-i N` keeps meaning about the same time).
//!
//! # Unbiasedness
//! Merging is switched per camera sub-path by the tile of its *raster position* (not its
//! pixel, so that it is one function of the path whatever the reconstruction filter). A
//! full path x_0 .. x_k has one raster position, and every merging technique of it merges
//! on the camera sub-path that starts there; so the set of techniques that can sample the
//! path is a function of the path, and the MIS weights of every technique (emitter hits,
//! next event, connections, light-to-camera, merges) are computed over exactly that set:
//! eta_VCM = 0 for paths whose raster tile does not merge [tech. rep. 5.5], per path as
//! the per-pixel radii of [tech. rep. 6.1] are. The weights stay a partition of unity over
//! the techniques actually run, so the estimator is unbiased for every mask (the oracle
//! checks it with a non-uniform mask, `transport::oracle::mix`).
//!
//! # Determinism
//! The decision is a pure function of the scene, the settings and the seed: the pilot
//! renders fixed iterations of its own random stream ([`pilot::PILOT_STREAM`]), its costs
//! are counts of operations (rays, merge candidates, stored vertices: [`cost`]), never
//! clock readings, and its sums run in a fixed order. Every part of a split render, every
//! resume and every merge computes the same plan, and the plan is part of the settings the
//! state's fingerprint holds, so a state of another plan is refused.

pub mod choose;
pub mod cost;
pub mod pilot;

use std::fmt;

use crate::error::{Error, Result};
use crate::math::Vec2;

/// Which technique mix `vcm` renders with (`--vcm-mix`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VcmMix {
    /// Every technique of the report at every vertex: the report's VCM.
    Full,
    /// The mix a pilot finds most efficient ([`MixPlan`]).
    Adaptive,
}

impl VcmMix {
    pub fn parse(s: &str) -> Result<VcmMix> {
        match s {
            "full" => Ok(VcmMix::Full),
            "adaptive" => Ok(VcmMix::Adaptive),
            _ => Err(Error::usage(format!(
                "--vcm-mix: unknown mix '{}' (one of: adaptive full)",
                crate::error::quote(s)
            ))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            VcmMix::Full => "full",
            VcmMix::Adaptive => "adaptive",
        }
    }
}

/// Side of the pilot's merge-mask tiles, in raster pixels.
pub const TILE: u32 = 16;

/// What the adaptive mix renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MixChoice {
    /// The VCM family's passes, merging in the plan's tiles.
    Vcm,
    /// Path tracing, `samples` samples per pixel per iteration.
    PathTracing { samples: u32 },
}

/// The adaptive mix's decision for one render.
#[derive(Clone, PartialEq)]
pub struct MixPlan {
    pub choice: MixChoice,
    /// Side of a tile in raster pixels.
    tile: u32,
    tiles_x: u32,
    tiles_y: u32,
    /// Per tile, row-major: whether camera sub-paths whose raster position lies in it merge.
    merge: Vec<bool>,
    /// What the pilot estimated, for reports ([`choose::Estimates`]).
    pub estimates: choose::Estimates,
}

impl MixPlan {
    /// A VCM plan merging in the [`TILE`]-pixel tiles where `merge` holds (`tiles_x` by
    /// `tiles_y`, row-major).
    pub fn vcm(tiles_x: u32, tiles_y: u32, merge: Vec<bool>) -> MixPlan {
        MixPlan::with_tile(TILE, tiles_x, tiles_y, merge)
    }

    /// [`MixPlan::vcm`] with tiles of `tile` pixels (the oracle's images are smaller than
    /// one pilot tile).
    pub fn with_tile(tile: u32, tiles_x: u32, tiles_y: u32, merge: Vec<bool>) -> MixPlan {
        assert_eq!(merge.len(), (tiles_x * tiles_y) as usize);
        MixPlan {
            choice: MixChoice::Vcm,
            tile: tile.max(1),
            tiles_x,
            tiles_y,
            merge,
            estimates: choose::Estimates::default(),
        }
    }

    /// The number of tiles across and down an image of `width` x `height` pixels.
    pub fn tiles_of(width: u32, height: u32) -> (u32, u32) {
        (width.div_ceil(TILE).max(1), height.div_ceil(TILE).max(1))
    }

    /// The tile holding raster position `raster` (clamped to the image).
    #[inline(always)]
    pub fn tile_at(&self, raster: Vec2) -> usize {
        let tx = ((raster.x.max(0.0) as u32) / self.tile).min(self.tiles_x - 1);
        let ty = ((raster.y.max(0.0) as u32) / self.tile).min(self.tiles_y - 1);
        (ty * self.tiles_x + tx) as usize
    }

    /// Whether camera sub-paths at raster position `raster` merge.
    #[inline(always)]
    pub fn merges_at(&self, raster: Vec2) -> bool {
        self.choice == MixChoice::Vcm && self.merge[self.tile_at(raster)]
    }

    /// How many tiles merge, of how many.
    pub fn merging_tiles(&self) -> (usize, usize) {
        (self.merge.iter().filter(|&&m| m).count(), self.merge.len())
    }

    /// The mask as one character a tile ('M' merges, '.' does not), a line per tile row.
    pub fn mask_text(&self) -> String {
        self.merge
            .chunks(self.tiles_x as usize)
            .map(|row| row.iter().map(|&m| if m { 'M' } else { '.' }).collect())
            .collect::<Vec<String>>()
            .join("\n")
    }

    /// One line for a user: what the render runs.
    pub fn describe(&self) -> String {
        match self.choice {
            MixChoice::PathTracing { samples } => {
                format!("adaptive mix: path tracing, {samples} samples per pixel per iteration")
            }
            MixChoice::Vcm => {
                let (m, n) = self.merging_tiles();
                format!("adaptive mix: connections everywhere, merging in {m} of {n} tiles")
            }
        }
    }
}

/// Short, and exact where it matters: the fingerprint holds the settings' debug form, so
/// the mask is there as a run-length text (equal plans, equal text).
impl fmt::Debug for MixPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut runs = String::new();
        let mut i = 0;
        while i < self.merge.len() {
            let v = self.merge[i];
            let n = self.merge[i..].iter().take_while(|&&x| x == v).count();
            runs.push_str(&format!("{}{}", n, if v { 'M' } else { '.' }));
            i += n;
        }
        write!(
            f,
            "MixPlan {{ choice: {:?}, tiles: {}x{} of {}, mask: {runs} }}",
            self.choice, self.tiles_x, self.tiles_y, self.tile
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_follow_the_raster_position() {
        let (tx, ty) = MixPlan::tiles_of(40, 20);
        assert_eq!((tx, ty), (3, 2));
        let mut merge = vec![false; 6];
        merge[4] = true; // second row, middle
        let p = MixPlan::vcm(tx, ty, merge);
        assert!(p.merges_at(Vec2::new(20.0, 17.5)));
        assert!(!p.merges_at(Vec2::new(15.99, 17.5)));
        assert!(!p.merges_at(Vec2::new(20.0, 15.9)));
        // clamped at the image's edges
        assert!(!p.merges_at(Vec2::new(1e9, -3.0)));
        assert_eq!(p.merging_tiles(), (1, 6));
        assert_eq!(
            format!("{p:?}"),
            "MixPlan { choice: Vcm, tiles: 3x2 of 16, mask: 4.1M1. }"
        );
        assert_eq!(p.mask_text(), "...\n.M.");
    }

    #[test]
    fn mix_names_round_trip() {
        for m in [VcmMix::Full, VcmMix::Adaptive] {
            assert_eq!(VcmMix::parse(m.name()).unwrap(), m);
        }
        assert!(VcmMix::parse("half").is_err());
    }
}
