//! The oracle for Mitsuba 3's exact models ([`crate::bsdf::Exact`]): their lobe selection
//! and roulette re-derived from `bsdf/exact.rs`'s documented rule (not from its code; the
//! rough coat's transmission table is shared, as the microfacet densities are), and the
//! oracle scene with a smooth and a rough plastic, a smooth conductor and glass with a
//! `specular_transmittance`.

use std::cell::Cell;

use crate::bsdf::{fresnel_conductor, fresnel_dielectric, Distribution, Material};
use crate::camera::Projection;
use crate::math::{luminance, max_channel, Rgb};
use crate::scene::Scene;
use crate::transport::Algorithm;

use super::cases::{settings, spot_envmap_variant, MICROFACET};
use super::check::check_scene;
use super::pdfs::{DIFFUSE, GLOSSY, REFLECT};

thread_local! {
    /// A factor on the re-derived specular selection probability (1 but in the test that
    /// shows a wrong one is caught).
    static SPECULAR_FACTOR: Cell<f32> = const { Cell::new(1.0) };
}

/// Lobe probabilities and continuation of an exact model seen from the fixed direction
/// with local cosine `cos_fix`; `None` when `m` has no conductor or coat. Conductor: all
/// in the mirror, continuation `max_channel(mirror F_c)`; coats: specular (mirror or
/// microfacet) `(1 - T) w / ((1 - T) w + T (1 - w))`, the rest diffuse, continuation
/// `max_channel(diffuse T + specular (1 - T))` in [1e-3, 1]; nothing on the back side.
pub(super) fn exact_lobes(m: &Material, cos_fix: f32) -> Option<([f32; 5], f32)> {
    let none = Some(([0.0; 5], 0.0));
    let mut p = [0.0f32; 5];
    if let Some(c) = &m.exact.conductor {
        if cos_fix <= 0.0 {
            return none;
        }
        let f = |e: f32, k: f32| fresnel_conductor(cos_fix, e, k);
        let r = m.mirror * Rgb::new(f(c.eta.x, c.k.x), f(c.eta.y, c.k.y), f(c.eta.z, c.k.z));
        if luminance(r) < 1e-9 {
            return none;
        }
        p[REFLECT] = 1.0;
        return Some((p, max_channel(r).min(1.0)));
    }
    let coat = m.exact.coat.as_ref()?;
    if cos_fix <= 0.0 {
        return none;
    }
    let t = match &coat.rough {
        Some(table) => table.transmittance_at(cos_fix),
        None => 1.0 - fresnel_dielectric(cos_fix, Some(coat.eta)),
    };
    let w = coat.specular_weight;
    let (s, d) = ((1.0 - t) * w, t * (1.0 - w));
    if !(s + d > 0.0) {
        return none;
    }
    let ps = s / (s + d) * SPECULAR_FACTOR.with(Cell::get);
    let spec = match &m.rough {
        Some(mf) => {
            p[GLOSSY] = ps;
            mf.specular
        }
        None => {
            p[REFLECT] = ps;
            m.mirror
        }
    };
    p[DIFFUSE] = 1.0 - ps;
    let cont = max_channel(m.diffuse * t + spec * (1.0 - t)).clamp(1e-3, 1.0);
    Some((p, cont))
}

/// [`MICROFACET`]'s box with Mitsuba's exact models: a smooth plastic floor, a rough
/// plastic back wall (GGX; the left one nonlinear Beckmann), a gold conductor sphere and
/// a glass sphere that transmits (0.9, 0.7, 0.5).
fn exact_scene(projection: Projection) -> Scene {
    let mut s = spot_envmap_variant(MICROFACET, projection);
    let rgb = Rgb::new;
    s.materials[4] = Material::plastic(rgb(0.2, 0.4, 0.8), Rgb::ONE, 1.5, false, None);
    s.materials[3] = Material::plastic(
        rgb(0.7, 0.3, 0.2),
        Rgb::splat(0.8),
        1.49,
        false,
        Some((Distribution::Ggx, 0.3)),
    );
    s.materials[1] = Material::plastic(
        rgb(0.1, 0.6, 0.1),
        Rgb::ONE,
        1.6,
        true,
        Some((Distribution::Beckmann, 0.2)),
    );
    s.materials[5] =
        Material::conductor(Rgb::ONE, rgb(0.143, 0.374, 1.442), rgb(3.983, 2.385, 1.603));
    let mut glass = Material::glass(1.5);
    glass.exact.transmittance = Some(rgb(0.9, 0.7, 0.5));
    s.materials[6] = glass;
    Scene::new(s.name, s.primitives, s.materials, s.lights, s.camera).unwrap()
}

#[test]
fn oracle_exact_mitsuba_models() {
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let s = exact_scene(projection);
            let c = check_scene(&s, algorithm, &settings(1.0), 40);
            assert!(c.checked > 10, "{algorithm:?}: {c:?}");
            assert!(c.through_specular > 0 && c.microfacet_paths[1] > 0, "{c:?}");
        }
    }
}

#[test]
fn oracle_catches_a_wrong_exact_selection_probability() {
    let s = exact_scene(Projection::Perspective);
    SPECULAR_FACTOR.with(|f| f.set(0.9));
    let r = std::panic::catch_unwind(|| check_scene(&s, Algorithm::Vcm, &settings(1.0), 40));
    SPECULAR_FACTOR.with(|f| f.set(1.0));
    assert!(r.is_err(), "a wrong selection probability went unnoticed");
}
