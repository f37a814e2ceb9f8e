//! 8-bit sRGB PNG through the `image` crate, and the sRGB transfer function both ways.

use std::path::Path;

use super::Image;
use crate::{Error, Result};

/// The sRGB transfer function (linear to encoded), exact piecewise curve.
fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB transfer function (encoded to linear).
pub(super) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear value to an 8-bit sRGB code; NaN maps to 0, out-of-range clamps.
fn to_srgb8(c: f32) -> u8 {
    if c.is_nan() {
        return 0;
    }
    let c = c.clamp(0.0, 1.0);
    (linear_to_srgb(c) * 255.0).round().clamp(0.0, 255.0) as u8
}

pub(super) fn encode_png(img: &Image, name: &Path) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let too_big = || Error::image(name, "image too large for PNG");
    let w = u32::try_from(img.width).map_err(|_| too_big())?;
    let h = u32::try_from(img.height).map_err(|_| too_big())?;
    let bytes: Vec<u8> = img
        .data
        .iter()
        .flat_map(|p| p.to_array().map(to_srgb8))
        .collect();
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&bytes, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::image(name, format!("PNG encoding failed: {e}")))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::temp_dir;
    use super::super::{encode, read_image, write_image, ImageFormat};
    use super::*;
    use crate::math::Rgb;
    use std::fs;

    #[test]
    fn png_has_known_8bit_values() {
        let mut img = Image::new(6, 2);
        let values = [0.0, 0.5, 1.0, 2.5, f32::NAN, 0.002];
        for (x, v) in values.into_iter().enumerate() {
            img.data[x] = Rgb::splat(v);
            img.data[6 + x] = Rgb::new(v, 0.0, 1.0);
        }
        let bytes = encode(&img, ImageFormat::Png).unwrap();
        let decoded = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
            .unwrap()
            .into_rgb8();
        assert_eq!(decoded.dimensions(), (6, 2));
        // 0.002 is on the linear segment: 12.92 * 0.002 * 255 = 6.59 -> 7.
        let expected = [0u8, 188, 255, 255, 0, 7];
        for (x, e) in expected.into_iter().enumerate() {
            assert_eq!(decoded.get_pixel(x as u32, 0).0, [e; 3], "x = {x}");
            assert_eq!(decoded.get_pixel(x as u32, 1).0, [e, 0, 255], "x = {x}");
        }
        // Reading back decodes sRGB to linear.
        let dir = temp_dir("png");
        let path = dir.join("a.png");
        write_image(&path, &img).unwrap();
        let back = read_image(&path).unwrap();
        assert!((back.get(1, 0).x - 0.5).abs() < 0.005, "{}", back.get(1, 0));
        assert_eq!(back.get(2, 0), Rgb::ONE);
        assert_eq!(back.get(0, 0), Rgb::ZERO);
        fs::remove_dir_all(&dir).unwrap();
    }
}
