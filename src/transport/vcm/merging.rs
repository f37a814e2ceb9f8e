//! Vertex merging [tech. rep. (38), (39)] and the two ways a camera pass runs it.
//!
//! Every non-specular camera vertex merges with the stored light vertices within its
//! radius. What one merge computes is [`PendingMerge::run`] (with [`merge`] per light
//! vertex); *when* it runs is a [`Merger`]'s choice, and there are two:
//!
//! - [`ImmediateMerger`], the reference: the range search runs at the camera vertex, as
//!   in SmallVCM, with the grid's plain query;
//! - [`PipelinedMerger`], what renders use: the camera vertices are queued as
//!   [`PendingMerge`]s and, once a row of pixels is traced, run by [`run_merges`], a
//!   software pipeline over the grid's staged search that overlaps the cache misses of
//!   several searches.
//!
//! Both give every pixel the same bits: the same light vertices are found in the same
//! order (the staged search's contract), every merge computes the same value, and the
//! merges are added to the pixel after the sub-path's other techniques, one by one in
//! vertex order (floating-point addition is not associative, so this order is part of
//! the result). Observers see the same contributions on both routes, with their paths.

use crate::accel::hash_grid::{HashGrid, Search};
use crate::math::{Rgb, Vec3};
use crate::transport::mis::{self, MisFactors, Site, SubPathMis};
use crate::transport::observer::{Contribution, Event, Observer, PathVertex, Technique};
use crate::transport::scatter::Scatter;

use super::light_pass::LightPass;
use super::records::{CompactMediaVertex, CompactVertex, MergeRecord, MergeVertex};
use super::Iteration;

/// Which [`Merger`] a renderer's camera passes use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MergeRoute {
    /// [`PipelinedMerger`]: queued, pipelined range searches (the fast route).
    #[default]
    Pipelined,
    /// [`ImmediateMerger`]: each range search at its camera vertex (the reference).
    Immediate,
}

/// How a camera pass runs its camera vertices' merges. A pass holds one merger per
/// thread; for each row of pixels it calls [`Merger::merge`] at every merging camera
/// vertex, [`Merger::end_path`] at the end of every pixel's camera sub-path and
/// [`Merger::end_row`] once the row is traced. Statically dispatched (the camera pass is
/// generic over it): the calls compile to what the chosen route does, nothing more.
pub trait Merger<'s>: Default + Send {
    /// Merges camera vertex `vertex` with the light vertices of `source` within its
    /// radius, now or later. `camera_path` is the camera sub-path up to the vertex, z_0
    /// first (empty unless `O` records paths).
    fn merge<O: Observer>(
        &mut self,
        it: &Iteration,
        source: MergeSource<'_, 's>,
        vertex: PendingMerge<'s>,
        camera_path: &[PathVertex],
        obs: &O,
    );

    /// The camera sub-path of a pixel is done, its other techniques having contributed
    /// `color`: returns the pixel's value as far as the merger has added its merges.
    fn end_path(&mut self, color: Rgb) -> Rgb;

    /// Every pixel of `row` (pixel `first` and on) is traced: adds the merges still owed
    /// to them, and makes the merger ready for the next row.
    fn end_row<O: Observer>(
        &mut self,
        it: &Iteration,
        source: MergeSource<'_, 's>,
        first: u32,
        row: &mut [Rgb],
        obs: &O,
    );
}

/// The reference route: each merge runs at its camera vertex, with the grid's plain
/// query ([`HashGrid::search`], then [`HashGrid::finish`]).
#[derive(Default)]
pub struct ImmediateMerger {
    /// The current camera sub-path's merge contributions, in vertex order, added to the
    /// pixel after its other techniques (the order the pipelined route adds them in).
    merged: Vec<Rgb>,
}

impl<'s> Merger<'s> for ImmediateMerger {
    fn merge<O: Observer>(
        &mut self,
        it: &Iteration,
        source: MergeSource<'_, 's>,
        vertex: PendingMerge<'s>,
        camera_path: &[PathVertex],
        obs: &O,
    ) {
        let mut search = source.search(vertex.position, vertex.radius);
        self.merged
            .push(vertex.run(it, source, &mut search, camera_path, obs));
    }

    fn end_path(&mut self, color: Rgb) -> Rgb {
        let mut pixel = color;
        for c in self.merged.drain(..) {
            pixel += c;
        }
        pixel
    }

    fn end_row<O: Observer>(
        &mut self,
        _: &Iteration,
        _: MergeSource<'_, 's>,
        _: u32,
        _: &mut [Rgb],
        _: &O,
    ) {
    }
}

/// The fast route: a row's merges are queued and run together by [`run_merges`] once the
/// row is traced, so that their range searches can be pipelined.
#[derive(Default)]
pub struct PipelinedMerger<'s> {
    queue: Vec<PendingMerge<'s>>,
    /// Only for observers that record paths: queue entry `i`'s camera sub-path is
    /// `camera_vertices[camera_paths[i].0..camera_paths[i].1]`.
    camera_paths: Vec<(u32, u32)>,
    camera_vertices: Vec<PathVertex>,
}

impl<'s> Merger<'s> for PipelinedMerger<'s> {
    #[inline(always)]
    fn merge<O: Observer>(
        &mut self,
        _: &Iteration,
        _: MergeSource<'_, 's>,
        vertex: PendingMerge<'s>,
        camera_path: &[PathVertex],
        _: &O,
    ) {
        if O::RECORD_PATHS {
            let start = self.camera_vertices.len() as u32;
            self.camera_vertices.extend_from_slice(camera_path);
            self.camera_paths
                .push((start, self.camera_vertices.len() as u32));
        }
        self.queue.push(vertex);
    }

    #[inline(always)]
    fn end_path(&mut self, color: Rgb) -> Rgb {
        color
    }

    fn end_row<O: Observer>(
        &mut self,
        it: &Iteration,
        source: MergeSource<'_, 's>,
        first: u32,
        row: &mut [Rgb],
        obs: &O,
    ) {
        let camera_paths =
            O::RECORD_PATHS.then_some((&self.camera_paths[..], &self.camera_vertices[..]));
        run_merges_recorded(it, source, &self.queue, camera_paths, first, row, obs);
        self.queue.clear();
        self.camera_paths.clear();
        self.camera_vertices.clear();
    }
}

/// Where camera vertices find light vertices to merge with.
#[derive(Clone, Copy)]
pub enum MergeSource<'a, 's> {
    /// This iteration's light vertices, with their BSDFs.
    Full(&'a HashGrid<MergeRecord>, &'a LightPass<'s>),
    /// Compact vertices of the previous iteration (memory-efficient variant).
    Compact(&'a HashGrid<CompactVertex>),
    /// The same in a scene with media.
    CompactMedia(&'a HashGrid<CompactMediaVertex>),
}

impl MergeSource<'_, '_> {
    /// See [`HashGrid::search`].
    #[inline(always)]
    fn search(&self, q: Vec3, r: f32) -> Search {
        match self {
            MergeSource::Full(grid, _) => grid.search(q, r),
            MergeSource::Compact(grid) => grid.search(q, r),
            MergeSource::CompactMedia(grid) => grid.search(q, r),
        }
    }

    /// See [`HashGrid::plan_into`].
    #[inline(always)]
    fn plan_into(&self, q: Vec3, r: f32, s: &mut Search) {
        match self {
            MergeSource::Full(grid, _) => grid.plan_into(q, r, s),
            MergeSource::Compact(grid) => grid.plan_into(q, r, s),
            MergeSource::CompactMedia(grid) => grid.plan_into(q, r, s),
        }
    }

    /// See [`HashGrid::resolve`].
    #[inline(always)]
    fn resolve(&self, s: &mut Search) {
        match self {
            MergeSource::Full(grid, _) => grid.resolve(s),
            MergeSource::Compact(grid) => grid.resolve(s),
            MergeSource::CompactMedia(grid) => grid.resolve(s),
        }
    }

    /// See [`HashGrid::prefetch_hits`].
    #[inline(always)]
    fn prefetch_hits(&self, s: &mut Search) {
        match self {
            MergeSource::Full(grid, _) => grid.prefetch_hits(s),
            MergeSource::Compact(grid) => grid.prefetch_hits(s),
            MergeSource::CompactMedia(grid) => grid.prefetch_hits(s),
        }
    }
}

/// A camera vertex's range search and merges, kept until they run.
pub struct PendingMerge<'s> {
    pub(super) position: Vec3,
    pub(super) bsdf: Scatter<'s>,
    /// The camera sub-path's throughput up to the vertex.
    pub(super) throughput: Rgb,
    /// The camera sub-path's length up to the vertex.
    pub(super) length: u32,
    pub(super) mis: SubPathMis,
    pub(super) radius: f32,
    /// The camera sub-path's weight constants (its radius's).
    pub(super) factors: MisFactors,
    /// The pixel the contribution belongs to.
    pub(super) pixel: u32,
    /// The camera sample's reconstruction-filter weight (1 for the box), applied to the
    /// merges' contribution once it is formed.
    pub(super) filter_weight: f32,
}

/// How far ahead [`run_merges`] prefetches for the queued range searches: the bucket-table
/// entries this many searches ahead, ...
const TABLE_AHEAD: usize = 12;

/// ... the positions this many ahead (reading the table entries loaded by then), ...
const POINTS_AHEAD: usize = 8;

/// ... and the records within the radius this many ahead (reading the positions).
const RECORDS_AHEAD: usize = 4;

/// Runs the queued merges in order, adding each contribution to `pixels[pixel - first]`.
/// The range search is memory-bound (a cache miss costs far more than a merge's
/// arithmetic), so the searches are software-pipelined: while search i runs,
/// the records of search i + [`RECORDS_AHEAD`], the positions of search i +
/// [`POINTS_AHEAD`] and the bucket-table entries of search i + [`TABLE_AHEAD`] are
/// loading, each stage reading only what the previous one brought in.
pub fn run_merges<O: Observer>(
    it: &Iteration,
    source: MergeSource,
    queue: &[PendingMerge],
    first: u32,
    pixels: &mut [Rgb],
    obs: &O,
) {
    run_merges_recorded(it, source, queue, None, first, pixels, obs);
}

/// The camera sub-paths of a queue of merges, for observers that record paths: queue
/// entry `i`'s is `vertices[spans[i].0..spans[i].1]`, as `(spans, vertices)`.
type CameraPaths<'a> = (&'a [(u32, u32)], &'a [PathVertex]);

/// [`run_merges`], with each queued merge's camera sub-path for observers that record
/// paths: `camera_paths` holds, for queue entry `i`, the range `spans[i]` of `vertices`.
/// Runs in the copy for the selected instruction set ([`crate::platform::isa`]).
fn run_merges_recorded<O: Observer>(
    it: &Iteration,
    source: MergeSource,
    queue: &[PendingMerge],
    camera_paths: Option<CameraPaths<'_>>,
    first: u32,
    pixels: &mut [Rgb],
    obs: &O,
) {
    crate::platform::isa::dispatch(
        #[inline(always)]
        || run_merges_recorded_in(it, source, queue, camera_paths, first, pixels, obs),
    )
}

/// [`run_merges_recorded`] itself.
#[inline(always)]
fn run_merges_recorded_in<O: Observer>(
    it: &Iteration,
    source: MergeSource,
    queue: &[PendingMerge],
    camera_paths: Option<CameraPaths<'_>>,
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
            let camera_path = match camera_paths {
                Some((spans, vertices)) if O::RECORD_PATHS => {
                    &vertices[spans[l].0 as usize..spans[l].1 as usize]
                }
                _ => &[],
            };
            pixels[(q.pixel - first) as usize] +=
                q.run(it, source, &mut ring[l % RING], camera_path, obs);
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
        // A disk on surfaces, a ball in media.
        let normalization = match self.bsdf.site() {
            Site::Surface => f.vm_normalization,
            Site::Medium => f.vm_normalization_vol,
        };
        let report = |s: u32, w: f32, c: Rgb, light_path: &[PathVertex]| {
            let value = self.throughput * c * normalization * self.filter_weight;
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
        let examined = match source {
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
                    obs.event(Event::MergeAccepted(accepted));
                }
                examined
            }
            MergeSource::Compact(grid) => grid.finish(search, |lv| {
                if let Some((w, c)) = merge(it, f, self.length, &self.mis, &self.bsdf, lv) {
                    sum += c;
                    report(lv.length() + 1, w, c, &[]);
                }
            }),
            MergeSource::CompactMedia(grid) => grid.finish(search, |lv| {
                if let Some((w, c)) = merge(it, f, self.length, &self.mis, &self.bsdf, lv) {
                    sum += c;
                    report(MergeVertex::length(lv) + 1, w, c, &[]);
                }
            }),
        };
        if O::COUNT_EVENTS {
            obs.event(Event::MergeCandidates {
                pixel: index,
                examined: examined as u32,
            });
        }
        let contribution = self.throughput * sum * normalization;
        contribution * self.filter_weight
    }
}

/// Merges camera vertex (with `bsdf`) with light vertex `lv` [tech. rep. (38), (39)]:
/// a surface vertex only with surface photons, a medium vertex only with medium ones.
/// Returns the weight and the weighted contribution without the camera throughput and
/// the normalisation.
#[inline(always)]
fn merge(
    it: &Iteration,
    f: &MisFactors,
    camera_length: u32,
    camera_mis: &SubPathMis,
    bsdf: &Scatter,
    lv: &impl MergeVertex,
) -> Option<(f32, Rgb)> {
    let total = camera_length + lv.length();
    if total > it.settings.max_path_length || total < it.settings.min_path_length {
        return None;
    }
    let site = bsdf.site();
    if lv.site() != site {
        return None;
    }
    let e = bsdf.evaluate(lv.dir_fix())?;
    let w = if it.techniques.weighted() {
        let cont = bsdf.continuation_prob();
        let camera_fwd_w = e.pdf_fwd_w * cont;
        // The reverse continuation comes from the light vertex: it would govern the light
        // walk had it continued.
        let camera_rev_w = e.pdf_rev_w * lv.continuation(cont);
        mis::merge_weight(f, &lv.mis(), camera_mis, camera_fwd_w, camera_rev_w, site)
    } else {
        1.0
    };
    Some((w, e.f * lv.throughput() * w))
}
