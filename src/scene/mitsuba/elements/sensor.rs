//! The sensor and what it holds: the film (size and reconstruction filter) and the
//! sampler (sample count), and the integrator's path length. Sensors: `perspective`,
//! `orthographic` and `thinlens` (a perspective camera with depth of field). A nested or
//! referenced `<medium>` is the medium the camera is in.

use std::rc::Rc;

use super::super::parser::{Loc, Node};
use super::super::transform::Transform;
use super::props::{number, Props};
use super::{Loader, DEFAULT_HEIGHT, DEFAULT_SAMPLE_COUNT, DEFAULT_WIDTH};
use crate::camera::Projection;
use crate::error::{quote, Result};
use crate::filter::Filter;

/// Largest film side accepted.
const MAX_FILM_SIDE: i64 = 1 << 16;

/// Which axis a perspective sensor's field of view spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Diagonal,
    Smaller,
    Larger,
}

/// A sensor as the file describes it.
#[derive(Clone, Debug)]
pub struct SensorDesc {
    pub projection: Projection,
    /// `thinlens`: the aperture radius in world units; 0 for a pinhole.
    pub aperture_radius: f64,
    /// `thinlens`: depth of the plane in focus (Mitsuba's default: `far_clip`).
    pub focus_distance: f64,
    pub to_world: Transform,
    /// Perspective: field of view in degrees along `fov_axis`.
    pub fov: f64,
    pub fov_axis: FovAxis,
    pub width: u32,
    pub height: u32,
    pub sample_count: u64,
    /// The film's `<rfilter>` (Mitsuba's default, a Gaussian, when it names none).
    pub filter: Filter,
    pub loc: Option<Loc>,
}

impl SensorDesc {
    /// Mitsuba's perspective camera conversion of `fov` to the field of view across the
    /// image width for an image of aspect `width / height`.
    pub fn x_fov(&self, aspect: f64) -> f64 {
        let axis = match self.fov_axis {
            FovAxis::Smaller if aspect > 1.0 => FovAxis::Y,
            FovAxis::Smaller => FovAxis::X,
            FovAxis::Larger if aspect > 1.0 => FovAxis::X,
            FovAxis::Larger => FovAxis::Y,
            a => a,
        };
        let half = (0.5 * self.fov).to_radians();
        match axis {
            FovAxis::Y => (2.0 * (half.tan() * aspect).atan()).to_degrees(),
            FovAxis::Diagonal => {
                let diagonal = 2.0 * half.tan();
                let width = diagonal / (1.0 + 1.0 / (aspect * aspect)).sqrt();
                (2.0 * (0.5 * width).atan()).to_degrees()
            }
            _ => self.fov,
        }
    }
}

impl Loader<'_> {
    pub(super) fn sensor(&mut self, node: &Rc<Node>) -> Result<Option<SensorDesc>> {
        let p = Props::new(node)?;
        let ty = node.attr("type").unwrap_or("");
        let projection = match ty {
            "perspective" => Projection::Perspective,
            "orthographic" => Projection::Orthographic,
            "thinlens" => Projection::Perspective,
            "telecentric" => {
                self.unsupported(
                    node,
                    "the telecentric lens is not supported",
                    "rendered as orthographic, without depth of field",
                )?;
                p.consume(&["aperture_radius", "focus_distance"]);
                Projection::Orthographic
            }
            _ => {
                self.unsupported(
                    node,
                    "only perspective and orthographic sensors are supported",
                    "a default camera is placed",
                )?;
                return Ok(None);
            }
        };
        let to_world = p.transform("to_world")?.unwrap_or_default();
        let at = p.find("to_world").unwrap_or(node);
        super::checks::world_point(
            to_world.point(glam::DVec3::ZERO),
            at,
            "the camera's position",
        )?;
        let clip = self.clip_planes(node, &p)?;
        let (aperture_radius, focus_distance) = if ty == "thinlens" {
            self.thin_lens(node, &p, &to_world, clip.far)?
        } else {
            (0.0, clip.far)
        };
        self.clip = Some(clip);
        p.consume(&["focus_distance", "shutter_open", "shutter_close"]);
        let (mut fov, mut fov_axis) = (45.0, FovAxis::X);
        if projection == Projection::Perspective {
            let f = p.float("fov")?;
            let focal = p.string("focal_length")?;
            match (f, focal) {
                (Some(_), Some((_, n))) => {
                    return Err(n.error("give either 'fov' or 'focal_length', not both"));
                }
                (Some(v), None) => {
                    fov = v;
                    fov_axis = match p.string("fov_axis")? {
                        None => FovAxis::X,
                        Some((a, n)) => match a.to_ascii_lowercase().as_str() {
                            "x" => FovAxis::X,
                            "y" => FovAxis::Y,
                            "diagonal" => FovAxis::Diagonal,
                            "smaller" => FovAxis::Smaller,
                            "larger" => FovAxis::Larger,
                            _ => {
                                return Err(n.error(format!(
                                    "fov_axis '{}' is not one of x, y, diagonal, smaller, larger",
                                    quote(a)
                                )))
                            }
                        },
                    };
                }
                (None, focal) => {
                    let (s, n) = focal.unwrap_or(("50mm", node));
                    let v = number(s.trim().trim_end_matches("mm"), n)?;
                    if v <= 0.0 {
                        return Err(
                            n.error(format!("focal_length must be positive, got {}", quote(s)))
                        );
                    }
                    fov = 2.0
                        * ((36.0f64 * 36.0 + 24.0 * 24.0).sqrt() / (2.0 * v))
                            .atan()
                            .to_degrees();
                    fov_axis = FovAxis::Diagonal;
                }
            }
            if !(fov > 0.0 && fov < 180.0) {
                let par = p.find("fov").unwrap_or(node);
                return Err(par.error(format!(
                    "the field of view must be in (0, 180) degrees, got {}",
                    crate::error::number(fov)
                )));
            }
        }
        let (mut width, mut height, mut sample_count) =
            (DEFAULT_WIDTH, DEFAULT_HEIGHT, DEFAULT_SAMPLE_COUNT);
        let mut filter = Filter::MITSUBA_DEFAULT;
        let (mut have_film, mut have_sampler, mut have_medium) = (false, false, false);
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            match t.tag.as_str() {
                "film" if !have_film => {
                    p.objects_used[i].set(true);
                    have_film = true;
                    (width, height, filter) = self.film(&t)?;
                }
                "sampler" if !have_sampler => {
                    p.objects_used[i].set(true);
                    have_sampler = true;
                    sample_count = self.sampler(&t)?;
                }
                // The medium the camera is in.
                "medium" if !have_medium => {
                    p.objects_used[i].set(true);
                    have_medium = true;
                    if !self.settings_only {
                        self.media.camera = self.medium(&t)?;
                    }
                }
                _ => {}
            }
        }
        self.finish(&p);
        Ok(Some(SensorDesc {
            projection,
            aperture_radius,
            focus_distance,
            to_world,
            fov,
            fov_axis,
            width,
            height,
            sample_count,
            filter,
            loc: Some(node.loc.clone()),
        }))
    }

    /// A `thinlens` sensor's `aperture_radius` (required, at least 0; 0, or a radius whose
    /// lens area is below single precision, renders as the pinhole, as Mitsuba's
    /// smallest radius does) and `focus_distance` (positive; Mitsuba's default is
    /// `far_clip`). Mitsuba refuses a `to_world` that scales; so does Weld.
    fn thin_lens(
        &mut self,
        node: &Node,
        p: &Props,
        to_world: &Transform,
        far_clip: f64,
    ) -> Result<(f64, f64)> {
        let radius = p
            .float("aperture_radius")?
            .ok_or_else(|| node.error("thinlens: missing parameter 'aperture_radius'"))?;
        let at = |name: &str| p.find(name).unwrap_or(node);
        if !(radius >= 0.0 && (radius as f32).is_finite()) {
            return Err(at("aperture_radius").error(format!(
                "aperture_radius must be at least 0 and finite, got {}",
                crate::error::number(radius)
            )));
        }
        let focus = p.float("focus_distance")?.unwrap_or(far_clip);
        if !(focus > 0.0 && (focus as f32).is_normal()) {
            return Err(at("focus_distance").error(format!(
                "focus_distance must be positive and finite, got {}",
                crate::error::number(focus)
            )));
        }
        let axes = [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z].map(|a| to_world.vector(a));
        if axes.iter().any(|a| (a.length() - 1.0).abs() > 1e-4) {
            return Err(at("to_world").error(
                "thinlens: to_world must not scale (Mitsuba refuses scale factors in a thin \
                 lens camera's transform)",
            ));
        }
        let area = (std::f64::consts::PI * radius * radius) as f32;
        if !(area.is_normal() && (1.0 / area).is_normal()) {
            if radius > 0.0 {
                self.warn(
                    &at("aperture_radius").loc,
                    format!(
                        "{}: aperture_radius {radius:e} is too small for single precision: \
                         rendered as a pinhole",
                        node.describe()
                    ),
                );
            }
            return Ok((0.0, focus));
        }
        Ok((radius, focus))
    }

    pub(super) fn film(&mut self, node: &Rc<Node>) -> Result<(u32, u32, Filter)> {
        let p = Props::new(node)?;
        let ty = node.attr("type").unwrap_or("");
        if !matches!(ty, "hdrfilm" | "specfilm" | "ldrfilm") {
            self.warn(
                &node.loc,
                format!(
                    "{}: film type '{}' is treated as hdrfilm",
                    node.describe(),
                    quote(ty)
                ),
            );
        }
        let side = |v: Option<i64>, name: &str, d: u32| -> Result<u32> {
            match v {
                None => Ok(d),
                Some(x) if (1..=MAX_FILM_SIDE).contains(&x) => Ok(x as u32),
                Some(x) => {
                    let par = p.find(name).unwrap_or(node);
                    Err(par.error(format!("{name} must be in 1..={MAX_FILM_SIDE}, got {x}")))
                }
            }
        };
        let w = side(p.int("width")?, "width", DEFAULT_WIDTH)?;
        let h = side(p.int("height")?, "height", DEFAULT_HEIGHT)?;
        // Output-format options that do not change the rendered values.
        p.consume(&["component_format", "file_format", "banner", "attach_log"]);
        // Weld writes RGB; Mitsuba's luminance or spectral formats differ.
        if let Some((f, n)) = p.string("pixel_format")? {
            if !matches!(f, "rgb" | "rgba") {
                let msg = format!(
                    "parameter 'pixel_format' = '{}' is not supported: Weld writes RGB",
                    quote(f)
                );
                self.warn(&n.loc, msg);
            }
        }
        if p.boolean("high_quality_edges")? == Some(true) {
            let at = p.find("high_quality_edges").unwrap_or(node);
            self.warn(
                &at.loc,
                "parameter 'high_quality_edges' = true is not supported: the film's border pixels are filtered as usual",
            );
        }
        let mut filter = Filter::MITSUBA_DEFAULT;
        let mut have_filter = false;
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            if t.tag == "rfilter" && !have_filter {
                p.objects_used[i].set(true);
                have_filter = true;
                filter = self.rfilter(&t)?;
            }
        }
        self.finish(&p);
        Ok((w, h, filter))
    }

    /// A film's reconstruction filter, with Mitsuba 3's parameters and defaults.
    pub(super) fn rfilter(&mut self, node: &Rc<Node>) -> Result<Filter> {
        let p = Props::new(node)?;
        let ty = node.attr("type").unwrap_or("");
        let Some(default) = Filter::with_defaults(ty) else {
            self.unsupported(
                node,
                &format!(
                    "the reconstruction filters are {}",
                    Filter::NAMES.join(", ")
                ),
                "Mitsuba's default gaussian filter is used",
            )?;
            p.consume(&["radius", "stddev", "B", "C", "lobes"]);
            return Ok(Filter::MITSUBA_DEFAULT);
        };
        let float =
            |name: &str, d: f32| -> Result<f32> { Ok(p.float(name)?.map_or(d, |v| v as f32)) };
        let (filter, param) = match default {
            Filter::Tent { radius } => (
                Filter::Tent {
                    radius: float("radius", radius)?,
                },
                "radius",
            ),
            Filter::Gaussian { stddev } => (
                Filter::Gaussian {
                    stddev: float("stddev", stddev)?,
                },
                "stddev",
            ),
            Filter::Mitchell { b, c } => (
                Filter::Mitchell {
                    b: float("B", b)?,
                    c: float("C", c)?,
                },
                "B",
            ),
            Filter::Lanczos { lobes } => {
                let n = p.int("lobes")?.unwrap_or(lobes as i64);
                let lobes = u32::try_from(n).unwrap_or(0);
                (Filter::Lanczos { lobes }, "lobes")
            }
            f => (f, ""),
        };
        if let Err(msg) = filter.check() {
            return Err(match p.find(param) {
                Some(par) => par.error(format!("in {}: {msg}", node.describe())),
                None => node.error(msg),
            });
        }
        self.finish(&p);
        Ok(filter)
    }

    pub(super) fn sampler(&mut self, node: &Rc<Node>) -> Result<u64> {
        let p = Props::new(node)?;
        let n = p
            .int("sample_count")?
            .unwrap_or(DEFAULT_SAMPLE_COUNT as i64);
        if n < 1 {
            let par = p.find("sample_count").unwrap_or(node);
            return Err(par.error(format!("sample_count must be at least 1, got {n}")));
        }
        // Every other parameter of a sampler (its seed, jitter, dimension, scrambling)
        // changes the noise, not the expected image: Weld uses its own random streams.
        for used in &p.used {
            used.set(true);
        }
        self.finish(&p);
        Ok(n as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fov_axis_conversion() {
        let s = |fov, axis| SensorDesc {
            projection: Projection::Perspective,
            aperture_radius: 0.0,
            focus_distance: 1e4,
            to_world: Transform::IDENTITY,
            fov,
            fov_axis: axis,
            width: 1,
            height: 1,
            sample_count: 1,
            filter: Filter::MITSUBA_DEFAULT,
            loc: None,
        };
        assert_eq!(s(40.0, FovAxis::X).x_fov(2.0), 40.0);
        // tan(x/2) = 2 tan(20 deg)
        let y = s(40.0, FovAxis::Y).x_fov(2.0);
        assert!((y - 2.0 * (2.0 * 20f64.to_radians().tan()).atan().to_degrees()).abs() < 1e-9);
        assert_eq!(s(40.0, FovAxis::Smaller).x_fov(2.0), y);
        assert_eq!(s(40.0, FovAxis::Larger).x_fov(2.0), 40.0);
        assert_eq!(s(40.0, FovAxis::Smaller).x_fov(0.5), 40.0);
        // square image: diagonal half-tangent = sqrt(2) x half-tangent
        let d = s(60.0, FovAxis::Diagonal).x_fov(1.0);
        let expect = 2.0 * (30f64.to_radians().tan() / 2f64.sqrt()).atan().to_degrees();
        assert!((d - expect).abs() < 1e-9);
    }
}
