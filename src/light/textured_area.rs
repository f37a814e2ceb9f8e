//! One-sided triangle area lights whose radiance is a texture (Mitsuba's `area` emitter
//! with a `bitmap` or `checkerboard` `radiance`), with positions sampled in proportion to
//! the texture.
//!
//! The radiance at a point is the texture at the point's texture coordinates, the
//! barycentric blend of the vertices' (as a hit's shading coordinates are), on the front
//! side only.
//!
//! Sampling: the map from barycentrics to positions is affine, so the triangle is cut
//! into `n^2` congruent sub-triangles (`n` cells along each edge), each of area
//! `area / n^2`. A cell is chosen by a [`Cells`] distribution whose weights are the
//! texture's mean channel averaged over points of the cell (plus a defensive 1 % of the
//! mean, so every cell keeps a share), and the point is uniform within the cell. The area
//! pdf of a point is therefore exactly `pmf(cell) * n^2 / area`, and every query
//! (next event, emission, a ray hitting the light) reports it from the cell the point
//! lies in. `n` follows the texels the triangle covers (one cell per texel or more) and
//! is at most [`MAX_CELLS_PER_EDGE`]: at most 1024 cells, 4 KiB of distribution, per
//! emitting triangle.

use std::sync::Arc;

use super::cells::Cells;
use crate::math::sampling::uniform_triangle;
use crate::math::{Frame, Rgb, Vec2, Vec3};
use crate::texture::Texture;

/// The most cells along an edge of one emitting triangle (`n^2` cells in all).
pub const MAX_CELLS_PER_EDGE: usize = 32;

/// Share of the mean cell weight every cell gets on top of its own.
const DEFENSIVE: f64 = 0.01;

/// A triangle `p0, p0 + e1, p0 + e2` emitting `texture(uv)` on the side of
/// `normalize(cross(e1, e2))`.
#[derive(Clone, Debug)]
pub struct TexturedTriangle {
    pub p0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    pub frame: Frame,
    /// Texture coordinates at `p0`, `p0 + e1`, `p0 + e2`.
    pub uv: [Vec2; 3],
    pub texture: Arc<Texture>,
    /// Cells along each edge.
    n: usize,
    cells: Cells,
    /// `n^2 / area`: the area density of a cell of probability 1.
    cell_density: f32,
    /// The integral of the texture's mean channel over the triangle (per unit area x
    /// area), estimated from the cells' weights.
    integral: f32,
    /// Dual vectors of `e1`, `e2` in the triangle's plane: barycentrics of `x` are
    /// `((x - p0) . d1, (x - p0) . d2)`.
    d1: Vec3,
    d2: Vec3,
}

/// The cell's corners in barycentric coordinates times `n`: upright cells `(i, j)` with
/// `i + j < n`, inverted ones with `i + j < n - 1`.
#[inline]
fn corners(i: usize, j: usize, inverted: bool) -> [Vec2; 3] {
    let (x, y) = (i as f32, j as f32);
    if inverted {
        [
            Vec2::new(x + 1.0, y + 1.0),
            Vec2::new(x, y + 1.0),
            Vec2::new(x + 1.0, y),
        ]
    } else {
        [
            Vec2::new(x, y),
            Vec2::new(x + 1.0, y),
            Vec2::new(x, y + 1.0),
        ]
    }
}

/// Index of cell `(i, j, inverted)`: row `i` holds `2 (n - i) - 1` cells, upright and
/// inverted alternating, after `2 n i - i^2` cells of the rows before it.
#[inline]
fn index(n: usize, i: usize, j: usize, inverted: bool) -> usize {
    2 * n * i - i * i + 2 * j + inverted as usize
}

/// The inverse of [`index`].
#[inline]
fn cell_at(n: usize, k: usize) -> (usize, usize, bool) {
    let mut i = 0;
    while i + 1 < n && index(n, i + 1, 0, false) <= k {
        i += 1;
    }
    let r = k - index(n, i, 0, false);
    (i, r / 2, r % 2 == 1)
}

/// The cell holding barycentrics `b` (weights of e1, e2), clamped onto the triangle.
#[inline]
fn cell_of(n: usize, b: Vec2) -> usize {
    let (x, y) = (
        (b.x * n as f32).clamp(0.0, n as f32),
        (b.y * n as f32).clamp(0.0, n as f32),
    );
    let i = (x.floor() as usize).min(n - 1);
    let j = (y.floor() as usize).min(n - 1 - i);
    let inverted = (x - i as f32) + (y - j as f32) > 1.0 && i + j + 1 < n;
    index(n, i, j, inverted)
}

/// Barycentrics in a cell from `u` (uniform in the cell's area).
#[inline]
fn point_in_cell(n: usize, k: usize, u: Vec2) -> Vec2 {
    let (i, j, inv) = cell_at(n, k);
    let [a, b, c] = corners(i, j, inv);
    let s = uniform_triangle(u);
    (a + (b - a) * s.x + (c - a) * s.y) / n as f32
}

/// How many texels (or checkerboard tiles, times 16) the triangle with texture
/// coordinates `uv` covers.
fn texels_covered(texture: &Texture, uv: [Vec2; 3]) -> f64 {
    let (m, scale) = match texture {
        Texture::Bitmap(b) => (b.to_uv.m, (b.image.width as f64) * (b.image.height as f64)),
        Texture::Checkerboard { to_uv, .. } => (to_uv.m, 64.0),
    };
    let lin = |d: Vec2| Vec2::new(m[0][0] * d.x + m[0][1] * d.y, m[1][0] * d.x + m[1][1] * d.y);
    let (a, b) = (lin(uv[1] - uv[0]), lin(uv[2] - uv[0]));
    let area = 0.5 * ((a.x * b.y - a.y * b.x) as f64).abs();
    if area.is_finite() {
        area * scale
    } else {
        0.0
    }
}

impl TexturedTriangle {
    /// The light of triangle (a, b, c) with texture coordinates `uv` at its vertices, or
    /// `None` when its area is not a positive normal f32.
    pub fn new(a: Vec3, b: Vec3, c: Vec3, uv: [Vec2; 3], texture: Arc<Texture>) -> Option<Self> {
        let (e1, e2) = (b - a, c - a);
        let cross = e1.cross(e2);
        let area = 0.5 * cross.length();
        if !(area > 0.0 && (1.0 / area).is_finite()) {
            return None;
        }
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let den = d11 * d22 - d12 * d12;
        let (d1, d2) = ((e1 * d22 - e2 * d12) / den, (e2 * d11 - e1 * d12) / den);
        let texels = texels_covered(&texture, uv);
        let n = (texels.sqrt().ceil() as usize).clamp(1, MAX_CELLS_PER_EDGE);
        let cells = n * n;
        let per_cell = ((2.0 * texels / cells as f64).ceil() as usize).clamp(4, 64);
        let uv_at = |bary: Vec2| uv[0] + (uv[1] - uv[0]) * bary.x + (uv[2] - uv[0]) * bary.y;
        let weights: Vec<f64> = (0..cells)
            .map(|k| {
                let sum: f64 = (0..per_cell)
                    .map(|s| {
                        // A stratified, golden-ratio lattice over the cell.
                        let u = Vec2::new(
                            (s as f32 + 0.5) / per_cell as f32,
                            (0.5 + s as f32 * 0.618_034).fract(),
                        );
                        let c = texture.eval(uv_at(point_in_cell(n, k, u)));
                        let m = ((c.x + c.y + c.z) / 3.0) as f64;
                        if m.is_finite() {
                            m.max(0.0)
                        } else {
                            0.0
                        }
                    })
                    .sum();
                sum / per_cell as f64
            })
            .collect();
        let integral = weights.iter().sum::<f64>() * area as f64 / cells as f64;
        Some(TexturedTriangle {
            p0: a,
            e1,
            e2,
            frame: Frame::from_z(cross.normalize()),
            uv,
            texture,
            n,
            cells: Cells::new(&weights, DEFENSIVE),
            cell_density: cells as f32 / area,
            integral: integral as f32,
            d1,
            d2,
        })
    }

    /// Cells along each edge.
    pub fn cells_per_edge(&self) -> usize {
        self.n
    }

    /// The integral over the triangle of the radiance's mean channel (W / sr per unit
    /// projected area, times area): the light's power is pi times it.
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// Barycentrics (weights of e1, e2) of a point of the triangle's plane.
    #[inline]
    pub fn barycentrics(&self, x: Vec3) -> Vec2 {
        let v = x - self.p0;
        Vec2::new(v.dot(self.d1), v.dot(self.d2))
    }

    /// The texture coordinates at barycentrics `b`.
    #[inline]
    fn uv_at(&self, b: Vec2) -> Vec2 {
        let uv = self.uv[0] + (self.uv[1] - self.uv[0]) * b.x + (self.uv[2] - self.uv[0]) * b.y;
        if uv.is_finite() {
            uv
        } else {
            Vec2::ZERO
        }
    }

    /// The area density with which [`Self::sample`] picks points at barycentrics `b`.
    #[inline]
    fn pdf_at(&self, b: Vec2) -> f32 {
        self.cells.pmf(cell_of(self.n, b)) * self.cell_density
    }

    /// The area density with which [`Self::sample`] picks `x` (a point of the triangle).
    #[inline]
    pub fn pdf_a(&self, x: Vec3) -> f32 {
        self.pdf_at(self.barycentrics(x))
    }

    /// The radiance at `x` (a point of the triangle), on its front side.
    #[inline]
    pub fn radiance_at(&self, x: Vec3) -> Rgb {
        self.texture.eval(self.uv_at(self.barycentrics(x)))
    }

    /// A point, its area pdf and its radiance, from `u`: a cell by its weight, then a
    /// uniform point in it.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec3, f32, Rgb) {
        let (k, ux) = self.cells.sample(u.x);
        let b = point_in_cell(self.n, k, Vec2::new(ux, u.y));
        let x = self.p0 + self.e1 * b.x + self.e2 * b.y;
        (x, self.pdf_at(b), self.texture.eval(self.uv_at(b)))
    }

    /// The cell distribution and the cells along each edge (for the MIS oracle, which
    /// re-derives the pdf from them).
    #[cfg(test)]
    pub(crate) fn sampling_parts(&self) -> (&Cells, usize) {
        (&self.cells, self.n)
    }

    /// The same light with its pdf `factor` times what it samples (for the MIS oracle's
    /// test that it notices).
    #[cfg(test)]
    pub(crate) fn with_wrong_pdf(&self, factor: f32) -> TexturedTriangle {
        TexturedTriangle {
            cell_density: self.cell_density * factor,
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::Image;
    use crate::math::rng::Rng;
    use crate::texture::{Bitmap, Filter, UvTransform, Wrap};

    /// A 8 x 4 bitmap whose texels grow along u and are zero in one corner.
    pub(crate) fn ramp_texture() -> Arc<Texture> {
        let mut image = Image::new(8, 4);
        for (k, p) in image.data.iter_mut().enumerate() {
            let (x, y) = (k % 8, k / 8);
            let v = if x < 2 && y < 2 { 0.0 } else { 1.0 + x as f32 };
            *p = Rgb::new(v, 0.5 * v, 0.25 + 0.1 * y as f32);
        }
        Arc::new(Texture::Bitmap(Bitmap {
            image,
            filter: Filter::Bilinear,
            wrap: Wrap::Repeat,
            to_uv: UvTransform::IDENTITY,
        }))
    }

    fn triangle() -> TexturedTriangle {
        TexturedTriangle::new(
            Vec3::new(-1.0, 0.2, 0.0),
            Vec3::new(1.5, 0.0, 0.3),
            Vec3::new(-0.5, 1.0, -0.2),
            [
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 1.0),
            ],
            ramp_texture(),
        )
        .unwrap()
    }

    /// Cell indices: `cell_at` inverts `index`, the cells tile the triangle (a cell's
    /// centroid lies in that cell), and they number n^2.
    #[test]
    fn cells_tile_the_triangle() {
        for n in [1, 2, 3, 7, 32] {
            let mut count = 0;
            for i in 0..n {
                for j in 0..n - i {
                    for inv in [false, true] {
                        if inv && i + j + 1 >= n {
                            continue;
                        }
                        let k = index(n, i, j, inv);
                        assert_eq!(cell_at(n, k), (i, j, inv), "n {n} cell {k}");
                        let c = corners(i, j, inv);
                        let centroid = (c[0] + c[1] + c[2]) / (3.0 * n as f32);
                        assert_eq!(cell_of(n, centroid), k);
                        count += 1;
                    }
                }
            }
            assert_eq!(count, n * n);
        }
    }

    /// Sampling: the pdf of the sampled point equals its cell's probability times
    /// n^2 / area, it integrates to 1 over the triangle (uniform points, pdf * area has
    /// mean 1, 5 sigma), and a chi-square test over the cells: the histogram of sampled
    /// cells against pmf, with the cells of expected count below 5 pooled (p = 1e-4:
    /// the statistic below the 0.9999 quantile, by Wilson-Hilferty).
    #[test]
    fn sampling_matches_the_pdf() {
        let t = triangle();
        let n = t.cells_per_edge();
        assert!(n > 1, "the texture covers {n} cells per edge");
        let area = 0.5 * t.e1.cross(t.e2).length();
        let mut rng = Rng::new(41, 0, 0);
        let draws = 400_000;
        let mut hist = vec![0usize; n * n];
        for _ in 0..draws {
            let (x, pdf, l) = t.sample(rng.next_vec2());
            let b = t.barycentrics(x);
            assert!(b.x >= -1e-5 && b.y >= -1e-5 && b.x + b.y <= 1.0 + 1e-5);
            assert!(
                (t.pdf_a(x) - pdf).abs() <= 1e-3 * pdf,
                "{} vs {pdf}",
                t.pdf_a(x)
            );
            assert!((t.radiance_at(x) - l).abs().max_element() < 1e-3);
            hist[cell_of(n, b)] += 1;
        }
        let (mut chi2, mut dof, mut pool_obs, mut pool_exp) = (0.0f64, 0usize, 0.0, 0.0);
        for (k, &observed) in hist.iter().enumerate().take(n * n) {
            let e = t.cells.pmf(k) as f64 * draws as f64;
            if e < 5.0 {
                pool_obs += observed as f64;
                pool_exp += e;
            } else {
                chi2 += (observed as f64 - e).powi(2) / e;
                dof += 1;
            }
        }
        if pool_exp > 0.0 {
            chi2 += (pool_obs - pool_exp).powi(2) / pool_exp;
            dof += 1;
        }
        let k = (dof - 1) as f64;
        let z = 3.719; // the 0.9999 quantile of the standard normal
        let limit = k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3);
        assert!(chi2 < limit, "chi2 {chi2} over {dof} cells, limit {limit}");
        let values: Vec<f64> = (0..200_000)
            .map(|_| {
                let b = uniform_triangle(rng.next_vec2());
                t.pdf_a(t.p0 + t.e1 * b.x + t.e2 * b.y) as f64 * area as f64
            })
            .collect();
        let (mean, sigma) = crate::light::testing::mean_and_sigma(&values);
        assert!((mean - 1.0).abs() < 5.0 * sigma, "{mean} +- {sigma}");
    }

    /// The estimated integral of the radiance is the Monte Carlo integral of the
    /// texture's mean channel over the triangle (uniform points, 5 sigma plus 2 % for the
    /// cells' quadrature), and importance sampling lowers the variance of that estimate.
    #[test]
    fn integral_matches_the_texture() {
        let t = triangle();
        let area = 0.5 * t.e1.cross(t.e2).length() as f64;
        let mean_c = |c: Rgb| ((c.x + c.y + c.z) / 3.0) as f64;
        let mut rng = Rng::new(42, 0, 0);
        let uniform: Vec<f64> = (0..100_000)
            .map(|_| {
                let b = uniform_triangle(rng.next_vec2());
                mean_c(t.radiance_at(t.p0 + t.e1 * b.x + t.e2 * b.y)) * area
            })
            .collect();
        let (m, s) = crate::light::testing::mean_and_sigma(&uniform);
        let est = t.integral() as f64;
        assert!((est - m).abs() < 5.0 * s + 0.02 * m, "{est} vs {m} +- {s}");
        let sampled: Vec<f64> = (0..100_000)
            .map(|_| {
                let (_, pdf, l) = t.sample(rng.next_vec2());
                mean_c(l) / pdf as f64
            })
            .collect();
        let (m2, s2) = crate::light::testing::mean_and_sigma(&sampled);
        assert!(
            (m2 - m).abs() < 5.0 * (s * s + s2 * s2).sqrt(),
            "{m2} vs {m}"
        );
        assert!(s2 < s, "importance sampling: sigma {s2} vs uniform {s}");
    }
}
