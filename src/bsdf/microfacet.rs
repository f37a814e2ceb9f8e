//! Microfacet BSDF parts: the distributions, Smith shadowing, the half-vector sampling,
//! and the [`Lobe::Glossy`] lobe built from them.
//!
//! Microfacet BSDFs (Walter et al. 2007, GGX or Beckmann, Smith shadowing): one non-delta
//! lobe, [`Lobe::Glossy`]. Isotropic parts sample the half vector with density
//! D(m) |m.n| (no visible-normal sampling); anisotropic parts take D, G1 and the
//! visible-normal sampling of Mitsuba 3 (see [`super::anisotropic`]) in the frame whose
//! x axis is the tangent.
//!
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
//!
//! Lobe selection by luminance albedo: conductor `lum(specular F_c(cos_fix))`, plastic
//! coat `lum(specular) F(cos_fix)` and base `lum(diffuse) (1 - F(cos_fix))`, dielectric
//! `lum(specular) F(cos_fix) + 1 - F(cos_fix)`. Russian roulette keeps the spec's rule with
//! the microfacet reflectance treated like the mirror term (`specular F(cos_fix)`, and
//! `1 - F(cos_fix)` for the dielectric's transmission like smooth glass).

use super::fresnel::{fresnel_conductor, fresnel_dielectric};
use super::material::{Distribution, Microfacet, MicrofacetKind};
use super::terms::DirTerms;
use super::{Bsdf, BsdfSample, Lobe, Lobes, Transport};
use crate::math::{Rgb, Vec3, EPS_COSINE, PI};

impl Microfacet {
    /// The distribution of normals D(m) for the local normal `m` (m.z > 0).
    fn d(&self, m: Vec3) -> f32 {
        if self.anisotropic() {
            return self.d_aniso(m);
        }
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
        if self.anisotropic() {
            return self.g1_aniso(v, m);
        }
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
            let pdf = if self.anisotropic() {
                // Visible normals: D_x(h) / (4 x.h).
                sel * self.visible_pdf(x, h) / (4.0 * xh)
            } else {
                sel * self.d(h) * h.z / (4.0 * xh)
            };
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
            // The density of h (D h.z, or the visible normals' D_x(h)) times the
            // refraction's Jacobian eta^2 |g.h| / denom^2.
            let pdf = if self.anisotropic() {
                t * self.visible_pdf(x, h) * eta * eta * (-gh) / denom2
            } else {
                t * d * h.z * eta * eta * (-gh) / denom2
            };
            (Rgb::splat(f), pdf)
        }
    }

    /// Samples a generated local direction from `fix`; `sel` in [0, 1) chooses reflection
    /// or refraction for dielectrics.
    fn sample(&self, fix: Vec3, u: glam::Vec2, sel: f32) -> Option<Vec3> {
        let flip = fix.z < 0.0;
        let x = if flip { -fix } else { fix };
        let m = if self.anisotropic() {
            self.sample_visible(x, u)
        } else {
            self.sample_normal(u)
        };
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

impl Bsdf<'_> {
    /// The microfacet lobe's value and weighted pdfs for local direction `gen`, any sides
    /// (`None` when zero); `rev` as for [`Bsdf::eval_diffuse`]. Not inlined: its two
    /// microfacet evaluations would weigh on the diffuse and Phong path of
    /// [`Bsdf::eval_non_delta`].
    #[inline(never)]
    pub(super) fn eval_glossy(&self, gen: Vec3, rev: &DirTerms) -> Option<Lobes> {
        if self.probs.glossy == 0.0 && rev.probs.glossy == 0.0 {
            return None;
        }
        let mf = self.material.microfacet(&self.tint)?;
        let fix = self.local_fix;
        let (mut f, pdf_fwd) = mf.eval(fix, gen, self.transport);
        if f == Rgb::ZERO {
            return None;
        }
        if fix.z * gen.z < 0.0 {
            f = super::exact::transmitted(self.material, f);
        }
        let (_, pdf_rev) = mf.eval(gen, fix, self.transport);
        #[cfg(test)]
        let pdf_rev = if mf.anisotropic() {
            pdf_rev * super::anisotropic::WRONG_ANISOTROPIC_REVERSE.with(|f| f.get())
        } else {
            pdf_rev
        };
        Some(Lobes {
            f,
            pdf_fwd_w: self.probs.glossy * pdf_fwd,
            pdf_rev_w: rev.probs.glossy * pdf_rev,
        })
    }

    /// Samples the microfacet lobe: `sel` (from `rnd.z`, rescaled to the lobe's share of
    /// the selection) picks reflection or refraction; the direction is then evaluated as
    /// [`Bsdf::evaluate`] will see it.
    #[inline(always)]
    pub(super) fn sample_glossy(&self, rnd: Vec3, ng: Option<Vec3>) -> Option<BsdfSample> {
        let p = self.probs;
        let u = glam::Vec2::new(rnd.x, rnd.y);
        let fix = self.local_fix;
        let lobe = Lobe::Glossy;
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
        Some(BsdfSample {
            f: e.f,
            dir,
            cos_gen: e.cos_gen,
            pdf_fwd_w: e.pdf_fwd_w,
            pdf_rev_w: e.pdf_rev_w,
            continuation_rev: e.continuation_rev,
            lobe,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;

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

    /// The continuation probability an evaluation or a sample reports for the reverse walk
    /// (`continuation_rev`) is that of the BSDF seen from the generated direction (1e-5
    /// relative: the world-space round trip of a sampled direction may move its last bit),
    /// and for rough conductors and plastics it differs from the forward one for most
    /// pairs.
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

    /// Rough dielectrics (ior 1.5; GGX, Beckmann; alpha 0.1, 0.5) for pairs on the whole
    /// sphere, reflection and refraction pairs: pdf_rev_w(a -> b) == pdf_fwd_w(b -> a)
    /// and vice versa (1e-3 relative: the Fresnel term of a refraction pair is computed
    /// from the outside direction, the half vector from either), and the adjoint relation
    /// f_importance(fix a, gen b) == f_radiance(fix b, gen a) (1e-3); refraction pairs
    /// occur.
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
    /// above 0.6 (single-scattering loss: ~0.64 for GGX alpha 0.5 at 60 degrees inside),
    /// and at least 0.99 at alpha 0.01 away from grazing (nearly smooth: checks the
    /// refraction's normalisation).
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
}
