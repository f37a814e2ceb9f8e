//! The VCM family (lt, ppm, bpm, bpt, vcm) from one light pass and one camera pass
//! [tech. rep. 2.3].
//!
//! Stage 1, [`trace_light_paths`] ([`light_pass`]): trace all light sub-paths, connect
//! their non-specular vertices to the camera (t = 1), store them; then build the hash grid
//! over them. Stage 2, [`trace_camera_path`] ([`camera_pass`]): one camera sub-path per
//! pixel with emitter hits (s = 0), next event (s = 1), connection to the vertices of this
//! pixel's light sub-path, and merging with all stored vertices within the radius
//! ([`merging`]: what a merge computes, and the two [`Merger`]s that run it, the
//! reference [`ImmediateMerger`] and the pipelined one renders use). [`records`] holds
//! what merging reads of a stored light vertex; [`compact`] is the memory-efficient
//! single-stage variant [tech. rep. 6.2]; [`walk`] what both walks share.
//!
//! Which techniques run is read from [`Techniques`] only. All weights come from
//! [`super::mis`].

pub mod camera_pass;
pub mod compact;
pub mod light_pass;
pub mod merging;
pub mod radius;
pub mod records;
mod walk;

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use crate::accel::hash_grid::HashGrid;
use crate::bsdf::MaterialTerms;
use crate::camera::Camera;
use crate::control::Control;
use crate::film::admit_all;
use crate::light::{EmissionSampler, LightSampler};
use crate::math::{Rgb, Vec3};
use crate::platform::prefetch::prefetch_slice;
use crate::scene::Scene;

use super::mis::MisFactors;
use super::observer::Observer;
use super::techniques::{Merging, Techniques};
use super::{Algorithm, Settings};

pub use camera_pass::trace_camera_path;
pub use light_pass::{trace_light_paths, LightChunk, LightPass, LightStore, LightVertex, Splat};
pub use merging::{
    run_merges, ImmediateMerger, MergeRoute, MergeSource, Merger, PendingMerge, PipelinedMerger,
};
pub use radius::{check_merging_radius, typical_footprint, RadiusSchedule};
pub use records::{
    bytes_per_stored_vertex, CompactMediaVertex, CompactVertex, MergeRecord, MergeVertex,
    MAX_COMPACT_LENGTH,
};

use light_pass::trace_light_paths_into;

/// What one iteration needs from the outside.
pub struct Iteration<'s> {
    pub scene: &'s Scene,
    pub techniques: Techniques,
    pub settings: &'s Settings,
    /// Weight constants for the global radius of this iteration.
    pub factors: MisFactors,
    /// Where the iteration's merging radii come from.
    pub radii: RadiusSchedule,
    /// The global merging radius of this iteration (the centre of the per-sub-path
    /// clamp where radii follow the pixel footprint).
    pub radius: f32,
    /// The largest radius any camera sub-path may use (the range search's build radius).
    pub max_radius: f32,
    pub iteration: u32,
    pub n_light: u32,
    /// [`MaterialTerms`] of each of the scene's materials (indexed alike).
    pub material_terms: Vec<MaterialTerms>,
    /// The render's light samplers (built once per render, shared by its iterations).
    pub lights: Arc<LightSamplers>,
    /// Abandon requests: the passes stop tracing when one arrives (the caller discards
    /// the iteration).
    pub control: Control,
}

/// The light samplers of a VCM-family render: next event estimation's (camera sub-paths,
/// and the light sub-paths' p0_connect) and the light sub-paths' choice of their emitter.
#[derive(Clone, Debug)]
pub struct LightSamplers {
    pub next_event: LightSampler,
    pub emission: EmissionSampler,
}

impl LightSamplers {
    /// The samplers `settings` name over `scene`'s lights.
    pub fn new(scene: &Scene, settings: &Settings) -> LightSamplers {
        LightSamplers {
            next_event: LightSampler::new(settings.light_sampler, &scene.lights, &scene.sphere),
            emission: EmissionSampler::new(settings.emission_sampler, &scene.lights, &scene.sphere),
        }
    }

    /// Whether these are the samplers `settings` name.
    pub fn are_for(&self, settings: &Settings) -> bool {
        self.next_event.kind() == settings.light_sampler
            && self.emission.kind() == settings.emission_sampler
    }
}

impl<'s> Iteration<'s> {
    /// One iteration on its own: builds the light samplers and, in camera radius mode,
    /// measures the typical footprint ([`radius::typical_footprint`]). A render's
    /// iterations share both ([`Iteration::with_lights`], as [`VcmRenderer`] does).
    pub fn new(
        scene: &'s Scene,
        algorithm: Algorithm,
        settings: &'s Settings,
        iteration: u32,
    ) -> Option<Iteration<'s>> {
        let lights = Arc::new(LightSamplers::new(scene, settings));
        Iteration::with_lights(scene, algorithm, settings, iteration, lights, || {
            radius::typical_footprint(scene)
        })
    }

    /// The iteration with the render's light samplers and typical footprint (only read in
    /// camera radius mode).
    pub fn with_lights(
        scene: &'s Scene,
        algorithm: Algorithm,
        settings: &'s Settings,
        iteration: u32,
        lights: Arc<LightSamplers>,
        typical: impl FnOnce() -> f32,
    ) -> Option<Iteration<'s>> {
        let techniques = Techniques::of(algorithm)?;
        let n_pixels = scene.camera.width * scene.camera.height;
        let n_light = if settings.memory_efficient {
            n_pixels // one light sub-path per pixel [tech. rep. 6.2]
        } else {
            settings.light_paths.unwrap_or(n_pixels).max(1)
        };
        let radii = RadiusSchedule::new(scene, settings, typical);
        let radius = radii.global(iteration);
        let mut it = Iteration {
            scene,
            techniques,
            settings,
            factors: MisFactors::new(1.0, 1.0, 1.0, false, false),
            radii,
            radius,
            max_radius: radii.max(iteration),
            iteration,
            n_light,
            material_terms: scene.materials.iter().map(MaterialTerms::of).collect(),
            lights,
            control: Control::default(),
        };
        it.factors = it.factors_for(radius);
        Some(it)
    }

    /// Iteration `iteration` of the same render (its radius and weight constants), as
    /// [`Iteration::new`] would make it.
    pub fn at(&self, iteration: u32) -> Iteration<'s> {
        let radius = self.radii.global(iteration);
        let mut it = Iteration {
            scene: self.scene,
            techniques: self.techniques,
            settings: self.settings,
            factors: self.factors,
            radii: self.radii,
            radius,
            max_radius: self.radii.max(iteration),
            iteration,
            n_light: self.n_light,
            material_terms: self.material_terms.clone(),
            lights: self.lights.clone(),
            control: self.control.clone(),
        };
        it.factors = it.factors_for(radius);
        it
    }

    /// Weight constants for merging radius `r` [tech. rep. (20)].
    pub fn factors_for(&self, r: f32) -> MisFactors {
        MisFactors::new(
            self.settings.mis_power,
            self.n_light as f32,
            r,
            self.techniques.vertex_connection(),
            self.techniques.vertex_merging(),
        )
    }

    /// Whether camera sub-paths whose raster position is `raster` merge: where the
    /// technique set merges, except outside the adaptive mix's mask, which switches the
    /// weighted merging of `vcm` per tile ([`crate::transport::mix`]).
    #[inline(always)]
    pub fn merges_at(&self, raster: crate::math::Vec2) -> bool {
        match &self.settings.mix_plan {
            Some(plan) if self.masks_merging() => plan.merges_at(raster),
            _ => self.techniques.merging != Merging::Off,
        }
    }

    /// Whether the adaptive mix's mask applies: to the full vertex-connection family
    /// with weighted merging (`vcm`), where every path keeps its connection techniques
    /// when its tile does not merge.
    #[inline(always)]
    pub fn masks_merging(&self) -> bool {
        self.settings.mix_plan.is_some()
            && self.techniques.vertex_connection()
            && self.techniques.vertex_merging()
    }

    /// Whether any camera sub-path merges (false where the mask merges nowhere: the
    /// range search is then not built).
    pub fn merges_anywhere(&self) -> bool {
        match &self.settings.mix_plan {
            Some(plan) if self.masks_merging() => plan.merging_tiles().0 > 0,
            _ => self.techniques.merging != Merging::Off,
        }
    }

    /// Weight constants for a path with merging radius `r` whose camera sub-path merges
    /// (`merges`) or not: without merging, the merging techniques are not in its set
    /// (eta_VCM = 0 [tech. rep. 5.5]).
    #[inline]
    pub fn factors_at(&self, r: f32, merges: bool) -> MisFactors {
        if merges || !self.masks_merging() {
            self.factors_for(r)
        } else {
            MisFactors::new(
                self.settings.mis_power,
                self.n_light as f32,
                r,
                self.techniques.vertex_connection(),
                false,
            )
        }
    }

    /// The merging radius of a camera sub-path whose pixel footprint (ray-cone width) at
    /// its first non-specular vertex is `footprint` [tech. rep. 6.1]; the global radius in
    /// scene mode.
    pub fn pixel_radius(&self, footprint: f32) -> f32 {
        self.radii.path(self.iteration, footprint)
    }

    /// Width of a pixel's ray cone after `distance` units along a ray that left the
    /// camera in direction `primary_dir`.
    pub(super) fn footprint(&self, primary_dir: Vec3, distance: f32) -> f32 {
        radius::footprint(self.scene, primary_dir, distance)
    }
}

/// Renders one iteration of a VCM-family algorithm into `pixels` (overwritten), reporting
/// every contribution to `obs` (for iterations without an observer and for every
/// algorithm, [`crate::render::render_iteration`]). Returns how many estimates were
/// dropped as non-finite or negative ([`crate::film::admit`]).
pub fn render_iteration_observed<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iteration: u32,
    pixels: &mut [Rgb],
    obs: &O,
) -> u64 {
    VcmRenderer::default().render_iteration(scene, algorithm, settings, iteration, pixels, obs)
}

/// Renders iterations of a VCM-family algorithm, keeping what one iteration hands to the
/// next: the memory-efficient variant merges with the light vertices of the previous
/// iteration [tech. rep. 6.2]. (A fresh renderer traces an initial light pass instead.)
/// The two-stage variant keeps its light pass and range search from one iteration to the
/// next only to reuse their memory (refilling warm buffers instead of faulting in fresh
/// pages every iteration).
#[derive(Default)]
pub struct VcmRenderer<'s> {
    /// Range search over the previous iteration's compact light vertices.
    previous: Option<compact::Previous>,
    /// The two-stage variant's light pass (buffers reused).
    light: LightPass<'s>,
    /// The two-stage variant's range search over `light` (buffers reused).
    grid: Option<HashGrid<MergeRecord>>,
    /// How the camera passes run their merges.
    route: MergeRoute,
    /// Abandon requests, handed to every iteration.
    control: Control,
    /// The camera passes' mergers of each route, one per thread (buffers reused).
    pipelined: Vec<ThreadMerger<PipelinedMerger<'s>>>,
    immediate: Vec<ThreadMerger<ImmediateMerger>>,
    /// What the render's iterations share, set up at its first iteration.
    setup: Option<RenderSetup<'s>>,
    /// The two-stage variant traces camera sub-paths only for the pixels whose
    /// coordinates are both multiples of this (1, the default: every pixel; the adaptive
    /// mix's pilot samples every other row and column); the others get only light
    /// tracing's splats.
    camera_stride: u32,
}

/// What a render sets up once for its scene and settings: the light samplers (the light
/// BVH's build among them) and the typical footprint of camera radius mode.
struct RenderSetup<'s> {
    /// The scene they were made for: borrowed for the renderer's lifetime, so unchanged
    /// while it lives, and another scene lives at another address.
    scene: &'s Scene,
    lights: Arc<LightSamplers>,
    /// [`radius::typical_footprint`] of `scene`, once measured.
    typical: Option<f32>,
}

impl<'s> RenderSetup<'s> {
    fn new(scene: &'s Scene, settings: &Settings) -> RenderSetup<'s> {
        RenderSetup {
            scene,
            lights: Arc::new(LightSamplers::new(scene, settings)),
            typical: None,
        }
    }

    fn is_for(&self, scene: &Scene, settings: &Settings) -> bool {
        std::ptr::eq(self.scene, scene) && self.lights.are_for(settings)
    }
}

/// One thread's merger, alone on its cache lines (128 bytes: a line and the one the
/// adjacent-line prefetcher pairs it with): a merger is written at every merge (the
/// queue's length), and two threads' mergers sharing a line would move that line between
/// the cores at every merge.
#[derive(Default)]
#[repr(align(128))]
pub struct ThreadMerger<M>(Mutex<M>);

impl<'s> VcmRenderer<'s> {
    /// A renderer whose camera passes run their merges by `route` (the default renderer
    /// uses [`MergeRoute::Pipelined`]; both routes give the same images).
    pub fn with_route(route: MergeRoute) -> VcmRenderer<'s> {
        VcmRenderer {
            route,
            ..VcmRenderer::default()
        }
    }

    /// A renderer whose two-stage iterations trace camera sub-paths only for the pixels
    /// (x, y) with x and y multiples of `stride` ([`VcmRenderer::camera_stride`]).
    pub fn with_camera_stride(stride: u32) -> VcmRenderer<'s> {
        VcmRenderer {
            camera_stride: stride.max(1),
            ..VcmRenderer::default()
        }
    }

    /// Stops tracing an iteration when `control` asks to abandon it (see
    /// [`crate::control`]).
    pub fn set_control(&mut self, control: Control) {
        self.control = control;
    }

    /// Renders iteration `iteration` into `pixels` (overwritten); returns how many
    /// estimates were dropped as non-finite or negative ([`crate::film::admit`]). After an
    /// abandon request the image is incomplete and must be discarded.
    pub fn render_iteration<O: Observer>(
        &mut self,
        scene: &'s Scene,
        algorithm: Algorithm,
        settings: &'s Settings,
        iteration: u32,
        pixels: &mut [Rgb],
        obs: &O,
    ) -> u64 {
        if !self
            .setup
            .as_ref()
            .is_some_and(|s| s.is_for(scene, settings))
        {
            self.setup = None;
        }
        let setup = self
            .setup
            .get_or_insert_with(|| RenderSetup::new(scene, settings));
        let lights = setup.lights.clone();
        let typical = &mut setup.typical;
        let footprint = || *typical.get_or_insert_with(|| radius::typical_footprint(scene));
        let Some(mut it) =
            Iteration::with_lights(scene, algorithm, settings, iteration, lights, footprint)
        else {
            return 0;
        };
        it.control = self.control.clone();
        match self.route {
            MergeRoute::Pipelined => {
                let mut mergers = std::mem::take(&mut self.pipelined);
                let dropped = self.iteration(&it, &mut mergers, pixels, obs);
                self.pipelined = mergers;
                dropped
            }
            MergeRoute::Immediate => {
                let mut mergers = std::mem::take(&mut self.immediate);
                let dropped = self.iteration(&it, &mut mergers, pixels, obs);
                self.immediate = mergers;
                dropped
            }
        }
    }

    /// One iteration of the variant `it`'s settings choose, its merges run by `M`;
    /// returns the number of dropped estimates.
    fn iteration<O: Observer, M: Merger<'s>>(
        &mut self,
        it: &Iteration<'s>,
        mergers: &mut Vec<ThreadMerger<M>>,
        pixels: &mut [Rgb],
        obs: &O,
    ) -> u64 {
        if it.settings.memory_efficient {
            self.memory_efficient_iteration(it, mergers, pixels, obs)
        } else {
            self.two_stage_iteration(it, mergers, pixels, obs)
        }
    }
}

/// Runs `trace_row(y, row, merger)` for every row `y` of `pixels` (`width` pixels each),
/// in parallel, each task with the merger of the thread that runs it (`mergers` keeps one
/// per thread across iterations, so their buffers are reused); returns the rows' results
/// in row order. One row a task, so that the threads finish together (rayon's default
/// leaves of up to 64 rows can leave a thread idle at the end of the pass).
///
/// Once `control` asks to abandon the iteration, the remaining rows are not traced (their
/// results are `R::default()`; the caller discards the iteration).
fn map_rows<M: Default + Send, R: Send + Default>(
    mergers: &mut Vec<ThreadMerger<M>>,
    pixels: &mut [Rgb],
    width: usize,
    control: &Control,
    trace_row: impl Fn(usize, &mut [Rgb], &mut M) -> R + Sync,
) -> Vec<R> {
    let threads = rayon::current_num_threads().max(1);
    mergers.resize_with(threads, Default::default);
    let mergers = &*mergers;
    pixels
        .par_chunks_mut(width)
        .with_max_len(1)
        .enumerate()
        .map(|(y, row)| {
            if control.abandon_requested() {
                return R::default();
            }
            let slot = rayon::current_thread_index().unwrap_or(0) % threads;
            // Only this thread takes this lock while it runs a task: never contended.
            let mut merger = mergers[slot].0.lock().unwrap_or_else(|e| e.into_inner());
            trace_row(y, row, &mut merger)
        })
        .collect()
}

/// Most cache lines of a light sub-path prefetched ahead of the camera sub-path that
/// connects to it (ten vertices of 152 bytes span 24 lines; most paths are far shorter).
const LIGHT_PATH_PREFETCH_LINES: usize = 12;

impl<'s> VcmRenderer<'s> {
    /// The two-stage iteration [tech. rep. 2.3]; returns the number of dropped estimates.
    fn two_stage_iteration<O: Observer, M: Merger<'s>>(
        &mut self,
        it: &Iteration<'s>,
        mergers: &mut Vec<ThreadMerger<M>>,
        pixels: &mut [Rgb],
        obs: &O,
    ) -> u64 {
        trace_light_paths_into(it, obs, &mut self.light);
        let light = &self.light;
        let grid = if it.merges_anywhere() {
            // Merging reads compact copies sorted by cell, not the vertices with their BSDFs.
            let grid = self.grid.get_or_insert_with(HashGrid::default);
            let inputs: Vec<&[LightVertex]> = light
                .chunks
                .iter()
                .map(|c| light.chunk_vertices(c))
                .collect();
            grid.rebuild_from(&inputs, it.max_radius, MergeRecord::new);
            Some(&*grid)
        } else {
            None
        };
        let w = it.scene.camera.width as usize;
        let mut dropped = 0;
        if it.techniques.traces_camera_paths() {
            let merge = grid.map(|g| MergeSource::Full(g, light));
            let stride = self.camera_stride.max(1) as usize;
            let rows = map_rows(mergers, pixels, w, &it.control, |y, row, merger| {
                if y % stride != 0 {
                    row.fill(Rgb::ZERO);
                    return 0;
                }
                for (x, px) in row.iter_mut().enumerate() {
                    if x % stride != 0 {
                        *px = Rgb::ZERO;
                        continue;
                    }
                    let index = (y * w + x) as u32;
                    let p = (index % it.n_light) as usize;
                    // The next pixel's light sub-path, read by its connections: loading
                    // while this pixel's path is traced (the vertices are 152 bytes
                    // apart and far from the last ones read).
                    if it.techniques.connection {
                        let next = ((index + 1) % it.n_light) as usize;
                        prefetch_slice(light.path(next), LIGHT_PATH_PREFETCH_LINES);
                    }
                    *px = trace_camera_path(
                        it,
                        light.path(p),
                        Some(light),
                        merge,
                        index,
                        merger,
                        obs,
                    );
                }
                if let Some(source) = merge {
                    merger.end_row(it, source, (y * w) as u32, row, obs);
                }
                // The row's camera sub-paths' estimates, merges included.
                admit_all(row, it.scene.camera.filter.has_negative_lobes())
            });
            dropped += rows.iter().sum::<u64>();
        } else {
            pixels.fill(Rgb::ZERO);
        }
        let splats: Vec<&[Splat]> = light.chunks.iter().map(|c| light.chunk_splats(c)).collect();
        dropped + add_splats(&it.scene.camera, pixels, &splats)
    }
}

/// Adds the light-to-camera splats to their pixels, in parallel: each task owns a range of
/// pixels (of rows, with a filter wider than the box) and reads every list in order, so
/// every pixel receives its splats in the same order whatever the thread count (the same
/// sums as a serial loop). Each splat passes [`crate::film::admit`] (before any filter
/// weight) and goes to the pixels of `camera`'s filter support, times the filter's
/// weight there; returns how many splats were dropped.
pub(super) fn add_splats(camera: &Camera, pixels: &mut [Rgb], lists: &[&[Splat]]) -> u64 {
    let total: usize = lists.iter().map(|l| l.len()).sum();
    if total == 0 {
        return 0;
    }
    let tasks = if total >= 1 << 14 {
        rayon::current_num_threads().clamp(1, 64)
    } else {
        1
    };
    let filter = &camera.filter;
    let (w, h) = (camera.width, camera.height);
    if filter.is_box() {
        // The pixel containing the splat, weight 1.
        let per = pixels.len().div_ceil(tasks).max(1);
        return pixels
            .par_chunks_mut(per)
            .enumerate()
            .map(|(k, part)| {
                let lo = k * per;
                // Each splat is counted by the task that owns its pixel.
                let mut dropped = 0;
                for list in lists {
                    for s in *list {
                        let p = camera.pixel_index(s.raster);
                        if let Some(px) = p.checked_sub(lo).and_then(|i| part.get_mut(i)) {
                            *px += crate::film::admit(s.value, &mut dropped);
                        }
                    }
                }
                dropped
            })
            .sum::<u64>();
    }
    let rows_per = (h as usize).div_ceil(tasks).max(1);
    pixels
        .par_chunks_mut(rows_per * w as usize)
        .enumerate()
        .map(|(k, part)| {
            let first_row = (k * rows_per) as u32;
            let rows = first_row..(first_row + rows_per as u32).min(h);
            let lo = first_row as usize * w as usize;
            // Every task reads every splat; the first one counts the drops.
            let mut dropped = 0;
            for list in lists {
                for s in *list {
                    let mut d = 0;
                    let value = crate::film::admit(s.value, &mut d);
                    if k == 0 {
                        dropped += d;
                    }
                    if d > 0 {
                        continue;
                    }
                    filter.for_each_pixel(s.raster, w, h, rows.clone(), |p, weight| {
                        part[p - lo] += value * weight;
                    });
                }
            }
            dropped
        })
        .sum()
}
