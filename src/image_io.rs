//! Image files: a linear RGB float [`Image`], error metrics, and reading and
//! writing OpenEXR, PFM, Radiance HDR and PNG.
//!
//! Writers never leave half a file behind: [`write_image`] encodes in memory,
//! writes a temporary file next to the target, flushes it and renames it over
//! the target (an output path that is a symbolic link is written through to the
//! file it names). NaN and infinite pixel values never make a writer fail or panic.
//!
//! Readers read regular files only, of at most [`MAX_IMAGE_FILE_BYTES`] and
//! [`MAX_IMAGE_PIXELS`] ([`crate::input::read_bounded`]), and refuse images with
//! NaN or infinite values, naming the file and the texel; [`read_radiance_image`]
//! (textures, environment maps) refuses negative values too.

use std::fs;
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::math::Rgb;
use crate::{Error, Result};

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

/// The output formats, chosen by file extension (case-insensitive).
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

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Most symbolic links followed from an output path to the file written.
const MAX_OUTPUT_LINKS: usize = 40;

/// The file an output path names: `path` itself, or, when it is a symbolic link
/// (to a link ...), the file at the end of the chain, which need not exist yet.
/// Writers replace that file and leave the links as they are.
///
/// # Errors
/// A link that cannot be read, or more than 40 links in a row (a cycle).
pub fn resolve_output(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_OUTPUT_LINKS {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = fs::read_link(&p)
                    .map_err(|e| Error::io(path, format!("cannot read the link: {e}")))?;
                // A relative target is relative to the link's directory; an absolute
                // one replaces the path.
                p = match p.parent() {
                    Some(dir) => dir.join(target),
                    None => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(Error::io(
        path,
        format!("more than {MAX_OUTPUT_LINKS} symbolic links in a row"),
    ))
}

/// Writes the image in the format its extension names.
///
/// The bytes go to a temporary file in the same directory as the target
/// (`.name.tmp-<pid>-<counter>`), which is flushed to disk and then renamed over
/// the target, so no reader ever sees half an image. The target is `path`, or
/// the file a symbolic link `path` names ([`resolve_output`]): the link stays and
/// the file it points to is replaced. On any error the temporary file is removed
/// and no file is left behind. Errors name the path.
pub fn write_image(path: &Path, img: &Image) -> Result<()> {
    let format = ImageFormat::from_path(path)?;
    let bytes = encode_named(img, format, path)?;
    write_file_atomic(path, &bytes)
}

/// Writes `bytes` to `path` as [`write_image`] writes an image: through a temporary file
/// beside the target (`.name.tmp-<pid>-<counter>`), flushed and renamed over it, so that
/// no reader ever sees half a file; on any error nothing is left behind. While the
/// temporary file exists it is listed for [`remove_pending_temporaries`]. Errors name the
/// path.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let target = resolve_output(path)?;
    let file_name = target
        .file_name()
        .ok_or_else(|| Error::io(path, "not a file name"))?;
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(
        ".tmp-{}-{}",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let tmp = dir.join(tmp_name);

    let pending = Pending::new(&tmp);
    let mut file = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| Error::io(path, format!("cannot create {}: {e}", tmp.display())))?;
    let written = file
        .write_all(bytes)
        .and_then(|()| file.flush())
        .and_then(|()| file.sync_all());
    drop(file);
    let result = written
        .map_err(|e| Error::io(path, format!("cannot write {}: {e}", tmp.display())))
        .and_then(|()| fs::rename(&tmp, &target).map_err(|e| Error::io(path, e)));
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    drop(pending);
    result
}

/// The temporary files of the atomic writes in progress (of every thread).
static PENDING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A temporary file listed in [`PENDING`] while it lives.
struct Pending(PathBuf);

impl Pending {
    fn new(tmp: &Path) -> Pending {
        if let Ok(mut p) = PENDING.lock() {
            p.push(tmp.to_path_buf());
        }
        Pending(tmp.to_path_buf())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if let Ok(mut p) = PENDING.lock() {
            if let Some(i) = p.iter().position(|q| *q == self.0) {
                p.swap_remove(i);
            }
        }
    }
}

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

/// Removes the temporary files of the atomic writes in progress ([`write_file_atomic`]):
/// for a process about to exit in the middle of a write (a second interrupt), so that
/// it leaves no partial file behind. The targets are untouched.
pub fn remove_pending_temporaries() {
    let list = match PENDING.lock() {
        Ok(p) => p.clone(),
        Err(p) => p.into_inner().clone(),
    };
    for tmp in list {
        let _ = fs::remove_file(tmp);
    }
}

/// The file a layer goes to beside the image `path` in formats without layers:
/// `out.png` gives `out.albedo.png`.
pub fn sibling_path(path: &Path, layer: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.{layer}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{layer}"),
    };
    path.with_file_name(name)
}

/// Writes the image with extra layers: in an EXR file as channels `NAME.C` beside `R`,
/// `G`, `B` (one part, as other renderers write their AOVs); in the other formats as
/// sibling files ([`sibling_path`]), PNG showing normals mapped to [0, 1]. Returns the
/// files written. Each file is written atomically ([`write_image`]).
pub fn write_image_with_layers(path: &Path, img: &Image, layers: &[Layer]) -> Result<Vec<PathBuf>> {
    let format = ImageFormat::from_path(path)?;
    if layers.is_empty() {
        write_image(path, img)?;
        return Ok(vec![path.to_path_buf()]);
    }
    if format == ImageFormat::Exr {
        img.check_len(path)?;
        let bytes = encode_exr_layers(img, layers, path)?;
        write_file_atomic(path, &bytes)?;
        return Ok(vec![path.to_path_buf()]);
    }
    let mut written = Vec::new();
    for layer in layers {
        let sibling = sibling_path(path, &layer.name);
        write_image(&sibling, &layer.to_image(format == ImageFormat::Png))?;
        written.push(sibling);
    }
    write_image(path, img)?;
    written.insert(0, path.to_path_buf());
    Ok(written)
}

fn encode_exr_layers(img: &Image, layers: &[Layer], name: &Path) -> Result<Vec<u8>> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, LayerAttributes, SmallVec, WritableImage,
    };
    if img.width == 0 || img.height == 0 {
        return Err(Error::image(name, "cannot encode an empty image"));
    }
    let plane = |k: usize| FlatSamples::F32(img.data.iter().map(|p| p.to_array()[k]).collect());
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (k, c) in ["R", "G", "B"].into_iter().enumerate() {
        list.push(AnyChannel::new(c, plane(k)));
    }
    for layer in layers {
        let k = layer.channels.len();
        if (layer.width, layer.height) != (img.width, img.height)
            || k == 0
            || layer.data.len() != k * img.data.len()
        {
            return Err(Error::image(
                name,
                format!(
                    "layer {} does not fit the {}x{} image",
                    layer.name, img.width, img.height
                ),
            ));
        }
        for (i, c) in layer.channels.iter().enumerate() {
            let values = layer.data.iter().skip(i).step_by(k).copied().collect();
            list.push(AnyChannel::new(
                format!("{}.{c}", layer.name).as_str(),
                FlatSamples::F32(values),
            ));
        }
    }
    let layer = exr::prelude::Layer::new(
        (img.width, img.height),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let mut out = Cursor::new(Vec::new());
    exr::prelude::Image::from_layer(layer)
        .write()
        .to_buffered(&mut out)
        .map_err(|e| Error::image(name, format!("EXR encoding failed: {e}")))?;
    Ok(out.into_inner())
}

/// An EXR file's channels: width, height and each channel's name with its values.
pub type ExrChannels = (usize, usize, Vec<(String, Vec<f32>)>);

/// Every channel of an EXR file's first layer by name (`R`, `albedo.R`, ...), each
/// `width * height` values from the top row: for tests and tools that read AOVs.
pub fn read_exr_channels(path: &Path) -> Result<ExrChannels> {
    use exr::prelude::{ReadChannels, ReadLayers};
    let bytes = read_file(path)?;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| Error::image(path, format!("cannot read EXR: {e}")))?;
    let size = image.layer_data.size;
    check_pixel_count(size.0, size.1, path)?;
    let channels = image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
        .collect();
    Ok((size.0, size.1, channels))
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
        ImageFormat::Pfm => Ok(encode_pfm(img)),
        ImageFormat::Exr => encode_exr(img, name),
        ImageFormat::Hdr => encode_hdr(img, name),
        ImageFormat::Png => encode_png(img, name),
    }
}

fn encode_pfm(img: &Image) -> Vec<u8> {
    let header = format!("PF\n{} {}\n-1.0\n", img.width, img.height);
    let mut out = Vec::with_capacity(header.len() + img.data.len() * 12);
    out.extend_from_slice(header.as_bytes());
    for row in img.data.chunks_exact(img.width).rev() {
        for p in row {
            for c in p.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    out
}

fn encode_exr(img: &Image, name: &Path) -> Result<Vec<u8>> {
    use exr::prelude::{SpecificChannels, Vec2, WritableImage};
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = img.data[y * img.width + x];
        (p.x, p.y, p.z)
    });
    let image = exr::prelude::Image::from_channels((img.width, img.height), channels);
    let mut out = Cursor::new(Vec::new());
    image
        .write()
        .to_buffered(&mut out)
        .map_err(|e| Error::image(name, format!("EXR encoding failed: {e}")))?;
    Ok(out.into_inner())
}

/// Makes a channel safe for RGBE: NaN and negatives become 0, +inf and huge
/// values clamp to the largest representable magnitude.
fn rgbe_safe(c: f32) -> f32 {
    if c.is_nan() || c <= 0.0 {
        0.0
    } else {
        c.min(1.0e38)
    }
}

fn encode_hdr(img: &Image, name: &Path) -> Result<Vec<u8>> {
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

/// The sRGB transfer function (linear to encoded), exact piecewise curve.
fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB transfer function (encoded to linear).
fn srgb_to_linear(c: f32) -> f32 {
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

fn encode_png(img: &Image, name: &Path) -> Result<Vec<u8>> {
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

/// Reads a PFM file: colour (`PF`) and greyscale (`Pf`), little- or big-endian
/// as the sign of the scale line says (negative = little-endian). Rows are
/// stored bottom row first as PFM defines and returned top row first; the
/// magnitude of the scale is ignored. Malformed input is [`Error::Image`] with
/// the path and what is wrong.
pub fn read_pfm(path: &Path) -> Result<Image> {
    let img = decode_pfm(&read_file(path)?, path)?;
    check_texels(&img, path, Texels::Finite)?;
    Ok(img)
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

/// Decodes PFM bytes like [`read_pfm`] (without its check of the values); `name`
/// is used in error messages. Never panics, and never allocates more than the
/// bytes present justify.
pub fn decode_pfm(bytes: &[u8], name: &Path) -> Result<Image> {
    let err = |msg: String| Error::image(name, format!("invalid PFM: {msg}"));
    let mut pos = 0usize;
    // Reads the next whitespace-separated header token (at most 32 bytes).
    let mut token = |what: &str| -> Result<String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
            if pos - start > 32 {
                return Err(err(format!("{what} is too long")));
            }
        }
        if start == pos {
            return Err(err(format!("file ends before the {what}")));
        }
        std::str::from_utf8(&bytes[start..pos])
            .map(str::to_owned)
            .map_err(|_| err(format!("{what} is not text")))
    };

    let magic = token("magic number")?;
    let channels = match magic.as_str() {
        "PF" => 3usize,
        "Pf" => 1usize,
        other => {
            return Err(err(format!(
                "magic number is '{}', expected 'PF' or 'Pf'",
                other.escape_default()
            )))
        }
    };
    let mut dim = |what: &str| -> Result<usize> {
        let t = token(what)?;
        match t.parse::<usize>() {
            Ok(0) => Err(err(format!("{what} is 0"))),
            Ok(v) => Ok(v),
            Err(_) => Err(err(format!(
                "{what} '{}' is not a positive integer",
                t.escape_default()
            ))),
        }
    };
    let width = dim("width")?;
    let height = dim("height")?;
    let scale_text = token("scale")?;
    let scale: f32 = scale_text
        .parse()
        .ok()
        .filter(|s: &f32| s.is_finite() && *s != 0.0)
        .ok_or_else(|| {
            err(format!(
                "scale '{}' is not a finite non-zero number",
                scale_text.escape_default()
            ))
        })?;
    let little_endian = scale < 0.0;
    // Exactly one whitespace byte separates the header from the data.
    match bytes.get(pos) {
        Some(b) if b.is_ascii_whitespace() => pos += 1,
        _ => return Err(err("no whitespace after the scale".into())),
    }
    let data = &bytes[pos..];
    let needed = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(channels))
        .and_then(|n| n.checked_mul(4))
        .ok_or_else(|| err(format!("dimensions {width}x{height} are too large")))?;
    if data.len() != needed {
        return Err(err(format!(
            "a {width}x{height} {} image needs {needed} bytes of data, the file has {}",
            if channels == 3 { "colour" } else { "greyscale" },
            data.len()
        )));
    }

    check_pixel_count(width, height, name)?;
    let mut img = Image::new(width, height);
    let mut samples = data.chunks_exact(4).map(|b| {
        let b = [b[0], b[1], b[2], b[3]];
        if little_endian {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    });
    for file_row in 0..height {
        let y = height - 1 - file_row;
        for p in &mut img.data[y * width..(y + 1) * width] {
            *p = if channels == 3 {
                // Lengths were checked above, so the iterator cannot run dry.
                let r = samples.next().unwrap_or(0.0);
                let g = samples.next().unwrap_or(0.0);
                let b = samples.next().unwrap_or(0.0);
                Rgb::new(r, g, b)
            } else {
                Rgb::splat(samples.next().unwrap_or(0.0))
            };
        }
    }
    Ok(img)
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
    let img = match ImageFormat::from_path(path)? {
        ImageFormat::Pfm => decode_pfm(&read_file(path)?, path)?,
        ImageFormat::Exr => read_exr(path)?,
        ImageFormat::Hdr => read_encoded(path, image::ImageFormat::Hdr, false)?,
        ImageFormat::Png => read_encoded(path, image::ImageFormat::Png, true)?,
    };
    check_texels(&img, path, allowed)?;
    Ok(img)
}

fn read_exr(path: &Path) -> Result<Image> {
    use exr::prelude::{ReadChannels, ReadLayers, Vec2};
    let bytes = read_file(path)?;
    let result = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            // A header claiming more than the pixel cap gets no pixel buffer (and
            // is refused below).
            |size: Vec2<usize>, _channels| match check_pixel_count(size.0, size.1, path) {
                Ok(()) => Image::new(size.width(), size.height()),
                Err(_) => Image {
                    width: size.0,
                    height: size.1,
                    data: Vec::new(),
                },
            },
            |img: &mut Image, Vec2(x, y): Vec2<usize>, (r, g, b, _a): (f32, f32, f32, f32)| {
                let w = img.width;
                if let Some(p) = img.data.get_mut(y * w + x) {
                    *p = Rgb::new(r, g, b);
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| Error::image(path, format!("cannot read EXR: {e}")))?;
    let img = result.layer_data.channel_data.pixels;
    check_pixel_count(img.width, img.height, path)?;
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
            let c = if srgb { p.0.map(srgb_to_linear) } else { p.0 };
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
    use super::*;

    /// A fresh, unique, empty directory under the system temp dir.
    fn temp_dir(tag: &str) -> PathBuf {
        static N: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "weld-image-io-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn list(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// 7x3 with a distinct value in every channel of every pixel.
    fn test_image() -> Image {
        let (w, h) = (7, 3);
        let mut img = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as f32;
                img.data[y * w + x] =
                    Rgb::new(0.1 + i * 0.37, 1.0 / (i + 1.5), i * i * 0.013 + 0.002);
            }
        }
        img
    }

    fn assert_bit_equal(a: &Image, b: &Image) {
        assert_eq!((a.width, a.height), (b.width, b.height));
        for (i, (p, q)) in a.data.iter().zip(&b.data).enumerate() {
            assert_eq!(
                p.to_array().map(f32::to_bits),
                q.to_array().map(f32::to_bits),
                "pixel {i}: {p} vs {q}"
            );
        }
    }

    #[test]
    fn pfm_round_trip_is_exact() {
        let dir = temp_dir("pfm");
        let path = dir.join("a.pfm");
        let img = test_image();
        write_image(&path, &img).unwrap();
        assert_bit_equal(&read_pfm(&path).unwrap(), &img);
        assert_bit_equal(&read_image(&path).unwrap(), &img);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pfm_layout_is_bottom_row_first_little_endian() {
        let img = test_image();
        let bytes = encode(&img, ImageFormat::Pfm).unwrap();
        let header = b"PF\n7 3\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        assert_eq!(bytes.len(), header.len() + 7 * 3 * 12);
        let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
        assert_eq!(first.to_bits(), img.get(0, 2).x.to_bits());
    }

    #[test]
    fn pfm_decodes_big_endian_greyscale() {
        // 2x2 greyscale, big-endian (positive scale), bottom row first.
        let mut bytes = b"Pf\n2 2\n1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let img = decode_pfm(&bytes, Path::new("g.pfm")).unwrap();
        assert_eq!((img.width, img.height), (2, 2));
        assert_eq!(img.get(0, 0), Rgb::splat(3.0));
        assert_eq!(img.get(1, 0), Rgb::splat(4.0));
        assert_eq!(img.get(0, 1), Rgb::splat(1.0));
        assert_eq!(img.get(1, 1), Rgb::splat(2.0));
    }

    #[test]
    fn pfm_rejects_malformed_input() {
        let name = Path::new("bad.pfm");
        let good = encode(&test_image(), ImageFormat::Pfm).unwrap();
        let cases: Vec<(&str, Vec<u8>)> = vec![
            ("empty", Vec::new()),
            ("truncated data", good[..good.len() - 5].to_vec()),
            ("truncated header", b"PF\n7 3".to_vec()),
            ("extra data", [good.as_slice(), &[0u8; 4]].concat()),
            (
                "garbage",
                (0..200u32).map(|i| (i * 7919 % 251) as u8).collect(),
            ),
            ("wrong magic", b"P6\n1 1\n255\n\0\0\0".to_vec()),
            ("huge", b"PF\n100000 100000\n-1\n".to_vec()),
            (
                "overflow",
                b"PF\n18446744073709551615 18446744073709551615\n-1\n".to_vec(),
            ),
            (
                "negative width",
                b"PF\n-2 1\n-1\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            (
                "negative height",
                b"PF\n1 -1\n-1\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            ("zero", b"PF\n0 1\n-1\n".to_vec()),
            (
                "bad scale",
                b"PF\n1 1\nabc\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            (
                "zero scale",
                b"PF\n1 1\n0\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            (
                "nan scale",
                b"PF\n1 1\nNaN\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
        ];
        for (what, bytes) in cases {
            match decode_pfm(&bytes, name) {
                Err(e @ Error::Image { .. }) => {
                    assert!(e.to_string().contains("bad.pfm"), "{what}: {e}")
                }
                other => panic!("{what}: expected an image error, got {other:?}"),
            }
        }
        // Every prefix of a valid file is rejected without panicking.
        for n in 0..good.len() {
            assert!(decode_pfm(&good[..n], name).is_err(), "prefix {n}");
        }
    }

    #[test]
    fn layers_go_beside_the_image_or_into_the_exr() {
        assert_eq!(
            sibling_path(Path::new("dir/out.png"), "albedo"),
            Path::new("dir/out.albedo.png")
        );
        let dir = temp_dir("layers");
        let img = test_image();
        let n = img.data.len();
        let layer = Layer {
            name: "depth".into(),
            channels: vec!["Z".into()],
            width: img.width,
            height: img.height,
            data: (0..n).map(|i| i as f32).collect(),
        };
        let exr = dir.join("a.exr");
        assert_eq!(
            write_image_with_layers(&exr, &img, std::slice::from_ref(&layer)).unwrap(),
            std::slice::from_ref(&exr)
        );
        assert_eq!(read_exr(&exr).unwrap(), img);
        let (_, _, channels) = read_exr_channels(&exr).unwrap();
        let depth = &channels.iter().find(|(c, _)| c == "depth.Z").unwrap().1;
        assert_eq!(depth, &layer.data);
        let pfm = dir.join("a.pfm");
        let written = write_image_with_layers(&pfm, &img, std::slice::from_ref(&layer)).unwrap();
        assert_eq!(written, [pfm.clone(), dir.join("a.depth.pfm")]);
        assert_eq!(
            read_pfm(&dir.join("a.depth.pfm")).unwrap().data[3],
            Rgb::splat(3.0)
        );
        // A layer of another size is refused, and nothing is left.
        let bad = Layer { width: 1, ..layer };
        assert!(write_image_with_layers(&dir.join("b.exr"), &img, &[bad]).is_err());
        assert!(!dir.join("b.exr").exists());
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = temp_dir("exr");
        let path = dir.join("a.exr");
        let img = test_image();
        write_image(&path, &img).unwrap();
        assert_bit_equal(&read_image(&path).unwrap(), &img);
        fs::remove_dir_all(&dir).unwrap();
    }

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
                resolve_output(&dir.join("l.pfm")).unwrap(),
                dir.join("sub/t.pfm")
            );
        }
        assert_eq!(
            resolve_output(&dir.join("x.pfm")).unwrap(),
            dir.join("x.pfm")
        );
        fs::remove_dir_all(&dir).unwrap();
    }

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
