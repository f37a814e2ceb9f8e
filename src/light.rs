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
    /// Spot light at `position` shining along `frame.z` with radiant `intensity` (W/sr)
    /// on its axis, Mitsuba's falloff ([`spot_falloff`]) and no light outside the cone
    /// of cosine `cos_cutoff`.
    Spot {
        position: Vec3,
        frame: Frame,
        intensity: Rgb,
        cos_cutoff: f32,
        cos_falloff_start: f32,
    },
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

/// A latitude-longitude environment map with its importance-sampling distribution.
///
/// Convention (Mitsuba 3's `envmap`): in the map's local frame (`frame`, Mitsuba's
/// `to_world` rotation) the direction `d` towards the environment has
/// `u = atan2(d.x, -d.z) / (2 pi)` (wrapped into [0, 1)), `v = acos(d.y) / pi`; pixel
/// `(floor(u W), floor(v H))`, row 0 at the top (+y). Lookup is nearest pixel, so
/// radiance is piecewise constant per pixel, and so is the sampling density in (u, v):
/// pixels are chosen in proportion to `(luminance + floor) * sin(theta_row_centre)`
/// (a marginal over rows, a conditional per row), then (u, v) uniformly inside the pixel;
/// the solid-angle pdf is `p(u, v) / (2 pi^2 sin theta)`.
#[derive(Clone)]
pub struct EnvMap {
    width: usize,
    height: usize,
    /// Radiance per pixel (already scaled), row-major, top row first.
    radiance: Vec<Rgb>,
    /// Local frame of the map: `to_local(world direction)` gives Mitsuba's local `d`.
    frame: Frame,
    /// Per-pixel probability (sums to 1).
    pixel_prob: Vec<f32>,
    /// Cumulative distribution over rows (`height` entries, last = 1).
    row_cdf: Vec<f32>,
    /// Cumulative distribution over the columns of each row (`height * width`).
    col_cdf: Vec<f32>,
    /// Integral of the mean channel over the sphere (W / m^2 / ... per unit projected
    /// area of the scene disc, divided by pi R^2 later).
    integral: f32,
}

impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "EnvMap {{ {}x{}, frame: {:?} }}",
            self.width, self.height, self.frame
        )
    }
}

/// Index of the first entry of the cumulative distribution `cdf` greater than `u`, and
/// `u` remapped into [0, 1) inside that entry.
fn sample_cdf(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len();
    let i = cdf.partition_point(|&c| c <= u).min(n - 1);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let w = cdf[i] - lo;
    let f = if w > 0.0 {
        ((u - lo) / w).clamp(0.0, 0.999_999)
    } else {
        0.5
    };
    (i, f)
}

impl EnvMap {
    /// An environment map from `radiance` (row-major, top row first, `width * height`
    /// pixels, multiplied by `scale`) whose local frame is `frame` (local x, y, z axes
    /// in world space; orthonormal). `None` when the size is zero or does not match.
    pub fn new(
        width: usize,
        height: usize,
        radiance: Vec<Rgb>,
        scale: f32,
        frame: Frame,
    ) -> Option<EnvMap> {
        if width == 0 || height == 0 || radiance.len() != width * height {
            return None;
        }
        let radiance: Vec<Rgb> = radiance
            .into_iter()
            .map(|c| {
                let c = c * scale;
                Rgb::new(
                    if c.x.is_finite() { c.x.max(0.0) } else { 0.0 },
                    if c.y.is_finite() { c.y.max(0.0) } else { 0.0 },
                    if c.z.is_finite() { c.z.max(0.0) } else { 0.0 },
                )
            })
            .collect();
        let lum: Vec<f64> = radiance
            .iter()
            .map(|&c| crate::math::luminance(c).max(0.0) as f64)
            .collect();
        let mean_lum = lum.iter().sum::<f64>() / lum.len() as f64;
        // The floor keeps every pixel sampleable (pixels with colour but ~zero luminance).
        let floor = if mean_lum > 0.0 { 1e-2 * mean_lum } else { 1.0 };
        let mut weights = vec![0.0f64; width * height];
        let mut integral = 0.0f64;
        let dphi = 2.0 * std::f64::consts::PI / width as f64;
        for r in 0..height {
            let t0 = std::f64::consts::PI * r as f64 / height as f64;
            let t1 = std::f64::consts::PI * (r + 1) as f64 / height as f64;
            let sin_c = (0.5 * (t0 + t1)).sin();
            let d_omega = dphi * (t0.cos() - t1.cos());
            for c in 0..width {
                let i = r * width + c;
                weights[i] = (lum[i] + floor) * sin_c;
                let l = radiance[i];
                integral += (l.x + l.y + l.z) as f64 / 3.0 * d_omega;
            }
        }
        let total: f64 = weights.iter().sum();
        let pixel_prob: Vec<f32> = weights.iter().map(|w| (w / total) as f32).collect();
        let mut row_cdf = Vec::with_capacity(height);
        let mut col_cdf = Vec::with_capacity(width * height);
        let mut acc_rows = 0.0f64;
        for r in 0..height {
            let row = &weights[r * width..(r + 1) * width];
            let row_sum: f64 = row.iter().sum();
            let mut acc = 0.0f64;
            for &w in row {
                acc += w;
                col_cdf.push((acc / row_sum) as f32);
            }
            *col_cdf.last_mut().unwrap() = 1.0;
            acc_rows += row_sum;
            row_cdf.push((acc_rows / total) as f32);
        }
        *row_cdf.last_mut().unwrap() = 1.0;
        Some(EnvMap {
            width,
            height,
            radiance,
            frame,
            pixel_prob,
            row_cdf,
            col_cdf,
            integral: integral as f32,
        })
    }

    /// A map of one constant radiance (`width x height` pixels, identity frame).
    pub fn constant(width: usize, height: usize, radiance: Rgb) -> EnvMap {
        EnvMap::new(
            width,
            height,
            vec![radiance; width * height],
            1.0,
            EnvMap::identity_frame(),
        )
        .expect("non-empty map")
    }

    /// The identity local frame (Mitsuba's default `to_world`).
    pub fn identity_frame() -> Frame {
        Frame {
            x: Vec3::X,
            y: Vec3::Y,
            z: Vec3::Z,
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixel (column, row) seen along the world direction `dir` (towards the
    /// environment), and `sin theta` of `dir` in the map's frame.
    pub fn pixel_of(&self, dir: Vec3) -> (usize, usize, f32) {
        let d = self.frame.to_local(dir).normalize();
        let mut u = d.x.atan2(-d.z) * (0.5 * crate::math::INV_PI);
        if u < 0.0 {
            u += 1.0;
        }
        let cos_t = d.y.clamp(-1.0, 1.0);
        let v = cos_t.acos() * crate::math::INV_PI;
        let c = ((u * self.width as f32) as usize).min(self.width - 1);
        let r = ((v * self.height as f32) as usize).min(self.height - 1);
        (c, r, (1.0 - cos_t * cos_t).max(0.0).sqrt())
    }

    /// Radiance arriving from the world direction `dir` (towards the environment).
    pub fn lookup(&self, dir: Vec3) -> Rgb {
        let (c, r, _) = self.pixel_of(dir);
        self.radiance[r * self.width + c]
    }

    /// Radiance and solid-angle pdf of [`EnvMap::sample`] for the direction `dir`.
    pub fn eval(&self, dir: Vec3) -> (Rgb, f32) {
        let (c, r, sin_t) = self.pixel_of(dir);
        let i = r * self.width + c;
        let pdf_uv = self.pixel_prob[i] * (self.width * self.height) as f32;
        let pdf = if sin_t > 0.0 {
            pdf_uv / (2.0 * crate::math::PI * crate::math::PI * sin_t)
        } else {
            0.0
        };
        (self.radiance[i], if pdf.is_finite() { pdf } else { 0.0 })
    }

    /// Solid-angle pdf of [`EnvMap::sample`] producing `dir`.
    pub fn pdf_w(&self, dir: Vec3) -> f32 {
        self.eval(dir).1
    }

    /// A world direction towards the environment, distributed as described on the type.
    pub fn sample(&self, u: Vec2) -> Vec3 {
        let (r, fy) = sample_cdf(&self.row_cdf, u.y);
        let (c, fx) = sample_cdf(&self.col_cdf[r * self.width..(r + 1) * self.width], u.x);
        let uu = (c as f32 + fx) / self.width as f32;
        let vv = (r as f32 + fy) / self.height as f32;
        let phi = 2.0 * crate::math::PI * uu;
        let theta = crate::math::PI * vv;
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        self.frame.to_world(Vec3::new(sp * st, ct, -cp * st))
    }

    /// Integral over the sphere of the mean channel of the radiance.
    pub fn integral(&self) -> f32 {
        self.integral
    }
}

/// Mitsuba's spot-light falloff: 1 inside the beam (`cos >= cos_falloff_start`), linear
/// in angle from 1 at the beam width to 0 at the cutoff angle, 0 outside.
pub fn spot_falloff(cos: f32, cos_cutoff: f32, cos_falloff_start: f32) -> f32 {
    if cos <= cos_cutoff {
        return 0.0;
    }
    if cos >= cos_falloff_start {
        return 1.0;
    }
    let cutoff = cos_cutoff.clamp(-1.0, 1.0).acos();
    let beam = cos_falloff_start.clamp(-1.0, 1.0).acos();
    let t = cos.clamp(-1.0, 1.0).acos();
    if cutoff - beam <= 0.0 {
        return 1.0;
    }
    ((cutoff - t) / (cutoff - beam)).clamp(0.0, 1.0)
}

/// Solid-angle pdf of directions uniform in a cone of cosine `cos_cutoff`.
#[inline]
pub fn cone_pdf_w(cos_cutoff: f32) -> f32 {
    1.0 / (2.0 * crate::math::PI * (1.0 - cos_cutoff))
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

    /// A spot light at `position` shining towards `direction`, with Mitsuba's
    /// `cutoff_angle` and `beam_width` (degrees).
    pub fn spot(
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        cutoff_deg: f32,
        beam_width_deg: f32,
    ) -> Light {
        let cutoff = cutoff_deg.to_radians().clamp(1e-4, crate::math::PI);
        let beam = beam_width_deg.to_radians().clamp(0.0, cutoff);
        Light::Spot {
            position,
            frame: Frame::from_z(direction.normalize()),
            intensity,
            cos_cutoff: cutoff.cos(),
            cos_falloff_start: beam.cos(),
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
            Light::Area { .. } | Light::Background { .. } | Light::EnvMap(_) => false,
            Light::Point { .. } | Light::Directional { .. } | Light::Spot { .. } => true,
        }
    }

    /// Finite lights have a position; lights at infinity are handled in solid-angle
    /// measure [tech. rep. 5.1].
    #[inline]
    pub fn is_finite(&self) -> bool {
        match self {
            Light::Area { .. } | Light::Point { .. } | Light::Spot { .. } => true,
            Light::Directional { .. } | Light::Background { .. } | Light::EnvMap(_) => false,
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
            Light::Spot {
                intensity,
                cos_cutoff,
                cos_falloff_start,
                ..
            } => {
                // 2 pi * integral of the falloff * sin(theta) d theta (closed form for the
                // linear ramp in angle).
                let c = cos_cutoff.clamp(-1.0, 1.0).acos() as f64;
                let b = cos_falloff_start.clamp(-1.0, 1.0).acos() as f64;
                let solid = if c - b > 1e-6 {
                    1.0 - (c.sin() - b.sin()) / (c - b)
                } else {
                    1.0 - c.cos()
                };
                mean(*intensity) * (2.0 * std::f64::consts::PI * solid) as f32
            }
            Light::EnvMap(map) => map.integral() * crate::math::PI * sphere.radius * sphere.radius,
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
                    dir_to_light: to_light * (1.0 / distance),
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
            Light::Spot {
                position,
                frame,
                intensity,
                cos_cutoff,
                cos_falloff_start,
            } => {
                let to_light = *position - receiver;
                let dist_sqr = to_light.length_squared();
                let distance = dist_sqr.sqrt();
                if distance == 0.0 || !distance.is_finite() {
                    return None;
                }
                let dir_to_light = to_light / distance;
                let falloff =
                    spot_falloff(frame.z.dot(-dir_to_light), *cos_cutoff, *cos_falloff_start);
                if !(falloff > 0.0) {
                    return None;
                }
                Some(Illumination {
                    radiance: *intensity * falloff,
                    dir_to_light,
                    distance,
                    direct_pdf_w: dist_sqr,
                    emission_pdf_w: cone_pdf_w(*cos_cutoff),
                    cos_at_light: 1.0,
                })
            }
            Light::EnvMap(map) => {
                let dir = map.sample(u);
                // pdf and radiance from the direction, exactly as `radiance` reports them
                let (radiance, pdf_w) = map.eval(dir);
                if !(pdf_w > 0.0) {
                    return None;
                }
                Some(Illumination {
                    radiance,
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
            Light::Spot {
                position,
                frame,
                intensity,
                cos_cutoff,
                cos_falloff_start,
            } => {
                // uniform in the cone
                let cos_t = 1.0 - u_dir.x * (1.0 - cos_cutoff);
                let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                let (sp, cp) = (2.0 * crate::math::PI * u_dir.y).sin_cos();
                let dir = frame.to_world(Vec3::new(cp * sin_t, sp * sin_t, cos_t));
                Emission {
                    energy: *intensity * spot_falloff(cos_t, *cos_cutoff, *cos_falloff_start),
                    position: *position,
                    dir,
                    emission_pdf_w: cone_pdf_w(*cos_cutoff),
                    direct_pdf_a: 1.0,
                    cos_at_light: 1.0,
                }
            }
            Light::EnvMap(map) => {
                let d = map.sample(u_dir);
                let (radiance, pdf_w) = map.eval(d);
                let dir = -d;
                let xy = concentric_disc(u_pos);
                let f = Frame::from_z(dir);
                let position = sphere.center + (-dir + f.x * xy.x + f.y * xy.y) * sphere.radius;
                Emission {
                    energy: radiance,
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
            Light::EnvMap(map) => {
                let (radiance, pdf_w) = map.eval(ray_dir);
                Some(HitRadiance {
                    radiance,
                    direct_pdf_a: pdf_w,
                    emission_pdf_w: pdf_w * concentric_disc_pdf_a() * sphere.inv_radius_sqr(),
                })
            }
            Light::Point { .. } | Light::Directional { .. } | Light::Spot { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{intersect_triangle, Ray};
    use crate::math::rng::Rng;
    use crate::math::PI;

    const L_CEILING: f32 = 25.033_298;

    fn sphere() -> SceneSphere {
        SceneSphere {
            center: Vec3::new(0.01, 0.02, 0.0),
            radius: 1.8,
        }
    }

    /// The spec's ceiling light triangle (l0, l5, l4); it emits downwards.
    fn ceiling_tri() -> [Vec3; 3] {
        [
            Vec3::new(-0.25, 0.25, 1.26002),
            Vec3::new(0.25, -0.25, 1.26002),
            Vec3::new(-0.25, -0.25, 1.26002),
        ]
    }

    /// A tilted triangle with a generic normal (about (0.02, -0.66, 0.82)).
    fn tilted_tri() -> [Vec3; 3] {
        [
            Vec3::new(0.2, -0.3, 0.5),
            Vec3::new(1.1, 0.1, 0.8),
            Vec3::new(0.4, 0.7, 1.3),
        ]
    }

    fn area_light(t: &[Vec3; 3], radiance: Rgb) -> Light {
        Light::area(t[0], t[1], t[2], radiance)
    }

    fn tri_area(t: &[Vec3; 3]) -> f32 {
        0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
    }

    fn tri_normal(t: &[Vec3; 3]) -> Vec3 {
        (t[1] - t[0]).cross(t[2] - t[0]).normalize()
    }

    /// Receivers on the emitting side of a triangle: near, far, off axis.
    fn receivers(t: &[Vec3; 3]) -> [Vec3; 3] {
        let c = (t[0] + t[1] + t[2]) / 3.0;
        let n = tri_normal(t);
        let side = (t[1] - t[0]).normalize();
        [
            c + n * 0.15,
            c + n * 1.2 + side * 0.3,
            c + n * 0.5 - side * 0.9,
        ]
    }

    /// The `u` for which `uniform_triangle(u)` gives barycentrics (b1, b2) (the weights
    /// of e1 and e2).
    fn inverse_uniform_triangle(b1: f32, b2: f32) -> Vec2 {
        let t = 1.0 - b1;
        Vec2::new(t * t, if t > 0.0 { (b2 / t).min(1.0) } else { 0.0 })
    }

    /// Barycentrics (weights of e1 = b - a, e2 = c - a) of a point in the triangle's plane.
    fn barycentrics(t: &[Vec3; 3], x: Vec3) -> (f32, f32) {
        let (e1, e2, d) = (t[1] - t[0], t[2] - t[0], x - t[0]);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d1, d2) = (d.dot(e1), d.dot(e2));
        let den = d11 * d22 - d12 * d12;
        let b1 = ((d22 * d1 - d12 * d2) / den).clamp(0.0, 1.0);
        let b2 = ((d11 * d2 - d12 * d1) / den).clamp(0.0, 1.0 - b1);
        (b1, b2)
    }

    /// Solid angle of a triangle seen from `r` (Van Oosterom and Strackee), in f64.
    fn solid_angle(t: &[Vec3; 3], r: Vec3) -> f64 {
        let v = |p: Vec3| {
            let d = p - r;
            [d.x as f64, d.y as f64, d.z as f64]
        };
        let (a, b, c) = (v(t[0]), v(t[1]), v(t[2]));
        let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let cross = |x: [f64; 3], y: [f64; 3]| {
            [
                x[1] * y[2] - x[2] * y[1],
                x[2] * y[0] - x[0] * y[2],
                x[0] * y[1] - x[1] * y[0],
            ]
        };
        let len = |x: [f64; 3]| dot(x, x).sqrt();
        let num = dot(a, cross(b, c)).abs();
        let den =
            len(a) * len(b) * len(c) + dot(a, b) * len(c) + dot(a, c) * len(b) + dot(b, c) * len(a);
        2.0 * num.atan2(den)
    }

    /// Mean and standard error of a sample.
    fn mean_and_sigma(values: &[f64]) -> (f64, f64) {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
        (mean, (var / n).sqrt())
    }

    fn rel_close(a: f32, b: f32, rel: f32) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    /// Area light: the emission pdf reported by `illuminate` and by `radiance` integrates
    /// to 1 over (triangle x sphere of directions). Positions are drawn uniformly on the
    /// triangle and directions uniformly on the sphere, independently of the light's own
    /// sampling; `illuminate` is driven to the drawn position by inverting
    /// `uniform_triangle`, from a receiver 0.75 along the drawn direction. The estimator
    /// pdf * A * 4 pi has mean 1; tolerance 5 standard errors (sample variance, 200k).
    /// Both queries must agree (1e-4 relative) and see no emission from the back side.
    #[test]
    fn area_emission_pdf_integrates_to_one() {
        let s = sphere();
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, Rgb::splat(L_CEILING));
            let n = tri_normal(tri);
            let scale = (tri_area(tri) * 4.0 * PI) as f64;
            let mut rng = Rng::new(21, ti as u64, 0);
            let count = 200_000;
            let mut values = Vec::with_capacity(count);
            for _ in 0..count {
                let (mut b1, mut b2) = (rng.next_f32(), rng.next_f32());
                if b1 + b2 > 1.0 {
                    (b1, b2) = (1.0 - b1, 1.0 - b2);
                }
                let x = tri[0] + (tri[1] - tri[0]) * b1 + (tri[2] - tri[0]) * b2;
                let w = uniform_sphere(rng.next_vec2()).0;
                let receiver = x + w * 0.75;
                let ill = light.illuminate(&s, receiver, inverse_uniform_triangle(b1, b2));
                let hit = light.radiance(&s, -w);
                let cos = n.dot(w);
                let value = match (ill, hit) {
                    (Some(ill), Some(hit)) => {
                        let back = receiver + ill.dir_to_light * ill.distance;
                        assert!(
                            (back - x).length() < 1e-4,
                            "illuminate chose {back}, not {x}"
                        );
                        // Both are inv_area * cos / pi; the cosines differ by the f32
                        // error of the reconstructed direction (~1e-6 absolute).
                        let (a, b) = (ill.emission_pdf_w, hit.emission_pdf_w);
                        assert!((a - b).abs() <= 1e-4 * a.max(b) + 1e-5, "{a} vs {b}");
                        ill.emission_pdf_w as f64 * scale
                    }
                    (None, None) => {
                        assert!(cos <= 1e-4, "no emission at cos {cos}");
                        0.0
                    }
                    _ => {
                        assert!(
                            cos.abs() < 1e-4,
                            "illuminate/radiance disagree at cos {cos}"
                        );
                        0.0
                    }
                };
                values.push(value);
            }
            let (mean, sigma) = mean_and_sigma(&values);
            assert!(
                (mean - 1.0).abs() <= 5.0 * sigma,
                "integral {mean} +- {sigma}"
            );
        }
    }

    /// Area light: `illuminate`'s direct_pdf_w integrates to 1 over the solid angle the
    /// triangle subtends from a receiver. Directions are drawn uniformly in a cone around
    /// the triangle (it contains the triangle: a cone is convex and holds the vertices),
    /// ray-cast against the triangle with `intersect_triangle`; `illuminate` is driven to
    /// the hit point and its pdf divided by the cone pdf. Conversely the mean of
    /// 1 / direct_pdf_w over `illuminate`'s own samples is the triangle's solid angle
    /// (Van Oosterom-Strackee). Tolerances: 5 standard errors, 100k samples each.
    #[test]
    fn area_direct_pdf_integrates_to_one() {
        let s = sphere();
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, Rgb::splat(L_CEILING));
            for (ri, r) in receivers(tri).into_iter().enumerate() {
                let mut rng = Rng::new(22, ti as u64, ri as u64);
                let centroid = (tri[0] + tri[1] + tri[2]) / 3.0;
                let axis = (centroid - r).normalize();
                let cos_max = tri
                    .iter()
                    .map(|&v| axis.dot((v - r).normalize()))
                    .fold(1.0f32, f32::min)
                    - 1e-4;
                assert!(cos_max > 0.0);
                let cone = Frame::from_z(axis);
                let pdf_cone = 1.0 / (2.0 * std::f64::consts::PI * (1.0 - cos_max as f64));
                let count = 100_000;
                let mut values = Vec::with_capacity(count);
                let mut hits = 0;
                for _ in 0..count {
                    let u = rng.next_vec2();
                    let z = 1.0 - u.y * (1.0 - cos_max);
                    let sr = (1.0 - z * z).max(0.0).sqrt();
                    let phi = 2.0 * PI * u.x;
                    let w = cone
                        .to_world(Vec3::new(sr * phi.cos(), sr * phi.sin(), z))
                        .normalize();
                    let Some(t) = intersect_triangle(&Ray::new(r, w), tri[0], tri[1], tri[2], 1e9)
                    else {
                        values.push(0.0);
                        continue;
                    };
                    hits += 1;
                    let (b1, b2) = barycentrics(tri, r + w * t);
                    let ill = light
                        .illuminate(&s, r, inverse_uniform_triangle(b1, b2))
                        .expect("front side");
                    assert!((ill.dir_to_light - w).length() < 1e-3);
                    assert!((ill.distance - t).abs() < 1e-3 * t);
                    values.push(ill.direct_pdf_w as f64 / pdf_cone);
                }
                assert!(hits > count / 10);
                let (mean, sigma) = mean_and_sigma(&values);
                assert!(
                    (mean - 1.0).abs() <= 5.0 * sigma,
                    "receiver {r}: integral {mean} +- {sigma}"
                );
                let inv: Vec<f64> = (0..count)
                    .map(|_| {
                        let ill = light.illuminate(&s, r, rng.next_vec2()).unwrap();
                        1.0 / ill.direct_pdf_w as f64
                    })
                    .collect();
                let (mean, sigma) = mean_and_sigma(&inv);
                let omega = solid_angle(tri, r);
                assert!(
                    (mean - omega).abs() <= 5.0 * sigma,
                    "receiver {r}: E[1/pdf] {mean} +- {sigma}, solid angle {omega}"
                );
            }
        }
    }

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
            let hit = background.radiance(&s, ill.dir_to_light).unwrap();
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

    /// Area light: `emit` samples what its pdf (cos / pi per unit area) claims: positions
    /// uniform on the triangle (mean barycentrics 1/3, variance 1/18), directions cosine
    /// weighted around the normal (mean cosine 2/3, variance 1/18; tangential components
    /// mean 0, variance 1/4). 100k samples, each mean within 5 standard errors.
    #[test]
    fn area_emit_distribution() {
        let s = sphere();
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, Rgb::ONE);
            let frame = Frame::from_z(tri_normal(tri));
            let mut rng = Rng::new(27, ti as u64, 0);
            let n = 100_000;
            let mut sums = [0.0f64; 5];
            for _ in 0..n {
                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                let (b1, b2) = barycentrics(tri, e.position);
                let local = frame.to_local(e.dir);
                for (acc, v) in sums.iter_mut().zip([b1, b2, local.z, local.x, local.y]) {
                    *acc += v as f64;
                }
            }
            let expect = [1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0, 0.0, 0.0];
            let var = [1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 0.25, 0.25];
            for k in 0..5 {
                let mean = sums[k] / n as f64;
                let tol = 5.0 * (var[k] / n as f64).sqrt();
                assert!(
                    (mean - expect[k]).abs() < tol,
                    "moment {k}: {mean} vs {}",
                    expect[k]
                );
            }
        }
    }

    /// Area light: for the same point and direction, `emit`, `illuminate` (from a receiver
    /// on the emitted ray) and `radiance` (a ray from that receiver hitting the light)
    /// agree: same point and cosine, illuminate's direct_pdf_w == direct_pdf_a * dist^2 /
    /// cos for both emit's and radiance's area pdf, equal emission pdfs, radiance L
    /// everywhere and energy == L * cos at the light (1e-4 relative; samples with cos <
    /// 0.02 skipped, where f32 reconstruction of the cosine loses that accuracy). The ray
    /// from the receiver hits the triangle at that distance. Back-side queries give None.
    #[test]
    fn area_queries_agree() {
        let s = sphere();
        let radiance = Rgb::new(1.0, 2.0, 3.0);
        for (ti, tri) in [ceiling_tri(), tilted_tri()].iter().enumerate() {
            let light = area_light(tri, radiance);
            assert!(!light.is_delta() && light.is_finite());
            let n = tri_normal(tri);
            let mut rng = Rng::new(24, ti as u64, 0);
            for _ in 0..20_000 {
                let (ud, up) = (rng.next_vec2(), rng.next_vec2());
                let e = light.emit(&s, ud, up);
                assert!((e.dir.dot(n) - e.cos_at_light).abs() < 1e-5);
                assert!(rel_close(e.direct_pdf_a, 1.0 / tri_area(tri), 1e-5));
                assert!((e.energy - radiance * e.cos_at_light).abs().max_element() < 1e-5);
                if e.cos_at_light < 0.02 {
                    continue;
                }
                let dist = 0.1 + 2.0 * rng.next_f32();
                let receiver = e.position + e.dir * dist;
                let ill = light.illuminate(&s, receiver, up).expect("front side");
                assert!((ill.dir_to_light + e.dir).length() < 1e-4);
                assert!((ill.distance - dist).abs() < 1e-4 * dist);
                assert!(rel_close(ill.cos_at_light, e.cos_at_light, 1e-4));
                assert!(rel_close(ill.emission_pdf_w, e.emission_pdf_w, 1e-4));
                let from_a = e.direct_pdf_a * dist * dist / e.cos_at_light;
                assert!(rel_close(ill.direct_pdf_w, from_a, 1e-4));
                assert_eq!(ill.radiance, radiance);
                let hit = light.radiance(&s, ill.dir_to_light).expect("front side");
                assert_eq!(hit.radiance, radiance);
                let from_hit = hit.direct_pdf_a * ill.distance * ill.distance / ill.cos_at_light;
                assert!(rel_close(ill.direct_pdf_w, from_hit, 1e-4));
                assert!(rel_close(hit.emission_pdf_w, ill.emission_pdf_w, 1e-4));
                let t = intersect_triangle(
                    &Ray::new(receiver, ill.dir_to_light),
                    tri[0],
                    tri[1],
                    tri[2],
                    1e9,
                );
                if let Some(t) = t {
                    assert!((t - dist).abs() < 1e-3 * dist);
                }
                // The same point seen from behind the light.
                let behind = e.position - e.dir * dist;
                assert!(light.illuminate(&s, behind, up).is_none());
                assert!(light.radiance(&s, -ill.dir_to_light).is_none());
            }
        }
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
            let hit = background.radiance(&s, ill.dir_to_light).unwrap();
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
            assert!(sun.radiance(&s, -sun_dir).is_none());

            let e = point.emit(&s, ud, up);
            assert_eq!(e.position, Vec3::new(0.0, -0.5, 1.0));
            assert!((e.dir.length() - 1.0).abs() < 1e-5);
            let ill = point.illuminate(&s, receiver, up).unwrap();
            let to = Vec3::new(0.0, -0.5, 1.0) - receiver;
            assert!((ill.dir_to_light * ill.distance - to).length() < 1e-5);
            close(ill.direct_pdf_w, to.length_squared());
            close(ill.emission_pdf_w, e.emission_pdf_w);
            assert!(point.radiance(&s, -ill.dir_to_light).is_none());
        }
    }

    fn test_spot() -> Light {
        Light::spot(
            Vec3::new(0.1, -0.2, 1.0),
            Vec3::new(0.2, 0.1, -1.0),
            Rgb::new(3.0, 2.0, 1.0),
            30.0,
            15.0,
        )
    }

    /// Spot: falloff 1 on the axis and inside the beam, 1/2 half way (in angle) between
    /// beam width and cutoff, 0 at and beyond the cutoff; Mitsuba's default beam width is
    /// 3/4 of the cutoff (in the Mitsuba test). The emission pdf integrates to 1 over the
    /// cone (uniform directions on the sphere, 5 sigma), emitted directions stay in the
    /// cone with mean cosine (1 + cos_cutoff) / 2, illuminate from a receiver on an emitted
    /// ray reports the same emission pdf, radiance intensity * falloff and dist^2; the
    /// power equals the Monte Carlo flux of emit samples (5 sigma).
    #[test]
    fn spot_light() {
        let s = sphere();
        let light = test_spot();
        let Light::Spot {
            position,
            frame,
            intensity,
            cos_cutoff,
            cos_falloff_start,
        } = light.clone()
        else {
            unreachable!()
        };
        assert!(light.is_delta() && light.is_finite());
        let (c, b) = (30f32.to_radians(), 15f32.to_radians());
        assert!(rel_close(cos_cutoff, c.cos(), 1e-6));
        assert_eq!(spot_falloff(1.0, cos_cutoff, cos_falloff_start), 1.0);
        assert_eq!(
            spot_falloff((0.9 * b).cos(), cos_cutoff, cos_falloff_start),
            1.0
        );
        let half = spot_falloff((0.5 * (b + c)).cos(), cos_cutoff, cos_falloff_start);
        assert!((half - 0.5).abs() < 1e-3, "{half}");
        assert_eq!(spot_falloff(c.cos(), cos_cutoff, cos_falloff_start), 0.0);
        assert_eq!(
            spot_falloff((1.1 * c).cos(), cos_cutoff, cos_falloff_start),
            0.0
        );
        let mut rng = Rng::new(31, 0, 0);
        let n = 200_000;
        // emission pdf over the sphere: pdf inside the cone, 0 outside
        let values: Vec<f64> = (0..n)
            .map(|_| {
                let (d, pdf) = uniform_sphere(rng.next_vec2());
                let inside = frame.z.dot(d) > cos_cutoff;
                if inside {
                    cone_pdf_w(cos_cutoff) as f64 / pdf as f64
                } else {
                    0.0
                }
            })
            .collect();
        let (mean, sigma) = mean_and_sigma(&values);
        assert!((mean - 1.0).abs() < 5.0 * sigma, "{mean} +- {sigma}");
        let mut sum_cos = 0.0f64;
        let mut flux = Vec::with_capacity(n);
        for _ in 0..n {
            let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
            let cos = frame.z.dot(e.dir);
            assert!(cos >= cos_cutoff - 1e-5);
            assert_eq!(e.position, position);
            sum_cos += cos as f64;
            let f = e.energy / e.emission_pdf_w;
            flux.push(((f.x + f.y + f.z) / 3.0) as f64);
            if cos > cos_cutoff + 1e-3 {
                let dist = 0.2 + rng.next_f32();
                let receiver = e.position + e.dir * dist;
                let ill = light.illuminate(&s, receiver, rng.next_vec2()).unwrap();
                assert!((ill.dir_to_light + e.dir).length() < 1e-4);
                assert!(rel_close(ill.direct_pdf_w, dist * dist, 1e-4));
                assert!(rel_close(ill.emission_pdf_w, e.emission_pdf_w, 1e-6));
                assert!((ill.radiance - e.energy).abs().max_element() < 1e-3 * intensity.x);
                assert!(light.radiance(&s, -ill.dir_to_light).is_none());
            }
        }
        let mean_cos = sum_cos / n as f64;
        let expect = (1.0 + cos_cutoff as f64) / 2.0;
        let var = (1.0 - cos_cutoff as f64).powi(2) / 12.0;
        assert!((mean_cos - expect).abs() < 5.0 * (var / n as f64).sqrt());
        let (mean, sigma) = mean_and_sigma(&flux);
        let power = light.power(&s) as f64;
        assert!(
            (mean - power).abs() < 5.0 * sigma + 1e-5 * power,
            "{mean} vs {power}"
        );
        // behind the spot: no light
        assert!(light
            .illuminate(&s, position + frame.z * -0.5, Vec2::ZERO)
            .is_none());
        assert!(light
            .illuminate(&s, position + frame.z * 0.5, Vec2::ZERO)
            .is_some());
    }

    /// A 16 x 8 map: dim gradient with one bright pixel (column 11, row 2), rotated.
    fn test_envmap() -> (EnvMap, Frame) {
        let (w, h) = (16, 8);
        let px: Vec<Rgb> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if (x, y) == (11, 2) {
                    Rgb::new(400.0, 300.0, 200.0)
                } else {
                    Rgb::new(0.1 + 0.05 * x as f32, 0.2, 0.05 * y as f32)
                }
            })
            .collect();
        let frame = Frame::from_z(Vec3::new(0.3, -0.4, 1.0).normalize());
        (EnvMap::new(w, h, px.clone(), 2.0, frame).unwrap(), frame)
    }

    /// Envmap: the direction pdf integrates to 1 over the sphere (uniform directions, 5
    /// sigma); the probability that a sample falls in the bright pixel matches the pdf
    /// integrated over it (5 sigma); the radiance at the centre of each pixel's direction
    /// is that pixel's value (Mitsuba's u = atan2(x, -z) / 2 pi, v = acos(y) / pi); emit,
    /// illuminate and radiance report the same pdfs; the map's +y axis (local) is row 0.
    #[test]
    fn envmap_light() {
        let s = sphere();
        let (map, frame) = test_envmap();
        let light = Light::EnvMap(std::sync::Arc::new(map.clone()));
        assert!(!light.is_delta() && !light.is_finite());
        let mut rng = Rng::new(32, 0, 0);
        let n = 400_000;
        let values: Vec<f64> = (0..n)
            .map(|_| {
                let (d, pdf) = uniform_sphere(rng.next_vec2());
                map.pdf_w(d) as f64 / pdf as f64
            })
            .collect();
        let (mean, sigma) = mean_and_sigma(&values);
        assert!(
            (mean - 1.0).abs() < 5.0 * sigma,
            "integral {mean} +- {sigma}"
        );
        // probability mass of the bright pixel, from the pdf (uniform estimator) and
        // from the sampler
        let bright = |d: Vec3| {
            let (c, r, _) = map.pixel_of(d);
            (c, r) == (11, 2)
        };
        let mass: Vec<f64> = (0..n)
            .map(|_| {
                let (d, pdf) = uniform_sphere(rng.next_vec2());
                if bright(d) {
                    map.pdf_w(d) as f64 / pdf as f64
                } else {
                    0.0
                }
            })
            .collect();
        let (p_bright, sigma_b) = mean_and_sigma(&mass);
        let hits = (0..n)
            .filter(|_| bright(map.sample(rng.next_vec2())))
            .count() as f64;
        let freq = hits / n as f64;
        let sigma_f = (freq * (1.0 - freq) / n as f64).sqrt();
        assert!(p_bright > 0.3, "bright pixel mass {p_bright}");
        assert!(
            (freq - p_bright).abs() < 5.0 * (sigma_f * sigma_f + sigma_b * sigma_b).sqrt(),
            "sampled {freq} vs pdf {p_bright}"
        );
        // radiance at pixel centres, with Mitsuba's mapping
        for r in 0..8 {
            for c in 0..16 {
                let phi = 2.0 * PI * (c as f32 + 0.5) / 16.0;
                let theta = PI * (r as f32 + 0.5) / 8.0;
                let local = Vec3::new(
                    phi.sin() * theta.sin(),
                    theta.cos(),
                    -phi.cos() * theta.sin(),
                );
                let d = frame.to_world(local);
                let expect = if (c, r) == (11, 2) {
                    Rgb::new(800.0, 600.0, 400.0)
                } else {
                    Rgb::new(0.1 + 0.05 * c as f32, 0.2, 0.05 * r as f32) * 2.0
                };
                let hit = light.radiance(&s, d).unwrap();
                assert!(
                    (hit.radiance - expect).abs().max_element() < 1e-5,
                    "{c} {r}"
                );
            }
        }
        // local -z is u = 0 (column 0 edge / last column), local +x is u = 1/4
        assert_eq!(map.pixel_of(frame.to_world(Vec3::new(1.0, 0.01, 0.0))).0, 4);
        assert_eq!(
            map.pixel_of(frame.to_world(Vec3::new(0.0, 0.999, 0.01))).1,
            0
        );
        let close = |a: f32, b: f32| assert!(rel_close(a, b, 1e-5), "{a} vs {b}");
        for _ in 0..20_000 {
            let receiver = rng.next_vec3() * 2.0 - Vec3::ONE;
            let (ud, up) = (rng.next_vec2(), rng.next_vec2());
            let e = light.emit(&s, ud, up);
            let ill = light.illuminate(&s, receiver, ud).unwrap();
            assert!((ill.dir_to_light + e.dir).length() < 1e-5);
            assert!(ill.distance.is_infinite());
            close(ill.direct_pdf_w, e.direct_pdf_a);
            close(ill.emission_pdf_w, e.emission_pdf_w);
            assert_eq!(ill.radiance, e.energy);
            let hit = light.radiance(&s, ill.dir_to_light).unwrap();
            assert_eq!(hit.radiance, ill.radiance);
            assert_eq!(hit.radiance, map.lookup(ill.dir_to_light));
            close(hit.direct_pdf_a, ill.direct_pdf_w);
            close(hit.emission_pdf_w, ill.emission_pdf_w);
            close(
                e.emission_pdf_w,
                e.direct_pdf_a * concentric_disc_pdf_a() * s.inv_radius_sqr(),
            );
            let d = e.position - s.center;
            assert!((d.dot(e.dir) + s.radius).abs() < 1e-4 * s.radius);
        }
        // power = pi R^2 * integral of the mean radiance = E[energy / pdf] (5 sigma)
        let flux: Vec<f64> = (0..n / 4)
            .map(|_| {
                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                if !(e.emission_pdf_w > 0.0) {
                    return 0.0; // the pole (sin theta = 0): the renderer skips it
                }
                let f = e.energy / e.emission_pdf_w;
                ((f.x + f.y + f.z) / 3.0) as f64
            })
            .collect();
        let (mean, sigma) = mean_and_sigma(&flux);
        let power = light.power(&s) as f64;
        assert!(
            (mean - power).abs() < 5.0 * sigma + 1e-4 * power,
            "{mean} vs {power}"
        );
    }

    /// A constant envmap is the constant background: same radiance and the same pdfs
    /// and power, and every direction has a positive pdf.
    #[test]
    fn constant_envmap_matches_background() {
        let s = sphere();
        let c = Rgb::new(0.5, 0.8, 1.0);
        let light = Light::EnvMap(std::sync::Arc::new(EnvMap::constant(8, 4, c)));
        let bg = Light::Background { radiance: c };
        assert!(rel_close(light.power(&s), bg.power(&s), 1e-4));
        let mut rng = Rng::new(33, 0, 0);
        for _ in 0..1000 {
            let (d, _) = uniform_sphere(rng.next_vec2());
            let h = light.radiance(&s, d).unwrap();
            assert_eq!(h.radiance, c);
            assert!(h.direct_pdf_a > 0.0);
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
