//! A discrete distribution over cells (texels, or the cells of a triangle), built from
//! non-negative weights: what the textured lights sample their cells with.
//!
//! Contract: [`Cells::sample`] picks cell `k` with probability exactly [`Cells::pmf`]`(k)`
//! (the width of its interval of `u` in the stored cumulative distribution, in f32), so a
//! pdf built from `pmf` is the density sampled.

/// A cumulative distribution over `len` cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Cells {
    /// `cdf[0] = 0`, `cdf[len] = 1`, non-decreasing.
    cdf: Vec<f32>,
}

impl Cells {
    /// The distribution in proportion to `weights` plus `defensive` times their mean
    /// (each cell keeps a share, so that a cell whose weight was estimated at zero can
    /// still be sampled); uniform when the weights are not all finite and non-negative or
    /// sum to zero. `weights` must not be empty.
    pub fn new(weights: &[f64], defensive: f64) -> Cells {
        let n = weights.len().max(1);
        let total: f64 = weights.iter().sum();
        let usable = total > 0.0 && total.is_finite() && weights.iter().all(|w| *w >= 0.0);
        let mean = total / n as f64;
        let w = |k: usize| {
            if usable {
                weights[k] + defensive * mean
            } else {
                1.0
            }
        };
        let sum: f64 = (0..n).map(w).sum();
        let mut cdf = Vec::with_capacity(n + 1);
        let mut acc = 0.0f64;
        cdf.push(0.0);
        for k in 0..n {
            acc += w(k);
            cdf.push((acc / sum) as f32);
        }
        cdf[n] = 1.0;
        Cells { cdf }
    }

    /// Number of cells.
    #[inline]
    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    /// Whether there is no cell (never, for a distribution built by [`Cells::new`]).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Probability of cell `k` (0 beyond the last).
    #[inline]
    pub fn pmf(&self, k: usize) -> f32 {
        match (self.cdf.get(k), self.cdf.get(k + 1)) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The cell that `u` in [0, 1) falls in, and `u` rescaled to [0, 1) within it. Cells
    /// of zero probability are never returned.
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let n = self.len();
        // The first k with cdf[k + 1] > u.
        let k = self.cdf[1..].partition_point(|&c| c <= u).min(n - 1);
        let (a, b) = (self.cdf[k], self.cdf[k + 1]);
        let t = if b > a { (u - a) / (b - a) } else { 0.5 };
        (k, t.clamp(0.0, 1.0 - f32::EPSILON / 2.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    /// Cells are chosen with the frequencies of `pmf` (5 sigma each, 200k draws), zero
    /// weights stay unsampled without a defensive share, the pmf sums to 1, and the
    /// rescaled `u` is uniform within the cell (mean 1/2, 5 sigma).
    #[test]
    fn samples_follow_the_pmf() {
        let c = Cells::new(&[1.0, 0.0, 3.0, 0.5, 2.0], 0.0);
        assert_eq!(c.len(), 5);
        assert_eq!(c.pmf(1), 0.0);
        let total: f32 = (0..5).map(|k| c.pmf(k)).sum();
        assert!((total - 1.0).abs() < 1e-6);
        let mut rng = Rng::new(3, 6, 0);
        let n = 200_000;
        let mut count = [0usize; 5];
        let mut mean_t = 0.0f64;
        for _ in 0..n {
            let (k, t) = c.sample(rng.next_f32());
            assert!((0.0..1.0).contains(&t));
            count[k] += 1;
            mean_t += t as f64;
        }
        for (k, &hits) in count.iter().enumerate() {
            let p = c.pmf(k) as f64;
            let sigma = (p * (1.0 - p) / n as f64).sqrt();
            let f = hits as f64 / n as f64;
            assert!((f - p).abs() <= 5.0 * sigma + 1e-9, "cell {k}: {f} vs {p}");
        }
        let tol = 5.0 * (1.0 / 12.0 / n as f64).sqrt();
        assert!((mean_t / n as f64 - 0.5).abs() < tol);
        let d = Cells::new(&[0.0, 1.0], 0.5);
        assert!((d.pmf(0) - 0.25 / 1.5).abs() < 1e-6);
        let u = Cells::new(&[0.0, 0.0, f64::NAN], 0.0);
        assert!((u.pmf(2) - 1.0 / 3.0).abs() < 1e-6);
    }
}
