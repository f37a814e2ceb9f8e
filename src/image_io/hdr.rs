//! Radiance HDR (RGBE), written through the `image` crate; values RGBE cannot hold
//! (NaN, negative, infinite, too small) are mapped to ones it can.

use std::path::Path;

use super::Image;
use crate::{Error, Result};

/// Makes a channel safe for RGBE: NaN and negatives become 0, +inf and huge
/// values clamp to the largest representable magnitude.
fn rgbe_safe(c: f32) -> f32 {
    if c.is_nan() || c <= 0.0 {
        0.0
    } else {
        c.min(1.0e38)
    }
}

pub(super) fn encode_hdr(img: &Image, name: &Path) -> Result<Vec<u8>> {
    let pixels: Vec<image::Rgb<f32>> = img
        .data
        .iter()
        .map(|p| {
            let c = p.to_array().map(rgbe_safe);
            // Below ~2^-128 the RGBE exponent underflows; such pixels are black.
            if c[0].max(c[1]).max(c[2]) < 1.0e-30 {
                image::Rgb([0.0; 3])
            } else {
                image::Rgb(c)
            }
        })
        .collect();
    let mut out = Vec::new();
    image::codecs::hdr::HdrEncoder::new(&mut out)
        .encode(&pixels, img.width, img.height)
        .map_err(|e| Error::image(name, format!("HDR encoding failed: {e}")))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{temp_dir, test_image};
    use super::super::{read_image, write_image};
    use crate::math::Rgb;
    use std::fs;

    #[test]
    fn hdr_round_trip_within_rgbe_precision() {
        let dir = temp_dir("hdr");
        let path = dir.join("a.HDR");
        let mut img = test_image();
        img.data[3] = Rgb::new(250.0, 300.0, 280.0);
        write_image(&path, &img).unwrap();
        let back = read_image(&path).unwrap();
        assert_eq!((back.width, back.height), (7, 3));
        for (p, q) in img.data.iter().zip(&back.data) {
            let tol = 0.01 * p.max_element();
            assert!((*p - *q).abs().max_element() <= tol, "{p} vs {q}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }
}
