//! Large powers of the power heuristic, end to end: a render at beta = 50 (whose powered
//! pdf ratios overflow f32 and f64) is finite and agrees with the balance heuristic's
//! within the noise, since the heuristic changes only the variance. Tolerances as in
//! `tests/agreement.rs`: five standard errors from the per-iteration spread, plus a
//! small relative allowance for the bias of merging, which the weights redistribute.

mod support;

use support::*;
use weld::camera::Projection;
use weld::transport::{Algorithm, Settings};

const RES: u32 = 64;

fn stats(name: &str, algorithm: Algorithm, beta: f32, iterations: usize) -> Stats {
    let scene = build(name, RES, RES, Projection::Perspective);
    let settings = Settings {
        radius_factor: 0.01,
        mis_power: beta,
        ..Settings::default()
    };
    render_stats(&scene, algorithm, &settings, iterations)
}

#[test]
fn power_50_renders_finite_images_that_agree_with_the_balance_heuristic() {
    for (name, algorithm) in [
        ("smallvcm-1", Algorithm::Vcm),
        ("smallvcm-1", Algorithm::Bpt),
        ("smallvcm-3", Algorithm::PathTracing),
    ] {
        let label = format!("{name} {algorithm:?} beta 50 vs 1");
        let power = stats(name, algorithm, 50.0, 48);
        let bad = power
            .image
            .data
            .iter()
            .filter(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
            .count();
        assert_eq!(bad, 0, "{label}: {bad} pixels not finite");
        assert!(power.mean > 0.0, "{label}: black image");
        let balance = stats(name, algorithm, 1.0, 48);
        assert_means_agree(&label, &power, &balance, 5.0, 0.01);
        assert_blocks_agree(&label, &power, &balance, 5.0, 0.03, None);
    }
}
