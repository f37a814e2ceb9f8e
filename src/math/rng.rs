//! A small, fast, seedable random number generator (PCG32, O'Neill 2014).
//!
//! Every random walk gets its own stream, keyed by (seed, iteration, path index), so
//! images are bit-identical for a seed whatever the thread count.

use super::{Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser: turns structured keys into well-mixed 64-bit values.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for the stream identified by `(seed, a, b)`, e.g. (seed, iteration, path).
    pub fn new(seed: u64, a: u64, b: u64) -> Rng {
        let k = mix64(seed ^ mix64(a.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ mix64(b)));
        let mut r = Rng {
            state: 0,
            inc: (mix64(k ^ 0xDA94_2042_E4DD_58B5) << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(k);
        r.next_u32();
        r
    }

    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    #[inline]
    pub fn next_vec2(&mut self) -> Vec2 {
        let x = self.next_f32();
        Vec2::new(x, self.next_f32())
    }

    #[inline]
    pub fn next_vec3(&mut self) -> Vec3 {
        let x = self.next_f32();
        let y = self.next_f32();
        Vec3::new(x, y, self.next_f32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let mut a = Rng::new(1234, 0, 5);
        let mut b = Rng::new(1234, 0, 5);
        let mut c = Rng::new(1234, 0, 6);
        let xa: Vec<u32> = (0..8).map(|_| a.next_u32()).collect();
        let xb: Vec<u32> = (0..8).map(|_| b.next_u32()).collect();
        let xc: Vec<u32> = (0..8).map(|_| c.next_u32()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn uniform_mean_and_range() {
        let mut r = Rng::new(1, 2, 3);
        let n = 200_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let u = r.next_f32();
            assert!((0.0..1.0).contains(&u));
            sum += u as f64;
        }
        // standard error of the mean of U(0,1): 1/sqrt(12 n) ~ 6.5e-4; allow 5 sigma
        assert!((sum / n as f64 - 0.5).abs() < 3.3e-3);
    }
}
