//! Textures: reflectances that vary over a surface with its (u, v) coordinates.
//!
//! A [`Texture`] is evaluated at a hit's texture coordinates when the hit is turned into a
//! BSDF ([`crate::bsdf::Bsdf::at`]); the material keeps the texture, the BSDF the value.
//! Two kinds, with Mitsuba 3's semantics:
//! - [`Texture::Bitmap`]: an image (PNG, JPEG, EXR, HDR, PFM) looked up with `uv` in
//!   [0, 1]^2 covering the image, v = 0 at its *top* row (Mitsuba's convention; OBJ files
//!   are flipped on loading as Mitsuba's `flip_tex_coords` does); bilinear (the default)
//!   or nearest filtering; repeat (the default), mirror or clamp wrapping. Bilinear
//!   filtering interpolates between texel centres: texel (i, j) sits at
//!   ((i + 0.5) / width, (j + 0.5) / height).
//! - [`Texture::Checkerboard`]: `color0` where `frac(u) > 0.5` equals `frac(v) > 0.5`,
//!   `color1` elsewhere (2 x 2 tiles over [0, 1]^2).
//!
//! Both first map `uv` through their [`UvTransform`] (Mitsuba's `to_uv`).

use std::path::Path;

use crate::error::{Error, Result};
use crate::image_io::Image;
use crate::math::{Rgb, Vec2};

/// How texels are filtered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// The texel containing the point.
    Nearest,
    /// Bilinear interpolation of the four nearest texel centres (the default).
    Bilinear,
}

/// What happens to texture coordinates outside [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    /// The image tiles the plane (the default).
    Repeat,
    /// The image tiles the plane, every other copy mirrored.
    Mirror,
    /// Coordinates are clamped to the image's edge texels.
    Clamp,
}

/// An affine map of texture coordinates: `uv' = (m00 u + m01 v + m02, m10 u + m11 v + m12)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    pub m: [[f32; 3]; 2],
}

impl UvTransform {
    pub const IDENTITY: UvTransform = UvTransform {
        m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    };

    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let m = &self.m;
        Vec2::new(
            m[0][0] * uv.x + m[0][1] * uv.y + m[0][2],
            m[1][0] * uv.x + m[1][1] * uv.y + m[1][2],
        )
    }
}

impl Default for UvTransform {
    fn default() -> UvTransform {
        UvTransform::IDENTITY
    }
}

/// A bitmap texture: linear RGB texels, row 0 at v = 0.
#[derive(Clone, PartialEq)]
pub struct Bitmap {
    pub image: Image,
    pub filter: Filter,
    pub wrap: Wrap,
    pub to_uv: UvTransform,
}

impl std::fmt::Debug for Bitmap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bitmap")
            .field("width", &self.image.width)
            .field("height", &self.image.height)
            .field("filter", &self.filter)
            .field("wrap", &self.wrap)
            .field("to_uv", &self.to_uv)
            .finish()
    }
}

/// A spatially varying colour.
#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    Bitmap(Bitmap),
    Checkerboard {
        color0: Rgb,
        color1: Rgb,
        to_uv: UvTransform,
    },
}

impl Texture {
    /// The colour at texture coordinates `uv`.
    pub fn eval(&self, uv: Vec2) -> Rgb {
        match self {
            Texture::Bitmap(b) => b.eval(b.to_uv.apply(uv)),
            Texture::Checkerboard {
                color0,
                color1,
                to_uv,
            } => {
                let p = to_uv.apply(uv);
                let upper = |x: f32| x - x.floor() > 0.5;
                if upper(p.x) == upper(p.y) {
                    *color0
                } else {
                    *color1
                }
            }
        }
    }
}

/// Integer texel coordinate `i` of a side with `n` texels after wrapping.
#[inline]
fn wrap_index(i: i64, n: usize, wrap: Wrap) -> usize {
    let n = n as i64;
    let k = match wrap {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::Clamp => i.clamp(0, n - 1),
        Wrap::Mirror => {
            let k = i.rem_euclid(2 * n);
            if k >= n {
                2 * n - 1 - k
            } else {
                k
            }
        }
    };
    k as usize
}

/// A finite float in a range `i64` arithmetic can take (NaN becomes 0).
#[inline]
fn texel_coord(x: f32) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        (x as f64).clamp(-1e15, 1e15)
    }
}

impl Bitmap {
    fn texel(&self, x: i64, y: i64) -> Rgb {
        let (w, h) = (self.image.width, self.image.height);
        let (i, j) = (wrap_index(x, w, self.wrap), wrap_index(y, h, self.wrap));
        self.image.data[j * w + i]
    }

    /// The filtered colour at (already transformed) coordinates `uv`.
    pub fn eval(&self, uv: Vec2) -> Rgb {
        let (w, h) = (self.image.width as f64, self.image.height as f64);
        let (x, y) = (texel_coord(uv.x) * w, texel_coord(uv.y) * h);
        match self.filter {
            Filter::Nearest => self.texel(x.floor() as i64, y.floor() as i64),
            Filter::Bilinear => {
                let (x, y) = (x - 0.5, y - 0.5);
                let (x0, y0) = (x.floor(), y.floor());
                let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
                let (x0, y0) = (x0 as i64, y0 as i64);
                let top = self.texel(x0, y0) * (1.0 - fx) + self.texel(x0 + 1, y0) * fx;
                let bottom = self.texel(x0, y0 + 1) * (1.0 - fx) + self.texel(x0 + 1, y0 + 1) * fx;
                top * (1.0 - fy) + bottom * fy
            }
        }
    }
}

impl Texture {
    /// The gradient (d/du, d/dv) of the texture's luminance at texture coordinates `uv`,
    /// as Mitsuba's `eval_1_grad` computes it (what a bump map tilts the normal with): for
    /// a bilinear bitmap the derivatives of the interpolant within the cell of the point
    /// (per texel, times the resolution, through the transpose of `to_uv`'s linear part);
    /// zero for nearest filtering and checkerboards (piecewise constant).
    pub fn gradient_1(&self, uv: Vec2) -> Vec2 {
        let Texture::Bitmap(b) = self else {
            return Vec2::ZERO;
        };
        if b.filter == Filter::Nearest {
            return Vec2::ZERO;
        }
        let p = b.to_uv.apply(uv);
        let (w, h) = (b.image.width as f64, b.image.height as f64);
        let (x, y) = (texel_coord(p.x) * w - 0.5, texel_coord(p.y) * h - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let f = |i: i64, j: i64| crate::math::luminance(b.texel(x0 + i, y0 + j));
        let (f00, f10, f01, f11) = (f(0, 0), f(1, 0), f(0, 1), f(1, 1));
        // Per texel along x and y.
        let dx = (1.0 - fy) * (f10 - f00) + fy * (f11 - f01);
        let dy = (1.0 - fx) * (f01 - f00) + fx * (f11 - f10);
        let m = &b.to_uv.m;
        Vec2::new(
            (m[0][0] * dx + m[1][0] * dy) * w as f32,
            (m[0][1] * dx + m[1][1] * dy) * h as f32,
        )
    }
}

/// Reads a texture image as linear RGB. PNG and JPEG are 8- or 16-bit encoded values:
/// sRGB-decoded unless `raw`; EXR, HDR and PFM are linear already. The format comes from
/// the extension. Read as every input is ([`crate::input::read_bounded`]: regular files
/// only, with a size cap), and refused when a texel is NaN, infinite or negative (naming
/// the texel): a reflectance like that cannot give a finite, non-negative image, and
/// replacing it would render something other than the file says.
///
/// # Errors
/// An unknown extension, a missing file, a file that is not regular or too large, a file
/// the decoder rejects, or a texel that is not a finite non-negative value.
pub fn read_texture_image(path: &Path, raw: bool) -> Result<Image> {
    crate::input::refuse_directory(path).map_err(|e| Error::io(path, e))?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let format = match ext.as_str() {
        "png" => image::ImageFormat::Png,
        "jpg" | "jpeg" => image::ImageFormat::Jpeg,
        "exr" | "hdr" | "pfm" => return crate::image_io::read_radiance_image(path),
        _ => {
            return Err(Error::image(
                path,
                format!("unsupported texture format '.{ext}' (png, jpg, exr, hdr or pfm)"),
            ))
        }
    };
    // 8- and 16-bit codes decode to [0, 1]: always finite and non-negative.
    crate::image_io::read_encoded(path, format, !raw)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bitmap(w: usize, h: usize, filter: Filter, wrap: Wrap) -> Bitmap {
        let mut image = Image::new(w, h);
        for (k, p) in image.data.iter_mut().enumerate() {
            *p = Rgb::splat(k as f32);
        }
        Bitmap {
            image,
            filter,
            wrap,
            to_uv: UvTransform::IDENTITY,
        }
    }

    /// Texel centres return the texel; halfway between two centres the mean; nearest
    /// filtering picks the containing texel; rows count from v = 0.
    #[test]
    fn bilinear_and_nearest_lookups() {
        let b = bitmap(2, 2, Filter::Bilinear, Wrap::Clamp);
        assert_eq!(b.eval(Vec2::new(0.25, 0.25)), Rgb::splat(0.0));
        assert_eq!(b.eval(Vec2::new(0.75, 0.25)), Rgb::splat(1.0));
        assert_eq!(b.eval(Vec2::new(0.25, 0.75)), Rgb::splat(2.0));
        assert_eq!(b.eval(Vec2::new(0.5, 0.25)), Rgb::splat(0.5));
        assert_eq!(b.eval(Vec2::new(0.5, 0.5)), Rgb::splat(1.5));
        let n = bitmap(2, 2, Filter::Nearest, Wrap::Repeat);
        assert_eq!(n.eval(Vec2::new(0.49, 0.51)), Rgb::splat(2.0));
        assert_eq!(n.eval(Vec2::new(0.51, 0.49)), Rgb::splat(1.0));
    }

    /// Repeat tiles, mirror reflects every other tile, clamp holds the edge; NaN and huge
    /// coordinates do not panic.
    #[test]
    fn wrap_modes() {
        let u = |wrap, x: f32| {
            bitmap(4, 1, Filter::Nearest, wrap)
                .eval(Vec2::new(x, 0.5))
                .x
        };
        assert_eq!(u(Wrap::Repeat, 1.1), 0.0);
        assert_eq!(u(Wrap::Repeat, -0.1), 3.0);
        assert_eq!(u(Wrap::Mirror, 1.1), 3.0);
        assert_eq!(u(Wrap::Mirror, -0.1), 0.0);
        assert_eq!(u(Wrap::Mirror, 1.9), 0.0);
        assert_eq!(u(Wrap::Clamp, 7.0), 3.0);
        assert_eq!(u(Wrap::Clamp, -7.0), 0.0);
        // bilinear across the repeat seam blends the last and the first texel
        let b = bitmap(4, 1, Filter::Bilinear, Wrap::Repeat);
        assert_eq!(b.eval(Vec2::new(1.0, 0.5)).x, 1.5);
        for x in [f32::NAN, f32::INFINITY, -1e30, 1e30] {
            for wrap in [Wrap::Repeat, Wrap::Mirror, Wrap::Clamp] {
                let _ = bitmap(3, 2, Filter::Bilinear, wrap).eval(Vec2::new(x, x));
            }
        }
    }

    /// Mitsuba 3's checkerboard: color0 on the (0,0) and (1,1) quarter tiles; to_uv scales.
    #[test]
    fn checkerboard_tiles() {
        let c = Texture::Checkerboard {
            color0: Rgb::ONE,
            color1: Rgb::ZERO,
            to_uv: UvTransform::IDENTITY,
        };
        assert_eq!(c.eval(Vec2::new(0.25, 0.25)), Rgb::ONE);
        assert_eq!(c.eval(Vec2::new(0.75, 0.75)), Rgb::ONE);
        assert_eq!(c.eval(Vec2::new(0.75, 0.25)), Rgb::ZERO);
        assert_eq!(c.eval(Vec2::new(0.25, 0.75)), Rgb::ZERO);
        assert_eq!(c.eval(Vec2::new(1.25, -0.75)), Rgb::ONE);
        let scaled = Texture::Checkerboard {
            color0: Rgb::ONE,
            color1: Rgb::ZERO,
            to_uv: UvTransform {
                m: [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]],
            },
        };
        assert_eq!(scaled.eval(Vec2::new(0.375, 0.125)), Rgb::ZERO);
    }
}
