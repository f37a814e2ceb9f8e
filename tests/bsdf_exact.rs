//! Mitsuba 3's exact BSDFs (`weld::bsdf::Exact`): the smooth conductor against the
//! complex Fresnel equations, the plastics' furnace against an independent numeric
//! integral, energy, reciprocity, the sampled lobe frequencies against the pdfs, the
//! dielectrics' `specular_transmittance`, and a scene where `pt`, `bpt` and `vcm` agree
//! block by block.

mod support;

use std::path::Path;

use support::{assert_blocks_agree, render_stats};
use weld::bsdf::{Bsdf, Distribution, Lobe, Material, Transport};
use weld::camera::Projection;
use weld::math::{Frame, Rgb, Vec3};
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::CameraSettings;
use weld::transport::{Algorithm, Settings};

const N: Vec3 = Vec3::new(0.0, 0.0, 1.0);

/// The fixed direction at `theta` degrees from the normal (the ray arrives along its
/// reverse).
fn fix_at(theta: f32) -> Vec3 {
    let t = theta.to_radians();
    Vec3::new(t.sin() * 0.8, t.sin() * 0.6, t.cos()).normalize()
}

/// A small deterministic generator (xorshift), uniform in [0, 1).
struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn v3(&mut self) -> Vec3 {
        Vec3::new(self.f(), self.f(), self.f())
    }
    fn hemisphere(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(2.0 * self.f() - 1.0, 2.0 * self.f() - 1.0, self.f());
            let l = v.length();
            if l > 0.05 && l <= 1.0 && v.z / l > 0.02 {
                return v / l;
            }
        }
    }
}

/// Mean and standard error per channel of f cos / pdf over `n` samples.
fn albedo(m: &Material, theta: f32, n: usize, seed: u64) -> ([f64; 3], [f64; 3]) {
    let b = Bsdf::new(m, -fix_at(theta), N, Transport::Importance).unwrap();
    let mut rng = Rng(seed | 1);
    let (mut s, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
    for _ in 0..n {
        if let Some(x) = b.sample(rng.v3()) {
            let w = x.f * x.cos_gen / x.pdf_fwd_w;
            for (c, v) in [w.x, w.y, w.z].into_iter().enumerate() {
                s[c] += v as f64;
                s2[c] += (v as f64) * (v as f64);
            }
        }
    }
    let mean = s.map(|x| x / n as f64);
    let se = [0, 1, 2].map(|c| ((s2[c] / n as f64 - mean[c] * mean[c]).max(0.0) / n as f64).sqrt());
    (mean, se)
}

/// Unpolarised reflectance of a conductor of complex index `eta + i k` at cosine `c`,
/// from the Fresnel equations in complex arithmetic (independent of the renderer's
/// real-valued form).
fn fresnel_complex(c: f64, eta: f64, k: f64) -> f64 {
    type C = (f64, f64);
    let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let div = |a: C, b: C| {
        let d = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    };
    let sqrt = |a: C| {
        let r = (a.0 * a.0 + a.1 * a.1).sqrt();
        (
            ((r + a.0) / 2.0).sqrt(),
            ((r - a.0) / 2.0).sqrt().copysign(a.1),
        )
    };
    let n = (eta, k);
    let n2 = mul(n, n);
    let s2 = 1.0 - c * c;
    let ct = sqrt((n2.0 - s2, n2.1)); // n cos_t
    let rs = div((c - ct.0, -ct.1), (c + ct.0, ct.1));
    let nc = (n2.0 * c, n2.1 * c); // n^2 cos_i
    let rp = div((nc.0 - ct.0, nc.1 - ct.1), (nc.0 + ct.0, nc.1 + ct.1));
    let abs2 = |a: C| a.0 * a.0 + a.1 * a.1;
    0.5 * (abs2(rs) + abs2(rp))
}

/// Dielectric Fresnel reflectance (f64) from outside for relative index `eta`.
fn fresnel(c: f64, eta: f64) -> f64 {
    let st2 = (1.0 - c * c) / (eta * eta);
    if st2 >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - st2).sqrt();
    let rs = (c - eta * ct) / (c + eta * ct);
    let rp = (eta * c - ct) / (eta * c + ct);
    0.5 * (rs * rs + rp * rp)
}

/// Mitsuba's diffuse Fresnel reflectance fit (its documented formula).
fn fdr(eta: f64) -> f64 {
    if eta < 1.0 {
        -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    } else {
        let x = 1.0 / eta;
        0.919317 - 3.4793 * x + 6.75335 * x * x - 7.80989 * x.powi(3) + 4.98554 * x.powi(4)
            - 1.36881 * x.powi(5)
    }
}

#[test]
fn conductor_reflects_the_complex_fresnel_reflectance_per_channel() {
    let (eta, k) = (Rgb::new(0.143, 0.374, 1.442), Rgb::new(3.983, 2.385, 1.603));
    let spec = Rgb::new(0.9, 0.8, 1.0);
    let m = Material::conductor(spec, eta, k);
    for theta in [0.0f32, 30.0, 60.0, 80.0, 88.0] {
        let b = Bsdf::new(&m, -fix_at(theta), N, Transport::Radiance).unwrap();
        let s = b.sample(Vec3::new(0.3, 0.6, 0.5)).unwrap();
        assert_eq!(s.lobe, Lobe::Reflect);
        let w = s.f * s.cos_gen / s.pdf_fwd_w;
        let c = fix_at(theta).z as f64;
        for (ch, (e, kk, sp)) in [
            (eta.x, k.x, spec.x),
            (eta.y, k.y, spec.y),
            (eta.z, k.z, spec.z),
        ]
        .into_iter()
        .enumerate()
        {
            let want = sp as f64 * fresnel_complex(c, e as f64, kk as f64);
            let got = [w.x, w.y, w.z][ch] as f64;
            assert!(
                (got - want).abs() < 1e-4,
                "theta {theta} ch {ch}: {got} vs {want}"
            );
        }
        // Mirror direction, one-sided.
        let r = Vec3::new(-fix_at(theta).x, -fix_at(theta).y, fix_at(theta).z);
        assert!((s.dir - r).length() < 1e-5);
    }
    let back = Bsdf::new(&m, fix_at(30.0), N, Transport::Radiance).unwrap();
    assert!(back.sample(Vec3::new(0.3, 0.6, 0.5)).is_none());
}

/// Furnace: the albedo of Mitsuba's smooth plastic under a constant environment of
/// radiance 1, by sampling, against the numeric integral
/// `spec F(cos_i) + d' (1 - F(cos_i)) / eta^2 * 2 int (1 - F(mu)) mu dmu` with
/// `d' = d / (1 - fdr_int)` (or per channel for `nonlinear`), 4 sigma + 1e-4.
#[test]
fn plastic_furnace_matches_the_numeric_integral() {
    let d = Rgb::new(0.2, 0.5, 0.9);
    for (eta, nonlinear) in [(1.5f32, false), (1.33, true), (1.8, false)] {
        let m = Material::plastic(d, Rgb::ONE, eta, nonlinear, None);
        let e = eta as f64;
        let steps = 20_000;
        let outer: f64 = (0..steps)
            .map(|i| {
                let mu = (i as f64 + 0.5) / steps as f64;
                2.0 * (1.0 - fresnel(mu, e)) * mu / steps as f64
            })
            .sum();
        let fi = fdr(1.0 / e);
        for theta in [0.0f32, 40.0, 75.0] {
            let (mean, se) = albedo(&m, theta, 200_000, 7 + theta as u64);
            let c = fix_at(theta).z as f64;
            let f = fresnel(c, e);
            for (ch, dc) in [d.x, d.y, d.z].into_iter().enumerate() {
                let dc = dc as f64;
                let dn = if nonlinear {
                    dc / (1.0 - dc * fi)
                } else {
                    dc / (1.0 - fi)
                };
                let want = f + dn * (1.0 - f) / (e * e) * outer;
                assert!(
                    (mean[ch] - want).abs() <= 4.0 * se[ch] + 1e-4,
                    "eta {eta} theta {theta} ch {ch}: {} +- {} vs {want}",
                    mean[ch],
                    se[ch]
                );
            }
        }
    }
}

/// White furnace: a white plastic (smooth and rough) reflects at most 1 (+ 4 sigma and
/// 3e-3: Mitsuba's fitted fdr_int makes the smooth white plastic's albedo 1.001 at
/// eta 1.5); the rough ones lose energy to single scattering (about 0.73 for GGX 0.3).
#[test]
fn white_plastics_reflect_at_most_one() {
    for rough in [
        None,
        Some((Distribution::Ggx, 0.3)),
        Some((Distribution::Beckmann, 0.1)),
    ] {
        let m = Material::plastic(Rgb::ONE, Rgb::ONE, 1.5, false, rough);
        for theta in [0.0f32, 45.0, 80.0] {
            let (mean, se) = albedo(&m, theta, 100_000, 3);
            assert!(
                mean[0] <= 1.0 + 4.0 * se[0] + 3e-3,
                "{rough:?} {theta}: {mean:?}"
            );
            assert!(mean[0] > 0.6, "{rough:?} {theta}: {mean:?}");
        }
    }
}

/// Rough plastic furnace: albedo by sampling against the numeric integral of
/// `evaluate` (f cos over the hemisphere, midpoint rule in cos and azimuth): the
/// sampling weights agree with the values.
#[test]
fn rough_plastic_sampling_matches_its_integral() {
    let m = Material::plastic(
        Rgb::new(0.3, 0.6, 0.2),
        Rgb::ONE,
        1.49,
        true,
        Some((Distribution::Ggx, 0.4)),
    );
    for theta in [10.0f32, 60.0] {
        let b = Bsdf::new(&m, -fix_at(theta), N, Transport::Radiance).unwrap();
        let (nt, np) = (400, 400);
        let mut integral = 0.0f64;
        for i in 0..nt {
            let mu = (i as f64 + 0.5) / nt as f64;
            let s = (1.0 - mu * mu).sqrt();
            for j in 0..np {
                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
                let d = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, mu as f32);
                if let Some(e) = b.evaluate(d) {
                    integral += e.f.y as f64 * e.cos_gen as f64;
                }
            }
        }
        integral *= 2.0 * std::f64::consts::PI / (nt * np) as f64;
        let (mean, se) = albedo(&m, theta, 200_000, 11);
        assert!(
            (mean[1] - integral).abs() <= 4.0 * se[1] + 2e-3 * integral,
            "{theta}: {} +- {} vs {integral}",
            mean[1],
            se[1]
        );
    }
}

/// Reciprocity of the exact plastics' non-delta lobes: f(a, b) == f(b, a) and
/// pdf_rev(a -> b) == pdf_fwd(b -> a) (1e-4 relative).
#[test]
fn exact_plastics_are_reciprocal() {
    let mut rng = Rng(99);
    for rough in [
        None,
        Some((Distribution::Ggx, 0.2)),
        Some((Distribution::Beckmann, 0.5)),
    ] {
        let m = Material::plastic(Rgb::new(0.4, 0.5, 0.6), Rgb::splat(0.7), 1.6, false, rough);
        let mut checked = 0;
        for _ in 0..3000 {
            let (a, b) = (rng.hemisphere(), rng.hemisphere());
            let ea = Bsdf::new(&m, -a, N, Transport::Radiance).and_then(|x| x.evaluate(b));
            let eb = Bsdf::new(&m, -b, N, Transport::Radiance).and_then(|x| x.evaluate(a));
            let (Some(ea), Some(eb)) = (ea, eb) else {
                assert!(ea.is_none() && eb.is_none());
                continue;
            };
            let close = |x: f32, y: f32| (x - y).abs() <= 1e-4 * x.abs().max(y.abs()) + 1e-7;
            assert!(
                close(ea.f.x, eb.f.x) && close(ea.f.z, eb.f.z),
                "{ea:?} {eb:?}"
            );
            assert!(close(ea.pdf_rev_w, eb.pdf_fwd_w) && close(ea.pdf_fwd_w, eb.pdf_rev_w));
            checked += 1;
        }
        assert!(checked > 2500, "{checked}");
    }
}

/// The smooth plastic picks its mirror with Mitsuba's probability
/// F w / (F w + (1 - F)(1 - w)), w = mean(spec) / (mean(diffuse) + mean(spec)), and the
/// mirror's weight is spec F / that probability: the sampled frequency within 5 sigma.
#[test]
fn smooth_plastic_selects_with_mitsubas_weight() {
    let (d, sp) = (Rgb::new(0.2, 0.4, 0.6), Rgb::splat(0.5));
    let m = Material::plastic(d, sp, 1.5, false, None);
    let w = 0.5 / (0.4 + 0.5);
    for theta in [0.0f32, 60.0, 85.0] {
        let f = fresnel(fix_at(theta).z as f64, 1.5);
        let p = f * w / (f * w + (1.0 - f) * (1.0 - w));
        let b = Bsdf::new(&m, -fix_at(theta), N, Transport::Radiance).unwrap();
        let mut rng = Rng(5);
        let n = 50_000;
        let mut hits = 0;
        for _ in 0..n {
            if let Some(s) = b.sample(rng.v3()) {
                if s.lobe == Lobe::Reflect {
                    hits += 1;
                    let wt = s.f.x * s.cos_gen / s.pdf_fwd_w;
                    assert!(((wt as f64) - 0.5 * f / p).abs() < 1e-4 * (1.0 + 0.5 * f / p));
                }
            }
        }
        let frac = hits as f64 / n as f64;
        let sigma = (p * (1.0 - p) / n as f64).sqrt();
        assert!(
            (frac - p).abs() <= 5.0 * sigma + 1e-4,
            "{theta}: {frac} vs {p}"
        );
    }
}

/// `specular_transmittance` multiplies the smooth, thin and rough dielectrics'
/// transmissions (weights), not their reflections or sampling probabilities.
#[test]
fn specular_transmittance_scales_transmission_only() {
    let t = Rgb::new(0.9, 0.5, 0.2);
    let mut glass = Material::glass(1.5);
    glass.exact.transmittance = Some(t);
    let mut thin = Material::thin_dielectric(1.5);
    thin.exact.transmittance = Some(t);
    let mut rng = Rng(17);
    for m in [&glass, &thin] {
        let b = Bsdf::new(m, -fix_at(30.0), N, Transport::Importance).unwrap();
        for _ in 0..2000 {
            let s = b.sample(rng.v3()).unwrap();
            let w = s.f * s.cos_gen / s.pdf_fwd_w;
            let want = if s.lobe == Lobe::Refract { t } else { Rgb::ONE };
            assert!(
                (w - want).abs().max_element() < 1e-4,
                "{:?} {w} {want}",
                s.lobe
            );
        }
    }
    let mut rough = Material::rough_dielectric(Distribution::Ggx, 0.3, 1.5);
    let plain = rough.clone();
    rough.exact.transmittance = Some(t);
    let (a, b) = (
        Bsdf::new(&rough, -fix_at(20.0), N, Transport::Radiance).unwrap(),
        Bsdf::new(&plain, -fix_at(20.0), N, Transport::Radiance).unwrap(),
    );
    let mut seen = 0;
    for _ in 0..4000 {
        let mut d = rng.hemisphere();
        let refract = rng.f() < 0.5;
        if refract {
            d.z = -d.z;
        }
        if let (Some(x), Some(y)) = (a.evaluate(d), b.evaluate(d)) {
            let want = if refract { y.f * t } else { y.f };
            assert!((x.f - want).abs().max_element() <= 1e-6 * want.max_element().max(1.0));
            assert_eq!((x.pdf_fwd_w, x.pdf_rev_w), (y.pdf_fwd_w, y.pdf_rev_w));
            seen += refract as usize;
        }
    }
    assert!(seen > 500, "{seen}");
}

/// The BSDF scene: pt, bpt and vcm agree block by block (5 standard errors + 1 %).
#[test]
fn exact_bsdf_scene_agrees_across_algorithms() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba36/bsdf/exact.xml");
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let file = mitsuba::load(&path, &opts).unwrap();
    assert!(
        file.warnings.iter().all(|w| !w.contains("approximation")),
        "{:?}",
        file.warnings
    );
    let scene = file
        .into_scene(
            "exact".into(),
            CameraSettings {
                width: 48,
                height: 32,
                projection: Projection::Perspective,
            },
        )
        .unwrap();
    let settings = Settings {
        max_path_length: 6,
        ..Settings::default()
    };
    let its = 48;
    let pt = render_stats(&scene, Algorithm::PathTracing, &settings, its);
    for alg in [Algorithm::Bpt, Algorithm::Vcm] {
        let other = render_stats(&scene, alg, &settings, its);
        assert_blocks_agree(&format!("pt vs {alg:?}"), &pt, &other, 5.0, 0.01, None);
    }
    let _ = Frame::from_z(N);
}
