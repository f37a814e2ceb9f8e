//! Accumulation of pixel estimates over iterations.

use crate::image_io::Image;
use crate::math::Rgb;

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
