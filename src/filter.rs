//! Reconstruction filters: Mitsuba 3's `rfilter` plugins (`box`, `tent`, `gaussian`,
//! `mitchell`, `catmullrom`, `lanczos`) with its parameters and defaults, and how the
//! renderer applies them to camera samples and to light-tracing splats.
//!
//! A 2D filter is the separable product f(x) f(y) of the 1D filter, as in Mitsuba. Pixel
//! (i, j), centred at c = (i + 1/2, j + 1/2) in raster units, measures
//!
//! ```text
//! I_ij = ∫ W_ij(x) L(x) dx,   W_ij(x) = f(x - c_x) f(y - c_y) / (∫f)^2
//! ```
//!
//! over the image plane (raster units, where the camera's pdfs have unit density per
//! pixel). This is the limit of Mitsuba's weighted average of splatted samples; here it
//! is estimated without splatting camera samples:
//!
//! - **Camera sub-paths** (filter importance sampling): one per pixel, through the pixel
//!   centre plus an offset drawn per axis from a tabulated distribution of |f| (piecewise
//!   constant over [`TABLE_BINS`] bins of [-r, r]), the pixel's whole contribution
//!   multiplied by the weight f(x) / (pdf(x) ∫f) per axis. Its expectation is ∫ f L / ∫f
//!   exactly, whatever the table's resolution (every bin has a positive probability), and
//!   negative lobes are handled by the weight's sign.
//! - **Light-tracing splats** (t = 1): a light vertex that projects to raster point x adds
//!   its contribution to every pixel whose support contains x, times W_ij(x) (the same
//!   normalisation). Points up to r - 1/2 outside the image still reach the border
//!   pixels, as those pixels' camera samples do ([`ImageFilter::margin`]).
//!
//! The weight is applied after a contribution is formed: it may be negative, the
//! radiance never is.
//!
//! The box filter (f = 1 on [-1/2, 1/2)) is the renderer's historical route on both
//! sides: a uniform jitter inside the pixel with weight 1, and a splat into the pixel that
//! contains x. [`ImageFilter::sample_raster`] and [`ImageFilter::for_each_pixel`] take it
//! unchanged, so images with the box filter keep their bits.
//!
//! MIS: every technique's weight keeps the camera's pinhole image-plane pdf
//! ([`crate::camera::Camera::pdf_w`]) for the camera vertex, not the filter's table. The
//! weights only have to be a partition of unity over the techniques of each path, and a
//! positive density used consistently by all of them is one; the filter then only scales
//! each pixel's estimates, identically for every technique.

use crate::error::{Error, Result};
use crate::math::Vec2;

/// Largest support radius accepted, in pixels: a light-tracing splat touches up to
/// (2r + 1)^2 pixels.
pub const MAX_RADIUS: f32 = 16.0;

/// Bins of the tabulated distribution camera offsets are drawn from (per axis).
pub const TABLE_BINS: usize = 512;

/// Floor of a bin's tabulated |f|, relative to the largest bin: every part of the
/// support can be sampled (an exact zero of f inside a bin cannot make it unreachable).
const TABLE_FLOOR: f64 = 1e-3;

/// A reconstruction filter, as Mitsuba 3 defines it (1D; the 2D filter is the product).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// 1 on [-1/2, 1/2), 0 elsewhere (radius 1/2).
    Box,
    /// max(0, 1 - |x| / radius); `radius` default 1.
    Tent { radius: f32 },
    /// Windowed Gaussian: max(0, exp(-x^2 / (2 stddev^2)) - exp(-r^2 / (2 stddev^2))) with
    /// r = 4 stddev; `stddev` default 0.5 (Mitsuba's default filter).
    Gaussian { stddev: f32 },
    /// Mitchell-Netravali cubic, radius 2; `B` and `C` default 1/3.
    Mitchell { b: f32, c: f32 },
    /// The Mitchell-Netravali cubic with B = 0, C = 1/2 (Catmull-Rom), radius 2.
    CatmullRom,
    /// Windowed sinc: sinc(x) sinc(x / lobes) for |x| <= lobes; `lobes` default 3.
    Lanczos { lobes: u32 },
}

impl Filter {
    /// Mitsuba 3's filter when a film names none: a Gaussian of standard deviation 0.5.
    pub const MITSUBA_DEFAULT: Filter = Filter::Gaussian { stddev: 0.5 };

    /// The names Mitsuba's `<rfilter type="...">` (and `--rfilter`) accept.
    pub const NAMES: [&'static str; 6] = [
        "box",
        "tent",
        "gaussian",
        "mitchell",
        "catmullrom",
        "lanczos",
    ];

    /// The filter named `name` with Mitsuba's default parameters.
    pub fn with_defaults(name: &str) -> Option<Filter> {
        Some(match name {
            "box" => Filter::Box,
            "tent" => Filter::Tent { radius: 1.0 },
            "gaussian" => Filter::MITSUBA_DEFAULT,
            "mitchell" => Filter::Mitchell {
                b: 1.0 / 3.0,
                c: 1.0 / 3.0,
            },
            "catmullrom" => Filter::CatmullRom,
            "lanczos" => Filter::Lanczos { lobes: 3 },
            _ => return None,
        })
    }

    /// Parses a filter name with Mitsuba's defaults (`--rfilter`).
    ///
    /// # Errors
    /// A name that is not one of [`Filter::NAMES`].
    pub fn parse(name: &str) -> Result<Filter> {
        Filter::with_defaults(name).ok_or_else(|| {
            Error::usage(format!(
                "unknown reconstruction filter {} (one of: {})",
                crate::error::quote(name),
                Filter::NAMES.join(" ")
            ))
        })
    }

    /// The plugin's name.
    pub fn name(&self) -> &'static str {
        match self {
            Filter::Box => "box",
            Filter::Tent { .. } => "tent",
            Filter::Gaussian { .. } => "gaussian",
            Filter::Mitchell { .. } => "mitchell",
            Filter::CatmullRom => "catmullrom",
            Filter::Lanczos { .. } => "lanczos",
        }
    }

    /// Half-width of the support: f(x) = 0 for |x| >= radius (and for x = 1/2, box).
    pub fn radius(&self) -> f32 {
        match *self {
            Filter::Box => 0.5,
            Filter::Tent { radius } => radius,
            Filter::Gaussian { stddev } => 4.0 * stddev,
            Filter::Mitchell { .. } | Filter::CatmullRom => 2.0,
            Filter::Lanczos { lobes } => lobes as f32,
        }
    }

    /// Why the parameters cannot be used (a message naming the parameter), if so.
    pub fn check(&self) -> std::result::Result<(), String> {
        let radius = |what: &str, v: f32, r: f32| {
            if !(v > 0.0 && r <= MAX_RADIUS) {
                Err(format!(
                    "{what} must be positive with a support radius of at most {MAX_RADIUS} pixels, got {}", crate::error::number(v)
                ))
            } else {
                Ok(())
            }
        };
        match *self {
            Filter::Box | Filter::CatmullRom => Ok(()),
            Filter::Tent { radius: r } => radius("the tent's radius", r, r),
            Filter::Gaussian { stddev } => radius("the gaussian's stddev", stddev, 4.0 * stddev),
            Filter::Lanczos { lobes } => radius("lanczos 'lobes'", lobes as f32, lobes as f32),
            Filter::Mitchell { b, c } => {
                if b.is_finite() && c.is_finite() && b.abs() <= 16.0 && c.abs() <= 16.0 {
                    Ok(())
                } else {
                    Err(format!(
                        "mitchell 'B' and 'C' must be finite and at most 16 in magnitude, got {} and {}", crate::error::number(b), crate::error::number(c)
                    ))
                }
            }
        }
    }

    /// The 1D filter at `x` (pixels), Mitsuba 3's formula.
    pub fn eval(&self, x: f32) -> f32 {
        match *self {
            Filter::Box => {
                if (-0.5..0.5).contains(&x) {
                    1.0
                } else {
                    0.0
                }
            }
            Filter::Tent { radius } => (1.0 - (x / radius).abs()).max(0.0),
            Filter::Gaussian { stddev } => {
                let alpha = -1.0 / (2.0 * stddev * stddev);
                let r = 4.0 * stddev;
                ((alpha * x * x).exp() - (alpha * r * r).exp()).max(0.0)
            }
            Filter::Mitchell { b, c } => mitchell_netravali(x, b, c),
            Filter::CatmullRom => mitchell_netravali(x, 0.0, 0.5),
            Filter::Lanczos { lobes } => {
                let (x, r) = (x.abs(), lobes as f32);
                if x < f32::EPSILON {
                    1.0
                } else if x > r {
                    0.0
                } else {
                    let a = std::f32::consts::PI * x;
                    let b = a / r;
                    a.sin() * b.sin() / (a * b)
                }
            }
        }
    }
}

/// The Mitchell-Netravali cubic with parameters `b`, `c` (support [-2, 2]).
fn mitchell_netravali(x: f32, b: f32, c: f32) -> f32 {
    let x = x.abs();
    let (x2, x3) = (x * x, x * x * x);
    let v = if x < 1.0 {
        (12.0 - 9.0 * b - 6.0 * c) * x3 + (-18.0 + 12.0 * b + 6.0 * c) * x2 + (6.0 - 2.0 * b)
    } else if x < 2.0 {
        (-b - 6.0 * c) * x3
            + (6.0 * b + 30.0 * c) * x2
            + (-12.0 * b - 48.0 * c) * x
            + (8.0 * b + 24.0 * c)
    } else {
        0.0
    };
    v * (1.0 / 6.0)
}

/// A filter ready for rendering: its integral and the table camera offsets are drawn
/// from. Held by the camera ([`crate::camera::Camera::filter`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageFilter {
    filter: Filter,
    radius: f32,
    /// ∫ f over [-r, r] (1D).
    integral: f32,
    inv_integral: f32,
    /// Cumulative probabilities of the bins, `TABLE_BINS + 1` values from 0 to 1 (empty
    /// for the box, which is sampled uniformly).
    cdf: Vec<f32>,
    /// Per bin: bin width / (probability * integral), so that a sample's weight
    /// f(x) / (pdf(x) ∫f) is f(x) times this.
    weight_scale: Vec<f32>,
}

impl Default for ImageFilter {
    /// The box filter.
    fn default() -> ImageFilter {
        ImageFilter::box_filter()
    }
}

impl ImageFilter {
    /// The box filter (the renderer's historical route; no table).
    pub fn box_filter() -> ImageFilter {
        ImageFilter {
            filter: Filter::Box,
            radius: 0.5,
            integral: 1.0,
            inv_integral: 1.0,
            cdf: Vec::new(),
            weight_scale: Vec::new(),
        }
    }

    /// Tabulates `filter`.
    ///
    /// # Errors
    /// Parameters [`Filter::check`] refuses.
    pub fn new(filter: Filter) -> Result<ImageFilter> {
        filter.check().map_err(Error::scene)?;
        if filter == Filter::Box {
            return Ok(ImageFilter::box_filter());
        }
        let r = filter.radius() as f64;
        let integral = integral(&filter, -r, r, 1 << 14);
        if !(integral.is_finite() && integral > 1e-6 * r) {
            return Err(Error::scene(format!(
                "the {} filter's integral ({integral}) is not positive",
                filter.name()
            )));
        }
        // |f| averaged over each bin (midpoints of 16 sub-intervals), floored.
        let width = 2.0 * r / TABLE_BINS as f64;
        const SUB: usize = 16;
        let mut mass: Vec<f64> = (0..TABLE_BINS)
            .map(|i| {
                let x0 = -r + i as f64 * width;
                (0..SUB)
                    .map(|k| {
                        let x = x0 + (k as f64 + 0.5) * width / SUB as f64;
                        (filter.eval(x as f32) as f64).abs()
                    })
                    .sum::<f64>()
                    / SUB as f64
            })
            .collect();
        let top = mass.iter().cloned().fold(0.0, f64::max);
        for m in &mut mass {
            *m = m.max(TABLE_FLOOR * top);
        }
        let total: f64 = mass.iter().sum();
        let mut cdf = Vec::with_capacity(TABLE_BINS + 1);
        let mut acc = 0.0f64;
        cdf.push(0.0f32);
        for m in &mass[..TABLE_BINS - 1] {
            acc += m;
            cdf.push((acc / total) as f32);
        }
        cdf.push(1.0);
        // The probability the sampler gives each bin is its f32 interval, exactly.
        let weight_scale = cdf
            .windows(2)
            .map(|w| (width / ((w[1] - w[0]) as f64 * integral)) as f32)
            .collect();
        Ok(ImageFilter {
            filter,
            radius: r as f32,
            integral: integral as f32,
            inv_integral: (1.0 / integral) as f32,
            cdf,
            weight_scale,
        })
    }

    pub fn filter(&self) -> Filter {
        self.filter
    }

    pub fn is_box(&self) -> bool {
        self.filter == Filter::Box
    }

    /// True when the filter takes negative values somewhere in its support (Mitchell and
    /// Catmull-Rom cubics with C > 0, Lanczos), so that filtered estimates may legitimately
    /// be negative.
    pub fn has_negative_lobes(&self) -> bool {
        match self.filter {
            Filter::Box | Filter::Tent { .. } | Filter::Gaussian { .. } => false,
            Filter::Mitchell { c, .. } => c > 0.0,
            Filter::CatmullRom | Filter::Lanczos { .. } => true,
        }
    }

    /// Half-width of the support, in pixels.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// ∫ f over the support (1D).
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// How far outside the image (in raster units) a point still lies in a border pixel's
    /// support: r - 1/2 (0 for the box).
    pub fn margin(&self) -> f32 {
        if self.is_box() {
            0.0
        } else {
            (self.radius - 0.5).max(0.0)
        }
    }

    /// Draws a 1D offset from the pixel centre with `u` in [0, 1): the offset, in
    /// [-r, r], and its weight f(x) / (pdf(x) ∫f) (the box: u - 1/2 and 1;
    /// [`sample_raster`](Self::sample_raster) keeps its historical form).
    pub fn sample_offset(&self, u: f32) -> (f32, f32) {
        if self.is_box() {
            return (u - 0.5, 1.0);
        }
        let last = self.weight_scale.len() - 1;
        let i = (self.cdf.partition_point(|&c| c <= u).max(1) - 1).min(last);
        let p = self.cdf[i + 1] - self.cdf[i];
        let frac = ((u - self.cdf[i]) / p).clamp(0.0, 1.0);
        let width = 2.0 * self.radius / TABLE_BINS as f32;
        let x = -self.radius + (i as f32 + frac) * width;
        (x, self.filter.eval(x) * self.weight_scale[i])
    }

    /// The raster position of pixel `(x, y)`'s camera sample for the random pair `u`, and
    /// the weight of its contribution. The box: `(x, y) + u` and 1, exactly.
    #[inline]
    pub fn sample_raster(&self, x: u32, y: u32, u: Vec2) -> (Vec2, f32) {
        if self.is_box() {
            return (Vec2::new(x as f32, y as f32) + u, 1.0);
        }
        let (dx, wx) = self.sample_offset(u.x);
        let (dy, wy) = self.sample_offset(u.y);
        (Vec2::new(x as f32 + 0.5 + dx, y as f32 + 0.5 + dy), wx * wy)
    }

    /// The weight f(d) / ∫f (1D) of a splat at offset `d` from a pixel centre.
    #[inline]
    pub fn splat_weight(&self, d: f32) -> f32 {
        self.filter.eval(d) * self.inv_integral
    }

    /// Calls `add(pixel index, weight)` for every pixel of a `width` x `height` image
    /// whose support contains raster point `raster` and that lies in rows `rows`, row by
    /// row, left to right; the weight is W(raster) = f(dx) f(dy) / (∫f)^2. The box: the
    /// pixel containing the point, weight 1 (none outside the image).
    pub fn for_each_pixel(
        &self,
        raster: Vec2,
        width: u32,
        height: u32,
        rows: std::ops::Range<u32>,
        mut add: impl FnMut(usize, f32),
    ) {
        if self.is_box() {
            if raster.x >= 0.0
                && raster.y >= 0.0
                && raster.x < width as f32
                && raster.y < height as f32
            {
                let x = (raster.x as u32).min(width - 1);
                let y = (raster.y as u32).min(height - 1);
                if rows.contains(&y) {
                    add((y * width + x) as usize, 1.0);
                }
            }
            return;
        }
        let Some((x0, x1)) = span(raster.x, self.radius, width) else {
            return;
        };
        let Some((y0, y1)) = span(raster.y, self.radius, height) else {
            return;
        };
        // At most 2r + 1 columns.
        let mut wx = [0.0f32; 2 * MAX_RADIUS as usize + 2];
        for (k, i) in (x0..=x1).enumerate() {
            wx[k] = self.splat_weight(raster.x - (i as f32 + 0.5));
        }
        for j in (y0..=y1).filter(|j| rows.contains(j)) {
            let wy = self.splat_weight(raster.y - (j as f32 + 0.5));
            if wy == 0.0 {
                continue;
            }
            for (k, i) in (x0..=x1).enumerate() {
                let w = wx[k] * wy;
                if w != 0.0 {
                    add((j * width + i) as usize, w);
                }
            }
        }
    }
}

/// The pixels `i` of an axis of `n` whose centre lies within `r` of `x`
/// (|x - (i + 1/2)| < r, widened by one at each end where the filter is zero anyway), as
/// an inclusive range, if any.
fn span(x: f32, r: f32, n: u32) -> Option<(u32, u32)> {
    if !x.is_finite() {
        return None;
    }
    let lo = (x - 0.5 - r).ceil().max(0.0);
    let hi = (x - 0.5 + r).floor().min(n as f32 - 1.0);
    if lo > hi {
        return None;
    }
    Some((lo as u32, hi as u32))
}

/// ∫ f over [a, b] by composite Simpson with `n` (even) intervals, in f64.
fn integral(filter: &Filter, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let f = |x: f64| filter.eval(x as f32) as f64;
    let mut s = f(a) + f(b);
    for k in 1..n {
        let w = if k % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + k as f64 * h);
    }
    s * h / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    fn all() -> Vec<Filter> {
        let mut v: Vec<Filter> = Filter::NAMES
            .iter()
            .map(|n| Filter::with_defaults(n).unwrap())
            .collect();
        v.extend([
            Filter::Tent { radius: 1.7 },
            Filter::Gaussian { stddev: 0.25 },
            Filter::Mitchell { b: 0.2, c: 0.4 },
            Filter::Lanczos { lobes: 2 },
        ]);
        v
    }

    fn close(a: f32, b: f64, tol: f64) -> bool {
        (a as f64 - b).abs() <= tol
    }

    #[test]
    fn filters_match_mitsubas_formulas_at_known_points() {
        let g = Filter::MITSUBA_DEFAULT;
        let bias = (-8.0f64).exp();
        assert!(close(g.eval(0.0), 1.0 - bias, 1e-6));
        assert!(close(g.eval(0.5), (-0.5f64).exp() - bias, 1e-6));
        assert!(close(g.eval(-1.0), (-2.0f64).exp() - bias, 1e-6));
        assert_eq!(g.eval(2.0), 0.0);
        assert_eq!(g.eval(3.0), 0.0);
        assert_eq!(g.radius(), 2.0);

        let m = Filter::with_defaults("mitchell").unwrap();
        assert!(close(m.eval(0.0), 8.0 / 9.0, 1e-6)); // (6 - 2B) / 6
        assert!(close(m.eval(1.0), 1.0 / 18.0, 1e-6)); // B / 6, from both pieces
        assert!(close(m.eval(-0.999999), 1.0 / 18.0, 1e-5));
        // (-7/3 x^3 + 12 x^2 - 20 x + 32/3) / 6 at 1.5
        let x = 1.5f64;
        let expect = (-7.0 / 3.0 * x.powi(3) + 12.0 * x * x - 20.0 * x + 32.0 / 3.0) / 6.0;
        assert!(close(m.eval(1.5), expect, 1e-6));
        assert_eq!(m.eval(2.0), 0.0);

        let c = Filter::CatmullRom;
        assert!(close(c.eval(0.0), 1.0, 1e-6));
        assert!(close(c.eval(1.0), 0.0, 1e-6));
        assert!(close(c.eval(1.5), -0.0625, 1e-6));
        assert!(close(c.eval(0.5), 0.5625, 1e-6));

        let l = Filter::with_defaults("lanczos").unwrap();
        assert_eq!(l.eval(0.0), 1.0);
        assert!(close(
            l.eval(0.5),
            6.0 / (std::f64::consts::PI.powi(2)),
            1e-6
        ));
        assert!(close(l.eval(1.0), 0.0, 1e-6));
        assert!(l.eval(1.5) < 0.0);
        assert_eq!(l.eval(3.5), 0.0);

        let t = Filter::with_defaults("tent").unwrap();
        assert_eq!(t.eval(0.25), 0.75);
        assert_eq!(t.eval(-0.5), 0.5);
        assert_eq!(t.eval(1.0), 0.0);

        assert_eq!(Filter::Box.eval(-0.5), 1.0);
        assert_eq!(Filter::Box.eval(0.4999), 1.0);
        assert_eq!(Filter::Box.eval(0.5), 0.0);
    }

    #[test]
    fn integrals_are_the_analytic_ones() {
        let known = [
            (Filter::Tent { radius: 1.0 }, 1.0),
            (Filter::Tent { radius: 1.7 }, 1.7),
            // The Mitchell-Netravali family integrates to 1 for every B, C.
            (Filter::with_defaults("mitchell").unwrap(), 1.0),
            (Filter::Mitchell { b: 0.2, c: 0.4 }, 1.0),
            (Filter::CatmullRom, 1.0),
            // sigma sqrt(2 pi) erf(2 sqrt 2) - 2 r exp(-8), sigma = 0.5, r = 2
            (
                Filter::MITSUBA_DEFAULT,
                0.5 * (2.0 * std::f64::consts::PI).sqrt() * 0.9999366575163338
                    - 4.0 * (-8.0f64).exp(),
            ),
        ];
        for (f, expect) in known {
            let t = ImageFilter::new(f).unwrap();
            assert!(
                (t.integral() as f64 - expect).abs() < 1e-5 * expect,
                "{f:?}: {} vs {expect}",
                t.integral()
            );
        }
        // Lanczos against a plain Riemann sum.
        let l = Filter::Lanczos { lobes: 3 };
        let n = 600_000;
        let h = 6.0 / n as f64;
        let riemann: f64 = (0..n)
            .map(|k| l.eval((-3.0 + (k as f64 + 0.5) * h) as f32) as f64 * h)
            .sum();
        let t = ImageFilter::new(l).unwrap();
        assert!((t.integral() as f64 - riemann).abs() < 1e-5, "{riemann}");
        assert_eq!(ImageFilter::box_filter().integral(), 1.0);
    }

    /// A named function of the offset whose weighted mean is checked.
    type TestFn = Box<dyn Fn(f64) -> f64>;

    /// Mean and standard error of `n` samples of `g(x) * weight`.
    fn weighted_mean(t: &ImageFilter, n: usize, seed: u64, g: impl Fn(f32) -> f64) -> (f64, f64) {
        let mut rng = Rng::new(seed, 0, 0);
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let (x, w) = t.sample_offset(rng.next_f32());
            assert!(x.abs() <= t.radius() && w.is_finite());
            let v = g(x) * w as f64;
            s += v;
            s2 += v * v;
        }
        let m = s / n as f64;
        (
            m,
            ((s2 / n as f64 - m * m).max(0.0) / (n - 1) as f64).sqrt(),
        )
    }

    #[test]
    fn weighted_samples_reproduce_the_normalised_filter() {
        // E[weight g(x)] = ∫ f g / ∫ f for every g: the constant (normalisation), the
        // second moment, and a histogram of eight bins across the support, each within
        // five standard errors of its exact value.
        for (k, f) in all().into_iter().enumerate() {
            if f == Filter::Box {
                continue;
            }
            let t = ImageFilter::new(f).unwrap();
            let r = t.radius() as f64;
            let n = 200_000;
            let exact = |g: &dyn Fn(f64) -> f64| {
                let m = 200_000;
                let h = 2.0 * r / m as f64;
                (0..m)
                    .map(|i| {
                        let x = -r + (i as f64 + 0.5) * h;
                        f.eval(x as f32) as f64 * g(x) * h
                    })
                    .sum::<f64>()
                    / t.integral() as f64
            };
            let mut checks: Vec<(String, TestFn)> = vec![
                ("1".into(), Box::new(|_| 1.0)),
                ("x^2".into(), Box::new(|x| x * x)),
            ];
            for b in 0..8 {
                let (lo, hi) = (-r + b as f64 * r / 4.0, -r + (b + 1) as f64 * r / 4.0);
                checks.push((
                    format!("bin [{lo}, {hi})"),
                    Box::new(move |x| if x >= lo && x < hi { 1.0 } else { 0.0 }),
                ));
            }
            for (j, (name, g)) in checks.iter().enumerate() {
                let (m, se) = weighted_mean(&t, n, 17 + (k * 31 + j) as u64, |x| g(x as f64));
                let e = exact(&**g);
                assert!(
                    (m - e).abs() <= 5.0 * se + 1e-6,
                    "{f:?} {name}: {m} +- {se} vs {e}"
                );
            }
        }
    }

    #[test]
    fn the_box_keeps_the_uniform_jitter_and_the_containing_pixel() {
        let b = ImageFilter::new(Filter::Box).unwrap();
        let u = Vec2::new(0.3, 0.9);
        assert_eq!(b.sample_raster(4, 7, u), (Vec2::new(4.0, 7.0) + u, 1.0));
        let mut got = Vec::new();
        b.for_each_pixel(Vec2::new(2.5, 1.25), 4, 3, 0..3, |p, w| got.push((p, w)));
        assert_eq!(got, vec![(6, 1.0)]);
        got.clear();
        b.for_each_pixel(Vec2::new(-0.01, 1.0), 4, 3, 0..3, |p, w| got.push((p, w)));
        assert!(got.is_empty());
        assert_eq!(b.margin(), 0.0);
    }

    #[test]
    fn splat_weights_cover_the_support_and_sum_to_the_normalised_filter() {
        // Far from the border the weights over all pixels sum to the filter's sum over
        // integer shifts, divided by the integral squared; near a corner, the pixels
        // outside the image are left out and points outside it still reach the border.
        let t = ImageFilter::new(Filter::MITSUBA_DEFAULT).unwrap();
        let p = Vec2::new(10.3, 9.8);
        let mut sum = 0.0f64;
        let mut count = 0;
        t.for_each_pixel(p, 32, 32, 0..32, |_, w| {
            sum += w as f64;
            count += 1;
        });
        let shifts = |x: f32| -> f64 {
            (-4..=4)
                .map(|k| t.splat_weight(x - (x.floor() + 0.5 + k as f32)) as f64)
                .sum()
        };
        assert!((sum - shifts(p.x) * shifts(p.y)).abs() < 1e-5);
        assert_eq!(count, 16);
        // 1.2 pixels left of the image: column 0 only (its centre is 1.7 away).
        let mut cols = Vec::new();
        t.for_each_pixel(Vec2::new(-1.2, 5.5), 32, 32, 0..32, |i, _| {
            cols.push(i % 32)
        });
        assert!(!cols.is_empty() && cols.iter().all(|&c| c == 0));
        assert_eq!(t.margin(), 1.5);
        // Rows split between two calls give the same pixels and weights as one.
        let mut one = Vec::new();
        t.for_each_pixel(p, 32, 32, 0..32, |i, w| one.push((i, w)));
        let mut two = Vec::new();
        t.for_each_pixel(p, 32, 32, 0..10, |i, w| two.push((i, w)));
        t.for_each_pixel(p, 32, 32, 10..32, |i, w| two.push((i, w)));
        assert_eq!(one, two);
    }

    #[test]
    fn bad_parameters_are_refused() {
        for f in [
            Filter::Tent { radius: 0.0 },
            Filter::Tent { radius: f32::NAN },
            Filter::Gaussian { stddev: -1.0 },
            Filter::Gaussian { stddev: 5.0 },
            Filter::Lanczos { lobes: 0 },
            Filter::Lanczos { lobes: 40 },
            Filter::Mitchell {
                b: f32::INFINITY,
                c: 0.0,
            },
        ] {
            assert!(ImageFilter::new(f).is_err(), "{f:?}");
        }
        assert!(Filter::parse("sinc").is_err());
        assert_eq!(Filter::parse("catmullrom").unwrap(), Filter::CatmullRom);
    }
}
