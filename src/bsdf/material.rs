//! Materials: a sum of optional parts (Lambert, Phong, mirror, smooth or thin dielectric,
//! one microfacet part, whose parameters are here and whose BSDF is in `microfacet.rs`)
//! and their textures.

use std::sync::Arc;

use super::perturb::NormalPerturbation;
use crate::math::{luminance, Rgb, Vec2};
use crate::texture::Texture;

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

/// A microfacet BSDF part, isotropic (`alpha_v == alpha`) or anisotropic (see
/// [`super::anisotropic`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    pub distribution: Distribution,
    /// Roughness (the distribution's width parameter) along the shading frame's tangent
    /// (Mitsuba's `alpha_u`; the only one of an isotropic part).
    pub alpha: f32,
    /// Roughness along the bitangent (Mitsuba's `alpha_v`): equal to `alpha` for an
    /// isotropic part. Where they differ the BSDF is evaluated in Mitsuba's shading frame
    /// (x the tangent dp/du made orthogonal to the shading normal).
    pub alpha_v: f32,
    pub kind: MicrofacetKind,
    /// Weight of the microfacet reflection.
    pub specular: Rgb,
}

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
    /// A microfacet part (the [`Lobe::Glossy`](super::Lobe::Glossy) lobe); for
    /// `MicrofacetKind::Plastic` it also weights `diffuse` by the coat's Fresnel
    /// transmission.
    pub rough: Option<Microfacet>,
    /// Index of refraction of a thin dielectric sheet (Mitsuba's `thindielectric`; never
    /// together with `ior`): the [`Lobe::Reflect`](super::Lobe::Reflect) lobe with
    /// `mirror` times the sheet's reflectance R' = R + T^2 R / (1 - R^2) = 2 R / (1 + R)
    /// (R = F(|cos|), T = 1 - R: all internal reflections summed), and the
    /// [`Lobe::Refract`](super::Lobe::Refract) lobe passing straight through (the
    /// generated direction is the reverse of the fixed one) with 1 - R'. The same from
    /// both sides; no index ratio scales radiance (the medium does not change).
    pub thin_ior: Option<f32>,
    /// Textures that multiply reflectances per hit (evaluated by [`Bsdf::at`](super::Bsdf::at)).
    pub textures: MaterialTextures,
    /// Opacity alpha in [0, 1] of Mitsuba's `mask` (`None`: opaque, 1). The parts above
    /// are scaled by alpha (through the per-hit tint) and a straight pass-through, the
    /// [`Lobe::Refract`](super::Lobe::Refract) lobe with the generated direction the
    /// reverse of the fixed one, carries 1 - alpha (with `thin_ior`: the sheet's
    /// transmission scaled by alpha plus 1 - alpha). Never together with `ior` or a rough
    /// dielectric part (their transmission is not scaled by the tint; the loader refuses
    /// such masks). Alpha 0 with no other part is Mitsuba's `null` ([`Material::null`]).
    /// With [`MaterialTextures::opacity`] this is the constant factor on the texture's
    /// value (the outer masks' opacities; 1 for a single textured mask).
    pub opacity: Option<f32>,
    /// A perturbation of the shading normal (Mitsuba's `normalmap`, `bumpmap`; `None`:
    /// the hit's shading normal), applied per hit by [`crate::scene::Scene::intersect`]
    /// before the BSDF is set up (see [`super::perturb`]).
    pub normal_map: Option<Arc<NormalPerturbation>>,
    /// Mitsuba 3's exact models of its `conductor`, `plastic` and `roughplastic` and the
    /// dielectrics' `specular_transmittance` (all `None` for Weld's own materials).
    pub exact: Exact,
}

/// Mitsuba 3's models that Weld's own materials do not have (see [`super::exact`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Exact {
    /// The mirror lobe of a smooth conductor (Mitsuba's `conductor`): `mirror` times the
    /// unpolarised Fresnel reflectance of the complex index `eta + i k` per channel at the
    /// fixed direction; front side only.
    pub conductor: Option<Conductor>,
    /// A dielectric coat over the diffuse part (Mitsuba's `plastic`, or with a
    /// `MicrofacetKind::Plastic` part its `roughplastic`); front side only.
    pub coat: Option<Coat>,
    /// Multiplies the value of every transmission (smooth, thin or rough dielectric;
    /// Mitsuba's `specular_transmittance`), not its sampling probability. `None`: 1.
    pub transmittance: Option<Rgb>,
}

/// A conductor's complex index of refraction `eta + i k` per channel (relative to the
/// outside).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conductor {
    pub eta: Rgb,
    pub k: Rgb,
}

/// The coat of Mitsuba's plastics: the diffuse part's value is
/// `diffuse T(cos_fix) T(cos_gen) / (eta^2 pi)` (`diffuse` already divided by
/// `1 - fdr_int`, or per channel by `1 - diffuse fdr_int` for `nonlinear`, at load time),
/// T the coat's transmission: `1 - F(cos)` for a smooth coat, the rough coat's table
/// otherwise. A smooth coat reflects with the `mirror` lobe times F(cos_fix).
#[derive(Clone, Debug, PartialEq)]
pub struct Coat {
    /// Relative index of refraction of the coat (inside over outside).
    pub eta: f32,
    /// Mitsuba's `specular_sampling_weight`: mean(specular) / (mean(diffuse) +
    /// mean(specular)), with the reflectances as given.
    pub specular_weight: f32,
    /// The rough coat's tables (`None`: smooth).
    pub rough: Option<Arc<RoughCoat>>,
}

/// Textures of a material, each multiplying a group of reflectances at a hit's texture
/// coordinates (`None`: 1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaterialTextures {
    /// Multiplies `diffuse`.
    pub diffuse: Option<Arc<Texture>>,
    /// Multiplies `phong`, `mirror` and the microfacet `specular`.
    pub specular: Option<Arc<Texture>>,
    /// A `blendbsdf`'s textured weight: per hit, one group of reflectances (diffuse or
    /// specular) is scaled by w and the other by 1 - w (see [`BlendWeight`]).
    pub weight: Option<BlendWeight>,
    /// A `mask`'s textured opacity: alpha at a hit is [`Material::opacity`] times the
    /// texture's luminance clamped to [0, 1] (Mitsuba's `eval_1`; a value that is not a
    /// number counts as 0). Only with `opacity` set, never with an anisotropic part (the
    /// BSDF keeps the hit's alpha where an anisotropic part keeps its tangent's angle; see
    /// [`super::combine::mask_textured`]).
    pub opacity: Option<Arc<Texture>>,
}

/// The textured weight of Mitsuba's `blendbsdf` over two materials whose parts lie in
/// different groups of reflectances (the diffuse part on one side, the specular parts on
/// the other; see [`super::combine::blend_textured`]).
#[derive(Clone, Debug, PartialEq)]
pub struct BlendWeight {
    /// w at a hit: the texture's luminance clamped to [0, 1] (Mitsuba's `eval_1`; a
    /// value that is not a number counts as 0).
    pub texture: Arc<Texture>,
    /// True when the diffuse group is the blend's second BSDF (scaled by w, the specular
    /// group by 1 - w); false for the other way round.
    pub diffuse_is_second: bool,
}

/// The luminance of `c` clamped to [0, 1], 0 where it is not a number (Mitsuba's
/// `eval_1` of a weight or an opacity, clamped).
#[inline]
fn clamped_luminance(c: Rgb) -> f32 {
    let w = luminance(c);
    if w >= 0.0 {
        w.min(1.0)
    } else {
        0.0
    }
}

/// The weight of the straight pass-through lobe for a thin sheet's transmission `sheet`
/// (0 for a material without `thin_ior`) and a mask's opacity `opacity` at the hit:
/// `sheet` without a mask, else `sheet alpha + 1 - alpha`.
#[inline]
pub(super) fn pass_through(opacity: Option<f32>, sheet: f32) -> f32 {
    match opacity {
        None => sheet,
        Some(a) => sheet * a + (1.0 - a),
    }
}

impl BlendWeight {
    /// The factors (diffuse group, specular group) at texture coordinates `uv`.
    pub(super) fn factors(&self, uv: Vec2) -> (f32, f32) {
        let w = clamped_luminance(self.texture.eval(uv));
        if self.diffuse_is_second {
            (w, 1.0 - w)
        } else {
            (1.0 - w, w)
        }
    }
}

/// The per-hit values of a material's textures (ones without textures).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Tint {
    pub(super) diffuse: Rgb,
    pub(super) specular: Rgb,
}

impl Tint {
    pub(super) const ONE: Tint = Tint {
        diffuse: Rgb::ONE,
        specular: Rgb::ONE,
    };

    pub(super) fn at(t: &MaterialTextures, uv: Vec2) -> Tint {
        let mut tint = Tint {
            diffuse: t.diffuse.as_ref().map_or(Rgb::ONE, |x| x.eval(uv)),
            specular: t.specular.as_ref().map_or(Rgb::ONE, |x| x.eval(uv)),
        };
        if let Some(w) = &t.weight {
            let (d, s) = w.factors(uv);
            tint.diffuse *= d;
            tint.specular *= s;
        }
        tint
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
            exact: Exact::default(),
            opacity: None,
            normal_map: None,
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

    /// Mitsuba's `null`: invisible, everything passes straight through (a delta
    /// [`Lobe::Refract`](super::Lobe::Refract) lobe of weight 1, never connected or merged).
    pub fn null() -> Material {
        Material {
            opacity: Some(0.0),
            ..Material::black()
        }
    }

    /// `material` seen through Mitsuba's `mask` of constant opacity `alpha` (clamped to
    /// [0, 1]; a mask of a mask multiplies the opacities).
    pub fn masked(material: Material, alpha: f32) -> Material {
        let alpha = alpha.clamp(0.0, 1.0) * material.opacity.unwrap_or(1.0);
        Material {
            opacity: Some(alpha),
            ..material
        }
    }

    /// True for a material that lets everything through and scatters nothing else
    /// (Mitsuba's `null`, or a mask of opacity 0): the one place that decides whether a
    /// surface is a pure boundary (the Mitsuba loader leaves such shapes without an
    /// emitter out of the geometry).
    pub fn is_null(&self) -> bool {
        self.opacity == Some(0.0)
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
                alpha_v: alpha,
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
                alpha_v: alpha,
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
                alpha_v: alpha,
                kind: MicrofacetKind::Dielectric { ior },
                specular: Rgb::ONE,
            }),
            ..Material::black()
        }
    }

    /// `self` with the microfacet part's roughness `alpha_u` along the tangent and `alpha_v`
    /// along the bitangent (anisotropic where they differ; no change without a microfacet
    /// part).
    pub fn with_roughness(mut self, alpha_u: f32, alpha_v: f32) -> Material {
        if let Some(mf) = self.rough.as_mut() {
            mf.alpha = alpha_u;
            mf.alpha_v = alpha_v;
        }
        self
    }

    /// True when the material has an anisotropic microfacet part: its BSDF needs the
    /// hit's tangent (see [`ShadingGeometry::dp_du`](super::ShadingGeometry::dp_du)).
    #[inline]
    pub fn anisotropic(&self) -> bool {
        self.rough.is_some_and(|mf| mf.anisotropic())
    }

    /// True when lobe selection depends on the fixed direction (Fresnel terms).
    #[inline]
    pub(super) fn direction_dependent(&self) -> bool {
        // A mask's terms do not depend on the direction, but they are per hit and its
        // pass-through is summed where the direction-dependent terms are.
        self.ior.is_some()
            || self.rough.is_some()
            || self.thin_ior.is_some()
            || self.exact.conductor.is_some()
            || self.exact.coat.is_some()
            || self.opacity.is_some()
    }

    /// The mask's opacity alpha at texture coordinates `uv` (`None`: opaque): the constant
    /// [`Material::opacity`], times the textured opacity's clamped luminance where there is
    /// one ([`MaterialTextures::opacity`]).
    #[inline]
    pub(super) fn opacity_at(&self, uv: Vec2) -> Option<f32> {
        match (&self.textures.opacity, self.opacity) {
            (Some(t), Some(a)) => Some(a * clamped_luminance(t.eval(uv))),
            (_, a) => a,
        }
    }

    /// The tint `tint` with a mask's opacity `opacity` (at the hit, [`Material::opacity_at`])
    /// folded in (the parts scaled by alpha).
    #[inline]
    pub(super) fn masked_tint(tint: Tint, opacity: Option<f32>) -> Tint {
        match opacity {
            None => tint,
            Some(a) => Tint {
                diffuse: tint.diffuse * a,
                specular: tint.specular * a,
            },
        }
    }

    /// True when some lobe transmits (smooth, thin or rough dielectric).
    #[inline]
    pub(super) fn transmits(&self) -> bool {
        self.ior.is_some() || self.thin_ior.is_some() || self.rough_transmits()
    }

    /// The microfacet part with its `specular` weight multiplied by the tint.
    #[inline]
    pub(super) fn microfacet(&self, tint: &Tint) -> Option<Microfacet> {
        self.rough.map(|mf| Microfacet {
            specular: mf.specular * tint.specular,
            ..mf
        })
    }

    /// True when non-delta lobes also transmit (a rough dielectric).
    #[inline]
    pub(super) fn rough_transmits(&self) -> bool {
        matches!(
            self.rough,
            Some(Microfacet {
                kind: MicrofacetKind::Dielectric { .. },
                ..
            })
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::bsdf::test_support::*;

    /// Twin test: [`Bsdf::at_with`](crate::bsdf::Bsdf::at_with) takes [`Tint::ONE`] for a
    /// material without textures instead of evaluating [`Tint::at`]; both are the same
    /// bits at any texture coordinates.
    #[test]
    fn tint_without_textures_is_one() {
        let mut rng = Rng::new(2027, 6, 6);
        let none = MaterialTextures::default();
        for _ in 0..10_000 {
            let uv = rng.next_vec2() * 20.0 - crate::math::Vec2::splat(10.0);
            let t = Tint::at(&none, uv);
            let bits = |c: Rgb| [c.x, c.y, c.z].map(f32::to_bits);
            assert_eq!(bits(t.diffuse), bits(Tint::ONE.diffuse));
            assert_eq!(bits(t.specular), bits(Tint::ONE.specular));
        }
    }
}

/// Cosines at which a [`RoughCoat`] is tabulated: `max(1e-6, i / (RES - 1))`.
pub const RES: usize = 64;

/// A rough dielectric coat's tables, as Mitsuba's `roughplastic` precomputes them:
/// `transmittance[i] = 1 - R(mu_i, eta)` and `internal_reflectance =
/// 2 mean_i(R(mu_i, 1 / eta) mu_i)`, R(mu, eta) the directional albedo of the coat's
/// microfacet reflection (Fresnel included, specular 1) at incident cosine mu, over the
/// [`RES`] cosines `mu_i`.
#[derive(Debug, PartialEq)]
pub struct RoughCoat {
    pub transmittance: [f32; RES],
    pub internal_reflectance: f32,
}
