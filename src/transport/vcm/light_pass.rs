//! Stage 1 of an iteration [tech. rep. 2.3]: the light sub-paths. Each is traced from a
//! light, its non-specular vertices connected to the camera (t = 1, splats added to the
//! image after the camera pass) and stored (for the camera sub-paths' connections and,
//! through the grid built over them, merging).
//!
//! The paths are traced in chunks of [`LIGHT_CHUNK`] by parallel tasks into per-thread
//! stores, and found again by chunk in path order: the output does not depend on which
//! thread traced what.

use rayon::prelude::*;

use crate::accel::hash_grid::GridPoint;
use crate::bsdf::Transport;
use crate::camera::Camera;
use crate::light::LightSampleContext;
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec2, Vec3};
use crate::platform::memory::reserve_huge;
use crate::scene::Scene;
use crate::transport::mis::{self, SubPathMis};
use crate::transport::observer::{
    Contribution, Event, Observer, PathVertex, Technique, VertexKind,
};
use crate::transport::scatter::{
    medium_code, medium_towards, surface_sides, MediumScatter, Scatter, SideMedia, NO_MEDIUM,
};
use crate::transport::segment::{self, Arrival};
use crate::transport::streams;

use super::walk::{
    camera_vertex, counted_occluded, medium_vertex, scatter, surface_bsdf, surface_vertex, Walk,
};
use super::Iteration;

/// A stored light sub-path vertex (not the vertex on the light itself).
#[derive(Clone, Copy, Debug)]
pub struct LightVertex<'s> {
    pub position: Vec3,
    /// Path throughput divided by the path pdf, up to and including this vertex.
    pub throughput: Rgb,
    /// Number of segments from the light to this vertex (also its index in the recorded
    /// sub-path, y_0 on the light being 0).
    pub length: u32,
    pub bsdf: Scatter<'s>,
    pub mis: SubPathMis,
    /// Index of the light sub-path this vertex belongs to.
    pub path: u32,
    /// The media on its two sides (scenes with media).
    pub sides: SideMedia,
}

/// Contribution of one light-to-camera connection (t = 1), to be added to the pixels
/// whose reconstruction-filter support contains its raster position, each times the
/// filter's weight there ([`crate::filter::ImageFilter::for_each_pixel`]; the box: the
/// pixel containing it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Splat {
    /// Continuous raster position of the light vertex seen from the camera.
    pub raster: Vec2,
    /// The contribution before the filter's weight.
    pub value: Rgb,
}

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
/// huge pages ([`reserve_huge`]), instead of a few small ones per chunk, which would cost
/// an allocation and a release of fresh pages for every chunk, and a page fault every
/// 4 KB, every iteration. Aligned to 128 bytes (as [`super::ThreadMerger`]): two threads'
/// vectors' lengths, written at every push, must not share a cache line.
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

/// The grid is built from the stored vertices themselves: its build reads them twice (the
/// positions, then everything a [`super::records::MergeRecord`] takes), where a separate copy written by
/// the light pass would cost memory (every page of it faulted in by the first iteration)
/// and the light pass's stores.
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
    pub(super) fn chunk_vertices(&self, c: &LightChunk) -> &[LightVertex<'s>] {
        let start = c.vertex_start as usize;
        &self.stores[c.store as usize].vertices[start..start + c.vertices as usize]
    }

    /// The camera splats of chunk `c`.
    pub(super) fn chunk_splats(&self, c: &LightChunk) -> &[Splat] {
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
    pub(super) fn history(&self, lv: &LightVertex) -> &[PathVertex] {
        let c = &self.chunks[(lv.path / LIGHT_CHUNK) as usize];
        match c.histories.get((lv.path % LIGHT_CHUNK) as usize) {
            Some(h) => &h[..=lv.length as usize],
            None => &[],
        }
    }
}

/// Number of light sub-paths traced by one parallel task (fixed, so the output order does
/// not depend on the thread count).
pub(super) const LIGHT_CHUNK: u32 = 256;

/// Vertices a thread's light store first makes room for, per light sub-path it is likely
/// to trace.
const LIGHT_PATH_ROOM: usize = 4;

/// Stage 1: traces all light sub-paths [tech. rep. 2.3].
pub fn trace_light_paths<'s, O: Observer>(it: &Iteration<'s>, obs: &O) -> LightPass<'s> {
    let mut pass = LightPass::default();
    trace_light_paths_into(it, obs, &mut pass);
    pass
}

/// [`trace_light_paths`] into `pass`, whose buffers are reused.
pub(super) fn trace_light_paths_into<'s, O: Observer>(
    it: &Iteration<'s>,
    obs: &O,
    pass: &mut LightPass<'s>,
) {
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
            // An abandoned iteration traces no further chunks (it is discarded).
            let abandoned = it.control.abandon_requested();
            for (i, end) in (first..).zip(ends.iter_mut()).filter(|_| !abandoned) {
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

/// Traces light sub-path `index`, appending its stored vertices and camera splats (and,
/// for observers that record paths, every vertex to `history`). Runs in the copy for the
/// selected instruction set ([`crate::platform::isa`]).
pub(super) fn trace_light_path<'s, O: Observer>(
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

/// [`trace_light_path`] itself.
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
    let (light_id, pick_emit) = it.lights.emission.sample(rng.next_f32());
    let light = &scene.lights[light_id as usize];
    let sampler = &it.lights.next_event;
    if O::COUNT_EVENTS {
        obs.event(Event::LightPath);
    }
    let u_dir = rng.next_vec2();
    let u_pos = rng.next_vec2();
    let e = light.emit(&scene.sphere, u_dir, u_pos);
    let emission_pdf_w = e.emission_pdf_w * pick_emit;
    // Also rejects NaN.
    if emission_pdf_w.is_nan() || emission_pdf_w <= 0.0 {
        return;
    }
    // p0_connect depends on y1 where the light's own pdf or the light selection does.
    let deferred_start = light.has_receiver_dependent_pdf() || sampler.depends_on_receiver();
    let mut walk = Walk {
        origin: e.position,
        // The emitter's normal, so that the first ray leaves its surface (without the
        // offset, rounding makes rays from tilted emitters hit their own triangle).
        origin_normal: light.surface_normal(e.position),
        dir: e.dir,
        throughput: e.energy * (1.0 / emission_pdf_w),
        length: 1,
        // A receiver-dependent p0_connect is completed at y1 [tech. rep. (56)].
        mis: if deferred_start {
            SubPathMis::light_start_deferred(
                f,
                emission_pdf_w,
                e.cos_at_light,
                light.is_delta(),
                light.is_finite(),
            )
        } else {
            let pick = sampler.pmf(LightSampleContext::NONE, light_id);
            SubPathMis::light_start(
                f,
                e.direct_pdf_a * pick,
                emission_pdf_w,
                e.cos_at_light,
                light.is_delta(),
                light.is_finite(),
            )
        },
        finite_start: light.is_finite(),
        specular_path: true,
        roulette: settings.roulette,
        rr_scale: 1.0,
        medium: None,
        at_medium: false,
    };
    walk.rr_scale = 1.0 / walk.throughput.max_element();
    let media = scene.has_media();
    if media {
        let (p, n) = (walk.origin, walk.origin_normal);
        walk.medium = segment::light_start_medium(scene, light_id, p, n, walk.dir);
    }
    if O::RECORD_PATHS {
        history.push(PathVertex {
            kind: VertexKind::Light { light: light_id },
            position: e.position,
            normal: light.surface_normal(e.position),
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
        // The next vertex: a surface, or (scenes with media) a point of a medium.
        let (position, bsdf, sides) = if media {
            let traced = segment::trace(scene, ray, walk.origin, walk.medium, &mut rng);
            match traced.arrival {
                Arrival::Escaped => break,
                Arrival::Surface(hit) => {
                    let Some(b) = surface_bsdf(it, &hit, ray.dir, Transport::Importance) else {
                        break;
                    };
                    walk.arrive_media(f, &traced, b.cos_theta_fix());
                    let transition = scene.transition(hit.material);
                    let sides =
                        surface_sides(transition, hit.point.normal, b.normal(), walk.medium);
                    if O::RECORD_PATHS {
                        history.push(surface_vertex(&hit, ray.dir, traced.dist));
                    }
                    (hit.point.position, Scatter::Surface(b), sides)
                }
                Arrival::Medium { position, point } => {
                    let Some(m) = traced.medium else { break };
                    let phase = scene.media.media[m as usize].phase();
                    walk.arrive_media(f, &traced, 1.0);
                    if O::RECORD_PATHS {
                        history.push(medium_vertex(position, m, ray.dir, traced.dist));
                    }
                    let sc = MediumScatter::new(&point, phase, ray.dir, m);
                    (position, Scatter::Medium(sc), [medium_code(Some(m)); 2])
                }
            }
        } else {
            let Some(hit) = scene.intersect(&ray) else {
                break;
            };
            let Some(b) = surface_bsdf(it, &hit, ray.dir, Transport::Importance) else {
                break;
            };
            walk.mis.arrive(
                f,
                hit.t,
                b.cos_theta_fix(),
                walk.length > 1 || walk.finite_start,
            );
            if O::RECORD_PATHS {
                history.push(surface_vertex(&hit, ray.dir, hit.t));
            }
            (hit.point.position, Scatter::Surface(b), [NO_MEDIUM; 2])
        };
        if walk.throughput == Rgb::ZERO {
            break; // absorbed on the way (media)
        }
        if deferred_start && walk.length == 1 {
            // p0_connect(y0 | y1): y1 is found [tech. rep. (56)].
            // P_sel(l | y1) p_connect(y0 | y1), as next event estimation from y1 would
            // choose y0.
            let pick = sampler.pmf(LightSampleContext::new(position, bsdf.normal()), light_id);
            let own = if light.has_receiver_dependent_pdf() {
                light.direct_pdf_a(position, walk.origin)
            } else {
                e.direct_pdf_a
            };
            walk.mis.complete_light_start(f, own * pick);
        }
        // Light arriving at the back of a wall: it scatters nowhere and connects to nothing
        // (in a closed room, the many vertices on the outside of its walls), and merged it
        // would only leak through the wall.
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
                    sides,
                });
            }
            if let (true, Some(splats)) = (
                it.techniques.light_to_camera && walk.length + 1 >= settings.min_path_length,
                splats.as_deref_mut(),
            ) {
                // z_0: a point of the thin lens drawn for this connection, if any.
                let cam = &scene.camera;
                let lens_point = cam.lens.map(|l| cam.sample_lens(&l, rng.next_vec2()));
                if let Some((splat, weight)) = connect_to_camera(
                    obs,
                    it,
                    &walk,
                    (position, sides),
                    lens_point,
                    &bsdf,
                    &mut rng,
                ) {
                    splats.push(splat);
                    let mut camera = [camera_vertex(cam, position)];
                    if let Some(z0) = lens_point {
                        camera[0].position = z0;
                    }
                    // One contribution per pixel the splat reaches, as added to the image.
                    cam.filter.for_each_pixel(
                        splat.raster,
                        cam.width,
                        cam.height,
                        0..cam.height,
                        |pixel, filter_weight| {
                            obs.contribution(&Contribution {
                                technique: Technique::LightToCamera,
                                s: walk.length + 1,
                                t: 1,
                                pixel: pixel as u32,
                                weight,
                                value: splat.value * filter_weight,
                                light_path: history,
                                camera_path: if O::RECORD_PATHS { &camera } else { &[] },
                            })
                        },
                    );
                }
            }
        }
        if walk.length + 2 > settings.max_path_length {
            break;
        }
        let (ok, delta) = scatter(f, &bsdf, sides, position, &mut walk, &mut rng, false);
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

/// Light vertex to camera (t = 1) [tech. rep. (46), (47)]: to the pinhole, or to
/// `lens_point` on a thin lens (sampled with the density camera sub-paths use, so that
/// p0_trace / p0_connect = 1 in (46)). Returns the splat and its weight.
#[inline(always)]
fn connect_to_camera<O: Observer>(
    obs: &O,
    it: &Iteration,
    walk: &Walk,
    (position, sides): (Vec3, SideMedia),
    lens_point: Option<Vec3>,
    bsdf: &Scatter,
    rng: &mut Rng,
) -> Option<(Splat, f32)> {
    let scene = it.scene;
    let camera: &Camera = &scene.camera;
    let proj = match (&camera.lens, lens_point) {
        (Some(lens), Some(z0)) => camera.project_through_lens(lens, position, z0)?,
        _ => camera.project(position)?,
    };
    let e = bsdf.evaluate(proj.dir_to_camera)?;
    // The reverse walk's roulette is the BSDF's seen from the generated direction.
    let light_rev_w = e.pdf_rev_w * e.continuation_rev;
    // Density of the camera sampling this point, per unit area [tech. rep. (31)].
    let camera_pdf_a = camera.image_to_surface(&proj, e.cos_gen);
    // Through media: the transmittance, and the camera walk's distance pdf of reaching
    // this vertex in the weight.
    let (tr, camera_dist_pdf) = if scene.has_media() {
        let dir = proj.dir_to_camera;
        let start = medium_towards(sides, bsdf.normal(), dir);
        let n = bsdf.normal();
        let (tr, runs) = segment::transmit(scene, position, n, dir, proj.distance, start, rng)?;
        (Some(tr), runs.reverse(matches!(bsdf, Scatter::Medium(_))))
    } else {
        (None, 1.0)
    };
    let w = if it.techniques.weighted() {
        // The radius a camera sub-path seeing this vertex directly would use [tech. rep. 6.1].
        // Merging there follows the adaptive mix's mask at the raster position.
        let merges = it.merges_at(proj.raster);
        let f = if it.radii.is_global() && (merges || !it.masks_merging()) {
            it.factors
        } else if it.radii.is_global() {
            it.factors_at(it.radius, merges)
        } else {
            let r = it.pixel_radius(it.footprint(-proj.dir_to_camera, proj.distance));
            it.factors_at(r, merges)
        };
        let camera_pdf_a = camera_pdf_a * camera_dist_pdf;
        mis::light_to_camera_weight(&f, &walk.mis, camera_pdf_a, light_rev_w, bsdf.site())
    } else {
        1.0
    };
    // Dividing by the surface-to-image factor turns the area pdf into the image-plane
    // measure of the pixel integral; n_light samples take part.
    let contrib = walk.throughput * e.f * (w * camera_pdf_a * it.factors.inv_n_light);
    if contrib == Rgb::ZERO {
        return None;
    }
    if let Some(tr) = tr {
        if O::COUNT_EVENTS {
            obs.event(Event::ShadowRay);
        }
        let contrib = contrib * tr;
        return (contrib != Rgb::ZERO).then_some((
            Splat {
                raster: proj.raster,
                value: contrib,
            },
            w,
        ));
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
    Some((
        Splat {
            raster: proj.raster,
            value: contrib,
        },
        w,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Projection;
    use crate::scene::CameraSettings;
    use crate::transport::observer::NoObserver;
    use crate::transport::{Algorithm, Settings};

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
                let splat_bits = |s: &[Splat]| -> Vec<[u32; 5]> {
                    s.iter()
                        .map(|s| {
                            let (r, v) = (s.raster, s.value);
                            [r.x, r.y, v.x, v.y, v.z].map(f32::to_bits)
                        })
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
