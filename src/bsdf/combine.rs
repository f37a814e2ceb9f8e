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

use super::material::{Material, MaterialTextures, MicrofacetKind};
use crate::math::Rgb;
use crate::texture::Texture;

/// `material` seen through an opacity mask of constant opacity `alpha` (clamped to [0, 1]):
/// `alpha material + (1 - alpha) pass-through` (a mask of a mask multiplies the
/// opacities).
///
/// # Errors
/// Refused (the description says why) over a smooth or rough dielectric: their
/// transmission is not scaled by the tint that carries the opacity.
pub fn mask(material: &Material, alpha: f32) -> Result<Material, &'static str> {
    if material.ior.is_some() || material.rough_transmits() {
        return Err("a mask over a smooth or rough dielectric is not supported (its refraction cannot be scaled by the opacity)");
    }
    Ok(Material::masked(material.clone(), alpha))
}

/// Mitsuba's `blendbsdf`: `(1 - w) a + w b` for a constant weight `w` (clamped to [0, 1]).
/// Opacities (constant) blend too: the result's opacity is `(1 - w) alpha_a + w alpha_b`
/// and its parts are the parts of each side scaled by that side's share of it.
///
/// # Errors
/// Refused (the description names what collides) when the scaled parts cannot be summed
/// into one material.
pub fn blend(a: &Material, b: &Material, w: f32) -> Result<Material, &'static str> {
    let w = if w.is_nan() { 0.0 } else { w.clamp(0.0, 1.0) };
    if w == 0.0 {
        return Ok(a.clone());
    }
    if w == 1.0 {
        return Ok(b.clone());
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
    } = b.clone();
    if oa.is_some() || ob.is_some() {
        return Err("a blend of masked materials with a textured or nested opacity is not supported");
    }
    if sa != sb {
        return Err("a blend of a one-sided and a two-sided BSDF is not supported");
    }
    if pa != Rgb::ZERO && pb != Rgb::ZERO && ea != eb {
        return Err("a blend of two Phong lobes with different exponents is not supported");
    }
    let rough = match (ra, rb) {
        (Some(_), Some(_)) => {
            return Err("a blend of two microfacet BSDFs is not supported (one microfacet part per material)")
        }
        (r, None) | (None, r) => r,
    };
    let plastic_a = matches!(ra.map(|r| r.kind), Some(MicrofacetKind::Plastic { .. }));
    let plastic_b = matches!(rb.map(|r| r.kind), Some(MicrofacetKind::Plastic { .. }));
    if (plastic_a && db != Rgb::ZERO) || (plastic_b && da != Rgb::ZERO) {
        return Err("a blend of a rough plastic with another diffuse part is not supported (the plastic's coat would weight both)");
    }
    let delta = |m: Rgb, i: Option<f32>, t: Option<f32>| m != Rgb::ZERO || i.is_some() || t.is_some();
    if (ia.is_some() || ta.is_some()) && delta(mb, ib, tb)
        || (ib.is_some() || tb.is_some()) && delta(ma, ia, ta)
    {
        return Err("a blend of a dielectric with another specular part is not supported");
    }
    let spec_a = pa != Rgb::ZERO || ma != Rgb::ZERO || ra.is_some();
    let spec_b = pb != Rgb::ZERO || mb != Rgb::ZERO || rb.is_some();
    let textures = MaterialTextures {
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
    })
}
