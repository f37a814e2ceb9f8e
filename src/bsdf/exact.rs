//! Mitsuba 3's models that Weld's own materials lack ([`Exact`]): the smooth conductor's
//! per-channel complex Fresnel mirror, the plastics' coat (smooth `plastic`, rough
//! `roughplastic`) with Mitsuba's internal-scattering normalisation, and the rough coat's
//! tabulated transmission ([`RoughCoat`]).
//!
//! Lobe selection follows Mitsuba's `specular_sampling_weight` w: a smooth coat reflects
//! with probability `F w / (F w + (1 - F)(1 - w))` (F at the fixed direction), a rough
//! coat selects its microfacet lobe with `(1 - T) w / ((1 - T) w + T (1 - w))` (T the
//! table's transmission at the fixed direction); the rest goes to the diffuse lobe. A
//! conductor has one lobe. Russian roulette: the maximum channel of the reflected albedo
//! estimate `diffuse T + specular (1 - T)` (coats) or `specular F_c` (conductor),
//! clamped to 1. Everything depends on the fixed direction only, and the reverse terms
//! are the same functions of the generated direction (the contract of [`super`]).

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use super::fresnel::{fresnel_conductor, fresnel_dielectric};
use super::material::{Coat, Distribution, Exact, RoughCoat, RES};
use super::Material;
use crate::math::Rgb;

/// Mitsuba's approximation of the diffuse Fresnel reflectance of a dielectric interface
/// with relative index `eta` (transmitted over incident side): Egan and Hilgeman's fit
/// below 1, d'Eon and Irving's polynomial in 1 / eta above.
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636 * inv + eta * (eta * -1.4399 + 0.7099) + 0.6681
    } else {
        let c = [0.919317f32, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881];
        c.iter().rev().fold(0.0, |acc, &k| acc * inv + k)
    }
}

/// Cache key: distribution, alpha and eta bits.
type Key = (bool, u32, u32);

impl RoughCoat {
    /// The tables for a coat of relative index `eta` with the given roughness, computed
    /// once per process for each (distribution, alpha, eta).
    pub fn of(distribution: Distribution, alpha: f32, eta: f32) -> Arc<RoughCoat> {
        static CACHE: OnceLock<Mutex<HashMap<Key, Arc<RoughCoat>>>> = OnceLock::new();
        let key = (
            distribution == Distribution::Ggx,
            alpha.to_bits(),
            eta.to_bits(),
        );
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        if let Some(c) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
            return c;
        }
        let c = Arc::new(RoughCoat::compute(distribution, alpha as f64, eta as f64));
        if let Ok(mut map) = cache.lock() {
            map.insert(key, c.clone());
        }
        c
    }

    fn compute(distribution: Distribution, alpha: f64, eta: f64) -> RoughCoat {
        let mut transmittance = [0.0f32; RES];
        let mut internal = 0.0f64;
        for (i, t) in transmittance.iter_mut().enumerate() {
            let mu = (i as f64 / (RES - 1) as f64).max(1e-6);
            *t = (1.0 - rough_reflectance(distribution, alpha, mu, eta)) as f32;
            internal += rough_reflectance(distribution, alpha, mu, 1.0 / eta) * mu;
        }
        RoughCoat {
            transmittance,
            internal_reflectance: (2.0 * internal / RES as f64) as f32,
        }
    }

    /// The transmission at cosine `cos` in [0, 1], interpolated linearly between the
    /// table's entries.
    pub fn transmittance_at(&self, cos: f32) -> f32 {
        let x = cos.clamp(0.0, 1.0) * (RES - 1) as f32;
        let i = (x as usize).min(RES - 2);
        let w1 = x - i as f32;
        (1.0 - w1) * self.transmittance[i] + w1 * self.transmittance[i + 1]
    }
}

/// Directional albedo of a rough dielectric interface's reflection (relative index `eta`,
/// transmitted over incident side; specular 1) at incident cosine `mu`: the mean of
/// F(wi.m) G1(wo, m) over the visible normals m of wi, integrated by the midpoint rule
/// over the unit square that maps to microfacet normals with density D(m) m.z (each
/// weighted by the visible-normal density over D(m) m.z, G1(wi, m) wi.m / (mu m.z)); the
/// azimuth over half a turn (wi lies in the xz plane: the integrand is symmetric in y).
pub fn rough_reflectance(distribution: Distribution, alpha: f64, mu: f64, eta: f64) -> f64 {
    const N_THETA: usize = 256;
    const N_PHI: usize = 64;
    let wi = glam::DVec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let a2 = alpha * alpha;
    let mut sum = 0.0;
    for i in 0..N_THETA {
        let u = (i as f64 + 0.5) / N_THETA as f64;
        let tan2 = match distribution {
            Distribution::Beckmann => -a2 * (1.0 - u).ln(),
            Distribution::Ggx => a2 * u / (1.0 - u),
        };
        let cos_m = 1.0 / (1.0 + tan2).sqrt();
        let sin_m = tan2.sqrt() * cos_m;
        for j in 0..N_PHI {
            let phi = std::f64::consts::PI * (j as f64 + 0.5) / N_PHI as f64;
            let m = glam::DVec3::new(sin_m * phi.cos(), sin_m * phi.sin(), cos_m);
            let c = wi.dot(m);
            if c <= 0.0 {
                continue;
            }
            let wo = 2.0 * c * m - wi;
            if wo.z <= 0.0 {
                continue;
            }
            let visible = g1(distribution, alpha, wi, m) * c / (mu * cos_m);
            sum += visible * fresnel_f64(c, eta) * g1(distribution, alpha, wo, m);
        }
    }
    sum / (N_THETA * N_PHI) as f64
}

/// Smith's G1 in f64 (the same forms as the renderer's: Beckmann's rational fit, GGX
/// exact).
fn g1(distribution: Distribution, alpha: f64, v: glam::DVec3, m: glam::DVec3) -> f64 {
    if v.dot(m) * v.z <= 0.0 {
        return 0.0;
    }
    let tan2 = (v.x * v.x + v.y * v.y) / (v.z * v.z);
    if tan2 == 0.0 {
        return 1.0;
    }
    match distribution {
        Distribution::Beckmann => {
            let a = 1.0 / (alpha * tan2.sqrt());
            if a >= 1.6 {
                1.0
            } else {
                (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a)
            }
        }
        Distribution::Ggx => 2.0 / (1.0 + (1.0 + alpha * alpha * tan2).sqrt()),
    }
}

/// Unpolarised dielectric Fresnel reflectance in f64 for incident cosine `c` > 0 and
/// relative index `eta` (transmitted over incident side); 1 at total internal reflection.
pub fn fresnel_f64(c: f64, eta: f64) -> f64 {
    let sin_t2 = (1.0 - c * c) / (eta * eta);
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (c - eta * cos_t) / (c + eta * cos_t);
    let rp = (eta * c - cos_t) / (eta * c + cos_t);
    0.5 * (rs * rs + rp * rp)
}

impl Coat {
    /// The coat's transmission T at the local cosine `cos` (0 on the back side).
    pub fn transmission(&self, cos: f32) -> f32 {
        if !(cos > 0.0) {
            return 0.0;
        }
        match &self.rough {
            Some(table) => table.transmittance_at(cos),
            None => 1.0 - fresnel_dielectric(cos, Some(self.eta)),
        }
    }
}

impl Exact {
    /// True when some exact model changes the lobe selection (a conductor or a coat).
    #[inline]
    pub(super) fn selects(&self) -> bool {
        self.conductor.is_some() || self.coat.is_some()
    }
}

/// The mirror lobe's Fresnel factor of an exact model at the fixed direction's local
/// cosine `cos` (0 on the back side): the conductor's per channel or the smooth coat's;
/// `None` for the other materials (their mirror keeps [`super::fresnel::fresnel_fix`]).
pub(super) fn mirror_fresnel(material: &Material, cos: f32) -> Option<Rgb> {
    let exact = &material.exact;
    if let Some(c) = &exact.conductor {
        if !(cos > 0.0) {
            return Some(Rgb::ZERO);
        }
        let (eta, k) = (c.eta, c.k);
        return Some(Rgb::new(
            fresnel_conductor(cos, eta.x, k.x),
            fresnel_conductor(cos, eta.y, k.y),
            fresnel_conductor(cos, eta.z, k.z),
        ));
    }
    match &exact.coat {
        Some(coat) if coat.rough.is_none() => Some(if cos > 0.0 {
            Rgb::splat(fresnel_dielectric(cos, Some(coat.eta)))
        } else {
            Rgb::ZERO
        }),
        _ => None,
    }
}

/// The transmission factor of `material` (Mitsuba's `specular_transmittance`) applied
/// to a transmitted value `f`.
#[inline]
pub(super) fn transmitted(material: &Material, f: Rgb) -> Rgb {
    match material.exact.transmittance {
        Some(t) => f * t,
        None => f,
    }
}

impl Material {
    /// Mitsuba's smooth `conductor`: a mirror of reflectance `specular` times the complex
    /// Fresnel reflectance of `eta + i k` (relative to the outside), front side only.
    pub fn conductor(specular: Rgb, eta: Rgb, k: Rgb) -> Material {
        let mut m = Material::mirror(specular);
        m.exact.conductor = Some(super::material::Conductor { eta, k });
        m
    }

    /// Mitsuba's `plastic` (`rough` `None`) or `roughplastic` (`Some((distribution,
    /// alpha))`): a dielectric coat of relative index `eta` reflecting `specular` over a
    /// diffuse base of reflectance `diffuse`, with Mitsuba's internal-scattering
    /// normalisation (`nonlinear`: per channel) and its `specular_sampling_weight`.
    pub fn plastic(
        diffuse: Rgb,
        specular: Rgb,
        eta: f32,
        nonlinear: bool,
        rough: Option<(Distribution, f32)>,
    ) -> Material {
        let table = rough.map(|(d, alpha)| RoughCoat::of(d, alpha, eta));
        let fdr_int = match &table {
            Some(t) => t.internal_reflectance,
            None => fresnel_diffuse_reflectance(1.0 / eta),
        };
        let base = if nonlinear {
            diffuse / (Rgb::ONE - diffuse * fdr_int)
        } else {
            diffuse / (1.0 - fdr_int)
        };
        let mean = |c: Rgb| (c.x + c.y + c.z) / 3.0;
        let (dm, sm) = (mean(diffuse), mean(specular));
        let specular_weight = if dm + sm > 0.0 { sm / (dm + sm) } else { 0.5 };
        let mut m = match rough {
            Some((d, alpha)) => {
                let mut m = Material::rough_plastic(d, alpha, eta, base);
                if let Some(r) = m.rough.as_mut() {
                    r.specular = specular;
                }
                m
            }
            None => Material {
                mirror: specular,
                ..Material::lambert(base)
            },
        };
        m.exact.coat = Some(Coat {
            eta,
            specular_weight,
            rough: table,
        });
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;

    /// Mitsuba's fits: Fdr 0.0918 outside and 0.5968 inside glass of 1.5 (1e-3), each
    /// within 1 % of the exact 2 int F(mu) mu dmu.
    #[test]
    fn diffuse_fresnel_reflectance_fits() {
        let exact = |eta: f64| {
            let n = 100_000;
            (0..n)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / n as f64;
                    2.0 * fresnel_f64(mu, eta) * mu / n as f64
                })
                .sum::<f64>()
        };
        assert!((fresnel_diffuse_reflectance(1.5) - 0.0918).abs() < 1e-3);
        assert!((fresnel_diffuse_reflectance(1.0 / 1.5) - 0.5968).abs() < 1e-3);
        for eta in [1.33f32, 1.5, 1.8] {
            for e in [eta, 1.0 / eta] {
                let (fit, x) = (fresnel_diffuse_reflectance(e) as f64, exact(e as f64));
                assert!((fit - x).abs() < 0.01 * x, "{e}: {fit} vs {x}");
            }
        }
    }

    /// The rough coat's tables tend to the smooth interface's as alpha -> 0: T(mu) =
    /// 1 - F(mu) (2e-3 for mu >= 0.1) and the internal reflectance to 2 mean(F_int mu)
    /// (5e-3); rougher coats transmit less at grazing angles than smooth ones reflect
    /// there would suggest (T stays in [0, 1]).
    #[test]
    fn rough_coat_tends_to_the_smooth_coat() {
        for d in DISTRIBUTIONS {
            let c = RoughCoat::of(d, 1e-3, 1.5);
            let mut smooth_internal = 0.0;
            for i in 0..RES {
                let mu = (i as f64 / (RES - 1) as f64).max(1e-6);
                smooth_internal += 2.0 * fresnel_f64(mu, 1.0 / 1.5) * mu / RES as f64;
                if mu >= 0.1 {
                    let want = 1.0 - fresnel_f64(mu, 1.5);
                    assert!(
                        (c.transmittance[i] as f64 - want).abs() < 2e-3,
                        "{d:?} {mu}"
                    );
                }
            }
            let got = c.internal_reflectance as f64;
            assert!(
                (got - smooth_internal).abs() < 5e-3,
                "{got} vs {smooth_internal}"
            );
            let r = RoughCoat::of(d, 0.5, 1.5);
            assert!(r.transmittance.iter().all(|t| (0.0..=1.0).contains(t)));
            assert!(Arc::ptr_eq(&r, &RoughCoat::of(d, 0.5, 1.5)));
        }
    }

    /// Chi-square fit of Mitsuba's rough plastic (both lobes, Mitsuba's selection) and
    /// of the smooth plastic's diffuse lobe is covered by `tests/bsdf_exact.rs`.
    #[test]
    fn chi2_exact_rough_plastic() {
        for (di, &d) in DISTRIBUTIONS.iter().enumerate() {
            for (k, &t) in FIX_ANGLES.iter().enumerate() {
                let m =
                    Material::plastic(Rgb::new(0.3, 0.5, 0.7), Rgb::ONE, 1.5, true, Some((d, 0.3)));
                chi2_case(&m, t, 200_000, 900 + 3 * di as u64 + k as u64);
            }
        }
    }
}
