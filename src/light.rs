//! Light sources: one-sided triangle area lights, point lights, directional lights and a
//! constant environment ("background").
//!
//! Every light offers the three queries the report's path weights need, with pdfs in the
//! measures SmallVCM uses (suffix `_w` solid angle, `_a` area):
//! - [`Light::illuminate`]: next event estimation from a receiving point;
//! - [`Light::emit`]: the first vertex and direction of a light sub-path;
//! - [`Light::radiance`]: what a camera sub-path that hits the light receives.
//!
//! Light-selection probabilities are *not* included; the caller multiplies them in.
//! Lights at infinity (directional, background) place their emission on a disc of the
//! scene's bounding-sphere radius and handle MIS in solid-angle measure [tech. rep. 5.1].

use crate::math::sampling::{
    concentric_disc, concentric_disc_pdf_a, cos_hemisphere, cos_hemisphere_pdf_w, uniform_sphere,
    uniform_sphere_pdf_w, uniform_triangle,
};
use crate::math::{Frame, Rgb, Vec2, Vec3, EPS_COSINE};

/// The scene's bounding sphere.
#[derive(Clone, Copy, Debug)]
pub struct SceneSphere {
    pub center: Vec3,
    pub radius: f32,
}

impl SceneSphere {
    #[inline]
    pub fn inv_radius_sqr(&self) -> f32 {
        1.0 / (self.radius * self.radius)
    }
}

/// A light source.
#[derive(Clone, Debug)]
pub enum Light {
    /// Triangle `p0, p0 + e1, p0 + e2` emitting `radiance` on the side of
    /// `normalize(cross(e1, e2))`.
    Area {
        p0: Vec3,
        e1: Vec3,
        e2: Vec3,
        frame: Frame,
        inv_area: f32,
        radiance: Rgb,
    },
    /// Isotropic point light of radiant `intensity` (W/sr per channel).
    Point { position: Vec3, intensity: Rgb },
    /// Light travelling along `frame.z` with `irradiance` on a surface facing it.
    Directional { frame: Frame, irradiance: Rgb },
    /// Constant radiance from every direction.
    Background { radiance: Rgb },
}

/// Result of [`Light::illuminate`].
#[derive(Clone, Copy, Debug)]
pub struct Illumination {
    /// Emitted radiance (area, background), intensity (point) or irradiance
    /// (directional) arriving along `dir_to_light`.
    pub radiance: Rgb,
    /// Unit direction from the receiving point to the light.
    pub dir_to_light: Vec3,
    /// Distance to the light (`f32::INFINITY` for lights at infinity).
    pub distance: f32,
    /// Pdf of this sample w.r.t. solid angle at the receiver (area lights and the
    /// background), or the factor that turns `radiance` into the incident quantity:
    /// `distance^2` for point lights, 1 for directional ones.
    pub direct_pdf_w: f32,
    /// Pdf with which [`Light::emit`] would produce this light path vertex and direction
    /// (area lights: position x direction, per unit area x solid angle; lights at infinity:
    /// direction x disc position).
    pub emission_pdf_w: f32,
    /// Cosine at the light between its normal and the direction to the receiver (1 for
    /// lights without a surface).
    pub cos_at_light: f32,
}

/// Result of [`Light::emit`].
#[derive(Clone, Copy, Debug)]
pub struct Emission {
    /// Emitted quantity times the cosine at the light (area lights), before division by
    /// the pdf.
    pub energy: Rgb,
    pub position: Vec3,
    pub dir: Vec3,
    /// Joint pdf of position and direction (as [`Illumination::emission_pdf_w`]).
    pub emission_pdf_w: f32,
    /// Pdf with which [`Light::illuminate`] would choose this position: area pdf for area
    /// lights, 1 for point and directional lights, the direction's solid-angle pdf for the
    /// background.
    pub direct_pdf_a: f32,
    /// Cosine at the light (1 for lights without a surface).
    pub cos_at_light: f32,
}

/// Result of [`Light::radiance`].
#[derive(Clone, Copy, Debug)]
pub struct HitRadiance {
    pub radiance: Rgb,
    /// Pdf of next event estimation choosing this point (area measure; solid angle for the
    /// background).
    pub direct_pdf_a: f32,
    /// Pdf of emission producing this point and direction.
    pub emission_pdf_w: f32,
}

impl Light {
    /// A one-sided triangle area light (a, b, c) emitting on the side of
    /// `normalize(cross(b - a, c - a))`.
    pub fn area(a: Vec3, b: Vec3, c: Vec3, radiance: Rgb) -> Light {
        let e1 = b - a;
        let e2 = c - a;
        let n = e1.cross(e2);
        let area = 0.5 * n.length();
        Light::Area {
            p0: a,
            e1,
            e2,
            frame: Frame::from_z(n.normalize()),
            inv_area: 1.0 / area,
            radiance,
        }
    }

    pub fn directional(direction: Vec3, irradiance: Rgb) -> Light {
        Light::Directional {
            frame: Frame::from_z(direction.normalize()),
            irradiance,
        }
    }

    /// Delta lights cannot be hit by rays: point (delta in position) and directional
    /// (delta in direction).
    #[inline]
    pub fn is_delta(&self) -> bool {
        match self {
            Light::Area { .. } | Light::Background { .. } => false,
            Light::Point { .. } | Light::Directional { .. } => true,
        }
    }

    /// Finite lights have a position; lights at infinity are handled in solid-angle
    /// measure [tech. rep. 5.1].
    #[inline]
    pub fn is_finite(&self) -> bool {
        match self {
            Light::Area { .. } | Light::Point { .. } => true,
            Light::Directional { .. } | Light::Background { .. } => false,
        }
    }

    /// Total emitted power (luminance-free, mean of channels), for statistics and light
    /// selection.
    pub fn power(&self, sphere: &SceneSphere) -> f32 {
        let mean = |c: Rgb| (c.x + c.y + c.z) / 3.0;
        match self {
            Light::Area {
                inv_area, radiance, ..
            } => mean(*radiance) * crate::math::PI / inv_area,
            Light::Point { intensity, .. } => mean(*intensity) * 4.0 * crate::math::PI,
            Light::Directional { irradiance, .. } => {
                mean(*irradiance) * crate::math::PI * sphere.radius * sphere.radius
            }
            Light::Background { radiance } => {
                mean(*radiance)
                    * 4.0
                    * crate::math::PI
                    * crate::math::PI
                    * sphere.radius
                    * sphere.radius
            }
        }
    }

    /// Samples the light for next event estimation at `receiver`.
    pub fn illuminate(
        &self,
        sphere: &SceneSphere,
        receiver: Vec3,
        u: Vec2,
    ) -> Option<Illumination> {
        match self {
            Light::Area {
                p0,
                e1,
                e2,
                frame,
                inv_area,
                radiance,
            } => {
                let b = uniform_triangle(u);
                let point = *p0 + *e1 * b.x + *e2 * b.y;
                let to_light = point - receiver;
                let dist_sqr = to_light.length_squared();
                let distance = dist_sqr.sqrt();
                let dir_to_light = to_light / distance;
                let cos_at_light = frame.z.dot(-dir_to_light);
                if cos_at_light < EPS_COSINE || !distance.is_finite() || distance == 0.0 {
                    return None;
                }
                Some(Illumination {
                    radiance: *radiance,
                    dir_to_light,
                    distance,
                    direct_pdf_w: inv_area * dist_sqr / cos_at_light,
                    emission_pdf_w: inv_area * cos_hemisphere_pdf_w(cos_at_light),
                    cos_at_light,
                })
            }
            Light::Point {
                position,
                intensity,
            } => {
                let to_light = *position - receiver;
                let dist_sqr = to_light.length_squared();
                let distance = dist_sqr.sqrt();
                if distance == 0.0 || !distance.is_finite() {
                    return None;
                }
                Some(Illumination {
                    radiance: *intensity,
                    dir_to_light: to_light / distance,
                    distance,
                    direct_pdf_w: dist_sqr,
                    emission_pdf_w: uniform_sphere_pdf_w(),
                    cos_at_light: 1.0,
                })
            }
            Light::Directional { frame, irradiance } => Some(Illumination {
                radiance: *irradiance,
                dir_to_light: -frame.z,
                distance: f32::INFINITY,
                direct_pdf_w: 1.0,
                emission_pdf_w: concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
                cos_at_light: 1.0,
            }),
            Light::Background { radiance } => {
                let (dir, pdf_w) = uniform_sphere(u);
                Some(Illumination {
                    radiance: *radiance,
                    dir_to_light: dir,
                    distance: f32::INFINITY,
                    direct_pdf_w: pdf_w,
                    emission_pdf_w: pdf_w * concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
                    cos_at_light: 1.0,
                })
            }
        }
    }

    /// Samples the first vertex and direction of a light sub-path. `u_dir` drives the
    /// direction, `u_pos` the position.
    pub fn emit(&self, sphere: &SceneSphere, u_dir: Vec2, u_pos: Vec2) -> Emission {
        match self {
            Light::Area {
                p0,
                e1,
                e2,
                frame,
                inv_area,
                radiance,
            } => {
                let b = uniform_triangle(u_pos);
                let position = *p0 + *e1 * b.x + *e2 * b.y;
                let (mut local, pdf_w) = cos_hemisphere(u_dir);
                // The walk must leave the surface: bias grazing samples to the threshold.
                local.z = local.z.max(EPS_COSINE);
                Emission {
                    energy: *radiance * local.z,
                    position,
                    dir: frame.to_world(local),
                    emission_pdf_w: pdf_w * inv_area,
                    direct_pdf_a: *inv_area,
                    cos_at_light: local.z,
                }
            }
            Light::Point {
                position,
                intensity,
            } => {
                let (dir, pdf_w) = uniform_sphere(u_dir);
                Emission {
                    energy: *intensity,
                    position: *position,
                    dir,
                    emission_pdf_w: pdf_w,
                    direct_pdf_a: 1.0,
                    cos_at_light: 1.0,
                }
            }
            Light::Directional { frame, irradiance } => {
                let xy = concentric_disc(u_pos);
                let position =
                    sphere.center + (-frame.z + frame.x * xy.x + frame.y * xy.y) * sphere.radius;
                Emission {
                    energy: *irradiance,
                    position,
                    dir: frame.z,
                    emission_pdf_w: concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
                    direct_pdf_a: 1.0,
                    cos_at_light: 1.0,
                }
            }
            Light::Background { radiance } => {
                let (d, pdf_w) = uniform_sphere(u_dir);
                let dir = -d;
                let xy = concentric_disc(u_pos);
                let f = Frame::from_z(dir);
                let position = sphere.center + (-dir + f.x * xy.x + f.y * xy.y) * sphere.radius;
                Emission {
                    energy: *radiance,
                    position,
                    dir,
                    emission_pdf_w: pdf_w * concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
                    direct_pdf_a: pdf_w,
                    cos_at_light: 1.0,
                }
            }
        }
    }

    /// Radiance received by a camera ray travelling along `ray_dir` that hits this light
    /// (area lights) or escapes the scene (background). `None` for delta lights and for
    /// the back side of area lights.
    pub fn radiance(&self, sphere: &SceneSphere, ray_dir: Vec3) -> Option<HitRadiance> {
        match self {
            Light::Area {
                frame,
                inv_area,
                radiance,
                ..
            } => {
                let cos = frame.z.dot(-ray_dir);
                if cos <= 0.0 {
                    return None;
                }
                Some(HitRadiance {
                    radiance: *radiance,
                    direct_pdf_a: *inv_area,
                    emission_pdf_w: cos_hemisphere_pdf_w(cos) * inv_area,
                })
            }
            Light::Background { radiance } => {
                let pdf_w = uniform_sphere_pdf_w();
                Some(HitRadiance {
                    radiance: *radiance,
                    direct_pdf_a: pdf_w,
                    emission_pdf_w: pdf_w * concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
                })
            }
            Light::Point { .. } | Light::Directional { .. } => None,
        }
    }
}
