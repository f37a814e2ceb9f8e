//! The Lambertian lobe: `f = diffuse coat_fix coat_gen / pi`, sampled with the cosine-weighted
//! hemisphere (solid-angle pdf `cos_gen / pi`), front side only.
//!
//! Besides the lobe as [`Bsdf::eval_non_delta`] sums it ([`Bsdf::eval_diffuse`]), this
//! file holds the fast path of the common plain diffuse wall
//! ([`NonDelta::Lambert`](super::terms::NonDelta::Lambert)): [`Bsdf::eval_lambert`] and
//! [`Bsdf::sample_lambert`], the general path's operations for that case without the
//! tests and terms that cannot apply there. The value and the pdf are one function each
//! for both paths ([`Bsdf::diffuse_value`], [`diffuse_pdf_w`]); the test
//! `lambert_fast_path_matches_general_path` ties the rest of the two paths bit for bit.

use super::terms::DirTerms;
use super::{zero, Bsdf, BsdfEval, BsdfSample, Lobe, Lobes};
use crate::math::sampling::cos_hemisphere;
use crate::math::{Rgb, Vec3, EPS_COSINE, INV_PI};

/// The Lambertian lobe's solid-angle pdf for a direction with local cosine `cos`, times
/// the lobe's selection probability `prob`. One function for the general path and the
/// fast path, so the two cannot differ.
#[inline(always)]
fn diffuse_pdf_w(prob: f32, cos: f32) -> f32 {
    prob * cos * INV_PI
}

impl Bsdf<'_> {
    /// The Lambertian lobe's value for the coat transmission `coat_gen` at the generated
    /// direction (the fixed direction's is `self.coat`). One function for the general
    /// path and the fast path, so the two cannot differ.
    #[inline(always)]
    fn diffuse_value(&self, coat_gen: f32) -> Rgb {
        self.material.diffuse * self.tint.diffuse * (self.coat * coat_gen * INV_PI)
    }

    /// Adds the Lambertian lobe's value and pdfs for local direction `gen` (both
    /// directions on the front side); `rev`: the terms of the BSDF seen from `gen`.
    #[inline]
    pub(super) fn eval_diffuse(&self, gen: Vec3, rev: &DirTerms, e: &mut Lobes) {
        let fix = self.local_fix;
        e.pdf_fwd_w += diffuse_pdf_w(self.probs.diffuse, gen.z);
        e.pdf_rev_w += diffuse_pdf_w(rev.probs.diffuse, fix.z);
        e.f += self.diffuse_value(rev.coat);
    }

    /// [`Bsdf::evaluate`] of a BSDF whose only non-delta lobe is the Lambertian one, with
    /// flat shading: the same operations as [`Bsdf::eval_non_delta`] takes for it (the
    /// same bits), without the frame (only the generated direction's cosine is needed),
    /// the other lobes' tests and the reverse terms' selection.
    #[inline(always)]
    pub(super) fn eval_lambert(&self, world_gen: Vec3) -> Option<BsdfEval> {
        // `Frame::to_local(world_gen).z`: the frame's z axis is the normal.
        let cos = world_gen.dot(self.shading_normal);
        let fix = self.local_fix;
        // Both directions on the front side (and not grazing), as `eval_non_delta` asks.
        if (fix.z < EPS_COSINE) | (cos < EPS_COSINE) {
            return None;
        }
        // The reverse terms are the fixed direction's (no direction-dependent terms).
        let f = self.diffuse_value(self.coat);
        if zero(f) {
            return None;
        }
        Some(BsdfEval {
            f,
            cos_gen: cos.abs(),
            pdf_fwd_w: diffuse_pdf_w(self.probs.diffuse, cos),
            pdf_rev_w: diffuse_pdf_w(self.probs.diffuse, fix.z),
            continuation_rev: self.continuation,
        })
    }

    /// [`Bsdf::sample`] of the Lambertian lobe of a BSDF whose only non-delta lobe it is
    /// ([`NonDelta::Lambert`](super::terms::NonDelta::Lambert)), as [`Bsdf::eval_lambert`]
    /// is of [`Bsdf::evaluate`]: the operations the general path takes for it (the same
    /// bits), without the other lobes' tests and the reverse terms' selection (the fixed
    /// direction's: the material does not depend on the direction) and without the
    /// shading-normal factor (flat).
    #[inline(always)]
    pub(super) fn sample_lambert(&self, u: glam::Vec2) -> Option<BsdfSample> {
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
        let pdf_fwd_w = 0.0 + diffuse_pdf_w(self.probs.diffuse, gen.z);
        let pdf_rev_w = 0.0 + diffuse_pdf_w(self.probs.diffuse, fix.z);
        let f = Rgb::ZERO + self.diffuse_value(self.coat);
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
}

#[cfg(test)]
mod tests {
    use crate::bsdf::test_support::*;

    /// Chi-square fit of Lambert sampling to its pdf at normal, 45 degree and 80 degree
    /// incidence (200k samples, significance 1e-3 per case, see `chi2_case`).
    #[test]
    fn chi2_lambert() {
        for (k, &t) in FIX_ANGLES.iter().enumerate() {
            chi2_case(&white(), t, 200_000, 10 + k as u64);
        }
    }

    /// Twin test of the Lambertian fast path ([`NonDelta::Lambert`]): `eval_lambert` and
    /// `sample_lambert` against the general path (`eval_general`, and `sample`'s general
    /// lobe selection) of the same BSDF, for random plain diffuse materials (coloured,
    /// with and without a mirror part and textures, one- and two-sided), random flat
    /// surfaces, fixed directions on both sides, both transports, and random generated
    /// directions and sample numbers: every field the same bits, `None` alike.
    #[test]
    fn lambert_fast_path_matches_general_path() {
        let mut rng = Rng::new(2027, 1, 1);
        let (mut evaluated, mut sampled) = (0, 0);
        for k in 0..3000 {
            let mut m = Material::lambert(random_positive_rgb(&mut rng));
            if k % 2 == 0 {
                m.mirror = random_rgb(&mut rng);
            }
            m.two_sided = k % 5 == 0;
            if k % 3 == 0 {
                m = with_random_textures(&mut rng, m);
            }
            let geo = random_geometry(&mut rng, false);
            let ray = uniform_sphere(rng.next_vec2()).0;
            for transport in TRANSPORTS {
                let Some(fast) = Bsdf::at(&m, ray, &geo, transport) else {
                    continue;
                };
                assert_eq!(fast.non_delta, NonDelta::Lambert, "{m:?}");
                let general = Bsdf {
                    non_delta: NonDelta::General,
                    ..fast
                };
                for _ in 0..20 {
                    let d = uniform_sphere(rng.next_vec2()).0;
                    let e = eval_bits(fast.evaluate(d));
                    assert_eq!(e, eval_bits(general.evaluate(d)), "{m:?} {d}");
                    evaluated += e.is_some() as usize;
                    let u = rng.next_vec3();
                    let s = sample_bits(fast.sample(u));
                    assert_eq!(s, sample_bits(general.sample(u)), "{m:?} {u}");
                    sampled += s.is_some() as usize;
                }
            }
        }
        assert!(
            evaluated > 20_000 && sampled > 20_000,
            "{evaluated} {sampled}"
        );
    }
}
