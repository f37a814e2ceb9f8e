//! The delta lobes: the mirror ([`Lobe::Reflect`](super::Lobe::Reflect), weighted by the
//! Fresnel reflectance of a smooth or thin dielectric, 1 otherwise) and the refraction
//! ([`Lobe::Refract`](super::Lobe::Refract)) of a smooth dielectric (Snell's law, weight
//! `1 - F`, radiance scaled by the squared index ratio) or a thin sheet (straight
//! through, weight `1 - R'`). Delta lobes never evaluate; sampled, their `f` is
//! pre-divided by the cosine (see the module contract). The Fresnel term at the fixed
//! direction is the same function ([`fresnel_fix`]) the lobe selection uses; Mitsuba's
//! smooth conductor and plastic weight the mirror by their own Fresnel factor
//! ([`mirror_fresnel`], shared with their lobe selection), and `specular_transmittance`
//! multiplies the transmissions ([`transmitted`]).

use super::exact::{mirror_fresnel, transmitted};
use super::fresnel::fresnel_fix;
use super::material::pass_through;
use super::{Bsdf, Transport};
use crate::math::{Rgb, Vec3};

impl Bsdf<'_> {
    /// Fresnel reflectance at the fixed direction (1 without an index of refraction), as
    /// [`DirTerms::new`](super::terms::DirTerms::new) computes it.
    #[inline]
    fn fresnel(&self) -> f32 {
        fresnel_fix(self.material.thin_ior, self.material.ior, self.local_fix.z)
    }

    /// The mirror lobe's direction and value (`f` pre-divided by the cosine); `None` where
    /// the shading factor is (n_s and n_g disagree).
    #[inline(always)]
    pub(super) fn sample_reflect(&self, ng: Option<Vec3>) -> Option<(Vec3, Rgb)> {
        let gen = reflect_local(self.local_fix);
        if let Some(fresnel) = mirror_fresnel(self.material, self.local_fix.z) {
            let factor = self.shading_factor(gen, ng)? / gen.z.abs();
            let f = self.material.mirror * self.tint.specular * fresnel * factor;
            return Some((gen, f));
        }
        let f = self.material.mirror
            * self.tint.specular
            * (self.fresnel() / gen.z.abs() * self.shading_factor(gen, ng)?);
        Some((gen, f))
    }

    /// A thin sheet's transmission or a mask's pass-through: straight through, no index
    /// ratio (without `thin_ior` the Fresnel term is 1 and only the mask's 1 - alpha is
    /// left).
    #[inline(always)]
    pub(super) fn sample_thin_transmit(&self, ng: Option<Vec3>) -> Option<(Vec3, Rgb)> {
        let gen = -self.local_fix;
        let sheet = 1.0 - self.fresnel();
        let opacity = self.opacity();
        let f = match (self.material.exact.transmittance, opacity) {
            (None, _) => Rgb::splat(
                pass_through(opacity, sheet) / gen.z.abs() * self.shading_factor(gen, ng)?,
            ),
            (Some(_), None) => transmitted(
                self.material,
                Rgb::splat(sheet / gen.z.abs() * self.shading_factor(gen, ng)?),
            ),
            // The sheet's transmission is tinted, the mask's pass-through is not.
            (Some(_), Some(a)) => {
                (transmitted(self.material, Rgb::splat(sheet)) * a + Rgb::splat(1.0 - a))
                    * (self.shading_factor(gen, ng)? / gen.z.abs())
            }
        };
        Some((gen, f))
    }

    /// A smooth dielectric's refraction by Snell's law; `None` at total internal reflection
    /// (then all is in the mirror lobe) or without an index of refraction.
    #[inline(always)]
    pub(super) fn sample_refract(&self, ng: Option<Vec3>) -> Option<(Vec3, Rgb)> {
        let fix = self.local_fix;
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
        Some((gen, transmitted(self.material, f)))
    }
}

/// Mirror direction about the local normal.
#[inline]
pub(super) fn reflect_local(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, -v.y, v.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;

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
}
