//! Materials and their BSDFs: Lambert, energy-normalised Phong, mirror, Fresnel glass,
//! and mixtures of them (as `../shared/specs/cornell-box.md` defines them), plus
//! microfacet BSDFs (rough conductor, rough plastic, rough dielectric; see [`Microfacet`]).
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
//!
//! Lobe selection probabilities depend on the fixed direction (through Fresnel terms);
//! `pdf_rev_w` uses the probabilities of the BSDF seen from the generated direction, so
//! that `pdf_rev_w(a -> b)` equals `pdf_fwd_w(b -> a)` exactly as MIS needs.
//!
//! Microfacet BSDFs (Walter et al. 2007, isotropic GGX or Beckmann, Smith shadowing, the
//! half vector sampled with density D(m) |m.n|; no visible-normal sampling): one non-delta
//! lobe, [`Lobe::Glossy`].
//! - Conductor: `f = specular F_conductor(i.m) D G / (4 |i.n| |o.n|)`, unpolarised
//!   conductor Fresnel with complex index `eta + i k` per RGB channel. Front side only
//!   (both sides when `two_sided`).
//! - Plastic: the dielectric-Fresnel microfacet coat plus the Lambertian base
//!   `diffuse (1 - F(cos_fix)) (1 - F(cos_gen)) / pi` (smooth Fresnel at the macro
//!   normal for both directions, so that the BSDF stays reciprocal; internal reflections
//!   and the 1/eta^2 of Mitsuba's `roughplastic` are dropped). Front side only.
//! - Dielectric: reflection and refraction through the microfacets from both sides; the
//!   refracted value is the flux-conserving (adjoint) form for `Transport::Importance` and
//!   that form times (n_fixed / n_generated)^2 for `Transport::Radiance`, as for smooth
//!   glass.
//! Lobe selection by luminance albedo: conductor `lum(specular F_c(cos_fix))`, plastic
//! coat `lum(specular) F(cos_fix)` and base `lum(diffuse) (1 - F(cos_fix))`, dielectric
//! `lum(specular) F(cos_fix) + 1 - F(cos_fix)`. Russian roulette keeps the spec's rule with
//! the microfacet reflectance treated like the mirror term (`specular F(cos_fix)`, and
//! `1 - F(cos_fix)` for the dielectric's transmission like smooth glass).

use std::sync::Arc;

use crate::math::sampling::{cos_hemisphere, power_cos_hemisphere};
use crate::math::{luminance, max_channel, Frame, Rgb, Vec2, Vec3, EPS_COSINE, INV_PI, PI};
use crate::texture::Texture;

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
    /// Diffuse and Phong parts reflect on both sides (Mitsuba's `twosided`); otherwise only
    /// on the side the geometric normal points to.
    pub two_sided: bool,
    /// A microfacet part (the [`Lobe::Glossy`] lobe); for `MicrofacetKind::Plastic` it also
    /// weights `diffuse` by the coat's Fresnel transmission.
    pub rough: Option<Microfacet>,
    /// Index of refraction of a thin dielectric sheet (Mitsuba's `thindielectric`; never
    /// together with `ior`): the [`Lobe::Reflect`] lobe with `mirror` times the sheet's
    /// reflectance R' = R + T^2 R / (1 - R^2) = 2 R / (1 + R) (R = F(|cos|), T = 1 - R:
    /// all internal reflections summed), and the [`Lobe::Refract`] lobe passing straight
    /// through (the generated direction is the reverse of the fixed one) with 1 - R'. The
    /// same from both sides; no index ratio scales radiance (the medium does not change).
    pub thin_ior: Option<f32>,
    /// Textures that multiply reflectances per hit (evaluated by [`Bsdf::at`]).
    pub textures: MaterialTextures,
}

/// Textures of a material, each multiplying a group of reflectances at a hit's texture
/// coordinates (`None`: 1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaterialTextures {
    /// Multiplies `diffuse`.
    pub diffuse: Option<Arc<Texture>>,
    /// Multiplies `phong`, `mirror` and the microfacet `specular`.
    pub specular: Option<Arc<Texture>>,
}

/// The per-hit values of a material's textures (ones without textures).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Tint {
    diffuse: Rgb,
    specular: Rgb,
}

impl Tint {
    const ONE: Tint = Tint {
        diffuse: Rgb::ONE,
        specular: Rgb::ONE,
    };

    fn at(t: &MaterialTextures, uv: Vec2) -> Tint {
        Tint {
            diffuse: t.diffuse.as_ref().map_or(Rgb::ONE, |x| x.eval(uv)),
            specular: t.specular.as_ref().map_or(Rgb::ONE, |x| x.eval(uv)),
        }
    }
}

/// The surface a BSDF is evaluated on: the geometric normal (which decides sides and ray
/// offsets), the shading normal (the frame the lobes are evaluated in; it must lie on the
/// geometric normal's side, else the geometric normal is used) and the texture
/// coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingGeometry {
    pub normal: Vec3,
    /// [`Frame::quotient`] of `normal` (scenes keep it per triangle: no division a hit).
    pub normal_quotient: f32,
    pub shading_normal: Vec3,
    pub uv: Vec2,
}

impl ShadingGeometry {
    /// A surface without shading normal and texture coordinates.
    pub fn flat(normal: Vec3) -> ShadingGeometry {
        ShadingGeometry {
            normal,
            normal_quotient: Frame::quotient(normal),
            shading_normal: normal,
            uv: Vec2::ZERO,
        }
    }
}

/// Microfacet normal distributions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Distribution {
    Ggx,
    Beckmann,
}

/// What the microfacets are made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MicrofacetKind {
    /// A metal with complex index of refraction `eta + i k` per channel (relative to the
    /// outside).
    Conductor { eta: Rgb, k: Rgb },
    /// A dielectric coat (index `ior` inside, 1 outside) over the material's diffuse part;
    /// reflection only.
    Plastic { ior: f32 },
    /// A rough dielectric interface (index `ior` inside, 1 outside): reflection and
    /// refraction.
    Dielectric { ior: f32 },
}

/// An isotropic microfacet BSDF part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    pub distribution: Distribution,
    /// Roughness (the distribution's width parameter).
    pub alpha: f32,
    pub kind: MicrofacetKind,
    /// Weight of the microfacet reflection.
    pub specular: Rgb,
}

impl Microfacet {
    /// The distribution of normals D(m) for the local normal `m` (m.z > 0).
    fn d(&self, m: Vec3) -> f32 {
        let c2 = m.z * m.z;
        if m.z <= 0.0 || c2 <= 0.0 {
            return 0.0;
        }
        // sin^2 from the tangential components: no cancellation near the normal.
        let s2 = m.x * m.x + m.y * m.y;
        let a2 = self.alpha * self.alpha;
        match self.distribution {
            Distribution::Beckmann => (-s2 / (c2 * a2)).exp() / (PI * a2 * c2 * c2),
            Distribution::Ggx => {
                let t = c2 * a2 + s2;
                a2 / (PI * t * t)
            }
        }
    }

    /// Smith's monodirectional shadowing for direction `v` and microfacet normal `m`.
    fn g1(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 {
            return 0.0;
        }
        let tan2 = (v.x * v.x + v.y * v.y) / (v.z * v.z);
        if tan2 == 0.0 {
            return 1.0;
        }
        match self.distribution {
            Distribution::Beckmann => {
                let a = 1.0 / (self.alpha * tan2.sqrt());
                if a >= 1.6 {
                    1.0
                } else {
                    (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a)
                }
            }
            Distribution::Ggx => 2.0 / (1.0 + (1.0 + self.alpha * self.alpha * tan2).sqrt()),
        }
    }

    /// Samples a microfacet normal (m.z > 0) with density D(m) m.z.
    fn sample_normal(&self, u: glam::Vec2) -> Vec3 {
        let a2 = self.alpha * self.alpha;
        let tan2 = match self.distribution {
            Distribution::Beckmann => -a2 * (1.0 - u.x).max(1e-30).ln(),
            Distribution::Ggx => a2 * u.x / (1.0 - u.x).max(1e-30),
        };
        let cos = 1.0 / (1.0 + tan2).sqrt();
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let (sin_phi, cos_phi) = crate::math::sampling::sin_cos_turns(u.y);
        Vec3::new(sin * cos_phi, sin * sin_phi, cos)
    }

    /// Index ratio n_generated / n_fixed for a dielectric pair, fixed direction `fix`.
    fn eta_ratio(ior: f32, fix: Vec3) -> f32 {
        if fix.z >= 0.0 {
            ior
        } else {
            1.0 / ior
        }
    }

    /// Fresnel reflectance of the microfacet `m` (m.z > 0 side irrelevant) between local
    /// directions `a` and `b` of a dielectric with index `ior` inside: computed from the
    /// outside direction of the pair, so that it is the same bits whichever is fixed.
    fn fresnel_pair(ior: f32, a: Vec3, b: Vec3, m: Vec3) -> f32 {
        let v = if a.z >= 0.0 || b.z < 0.0 { a } else { b };
        // Orient m to the side of the macro normal; the cosine's sign says the side of v.
        let m = if m.z < 0.0 { -m } else { m };
        let c = v.dot(m);
        let c = if v.z >= 0.0 { c.abs() } else { -c.abs() };
        fresnel_dielectric(c, Some(ior))
    }

    /// Value (cosine excluded) and solid-angle pdf (without lobe selection) of generating
    /// `gen` from `fix` (local directions). Any sides: reflection pairs on the front only
    /// for conductors and plastics.
    pub(crate) fn eval(&self, fix: Vec3, gen: Vec3, transport: Transport) -> (Rgb, f32) {
        let zero = (Rgb::ZERO, 0.0);
        if fix.z.abs() < EPS_COSINE || gen.z.abs() < EPS_COSINE {
            return zero;
        }
        let ior = match self.kind {
            MicrofacetKind::Conductor { .. } | MicrofacetKind::Plastic { .. } => {
                if fix.z < 0.0 || gen.z < 0.0 {
                    return zero;
                }
                None
            }
            MicrofacetKind::Dielectric { ior } => Some(ior),
        };
        // Work where the fixed direction is on the positive side.
        let (x, g) = if fix.z < 0.0 {
            (-fix, -gen)
        } else {
            (fix, gen)
        };
        if g.z > 0.0 {
            // Reflection.
            let h = (x + g).normalize();
            let xh = x.dot(h);
            if !(xh > 0.0) || !(h.z > 0.0) {
                return zero;
            }
            let dg = self.d(h) * self.g1(x, h) * self.g1(g, h);
            let (fres, sel) = match self.kind {
                MicrofacetKind::Conductor { eta, k } => (
                    Rgb::new(
                        fresnel_conductor(xh, eta.x, k.x),
                        fresnel_conductor(xh, eta.y, k.y),
                        fresnel_conductor(xh, eta.z, k.z),
                    ),
                    1.0,
                ),
                MicrofacetKind::Plastic { ior } => {
                    let f = fresnel_dielectric(xh, Some(ior));
                    (Rgb::splat(f), 1.0)
                }
                MicrofacetKind::Dielectric { ior } => {
                    // The mean of the two (equal) cosines, so that both orders give the
                    // same bits (F is steep near the critical angle).
                    let c = 0.5 * (xh + g.dot(h));
                    let c = if fix.z >= 0.0 { c } else { -c };
                    let f = fresnel_dielectric(c, Some(ior));
                    (Rgb::splat(f), f)
                }
            };
            let f = self.specular * fres * (dg / (4.0 * x.z * g.z));
            let pdf = sel * self.d(h) * h.z / (4.0 * xh);
            (f, pdf)
        } else {
            // Refraction (dielectric only).
            let Some(ior) = ior else { return zero };
            let eta = Self::eta_ratio(ior, fix);
            let mut h = -(x + eta * g);
            let len = h.length();
            if !(len > 0.0) {
                return zero;
            }
            h /= len;
            if h.z < 0.0 {
                h = -h;
            }
            let (xh, gh) = (x.dot(h), g.dot(h));
            if !(xh > 0.0) || !(gh < 0.0) {
                return zero;
            }
            let t = 1.0 - Self::fresnel_pair(ior, fix, gen, h);
            let d = self.d(h);
            let denom = xh + eta * gh;
            let denom2 = denom * denom;
            if !(denom2 > 0.0) {
                return zero;
            }
            let g2 = self.g1(x, h) * self.g1(g, h);
            // Radiance form (n_fixed = 1, n_generated = eta).
            let k = xh * (-gh) * t * g2 * d / (x.z * (-g.z) * denom2);
            let f = match transport {
                Transport::Radiance => k,
                Transport::Importance => k * eta * eta,
            };
            let pdf = t * d * h.z * eta * eta * (-gh) / denom2;
            (Rgb::splat(f), pdf)
        }
    }

    /// Samples a generated local direction from `fix`; `sel` in [0, 1) chooses reflection
    /// or refraction for dielectrics.
    fn sample(&self, fix: Vec3, u: glam::Vec2, sel: f32) -> Option<Vec3> {
        let flip = fix.z < 0.0;
        let x = if flip { -fix } else { fix };
        let m = self.sample_normal(u);
        let c = x.dot(m);
        if !(c > 0.0) {
            return None;
        }
        // Mirror about m; a reflection must stay on the fixed direction's side.
        let reflect = |x: Vec3| {
            let g = 2.0 * c * m - x;
            if g.z > 0.0 {
                Some(g)
            } else {
                None
            }
        };
        let g = match self.kind {
            MicrofacetKind::Conductor { .. } | MicrofacetKind::Plastic { .. } => {
                if flip {
                    return None;
                }
                reflect(x)?
            }
            MicrofacetKind::Dielectric { ior } => {
                let eta = Self::eta_ratio(ior, fix);
                let f = fresnel_dielectric(c, Some(eta));
                if sel < f {
                    reflect(x)?
                } else {
                    // Refraction into the other side: n_x / n_g = 1 / eta.
                    let e = 1.0 / eta;
                    let k = 1.0 - e * e * (1.0 - c * c);
                    if k < 0.0 {
                        return None;
                    }
                    let g = (e * c - k.sqrt()) * m - e * x;
                    if g.z >= 0.0 {
                        return None;
                    }
                    g
                }
            }
        };

        let g = g.normalize();
        if flip {
            Some(-g)
        } else {
            Some(g)
        }
    }
}

impl Material {
    pub fn lambert(diffuse: Rgb) -> Material {
        Material {
            diffuse,
            phong: Rgb::ZERO,
            phong_exponent: 1.0,
            mirror: Rgb::ZERO,
            ior: None,
            two_sided: false,
            rough: None,
            thin_ior: None,
            textures: MaterialTextures::default(),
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

    /// A thin dielectric sheet of index `ior` (relative to the outside on both sides).
    pub fn thin_dielectric(ior: f32) -> Material {
        Material {
            mirror: Rgb::ONE,
            thin_ior: Some(ior),
            ..Material::lambert(Rgb::ZERO)
        }
    }

    /// A material that reflects nothing (the emitting side of an area light).
    pub fn black() -> Material {
        Material::lambert(Rgb::ZERO)
    }

    /// A rough conductor with complex index `eta + i k` (relative to the outside).
    pub fn rough_conductor(distribution: Distribution, alpha: f32, eta: Rgb, k: Rgb) -> Material {
        Material {
            rough: Some(Microfacet {
                distribution,
                alpha,
                kind: MicrofacetKind::Conductor { eta, k },
                specular: Rgb::ONE,
            }),
            ..Material::black()
        }
    }

    /// A rough plastic: Lambertian base `diffuse` under a rough dielectric coat.
    pub fn rough_plastic(
        distribution: Distribution,
        alpha: f32,
        ior: f32,
        diffuse: Rgb,
    ) -> Material {
        Material {
            rough: Some(Microfacet {
                distribution,
                alpha,
                kind: MicrofacetKind::Plastic { ior },
                specular: Rgb::ONE,
            }),
            ..Material::lambert(diffuse)
        }
    }

    /// A rough dielectric interface with index `ior` inside.
    pub fn rough_dielectric(distribution: Distribution, alpha: f32, ior: f32) -> Material {
        Material {
            rough: Some(Microfacet {
                distribution,
                alpha,
                kind: MicrofacetKind::Dielectric { ior },
                specular: Rgb::ONE,
            }),
            ..Material::black()
        }
    }

    /// True when lobe selection depends on the fixed direction (Fresnel terms).
    #[inline]
    fn direction_dependent(&self) -> bool {
        self.ior.is_some() || self.rough.is_some() || self.thin_ior.is_some()
    }

    /// True when some lobe transmits (smooth, thin or rough dielectric).
    #[inline]
    fn transmits(&self) -> bool {
        self.ior.is_some() || self.thin_ior.is_some() || self.rough_transmits()
    }

    /// The microfacet part with its `specular` weight multiplied by the tint.
    #[inline]
    fn microfacet(&self, tint: &Tint) -> Option<Microfacet> {
        self.rough.map(|mf| Microfacet {
            specular: mf.specular * tint.specular,
            ..mf
        })
    }

    /// True when non-delta lobes also transmit (a rough dielectric).
    #[inline]
    fn rough_transmits(&self) -> bool {
        matches!(
            self.rough,
            Some(Microfacet {
                kind: MicrofacetKind::Dielectric { .. },
                ..
            })
        )
    }
}

/// The scattering components of a material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    Diffuse,
    Phong,
    /// The microfacet lobe (reflection, and refraction for rough dielectrics).
    Glossy,
    Reflect,
    Refract,
}

impl Lobe {
    /// True for lobes defined by a delta distribution.
    #[inline]
    pub fn is_delta(self) -> bool {
        match self {
            Lobe::Diffuse | Lobe::Phong | Lobe::Glossy => false,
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

/// Selection probabilities of the lobes (sum to 1 unless the material is black).
#[derive(Clone, Copy, Debug, Default)]
struct LobeProbs {
    diffuse: f32,
    phong: f32,
    glossy: f32,
    reflect: f32,
    refract: f32,
}

/// What depends on the fixed direction only: lobe selection, Fresnel terms, roulette.
#[derive(Clone, Copy, Debug, Default)]
struct DirTerms {
    probs: LobeProbs,
    /// Transmission 1 - F of a rough plastic's coat at the macro normal (1 otherwise).
    coat: f32,
    continuation: f32,
}

impl DirTerms {
    /// The terms for a fixed direction with local cosine `cos` (signed), the reflectances
    /// multiplied by `tint`.
    #[inline(always)]
    fn new(material: &Material, tint: &Tint, cos: f32) -> DirTerms {
        if !material.direction_dependent() {
            return DirTerms::fixed(material, tint);
        }
        DirTerms::dependent(material, tint, cos)
    }

    /// [`DirTerms::new`] for a material whose terms depend on the direction (kept out of
    /// line: the common plain materials take the short [`DirTerms::fixed`]).
    #[inline(never)]
    fn dependent(material: &Material, tint: &Tint, cos: f32) -> DirTerms {
        let fresnel = fresnel_fix(material, cos);
        let refracts = material.ior.is_some() || material.thin_ior.is_some();
        let diffuse = material.diffuse * tint.diffuse;
        let phong = material.phong * tint.specular;
        let mirror = material.mirror * tint.specular;
        let mut coat = 1.0;
        let mut glossy_reflect = Rgb::ZERO;
        let mut glossy_transmit = 0.0;
        if let Some(mf) = &material.microfacet(tint) {
            let c = cos.abs();
            match mf.kind {
                MicrofacetKind::Conductor { eta, k } => {
                    glossy_reflect = mf.specular
                        * Rgb::new(
                            fresnel_conductor(c, eta.x, k.x),
                            fresnel_conductor(c, eta.y, k.y),
                            fresnel_conductor(c, eta.z, k.z),
                        );
                }
                MicrofacetKind::Plastic { ior } => {
                    let f = fresnel_dielectric(c, Some(ior));
                    glossy_reflect = mf.specular * f;
                    coat = 1.0 - f;
                }
                MicrofacetKind::Dielectric { ior } => {
                    let f = fresnel_dielectric(cos, Some(ior));
                    glossy_reflect = mf.specular * f;
                    glossy_transmit = 1.0 - f;
                }
            }
        }
        let albedo_diffuse = luminance(diffuse) * coat;
        let albedo_phong = luminance(phong);
        let albedo_glossy = luminance(glossy_reflect) + glossy_transmit;
        let albedo_reflect = fresnel * luminance(mirror);
        let albedo_refract = if refracts { 1.0 - fresnel } else { 0.0 };
        let total = albedo_diffuse + albedo_phong + albedo_glossy + albedo_reflect + albedo_refract;
        let (probs, continuation) = if total < 1e-9 {
            (LobeProbs::default(), 0.0)
        } else {
            let inv = 1.0 / total;
            let probs = LobeProbs {
                diffuse: albedo_diffuse * inv,
                phong: albedo_phong * inv,
                glossy: albedo_glossy * inv,
                reflect: albedo_reflect * inv,
                refract: albedo_refract * inv,
            };
            // The spec's Russian roulette: max channel of the reflectances plus (1 - F);
            // the microfacet reflectance counts like the mirror's.
            let refract_term = if refracts { 1.0 - fresnel } else { 0.0 };
            let c = max_channel(diffuse * coat + phong + mirror * fresnel + glossy_reflect)
                + refract_term
                + glossy_transmit;
            (probs, c.clamp(0.0, 1.0))
        };
        DirTerms {
            probs,
            coat,
            continuation,
        }
    }

    /// [`DirTerms::new`] for a material whose terms do not depend on the direction (no
    /// index of refraction, no microfacet part: F = 1, coat 1, no glossy or refracted
    /// albedo): the same sums without their zero terms, so the same bits.
    #[inline(always)]
    fn fixed(material: &Material, tint: &Tint) -> DirTerms {
        let diffuse = material.diffuse * tint.diffuse;
        let phong = material.phong * tint.specular;
        let mirror = material.mirror * tint.specular;
        let albedo_diffuse = luminance(diffuse);
        let albedo_phong = luminance(phong);
        let albedo_reflect = luminance(mirror);
        let total = albedo_diffuse + albedo_phong + albedo_reflect;
        if total < 1e-9 {
            return DirTerms {
                probs: LobeProbs::default(),
                coat: 1.0,
                continuation: 0.0,
            };
        }
        let inv = 1.0 / total;
        let probs = LobeProbs {
            diffuse: albedo_diffuse * inv,
            phong: albedo_phong * inv,
            glossy: 0.0,
            reflect: albedo_reflect * inv,
            refract: 0.0,
        };
        let continuation = max_channel(diffuse + phong + mirror).clamp(0.0, 1.0);
        DirTerms {
            probs,
            coat: 1.0,
            continuation,
        }
    }
}

/// What every BSDF of a material shares, whatever the hit: for a material without
/// textures whose lobe selection does not depend on the direction, its
/// [`DirTerms::fixed`] (about a third of [`Bsdf::at`]'s work). The integrators compute
/// these once per iteration from the scene's materials, which cannot change while it
/// renders, and pass them to [`Bsdf::at_with`].
#[derive(Clone, Copy, Debug, Default)]
pub struct MaterialTerms {
    /// `None`: computed at every hit.
    fixed: Option<DirTerms>,
    /// With `fixed`: whether a flat hit gets the Lambertian fast path.
    lambert: bool,
}

impl MaterialTerms {
    /// The terms of `material`.
    pub fn of(material: &Material) -> MaterialTerms {
        if material.direction_dependent() || material.textures != MaterialTextures::default() {
            return MaterialTerms::default();
        }
        let t = DirTerms::fixed(material, &Tint::ONE);
        MaterialTerms {
            fixed: Some(t),
            lambert: MaterialTerms::lambert(material, &t),
        }
    }

    /// Whether the non-delta part with terms `t` is a plain Lambertian lobe (at a hit
    /// without shading normals: [`NonDelta::Lambert`]).
    #[inline(always)]
    fn lambert(material: &Material, t: &DirTerms) -> bool {
        t.probs.diffuse != 0.0
            && t.probs.phong == 0.0
            && material.rough.is_none()
            && !material.direction_dependent()
    }
}

/// A BSDF evaluated for a generated direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfEval {
    pub f: Rgb,
    /// |cos| between the generated direction and the normal.
    pub cos_gen: f32,
    pub pdf_fwd_w: f32,
    pub pdf_rev_w: f32,
    /// Russian-roulette continuation probability of the BSDF seen from the generated
    /// direction: the reverse walk's, to multiply `pdf_rev_w` with (it differs from
    /// [`Bsdf::continuation_prob`] where the continuation depends on the direction).
    pub continuation_rev: f32,
}

/// The sums of the non-delta lobes while [`Bsdf::eval_non_delta`] adds them up.
#[derive(Clone, Copy, Debug, Default)]
struct Lobes {
    f: Rgb,
    pdf_fwd_w: f32,
    pdf_rev_w: f32,
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub f: Rgb,
    pub dir: Vec3,
    pub cos_gen: f32,
    pub pdf_fwd_w: f32,
    pub pdf_rev_w: f32,
    /// As [`BsdfEval::continuation_rev`].
    pub continuation_rev: f32,
    pub lobe: Lobe,
}

/// A material at a surface point, seen from a fixed direction.
///
/// # Shading normals and the adjoint correction
/// The lobes are evaluated in the frame of the shading normal n_s; the geometric normal n_g
/// decides the sides (a pair of directions is a reflection or a transmission by n_g, and
/// one-sided lobes need the fixed direction on n_g's front) and is what [`Bsdf::normal`]
/// returns for ray offsets. A pair on which n_s and n_g disagree (one calls it a
/// reflection, the other a transmission) scatters nothing: no light leaks through the
/// surface, at the price of black spots at grazing angles. `cos_gen` and
/// [`Bsdf::cos_theta_fix`] are *geometric* cosines (|gen . n_g|, fix . n_g), so that the
/// integrators' geometry terms and area-measure pdfs stay those of the path integral, and
/// every value `f` is the shading BSDF f_s (evaluated with n_s) times a factor that makes
/// `f |gen . n_g|` the correct throughput (Veach's thesis, section 5.3), in this code's
/// direction convention (fix: the direction the walk arrived from; gen: the generated
/// one):
/// - `Transport::Radiance` (camera sub-paths, fix = towards the camera):
///   `f = f_s |gen . n_s| / |gen . n_g|`;
/// - `Transport::Importance` (light sub-paths, fix = towards the light):
///   `f = f_s |fix . n_s| / |fix . n_g|`, i.e. the radiance form times
///   `|fix . n_s| |gen . n_g| / (|fix . n_g| |gen . n_s|)` (Veach's factor with
///   w_o = fix, w_i = gen).
///
/// So the Importance BSDF of (fix a, gen b) equals the Radiance BSDF of (fix b, gen a) for
/// a reciprocal f_s: both light and camera sub-paths produce the same path throughput, and
/// merging (which evaluates the camera vertex's Radiance BSDF towards the photon) needs no
/// correction of its own. Delta lobes get the same factors. When n_s equals n_g the
/// factors are not applied at all (the results are bit-identical to a flat surface).
#[derive(Clone, Copy, Debug)]
pub struct Bsdf<'m> {
    material: &'m Material,
    /// The shading normal n_s (on the side of `normal_g`): the z axis of the shading frame
    /// (see [`Bsdf::frame`]).
    shading_normal: Vec3,
    /// [`Frame::quotient`] of `shading_normal`: the frame's other axes without a division.
    quotient: f32,
    local_fix: Vec3,
    /// The geometric normal (flipped with two-sided materials as the frame is).
    normal_g: Vec3,
    /// `normal_g` differs from `shading_normal` (in the padding: costs no space).
    shaded: bool,
    /// What [`Bsdf::evaluate`] has to sum (in the padding too).
    non_delta: NonDelta,
    /// The material's texture values at the hit.
    tint: Tint,
    probs: LobeProbs,
    /// Rough plastic coat transmission at the fixed direction (1 otherwise).
    coat: f32,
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
        Bsdf::at(material, ray_dir, &ShadingGeometry::flat(normal), transport)
    }

    /// The BSDF at a surface point described by `geo` (normals and texture coordinates;
    /// the material's textures are evaluated here), reached along `ray_dir`. `None` when
    /// the direction grazes the surface (geometric or shading normal).
    #[inline(always)]
    pub fn at(
        material: &'m Material,
        ray_dir: Vec3,
        geo: &ShadingGeometry,
        transport: Transport,
    ) -> Option<Bsdf<'m>> {
        Bsdf::at_with(
            material,
            &MaterialTerms::of(material),
            ray_dir,
            geo,
            transport,
        )
    }

    /// [`Bsdf::at`] with the material's [`MaterialTerms`] computed beforehand (the
    /// integrators compute them once per iteration): the same BSDF, bit for bit.
    #[inline(always)]
    pub fn at_with(
        material: &'m Material,
        terms: &MaterialTerms,
        ray_dir: Vec3,
        geo: &ShadingGeometry,
        transport: Transport,
    ) -> Option<Bsdf<'m>> {
        let (mut normal, mut shading) = (geo.normal, geo.shading_normal);
        // Compared once (flat geometry, the usual case, skips the rest of the set-up for
        // shading normals); negating both below keeps the answer.
        let mut shaded = shading != normal;
        if shaded && !(shading.dot(normal) > 0.0) {
            shading = normal;
            shaded = shading != normal; // false unless the normal is not a number
        }
        // Flat shading: the frame's quotient as the scene keeps it (a division less on
        // the critical path from one hit to the next).
        let mut quotient = geo.normal_quotient;
        if !shaded {
            shading = normal; // equal already, but for the signs of zeros
        }
        // Two-sided materials see the side the walk arrives from as the front.
        if material.two_sided && normal.dot(ray_dir) > 0.0 {
            normal = -normal;
            shading = -shading;
            // Exactly `Frame::quotient(-n)`: a sum's and a quotient's rounding are
            // symmetric in sign (and `copysign` maps -0 to -1 as it maps +0 to +1).
            quotient = -quotient;
        }
        if shaded {
            quotient = Frame::quotient(shading);
        }
        let frame = Frame::from_z_quotient(shading, quotient);
        let local_fix = frame.to_local(-ray_dir);
        if local_fix.z.abs() < EPS_COSINE {
            return None;
        }
        if shaded && local_fix.dot(frame.to_local(normal)).abs() < EPS_COSINE {
            return None;
        }
        let (tint, t, lambert) = match terms.fixed {
            Some(t) => (Tint::ONE, t, terms.lambert),
            None => {
                let tint = if material.textures == MaterialTextures::default() {
                    Tint::ONE
                } else {
                    Tint::at(&material.textures, geo.uv)
                };
                let t = DirTerms::new(material, &tint, local_fix.z);
                (tint, t, MaterialTerms::lambert(material, &t))
            }
        };
        Some(Bsdf {
            non_delta: if lambert && !shaded {
                NonDelta::Lambert
            } else {
                NonDelta::General
            },
            material,
            shading_normal: shading,
            quotient,
            local_fix,
            normal_g: normal,
            shaded,
            tint,
            probs: t.probs,
            coat: t.coat,
            continuation: t.continuation,
            transport,
        })
    }

    /// True when the walk arrives at the geometric back of a one-sided, opaque surface whose
    /// lobes all reflect on the front side only (diffuse and Phong): no direction evaluates
    /// to anything and nothing can be sampled, so the vertex takes part in no connection.
    /// A photon stored there could only be merged with points of the front side (the
    /// other side of a zero-thickness wall, or the adjacent wall at an edge), where it
    /// would leak light through the surface: light sub-paths end here unstored.
    #[inline]
    pub fn is_opaque_back(&self) -> bool {
        (self.probs.glossy == 0.0) & (self.probs.reflect == 0.0) & (self.probs.refract == 0.0)
            && self.material.rough.is_none()
            && !self.material.transmits()
            && !(self.cos_theta_fix() > 0.0)
    }

    /// True when every lobe is a delta lobe: the vertex can be neither connected nor merged.
    #[inline]
    pub fn is_delta(&self) -> bool {
        // Non-short-circuiting `&`: one branch where it is used, not three (the lobes vary
        // from one vertex to the next at random; a profile-guided build made each a branch).
        (self.probs.diffuse == 0.0) & (self.probs.phong == 0.0) & (self.probs.glossy == 0.0)
    }

    /// Russian-roulette continuation probability.
    #[inline]
    pub fn continuation_prob(&self) -> f32 {
        self.continuation
    }

    /// Cosine between the fixed direction and the geometric normal (signed).
    #[inline]
    pub fn cos_theta_fix(&self) -> f32 {
        cos_g(self.local_fix, self.local_ng())
    }

    /// The shading frame (z = n_s), rebuilt from its stored normal and quotient: the same
    /// bits as `Frame::from_z(n_s)`.
    #[inline]
    fn frame(&self) -> Frame {
        Frame::from_z_quotient(self.shading_normal, self.quotient)
    }

    /// The geometric normal in the shading frame, when it differs from n_s.
    #[inline]
    fn local_ng(&self) -> Option<Vec3> {
        if self.shaded {
            Some(self.frame().to_local(self.normal_g))
        } else {
            None
        }
    }

    /// Fresnel reflectance at the fixed direction (1 without an index of refraction), as
    /// [`DirTerms::new`] computes it.
    #[inline]
    fn fresnel(&self) -> f32 {
        fresnel_fix(self.material, self.local_fix.z)
    }

    /// The shading-normal factor of a value for local generated direction `gen` (see the
    /// type's documentation); `None` when n_s and n_g disagree on the pair's sides or
    /// `gen` grazes the geometric surface. Exactly 1 without a shading normal.
    #[inline]
    fn shading_factor(&self, gen: Vec3, ng: Option<Vec3>) -> Option<f32> {
        let Some(g) = ng else {
            return Some(1.0);
        };
        let fix = self.local_fix;
        let (cg_fix, cg_gen) = (fix.dot(g), gen.dot(g));
        if cg_gen.abs() < EPS_COSINE || (cg_fix * cg_gen < 0.0) != (fix.z * gen.z < 0.0) {
            return None;
        }
        Some(match self.transport {
            Transport::Radiance => gen.z.abs() / cg_gen.abs(),
            Transport::Importance => fix.z.abs() / cg_fix.abs(),
        })
    }

    /// The fixed direction in world space.
    #[inline]
    pub fn world_dir_fix(&self) -> Vec3 {
        self.frame().to_world(self.local_fix)
    }

    /// The geometric normal (flipped to the arrival side for two-sided materials).
    #[inline]
    pub fn normal(&self) -> Vec3 {
        self.normal_g
    }

    /// Probability of choosing a delta lobe when sampling.
    #[inline]
    pub fn delta_probability(&self) -> f32 {
        self.probs.reflect + self.probs.refract
    }

    /// Value and pdfs of the non-delta lobes for `world_gen`; `None` when zero.
    #[inline]
    pub fn evaluate(&self, world_gen: Vec3) -> Option<BsdfEval> {
        match self.non_delta {
            NonDelta::Lambert => self.eval_lambert(world_gen),
            NonDelta::General => self.eval_general(world_gen),
        }
    }

    /// [`Bsdf::evaluate`] of a BSDF whose only non-delta lobe is the Lambertian one, with
    /// flat shading: the same operations as [`Bsdf::eval_non_delta`] takes for it (the
    /// same bits), without the frame (only the generated direction's cosine is needed),
    /// the other lobes' tests and the reverse terms' selection.
    #[inline(always)]
    fn eval_lambert(&self, world_gen: Vec3) -> Option<BsdfEval> {
        // `Frame::to_local(world_gen).z`: the frame's z axis is the normal.
        let cos = world_gen.dot(self.shading_normal);
        let fix = self.local_fix;
        // Both directions on the front side (and not grazing), as `eval_non_delta` asks.
        if (fix.z < EPS_COSINE) | (cos < EPS_COSINE) {
            return None;
        }
        let f = self.material.diffuse * self.tint.diffuse * (self.coat * self.coat * INV_PI);
        if zero(f) {
            return None;
        }
        Some(BsdfEval {
            f,
            cos_gen: cos.abs(),
            pdf_fwd_w: self.probs.diffuse * cos * INV_PI,
            pdf_rev_w: self.probs.diffuse * fix.z * INV_PI,
            continuation_rev: self.continuation,
        })
    }

    /// [`Bsdf::evaluate`] for any BSDF.
    #[inline(always)]
    fn eval_general(&self, world_gen: Vec3) -> Option<BsdfEval> {
        let frame = self.frame();
        let gen = frame.to_local(world_gen);
        let ng = if self.shaded {
            Some(frame.to_local(self.normal_g))
        } else {
            None
        };
        self.eval_non_delta(gen, ng)
    }

    /// All non-delta lobes for local direction `gen` (shared by `evaluate` and `sample`,
    /// so that pdfs agree bit for bit whichever way they are computed: MIS needs that);
    /// `ng`: [`Bsdf::local_ng`].
    #[inline(always)]
    fn eval_non_delta(&self, gen: Vec3, ng: Option<Vec3>) -> Option<BsdfEval> {
        if gen.z * self.local_fix.z < 0.0 && !self.material.rough_transmits() {
            return None;
        }
        let factor = self.shading_factor(gen, ng)?;
        if ng.is_some() && !self.material.transmits() && !(cos_g(self.local_fix, ng) > 0.0) {
            return None; // one-sided lobes seen from the geometric back side
        }
        // The sums live in a local accumulator, the result is assembled once at the end:
        // building the returned value field by field in memory made its copy-out miss
        // store forwarding (a third of this function's time, measured).
        let mut e = Lobes::default();
        // The BSDF seen from the generated direction, for the reverse pdfs.
        let rev = if self.material.direction_dependent() {
            DirTerms::new(self.material, &self.tint, gen.z)
        } else {
            DirTerms {
                probs: self.probs,
                coat: self.coat,
                continuation: self.continuation,
            }
        };
        // Diffuse and Phong reflect on the front side only.
        if !((self.local_fix.z < EPS_COSINE) | (gen.z < EPS_COSINE)) {
            if self.probs.diffuse != 0.0 {
                self.eval_diffuse(gen, &rev, &mut e);
            }
            if self.probs.phong != 0.0 {
                self.eval_phong(gen, &rev, &mut e);
            }
        }
        if self.material.rough.is_some() {
            if let Some(g) = self.eval_glossy(gen, &rev) {
                e.pdf_fwd_w += g.pdf_fwd_w;
                e.pdf_rev_w += g.pdf_rev_w;
                e.f += g.f;
            }
        }
        if zero(e.f) {
            return None;
        }
        if ng.is_some() {
            e.f *= factor;
        }
        Some(BsdfEval {
            f: e.f,
            cos_gen: cos_g(gen, ng).abs(),
            pdf_fwd_w: e.pdf_fwd_w,
            pdf_rev_w: e.pdf_rev_w,
            continuation_rev: rev.continuation,
        })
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
    /// Always inlined (into the walks' scatter step), as a profile-guided build chose
    /// before its budget moved.
    #[inline(always)]
    pub fn sample(&self, rnd: Vec3) -> Option<BsdfSample> {
        let p = self.probs;
        if self.non_delta == NonDelta::Lambert && rnd.z < p.diffuse {
            return self.sample_lambert(glam::Vec2::new(rnd.x, rnd.y));
        }
        let lobe = if rnd.z < p.diffuse {
            Lobe::Diffuse
        } else if rnd.z < p.diffuse + p.phong {
            Lobe::Phong
        } else if rnd.z < p.diffuse + p.phong + p.glossy {
            Lobe::Glossy
        } else if rnd.z < p.diffuse + p.phong + p.glossy + p.reflect {
            Lobe::Reflect
        } else if p.refract > 0.0 {
            Lobe::Refract
        } else {
            return None;
        };
        let u = glam::Vec2::new(rnd.x, rnd.y);
        let fix = self.local_fix;
        // The frame is rebuilt where needed rather than kept across the evaluation.
        let ng = self.local_ng();
        let (gen, f, pdf_fwd_w, pdf_rev_w, continuation_rev) = match lobe {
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
                // Evaluate all non-delta lobes exactly as `evaluate` does.
                let e = self.eval_non_delta(gen, ng)?;
                if e.pdf_fwd_w <= 0.0 {
                    return None;
                }
                (gen, e.f, e.pdf_fwd_w, e.pdf_rev_w, e.continuation_rev)
            }
            Lobe::Glossy => {
                let mf = self.material.microfacet(&self.tint)?;
                let start = p.diffuse + p.phong;
                let sel = ((rnd.z - start) / p.glossy).clamp(0.0, 1.0);
                let gen = mf.sample(fix, u, sel)?;
                // Evaluate the direction as `evaluate` will see it (from world space), so
                // that values and pdfs agree bit for bit.
                let frame = self.frame();
                let dir = frame.to_world(gen);
                let e = self.eval_non_delta(frame.to_local(dir), ng)?;
                if e.pdf_fwd_w <= 0.0 || e.cos_gen < EPS_COSINE {
                    return None;
                }
                return Some(BsdfSample {
                    f: e.f,
                    dir,
                    cos_gen: e.cos_gen,
                    pdf_fwd_w: e.pdf_fwd_w,
                    pdf_rev_w: e.pdf_rev_w,
                    continuation_rev: e.continuation_rev,
                    lobe,
                });
            }
            Lobe::Reflect => {
                let gen = reflect_local(fix);
                let f = self.material.mirror
                    * self.tint.specular
                    * (self.fresnel() / gen.z.abs() * self.shading_factor(gen, ng)?);
                (gen, f, p.reflect, p.reflect, self.continuation_from(gen))
            }
            Lobe::Refract if self.material.thin_ior.is_some() => {
                // Straight through the sheet.
                let gen = -fix;
                let f = Rgb::splat(
                    (1.0 - self.fresnel()) / gen.z.abs() * self.shading_factor(gen, ng)?,
                );
                (gen, f, p.refract, p.refract, self.continuation_from(gen))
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
                let f = Rgb::splat(
                    (1.0 - self.fresnel()) * scale / cos_t.abs() * self.shading_factor(gen, ng)?,
                );
                (gen, f, p.refract, p.refract, self.continuation_from(gen))
            }
        };
        let cos_gen = cos_g(gen, ng).abs();
        if cos_gen < EPS_COSINE {
            return None;
        }
        Some(BsdfSample {
            f,
            dir: self.frame().to_world(gen),
            cos_gen,
            pdf_fwd_w,
            pdf_rev_w,
            continuation_rev,
            lobe,
        })
    }

    /// [`Bsdf::sample`] of the Lambertian lobe of a BSDF whose only non-delta lobe it is
    /// ([`NonDelta::Lambert`]), as [`Bsdf::eval_lambert`] is of [`Bsdf::evaluate`]: the
    /// operations the general path takes for it (the same bits), without the other
    /// lobes' tests and the reverse terms' selection (the fixed direction's: the material
    /// does not depend on the direction) and without the shading-normal factor (flat).
    #[inline(always)]
    fn sample_lambert(&self, u: glam::Vec2) -> Option<BsdfSample> {
        let fix = self.local_fix;
        if fix.z < EPS_COSINE {
            return None;
        }
        let gen = cos_hemisphere(u).0;
        // `eval_non_delta`'s tests: opposite sides (no rough transmission here), then the
        // front-side test that leaves the sums at zero, hence `None`.
        if (gen.z * fix.z < 0.0) | (gen.z < EPS_COSINE) {
            return None;
        }
        // Its sums start at zero (`0.0 + x` keeps the bits of a negative zero's sum).
        let pdf_fwd_w = 0.0 + self.probs.diffuse * gen.z * INV_PI;
        let pdf_rev_w = 0.0 + self.probs.diffuse * fix.z * INV_PI;
        let f = Rgb::ZERO
            + self.material.diffuse * self.tint.diffuse * (self.coat * self.coat * INV_PI);
        if zero(f) | (pdf_fwd_w <= 0.0) {
            return None;
        }
        let cos_gen = gen.z.abs();
        if cos_gen < EPS_COSINE {
            return None;
        }
        Some(BsdfSample {
            f,
            dir: self.frame().to_world(gen),
            cos_gen,
            pdf_fwd_w,
            pdf_rev_w,
            continuation_rev: self.continuation,
            lobe: Lobe::Diffuse,
        })
    }

    /// Russian-roulette continuation of the BSDF seen from the local direction `gen`.
    fn continuation_from(&self, gen: Vec3) -> f32 {
        if self.material.direction_dependent() {
            DirTerms::new(self.material, &self.tint, gen.z).continuation
        } else {
            self.continuation
        }
    }

    /// Adds the Lambertian lobe's value and pdfs for local direction `gen` (both
    /// directions on the front side); `rev`: the terms of the BSDF seen from `gen`.
    #[inline]
    fn eval_diffuse(&self, gen: Vec3, rev: &DirTerms, e: &mut Lobes) {
        let fix = self.local_fix;
        e.pdf_fwd_w += self.probs.diffuse * gen.z * INV_PI;
        e.pdf_rev_w += rev.probs.diffuse * fix.z * INV_PI;
        e.f += self.material.diffuse * self.tint.diffuse * (self.coat * rev.coat * INV_PI);
    }

    /// Adds the Phong lobe's value and pdfs, as [`Bsdf::eval_diffuse`].
    #[inline]
    fn eval_phong(&self, gen: Vec3, rev: &DirTerms, e: &mut Lobes) {
        let n = self.material.phong_exponent;
        let cos_r = reflect_local(self.local_fix).dot(gen);
        if cos_r <= EPS_PHONG {
            return;
        }
        // One power for both the pdf and the value; the lobe is symmetric in the two
        // directions.
        let cn = pow_exponent(cos_r, n);
        let pdf = self.probs.phong * (n + 1.0) * cn * (0.5 * INV_PI);
        e.pdf_fwd_w += pdf;
        e.pdf_rev_w += rev.probs.phong * (n + 1.0) * cn * (0.5 * INV_PI);
        e.f += self.material.phong * self.tint.specular * ((n + 2.0) * 0.5 * INV_PI * cn);
    }

    /// The microfacet lobe's value and weighted pdfs for local direction `gen`, any sides
    /// (`None` when zero); `rev` as for [`Bsdf::eval_diffuse`]. Not inlined: its two
    /// microfacet evaluations would weigh on the diffuse and Phong path of
    /// [`Bsdf::eval_non_delta`].
    #[inline(never)]
    fn eval_glossy(&self, gen: Vec3, rev: &DirTerms) -> Option<Lobes> {
        if self.probs.glossy == 0.0 && rev.probs.glossy == 0.0 {
            return None;
        }
        let mf = self.material.microfacet(&self.tint)?;
        let fix = self.local_fix;
        let (f, pdf_fwd) = mf.eval(fix, gen, self.transport);
        if f == Rgb::ZERO {
            return None;
        }
        let (_, pdf_rev) = mf.eval(gen, fix, self.transport);
        Some(Lobes {
            f,
            pdf_fwd_w: self.probs.glossy * pdf_fwd,
            pdf_rev_w: rev.probs.glossy * pdf_rev,
        })
    }
}

/// What a BSDF's non-delta lobes are, for [`Bsdf::evaluate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NonDelta {
    /// Only the Lambertian lobe (any delta lobes besides), flat shading, no
    /// direction-dependent terms: the common diffuse wall.
    Lambert,
    /// Anything else.
    General,
}

/// `c == Rgb::ZERO` without short-circuiting (glam's `==` branches on each channel; here
/// the channels are compared together and the caller branches once).
#[inline(always)]
fn zero(c: Rgb) -> bool {
    (c.x == 0.0) & (c.y == 0.0) & (c.z == 0.0)
}

/// Cosine between local direction `v` and the geometric normal (signed); `ng`: the
/// geometric normal in the shading frame where it differs from the shading normal (z).
#[inline]
fn cos_g(v: Vec3, ng: Option<Vec3>) -> f32 {
    match ng {
        None => v.z,
        Some(g) => v.dot(g),
    }
}

/// Fresnel reflectance of a material's smooth or thin dielectric for a direction with
/// local cosine `cos` (signed); 1 without an index of refraction.
#[inline]
fn fresnel_fix(material: &Material, cos: f32) -> f32 {
    match material.thin_ior {
        Some(ior) => thin_reflectance(cos.abs(), ior),
        None => fresnel_dielectric(cos, material.ior),
    }
}

/// `x^n` for a Phong exponent: repeated squaring for integral exponents (the common
/// case), `powf` otherwise.
#[inline]
fn pow_exponent(x: f32, n: f32) -> f32 {
    if n == n.trunc() && (0.0..=4096.0).contains(&n) {
        powi_by_squaring(x, n as u32)
    } else {
        x.powf(n)
    }
}

/// `x^n` by repeated squaring, inline: the multiplications of `f32::powi` (compiler-rt's
/// `__powisf2`) in the same order, so the same bits without the call.
#[inline]
fn powi_by_squaring(mut x: f32, mut n: u32) -> f32 {
    let mut r = 1.0f32;
    loop {
        if n & 1 != 0 {
            r *= x;
        }
        n >>= 1;
        if n == 0 {
            return r;
        }
        x *= x;
    }
}

/// Mirror direction about the local normal.
#[inline]
fn reflect_local(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, -v.y, v.z)
}

/// Unpolarised Fresnel reflectance of a conductor with complex index `eta + i k` (relative
/// to the outside) for an incident cosine `cos_i` in (0, 1] (PBRT's exact form).
pub fn fresnel_conductor(cos_i: f32, eta: f32, k: f32) -> f32 {
    let c = cos_i.clamp(0.0, 1.0);
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let (eta2, k2) = (eta * eta, k * k);
    let t0 = eta2 - k2 - s2;
    let a2b2 = (t0 * t0 + 4.0 * eta2 * k2).max(0.0).sqrt();
    let t1 = a2b2 + c2;
    let a = (0.5 * (a2b2 + t0)).max(0.0).sqrt();
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    let r = 0.5 * (rp + rs);
    if r.is_finite() {
        r.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Reflectance of a thin dielectric sheet of index `ior` for |cos| `cos_abs`: the
/// interface's R plus all internally reflected paths, R + T^2 R / (1 - R^2) = 2 R / (1 + R)
/// with T = 1 - R (Mitsuba 3's `thindielectric`); 1 at total internal reflection.
pub fn thin_reflectance(cos_abs: f32, ior: f32) -> f32 {
    let r = fresnel_dielectric(cos_abs, Some(ior));
    if r >= 1.0 {
        1.0
    } else {
        2.0 * r / (1.0 + r)
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    const WHITE: f32 = 0.803922;
    const GLASS_IOR: f32 = 1.6;

    fn white() -> Material {
        Material::lambert(Rgb::splat(WHITE))
    }

    /// The spec's glossy material with a chosen exponent (the spec's is 90).
    fn glossy(n: f32) -> Material {
        Material::glossy(Rgb::splat(0.1), Rgb::splat(0.7), n)
    }

    fn pure_phong(rho: f32, n: f32) -> Material {
        Material::glossy(Rgb::ZERO, Rgb::splat(rho), n)
    }

    /// A tilted normal, so that the local frames are not axis aligned.
    fn test_normal() -> Vec3 {
        Vec3::new(0.3, -0.5, 0.8).normalize()
    }

    /// Unit world direction at `theta_deg` from `normal` (beyond 90 degrees: the back side).
    fn dir_at(normal: Vec3, theta_deg: f32, phi: f32) -> Vec3 {
        let t = theta_deg.to_radians();
        Frame::from_z(normal)
            .to_world(Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos()))
            .normalize()
    }

    /// The BSDF seen from fixed direction `fix` (the ray travels along `-fix`).
    fn bsdf_from(m: &Material, fix: Vec3, normal: Vec3, transport: Transport) -> Bsdf<'_> {
        Bsdf::new(m, -fix, normal, transport).expect("non-grazing fixed direction")
    }

    fn rel_close(a: f32, b: f32, rel: f32) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs()) + f32::MIN_POSITIVE
    }

    fn rgb_close(a: Rgb, b: Rgb, rel: f32) -> bool {
        rel_close(a.x, b.x, rel) && rel_close(a.y, b.y, rel) && rel_close(a.z, b.z, rel)
    }

    /// Upper quantile of the chi-square distribution with `dof` degrees of freedom at
    /// significance 1e-3, by the Wilson-Hilferty cube-root normal approximation.
    fn chi2_threshold(dof: usize) -> f64 {
        const Z_1E3: f64 = 3.090_232_3; // standard normal quantile at 1 - 1e-3
        let k = dof as f64;
        let a = 2.0 / (9.0 * k);
        k * (1.0 - a + Z_1E3 * a.sqrt()).powi(3)
    }

    /// Pearson's statistic after pooling every cell with expected count < 5 into one cell
    /// (merged into the smallest regular cell if the pool itself stays below 5).
    /// Returns (statistic, degrees of freedom).
    fn chi2_pooled(observed: &[f64], expected: &[f64]) -> (f64, usize) {
        let mut cells: Vec<(f64, f64)> = Vec::new();
        let (mut pool_o, mut pool_e) = (0.0, 0.0);
        for (&o, &e) in observed.iter().zip(expected) {
            if e < 5.0 {
                pool_o += o;
                pool_e += e;
            } else {
                cells.push((o, e));
            }
        }
        if pool_o > 0.0 || pool_e > 0.0 {
            if pool_e >= 5.0 || cells.is_empty() {
                cells.push((pool_o, pool_e));
            } else {
                let i = (0..cells.len())
                    .min_by(|&a, &b| cells[a].1.total_cmp(&cells[b].1))
                    .unwrap();
                cells[i].0 += pool_o;
                cells[i].1 += pool_e;
            }
        }
        assert!(cells.len() >= 2, "too few cells for a chi-square test");
        let stat = cells
            .iter()
            .map(|&(o, e)| {
                if e > 0.0 {
                    (o - e) * (o - e) / e
                } else {
                    f64::INFINITY
                }
            })
            .sum();
        (stat, cells.len() - 1)
    }

    const N_THETA: usize = 20;
    const N_PHI: usize = 40;
    /// Sub-cells per bin side for the midpoint-rule integration of the pdf.
    const SUB: usize = 16;

    /// Chi-square goodness-of-fit of `sample` against `pdf` for one material and one fixed
    /// direction at `theta_fix_deg` from the normal.
    ///
    /// Generated directions are binned on the front hemisphere of the local frame
    /// (20 theta x 40 phi bins), plus one cell for rejected samples (`None`). Expected
    /// counts: N times the pdf integrated over each bin with a 16 x 16 midpoint rule
    /// (exact solid angle per sub-cell); the rejected cell expects N (1 - integral).
    /// Also checks that each sample's value and pdfs agree with `evaluate` and that the
    /// acceptance fraction equals the pdf's integral within 5 binomial sigma (plus 2e-4
    /// for the quadrature: the midpoint rule's error, ~h^2/24 times the lobe's relative
    /// curvature ~n, is below 1e-4 for n = 90 with h = 0.28 degrees). Significance 1e-3
    /// per case: the seeds are fixed, so a correct implementation passes deterministically;
    /// the threshold says how unlikely a failure would be for another seed.
    fn chi2_case(m: &Material, theta_fix_deg: f32, n: usize, seed: u64) {
        chi2_case_on(m, theta_fix_deg, n, seed, false)
    }

    /// `chi2_case`, with `full_sphere` binning the whole sphere (2 N_THETA theta bins) for
    /// BSDFs that transmit; the fixed direction may then lie on the back side.
    fn chi2_case_on(m: &Material, theta_fix_deg: f32, n: usize, seed: u64, full_sphere: bool) {
        use std::f64::consts::PI as PI64;
        let normal = test_normal();
        let frame = Frame::from_z(normal);
        let fix = dir_at(normal, theta_fix_deg, 0.7);
        let bsdf = bsdf_from(m, fix, normal, Transport::Radiance);
        let n_theta = if full_sphere { 2 * N_THETA } else { N_THETA };
        let dtheta = 0.5 * PI64 / N_THETA as f64;
        let dphi = 2.0 * PI64 / N_PHI as f64;
        let cells = n_theta * N_PHI;
        let mut observed = vec![0.0f64; cells + 1];
        let mut rng = Rng::new(seed, 1, theta_fix_deg.to_bits() as u64);
        for _ in 0..n {
            let Some(s) = bsdf.sample(rng.next_vec3()) else {
                observed[cells] += 1.0;
                continue;
            };
            assert!(!s.lobe.is_delta());
            let e = bsdf
                .evaluate(s.dir)
                .expect("sampled direction must evaluate to non-zero");
            // Re-deriving the local direction from the world one moves it by ~1e-7,
            // hence the small absolute allowance (grazing cosines).
            let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * a.abs().max(b.abs()) + 1e-6;
            assert!(
                close(e.pdf_fwd_w, s.pdf_fwd_w)
                    && close(e.pdf_rev_w, s.pdf_rev_w)
                    && close(e.f.x, s.f.x)
                    && close(e.f.y, s.f.y)
                    && close(e.f.z, s.f.z),
                "sample {s:?} disagrees with evaluate {e:?} (fix {:?}, gen {:?})",
                bsdf.local_fix,
                frame.to_local(s.dir)
            );
            let local = frame.to_local(s.dir);
            assert!(
                full_sphere || local.z > 0.0,
                "reflection below the surface: {local:?}"
            );
            let theta = (local.z.clamp(-1.0, 1.0) as f64).acos();
            let phi = (local.y as f64).atan2(local.x as f64) + PI64;
            let i = ((theta / dtheta) as usize).min(n_theta - 1);
            let j = ((phi / dphi) as usize).min(N_PHI - 1);
            observed[i * N_PHI + j] += 1.0;
        }
        let mut expected = vec![0.0f64; cells + 1];
        // Transmitted lobes are narrower (compressed by refraction): finer quadrature.
        let sub = if full_sphere { 3 * SUB } else { SUB };
        let (ht, hp) = (dtheta / sub as f64, dphi / sub as f64);
        let mut integral = 0.0;
        for i in 0..n_theta {
            for j in 0..N_PHI {
                let mut p = 0.0;
                for a in 0..sub {
                    let t0 = i as f64 * dtheta + a as f64 * ht;
                    let (tm, omega) = (t0 + 0.5 * ht, (t0.cos() - (t0 + ht).cos()) * hp);
                    for b in 0..sub {
                        let ph = j as f64 * dphi + (b as f64 + 0.5) * hp - PI64;
                        let local = Vec3::new(
                            (tm.sin() * ph.cos()) as f32,
                            (tm.sin() * ph.sin()) as f32,
                            tm.cos() as f32,
                        );
                        p += bsdf.pdf(frame.to_world(local), false) as f64 * omega;
                    }
                }
                integral += p;
                expected[i * N_PHI + j] = p * n as f64;
            }
        }
        expected[cells] = (1.0 - integral).max(0.0) * n as f64;
        let accepted = 1.0 - observed[cells] / n as f64;
        let q = integral.clamp(0.0, 1.0);
        let sigma = (q * (1.0 - q) / n as f64).sqrt();
        assert!(
            (accepted - integral).abs() <= 5.0 * sigma + 2e-4,
            "{m:?} at {theta_fix_deg} deg: accepted {accepted}, pdf integral {integral}"
        );
        let (stat, dof) = chi2_pooled(&observed, &expected);
        let limit = chi2_threshold(dof);
        assert!(
            stat < limit,
            "{m:?} at {theta_fix_deg} deg: chi2 {stat} >= {limit} (dof {dof})"
        );
    }

    const FIX_ANGLES: [f32; 3] = [0.0, 45.0, 80.0];

    /// Chi-square fit of Lambert sampling to its pdf at normal, 45 degree and 80 degree
    /// incidence (200k samples, significance 1e-3 per case, see `chi2_case`).
    #[test]
    fn chi2_lambert() {
        for (k, &t) in FIX_ANGLES.iter().enumerate() {
            chi2_case(&white(), t, 200_000, 10 + k as u64);
        }
    }

    /// Chi-square fit for the spec's glossy mixture (Lambert 0.1 + Phong 0.7) at exponents
    /// 1, 10 and 90, at three incidence angles; at 80 degrees part of the Phong lobe lies
    /// below the horizon, so the acceptance check matters (see `chi2_case`).
    #[test]
    fn chi2_glossy_mixture() {
        for (e, &n) in [1.0f32, 10.0, 90.0].iter().enumerate() {
            for (k, &t) in FIX_ANGLES.iter().enumerate() {
                chi2_case(&glossy(n), t, 200_000, 20 + 3 * e as u64 + k as u64);
            }
        }
    }

    /// Chi-square fit for a pure Phong lobe (reflectance 0.8) at exponents 1, 10 and 90 and
    /// three incidence angles; samples below the horizon are rejected and must match the
    /// missing pdf mass (see `chi2_case`).
    #[test]
    fn chi2_pure_phong() {
        for (e, &n) in [1.0f32, 10.0, 90.0].iter().enumerate() {
            for (k, &t) in FIX_ANGLES.iter().enumerate() {
                chi2_case(
                    &pure_phong(0.8, n),
                    t,
                    200_000,
                    40 + 3 * e as u64 + k as u64,
                );
            }
        }
    }

    /// Independent Fresnel reflectance (f64, written with n1/n2 and Snell's law).
    fn fresnel_reference(cos_signed: f64, ior: f64) -> f64 {
        let (n1, n2, ci) = if cos_signed >= 0.0 {
            (1.0, ior, cos_signed)
        } else {
            (ior, 1.0, -cos_signed)
        };
        let st = n1 / n2 * (1.0 - ci * ci).max(0.0).sqrt();
        if st >= 1.0 {
            return 1.0;
        }
        let ct = (1.0 - st * st).sqrt();
        let rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
        let rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
        0.5 * (rs * rs + rp * rp)
    }

    /// `fresnel_dielectric` against an independent f64 implementation over the whole range
    /// of signed cosines (1e-5 absolute: f32 rounding), the normal-incidence value
    /// ((n-1)/(n+1))^2, total internal reflection beyond the critical angle, and 1 without
    /// an index of refraction.
    #[test]
    fn fresnel_matches_reference() {
        for k in 0..=2000 {
            let c = -1.0 + k as f32 / 1000.0;
            let f = fresnel_dielectric(c, Some(GLASS_IOR));
            let r = fresnel_reference(c as f64, GLASS_IOR as f64);
            assert!((f as f64 - r).abs() < 1e-5, "cos {c}: {f} vs {r}");
            assert!((0.0..=1.0).contains(&f));
        }
        let f0 = ((GLASS_IOR - 1.0) / (GLASS_IOR + 1.0)).powi(2);
        assert!((fresnel_dielectric(1.0, Some(GLASS_IOR)) - f0).abs() < 1e-6);
        assert!((fresnel_dielectric(-1.0, Some(GLASS_IOR)) - f0).abs() < 1e-6);
        let critical = (1.0 / GLASS_IOR).asin();
        assert_eq!(
            fresnel_dielectric(-(critical + 0.01).cos(), Some(GLASS_IOR)),
            1.0
        );
        assert!(fresnel_dielectric(-(critical - 0.01).cos(), Some(GLASS_IOR)) < 1.0);
        assert_eq!(fresnel_dielectric(0.3, None), 1.0);
    }

    /// Glass (ior 1.6) from outside and from inside, including beyond the critical angle
    /// (38.7 degrees inside): the fraction of `Reflect` samples matches the reference
    /// Fresnel F within 5 binomial sigma (TIR: every sample reflects); reflections are the
    /// exact mirror direction; refractions are coplanar, on the other side and obey
    /// Snell's law (1e-5); pdfs are the selection probabilities F and 1 - F; weights
    /// f cos / pdf are 1 for reflection and for Importance refraction, and
    /// (n_fixed / n_generated)^2 for Radiance refraction (1e-5 relative); `evaluate` never
    /// returns the delta lobes.
    #[test]
    fn glass_reflect_refract_split() {
        let normal = test_normal();
        let m = Material::glass(GLASS_IOR);
        let n = 50_000usize;
        // Angles of the fixed direction to the normal; > 90: inside the glass.
        let angles = [
            0.0f32, 30.0, 60.0, 85.0, 180.0, 160.0, 145.0, 142.0, 140.0, 120.0, 95.0,
        ];
        for (k, &theta) in angles.iter().enumerate() {
            for transport in [Transport::Radiance, Transport::Importance] {
                let fix = dir_at(normal, theta, 1.9);
                let bsdf = bsdf_from(&m, fix, normal, transport);
                assert!(bsdf.is_delta());
                assert!((bsdf.delta_probability() - 1.0).abs() < 1e-6);
                let cos_fix = fix.dot(normal);
                let inside = cos_fix < 0.0;
                let f_ref = fresnel_reference(cos_fix as f64, GLASS_IOR as f64);
                let (n_fix, n_gen) = if inside {
                    (GLASS_IOR, 1.0)
                } else {
                    (1.0, GLASS_IOR)
                };
                let mirror = (2.0 * cos_fix * normal - fix).normalize();
                let fix_tangent = fix - cos_fix * normal;
                let sin_fix = fix_tangent.length();
                let mut rng = Rng::new(7, k as u64, transport as u64);
                let mut reflected = 0usize;
                for _ in 0..n {
                    let s = bsdf.sample(rng.next_vec3()).expect("glass always scatters");
                    assert!(bsdf.evaluate(s.dir).is_none());
                    assert!((s.cos_gen - s.dir.dot(normal).abs()).abs() < 1e-5);
                    let w = s.f * s.cos_gen / s.pdf_fwd_w;
                    match s.lobe {
                        Lobe::Reflect => {
                            reflected += 1;
                            assert!((s.dir - mirror).length() < 1e-5, "{s:?} vs {mirror}");
                            assert!(rel_close(s.pdf_fwd_w, f_ref as f32, 1e-4));
                            assert!(rgb_close(w, Rgb::ONE, 1e-5), "reflect weight {w}");
                        }
                        Lobe::Refract => {
                            let cos_gen = s.dir.dot(normal);
                            assert!(cos_gen * cos_fix < 0.0, "refraction on the same side");
                            let gen_tangent = s.dir - cos_gen * normal;
                            // Snell: n_fix sin_fix = n_gen sin_gen.
                            let snell = n_fix * sin_fix - n_gen * gen_tangent.length();
                            assert!(snell.abs() < 1e-5, "Snell violated by {snell}");
                            // Coplanar, tangential parts opposite.
                            assert!(fix.cross(normal).dot(s.dir).abs() < 1e-5);
                            assert!(gen_tangent.dot(fix_tangent) <= 1e-6);
                            assert!(rel_close(s.pdf_fwd_w, (1.0 - f_ref) as f32, 1e-4));
                            let expect = match transport {
                                Transport::Importance => 1.0,
                                Transport::Radiance => (n_fix / n_gen).powi(2),
                            };
                            assert!(
                                rgb_close(w, Rgb::splat(expect), 1e-5),
                                "refract weight {w}, expected {expect}"
                            );
                        }
                        other => panic!("glass sampled {other:?}"),
                    }
                }
                let frac = reflected as f64 / n as f64;
                let sigma = (f_ref * (1.0 - f_ref) / n as f64).sqrt();
                assert!(
                    (frac - f_ref).abs() <= 5.0 * sigma + 1e-6,
                    "theta {theta}: reflected {frac}, Fresnel {f_ref}"
                );
                if f_ref == 1.0 {
                    assert_eq!(
                        reflected, n,
                        "total internal reflection must always reflect"
                    );
                }
            }
        }
    }

    /// Reciprocity of the non-delta lobes for random front-side pairs (a, b), half of
    /// them with b sampled from the BSDF so that narrow Phong lobes are exercised:
    /// f(fix=a, gen=b) == f(fix=b, gen=a) (1e-4 relative; both sides compute the same
    /// products), pdf_rev_w(a->b) == pdf_fwd_w(b->a) and vice versa (1e-4 relative),
    /// `pdf(.., true)` agrees with `evaluate`, and Importance transport gives the same
    /// values as Radiance.
    #[test]
    fn reciprocity_of_diffuse_and_phong() {
        let normal = test_normal();
        let frame = Frame::from_z(normal);
        let materials = [
            white(),
            Material::lambert(Rgb::new(0.156863, 0.803922, 0.172549)),
            glossy(1.0),
            glossy(10.0),
            glossy(90.0),
            pure_phong(0.7, 10.0),
            pure_phong(0.7, 90.0),
        ];
        let mut rng = Rng::new(99, 0, 0);
        let front = |rng: &mut Rng| loop {
            let mut d = uniform_sphere(rng.next_vec2()).0;
            d.z = d.z.abs();
            if d.z > 1e-2 {
                return frame.to_world(d);
            }
        };
        for m in &materials {
            let mut nonzero = 0;
            for k in 0..4000 {
                let a = front(&mut rng);
                let bsdf_a = bsdf_from(m, a, normal, Transport::Radiance);
                let b = if k % 2 == 0 {
                    front(&mut rng)
                } else {
                    match bsdf_a.sample(rng.next_vec3()) {
                        Some(s) if s.dir.dot(normal) > 1e-2 => s.dir,
                        _ => continue,
                    }
                };
                let bsdf_b = bsdf_from(m, b, normal, Transport::Radiance);
                let (ea, eb) = match (bsdf_a.evaluate(b), bsdf_b.evaluate(a)) {
                    (Some(ea), Some(eb)) => (ea, eb),
                    (None, None) => continue,
                    (ea, eb) => panic!("{m:?}: only one direction evaluates: {ea:?} {eb:?}"),
                };
                nonzero += 1;
                assert!(rgb_close(ea.f, eb.f, 1e-4), "{m:?}: f {} vs {}", ea.f, eb.f);
                assert!(rel_close(ea.pdf_rev_w, eb.pdf_fwd_w, 1e-4), "{ea:?} {eb:?}");
                assert!(rel_close(ea.pdf_fwd_w, eb.pdf_rev_w, 1e-4), "{ea:?} {eb:?}");
                assert_eq!(bsdf_a.pdf(b, false), ea.pdf_fwd_w);
                assert_eq!(bsdf_a.pdf(b, true), ea.pdf_rev_w);
                let imp = bsdf_from(m, a, normal, Transport::Importance)
                    .evaluate(b)
                    .unwrap();
                assert_eq!(imp.f, ea.f);
                assert_eq!(imp.pdf_fwd_w, ea.pdf_fwd_w);
            }
            assert!(nonzero > 1000, "{m:?}: only {nonzero} non-zero pairs");
        }
    }

    /// Monte Carlo directional albedo: mean and standard error of f cos / pdf over 100k
    /// samples per incidence angle (rejected samples count as 0). Every channel is
    /// <= 1 + 4 sigma; Lambert equals its reflectance within 4 sigma + 1e-5 (its weight is
    /// constant, so sigma ~ 0); at normal incidence the energy-normalised Phong lobe has
    /// albedo exactly rho (so a pure lobe of rho = 1 gives 1 and the glossy mixture 0.8)
    /// within 4 sigma; glass (Importance) weighs exactly 1 on average.
    #[test]
    fn albedo_at_most_one() {
        let normal = test_normal();
        let green = Rgb::new(0.156863, 0.803922, 0.172549);
        // (material, exact albedo at normal incidence)
        let cases = [
            (white(), Rgb::splat(WHITE)),
            (Material::lambert(green), green),
            (glossy(1.0), Rgb::splat(0.8)),
            (glossy(10.0), Rgb::splat(0.8)),
            (glossy(90.0), Rgb::splat(0.8)),
            (pure_phong(1.0, 1.0), Rgb::ONE),
            (pure_phong(1.0, 10.0), Rgb::ONE),
            (pure_phong(1.0, 90.0), Rgb::ONE),
            (Material::glass(GLASS_IOR), Rgb::ONE),
        ];
        let n = 100_000usize;
        for (ci, (m, at_normal)) in cases.iter().enumerate() {
            let is_lambert = m.phong == Rgb::ZERO && m.ior.is_none();
            for (k, &theta) in [0.0f32, 30.0, 60.0, 85.0].iter().enumerate() {
                let fix = dir_at(normal, theta, 0.3);
                let bsdf = bsdf_from(m, fix, normal, Transport::Importance);
                let mut rng = Rng::new(5, ci as u64, k as u64);
                let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
                for _ in 0..n {
                    if let Some(s) = bsdf.sample(rng.next_vec3()) {
                        let w = s.f * s.cos_gen / s.pdf_fwd_w;
                        for (c, wc) in [w.x, w.y, w.z].into_iter().enumerate() {
                            sum[c] += wc as f64;
                            sum2[c] += (wc as f64) * (wc as f64);
                        }
                    }
                }
                for c in 0..3 {
                    let mean = sum[c] / n as f64;
                    let sigma = ((sum2[c] / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
                    let tol = 4.0 * sigma + 1e-5;
                    assert!(mean <= 1.0 + tol, "{m:?} at {theta}: albedo {mean} > 1");
                    let exact = if is_lambert || theta == 0.0 || m.ior.is_some() {
                        Some(at_normal[c] as f64)
                    } else {
                        None
                    };
                    if let Some(x) = exact {
                        assert!(
                            (mean - x).abs() <= tol,
                            "{m:?} at {theta}: albedo {mean}, expected {x} +- {tol}"
                        );
                    }
                }
            }
        }
    }

    /// A plain mirror reflects with weight f cos / pdf = 1 (1e-6: one rounding of 1/cos
    /// times cos) along the exact mirror direction, with pdf 1, and is a delta BSDF.
    #[test]
    fn mirror_weight_is_one() {
        let normal = test_normal();
        let m = Material::mirror(Rgb::ONE);
        for theta in [0.0f32, 20.0, 45.0, 70.0, 89.0] {
            let fix = dir_at(normal, theta, 2.5);
            let bsdf = bsdf_from(&m, fix, normal, Transport::Radiance);
            assert!(bsdf.is_delta());
            let mut rng = Rng::new(3, theta.to_bits() as u64, 0);
            for _ in 0..100 {
                let s = bsdf.sample(rng.next_vec3()).unwrap();
                assert_eq!(s.lobe, Lobe::Reflect);
                assert_eq!(s.pdf_fwd_w, 1.0);
                let w = s.f * s.cos_gen / s.pdf_fwd_w;
                assert!((w - Rgb::ONE).abs().max_element() <= 1e-6, "weight {w}");
                let mirror = 2.0 * fix.dot(normal) * normal - fix;
                assert!((s.dir - mirror).length() < 1e-5);
                assert!(bsdf.evaluate(s.dir).is_none());
            }
        }
    }

    /// Diffuse and Phong reflect on the front side only: seen from the back side there is
    /// no value, no pdf and no sample; from the front, generated directions on the back
    /// evaluate to nothing; an exactly grazing fixed direction gives no BSDF.
    #[test]
    fn back_side_is_black_for_diffuse_and_phong() {
        let normal = test_normal();
        let mut rng = Rng::new(11, 0, 0);
        for m in [white(), glossy(90.0), glossy(1.0), pure_phong(0.7, 10.0)] {
            for theta in [100.0f32, 135.0, 180.0] {
                let bsdf = bsdf_from(&m, dir_at(normal, theta, 0.4), normal, Transport::Radiance);
                // What lets light sub-paths end unstored there (see `is_opaque_back`).
                assert!(bsdf.is_opaque_back());
                for _ in 0..500 {
                    assert!(bsdf.sample(rng.next_vec3()).is_none());
                    let d = uniform_sphere(rng.next_vec2()).0;
                    assert!(bsdf.evaluate(d).is_none());
                    assert_eq!(bsdf.pdf(d, false), 0.0);
                    assert_eq!(bsdf.pdf(d, true), 0.0);
                }
            }
            let bsdf = bsdf_from(&m, dir_at(normal, 30.0, 0.4), normal, Transport::Radiance);
            assert!(!bsdf.is_opaque_back());
            for theta in [95.0f32, 120.0, 180.0] {
                assert!(bsdf.evaluate(dir_at(normal, theta, 1.0)).is_none());
            }
            let tangent = Frame::from_z(normal).x;
            assert!(Bsdf::new(&m, -tangent, normal, Transport::Radiance).is_none());
            // Two-sided, the same material sees the back as its front.
            let two = Material {
                two_sided: true,
                ..m.clone()
            };
            let bsdf = bsdf_from(
                &two,
                dir_at(normal, 135.0, 0.4),
                normal,
                Transport::Radiance,
            );
            assert!(!bsdf.is_opaque_back());
        }
        // Lobes that work from the back keep the vertex (glass, rough dielectrics) or are
        // delta (mirror: never stored anyway).
        let rough_glass = Material::rough_dielectric(Distribution::Ggx, 0.3, GLASS_IOR);
        for m in [
            Material::glass(GLASS_IOR),
            Material::mirror(Rgb::ONE),
            rough_glass,
        ] {
            let bsdf = bsdf_from(&m, dir_at(normal, 135.0, 0.4), normal, Transport::Radiance);
            assert!(!bsdf.is_opaque_back());
        }
    }

    /// Russian-roulette continuation of the spec's materials: white/red/green/blue 0.803922
    /// (their max channel), glossy max(0.1 + 0.7) = 0.8, mirror 1, glass F + (1 - F) = 1 at
    /// every angle (inside and out, TIR included), black 0 (1e-6: f32 rounding); lobe
    /// selection probabilities follow luminance albedo (glossy: 0.1 / 0.8 diffuse, glass:
    /// reflect F).
    #[test]
    fn continuation_probabilities() {
        let normal = test_normal();
        let fix = dir_at(normal, 40.0, 0.0);
        let c = |m: &Material, fix: Vec3| {
            bsdf_from(m, fix, normal, Transport::Radiance).continuation_prob()
        };
        let diffuse = [
            Rgb::splat(WHITE),
            Rgb::new(0.156863, 0.803922, 0.172549),
            Rgb::new(0.803922, 0.152941, 0.152941),
            Rgb::new(0.156863, 0.172549, 0.803922),
        ];
        for d in diffuse {
            assert!((c(&Material::lambert(d), fix) - 0.803922).abs() < 1e-6);
        }
        assert!((c(&glossy(90.0), fix) - 0.8).abs() < 1e-6);
        assert!((c(&Material::mirror(Rgb::ONE), fix) - 1.0).abs() < 1e-6);
        assert_eq!(c(&Material::black(), fix), 0.0);
        let glass = Material::glass(GLASS_IOR);
        for theta in [0.0f32, 30.0, 60.0, 85.0, 180.0, 150.0, 140.0, 100.0] {
            let f = dir_at(normal, theta, 0.0);
            assert!((c(&glass, f) - 1.0).abs() < 1e-6, "glass at {theta}");
            let b = bsdf_from(&glass, f, normal, Transport::Radiance);
            let fr = fresnel_reference(f.dot(normal) as f64, GLASS_IOR as f64) as f32;
            assert!((b.probs.reflect - fr).abs() < 1e-5);
            assert!((b.probs.refract - (1.0 - fr)).abs() < 1e-5);
        }
        let g = glossy(90.0);
        let b = bsdf_from(&g, fix, normal, Transport::Radiance);
        assert!((b.probs.diffuse - 0.125).abs() < 1e-6);
        assert!((b.probs.phong - 0.875).abs() < 1e-6);
        assert_eq!(b.delta_probability(), 0.0);
        assert!(!b.is_delta());
    }

    // ----- microfacet BSDFs -----

    const GOLD_ETA: Rgb = Rgb::new(0.18, 0.42, 1.37);
    const GOLD_K: Rgb = Rgb::new(3.42, 2.35, 1.77);
    const DISTRIBUTIONS: [Distribution; 2] = [Distribution::Ggx, Distribution::Beckmann];

    fn gold(d: Distribution, alpha: f32) -> Material {
        Material::rough_conductor(d, alpha, GOLD_ETA, GOLD_K)
    }

    /// Chi-square fit (see `chi2_case`) of GGX and Beckmann rough conductors (gold) at
    /// alpha 0.05, 0.3 and 0.8 and incidence 0, 45 and 80 degrees.
    #[test]
    fn chi2_rough_conductor() {
        for (di, &d) in DISTRIBUTIONS.iter().enumerate() {
            for (ai, &alpha) in [0.05f32, 0.3, 0.8].iter().enumerate() {
                for (k, &t) in FIX_ANGLES.iter().enumerate() {
                    let seed = 100 + 9 * di as u64 + 3 * ai as u64 + k as u64;
                    chi2_case(&gold(d, alpha), t, 200_000, seed);
                }
            }
        }
    }

    /// Chi-square fit of rough plastic (diffuse 0.5, ior 1.49, GGX and Beckmann at alpha
    /// 0.1 and 0.4) at three incidence angles: both non-delta lobes, selected by albedo.
    #[test]
    fn chi2_rough_plastic() {
        for (di, &d) in DISTRIBUTIONS.iter().enumerate() {
            for (ai, &alpha) in [0.1f32, 0.4].iter().enumerate() {
                for (k, &t) in FIX_ANGLES.iter().enumerate() {
                    let m = Material::rough_plastic(d, alpha, 1.49, Rgb::splat(0.5));
                    let seed = 200 + 6 * di as u64 + 3 * ai as u64 + k as u64;
                    chi2_case(&m, t, 200_000, seed);
                }
            }
        }
    }

    /// Chi-square fit of rough dielectrics (ior 1.5, GGX and Beckmann at alpha 0.1 and 0.5)
    /// over the whole sphere (reflected and transmitted hemispheres), from outside (0, 45,
    /// 80 degrees) and inside (180, 150 and 120 degrees; 60 degrees inside is beyond the
    /// macro critical angle).
    #[test]
    fn chi2_rough_dielectric() {
        for (di, &d) in DISTRIBUTIONS.iter().enumerate() {
            for (ai, &alpha) in [0.1f32, 0.5].iter().enumerate() {
                let m = Material::rough_dielectric(d, alpha, 1.5);
                for (k, &t) in [0.0f32, 45.0, 80.0, 180.0, 150.0, 120.0].iter().enumerate() {
                    let seed = 300 + 12 * di as u64 + 6 * ai as u64 + k as u64;
                    chi2_case_on(&m, t, 200_000, seed, true);
                }
            }
        }
    }

    /// Pairs (a, b) for the microfacet reciprocity tests: half random (on the sphere, or
    /// the front hemisphere when `front`), half with b sampled from the BSDF at a.
    fn pair_checks(m: &Material, front: bool, mut check: impl FnMut(Vec3, Vec3)) -> usize {
        let normal = test_normal();
        let frame = Frame::from_z(normal);
        let mut rng = Rng::new(77, 1, 2);
        let pick = |rng: &mut Rng| loop {
            let mut d = uniform_sphere(rng.next_vec2()).0;
            if front {
                d.z = d.z.abs();
            }
            if d.z.abs() > 1e-2 {
                return frame.to_world(d);
            }
        };
        let mut nonzero = 0;
        for k in 0..6000 {
            let a = pick(&mut rng);
            let bsdf_a = bsdf_from(m, a, normal, Transport::Radiance);
            let b = if k % 2 == 0 {
                pick(&mut rng)
            } else {
                match bsdf_a.sample(rng.next_vec3()) {
                    Some(s) if s.dir.dot(normal).abs() > 1e-2 => s.dir,
                    _ => continue,
                }
            };
            if bsdf_a.evaluate(b).is_some() {
                nonzero += 1;
            }
            check(a, b);
        }
        nonzero
    }

    /// Reciprocity of rough conductors (GGX, Beckmann; alpha 0.05, 0.3, 0.8) and rough
    /// plastics: f(a, b) == f(b, a) (1e-4 relative), pdf_rev_w(a -> b) == pdf_fwd_w(b -> a)
    /// and vice versa (1e-4), Importance values equal Radiance values; seen from the back
    /// side they are black.
    #[test]
    fn reciprocity_of_rough_conductor_and_plastic() {
        let normal = test_normal();
        let mut materials = Vec::new();
        for d in DISTRIBUTIONS {
            for alpha in [0.05f32, 0.3, 0.8] {
                materials.push(gold(d, alpha));
            }
            materials.push(Material::rough_plastic(
                d,
                0.2,
                1.49,
                Rgb::new(0.2, 0.5, 0.8),
            ));
        }
        for m in &materials {
            let nonzero = pair_checks(m, true, |a, b| {
                let ea = bsdf_from(m, a, normal, Transport::Radiance).evaluate(b);
                let eb = bsdf_from(m, b, normal, Transport::Radiance).evaluate(a);
                let (ea, eb) = match (ea, eb) {
                    (Some(ea), Some(eb)) => (ea, eb),
                    (None, None) => return,
                    (ea, eb) => panic!("{m:?}: only one direction evaluates: {ea:?} {eb:?}"),
                };
                assert!(rgb_close(ea.f, eb.f, 1e-4), "{m:?}: f {} vs {}", ea.f, eb.f);
                assert!(rel_close(ea.pdf_rev_w, eb.pdf_fwd_w, 1e-4), "{ea:?} {eb:?}");
                assert!(rel_close(ea.pdf_fwd_w, eb.pdf_rev_w, 1e-4), "{ea:?} {eb:?}");
                let imp = bsdf_from(m, a, normal, Transport::Importance)
                    .evaluate(b)
                    .unwrap();
                assert_eq!(imp.f, ea.f);
                assert_eq!(imp.pdf_fwd_w, ea.pdf_fwd_w);
            });
            assert!(nonzero > 1000, "{m:?}: only {nonzero} non-zero pairs");
            let mut rng = Rng::new(12, 0, 0);
            let back = bsdf_from(m, dir_at(normal, 130.0, 0.2), normal, Transport::Radiance);
            for _ in 0..200 {
                assert!(back.sample(rng.next_vec3()).is_none());
                assert!(back.evaluate(uniform_sphere(rng.next_vec2()).0).is_none());
            }
        }
    }

    /// Rough dielectrics (ior 1.5; GGX, Beckmann; alpha 0.1, 0.5) for pairs on the whole
    /// sphere, reflection and refraction pairs: pdf_rev_w(a -> b) == pdf_fwd_w(b -> a)
    /// and vice versa (1e-3 relative: the Fresnel term of a refraction pair is computed
    /// from the outside direction, the half vector from either), and the adjoint relation
    /// f_importance(fix a, gen b) == f_radiance(fix b, gen a) (1e-3); refraction pairs
    /// occur.
    #[test]
    fn reverse_continuation_is_that_of_the_reverse_walk() {
        // Rough plastics and conductors continue with a probability that depends on the
        // fixed direction: evaluations and samples report the reverse walk's.
        let plastic = Material::rough_plastic(Distribution::Ggx, 0.3, 1.5, Rgb::splat(0.5));
        let normal = test_normal();
        for (m, front) in [
            (gold(Distribution::Beckmann, 0.3), true),
            (plastic, true),
            (
                Material::rough_dielectric(Distribution::Ggx, 0.3, 1.5),
                false,
            ),
        ] {
            let mut differ = 0;
            let n = pair_checks(&m, front, |a, b| {
                let fwd = bsdf_from(&m, a, normal, Transport::Radiance);
                let Some(e) = fwd.evaluate(b) else { return };
                let rev = bsdf_from(&m, b, normal, Transport::Radiance);
                assert!(
                    rel_close(e.continuation_rev, rev.continuation_prob(), 1e-5),
                    "{m:?}"
                );
                differ += (e.continuation_rev != fwd.continuation_prob()) as usize;
            });
            assert!(n > 1000);
            if front {
                assert!(
                    differ > n / 2,
                    "{m:?}: continuation does not depend on the direction"
                );
            }
            let fwd = bsdf_from(&m, normal, normal, Transport::Radiance);
            let mut rng = Rng::new(3, 4, 5);
            for _ in 0..200 {
                if let Some(s) = fwd.sample(rng.next_vec3()).filter(|s| s.cos_gen > 1e-2) {
                    let rev = bsdf_from(&m, s.dir, normal, Transport::Radiance);
                    // (the world-space round trip of the direction may move the last bit)
                    assert!(rel_close(s.continuation_rev, rev.continuation_prob(), 1e-5));
                }
            }
        }
    }

    #[test]
    fn reciprocity_of_rough_dielectric() {
        let normal = test_normal();
        for d in DISTRIBUTIONS {
            for alpha in [0.1f32, 0.5] {
                let m = Material::rough_dielectric(d, alpha, 1.5);
                let mut refractions = 0;
                let nonzero = pair_checks(&m, false, |a, b| {
                    let ea = bsdf_from(&m, a, normal, Transport::Importance).evaluate(b);
                    let eb = bsdf_from(&m, b, normal, Transport::Radiance).evaluate(a);
                    let (ea, eb) = match (ea, eb) {
                        (Some(ea), Some(eb)) => (ea, eb),
                        (None, None) => return,
                        (ea, eb) => panic!("only one direction evaluates: {ea:?} {eb:?}"),
                    };
                    if a.dot(normal) * b.dot(normal) < 0.0 {
                        refractions += 1;
                    }
                    assert!(
                        rgb_close(ea.f, eb.f, 1e-3),
                        "{a} {b}: f {} vs {}",
                        ea.f,
                        eb.f
                    );
                    assert!(rel_close(ea.pdf_rev_w, eb.pdf_fwd_w, 1e-3), "{ea:?} {eb:?}");
                    assert!(rel_close(ea.pdf_fwd_w, eb.pdf_rev_w, 1e-3), "{ea:?} {eb:?}");
                });
                assert!(
                    nonzero > 1000 && refractions > 500,
                    "{nonzero} {refractions}"
                );
            }
        }
    }

    /// Monte Carlo albedo (mean of f cos / pdf, 100k samples) of rough conductors with
    /// F = 1 (eta = 0, k = 1000): <= 1 + 4 sigma everywhere, and >= 0.99 at alpha 0.01 (the
    /// single-scattering microfacet model loses energy at larger alpha: printed with
    /// `--nocapture`); the rough dielectric (Importance) conserves flux: <= 1 + 4 sigma,
    /// > 0.6 (single-scattering loss: ~0.64 for GGX alpha 0.5 at 60 degrees inside), and
    /// >= 0.99 at alpha 0.01 away from grazing (nearly smooth: checks the refraction's
    /// normalisation).
    #[test]
    fn rough_white_furnace() {
        let normal = test_normal();
        // eta -> 0 with large k: a perfect reflector at every angle.
        let (eta0, big) = (Rgb::ZERO, Rgb::splat(1000.0));
        for c in [0.01f32, 0.3, 1.0] {
            assert_eq!(fresnel_conductor(c, 0.0, 1000.0), 1.0);
        }
        let albedo = |m: &Material, theta: f32, seed: u64| {
            let bsdf = bsdf_from(m, dir_at(normal, theta, 0.3), normal, Transport::Importance);
            let mut rng = Rng::new(seed, 3, 4);
            let n = 100_000usize;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                if let Some(s) = bsdf.sample(rng.next_vec3()) {
                    let w = (s.f.y * s.cos_gen / s.pdf_fwd_w) as f64;
                    sum += w;
                    sum2 += w * w;
                }
            }
            let mean = sum / n as f64;
            (
                mean,
                ((sum2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt(),
            )
        };
        for d in DISTRIBUTIONS {
            for (ai, alpha) in [0.01f32, 0.1, 0.3, 0.8].into_iter().enumerate() {
                let m = Material::rough_conductor(d, alpha, eta0, big);
                for (k, theta) in [0.0f32, 30.0, 60.0, 85.0].into_iter().enumerate() {
                    let (mean, sigma) = albedo(&m, theta, 10 * ai as u64 + k as u64);
                    eprintln!("{d:?} alpha {alpha} theta {theta}: albedo {mean:.4} +- {sigma:.4}");
                    assert!(
                        mean <= 1.0 + 4.0 * sigma + 1e-5,
                        "{d:?} {alpha} {theta}: {mean}"
                    );
                    if alpha == 0.01 && theta <= 60.0 {
                        assert!(mean >= 0.99, "{d:?} {alpha} {theta}: {mean}");
                    }
                }
            }
            for alpha in [0.01f32, 0.1, 0.5] {
                let m = Material::rough_dielectric(d, alpha, 1.5);
                for theta in [0.0f32, 45.0, 80.0, 180.0, 150.0, 120.0] {
                    let (mean, sigma) = albedo(&m, theta, 99);
                    eprintln!("dielectric {d:?} alpha {alpha} theta {theta}: albedo {mean:.4}");
                    assert!(
                        mean <= 1.0 + 4.0 * sigma + 1e-5,
                        "{d:?} {alpha} {theta}: {mean}"
                    );
                    assert!(mean > 0.6, "{d:?} {alpha} {theta}: {mean}");
                    if alpha == 0.01 && (theta <= 45.0 || theta >= 150.0) {
                        // Nearly smooth: flux is conserved (checks the refraction scale).
                        assert!(mean >= 0.99, "{d:?} {alpha} {theta}: {mean}");
                    }
                }
            }
        }
    }

    // ----- shading normals -----

    /// A shading normal tilted by `deg` degrees from `test_normal()`.
    fn tilted_shading(deg: f32) -> ShadingGeometry {
        let ng = test_normal();
        ShadingGeometry {
            normal: ng,
            normal_quotient: Frame::quotient(ng),
            shading_normal: dir_at(ng, deg, 1.3),
            uv: Vec2::ZERO,
        }
    }

    fn shading_materials() -> Vec<Material> {
        vec![
            white(),
            glossy(20.0),
            Material::rough_plastic(Distribution::Ggx, 0.3, 1.5, Rgb::new(0.2, 0.5, 0.8)),
            gold(Distribution::Beckmann, 0.4),
            Material::rough_dielectric(Distribution::Ggx, 0.4, 1.5),
        ]
    }

    /// The stated adjoint policy (see [`Bsdf`]): with a shading normal tilted 30 degrees,
    /// for pairs (a, b) on the whole sphere, (1) the Importance BSDF of (fix a, gen b)
    /// equals the Radiance BSDF of (fix b, gen a) (the adjoint of a reciprocal f_s),
    /// (2) it equals the Radiance BSDF of (fix a, gen b) times
    /// |a.n_s| |b.n_g| / (|a.n_g| |b.n_s|), (3) the Radiance value is f_s (the lobes in
    /// the shading frame) times |b.n_s| / |b.n_g|, (4) `cos_gen` is |b.n_g| and the reverse
    /// pdfs stay the forward pdfs of the swapped pair; the factor is far from 1 for many
    /// pairs. (2) for reflection pairs only: refraction through a rough dielectric has its
    /// index ratio on top. Relative tolerance 1e-3 (rough dielectrics: their own 1e-3
    /// reciprocity); pairs within 0.05 of grazing either normal are skipped.
    #[test]
    fn shading_normal_adjoint_correction() {
        let geo = tilted_shading(30.0);
        let (ng, ns) = (geo.normal, geo.shading_normal);
        let mut rng = Rng::new(5, 6, 7);
        for m in &shading_materials() {
            let (mut nonzero, mut strong) = (0, 0);
            for _ in 0..20_000 {
                let a = uniform_sphere(rng.next_vec2()).0;
                let b = uniform_sphere(rng.next_vec2()).0;
                // Away from grazing, where world and local cosines differ by rounding.
                if [a.dot(ng), b.dot(ng), a.dot(ns), b.dot(ns)]
                    .iter()
                    .any(|c| c.abs() < 0.05)
                {
                    continue;
                }
                let (Some(imp_a), Some(rad_a), Some(rad_b)) = (
                    Bsdf::at(m, -a, &geo, Transport::Importance),
                    Bsdf::at(m, -a, &geo, Transport::Radiance),
                    Bsdf::at(m, -b, &geo, Transport::Radiance),
                ) else {
                    continue;
                };
                let ei = imp_a.evaluate(b);
                let er = rad_a.evaluate(b);
                let es = rad_b.evaluate(a);
                let (ei, er, es) = match (ei, er, es) {
                    (Some(ei), Some(er), Some(es)) => (ei, er, es),
                    (None, None, None) => continue,
                    other => panic!("{m:?}: only some directions evaluate: {other:?}"),
                };
                nonzero += 1;
                assert!(
                    rgb_close(ei.f, es.f, 1e-3),
                    "{m:?}: adjoint {} vs {}",
                    ei.f,
                    es.f
                );
                let factor =
                    a.dot(ns).abs() * b.dot(ng).abs() / (a.dot(ng).abs() * b.dot(ns).abs());
                if (factor - 1.0).abs() > 0.2 {
                    strong += 1;
                }
                // (Refraction pairs have the dielectric's own index ratio on top.)
                if a.dot(ng) * b.dot(ng) > 0.0 {
                    assert!(
                        rgb_close(ei.f, er.f * factor, 1e-3),
                        "{m:?}: factor {factor}"
                    );
                }
                assert!((ei.cos_gen - b.dot(ng).abs()).abs() < 1e-5);
                assert!(rel_close(er.pdf_rev_w, es.pdf_fwd_w, 1e-3), "{er:?} {es:?}");
                assert!(rel_close(er.pdf_fwd_w, es.pdf_rev_w, 1e-3), "{er:?} {es:?}");
                if let Some(flat) =
                    Bsdf::new(m, -a, ns, Transport::Radiance).and_then(|f| f.evaluate(b))
                {
                    let want = flat.f * (b.dot(ns).abs() / b.dot(ng).abs());
                    assert!(
                        rgb_close(er.f, want, 1e-3),
                        "{m:?}: {} vs f_s {}",
                        er.f,
                        want
                    );
                }
            }
            assert!(
                nonzero > 1000 && strong > 200,
                "{m:?}: {nonzero} pairs, {strong} strong"
            );
        }
        // Delta lobes: the weights follow the same rule (mirror: radiance weight 1).
        let mirror = Material::mirror(Rgb::ONE);
        let mut checked = 0;
        for _ in 0..2000 {
            let a = uniform_sphere(rng.next_vec2()).0;
            if a.dot(ng).abs() < 0.05 || a.dot(ns).abs() < 0.05 {
                continue;
            }
            let (Some(imp), Some(rad)) = (
                Bsdf::at(&mirror, -a, &geo, Transport::Importance),
                Bsdf::at(&mirror, -a, &geo, Transport::Radiance),
            ) else {
                continue;
            };
            let u = rng.next_vec3();
            let (Some(si), Some(sr)) = (imp.sample(u), rad.sample(u)) else {
                continue;
            };
            checked += 1;
            let b = sr.dir;
            assert!((si.dir - b).length() < 1e-6 && (si.cos_gen - b.dot(ng).abs()).abs() < 1e-5);
            let wr = sr.f.x * sr.cos_gen / sr.pdf_fwd_w;
            let wi = si.f.x * si.cos_gen / si.pdf_fwd_w;
            let factor = a.dot(ns).abs() * b.dot(ng).abs() / (a.dot(ng).abs() * b.dot(ns).abs());
            assert!(rel_close(wr, 1.0, 1e-4), "radiance mirror weight {wr}");
            assert!(
                rel_close(wi, factor, 1e-3),
                "importance mirror weight {wi} vs {factor}"
            );
        }
        assert!(checked > 500, "{checked}");
    }

    /// Light-leak guard: with a shading normal tilted 40 degrees, generated directions on
    /// the other side of the geometric surface than the fixed one give nothing for
    /// reflecting materials (evaluated, or sampled: never returned), and one-sided lobes
    /// seen from the geometric back side give nothing, even where the shading normal
    /// would call the pair a front-side reflection.
    #[test]
    fn no_scattering_below_the_geometric_surface() {
        let geo = tilted_shading(40.0);
        let ng = geo.normal;
        let mut rng = Rng::new(8, 9, 10);
        let reflecting = [
            white(),
            glossy(20.0),
            Material::rough_plastic(Distribution::Ggx, 0.3, 1.5, Rgb::splat(0.5)),
            gold(Distribution::Ggx, 0.3),
            Material::mirror(Rgb::ONE),
        ];
        let mut samples = 0;
        for m in &reflecting {
            for _ in 0..4000 {
                let a = uniform_sphere(rng.next_vec2()).0;
                let b = uniform_sphere(rng.next_vec2()).0;
                for transport in [Transport::Radiance, Transport::Importance] {
                    let Some(bsdf) = Bsdf::at(m, -a, &geo, transport) else {
                        continue;
                    };
                    if a.dot(ng) * b.dot(ng) < 0.0 || (a.dot(ng) < 0.0 && m.mirror == Rgb::ZERO) {
                        assert!(bsdf.evaluate(b).is_none(), "{m:?}: {a} -> {b} leaks");
                    }
                    if let Some(s) = bsdf.sample(rng.next_vec3()) {
                        samples += 1;
                        assert!(s.dir.dot(ng) * a.dot(ng) > 0.0, "{m:?}: sampled through");
                        if m.mirror == Rgb::ZERO {
                            assert!(a.dot(ng) > 0.0, "{m:?}: one-sided lobe from the back");
                        }
                    }
                }
            }
        }
        assert!(samples > 10_000, "{samples}");
    }

    /// Thin dielectric (ior 1.5, and 1.33): reflect probability R' = 2R/(1+R), which is
    /// R + T^2 R / (1 - R^2), refract 1 - R' (at 0 degrees R' = 0.0769 for 1.5); the same
    /// from both sides; continuation 1; the reflection mirrors, the transmission passes
    /// straight through; every sample's weight is 1 (no absorption), so the sampled albedo
    /// is 1 exactly, and the lobe frequencies match R' within 5 binomial sigma; Importance
    /// equals Radiance (no index ratio), pdf_rev == pdf_fwd; no non-delta value.
    #[test]
    fn thin_dielectric_lobes_and_energy() {
        let normal = test_normal();
        for ior in [1.5f32, 1.33] {
            let m = Material::thin_dielectric(ior);
            for theta in [0.0f32, 30.0, 60.0, 85.0, 180.0, 120.0] {
                let fix = dir_at(normal, theta, 0.5);
                let r = fresnel_reference(fix.dot(normal).abs() as f64, ior as f64);
                let t = 1.0 - r;
                let want = r + t * t * r / (1.0 - r * r);
                assert!((want - 2.0 * r / (1.0 + r)).abs() < 1e-12);
                let rad = bsdf_from(&m, fix, normal, Transport::Radiance);
                let imp = bsdf_from(&m, fix, normal, Transport::Importance);
                assert!(
                    (rad.probs.reflect as f64 - want).abs() < 1e-5,
                    "{theta}: {}",
                    rad.probs.reflect
                );
                assert!((rad.probs.refract as f64 - (1.0 - want)).abs() < 1e-5);
                assert!((rad.continuation_prob() - 1.0).abs() < 1e-6);
                assert!(rad.is_delta() && rad.evaluate(-fix).is_none());
                let mut rng = Rng::new(21, ior.to_bits() as u64, theta.to_bits() as u64);
                let (n, mut reflected) = (20_000, 0usize);
                for _ in 0..n {
                    let u = rng.next_vec3();
                    let s = rad.sample(u).expect("thin dielectric always scatters");
                    let si = imp.sample(u).unwrap();
                    assert_eq!((s.f, s.dir, s.pdf_fwd_w), (si.f, si.dir, si.pdf_fwd_w));
                    assert_eq!(s.pdf_fwd_w, s.pdf_rev_w);
                    let w = s.f * s.cos_gen / s.pdf_fwd_w;
                    assert!((w - Rgb::ONE).abs().max_element() < 1e-5, "weight {w}");
                    match s.lobe {
                        Lobe::Reflect => {
                            reflected += 1;
                            let mirror = 2.0 * fix.dot(normal) * normal - fix;
                            assert!((s.dir - mirror).length() < 1e-5);
                        }
                        Lobe::Refract => assert!((s.dir + fix).length() < 1e-5),
                        l => panic!("lobe {l:?}"),
                    }
                }
                let frac = reflected as f64 / n as f64;
                let sigma = (want * (1.0 - want) / n as f64).sqrt();
                assert!(
                    (frac - want).abs() <= 5.0 * sigma + 1e-4,
                    "{theta}: {frac} vs {want}"
                );
            }
            let r0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
            assert!((thin_reflectance(1.0, ior) - 2.0 * r0 / (1.0 + r0)).abs() < 1e-6);
        }
    }

    /// Every stored light vertex carries a `Bsdf`, so its size is memory bandwidth: 104
    /// bytes (it was 144 with the whole frame, an `Option<Vec3>` geometric normal and the
    /// fixed direction's Fresnel term stored).
    #[test]
    fn bsdf_stays_small() {
        let size = std::mem::size_of::<Bsdf>();
        assert!(size <= 104, "Bsdf grew to {size} bytes");
    }

    /// The inline power gives `f32::powi`'s bits (the Phong lobe's values stay the same).
    #[test]
    fn powi_by_squaring_matches_powi() {
        let mut rng = Rng::new(11, 0, 0);
        for n in 0..=300u32 {
            for _ in 0..50 {
                let x = rng.next_f32();
                assert_eq!(powi_by_squaring(x, n).to_bits(), x.powi(n as i32).to_bits());
            }
        }
    }
}
