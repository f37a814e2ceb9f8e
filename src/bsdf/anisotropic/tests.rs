//! Tests of the anisotropic microfacet lobes: erf, Mitsuba 3's values at chosen
//! directions, sampling against the pdf (chi-square), reciprocity and energy.

use super::*;
/// erf against known values (Python's `math.erf`) and erfinv as its inverse.
#[test]
fn erf_and_its_inverse() {
    for (x, e) in [
        (0.1, 0.112_462_916_018_284_9),
        (0.5, 0.520_499_877_813_046_5),
        (1.0, 0.842_700_792_949_714_9),
        (2.0, 0.995_322_265_018_952_7),
        (2.6, 0.999_763_965_583_470_7),
        (3.5, 0.999_999_256_901_627_7),
    ] {
        assert!((erf(x) - e).abs() < 1e-13, "erf({x}) = {} vs {e}", erf(x));
        assert!((erf(-x) + e).abs() < 1e-13);
        assert!(
            (erfinv(e) - x).abs() < 1e-9 * x.max(1.0),
            "erfinv({e}) = {}",
            erfinv(e)
        );
    }
    for k in 1..2000 {
        let y = -1.0 + k as f64 / 1000.0;
        assert!((erf(erfinv(y)) - y).abs() < 1e-13, "{y}");
    }
}

/// (BSDF, distribution, transport mode, (theta, phi) in, (theta, phi) out in degrees,
/// value, pdf).
type MitsubaRow = (
    &'static str,
    &'static str,
    &'static str,
    (f32, f32),
    (f32, f32),
    [f32; 3],
    f32,
);

/// Mitsuba 3.9.1's `eval` (cosine at wo included) and `pdf` of `roughconductor` and
/// `roughdielectric` with alpha_u 0.05, alpha_v 0.3 (conductor eta (0.143036, 0.375307,
/// 1.44205), k (3.983, 2.38556, 1.60336); dielectric int_ior 1.5, ext_ior 1) in the frame
/// s = x, t = y, n = z, printed by
/// `/work/mitsuba-venv/bin/python tools/mitsuba_aniso_values.py` (seven significant
/// digits, kept as printed).
#[rustfmt::skip]
#[allow(clippy::excessive_precision)]
const MITSUBA: &[MitsubaRow] = &[
    ("conductor", "ggx", "Radiance", (30.0, 10.0), (45.0, 200.0), [1.772398e-01, 1.470063e-01, 6.042093e-02], 1.840533e-01),
    ("conductor", "ggx", "Radiance", (45.0, 200.0), (30.0, 10.0), [2.170735e-01, 1.800452e-01, 7.400023e-02], 2.248013e-01),
    ("conductor", "ggx", "Radiance", (60.0, 80.0), (20.0, 250.0), [1.669855e+00, 1.385055e+00, 5.723253e-01], 1.733472e+00),
    ("conductor", "ggx", "Radiance", (20.0, 250.0), (60.0, 80.0), [8.885112e-01, 7.369725e-01, 3.045279e-01], 9.767094e-01),
    ("conductor", "ggx", "Radiance", (10.0, 0.0), (40.0, 180.0), [6.769228e-03, 5.615461e-03, 2.276730e-03], 7.006544e-03),
    ("conductor", "ggx", "Radiance", (40.0, 180.0), (10.0, 0.0), [8.702351e-03, 7.219097e-03, 2.926908e-03], 9.003652e-03),
    ("conductor", "ggx", "Radiance", (50.0, 135.0), (40.0, 300.0), [6.999242e-02, 5.807006e-02, 2.431677e-02], 7.336367e-02),
    ("conductor", "ggx", "Radiance", (40.0, 300.0), (50.0, 135.0), [5.873062e-02, 4.872657e-02, 2.040420e-02], 6.182162e-02),
    ("conductor", "ggx", "Radiance", (70.0, 90.0), (65.0, 270.0), [1.140761e+01, 9.679144e+00, 4.917876e+00], 1.300683e+01),
    ("conductor", "ggx", "Radiance", (65.0, 270.0), (70.0, 90.0), [9.232047e+00, 7.833221e+00, 3.979981e+00], 1.103998e+01),
    ("dielectric", "ggx", "Radiance", (30.0, 10.0), (45.0, 200.0), [8.097239e-03, 8.097239e-03, 8.097239e-03], 8.122938e-03),
    ("dielectric", "ggx", "Importance", (30.0, 10.0), (45.0, 200.0), [8.097239e-03, 8.097239e-03, 8.097239e-03], 8.122938e-03),
    ("dielectric", "ggx", "Radiance", (45.0, 200.0), (30.0, 10.0), [9.917052e-03, 9.917052e-03, 9.917052e-03], 9.921296e-03),
    ("dielectric", "ggx", "Importance", (45.0, 200.0), (30.0, 10.0), [9.917052e-03, 9.917052e-03, 9.917052e-03], 9.921296e-03),
    ("dielectric", "ggx", "Radiance", (60.0, 80.0), (20.0, 250.0), [7.891455e-02, 7.891455e-02, 7.891455e-02], 7.912246e-02),
    ("dielectric", "ggx", "Importance", (60.0, 80.0), (20.0, 250.0), [7.891455e-02, 7.891455e-02, 7.891455e-02], 7.912246e-02),
    ("dielectric", "ggx", "Radiance", (20.0, 250.0), (60.0, 80.0), [4.198955e-02, 4.198955e-02, 4.198955e-02], 4.458085e-02),
    ("dielectric", "ggx", "Importance", (20.0, 250.0), (60.0, 80.0), [4.198955e-02, 4.198955e-02, 4.198955e-02], 4.458085e-02),
    ("dielectric", "ggx", "Radiance", (10.0, 0.0), (40.0, 180.0), [2.849458e-04, 2.849458e-04, 2.849458e-04], 2.850711e-04),
    ("dielectric", "ggx", "Importance", (10.0, 0.0), (40.0, 180.0), [2.849458e-04, 2.849458e-04, 2.849458e-04], 2.850711e-04),
    ("dielectric", "ggx", "Radiance", (40.0, 180.0), (10.0, 0.0), [3.663193e-04, 3.663193e-04, 3.663193e-04], 3.663264e-04),
    ("dielectric", "ggx", "Importance", (40.0, 180.0), (10.0, 0.0), [3.663193e-04, 3.663193e-04, 3.663193e-04], 3.663264e-04),
    ("dielectric", "ggx", "Radiance", (50.0, 135.0), (40.0, 300.0), [3.603547e-03, 3.603547e-03, 3.603547e-03], 3.646253e-03),
    ("dielectric", "ggx", "Importance", (50.0, 135.0), (40.0, 300.0), [3.603547e-03, 3.603547e-03, 3.603547e-03], 3.646253e-03),
    ("dielectric", "ggx", "Radiance", (40.0, 300.0), (50.0, 135.0), [3.023735e-03, 3.023735e-03, 3.023735e-03], 3.072600e-03),
    ("dielectric", "ggx", "Importance", (40.0, 300.0), (50.0, 135.0), [3.023735e-03, 3.023735e-03, 3.023735e-03], 3.072600e-03),
    ("dielectric", "ggx", "Radiance", (70.0, 90.0), (65.0, 270.0), [1.696464e+00, 1.696464e+00, 1.696464e+00], 1.856844e+00),
    ("dielectric", "ggx", "Importance", (70.0, 90.0), (65.0, 270.0), [1.696464e+00, 1.696464e+00, 1.696464e+00], 1.856844e+00),
    ("dielectric", "ggx", "Radiance", (65.0, 270.0), (70.0, 90.0), [1.372928e+00, 1.372928e+00, 1.372928e+00], 1.576059e+00),
    ("dielectric", "ggx", "Importance", (65.0, 270.0), (70.0, 90.0), [1.372928e+00, 1.372928e+00, 1.372928e+00], 1.576059e+00),
    ("dielectric", "ggx", "Radiance", (30.0, 10.0), (150.0, 200.0), [1.700264e-02, 1.700264e-02, 1.700264e-02], 3.829649e-02),
    ("dielectric", "ggx", "Importance", (30.0, 10.0), (150.0, 200.0), [3.825593e-02, 3.825593e-02, 3.825593e-02], 3.829649e-02),
    ("dielectric", "ggx", "Radiance", (150.0, 200.0), (30.0, 10.0), [3.825593e-02, 3.825593e-02, 3.825593e-02], 1.700991e-02),
    ("dielectric", "ggx", "Importance", (150.0, 200.0), (30.0, 10.0), [1.700264e-02, 1.700264e-02, 1.700264e-02], 1.700991e-02),
    ("dielectric", "ggx", "Radiance", (160.0, 80.0), (20.0, 250.0), [1.470066e+01, 1.470066e+01, 1.470066e+01], 6.550841e+00),
    ("dielectric", "ggx", "Importance", (160.0, 80.0), (20.0, 250.0), [6.533628e+00, 6.533628e+00, 6.533628e+00], 6.550841e+00),
    ("dielectric", "ggx", "Radiance", (20.0, 250.0), (160.0, 80.0), [6.533624e+00, 6.533624e+00, 6.533624e+00], 1.474307e+01),
    ("dielectric", "ggx", "Importance", (20.0, 250.0), (160.0, 80.0), [1.470066e+01, 1.470066e+01, 1.470066e+01], 1.474307e+01),
    ("dielectric", "ggx", "Radiance", (140.0, 30.0), (170.0, 200.0), [7.799325e-04, 7.799325e-04, 7.799325e-04], 7.800098e-04),
    ("dielectric", "ggx", "Importance", (140.0, 30.0), (170.0, 200.0), [7.799325e-04, 7.799325e-04, 7.799325e-04], 7.800098e-04),
    ("dielectric", "ggx", "Radiance", (170.0, 200.0), (140.0, 30.0), [6.066799e-04, 6.066799e-04, 6.066799e-04], 6.092718e-04),
    ("dielectric", "ggx", "Importance", (170.0, 200.0), (140.0, 30.0), [6.066799e-04, 6.066799e-04, 6.066799e-04], 6.092718e-04),
    ("dielectric", "ggx", "Radiance", (20.0, 90.0), (165.0, 260.0), [1.222265e+00, 1.222265e+00, 1.222265e+00], 2.754401e+00),
    ("dielectric", "ggx", "Importance", (20.0, 90.0), (165.0, 260.0), [2.750095e+00, 2.750095e+00, 2.750095e+00], 2.754401e+00),
    ("dielectric", "ggx", "Radiance", (165.0, 260.0), (20.0, 90.0), [2.675406e+00, 2.675406e+00, 2.675406e+00], 1.192603e+00),
    ("dielectric", "ggx", "Importance", (165.0, 260.0), (20.0, 90.0), [1.189069e+00, 1.189069e+00, 1.189069e+00], 1.192603e+00),
    ("conductor", "beckmann", "Radiance", (30.0, 10.0), (45.0, 200.0), [4.632472e-02, 3.842266e-02, 1.579206e-02], 4.795334e-02),
    ("conductor", "beckmann", "Radiance", (45.0, 200.0), (30.0, 10.0), [5.673596e-02, 4.705795e-02, 1.934125e-02], 5.873061e-02),
    ("conductor", "beckmann", "Radiance", (60.0, 80.0), (20.0, 250.0), [2.348958e+00, 1.948335e+00, 8.050809e-01], 2.432040e+00),
    ("conductor", "beckmann", "Radiance", (20.0, 250.0), (60.0, 80.0), [1.249855e+00, 1.036687e+00, 4.283746e-01], 1.294062e+00),
    ("conductor", "beckmann", "Radiance", (10.0, 0.0), (40.0, 180.0), [2.015668e-12, 1.672111e-12, 6.779401e-13], 2.085415e-12),
    ("conductor", "beckmann", "Radiance", (40.0, 180.0), (10.0, 0.0), [2.591292e-12, 2.149625e-12, 8.715430e-13], 2.680958e-12),
    ("conductor", "beckmann", "Radiance", (50.0, 135.0), (40.0, 300.0), [4.729925e-04, 3.924239e-04, 1.643271e-04], 4.899680e-04),
    ("conductor", "beckmann", "Radiance", (40.0, 300.0), (50.0, 135.0), [3.968879e-04, 3.292828e-04, 1.378868e-04], 4.111320e-04),
    ("conductor", "beckmann", "Radiance", (70.0, 90.0), (65.0, 270.0), [1.452667e+01, 1.232561e+01, 6.262520e+00], 1.513228e+01),
    ("conductor", "beckmann", "Radiance", (65.0, 270.0), (70.0, 90.0), [1.175627e+01, 9.974977e+00, 5.068185e+00], 1.233711e+01),
    ("dielectric", "beckmann", "Radiance", (30.0, 10.0), (45.0, 200.0), [2.116354e-03, 2.116354e-03, 2.116354e-03], 2.116355e-03),
    ("dielectric", "beckmann", "Importance", (30.0, 10.0), (45.0, 200.0), [2.116354e-03, 2.116354e-03, 2.116354e-03], 2.116355e-03),
    ("dielectric", "beckmann", "Radiance", (45.0, 200.0), (30.0, 10.0), [2.591994e-03, 2.591994e-03, 2.591994e-03], 2.591995e-03),
    ("dielectric", "beckmann", "Importance", (45.0, 200.0), (30.0, 10.0), [2.591994e-03, 2.591994e-03, 2.591994e-03], 2.591995e-03),
    ("dielectric", "beckmann", "Radiance", (60.0, 80.0), (20.0, 250.0), [1.110078e-01, 1.110078e-01, 1.110078e-01], 1.110078e-01),
    ("dielectric", "beckmann", "Importance", (60.0, 80.0), (20.0, 250.0), [1.110078e-01, 1.110078e-01, 1.110078e-01], 1.110078e-01),
    ("dielectric", "beckmann", "Radiance", (20.0, 250.0), (60.0, 80.0), [5.906604e-02, 5.906604e-02, 5.906604e-02], 5.906604e-02),
    ("dielectric", "beckmann", "Importance", (20.0, 250.0), (60.0, 80.0), [5.906604e-02, 5.906604e-02, 5.906604e-02], 5.906604e-02),
    ("dielectric", "beckmann", "Radiance", (10.0, 0.0), (40.0, 180.0), [8.484808e-14, 8.484808e-14, 8.484808e-14], 8.484809e-14),
    ("dielectric", "beckmann", "Importance", (10.0, 0.0), (40.0, 180.0), [8.484808e-14, 8.484808e-14, 8.484808e-14], 8.484809e-14),
    ("dielectric", "beckmann", "Radiance", (40.0, 180.0), (10.0, 0.0), [1.090786e-13, 1.090786e-13, 1.090786e-13], 1.090786e-13),
    ("dielectric", "beckmann", "Importance", (40.0, 180.0), (10.0, 0.0), [1.090786e-13, 1.090786e-13, 1.090786e-13], 1.090786e-13),
    ("dielectric", "beckmann", "Radiance", (50.0, 135.0), (40.0, 300.0), [2.435194e-05, 2.435194e-05, 2.435194e-05], 2.435193e-05),
    ("dielectric", "beckmann", "Importance", (50.0, 135.0), (40.0, 300.0), [2.435194e-05, 2.435194e-05, 2.435194e-05], 2.435193e-05),
    ("dielectric", "beckmann", "Radiance", (40.0, 300.0), (50.0, 135.0), [2.043370e-05, 2.043370e-05, 2.043370e-05], 2.043370e-05),
    ("dielectric", "beckmann", "Importance", (40.0, 300.0), (50.0, 135.0), [2.043370e-05, 2.043370e-05, 2.043370e-05], 2.043370e-05),
    ("dielectric", "beckmann", "Radiance", (70.0, 90.0), (65.0, 270.0), [2.160310e+00, 2.160310e+00, 2.160310e+00], 2.160272e+00),
    ("dielectric", "beckmann", "Importance", (70.0, 90.0), (65.0, 270.0), [2.160310e+00, 2.160310e+00, 2.160310e+00], 2.160272e+00),
    ("dielectric", "beckmann", "Radiance", (65.0, 270.0), (70.0, 90.0), [1.748313e+00, 1.748313e+00, 1.748313e+00], 1.761235e+00),
    ("dielectric", "beckmann", "Importance", (65.0, 270.0), (70.0, 90.0), [1.748313e+00, 1.748313e+00, 1.748313e+00], 1.761235e+00),
    ("dielectric", "beckmann", "Radiance", (30.0, 10.0), (150.0, 200.0), [0.000000e+00, 0.000000e+00, 0.000000e+00], 0.000000e+00),
    ("dielectric", "beckmann", "Importance", (30.0, 10.0), (150.0, 200.0), [0.000000e+00, 0.000000e+00, 0.000000e+00], 0.000000e+00),
    ("dielectric", "beckmann", "Radiance", (150.0, 200.0), (30.0, 10.0), [0.000000e+00, 0.000000e+00, 0.000000e+00], 0.000000e+00),
    ("dielectric", "beckmann", "Importance", (150.0, 200.0), (30.0, 10.0), [0.000000e+00, 0.000000e+00, 0.000000e+00], 0.000000e+00),
    ("dielectric", "beckmann", "Radiance", (160.0, 80.0), (20.0, 250.0), [1.113294e+01, 1.113294e+01, 1.113294e+01], 4.947974e+00),
    ("dielectric", "beckmann", "Importance", (160.0, 80.0), (20.0, 250.0), [4.947974e+00, 4.947974e+00, 4.947974e+00], 4.947974e+00),
    ("dielectric", "beckmann", "Radiance", (20.0, 250.0), (160.0, 80.0), [4.947973e+00, 4.947973e+00, 4.947973e+00], 1.113294e+01),
    ("dielectric", "beckmann", "Importance", (20.0, 250.0), (160.0, 80.0), [1.113294e+01, 1.113294e+01, 1.113294e+01], 1.113294e+01),
    ("dielectric", "beckmann", "Radiance", (140.0, 30.0), (170.0, 200.0), [4.724528e-10, 4.724528e-10, 4.724528e-10], 4.724529e-10),
    ("dielectric", "beckmann", "Importance", (140.0, 30.0), (170.0, 200.0), [4.724528e-10, 4.724528e-10, 4.724528e-10], 4.724529e-10),
    ("dielectric", "beckmann", "Radiance", (170.0, 200.0), (140.0, 30.0), [3.675031e-10, 3.675031e-10, 3.675031e-10], 3.675031e-10),
    ("dielectric", "beckmann", "Importance", (170.0, 200.0), (140.0, 30.0), [3.675031e-10, 3.675031e-10, 3.675031e-10], 3.675031e-10),
    ("dielectric", "beckmann", "Radiance", (20.0, 90.0), (165.0, 260.0), [6.742338e-02, 6.742338e-02, 6.742338e-02], 1.517026e-01),
    ("dielectric", "beckmann", "Importance", (20.0, 90.0), (165.0, 260.0), [1.517026e-01, 1.517026e-01, 1.517026e-01], 1.517026e-01),
    ("dielectric", "beckmann", "Radiance", (165.0, 260.0), (20.0, 90.0), [1.475825e-01, 1.475825e-01, 1.475825e-01], 6.559221e-02),
    ("dielectric", "beckmann", "Importance", (165.0, 260.0), (20.0, 90.0), [6.559222e-02, 6.559222e-02, 6.559222e-02], 6.559221e-02),
];

use crate::bsdf::test_support::{
    chi2_case, chi2_case_on, rel_close, rgb_close, uniform_sphere, Rng, DISTRIBUTIONS, FIX_ANGLES,
};
use crate::bsdf::{Bsdf, Material, ShadingGeometry, Transport};
use crate::math::{Frame, Rgb, Vec2};

const MITSUBA_ETA: Rgb = Rgb::new(0.143036, 0.375307, 1.44205);
const MITSUBA_K: Rgb = Rgb::new(3.983, 2.38556, 1.60336);

fn distribution(name: &str) -> Distribution {
    if name == "ggx" {
        Distribution::Ggx
    } else {
        Distribution::Beckmann
    }
}

fn conductor(d: Distribution, au: f32, av: f32) -> Material {
    Material::rough_conductor(d, au, MITSUBA_ETA, MITSUBA_K).with_roughness(au, av)
}

fn dielectric(d: Distribution, au: f32, av: f32) -> Material {
    Material::rough_dielectric(d, au, 1.5).with_roughness(au, av)
}

/// A tilted surface whose dp/du is neither orthogonal to the normal nor along
/// `Frame::from_z`'s axes, and its Mitsuba shading frame (s, t, n).
fn oriented() -> (ShadingGeometry, Frame) {
    let n = Vec3::new(0.3, -0.5, 0.8).normalize();
    let dp_du = Vec3::new(1.0, 0.4, 0.2) * 3.0;
    let s = (dp_du - n * n.dot(dp_du)).normalize();
    let geo = ShadingGeometry {
        dp_du,
        uv: Vec2::new(0.3, 0.6),
        ..ShadingGeometry::flat(n)
    };
    (
        geo,
        Frame {
            x: s,
            y: n.cross(s),
            z: n,
        },
    )
}

fn dir(frame: &Frame, (theta, phi): (f32, f32)) -> Vec3 {
    let (t, p) = (theta.to_radians(), phi.to_radians());
    frame.to_world(Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()))
}

/// Weld's value times the cosine and forward pdf equal Mitsuba's `eval` and `pdf` (the
/// table [`MITSUBA`]: reflection and refraction pairs, both transports, both orders) to
/// 2e-3 relative (Beckmann pdfs 4e-3: see [`Microfacet::visible_pdf`]), on a surface whose tangent orients the lobe; where Mitsuba's value is
/// zero, Weld's is zero too. Swapping alpha_u and alpha_v changes the values (the
/// orientation is tested, not only the magnitudes).
#[test]
fn matches_mitsuba_eval_and_pdf() {
    let (geo, frame) = oriented();
    let mut differ = 0;
    for &(plugin, dist, transport, wi, wo, eval, pdf) in MITSUBA {
        let d = distribution(dist);
        let (m, swapped) = if plugin == "conductor" {
            (conductor(d, 0.05, 0.3), conductor(d, 0.3, 0.05))
        } else {
            (dielectric(d, 0.05, 0.3), dielectric(d, 0.3, 0.05))
        };
        let transport = if transport == "Radiance" {
            Transport::Radiance
        } else {
            Transport::Importance
        };
        let (wi, wo) = (dir(&frame, wi), dir(&frame, wo));
        let bsdf = Bsdf::at(&m, -wi, &geo, transport).unwrap();
        let expected = Rgb::from_array(eval);
        let got = bsdf.evaluate(wo);
        if expected == Rgb::ZERO {
            assert!(got.is_none_or(|e| e.f.max_element() < 1e-12), "{got:?}");
            continue;
        }
        let e = got.unwrap_or_else(|| panic!("{plugin} {dist}: no value, Mitsuba {eval:?}"));
        let value = e.f * e.cos_gen;
        assert!(
            rgb_close(value, expected, 2e-3),
            "{plugin} {dist} {transport:?}: {value} vs Mitsuba {expected}"
        );
        // Beckmann: Weld's pdf takes the exact Smith G1 of what it samples, Mitsuba's its
        // rational fit (0.35 %).
        let tol = if d == Distribution::Ggx { 2e-3 } else { 4e-3 };
        assert!(
            rel_close(e.pdf_fwd_w, pdf, tol),
            "{plugin} {dist}: pdf {} vs Mitsuba {pdf}",
            e.pdf_fwd_w
        );
        let other = Bsdf::at(&swapped, -wi, &geo, transport).unwrap();
        if other.evaluate(wo).is_none_or(|o| !rgb_close(o.f, e.f, 0.1)) {
            differ += 1;
        }
    }
    assert!(differ > MITSUBA.len() / 2, "{differ}");
}

/// Chi-square fit of the visible-normal sampling against the pdf: anisotropic GGX and
/// Beckmann conductors (alpha (0.05, 0.3) and (0.4, 0.1)) at three incidence angles.
#[test]
fn chi2_anisotropic_conductor() {
    for (di, &d) in DISTRIBUTIONS.iter().enumerate() {
        for (ai, &(au, av)) in [(0.05f32, 0.3f32), (0.4, 0.1)].iter().enumerate() {
            for (k, &t) in FIX_ANGLES.iter().enumerate() {
                let seed = 900 + 9 * di as u64 + 3 * ai as u64 + k as u64;
                chi2_case(&conductor(d, au, av), t, 200_000, seed);
            }
        }
    }
}

/// Chi-square fit of anisotropic rough dielectrics (ior 1.5, alpha (0.1, 0.4)) over the
/// whole sphere, from outside and inside.
#[test]
fn chi2_anisotropic_dielectric() {
    for (di, &d) in DISTRIBUTIONS.iter().enumerate() {
        let m = dielectric(d, 0.1, 0.4);
        for (k, &t) in [0.0f32, 45.0, 80.0, 180.0, 150.0, 120.0].iter().enumerate() {
            chi2_case_on(&m, t, 200_000, 950 + 6 * di as u64 + k as u64, true);
        }
    }
}

/// Random pairs (half uniform on the sphere, half sampled from the BSDF at the first
/// direction) on the oriented surface.
fn pairs(m: &Material, mut check: impl FnMut(Vec3, Vec3)) {
    let (geo, _) = oriented();
    let mut rng = Rng::new(31, 4, 1);
    for k in 0..6000 {
        let a = uniform_sphere(rng.next_vec2()).0;
        if a.dot(geo.normal).abs() < 1e-2 {
            continue;
        }
        let b = if k % 2 == 0 {
            uniform_sphere(rng.next_vec2()).0
        } else {
            let Some(bsdf) = Bsdf::at(m, -a, &geo, Transport::Radiance) else {
                continue;
            };
            match bsdf.sample(rng.next_vec3()) {
                Some(s) => s.dir,
                None => continue,
            }
        };
        if b.dot(geo.normal).abs() < 1e-2 {
            continue;
        }
        check(a, b);
    }
}

/// Reciprocity on the oriented surface: the Importance BSDF of (fix a, gen b) equals the
/// Radiance BSDF of (fix b, gen a) (1e-3 relative), and pdf_rev_w(a -> b) equals
/// pdf_fwd_w(b -> a) and vice versa (1e-3), for anisotropic conductors (whose Radiance
/// and Importance values are equal) and dielectrics; many pairs evaluate.
#[test]
fn reciprocity_of_anisotropic_lobes() {
    let (geo, _) = oriented();
    for d in DISTRIBUTIONS {
        for m in [conductor(d, 0.05, 0.3), dielectric(d, 0.1, 0.4)] {
            let mut nonzero = 0;
            pairs(&m, |a, b| {
                let at = |fix: Vec3, t| Bsdf::at(&m, -fix, &geo, t);
                let (Some(fa), Some(fb)) =
                    (at(a, Transport::Importance), at(b, Transport::Radiance))
                else {
                    return;
                };
                let (ea, eb) = match (fa.evaluate(b), fb.evaluate(a)) {
                    (Some(ea), Some(eb)) => (ea, eb),
                    (None, None) => return,
                    (ea, eb) => panic!("only one direction evaluates: {ea:?} {eb:?}"),
                };
                nonzero += 1;
                assert!(rgb_close(ea.f, eb.f, 1e-3), "{m:?}: f {} vs {}", ea.f, eb.f);
                assert!(rel_close(ea.pdf_rev_w, eb.pdf_fwd_w, 1e-3), "{ea:?} {eb:?}");
                assert!(rel_close(ea.pdf_fwd_w, eb.pdf_rev_w, 1e-3), "{ea:?} {eb:?}");
                if !m.transmits() {
                    let ra = at(a, Transport::Radiance).unwrap().evaluate(b).unwrap();
                    assert_eq!(ra.f, ea.f);
                }
            });
            assert!(nonzero > 1000, "{m:?}: {nonzero}");
        }
    }
}

/// Monte Carlo albedo (100k samples) on the oriented surface: a perfectly reflecting
/// anisotropic conductor (eta 0, k 1000) and an anisotropic dielectric (Importance)
/// never exceed 1 + 4 sigma; nearly smooth ones (alpha 0.01 and 0.03) keep at least
/// 0.99 away from grazing.
#[test]
fn anisotropic_white_furnace() {
    let (geo, frame) = oriented();
    for d in DISTRIBUTIONS {
        for (au, av) in [(0.01f32, 0.03f32), (0.05, 0.3), (0.6, 0.1)] {
            let mirror = Material::rough_conductor(d, au, Rgb::ZERO, Rgb::splat(1000.0))
                .with_roughness(au, av);
            for m in [mirror, dielectric(d, au, av)] {
                for theta in [0.0f32, 40.0, 70.0, 150.0] {
                    if theta > 90.0 && !m.transmits() {
                        continue;
                    }
                    let fix = dir(&frame, (theta, 35.0));
                    let bsdf = Bsdf::at(&m, -fix, &geo, Transport::Importance).unwrap();
                    let mut rng = Rng::new(8, theta as u64, 2);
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
                    let sigma = ((sum2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
                    assert!(mean <= 1.0 + 4.0 * sigma + 1e-5, "{m:?} {theta}: {mean}");
                    if au == 0.01 && theta <= 40.0 {
                        assert!(mean >= 0.99, "{m:?} {theta}: {mean}");
                    }
                }
            }
        }
    }
}
