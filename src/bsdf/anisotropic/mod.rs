//! Anisotropic microfacet distributions (`alpha_u != alpha_v`), as Mitsuba 3's
//! `MicrofacetDistribution` defines them, in the shading frame whose x axis is the tangent
//! (Mitsuba's `sh_frame.s`: dp/du made orthogonal to the shading normal; see
//! [`Bsdf::frame`](super::Bsdf)):
//!
//! - D(m): GGX `1 / (pi au av (x^2/au^2 + y^2/av^2 + z^2)^2)`, Beckmann
//!   `exp(-(x^2/au^2 + y^2/av^2) / z^2) / (pi au av z^4)`, zero where `D z <= 1e-20`;
//! - Smith's G1(v, m) with `tan^2 alpha = ((au v.x)^2 + (av v.y)^2) / v.z^2`: GGX
//!   `2 / (1 + sqrt(1 + tan^2 alpha))`, Beckmann Mitsuba's rational fit; 1 at normal
//!   incidence, 0 where v sees the back of m;
//! - the distribution of normals visible from `wi` (Mitsuba's `sample_visible`, its
//!   default): density `D_wi(m) = G1(wi, m) max(0, wi.m) D(m) / wi.z` (G1 the exact
//!   Smith term of what is sampled; see [`Microfacet::visible_pdf`]). GGX is sampled
//!   exactly by Heitz's 2018 construction (a hemisphere cut of the stretched
//!   configuration), Beckmann by Jakob's 2014 inversion of the slope distribution's
//!   marginal CDF, solved here in f64 to 1e-12 (Newton with bisection in the erf domain)
//!   with an erf accurate to ~1e-14, so that what is sampled is the density the pdf
//!   states.
//!
//! The isotropic part (`alpha_v == alpha`) never comes here: its D, G1 and sampling in
//! `microfacet.rs` stay as they are.

use super::material::{Distribution, Microfacet};
use crate::math::{Vec3, PI};

#[cfg(test)]
thread_local! {
    /// Test hook of the oracle (`transport::oracle::anisotropic`): a factor on the reverse
    /// pdfs of anisotropic lobes (1: exact).
    pub(crate) static WRONG_ANISOTROPIC_REVERSE: std::cell::Cell<f32> =
        const { std::cell::Cell::new(1.0) };
}

/// 1 / sqrt(pi).
const SQRT_PI_INV: f64 = 0.564_189_583_547_756_3;

impl Microfacet {
    /// True when the roughness differs along the tangent and the bitangent.
    #[inline]
    pub(crate) fn anisotropic(&self) -> bool {
        self.alpha_v != self.alpha
    }

    /// Anisotropic D(m) for the local normal `m`.
    pub(super) fn d_aniso(&self, m: Vec3) -> f32 {
        let (au, av) = (self.alpha, self.alpha_v);
        let c2 = m.z * m.z;
        if m.z <= 0.0 || c2 <= 0.0 {
            return 0.0;
        }
        let (x, y) = (m.x / au, m.y / av);
        let d = match self.distribution {
            Distribution::Beckmann => (-(x * x + y * y) / c2).exp() / (PI * au * av * c2 * c2),
            Distribution::Ggx => {
                let t = x * x + y * y + c2;
                1.0 / (PI * au * av * t * t)
            }
        };
        if d * m.z > 1e-20 {
            d
        } else {
            0.0
        }
    }

    /// Anisotropic Smith G1 for direction `v` and microfacet normal `m`.
    pub(super) fn g1_aniso(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 {
            return 0.0;
        }
        let (ax, ay) = (self.alpha * v.x, self.alpha_v * v.y);
        let xy2 = ax * ax + ay * ay;
        if xy2 == 0.0 {
            return 1.0;
        }
        let tan2 = xy2 / (v.z * v.z);
        match self.distribution {
            Distribution::Beckmann => {
                let a = 1.0 / tan2.sqrt();
                if a >= 1.6 {
                    1.0
                } else {
                    (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a)
                }
            }
            Distribution::Ggx => 2.0 / (1.0 + (1.0 + tan2).sqrt()),
        }
    }

    /// The solid-angle density of [`Microfacet::sample_visible`]: `D_wi(m)`, with the
    /// exact Smith G1 of what is sampled (for Beckmann, `1 / (1 + Lambda)` with
    /// `Lambda(a) = (erf(a) - 1) / 2 + e^{-a^2} / (2 a sqrt(pi))`, where the value's G1 is
    /// Mitsuba's rational fit, within 0.35 %: Mitsuba's own pdf differs from its
    /// sampling by that much; here the pdf is what is sampled).
    pub(super) fn visible_pdf(&self, wi: Vec3, m: Vec3) -> f32 {
        let c = wi.dot(m);
        if !(c > 0.0) || !(wi.z > 0.0) {
            return 0.0;
        }
        let g1 = match self.distribution {
            Distribution::Ggx => self.g1_aniso(wi, m),
            Distribution::Beckmann => {
                let (ax, ay) = (self.alpha * wi.x, self.alpha_v * wi.y);
                let xy = ((ax * ax + ay * ay) as f64).sqrt();
                if xy == 0.0 {
                    1.0
                } else {
                    let a = wi.z as f64 / xy;
                    let lambda = 0.5 * (erf(a) - 1.0) + 0.5 * SQRT_PI_INV * (-a * a).exp() / a;
                    (1.0 / (1.0 + lambda)) as f32
                }
            }
        };
        self.d_aniso(m) * g1 * c / wi.z
    }

    /// A microfacet normal visible from local `wi` (wi.z > 0), with density
    /// [`Microfacet::visible_pdf`].
    pub(super) fn sample_visible(&self, wi: Vec3, u: glam::Vec2) -> Vec3 {
        match self.distribution {
            Distribution::Ggx => self.sample_visible_ggx(wi, u),
            Distribution::Beckmann => self.sample_visible_beckmann(wi, u),
        }
    }

    /// Heitz 2018: the visible normals of the stretched (alpha 1) configuration are the
    /// projection of a uniformly sampled disk onto the hemisphere about the stretched `wi`.
    fn sample_visible_ggx(&self, wi: Vec3, u: glam::Vec2) -> Vec3 {
        let (au, av) = (self.alpha, self.alpha_v);
        let vh = Vec3::new(au * wi.x, av * wi.y, wi.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let (sin_phi, cos_phi) = crate::math::sampling::sin_cos_turns(u.y);
        let p1 = r * cos_phi;
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * (r * sin_phi);
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(au * nh.x, av * nh.y, nh.z.max(0.0)).normalize()
    }

    /// Jakob 2014: stretch `wi` to the alpha-1 configuration, sample the visible slopes
    /// there (the x slope by inverting its marginal CDF, the y slope from the Gaussian),
    /// rotate them to `wi`'s azimuth and unstretch.
    fn sample_visible_beckmann(&self, wi: Vec3, u: glam::Vec2) -> Vec3 {
        let (au, av) = (self.alpha as f64, self.alpha_v as f64);
        let w = [au * wi.x as f64, av * wi.y as f64, wi.z as f64];
        let len = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let (x, y, cos_theta) = (w[0] / len, w[1] / len, w[2] / len);
        let sin_theta = (x * x + y * y).sqrt();
        let (cos_phi, sin_phi) = if sin_theta > 0.0 {
            (x / sin_theta, y / sin_theta)
        } else {
            (1.0, 0.0)
        };
        let (sx, sy) = beckmann_slopes_11(cos_theta, sin_theta, u.x as f64, u.y as f64);
        let slope_x = (cos_phi * sx - sin_phi * sy) * au;
        let slope_y = (sin_phi * sx + cos_phi * sy) * av;
        let n = (slope_x * slope_x + slope_y * slope_y + 1.0).sqrt();
        Vec3::new(
            (-slope_x / n) as f32,
            (-slope_y / n) as f32,
            (1.0 / n) as f32,
        )
    }
}

/// The slopes of a Beckmann (alpha 1) surface visible from a direction at `cos_theta`
/// (azimuth 0): the x slope's marginal CDF, written in b = erf(x),
/// `F(b) = (1 + b + tan e^{-erfinv(b)^2} / sqrt(pi)) / (1 + c + tan e^{-cot^2} / sqrt(pi))`
/// on [-1, c = erf(cot)], inverted at `u1`; the y slope is Gaussian (erfinv(2 u2 - 1)).
fn beckmann_slopes_11(cos_theta: f64, sin_theta: f64, u1: f64, u2: f64) -> (f64, f64) {
    let u1 = u1.clamp(1e-12, 1.0 - 1e-12);
    let u2 = u2.clamp(1e-12, 1.0 - 1e-12);
    let y = erfinv(2.0 * u2 - 1.0);
    let tan = sin_theta / cos_theta;
    let cot = cos_theta / sin_theta;
    // At normal incidence the x slope is Gaussian too (F(b) = (1 + b) / 2).
    if !(tan > 0.0) || !cot.is_finite() {
        return (erfinv(2.0 * u1 - 1.0), y);
    }
    let tail = SQRT_PI_INV * tan * (-cot * cot).exp();
    let (mut a, mut c) = (-1.0f64, erf(cot));
    let norm = 1.0 / (1.0 + c + tail);
    // Jakob's initial guess.
    let theta = cos_theta.acos();
    let fit = 1.0 + theta * (-0.876 + theta * (0.4265 - 0.0594 * theta));
    let mut b = c - (1.0 + c) * (1.0 - u1).powf(fit);
    for _ in 0..100 {
        if !(b >= a && b <= c) {
            b = 0.5 * (a + c);
        }
        let x = erfinv(b);
        let value = norm * (1.0 + b + SQRT_PI_INV * tan * (-x * x).exp()) - u1;
        if value.abs() < 1e-12 {
            break;
        }
        if value > 0.0 {
            c = b;
        } else {
            a = b;
        }
        let derivative = norm * (1.0 - x * tan);
        b -= value / derivative;
        if c - a < 1e-15 {
            break;
        }
    }
    (erfinv(b.clamp(-1.0 + 1e-16, 1.0 - 1e-16)), y)
}

/// The error function in f64 (absolute error ~1e-14): its Taylor series below 2.5, the
/// continued fraction of erfc above.
pub(super) fn erf(x: f64) -> f64 {
    let a = x.abs();
    let r = if a < 2.5 {
        // erf(x) = 2/sqrt(pi) sum (-1)^n x^(2n+1) / (n! (2n+1))
        let (mut term, mut sum, x2) = (a, a, a * a);
        for n in 1..200 {
            term *= -x2 / n as f64;
            let t = term / (2 * n + 1) as f64;
            sum += t;
            if t.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        2.0 * SQRT_PI_INV * sum
    } else if a.is_finite() {
        // erfc(a) = e^{-a^2} / sqrt(pi) / (a + 1/2 / (a + 1 / (a + 3/2 / (a + ...)))),
        // evaluated from the tail.
        let mut f = a;
        for k in (1..60).rev() {
            f = a + (k as f64 * 0.5) / f;
        }
        1.0 - (-a * a).exp() * SQRT_PI_INV / f
    } else {
        1.0
    };
    r.copysign(x)
}

/// The inverse of [`erf`] on (-1, 1): Giles' single-precision approximation refined by
/// Newton steps on [`erf`].
pub(super) fn erfinv(y: f64) -> f64 {
    if !(y > -1.0) {
        return f64::NEG_INFINITY;
    }
    if !(y < 1.0) {
        return f64::INFINITY;
    }
    let mut w = -((1.0 - y) * (1.0 + y)).ln();
    let p = if w < 5.0 {
        w -= 2.5;
        let mut p = 2.810_226_36e-08;
        for c in [
            3.432_739_39e-07,
            -3.523_387_7e-06,
            -4.391_506_54e-06,
            0.000_218_580_87,
            -0.001_253_725_03,
            -0.004_177_681_64,
            0.246_640_727,
            1.501_409_41,
        ] {
            p = c + p * w;
        }
        p
    } else {
        w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_257;
        for c in [
            0.000_100_950_558,
            0.001_349_343_22,
            -0.003_673_428_44,
            0.005_739_507_73,
            -0.007_622_461_3,
            0.009_438_870_47,
            1.001_674_06,
            2.832_976_82,
        ] {
            p = c + p * w;
        }
        p
    };
    let mut x = p * y;
    for _ in 0..3 {
        let d = 2.0 * SQRT_PI_INV * (-x * x).exp();
        if !(d > 0.0) {
            break;
        }
        x -= (erf(x) - y) / d;
    }
    x
}

#[cfg(test)]
mod tests;
