//! Directional lights: parallel light along one direction, emitted from the disc of the
//! scene's bounding-sphere radius upstream of the scene (delta in direction).

use super::infinite::disc_point;
use super::{Emission, Illumination, Light, SceneSphere};
use crate::math::sampling::concentric_disc_pdf_a;
use crate::math::{Frame, Rgb, Vec2, Vec3};

impl Light {
    /// A light travelling along `direction` with `irradiance` on a surface facing it.
    pub fn directional(direction: Vec3, irradiance: Rgb) -> Light {
        Light::Directional {
            frame: Frame::from_z(direction.normalize()),
            irradiance,
        }
    }
}

/// Next event estimation: the one direction against `frame.z`, `direct_pdf_w = 1`.
#[inline]
pub(super) fn illuminate(sphere: &SceneSphere, frame: &Frame, irradiance: Rgb) -> Illumination {
    Illumination {
        radiance: irradiance,
        dir_to_light: -frame.z,
        distance: f32::INFINITY,
        direct_pdf_w: 1.0,
        emission_pdf_w: concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
        cos_at_light: 1.0,
    }
}

/// A light sub-path along `frame.z` from a uniform point of the disc.
#[inline]
pub(super) fn emit(sphere: &SceneSphere, frame: &Frame, irradiance: Rgb, u_pos: Vec2) -> Emission {
    Emission {
        energy: irradiance,
        position: disc_point(sphere, frame, u_pos),
        dir: frame.z,
        emission_pdf_w: concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
        direct_pdf_a: 1.0,
        cos_at_light: 1.0,
    }
}
