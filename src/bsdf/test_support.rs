//! Helpers shared by the BSDF tests: materials, directions, tolerances and the
//! chi-square goodness-of-fit test of sampling against the pdf.

pub(super) use super::*;
pub(super) use crate::math::rng::Rng;
pub(super) use crate::math::sampling::uniform_sphere;
pub(super) use crate::math::{Frame, Rgb, Vec3};

pub(super) const WHITE: f32 = 0.803922;
pub(super) const GLASS_IOR: f32 = 1.6;

pub(super) fn white() -> Material {
    Material::lambert(Rgb::splat(WHITE))
}

/// The spec's glossy material with a chosen exponent (the spec's is 90).
pub(super) fn glossy(n: f32) -> Material {
    Material::glossy(Rgb::splat(0.1), Rgb::splat(0.7), n)
}

pub(super) fn pure_phong(rho: f32, n: f32) -> Material {
    Material::glossy(Rgb::ZERO, Rgb::splat(rho), n)
}

/// A tilted normal, so that the local frames are not axis aligned.
pub(super) fn test_normal() -> Vec3 {
    Vec3::new(0.3, -0.5, 0.8).normalize()
}

/// Unit world direction at `theta_deg` from `normal` (beyond 90 degrees: the back side).
pub(super) fn dir_at(normal: Vec3, theta_deg: f32, phi: f32) -> Vec3 {
    let t = theta_deg.to_radians();
    Frame::from_z(normal)
        .to_world(Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos()))
        .normalize()
}

/// The BSDF seen from fixed direction `fix` (the ray travels along `-fix`).
pub(super) fn bsdf_from(m: &Material, fix: Vec3, normal: Vec3, transport: Transport) -> Bsdf<'_> {
    Bsdf::new(m, -fix, normal, transport).expect("non-grazing fixed direction")
}

pub(super) fn rel_close(a: f32, b: f32, rel: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + f32::MIN_POSITIVE
}

pub(super) fn rgb_close(a: Rgb, b: Rgb, rel: f32) -> bool {
    rel_close(a.x, b.x, rel) && rel_close(a.y, b.y, rel) && rel_close(a.z, b.z, rel)
}

/// Upper quantile of the chi-square distribution with `dof` degrees of freedom at
/// significance 1e-3, by the Wilson-Hilferty cube-root normal approximation.
pub(super) fn chi2_threshold(dof: usize) -> f64 {
    const Z_1E3: f64 = 3.090_232_3; // standard normal quantile at 1 - 1e-3
    let k = dof as f64;
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + Z_1E3 * a.sqrt()).powi(3)
}

/// Pearson's statistic after pooling every cell with expected count < 5 into one cell
/// (merged into the smallest regular cell if the pool itself stays below 5).
/// Returns (statistic, degrees of freedom).
pub(super) fn chi2_pooled(observed: &[f64], expected: &[f64]) -> (f64, usize) {
    let mut cells: Vec<(f64, f64)> = Vec::new();
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for (&o, &e) in observed.iter().zip(expected) {
        if e < 5.0 {
            pool_o += o;
            pool_e += e;
        } else {
            cells.push((o, e));
        }
    }
    if pool_o > 0.0 || pool_e > 0.0 {
        if pool_e >= 5.0 || cells.is_empty() {
            cells.push((pool_o, pool_e));
        } else {
            let i = (0..cells.len())
                .min_by(|&a, &b| cells[a].1.total_cmp(&cells[b].1))
                .unwrap();
            cells[i].0 += pool_o;
            cells[i].1 += pool_e;
        }
    }
    assert!(cells.len() >= 2, "too few cells for a chi-square test");
    let stat = cells
        .iter()
        .map(|&(o, e)| {
            if e > 0.0 {
                (o - e) * (o - e) / e
            } else {
                f64::INFINITY
            }
        })
        .sum();
    (stat, cells.len() - 1)
}

pub(super) const N_THETA: usize = 20;
pub(super) const N_PHI: usize = 40;
/// Sub-cells per bin side for the midpoint-rule integration of the pdf.
pub(super) const SUB: usize = 16;

/// Chi-square goodness-of-fit of `sample` against `pdf` for one material and one fixed
/// direction at `theta_fix_deg` from the normal.
///
/// Generated directions are binned on the front hemisphere of the local frame
/// (20 theta x 40 phi bins), plus one cell for rejected samples (`None`) and delta-lobe samples. Expected
/// counts: N times the pdf integrated over each bin with a 16 x 16 midpoint rule
/// (exact solid angle per sub-cell); the rejected cell expects N (1 - integral).
/// Also checks that each sample's value and pdfs agree with `evaluate` and that the
/// acceptance fraction equals the pdf's integral within 5 binomial sigma (plus 2e-4
/// for the quadrature: the midpoint rule's error, ~h^2/24 times the lobe's relative
/// curvature ~n, is below 1e-4 for n = 90 with h = 0.28 degrees). Significance 1e-3
/// per case: the seeds are fixed, so a correct implementation passes deterministically;
/// the threshold says how unlikely a failure would be for another seed.
pub(super) fn chi2_case(m: &Material, theta_fix_deg: f32, n: usize, seed: u64) {
    chi2_case_on(m, theta_fix_deg, n, seed, false)
}

/// `chi2_case`, with `full_sphere` binning the whole sphere (2 N_THETA theta bins) for
/// BSDFs that transmit; the fixed direction may then lie on the back side.
pub(super) fn chi2_case_on(
    m: &Material,
    theta_fix_deg: f32,
    n: usize,
    seed: u64,
    full_sphere: bool,
) {
    use std::f64::consts::PI as PI64;
    let normal = test_normal();
    let frame = Frame::from_z(normal);
    let fix = dir_at(normal, theta_fix_deg, 0.7);
    let bsdf = bsdf_from(m, fix, normal, Transport::Radiance);
    let n_theta = if full_sphere { 2 * N_THETA } else { N_THETA };
    let dtheta = 0.5 * PI64 / N_THETA as f64;
    let dphi = 2.0 * PI64 / N_PHI as f64;
    let cells = n_theta * N_PHI;
    let mut observed = vec![0.0f64; cells + 1];
    let mut rng = Rng::new(seed, 1, theta_fix_deg.to_bits() as u64);
    for _ in 0..n {
        let Some(s) = bsdf.sample(rng.next_vec3()) else {
            observed[cells] += 1.0;
            continue;
        };
        if s.lobe.is_delta() {
            // Delta lobes (a mask's pass-through) fall outside the non-delta pdf's
            // integral, in the rejected cell: the acceptance check below still holds.
            observed[cells] += 1.0;
            continue;
        }
        let e = bsdf
            .evaluate(s.dir)
            .expect("sampled direction must evaluate to non-zero");
        // Re-deriving the local direction from the world one moves it by ~1e-7,
        // hence the small absolute allowance (grazing cosines).
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * a.abs().max(b.abs()) + 1e-6;
        assert!(
            close(e.pdf_fwd_w, s.pdf_fwd_w)
                && close(e.pdf_rev_w, s.pdf_rev_w)
                && close(e.f.x, s.f.x)
                && close(e.f.y, s.f.y)
                && close(e.f.z, s.f.z),
            "sample {s:?} disagrees with evaluate {e:?} (fix {:?}, gen {:?})",
            bsdf.local_fix,
            frame.to_local(s.dir)
        );
        let local = frame.to_local(s.dir);
        assert!(
            full_sphere || local.z > 0.0,
            "reflection below the surface: {local:?}"
        );
        let theta = (local.z.clamp(-1.0, 1.0) as f64).acos();
        let phi = (local.y as f64).atan2(local.x as f64) + PI64;
        let i = ((theta / dtheta) as usize).min(n_theta - 1);
        let j = ((phi / dphi) as usize).min(N_PHI - 1);
        observed[i * N_PHI + j] += 1.0;
    }
    let mut expected = vec![0.0f64; cells + 1];
    // Transmitted lobes are narrower (compressed by refraction): finer quadrature.
    let sub = if full_sphere { 3 * SUB } else { SUB };
    let (ht, hp) = (dtheta / sub as f64, dphi / sub as f64);
    let mut integral = 0.0;
    for i in 0..n_theta {
        for j in 0..N_PHI {
            let mut p = 0.0;
            for a in 0..sub {
                let t0 = i as f64 * dtheta + a as f64 * ht;
                let (tm, omega) = (t0 + 0.5 * ht, (t0.cos() - (t0 + ht).cos()) * hp);
                for b in 0..sub {
                    let ph = j as f64 * dphi + (b as f64 + 0.5) * hp - PI64;
                    let local = Vec3::new(
                        (tm.sin() * ph.cos()) as f32,
                        (tm.sin() * ph.sin()) as f32,
                        tm.cos() as f32,
                    );
                    p += bsdf.pdf(frame.to_world(local), false) as f64 * omega;
                }
            }
            integral += p;
            expected[i * N_PHI + j] = p * n as f64;
        }
    }
    expected[cells] = (1.0 - integral).max(0.0) * n as f64;
    let accepted = 1.0 - observed[cells] / n as f64;
    let q = integral.clamp(0.0, 1.0);
    let sigma = (q * (1.0 - q) / n as f64).sqrt();
    assert!(
        (accepted - integral).abs() <= 5.0 * sigma + 2e-4,
        "{m:?} at {theta_fix_deg} deg: accepted {accepted}, pdf integral {integral}"
    );
    let (stat, dof) = chi2_pooled(&observed, &expected);
    let limit = chi2_threshold(dof);
    assert!(
        stat < limit,
        "{m:?} at {theta_fix_deg} deg: chi2 {stat} >= {limit} (dof {dof})"
    );
}

pub(super) const FIX_ANGLES: [f32; 3] = [0.0, 45.0, 80.0];

/// Independent Fresnel reflectance (f64, written with n1/n2 and Snell's law).
pub(super) fn fresnel_reference(cos_signed: f64, ior: f64) -> f64 {
    let (n1, n2, ci) = if cos_signed >= 0.0 {
        (1.0, ior, cos_signed)
    } else {
        (ior, 1.0, -cos_signed)
    };
    let st = n1 / n2 * (1.0 - ci * ci).max(0.0).sqrt();
    if st >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - st * st).sqrt();
    let rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
    let rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
    0.5 * (rs * rs + rp * rp)
}

pub(super) const GOLD_ETA: Rgb = Rgb::new(0.18, 0.42, 1.37);
pub(super) const GOLD_K: Rgb = Rgb::new(3.42, 2.35, 1.77);
pub(super) const DISTRIBUTIONS: [Distribution; 2] = [Distribution::Ggx, Distribution::Beckmann];

pub(super) fn gold(d: Distribution, alpha: f32) -> Material {
    Material::rough_conductor(d, alpha, GOLD_ETA, GOLD_K)
}

// ----- twin tests: random inputs and bit patterns -----

/// A random reflectance: zero, grey or coloured (a quarter, a quarter, a half).
pub(super) fn random_rgb(rng: &mut Rng) -> Rgb {
    match rng.next_u32() % 4 {
        0 => Rgb::ZERO,
        1 => Rgb::splat(rng.next_f32()),
        _ => rng.next_vec3(),
    }
}

/// A random reflectance whose luminance is positive.
pub(super) fn random_positive_rgb(rng: &mut Rng) -> Rgb {
    rng.next_vec3() + Rgb::splat(0.01)
}

/// A random material whose terms do not depend on the direction: Lambert, Phong (integral
/// and fractional exponents) and mirror parts, each possibly zero (all zero included),
/// one- or two-sided.
pub(super) fn random_plain_material(rng: &mut Rng) -> Material {
    let exponent = match rng.next_u32() % 3 {
        0 => (1 + rng.next_u32() % 200) as f32,
        1 => 0.5 + 200.0 * rng.next_f32(),
        _ => 90.0,
    };
    Material {
        mirror: random_rgb(rng),
        two_sided: rng.next_u32() % 2 == 0,
        ..Material::glossy(random_rgb(rng), random_rgb(rng), exponent)
    }
}

/// A random material of any kind: [`random_plain_material`], or with a smooth or thin
/// dielectric, or with a microfacet part of each kind and distribution.
pub(super) fn random_material(rng: &mut Rng) -> Material {
    let mut m = random_plain_material(rng);
    let distribution = DISTRIBUTIONS[(rng.next_u32() % 2) as usize];
    let alpha = 0.02 + 0.8 * rng.next_f32();
    let ior = 1.1 + rng.next_f32();
    let kind = match rng.next_u32() % 6 {
        0 => return m,
        1 => {
            m.ior = Some(ior);
            return m;
        }
        2 => {
            m.thin_ior = Some(ior);
            return m;
        }
        3 => MicrofacetKind::Conductor {
            eta: GOLD_ETA,
            k: GOLD_K,
        },
        4 => MicrofacetKind::Plastic { ior },
        _ => MicrofacetKind::Dielectric { ior },
    };
    m.rough = Some(Microfacet {
        distribution,
        alpha,
        alpha_v: alpha,
        kind,
        specular: random_rgb(rng),
    });
    m
}

/// `m` with checkerboard textures on its diffuse and specular reflectances (each present
/// or not at random; colours positive).
pub(super) fn with_random_textures(rng: &mut Rng, m: Material) -> Material {
    use crate::texture::{Texture, UvTransform};
    use std::sync::Arc;
    let checker = |rng: &mut Rng| {
        (rng.next_u32() % 3 != 0).then(|| {
            Arc::new(Texture::Checkerboard {
                color0: random_positive_rgb(rng),
                color1: random_positive_rgb(rng),
                to_uv: UvTransform {
                    m: [[4.0, 0.0, 0.0], [0.0, 4.0, 0.0]],
                },
            })
        })
    };
    let textures = MaterialTextures {
        diffuse: checker(rng),
        specular: checker(rng),
        weight: None,
        opacity: None,
    };
    Material { textures, ..m }
}

/// A random surface: a random geometric normal, with a shading normal tilted up to about
/// 40 degrees from it when `shaded` (else the same), random texture coordinates.
pub(super) fn random_geometry(rng: &mut Rng, shaded: bool) -> ShadingGeometry {
    let normal = uniform_sphere(rng.next_vec2()).0;
    let shading_normal = if shaded {
        (normal + 0.7 * uniform_sphere(rng.next_vec2()).0).normalize()
    } else {
        normal
    };
    ShadingGeometry {
        normal,
        normal_quotient: Frame::quotient(normal),
        shading_normal,
        uv: rng.next_vec2(),
        dp_du: uniform_sphere(rng.next_vec2()).0,
    }
}

fn vec_bits(v: Vec3) -> [u32; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

/// The bits of every field of lobe-selection and roulette terms.
pub(super) fn dir_terms_bits(t: &DirTerms) -> [u32; 7] {
    let p = &t.probs;
    [
        p.diffuse,
        p.phong,
        p.glossy,
        p.reflect,
        p.refract,
        t.coat,
        t.continuation,
    ]
    .map(f32::to_bits)
}

/// The bits of every field of a BSDF (the material compared by address).
pub(super) fn bsdf_bits(b: &Bsdf) -> Vec<u32> {
    let mut bits = vec![b.shaded as u32, b.non_delta as u32, b.transport as u32];
    for v in [
        b.shading_normal,
        b.local_fix,
        b.normal_g,
        b.tint.diffuse,
        b.tint.specular,
    ] {
        bits.extend(vec_bits(v));
    }
    bits.push(b.quotient.to_bits());
    bits.extend(dir_terms_bits(&DirTerms {
        probs: b.probs,
        coat: b.coat,
        continuation: b.continuation,
    }));
    bits.push((b.material as *const Material as usize) as u32);
    bits
}

/// The bits of every field of an evaluation.
pub(super) fn eval_bits(e: Option<BsdfEval>) -> Option<Vec<u32>> {
    e.map(|e| {
        let mut bits = vec_bits(e.f).to_vec();
        bits.extend([e.cos_gen, e.pdf_fwd_w, e.pdf_rev_w, e.continuation_rev].map(f32::to_bits));
        bits
    })
}

/// The bits of every field of a sample.
pub(super) fn sample_bits(s: Option<BsdfSample>) -> Option<(Vec<u32>, Lobe)> {
    s.map(|s| {
        let mut bits = vec_bits(s.f).to_vec();
        bits.extend(vec_bits(s.dir));
        bits.extend([s.cos_gen, s.pdf_fwd_w, s.pdf_rev_w, s.continuation_rev].map(f32::to_bits));
        (bits, s.lobe)
    })
}

pub(super) const TRANSPORTS: [Transport; 2] = [Transport::Radiance, Transport::Importance];
