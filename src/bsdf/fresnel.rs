//! Fresnel reflectances: smooth dielectric, thin dielectric sheet, conductor.

/// Fresnel reflectance of a smooth dielectric of index `ior`, or of a thin dielectric
/// sheet of index `thin_ior` where it is one (a material's `thin_ior` and `ior`), for a
/// direction with local cosine `cos` (signed); 1 without an index of refraction.
#[inline]
pub(super) fn fresnel_fix(thin_ior: Option<f32>, ior: Option<f32>, cos: f32) -> f32 {
    match thin_ior {
        Some(thin) => thin_reflectance(cos.abs(), thin),
        None => fresnel_dielectric(cos, ior),
    }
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
    use crate::bsdf::test_support::*;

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
}
