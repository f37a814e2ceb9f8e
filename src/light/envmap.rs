//! The image-based environment map ([`EnvMap`]): Mitsuba 3's `envmap` lookup (bilinear,
//! periodic in longitude, rows from pole to pole) and its importance sampling by a
//! piecewise-bilinear density whose pdf is exactly what is sampled.

use crate::math::{Frame, Rgb, Vec2, Vec3, INV_PI, PI};

/// A latitude-longitude environment map with its importance-sampling distribution.
///
/// Mapping (Mitsuba 3's `envmap`): in the map's local frame (`frame`, Mitsuba's
/// `to_world` rotation) the direction `d` towards the environment has
/// `u = atan2(d.x, -d.z) / (2 pi)` (wrapped into [0, 1)) and `v = acos(d.y) / pi`.
///
/// Lookup: the `W x H` texels are the vertices of a bilinear interpolant. Column `c` sits
/// at `u = (c + 1/2) / W` (the pixel centres; column `W` is column 0 again, so the seam
/// at `u = 0` interpolates between the last and the first column), row `r` at
/// `v = r / (H - 1)` (row 0 on the +y pole, row `H - 1` on the -y pole; no clamping is
/// needed in v). So a direction falls in the cell with lower corner
/// `(floor(x), floor(y))`, `x = (u - 1/(2W)) mod 1 * W`, `y = v (H - 1)`.
///
/// Sampling: the density in (u, v) is the bilinear interpolant of the vertex weights
/// `(luminance + floor) * sin(theta_r)` (`theta_r` the row's polar angle; Mitsuba weighs
/// its vertices by `luminance * sin(theta_r)`, the floor keeps every texel with colour
/// sampleable), normalised over the square. A cell is chosen with probability equal to
/// its integral (a marginal over cell rows, a conditional per row), then (x, y) inside it
/// by inverting the bilinear density exactly (y from the linear marginal, x from the
/// linear conditional). The solid-angle pdf is `p(u, v) / (2 pi^2 sin theta)`; it is zero
/// at the poles.
#[derive(Clone)]
pub struct EnvMap {
    width: usize,
    height: usize,
    /// Radiance per texel (already scaled), row-major, top row first.
    radiance: Vec<Rgb>,
    /// Local frame of the map: `to_local(world direction)` gives Mitsuba's local `d`.
    frame: Frame,
    /// Sampling weight per texel (vertex of the interpolant), row-major.
    weight: Vec<f32>,
    /// Cumulative distribution over the `H - 1` rows of cells (last = 1).
    row_cdf: Vec<f32>,
    /// Cumulative distribution over the `W` cells of each row of cells.
    col_cdf: Vec<f32>,
    /// `1 / integral of the interpolated weights over [0, 1]^2`: p(u, v) is the
    /// interpolated weight times this.
    inv_norm: f32,
    /// Integral of the mean channel of the interpolated radiance over the sphere.
    integral: f32,
}

impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "EnvMap {{ {}x{}, frame: {:?} }}",
            self.width, self.height, self.frame
        )
    }
}

/// Index of the first entry of the cumulative distribution `cdf` greater than `u`, and
/// `u` remapped into [0, 1) inside that entry.
fn sample_cdf(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len();
    let i = cdf.partition_point(|&c| c <= u).min(n - 1);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let w = cdf[i] - lo;
    let f = if w > 0.0 {
        ((u - lo) / w).clamp(0.0, 0.999_999)
    } else {
        0.5
    };
    (i, f)
}

/// The t in [0, 1] at which the cumulative distribution of the density proportional to
/// `(1 - t) a + t b` (a, b >= 0) reaches `u`: the root of
/// `a t + (b - a) t^2 / 2 = u (a + b) / 2`, in the form that stays exact when a = b.
#[inline]
fn sample_linear(u: f32, a: f32, b: f32) -> f32 {
    let num = u * (a + b);
    let den = a + ((1.0 - u) * a * a + u * b * b).max(0.0).sqrt();
    if den > 0.0 {
        (num / den).clamp(0.0, 1.0)
    } else {
        u
    }
}

/// A cell of the interpolant and the position inside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CellPoint {
    /// Column of the left corners (the right ones are `(c + 1) mod W`).
    pub c: usize,
    /// Row of the upper corners (the lower ones are `r + 1`).
    pub r: usize,
    /// Position in the cell, each in [0, 1].
    pub fx: f32,
    pub fy: f32,
}

impl EnvMap {
    /// An environment map from `radiance` (row-major, top row first, `width * height`
    /// texels, multiplied by `scale`) whose local frame is `frame` (local x, y, z axes
    /// in world space; orthonormal). `None` when the size does not match or is below
    /// Mitsuba's minimum of 2 x 3 texels.
    pub fn new(
        width: usize,
        height: usize,
        radiance: Vec<Rgb>,
        scale: f32,
        frame: Frame,
    ) -> Option<EnvMap> {
        if width < 2 || height < 3 || radiance.len() != width * height {
            return None;
        }
        let clean = |x: f32| if x.is_finite() { x.max(0.0) } else { 0.0 };
        let radiance: Vec<Rgb> = radiance
            .into_iter()
            .map(|c| {
                let c = c * scale;
                Rgb::new(clean(c.x), clean(c.y), clean(c.z))
            })
            .collect();
        let lum: Vec<f64> = radiance
            .iter()
            .map(|&c| crate::math::luminance(c).max(0.0) as f64)
            .collect();
        let mean_lum = lum.iter().sum::<f64>() / lum.len() as f64;
        // The floor keeps every texel sampleable (texels with colour but ~zero luminance).
        let floor = if mean_lum > 0.0 { 1e-2 * mean_lum } else { 1.0 };
        let d_theta = std::f64::consts::PI / (height - 1) as f64;
        let weight: Vec<f64> = (0..width * height)
            .map(|i| (lum[i] + floor) * ((i / width) as f64 * d_theta).sin().max(0.0))
            .collect();
        let (row_cdf, col_cdf, total) = cell_distribution(&weight, width, height);
        if !(total > 0.0) {
            return None;
        }
        let integral = sphere_integral(&radiance, width, height);
        Some(EnvMap {
            width,
            height,
            radiance,
            frame,
            weight: weight.iter().map(|&w| w as f32).collect(),
            row_cdf,
            col_cdf,
            // total is the sum of the cells' mean corner weights; each cell has area
            // 1 / (W (H - 1)) in (u, v)
            inv_norm: ((width * (height - 1)) as f64 / total) as f32,
            integral: integral as f32,
        })
    }

    /// A map of one constant radiance (`width x height` texels, at least 2 x 3, identity
    /// frame).
    pub fn constant(width: usize, height: usize, radiance: Rgb) -> EnvMap {
        EnvMap::new(
            width.max(2),
            height.max(3),
            vec![radiance; width.max(2) * height.max(3)],
            1.0,
            EnvMap::identity_frame(),
        )
        .expect("a map of at least 2 x 3 texels")
    }

    /// The identity local frame (Mitsuba's default `to_world`).
    pub fn identity_frame() -> Frame {
        Frame {
            x: Vec3::X,
            y: Vec3::Y,
            z: Vec3::Z,
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The cell of the interpolant that the world direction `dir` (towards the
    /// environment) falls in, and `sin theta` of `dir` in the map's frame.
    pub(crate) fn cell_of(&self, dir: Vec3) -> (CellPoint, f32) {
        let d = self.frame.to_local(dir).normalize();
        let u = d.x.atan2(-d.z) * (0.5 * INV_PI);
        let v = d.y.clamp(-1.0, 1.0).acos() * INV_PI;
        let (w, h) = (self.width as f32, self.height as f32);
        // longitude: texel centres, periodic
        let mut x = (u - 0.5 / w) * w;
        x -= (x / w).floor() * w;
        let c = (x.max(0.0) as usize).min(self.width - 1);
        // latitude: rows from pole to pole
        let y = v * (h - 1.0);
        let r = (y.max(0.0) as usize).min(self.height - 2);
        let cell = CellPoint {
            c,
            r,
            fx: (x - c as f32).clamp(0.0, 1.0),
            fy: (y - r as f32).clamp(0.0, 1.0),
        };
        (cell, (d.x * d.x + d.z * d.z).sqrt())
    }

    /// The four corner indices of a cell: (upper left, upper right, lower left, lower
    /// right).
    #[inline]
    fn corners(&self, c: usize, r: usize) -> [usize; 4] {
        let c1 = if c + 1 == self.width { 0 } else { c + 1 };
        let (top, bottom) = (r * self.width, (r + 1) * self.width);
        [top + c, top + c1, bottom + c, bottom + c1]
    }

    /// Bilinear interpolation of `value` over the corners of `p` (as `a + (b - a) f`, so
    /// that equal corners give their value exactly).
    #[inline]
    fn bilinear<T>(&self, p: &CellPoint, value: impl Fn(usize) -> T) -> T
    where
        T: Copy
            + std::ops::Mul<f32, Output = T>
            + std::ops::Add<Output = T>
            + std::ops::Sub<Output = T>,
    {
        let [i00, i10, i01, i11] = self.corners(p.c, p.r);
        let lerp = |a: T, b: T, f: f32| a + (b - a) * f;
        let top = lerp(value(i00), value(i10), p.fx);
        let bottom = lerp(value(i01), value(i11), p.fx);
        lerp(top, bottom, p.fy)
    }

    /// Radiance arriving from the world direction `dir` (towards the environment).
    pub fn lookup(&self, dir: Vec3) -> Rgb {
        let (p, _) = self.cell_of(dir);
        self.bilinear(&p, |i| self.radiance[i])
    }

    /// Radiance and solid-angle pdf of [`EnvMap::sample`] for the direction `dir`.
    pub fn eval(&self, dir: Vec3) -> (Rgb, f32) {
        let (p, sin_t) = self.cell_of(dir);
        let pdf_uv = self.bilinear(&p, |i| self.weight[i]) * self.inv_norm;
        let pdf = if sin_t > 0.0 {
            pdf_uv / (2.0 * PI * PI * sin_t)
        } else {
            0.0
        };
        (
            self.bilinear(&p, |i| self.radiance[i]),
            if pdf.is_finite() { pdf } else { 0.0 },
        )
    }

    /// Solid-angle pdf of [`EnvMap::sample`] producing `dir`.
    pub fn pdf_w(&self, dir: Vec3) -> f32 {
        self.eval(dir).1
    }

    /// A world direction towards the environment, distributed as described on the type.
    pub fn sample(&self, u: Vec2) -> Vec3 {
        // the cell, in proportion to its integral
        let (r, uy) = sample_cdf(&self.row_cdf, u.y);
        let row = &self.col_cdf[r * self.width..(r + 1) * self.width];
        let (c, ux) = sample_cdf(row, u.x);
        // inside the cell: y from the linear marginal, x from the linear conditional
        let [i00, i10, i01, i11] = self.corners(c, r);
        let w = |i: usize| self.weight[i];
        let fy = sample_linear(uy, 0.5 * (w(i00) + w(i10)), 0.5 * (w(i01) + w(i11)));
        let left = w(i00) * (1.0 - fy) + w(i01) * fy;
        let right = w(i10) * (1.0 - fy) + w(i11) * fy;
        let fx = sample_linear(ux, left, right);
        let uu = (c as f32 + fx + 0.5) / self.width as f32;
        let vv = (r as f32 + fy) / (self.height - 1) as f32;
        let phi = 2.0 * PI * uu;
        let theta = PI * vv;
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        self.frame.to_world(Vec3::new(sp * st, ct, -cp * st))
    }

    /// Integral over the sphere of the mean channel of the interpolated radiance.
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// The texels' sampling weights (row-major) and the map's frame, for tests that
    /// re-derive the pdf.
    #[cfg(test)]
    pub(crate) fn sampling_parts(&self) -> (&[f32], Frame) {
        (&self.weight, self.frame)
    }

    /// The same map with its pdf (not its sampling) multiplied by `factor`: a
    /// deliberately wrong map that the oracle must reject.
    #[cfg(test)]
    pub(crate) fn with_wrong_pdf(&self, factor: f32) -> EnvMap {
        EnvMap {
            inv_norm: self.inv_norm * factor,
            ..self.clone()
        }
    }
}

/// The cells' discrete distribution from the vertex weights: the cumulative distribution
/// over rows of cells, over the cells of each row, and the sum of the cells' masses (the
/// mean of their four corners).
fn cell_distribution(weight: &[f64], width: usize, height: usize) -> (Vec<f32>, Vec<f32>, f64) {
    let mass = |c: usize, r: usize| {
        let c1 = (c + 1) % width;
        let (t, b) = (r * width, (r + 1) * width);
        0.25 * (weight[t + c] + weight[t + c1] + weight[b + c] + weight[b + c1])
    };
    let total: f64 = (0..height - 1)
        .flat_map(|r| (0..width).map(move |c| (c, r)))
        .map(|(c, r)| mass(c, r))
        .sum();
    let mut row_cdf = Vec::with_capacity(height - 1);
    let mut col_cdf = Vec::with_capacity(width * (height - 1));
    let mut acc_rows = 0.0f64;
    for r in 0..height - 1 {
        let row_sum: f64 = (0..width).map(|c| mass(c, r)).sum();
        let mut acc = 0.0f64;
        for c in 0..width {
            acc += mass(c, r);
            col_cdf.push(if row_sum > 0.0 {
                (acc / row_sum) as f32
            } else {
                (c + 1) as f32 / width as f32
            });
        }
        if let Some(last) = col_cdf.last_mut() {
            *last = 1.0;
        }
        acc_rows += row_sum;
        row_cdf.push(if total > 0.0 {
            (acc_rows / total) as f32
        } else {
            1.0
        });
    }
    if let Some(last) = row_cdf.last_mut() {
        *last = 1.0;
    }
    (row_cdf, col_cdf, total)
}

/// Integral over the sphere of the mean channel of the bilinear radiance, exact for the
/// interpolant: across a cell the interpolant is linear in theta between its two rows,
/// and `sin theta` is integrated against each row's hat in closed form.
fn sphere_integral(radiance: &[Rgb], width: usize, height: usize) -> f64 {
    let mean = |i: usize| {
        let l = radiance[i];
        (l.x as f64 + l.y as f64 + l.z as f64) / 3.0
    };
    let d_phi = 2.0 * std::f64::consts::PI / width as f64;
    let d_theta = std::f64::consts::PI / (height - 1) as f64;
    let mut integral = 0.0;
    for r in 0..height - 1 {
        let (t0, t1) = (r as f64 * d_theta, (r + 1) as f64 * d_theta);
        // int_t0^t1 sin, and the part of it weighted by the lower row's hat
        let whole = t0.cos() - t1.cos();
        let lower = (t1.sin() - t0.sin()) / d_theta - t1.cos();
        let upper = whole - lower;
        for c in 0..width {
            let c1 = (c + 1) % width;
            // the interpolant's mean over the cell's width, per row
            let top = 0.5 * (mean(r * width + c) + mean(r * width + c1));
            let bottom = 0.5 * (mean((r + 1) * width + c) + mean((r + 1) * width + c1));
            integral += d_phi * (top * upper + bottom * lower);
        }
    }
    integral
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    /// The gradient texel (column x, row y) of [`test_map`] before its scale of 2.
    fn gradient(x: usize, y: usize) -> Rgb {
        Rgb::new(0.1 + 0.05 * x as f32, 0.2, 0.05 * y as f32)
    }

    /// A 16 x 8 map: a dim gradient with one bright texel (column 11, row 2), scaled by 2,
    /// in a rotated frame.
    fn test_map() -> EnvMap {
        let (w, h) = (16, 8);
        let px: Vec<Rgb> = (0..w * h)
            .map(|i| match (i % w, i / w) {
                (11, 2) => Rgb::new(400.0, 300.0, 200.0),
                (x, y) => gradient(x, y),
            })
            .collect();
        let frame = Frame::from_z(Vec3::new(0.3, -0.4, 1.0).normalize());
        EnvMap::new(w, h, px, 2.0, frame).unwrap()
    }

    /// The world direction of the map coordinates (u, v) (Mitsuba's mapping).
    fn direction(map: &EnvMap, u: f32, v: f32) -> Vec3 {
        let (phi, theta) = (2.0 * PI * u, PI * v);
        let local = Vec3::new(
            phi.sin() * theta.sin(),
            theta.cos(),
            -phi.cos() * theta.sin(),
        );
        map.frame.to_world(local)
    }

    fn close(a: Rgb, b: Rgb, tol: f32) -> bool {
        (a - b).abs().max_element() <= tol * b.abs().max_element().max(1.0)
    }

    /// Texel (c, r) is the radiance at u = (c + 1/2) / W, v = r / (H - 1); between texels
    /// the radiance is their bilinear interpolation, across the seam too (computed by
    /// hand); the seam is continuous; the +y axis (local) is row 0.
    #[test]
    fn lookup_is_bilinear_between_texel_centres() {
        let map = test_map();
        let (w, h) = (16, 8);
        for r in 1..h - 1 {
            for c in 0..w {
                let u = (c as f32 + 0.5) / w as f32;
                let v = r as f32 / (h - 1) as f32;
                let expect = if (c, r) == (11, 2) {
                    Rgb::new(800.0, 600.0, 400.0)
                } else {
                    gradient(c, r) * 2.0
                };
                let got = map.lookup(direction(&map, u, v));
                // f32 positions are off the centre by ~1e-6 of a texel (the bright one shows)
                assert!(close(got, expect, 1e-3), "{c} {r}: {got} vs {expect}");
            }
        }
        // x = 15.25 (a quarter of the way from the last column to the first), y = 2.6:
        // red 0.75 * 0.85 + 0.25 * 0.1, green 0.2, blue 0.4 * 0.10 + 0.6 * 0.15, times 2
        let got = map.lookup(direction(&map, 15.75 / 16.0, 2.6 / 7.0));
        assert!(close(got, Rgb::new(1.325, 0.4, 0.26), 1e-4), "{got}");
        // beside the bright texel: (11.5, 2.25) mixes texels (11|12, 2|3)
        let got = map.lookup(direction(&map, 12.0 / 16.0, 2.25 / 7.0));
        let expect = (Rgb::new(400.0, 300.0, 200.0) * 0.375
            + gradient(12, 2) * 0.375
            + (gradient(11, 3) + gradient(12, 3)) * 0.125)
            * 2.0;
        assert!(close(got, expect, 1e-4), "{got} vs {expect}");
        // the seam at u = 0 is continuous
        let (a, b) = (
            map.lookup(direction(&map, 1e-5, 0.4)),
            map.lookup(direction(&map, 1.0 - 1e-5, 0.4)),
        );
        assert!(close(a, b, 1e-3), "{a} vs {b}");
        assert_eq!(
            map.cell_of(map.frame.to_world(Vec3::new(0.0, 0.999, 0.01)))
                .0
                .r,
            0
        );
    }

    /// The mass of the pdf over each quarter of each cell, by the 2 x 2 midpoint rule in
    /// (u, v) (exact for the bilinear density p(u, v) = pdf_w 2 pi^2 sin theta), in
    /// the order quarter-column-major within rows of quarters.
    fn quarter_masses(map: &EnvMap) -> Vec<f64> {
        let (nx, ny) = (2 * map.width, 2 * (map.height - 1));
        let mut masses = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let mut m = 0.0f64;
                for (a, b) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    let x = (i as f64 + a) / nx as f64;
                    let y = (j as f64 + b) / ny as f64;
                    let u = (x + 0.5 / map.width as f64) as f32;
                    let v = y as f32;
                    let d = direction(map, u, v);
                    let sin_t = (PI * v).sin() as f64;
                    let p_uv = map.pdf_w(d) as f64 * 2.0 * (PI as f64).powi(2) * sin_t;
                    m += 0.25 * p_uv / (nx * ny) as f64;
                }
                masses.push(m);
            }
        }
        masses
    }

    /// The bin of [`quarter_masses`] that the direction `d` falls in.
    fn quarter_of(map: &EnvMap, d: Vec3) -> usize {
        let (p, _) = map.cell_of(d);
        let qx = 2 * p.c + usize::from(p.fx >= 0.5);
        let qy = 2 * p.r + usize::from(p.fy >= 0.5);
        qy * 2 * map.width + qx
    }

    /// Pearson's chi-square of `n` samples of `sample` binned by [`quarter_of`] against
    /// the masses (bins with an expected count below 5 pooled), and its degrees of
    /// freedom.
    fn chi_square(map: &EnvMap, masses: &[f64], sample: impl Fn(Vec2) -> Vec3) -> (f64, f64) {
        let n = 200_000;
        let mut counts = vec![0.0f64; masses.len()];
        let mut rng = Rng::new(41, 0, 0);
        for _ in 0..n {
            counts[quarter_of(map, sample(rng.next_vec2()))] += 1.0;
        }
        let (mut chi2, mut dof) = (0.0, -1.0);
        let (mut pooled_e, mut pooled_o) = (0.0, 0.0);
        for (m, o) in masses.iter().zip(&counts) {
            let e = m * n as f64;
            if e < 5.0 {
                pooled_e += e;
                pooled_o += o;
            } else {
                chi2 += (o - e) * (o - e) / e;
                dof += 1.0;
            }
        }
        if pooled_e > 0.0 {
            chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
            dof += 1.0;
        }
        (chi2, dof)
    }

    /// The pdf integrates to one (exactly, by quadrature), and sampling follows it:
    /// chi-square over quarter cells (so the distribution inside a cell counts), below
    /// the 1e-4 quantile bound dof + 5.5 sqrt(2 dof); a sampler that is uniform inside
    /// each cell fails the same test.
    #[test]
    fn sampling_follows_the_pdf() {
        let map = test_map();
        let masses = quarter_masses(&map);
        let total: f64 = masses.iter().sum();
        assert!((total - 1.0).abs() < 1e-4, "pdf integrates to {total}");
        let (chi2, dof) = chi_square(&map, &masses, |u| map.sample(u));
        let bound = dof + 5.5 * (2.0 * dof).sqrt();
        assert!(chi2 < bound, "chi2 {chi2} dof {dof}");
        // uniform inside the chosen cell: same cell masses, wrong density inside
        let uniform_inside = |u: Vec2| {
            let (r, uy) = sample_cdf(&map.row_cdf, u.y);
            let row = &map.col_cdf[r * map.width..(r + 1) * map.width];
            let (c, ux) = sample_cdf(row, u.x);
            let uu = (c as f32 + ux + 0.5) / map.width as f32;
            let vv = (r as f32 + uy) / (map.height - 1) as f32;
            direction(&map, uu, vv)
        };
        let (chi2, dof) = chi_square(&map, &masses, uniform_inside);
        assert!(
            chi2 > dof + 5.5 * (2.0 * dof).sqrt(),
            "chi2 {chi2} dof {dof}"
        );
    }

    /// The integral behind the light's power is exact for the interpolant: a constant
    /// map gives 4 pi L, and the test map's matches a fine quadrature of its lookup.
    #[test]
    fn integral_of_the_interpolant() {
        let c = EnvMap::constant(5, 4, Rgb::new(0.5, 1.0, 1.5));
        assert!((c.integral() - 4.0 * PI).abs() < 1e-4 * 4.0 * PI);
        let map = test_map();
        let (nu, nv) = (640, 560);
        let mut sum = 0.0f64;
        for j in 0..nv {
            for i in 0..nu {
                let u = (i as f32 + 0.5) / nu as f32;
                let v = (j as f32 + 0.5) / nv as f32;
                let l = map.lookup(direction(&map, u, v));
                let mean = (l.x + l.y + l.z) as f64 / 3.0;
                sum += mean * (PI * v).sin() as f64;
            }
        }
        let quad = sum * 2.0 * (PI as f64).powi(2) / (nu * nv) as f64;
        let exact = map.integral() as f64;
        assert!((quad - exact).abs() < 2e-3 * exact, "{quad} vs {exact}");
    }

    #[test]
    fn linear_inversion() {
        for (a, b) in [(1.0, 1.0), (0.0, 2.0), (3.0, 0.0), (0.2, 5.0)] {
            for k in 0..=10 {
                let u = k as f32 / 10.0;
                let t = sample_linear(u, a, b);
                let cdf = (a * t + 0.5 * (b - a) * t * t) / (0.5 * (a + b));
                assert!((cdf - u).abs() < 1e-5, "{a} {b} {u}: {t} {cdf}");
            }
        }
        assert!(EnvMap::new(2, 2, vec![Rgb::ONE; 4], 1.0, EnvMap::identity_frame()).is_none());
    }
}
