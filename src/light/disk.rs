//! One-sided analytic disk lights: uniform positions on the disk (the concentric mapping)
//! for both next event estimation and light sub-paths, cosine-weighted emission about the
//! normal, radiance only on the front side. Apart from where its points lie, a disk is an
//! area light: the queries are [`super::area`]'s.

use super::{area, Emission, Illumination, Light};
use crate::math::sampling::concentric_disc;
use crate::math::{Frame, Rgb, Vec2, Vec3, PI};

impl Light {
    /// A disk light of `radiance` about `center`, emitting on the side of the unit
    /// `normal`.
    pub fn disk(center: Vec3, normal: Vec3, radius: f32, radiance: Rgb) -> Light {
        Light::Disk {
            center,
            frame: Frame::from_z(normal),
            radius,
            inv_area: 1.0 / (PI * radius * radius),
            radiance,
        }
    }
}

/// The point of the disk that the concentric mapping takes `u` to (area density
/// `1 / area`).
#[inline]
pub(super) fn point_on(center: Vec3, frame: &Frame, radius: f32, u: Vec2) -> Vec3 {
    let d = concentric_disc(u) * radius;
    center + frame.x * d.x + frame.y * d.y
}

/// Next event estimation towards a uniform point of the disk.
#[inline]
pub(super) fn illuminate(
    center: Vec3,
    frame: &Frame,
    radius: f32,
    inv_area: f32,
    radiance: Rgb,
    receiver: Vec3,
    u: Vec2,
) -> Option<Illumination> {
    let point = point_on(center, frame, radius, u);
    area::illuminate(point, frame, inv_area, radiance, receiver)
}

/// A light sub-path leaving a uniform point of the disk.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn emit(
    center: Vec3,
    frame: &Frame,
    radius: f32,
    inv_area: f32,
    radiance: Rgb,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let position = point_on(center, frame, radius, u_pos);
    area::emit(position, frame, inv_area, radiance, u_dir)
}
