//! Timing of the flat and tree queries (prints only; ignored by default).
//!
//! A measuring tool, not a test of speed: on the four SmallVCM presets it prints the
//! time per ray of the closest-hit, unbounded any-hit and segment queries through the
//! tree and through the flat packets, the comparison behind querying small scenes
//! without the tree. Run it with
//! `cargo test --release --lib flat_vs_tree_timing -- --ignored --nocapture`.

use super::*;
use crate::camera::Projection;
use crate::math::rng::Rng;
use crate::math::sampling::uniform_sphere;
use crate::scene::{cornell, CameraSettings};
use std::time::Instant;

fn min_time(mut f: impl FnMut() -> u32) -> (f64, u32) {
    let mut best = f64::INFINITY;
    let mut sink = 0;
    for _ in 0..7 {
        let t = Instant::now();
        sink = f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, sink)
}

#[test]
#[ignore]
fn flat_vs_tree_timing() {
    for preset in 0..4 {
        let cam = CameraSettings {
            width: 64,
            height: 64,
            projection: Projection::Perspective,
        };
        let scene = cornell::build(&format!("smallvcm-{preset}"), cam).unwrap();
        let shapes: Vec<Shape> = scene.primitives.iter().map(|p| p.shape).collect();
        let (flat, tree) = (Bvh::build(&shapes), Bvh::build_tree(&shapes));
        let b = tree.bounds();
        let mut rng = Rng::new(3, 0, 0);
        // Origins on surfaces (hit points of random rays from inside the box), rays in
        // random directions, and segments between two such points.
        let inside = |rng: &mut Rng| {
            let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            b.min + (b.max - b.min) * (u * 0.9 + 0.05)
        };
        let mut points = Vec::new();
        while points.len() < 100_000 {
            let ray = Ray::new(inside(&mut rng), uniform_sphere(rng.next_vec2()).0);
            if let Some(h) = tree.intersect(&ray, f32::INFINITY) {
                points.push(ray.at(h.t * 0.9999));
            }
        }
        let rays: Vec<Ray> = points
            .iter()
            .map(|&p| Ray::new(p, uniform_sphere(rng.next_vec2()).0))
            .collect();
        let segments: Vec<(Ray, f32)> = points
            .windows(2)
            .map(|w| {
                let d = w[1] - w[0];
                let len = d.length();
                (Ray::new(w[0], d / len), len * 0.999)
            })
            .collect();
        if let Some(f) = &flat.flat {
            let (ts, hs) =
                min_time(|| segments.iter().filter(|(r, t)| f.occluded(r, *t)).count() as u32);
            println!(
                "smallvcm-{preset} flat only: segments {:.1} ns ({hs})",
                ts * 1e9 / segments.len() as f64
            );
        }
        for (name, bvh) in [("tree", &tree), ("flat", &flat)] {
            let (tc, hc) = min_time(|| {
                rays.iter()
                    .filter(|r| bvh.intersect(r, f32::INFINITY).is_some())
                    .count() as u32
            });
            let (to, ho) = min_time(|| {
                rays.iter()
                    .filter(|r| bvh.occluded(r, f32::INFINITY))
                    .count() as u32
            });
            let (ts, hs) =
                min_time(|| segments.iter().filter(|(r, t)| bvh.occluded(r, *t)).count() as u32);
            println!(
                "smallvcm-{preset} {name}: closest {:.1} ns ({hc} hits), unbounded any-hit {:.1} ns ({ho}), segments {:.1} ns ({hs})",
                tc * 1e9 / rays.len() as f64,
                to * 1e9 / rays.len() as f64,
                ts * 1e9 / segments.len() as f64,
            );
        }
    }
}
