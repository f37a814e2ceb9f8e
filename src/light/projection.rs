//! Lights that project a texture from a point, with Mitsuba 3's semantics:
//!
//! - [`SpotTexture`]: a spot light's `texture`. The spot's intensity in the local
//!   direction `d` (unit, `d.z` along the axis) is multiplied by the texture at
//!   `uv = (1/2 + d.x / (2 d.z tan(cutoff)), 1/2 + d.y / (2 d.z tan(cutoff)))`, the
//!   spot's local frame being its `to_world`'s. Light sub-paths keep the spot's uniform
//!   cone sampling; only the power (for light selection) takes the texture's integral.
//! - [`Projector`]: Mitsuba's `projector`: the `irradiance` texture seen through a
//!   pinhole of horizontal field of view `fov` looking along the local +z. A direction
//!   `d` with `d.z > 0` maps to `uv = (1/2 - d.x / (2 d.z tan_x), 1/2 - d.y / (2 d.z
//!   tan_y))` (`tan_x = tan(fov / 2)`, `tan_y = tan_x * height / width`; none outside
//!   [0, 1]^2), and the radiant intensity there is `scale * pi * texture(uv) / d.z^3`:
//!   the irradiance on the plane z = 1 in front of it is `scale * pi * texture(uv)`.
//!   Light sub-paths sample a texel cell in proportion to the texture (a [`Cells`]
//!   distribution, one cell per texel, weights the texel's mean channel plus a defensive
//!   1 % of the mean) and a uniform point in it, then map it to a direction: the
//!   solid-angle pdf is exactly `pmf(cell) * width * height / (4 tan_x tan_y d.z^3)`.
//!   The distribution holds one f32 per texel of the irradiance image.

use std::sync::Arc;

use super::cells::Cells;
use super::{spot_falloff, Emission, Illumination};
use crate::math::{Frame, Rgb, Vec2, Vec3, PI};
use crate::texture::Texture;

/// Mean of the three channels.
#[inline]
fn mean(c: Rgb) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

/// A spot light's projected texture.
#[derive(Clone, Debug)]
pub struct SpotTexture {
    pub texture: Arc<Texture>,
    /// `tan(cutoff_angle)`.
    pub uv_factor: f32,
    /// The integral over the cone of the falloff times the texture, per channel (the
    /// spot's power is its intensity times this).
    pub weighted_solid_angle: Rgb,
}

impl SpotTexture {
    /// The texture of a spot with cosines `cos_cutoff` and `cos_falloff_start`.
    pub fn new(texture: Arc<Texture>, cos_cutoff: f32, cos_falloff_start: f32) -> SpotTexture {
        let cutoff = cos_cutoff.clamp(-1.0, 1.0).acos();
        let mut s = SpotTexture {
            texture,
            uv_factor: cutoff.tan(),
            weighted_solid_angle: Rgb::ZERO,
        };
        // Midpoint quadrature in (cos theta, phi): d omega = d cos d phi.
        let steps = 128;
        let dcos = (1.0 - cos_cutoff) / steps as f32;
        let dphi = 2.0 * PI / steps as f32;
        let mut sum = Rgb::ZERO;
        for a in 0..steps {
            let cos = cos_cutoff + (a as f32 + 0.5) * dcos;
            let sin = (1.0 - cos * cos).max(0.0).sqrt();
            let f = spot_falloff(cos, cos_cutoff, cos_falloff_start);
            for b in 0..steps {
                let (sp, cp) = ((b as f32 + 0.5) * dphi).sin_cos();
                sum += s.eval(Vec3::new(cp * sin, sp * sin, cos)) * f;
            }
        }
        s.weighted_solid_angle = sum * (dcos * dphi);
        s
    }

    /// The texture in the spot's local direction `d` (unit); zero where the projection is
    /// not finite.
    #[inline]
    pub fn eval(&self, d: Vec3) -> Rgb {
        let k = 0.5 / (d.z * self.uv_factor);
        let uv = Vec2::new(0.5 + d.x * k, 0.5 + d.y * k);
        if uv.is_finite() {
            self.texture.eval(uv)
        } else {
            Rgb::ZERO
        }
    }
}

/// Mitsuba's `projector` emitter (see the module documentation).
#[derive(Clone, Debug)]
pub struct Projector {
    pub position: Vec3,
    /// Local frame: +z the projection axis.
    pub frame: Frame,
    pub irradiance: Arc<Texture>,
    pub scale: f32,
    pub tan_x: f32,
    pub tan_y: f32,
    /// Cells of the direction distribution (the irradiance image's texels).
    width: usize,
    height: usize,
    cells: Cells,
    /// `width * height / (4 tan_x tan_y)`: the solid-angle pdf on the axis of a cell of
    /// probability 1 (divided by `d.z^3` elsewhere).
    cell_density: f32,
    /// Radiant flux (mean channel).
    power: f32,
}

impl Projector {
    /// A projector at `position` with local frame `frame`, the `irradiance` texture of
    /// `width x height` texels, horizontal field of view `fov_x_deg` in (0, 180) and
    /// `scale`.
    pub fn new(
        position: Vec3,
        frame: Frame,
        irradiance: Arc<Texture>,
        (width, height): (usize, usize),
        fov_x_deg: f32,
        scale: f32,
    ) -> Projector {
        let (width, height) = (width.max(1), height.max(1));
        let tan_x = (0.5 * fov_x_deg).to_radians().tan();
        let tan_y = tan_x * height as f32 / width as f32;
        // Each cell's weight: the texture's mean channel at a 4 x 4 grid in the texel.
        let weights: Vec<f64> = (0..width * height)
            .map(|k| {
                let (cx, cy) = ((k % width) as f32, (k / width) as f32);
                let mut sum = 0.0f64;
                for s in 0..16 {
                    let (sx, sy) = ((s % 4) as f32, (s / 4) as f32);
                    let uv = Vec2::new(
                        (cx + (sx + 0.5) / 4.0) / width as f32,
                        (cy + (sy + 0.5) / 4.0) / height as f32,
                    );
                    let m = mean(irradiance.eval(uv)) as f64;
                    sum += if m.is_finite() { m.max(0.0) } else { 0.0 };
                }
                sum / 16.0
            })
            .collect();
        let mean_irradiance = weights.iter().sum::<f64>() / weights.len() as f64;
        let plane_area = 4.0 * tan_x as f64 * tan_y as f64;
        Projector {
            position,
            frame,
            irradiance,
            scale,
            tan_x,
            tan_y,
            width,
            height,
            cells: Cells::new(&weights, 0.01),
            cell_density: ((width * height) as f64 / plane_area) as f32,
            power: (scale as f64 * PI as f64 * mean_irradiance * plane_area) as f32,
        }
    }

    /// Radiant flux, mean channel: `scale * pi` times the texture's integral over the
    /// image plane at z = 1.
    pub fn power(&self) -> f32 {
        self.power
    }

    /// Cosine of the widest angle between the axis and a projected direction (a corner
    /// of the image).
    pub fn cos_spread(&self) -> f32 {
        1.0 / (1.0 + self.tan_x * self.tan_x + self.tan_y * self.tan_y).sqrt()
    }

    /// The texture coordinates of local direction `d`, `None` behind the projector or
    /// outside the image.
    #[inline]
    fn uv_of(&self, d: Vec3) -> Option<Vec2> {
        if !(d.z > 0.0) {
            return None;
        }
        let uv = Vec2::new(
            0.5 - 0.5 * d.x / (d.z * self.tan_x),
            0.5 - 0.5 * d.y / (d.z * self.tan_y),
        );
        let inside = |x: f32| (0.0..=1.0).contains(&x);
        (inside(uv.x) && inside(uv.y)).then_some(uv)
    }

    /// The cell holding `uv`.
    #[inline]
    fn cell_of(&self, uv: Vec2) -> usize {
        let x = ((uv.x * self.width as f32) as usize).min(self.width - 1);
        let y = ((uv.y * self.height as f32) as usize).min(self.height - 1);
        y * self.width + x
    }

    /// Intensity and solid-angle pdf of local direction `d` (unit, `d.z > 0`) at `uv`.
    #[inline]
    fn intensity_and_pdf(&self, d: Vec3, uv: Vec2) -> (Rgb, f32) {
        let inv_cos3 = 1.0 / (d.z * d.z * d.z);
        let intensity = self.irradiance.eval(uv) * (self.scale * PI * inv_cos3);
        let pdf_w = self.cells.pmf(self.cell_of(uv)) * self.cell_density * inv_cos3;
        (intensity, pdf_w)
    }

    /// The solid-angle pdf with which [`Self::emit`] samples world direction `dir`.
    pub fn pdf_w(&self, dir: Vec3) -> f32 {
        let d = self.frame.to_local(dir).normalize();
        match self.uv_of(d) {
            Some(uv) => self.intensity_and_pdf(d, uv).1,
            None => 0.0,
        }
    }

    /// Next event estimation from `receiver`: `None` behind the projector or outside its
    /// image. `direct_pdf_w = distance^2`, as for every light at a point.
    #[inline]
    pub fn illuminate(&self, receiver: Vec3) -> Option<Illumination> {
        let to_light = self.position - receiver;
        let dist_sqr = to_light.length_squared();
        let distance = dist_sqr.sqrt();
        if distance == 0.0 || !distance.is_finite() {
            return None;
        }
        let dir_to_light = to_light / distance;
        let d = self.frame.to_local(-dir_to_light);
        let uv = self.uv_of(d)?;
        let (radiance, pdf_w) = self.intensity_and_pdf(d, uv);
        Some(Illumination {
            radiance,
            dir_to_light,
            distance,
            direct_pdf_w: dist_sqr,
            emission_pdf_w: pdf_w,
            cos_at_light: 1.0,
        })
    }

    /// A light sub-path: a texel cell by its weight, a uniform point in it, the direction
    /// through that point of the image plane.
    #[inline]
    pub fn emit(&self, u_dir: Vec2) -> Emission {
        let (k, ux) = self.cells.sample(u_dir.x);
        let (cx, cy) = ((k % self.width) as f32, (k / self.width) as f32);
        let uv = Vec2::new(
            (cx + ux) / self.width as f32,
            (cy + u_dir.y) / self.height as f32,
        );
        let d = Vec3::new(
            (1.0 - 2.0 * uv.x) * self.tan_x,
            (1.0 - 2.0 * uv.y) * self.tan_y,
            1.0,
        )
        .normalize();
        let (energy, pdf_w) = self.intensity_and_pdf(d, uv);
        Emission {
            energy,
            position: self.position,
            dir: self.frame.to_world(d),
            emission_pdf_w: pdf_w,
            direct_pdf_a: 1.0,
            cos_at_light: 1.0,
        }
    }

    /// The cell distribution and its width and height in cells (for the MIS oracle,
    /// which re-derives the pdf from them).
    #[cfg(test)]
    pub(crate) fn sampling_parts(&self) -> (&Cells, usize, usize) {
        (&self.cells, self.width, self.height)
    }

    /// The same projector with its pdf `factor` times what it samples (for the MIS
    /// oracle's test that it notices).
    #[cfg(test)]
    pub(crate) fn with_wrong_pdf(&self, factor: f32) -> Projector {
        Projector {
            cell_density: self.cell_density * factor,
            ..self.clone()
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::image_io::Image;
    use crate::light::testing::mean_and_sigma;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;
    use crate::texture::{Bitmap, Filter, UvTransform, Wrap};

    /// The 4 x 2 test image of the Mitsuba probe: red `1 + x + 4 y`, green 0.5, blue 0.25.
    pub(crate) fn probe_texture(filter: Filter) -> Arc<Texture> {
        let mut image = Image::new(4, 2);
        for (k, p) in image.data.iter_mut().enumerate() {
            *p = Rgb::new(1.0 + k as f32, 0.5, 0.25);
        }
        Arc::new(Texture::Bitmap(Bitmap {
            image,
            filter,
            wrap: Wrap::Repeat,
            to_uv: UvTransform::IDENTITY,
        }))
    }

    pub(crate) fn projector(fov: f32) -> Projector {
        Projector::new(
            Vec3::ZERO,
            Frame {
                x: Vec3::X,
                y: Vec3::Y,
                z: Vec3::Z,
            },
            probe_texture(Filter::Nearest),
            (4, 2),
            fov,
            2.0,
        )
    }

    fn close(a: Rgb, b: [f32; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() <= 1e-4 * b[i].abs().max(1.0))
    }

    /// Mitsuba 3.9.1's `projector` (scale 2, nearest filtering, the probe image), its
    /// `sample_direction` at receivers in front of it, as printed by its Python API: the
    /// incident intensity / distance^2 and zero outside the image (six digits as printed,
    /// some of which happen to be near multiples of pi).
    #[test]
    #[allow(clippy::approx_constant)]
    fn projector_matches_mitsuba() {
        let cases: [(f32, [f32; 3], [f32; 3]); 8] = [
            (30.0, [0.0, 0.0, 1.0], [43.9823, 3.14159, 1.5708]),
            (30.0, [0.0, 0.0, 2.0], [10.9956, 0.785398, 0.392699]),
            (30.0, [0.1, 0.0, 1.0], [37.8871, 3.15726, 1.57863]),
            (30.0, [0.0, 0.1, 1.0], [18.9436, 3.15726, 1.57863]),
            (30.0, [0.2, 0.05, 1.0], [6.41531, 3.20766, 1.60383]),
            (30.0, [0.3, 0.0, 1.0], [0.0, 0.0, 0.0]),
            (60.0, [0.2, 0.05, 1.0], [12.8306, 3.20766, 1.60383]),
            (60.0, [0.5, 0.0, 1.0], [35.1241, 3.51241, 1.7562]),
        ];
        for (fov, p, expect) in cases {
            let light = projector(fov);
            let r = Vec3::from(p);
            let got = light
                .illuminate(r)
                .map(|ill| ill.radiance / ill.direct_pdf_w)
                .unwrap_or(Rgb::ZERO);
            assert!(close(got, expect), "fov {fov} at {r}: {got} vs {expect:?}");
        }
    }

    /// The projector's emission: the pdf integrates to 1 over the sphere (uniform
    /// directions, 5 sigma), sampled directions report the pdf `illuminate` gives for
    /// the same direction, the chi-square of the sampled cells against their pmf is below
    /// its 0.9999 quantile, and the power is the Monte Carlo flux (5 sigma).
    #[test]
    fn projector_sampling_matches_the_pdf() {
        let light = projector(50.0);
        let mut rng = Rng::new(43, 0, 0);
        let values: Vec<f64> = (0..400_000)
            .map(|_| {
                let (d, pdf) = uniform_sphere(rng.next_vec2());
                light.pdf_w(d) as f64 / pdf as f64
            })
            .collect();
        let (m, s) = mean_and_sigma(&values);
        assert!((m - 1.0).abs() < 5.0 * s, "{m} +- {s}");
        let draws = 200_000;
        let mut hist = [0usize; 8];
        let mut flux = Vec::with_capacity(draws);
        for _ in 0..draws {
            let e = light.emit(rng.next_vec2());
            let ill = light.illuminate(e.dir * 1.7).expect("inside the image");
            assert!((ill.emission_pdf_w - e.emission_pdf_w).abs() <= 1e-3 * e.emission_pdf_w);
            assert!((ill.radiance - e.energy).abs().max_element() <= 1e-3 * e.energy.x);
            let d = light.frame.to_local(e.dir);
            hist[light.cell_of(light.uv_of(d).unwrap())] += 1;
            flux.push(mean(e.energy / e.emission_pdf_w) as f64);
        }
        let chi2: f64 = (0..8)
            .map(|k| {
                let e = light.cells.pmf(k) as f64 * draws as f64;
                (hist[k] as f64 - e).powi(2) / e
            })
            .sum();
        assert!(chi2 < 30.0, "chi2 {chi2} over 8 cells: {hist:?}");
        let (m, s) = mean_and_sigma(&flux);
        let p = light.power() as f64;
        assert!((m - p).abs() < 5.0 * s + 1e-4 * p, "{m} vs {p}");
    }

    /// Mitsuba 3.9.1's spot light with a `texture` (cutoff = beam width = 40 degrees,
    /// nearest filtering, the probe image), its `sample_direction` from receivers below
    /// it, as printed by its Python API: intensity x texture / distance^2.
    #[test]
    fn spot_texture_matches_mitsuba() {
        let frame = Frame {
            x: Vec3::X,
            y: Vec3::Y,
            z: Vec3::Z,
        };
        let light = super::super::Light::textured_spot(
            Vec3::ZERO,
            frame,
            Rgb::ONE,
            40.0,
            40.0,
            probe_texture(Filter::Nearest),
        );
        let s = super::super::testing::sphere();
        let cases: [([f32; 3], [f32; 3]); 6] = [
            ([0.0, 0.0, 2.0], [1.75, 0.125, 0.0625]),
            ([0.5, 0.0, 2.0], [1.64706, 0.117647, 0.0588235]),
            ([-0.5, 0.0, 2.0], [1.41176, 0.117647, 0.0588235]),
            ([0.0, -0.5, 2.0], [0.705882, 0.117647, 0.0588235]),
            ([1.0, 0.2, 2.0], [1.5873, 0.0992064, 0.0496032]),
            ([1.5, 0.0, 2.0], [1.28, 0.08, 0.04]),
        ];
        for (p, expect) in cases {
            let ill = light.illuminate(&s, Vec3::from(p), Vec2::ZERO).unwrap();
            let got = ill.radiance / ill.direct_pdf_w;
            assert!(close(got, expect), "at {p:?}: {got} vs {expect:?}");
        }
        // The power: intensity x the textured solid angle = the Monte Carlo flux.
        let mut rng = Rng::new(44, 0, 0);
        let flux: Vec<f64> = (0..200_000)
            .map(|_| {
                let e = light.emit(&s, rng.next_vec2(), rng.next_vec2());
                mean(e.energy / e.emission_pdf_w) as f64
            })
            .collect();
        let (m, sd) = mean_and_sigma(&flux);
        let p = light.power(&s) as f64;
        assert!((m - p).abs() < 5.0 * sd + 2e-3 * p, "{m} vs {p}");
    }
}
