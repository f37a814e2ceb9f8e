//! A named per-pixel output beside an image ([`Layer`], an output variable) and its view
//! as an image.

use super::Image;
use crate::math::Rgb;

/// A named per-pixel output beside an image (an AOV): `channels.len()` values a pixel,
/// pixels row-major from the top row, in `data`.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// The layer's name, the prefix of its EXR channels (`albedo` in `albedo.R`).
    pub name: String,
    /// The channels within the layer (`R`, `G`, `B` or `X`, `Y`, `Z`, or one).
    pub channels: Vec<String>,
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Layer {
    /// The layer as an RGB image (one channel shown grey); with `visualise`, as an 8-bit
    /// format shows it: X, Y, Z channels (normals) mapped from [-1, 1] to [0, 1].
    pub fn to_image(&self, visualise: bool) -> Image {
        let k = self.channels.len().max(1);
        let xyz = self.channels.first().is_some_and(|c| c == "X");
        let data = self
            .data
            .chunks_exact(k)
            .map(|c| {
                let p = match c {
                    [v] => Rgb::splat(*v),
                    [r, g, b, ..] => Rgb::new(*r, *g, *b),
                    _ => Rgb::ZERO,
                };
                if visualise && xyz {
                    p * 0.5 + Rgb::splat(0.5)
                } else {
                    p
                }
            })
            .collect();
        Image {
            width: self.width,
            height: self.height,
            data,
        }
    }
}
