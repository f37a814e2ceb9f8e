//! Accumulation of pixel estimates over iterations, and the gate every radiance estimate
//! passes on its way to an iteration's image ([`admit`]).

use crate::image_io::Image;
use crate::math::Rgb;

/// Whether a radiance estimate may reach the image: every channel finite and not
/// negative. One NaN or infinite sample would spoil its pixel for the rest of the render,
/// and no estimator of radiance gives a negative value (reconstruction filter weights,
/// which may be negative, are applied after this test, to the estimate that passed it).
#[inline]
pub fn is_valid_estimate(c: Rgb) -> bool {
    c.is_finite() && c.min_element() >= 0.0
}

/// `estimate` if it is valid ([`is_valid_estimate`]), else black, with the drop counted in
/// `dropped`. Every contribution of every algorithm passes here before it is added to an
/// iteration's image: a camera sub-path's estimate (with its merges), a light-tracing
/// splat, an eye-light or path-tracing sample. Counts are summed, so the total does not
/// depend on the thread count.
#[inline]
pub fn admit(estimate: Rgb, dropped: &mut u64) -> Rgb {
    if is_valid_estimate(estimate) {
        estimate
    } else {
        *dropped += 1;
        Rgb::ZERO
    }
}

/// [`admit`] for an estimate that already carries its camera sample's reconstruction
/// filter weight (a camera sub-path's estimate, with its merges): with a filter that has
/// negative lobes (`negative_lobes`), a negative value can be a valid estimate times a
/// negative weight, so only non-finite ones are recognised there. (Light-tracing splats
/// pass [`admit`] before their weights, under every filter.)
#[inline]
pub fn admit_filtered(estimate: Rgb, negative_lobes: bool, dropped: &mut u64) -> Rgb {
    if negative_lobes {
        if estimate.is_finite() {
            estimate
        } else {
            *dropped += 1;
            Rgb::ZERO
        }
    } else {
        admit(estimate, dropped)
    }
}

/// [`admit_filtered`] for every estimate of `estimates` in place; returns how many were
/// dropped.
pub fn admit_all(estimates: &mut [Rgb], negative_lobes: bool) -> u64 {
    let mut dropped = 0;
    for e in estimates {
        *e = admit_filtered(*e, negative_lobes, &mut dropped);
    }
    dropped
}

/// The channel of [`Accumulator`] holding the sum of the per-iteration estimates.
pub const RADIANCE: &str = "radiance";
/// The channel of [`Accumulator`] holding the sum of the squares of the per-iteration
/// estimates (per colour channel), from which the variance of the mean follows.
pub const RADIANCE_SQUARED: &str = "radiance_sq";

/// A sum kept as an unevaluated pair of f64, `hi + lo`, with the rounding error of every
/// addition carried in `lo` (Knuth's two-sum): about 106 bits, so that sums of the same
/// values grouped differently (one render against parts of it merged, in any order) agree
/// to far below an f32 image's rounding, and the images they give are the same bit for
/// bit unless a pixel's exact mean lies within about 1e-30 relative of an f32 rounding
/// boundary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sum {
    pub hi: f64,
    pub lo: f64,
}

impl Sum {
    /// Adds `x`, keeping the rounding error.
    #[inline]
    pub fn add(&mut self, x: f64) {
        // Two-sum: s + e == hi + x exactly.
        let s = self.hi + x;
        let b = s - self.hi;
        let e = (self.hi - (s - b)) + (x - b);
        self.hi = s;
        self.lo += e;
    }

    /// Adds another sum.
    #[inline]
    pub fn add_sum(&mut self, other: Sum) {
        self.add(other.hi);
        self.add(other.lo);
    }

    #[inline]
    pub fn value(self) -> f64 {
        self.hi + self.lo
    }

    /// Whether both parts are finite.
    pub fn is_finite(self) -> bool {
        self.hi.is_finite() && self.lo.is_finite()
    }
}

/// One per-pixel quantity summed over iterations: `components` sums a pixel, pixels in
/// rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub name: String,
    pub components: usize,
    pub data: Vec<Sum>,
}

/// The running sums of per-iteration images (in f64, so long renders lose no precision):
/// named channels of per-pixel sums, always [`RADIANCE`] and [`RADIANCE_SQUARED`] first,
/// then any added with [`Accumulator::add_channel`]. Everything here is a sum, so the
/// accumulators of disjoint sets of iterations add up ([`Accumulator::merge`]) to the
/// accumulator of their union.
#[derive(Clone, Debug, PartialEq)]
pub struct Accumulator {
    pub width: usize,
    pub height: usize,
    channels: Vec<Channel>,
    iterations: u64,
}

impl Accumulator {
    pub fn new(width: usize, height: usize) -> Accumulator {
        let n = width * height;
        let channel = |name: &str| Channel {
            name: name.to_string(),
            components: 3,
            data: vec![Sum::default(); 3 * n],
        };
        Accumulator {
            width,
            height,
            channels: vec![channel(RADIANCE), channel(RADIANCE_SQUARED)],
            iterations: 0,
        }
    }

    /// An accumulator from stored parts (a state file): checks that the channels fit the
    /// size and that the first two are the radiance sums.
    pub fn from_parts(
        width: usize,
        height: usize,
        iterations: u64,
        channels: Vec<Channel>,
    ) -> Result<Accumulator, String> {
        let n = width
            .checked_mul(height)
            .ok_or_else(|| format!("{width} x {height} pixels overflow"))?;
        if channels.len() < 2
            || channels[0].name != RADIANCE
            || channels[1].name != RADIANCE_SQUARED
        {
            return Err(format!(
                "the first channels must be {RADIANCE} and {RADIANCE_SQUARED}"
            ));
        }
        for c in &channels {
            let expected = n.checked_mul(c.components);
            if c.components == 0 || expected != Some(c.data.len()) {
                return Err(format!(
                    "channel {} has {} values, not {} pixels x {}",
                    c.name,
                    c.data.len(),
                    n,
                    c.components
                ));
            }
        }
        if channels[0].components != 3 || channels[1].components != 3 {
            return Err("the radiance channels must have 3 components".into());
        }
        for (i, c) in channels.iter().enumerate() {
            if channels[..i].iter().any(|d| d.name == c.name) {
                return Err(format!("channel {} appears twice", c.name));
            }
        }
        Ok(Accumulator {
            width,
            height,
            channels,
            iterations,
        })
    }

    /// Adds a channel of `components` values a pixel, all zero (for example an AOV that is
    /// summed over iterations); returns its index. An existing channel of that name is kept.
    pub fn add_channel(&mut self, name: &str, components: usize) -> usize {
        if let Some(i) = self.channels.iter().position(|c| c.name == name) {
            return i;
        }
        self.channels.push(Channel {
            name: name.to_string(),
            components,
            data: vec![Sum::default(); components * self.width * self.height],
        });
        self.channels.len() - 1
    }

    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    pub fn channel(&self, name: &str) -> Option<&Channel> {
        self.channels.iter().find(|c| c.name == name)
    }

    pub fn channel_mut(&mut self, name: &str) -> Option<&mut Channel> {
        self.channels.iter_mut().find(|c| c.name == name)
    }

    /// Adds one iteration's image (one estimate per pixel) to the radiance sums and the
    /// sums of squares, and counts the iteration. (Other channels are added by their
    /// owners through [`Accumulator::channel_mut`].)
    pub fn add_iteration(&mut self, pixels: &[Rgb]) {
        use rayon::prelude::*;
        let [sum, sq] = &mut self.channels[..2] else {
            unreachable!("an accumulator always has its two radiance channels")
        };
        debug_assert_eq!(pixels.len() * 3, sum.data.len());
        sum.data
            .par_chunks_mut(3)
            .zip(sq.data.par_chunks_mut(3))
            .with_min_len(1 << 12)
            .zip(pixels.par_iter())
            .for_each(|((s, q), p)| {
                for (k, v) in [p.x, p.y, p.z].into_iter().enumerate() {
                    let v = v as f64;
                    s[k].add(v);
                    q[k].add(v * v);
                }
            });
        self.iterations += 1;
    }

    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    /// Adds the sums of `other` (disjoint iterations of the same render) to these: the
    /// same channels in the same order and the same size, or an error saying what differs.
    /// The result equals the sums of one accumulator that saw all the iterations to about
    /// 1e-30 relative ([`Sum`]), whatever the order of merging.
    pub fn merge(&mut self, other: &Accumulator) -> Result<(), String> {
        if (self.width, self.height) != (other.width, other.height) {
            return Err(format!(
                "{} x {} pixels against {} x {}",
                other.width, other.height, self.width, self.height
            ));
        }
        let names = |a: &Accumulator| {
            a.channels
                .iter()
                .map(|c| format!("{}/{}", c.name, c.components))
                .collect::<Vec<_>>()
        };
        if names(self) != names(other) {
            return Err(format!(
                "channels [{}] against [{}]",
                names(other).join(", "),
                names(self).join(", ")
            ));
        }
        for (a, b) in self.channels.iter_mut().zip(&other.channels) {
            for (x, y) in a.data.iter_mut().zip(&b.data) {
                x.add_sum(*y);
            }
        }
        self.iterations += other.iterations;
        Ok(())
    }

    /// The mean over iterations (black before the first).
    pub fn image(&self) -> Image {
        let mut img = Image::new(self.width, self.height);
        let inv = if self.iterations > 0 {
            1.0 / self.iterations as f64
        } else {
            0.0
        };
        for (d, s) in img
            .data
            .iter_mut()
            .zip(self.channels[0].data.chunks_exact(3))
        {
            *d = Rgb::new(
                (s[0].value() * inv) as f32,
                (s[1].value() * inv) as f32,
                (s[2].value() * inv) as f32,
            );
        }
        img
    }

    /// The per-pixel, per-colour-channel variance of the mean, estimated from the spread of
    /// the per-iteration estimates: (sum of squares - n mean^2) / (n (n - 1)); zero below
    /// two iterations, never negative (rounding clamped) and never infinite: a variance
    /// beyond f32's largest value (estimates near it) is clamped to that value
    /// ([`Accumulator::clamped_variances`] counts them).
    pub fn variance_of_mean(&self) -> Image {
        let mut img = Image::new(self.width, self.height);
        let max = f64::from(f32::MAX);
        for (d, v) in img.data.iter_mut().zip(self.variances()) {
            let v = v.map(|v| v.min(max) as f32);
            *d = Rgb::new(v[0], v[1], v[2]);
        }
        img
    }

    /// How many pixel channels of [`Accumulator::variance_of_mean`] are clamped to f32's
    /// largest value (0 for any render whose estimates stay well within f32).
    pub fn clamped_variances(&self) -> u64 {
        let max = f64::from(f32::MAX);
        self.variances()
            .flat_map(|v| v.into_iter())
            .filter(|&v| v > max)
            .count() as u64
    }

    /// The variance of the mean of each pixel's three colour channels, in f64, unclamped
    /// (no pixel below two iterations).
    pub(crate) fn variances(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        let n = self.iterations as f64;
        let pixels = if self.iterations < 2 {
            0
        } else {
            self.width * self.height
        };
        let sums = self.channels[0].data.chunks_exact(3);
        let squares = self.channels[1].data.chunks_exact(3);
        sums.zip(squares).take(pixels).map(move |(s, q)| {
            let v = |k: usize| {
                let mean = s[k].value() / n;
                ((q[k].value() - n * mean * mean) / (n * (n - 1.0))).max(0.0)
            };
            [v(0), v(1), v(2)]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn admit_drops_and_counts_non_finite_and_negative_estimates() {
        let mut v = vec![
            Rgb::new(0.5, 0.0, 2.0),
            Rgb::new(f32::NAN, 1.0, 1.0),
            Rgb::new(1.0, f32::INFINITY, 1.0),
            Rgb::new(1.0, 1.0, f32::NEG_INFINITY),
            Rgb::new(1.0, -1e-6, 1.0),
            Rgb::new(-0.0, 0.0, f32::MAX),
        ];
        let mut w = v.clone();
        assert_eq!(admit_all(&mut v, false), 4);
        // Under a negative-lobed filter only the non-finite ones are recognised.
        assert_eq!(admit_all(&mut w, true), 3);
        assert_eq!(w[4], Rgb::new(1.0, -1e-6, 1.0));
        assert_eq!(v[0], Rgb::new(0.5, 0.0, 2.0));
        assert!(v[1..5].iter().all(|c| *c == Rgb::ZERO));
        assert_eq!(v[5].z, f32::MAX);
        let mut n = 0;
        assert_eq!(admit(Rgb::splat(f32::NAN), &mut n), Rgb::ZERO);
        assert_eq!(admit(Rgb::ONE, &mut n), Rgb::ONE);
        assert_eq!(n, 1);
    }

    fn constant(v: f32) -> Vec<Rgb> {
        vec![Rgb::new(v, 2.0 * v, 0.0); 6]
    }

    /// The mean, the variance of the mean (known for two values), and a merge of disjoint
    /// iterations equal to one accumulator that saw them all.
    #[test]
    fn sums_give_the_mean_and_variance_and_merge_exactly() {
        let mut all = Accumulator::new(3, 2);
        for v in [1.0, 3.0, 0.5, 2.5] {
            all.add_iteration(&constant(v));
        }
        assert_eq!(all.iterations(), 4);
        assert_eq!(all.image().data[0], Rgb::new(1.75, 3.5, 0.0));
        // Values 1, 3, 0.5, 2.5: mean 1.75, squared deviations 4.25 in all, sample variance
        // 4.25 / 3, of the mean 4.25 / 12 (and four times that for twice the values).
        let var = all.variance_of_mean();
        assert!(
            (var.data[5].x - 4.25 / 12.0).abs() < 1e-6,
            "{:?}",
            var.data[5]
        );
        assert!((var.data[5].y - 4.25 / 3.0).abs() < 1e-6);
        assert_eq!(var.data[5].z, 0.0);
        let mut a = Accumulator::new(3, 2);
        let mut b = Accumulator::new(3, 2);
        a.add_iteration(&constant(1.0));
        a.add_iteration(&constant(3.0));
        b.add_iteration(&constant(0.5));
        b.add_iteration(&constant(2.5));
        a.merge(&b).unwrap();
        assert_eq!(a, all);
        // Values whose plain f64 sums depend on the grouping: the pair sums do not.
        let values = [1e17f32, 1.0, -1e17, 3.0, 0.1, 7.0e-9, 2.5e15, 0.3];
        let run = |range: std::ops::Range<usize>| {
            let mut a = Accumulator::new(3, 2);
            for &v in &values[range] {
                a.add_iteration(&constant(v));
            }
            a
        };
        let whole = run(0..values.len());
        let mut parts = run(5..8);
        parts.merge(&run(0..2)).unwrap();
        parts.merge(&run(2..5)).unwrap();
        assert_eq!(parts.image(), whole.image());
        let exact: f64 =
            1.0 + 3.0 + 0.1f32 as f64 + 7.0e-9f32 as f64 + 2.5e15f32 as f64 + 0.3f32 as f64;
        let got = whole.channel(RADIANCE).unwrap().data[0].value();
        assert!(
            (got - exact).abs() <= exact * 1e-15,
            "{got} against {exact}"
        );
        let mut small = Accumulator::new(2, 3);
        assert!(small.merge(&b).is_err());
        let mut extra = Accumulator::new(3, 2);
        extra.add_channel("albedo", 3);
        assert!(extra.merge(&b).is_err());
        assert_eq!(Accumulator::new(3, 2).variance_of_mean().data[0], Rgb::ZERO);
    }

    /// Estimates near f32's largest value: the variance of the mean is clamped to it, and
    /// counted, never infinite.
    #[test]
    fn variances_beyond_f32_are_clamped_and_counted() {
        let mut a = Accumulator::new(3, 2);
        a.add_iteration(&constant(0.0));
        a.add_iteration(&constant(f32::MAX / 2.0));
        let var = a.variance_of_mean();
        assert!(var.data.iter().all(|p| p.is_finite()));
        assert_eq!(var.data[0].x, f32::MAX);
        // Six pixels, the first two channels of each (the third is 0).
        assert_eq!(a.clamped_variances(), 12);
        let mut b = Accumulator::new(3, 2);
        b.add_iteration(&constant(1.0));
        b.add_iteration(&constant(3.0));
        assert_eq!(b.clamped_variances(), 0);
    }

    #[test]
    fn parts_are_checked() {
        let a = Accumulator::new(3, 2);
        let parts = a.channels().to_vec();
        assert_eq!(Accumulator::from_parts(3, 2, 0, parts.clone()).unwrap(), a);
        assert!(Accumulator::from_parts(2, 2, 0, parts.clone()).is_err());
        assert!(Accumulator::from_parts(3, 2, 0, parts[..1].to_vec()).is_err());
        let mut twice = parts.clone();
        twice.push(parts[1].clone());
        assert!(Accumulator::from_parts(3, 2, 0, twice).is_err());
        assert!(Accumulator::from_parts(usize::MAX, 2, 0, parts).is_err());
    }
}
