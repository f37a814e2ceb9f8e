//! Colours, spectra and textures: the constant and textured reflectances a BSDF or an
//! emitter reads, with the spectrum conversion their use calls for.

use std::rc::Rc;
use std::sync::Arc;

use glam::DVec3;

use super::super::parser::quote_path;
use super::super::parser::Node;
use super::super::spectra::{self, SpectrumKind};
use super::super::transform::Transform;
use super::checks::{radiometric, single};
use super::props::{number, numbers, tokens, Props};
use super::Loader;
use crate::error::{quote, Result};
use crate::math::Rgb;
use crate::texture::{self, Bitmap, Filter, Texture, UvTransform, Wrap};

/// A reflectance parameter: a constant or a texture.
pub(super) enum Reflectance {
    Constant(Rgb),
    Textured(Arc<Texture>),
}

/// The constant part (`default` when absent, 1 when textured) and the texture of a
/// reflectance.
pub(super) fn split(r: Option<Reflectance>, default: Rgb) -> (Rgb, Option<Arc<Texture>>) {
    match r {
        None => (default, None),
        Some(Reflectance::Constant(c)) => (c, None),
        Some(Reflectance::Textured(t)) => (Rgb::ONE, Some(t)),
    }
}

/// The action of a transform on the (u, v, 0) plane, each entry finite in single
/// precision (else an error at `at`).
pub(super) fn uv_transform(t: &Transform, at: &Node) -> Result<UvTransform> {
    let o = t.point(DVec3::ZERO);
    let (ex, ey) = (t.point(DVec3::X) - o, t.point(DVec3::Y) - o);
    let s = |x: f64| single(x, at, "an entry of to_uv");
    Ok(UvTransform {
        m: [[s(ex.x)?, s(ey.x)?, s(o.x)?], [s(ex.y)?, s(ey.y)?, s(o.y)?]],
    })
}

/// How a colour parameter is used (decides the spectrum conversion).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ColorUse {
    Reflectance,
    Emission,
    /// Indices of refraction (`eta`, `k`): not clamped to 1.
    Unbounded,
    /// A medium's extinction: an `<rgb>` or `<float>` as given (the medium refuses
    /// negative values); a `<spectrum>` of wavelength:value pairs as Mitsuba 3's RGB
    /// variants read it, as a reflectance (clamped to [0, 1], with a warning).
    Extinction,
    /// A medium's albedo: spectra converted as reflectances, values never clamped (the
    /// medium refuses values outside [0, 1]).
    Albedo,
}

impl Loader<'_> {
    /// A colour parameter: `<rgb>`, `<srgb>`, `<spectrum>`, `<float>`, or a nested (or
    /// referenced) constant `<texture>` with that name.
    pub(super) fn color(&mut self, p: &Props, name: &str, usage: ColorUse) -> Result<Option<Rgb>> {
        if let Some(par) = p.find(name) {
            return self.color_value(p, par, usage).map(Some);
        }
        for (i, obj) in p.objects.iter().enumerate() {
            if obj.attr("name") == Some(name) {
                p.objects_used[i].set(true);
                let t = self.resolve(obj)?;
                if t.tag != "texture" {
                    return Err(obj.error(format!(
                        "parameter '{}' of {} must be a colour or a texture, not {}",
                        quote(name),
                        p.owner.describe(),
                        t.describe()
                    )));
                }
                return self.texture_color(&t, usage).map(Some);
            }
        }
        Ok(None)
    }

    pub(super) fn texture_color(&mut self, t: &Rc<Node>, usage: ColorUse) -> Result<Rgb> {
        self.enter(t)?;
        let r = (|| {
            let p = Props::new(t)?;
            let c = match t.attr("type").unwrap_or("") {
                "uniform" => {
                    let v = p.float("value")?.unwrap_or(1.0);
                    Rgb::splat(v as f32)
                }
                "srgb" => self.color(&p, "color", usage)?.unwrap_or(Rgb::ONE),
                "bitmap" | "checkerboard" => {
                    self.unsupported(
                        t,
                        "textures vary only BSDF reflectances, not this parameter",
                        "using a constant 0.5",
                    )?;
                    return Ok(Rgb::splat(0.5));
                }
                _ => {
                    self.unsupported(t, "unknown texture plugin", "using a constant 0.5")?;
                    return Ok(Rgb::splat(0.5));
                }
            };
            self.finish(&p);
            Ok(c)
        })();
        self.active.pop();
        r
    }

    /// A reflectance parameter of a BSDF: a colour (as [`Self::color`]) or a nested or
    /// referenced `bitmap` / `checkerboard` texture with that name.
    pub(super) fn reflectance(&mut self, p: &Props, name: &str) -> Result<Option<Reflectance>> {
        if p.find(name).is_none() {
            for (i, obj) in p.objects.iter().enumerate() {
                if obj.attr("name") != Some(name) {
                    continue;
                }
                let t = self.resolve(obj)?;
                if t.tag == "texture" && matches!(t.attr("type"), Some("bitmap" | "checkerboard")) {
                    p.objects_used[i].set(true);
                    return Ok(Some(Reflectance::Textured(self.texture(&t)?)));
                }
            }
        }
        Ok(self
            .color(p, name, ColorUse::Reflectance)?
            .map(Reflectance::Constant))
    }

    /// A `bitmap` or `checkerboard` texture (shared by all references to it).
    pub(super) fn texture(&mut self, node: &Rc<Node>) -> Result<Arc<Texture>> {
        let key = Rc::as_ptr(node);
        if let Some(t) = self.texture_cache.get(&key) {
            return Ok(t.clone());
        }
        self.enter(node)?;
        let t = self.texture_of(node);
        self.active.pop();
        let t = Arc::new(t?);
        self.texture_cache.insert(key, t.clone());
        Ok(t)
    }

    pub(super) fn texture_of(&mut self, node: &Rc<Node>) -> Result<Texture> {
        let p = Props::new(node)?;
        let to_uv = match p.transform("to_uv")? {
            Some(t) => uv_transform(&t, p.find("to_uv").unwrap_or(node))?,
            None => UvTransform::IDENTITY,
        };
        let t = match node.attr("type").unwrap_or("") {
            "bitmap" => {
                let (name, fnode) = p
                    .string("filename")?
                    .ok_or_else(|| node.error("missing parameter 'filename'"))?;
                let filter = match p.string("filter_type")? {
                    None | Some(("bilinear", _)) => Filter::Bilinear,
                    Some(("nearest", _)) => Filter::Nearest,
                    Some((other, n)) => {
                        return Err(n.error(format!(
                            "filter_type '{}' is not one of bilinear, nearest",
                            quote(other)
                        )))
                    }
                };
                let wrap = match p.string("wrap_mode")? {
                    None | Some(("repeat", _)) => Wrap::Repeat,
                    Some(("mirror", _)) => Wrap::Mirror,
                    Some(("clamp", _)) => Wrap::Clamp,
                    Some((other, n)) => {
                        return Err(n.error(format!(
                            "wrap_mode '{}' is not one of repeat, mirror, clamp",
                            quote(other)
                        )))
                    }
                };
                let raw = p.boolean("raw")?.unwrap_or(false);
                // Storage options that do not change the values.
                p.consume(&["format", "accel"]);
                let path = self.doc.resolve_path(fnode, name);
                let image = texture::read_texture_image(&path, raw).map_err(|e| {
                    fnode.loc.error(format!(
                        "{}: cannot load texture '{}' ({}): {e}",
                        node.describe(),
                        quote(name),
                        quote_path(&path)
                    ))
                })?;
                Texture::Bitmap(Bitmap {
                    image,
                    filter,
                    wrap,
                    to_uv,
                })
            }
            _ => Texture::Checkerboard {
                color0: self
                    .color(&p, "color0", ColorUse::Reflectance)?
                    .unwrap_or(Rgb::splat(0.4)),
                color1: self
                    .color(&p, "color1", ColorUse::Reflectance)?
                    .unwrap_or(Rgb::splat(0.2)),
                to_uv,
            },
        };
        self.finish(&p);
        Ok(t)
    }

    pub(super) fn color_value(&mut self, p: &Props, par: &Node, usage: ColorUse) -> Result<Rgb> {
        let value = par.attr("value").unwrap_or("");
        let rgb = match par.tag.as_str() {
            "float" | "integer" => {
                let v = number(value, par)?;
                [v; 3]
            }
            "rgb" => match numbers(value, par)?.as_slice() {
                [v] => [*v; 3],
                [r, g, b] => [*r, *g, *b],
                _ => {
                    return Err(
                        par.error(format!("expected 1 or 3 numbers, not \"{}\"", quote(value)))
                    )
                }
            },
            "srgb" => {
                let enc: [f64; 3] = if let Some(hex) = value.trim().strip_prefix('#') {
                    let ok = hex.len() == 6 && hex.chars().all(|c| c.is_ascii_hexdigit());
                    if !ok {
                        return Err(
                            par.error(format!("'{}' is not a colour #rrggbb", quote(value)))
                        );
                    }
                    let byte = |i: usize| {
                        u8::from_str_radix(&hex[i..i + 2], 16).unwrap_or(0) as f64 / 255.0
                    };
                    [byte(0), byte(2), byte(4)]
                } else {
                    match numbers(value, par)?.as_slice() {
                        [v] => [*v; 3],
                        [r, g, b] => [*r, *g, *b],
                        _ => {
                            return Err(par.error(format!(
                                "expected 1 or 3 numbers, not \"{}\"",
                                quote(value)
                            )))
                        }
                    }
                };
                enc.map(spectra::srgb_to_linear)
            }
            "spectrum" if par.attr("type") == Some("blackbody") => self.blackbody(par, usage)?,
            "spectrum" => self.spectrum(par, usage)?,
            "blackbody" => self.blackbody(par, usage)?,
            _ => return Err(p.wrong_type(par, "a colour (<rgb>, <srgb>, <spectrum> or <float>)")),
        };
        let mut rgb = rgb;
        radiometric(rgb, par, "the colour")?;
        if matches!(usage, ColorUse::Extinction | ColorUse::Albedo) {
            // Checked by the medium, which refuses what it cannot render.
        } else if usage == ColorUse::Reflectance && rgb.iter().any(|c| !(0.0..=1.0).contains(c)) {
            let msg = format!(
                "{}: reflectance {:?} is outside [0, 1]: clamped",
                par.describe(),
                rgb
            );
            self.warn(&par.loc, msg);
            rgb = rgb.map(|c| c.clamp(0.0, 1.0));
        } else if rgb.iter().any(|c| *c < 0.0) {
            let msg = format!(
                "{}: negative colour {:?}: clamped to 0",
                par.describe(),
                rgb
            );
            self.warn(&par.loc, msg);
            rgb = rgb.map(|c| c.max(0.0));
        }
        radiometric(rgb, par, "the colour")
    }

    /// `<spectrum value="400:0.1, 500:0.2"/>`, `value="0.5"` (constant) or `filename=".spd"`.
    pub(super) fn spectrum(&mut self, par: &Node, usage: ColorUse) -> Result<[f64; 3]> {
        let (value, file) = (par.attr("value"), par.attr("filename"));
        let text: String = match (value, file) {
            (Some(v), None) => v.to_string(),
            (None, Some(f)) => {
                let path = self.doc.resolve_path(par, f);
                let s = crate::input::read_bounded(&path, 1 << 20)
                    .and_then(|b| String::from_utf8(b).map_err(|_| "not valid UTF-8".into()))
                    .map_err(|e| {
                        par.error(format!("spectrum file '{}': {e}", quote_path(&path)))
                    })?;
                // "wavelength value" per line, '#' comments.
                let mut pairs = Vec::new();
                for line in s.lines() {
                    let line = line.trim();
                    if line.is_empty() || line.starts_with('#') {
                        continue;
                    }
                    let t: Vec<&str> = line.split_whitespace().collect();
                    if t.len() != 2 {
                        return Err(par.error(format!(
                            "malformed line in '{}': '{}'",
                            quote_path(&path),
                            quote(line)
                        )));
                    }
                    pairs.push(format!("{}:{}", t[0], t[1]));
                }
                pairs.join(",")
            }
            _ => return Err(par.error("give exactly one of 'value' and 'filename'")),
        };
        let toks = tokens(&text);
        if toks.len() == 1 && !toks[0].contains(':') {
            let v = number(toks[0], par)?;
            return Ok(match usage {
                ColorUse::Emission => spectra::uniform_emission_rgb(v),
                _ => [v; 3],
            });
        }
        let (mut wl, mut vals) = (Vec::new(), Vec::new());
        for t in toks {
            let (w, v) = t.split_once(':').ok_or_else(|| {
                par.error(format!("'{}' is not a wavelength:value pair", quote(t)))
            })?;
            let (w, v) = (number(w, par)?, number(v, par)?);
            if wl.last().is_some_and(|&last| w < last) {
                return Err(par.error("wavelengths must be given in increasing order"));
            }
            wl.push(w);
            vals.push(v);
        }
        if wl.is_empty() {
            return Err(par.error("empty spectrum"));
        }
        let kind = match usage {
            ColorUse::Reflectance | ColorUse::Albedo | ColorUse::Extinction => {
                SpectrumKind::Reflectance
            }
            _ => SpectrumKind::Unbounded,
        };
        let (rgb, clamped) = spectra::spectrum_to_rgb(&wl, &vals, kind);
        if clamped {
            let msg = if usage == ColorUse::Extinction {
                format!(
                    "{}: an extinction spectrum is read as a reflectance, as Mitsuba 3's RGB variants read it, and clamped to [0, 1]: give sigma_t as <rgb> or <float> times 'scale' for larger values",
                    par.describe()
                )
            } else {
                format!(
                    "{}: spectrum outside the sRGB gamut: clamped",
                    par.describe()
                )
            };
            self.warn(&par.loc, msg);
        }
        Ok(rgb)
    }
}
