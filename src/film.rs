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

/// The running sum of per-iteration images (in f64, so long renders lose no precision).
#[derive(Clone, Debug)]
pub struct Accumulator {
    pub width: usize,
    pub height: usize,
    sum: Vec<[f64; 3]>,
    iterations: u64,
}

impl Accumulator {
    pub fn new(width: usize, height: usize) -> Accumulator {
        Accumulator {
            width,
            height,
            sum: vec![[0.0; 3]; width * height],
            iterations: 0,
        }
    }

    /// Adds one iteration's image (one estimate per pixel).
    pub fn add_iteration(&mut self, pixels: &[Rgb]) {
        debug_assert_eq!(pixels.len(), self.sum.len());
        use rayon::prelude::*;
        self.sum
            .par_iter_mut()
            .with_min_len(1 << 12)
            .zip(pixels.par_iter())
            .for_each(|(s, p)| {
                s[0] += p.x as f64;
                s[1] += p.y as f64;
                s[2] += p.z as f64;
            });
        self.iterations += 1;
    }

    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    /// The mean over iterations (black before the first).
    pub fn image(&self) -> Image {
        let mut img = Image::new(self.width, self.height);
        let inv = if self.iterations > 0 {
            1.0 / self.iterations as f64
        } else {
            0.0
        };
        for (d, s) in img.data.iter_mut().zip(&self.sum) {
            *d = Rgb::new(
                (s[0] * inv) as f32,
                (s[1] * inv) as f32,
                (s[2] * inv) as f32,
            );
        }
        img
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
}
