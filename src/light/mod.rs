//! Light sources: one-sided triangle area lights ([`area`]), analytic sphere and disk
//! lights ([`sphere`], [`disk`]), point and spot lights
//! ([`point`]), directional lights ([`directional`]), and the lights at infinity that
//! surround the scene, a constant background and an environment map ([`infinite`],
//! the map itself in [`envmap`]). Textured emitters: triangles whose radiance is a
//! texture ([`textured_area`]), and lights that project a texture from a point, a spot's
//! `texture` and the projector ([`projection`]); [`cells`] holds the discrete
//! distribution both sample their cells with.
//!
//! Lights are a closed set: [`Light`] is an enum, and each query below is one `match`
//! that hands the variant's fields to the function of its file.
//!
//! Every light offers the three queries the report's path weights need, with pdfs in the
//! measures SmallVCM uses (suffix `_w` solid angle, `_a` area):
//! - [`Light::illuminate`]: next event estimation from a receiving point;
//! - [`Light::emit`]: the first vertex and direction of a light sub-path;
//! - [`Light::radiance`]: what a camera sub-path that hits the light receives.
//!
//! Light-selection probabilities are *not* included; the caller multiplies them in
//! ([`sampler`] holds the samplers that choose lights, [`selection`] their kinds as the
//! options name them, [`bvh`] the light BVH).
//! The next-event pdf of a sphere seen from outside depends on the receiving point (cone
//! sampling, [`sphere`]): [`Light::has_receiver_dependent_pdf`] says so, and
//! [`Light::direct_pdf_a`] evaluates p_connect for any receiver.
//! Lights at infinity (directional, background, environment map) place their emission on
//! a disc of the scene's bounding-sphere radius and handle MIS in solid-angle measure
//! [tech. rep. 5.1].
//!
//! What zero and `None` mean: `illuminate` gives `None` when the receiver gets nothing
//! (the back of an area light, outside a spot's cone, a receiver on a point light, a
//! direction of zero pdf); `radiance` gives `None` for lights a ray cannot hit (delta
//! lights) and for the back of an area light. A zero pdf in a result (an environment
//! map's pole, where `sin theta = 0`) marks a sample the caller must skip: its weight
//! would divide by it.

pub mod area;
pub mod bvh;
pub mod cells;
pub mod directional;
pub mod disk;
pub mod envmap;
pub mod falloff;
pub mod infinite;
pub mod point;
pub mod projection;
pub mod sampler;
pub mod selection;
pub mod sphere;
#[cfg(test)]
mod testing;
pub mod textured_area;

pub use envmap::EnvMap;
pub use falloff::spot_falloff;
pub use point::cone_pdf_w;
pub use projection::{Projector, SpotTexture};
pub use sampler::{EmissionSampler, LightSampleContext, LightSampler};
pub use selection::{EmissionSamplerKind, LightSamplerKind};
pub use textured_area::TexturedTriangle;

use crate::math::{Frame, Rgb, Vec2, Vec3};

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
    /// Sphere about `center` emitting `radiance` on its outside, or with `inward` on its
    /// inside (see [`sphere`]); `inv_area` = 1 / (4 pi radius^2).
    Sphere {
        center: Vec3,
        radius: f32,
        inward: bool,
        inv_area: f32,
        radiance: Rgb,
    },
    /// Disk of `radius` about `center` in the plane of `frame.x`, `frame.y`, emitting
    /// `radiance` on the side of `frame.z`; `inv_area` = 1 / (pi radius^2).
    Disk {
        center: Vec3,
        frame: Frame,
        radius: f32,
        inv_area: f32,
        radiance: Rgb,
    },
    /// Isotropic point light of radiant `intensity` (W/sr per channel).
    Point { position: Vec3, intensity: Rgb },
    /// Light travelling along `frame.z` with `irradiance` on a surface facing it.
    Directional { frame: Frame, irradiance: Rgb },
    /// Constant radiance from every direction.
    Background { radiance: Rgb },
    /// Spot light at `position` shining along `frame.z` with radiant `intensity` (W/sr)
    /// on its axis, Mitsuba's falloff ([`spot_falloff`]) and no light outside the cone
    /// of cosine `cos_cutoff`; with a `texture`, the intensity is also multiplied by the
    /// texture projected through `frame` ([`SpotTexture`]).
    Spot {
        position: Vec3,
        frame: Frame,
        intensity: Rgb,
        cos_cutoff: f32,
        cos_falloff_start: f32,
        texture: Option<std::sync::Arc<SpotTexture>>,
    },
    /// Triangle emitting a textured radiance (see [`TexturedTriangle`]).
    TexturedArea(std::sync::Arc<TexturedTriangle>),
    /// Mitsuba's projector: a texture projected from a point (see [`Projector`]).
    Projector(std::sync::Arc<Projector>),
    /// Image-based environment light at infinity (see [`EnvMap`]).
    EnvMap(std::sync::Arc<EnvMap>),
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
    /// background. For lights whose pdf depends on the receiver
    /// ([`Light::has_receiver_dependent_pdf`]) it is only the area sampling's; the walk
    /// takes [`Light::direct_pdf_a`] from its first vertex instead.
    pub direct_pdf_a: f32,
    /// Cosine at the light (1 for lights without a surface).
    pub cos_at_light: f32,
}

/// Result of [`Light::radiance`].
#[derive(Clone, Copy, Debug)]
pub struct HitRadiance {
    pub radiance: Rgb,
    /// Pdf of next event estimation from the previous vertex choosing this point (area
    /// measure; solid angle for the background).
    pub direct_pdf_a: f32,
    /// Pdf of emission producing this point and direction.
    pub emission_pdf_w: f32,
}

/// Mean of the three channels (the power's unit: luminance-free).
#[inline]
fn mean(c: Rgb) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

impl Light {
    /// Delta lights cannot be hit by rays: point (delta in position) and directional
    /// (delta in direction).
    #[inline]
    pub fn is_delta(&self) -> bool {
        match self {
            Light::Area { .. }
            | Light::TexturedArea(_)
            | Light::Sphere { .. }
            | Light::Disk { .. }
            | Light::Background { .. }
            | Light::EnvMap(_) => false,
            Light::Point { .. }
            | Light::Directional { .. }
            | Light::Spot { .. }
            | Light::Projector(_) => true,
        }
    }

    /// Finite lights have a position; lights at infinity are handled in solid-angle
    /// measure [tech. rep. 5.1].
    #[inline]
    pub fn is_finite(&self) -> bool {
        match self {
            Light::Area { .. }
            | Light::TexturedArea(_)
            | Light::Sphere { .. }
            | Light::Disk { .. }
            | Light::Point { .. }
            | Light::Spot { .. }
            | Light::Projector(_) => true,
            Light::Directional { .. } | Light::Background { .. } | Light::EnvMap(_) => false,
        }
    }

    /// Whether next event estimation picks points of this light with a density that
    /// depends on the receiving point (spheres, by cone sampling from outside): the MIS
    /// quantities of a light sub-path starting on it are completed at its first vertex
    /// [tech. rep. (56)].
    #[inline]
    pub fn has_receiver_dependent_pdf(&self) -> bool {
        matches!(self, Light::Sphere { .. })
    }

    /// p_connect: the area density with which [`Light::illuminate`] from `receiver` picks
    /// `point` of this light (a point on it, seen from the receiver), without the
    /// light-selection probability. Finite lights with a surface only (0 otherwise).
    #[inline]
    pub fn direct_pdf_a(&self, receiver: Vec3, point: Vec3) -> f32 {
        match self {
            Light::Sphere {
                center,
                radius,
                inward,
                inv_area,
                ..
            } => sphere::direct_pdf_a(*center, *radius, *inward, *inv_area, receiver, point),
            Light::Area { inv_area, .. } | Light::Disk { inv_area, .. } => *inv_area,
            Light::TexturedArea(t) => t.pdf_a(point),
            _ => 0.0,
        }
    }

    /// Unit normal on the emitting side at `point` of the light (zero for lights without
    /// a surface).
    #[inline]
    pub fn surface_normal(&self, point: Vec3) -> Vec3 {
        match self {
            Light::Area { frame, .. } | Light::Disk { frame, .. } => frame.z,
            Light::TexturedArea(t) => t.frame.z,
            Light::Sphere { center, inward, .. } => {
                sphere::emitting_normal(*center, *inward, point)
            }
            _ => Vec3::ZERO,
        }
    }

    /// Total emitted power (luminance-free, mean of channels), for statistics and light
    /// selection.
    pub fn power(&self, sphere: &SceneSphere) -> f32 {
        match self {
            Light::Area {
                inv_area, radiance, ..
            }
            | Light::Sphere {
                inv_area, radiance, ..
            }
            | Light::Disk {
                inv_area, radiance, ..
            } => mean(*radiance) * crate::math::PI / inv_area,
            Light::TexturedArea(t) => t.integral() * crate::math::PI,
            Light::Projector(p) => p.power(),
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
            Light::Spot {
                intensity,
                cos_cutoff,
                cos_falloff_start,
                texture: None,
                ..
            } => mean(*intensity) * point::spot_solid_angle(*cos_cutoff, *cos_falloff_start),
            Light::Spot {
                intensity,
                texture: Some(t),
                ..
            } => mean(*intensity * t.weighted_solid_angle),
            Light::EnvMap(map) => map.integral() * crate::math::PI * sphere.radius * sphere.radius,
        }
    }

    /// Samples the light for next event estimation at `receiver`. Out of line, in the copy
    /// for the selected instruction set ([`crate::platform::isa`]).
    #[inline(never)]
    pub fn illuminate(
        &self,
        sphere: &SceneSphere,
        receiver: Vec3,
        u: Vec2,
    ) -> Option<Illumination> {
        crate::platform::isa::dispatch(
            #[inline(always)]
            || self.illuminate_in(sphere, receiver, u),
        )
    }

    /// [`Light::illuminate`] itself.
    #[inline(always)]
    fn illuminate_in(&self, sphere: &SceneSphere, receiver: Vec3, u: Vec2) -> Option<Illumination> {
        match self {
            Light::Area {
                p0,
                e1,
                e2,
                frame,
                inv_area,
                radiance,
            } => {
                let point = area::point_on(*p0, *e1, *e2, u);
                area::illuminate(point, frame, *inv_area, *radiance, receiver)
            }
            Light::TexturedArea(t) => {
                let (point, pdf_a, radiance) = t.sample(u);
                area::illuminate(point, &t.frame, pdf_a, radiance, receiver)
            }
            Light::Projector(p) => p.illuminate(receiver),
            Light::Sphere {
                center,
                radius,
                inward,
                inv_area,
                radiance,
            } => sphere::illuminate(*center, *radius, *inward, *inv_area, *radiance, receiver, u),
            Light::Disk {
                center,
                frame,
                radius,
                inv_area,
                radiance,
            } => disk::illuminate(*center, frame, *radius, *inv_area, *radiance, receiver, u),
            Light::Point {
                position,
                intensity,
            } => point::illuminate_point(*position, *intensity, receiver),
            Light::Directional { frame, irradiance } => {
                Some(directional::illuminate(sphere, frame, *irradiance))
            }
            Light::Background { radiance } => {
                Some(infinite::illuminate_background(sphere, *radiance, u))
            }
            Light::Spot {
                position,
                frame,
                intensity,
                cos_cutoff,
                cos_falloff_start,
                texture,
            } => point::illuminate_spot(
                *position,
                frame,
                *intensity,
                (*cos_cutoff, *cos_falloff_start),
                texture.as_deref(),
                receiver,
            ),
            Light::EnvMap(map) => infinite::illuminate_envmap(sphere, map, u),
        }
    }

    /// Samples the first vertex and direction of a light sub-path. `u_dir` drives the
    /// direction, `u_pos` the position. Out of line, in the copy for the selected
    /// instruction set ([`crate::platform::isa`]).
    #[inline(never)]
    pub fn emit(&self, sphere: &SceneSphere, u_dir: Vec2, u_pos: Vec2) -> Emission {
        crate::platform::isa::dispatch(
            #[inline(always)]
            || self.emit_in(sphere, u_dir, u_pos),
        )
    }

    /// [`Light::emit`] itself.
    #[inline(always)]
    fn emit_in(&self, sphere: &SceneSphere, u_dir: Vec2, u_pos: Vec2) -> Emission {
        match self {
            Light::Area {
                p0,
                e1,
                e2,
                frame,
                inv_area,
                radiance,
            } => {
                let position = area::point_on(*p0, *e1, *e2, u_pos);
                area::emit(position, frame, *inv_area, *radiance, u_dir)
            }
            Light::TexturedArea(t) => {
                let (position, pdf_a, radiance) = t.sample(u_pos);
                area::emit(position, &t.frame, pdf_a, radiance, u_dir)
            }
            Light::Projector(p) => p.emit(u_dir),
            Light::Sphere {
                center,
                radius,
                inward,
                inv_area,
                radiance,
            } => sphere::emit(
                *center, *radius, *inward, *inv_area, *radiance, u_dir, u_pos,
            ),
            Light::Disk {
                center,
                frame,
                radius,
                inv_area,
                radiance,
            } => disk::emit(*center, frame, *radius, *inv_area, *radiance, u_dir, u_pos),
            Light::Point {
                position,
                intensity,
            } => point::emit_point(*position, *intensity, u_dir),
            Light::Directional { frame, irradiance } => {
                directional::emit(sphere, frame, *irradiance, u_pos)
            }
            Light::Background { radiance } => {
                infinite::emit_background(sphere, *radiance, u_dir, u_pos)
            }
            Light::Spot {
                position,
                frame,
                intensity,
                cos_cutoff,
                cos_falloff_start,
                texture,
            } => point::emit_spot(
                *position,
                frame,
                *intensity,
                (*cos_cutoff, *cos_falloff_start),
                texture.as_deref(),
                u_dir,
            ),
            Light::EnvMap(map) => infinite::emit_envmap(sphere, map, u_dir, u_pos),
        }
    }

    /// Radiance received by a camera ray travelling along `ray_dir` from the vertex `from`
    /// that hits this light at `hit` (lights with a surface) or escapes the scene
    /// (background; `from` and `hit` unused). `None` for delta lights and for the back
    /// side of lights with a surface.
    pub fn radiance(
        &self,
        sphere: &SceneSphere,
        from: Vec3,
        hit: Vec3,
        ray_dir: Vec3,
    ) -> Option<HitRadiance> {
        match self {
            Light::Area {
                frame,
                inv_area,
                radiance,
                ..
            }
            | Light::Disk {
                frame,
                inv_area,
                radiance,
                ..
            } => area::radiance(frame, *inv_area, *radiance, ray_dir),
            Light::TexturedArea(t) => {
                if t.frame.z.dot(-ray_dir) <= 0.0 {
                    return None;
                }
                area::radiance(&t.frame, t.pdf_a(hit), t.radiance_at(hit), ray_dir)
            }
            Light::Sphere {
                center,
                radius,
                inward,
                inv_area,
                radiance,
            } => sphere::radiance(
                *center, *radius, *inward, *inv_area, *radiance, from, hit, ray_dir,
            ),
            Light::Background { radiance } => {
                Some(infinite::radiance_background(sphere, *radiance))
            }
            Light::EnvMap(map) => Some(infinite::radiance_envmap(sphere, map, ray_dir)),
            Light::Point { .. }
            | Light::Directional { .. }
            | Light::Spot { .. }
            | Light::Projector(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testing::{
        area_light, ceiling_tri, rel_close, sphere, tilted_tri, tri_area, L_CEILING,
    };
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::PI;

    /// Point, directional and background lights: their pdfs integrate to 1. These pdfs are
    /// constant on their supports, so the integral is pdf x measure of the support (a Monte
    /// Carlo estimate would have zero variance): point emission 1/(4 pi) over the sphere;
    /// directional emission over the disc of area pi R^2; background emission over the
    /// sphere x disc; background direct_pdf_w over the sphere (from `illuminate` and from
    /// `radiance`, 1e-5 relative). The sampling matches the pdf: emitted/illuminated
    /// directions have mean 0 (5 sigma, sigma = sqrt(1/3 / N)) and the directional light's
    /// disc positions have mean squared radius R^2 / 2 (5 sigma, variance R^4 / 12).
    #[test]
    fn infinite_and_point_pdfs_integrate_to_one() {
        let s = sphere();
        let r2 = (s.radius * s.radius) as f64;
        let four_pi = 4.0 * std::f64::consts::PI;
        let disc = std::f64::consts::PI * r2;
        let point = Light::Point {
            position: Vec3::new(0.0, -0.5, 1.0),
            intensity: Rgb::splat(70.0 / (4.0 * PI)),
        };
        let sun = Light::directional(Vec3::new(-1.0, 1.5, -1.0), Rgb::new(10.0, 4.0, 0.0));
        let background = Light::Background {
            radiance: Rgb::new(135.0 / 255.0, 206.0 / 255.0, 250.0 / 255.0),
        };
        let one = |x: f64| assert!((x - 1.0).abs() < 1e-5, "integral {x}");
        let mut rng = Rng::new(23, 0, 0);
        let n = 100_000;
        let (mut mean_point, mut mean_bg, mut mean_bg_ill) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
        let mut mean_r2 = 0.0f64;
        let sun_dir = Vec3::new(-1.0, 1.5, -1.0).normalize();
        for _ in 0..n {
            let receiver = rng.next_vec3() * 2.0 - Vec3::ONE;
            let (ud, up) = (rng.next_vec2(), rng.next_vec2());
            let e = point.emit(&s, ud, up);
            one(e.emission_pdf_w as f64 * four_pi);
            mean_point += e.dir;
            let ill = point.illuminate(&s, receiver, up).unwrap();
            one(ill.emission_pdf_w as f64 * four_pi);

            let e = sun.emit(&s, ud, up);
            one(e.emission_pdf_w as f64 * disc);
            let off = e.position - s.center + sun_dir * s.radius;
            mean_r2 += off.length_squared() as f64;
            one(sun.illuminate(&s, receiver, up).unwrap().emission_pdf_w as f64 * disc);

            let e = background.emit(&s, ud, up);
            one(e.emission_pdf_w as f64 * four_pi * disc);
            mean_bg += e.dir;
            let ill = background.illuminate(&s, receiver, ud).unwrap();
            one(ill.direct_pdf_w as f64 * four_pi);
            one(ill.emission_pdf_w as f64 * four_pi * disc);
            mean_bg_ill += ill.dir_to_light;
            let hit = background
                .radiance(&s, Vec3::ZERO, Vec3::ZERO, ill.dir_to_light)
                .unwrap();
            one(hit.direct_pdf_a as f64 * four_pi);
            one(hit.emission_pdf_w as f64 * four_pi * disc);
        }
        let tol = 5.0 * (1.0 / 3.0 / n as f32).sqrt();
        for m in [mean_point, mean_bg, mean_bg_ill] {
            assert!(
                (m / n as f32).abs().max_element() < tol,
                "mean direction {m}"
            );
        }
        let tol_r2 = 5.0 * (r2 * r2 / 12.0 / n as f64).sqrt();
        assert!((mean_r2 / n as f64 - r2 / 2.0).abs() < tol_r2);
    }

    /// Background, directional and point lights: `emit`, `illuminate` and `radiance`
    /// agree on the pdfs of the same direction (1e-5 relative); emission positions of
    /// lights at infinity lie on the disc of radius R perpendicular to the direction at
    /// distance R upstream of the sphere's centre (1e-4 R); point-light illumination
    /// points at the light with direct_pdf_w = dist^2; delta and finite flags.
    #[test]
    fn point_directional_background_queries_agree() {
        let s = sphere();
        let r = s.radius;
        let point = Light::Point {
            position: Vec3::new(0.0, -0.5, 1.0),
            intensity: Rgb::splat(70.0 / (4.0 * PI)),
        };
        let sun_dir = Vec3::new(-1.0, 1.5, -1.0).normalize();
        let sun = Light::directional(Vec3::new(-1.0, 1.5, -1.0), Rgb::new(10.0, 4.0, 0.0));
        let sky = Rgb::new(135.0 / 255.0, 206.0 / 255.0, 250.0 / 255.0);
        let background = Light::Background { radiance: sky };
        assert!(point.is_delta() && point.is_finite());
        assert!(sun.is_delta() && !sun.is_finite());
        assert!(!background.is_delta() && !background.is_finite());
        let close = |a: f32, b: f32| assert!(rel_close(a, b, 1e-5), "{a} vs {b}");
        let on_disc = |p: Vec3, dir: Vec3| {
            let d = p - s.center;
            assert!(
                (d.dot(dir) + r).abs() < 1e-4 * r,
                "not at distance R upstream"
            );
            assert!(
                (d - d.dot(dir) * dir).length() <= r * (1.0 + 1e-4),
                "outside disc"
            );
        };
        let mut rng = Rng::new(25, 0, 0);
        for _ in 0..20_000 {
            let receiver = rng.next_vec3() * 2.0 - Vec3::ONE;
            let (ud, up) = (rng.next_vec2(), rng.next_vec2());

            let e = background.emit(&s, ud, up);
            assert_eq!(e.energy, sky);
            on_disc(e.position, e.dir);
            let ill = background.illuminate(&s, receiver, ud).unwrap();
            assert!((ill.dir_to_light + e.dir).length() < 1e-5);
            assert!(ill.distance.is_infinite());
            close(ill.direct_pdf_w, e.direct_pdf_a);
            close(ill.emission_pdf_w, e.emission_pdf_w);
            let hit = background
                .radiance(&s, Vec3::ZERO, Vec3::ZERO, ill.dir_to_light)
                .unwrap();
            assert_eq!(hit.radiance, sky);
            close(hit.direct_pdf_a, ill.direct_pdf_w);
            close(hit.emission_pdf_w, ill.emission_pdf_w);

            let e = sun.emit(&s, ud, up);
            assert!((e.dir - sun_dir).length() < 1e-6);
            on_disc(e.position, e.dir);
            let ill = sun.illuminate(&s, receiver, up).unwrap();
            assert!((ill.dir_to_light + sun_dir).length() < 1e-6);
            assert_eq!(ill.direct_pdf_w, 1.0);
            assert_eq!(e.direct_pdf_a, 1.0);
            close(ill.emission_pdf_w, e.emission_pdf_w);
            assert!(sun.radiance(&s, Vec3::ZERO, Vec3::ZERO, -sun_dir).is_none());

            let e = point.emit(&s, ud, up);
            assert_eq!(e.position, Vec3::new(0.0, -0.5, 1.0));
            assert!((e.dir.length() - 1.0).abs() < 1e-5);
            let ill = point.illuminate(&s, receiver, up).unwrap();
            let to = Vec3::new(0.0, -0.5, 1.0) - receiver;
            assert!((ill.dir_to_light * ill.distance - to).length() < 1e-5);
            close(ill.direct_pdf_w, to.length_squared());
            close(ill.emission_pdf_w, e.emission_pdf_w);
            assert!(point
                .radiance(&s, Vec3::ZERO, Vec3::ZERO, -ill.dir_to_light)
                .is_none());
        }
    }

    /// `power()`: an area light of radiance L and area A emits pi * L * A (mean channel),
    /// and for every light the power equals the emitted energy / emission pdf of any
    /// emit sample (a zero-variance estimator of the emitted flux for these lights;
    /// 1e-4 relative; area samples with cos < 1e-3 skipped, where emit clamps the cosine).
    #[test]
    fn power_matches_emission() {
        let s = sphere();
        let tri = tilted_tri();
        let area = area_light(&tri, Rgb::new(1.0, 2.0, 3.0));
        let expected = PI * 2.0 * tri_area(&tri);
        assert!(rel_close(area.power(&s), expected, 1e-5));
        let ceiling = area_light(&ceiling_tri(), Rgb::splat(L_CEILING));
        assert!(rel_close(ceiling.power(&s), PI * L_CEILING * 0.125, 1e-5));
        let lights = [
            area,
            ceiling,
            Light::Point {
                position: Vec3::new(0.0, -0.5, 1.0),
                intensity: Rgb::splat(70.0 / (4.0 * PI)),
            },
            Light::directional(Vec3::new(-1.0, 1.5, -1.0), Rgb::new(10.0, 4.0, 0.0)),
            Light::Background {
                radiance: Rgb::new(135.0 / 255.0, 206.0 / 255.0, 250.0 / 255.0),
            },
        ];
        let mut rng = Rng::new(26, 0, 0);
        for light in &lights {
            let power = light.power(&s);
            for _ in 0..2000 {
                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                if e.cos_at_light < 1e-3 {
                    continue;
                }
                let flux = e.energy / e.emission_pdf_w;
                let mean = (flux.x + flux.y + flux.z) / 3.0;
                assert!(rel_close(mean, power, 1e-4), "{light:?}: {mean} vs {power}");
            }
        }
    }
}
