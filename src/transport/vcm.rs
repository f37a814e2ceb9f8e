//! The VCM family (lt, ppm, bpm, bpt, vcm) from one light pass and one camera pass
//! [tech. rep. 2.3].
//!
//! Stage 1, [`trace_light_paths`]: trace all light sub-paths, connect their non-specular
//! vertices to the camera (t = 1), store them; then build the hash grid over them.
//! Stage 2, [`trace_camera_path`]: one camera sub-path per pixel with emitter hits
//! (s = 0), next event (s = 1), connection to the vertices of this pixel's light
//! sub-path, and merging with all stored vertices within the radius.
//!
//! Which of these run is read from [`Techniques`] only. All weights come from
//! [`super::mis`].

use rayon::prelude::*;

use crate::accel::hash_grid::{prefetch_slice, GridPoint, HashGrid, Search};
use crate::bsdf::{Bsdf, MaterialTerms, Transport};
use crate::camera::Camera;
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec2, Vec3};
use crate::memory::reserve_huge;
use crate::scene::Scene;

use super::mis::{self, MisFactors, SubPathMis};
use super::observer::{
    Contribution, Event, NoObserver, Observer, PathVertex, Technique, VertexKind,
};
use super::photon::{CompactVertex, MAX_COMPACT_LENGTH};
use super::techniques::{EmitterHit, Merging, Techniques};
use super::{streams, Algorithm, RadiusMode, Settings};

/// A stored light sub-path vertex (not the vertex on the light itself).
#[derive(Clone, Copy, Debug)]
pub struct LightVertex<'s> {
    pub position: Vec3,
    /// Path throughput divided by the path pdf, up to and including this vertex.
    pub throughput: Rgb,
    /// Number of segments from the light to this vertex (also its index in the recorded
    /// sub-path, y_0 on the light being 0).
    pub length: u32,
    pub bsdf: Bsdf<'s>,
    pub mis: SubPathMis,
    /// Index of the light sub-path this vertex belongs to.
    pub path: u32,
}

/// The state of a random walk (light or camera sub-path).
#[derive(Clone, Copy, Debug)]
struct Walk {
    origin: Vec3,
    /// Geometric normal at `origin` (zero where no offset is needed: at the camera and at
    /// lights without a surface).
    origin_normal: Vec3,
    dir: Vec3,
    throughput: Rgb,
    /// Segments so far, including the one being traced.
    length: u32,
    mis: SubPathMis,
    /// The first segment's pdf has a distance factor (finite light or camera).
    finite_start: bool,
    /// Every scattering so far was specular.
    specular_path: bool,
}

/// What one iteration needs from the outside.
pub struct Iteration<'s> {
    pub scene: &'s Scene,
    pub techniques: Techniques,
    pub settings: &'s Settings,
    /// Weight constants for the global radius of this iteration.
    pub factors: MisFactors,
    /// The global merging radius of this iteration.
    pub radius: f32,
    /// The largest radius any camera sub-path may use (the range search's build radius).
    pub max_radius: f32,
    pub iteration: u32,
    pub n_light: u32,
    /// [`MaterialTerms`] of each of the scene's materials (indexed alike).
    pub material_terms: Vec<MaterialTerms>,
}

/// Contributions of one light-to-camera connection, to be added to a pixel.
pub type Splat = (u32, Rgb);

/// Where the light sub-paths of one parallel task ([`LIGHT_CHUNK`] consecutive paths) lie:
/// in the [`LightStore`] of the thread that traced them, as consecutive ranges.
#[derive(Clone, Debug, Default)]
pub struct LightChunk {
    /// Index of the store in [`LightPass::stores`].
    store: u32,
    /// The chunk's vertices: `vertices` items from `vertex_start` on.
    vertex_start: u32,
    vertices: u32,
    /// The chunk's camera splats: `splats.0..splats.1` of the store's.
    splats: (u32, u32),
    /// Every vertex of every light sub-path, y_0 first (only when an observer records
    /// paths).
    histories: Vec<Vec<PathVertex>>,
}

/// One worker thread's output of a light pass: the chunks it traced, in the order it
/// traced them. Large buffers per thread, kept from one iteration to the next and on
/// huge pages ([`reserve_huge`]), instead of a few small ones per chunk: a render's first
/// iteration spent 15 % of its time in the kernel for those (an mmap and munmap for every
/// chunk's vertices, a page fault every 4 KB), measured. Aligned to 128 bytes (as
/// [`MergeQueue`]): the two threads' vectors' lengths, written at every push, must not
/// share a line.
#[derive(Default)]
#[repr(align(128))]
pub struct LightStore<'s> {
    vertices: Vec<LightVertex<'s>>,
    splats: Vec<Splat>,
}

impl<'s> LightStore<'s> {
    /// Empties the store, keeping its buffers' capacity.
    fn clear(&mut self) {
        self.vertices.clear();
        self.splats.clear();
    }
}

/// Memory per stored light vertex of the two-stage variant: the vertex with its BSDF (for
/// connections and, through the grid build, merging), and the grid's sorted record,
/// position copy and two build keys (the bucket by input index, then by partition slot).
pub fn bytes_per_stored_vertex() -> usize {
    std::mem::size_of::<LightVertex>()
        + std::mem::size_of::<MergeRecord>()
        + std::mem::size_of::<Vec3>()
        + 2 * std::mem::size_of::<u32>()
}

/// The grid is built from the stored vertices themselves: its build reads them twice (the
/// positions, then everything a [`MergeRecord`] takes), where a separate 60-byte copy
/// written by the light pass cost memory (31 MB on smallvcm-2, every page of it faulted in
/// by the first iteration) and the light pass's stores.
impl GridPoint for LightVertex<'_> {
    #[inline(always)]
    fn position(&self) -> Vec3 {
        self.position
    }
}

/// The light pass's output, kept where the threads wrote it (no serial copy), found by
/// chunk in path order.
#[derive(Default)]
pub struct LightPass<'s> {
    pub stores: Vec<LightStore<'s>>,
    pub chunks: Vec<LightChunk>,
    /// `path_ends[p]`: one past the last vertex of light sub-path `p`, counted from the
    /// first vertex of its chunk.
    path_ends: Vec<u32>,
    /// Global index of each chunk's first vertex.
    offsets: Vec<u32>,
}

impl<'s> LightPass<'s> {
    /// The stored vertices of chunk `c`.
    fn chunk_vertices(&self, c: &LightChunk) -> &[LightVertex<'s>] {
        let start = c.vertex_start as usize;
        &self.stores[c.store as usize].vertices[start..start + c.vertices as usize]
    }

    /// The camera splats of chunk `c`.
    fn chunk_splats(&self, c: &LightChunk) -> &[Splat] {
        &self.stores[c.store as usize].splats[c.splats.0 as usize..c.splats.1 as usize]
    }

    /// The stored vertices of light sub-path `p`.
    #[inline]
    pub fn path(&self, p: usize) -> &[LightVertex<'s>] {
        let c = &self.chunks[p / LIGHT_CHUNK as usize];
        let start = if p % LIGHT_CHUNK as usize == 0 {
            0
        } else {
            self.path_ends[p - 1] as usize
        };
        let first = c.vertex_start as usize;
        &self.stores[c.store as usize].vertices[first + start..first + self.path_ends[p] as usize]
    }

    /// Vertex number `global` in path order.
    pub fn vertex(&self, global: u32) -> &LightVertex<'s> {
        let c = self.offsets.partition_point(|&o| o <= global) - 1;
        &self.chunk_vertices(&self.chunks[c])[(global - self.offsets[c]) as usize]
    }

    /// All stored vertices in path order.
    pub fn vertices(&self) -> impl Iterator<Item = &LightVertex<'s>> {
        self.chunks
            .iter()
            .flat_map(|c| self.chunk_vertices(c).iter())
    }

    /// The recorded light sub-path up to and including stored vertex `lv`.
    fn history(&self, lv: &LightVertex) -> &[PathVertex] {
        let c = &self.chunks[(lv.path / LIGHT_CHUNK) as usize];
        match c.histories.get((lv.path % LIGHT_CHUNK) as usize) {
            Some(h) => &h[..=lv.length as usize],
            None => &[],
        }
    }
}

/// Merging radius at iteration i: r_0 / (i + 1)^((1 - alpha) / 2).
pub fn radius(scene: &Scene, settings: &Settings, iteration: u32) -> f32 {
    let r0 = settings.radius_factor * scene.sphere.radius;
    let r = r0 / ((iteration as f32 + 1.0).powf(0.5 * (1.0 - settings.radius_alpha)));
    r.max(1e-7)
}

/// Factor of the per-pixel radius clamp around the global radius.
const PIXEL_RADIUS_CLAMP: f32 = 2.0;

impl<'s> Iteration<'s> {
    pub fn new(
        scene: &'s Scene,
        algorithm: Algorithm,
        settings: &'s Settings,
        iteration: u32,
    ) -> Option<Iteration<'s>> {
        let techniques = Techniques::of(algorithm)?;
        let n_pixels = scene.camera.width * scene.camera.height;
        let n_light = if settings.memory_efficient {
            n_pixels // one light sub-path per pixel [tech. rep. 6.2]
        } else {
            settings.light_paths.unwrap_or(n_pixels).max(1)
        };
        let radius = radius(scene, settings, iteration);
        let max_radius = match settings.radius_mode {
            RadiusMode::Global => radius,
            RadiusMode::Pixel => radius * PIXEL_RADIUS_CLAMP,
        };
        let mut it = Iteration {
            scene,
            techniques,
            settings,
            factors: MisFactors::new(1.0, 1.0, 1.0, false, false),
            radius,
            max_radius,
            iteration,
            n_light,
            material_terms: scene.materials.iter().map(MaterialTerms::of).collect(),
        };
        it.factors = it.factors_for(radius);
        Some(it)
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

    /// The merging radius of a camera sub-path whose pixel footprint (ray-cone width) at
    /// its first non-specular vertex is `footprint` [tech. rep. 6.1]; the global radius in
    /// global mode.
    pub fn pixel_radius(&self, footprint: f32) -> f32 {
        match self.settings.radius_mode {
            RadiusMode::Global => self.radius,
            RadiusMode::Pixel => {
                let r0 = self.settings.radius_factor * self.scene.sphere.radius;
                let shrink = self.radius / r0.max(1e-30);
                let r = (self.settings.radius_scale * footprint)
                    .clamp(r0 / PIXEL_RADIUS_CLAMP, r0 * PIXEL_RADIUS_CLAMP);
                (r * shrink).clamp(self.radius / PIXEL_RADIUS_CLAMP, self.max_radius)
            }
        }
    }

    /// Width of a pixel's ray cone after `distance` units along a ray that left the
    /// camera in direction `primary_dir`.
    fn footprint(&self, primary_dir: Vec3, distance: f32) -> f32 {
        let cam = &self.scene.camera;
        match cam.projection {
            crate::camera::Projection::Perspective => {
                distance / cam.pdf_w(primary_dir).max(1e-30).sqrt()
            }
            crate::camera::Projection::Orthographic => cam.pixel_size,
        }
    }
}

/// Renders one iteration of a VCM-family algorithm into `pixels` (overwritten).
pub fn render_iteration(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iteration: u32,
    pixels: &mut [Rgb],
) {
    render_iteration_observed(scene, algorithm, settings, iteration, pixels, &NoObserver)
}

/// [`render_iteration`] reporting every contribution to `obs`.
pub fn render_iteration_observed<O: Observer>(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iteration: u32,
    pixels: &mut [Rgb],
    obs: &O,
) {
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
    previous: Option<HashGrid<CompactVertex>>,
    /// The two-stage variant's light pass (buffers reused).
    light: LightPass<'s>,
    /// The two-stage variant's range search over `light` (buffers reused).
    grid: Option<HashGrid<MergeRecord>>,
    /// The camera pass's merge queues, one per thread (buffers reused).
    queues: Vec<MergeQueue<'s>>,
}

/// One thread's merge queue, alone on its cache lines (128 bytes: a line and the one the
/// adjacent-line prefetcher pairs it with). Unpadded, the two threads' queues shared a
/// line that every push wrote (the length), and the line moved between the cores at
/// every merge: 8 % of a two-thread smallvcm-3 render went to that one store, measured.
#[derive(Default)]
#[repr(align(128))]
struct MergeQueue<'s>(std::sync::Mutex<Vec<PendingMerge<'s>>>);

impl<'s> VcmRenderer<'s> {
    /// Renders iteration `iteration` into `pixels` (overwritten).
    pub fn render_iteration<O: Observer>(
        &mut self,
        scene: &'s Scene,
        algorithm: Algorithm,
        settings: &'s Settings,
        iteration: u32,
        pixels: &mut [Rgb],
        obs: &O,
    ) {
        let Some(it) = Iteration::new(scene, algorithm, settings, iteration) else {
            return;
        };
        if settings.memory_efficient {
            self.memory_efficient_iteration(&it, pixels, obs);
        } else {
            self.two_stage_iteration(&it, pixels, obs);
        }
    }

    /// The single-stage variant [tech. rep. 6.2]: per pixel, trace a light sub-path,
    /// connect the camera sub-path to it and merge with the previous iteration's light
    /// vertices; keep only compact copies of this iteration's light vertices.
    fn memory_efficient_iteration<O: Observer>(
        &mut self,
        it: &Iteration<'s>,
        pixels: &mut [Rgb],
        obs: &O,
    ) {
        let merging = it.techniques.merging != Merging::Off;
        if merging && self.previous.is_none() {
            // The first iteration merges with an initial set of light sub-paths, traced
            // for merging only: every iteration's estimator then has the same form.
            let initial = trace_compact_light_paths(it, obs);
            self.previous = Some(HashGrid::from_chunks(initial, it.max_radius));
        }
        let w = it.scene.camera.width as usize;
        let previous = if merging {
            self.previous.as_ref()
        } else {
            None
        };
        let rows: Vec<(Vec<CompactVertex>, Vec<Splat>)> = pixels
            .par_chunks_mut(w)
            .with_max_len(1)
            .enumerate()
            .map(|(y, row)| {
                let mut compact = Vec::new();
                let mut splats = Vec::new();
                let mut vertices = Vec::new();
                let mut history = Vec::new();
                let mut queue = Vec::new();
                let merge = previous.map(MergeSource::Compact);
                for (x, px) in row.iter_mut().enumerate() {
                    let index = (y * w + x) as u32;
                    vertices.clear();
                    history.clear();
                    trace_light_path(
                        it,
                        index,
                        streams::LIGHT,
                        &mut vertices,
                        Some(&mut splats),
                        &mut history,
                        obs,
                    );
                    if merging {
                        compact.extend(
                            vertices
                                .iter()
                                .filter(|v| v.length <= MAX_COMPACT_LENGTH)
                                .map(|v| v.compact()),
                        );
                    }
                    *px = if it.techniques.traces_camera_paths() {
                        trace_camera_path(it, &vertices, None, merge, index, Some(&mut queue), obs)
                    } else {
                        Rgb::ZERO
                    };
                }
                if let Some(source) = merge {
                    run_merges(it, source, &queue, (y * w) as u32, row, obs);
                }
                (compact, splats)
            })
            .collect();
        let mut next = Vec::with_capacity(rows.len());
        let lists: Vec<&[Splat]> = rows.iter().map(|(_, s)| &s[..]).collect();
        add_splats(pixels, &lists);
        drop(lists);
        for (compact, _) in rows {
            next.push(compact);
        }
        // The previous iteration's vertices are done with: free them before the next grid
        // is built from this iteration's, row by row, so that at most two sets live at once.
        self.previous = None;
        if merging {
            // This iteration's vertices serve the next iteration, whose radius is smaller:
            // their MIS quantities are radius-independent [tech. rep. 6.1].
            let next_radius = radius(it.scene, it.settings, it.iteration.saturating_add(1));
            let next_radius = match it.settings.radius_mode {
                RadiusMode::Global => next_radius,
                RadiusMode::Pixel => next_radius * PIXEL_RADIUS_CLAMP,
            };
            self.previous = Some(HashGrid::from_chunks(next, next_radius));
        }
    }
}

impl<'s> VcmRenderer<'s> {
    /// The two-stage iteration [tech. rep. 2.3].
    fn two_stage_iteration<O: Observer>(
        &mut self,
        it: &Iteration<'s>,
        pixels: &mut [Rgb],
        obs: &O,
    ) {
        trace_light_paths_into(it, obs, &mut self.light);
        let light = &self.light;
        let grid = if it.techniques.merging != Merging::Off {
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
        if it.techniques.traces_camera_paths() {
            // One queue per thread, kept across iterations: tasks of one row each (so that
            // the threads finish together: rayon's default leaves of up to 64 rows left one
            // thread idle for 5 % of the pass, measured) must not each grow a fresh queue.
            let threads = rayon::current_num_threads().max(1);
            self.queues.resize_with(threads, Default::default);
            let queues = &self.queues;
            pixels
                .par_chunks_mut(w)
                .with_max_len(1)
                .enumerate()
                .for_each(|(y, row)| {
                    let slot = rayon::current_thread_index().unwrap_or(0) % threads;
                    let mut queue = queues[slot].0.lock().unwrap_or_else(|e| e.into_inner());
                    let queue = &mut *queue;
                    queue.clear();
                    let merge = grid.map(|g| MergeSource::Full(g, light));
                    for (x, px) in row.iter_mut().enumerate() {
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
                            Some(queue),
                            obs,
                        );
                    }
                    if let Some(source) = merge {
                        run_merges(it, source, queue, (y * w) as u32, row, obs);
                    }
                });
        } else {
            pixels.fill(Rgb::ZERO);
        }
        let splats: Vec<&[Splat]> = light.chunks.iter().map(|c| light.chunk_splats(c)).collect();
        add_splats(pixels, &splats);
    }
}

/// Adds the light-to-camera splats to their pixels, in parallel: each task owns a range of
/// pixels and reads every list in order, so every pixel receives its splats in the same
/// order whatever the thread count (the same sums as a serial loop).
fn add_splats(pixels: &mut [Rgb], lists: &[&[Splat]]) {
    let total: usize = lists.iter().map(|l| l.len()).sum();
    if total == 0 {
        return;
    }
    let tasks = if total >= 1 << 14 {
        rayon::current_num_threads().clamp(1, 64)
    } else {
        1
    };
    let per = pixels.len().div_ceil(tasks).max(1);
    pixels
        .par_chunks_mut(per)
        .enumerate()
        .for_each(|(k, part)| {
            let lo = k * per;
            for list in lists {
                for &(p, v) in *list {
                    if let Some(px) = (p as usize).checked_sub(lo).and_then(|i| part.get_mut(i)) {
                        *px += v;
                    }
                }
            }
        });
}

/// Where camera vertices find light vertices to merge with.
#[derive(Clone, Copy)]
pub enum MergeSource<'a, 's> {
    /// This iteration's light vertices, with their BSDFs.
    Full(&'a HashGrid<MergeRecord>, &'a LightPass<'s>),
    /// Compact vertices of the previous iteration (memory-efficient variant).
    Compact(&'a HashGrid<CompactVertex>),
}

impl MergeSource<'_, '_> {
    /// See [`HashGrid::plan`].
    #[inline]
    fn plan(&self, q: Vec3, r: f32) -> Search {
        match self {
            MergeSource::Full(grid, _) => grid.plan(q, r),
            MergeSource::Compact(grid) => grid.plan(q, r),
        }
    }

    /// See [`HashGrid::plan_into`].
    #[inline]
    fn plan_into(&self, q: Vec3, r: f32, s: &mut Search) {
        match self {
            MergeSource::Full(grid, _) => grid.plan_into(q, r, s),
            MergeSource::Compact(grid) => grid.plan_into(q, r, s),
        }
    }

    /// See [`HashGrid::resolve`].
    #[inline]
    fn resolve(&self, s: &mut Search) {
        match self {
            MergeSource::Full(grid, _) => grid.resolve(s),
            MergeSource::Compact(grid) => grid.resolve(s),
        }
    }

    /// See [`HashGrid::prefetch_hits`].
    #[inline]
    fn prefetch_hits(&self, s: &mut Search) {
        match self {
            MergeSource::Full(grid, _) => grid.prefetch_hits(s),
            MergeSource::Compact(grid) => grid.prefetch_hits(s),
        }
    }
}

/// The initial light pass of the memory-efficient variant: light sub-paths used for
/// merging only.
fn trace_compact_light_paths<O: Observer>(it: &Iteration, obs: &O) -> Vec<Vec<CompactVertex>> {
    let chunks: Vec<u32> = (0..it.n_light.div_ceil(LIGHT_CHUNK)).collect();
    let parts: Vec<Vec<CompactVertex>> = chunks
        .par_iter()
        .map(|&c| {
            let mut out = Vec::new();
            let mut vertices = Vec::new();
            let mut history = Vec::new();
            let end = ((c + 1) * LIGHT_CHUNK).min(it.n_light);
            for i in c * LIGHT_CHUNK..end {
                vertices.clear();
                history.clear();
                trace_light_path(
                    it,
                    i,
                    streams::LIGHT_INITIAL,
                    &mut vertices,
                    None,
                    &mut history,
                    obs,
                );
                out.extend(
                    vertices
                        .iter()
                        .filter(|v| v.length <= MAX_COMPACT_LENGTH)
                        .map(|v| v.compact()),
                );
            }
            out
        })
        .collect();
    parts
}

impl LightVertex<'_> {
    /// The compact copy of this vertex for merging.
    pub fn compact(&self) -> CompactVertex {
        CompactVertex::new(
            self.position,
            self.throughput,
            self.bsdf.world_dir_fix(),
            self.length,
            &self.mis,
        )
    }
}

/// Number of light sub-paths traced by one parallel task (fixed, so the output order does
/// not depend on the thread count).
const LIGHT_CHUNK: u32 = 256;
/// Vertices a thread's light store first makes room for, per light sub-path it is likely
/// to trace.
const LIGHT_PATH_ROOM: usize = 4;

/// Most cache lines of a light sub-path prefetched ahead of the camera sub-path that
/// connects to it (ten vertices of 152 bytes span 24 lines; most paths are far shorter).
const LIGHT_PATH_PREFETCH_LINES: usize = 12;

/// Stage 1: traces all light sub-paths [tech. rep. 2.3].
pub fn trace_light_paths<'s, O: Observer>(it: &Iteration<'s>, obs: &O) -> LightPass<'s> {
    let mut pass = LightPass::default();
    trace_light_paths_into(it, obs, &mut pass);
    pass
}

/// [`trace_light_paths`] into `pass`, whose buffers are reused.
fn trace_light_paths_into<'s, O: Observer>(it: &Iteration<'s>, obs: &O, pass: &mut LightPass<'s>) {
    let n_chunks = it.n_light.div_ceil(LIGHT_CHUNK) as usize;
    let n_light = it.n_light as usize;
    let threads = rayon::current_num_threads().max(1);
    // A thread's first share: room for a few vertices a path (untouched room costs no
    // memory); a store that needs more grows by doubling and keeps its room.
    let first_room = (n_light / threads + LIGHT_CHUNK as usize) * LIGHT_PATH_ROOM;
    pass.stores.truncate(threads);
    pass.stores.resize_with(threads, LightStore::default);
    let stores: Vec<std::sync::Mutex<LightStore<'s>>> = pass
        .stores
        .drain(..)
        .map(|mut s| {
            s.clear();
            if s.vertices.capacity() == 0 {
                reserve_huge(&mut s.vertices, first_room);
                reserve_huge(&mut s.splats, first_room / 2);
            }
            std::sync::Mutex::new(s)
        })
        .collect();
    pass.chunks.truncate(n_chunks);
    pass.chunks.resize_with(n_chunks, LightChunk::default);
    pass.path_ends.clear();
    pass.path_ends.resize(n_light, 0);
    pass.chunks
        .par_iter_mut()
        .zip(pass.path_ends.par_chunks_mut(LIGHT_CHUNK as usize))
        // One chunk a task (see the camera pass in `two_stage_iteration`).
        .with_max_len(1)
        .enumerate()
        .for_each(|(c, (chunk, ends))| {
            let slot = rayon::current_thread_index().unwrap_or(0) % threads;
            // Only this thread takes this lock while it runs a task: never contended.
            let mut store = stores[slot].lock().unwrap_or_else(|e| e.into_inner());
            let store = &mut *store;
            // Growth by doubling on huge pages too (past this, a push grows the vectors).
            let room = LIGHT_CHUNK as usize * LIGHT_PATH_ROOM;
            reserve_huge(&mut store.vertices, room);
            reserve_huge(&mut store.splats, room / 2);
            chunk.store = slot as u32;
            chunk.vertex_start = store.vertices.len() as u32;
            chunk.histories.clear();
            let splat_start = store.splats.len() as u32;
            let c = c as u32;
            let first = c * LIGHT_CHUNK;
            let mut history = Vec::new();
            for (i, end) in (first..).zip(ends.iter_mut()) {
                history.clear();
                trace_light_path(
                    it,
                    i,
                    streams::LIGHT,
                    &mut store.vertices,
                    Some(&mut store.splats),
                    &mut history,
                    obs,
                );
                *end = (store.vertices.len() - chunk.vertex_start as usize) as u32;
                if O::RECORD_PATHS {
                    chunk.histories.push(history.clone());
                }
            }
            chunk.vertices = (store.vertices.len() - chunk.vertex_start as usize) as u32;
            chunk.splats = (splat_start, store.splats.len() as u32);
        });
    pass.stores = stores
        .into_iter()
        .map(|s| s.into_inner().unwrap_or_else(|e| e.into_inner()))
        .collect();
    pass.offsets.clear();
    let mut total = 0u32;
    for c in &pass.chunks {
        pass.offsets.push(total);
        total += c.vertices;
    }
}

/// [`trace_light_path_in`] in the copy for the selected instruction set ([`crate::platform::isa`]).
fn trace_light_path<'s, O: Observer>(
    it: &Iteration<'s>,
    index: u32,
    stream: u64,
    vertices: &mut Vec<LightVertex<'s>>,
    splats: Option<&mut Vec<Splat>>,
    history: &mut Vec<PathVertex>,
    obs: &O,
) {
    crate::platform::isa::dispatch(
        #[inline(always)]
        || trace_light_path_in(it, index, stream, vertices, splats, history, obs),
    )
}

/// Traces light sub-path `index`, appending its stored vertices and camera splats (and,
/// for observers that record paths, every vertex to `history`).
#[inline(always)]
fn trace_light_path_in<'s, O: Observer>(
    it: &Iteration<'s>,
    index: u32,
    stream: u64,
    vertices: &mut Vec<LightVertex<'s>>,
    mut splats: Option<&mut Vec<Splat>>,
    history: &mut Vec<PathVertex>,
    obs: &O,
) {
    let scene = it.scene;
    let settings = it.settings;
    let f = &it.factors;
    let mut rng = Rng::new(settings.seed ^ stream, it.iteration as u64, index as u64);

    // Start on a light [tech. rep. (31)-(33), (48)-(50)].
    let (light_id, pick) = scene.pick_light(rng.next_f32());
    let light = &scene.lights[light_id as usize];
    if O::COUNT_EVENTS {
        obs.event(Event::LightPath);
    }
    let u_dir = rng.next_vec2();
    let u_pos = rng.next_vec2();
    let e = light.emit(&scene.sphere, u_dir, u_pos);
    let emission_pdf_w = e.emission_pdf_w * pick;
    let direct_pdf = e.direct_pdf_a * pick;
    if !(emission_pdf_w > 0.0) {
        return;
    }
    let mut walk = Walk {
        origin: e.position,
        // The emitter's normal, so that the first ray leaves its surface (without the
        // offset, rounding makes rays from tilted emitters hit their own triangle).
        origin_normal: light_normal(light),
        dir: e.dir,
        throughput: e.energy * (1.0 / emission_pdf_w),
        length: 1,
        mis: SubPathMis::light_start(
            f,
            direct_pdf,
            emission_pdf_w,
            e.cos_at_light,
            light.is_delta(),
            light.is_finite(),
        ),
        finite_start: light.is_finite(),
        specular_path: true,
    };
    if O::RECORD_PATHS {
        history.push(PathVertex {
            kind: VertexKind::Light { light: light_id },
            position: e.position,
            normal: light_normal(light),
            dir: e.dir,
            delta: false,
            in_dir: Vec3::ZERO,
            in_dist: 0.0,
        });
    }

    loop {
        let ray = if walk.origin_normal == Vec3::ZERO {
            // Point, spot and infinite lights: no surface to leave.
            crate::geometry::Ray::new(walk.origin, walk.dir)
        } else {
            Scene::spawn_ray(walk.origin, walk.origin_normal, walk.dir)
        };
        if O::COUNT_EVENTS {
            obs.event(Event::ClosestRay);
        }
        let Some(hit) = scene.intersect(&ray) else {
            break;
        };
        let m = hit.material as usize;
        let (material, terms) = (&scene.materials[m], &it.material_terms[m]);
        let Some(bsdf) = Bsdf::at_with(
            material,
            terms,
            ray.dir,
            &hit.shading(),
            Transport::Importance,
        ) else {
            break;
        };
        walk.mis.arrive(
            f,
            hit.t,
            bsdf.cos_theta_fix(),
            walk.length > 1 || walk.finite_start,
        );
        let position = hit.point.position;
        if O::RECORD_PATHS {
            history.push(surface_vertex(&hit, ray.dir));
        }
        // Light arriving at the back of a wall: it scatters nowhere and connects to nothing
        // (a third of smallvcm-0's and two thirds of smallvcm-3's vertices: the outside
        // of the box), and merged it would only leak through the wall.
        if bsdf.is_opaque_back() {
            break;
        }

        if !bsdf.is_delta() {
            if it.techniques.stores_light_vertices() {
                if O::COUNT_EVENTS {
                    obs.event(Event::StoredVertex);
                }
                vertices.push(LightVertex {
                    position,
                    throughput: walk.throughput,
                    length: walk.length,
                    bsdf,
                    mis: walk.mis,
                    path: index,
                });
            }
            if let (true, Some(splats)) = (
                it.techniques.light_to_camera && walk.length + 1 >= settings.min_path_length,
                splats.as_deref_mut(),
            ) {
                if let Some((splat, weight)) = connect_to_camera(obs, it, &walk, position, &bsdf) {
                    splats.push(splat);
                    let camera = [camera_vertex(&scene.camera, position)];
                    obs.contribution(&Contribution {
                        technique: Technique::LightToCamera,
                        s: walk.length + 1,
                        t: 1,
                        pixel: splat.0,
                        weight,
                        value: splat.1,
                        light_path: history,
                        camera_path: if O::RECORD_PATHS { &camera } else { &[] },
                    });
                }
            }
        }
        if walk.length + 2 > settings.max_path_length {
            break;
        }
        let (ok, delta) = scatter(f, &bsdf, position, &mut walk, &mut rng, false);
        if O::RECORD_PATHS {
            if let Some(v) = history.last_mut() {
                v.delta = delta;
            }
        }
        if !ok {
            break;
        }
    }
}

/// The recorded form of a surface hit.
#[inline(always)]
fn surface_vertex(hit: &crate::scene::Intersection, in_dir: Vec3) -> PathVertex {
    PathVertex {
        kind: match hit.light {
            Some(light) => VertexKind::Light { light },
            None => VertexKind::Surface {
                material: hit.material,
            },
        },
        position: hit.point.position,
        normal: hit.point.normal,
        dir: Vec3::ZERO,
        delta: false,
        in_dir,
        in_dist: hit.t,
    }
}

/// The recorded camera vertex z_0 for a connection from `p`.
fn camera_vertex(camera: &Camera, p: Vec3) -> PathVertex {
    let position = match camera.projection {
        crate::camera::Projection::Perspective => camera.position,
        crate::camera::Projection::Orthographic => {
            p - camera.forward * (p - camera.position).dot(camera.forward)
        }
    };
    PathVertex {
        kind: VertexKind::Camera,
        position,
        normal: camera.forward,
        dir: camera.forward,
        delta: false,
        in_dir: Vec3::ZERO,
        in_dist: 0.0,
    }
}

/// Normal of an area light (zero for lights without a surface).
fn light_normal(light: &crate::light::Light) -> Vec3 {
    match light {
        crate::light::Light::Area { frame, .. } => frame.z,
        _ => Vec3::ZERO,
    }
}

/// Light vertex to camera (t = 1) [tech. rep. (46), (47)]. Returns the splat and its
/// weight.
#[inline(always)]
fn connect_to_camera<O: Observer>(
    obs: &O,
    it: &Iteration,
    walk: &Walk,
    position: Vec3,
    bsdf: &Bsdf,
) -> Option<(Splat, f32)> {
    let scene = it.scene;
    let camera: &Camera = &scene.camera;
    let proj = camera.project(position)?;
    let e = bsdf.evaluate(proj.dir_to_camera)?;
    // The reverse walk's roulette is the BSDF's seen from the generated direction.
    let light_rev_w = e.pdf_rev_w * e.continuation_rev;
    // Density of the camera sampling this point, per unit area [tech. rep. (31)].
    let camera_pdf_a = camera.image_to_surface(&proj, e.cos_gen);
    let w = if it.techniques.weighted() {
        // The radius a camera sub-path seeing this vertex directly would use [tech. rep. 6.1].
        let f = match it.settings.radius_mode {
            RadiusMode::Global => it.factors,
            RadiusMode::Pixel => {
                it.factors_for(it.pixel_radius(it.footprint(-proj.dir_to_camera, proj.distance)))
            }
        };
        mis::light_to_camera_weight(&f, &walk.mis, camera_pdf_a, light_rev_w)
    } else {
        1.0
    };
    // Dividing by the surface-to-image factor turns the area pdf into the image-plane
    // measure of the pixel integral; n_light samples take part.
    let contrib = walk.throughput * e.f * (w * camera_pdf_a * it.factors.inv_n_light);
    if contrib == Rgb::ZERO {
        return None;
    }
    if counted_occluded(
        obs,
        scene,
        position,
        bsdf.normal(),
        proj.dir_to_camera,
        proj.distance,
    ) {
        return None;
    }
    Some(((camera.pixel_index(proj.raster) as u32, contrib), w))
}

/// Samples the next direction, applies Russian roulette and advances the MIS quantities
/// [tech. rep. (34)-(36), (53)-(55)]. With `delta_only` the walk continues only through
/// the specular lobes (progressive photon mapping). Returns whether the walk goes on, and
/// whether it scattered through a delta lobe.
#[inline(always)]
fn scatter(
    f: &MisFactors,
    bsdf: &Bsdf,
    position: Vec3,
    walk: &mut Walk,
    rng: &mut Rng,
    delta_only: bool,
) -> (bool, bool) {
    let mut rnd = rng.next_vec3();
    let mut selection = 1.0;
    if delta_only {
        // Delta lobes come last in the selection order: map rnd.z into their range.
        let pd = bsdf.delta_probability();
        if pd <= 0.0 {
            return (false, false);
        }
        rnd.z = (1.0 - pd) + rnd.z * pd;
        selection = pd;
    }
    // Russian roulette before sampling (its probability does not depend on the sampled
    // direction), so that a walk that stops draws no direction. The random numbers are
    // drawn in the same order either way: the same paths as sampling first.
    let cont = bsdf.continuation_prob();
    if rng.next_f32() > cont {
        return (false, false);
    }
    let Some(s) = bsdf.sample(rnd) else {
        return (false, false);
    };
    // Divided by the selection only where there is one (a division costs a dozen cycles
    // on the walk's critical path; by 1 it is exact, so this is the same arithmetic).
    let (pdf_fwd_w, pdf_rev_w) = if delta_only {
        (s.pdf_fwd_w / selection, s.pdf_rev_w / selection)
    } else {
        (s.pdf_fwd_w, s.pdf_rev_w)
    };
    let pdf_fwd_w = pdf_fwd_w * cont;
    let pdf_rev_w = pdf_rev_w * s.continuation_rev;
    let inv_pdf_fwd_w = 1.0 / pdf_fwd_w; // the one division of the step
    if s.lobe.is_delta() {
        walk.mis.scatter_specular(f, s.cos_gen);
    } else {
        walk.mis.scatter(f, s.cos_gen, inv_pdf_fwd_w, pdf_rev_w);
        walk.specular_path = false;
    }
    walk.throughput *= s.f * (s.cos_gen * inv_pdf_fwd_w);
    walk.origin = position;
    walk.origin_normal = bsdf.normal();
    walk.dir = s.dir;
    walk.length += 1;
    (true, s.lobe.is_delta())
}

/// [`trace_camera_path_in`] in the copy for the selected instruction set ([`crate::platform::isa`]).
pub fn trace_camera_path<'s, O: Observer>(
    it: &Iteration<'s>,
    connect_to: &[LightVertex],
    light: Option<&LightPass>,
    merge_source: Option<MergeSource<'_, 's>>,
    index: u32,
    queue: Option<&mut Vec<PendingMerge<'s>>>,
    obs: &O,
) -> Rgb {
    crate::platform::isa::dispatch(
        #[inline(always)]
        || trace_camera_path_in(it, connect_to, light, merge_source, index, queue, obs),
    )
}

/// Stage 2: the camera sub-path of pixel `index` and everything joined to it.
/// `connect_to` holds the vertices of the light sub-path assigned to this pixel; `light`
/// (when given) the light pass, for recorded paths; `merge` where merging finds light
/// vertices.
///
/// With `queue`, the camera vertices' range searches are appended to it for
/// [`run_merges`] instead of run at once (observers that record paths ignore the queue).
#[inline(always)]
fn trace_camera_path_in<'s, O: Observer>(
    it: &Iteration<'s>,
    connect_to: &[LightVertex],
    light: Option<&LightPass>,
    merge_source: Option<MergeSource<'_, 's>>,
    index: u32,
    mut queue: Option<&mut Vec<PendingMerge<'s>>>,
    obs: &O,
) -> Rgb {
    let scene = it.scene;
    let settings = it.settings;
    // The weight constants: the global radius's, or (per-pixel radius) this sub-path's,
    // fixed at its first non-specular vertex [tech. rep. 6.1].
    let mut factors = it.factors;
    let mut radius = it.radius;
    let mut radius_fixed = settings.radius_mode == RadiusMode::Global;
    let mut cone_distance = 0.0f32;
    let f = &mut factors;
    let t = &it.techniques;
    let cam = &scene.camera;
    let mut rng = Rng::new(
        settings.seed ^ streams::CAMERA,
        it.iteration as u64,
        index as u64,
    );
    let (x, y) = (index % cam.width, index / cam.width);
    let raster = Vec2::new(x as f32, y as f32) + rng.next_vec2();
    let primary = cam.generate_ray(raster);
    let mut walk = Walk {
        origin: primary.origin,
        origin_normal: Vec3::ZERO,
        dir: primary.dir,
        throughput: Rgb::ONE,
        length: 1,
        mis: SubPathMis::camera_start(f, cam.pdf_w(primary.dir)), // [tech. rep. (31)]
        finite_start: cam.is_finite(),
        specular_path: true,
    };
    let mut color = Rgb::ZERO;
    let ppm = t.merging == Merging::FirstNonSpecularUnweighted;
    if O::COUNT_EVENTS {
        obs.event(Event::CameraPath);
    }
    // z_0 .. z_{t-1}, recorded for observers that want whole paths.
    let mut history: Vec<PathVertex> = Vec::new();
    if O::RECORD_PATHS {
        history.push(PathVertex {
            kind: VertexKind::Camera,
            position: primary.origin,
            normal: cam.forward,
            dir: cam.forward,
            delta: false,
            in_dir: Vec3::ZERO,
            in_dist: 0.0,
        });
    }
    // Reports one contribution to the observer.
    let report = |technique,
                  s,
                  t,
                  weight,
                  value: Rgb,
                  light_path: &[PathVertex],
                  camera_path: &[PathVertex]| {
        if value != Rgb::ZERO {
            obs.contribution(&Contribution {
                technique,
                s,
                t,
                pixel: index,
                weight,
                value,
                light_path,
                camera_path,
            });
        }
    };

    loop {
        let ray = if walk.length == 1 {
            primary
        } else {
            Scene::spawn_ray(walk.origin, walk.origin_normal, walk.dir)
        };
        if O::COUNT_EVENTS {
            obs.event(Event::ClosestRay);
        }
        let Some(hit) = scene.intersect(&ray) else {
            // The environment light: s = 0 in solid-angle measure [tech. rep. 5.1].
            if let Some(bg) = scene.background {
                if walk.length >= settings.min_path_length && t.emitter_hit != EmitterHit::Off {
                    let (w, c) = emitter_contribution(it, f, &walk, bg, ray.dir);
                    let value = walk.throughput * c;
                    color += value;
                    if O::RECORD_PATHS {
                        history.push(PathVertex {
                            kind: VertexKind::Light { light: bg },
                            position: Vec3::ZERO,
                            normal: Vec3::ZERO,
                            dir: -ray.dir,
                            delta: false,
                            in_dir: ray.dir,
                            in_dist: f32::INFINITY,
                        });
                    }
                    report(
                        Technique::EmitterHit,
                        0,
                        walk.length + 1,
                        w,
                        value,
                        &[],
                        &history,
                    );
                }
            }
            break;
        };
        let m = hit.material as usize;
        let (material, terms) = (&scene.materials[m], &it.material_terms[m]);
        let Some(bsdf) = Bsdf::at_with(
            material,
            terms,
            ray.dir,
            &hit.shading(),
            Transport::Radiance,
        ) else {
            break;
        };
        walk.mis.arrive(
            f,
            hit.t,
            bsdf.cos_theta_fix(),
            walk.length > 1 || walk.finite_start,
        );
        let position = hit.point.position;
        cone_distance += hit.t;
        if !radius_fixed && !bsdf.is_delta() {
            radius = it.pixel_radius(it.footprint(primary.dir, cone_distance));
            *f = it.factors_for(radius);
            radius_fixed = true;
        }
        if O::RECORD_PATHS {
            history.push(surface_vertex(&hit, ray.dir));
        }

        // s = 0: the camera sub-path hit an emitter.
        if let Some(light_id) = hit.light {
            if walk.length >= settings.min_path_length && t.emitter_hit != EmitterHit::Off {
                let (w, c) = emitter_contribution(it, f, &walk, light_id, ray.dir);
                let value = walk.throughput * c;
                color += value;
                report(
                    Technique::EmitterHit,
                    0,
                    walk.length + 1,
                    w,
                    value,
                    &[],
                    &history,
                );
            }
        }
        if walk.length >= settings.max_path_length {
            break;
        }

        if !bsdf.is_delta() {
            // s = 1: next event estimation.
            if t.next_event && walk.length + 1 >= settings.min_path_length {
                if let Some((w, c, y0)) = next_event(obs, it, f, &walk, position, &bsdf, &mut rng) {
                    let value = walk.throughput * c;
                    color += value;
                    report(
                        Technique::NextEvent,
                        1,
                        walk.length + 1,
                        w,
                        value,
                        &[y0],
                        &history,
                    );
                }
            }
            // s > 1, t > 1: connect to the vertices of this pixel's light sub-path.
            if t.connection {
                for lv in connect_to {
                    let total = lv.length + 1 + walk.length;
                    if total < settings.min_path_length {
                        continue;
                    }
                    if total > settings.max_path_length {
                        break;
                    }
                    if let Some((w, c)) = connect(obs, it, f, &walk, position, &bsdf, lv) {
                        let value = walk.throughput * lv.throughput * c;
                        color += value;
                        report(
                            Technique::Connection,
                            lv.length + 1,
                            walk.length + 1,
                            w,
                            value,
                            light.map_or(&[][..], |l| l.history(lv)),
                            &history,
                        );
                    }
                }
            }
            // Vertex merging with every stored light vertex within the radius: queued
            // (see [`run_merges`]) unless paths are recorded.
            if let Some(source) = merge_source {
                let pending = PendingMerge {
                    position,
                    bsdf,
                    throughput: walk.throughput,
                    length: walk.length,
                    mis: walk.mis,
                    radius,
                    factors: *f,
                    pixel: index,
                };
                match queue.as_deref_mut() {
                    Some(q) if !O::RECORD_PATHS => q.push(pending),
                    _ => {
                        let mut search = source.plan(position, radius);
                        color += pending.run(it, source, &mut search, &history, obs);
                    }
                }
            }
        }
        let (ok, delta) = scatter(
            f,
            &bsdf,
            position,
            &mut walk,
            &mut rng,
            ppm && !bsdf.is_delta(),
        );
        if O::RECORD_PATHS {
            if let Some(v) = history.last_mut() {
                v.delta = delta;
            }
        }
        if !ok {
            break;
        }
    }
    color
}

/// A camera vertex's range search and merges, kept until they run.
pub struct PendingMerge<'s> {
    position: Vec3,
    bsdf: Bsdf<'s>,
    /// The camera sub-path's throughput up to the vertex.
    throughput: Rgb,
    /// The camera sub-path's length up to the vertex.
    length: u32,
    mis: SubPathMis,
    radius: f32,
    /// The camera sub-path's weight constants (its radius's).
    factors: MisFactors,
    /// The pixel the contribution belongs to.
    pixel: u32,
}

/// How far ahead [`run_merges`] prefetches for the queued range searches: the bucket-table
/// entries this many searches ahead, ...
const TABLE_AHEAD: usize = 12;
/// ... the positions this many ahead (reading the table entries loaded by then), ...
const POINTS_AHEAD: usize = 8;
/// ... and the records within the radius this many ahead (reading the positions).
const RECORDS_AHEAD: usize = 4;

/// [`run_merges_in`] in the copy for the selected instruction set ([`crate::platform::isa`]).
pub fn run_merges<O: Observer>(
    it: &Iteration,
    source: MergeSource,
    queue: &[PendingMerge],
    first: u32,
    pixels: &mut [Rgb],
    obs: &O,
) {
    crate::platform::isa::dispatch(
        #[inline(always)]
        || run_merges_in(it, source, queue, first, pixels, obs),
    )
}

/// Runs the queued merges in order, adding each contribution to `pixels[pixel - first]`.
/// The range search is memory-bound (a cache miss costs hundreds of cycles on the
/// machines we measure), so the searches are software-pipelined: while search i runs,
/// the records of search i + [`RECORDS_AHEAD`], the positions of search i +
/// [`POINTS_AHEAD`] and the bucket-table entries of search i + [`TABLE_AHEAD`] are
/// loading, each stage reading only what the previous one brought in.
#[inline(always)]
fn run_merges_in<O: Observer>(
    it: &Iteration,
    source: MergeSource,
    queue: &[PendingMerge],
    first: u32,
    pixels: &mut [Rgb],
    obs: &O,
) {
    /// The searches in flight, by queue index modulo the size (a power of two).
    const RING: usize = (TABLE_AHEAD + 1).next_power_of_two();
    let mut ring = [Search::default(); RING];
    let n = queue.len();
    for i in 0..n + TABLE_AHEAD {
        if let Some(q) = queue.get(i) {
            source.plan_into(q.position, q.radius, &mut ring[i % RING]);
        }
        if let Some(j) = (i + POINTS_AHEAD)
            .checked_sub(TABLE_AHEAD)
            .filter(|&j| j < n)
        {
            source.resolve(&mut ring[j % RING]);
        }
        if let Some(k) = (i + RECORDS_AHEAD)
            .checked_sub(TABLE_AHEAD)
            .filter(|&k| k < n)
        {
            source.prefetch_hits(&mut ring[k % RING]);
        }
        if let Some(l) = i.checked_sub(TABLE_AHEAD).filter(|&l| l < n) {
            let q = &queue[l];
            pixels[(q.pixel - first) as usize] += q.run(it, source, &mut ring[l % RING], &[], obs);
        }
    }
}

impl PendingMerge<'_> {
    /// Merges with every stored light vertex within the radius [tech. rep. (38), (39)];
    /// returns the weighted contribution to pixel `index`. `history` is the camera
    /// sub-path up to the vertex (for observers that record paths).
    #[inline(always)]
    fn run<O: Observer>(
        &self,
        it: &Iteration,
        source: MergeSource,
        search: &mut Search,
        history: &[PathVertex],
        obs: &O,
    ) -> Rgb {
        let f = &self.factors;
        let index = self.pixel;
        let report = |s: u32, w: f32, c: Rgb, light_path: &[PathVertex]| {
            let value = self.throughput * c * f.vm_normalization;
            if value != Rgb::ZERO {
                obs.contribution(&Contribution {
                    technique: Technique::Merge,
                    s,
                    t: self.length + 1,
                    pixel: index,
                    weight: w,
                    value,
                    light_path,
                    camera_path: history,
                });
            }
        };
        let mut sum = Rgb::ZERO;
        match source {
            MergeSource::Full(grid, pass) => {
                let mut accepted = 0u32;
                let examined = grid.finish(search, |lv| {
                    accepted += 1;
                    if let Some((w, c)) = merge(it, f, self.length, &self.mis, &self.bsdf, lv) {
                        sum += c;
                        let recorded = if O::RECORD_PATHS {
                            pass.history(pass.vertex(lv.vertex))
                        } else {
                            &[]
                        };
                        report(lv.length + 1, w, c, recorded);
                    }
                });
                if O::COUNT_EVENTS {
                    obs.event(Event::MergeCandidates(examined as u32));
                    obs.event(Event::MergeAccepted(accepted));
                }
            }
            MergeSource::Compact(grid) => {
                grid.finish(search, |lv| {
                    if let Some((w, c)) = merge(it, f, self.length, &self.mis, &self.bsdf, lv) {
                        sum += c;
                        report(lv.length() + 1, w, c, &[]);
                    }
                });
            }
        }
        self.throughput * sum * f.vm_normalization
    }
}

/// Weight and (weighted) emission received by a camera sub-path travelling along `dir`
/// that hit light `light_id` [tech. rep. (42), (43)].
#[inline(always)]
fn emitter_contribution(
    it: &Iteration,
    f: &MisFactors,
    walk: &Walk,
    light_id: u32,
    dir: Vec3,
) -> (f32, Rgb) {
    let scene = it.scene;
    let Some(r) = scene.lights[light_id as usize].radiance(&scene.sphere, dir) else {
        return (0.0, Rgb::ZERO);
    };
    let w = match it.techniques.emitter_hit {
        EmitterHit::Off => 0.0,
        EmitterHit::SpecularPathsOnly => {
            if walk.specular_path {
                1.0
            } else {
                0.0
            }
        }
        EmitterHit::Weighted => {
            if walk.length == 1 {
                1.0 // directly visible: no other technique samples it
            } else {
                let pick = scene.light_pick_prob(light_id);
                mis::emitter_hit_weight(
                    f,
                    &walk.mis,
                    r.direct_pdf_a * pick,
                    r.emission_pdf_w * pick,
                )
            }
        }
    };
    (w, r.radiance * w)
}

/// s = 1: next event estimation [tech. rep. (44), (45)]. Returns the weight, the weighted
/// contribution without the camera throughput, and the light vertex y_0.
#[inline(always)]
fn next_event<O: Observer>(
    obs: &O,
    it: &Iteration,
    f: &MisFactors,
    walk: &Walk,
    position: Vec3,
    bsdf: &Bsdf,
    rng: &mut Rng,
) -> Option<(f32, Rgb, PathVertex)> {
    let scene = it.scene;
    let (light_id, pick) = scene.pick_light(rng.next_f32());
    let light = &scene.lights[light_id as usize];
    let u = rng.next_vec2();
    let ill = light.illuminate(&scene.sphere, position, u)?;
    let e = bsdf.evaluate(ill.dir_to_light)?;
    let cont = bsdf.continuation_prob();
    // A delta light can never be hit by BSDF sampling.
    let bsdf_fwd_w = if light.is_delta() {
        0.0
    } else {
        e.pdf_fwd_w * cont
    };
    let bsdf_rev_w = e.pdf_rev_w * e.continuation_rev;
    let inv_direct_pdf_w = 1.0 / (ill.direct_pdf_w * pick); // for the weight and the estimate
    let w = mis::next_event_weight(
        f,
        &walk.mis,
        bsdf_fwd_w,
        bsdf_rev_w,
        inv_direct_pdf_w,
        ill.emission_pdf_w * pick,
        ill.cos_at_light,
        e.cos_gen,
    );
    let contrib = ill.radiance * e.f * (w * e.cos_gen * inv_direct_pdf_w);
    if contrib == Rgb::ZERO
        || counted_occluded(
            obs,
            scene,
            position,
            bsdf.normal(),
            ill.dir_to_light,
            ill.distance,
        )
    {
        return None;
    }
    let y0 = PathVertex {
        kind: VertexKind::Light { light: light_id },
        position: if ill.distance.is_finite() {
            position + ill.dir_to_light * ill.distance
        } else {
            Vec3::ZERO
        },
        normal: light_normal(light),
        dir: -ill.dir_to_light,
        delta: false,
        in_dir: Vec3::ZERO,
        in_dist: 0.0,
    };
    Some((w, contrib, y0))
}

/// s > 1, t > 1: connects camera vertex `position` to light vertex `lv`
/// [tech. rep. (40), (41)]. Returns the weight and the weighted contribution without the
/// two throughputs.
#[inline(always)]
fn connect<O: Observer>(
    obs: &O,
    it: &Iteration,
    f: &MisFactors,
    walk: &Walk,
    position: Vec3,
    bsdf: &Bsdf,
    lv: &LightVertex,
) -> Option<(f32, Rgb)> {
    let to_light = lv.position - position;
    let dist2 = to_light.length_squared();
    let dist = dist2.sqrt();
    if !(dist > 0.0) {
        return None;
    }
    // One division for the direction and the three conversions by dist^2.
    let inv_dist = 1.0 / dist;
    let dir = to_light * inv_dist;
    let inv_dist2 = inv_dist * inv_dist;
    let ce = bsdf.evaluate(dir)?;
    let le = lv.bsdf.evaluate(-dir)?;
    let camera_cont = bsdf.continuation_prob();
    let light_cont = lv.bsdf.continuation_prob();
    // pdf_w_to_a [tech. rep. (4)] with the reciprocal of dist^2.
    let camera_fwd_a = ce.pdf_fwd_w * camera_cont * le.cos_gen.abs() * inv_dist2;
    let light_fwd_a = le.pdf_fwd_w * light_cont * ce.cos_gen.abs() * inv_dist2;
    let w = mis::connection_weight(
        f,
        &lv.mis,
        &walk.mis,
        camera_fwd_a,
        light_fwd_a,
        le.pdf_rev_w * le.continuation_rev,
        ce.pdf_rev_w * ce.continuation_rev,
    );
    let g = le.cos_gen * ce.cos_gen * inv_dist2;
    let contrib = ce.f * le.f * (w * g);
    if contrib == Rgb::ZERO || counted_occluded(obs, it.scene, position, bsdf.normal(), dir, dist) {
        return None;
    }
    Some((w, contrib))
}

/// A stored light vertex as merging sees it.
pub trait MergeVertex {
    fn throughput(&self) -> Rgb;
    /// Segments from the light.
    fn length(&self) -> u32;
    /// Unit direction towards the previous light vertex.
    fn dir_fix(&self) -> Vec3;
    fn mis(&self) -> SubPathMis;
    /// Russian-roulette probability of the light walk continuing from here (a compact
    /// vertex, which has no BSDF, takes the camera vertex's).
    fn continuation(&self, camera_continuation: f32) -> f32;
}

/// What merging needs of a light vertex of this iteration, at full precision, stored
/// sorted by grid cell (48 bytes instead of the vertex's BSDF-carrying 152).
#[derive(Clone, Copy, Debug)]
pub struct MergeRecord {
    throughput: Rgb,
    dir_fix: Vec3,
    mis: SubPathMis,
    length: u32,
    continuation: f32,
    /// Index of the full vertex (for recorded paths).
    vertex: u32,
}

impl MergeRecord {
    fn new(v: &LightVertex, vertex: u32) -> MergeRecord {
        MergeRecord {
            throughput: v.throughput,
            dir_fix: v.bsdf.world_dir_fix(),
            mis: v.mis,
            length: v.length,
            continuation: v.bsdf.continuation_prob(),
            vertex,
        }
    }
}

impl MergeVertex for MergeRecord {
    #[inline]
    fn throughput(&self) -> Rgb {
        self.throughput
    }
    #[inline]
    fn length(&self) -> u32 {
        self.length
    }
    #[inline]
    fn dir_fix(&self) -> Vec3 {
        self.dir_fix
    }
    #[inline]
    fn mis(&self) -> SubPathMis {
        self.mis
    }
    #[inline]
    fn continuation(&self, _: f32) -> f32 {
        self.continuation
    }
}

impl MergeVertex for CompactVertex {
    #[inline]
    fn throughput(&self) -> Rgb {
        CompactVertex::throughput(self)
    }
    #[inline]
    fn length(&self) -> u32 {
        CompactVertex::length(self)
    }
    #[inline]
    fn dir_fix(&self) -> Vec3 {
        CompactVertex::dir_fix(self)
    }
    #[inline]
    fn mis(&self) -> SubPathMis {
        CompactVertex::mis(self)
    }
    #[inline]
    fn continuation(&self, camera_continuation: f32) -> f32 {
        camera_continuation
    }
}

/// Merges camera vertex (with `bsdf`) with light vertex `lv` [tech. rep. (38), (39)].
/// Returns the weight and the weighted contribution without the camera throughput and
/// the normalisation.
#[inline(always)]
fn merge(
    it: &Iteration,
    f: &MisFactors,
    camera_length: u32,
    camera_mis: &SubPathMis,
    bsdf: &Bsdf,
    lv: &impl MergeVertex,
) -> Option<(f32, Rgb)> {
    let total = camera_length + lv.length();
    if total > it.settings.max_path_length || total < it.settings.min_path_length {
        return None;
    }
    let e = bsdf.evaluate(lv.dir_fix())?;
    let w = if it.techniques.weighted() {
        let cont = bsdf.continuation_prob();
        let camera_fwd_w = e.pdf_fwd_w * cont;
        // The reverse continuation comes from the light vertex: it would govern the light
        // walk had it continued.
        let camera_rev_w = e.pdf_rev_w * lv.continuation(cont);
        mis::merge_weight(f, &lv.mis(), camera_mis, camera_fwd_w, camera_rev_w)
    } else {
        1.0
    };
    Some((w, e.f * lv.throughput() * w))
}

/// [`Scene::occluded`], counted for observers that count events.
#[inline(always)]
fn counted_occluded<O: Observer>(
    obs: &O,
    scene: &Scene,
    p: Vec3,
    n: Vec3,
    dir: Vec3,
    distance: f32,
) -> bool {
    if O::COUNT_EVENTS {
        obs.event(Event::ShadowRay);
    }
    scene.occluded(p, n, dir, distance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Projection;
    use crate::scene::CameraSettings;

    /// The light pass of `it` on a pool of `threads` threads.
    fn pass_on<'s>(it: &Iteration<'s>, threads: usize) -> LightPass<'s> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| trace_light_paths(it, &NoObserver))
    }

    /// Bits of what a vertex holds that the camera pass reads.
    fn key(v: &LightVertex) -> [u32; 8] {
        [
            v.position.x.to_bits(),
            v.position.y.to_bits(),
            v.position.z.to_bits(),
            v.throughput.x.to_bits(),
            v.throughput.y.to_bits(),
            v.throughput.z.to_bits(),
            v.length,
            v.path,
        ]
    }

    #[test]
    fn light_pass_is_the_same_whatever_threads_wrote_it() {
        // 40 x 40 pixels: 1600 light sub-paths in 7 chunks, spread over the threads' stores
        // in whatever order they ran; every lookup must give what one thread wrote.
        let cam = CameraSettings {
            width: 40,
            height: 40,
            projection: Projection::Perspective,
        };
        let scene = crate::scene::cornell::build("smallvcm-2", cam).unwrap();
        let settings = Settings::default();
        let it = Iteration::new(&scene, Algorithm::Vcm, &settings, 0).unwrap();
        let one = pass_on(&it, 1);
        let total: usize = one.vertices().count();
        assert!(
            total > 1600,
            "too few stored vertices ({total}) to test anything"
        );
        for threads in [2, 3, 5] {
            let many = pass_on(&it, threads);
            assert_eq!(many.stores.len(), threads);
            for p in 0..it.n_light as usize {
                let (a, b) = (one.path(p), many.path(p));
                assert_eq!(a.len(), b.len(), "path {p}, {threads} threads");
                for (x, y) in a.iter().zip(b) {
                    assert_eq!(key(x), key(y), "path {p}, {threads} threads");
                    assert_eq!(y.path as usize, p);
                }
            }
            let order: Vec<[u32; 8]> = many.vertices().map(key).collect();
            assert_eq!(order, one.vertices().map(key).collect::<Vec<_>>());
            for (g, k) in order.iter().enumerate() {
                assert_eq!(key(many.vertex(g as u32)), *k, "vertex {g}");
            }
            for (ca, cb) in one.chunks.iter().zip(&many.chunks) {
                assert_eq!(
                    one.chunk_vertices(ca).iter().map(key).collect::<Vec<_>>(),
                    many.chunk_vertices(cb).iter().map(key).collect::<Vec<_>>()
                );
                let splat_bits = |s: &[Splat]| -> Vec<(u32, [u32; 3])> {
                    s.iter()
                        .map(|(p, v)| (*p, [v.x, v.y, v.z].map(f32::to_bits)))
                        .collect()
                };
                assert_eq!(
                    splat_bits(one.chunk_splats(ca)),
                    splat_bits(many.chunk_splats(cb))
                );
            }
        }
    }
}
