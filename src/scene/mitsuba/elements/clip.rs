//! The sensor's clipping planes (`near_clip`, `far_clip`). Weld's camera rays start at the
//! camera and run to infinity, so the planes are not applied; instead the loader warns,
//! naming the parameter, when some geometry lies where Mitsuba would clip it (the image
//! would differ there). The test is conservative: it may warn for geometry that is outside
//! the view, never stays silent for geometry that is clipped.

use glam::DVec3;

use super::super::parser::{Loc, Node};
use super::sensor::SensorDesc;
use super::Loader;
use crate::camera::Projection;
use crate::error::Result;
use crate::geometry::{Aabb, Primitive, Shape};

/// Mitsuba 3's defaults of `near_clip` and `far_clip` (perspective and orthographic).
pub const DEFAULT_NEAR_CLIP: f64 = 1e-2;
pub const DEFAULT_FAR_CLIP: f64 = 1e4;

/// The clipping distances along the view axis and where the file sets them (`None`:
/// Mitsuba's default applies).
#[derive(Clone, Debug)]
pub(super) struct ClipPlanes {
    pub(super) near: f64,
    pub(super) far: f64,
    pub(super) near_at: Option<Loc>,
    pub(super) far_at: Option<Loc>,
    pub(super) sensor_at: Loc,
}

impl Loader<'_> {
    /// Reads `near_clip` and `far_clip` of a sensor (Mitsuba: 0 < near < far).
    pub(super) fn clip_planes(&self, node: &Node, p: &super::props::Props) -> Result<ClipPlanes> {
        let near = p.float("near_clip")?;
        let far = p.float("far_clip")?;
        let near_at = p.find("near_clip").map(|n| n.loc.clone());
        let far_at = p.find("far_clip").map(|n| n.loc.clone());
        let c = ClipPlanes {
            near: near.unwrap_or(DEFAULT_NEAR_CLIP),
            far: far.unwrap_or(DEFAULT_FAR_CLIP),
            near_at,
            far_at,
            sensor_at: node.loc.clone(),
        };
        if c.near <= 0.0 {
            let at = p.find("near_clip").unwrap_or(node);
            return Err(at.error(format!(
                "near_clip must be positive, got {}",
                crate::error::number(c.near)
            )));
        }
        if c.far <= c.near {
            let at = p.find("far_clip").or(p.find("near_clip")).unwrap_or(node);
            return Err(at.error(format!(
                "far_clip ({}) must be greater than near_clip ({})",
                c.far, c.near
            )));
        }
        Ok(c)
    }
}

/// Distance from `p` to the box `b` (0 inside).
fn distance_to_box(p: DVec3, b: &Aabb) -> f64 {
    let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
    (lo - p).max(p - hi).max(DVec3::ZERO).length()
}

/// Largest value of `(x - origin) . f` over the box `b`.
fn max_depth(b: &Aabb, origin: DVec3, f: DVec3) -> f64 {
    let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
    let far_corner = DVec3::select(f.cmpge(DVec3::ZERO), hi, lo);
    (far_corner - origin).dot(f)
}

/// Warnings for geometry nearer than `near_clip` inside the view (tested with a ball
/// around the camera that holds the clipped part of the view volume) or farther than
/// `far_clip` along the view axis; `aspect` is the film's width / height.
pub(super) fn clip_warnings(
    clip: &ClipPlanes,
    sensor: &SensorDesc,
    aspect: f64,
    prims: &[Primitive],
) -> Vec<String> {
    let t = &sensor.to_world;
    let origin = t.point(DVec3::ZERO);
    let Some(f) = t.vector(DVec3::Z).try_normalize() else {
        return Vec::new();
    };
    // Radius of a ball around the camera holding the view volume's part before the near
    // plane.
    let near_ball = match sensor.projection {
        Projection::Perspective => {
            let tx = (0.5 * sensor.x_fov(aspect)).to_radians().tan();
            let ty = tx / aspect;
            clip.near * (1.0 + tx * tx + ty * ty).sqrt()
        }
        Projection::Orthographic => {
            let hx = t.vector(DVec3::X).length();
            let hy = hx / aspect;
            (clip.near * clip.near + hx * hx + hy * hy).sqrt()
        }
    };
    // Spheres by their surface (a sphere around the camera, like an enclosing emitter,
    // has bounds that hold the camera but a surface far from it); other shapes by their
    // bounds.
    let near_hit = prims.iter().any(|p| match p.shape {
        Shape::Sphere { center, radius } => {
            ((origin - center.as_dvec3()).length() - radius as f64).abs() < near_ball
        }
        _ => distance_to_box(origin, &p.shape.bounds()) < near_ball,
    });
    let far_hit = prims.iter().any(|p| match p.shape {
        Shape::Sphere { center, radius } => {
            (center.as_dvec3() - origin).dot(f) + radius as f64 > clip.far
        }
        _ => max_depth(&p.shape.bounds(), origin, f) > clip.far,
    });
    let mut out = Vec::new();
    let say = |name: &str, value: f64, at: &Option<Loc>, what: &str| {
        let (loc, given) = match at {
            Some(l) => (l, "".to_string()),
            None => (&clip.sensor_at, " (Mitsuba's default)".to_string()),
        };
        format!(
            "{loc}: <sensor>: {name} = {value}{given}: geometry lies {what} it, where Mitsuba clips it; Weld does not clip, so the image differs there"
        )
    };
    if near_hit {
        out.push(say("near_clip", clip.near, &clip.near_at, "nearer than"));
    }
    if far_hit {
        out.push(say("far_clip", clip.far, &clip.far_at, "farther than"));
    }
    out
}
