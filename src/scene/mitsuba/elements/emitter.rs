//! Emitters: the scene's lights (point, spot, directional, constant, environment map)
//! and the radiance of area emitters nested in shapes.

use std::rc::Rc;

use glam::DVec3;

use super::super::parser::quote_path;
use super::super::parser::Node;
use super::super::spectra;
use super::super::transform::Transform;
use super::checks::{emitter_scale, radiometric, world_point};
use super::props::Props;
use super::texture::ColorUse;
use super::Loader;
use crate::error::{quote, Result};
use crate::light::Light;
use crate::math::Rgb;

impl Loader<'_> {
    pub(super) fn scene_emitter(&mut self, node: &Rc<Node>) -> Result<()> {
        let p = Props::new(node)?;
        match node.attr("type").unwrap_or("") {
            "point" => {
                let intensity = self
                    .color(&p, "intensity", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let pos = p.vector("position")?;
                let tw = p.transform("to_world")?;
                let position = match (pos, tw) {
                    (Some(_), Some(_)) => {
                        return Err(node.error("give either 'position' or 'to_world', not both"))
                    }
                    (Some(v), None) => v,
                    (None, Some(t)) => t.point(DVec3::ZERO),
                    (None, None) => DVec3::ZERO,
                };
                self.lights.push(Light::Point {
                    position: world_point(position, node, "the light's position")?,
                    intensity,
                });
            }
            "directional" => {
                let irradiance = self
                    .color(&p, "irradiance", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let dir = p.vector("direction")?;
                let tw = p.transform("to_world")?;
                let d = match (dir, tw) {
                    (Some(_), Some(_)) => {
                        return Err(node.error("give either 'direction' or 'to_world', not both"))
                    }
                    (Some(v), None) => v,
                    (None, Some(t)) => t.vector(DVec3::Z),
                    (None, None) => DVec3::Z,
                };
                let d = d
                    .try_normalize()
                    .ok_or_else(|| node.error("the direction must not be zero"))?;
                self.lights
                    .push(Light::directional(d.as_vec3(), irradiance));
            }
            "constant" => {
                let radiance = self
                    .color(&p, "radiance", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let sum = *self.background.get_or_insert(Rgb::ZERO) + radiance;
                let channels = sum.to_array().map(f64::from);
                self.background = Some(radiometric(
                    channels,
                    node,
                    "the radiance of the constant emitters together",
                )?);
            }
            "area" => return Err(node.error("an area emitter must be nested in a <shape>")),
            "spot" => {
                let intensity = self
                    .color(&p, "intensity", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let cutoff = p.float("cutoff_angle")?.unwrap_or(20.0);
                let beam = p.float("beam_width")?.unwrap_or(cutoff * 0.75);
                if !(cutoff > 0.0 && cutoff <= 180.0) {
                    return Err(node.error("'cutoff_angle' must be in (0, 180] degrees"));
                }
                if beam.is_nan() || beam < 0.0 {
                    return Err(node.error("'beam_width' must not be negative"));
                }
                let beam = if beam > cutoff {
                    self.warn(
                        &node.loc,
                        format!("{}: beam_width > cutoff_angle, clamped", node.describe()),
                    );
                    cutoff
                } else {
                    beam
                };
                let tex = p
                    .objects
                    .iter()
                    .position(|o| o.attr("name") == Some("texture"));
                if let Some(i) = tex {
                    // Mitsuba projects the texture through the spot's local (u, v): a
                    // different image, so never dropped silently.
                    p.objects_used[i].set(true);
                    self.approximate(
                        p.objects[i],
                        node,
                        "a spot light's 'texture' (a projected pattern) is not supported",
                        "its 'texture' (a projected pattern) is not supported: dropped, \
                         the spot emits its plain intensity",
                    )?;
                }
                let t = p.transform("to_world")?.unwrap_or(Transform::IDENTITY);
                let d = t
                    .vector(DVec3::Z)
                    .try_normalize()
                    .ok_or_else(|| node.error("the spot direction (to_world z axis) is zero"))?;
                self.lights.push(Light::spot(
                    world_point(t.point(DVec3::ZERO), node, "the light's position")?,
                    d.as_vec3(),
                    intensity,
                    cutoff as f32,
                    beam as f32,
                ));
            }
            "envmap" => {
                let (name, fnode) = p
                    .string("filename")?
                    .ok_or_else(|| node.error("missing parameter 'filename'"))?;
                let path = self.doc.resolve_path(fnode, name);
                let img = crate::image_io::read_radiance_image(&path).map_err(|e| {
                    fnode.loc.error(format!(
                        "{}: cannot load environment map '{}' ({}): {e}",
                        node.describe(),
                        quote(name),
                        quote_path(&path)
                    ))
                })?;
                let scale = p.float("scale")?.unwrap_or(1.0);
                let scale = emitter_scale(scale, p.find("scale").unwrap_or(node))?;
                scaled_texels(&img, scale).map_err(|(x, y, v)| {
                    fnode.loc.error(format!(
                        "{}: texel ({x}, {y}) (column, row from the top) of environment map '{}' \
                         times the scale {scale:e} reaches {v:e} (a channel or the sum of the \
                         three), beyond single precision (3.4e38)",
                        node.describe(),
                        quote(name)
                    ))
                })?;
                let t = p.transform("to_world")?.unwrap_or(Transform::IDENTITY);
                // The rotation part of to_world (Gram-Schmidt; a mirroring is kept).
                let z = t.vector(DVec3::Z).try_normalize();
                let y = z.and_then(|z| {
                    let y = t.vector(DVec3::Y);
                    (y - z * y.dot(z)).try_normalize()
                });
                let x = z.zip(y).and_then(|(z, y)| {
                    let x = t.vector(DVec3::X);
                    (x - z * x.dot(z) - y * x.dot(y)).try_normalize()
                });
                let (Some(x), Some(y), Some(z)) = (x, y, z) else {
                    return Err(node.error("'to_world' of an envmap must be invertible"));
                };
                let frame = crate::math::Frame {
                    x: x.as_vec3(),
                    y: y.as_vec3(),
                    z: z.as_vec3(),
                };
                let img = if img.width < 2 || img.height < 3 {
                    self.warn(
                        &fnode.loc,
                        format!(
                            "{}: environment map '{}' is {}x{} texels, below Mitsuba 3's minimum \
                             of 2x3 (Mitsuba refuses it): its texels are repeated to reach it",
                            node.describe(),
                            quote(name),
                            img.width,
                            img.height
                        ),
                    );
                    repeat_to_minimum(img)
                } else {
                    img
                };
                let (w, h) = (img.width, img.height);
                let map = crate::light::EnvMap::new(w, h, img.data, scale as f32, frame)
                    .ok_or_else(|| {
                        node.error(format!("environment map '{}' is empty", quote(name)))
                    })?;
                if self.lights.iter().any(|l| matches!(l, Light::EnvMap(_))) {
                    return Err(node.error("only one envmap emitter is supported"));
                }
                p.consume(&["filter_type", "wrap_mode", "raw", "mis_compensation"]);
                self.lights.push(Light::EnvMap(std::sync::Arc::new(map)));
            }
            "projector" => {
                return self.unsupported(
                    node,
                    "projector emitters (a texture projected from a point) are not supported",
                    "skipped",
                );
            }
            "sunsky" | "sky" | "sun" | "collimated" => {
                return self.unsupported(
                    node,
                    "only point, directional, spot, constant, envmap and area emitters are supported",
                    "skipped",
                );
            }
            _ => return self.unsupported(node, "unknown emitter plugin", "skipped"),
        }
        self.finish(&p);
        Ok(())
    }

    /// The radiance of an emitter nested in a shape (`None`: skipped in lenient mode).
    pub(super) fn area_emitter(&mut self, node: &Rc<Node>) -> Result<Option<Rgb>> {
        if node.attr("type") != Some("area") {
            self.unsupported(
                node,
                "only area emitters can be attached to shapes",
                "skipped",
            )?;
            return Ok(None);
        }
        let p = Props::new(node)?;
        let r = self
            .color(&p, "radiance", ColorUse::Emission)?
            .unwrap_or(Rgb::ONE);
        p.consume(&["sampling_weight"]);
        self.finish(&p);
        Ok(Some(r))
    }
}

/// `img` enlarged to at least 2 x 3 texels (Mitsuba 3's smallest environment map) by
/// repeating texels (nearest neighbour).
fn repeat_to_minimum(img: crate::image_io::Image) -> crate::image_io::Image {
    let (w, h) = (img.width.max(1), img.height.max(1));
    let (w2, h2) = (w.max(2), h.max(3));
    let mut out = crate::image_io::Image::new(w2, h2);
    for y in 0..h2 {
        for x in 0..w2 {
            let src = (y * h / h2) * w + x * w / w2;
            out.data[y * w2 + x] = img.data.get(src).copied().unwrap_or(Rgb::ZERO);
        }
    }
    out
}

/// Checks that every texel of an environment map times `scale`, and the sum of its
/// channels (its mean is the map's integral), is finite in single precision; the first
/// texel that is not (column, row, the product).
fn scaled_texels(
    img: &crate::image_io::Image,
    scale: f64,
) -> std::result::Result<(), (usize, usize, f64)> {
    let w = img.width.max(1);
    for (i, c) in img.data.iter().enumerate() {
        let channels = c.to_array().map(|x| x as f64 * scale);
        let sum: f64 = channels.iter().sum();
        if !channels
            .iter()
            .chain([&sum])
            .all(|&x| super::checks::fits_f32(x))
        {
            return Err((
                i % w,
                i / w,
                sum.max(channels[0]).max(channels[1]).max(channels[2]),
            ));
        }
    }
    Ok(())
}

impl Loader<'_> {
    /// A black body's colour: `<spectrum type="blackbody">` with `<float>` children
    /// `temperature` (kelvin), `lambda_min`, `lambda_max` (nm), or the `<blackbody
    /// temperature=".." scale=".."/>` tag; reduced to linear sRGB as Mitsuba 3's spectral
    /// variants record it ([`spectra::blackbody_rgb`]). Only an emission can be one.
    pub(super) fn blackbody(&mut self, par: &Node, usage: ColorUse) -> Result<[f64; 3]> {
        if usage != ColorUse::Emission {
            return Err(par.error(
                "a blackbody spectrum can only be an emitter's radiance, intensity or irradiance",
            ));
        }
        let number = |name: &str, v: &str| {
            let t = v.trim();
            let t = t.strip_suffix('K').unwrap_or(t).trim();
            t.parse::<f64>()
                .map_err(|_| par.error(format!("'{name}' must be a number, not \"{}\"", quote(v))))
        };
        let (temperature, range, scale) = if par.tag == "blackbody" {
            let t = par
                .attr("temperature")
                .ok_or_else(|| par.error("missing 'temperature'"))?;
            let scale = par.attr("scale").map(|s| number("scale", s)).transpose()?;
            (
                number("temperature", t)?,
                (360.0, 830.0),
                scale.unwrap_or(1.0),
            )
        } else {
            let p = Props::new(par)?;
            let t = p.float("temperature")?;
            let lo = p.float("lambda_min")?.unwrap_or(360.0);
            let hi = p.float("lambda_max")?.unwrap_or(830.0);
            self.finish(&p);
            let t = t.ok_or_else(|| par.error("missing parameter 'temperature'"))?;
            (t, (lo, hi), 1.0)
        };
        if !(temperature.is_finite() && temperature > 0.0) {
            return Err(par.error("'temperature' must be a positive number of kelvin"));
        }
        if !(range.0.is_finite() && range.1.is_finite() && range.0 < range.1) {
            return Err(par.error("'lambda_min' must be below 'lambda_max'"));
        }
        let (rgb, clamped) = spectra::blackbody_rgb(temperature, range.0, range.1);
        if clamped {
            let msg = format!(
                "{}: the black body's colour lies outside sRGB: negative components clamped to 0",
                par.describe()
            );
            self.warn(&par.loc, msg);
        }
        Ok(rgb.map(|c| c * scale))
    }
}
