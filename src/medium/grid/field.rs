//! Looking up a volume at a world point as Mitsuba 3's `gridvolume` does by default
//! (`filter_type` "trilinear", `wrap_mode` "clamp"), and placing a grid in the world.
//!
//! # Placement
//! A volume maps world points to its unit cube with `to_local` = `to_world`^-1 (Mitsuba's
//! `Volume` base class). The file's bounding box is ignored unless `use_grid_bbox` is
//! true; then `to_local` = B `to_world`^-1 with B the map of the box onto the unit cube,
//! (p - bbox_min) / (bbox_max - bbox_min): the box is stated in the volume's own
//! (pre-`to_world`) space. The volume's world box (Mitsuba's `Volume::bbox`) is the
//! axis-aligned box of the unit cube's eight corners mapped back to the world; a
//! `heterogeneous` medium is bounded by its `sigma_t` volume's world box.
//!
//! # Lookup
//! Sample i of an axis of resolution n sits at the centre of its cell, u = (i + 0.5) / n.
//! At u the lookup takes f = u n - 0.5, the samples floor(f) and floor(f) + 1 each
//! clamped to 0..n-1, and weights 1 - (f - floor f) and f - floor f (Dr.Jit's
//! `Texture::eval` in `Linear`/`Clamp` mode): the value is constant within half a cell
//! of each face and beyond it, and a 1 x 1 x 1 grid is a constant.

use std::sync::Arc;

use glam::{Affine3A, DMat4, DVec3, Mat3A, Vec3A};

use crate::error::{Error, Result};
use crate::math::{Rgb, Vec3};

use super::{GridVolume, Volume};

impl GridVolume {
    /// The trilinear, clamped lookup at `u` in the unit cube (a 1-channel grid gives its
    /// value in every channel).
    #[inline]
    pub fn eval_unit(&self, u: Vec3) -> Rgb {
        let [nx, ny, nz] = self.resolution;
        let (x0, x1, wx) = axis(u.x, nx);
        let (y0, y1, wy) = axis(u.y, ny);
        let (z0, z1, wz) = axis(u.z, nz);
        let (nx, ny) = (nx as usize, ny as usize);
        let at = |x: usize, y: usize, z: usize| self.voxel((z * ny + y) * nx + x);
        let lerp = |a: Rgb, b: Rgb, w: f32| a * (1.0 - w) + b * w;
        let c00 = lerp(at(x0, y0, z0), at(x1, y0, z0), wx);
        let c10 = lerp(at(x0, y1, z0), at(x1, y1, z0), wx);
        let c01 = lerp(at(x0, y0, z1), at(x1, y0, z1), wx);
        let c11 = lerp(at(x0, y1, z1), at(x1, y1, z1), wx);
        lerp(lerp(c00, c10, wy), lerp(c01, c11, wy), wz)
    }

    /// The value of voxel `index` (x fastest), as a colour.
    #[inline]
    fn voxel(&self, index: usize) -> Rgb {
        if self.channels == 1 {
            Rgb::splat(self.data[index])
        } else {
            let i = 3 * index;
            Rgb::new(self.data[i], self.data[i + 1], self.data[i + 2])
        }
    }

    /// Per channel, the largest and the mean value of the grid's voxels.
    pub(super) fn max_and_mean(&self) -> (Rgb, Rgb) {
        let n = self.data.len() / self.channels as usize;
        let (mut max, mut sum) = (Rgb::ZERO, [0f64; 3]);
        for i in 0..n {
            let v = self.voxel(i);
            max = max.max(v);
            for c in 0..3 {
                sum[c] += v[c] as f64;
            }
        }
        let mean = Rgb::new(sum[0] as f32, sum[1] as f32, sum[2] as f32) / n.max(1) as f32;
        (max, mean)
    }

    /// The map of the file's bounding box onto the unit cube.
    fn bbox_to_unit(&self) -> Result<DMat4> {
        let (lo, hi) = (self.bbox_min.as_dvec3(), self.bbox_max.as_dvec3());
        let extent = hi - lo;
        if !(lo.is_finite() && hi.is_finite() && extent.min_element() > 0.0) {
            return Err(Error::scene(format!(
                "gridvolume: use_grid_bbox needs a bounding box of positive size (the file \
                 has {} .. {})",
                self.bbox_min, self.bbox_max
            )));
        }
        Ok(DMat4::from_scale(DVec3::ONE / extent) * DMat4::from_translation(-lo))
    }
}

/// The two samples an axis of `n` samples interpolates at `u`, and the second's weight.
#[inline]
fn axis(u: f32, n: u32) -> (usize, usize, f32) {
    // Outside [-1, 2] every lookup is the edge's (clamped) value; a NaN becomes -1.
    let u = if u.is_nan() { -1.0 } else { u.clamp(-1.0, 2.0) };
    let f = u * n as f32 - 0.5;
    let i = f.floor();
    let w = f - i;
    let last = n as i64 - 1;
    let i = i as i64;
    (
        i.clamp(0, last) as usize,
        (i + 1).clamp(0, last) as usize,
        w,
    )
}

impl Volume {
    /// A grid placed as Mitsuba places a `gridvolume`: `to_world` (its transform) and,
    /// with `use_grid_bbox`, the file's bounding box (see the module documentation).
    ///
    /// # Errors
    /// [`Error::Scene`]: `to_world` is not a finite, invertible affine map, or
    /// `use_grid_bbox` is set and the file's box is degenerate.
    pub fn placed(grid: Arc<GridVolume>, to_world: DMat4, use_grid_bbox: bool) -> Result<Volume> {
        check_affine(&to_world, "to_world")?;
        let mut to_unit = to_world.inverse();
        if use_grid_bbox {
            to_unit = grid.bbox_to_unit()? * to_unit;
        }
        Ok(Volume::Grid {
            grid,
            to_unit: to_unit.transpose().to_cols_array_2d(),
        })
    }

    /// The volume's value at world point `p` (before a medium's `scale`).
    pub fn eval(&self, p: Vec3) -> Rgb {
        match Field::new(self) {
            Ok(f) => f.eval(p),
            Err(_) => Rgb::ZERO,
        }
    }
}

/// Refuses a matrix that is not finite, not affine (last row 0 0 0 1) or not
/// invertible.
fn check_affine(m: &DMat4, what: &str) -> Result<()> {
    let row3 = m.row(3);
    let det = m.determinant();
    if !(m.is_finite() && row3 == glam::DVec4::W && det.is_finite() && det.abs() > 1e-30) {
        return Err(Error::scene(format!(
            "gridvolume: {what} must be a finite, invertible affine transform"
        )));
    }
    Ok(())
}

/// A volume as the walks evaluate it: the world-to-unit map in single precision.
#[derive(Clone, Debug)]
pub(super) enum Field {
    Constant(Rgb),
    Grid {
        grid: Arc<GridVolume>,
        to_unit: Affine3A,
        /// The world box of the unit cube (Mitsuba's `Volume::bbox`).
        world_min: Vec3,
        world_max: Vec3,
    },
}

impl Field {
    /// The volume's field, its grid and placement checked.
    ///
    /// # Errors
    /// A message: the grid's data is inconsistent or invalid, `to_unit` is not a finite,
    /// invertible affine map.
    pub(super) fn new(v: &Volume) -> Result<Field, String> {
        match v {
            Volume::Constant(c) => {
                if !(c.is_finite() && c.min_element() >= 0.0) {
                    return Err(format!("constant {c} must be finite and non-negative"));
                }
                Ok(Field::Constant(*c))
            }
            Volume::Grid { grid, to_unit } => {
                grid.check_values()?;
                let m = DMat4::from_cols_array_2d(to_unit).transpose();
                check_affine(&m, "to_unit").map_err(|e| e.to_string())?;
                let to_world = m.inverse();
                let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
                for i in 0..8 {
                    let c = DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, (i >> 2) as f64);
                    let w = to_world.transform_point3(c);
                    lo = lo.min(w);
                    hi = hi.max(w);
                }
                let col = |i: usize| {
                    let c = m.col(i);
                    Vec3A::new(c.x as f32, c.y as f32, c.z as f32)
                };
                let to_unit = Affine3A {
                    matrix3: Mat3A::from_cols(col(0), col(1), col(2)),
                    translation: col(3),
                };
                Ok(Field::Grid {
                    grid: grid.clone(),
                    to_unit,
                    world_min: lo.as_vec3(),
                    world_max: hi.as_vec3(),
                })
            }
        }
    }

    #[inline]
    pub(super) fn eval(&self, p: Vec3) -> Rgb {
        match self {
            Field::Constant(c) => *c,
            Field::Grid { grid, to_unit, .. } => grid.eval_unit(to_unit.transform_point3(p)),
        }
    }

    /// Per channel, the largest and the mean value (over the voxels for a grid).
    pub(super) fn max_and_mean(&self) -> (Rgb, Rgb) {
        match self {
            Field::Constant(c) => (*c, *c),
            Field::Grid { grid, .. } => grid.max_and_mean(),
        }
    }
}
