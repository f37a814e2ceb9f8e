//! Lights at infinity that surround the scene: the constant background and the
//! image-based environment map ([`EnvMap`]), both sampled by direction, plus what every
//! light at infinity shares (the emission disc of the scene's bounding-sphere radius).

use super::{Emission, HitRadiance, Illumination, SceneSphere};
use crate::math::sampling::{
    concentric_disc, concentric_disc_pdf_a, uniform_sphere, uniform_sphere_pdf_w,
};
use crate::math::{Frame, Rgb, Vec2, Vec3};

/// The point of the disc of radius R perpendicular to `frame.z`, at distance R upstream
/// of the scene sphere's centre, that the concentric map takes `u_pos` to: where a light
/// sub-path from a light at infinity travelling along `frame.z` starts.
#[inline]
pub(super) fn disc_point(sphere: &SceneSphere, frame: &Frame, u_pos: Vec2) -> Vec3 {
    let xy = concentric_disc(u_pos);
    sphere.center + (-frame.z + frame.x * xy.x + frame.y * xy.y) * sphere.radius
}

/// Emission pdf of a light at infinity: the direction's solid-angle pdf `pdf_w` times
/// the uniform density on the disc.
#[inline]
fn emission_pdf_w(sphere: &SceneSphere, pdf_w: f32) -> f32 {
    pdf_w * concentric_disc_pdf_a() * sphere.inv_radius_sqr()
}

/// Next event estimation result for the direction `dir` towards the environment,
/// chosen with solid-angle pdf `pdf_w`.
#[inline]
fn illumination(sphere: &SceneSphere, radiance: Rgb, dir: Vec3, pdf_w: f32) -> Illumination {
    Illumination {
        radiance,
        dir_to_light: dir,
        distance: f32::INFINITY,
        direct_pdf_w: pdf_w,
        emission_pdf_w: emission_pdf_w(sphere, pdf_w),
        cos_at_light: 1.0,
    }
}

/// A light sub-path coming from the direction `d` towards the environment (chosen with
/// solid-angle pdf `pdf_w`): it travels along `-d` from a point of the disc.
#[inline]
fn emission(sphere: &SceneSphere, energy: Rgb, d: Vec3, pdf_w: f32, u_pos: Vec2) -> Emission {
    let dir = -d;
    Emission {
        energy,
        position: disc_point(sphere, &Frame::from_z(dir), u_pos),
        dir,
        emission_pdf_w: emission_pdf_w(sphere, pdf_w),
        direct_pdf_a: pdf_w,
        cos_at_light: 1.0,
    }
}

/// What an escaping ray receives, with the pdfs of the direction it left along.
#[inline]
fn hit(sphere: &SceneSphere, radiance: Rgb, pdf_w: f32) -> HitRadiance {
    HitRadiance {
        radiance,
        direct_pdf_a: pdf_w,
        emission_pdf_w: emission_pdf_w(sphere, pdf_w),
    }
}

/// Next event estimation of the constant background: a uniform direction.
#[inline]
pub(super) fn illuminate_background(sphere: &SceneSphere, radiance: Rgb, u: Vec2) -> Illumination {
    let (dir, pdf_w) = uniform_sphere(u);
    illumination(sphere, radiance, dir, pdf_w)
}

/// A light sub-path from the constant background: uniform direction, uniform disc point.
#[inline]
pub(super) fn emit_background(
    sphere: &SceneSphere,
    radiance: Rgb,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let (d, pdf_w) = uniform_sphere(u_dir);
    emission(sphere, radiance, d, pdf_w, u_pos)
}

/// What an escaping ray receives from the constant background.
#[inline]
pub(super) fn radiance_background(sphere: &SceneSphere, radiance: Rgb) -> HitRadiance {
    hit(sphere, radiance, uniform_sphere_pdf_w())
}

/// Next event estimation of the environment map: a direction from its distribution;
/// `None` where its pdf is zero (the poles).
#[inline]
pub(super) fn illuminate_envmap(
    sphere: &SceneSphere,
    map: &EnvMap,
    u: Vec2,
) -> Option<Illumination> {
    let dir = map.sample(u);
    // pdf and radiance from the direction, exactly as `radiance` reports them
    let (radiance, pdf_w) = map.eval(dir);
    if pdf_w.is_nan() || pdf_w <= 0.0 {
        return None;
    }
    Some(illumination(sphere, radiance, dir, pdf_w))
}

/// A light sub-path from the environment map: a direction from its distribution, a
/// uniform disc point.
#[inline]
pub(super) fn emit_envmap(
    sphere: &SceneSphere,
    map: &EnvMap,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let d = map.sample(u_dir);
    let (radiance, pdf_w) = map.eval(d);
    emission(sphere, radiance, d, pdf_w, u_pos)
}

/// What an escaping ray along `ray_dir` receives from the environment map.
#[inline]
pub(super) fn radiance_envmap(sphere: &SceneSphere, map: &EnvMap, ray_dir: Vec3) -> HitRadiance {
    let (radiance, pdf_w) = map.eval(ray_dir);
    hit(sphere, radiance, pdf_w)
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

#[cfg(test)]
mod tests {
    use super::super::testing::{mean_and_sigma, rel_close, sphere};
    use super::super::Light;
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::PI;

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
                let hit = light.radiance(&s, Vec3::ZERO, Vec3::ZERO, d).unwrap();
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
            let hit = light
                .radiance(&s, Vec3::ZERO, Vec3::ZERO, ill.dir_to_light)
                .unwrap();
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
                if e.emission_pdf_w.is_nan() || e.emission_pdf_w <= 0.0 {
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
            let h = light.radiance(&s, Vec3::ZERO, Vec3::ZERO, d).unwrap();
            assert_eq!(h.radiance, c);
            assert!(h.direct_pdf_a > 0.0);
        }
    }
}
