//! One scene through the oracle: render an iteration with the recorder, rebuild every
//! recorded path and compare the renderer's weights with the explicit ones.

use std::sync::Mutex;

use crate::bsdf::{Bsdf, MicrofacetKind, Transport};
use crate::light::Light;
use crate::math::Rgb;
use crate::scene::Scene;
use crate::transport::vcm::{self, Iteration};
use crate::transport::{Algorithm, Settings};

use super::pdfs::{path_radius, scatter_pdf_w};
use super::record::full_path;
use super::{Coverage, FullPath, Oracle, Recorder};

/// A technique whose replayed recursive weight is not finite is accepted only when its
/// explicit weight is below this: its sub-path pdfs are then below f32's range (a
/// Beckmann lobe far from its peak), so no walk could have sampled the path that way,
/// and the replayed f32 quantities overflow (the renderer never computes them: it only
/// weighs paths it sampled). Its explicit weight still counts in the sum.
pub(super) const NEGLIGIBLE_WEIGHT: f64 = 1e-30;

/// Relative tolerance of a weight at `beta`. The renderer's pdfs come from f32 geometry
/// and the oracle's from f64, so they differ by a small relative error d; a power-heuristic
/// weight w moves by about beta w (1 - w) d for it (each pdf ratio is raised to beta), so
/// the tolerance that holds d below 1e-4 at the balance heuristic grows with beta.
pub(super) fn weight_tolerance(beta: f32) -> f64 {
    1e-4 * (beta as f64).max(1.0)
}

/// Which microfacet kinds the path scatters at (non-delta interior vertices), and whether
/// it is refracted through a rough dielectric.
pub(super) fn microfacet_coverage(scene: &Scene, p: &FullPath) -> ([bool; 3], bool) {
    let mut kinds = [false; 3];
    let mut refracted = false;
    let k = p.v.len() - 1;
    for i in 1..k {
        let x = &p.v[i];
        if x.delta {
            continue;
        }
        let Some(mf) = x.material.and_then(|m| scene.materials[m as usize].rough) else {
            continue;
        };
        match mf.kind {
            MicrofacetKind::Conductor { .. } => kinds[0] = true,
            MicrofacetKind::Plastic { .. } => kinds[1] = true,
            MicrofacetKind::Dielectric { .. } => {
                kinds[2] = true;
                let (a, b) = (p.seg[i - 1].dir, p.seg[i].dir);
                refracted |= x.n_scatter.dot(a) * x.n_scatter.dot(b) > 0.0;
            }
        }
    }
    (kinds, refracted)
}

/// Diagnostics for a failed check: at each interior vertex, the oracle's scatter pdf (with
/// roulette) and the renderer's, for both walks.
pub(super) fn print_vertex_pdfs(scene: &Scene, p: &FullPath) {
    let k = p.v.len() - 1;
    for i in 1..k {
        let x = &p.v[i];
        let Some(mi) = x.material else { continue };
        let m = &scene.materials[mi as usize];
        for (tr, a, b) in [
            (Transport::Importance, p.seg[i - 1].dir, p.seg[i].dir),
            (Transport::Radiance, -p.seg[i].dir, -p.seg[i - 1].dir),
        ] {
            let o = scatter_pdf_w(scene, x, a, b);
            let r = Bsdf::new(m, a, x.n_scatter, tr).map(|bs| {
                (
                    bs.pdf(b, false) * bs.continuation_prob(),
                    bs.continuation_prob(),
                )
            });
            eprintln!(
                "v{i} mat {mi} delta {} {tr:?}: oracle {o} renderer {r:?} cos_fix {} cos_gen {}",
                x.delta,
                x.n_scatter.dot(-a),
                x.n_scatter.dot(b)
            );
        }
    }
}

pub(super) fn check_scene(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    cap: usize,
) -> Coverage {
    check_scene_with_lens_factor(scene, algorithm, settings, cap, 1.0)
}

/// [`check_scene`] with the oracle's lens connection pdf scaled by `lens_connect_factor`
/// (see [`Oracle::lens_pdfs`]).
pub(super) fn check_scene_with_lens_factor(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    cap: usize,
    lens_connect_factor: f64,
) -> Coverage {
    let rec = Recorder {
        cap,
        records: Mutex::new(Vec::new()),
        counts: Mutex::new(Default::default()),
    };
    let n = (scene.camera.width * scene.camera.height) as usize;
    let mut pixels = vec![Rgb::ZERO; n];
    vcm::render_iteration_observed(scene, algorithm, settings, 0, &mut pixels, &rec);
    let it = Iteration::new(scene, algorithm, settings, 0).unwrap();
    let mut oracle = Oracle {
        scene,
        it: &it,
        radius: it.radius,
        f: it.factors,
        lens_connect_factor,
        path_merges: true,
    };
    let mut cov = Coverage::default();
    // With media, ten times that: the distance pdfs depend on where rays meet the `null`
    // boundaries, and the renderer's rays leave each boundary from an offset origin (and
    // re-aim at the far end), the oracle's from the segment's own line, so the runs'
    // lengths differ by about the offset (1e-4 of the scene's size): a pass probability
    // exp(-sigma t) moves by sigma times that.
    let media = if scene.has_media() { 10.0 } else { 1.0 };
    let tol = weight_tolerance(settings.mis_power) * media;
    let records = rec.records.into_inner().unwrap();
    for r in &records {
        if r.technique.is_merge() {
            let (y, z) = (r.light_path.last().unwrap(), r.camera_path.last().unwrap());
            // (two points of one medium merge: no normals)
            let surface = !matches!(
                y.kind,
                crate::transport::observer::VertexKind::Medium { .. }
            );
            if y.kind != z.kind || surface && y.normal.dot(z.normal) < 0.9999 {
                // merged across two materials or two faces: no single explicit path
                cov.skipped_merges += 1;
                continue;
            }
        }
        let p = full_path(scene, r);
        let k = p.v.len() - 1;
        // The path's merging radius: with per-pixel radii, the footprint at the first
        // camera-side vertex whose material is not purely specular.
        oracle.radius = path_radius(scene, &it, &p);
        // The vertex the camera walk saw first (a light vertex seen from the camera).
        let first = match r.camera_path.get(1) {
            Some(z1) => z1.position,
            None => r.light_path.last().unwrap().position,
        };
        oracle.path_merges = oracle.merges_through(first);
        oracle.f = it.factors_at(oracle.radius, oracle.path_merges);
        let pdfs = oracle.technique_pdfs(&p);
        let s = r.s as usize;
        let explicit = oracle
            .explicit_weight(&pdfs, r.technique, s)
            .unwrap_or_else(|| panic!("{algorithm:?}: the oracle finds no pdf for the technique that made the path: {r:?}"));
        // (a) the weight the renderer used equals the explicit one
        let w = r.weight as f64;
        if (w - explicit).abs() > tol * explicit.max(1e-3) {
            print_vertex_pdfs(scene, &p);
        }
        assert!(
            (w - explicit).abs() <= tol * explicit.max(1e-3),
            "{} {algorithm:?} {:?} s={} t={} k={k}: renderer weight {w} vs explicit {explicit}; techniques {pdfs:?}",
            scene.name,
            r.technique,
            r.s,
            r.t
        );
        // (b) every technique's recursive weight equals its explicit weight; they sum to one
        let mut sum_recursive = 0.0;
        let mut sum_explicit = 0.0;
        for &(tech, j, _) in &pdfs {
            let e = oracle.explicit_weight(&pdfs, tech, j).unwrap();
            let rw = oracle.recursive_weight(&p, tech, j);
            if !rw.is_finite() && e < NEGLIGIBLE_WEIGHT && !(tech == r.technique && j == s) {
                cov.negligible_replays += 1;
                sum_recursive += e;
                sum_explicit += e;
                continue;
            }
            assert!(
                (rw - e).abs() <= tol * e.max(1e-3),
                "{algorithm:?} replay {tech:?} s={j} k={k}: recursive {rw} vs explicit {e} (path made by {:?} s={})\n{pdfs:?}\n{:#?}\n{r:#?}",
                r.technique,
                r.s,
                p.v
            );
            sum_recursive += rw;
            sum_explicit += e;
        }
        assert!(
            (sum_recursive - 1.0).abs() < tol,
            "{algorithm:?}: recursive weights sum to {sum_recursive}"
        );
        assert!((sum_explicit - 1.0).abs() < 1e-9);
        cov.checked += 1;
        cov.checked_merges += r.technique.is_merge() as usize;
        match oracle.light_of(&p.v[0]) {
            Some(Light::Spot { .. }) => cov.spot_paths += 1,
            Some(Light::EnvMap(_)) => cov.envmap_paths += 1,
            Some(Light::Sphere { .. }) => {
                cov.analytic.insert((r.technique, true));
            }
            Some(Light::Disk { .. }) => {
                cov.analytic.insert((r.technique, false));
            }
            _ => {}
        }
        let (kinds, refracted) = microfacet_coverage(scene, &p);
        for (c, hit) in cov.microfacet_paths.iter_mut().zip(kinds) {
            *c += hit as usize;
        }
        cov.rough_refractions += refracted as usize;
        cov.max_length = cov.max_length.max(k);
        if p.v.iter().any(|x| x.delta) {
            cov.through_specular += 1;
        }
        if p.v.iter().any(|x| super::media::medium_of(x).is_some()) {
            cov.medium_paths += 1;
        }
        cov.techniques.insert((r.technique, k));
    }
    cov
}
