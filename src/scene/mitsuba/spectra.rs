//! Colours of Mitsuba scene files in RGB: sampled spectra to linear sRGB the way Mitsuba 3's
//! RGB variants convert them, sRGB decoding, and the named indices of refraction of
//! dielectrics and conductors.

/// First wavelength of the CIE tables (nm).
const CIE_MIN: f64 = 360.0;
/// Last wavelength of the CIE tables (nm).
const CIE_MAX: f64 = 830.0;
/// Samples per table (5 nm apart).
const CIE_SAMPLES: usize = 95;
/// Scales the CIE curves so that a unit spectrum integrates to a luminance of 1.
const CIE_Y_NORMALIZATION: f64 = 1.0 / 106.750_259_399_414_06;
/// Scales the D65 table so that it integrates to a luminance of 1.
const D65_NORMALIZATION: f64 = 1.0 / 98.997_417_518_762_55;

/// CIE 1931 2-degree colour matching functions x-bar, y-bar, z-bar, 360 to 830 nm in
/// 5 nm steps (the table Mitsuba 3 uses).
#[rustfmt::skip]
const CIE_XYZ: [[f64; CIE_SAMPLES]; 3] = [
    [
        0.0001299, 0.0002321, 0.0004149, 0.0007416, 0.001368, 0.002236, 0.004243, 0.00765,
        0.01431, 0.02319, 0.04351, 0.07763, 0.13438, 0.21477, 0.2839, 0.3285, 0.34828,
        0.34806, 0.3362, 0.3187, 0.2908, 0.2511, 0.19536, 0.1421, 0.09564, 0.05795001,
        0.03201, 0.0147, 0.0049, 0.0024, 0.0093, 0.0291, 0.06327, 0.1096, 0.1655, 0.2257499,
        0.2904, 0.3597, 0.4334499, 0.5120501, 0.5945, 0.6784, 0.7621, 0.8425, 0.9163, 0.9786,
        1.0263, 1.0567, 1.0622, 1.0456, 1.0026, 0.9384, 0.8544499, 0.7514, 0.6424, 0.5419,
        0.4479, 0.3608, 0.2835, 0.2187, 0.1649, 0.1212, 0.0874, 0.0636, 0.04677, 0.0329,
        0.0227, 0.01584, 0.01135916, 0.008110916, 0.005790346, 0.004109457, 0.002899327,
        0.00204919, 0.001439971, 0.0009999493, 0.0006900786, 0.0004760213, 0.0003323011,
        0.0002348261, 0.0001661505, 0.000117413, 0.00008307527, 0.00005870652, 0.00004150994,
        0.00002935326, 0.00002067383, 0.00001455977, 0.00001025398, 0.000007221456,
        0.000005085868, 0.000003581652, 0.000002522525, 0.000001776509, 0.000001251141,
    ],
    [
        0.000003917, 0.000006965, 0.00001239, 0.00002202, 0.000039, 0.000064, 0.00012,
        0.000217, 0.000396, 0.00064, 0.00121, 0.00218, 0.004, 0.0073, 0.0116, 0.01684, 0.023,
        0.0298, 0.038, 0.048, 0.06, 0.0739, 0.09098, 0.1126, 0.13902, 0.1693, 0.20802, 0.2586,
        0.323, 0.4073, 0.503, 0.6082, 0.71, 0.7932, 0.862, 0.9148501, 0.954, 0.9803, 0.9949501,
        1.0, 0.995, 0.9786, 0.952, 0.9154, 0.87, 0.8163, 0.757, 0.6949, 0.631, 0.5668, 0.503,
        0.4412, 0.381, 0.321, 0.265, 0.217, 0.175, 0.1382, 0.107, 0.0816, 0.061, 0.04458,
        0.032, 0.0232, 0.017, 0.01192, 0.00821, 0.005723, 0.004102, 0.002929, 0.002091,
        0.001484, 0.001047, 0.00074, 0.00052, 0.0003611, 0.0002492, 0.0001719, 0.00012,
        0.0000848, 0.00006, 0.0000424, 0.00003, 0.0000212, 0.00001499, 0.0000106, 0.0000074657,
        0.0000052578, 0.0000037029, 0.0000026078, 0.0000018366, 0.0000012934, 0.00000091093,
        0.00000064153, 0.00000045181,
    ],
    [
        0.0006061, 0.001086, 0.001946, 0.003486, 0.006450001, 0.01054999, 0.02005001, 0.03621,
        0.06785001, 0.1102, 0.2074, 0.3713, 0.6456, 1.0390501, 1.3856, 1.62296, 1.74706,
        1.7826, 1.77211, 1.7441, 1.6692, 1.5281, 1.28764, 1.0419, 0.8129501, 0.6162, 0.46518,
        0.3533, 0.272, 0.2123, 0.1582, 0.1117, 0.07824999, 0.05725001, 0.04216, 0.02984,
        0.0203, 0.0134, 0.008749999, 0.005749999, 0.0039, 0.002749999, 0.0021, 0.0018,
        0.001650001, 0.0014, 0.0011, 0.001, 0.0008, 0.0006, 0.00034, 0.00024, 0.00019, 0.0001,
        0.00004999999, 0.00003, 0.00002, 0.00001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ],
];

/// CIE standard illuminant D65, relative to its value at 560 nm, 360 to 830 nm in 5 nm
/// steps.
#[rustfmt::skip]
const D65: [f64; CIE_SAMPLES] = [
    46.6383, 49.3637, 52.0891, 51.0323, 49.9755, 52.3118, 54.6482, 68.7015, 82.7549, 87.1204,
    91.486, 92.4589, 93.4318, 90.057, 86.6823, 95.7736, 104.865, 110.936, 117.008, 117.41,
    117.812, 116.336, 114.861, 115.392, 115.923, 112.367, 108.811, 109.082, 109.354, 108.578,
    107.802, 106.296, 104.79, 106.239, 107.689, 106.047, 104.405, 104.225, 104.046, 102.023,
    100.0, 98.1671, 96.3342, 96.0611, 95.788, 92.2368, 88.6856, 89.3459, 90.0062, 89.8026,
    89.5991, 88.6489, 87.6987, 85.4936, 83.2886, 83.4939, 83.6992, 81.863, 80.0268, 80.1207,
    80.2146, 81.2462, 82.2778, 80.281, 78.2842, 74.0027, 69.7213, 70.6652, 71.6091, 72.979,
    74.349, 67.9765, 61.604, 65.7448, 69.8856, 72.4863, 75.087, 69.3398, 63.5927, 55.0054,
    46.4182, 56.6118, 66.8054, 65.0941, 63.3828, 63.8434, 64.304, 61.8779, 59.4519, 55.7054,
    51.959, 54.6998, 57.4406, 58.8765, 60.3125,
];

/// Linear interpolation in a 5 nm table (0 outside 360..830 nm).
fn table(t: &[f64; CIE_SAMPLES], w: f64) -> f64 {
    if !(CIE_MIN..=CIE_MAX).contains(&w) {
        return 0.0;
    }
    let x = (w - CIE_MIN) * ((CIE_SAMPLES - 1) as f64 / (CIE_MAX - CIE_MIN));
    let i0 = (x as usize).min(CIE_SAMPLES - 2);
    let f = x - i0 as f64;
    t[i0] * (1.0 - f) + t[i0 + 1] * f
}

/// CIE XYZ to linear sRGB (Rec. 709 primaries, D65 white), Mitsuba's matrix.
pub fn xyz_to_srgb(xyz: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = xyz;
    [
        3.240479 * x - 1.537150 * y - 0.498535 * z,
        -0.969256 * x + 1.875991 * y + 0.041556 * z,
        0.055648 * x - 0.204043 * y + 1.057311 * z,
    ]
}

/// How a sampled spectrum is meant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectrumKind {
    /// A reflectance: weighted by D65 and clamped to [0, 1].
    Reflectance,
    /// An emission (or an index of refraction): not weighted, only clamped below at 0.
    Unbounded,
}

/// Converts `wavelength:value` samples (nm, increasing) to linear sRGB exactly as Mitsuba 3's
/// RGB variants do: the values are scaled by the CIE luminance normalisation, interpolated
/// linearly (zero outside the given range), integrated against the CIE 1931 curves with
/// 1000 uniform steps over 360..830 nm (times D65 for reflectances), converted XYZ -> sRGB
/// and clamped. Returns the colour and whether clamping changed it.
pub fn spectrum_to_rgb(
    wavelengths: &[f64],
    values: &[f64],
    kind: SpectrumKind,
) -> ([f64; 3], bool) {
    let mut xyz = [0.0f64; 3];
    let n = wavelengths.len().min(values.len());
    if n >= 2 {
        const STEPS: usize = 1000;
        let (lo, hi) = (wavelengths[0], wavelengths[n - 1]);
        let mut idx = 0usize;
        for i in 0..STEPS {
            let w = CIE_MIN + (i as f64 / (STEPS - 1) as f64) * (CIE_MAX - CIE_MIN);
            if w < lo || w > hi {
                continue;
            }
            while idx + 2 < n && wavelengths[idx + 1] <= w {
                idx += 1;
            }
            let (w0, w1) = (wavelengths[idx], wavelengths[idx + 1]);
            let (v0, v1) = (values[idx], values[idx + 1]);
            let v = if w1 > w0 {
                (((w - w1) * v0 + (w0 - w) * v1) / (w0 - w1)) * CIE_Y_NORMALIZATION
            } else {
                v0 * CIE_Y_NORMALIZATION
            };
            let illum = match kind {
                SpectrumKind::Reflectance => table(&D65, w) * D65_NORMALIZATION,
                SpectrumKind::Unbounded => 1.0,
            };
            for (c, t) in xyz.iter_mut().zip(&CIE_XYZ) {
                *c += table(t, w) * v * illum;
            }
        }
        for c in &mut xyz {
            *c *= (CIE_MAX - CIE_MIN) / STEPS as f64;
        }
    } else if n == 1 {
        // A single sample: a constant over the visible range.
        return spectrum_to_rgb(&[CIE_MIN, CIE_MAX], &[values[0], values[0]], kind);
    }
    let rgb = xyz_to_srgb(xyz);
    let hi = match kind {
        SpectrumKind::Reflectance => 1.0,
        SpectrumKind::Unbounded => f64::INFINITY,
    };
    let clamped = rgb.map(|c| c.clamp(0.0, hi));
    (clamped, clamped != rgb)
}

/// Planck's spectral radiance of a black body at `temperature` kelvin and `wavelength` nm,
/// in W m^-2 sr^-1 nm^-1 (Mitsuba's `blackbody` spectrum, with its constants).
pub fn planck(temperature: f64, wavelength: f64) -> f64 {
    const C: f64 = 2.997_924_58e8;
    const H: f64 = 6.626_070_04e-34;
    const K: f64 = 1.380_648_52e-23;
    let l = wavelength * 1e-9;
    1e-9 * 2.0 * H * C * C / (l.powi(5) * ((H * C / (K * l * temperature)).exp() - 1.0))
}

/// The linear sRGB radiance of a black body at `temperature` kelvin, emitting between
/// `lambda_min` and `lambda_max` nm (Mitsuba's defaults 360 and 830): the colour Mitsuba
/// 3's spectral variants record for it (Mitsuba's RGB variants refuse the spectrum). The
/// film integrates the spectral radiance against the CIE 1931 curves normalised by the
/// integral of y-bar, then converts XYZ to sRGB; components below zero (saturated reds of
/// cool bodies fall outside the sRGB gamut) are clamped to 0. Midpoint rule, 1 nm steps
/// subdivided by 8. Returns the colour and whether clamping changed it.
pub fn blackbody_rgb(temperature: f64, lambda_min: f64, lambda_max: f64) -> ([f64; 3], bool) {
    let (lo, hi) = (lambda_min.max(CIE_MIN), lambda_max.min(CIE_MAX));
    let mut xyz = [0.0f64; 3];
    if hi > lo && temperature > 0.0 {
        let steps = (((hi - lo) * 8.0).ceil() as usize).max(1);
        let dw = (hi - lo) / steps as f64;
        for i in 0..steps {
            let w = lo + (i as f64 + 0.5) * dw;
            let v = planck(temperature, w) * CIE_Y_NORMALIZATION * dw;
            for (c, t) in xyz.iter_mut().zip(&CIE_XYZ) {
                *c += table(t, w) * v;
            }
        }
    }
    let rgb = xyz_to_srgb(xyz);
    let clamped = rgb.map(|c| if c.is_finite() { c.max(0.0) } else { 0.0 });
    (clamped, clamped != rgb)
}

/// The colour Mitsuba 3's RGB variants give a constant spectrum inside an emitter: the
/// equal-energy white expressed in sRGB (slightly purple), times the value.
pub fn uniform_emission_rgb(value: f64) -> [f64; 3] {
    xyz_to_srgb([1.0, 1.0, 1.0]).map(|c| c * value)
}

/// Decodes an sRGB-encoded component (0..1) to linear.
pub fn srgb_to_linear(v: f64) -> f64 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Mitsuba's named indices of refraction of dielectrics.
pub fn named_ior(name: &str) -> Option<f64> {
    Some(match name.to_ascii_lowercase().as_str() {
        "vacuum" => 1.0,
        "helium" => 1.000036,
        "hydrogen" => 1.000132,
        "air" => 1.000277,
        "carbon dioxide" => 1.00045,
        "water" => 1.3330,
        "acetone" => 1.36,
        "ethanol" => 1.361,
        "carbon tetrachloride" => 1.461,
        "glycerol" => 1.4729,
        "benzene" => 1.501,
        "silicone oil" => 1.52045,
        "bromine" => 1.661,
        "water ice" => 1.31,
        "fused quartz" => 1.458,
        "pyrex" => 1.470,
        "acrylic glass" => 1.49,
        "polypropylene" => 1.49,
        "bk7" => 1.5046,
        "sodium chloride" => 1.544,
        "amber" => 1.55,
        "pet" => 1.5750,
        "diamond" => 2.419,
        _ => return None,
    })
}

/// Complex index of refraction (eta, k) of a named conductor, per RGB channel.
///
/// These are the RGB values that several renderers (Tungsten, Yocto) derive from the same
/// measured spectra Mitsuba ships; Mitsuba 3 converts those spectra itself, so values differ
/// slightly. `_palik` variants map to the base material.
pub fn named_conductor(name: &str) -> Option<([f64; 3], [f64; 3])> {
    let base = name.strip_suffix("_palik").unwrap_or(name);
    let v = CONDUCTORS.iter().find(|(n, _, _)| *n == base)?;
    Some((v.1, v.2))
}

#[rustfmt::skip]
const CONDUCTORS: &[(&str, [f64; 3], [f64; 3])] = &[
    ("a-C", [2.9440999183, 2.2271502925, 1.9681668794], [0.8874329109, 0.7993216383, 0.8152862927]),
    ("Ag", [0.1552646489, 0.1167232965, 0.1383806959], [4.8283433224, 3.1222459278, 2.1469504455]),
    ("Al", [1.6574599595, 0.8803689579, 0.5212287346], [9.2238691996, 6.2695232477, 4.8370012281]),
    ("AlAs", [3.6051023902, 3.2329365777, 2.2175611545], [0.0006670247, 0.0, 0.0074261204]),
    ("AlSb", [0.0, 4.1427547893, 4.6697691348], [0.0, 0.0937665154, 1.3007390124]),
    ("Au", [0.1431189557, 0.3749570432, 1.4424785571], [3.9831604247, 2.3857207478, 1.6032152899]),
    ("Be", [4.1850592788, 3.1850604423, 2.7840913457], [3.8354398268, 3.0101260162, 2.8690088743]),
    ("Cr", [4.3696828663, 2.9167024892, 1.6547005413], [5.2064337956, 4.2313645277, 3.7549467933]),
    ("CsI", [2.1449030413, 1.7023164587, 1.6624194173], [0.0, 0.0, 0.0]),
    ("Cu", [0.2004376970, 0.9240334304, 1.1022119527], [3.9129485033, 2.4528477015, 2.1421879552]),
    ("Cu2O", [3.5492833755, 2.9520622449, 2.7369202137], [0.1132179294, 0.1946659670, 0.6001681264]),
    ("CuO", [3.2453822204, 2.4496293965, 2.1974114493], [0.5202739621, 0.5707372756, 0.7172250613]),
    ("d-C", [2.7112524747, 2.3185812849, 2.2288565009], [0.0, 0.0, 0.0]),
    ("Hg", [2.3989314904, 1.4400254917, 0.9095512090], [6.3276269444, 4.3719414152, 3.4217899270]),
    ("HgTe", [4.7795267752, 3.2309984581, 2.6600252401], [1.6319827058, 1.5808189339, 1.7295753852]),
    ("Ir", [3.0864098394, 2.0821938440, 1.6178866805], [5.5921510077, 4.0671757150, 3.2672611269]),
    ("K", [0.0640493070, 0.0464100621, 0.0381842017], [2.1042155920, 1.3489364357, 0.9132113889]),
    ("Li", [0.2657871942, 0.1956102432, 0.2209198538], [3.5401743407, 2.3111306542, 1.6685930000]),
    ("MgO", [2.0895885542, 1.6507224525, 1.5948759692], [0.0, 0.0, 0.0]),
    ("Mo", [4.4837010280, 3.5254578255, 2.7760769438], [4.1111307988, 3.4208716252, 3.1506031404]),
    ("Na", [0.0602665320, 0.0561412435, 0.0619909494], [3.1792906496, 2.1124800781, 1.5790940266]),
    ("Nb", [3.4201353595, 2.7901921379, 2.3955856658], [3.4413817900, 2.7376437930, 2.5799132708]),
    ("Ni", [2.3672753521, 1.6633583302, 1.4670554172], [4.4988329911, 3.0501643957, 2.3454274399]),
    ("Rh", [2.5857954933, 1.8601866068, 1.5544279524], [6.7822927110, 4.7029501026, 3.9760892461]),
    ("Se-e", [5.7242724833, 4.1653992967, 4.0816099264], [0.8713747439, 1.1052845009, 1.5647788766]),
    ("Se", [4.0592611085, 2.8426947380, 2.8207582835], [0.7543791750, 0.6385150558, 0.5215872029]),
    ("SiC", [3.1723450205, 2.5259677964, 2.4793623897], [0.0000007284, 0.0, 0.0000100150]),
    ("SnTe", [4.5251865890, 1.9811525984, 1.2816819226], [0.0, 0.0, 0.0]),
    ("Ta", [2.0625846607, 2.3930915569, 2.6280684948], [2.4080467973, 1.7413705864, 1.9470377016]),
    ("Te-e", [7.5090397678, 4.2964603080, 2.3698732430], [5.5842076830, 4.9476231084, 3.9975145063]),
    ("Te", [7.3908396088, 4.4821028985, 2.6370708478], [3.2561412892, 3.5273908133, 3.2921683116]),
    ("ThF4", [1.8307187117, 1.4422274283, 1.3876488528], [0.0, 0.0, 0.0]),
    ("TiC", [3.7004673762, 2.8374356509, 2.5823030278], [3.2656905818, 2.3515586388, 2.1727857800]),
    ("TiN", [1.6484691607, 1.1504482522, 1.3797795097], [3.3684596226, 1.9434888540, 1.1020123347]),
    ("TiO2-e", [3.1065574823, 2.5131551146, 2.5823844157], [0.0000289537, 0.0, 0.0001775555]),
    ("TiO2", [3.4566203131, 2.8017076558, 2.9051485020], [0.0001026662, 0.0, 0.0006356902]),
    ("VC", [3.6575665991, 2.7527298065, 2.5326814570], [3.0683516659, 2.1986687713, 1.9631816252]),
    ("VN", [2.8656011588, 2.1191817791, 1.9400767149], [3.0323264950, 2.0561075580, 1.6162930914]),
    ("V", [4.2775126218, 3.5131538236, 2.7611257461], [3.4911844504, 2.8893580874, 3.1116965117]),
    ("W", [4.3707029924, 3.3002972445, 2.9982666528], [3.5006778591, 2.6048652781, 2.2731930614]),
];

/// Unpolarised Fresnel reflectance of a conductor at normal incidence, per channel:
/// ((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2), with eta and k relative to the outside medium.
pub fn conductor_f0(eta: [f64; 3], k: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| {
        let (n, k) = (eta[i], k[i]);
        let f = ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
        if f.is_finite() {
            f.clamp(0.0, 1.0)
        } else {
            1.0
        }
    })
}

/// Fresnel reflectance of a dielectric interface at normal incidence.
pub fn dielectric_f0(eta: f64) -> f64 {
    ((eta - 1.0) / (eta + 1.0)).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_reflectance_is_white_and_flat_emission_is_purplish() {
        let (rgb, clamped) =
            spectrum_to_rgb(&[360.0, 830.0], &[1.0, 1.0], SpectrumKind::Reflectance);
        for c in rgb {
            assert!((c - 1.0).abs() < 0.02, "{rgb:?}");
        }
        assert!(!clamped || rgb.iter().all(|c| (c - 1.0).abs() < 0.02));
        let (e, _) = spectrum_to_rgb(&[360.0, 830.0], &[1.0, 1.0], SpectrumKind::Unbounded);
        let u = uniform_emission_rgb(1.0);
        for i in 0..3 {
            assert!((e[i] - u[i]).abs() < 0.02, "{e:?} vs {u:?}");
        }
        assert!(u[0] > 1.15 && u[2] < 0.95);
    }

    #[test]
    fn red_spectrum_is_red() {
        let (rgb, _) = spectrum_to_rgb(
            &[400.0, 580.0, 600.0, 700.0],
            &[0.05, 0.05, 0.6, 0.6],
            SpectrumKind::Reflectance,
        );
        assert!(rgb[0] > 0.4 && rgb[1] < 0.15 && rgb[2] < 0.15, "{rgb:?}");
    }

    #[test]
    fn blackbody_luminance_and_colour() {
        // Planck at 6500 K, 500 nm: 2 h c^2 / l^5 / (exp(h c / (l k T)) - 1) = 4.61e13
        // per metre of wavelength, 4.61e4 per nm
        let b = planck(6500.0, 500.0);
        assert!((b - 4.61e4).abs() < 0.005 * 4.61e4, "{b}");
        // luminance Y = int B y-bar / int y-bar: B's mean under y-bar, near B(555 nm) =
        // 4.27e4 at 6500 K (near the D65 white: channels within 10 %); a 2000 K body
        // is red-orange
        let (c, clamped) = blackbody_rgb(6500.0, 360.0, 830.0);
        let y = 0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2];
        assert!(!clamped && (y / 4.27e4 - 1.0).abs() < 0.03, "{c:?} Y {y}");
        assert!(c.iter().all(|&x| (x / y - 1.0).abs() < 0.1), "{c:?}");
        let (warm, _) = blackbody_rgb(2000.0, 360.0, 830.0);
        assert!(warm[0] > 2.0 * warm[1] && warm[1] > warm[2], "{warm:?}");
        // a narrower band has less luminance, and a green colour
        let (band, _) = blackbody_rgb(6500.0, 500.0, 600.0);
        let yb = 0.212671 * band[0] + 0.715160 * band[1] + 0.072169 * band[2];
        assert!(yb < y && yb > 0.5 * y, "{band:?}");
        assert!(band[1] > band[0] && band[1] > band[2], "{band:?}");
    }

    #[test]
    fn srgb_and_fresnel() {
        assert!((srgb_to_linear(0.5) - 0.214041).abs() < 1e-5);
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((dielectric_f0(1.5) - 0.04).abs() < 1e-12);
        let f = conductor_f0([1.0; 3], [0.0; 3]);
        assert_eq!(f, [0.0; 3]);
        let (eta, k) = named_conductor("Au").unwrap();
        let f = conductor_f0(eta, k);
        assert!(f[0] > 0.9 && f[2] < 0.5, "gold {f:?}");
        assert!(named_conductor("Cu_palik").is_some());
        assert_eq!(named_ior("BK7"), Some(1.5046));
    }
}
