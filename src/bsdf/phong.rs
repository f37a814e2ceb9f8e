//! The energy-normalised Phong lobe: `f = phong (n + 2) / (2 pi) cos_r^n` with `cos_r` the
//! cosine between the generated direction and the fixed one's mirror direction, sampled
//! around that mirror direction with the pdf `(n + 1) / (2 pi) cos_r^n`; front side only.

use super::specular::reflect_local;
use super::terms::DirTerms;
use super::{Bsdf, Lobes};
use crate::math::sampling::power_cos_hemisphere;
use crate::math::{Frame, Vec3, INV_PI};

/// Dot products below this between the Phong lobe axis and a direction count as zero.
const EPS_PHONG: f32 = 1e-3;

impl Bsdf<'_> {
    /// Adds the Phong lobe's value and pdfs, as [`Bsdf::eval_diffuse`].
    #[inline]
    pub(super) fn eval_phong(&self, gen: Vec3, rev: &DirTerms, e: &mut Lobes) {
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

    /// A direction sampled from the Phong lobe around the mirror direction of the fixed one
    /// (local frame; may lie below the surface, where the lobe evaluates to nothing).
    #[inline(always)]
    pub(super) fn sample_phong_dir(&self, u: glam::Vec2) -> Vec3 {
        let axis = reflect_local(self.local_fix);
        Frame::from_z(axis).to_world(power_cos_hemisphere(u, self.material.phong_exponent))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;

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
