//! The explicit check of the recursive weights: random paths (with medium vertices and
//! distance pdfs, or without), every technique's weight from the recursion against the
//! explicit power heuristic of its path pdfs.

use super::*;
use crate::math::rng::Rng;

/// A path x_0 (on an area light) .. x_k (the camera), given by what the walks feed the
/// weight functions. Index i is vertex x_i.
struct Path {
    k: usize,
    /// |x_i x_{i+1}|.
    dist: Vec<f32>,
    /// Cosine at x_i towards x_{i+1} (at x_0: the light's).
    cos_next: Vec<f32>,
    /// Cosine at x_i towards x_{i-1} (unused at x_0 and at the camera x_k).
    cos_prev: Vec<f32>,
    /// Solid-angle pdf with which a light walk at x_i samples x_{i+1}: at x_0 the
    /// emitted direction's, inside the BSDF's (unused at x_k).
    light_w: Vec<f32>,
    /// Solid-angle pdf with which a camera walk at x_i samples x_{i-1}: at x_k the
    /// camera's, inside the BSDF's (unused at x_0).
    camera_w: Vec<f32>,
    /// Area pdf of x_0 (p0_trace = p0_connect, with the selection probability).
    light_a: f32,
    /// x_i is a medium vertex (never x_0 or x_k): no cosines there, a ball for
    /// merging.
    medium: Vec<bool>,
    /// Distance pdfs of segment x_i x_{i+1}: of the light walk from x_i reaching
    /// x_{i+1} (`d_l`), of the camera walk from x_{i+1} reaching x_i (`d_c`); 1
    /// without media.
    d_l: Vec<f32>,
    d_c: Vec<f32>,
}

fn log_uniform(rng: &mut Rng, lo: f64, hi: f64) -> f32 {
    (lo * (hi / lo).powf(rng.next_f32() as f64)) as f32
}

fn random_path(rng: &mut Rng, k: usize, media: bool) -> Path {
    let mut v = |n: usize, lo: f64, hi: f64| -> Vec<f32> {
        (0..n).map(|_| log_uniform(rng, lo, hi)).collect()
    };
    let mut p = Path {
        k,
        dist: v(k, 1e-2, 1e2),
        cos_next: v(k, 1e-3, 1.0),
        cos_prev: v(k + 1, 1e-3, 1.0),
        light_w: v(k, 1e-5, 1e5),
        camera_w: v(k + 1, 1e-5, 1e5),
        light_a: v(1, 1e-3, 1e3)[0],
        medium: vec![false; k + 1],
        d_l: vec![1.0; k],
        d_c: vec![1.0; k],
    };
    if media {
        // Distance pdfs: pass probabilities (below 1) and stop densities (any).
        p.d_l = v(k, 1e-3, 1e2);
        p.d_c = v(k, 1e-3, 1e2);
        for i in 1..k {
            if rng.next_f32() < 0.4 {
                p.medium[i] = true;
                p.cos_next[i] = 1.0;
                p.cos_prev[i] = 1.0;
            }
        }
    }
    p
}

fn site(p: &Path, i: usize) -> Site {
    if p.medium[i] {
        Site::Medium
    } else {
        Site::Surface
    }
}

/// Which technique samples the path: `Merge(j)` merges at x_j, the others are named
/// by s, the number of light sub-path vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Tech {
    EmitterHit,
    NextEvent,
    Connection(usize),
    LightToCamera,
    Merge(usize),
}

/// Every technique of the set with the natural log of its path pdf (in f64, from the
/// same f32 numbers: the explicit side of [tech. rep. (12)]).
#[allow(clippy::needless_range_loop)] // indices i and i - 1 side by side
fn technique_log_pdfs(p: &Path, n_light: f32, radius: f32, vc: bool, vm: bool) -> Vec<(Tech, f64)> {
    let k = p.k;
    let sq = |d: f32| d as f64 * d as f64;
    // area densities of the light walk (pl) and the camera walk (pc) at each vertex
    // (volume densities at medium vertices), with the distance pdfs
    let mut pl = vec![p.light_a as f64; k];
    for i in 1..k {
        pl[i] = p.light_w[i - 1] as f64 * p.cos_prev[i] as f64 / sq(p.dist[i - 1])
            * p.d_l[i - 1] as f64;
    }
    let pc: Vec<f64> = (0..k)
        .map(|i| p.camera_w[i + 1] as f64 * p.cos_next[i] as f64 / sq(p.dist[i]) * p.d_c[i] as f64)
        .collect();
    let ln = |a: &[f64]| a.iter().map(|x| x.ln()).sum::<f64>();
    let mut out = Vec::new();
    if vc {
        out.push((Tech::EmitterHit, ln(&pc)));
        out.push((Tech::NextEvent, ln(&pl[..1]) + ln(&pc[1..])));
        for s in 2..k {
            out.push((Tech::Connection(s), ln(&pl[..s]) + ln(&pc[s..])));
        }
        out.push((Tech::LightToCamera, (n_light as f64).ln() + ln(&pl)));
    }
    if vm {
        let area = (std::f64::consts::PI * sq(radius) * n_light as f64).ln();
        let ball =
            (4.0 / 3.0 * std::f64::consts::PI * sq(radius) * radius as f64 * n_light as f64).ln();
        for j in 1..k {
            let acceptance = if p.medium[j] { ball } else { area };
            out.push((Tech::Merge(j), acceptance + ln(&pl[..=j]) + ln(&pc[j..])));
        }
    }
    out
}

/// The explicit power-heuristic weights [tech. rep. (12)], with the largest pdf
/// factored out so that f64 does not overflow either.
fn explicit_weights(log_pdfs: &[(Tech, f64)], beta: f64) -> Vec<f64> {
    let m = log_pdfs.iter().map(|t| t.1).fold(f64::MIN, f64::max);
    let e: Vec<f64> = log_pdfs.iter().map(|t| (beta * (t.1 - m)).exp()).collect();
    let sum: f64 = e.iter().sum();
    e.iter().map(|x| x / sum).collect()
}

/// The recursive weights, the walks' quantities fed as the walks feed them. `wrong`:
/// the light walk leaves the reverse distance pdf out (to show the check fails).
#[allow(clippy::needless_range_loop)] // indices i and i - 1 side by side
fn recursive_weights(
    p: &Path,
    f: &MisFactors,
    techniques: &[(Tech, f64)],
    wrong: bool,
) -> Vec<f32> {
    let k = p.k;
    let area_to_w = |a: f32, d: f32, cos: f32| a * (d * d) / cos;
    let w_to_area = |w: f32, d: f32, cos: f32| w * cos / (d * d);
    let emission_w = p.light_a * p.light_w[0];
    // the light walk: light[i] at x_i once arrived (i >= 1)
    let mut light = vec![SubPathMis::default(); k];
    let mut m = SubPathMis::light_start(f, p.light_a, emission_w, p.cos_next[0], false, true);
    for i in 1..k {
        let rev = if wrong { 1.0 } else { p.d_c[i - 1] };
        m.arrive_media(f, p.dist[i - 1], p.cos_prev[i], true, p.d_l[i - 1], rev);
        light[i] = m;
        if p.medium[i] {
            m.scatter_medium(f, 1.0 / p.light_w[i], p.camera_w[i]);
        } else {
            m.scatter(f, p.cos_next[i], 1.0 / p.light_w[i], p.camera_w[i]);
        }
    }
    // the camera walk: camera[i] at x_i once arrived (i < k)
    let mut camera = vec![SubPathMis::default(); k];
    let mut m = SubPathMis::camera_start(f, p.camera_w[k]);
    for i in (0..k).rev() {
        m.arrive_media(f, p.dist[i], p.cos_next[i], true, p.d_c[i], p.d_l[i]);
        camera[i] = m;
        if i > 0 && p.medium[i] {
            m.scatter_medium(f, 1.0 / p.camera_w[i], p.light_w[i]);
        } else if i > 0 {
            m.scatter(f, p.cos_prev[i], 1.0 / p.camera_w[i], p.light_w[i]);
        }
    }
    techniques
        .iter()
        .map(|&(t, _)| match t {
            Tech::EmitterHit => emitter_hit_weight(f, &camera[0], p.light_a, emission_w),
            Tech::NextEvent => next_event_weight(
                f,
                &camera[1],
                p.camera_w[1] * p.d_c[0],
                p.light_w[1],
                1.0 / area_to_w(p.light_a, p.dist[0], p.cos_next[0]),
                emission_w * p.d_l[0],
                p.cos_next[0],
                p.cos_prev[1],
                site(p, 1),
            ),
            Tech::Connection(s) => connection_weight(
                f,
                &light[s - 1],
                &camera[s],
                w_to_area(p.camera_w[s], p.dist[s - 1], p.cos_next[s - 1]) * p.d_c[s - 1],
                w_to_area(p.light_w[s - 1], p.dist[s - 1], p.cos_prev[s]) * p.d_l[s - 1],
                p.camera_w[s - 1],
                p.light_w[s],
                [site(p, s - 1), site(p, s)],
            ),
            Tech::LightToCamera => light_to_camera_weight(
                f,
                &light[k - 1],
                w_to_area(p.camera_w[k], p.dist[k - 1], p.cos_next[k - 1]) * p.d_c[k - 1],
                p.camera_w[k - 1],
                site(p, k - 1),
            ),
            Tech::Merge(j) => merge_weight(
                f,
                &light[j],
                &camera[j],
                p.camera_w[j],
                p.light_w[j],
                site(p, j),
            ),
        })
        .collect()
}

/// What [`check_paths`] saw.
#[derive(Debug, Default)]
struct Seen {
    paths: usize,
    /// Largest ratio between two technique pdfs of a checked path.
    max_ratio: f64,
    /// Largest error of a weight and of a path's sum of weights, in units of the
    /// tolerance.
    worst_weight: f64,
    worst_sum: f64,
    /// Weights off by more than the tolerance (counted, not asserted, in the check
    /// that a wrong factor is found).
    mismatches: usize,
}

/// Tolerance for a weight of a path with k segments. Each vertex adds a few roundings
/// to a carried partial weight (its products, one sum or beta-norm, each within a
/// few ulps: at most 4 eps per vertex, so 4 k eps in all), and the full weight raises
/// the partial weights to gamma = max(1, beta), which multiplies relative errors by
/// gamma. A weight w then errs by at most about w (1 - w) 2 gamma 4 k eps <= 2 gamma k
/// eps; the weights of a path sum to one, so their sum errs by as much again.
fn tolerance(beta: f32, k: usize) -> f64 {
    2.0 * beta.max(1.0) as f64 * k as f64 * f32::EPSILON as f64
}

/// Random paths whose technique pdfs lie within `max_ratio` of each other, through the
/// recursive weights and the explicit ones.
fn check_paths(beta: f32, vc: bool, vm: bool, max_ratio: f64) -> Seen {
    check_paths_with(beta, vc, vm, max_ratio, false, false)
}

/// [`check_paths`] on paths with medium vertices and distance pdfs (`media`), with the
/// light walk's reverse distance pdf left out (`wrong`: mismatches are counted).
fn check_paths_with(
    beta: f32,
    vc: bool,
    vm: bool,
    max_ratio: f64,
    media: bool,
    wrong: bool,
) -> Seen {
    let mut rng = Rng::new(
        0x315 ^ (media as u64) << 8,
        beta.to_bits() as u64,
        (vc as u64) << 1 | vm as u64,
    );
    let mut seen = Seen::default();
    for attempt in 0..200_000 {
        if seen.paths >= 2000 {
            break;
        }
        let k = 2 + attempt % 7;
        let p = random_path(&mut rng, k, media);
        let n_light = log_uniform(&mut rng, 1e3, 1e6);
        let radius = log_uniform(&mut rng, 1e-4, 1e-1);
        let pdfs = technique_log_pdfs(&p, n_light, radius, vc, vm);
        let lo = pdfs.iter().map(|t| t.1).fold(f64::MAX, f64::min);
        let hi = pdfs.iter().map(|t| t.1).fold(f64::MIN, f64::max);
        if hi - lo > max_ratio.ln() {
            continue;
        }
        let f = MisFactors::new(beta, n_light, radius, vc, vm);
        let recursive = recursive_weights(&p, &f, &pdfs, wrong);
        let explicit = explicit_weights(&pdfs, beta as f64);
        let tol = tolerance(beta, k);
        let mut sum = 0.0;
        if wrong {
            let off = recursive.iter().zip(&explicit);
            seen.mismatches += off.filter(|(&w, &e)| (w as f64 - e).abs() > tol).count();
            seen.paths += 1;
            continue;
        }
        for ((t, _), (&w, &e)) in pdfs.iter().zip(recursive.iter().zip(&explicit)) {
            assert!(
                w.is_finite() && (0.0..=1.0).contains(&w),
                "beta {beta} k {k} {t:?}: weight {w}"
            );
            let err = (w as f64 - e).abs();
            assert!(
                err <= tol,
                "beta {beta} k {k} {t:?}: recursive {w} vs explicit {e} (tolerance {tol})"
            );
            seen.worst_weight = seen.worst_weight.max(err / tol);
            sum += w as f64;
        }
        let err = (sum - 1.0).abs();
        assert!(err <= tol, "beta {beta} k {k}: weights sum to {sum}");
        seen.worst_sum = seen.worst_sum.max(err / tol);
        seen.max_ratio = seen.max_ratio.max((hi - lo).exp());
        seen.paths += 1;
    }
    eprintln!("beta {beta} vc {vc} vm {vm}: {seen:?}");
    seen
}

#[test]
fn weights_at_beta_50_are_finite_and_sum_to_one_for_pdf_ratios_up_to_1e30() {
    // The powered ratios reach 1e1500 here: out of reach of f32 and f64 alike.
    for (vc, vm) in [(true, true), (true, false), (false, true)] {
        let seen = check_paths(50.0, vc, vm, 1e30);
        assert!(seen.paths >= 2000, "{seen:?}");
        assert!(
            seen.max_ratio > 1e28,
            "ratios up to 1e30 not reached: {seen:?}"
        );
    }
}

#[test]
fn weights_agree_with_the_explicit_ones_at_every_power() {
    // Below 1 the quantities are the powered ones, above 1 their beta-th roots; 1 is
    // both (the balance heuristic).
    for beta in [0.25, 1.0, 2.0, 10.0] {
        for (vc, vm) in [(true, true), (true, false), (false, true)] {
            let seen = check_paths(beta, vc, vm, 1e30);
            assert!(seen.paths >= 2000 && seen.max_ratio > 1e28, "{seen:?}");
        }
    }
}

/// Medium vertices (no cosines, a ball for merging) and distance pdfs on every
/// segment: the recursion of the module documentation, "Media", against the explicit
/// weights.
#[test]
fn weights_with_medium_vertices_agree_with_the_explicit_ones() {
    for beta in [1.0, 2.0] {
        for (vc, vm) in [(true, true), (true, false), (false, true)] {
            let seen = check_paths_with(beta, vc, vm, 1e30, true, false);
            assert!(seen.paths >= 2000 && seen.max_ratio > 1e28, "{seen:?}");
        }
    }
}

/// Without the reverse distance pdf in the light walk's arrival the check fails.
#[test]
fn a_missing_reverse_distance_pdf_fails_the_check() {
    let seen = check_paths_with(1.0, true, true, 1e30, true, true);
    assert!(seen.mismatches > seen.paths / 2, "{seen:?}");
}

#[test]
fn beta_norm_factors_out_the_largest_term() {
    let close = |a: f32, b: f64| ((a as f64 - b) / b).abs() < 4.0 * f32::EPSILON as f64;
    assert_eq!(beta_norm(50.0, [0.0, 0.0]), 0.0);
    assert_eq!(beta_norm(50.0, [1e-30, 1e30]), 1e30);
    assert!(close(
        beta_norm(50.0, [1e30, 1e30]),
        1e30 * 2f64.powf(1.0 / 50.0)
    ));
    assert!(close(beta_norm(2.0, [3e30, 4e30, 0.0]), 5e30));
    assert_eq!(beta_norm(50.0, [f32::INFINITY, 1.0]), f32::INFINITY);
    assert!(beta_norm(50.0, [f32::NAN, 1.0]).is_nan());
}

#[test]
fn full_weight_at_beta_50_stays_in_range() {
    let f = MisFactors::new(50.0, 1e5, 1e-2, true, true);
    for (wl, wc, expect) in [
        (0.0, 0.0, 1.0),
        (1e30, 0.0, 0.0),
        (1e30, 1e30, 0.0),
        (1e-30, 1e-30, 1.0),
        (1.0, 0.0, 0.5),
        (1.0, 1.0, 1.0 / 3.0),
        (f32::INFINITY, 1.0, 0.0),
    ] {
        let w = full_weight(&f, wl, wc);
        assert!((w - expect).abs() < 1e-6, "{wl} {wc}: {w} vs {expect}");
    }
    assert!(full_weight(&f, f32::NAN, 1.0).is_nan());
}

#[test]
fn factors_at_beta_50_are_finite() {
    // eta_vcm^50 overflows for any eta_vcm above 5.7: the carried form is eta_vcm.
    let f = MisFactors::new(50.0, 1e6, 0.1, true, true);
    assert_eq!(f.vm_weight, eta_vcm(1e6, 0.1));
    assert_eq!(f.vc_weight, 1.0 / eta_vcm(1e6, 0.1));
    let f = MisFactors::new(0.5, 1e6, 0.1, true, true);
    assert_eq!(f.vm_weight, eta_vcm(1e6, 0.1).powf(0.5));
}

#[test]
fn two_technique_weights_at_beta_50_sum_to_one() {
    for (a, b) in [
        (1e30, 1e-30),
        (1e-30, 1e30),
        (3.0, 2.0),
        (1e20, 1e21),
        (5.0, 0.0),
    ] {
        let (x, y) = (power_heuristic(a, b, 50.0), power_heuristic(b, a, 50.0));
        assert!(
            x.is_finite() && y.is_finite() && (0.0..=1.0).contains(&x),
            "{a} {b}"
        );
        assert!(
            (x + y - 1.0).abs() <= 50.0 * f32::EPSILON,
            "{a} {b}: {x} + {y}"
        );
    }
    assert_eq!(power_heuristic(3.0, 1.0, 1.0), 0.75);
    assert!((power_heuristic(3.0, 1.0, 2.0) - 0.9).abs() < 1e-6);
}
