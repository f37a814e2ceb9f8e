//! The adaptive mix's pilot: a few iterations of each candidate on a random stream of
//! their own, from which [`super::choose`] decides.
//!
//! The pilot renders [`PILOT_ITERATIONS`] iterations of VCM with merging everywhere, of
//! VCM without merging (the same random numbers: the two differ only by merging, which
//! makes the per-tile difference of their variances less noisy), and of path tracing, at
//! the render's resolution and settings, tracing camera sub-paths for every other pixel
//! of every other row ([`PILOT_STRIDE`]) but the light passes whole, so that merges and
//! connections meet light vertices at the render's density. Per traced pixel and channel
//! it estimates each candidate's variance from its iterations, relative to the square of
//! the pixel's mean over every pilot sample (smoothed over the 3 x 3 traced pixels around
//! it, plus 1 % of the image's mean squared: relMSE's normalisation, made scale-free),
//! and sums that over each [`super::TILE`]-pixel tile. Costs are counted
//! ([`super::cost`]), the camera passes' scaled to every pixel, merges per tile by the
//! pixel of the camera sub-path that queried.
//!
//! Its images are not part of the render: the render's iterations are independent of the
//! pilot's, so the pilot's decision does not correlate with the estimates it selects.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use rayon::prelude::*;

use crate::math::Rgb;
use crate::scene::Scene;
use crate::transport::observer::{Contribution, Event, Observer, Technique};
use crate::transport::path_tracer::PathTracer;
use crate::transport::vcm::VcmRenderer;
use crate::transport::{Algorithm, Settings};

use super::choose::{choose, PilotStats};
use super::cost::{self, Counts};
use super::{MixPlan, VcmMix, TILE};

/// Iterations of each candidate.
pub const PILOT_ITERATIONS: u32 = 2;

/// The pilot traces camera sub-paths (and path-traced samples) for every
/// `PILOT_STRIDE`-th pixel of every `PILOT_STRIDE`-th row: a quarter of the camera work,
/// and the light passes whole, so that merges and connections meet the light sub-paths
/// of the render's density.
pub const PILOT_STRIDE: u32 = 2;

/// Mixed into the seed: the pilot's random numbers are not the render's.
pub const PILOT_STREAM: u64 = 0x9170_7A11_5EED_0001;

/// The cost of a path-traced ray (closest hits and shadow rays alike: the path tracer
/// counts them together), in [`cost`] units.
const PATH_TRACED_RAY: f64 = 0.85;

/// One thread's event counts, alone on its cache lines (a line and the one the
/// adjacent-line prefetcher pairs with it): counted at every ray, they would move between
/// the cores at every event if threads shared them.
#[derive(Default)]
#[repr(align(128))]
struct Slot {
    closest: AtomicU64,
    shadow: AtomicU64,
    light_paths: AtomicU64,
    camera_paths: AtomicU64,
    stored: AtomicU64,
}

/// Counts the walks' events, and the merges of each tile.
struct Counter {
    width: u32,
    tiles_x: u32,
    /// The camera passes trace every `stride`-th pixel of every `stride`-th row.
    stride: u32,
    /// Per thread of the pool ([`Slot`]), for the light pass and the camera pass.
    slots: [Vec<Slot>; 2],
    /// Whether the iteration's camera pass has begun (its first camera sub-path: a
    /// two-stage iteration's light pass is over by then).
    camera_pass: AtomicBool,
    tile_queries: Vec<AtomicU64>,
    tile_candidates: Vec<AtomicU64>,
    /// Per tile: the luminance that merges of weight above [`DOMINANT_WEIGHT`]
    /// contributed, and that every technique did (f64 bits).
    tile_merged: Vec<AtomicU64>,
    tile_total: Vec<AtomicU64>,
}

/// A merge of MIS weight above this carries a path that the other techniques sample
/// badly (a caustic seen through a specular surface, for one).
pub const DOMINANT_WEIGHT: f32 = 0.8;

/// Adds `v` to the f64 whose bits `a` holds.
fn add_f64(a: &AtomicU64, v: f64) {
    let _ = a.fetch_update(Ordering::Relaxed, Ordering::Relaxed, |bits| {
        Some((f64::from_bits(bits) + v).to_bits())
    });
}

impl Counter {
    fn new(width: u32, tiles_x: u32, tiles: usize, stride: u32) -> Counter {
        let zeros = || (0..tiles).map(|_| AtomicU64::new(0)).collect();
        Counter {
            width,
            tiles_x,
            stride,
            slots: [0, 1].map(|_| {
                (0..rayon::current_num_threads().max(1))
                    .map(|_| Slot::default())
                    .collect()
            }),
            camera_pass: AtomicBool::new(false),
            tile_queries: zeros(),
            tile_candidates: zeros(),
            tile_merged: zeros(),
            tile_total: zeros(),
        }
    }

    fn tile_of(&self, pixel: u32) -> usize {
        tile_index(pixel % self.width, pixel / self.width, self.tiles_x)
    }

    /// The share of the image's luminance that dominant merges contributed.
    fn dominant_share(&self) -> f64 {
        let get = |a: &AtomicU64| f64::from_bits(a.load(Ordering::Relaxed));
        let merged: f64 = self.tile_merged.iter().map(get).sum();
        let total: f64 = self.tile_total.iter().map(get).sum();
        if total > 0.0 {
            merged / total
        } else {
            0.0
        }
    }

    /// The next iteration starts with its light pass.
    fn start_iteration(&self) {
        self.camera_pass.store(false, Ordering::SeqCst);
    }

    /// The counts of the light passes, and those of the camera passes times `scale` (the
    /// pixels per traced camera sub-path), merges included.
    fn counts(&self, scale: u64) -> Counts {
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let sum = |v: &[AtomicU64]| v.iter().map(get).sum::<u64>() * scale;
        let slots = |f: fn(&Slot) -> &AtomicU64| {
            let of = |k: usize| self.slots[k].iter().map(|s| get(f(s))).sum::<u64>();
            of(0) + of(1) * scale
        };
        Counts {
            closest_rays: slots(|s| &s.closest),
            shadow_rays: slots(|s| &s.shadow),
            light_paths: slots(|s| &s.light_paths),
            camera_paths: slots(|s| &s.camera_paths),
            stored_vertices: slots(|s| &s.stored),
            merge_queries: sum(&self.tile_queries),
            merge_candidates: sum(&self.tile_candidates),
        }
    }
}

impl Observer for Counter {
    const COUNT_EVENTS: bool = true;

    fn contribution(&self, c: &Contribution) {
        let v = crate::math::luminance(c.value) as f64;
        if !v.is_finite() {
            return;
        }
        // Only where camera sub-paths were traced (elsewhere only light tracing splats).
        let (x, y) = (c.pixel % self.width, c.pixel / self.width);
        if x % self.stride != 0 || y % self.stride != 0 {
            return;
        }
        let t = self.tile_of(c.pixel);
        if let Some(total) = self.tile_total.get(t) {
            add_f64(total, v);
            if c.technique == Technique::Merge && c.weight > DOMINANT_WEIGHT {
                add_f64(&self.tile_merged[t], v);
            }
        }
    }

    fn event(&self, e: Event) {
        let one = |a: &AtomicU64| {
            a.fetch_add(1, Ordering::Relaxed);
        };
        if e == Event::CameraPath {
            self.camera_pass.store(true, Ordering::Relaxed);
        }
        let slot = || {
            let slots = &self.slots[self.camera_pass.load(Ordering::Relaxed) as usize];
            let i = rayon::current_thread_index().unwrap_or(0);
            &slots[i % slots.len()]
        };
        match e {
            Event::ClosestRay => one(&slot().closest),
            Event::ShadowRay => one(&slot().shadow),
            Event::LightPath => one(&slot().light_paths),
            Event::CameraPath => one(&slot().camera_paths),
            Event::StoredVertex => one(&slot().stored),
            Event::MergeCandidates { pixel, examined } => {
                let t = self.tile_of(pixel);
                if let (Some(q), Some(c)) = (self.tile_queries.get(t), self.tile_candidates.get(t))
                {
                    q.fetch_add(1, Ordering::Relaxed);
                    c.fetch_add(examined as u64, Ordering::Relaxed);
                }
            }
            Event::MergeAccepted(_) => {}
        }
    }
}

/// The plan for rendering `scene` with `vcm` and `settings` (whose mix is ignored): full
/// VCM without a pilot where some paths only merging samples
/// ([`only_merging_samples_some_paths`]), the pilot's choice otherwise.
pub fn plan(scene: &Scene, settings: &Settings) -> MixPlan {
    if only_merging_samples_some_paths(scene) {
        let (tx, ty) = MixPlan::tiles_of(scene.camera.width, scene.camera.height);
        return MixPlan::vcm(tx, ty, vec![true; (tx * ty) as usize]);
    }
    choose(&measure(scene, settings))
}

/// Whether `scene` may have paths that no technique but merging samples: light from a
/// light of zero extent (point, spot, projector, directional), which no ray hits, through
/// a delta lobe (a mirror, smooth glass, a mask's pass-through) onto a surface seen through
/// another delta lobe (L S+ D S+ E), which no connection, next event or light-to-camera
/// technique can join either. There, a tile without merging or path tracing would lose
/// those paths (a biased image), so the adaptive mix keeps full VCM. Path tracing also
/// loses L S+ D E from such lights, which light tracing samples, so this one test
/// covers both candidates.
pub fn only_merging_samples_some_paths(scene: &Scene) -> bool {
    if !scene.lights.iter().any(|l| l.is_delta()) {
        return false;
    }
    // The materials the geometry uses (every material where shape groups are placed).
    let mut used = vec![scene.instances().is_some(); scene.materials.len()];
    for p in &scene.primitives {
        if let Some(u) = used.get_mut(p.material as usize) {
            *u = true;
        }
    }
    scene
        .materials
        .iter()
        .zip(used)
        .any(|(m, u)| u && has_delta_lobe(m))
}

/// Whether `m` scatters through a delta lobe from some direction: its lobe selection at
/// three incidences on each side (delta lobes' probabilities vary with the angle through
/// Fresnel terms, but vanish at no incidence where the lobe exists).
fn has_delta_lobe(m: &crate::bsdf::Material) -> bool {
    use crate::bsdf::{Bsdf, Transport};
    use crate::math::Vec3;
    let n = Vec3::new(0.0, 0.0, 1.0);
    [1.0f32, 0.6, 0.15].into_iter().any(|c| {
        let s = (1.0 - c * c).sqrt();
        [1.0f32, -1.0].into_iter().any(|side| {
            let ray_dir = Vec3::new(s, 0.0, -c * side);
            Bsdf::new(m, ray_dir, n, Transport::Radiance)
                .is_some_and(|b| b.delta_probability() > 0.0)
        })
    })
}

/// Runs the pilot: what each candidate costs and how noisy it is, per tile.
pub fn measure(scene: &Scene, settings: &Settings) -> PilotStats {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let (tiles_x, tiles_y) = MixPlan::tiles_of(w, h);
    let tiles = (tiles_x * tiles_y) as usize;
    let n = (w * h) as usize;
    // The memory-efficient variant traces every camera sub-path (its light vertices come
    // from the previous iteration's camera pass).
    let stride = if settings.memory_efficient {
        1
    } else {
        PILOT_STRIDE
    };
    // The traced pixels: (x, y) with both multiples of the stride.
    let (sw, sh) = (w.div_ceil(stride) as usize, h.div_ceil(stride) as usize);
    let traced = |i: usize| {
        (
            ((i % sw) as u32 * stride) as usize,
            ((i / sw) as u32 * stride) as usize,
        )
    };
    let scale = (n as f64 / (sw * sh) as f64).round().max(1.0) as u64;
    let mut full_settings = settings.clone();
    full_settings.seed = settings.seed ^ PILOT_STREAM;
    full_settings.vcm_mix = VcmMix::Full;
    full_settings.mix_plan = None;
    let mut no_merge_settings = full_settings.clone();
    no_merge_settings.mix_plan = Some(Arc::new(MixPlan::vcm(tiles_x, tiles_y, vec![false; tiles])));

    // Each candidate's iterations, at the traced pixels only.
    let subset = |pixels: &[Rgb]| -> Vec<Rgb> {
        (0..sw * sh)
            .map(|i| {
                let (x, y) = traced(i);
                pixels[y * w as usize + x]
            })
            .collect()
    };
    let vcm = |s: &Settings| {
        let counter = Counter::new(w, tiles_x, tiles, stride);
        let mut renderer = VcmRenderer::with_camera_stride(stride);
        let images: Vec<Vec<Rgb>> = (0..PILOT_ITERATIONS)
            .map(|i| {
                let mut pixels = vec![Rgb::ZERO; n];
                counter.start_iteration();
                renderer.render_iteration(scene, Algorithm::Vcm, s, i, &mut pixels, &counter);
                subset(&pixels)
            })
            .collect();
        (images, counter)
    };
    let debug = std::env::var_os("WELD_MIX_DEBUG").is_some();
    let clock = std::time::Instant::now();
    let (full, full_counter) = vcm(&full_settings);
    let t_full = clock.elapsed().as_secs_f64();
    let (no_merge, no_merge_counter) = vcm(&no_merge_settings);
    let t_no_merge = clock.elapsed().as_secs_f64() - t_full;

    let tracer = PathTracer::new(scene, &full_settings);
    let mut pt_rays = 0u64;
    let pt: Vec<Vec<Rgb>> = (0..PILOT_ITERATIONS)
        .map(|i| {
            let mut pixels = vec![Rgb::ZERO; sw * sh];
            pt_rays += pixels
                .par_chunks_mut(sw)
                .enumerate()
                .map(|(row_index, row)| {
                    let mut rays = 0u64;
                    for (k, px) in row.iter_mut().enumerate() {
                        let (x, y) = traced(row_index * sw + k);
                        let (c, r) =
                            tracer.sample_pixel_counted(&full_settings, i, x as u32, y as u32);
                        *px = c;
                        rays += r as u64;
                    }
                    rays
                })
                .sum::<u64>();
            pixels
        })
        .collect();

    if debug {
        let t_pt = clock.elapsed().as_secs_f64() - t_full - t_no_merge;
        eprintln!("pilot seconds: full {t_full:.3} no merge {t_no_merge:.3} pt {t_pt:.3}");
    }
    // The traced pixels' means over every pilot sample, then smoothed over the 3 x 3
    // traced pixels around each.
    let samples = [&full, &no_merge, &pt];
    let mut mean = vec![[0f64; 3]; sw * sh];
    let count = (3 * PILOT_ITERATIONS) as f64;
    for images in samples {
        for image in images.iter() {
            for (m, c) in mean.iter_mut().zip(image) {
                for (k, v) in channels(*c).into_iter().enumerate() {
                    m[k] += v / count;
                }
            }
        }
    }
    let smooth = smoothed(&mean, sw, sh);
    let image_mean = smooth.iter().flatten().sum::<f64>() / (3 * sw * sh).max(1) as f64;
    let eps = 1e-2 * image_mean * image_mean + 1e-30;
    let relative_variance = |images: &[Vec<Rgb>]| -> Vec<f64> {
        let mut per_tile = vec![0f64; tiles];
        let p = images.len() as f64;
        for (i, m) in smooth.iter().enumerate() {
            let (x, y) = traced(i);
            let t = tile_index(x as u32, y as u32, tiles_x);
            let mut r = 0.0;
            for (k, mk) in m.iter().enumerate() {
                let v: Vec<f64> = images.iter().map(|im| channels(im[i])[k]).collect();
                let avg = v.iter().sum::<f64>() / p;
                let var = v.iter().map(|x| (x - avg) * (x - avg)).sum::<f64>() / (p - 1.0);
                r += var / (mk * mk + eps);
            }
            per_tile[t] += r;
        }
        per_tile
    };

    // Per iteration of the render: the camera passes' counts scaled to every pixel.
    let per_iteration = 1.0 / PILOT_ITERATIONS as f64;
    let full_counts = full_counter.counts(scale);
    let cost_merge = (0..tiles)
        .map(|t| {
            let q = full_counter.tile_queries[t].load(Ordering::Relaxed) * scale;
            let c = full_counter.tile_candidates[t].load(Ordering::Relaxed) * scale;
            cost::merges(q, c) * per_iteration
        })
        .collect();
    PilotStats {
        dominant_share: full_counter.dominant_share(),
        tiles_x,
        tiles_y,
        no_merge: relative_variance(&no_merge),
        full: relative_variance(&full),
        path_tracing: relative_variance(&pt),
        cost_no_merge: no_merge_counter.counts(scale).without_merging() * per_iteration,
        cost_grid: full_counts.grid() * per_iteration,
        cost_merge,
        cost_path_tracing: (pt_rays * scale) as f64 * PATH_TRACED_RAY * per_iteration
            + n as f64 * cost::PATH,
    }
}

/// The row-major index of the [`TILE`]-pixel tile holding pixel (x, y).
fn tile_index(x: u32, y: u32, tiles_x: u32) -> usize {
    ((y / TILE) * tiles_x + x / TILE) as usize
}

/// A pixel's channels, a non-finite estimate (which the film drops) as zero.
fn channels(c: Rgb) -> [f64; 3] {
    [c.x, c.y, c.z].map(|v| if v.is_finite() { v as f64 } else { 0.0 })
}

/// The mean of each pixel's 3 x 3 neighbourhood (within the image).
fn smoothed(mean: &[[f64; 3]], w: usize, h: usize) -> Vec<[f64; 3]> {
    let mut out = vec![[0f64; 3]; mean.len()];
    for y in 0..h {
        for x in 0..w {
            let mut s = [0f64; 3];
            let mut k = 0.0;
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    for (c, v) in s.iter_mut().zip(mean[yy * w + xx]) {
                        *c += v;
                    }
                    k += 1.0;
                }
            }
            out[y * w + x] = s.map(|v| v / k);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{CameraSettings, SceneSpec};

    fn scene(name: &str) -> Scene {
        SceneSpec::parse(name)
            .unwrap()
            .build(CameraSettings {
                width: 32,
                height: 24,
                projection: crate::camera::Projection::Perspective,
            })
            .unwrap()
    }

    #[test]
    fn delta_lights_through_specular_surfaces_keep_full_vcm() {
        // A point light and the glass and mirror balls: L S+ D S+ E paths exist.
        let s = scene("cornell:light-point+small-mirror+small-glass");
        assert!(only_merging_samples_some_paths(&s));
        let p = plan(&s, &Settings::default());
        assert_eq!(p.merging_tiles(), (4, 4));
        assert_eq!(p.choice, super::super::MixChoice::Vcm);
        // An area light with the same balls (emitter hits reach it), and a point light in
        // a box without delta lobes: every path has another technique.
        assert!(!only_merging_samples_some_paths(&scene(
            "cornell:light-ceiling+small-mirror+small-glass"
        )));
        assert!(!only_merging_samples_some_paths(&scene(
            "cornell:light-point"
        )));
    }
}
