//! The adaptive mix's decision: from what the pilot measured ([`PilotStats`]), the
//! candidate with the least relative variance times cost.
//!
//! An estimator's efficiency is 1 / (V C), V its variance per iteration and C its cost per
//! iteration: at equal time T it runs T / C iterations, with error V C / T. So the
//! decision minimises V C, with V the image's relative variance (the sum over pixels of
//! variance / (mean^2 + eps), what relMSE measures) and C in [`super::cost`] units.
//!
//! The merge mask: merging in tile t lowers V by g_t = V_nomerge,t - V_full,t (the
//! variance of the tile's pixels without and with merging) and raises C by the tile's
//! merges c_t, plus once the range search's build when any tile merges. V C over a set S
//! of tiles is (V_0 - sum_S g) (C_0 + G [S nonempty] + sum_S c); tiles enter in the order
//! of their gain per cost g_t / c_t (the order in which a greedy descent of V C adds them),
//! and the best prefix of that order is taken, the empty one (no merging) and the full one
//! among them. Tiles whose merging does not lower the variance never enter.

use super::{MixChoice, MixPlan};

/// What the pilot measured, per iteration (one sample per pixel).
#[derive(Clone, Debug, Default)]
pub struct PilotStats {
    pub tiles_x: u32,
    pub tiles_y: u32,
    /// Relative variance of each tile (summed over its pixels) for the VCM family
    /// without merging, with merging everywhere, and for path tracing.
    pub no_merge: Vec<f64>,
    pub full: Vec<f64>,
    pub path_tracing: Vec<f64>,
    /// Cost of an iteration without merging.
    pub cost_no_merge: f64,
    /// Cost of merging anywhere at all (building the range search).
    pub cost_grid: f64,
    /// Cost of each tile's merges.
    pub cost_merge: Vec<f64>,
    /// Cost of one path-traced sample per pixel.
    pub cost_path_tracing: f64,
    /// The share of full VCM's estimate that merges of weight above
    /// [`super::pilot::DOMINANT_WEIGHT`] contributed: light that merging samples far
    /// better than the other techniques (caustics seen through specular surfaces).
    pub dominant_share: f64,
}

/// Relative variance times cost of one iteration of each candidate (lower is better),
/// as the pilot estimated them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimates {
    pub path_tracing: f64,
    pub no_merge: f64,
    pub full: f64,
    pub chosen: f64,
}

/// Most path-traced samples an iteration of the adaptive mix takes.
pub const MAX_SAMPLES_PER_ITERATION: u32 = 64;

/// The plan of least estimated V C.
pub fn choose(s: &PilotStats) -> MixPlan {
    let n = s.no_merge.len();
    let v0: f64 = s.no_merge.iter().sum();
    let c0 = s.cost_no_merge;
    // Tiles whose merging lowers the variance, best gain per cost first (ties by index).
    let mut order: Vec<usize> = (0..n).filter(|&t| s.no_merge[t] > s.full[t]).collect();
    let per_cost = |t: usize| (s.no_merge[t] - s.full[t]) / s.cost_merge[t].max(1e-12);
    order.sort_by(|&a, &b| per_cost(b).total_cmp(&per_cost(a)).then(a.cmp(&b)));
    let (mut v, mut c) = (v0, c0);
    let mut best = (v0 * c0, 0usize);
    for (k, &t) in order.iter().enumerate() {
        v -= s.no_merge[t] - s.full[t];
        c += s.cost_merge[t] + if k == 0 { s.cost_grid } else { 0.0 };
        if v * c < best.0 {
            best = (v * c, k + 1);
        }
    }
    let mut merge = vec![false; n];
    for &t in &order[..best.1] {
        merge[t] = true;
    }
    let full_cost = c0 + s.cost_grid + s.cost_merge.iter().sum::<f64>();
    let estimates = Estimates {
        path_tracing: s.path_tracing.iter().sum::<f64>() * s.cost_path_tracing,
        no_merge: v0 * c0,
        full: s.full.iter().sum::<f64>() * full_cost,
        chosen: best.0,
    };
    // Full VCM where merging carries light the others sample badly, and unless another
    // candidate is estimated better by the margin.
    let (mask, pt) = if s.dominant_share > CAUSTIC_SHARE {
        (f64::INFINITY, f64::INFINITY)
    } else {
        (best.0 * EVIDENCE, estimates.path_tracing * EVIDENCE)
    };
    if estimates.full <= mask.min(pt) {
        merge.fill(true);
    }
    let mut plan = MixPlan::vcm(s.tiles_x, s.tiles_y, merge);
    if pt < mask.min(estimates.full) {
        // As many samples as make an iteration cost about what a full VCM one does.
        let ratio = full_cost / s.cost_path_tracing.max(1e-12);
        let samples = (ratio.round() as u32).clamp(1, MAX_SAMPLES_PER_ITERATION);
        plan.choice = MixChoice::PathTracing { samples };
        plan.merge.fill(false);
    }
    plan.estimates = Estimates {
        chosen: match plan.choice {
            MixChoice::PathTracing { .. } => estimates.path_tracing,
            MixChoice::Vcm if plan.merging_tiles().0 == n => estimates.full,
            MixChoice::Vcm => estimates.chosen,
        },
        ..estimates
    };
    if std::env::var_os("WELD_MIX_DEBUG").is_some() {
        eprintln!(
            "{:?} dominant share {:.6}",
            plan.estimates, s.dominant_share
        );
    }
    plan
}

/// How much better than full VCM the pilot must find another candidate (relative
/// variance times cost) to choose it. The pilot's few samples per pixel see the typical
/// paths but rarely the rare, bright ones (caustics through small specular objects) that
/// dominate the variance of the techniques which sample them badly, so its variance
/// estimates for the candidates without merging are low where those paths matter: on the
/// built-in caustic box, the pilot put no merging at 0.87x full VCM's figure where a
/// render measured 2x, and on `cbox` (no caustics) at 0.55x where a render measured 0.33x.
pub const EVIDENCE: f64 = 1.5;

/// Above this share of the image's light carried by dominant merges, the render keeps
/// merging everywhere: that light is where the candidates without merging have the rare,
/// bright samples that the pilot misses (the built-in caustic box: 0.4 %; the shared
/// scenes without caustics and `tests/data`'s: below 0.01 %).
pub const CAUSTIC_SHARE: f64 = 1e-3;

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(no_merge: Vec<f64>, full: Vec<f64>, cost_merge: Vec<f64>) -> PilotStats {
        let n = no_merge.len();
        PilotStats {
            tiles_x: n as u32,
            tiles_y: 1,
            path_tracing: vec![1e3; n],
            no_merge,
            full,
            cost_no_merge: 10.0,
            cost_grid: 1.0,
            cost_merge,
            cost_path_tracing: 3.0,
            dominant_share: 0.0,
        }
    }

    #[test]
    fn merging_only_where_it_pays() {
        // Tile 0: merging halves a large variance for little; tile 1: no gain; tile 2: a
        // small gain at a high price (which makes full VCM 1.5x worse than the mask).
        let s = stats(
            vec![8.0, 1.0, 1.0],
            vec![4.0, 1.0, 0.99],
            vec![0.5, 0.5, 50.0],
        );
        let p = choose(&s);
        assert_eq!(p.choice, MixChoice::Vcm);
        assert_eq!(p.mask_text(), "M..");
        // V C: (10 - 4) * (10 + 1 + 0.5)
        assert!(
            (p.estimates.chosen - 6.0 * 11.5).abs() < 1e-9,
            "{:?}",
            p.estimates
        );
        assert!(p.estimates.chosen < p.estimates.full && p.estimates.chosen < p.estimates.no_merge);
    }

    #[test]
    fn no_merging_when_it_never_pays() {
        let s = stats(vec![1.0, 1.0], vec![1.0, 1.1], vec![5.0, 5.0]);
        let p = choose(&s);
        assert_eq!(p.mask_text(), "..");
        assert_eq!(p.estimates.chosen, p.estimates.no_merge);
    }

    #[test]
    fn everywhere_when_merging_is_the_better_technique() {
        let s = stats(vec![5.0; 4], vec![1.0; 4], vec![0.5; 4]);
        assert_eq!(choose(&s).mask_text(), "MMMM");
    }

    #[test]
    fn full_unless_another_is_better_by_the_margin() {
        // Without merging V C = 20, full 2 * 13 = 26: better, but not by 1.5x.
        let s = stats(vec![1.0, 1.0], vec![1.0, 1.0], vec![1.0, 1.0]);
        let p = choose(&s);
        assert_eq!(p.mask_text(), "MM");
        assert_eq!(p.estimates.chosen, p.estimates.full);
        // Where dominant merges carry light, full even against a far better estimate.
        let mut s = stats(vec![1.0, 1.0], vec![1.0, 1.0], vec![50.0, 50.0]);
        s.dominant_share = 2.0 * CAUSTIC_SHARE;
        assert_eq!(choose(&s).mask_text(), "MM");
        s.dominant_share = 0.5 * CAUSTIC_SHARE;
        assert_eq!(choose(&s).mask_text(), "..");
    }

    #[test]
    fn path_tracing_when_it_is_the_most_efficient() {
        let mut s = stats(vec![1.0, 1.0], vec![1.0, 1.0], vec![1.0, 1.0]);
        // V C of path tracing: 2 * 0.5 * 3 = 3, of the VCM family 2 * 10 = 20.
        s.path_tracing = vec![0.5, 0.5];
        let p = choose(&s);
        // An iteration costs what a full one does: (10 + 1 + 2) / 3 = 4.3 samples.
        assert_eq!(p.choice, MixChoice::PathTracing { samples: 4 });
        assert_eq!(p.merging_tiles().0, 0);
        assert_eq!(p.estimates.chosen, 3.0);
    }
}
