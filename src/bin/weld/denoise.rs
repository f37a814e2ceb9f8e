//! `weld render --denoise`: Intel Open Image Denoise (OIDN) on the rendered image, with the
//! albedo and normal AOVs as its auxiliary images ([`weld::aov`]). Only in a build with
//! the `oidn` feature; elsewhere `--denoise` is an error that says how to get it.

use weld::error::{Error, Result};
use weld::image_io::Image;

/// Whether this build can denoise: an error saying how to enable it where it cannot.
pub fn check_available() -> Result<()> {
    if cfg!(feature = "oidn") {
        Ok(())
    } else {
        Err(Error::usage(
            "--denoise needs Intel Open Image Denoise: build with `cargo build --release --features oidn` (the library is found through OIDN_DIR or pkg-config)",
        ))
    }
}

/// The denoised `color`, from the albedo and normal images of the same size (OIDN's
/// ray-tracing filter for HDR images).
#[cfg(feature = "oidn")]
pub fn denoise(color: &Image, albedo: &Image, normal: &Image) -> Result<Image> {
    let flat = |img: &Image| -> Vec<f32> { img.data.iter().flat_map(|p| p.to_array()).collect() };
    let (input, albedo, normal) = (flat(color), flat(albedo), flat(normal));
    let mut output = vec![0.0f32; input.len()];
    let device = oidn::Device::new().map_err(|e| Error::usage(format!("--denoise: {e:?}")))?;
    oidn::RayTracing::try_new(&device)
        .map_err(|e| Error::usage(format!("--denoise: {e:?}")))?
        .hdr(true)
        .albedo_normal(&albedo, &normal)
        .image_dimensions(color.width, color.height)
        .filter(&input, &mut output)
        .map_err(|e| Error::usage(format!("--denoise: {e:?}")))?;
    if let Err(e) = device.get_error() {
        return Err(Error::usage(format!("--denoise: {e:?}")));
    }
    let data = output
        .chunks_exact(3)
        .map(|c| weld::math::Rgb::new(c[0], c[1], c[2]))
        .collect();
    Ok(Image {
        width: color.width,
        height: color.height,
        data,
    })
}

/// Without the `oidn` feature: the error of [`check_available`].
#[cfg(not(feature = "oidn"))]
pub fn denoise(_color: &Image, _albedo: &Image, _normal: &Image) -> Result<Image> {
    check_available()?;
    Err(Error::usage("--denoise: this build has no denoiser"))
}
