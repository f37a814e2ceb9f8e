//! Materials built from other materials, as Mitsuba's wrapper BSDFs build them: an opacity
//! mask over a material ([`mask`], Mitsuba's `mask`) and a weighted sum of two materials
//! ([`blend`], Mitsuba's `blendbsdf`: `(1 - w) A + w B`).
//!
//! A [`Material`] is a sum of optional parts, each with its own reflectance, so a blend is
//! exact whenever the two materials' parts can be scaled and summed into one material:
//! reflectances add, and a part present on one side only is kept with its scaled
//! reflectance. What cannot be summed is refused, naming what collides (two microfacet
//! parts, two textures on the same group of reflectances, different Phong exponents, a
//! dielectric's transmission that would have to be scaled). The functions return the
//! refusal as a static description for the caller's error message.
//!
//! Every part of a material is named in the destructuring patterns below, so that a new
//! part of [`Material`] does not compile until its blend rule is written.

use std::sync::Arc;

use super::material::{BlendWeight, Exact, Material, MaterialTextures, MicrofacetKind};
use crate::math::Rgb;
use crate::texture::Texture;

/// `material` seen through an opacity mask of constant opacity `alpha` (clamped to [0, 1]):
/// `alpha material + (1 - alpha) pass-through` (a mask of a mask multiplies the
/// opacities).
///
/// # Errors
/// Refused (the description says why) over a smooth or rough dielectric (their
/// transmission is not scaled by the tint that carries the opacity) and over Mitsuba's
/// exact smooth conductor and plastic (their lobe selection has no pass-through).
pub fn mask(material: &Material, alpha: f32) -> Result<Material, &'static str> {
    if material.ior.is_some() || material.rough_transmits() {
        return Err("a mask over a smooth or rough dielectric is not supported (its refraction cannot be scaled by the opacity)");
    }
    if material.exact.conductor.is_some() || material.exact.coat.is_some() {
        // Their lobe selection (`bsdf::terms`, exact terms) has no pass-through lobe.
        return Err(
            "a mask over Mitsuba's smooth conductor (with eta and k) or a plastic is not supported",
        );
    }
    Ok(Material::masked(material.clone(), alpha))
}

/// `material` seen through Mitsuba's `mask` with a textured opacity: per hit, alpha is the
/// texture's luminance at the hit's uv clamped to [0, 1] (times the opacity of a mask it
/// is nested in), the parts are scaled by alpha and the pass-through carries 1 - alpha,
/// so that lobe selection, values and pdfs (forward and reverse) take the hit's alpha.
///
/// # Errors
/// Refused (the description says why) over a smooth or rough dielectric (as [`mask`]),
/// over an anisotropic microfacet part (the BSDF keeps the hit's alpha where it keeps the
/// tangent's angle), over Mitsuba's smooth `conductor` and `plastic` (their lobe
/// selection has no pass-through) and over another textured opacity.
pub fn mask_textured(material: &Material, opacity: Arc<Texture>) -> Result<Material, &'static str> {
    if material.ior.is_some() || material.rough_transmits() {
        return Err("a mask over a smooth or rough dielectric is not supported (its refraction cannot be scaled by the opacity)");
    }
    if material.anisotropic() {
        return Err(
            "a mask with a textured 'opacity' over an anisotropic microfacet BSDF is not supported",
        );
    }
    if material.exact.conductor.is_some() || material.exact.coat.is_some() {
        return Err("a mask with a textured 'opacity' over a smooth conductor or a plastic is not supported");
    }
    if material.textures.opacity.is_some() {
        return Err("a mask with a textured 'opacity' over another mask with a textured 'opacity' is not supported");
    }
    let mut m = material.clone();
    m.opacity = Some(material.opacity.unwrap_or(1.0));
    m.textures.opacity = Some(opacity);
    Ok(m)
}

/// Mitsuba's `blendbsdf`: `(1 - w) a + w b` for a constant weight `w` (clamped to [0, 1]).
/// Opacities (constant) blend too: the result's opacity is `(1 - w) alpha_a + w alpha_b`
/// and its parts are the parts of each side scaled by that side's share of it.
///
/// # Errors
/// Refused (the description names what collides) when the scaled parts cannot be summed
/// into one material, or one side has a textured opacity.
pub fn blend(a: &Material, b: &Material, w: f32) -> Result<Material, &'static str> {
    let w = if w.is_nan() { 0.0 } else { w.clamp(0.0, 1.0) };
    if w == 0.0 {
        return Ok(a.clone());
    }
    if w == 1.0 {
        return Ok(b.clone());
    }
    if a.textures.opacity.is_some() || b.textures.opacity.is_some() {
        return Err("a blend of a mask with a textured 'opacity' is not supported");
    }
    if a.opacity.is_none() && b.opacity.is_none() {
        return sum(&scaled(a, 1.0 - w)?, &scaled(b, w)?);
    }
    let ka = (1.0 - w) * a.opacity.unwrap_or(1.0);
    let kb = w * b.opacity.unwrap_or(1.0);
    let alpha = ka + kb;
    if alpha <= 0.0 {
        return Ok(Material::null());
    }
    let opaque = |m: &Material| Material {
        opacity: None,
        ..m.clone()
    };
    let parts = sum(
        &scaled(&opaque(a), ka / alpha)?,
        &scaled(&opaque(b), kb / alpha)?,
    )?;
    Ok(Material {
        opacity: (alpha < 1.0).then_some(alpha),
        ..parts
    })
}

/// Mitsuba's `blendbsdf` with a textured weight: `(1 - w(uv)) a + w(uv) b` per hit, w the
/// texture's luminance clamped to [0, 1]. Exact where the two materials' parts lie in
/// different groups of reflectances (one has only a diffuse part, the other only
/// specular parts: Phong, mirror, a conductor, a rough conductor): the group of each is
/// scaled per hit through the material's tint ([`BlendWeight`]), so that the lobe
/// selection, the values and the pdfs all see the hit's weight.
///
/// # Errors
/// Refused (the description says why) for masked materials, dielectrics, plastics (their
/// coat weights both groups), blends of blends with a textured weight, and parts of both
/// groups on one side or of one group on both.
pub fn blend_textured(
    a: &Material,
    b: &Material,
    weight: Arc<Texture>,
) -> Result<Material, &'static str> {
    let groups = |m: &Material| -> Result<(bool, bool), &'static str> {
        if m.opacity.is_some() {
            return Err(
                "a blend with a textured 'weight' of masked or null materials is not supported",
            );
        }
        if m.transmits() {
            return Err("a blend with a textured 'weight' of a dielectric is not supported (its transmission cannot be scaled)");
        }
        if m.exact.coat.is_some() {
            return Err("a blend with a textured 'weight' of a plastic is not supported (its coat weights both groups of reflectances)");
        }
        let diffuse = m.diffuse != Rgb::ZERO;
        let specular = m.phong != Rgb::ZERO
            || m.mirror != Rgb::ZERO
            || m.rough.is_some()
            || m.exact.conductor.is_some();
        Ok((diffuse, specular))
    };
    if a.textures.weight.is_some() || b.textures.weight.is_some() {
        return Err("a blend of a blend with a textured 'weight' is not supported");
    }
    let ((da, sa), (db, sb)) = (groups(a)?, groups(b)?);
    let diffuse_is_second = if !sa && !db {
        false
    } else if !da && !sb {
        true
    } else {
        return Err("a blend with a textured 'weight' is supported where one BSDF has only a diffuse part and the other only specular parts (the weight scales the two groups of reflectances per hit)");
    };
    let mut m = sum(a, b)?;
    m.textures.weight = Some(BlendWeight {
        texture: weight,
        diffuse_is_second,
    });
    Ok(m)
}

/// True when `m` has no part at all (scatters nothing but a mask's pass-through).
fn is_empty(m: &Material) -> bool {
    m.diffuse == Rgb::ZERO
        && m.phong == Rgb::ZERO
        && m.mirror == Rgb::ZERO
        && m.ior.is_none()
        && m.thin_ior.is_none()
        && m.rough.is_none()
}

/// `m` with every reflectance scaled by `s` (`s` = 1: unchanged).
fn scaled(m: &Material, s: f32) -> Result<Material, &'static str> {
    if s == 1.0 {
        return Ok(m.clone());
    }
    let Material {
        diffuse,
        phong,
        phong_exponent,
        mirror,
        ior,
        two_sided,
        rough,
        thin_ior,
        textures,
        opacity,
        normal_map,
        exact,
    } = m.clone();
    if ior.is_some() || thin_ior.is_some() || m.rough_transmits() {
        return Err("a blend of a dielectric is not supported (its transmission cannot be scaled by the weight)");
    }
    Ok(Material {
        diffuse: diffuse * s,
        phong: phong * s,
        phong_exponent,
        mirror: mirror * s,
        ior,
        two_sided,
        rough: rough.map(|mut r| {
            r.specular *= s;
            r
        }),
        thin_ior,
        textures,
        opacity,
        normal_map,
        // A conductor's Fresnel factor and a coat scale with the parts they weight.
        exact,
    })
}

/// One group of reflectances summed: constant weights `ca`, `cb` over optional textures.
fn sum_group(
    ca: bool,
    ta: &Option<Arc<Texture>>,
    cb: bool,
    tb: &Option<Arc<Texture>>,
    what: &'static str,
) -> Result<Option<Arc<Texture>>, &'static str> {
    match (ta, tb) {
        (None, None) => Ok(None),
        (Some(x), Some(y)) if Arc::ptr_eq(x, y) || x == y => Ok(Some(x.clone())),
        (Some(x), None) if !cb => Ok(Some(x.clone())),
        (None, Some(y)) if !ca => Ok(Some(y.clone())),
        _ => Err(what),
    }
}

/// The sum of two opaque materials' parts.
fn sum(a: &Material, b: &Material) -> Result<Material, &'static str> {
    // An empty side adds nothing (its sidedness is irrelevant).
    if is_empty(b) && b.opacity.is_none() {
        return Ok(a.clone());
    }
    if is_empty(a) && a.opacity.is_none() {
        return Ok(b.clone());
    }
    let Material {
        diffuse: da,
        phong: pa,
        phong_exponent: ea,
        mirror: ma,
        ior: ia,
        two_sided: sa,
        rough: ra,
        thin_ior: ta,
        textures: xa,
        opacity: oa,
        normal_map: na,
        exact: exa,
    } = a.clone();
    let Material {
        diffuse: db,
        phong: pb,
        phong_exponent: eb,
        mirror: mb,
        ior: ib,
        two_sided: sb,
        rough: rb,
        thin_ior: tb,
        textures: xb,
        opacity: ob,
        normal_map: nb,
        exact: exb,
    } = b.clone();
    if oa.is_some() || ob.is_some() {
        return Err(
            "a blend of masked materials with a textured or nested opacity is not supported",
        );
    }
    // One perturbed normal per material: both sides need the same one.
    let normal_map = match (na, nb) {
        (None, None) => None,
        (Some(x), Some(y)) if Arc::ptr_eq(&x, &y) || x == y => Some(x),
        _ => {
            return Err("a blend of BSDFs with different normal or bump maps is not supported (one perturbed normal per material)")
        }
    };
    if sa != sb {
        return Err("a blend of a one-sided and a two-sided BSDF is not supported");
    }
    if pa != Rgb::ZERO && pb != Rgb::ZERO && ea != eb {
        return Err("a blend of two Phong lobes with different exponents is not supported");
    }
    let rough = match (ra, rb) {
        (Some(_), Some(_)) => return Err(
            "a blend of two microfacet BSDFs is not supported (one microfacet part per material)",
        ),
        (r, None) | (None, r) => r,
    };
    // Neither side is empty here: a coat would weight the other side's parts too, and a
    // conductor's Fresnel factor the other side's mirror.
    if exa.coat.is_some() || exb.coat.is_some() {
        return Err("a blend of a plastic with another BSDF is not supported (the plastic's coat would weight both)");
    }
    if exa.conductor.is_some() && mb != Rgb::ZERO || exb.conductor.is_some() && ma != Rgb::ZERO {
        return Err("a blend of a conductor with another mirror part is not supported");
    }
    let exact = Exact {
        conductor: exa.conductor.or(exb.conductor),
        coat: None,
        transmittance: exa.transmittance.or(exb.transmittance),
    };
    let plastic_a = matches!(ra.map(|r| r.kind), Some(MicrofacetKind::Plastic { .. }));
    let plastic_b = matches!(rb.map(|r| r.kind), Some(MicrofacetKind::Plastic { .. }));
    if (plastic_a && db != Rgb::ZERO) || (plastic_b && da != Rgb::ZERO) {
        return Err("a blend of a rough plastic with another diffuse part is not supported (the plastic's coat would weight both)");
    }
    let delta =
        |m: Rgb, i: Option<f32>, t: Option<f32>| m != Rgb::ZERO || i.is_some() || t.is_some();
    if (ia.is_some() || ta.is_some()) && delta(mb, ib, tb)
        || (ib.is_some() || tb.is_some()) && delta(ma, ia, ta)
    {
        return Err("a blend of a dielectric with another specular part is not supported");
    }
    let spec_a = pa != Rgb::ZERO || ma != Rgb::ZERO || ra.is_some();
    let spec_b = pb != Rgb::ZERO || mb != Rgb::ZERO || rb.is_some();
    if xa.weight.is_some() || xb.weight.is_some() {
        return Err("a blend of a blend with a textured 'weight' is not supported");
    }
    let textures = MaterialTextures {
        weight: None,
        opacity: None,
        diffuse: sum_group(
            da != Rgb::ZERO,
            &xa.diffuse,
            db != Rgb::ZERO,
            &xb.diffuse,
            "a blend with a textured diffuse reflectance on one side and another diffuse part on the other is not supported",
        )?,
        specular: sum_group(
            spec_a,
            &xa.specular,
            spec_b,
            &xb.specular,
            "a blend with a textured specular reflectance on one side and another specular part on the other is not supported",
        )?,
    };
    Ok(Material {
        diffuse: da + db,
        phong: pa + pb,
        phong_exponent: if pa != Rgb::ZERO { ea } else { eb },
        mirror: ma + mb,
        ior: ia.or(ib),
        two_sided: sa,
        rough,
        thin_ior: ta.or(tb),
        textures,
        opacity: None,
        normal_map,
        exact,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;
    use crate::math::{luminance, Vec2};

    fn lambert(c: f32) -> Material {
        Material::lambert(Rgb::splat(c))
    }

    /// Masks and blends of every kind the loader accepts.
    fn cases() -> Vec<(&'static str, Material)> {
        let gold = gold(Distribution::Ggx, 0.3);
        let two = Material {
            two_sided: true,
            ..lambert(0.7)
        };
        vec![
            ("mask 0.5 white", mask(&lambert(1.0), 0.5).unwrap()),
            ("mask 0.3 two-sided", mask(&two, 0.3).unwrap()),
            ("mask 0.4 gold", mask(&gold, 0.4).unwrap()),
            (
                "mask 0.6 thin",
                mask(&Material::thin_dielectric(1.5), 0.6).unwrap(),
            ),
            (
                "mask of mask",
                mask(&mask(&glossy(20.0), 0.5).unwrap(), 0.5).unwrap(),
            ),
            ("null", Material::null()),
            (
                "blend diffuse gold",
                blend(&lambert(0.8), &gold, 0.3).unwrap(),
            ),
            (
                "blend null diffuse",
                blend(&Material::null(), &lambert(0.9), 0.6).unwrap(),
            ),
            (
                "blend mirror phong",
                blend(&Material::mirror(Rgb::ONE), &glossy(30.0), 0.5).unwrap(),
            ),
        ]
    }

    /// Energy: the Monte Carlo albedo (f cos / pdf over 100k samples, delta lobes included)
    /// never exceeds 1 + 4 sigma; masks of white Lambert, of a thin sheet and `null` keep
    /// exactly all the energy (1 within 4 sigma + 1e-5), a mask passes 1 - alpha straight
    /// through (the pass-through's mean weight matches within 4 of its sigma + 1e-5).
    #[test]
    fn masks_and_blends_conserve_energy() {
        let normal = test_normal();
        for (ci, (name, m)) in cases().iter().enumerate() {
            for (k, &theta) in [0.0f32, 40.0, 75.0].iter().enumerate() {
                let bsdf = bsdf_from(m, dir_at(normal, theta, 0.3), normal, Transport::Radiance);
                let mut rng = Rng::new(36, ci as u64, k as u64);
                let n = 100_000;
                let (mut sum, mut sum2, mut pass, mut pass2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
                for _ in 0..n {
                    let Some(s) = bsdf.sample(rng.next_vec3()) else {
                        continue;
                    };
                    let w = (s.f * s.cos_gen / s.pdf_fwd_w).max_element() as f64;
                    sum += w;
                    sum2 += w * w;
                    if s.lobe == Lobe::Refract && m.thin_ior.is_none() {
                        assert!((s.dir - bsdf.world_dir_fix() * -1.0).length() < 1e-5);
                        pass += w;
                        pass2 += w * w;
                    }
                }
                let mean = sum / n as f64;
                let sigma = ((sum2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
                let tol = 4.0 * sigma + 1e-5;
                assert!(mean <= 1.0 + tol, "{name} at {theta}: albedo {mean}");
                if matches!(*name, "mask 0.5 white" | "mask 0.6 thin" | "null") {
                    assert!(
                        (mean - 1.0).abs() <= tol,
                        "{name} at {theta}: albedo {mean}"
                    );
                }
                if let Some(a) = m.opacity.filter(|_| m.thin_ior.is_none()) {
                    let want = 1.0 - a as f64;
                    let p = pass / n as f64;
                    let sigma_pass = ((pass2 / n as f64 - p * p).max(0.0) / n as f64).sqrt();
                    assert!(
                        (p - want).abs() <= 4.0 * sigma_pass + 1e-5,
                        "{name}: pass-through {} vs {want}",
                        pass / n as f64
                    );
                }
            }
        }
    }

    /// The values are the definitions: a mask's non-delta value is alpha times the nested
    /// one, a blend's (1 - w) A + w B (1e-5 relative), for random direction pairs, both
    /// transports, flat and with a shading normal.
    #[test]
    fn values_are_the_scaled_sums() {
        let gold = gold(Distribution::Beckmann, 0.2);
        let pairs: Vec<(Material, Vec<(f32, Material)>)> = vec![
            (mask(&gold, 0.4).unwrap(), vec![(0.4, gold.clone())]),
            (
                blend(&lambert(0.8), &gold, 0.3).unwrap(),
                vec![(0.7, lambert(0.8)), (0.3, gold.clone())],
            ),
            (
                blend(&glossy(10.0), &Material::mirror(Rgb::ONE), 0.25).unwrap(),
                vec![(0.75, glossy(10.0))],
            ),
        ];
        let mut rng = Rng::new(36, 7, 7);
        let mut compared = 0;
        for (m, parts) in &pairs {
            for k in 0..4000 {
                let geo = random_geometry(&mut rng, k % 2 == 0);
                let ray = uniform_sphere(rng.next_vec2()).0;
                let gen = uniform_sphere(rng.next_vec2()).0;
                let transport = TRANSPORTS[k % 2];
                let got = Bsdf::at(m, ray, &geo, transport).and_then(|b| b.evaluate(gen));
                let want = parts
                    .iter()
                    .filter_map(|(w, p)| {
                        Bsdf::at(p, ray, &geo, transport)
                            .and_then(|b| b.evaluate(gen))
                            .map(|e| e.f * *w)
                    })
                    .fold(None, |acc: Option<Rgb>, f| {
                        Some(acc.unwrap_or(Rgb::ZERO) + f)
                    });
                match (got, want) {
                    (Some(g), Some(w)) => {
                        compared += 1;
                        assert!(rgb_close(g.f, w, 1e-5), "{m:?}: {} vs {w}", g.f);
                    }
                    (None, None) => {}
                    (g, w) => panic!("{m:?}: {g:?} vs {w:?}"),
                }
            }
        }
        assert!(compared > 1500, "{compared}");
    }

    /// Reciprocity: f(a, b) == f(b, a) and pdf_rev_w(a -> b) == pdf_fwd_w(b -> a) (1e-4
    /// relative) for every case and random pairs; the pass-through's pdfs are equal both
    /// ways (a delta lobe's selection probability is the same from either side).
    #[test]
    fn masks_and_blends_are_reciprocal() {
        let normal = test_normal();
        let mut rng = Rng::new(36, 9, 9);
        for (name, m) in cases() {
            let mut nonzero = 0;
            for _ in 0..4000 {
                let (a, b) = (
                    uniform_sphere(rng.next_vec2()).0,
                    uniform_sphere(rng.next_vec2()).0,
                );
                if a.dot(normal).abs() < 1e-2 || b.dot(normal).abs() < 1e-2 {
                    continue;
                }
                let (ba, bb) = (
                    bsdf_from(&m, a, normal, Transport::Radiance),
                    bsdf_from(&m, b, normal, Transport::Radiance),
                );
                match (ba.evaluate(b), bb.evaluate(a)) {
                    (Some(x), Some(y)) => {
                        nonzero += 1;
                        assert!(rgb_close(x.f, y.f, 1e-4), "{name}: {} vs {}", x.f, y.f);
                        assert!(rel_close(x.pdf_rev_w, y.pdf_fwd_w, 1e-4), "{name}");
                        assert!(rel_close(x.pdf_fwd_w, y.pdf_rev_w, 1e-4), "{name}");
                    }
                    (None, None) => {}
                    other => panic!("{name}: only one direction evaluates: {other:?}"),
                }
                if let Some(s) = ba.sample(Vec3::new(0.5, 0.5, 1.0 - 1e-7)) {
                    if s.lobe == Lobe::Refract {
                        assert_eq!(s.pdf_fwd_w, s.pdf_rev_w, "{name}");
                        let back = bsdf_from(&m, s.dir, normal, Transport::Radiance);
                        assert!(rel_close(
                            back.delta_probability(),
                            ba.delta_probability(),
                            1e-5
                        ));
                    }
                }
            }
            let has_non_delta = m.diffuse != Rgb::ZERO || m.phong != Rgb::ZERO || m.rough.is_some();
            assert!(!has_non_delta || nonzero > 500, "{name}: {nonzero}");
        }
    }

    /// Chi-square fit of the non-delta sampling of masks and blends to their pdf (the
    /// pass-through falls in the rejected cell: the acceptance fraction is the non-delta
    /// pdf's integral, 1 - P(pass-through)).
    #[test]
    fn chi2_masks_and_blends() {
        for (ci, (name, m)) in cases().iter().enumerate() {
            if m.diffuse == Rgb::ZERO && m.phong == Rgb::ZERO && m.rough.is_none() {
                continue;
            }
            for (k, &t) in FIX_ANGLES.iter().enumerate() {
                eprintln!("{name}");
                chi2_case(m, t, 100_000, 360 + (ci * 3 + k) as u64);
            }
        }
    }

    /// What cannot be summed or masked is refused, naming what collides; weights 0 and 1
    /// pick one side whatever the other is.
    #[test]
    fn collisions_are_refused() {
        let gold = gold(Distribution::Ggx, 0.3);
        let glass = Material::glass(1.5);
        let rough_glass = Material::rough_dielectric(Distribution::Ggx, 0.3, 1.5);
        assert!(mask(&glass, 0.5).unwrap_err().contains("dielectric"));
        assert!(mask(&rough_glass, 0.5).unwrap_err().contains("dielectric"));
        let smooth_gold = Material::conductor(Rgb::ONE, Rgb::splat(0.2), Rgb::splat(3.0));
        assert!(mask(&smooth_gold, 0.5)
            .unwrap_err()
            .contains("smooth conductor"));
        assert!(blend(&gold, &gold, 0.5).unwrap_err().contains("microfacet"));
        assert!(blend(&glass, &lambert(0.5), 0.5)
            .unwrap_err()
            .contains("dielectric"));
        assert!(blend(&glossy(10.0), &glossy(20.0), 0.5)
            .unwrap_err()
            .contains("exponents"));
        let two = Material {
            two_sided: true,
            ..lambert(0.5)
        };
        assert!(blend(&two, &lambert(0.5), 0.5)
            .unwrap_err()
            .contains("two-sided"));
        let textured = with_random_textures(&mut Rng::new(1, 2, 3), lambert(0.5));
        if textured.textures.diffuse.is_some() {
            assert!(blend(&textured, &lambert(0.2), 0.5)
                .unwrap_err()
                .contains("diffuse"));
            // the same texture on both sides sums
            let b = blend(&textured, &textured, 0.5).unwrap();
            assert_eq!(b.textures.diffuse, textured.textures.diffuse);
        }
        assert_eq!(blend(&glass, &gold, 0.0).unwrap(), glass);
        assert_eq!(blend(&glass, &gold, 1.0).unwrap(), gold);
        let b = blend(&Material::null(), &lambert(1.0), 0.25).unwrap();
        assert_eq!(b.opacity, Some(0.25));
        assert!((b.diffuse.x - 1.0).abs() < 1e-6);
        assert!(Material::null().is_null() && !mask(&lambert(1.0), 0.01).unwrap().is_null());
        // Mitsuba's exact models: a coat weights everything under it, a conductor's
        // Fresnel factor its mirror.
        let plastic = Material::plastic(Rgb::splat(0.5), Rgb::ONE, 1.5, false, None);
        assert!(blend(&plastic, &lambert(0.5), 0.5)
            .unwrap_err()
            .contains("plastic"));
        let metal = Material::conductor(Rgb::ONE, Rgb::splat(0.2), Rgb::splat(3.0));
        assert!(blend(&metal, &Material::mirror(Rgb::ONE), 0.5)
            .unwrap_err()
            .contains("conductor"));
        let b = blend(&metal, &lambert(0.5), 0.5).unwrap();
        assert_eq!(b.exact.conductor, metal.exact.conductor);
        assert_eq!(b.mirror, Rgb::splat(0.5));
        assert_eq!(b.diffuse, Rgb::splat(0.25));
    }

    /// A checkerboard weight: w = luminance(0.3, 0.4, 0.5) on the (0, 0) quarter tiles,
    /// luminance(0.9, 0.8, 0.7) on the others.
    fn checker() -> Arc<Texture> {
        Arc::new(Texture::Checkerboard {
            color0: Rgb::new(0.3, 0.4, 0.5),
            color1: Rgb::new(0.9, 0.8, 0.7),
            to_uv: crate::texture::UvTransform::IDENTITY,
        })
    }

    /// A textured blend evaluated at a hit equals the constant blend of the hit's weight:
    /// values, both pdfs and the reverse continuation (1e-5 relative) for random
    /// directions on the two tiles, both orders of the two materials and a smooth
    /// conductor's, both transports; the two tiles differ.
    #[test]
    fn textured_blend_is_the_constant_blend_of_the_hits_weight() {
        let gold = gold(Distribution::Ggx, 0.3);
        let mut rng = Rng::new(37, 1, 2);
        let normal = test_normal();
        let metal = Material::conductor(Rgb::ONE, Rgb::splat(0.2), Rgb::splat(3.0));
        for (a, b) in [
            (lambert(0.8), gold.clone()),
            (gold.clone(), lambert(0.8)),
            (metal, lambert(0.6)),
        ] {
            let textured = blend_textured(&a, &b, checker()).unwrap();
            let mut values = Vec::new();
            for uv in [Vec2::new(0.25, 0.25), Vec2::new(0.75, 0.25)] {
                let w = luminance(checker().eval(uv));
                let constant = blend(&a, &b, w).unwrap();
                let geo = ShadingGeometry {
                    uv,
                    ..ShadingGeometry::flat(normal)
                };
                for k in 0..2000 {
                    let fix = dir_at(normal, 70.0 * rng.next_f32(), 6.0 * rng.next_f32());
                    let gen = uniform_sphere(rng.next_vec2()).0;
                    let t = TRANSPORTS[k % 2];
                    let x = Bsdf::at(&textured, -fix, &geo, t).unwrap();
                    let y = Bsdf::at(&constant, -fix, &geo, t).unwrap();
                    match (x.evaluate(gen), y.evaluate(gen)) {
                        (None, None) => {}
                        (Some(e), Some(c)) => {
                            assert!(rgb_close(e.f, c.f, 1e-5), "{} vs {}", e.f, c.f);
                            assert!(rel_close(e.pdf_fwd_w, c.pdf_fwd_w, 1e-5));
                            assert!(rel_close(e.pdf_rev_w, c.pdf_rev_w, 1e-5));
                            assert!(rel_close(e.continuation_rev, c.continuation_rev, 1e-5));
                            if k == 0 {
                                values.push(e.f);
                            }
                        }
                        (e, c) => panic!("{e:?} vs {c:?}"),
                    }
                    assert!(rel_close(
                        x.continuation_prob(),
                        y.continuation_prob(),
                        1e-5
                    ));
                }
            }
            assert!(values.len() < 2 || values[0] != values[1]);
        }
    }

    /// Sampling against the pdf (chi-square) of textured blends at uv (0, 0) (weight
    /// luminance(color0)). (Energy and reciprocity follow from the equality with the
    /// constant blend at each hit, tested above, and the constant blends' own tests.)
    #[test]
    fn textured_blend_samples_its_pdf() {
        let gold = gold(Distribution::Beckmann, 0.2);
        for (i, (a, b)) in [
            (lambert(0.8), gold.clone()),
            (pure_phong(0.7, 20.0), lambert(0.6)),
        ]
        .iter()
        .enumerate()
        {
            let m = blend_textured(a, b, checker()).unwrap();
            for (k, &t) in FIX_ANGLES.iter().enumerate() {
                chi2_case(&m, t, 200_000, 3700 + 3 * i as u64 + k as u64);
            }
        }
    }

    /// A checkerboard opacity of colours `c0`, `c1` (tiles of a quarter of uv space).
    fn opacity_checker(c0: Rgb, c1: Rgb) -> Arc<Texture> {
        Arc::new(Texture::Checkerboard {
            color0: c0,
            color1: c1,
            to_uv: crate::texture::UvTransform::IDENTITY,
        })
    }

    /// A textured mask at a hit is, bit for bit, the constant mask of the hit's alpha (the
    /// texture's clamped luminance): values, both pdfs, the reverse continuation, samples
    /// (direction, value, pdfs, lobe), the continuation and the delta probability, for
    /// random flat and shaded hits on both tiles of a checkerboard (and on a texture of
    /// one colour), both transports, over diffuse, Phong, rough gold, a thin sheet and a
    /// constant mask; the two tiles differ.
    #[test]
    fn textured_mask_is_the_constant_mask_of_the_hits_alpha() {
        let gold = gold(Distribution::Ggx, 0.3);
        let two = Material {
            two_sided: true,
            ..lambert(0.7)
        };
        let inners = [
            lambert(0.8),
            two,
            glossy(20.0),
            gold,
            Material::thin_dielectric(1.5),
            mask(&lambert(0.6), 0.7).unwrap(),
        ];
        let (c0, c1) = (Rgb::new(0.3, 0.4, 0.5), Rgb::new(0.9, 0.8, 0.7));
        let mut rng = Rng::new(38, 1, 2);
        let bits = |x: &dyn std::fmt::Debug| format!("{x:?}");
        for (i, inner) in inners.iter().enumerate() {
            for tex in [opacity_checker(c0, c1), opacity_checker(c1, c1)] {
                let textured = mask_textured(inner, tex.clone()).unwrap();
                for uv in [Vec2::new(0.25, 0.25), Vec2::new(0.75, 0.25)] {
                    let alpha = luminance(tex.eval(uv)).clamp(0.0, 1.0);
                    let constant = mask(inner, alpha).unwrap();
                    for k in 0..1500 {
                        let geo = ShadingGeometry {
                            uv,
                            ..random_geometry(&mut rng, k % 2 == 0)
                        };
                        let ray = uniform_sphere(rng.next_vec2()).0;
                        let gen = uniform_sphere(rng.next_vec2()).0;
                        let t = TRANSPORTS[k % 2];
                        let x = Bsdf::at(&textured, ray, &geo, t);
                        let y = Bsdf::at(&constant, ray, &geo, t);
                        let (Some(x), Some(y)) = (x, y) else {
                            assert_eq!(x.is_none(), y.is_none(), "{i}");
                            continue;
                        };
                        assert_eq!(bits(&x.evaluate(gen)), bits(&y.evaluate(gen)), "{i}");
                        let rnd = rng.next_vec3();
                        assert_eq!(bits(&x.sample(rnd)), bits(&y.sample(rnd)), "{i}");
                        assert_eq!(
                            x.continuation_prob().to_bits(),
                            y.continuation_prob().to_bits()
                        );
                        assert_eq!(
                            x.delta_probability().to_bits(),
                            y.delta_probability().to_bits()
                        );
                        assert_eq!(bits(&x.world_dir_fix()), bits(&y.world_dir_fix()));
                    }
                }
            }
            // The two tiles of the checkerboard give different pass-through probabilities.
            let textured = mask_textured(inner, opacity_checker(c0, c1)).unwrap();
            let normal = test_normal();
            let fix = dir_at(normal, 30.0, 0.3);
            let at = |uv: Vec2| {
                let geo = ShadingGeometry {
                    uv,
                    ..ShadingGeometry::flat(normal)
                };
                let b = Bsdf::at(&textured, -fix, &geo, Transport::Radiance).unwrap();
                b.probs.refract
            };
            assert_ne!(at(Vec2::new(0.25, 0.25)), at(Vec2::new(0.75, 0.25)), "{i}");
        }
    }

    /// Sampling against the pdf (chi-square) of textured masks at uv (0, 0) (alpha
    /// luminance(color0)); the pass-through falls in the rejected cell.
    #[test]
    fn textured_mask_samples_its_pdf() {
        let tex = opacity_checker(Rgb::new(0.3, 0.4, 0.5), Rgb::ONE);
        for (i, inner) in [glossy(20.0), gold(Distribution::Beckmann, 0.2)]
            .iter()
            .enumerate()
        {
            let m = mask_textured(inner, tex.clone()).unwrap();
            for (k, &t) in FIX_ANGLES.iter().enumerate() {
                chi2_case(&m, t, 200_000, 3800 + 3 * i as u64 + k as u64);
            }
        }
    }

    /// What a textured opacity cannot scale is refused, saying why; a constant mask of a
    /// textured one multiplies its constant factor.
    #[test]
    fn textured_mask_refusals() {
        let tex = opacity_checker(Rgb::splat(0.2), Rgb::splat(0.8));
        let aniso = gold(Distribution::Ggx, 0.3).with_roughness(0.05, 0.3);
        let metal = Material::conductor(Rgb::ONE, Rgb::splat(0.2), Rgb::splat(3.0));
        let plastic = Material::plastic(Rgb::splat(0.5), Rgb::ONE, 1.5, false, None);
        let once = mask_textured(&lambert(0.5), tex.clone()).unwrap();
        for (m, needle) in [
            (Material::glass(1.5), "dielectric"),
            (aniso, "anisotropic"),
            (metal, "conductor"),
            (plastic, "plastic"),
            (once.clone(), "another mask"),
        ] {
            let e = mask_textured(&m, tex.clone()).unwrap_err();
            assert!(e.contains(needle), "{e}");
        }
        let e = blend(&once, &lambert(0.5), 0.5).unwrap_err();
        assert!(e.contains("textured 'opacity'"), "{e}");
        assert!(blend_textured(&once, &gold(Distribution::Ggx, 0.3), tex.clone()).is_err());
        let twice = mask(&once, 0.5).unwrap();
        assert_eq!(twice.opacity, Some(0.5));
        assert!(twice.textures.opacity.is_some());
        assert!(!once.is_null());
    }

    /// What a per-hit weight cannot scale is refused, saying why.
    #[test]
    fn textured_blend_refusals() {
        let gold = gold(Distribution::Ggx, 0.3);
        let mixed = blend(&lambert(0.5), &gold, 0.5).unwrap();
        let plastic = Material::plastic(Rgb::splat(0.5), Rgb::ONE, 1.5, false, None);
        for (a, b, needle) in [
            (lambert(0.5), lambert(0.3), "only a diffuse part"),
            (mixed.clone(), lambert(0.3), "only a diffuse part"),
            (Material::glass(1.5), lambert(0.3), "dielectric"),
            (plastic, gold.clone(), "plastic"),
            (Material::null(), gold.clone(), "masked"),
        ] {
            let e = blend_textured(&a, &b, checker()).unwrap_err();
            assert!(e.contains(needle), "{e}");
        }
        let inner = blend_textured(&lambert(0.5), &gold, checker()).unwrap();
        let e = blend_textured(&inner, &Material::black(), checker()).unwrap_err();
        assert!(e.contains("blend of a blend"), "{e}");
    }
}
