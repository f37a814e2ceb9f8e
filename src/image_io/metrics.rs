//! Error metrics of an image against a reference.

use std::path::Path;

use super::Image;
use crate::{Error, Result};

/// Relative mean squared error: the mean over pixels and channels of
/// `(x - ref)^2 / (ref^2 + 0.01)`, accumulated in f64 (0 for empty images).
/// [`Error::Usage`] if the sizes differ.
pub fn rel_mse(img: &Image, reference: &Image) -> Result<f64> {
    if img.width != reference.width || img.height != reference.height {
        return Err(Error::usage(format!(
            "relMSE needs images of the same size, got {}x{} and reference {}x{}",
            img.width, img.height, reference.width, reference.height
        )));
    }
    img.check_len(Path::new("<image>"))?;
    reference.check_len(Path::new("<reference>"))?;
    if img.data.is_empty() {
        return Ok(0.0);
    }
    let mut sum = 0.0f64;
    for (p, r) in img.data.iter().zip(&reference.data) {
        for (x, r) in p.to_array().into_iter().zip(r.to_array()) {
            let (x, r) = (f64::from(x), f64::from(r));
            let d = x - r;
            sum += d * d / (r * r + 0.01);
        }
    }
    Ok(sum / (img.data.len() * 3) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;

    #[test]
    fn rel_mse_values() {
        let mut reference = Image::new(2, 1);
        reference.data = vec![Rgb::ZERO, Rgb::ONE];
        assert_eq!(rel_mse(&reference, &reference).unwrap(), 0.0);
        let mut shifted = reference.clone();
        for p in &mut shifted.data {
            *p += Rgb::splat(0.5);
        }
        // Pixel 0: 0.25 / 0.01 = 25; pixel 1: 0.25 / 1.01; same for all channels.
        let expected = (25.0 + 0.25 / 1.01) / 2.0;
        let got = rel_mse(&shifted, &reference).unwrap();
        assert!((got - expected).abs() < 1e-9, "{got} vs {expected}");
        assert!(rel_mse(&Image::new(1, 2), &reference).is_err());
    }
}
