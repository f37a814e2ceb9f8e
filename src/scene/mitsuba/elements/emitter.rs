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
use crate::light::{Light, Projector};
use crate::math::{Frame, Rgb};
use crate::texture::Texture;
use std::sync::Arc;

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
                let texture = self.emission_texture(&p, "texture")?;
                let tex = p
                    .objects
                    .iter()
                    .position(|o| o.attr("name") == Some("texture"));
                if let (Some(i), None) = (tex, &texture) {
                    // Mitsuba projects the texture through the spot's local (u, v): a
                    // different image, so never dropped silently.
                    p.objects_used[i].set(true);
                    self.approximate(
                        p.objects[i],
                        node,
                        "a spot light's 'texture' must be a bitmap or checkerboard texture",
                        "its 'texture' is not a bitmap or checkerboard: dropped, the spot \
                         emits its plain intensity",
                    )?;
                }
                if texture.is_some() && cutoff >= 90.0 {
                    return Err(node.error(
                        "a spot light with a 'texture' needs a cutoff_angle below 90 degrees \
                         (Mitsuba projects the texture through tan(cutoff_angle))",
                    ));
                }
                let t = p.transform("to_world")?.unwrap_or(Transform::IDENTITY);
                let d = t
                    .vector(DVec3::Z)
                    .try_normalize()
                    .ok_or_else(|| node.error("the spot direction (to_world z axis) is zero"))?;
                let position = world_point(t.point(DVec3::ZERO), node, "the light's position")?;
                self.lights.push(match texture {
                    None => {
                        Light::spot(position, d.as_vec3(), intensity, cutoff as f32, beam as f32)
                    }
                    Some(tex) => Light::textured_spot(
                        position,
                        rotation_frame(&t, node)?,
                        intensity,
                        cutoff as f32,
                        beam as f32,
                        tex,
                    ),
                });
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
                let frame = rotation_frame(&t, node)?;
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
            "projector" => self.projector(node, &p)?,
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

    /// The radiance of an emitter nested in a shape, with its texture when `radiance` is a
    /// `bitmap` or `checkerboard` (the constant is then 1); `None`: skipped in lenient
    /// mode.
    pub(super) fn area_emitter(
        &mut self,
        node: &Rc<Node>,
    ) -> Result<Option<(Rgb, Option<Arc<Texture>>)>> {
        if node.attr("type") != Some("area") {
            self.unsupported(
                node,
                "only area emitters can be attached to shapes",
                "skipped",
            )?;
            return Ok(None);
        }
        let p = Props::new(node)?;
        if let Some(tex) = self.emission_texture(&p, "radiance")? {
            p.consume(&["sampling_weight"]);
            self.finish(&p);
            return Ok(Some((Rgb::ONE, Some(tex))));
        }
        let r = self
            .color(&p, "radiance", ColorUse::Emission)?
            .unwrap_or(Rgb::ONE);
        p.consume(&["sampling_weight"]);
        self.finish(&p);
        Ok(Some((r, None)))
    }

    /// The `bitmap` or `checkerboard` texture nested in (or referenced by) `p` under
    /// `name`, marked used; `None` when that parameter is absent or not such a texture.
    fn emission_texture(&mut self, p: &Props, name: &str) -> Result<Option<Arc<Texture>>> {
        if p.find(name).is_some() {
            return Ok(None);
        }
        for (i, obj) in p.objects.iter().enumerate() {
            if obj.attr("name") != Some(name) {
                continue;
            }
            let t = self.resolve(obj)?;
            if t.tag == "texture" && matches!(t.attr("type"), Some("bitmap" | "checkerboard")) {
                p.objects_used[i].set(true);
                return Ok(Some(self.texture(&t)?));
            }
        }
        Ok(None)
    }
}

/// The rotation part of `t` (Gram-Schmidt from its z axis, then y, then x; a mirroring
/// is kept): an emitter's local frame.
fn rotation_frame(t: &Transform, node: &Node) -> Result<Frame> {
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
        return Err(node.error(format!(
            "'to_world' of {} must be invertible",
            node.describe()
        )));
    };
    Ok(Frame {
        x: x.as_vec3(),
        y: y.as_vec3(),
        z: z.as_vec3(),
    })
}

impl Loader<'_> {
    /// Mitsuba's `projector`: `irradiance` (a bitmap, or a constant as a 1 x 1 image),
    /// `fov` along `fov_axis` x (the default) or y (without `fov`, Mitsuba's 50 mm lens
    /// on a 36 x 24 mm film's diagonal: 42.31 degrees across a 2 : 1 image), `scale`, `to_world` (a rotation and
    /// a translation: a scaled or sheared one is refused, its projection would differ).
    fn projector(&mut self, node: &Rc<Node>, p: &Props) -> Result<()> {
        let texture = self.emission_texture(p, "irradiance")?;
        let (texture, size) = match texture {
            Some(t) => match &*t {
                Texture::Bitmap(b) => {
                    let size = (b.image.width, b.image.height);
                    (t.clone(), size)
                }
                Texture::Checkerboard { .. } => {
                    return Err(node.error(
                        "a projector's 'irradiance' must be a bitmap or a constant (Mitsuba \
                         takes the image's resolution for the field of view)",
                    ))
                }
            },
            None => {
                let c = self
                    .color(p, "irradiance", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let mut image = crate::image_io::Image::new(1, 1);
                image.data[0] = c;
                let b = crate::texture::Bitmap {
                    image,
                    filter: crate::texture::Filter::Nearest,
                    wrap: crate::texture::Wrap::Clamp,
                    to_uv: crate::texture::UvTransform::IDENTITY,
                };
                (Arc::new(Texture::Bitmap(b)), (1, 1))
            }
        };
        let aspect = size.0 as f64 / size.1 as f64;
        // Mitsuba's default: a 50 mm lens on the 36 x 24 mm film's diagonal, carried to
        // the horizontal through the image's aspect.
        let default_x = {
            let tan_d = (36.0f64.hypot(24.0)) / (2.0 * 50.0);
            2.0 * (tan_d * aspect / (1.0 + aspect * aspect).sqrt())
                .atan()
                .to_degrees()
        };
        let given = p.float("fov")?;
        let fov = given.unwrap_or(default_x);
        let fov_at = p.find("fov").unwrap_or(node);
        let fov_x = match p.string("fov_axis")? {
            None | Some(("x", _)) => fov,
            Some(("y", _)) => {
                2.0 * ((0.5 * fov).to_radians().tan() * aspect)
                    .atan()
                    .to_degrees()
            }
            Some((other, n)) => {
                return Err(n.error(format!(
                    "fov_axis '{}' of a projector is not supported (x or y)",
                    quote(other)
                )))
            }
        };
        let fov_x = if given.is_none() { default_x } else { fov_x };
        if !(fov_x > 0.0 && fov_x < 180.0) {
            return Err(fov_at.error("a projector's field of view must be in (0, 180) degrees"));
        }
        let scale = p.float("scale")?.unwrap_or(1.0);
        let scale = emitter_scale(scale, p.find("scale").unwrap_or(node))?;
        let t = p.transform("to_world")?.unwrap_or(Transform::IDENTITY);
        let cols = [DVec3::X, DVec3::Y, DVec3::Z].map(|a| t.vector(a));
        let rigid = (0..3).all(|i| {
            (cols[i].length() - 1.0).abs() < 1e-4
                && (0..i).all(|j| cols[i].dot(cols[j]).abs() < 1e-4)
        });
        if !rigid {
            return Err(node.error(
                "a projector's to_world must be a rotation and a translation (a scaled or \
                 sheared one is not supported)",
            ));
        }
        let frame = rotation_frame(&t, node)?;
        let position = world_point(t.point(DVec3::ZERO), node, "the light's position")?;
        self.lights.push(Light::Projector(Arc::new(Projector::new(
            position,
            frame,
            texture,
            size,
            fov_x as f32,
            scale as f32,
        ))));
        Ok(())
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
