//! The fast paths' cached terms: what a BSDF's lobe selection and Russian roulette depend
//! on ([`DirTerms`]: per fixed direction, or per material where nothing depends on the
//! direction), the material-wide copy the integrators keep ([`MaterialTerms`]), and which
//! evaluation path a BSDF takes ([`NonDelta`]).
//!
//! Twins kept bit-identical (each tied to the other by a test below):
//! [`DirTerms::fixed`] and [`DirTerms::dependent`] for direction-independent materials,
//! and [`Bsdf::at_with`](super::Bsdf::at_with) with precomputed [`MaterialTerms`] and
//! with the terms computed at the hit.

use super::exact::mirror_fresnel;
use super::fresnel::{fresnel_conductor, fresnel_dielectric, fresnel_fix};
use super::material::{pass_through, MaterialTextures, Tint};
use super::{Material, MicrofacetKind};
use crate::math::{luminance, max_channel, Rgb};

/// Selection probabilities of the lobes (sum to 1 unless the material is black).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct LobeProbs {
    pub(super) diffuse: f32,
    pub(super) phong: f32,
    pub(super) glossy: f32,
    pub(super) reflect: f32,
    pub(super) refract: f32,
}

/// What depends on the fixed direction only: lobe selection, Fresnel terms, roulette.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct DirTerms {
    pub(super) probs: LobeProbs,
    /// Transmission 1 - F of a rough plastic's coat at the macro normal (1 otherwise).
    pub(super) coat: f32,
    pub(super) continuation: f32,
}

impl DirTerms {
    /// The terms for a fixed direction with local cosine `cos` (signed), the reflectances
    /// multiplied by `tint` and a mask's opacity at the hit `opacity` (`None`: opaque; the
    /// tint has it folded in already, the pass-through takes 1 - alpha).
    #[inline(always)]
    pub(super) fn new(
        material: &Material,
        tint: &Tint,
        opacity: Option<f32>,
        cos: f32,
    ) -> DirTerms {
        if !material.direction_dependent() {
            return DirTerms::fixed(material, tint);
        }
        DirTerms::dependent(material, tint, opacity, cos)
    }

    /// [`DirTerms::new`] for a material whose terms depend on the direction (kept out of
    /// line: the common plain materials take the short [`DirTerms::fixed`]), in the copy
    /// for the selected instruction set ([`crate::platform::isa`]).
    #[inline(never)]
    fn dependent(material: &Material, tint: &Tint, opacity: Option<f32>, cos: f32) -> DirTerms {
        crate::platform::isa::dispatch(
            #[inline(always)]
            || DirTerms::dependent_in(material, tint, opacity, cos),
        )
    }

    /// [`DirTerms::dependent`] itself.
    #[inline(always)]
    fn dependent_in(material: &Material, tint: &Tint, opacity: Option<f32>, cos: f32) -> DirTerms {
        if let Some(t) = exact_dir_terms(material, tint, cos) {
            return t;
        }
        let fresnel = fresnel_fix(material.thin_ior, material.ior, cos);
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
        // A mask's pass-through adds to the straight (thin) transmission.
        let refract_term = pass_through(opacity, if refracts { 1.0 - fresnel } else { 0.0 });
        let albedo_refract = refract_term;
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
/// [`DirTerms::fixed`] (a large share of [`Bsdf::at`](super::Bsdf::at)'s work). The
/// integrators compute these once per iteration from the scene's materials, which cannot
/// change while it renders, and pass them to [`Bsdf::at_with`](super::Bsdf::at_with), which
/// gives the same bits with these terms as with [`MaterialTerms::default`] (terms
/// computed at the hit): the test `material_terms_match_the_terms_at_the_hit` ties the
/// two.
#[derive(Clone, Copy, Debug, Default)]
pub struct MaterialTerms {
    /// `None`: computed at every hit.
    pub(super) fixed: Option<DirTerms>,
    /// With `fixed`: whether a flat hit gets the Lambertian fast path.
    pub(super) lambert: bool,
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
    pub(super) fn lambert(material: &Material, t: &DirTerms) -> bool {
        t.probs.diffuse != 0.0
            && t.probs.phong == 0.0
            && material.rough.is_none()
            && !material.direction_dependent()
    }
}

/// What a BSDF's non-delta lobes are, for [`Bsdf::evaluate`](super::Bsdf::evaluate).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum NonDelta {
    /// Only the Lambertian lobe (any delta lobes besides), flat shading, no
    /// direction-dependent terms: the common diffuse wall.
    Lambert,
    /// Anything else.
    General,
    /// Anything else, with an anisotropic microfacet lobe: evaluated as `General`, in the
    /// shading frame whose x axis is the tangent (see `Bsdf::frame`).
    Anisotropic,
    /// Anything else, with a mask's textured opacity: evaluated as `General`; the BSDF
    /// keeps the hit's opacity where the anisotropic lobes keep their tangent's angle (see
    /// `Bsdf::opacity`).
    Masked,
}

/// The lobe-selection and roulette terms of an exact model (see the module
/// documentation) for the fixed direction's local cosine `cos`; `None` when the material
/// has none (conductor or coat).
fn exact_dir_terms(material: &Material, tint: &Tint, cos: f32) -> Option<DirTerms> {
    let exact = &material.exact;
    if !exact.selects() {
        return None;
    }
    let none = DirTerms {
        probs: LobeProbs::default(),
        coat: 0.0,
        continuation: 0.0,
    };
    if !(cos > 0.0) {
        return Some(none); // one-sided, as Mitsuba's
    }
    let specular = material.mirror * tint.specular;
    if exact.conductor.is_some() {
        let reflect = specular * mirror_fresnel(material, cos)?;
        if luminance(reflect) < 1e-9 {
            return Some(none);
        }
        return Some(DirTerms {
            probs: LobeProbs {
                reflect: 1.0,
                ..LobeProbs::default()
            },
            coat: 1.0,
            continuation: max_channel(reflect).clamp(0.0, 1.0),
        });
    }
    let coat = exact.coat.as_ref()?;
    let t = coat.transmission(cos);
    let w = coat.specular_weight;
    let (p_spec, p_diff) = ((1.0 - t) * w, t * (1.0 - w));
    let total = p_spec + p_diff;
    if !(total > 0.0) {
        return Some(none);
    }
    let p_spec = p_spec / total;
    let mut probs = LobeProbs {
        diffuse: 1.0 - p_spec,
        ..LobeProbs::default()
    };
    let spec = match material.microfacet(tint) {
        Some(mf) => {
            probs.glossy = p_spec;
            mf.specular
        }
        None => {
            probs.reflect = p_spec;
            specular
        }
    };
    let diffuse = material.diffuse * tint.diffuse;
    let albedo = diffuse * t + spec * (1.0 - t);
    Some(DirTerms {
        probs,
        coat: t / coat.eta,
        continuation: max_channel(albedo).clamp(1e-3, 1.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;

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

    /// Twin test: [`DirTerms::fixed`] against [`DirTerms::dependent`] for random
    /// direction-independent materials (Lambert, Phong, mirror parts, some or all zero),
    /// random tints and random cosines on both sides: the same bits (`fixed` leaves out
    /// the zero terms of `dependent`'s sums, which must not change a bit), and
    /// [`DirTerms::new`] the same whatever the cosine (what lets `Bsdf::eval_non_delta`
    /// and `Bsdf::continuation_from` reuse the fixed direction's terms for the reverse
    /// ones).
    #[test]
    fn dir_terms_fixed_matches_dependent() {
        let mut rng = Rng::new(2027, 2, 2);
        for k in 0..100_000 {
            let m = random_plain_material(&mut rng);
            assert!(!m.direction_dependent());
            let tint = if k % 2 == 0 {
                Tint::ONE
            } else {
                Tint {
                    diffuse: random_rgb(&mut rng),
                    specular: random_rgb(&mut rng),
                }
            };
            let (cos, other) = (2.0 * rng.next_f32() - 1.0, 2.0 * rng.next_f32() - 1.0);
            let fixed = dir_terms_bits(&DirTerms::fixed(&m, &tint));
            let dependent = dir_terms_bits(&DirTerms::dependent(&m, &tint, m.opacity, cos));
            assert_eq!(fixed, dependent, "{m:?} {tint:?} {cos}");
            assert_eq!(
                fixed,
                dir_terms_bits(&DirTerms::new(&m, &tint, m.opacity, other))
            );
        }
    }

    /// Twin test: [`Bsdf::at_with`] with the material's precomputed [`MaterialTerms`]
    /// against the same call with [`MaterialTerms::default`] (the terms computed at the
    /// hit), for random materials of every kind (a quarter textured; textured and
    /// direction-dependent ones get no cached terms), random flat and shaded surfaces,
    /// random fixed directions and both transports: the same BSDF in every bit, and the
    /// same evaluations and samples.
    #[test]
    fn material_terms_match_the_terms_at_the_hit() {
        let mut rng = Rng::new(2027, 3, 3);
        let mut cached = 0;
        for k in 0..20_000 {
            let mut m = random_material(&mut rng);
            if k % 4 == 0 {
                m = with_random_textures(&mut rng, m);
            }
            let terms = MaterialTerms::of(&m);
            cached += terms.fixed.is_some() as usize;
            let geo = random_geometry(&mut rng, k % 2 == 0);
            let ray = uniform_sphere(rng.next_vec2()).0;
            let transport = TRANSPORTS[k % 2];
            let with = Bsdf::at_with(&m, &terms, ray, &geo, transport);
            let at_hit = Bsdf::at_with(&m, &MaterialTerms::default(), ray, &geo, transport);
            let (with, at_hit) = match (with, at_hit) {
                (Some(a), Some(b)) => (a, b),
                (None, None) => continue,
                other => panic!("{m:?}: only one BSDF: {other:?}"),
            };
            assert_eq!(bsdf_bits(&with), bsdf_bits(&at_hit), "{m:?}");
            for _ in 0..4 {
                let d = uniform_sphere(rng.next_vec2()).0;
                assert_eq!(eval_bits(with.evaluate(d)), eval_bits(at_hit.evaluate(d)));
                let u = rng.next_vec3();
                assert_eq!(sample_bits(with.sample(u)), sample_bits(at_hit.sample(u)));
            }
        }
        assert!(cached > 2000, "{cached}");
    }
}
