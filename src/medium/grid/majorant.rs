//! Majorants of a grid medium's extinction along a ray: one global bound, or a coarse grid
//! of bounds walked cell by cell (Amanatides and Woo's DDA) so that tracking takes long
//! steps through the thin parts of a cloud.
//!
//! Both give the tracker the same thing: the pieces of a ray's span in the medium, in
//! order, each with a bound of sigma_t (every channel) over it. A cell's bound is the
//! largest voxel (largest channel) among those the trilinear lookup reads anywhere in the
//! cell (its support reaches half a voxel beyond the cell's samples), times the scale.
//! The parts of the medium's world box outside the grid's unit cube (a rotated grid's
//! box has corners the cube does not fill: the clamped lookup repeats the edge values
//! there) take the global bound.

use crate::math::Vec3;

use super::GridVolume;

/// Which majorant tracking steps against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MajorantKind {
    /// One bound for the whole medium (the readable reference).
    Global,
    /// A coarse grid of bounds, walked along the ray (faster on sparse media).
    Grid,
}

/// Most cells of the majorant grid along an axis.
const MAX_CELLS: u32 = 16;

/// A bound slightly above the largest value, so that the rounding of the trilinear
/// weights never takes a lookup past it.
#[inline]
pub(super) fn margin(max: f32) -> f32 {
    max * (1.0 + 8.0 * f32::EPSILON)
}

/// Bounds of sigma_t on a coarse grid over the unit cube (a function of the grid: its
/// `Debug` form shows only the cell counts).
#[derive(Clone)]
pub(super) struct MajorantGrid {
    cells: [u32; 3],
    bounds: Vec<f32>,
}

impl std::fmt::Debug for MajorantGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MajorantGrid")
            .field("cells", &self.cells)
            .finish()
    }
}

impl MajorantGrid {
    /// The bounds of `scale` times `grid` on min(resolution, 16) cells per axis.
    pub(super) fn build(grid: &GridVolume, scale: f32) -> MajorantGrid {
        let res = grid.resolution;
        let cells = res.map(|r| r.min(MAX_CELLS));
        let c = grid.channels as usize;
        let voxel_max: Vec<f32> = grid
            .data
            .chunks_exact(c)
            .map(|v| v.iter().fold(0f32, |a, &b| a.max(b)))
            .collect();
        // Per axis and cell, the voxels the lookup reads for u in [k / n, (k + 1) / n].
        let ranges: Vec<Vec<(usize, usize)>> = (0..3)
            .map(|a| {
                let (n, r) = (cells[a] as f64, res[a] as i64);
                (0..cells[a])
                    .map(|k| {
                        let lo = (k as f64 / n * r as f64 - 0.5).floor() as i64;
                        let hi = ((k + 1) as f64 / n * r as f64 - 0.5).floor() as i64 + 1;
                        (lo.clamp(0, r - 1) as usize, hi.clamp(0, r - 1) as usize)
                    })
                    .collect()
            })
            .collect();
        let (rx, ry) = (res[0] as usize, res[1] as usize);
        let mut bounds = Vec::with_capacity((cells[0] * cells[1] * cells[2]) as usize);
        for &(z0, z1) in &ranges[2] {
            for &(y0, y1) in &ranges[1] {
                for &(x0, x1) in &ranges[0] {
                    let mut m = 0f32;
                    for z in z0..=z1 {
                        for y in y0..=y1 {
                            let row = (z * ry + y) * rx;
                            for v in &voxel_max[row + x0..=row + x1] {
                                m = m.max(*v);
                            }
                        }
                    }
                    bounds.push(margin(m * scale));
                }
            }
        }
        MajorantGrid { cells, bounds }
    }

    /// Calls `segment(t0, t1, bound)` for the pieces of [ta, tb] of the unit-space ray
    /// `o + t d` (t in world units) in the unit cube, cell by cell, in order. Returns
    /// false as soon as `segment` does.
    pub(super) fn walk(
        &self,
        o: Vec3,
        d: Vec3,
        ta: f32,
        tb: f32,
        mut segment: impl FnMut(f32, f32, f32) -> bool,
    ) -> bool {
        let n = self.cells.map(|c| c as i64);
        let nf = Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32);
        let start = (o + d * ta) * nf;
        let mut cell = [0i64; 3];
        let mut step = [0i64; 3];
        for a in 0..3 {
            // An entry point that rounds into the neighbouring cell corrects itself: the
            // first face is then behind or at `ta`, and the walk steps on at once.
            cell[a] = (start[a].floor() as i64).clamp(0, n[a] - 1);
            step[a] = if d[a] > 0.0 {
                1
            } else if d[a] < 0.0 {
                -1
            } else {
                0
            };
        }
        let next = |a: usize, i: i64| -> f32 {
            if step[a] == 0 {
                return f32::INFINITY;
            }
            let face = (i + (step[a] > 0) as i64) as f32 / nf[a];
            (face - o[a]) / d[a]
        };
        let mut t_next = [next(0, cell[0]), next(1, cell[1]), next(2, cell[2])];
        let mut t = ta;
        // A ray crosses at most the sum of the cell counts; the bound guards rounding.
        for _ in 0..(n[0] + n[1] + n[2] + 3) {
            let a = if t_next[0] <= t_next[1] && t_next[0] <= t_next[2] {
                0
            } else if t_next[1] <= t_next[2] {
                1
            } else {
                2
            };
            let t_exit = t_next[a].min(tb);
            if t_exit > t {
                let index = (cell[2] * n[1] + cell[1]) * n[0] + cell[0];
                if !segment(t, t_exit, self.bounds[index as usize]) {
                    return false;
                }
                t = t_exit;
            }
            if !(t < tb) {
                return true;
            }
            cell[a] += step[a];
            if cell[a] < 0 || cell[a] >= n[a] {
                // Rounding left a sliver before tb: it is on the cube's face.
                return true;
            }
            t_next[a] = next(a, cell[a]);
        }
        true
    }
}

/// The span [t0, t1] of [ta, tb] along `o + t d` inside the box [lo, hi], if any.
#[inline]
pub(super) fn clip(o: Vec3, d: Vec3, lo: Vec3, hi: Vec3, ta: f32, tb: f32) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = (ta, tb);
    for a in 0..3 {
        if d[a] == 0.0 {
            if !(o[a] >= lo[a] && o[a] <= hi[a]) {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[a];
        let (mut n, mut f) = ((lo[a] - o[a]) * inv, (hi[a] - o[a]) * inv);
        if n > f {
            std::mem::swap(&mut n, &mut f);
        }
        t0 = t0.max(n);
        t1 = t1.min(f);
    }
    (t0 < t1).then_some((t0, t1))
}
