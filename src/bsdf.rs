//! Materials and their BSDFs: Lambert, energy-normalised Phong, mirror, Fresnel glass,
//! and mixtures of them (as `../shared/specs/cornell-box.md` defines them).
//!
//! A [`Bsdf`] is a material seen at one surface point from one fixed direction. The
//! *fixed* direction is the one the walk arrived from (towards the camera on camera
//! sub-paths, towards the light on light sub-paths); the *generated* direction is the
//! one sampled or evaluated. Contract of every query:
//! - values `f` exclude the cosine at the generated direction (callers multiply it in),
//! - `pdf_fwd_w` is the solid-angle pdf of generating the generated direction from the
//!   fixed one, `pdf_rev_w` the pdf of the reverse (generating the fixed direction from
//!   the generated one); both include the component-selection probability, not the
//!   Russian-roulette probability,
//! - delta (specular) lobes are never returned by `evaluate`/`pdf`; `sample` returns
//!   them with pdf = selection probability and `f` pre-divided by the cosine, so that
//!   `f * cos / pdf` is the lobe's weight.

use crate::math::sampling::{cos_hemisphere, power_cos_hemisphere, power_cos_hemisphere_pdf_w};
use crate::math::{luminance, max_channel, Frame, Rgb, Vec3, EPS_COSINE, INV_PI};

/// Dot products below this between the Phong lobe axis and a direction count as zero.
const EPS_PHONG: f32 = 1e-3;

/// A material: a sum of optional parts.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Lambertian reflectance.
    pub diffuse: Rgb,
    /// Reflectance of the energy-normalised Phong lobe.
    pub phong: Rgb,
    /// Exponent of the Phong lobe.
    pub phong_exponent: f32,
    /// Reflectance of the perfect mirror part (scaled by Fresnel when `ior` is set).
    pub mirror: Rgb,
    /// Index of refraction inside (outside is 1); `Some` makes the surface a smooth
    /// dielectric that refracts with weight 1 - F.
    pub ior: Option<f32>,
}

impl Material {
    pub fn lambert(diffuse: Rgb) -> Material {
        Material {
            diffuse,
            phong: Rgb::ZERO,
            phong_exponent: 1.0,
            mirror: Rgb::ZERO,
            ior: None,
        }
    }

    /// Lambert + normalised Phong.
    pub fn glossy(diffuse: Rgb, phong: Rgb, exponent: f32) -> Material {
        Material {
            phong,
            phong_exponent: exponent,
            ..Material::lambert(diffuse)
        }
    }

    pub fn mirror(reflectance: Rgb) -> Material {
        Material {
            mirror: reflectance,
            ..Material::lambert(Rgb::ZERO)
        }
    }

    pub fn glass(ior: f32) -> Material {
        Material {
            mirror: Rgb::ONE,
            ior: Some(ior),
            ..Material::lambert(Rgb::ZERO)
        }
    }

    /// A material that reflects nothing (the emitting side of an area light).
    pub fn black() -> Material {
        Material::lambert(Rgb::ZERO)
    }
}

/// The scattering components of a material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    Diffuse,
    Phong,
    Reflect,
    Refract,
}

impl Lobe {
    /// True for lobes defined by a delta distribution.
    #[inline]
    pub fn is_delta(self) -> bool {
        match self {
            Lobe::Diffuse | Lobe::Phong => false,
            Lobe::Reflect | Lobe::Refract => true,
        }
    }
}

/// Which quantity a sub-path carries: radiance (camera sub-paths) or importance (light
/// sub-paths). Only refraction differs: radiance is scaled by the squared ratio of the
/// indices of refraction, importance is not (the adjoint BSDF).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    Radiance,
    Importance,
}

/// Selection probabilities of the four lobes (sum to 1 unless the material is black).
#[derive(Clone, Copy, Debug, Default)]
struct LobeProbs {
    diffuse: f32,
    phong: f32,
    reflect: f32,
    refract: f32,
}

/// A BSDF evaluated for a generated direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfEval {
    pub f: Rgb,
    /// |cos| between the generated direction and the normal.
    pub cos_gen: f32,
    pub pdf_fwd_w: f32,
    pub pdf_rev_w: f32,
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub f: Rgb,
    pub dir: Vec3,
    pub cos_gen: f32,
    pub pdf_fwd_w: f32,
    pub pdf_rev_w: f32,
    pub lobe: Lobe,
}

/// A material at a surface point, seen from a fixed direction.
#[derive(Clone, Copy, Debug)]
pub struct Bsdf<'m> {
    material: &'m Material,
    frame: Frame,
    local_fix: Vec3,
    probs: LobeProbs,
    /// Fresnel reflectance at the fixed direction (1 without an index of refraction).
    fresnel: f32,
    continuation: f32,
    transport: Transport,
}

impl<'m> Bsdf<'m> {
    /// The BSDF at a point with geometric normal `normal`, reached along `ray_dir` (so the
    /// fixed direction is `-ray_dir`). `None` when the direction grazes the surface.
    pub fn new(
        material: &'m Material,
        ray_dir: Vec3,
        normal: Vec3,
        transport: Transport,
    ) -> Option<Bsdf<'m>> {
        let frame = Frame::from_z(normal);
        let local_fix = frame.to_local(-ray_dir);
        if local_fix.z.abs() < EPS_COSINE {
            return None;
        }
        let fresnel = fresnel_dielectric(local_fix.z, material.ior);
        let albedo_diffuse = luminance(material.diffuse);
        let albedo_phong = luminance(material.phong);
        let albedo_reflect = fresnel * luminance(material.mirror);
        let albedo_refract = if material.ior.is_some() {
            1.0 - fresnel
        } else {
            0.0
        };
        let total = albedo_diffuse + albedo_phong + albedo_reflect + albedo_refract;
        let (probs, continuation) = if total < 1e-9 {
            (LobeProbs::default(), 0.0)
        } else {
            let inv = 1.0 / total;
            let probs = LobeProbs {
                diffuse: albedo_diffuse * inv,
                phong: albedo_phong * inv,
                reflect: albedo_reflect * inv,
                refract: albedo_refract * inv,
            };
            // The spec's Russian roulette: max channel of the reflectances plus (1 - F).
            let refract_term = if material.ior.is_some() {
                1.0 - fresnel
            } else {
                0.0
            };
            let c = max_channel(material.diffuse + material.phong + material.mirror * fresnel)
                + refract_term;
            (probs, c.clamp(0.0, 1.0))
        };
        Some(Bsdf {
            material,
            frame,
            local_fix,
            probs,
            fresnel,
            continuation,
            transport,
        })
    }

    /// True when every lobe is a delta lobe: the vertex can be neither connected nor merged.
    #[inline]
    pub fn is_delta(&self) -> bool {
        self.probs.diffuse == 0.0 && self.probs.phong == 0.0
    }

    /// Russian-roulette continuation probability.
    #[inline]
    pub fn continuation_prob(&self) -> f32 {
        self.continuation
    }

    /// Cosine between the fixed direction and the geometric normal (signed).
    #[inline]
    pub fn cos_theta_fix(&self) -> f32 {
        self.local_fix.z
    }

    /// The fixed direction in world space.
    #[inline]
    pub fn world_dir_fix(&self) -> Vec3 {
        self.frame.to_world(self.local_fix)
    }

    /// The geometric normal.
    #[inline]
    pub fn normal(&self) -> Vec3 {
        self.frame.z
    }

    /// Probability of choosing a delta lobe when sampling.
    #[inline]
    pub fn delta_probability(&self) -> f32 {
        self.probs.reflect + self.probs.refract
    }

    /// Value and pdfs of the non-delta lobes for `world_gen`; `None` when zero.
    pub fn evaluate(&self, world_gen: Vec3) -> Option<BsdfEval> {
        let gen = self.frame.to_local(world_gen);
        if gen.z * self.local_fix.z < 0.0 {
            return None;
        }
        let mut e = BsdfEval {
            f: Rgb::ZERO,
            cos_gen: gen.z.abs(),
            pdf_fwd_w: 0.0,
            pdf_rev_w: 0.0,
        };
        self.eval_lobe(Lobe::Diffuse, gen, &mut e);
        self.eval_lobe(Lobe::Phong, gen, &mut e);
        if e.f == Rgb::ZERO {
            return None;
        }
        Some(e)
    }

    /// Forward (`reverse = false`) or reverse solid-angle pdf of the non-delta lobes.
    pub fn pdf(&self, world_gen: Vec3, reverse: bool) -> f32 {
        match self.evaluate(world_gen) {
            Some(e) if reverse => e.pdf_rev_w,
            Some(e) => e.pdf_fwd_w,
            None => 0.0,
        }
    }

    /// Samples a lobe by albedo, then a direction from it. `rnd.z` picks the lobe.
    pub fn sample(&self, rnd: Vec3) -> Option<BsdfSample> {
        let p = self.probs;
        let lobe = if rnd.z < p.diffuse {
            Lobe::Diffuse
        } else if rnd.z < p.diffuse + p.phong {
            Lobe::Phong
        } else if rnd.z < p.diffuse + p.phong + p.reflect {
            Lobe::Reflect
        } else if p.refract > 0.0 {
            Lobe::Refract
        } else {
            return None;
        };
        let u = glam::Vec2::new(rnd.x, rnd.y);
        let fix = self.local_fix;
        let (gen, f, pdf_fwd_w, pdf_rev_w) = match lobe {
            Lobe::Diffuse | Lobe::Phong => {
                if fix.z < EPS_COSINE {
                    return None;
                }
                let gen = if lobe == Lobe::Diffuse {
                    cos_hemisphere(u).0
                } else {
                    let axis = reflect_local(fix);
                    Frame::from_z(axis)
                        .to_world(power_cos_hemisphere(u, self.material.phong_exponent))
                };
                // Evaluate all non-delta lobes exactly as `evaluate` does, so pdfs agree
                // bit for bit whichever way they are computed (MIS needs that).
                let mut e = BsdfEval {
                    f: Rgb::ZERO,
                    cos_gen: gen.z.abs(),
                    pdf_fwd_w: 0.0,
                    pdf_rev_w: 0.0,
                };
                self.eval_lobe(Lobe::Diffuse, gen, &mut e);
                self.eval_lobe(Lobe::Phong, gen, &mut e);
                if e.f == Rgb::ZERO || e.pdf_fwd_w <= 0.0 {
                    return None;
                }
                (gen, e.f, e.pdf_fwd_w, e.pdf_rev_w)
            }
            Lobe::Reflect => {
                let gen = reflect_local(fix);
                let f = self.material.mirror * (self.fresnel / gen.z.abs());
                (gen, f, p.reflect, p.reflect)
            }
            Lobe::Refract => {
                let ior = self.material.ior?;
                let (cos_i, eta, sign) = if fix.z < 0.0 {
                    (-fix.z, ior, 1.0)
                } else {
                    (fix.z, 1.0 / ior, -1.0)
                };
                let sin_t2 = eta * eta * (1.0 - cos_i * cos_i);
                if sin_t2 >= 1.0 {
                    return None; // total internal reflection: all in the Reflect lobe
                }
                let cos_t = sign * (1.0 - sin_t2).max(0.0).sqrt();
                let gen = Vec3::new(-eta * fix.x, -eta * fix.y, cos_t);
                let scale = match self.transport {
                    // Radiance flows opposite to the walk: its ratio is the inverse.
                    Transport::Radiance => eta * eta,
                    Transport::Importance => 1.0,
                };
                let f = Rgb::splat((1.0 - self.fresnel) * scale / cos_t.abs());
                (gen, f, p.refract, p.refract)
            }
        };
        let cos_gen = gen.z.abs();
        if cos_gen < EPS_COSINE {
            return None;
        }
        Some(BsdfSample {
            f,
            dir: self.frame.to_world(gen),
            cos_gen,
            pdf_fwd_w,
            pdf_rev_w,
            lobe,
        })
    }

    /// Adds one non-delta lobe's value and pdfs for local direction `gen`.
    #[inline]
    fn eval_lobe(&self, lobe: Lobe, gen: Vec3, e: &mut BsdfEval) {
        let fix = self.local_fix;
        if fix.z < EPS_COSINE || gen.z < EPS_COSINE {
            return; // diffuse and Phong reflect on the front side only
        }
        match lobe {
            Lobe::Diffuse => {
                if self.probs.diffuse == 0.0 {
                    return;
                }
                e.pdf_fwd_w += self.probs.diffuse * gen.z * INV_PI;
                e.pdf_rev_w += self.probs.diffuse * fix.z * INV_PI;
                e.f += self.material.diffuse * INV_PI;
            }
            Lobe::Phong => {
                if self.probs.phong == 0.0 {
                    return;
                }
                let n = self.material.phong_exponent;
                let cos_r = reflect_local(fix).dot(gen);
                if cos_r <= EPS_PHONG {
                    return;
                }
                // The lobe is symmetric in the two directions.
                let pdf = self.probs.phong * power_cos_hemisphere_pdf_w(cos_r, n);
                e.pdf_fwd_w += pdf;
                e.pdf_rev_w += pdf;
                e.f += self.material.phong * ((n + 2.0) * 0.5 * INV_PI * cos_r.powf(n));
            }
            Lobe::Reflect | Lobe::Refract => {}
        }
    }
}

/// Mirror direction about the local normal.
#[inline]
fn reflect_local(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, -v.y, v.z)
}

/// Unpolarised Fresnel reflectance of a smooth dielectric with index `ior` inside and 1
/// outside, for a direction with signed cosine `cos_inc` to the outward normal. Without
/// an index of refraction the surface is a perfect reflector (1).
pub fn fresnel_dielectric(cos_inc: f32, ior: Option<f32>) -> f32 {
    let Some(ior) = ior else { return 1.0 };
    let (cos_i, eta) = if cos_inc < 0.0 {
        (-cos_inc, ior)
    } else {
        (cos_inc, 1.0 / ior)
    };
    let sin_t2 = eta * eta * (1.0 - cos_i * cos_i);
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t2).max(0.0).sqrt();
    let term1 = eta * cos_t;
    let r_par = (cos_i - term1) / (cos_i + term1);
    let term2 = eta * cos_i;
    let r_perp = (term2 - cos_t) / (term2 + cos_t);
    0.5 * (r_par * r_par + r_perp * r_perp)
}
