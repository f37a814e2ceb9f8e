//! The light BVH's sampling tests: the pdf is the sampling probability, the choices
//! follow it, and the importance bound keeps reachable lights choosable.

use super::*;
use crate::light::testing::sphere;
use crate::math::rng::Rng;
use crate::math::Rgb;

/// Many lights of very different size and power: 40 random triangles (areas over four
/// decades, radiances over five), a sphere, a disk, a point and a spot light, and a
/// background beside the tree.
pub(super) fn many_lights(rng: &mut Rng) -> Vec<Light> {
    let mut lights = Vec::new();
    for _ in 0..40 {
        let c = rng.next_vec3() * 4.0 - Vec3::splat(2.0);
        let size = 10f32.powf(rng.next_f32() * 2.0 - 2.0);
        let a = c + (rng.next_vec3() - Vec3::splat(0.5)) * size;
        let b = c + (rng.next_vec3() - Vec3::splat(0.5)) * size;
        let l = 10f32.powf(rng.next_f32() * 5.0 - 2.0);
        lights.push(Light::area(c, a, b, Rgb::new(l, 0.5 * l, 0.2 * l)));
    }
    lights.push(Light::sphere(
        Vec3::new(0.5, 0.2, 1.0),
        0.3,
        false,
        Rgb::splat(4.0),
    ));
    lights.push(Light::disk(
        Vec3::new(-1.0, 0.5, 0.0),
        Vec3::new(0.3, -0.2, 0.9).normalize(),
        0.2,
        Rgb::splat(20.0),
    ));
    lights.push(Light::Point {
        position: Vec3::new(0.0, -1.5, 0.5),
        intensity: Rgb::splat(3.0),
    });
    lights.push(Light::Spot {
        position: Vec3::new(1.0, 1.0, 1.0),
        frame: crate::math::Frame::from_z(Vec3::new(-1.0, -1.0, -1.0).normalize()),
        intensity: Rgb::splat(30.0),
        cos_cutoff: 0.8,
        cos_falloff_start: 0.9,
        texture: None,
    });
    lights.push(Light::Background {
        radiance: Rgb::splat(0.1),
    });
    lights
}

pub(super) fn receiver(rng: &mut Rng) -> (Vec3, Vec3) {
    let p = rng.next_vec3() * 6.0 - Vec3::splat(3.0);
    let n = (rng.next_vec3() - Vec3::splat(0.5)).normalize();
    (p, n)
}

/// For random receivers and random numbers, the pmf `sample` returns is `pdf` of the
/// light it returns, bit for bit, the pdf sums to at most one over the lights (1e-5),
/// and to one for most receivers (what is missing is the probability of `None`, which
/// [`choices_follow_the_pdf`] tests).
#[test]
fn pdf_is_the_sampling_probability_and_sums_to_one() {
    let mut rng = Rng::new(0x25, 0, 0);
    let s = sphere();
    let lights = many_lights(&mut rng);
    let bvh = LightBvh::build(&lights, &s);
    let (mut returned, mut whole) = (0, 0);
    for _ in 0..2000 {
        let (p, n) = receiver(&mut rng);
        let sum: f64 = (0..lights.len() as u32)
            .map(|l| bvh.pdf(l, p, n) as f64)
            .sum();
        assert!(sum <= 1.0 + 1e-5, "pdfs from {p} sum to {sum}");
        whole += usize::from((sum - 1.0).abs() < 1e-5);
        for _ in 0..20 {
            match bvh.sample(p, n, rng.next_f32()) {
                Some((l, pmf)) => {
                    assert!(pmf > 0.0);
                    assert_eq!(pmf, bvh.pdf(l, p, n), "light {l} from {p}");
                    returned += 1;
                }
                None => assert!(sum < 1.0 - 1e-6),
            }
        }
    }
    assert!(returned > 30_000 && whole > 200, "{returned} {whole}");
}

/// Chi-square test of the frequencies of `sample`'s choices against `pdf` for fixed
/// receivers (with a bin for `None`, expected 1 - the sum of the pdfs; lights with
/// fewer than 5 expected choices pooled), at a significance
/// of 1e-4 for each of the 8 receivers (Wilson-Hilferty's approximation of the
/// chi-square quantile).
#[test]
fn choices_follow_the_pdf() {
    let mut rng = Rng::new(0x25, 1, 0);
    let s = sphere();
    let lights = many_lights(&mut rng);
    let bvh = LightBvh::build(&lights, &s);
    let n_samples = 200_000;
    for _ in 0..8 {
        let (p, n) = receiver(&mut rng);
        let mut counts = vec![0u32; lights.len() + 1];
        for _ in 0..n_samples {
            match bvh.sample(p, n, rng.next_f32()) {
                Some((l, _)) => counts[l as usize] += 1,
                None => counts[lights.len()] += 1,
            }
        }
        let mut pdfs: Vec<f64> = (0..lights.len() as u32)
            .map(|l| bvh.pdf(l, p, n) as f64)
            .collect();
        let none = (1.0 - pdfs.iter().sum::<f64>()).max(0.0);
        pdfs.push(if none < 1e-6 { 0.0 } else { none });
        let (mut chi2, mut dof) = (0.0f64, 0i32);
        let (mut pooled_o, mut pooled_e) = (0.0f64, 0.0f64);
        for (l, &c) in counts.iter().enumerate() {
            let e = pdfs[l] * n_samples as f64;
            if e == 0.0 {
                assert_eq!(c, 0, "light {l} chosen with pdf 0");
            } else if e < 5.0 {
                pooled_o += c as f64;
                pooled_e += e;
            } else {
                chi2 += (c as f64 - e).powi(2) / e;
                dof += 1;
            }
        }
        if pooled_e > 0.0 {
            chi2 += (pooled_o - pooled_e).powi(2) / pooled_e.max(1e-9);
            dof += 1;
        }
        let k = (dof - 1).max(1) as f64;
        // the 1 - 1e-4 quantile: z = 3.719
        let quantile = k * (1.0 - 2.0 / (9.0 * k) + 3.719 * (2.0 / (9.0 * k)).sqrt()).powi(3);
        assert!(
            chi2 < quantile,
            "receiver {p}: chi2 {chi2} with {k} dof (limit {quantile})"
        );
    }
}

/// The importance is zero behind a one-sided light and positive in front of it.
#[test]
fn importance_is_zero_behind_a_light() {
    let s = sphere();
    let l = Light::area(
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Rgb::ONE,
    );
    let b = LightBounds::of(&l, &s).unwrap();
    let front = Vec3::new(0.3, 0.3, 2.0);
    assert!(b.importance(front, Vec3::Z) > 0.0);
    assert_eq!(b.importance(Vec3::new(0.3, 0.3, -2.0), Vec3::Z), 0.0);
}

/// A spot whose beam width equals its cutoff (a hard edge) still lights what its cone
/// holds, on the axis and near the edge.
#[test]
fn hard_edged_spot_is_choosable_inside_its_cone() {
    let s = sphere();
    let l = Light::spot(Vec3::ZERO, Vec3::Z, Rgb::ONE, 20.0, 20.0);
    let b = LightBounds::of(&l, &s).unwrap();
    assert!(b.importance(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z) > 0.0);
    let near_edge = Vec3::new(19.5f32.to_radians().sin(), 0.0, 19.5f32.to_radians().cos());
    assert!(b.importance(near_edge * 2.0, -Vec3::Z) > 0.0);
    let outside = Vec3::new(25f32.to_radians().sin(), 0.0, 25f32.to_radians().cos());
    assert_eq!(b.importance(outside * 2.0, -Vec3::Z), 0.0);
}

/// Lights whose power fits f32 but whose importance seen from very near does not stay
/// choosable: every light is chosen with a positive probability, the sampled
/// probability is the pdf, and the pdfs sum to one.
#[test]
fn importances_beyond_single_precision_keep_every_light_choosable() {
    let s = sphere();
    let bright = Rgb::splat(2e37);
    let lights = [
        Light::Point {
            position: Vec3::new(0.0, 0.0, 1e-3),
            intensity: bright,
        },
        Light::Point {
            position: Vec3::new(2e-3, 0.0, 1e-3),
            intensity: bright,
        },
        Light::Point {
            position: Vec3::new(0.5, 0.5, 0.5),
            intensity: Rgb::ONE,
        },
    ];
    let bvh = LightBvh::build(&lights, &s);
    let (p, n) = (Vec3::new(1e-3, 0.0, 0.0), Vec3::Z);
    let sum: f32 = (0..3).map(|l| bvh.pdf(l, p, n)).sum();
    assert!((sum - 1.0).abs() < 1e-5, "{sum}");
    for l in 0..2 {
        assert!(bvh.pdf(l, p, n) > 0.1, "light {l}: {}", bvh.pdf(l, p, n));
    }
    for k in 0..64 {
        let (l, pmf) = bvh.sample(p, n, (k as f32 + 0.5) / 64.0).expect("a light");
        assert_eq!(pmf, bvh.pdf(l, p, n));
    }
}
