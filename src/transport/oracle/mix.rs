//! The oracle with the adaptive mix's merge mask and other light-path counts: merging
//! switched per raster tile (a checkerboard of 3-pixel tiles over the 12 x 10 images), so
//! that paths whose camera sub-path starts in a tile without merging have no merging
//! technique in their set, and their weights (every technique's, light-to-camera's
//! included, whose tile is where the light vertex projects) must leave merging out.
//! Light sub-path counts other than the pixel count change eta_VCM and light tracing's
//! count. A test shows that an oracle ignoring the mask fails.

use std::cell::Cell;
use std::sync::Arc;

use crate::transport::mix::MixPlan;
use crate::transport::{Algorithm, Settings};

use super::cases::{run_with, settings};

thread_local! {
    /// Test hook: the oracle counts merging techniques in every tile (a wrong oracle).
    static IGNORE_MASK: Cell<bool> = const { Cell::new(false) };
}

/// Whether the oracle ignores the mask (the wrong oracle of the failing test).
pub(super) fn ignores_mask() -> bool {
    IGNORE_MASK.with(Cell::get)
}

/// 3-pixel tiles over the 12 x 10 oracle images, merging in a checkerboard of them.
fn masked(light_paths: u32) -> Settings {
    let (tx, ty) = (4, 4);
    let merge = (0..tx * ty).map(|t| (t % tx + t / tx) % 2 == 0).collect();
    Settings {
        light_paths: Some(light_paths),
        mix_plan: Some(Arc::new(MixPlan::with_tile(3, tx, ty, merge))),
        ..settings(1.0)
    }
}

#[test]
fn oracle_merge_mask_vcm() {
    for light_paths in [1200, 300] {
        run_with(Algorithm::Vcm, &masked(light_paths));
    }
}

#[test]
fn oracle_merge_mask_vcm_power_heuristic() {
    run_with(
        Algorithm::Vcm,
        &Settings {
            mis_power: 2.0,
            ..masked(1200)
        },
    );
}

#[test]
fn oracle_light_path_counts_bpm() {
    // bpm's merging is its only technique for most paths: the mask does not apply there,
    // and its weights see only the light-path count.
    for light_paths in [2000, 300] {
        run_with(
            Algorithm::Bpm,
            &Settings {
                light_paths: Some(light_paths),
                ..settings(1.0)
            },
        );
    }
}

#[test]
#[should_panic(expected = "weight")]
fn oracle_rejects_weights_that_ignore_the_mask() {
    IGNORE_MASK.with(|c| c.set(true));
    run_with(Algorithm::Vcm, &masked(1200));
}
