//! Image files: a linear RGB float [`Image`], error metrics, and reading and
//! writing OpenEXR, PFM, Radiance HDR and PNG, one file per format.
//!
//! Writers never leave half a file behind: [`write_image`] encodes in memory and
//! writes the bytes with [`crate::fs::write_file_atomic`] (a temporary file next to
//! the target, flushed and renamed over it; an output path that is a symbolic link is
//! written through to the file it names). NaN and infinite pixel values never make a
//! writer fail or panic.
//!
//! Readers read regular files only, of at most [`MAX_IMAGE_FILE_BYTES`] and
//! [`MAX_IMAGE_PIXELS`] ([`crate::input::read_bounded`]), and refuse images with
//! NaN or infinite values, naming the file and the texel; [`read_radiance_image`]
//! (textures, environment maps) refuses negative values too.
//!
//! - `pfm`: portable float maps, read and written by hand ([`read_pfm`], [`decode_pfm`]);
//! - `exr`: OpenEXR, with extra channels for [`Layer`]s ([`read_exr_channels`]);
//! - `hdr`, `png`: Radiance RGBE and 8-bit sRGB through the `image` crate;
//! - `layers`: images with extra per-pixel outputs ([`write_image_with_layers`]);
//! - `metrics`: error metrics against a reference ([`rel_mse`]).

mod exr;
mod hdr;
mod layer;
mod layers;
mod metrics;
mod pfm;
mod png;
#[cfg(test)]
mod test_support;

use std::io::Cursor;
use std::path::Path;

use crate::math::Rgb;
use crate::{Error, Result};

pub use exr::{read_exr_channels, ExrChannels};
pub use layer::Layer;
pub use layers::{sibling_path, write_image_with_layers};
pub use metrics::rel_mse;
pub use pfm::{decode_pfm, read_pfm};

/// A linear RGB float image, row 0 at the TOP, data row-major (index = y * width + x).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Number of columns.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
    /// `width * height` pixels, row-major, top row first.
    pub data: Vec<Rgb>,
}

impl Image {
    /// A black image of the given size.
    pub fn new(width: usize, height: usize) -> Image {
        Image {
            width,
            height,
            data: vec![Rgb::ZERO; width * height],
        }
    }

    /// The pixel at column `x`, row `y` (row 0 at the top).
    ///
    /// # Panics
    /// If `x >= width` or `y >= height`.
    pub fn get(&self, x: usize, y: usize) -> Rgb {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside a {}x{} image",
            self.width,
            self.height
        );
        self.data[y * self.width + x]
    }

    /// The mean pixel value, accumulated in f64; black for an empty image.
    pub fn mean(&self) -> Rgb {
        if self.data.is_empty() {
            return Rgb::ZERO;
        }
        let mut sum = [0.0f64; 3];
        for p in &self.data {
            sum[0] += f64::from(p.x);
            sum[1] += f64::from(p.y);
            sum[2] += f64::from(p.z);
        }
        let n = self.data.len() as f64;
        Rgb::new(
            (sum[0] / n) as f32,
            (sum[1] / n) as f32,
            (sum[2] / n) as f32,
        )
    }

    /// Box-downsample by an integer factor: each output pixel is the mean of a
    /// `factor x factor` block. Width and height must be divisible by `factor`
    /// (and `factor` must be positive); otherwise [`Error::Usage`].
    pub fn downsample(&self, factor: usize) -> Result<Image> {
        if factor == 0 {
            return Err(Error::usage("downsample factor must be at least 1"));
        }
        if self.width % factor != 0 || self.height % factor != 0 {
            return Err(Error::usage(format!(
                "cannot downsample a {}x{} image by {factor}: both dimensions must be divisible by it",
                self.width, self.height
            )));
        }
        self.check_len(Path::new("<image>"))?;
        let (w, h) = (self.width / factor, self.height / factor);
        let inv = 1.0 / (factor * factor) as f64;
        let mut out = Image::new(w, h);
        for oy in 0..h {
            for ox in 0..w {
                let mut sum = [0.0f64; 3];
                for y in oy * factor..(oy + 1) * factor {
                    let row = &self.data[y * self.width..(y + 1) * self.width];
                    for p in &row[ox * factor..(ox + 1) * factor] {
                        sum[0] += f64::from(p.x);
                        sum[1] += f64::from(p.y);
                        sum[2] += f64::from(p.z);
                    }
                }
                out.data[oy * w + ox] = Rgb::new(
                    (sum[0] * inv) as f32,
                    (sum[1] * inv) as f32,
                    (sum[2] * inv) as f32,
                );
            }
        }
        Ok(out)
    }

    /// Error unless `data.len() == width * height` (the fields are public).
    fn check_len(&self, name: &Path) -> Result<()> {
        match self.width.checked_mul(self.height) {
            Some(n) if n == self.data.len() => Ok(()),
            _ => Err(Error::image(
                name,
                format!(
                    "image is {}x{} but holds {} pixels",
                    self.width,
                    self.height,
                    self.data.len()
                ),
            )),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// OpenEXR, 32-bit float RGB.
    Exr,
    /// Portable float map, 32-bit float RGB, little-endian.
    Pfm,
    /// Radiance RGBE.
    Hdr,
    /// 8-bit sRGB PNG (values clamped to [0, 1]).
    Png,
}

const SUPPORTED: &str = ".exr, .pfm, .hdr, .png";

impl ImageFormat {
    /// The format named by the extension of `path`: `.exr`, `.pfm`, `.hdr`,
    /// `.png` (any case); anything else (or none) is [`Error::Usage`] naming the
    /// path and listing the supported extensions.
    pub fn from_path(path: &Path) -> Result<ImageFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("exr") => Ok(ImageFormat::Exr),
            Some("pfm") => Ok(ImageFormat::Pfm),
            Some("hdr") => Ok(ImageFormat::Hdr),
            Some("png") => Ok(ImageFormat::Png),
            Some(other) => Err(Error::usage(format!(
                "{}: unsupported image extension '.{other}' (supported: {SUPPORTED})",
                path.display()
            ))),
            None => Err(Error::usage(format!(
                "{}: no image extension (supported: {SUPPORTED})",
                path.display()
            ))),
        }
    }
}

/// Writes the image in the format its extension names, atomically
/// ([`crate::fs::write_file_atomic`]): no reader ever sees half an image, an output
/// path that is a symbolic link has the file it names replaced, and on any error no
/// file is left behind. Errors name the path.
pub fn write_image(path: &Path, img: &Image) -> Result<()> {
    let format = ImageFormat::from_path(path)?;
    let bytes = encode_named(img, format, path)?;
    crate::fs::write_file_atomic(path, &bytes)
}

/// Encodes the image to bytes in the given format (used by [`write_image`] and
/// by reports that embed PNGs). Empty or inconsistent images are an error.
pub fn encode(img: &Image, format: ImageFormat) -> Result<Vec<u8>> {
    encode_named(img, format, Path::new("<memory>"))
}

fn encode_named(img: &Image, format: ImageFormat, name: &Path) -> Result<Vec<u8>> {
    img.check_len(name)?;
    if img.width == 0 || img.height == 0 {
        return Err(Error::image(
            name,
            format!("cannot encode an empty {}x{} image", img.width, img.height),
        ));
    }
    match format {
        ImageFormat::Pfm => Ok(pfm::encode_pfm(img)),
        ImageFormat::Exr => exr::encode_exr(img, name),
        ImageFormat::Hdr => hdr::encode_hdr(img, name),
        ImageFormat::Png => png::encode_png(img, name),
    }
}

/// Largest image file read (bytes).
pub const MAX_IMAGE_FILE_BYTES: u64 = 1 << 30;

/// Most pixels of an image read (a 16384 x 8192 environment map; 1.5 GiB as linear RGB).
pub const MAX_IMAGE_PIXELS: usize = 1 << 27;

/// The bytes of an image file ([`crate::input::read_bounded`]).
fn read_file(path: &Path) -> Result<Vec<u8>> {
    crate::input::read_bounded(path, MAX_IMAGE_FILE_BYTES).map_err(|e| Error::io(path, e))
}

/// Error unless a `width x height` image is within [`MAX_IMAGE_PIXELS`].
fn check_pixel_count(width: usize, height: usize, path: &Path) -> Result<()> {
    match width.checked_mul(height) {
        Some(n) if n <= MAX_IMAGE_PIXELS => Ok(()),
        _ => Err(Error::image(
            path,
            format!("a {width}x{height} image is too large (at most {MAX_IMAGE_PIXELS} pixels)"),
        )),
    }
}

/// What `bytes` look like, for messages about a file that is not what its name says:
/// a kind from the first bytes ("a PNG image", "text"), never the bytes themselves.
pub(crate) fn content_kind(bytes: &[u8]) -> &'static str {
    const MAGICS: &[(&[u8], &str)] = &[
        (b"\x89PNG", "a PNG image"),
        (b"\x76\x2f\x31\x01", "an OpenEXR image"),
        (b"#?RADIANCE", "a Radiance HDR image"),
        (b"#?RGBE", "a Radiance HDR image"),
        (b"\xff\xd8\xff", "a JPEG image"),
        (b"P1", "a Netpbm image"),
        (b"P2", "a Netpbm image"),
        (b"P3", "a Netpbm image"),
        (b"P4", "a Netpbm image"),
        (b"P5", "a Netpbm image"),
        (b"P6", "a Netpbm image"),
        (b"ply", "a PLY mesh"),
        (b"\x1f\x8b", "gzip data"),
        (b"PK\x03\x04", "a zip archive"),
        (b"<", "XML or HTML"),
    ];
    if bytes.is_empty() {
        return "an empty file";
    }
    if let Some((_, kind)) = MAGICS.iter().find(|(m, _)| bytes.starts_with(m)) {
        return kind;
    }
    let head = &bytes[..bytes.len().min(512)];
    let text = std::str::from_utf8(head).is_ok_and(|s| {
        s.chars()
            .all(|c| !c.is_control() || c.is_ascii_whitespace())
    });
    if text {
        "text"
    } else {
        "binary data"
    }
}

/// A value read from a file's header, as messages show it: ` 'value'` when it is short
/// and printable ASCII, else nothing (the message says what is wrong without it).
pub(crate) fn excerpt(value: &str) -> String {
    if value.len() <= 16 && value.bytes().all(|b| b.is_ascii_graphic()) {
        format!(" '{value}'")
    } else {
        String::new()
    }
}

/// Which texel values an image read may hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Texels {
    /// Finite values (reference images may hold negative values, from filters with
    /// negative lobes).
    Finite,
    /// Finite, non-negative values (radiance and reflectance).
    Radiance,
}

/// Error naming the first texel (column, row from the top) that `allowed` excludes.
fn check_texels(img: &Image, path: &Path, allowed: Texels) -> Result<()> {
    let bad = |c: Rgb| !c.is_finite() || (allowed == Texels::Radiance && c.min_element() < 0.0);
    let Some(i) = img.data.iter().position(|&c| bad(c)) else {
        return Ok(());
    };
    let c = img.data[i];
    let what = if c.is_nan() {
        "NaN"
    } else if !c.is_finite() {
        "infinite"
    } else {
        "negative"
    };
    let w = img.width.max(1);
    Err(Error::image(
        path,
        format!(
            "texel ({}, {}) (column, row from the top) is {what}: ({}, {}, {}); an image that could not give a finite, non-negative result is refused",
            i % w,
            i / w,
            c.x,
            c.y,
            c.z
        ),
    ))
}

/// Reads `.exr`, `.hdr`, `.png` or `.pfm` (by extension, any case) into a
/// linear image; PNG is sRGB-decoded to linear. Only regular files, of at most
/// [`MAX_IMAGE_FILE_BYTES`] and [`MAX_IMAGE_PIXELS`], and only finite values
/// (negative ones pass: see [`read_radiance_image`]). Errors name the path (and
/// the first bad texel).
pub fn read_image(path: &Path) -> Result<Image> {
    read_checked(path, Texels::Finite)
}

/// [`read_image`] for images of radiance or reflectance (textures, environment
/// maps): a negative value is refused too, naming the texel.
pub fn read_radiance_image(path: &Path) -> Result<Image> {
    read_checked(path, Texels::Radiance)
}

fn read_checked(path: &Path, allowed: Texels) -> Result<Image> {
    crate::input::refuse_directory(path).map_err(|e| Error::io(path, e))?;
    let img = match ImageFormat::from_path(path)? {
        ImageFormat::Pfm => decode_pfm(&read_file(path)?, path)?,
        ImageFormat::Exr => exr::read_exr(path)?,
        ImageFormat::Hdr => read_encoded(path, image::ImageFormat::Hdr, false)?,
        ImageFormat::Png => read_encoded(path, image::ImageFormat::Png, true)?,
    };
    check_texels(&img, path, allowed)?;
    Ok(img)
}

/// Reads a PNG, JPEG or HDR file with the `image` crate into a linear image
/// (sRGB-decoded when `srgb`); regular files within the caps only, never empty.
pub(crate) fn read_encoded(path: &Path, format: image::ImageFormat, srgb: bool) -> Result<Image> {
    let bytes = read_file(path)?;
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    // Room for the decoder's buffer of the largest image read, at 16 bytes a pixel.
    limits.max_alloc = Some(MAX_IMAGE_PIXELS as u64 * 16);
    reader.limits(limits);
    let decoded = reader
        .decode()
        .map_err(|e| Error::image(path, e))?
        .into_rgb32f();
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    if w == 0 || h == 0 {
        return Err(Error::image(path, "the image is empty"));
    }
    check_pixel_count(w, h, path)?;
    let data = decoded
        .pixels()
        .map(|p| {
            let c = if srgb {
                p.0.map(png::srgb_to_linear)
            } else {
                p.0
            };
            Rgb::from_array(c)
        })
        .collect();
    Ok(Image {
        width: w,
        height: h,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::test_support::{list, temp_dir, test_image};
    use super::*;
    use std::fs;

    #[test]
    fn writers_survive_non_finite_values() {
        let mut img = Image::new(4, 2);
        img.data = vec![
            Rgb::new(f32::NAN, 1.0, 2.0),
            Rgb::new(f32::INFINITY, 0.5, 0.0),
            Rgb::new(f32::NEG_INFINITY, -3.0, f32::NAN),
            Rgb::splat(f32::MAX),
            Rgb::splat(1.0e-40),
            Rgb::splat(-1.0),
            Rgb::new(f32::INFINITY, f32::INFINITY, f32::INFINITY),
            Rgb::splat(f32::NAN),
        ];
        for format in [
            ImageFormat::Exr,
            ImageFormat::Pfm,
            ImageFormat::Hdr,
            ImageFormat::Png,
        ] {
            let bytes = encode(&img, format).unwrap();
            assert!(!bytes.is_empty(), "{format:?}");
        }
        let hdr = encode(&img, ImageFormat::Hdr).unwrap();
        let back = image::load_from_memory_with_format(&hdr, image::ImageFormat::Hdr)
            .unwrap()
            .into_rgb32f();
        assert!(back
            .pixels()
            .all(|p| p.0.iter().all(|c| c.is_finite() && *c >= 0.0)));
    }

    #[test]
    fn encode_rejects_empty_and_inconsistent_images() {
        assert!(encode(&Image::new(0, 3), ImageFormat::Png).is_err());
        let mut img = Image::new(2, 2);
        img.data.pop();
        assert!(encode(&img, ImageFormat::Pfm).is_err());
    }

    #[test]
    fn format_from_path() {
        let f = |s: &str| ImageFormat::from_path(Path::new(s));
        assert_eq!(f("a.exr").unwrap(), ImageFormat::Exr);
        assert_eq!(f("dir/a.EXR").unwrap(), ImageFormat::Exr);
        assert_eq!(f("a.Pfm").unwrap(), ImageFormat::Pfm);
        assert_eq!(f("a.HDR").unwrap(), ImageFormat::Hdr);
        assert_eq!(f("a.PNG").unwrap(), ImageFormat::Png);
        for bad in ["a.jpg", "noext", "dir.png/file", ".png"] {
            match f(bad) {
                Err(e @ Error::Usage(_)) => {
                    let msg = e.to_string();
                    assert!(msg.contains(bad) && msg.contains(".exr"), "{msg}");
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn write_to_missing_directory_fails_and_leaves_nothing() {
        let dir = temp_dir("missing");
        let missing = dir.join("does-not-exist");
        let path = missing.join("a.png");
        let err = write_image(&path, &test_image()).unwrap_err();
        assert!(err.to_string().contains("a.png"), "{err}");
        assert!(!missing.exists());
        assert!(list(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_rename_leaves_no_temporary() {
        // The target is a non-empty directory, so the rename fails.
        let dir = temp_dir("rename");
        let target = dir.join("out.pfm");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("x"), b"x").unwrap();
        assert!(write_image(&target, &test_image()).is_err());
        assert_eq!(list(&dir), vec!["out.pfm".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn successful_write_leaves_only_the_file() {
        let dir = temp_dir("clean");
        let img = test_image();
        for name in ["a.exr", "a.pfm", "a.hdr", "a.png"] {
            write_image(&dir.join(name), &img).unwrap();
        }
        // Overwriting replaces the file in place.
        write_image(&dir.join("a.pfm"), &img).unwrap();
        assert_eq!(list(&dir), vec!["a.exr", "a.hdr", "a.pfm", "a.png"]);
        assert_eq!(
            fs::read(dir.join("a.pfm")).unwrap(),
            encode(&img, ImageFormat::Pfm).unwrap()
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Every reader refuses NaN and infinite values, naming the file and the texel;
    /// negative values pass [`read_image`] (references) but not [`read_radiance_image`].
    #[test]
    fn readers_refuse_non_finite_texels() {
        let dir = temp_dir("texels");
        for (name, v, what, radiance_only) in [
            ("nan.pfm", f32::NAN, "NaN", false),
            ("inf.exr", f32::INFINITY, "infinite", false),
            ("neg.pfm", -1.0, "negative", true),
        ] {
            let mut img = test_image();
            img.data[7 * 2 + 3].y = v;
            let path = dir.join(name);
            write_image(&path, &img).unwrap();
            let e = read_radiance_image(&path).unwrap_err().to_string();
            assert!(
                e.contains(name) && e.contains("texel (3, 2)") && e.contains(what),
                "{e}"
            );
            assert_eq!(read_image(&path).is_ok(), radiance_only, "{name}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_output_link_is_written_through_to_its_target() {
        let dir = temp_dir("link");
        let img = test_image();
        fs::create_dir(dir.join("sub")).unwrap();
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("sub/t.pfm", dir.join("l.pfm")).unwrap();
            write_image(&dir.join("l.pfm"), &img).unwrap();
            write_image(&dir.join("l.pfm"), &img).unwrap();
            assert!(fs::symlink_metadata(dir.join("l.pfm"))
                .unwrap()
                .file_type()
                .is_symlink());
            assert_eq!(read_pfm(&dir.join("sub/t.pfm")).unwrap(), img);
            assert_eq!(list(&dir.join("sub")), vec!["t.pfm"]);
            assert_eq!(
                crate::fs::resolve_output(&dir.join("l.pfm")).unwrap(),
                dir.join("sub/t.pfm")
            );
        }
        assert_eq!(
            crate::fs::resolve_output(&dir.join("x.pfm")).unwrap(),
            dir.join("x.pfm")
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn downsample_block_means() {
        let mut img = Image::new(4, 2);
        for y in 0..2 {
            for x in 0..4 {
                let v = (x + 10 * y) as f32;
                img.data[y * 4 + x] = Rgb::new(v, 2.0 * v, -v);
            }
        }
        let small = img.downsample(2).unwrap();
        assert_eq!((small.width, small.height), (2, 1));
        // Blocks {0, 1, 10, 11} and {2, 3, 12, 13}.
        assert_eq!(
            small.data,
            vec![Rgb::new(5.5, 11.0, -5.5), Rgb::new(7.5, 15.0, -7.5)]
        );
        assert_eq!(img.downsample(1).unwrap(), img);
        assert!(matches!(img.downsample(3), Err(Error::Usage(_))));
        assert!(matches!(img.downsample(0), Err(Error::Usage(_))));
    }

    #[test]
    fn get_and_mean() {
        let img = test_image();
        assert_eq!(img.get(3, 1), img.data[10]);
        let mut two = Image::new(2, 1);
        two.data = vec![Rgb::new(1.0, 2.0, 3.0), Rgb::new(3.0, 4.0, 5.0)];
        assert_eq!(two.mean(), Rgb::new(2.0, 3.0, 4.0));
        assert_eq!(Image::new(0, 0).mean(), Rgb::ZERO);
    }
}
