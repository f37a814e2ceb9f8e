//! Shading normals: the surface description a BSDF is built on ([`ShadingGeometry`]) and
//! the adjoint correction for a shading normal that differs from the geometric one (the
//! rule is stated on [`Bsdf`]).

use super::{Bsdf, Transport};
use crate::math::{Frame, Vec2, Vec3, EPS_COSINE};

/// The surface a BSDF is evaluated on: the geometric normal (which decides sides and ray
/// offsets), the shading normal (the frame the lobes are evaluated in; it must lie on the
/// geometric normal's side, else the geometric normal is used) and the texture
/// coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingGeometry {
    pub normal: Vec3,
    /// [`Frame::quotient`] of `normal` (scenes keep it per triangle: no division a hit).
    pub normal_quotient: f32,
    pub shading_normal: Vec3,
    pub uv: Vec2,
    /// The position's derivative along u (dp/du; Mitsuba's), which orients anisotropic
    /// lobes: known where the material is anisotropic, else zero (any other value is
    /// read only by anisotropic lobes; zero orients them by [`Frame::from_z`]).
    pub dp_du: Vec3,
}

impl ShadingGeometry {
    /// A surface without shading normal and texture coordinates.
    pub fn flat(normal: Vec3) -> ShadingGeometry {
        ShadingGeometry {
            normal,
            normal_quotient: Frame::quotient(normal),
            shading_normal: normal,
            uv: Vec2::ZERO,
            dp_du: Vec3::ZERO,
        }
    }
}

impl Bsdf<'_> {
    /// The geometric normal in the shading frame, when it differs from n_s.
    #[inline]
    pub(super) fn local_ng(&self) -> Option<Vec3> {
        if self.shaded {
            Some(self.frame().to_local(self.normal_g))
        } else {
            None
        }
    }

    /// The shading-normal factor of a value for local generated direction `gen` (see the
    /// type's documentation); `None` when n_s and n_g disagree on the pair's sides or
    /// `gen` grazes the geometric surface. Exactly 1 without a shading normal.
    #[inline]
    pub(super) fn shading_factor(&self, gen: Vec3, ng: Option<Vec3>) -> Option<f32> {
        let Some(g) = ng else {
            return Some(1.0);
        };
        let fix = self.local_fix;
        let (cg_fix, cg_gen) = (fix.dot(g), gen.dot(g));
        if cg_gen.abs() < EPS_COSINE || (cg_fix * cg_gen < 0.0) != (fix.z * gen.z < 0.0) {
            return None;
        }
        Some(match self.transport {
            Transport::Radiance => gen.z.abs() / cg_gen.abs(),
            Transport::Importance => fix.z.abs() / cg_fix.abs(),
        })
    }
}

/// Cosine between local direction `v` and the geometric normal (signed); `ng`: the
/// geometric normal in the shading frame where it differs from the shading normal (z).
#[inline]
pub(super) fn cos_g(v: Vec3, ng: Option<Vec3>) -> f32 {
    match ng {
        None => v.z,
        Some(g) => v.dot(g),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;

    /// A shading normal tilted by `deg` degrees from `test_normal()`.
    fn tilted_shading(deg: f32) -> ShadingGeometry {
        let ng = test_normal();
        ShadingGeometry {
            normal: ng,
            normal_quotient: Frame::quotient(ng),
            shading_normal: dir_at(ng, deg, 1.3),
            uv: Vec2::ZERO,
            dp_du: Vec3::ZERO,
        }
    }

    fn shading_materials() -> Vec<Material> {
        vec![
            white(),
            glossy(20.0),
            Material::rough_plastic(Distribution::Ggx, 0.3, 1.5, Rgb::new(0.2, 0.5, 0.8)),
            gold(Distribution::Beckmann, 0.4),
            Material::rough_dielectric(Distribution::Ggx, 0.4, 1.5),
        ]
    }

    /// The stated adjoint policy (see [`Bsdf`]): with a shading normal tilted 30 degrees,
    /// for pairs (a, b) on the whole sphere, (1) the Importance BSDF of (fix a, gen b)
    /// equals the Radiance BSDF of (fix b, gen a) (the adjoint of a reciprocal f_s),
    /// (2) it equals the Radiance BSDF of (fix a, gen b) times
    /// |a.n_s| |b.n_g| / (|a.n_g| |b.n_s|), (3) the Radiance value is f_s (the lobes in
    /// the shading frame) times |b.n_s| / |b.n_g|, (4) `cos_gen` is |b.n_g| and the reverse
    /// pdfs stay the forward pdfs of the swapped pair; the factor is far from 1 for many
    /// pairs. (2) for reflection pairs only: refraction through a rough dielectric has its
    /// index ratio on top. Relative tolerance 1e-3 (rough dielectrics: their own 1e-3
    /// reciprocity); pairs within 0.05 of grazing either normal are skipped.
    #[test]
    fn shading_normal_adjoint_correction() {
        let geo = tilted_shading(30.0);
        let (ng, ns) = (geo.normal, geo.shading_normal);
        let mut rng = Rng::new(5, 6, 7);
        for m in &shading_materials() {
            let (mut nonzero, mut strong) = (0, 0);
            for _ in 0..20_000 {
                let a = uniform_sphere(rng.next_vec2()).0;
                let b = uniform_sphere(rng.next_vec2()).0;
                // Away from grazing, where world and local cosines differ by rounding.
                if [a.dot(ng), b.dot(ng), a.dot(ns), b.dot(ns)]
                    .iter()
                    .any(|c| c.abs() < 0.05)
                {
                    continue;
                }
                let (Some(imp_a), Some(rad_a), Some(rad_b)) = (
                    Bsdf::at(m, -a, &geo, Transport::Importance),
                    Bsdf::at(m, -a, &geo, Transport::Radiance),
                    Bsdf::at(m, -b, &geo, Transport::Radiance),
                ) else {
                    continue;
                };
                let ei = imp_a.evaluate(b);
                let er = rad_a.evaluate(b);
                let es = rad_b.evaluate(a);
                let (ei, er, es) = match (ei, er, es) {
                    (Some(ei), Some(er), Some(es)) => (ei, er, es),
                    (None, None, None) => continue,
                    other => panic!("{m:?}: only some directions evaluate: {other:?}"),
                };
                nonzero += 1;
                assert!(
                    rgb_close(ei.f, es.f, 1e-3),
                    "{m:?}: adjoint {} vs {}",
                    ei.f,
                    es.f
                );
                let factor =
                    a.dot(ns).abs() * b.dot(ng).abs() / (a.dot(ng).abs() * b.dot(ns).abs());
                if (factor - 1.0).abs() > 0.2 {
                    strong += 1;
                }
                // (Refraction pairs have the dielectric's own index ratio on top.)
                if a.dot(ng) * b.dot(ng) > 0.0 {
                    assert!(
                        rgb_close(ei.f, er.f * factor, 1e-3),
                        "{m:?}: factor {factor}"
                    );
                }
                assert!((ei.cos_gen - b.dot(ng).abs()).abs() < 1e-5);
                assert!(rel_close(er.pdf_rev_w, es.pdf_fwd_w, 1e-3), "{er:?} {es:?}");
                assert!(rel_close(er.pdf_fwd_w, es.pdf_rev_w, 1e-3), "{er:?} {es:?}");
                if let Some(flat) =
                    Bsdf::new(m, -a, ns, Transport::Radiance).and_then(|f| f.evaluate(b))
                {
                    let want = flat.f * (b.dot(ns).abs() / b.dot(ng).abs());
                    assert!(
                        rgb_close(er.f, want, 1e-3),
                        "{m:?}: {} vs f_s {}",
                        er.f,
                        want
                    );
                }
            }
            assert!(
                nonzero > 1000 && strong > 200,
                "{m:?}: {nonzero} pairs, {strong} strong"
            );
        }
        // Delta lobes: the weights follow the same rule (mirror: radiance weight 1).
        let mirror = Material::mirror(Rgb::ONE);
        let mut checked = 0;
        for _ in 0..2000 {
            let a = uniform_sphere(rng.next_vec2()).0;
            if a.dot(ng).abs() < 0.05 || a.dot(ns).abs() < 0.05 {
                continue;
            }
            let (Some(imp), Some(rad)) = (
                Bsdf::at(&mirror, -a, &geo, Transport::Importance),
                Bsdf::at(&mirror, -a, &geo, Transport::Radiance),
            ) else {
                continue;
            };
            let u = rng.next_vec3();
            let (Some(si), Some(sr)) = (imp.sample(u), rad.sample(u)) else {
                continue;
            };
            checked += 1;
            let b = sr.dir;
            assert!((si.dir - b).length() < 1e-6 && (si.cos_gen - b.dot(ng).abs()).abs() < 1e-5);
            let wr = sr.f.x * sr.cos_gen / sr.pdf_fwd_w;
            let wi = si.f.x * si.cos_gen / si.pdf_fwd_w;
            let factor = a.dot(ns).abs() * b.dot(ng).abs() / (a.dot(ng).abs() * b.dot(ns).abs());
            assert!(rel_close(wr, 1.0, 1e-4), "radiance mirror weight {wr}");
            assert!(
                rel_close(wi, factor, 1e-3),
                "importance mirror weight {wi} vs {factor}"
            );
        }
        assert!(checked > 500, "{checked}");
    }

    /// Light-leak guard: with a shading normal tilted 40 degrees, generated directions on
    /// the other side of the geometric surface than the fixed one give nothing for
    /// reflecting materials (evaluated, or sampled: never returned), and one-sided lobes
    /// seen from the geometric back side give nothing, even where the shading normal
    /// would call the pair a front-side reflection.
    #[test]
    fn no_scattering_below_the_geometric_surface() {
        let geo = tilted_shading(40.0);
        let ng = geo.normal;
        let mut rng = Rng::new(8, 9, 10);
        let reflecting = [
            white(),
            glossy(20.0),
            Material::rough_plastic(Distribution::Ggx, 0.3, 1.5, Rgb::splat(0.5)),
            gold(Distribution::Ggx, 0.3),
            Material::mirror(Rgb::ONE),
        ];
        let mut samples = 0;
        for m in &reflecting {
            for _ in 0..4000 {
                let a = uniform_sphere(rng.next_vec2()).0;
                let b = uniform_sphere(rng.next_vec2()).0;
                for transport in [Transport::Radiance, Transport::Importance] {
                    let Some(bsdf) = Bsdf::at(m, -a, &geo, transport) else {
                        continue;
                    };
                    if a.dot(ng) * b.dot(ng) < 0.0 || (a.dot(ng) < 0.0 && m.mirror == Rgb::ZERO) {
                        assert!(bsdf.evaluate(b).is_none(), "{m:?}: {a} -> {b} leaks");
                    }
                    if let Some(s) = bsdf.sample(rng.next_vec3()) {
                        samples += 1;
                        assert!(s.dir.dot(ng) * a.dot(ng) > 0.0, "{m:?}: sampled through");
                        if m.mirror == Rgb::ZERO {
                            assert!(a.dot(ng) > 0.0, "{m:?}: one-sided lobe from the back");
                        }
                    }
                }
            }
        }
        assert!(samples > 10_000, "{samples}");
    }
}
