//! The memory-efficient variant of VCM [tech. rep. 6.2]: a single stage per iteration,
//! in which every pixel traces a light sub-path, connects its camera sub-path to it and
//! merges with the light vertices of the *previous* iteration, kept as compact vertices.
//!
//! The light vertices are kept as [`CompactVertex`]es in scenes without media, and as
//! [`CompactMediaVertex`]es (with the medium merging sum, the kind and the continuation)
//! in scenes with media (`super::records`).

use rayon::prelude::*;

use crate::accel::hash_grid::HashGrid;
use crate::math::Rgb;
use crate::transport::observer::Observer;
use crate::transport::streams;
use crate::transport::techniques::Merging;

use super::camera_pass::trace_camera_path;
use super::light_pass::{trace_light_path, Splat, LIGHT_CHUNK};
use super::merging::{MergeSource, Merger};
use super::records::{CompactMediaVertex, CompactVertex, Compacted, MAX_COMPACT_LENGTH};
use super::{add_splats, map_rows, Iteration, ThreadMerger, VcmRenderer};

/// The previous iteration's compact light vertices, in the form the scene needs.
pub(super) enum Previous {
    Surface(HashGrid<CompactVertex>),
    Media(HashGrid<CompactMediaVertex>),
}

/// A compact vertex form together with its place in [`Previous`] and [`MergeSource`].
trait Kept: Compacted {
    fn keep(grid: HashGrid<Self>) -> Previous;
    fn source<'a, 's>(previous: &'a Previous) -> Option<MergeSource<'a, 's>>;
}

impl Kept for CompactVertex {
    fn keep(grid: HashGrid<Self>) -> Previous {
        Previous::Surface(grid)
    }
    fn source<'a, 's>(previous: &'a Previous) -> Option<MergeSource<'a, 's>> {
        match previous {
            Previous::Surface(grid) => Some(MergeSource::Compact(grid)),
            Previous::Media(_) => None,
        }
    }
}

impl Kept for CompactMediaVertex {
    fn keep(grid: HashGrid<Self>) -> Previous {
        Previous::Media(grid)
    }
    fn source<'a, 's>(previous: &'a Previous) -> Option<MergeSource<'a, 's>> {
        match previous {
            Previous::Media(grid) => Some(MergeSource::CompactMedia(grid)),
            Previous::Surface(_) => None,
        }
    }
}

impl<'s> VcmRenderer<'s> {
    /// The single-stage variant [tech. rep. 6.2]: per pixel, trace a light sub-path,
    /// connect the camera sub-path to it and merge with the previous iteration's light
    /// vertices; keep only compact copies of this iteration's light vertices. Returns the
    /// number of dropped estimates ([`crate::film::admit`]).
    pub(super) fn memory_efficient_iteration<O: Observer, M: Merger<'s>>(
        &mut self,
        it: &Iteration<'s>,
        mergers: &mut Vec<ThreadMerger<M>>,
        pixels: &mut [Rgb],
        obs: &O,
    ) -> u64 {
        if it.scene.has_media() {
            self.single_stage::<CompactMediaVertex, O, M>(it, mergers, pixels, obs)
        } else {
            self.single_stage::<CompactVertex, O, M>(it, mergers, pixels, obs)
        }
    }

    /// [`Self::memory_efficient_iteration`] keeping light vertices as `C`.
    fn single_stage<C: Kept, O: Observer, M: Merger<'s>>(
        &mut self,
        it: &Iteration<'s>,
        mergers: &mut Vec<ThreadMerger<M>>,
        pixels: &mut [Rgb],
        obs: &O,
    ) -> u64 {
        let merging = it.techniques.merging != Merging::Off;
        if merging && self.previous.as_ref().and_then(C::source).is_none() {
            self.previous = Some(C::keep(if it.iteration == 0 {
                // The first iteration merges with an initial set of light sub-paths, traced
                // for merging only: every iteration's estimator then has the same form.
                let initial = trace_compact_light_paths::<C, O>(it, obs);
                HashGrid::from_chunks(initial, it.max_radius)
            } else {
                // The restart rule: a renderer that starts at iteration i > 0 (a resumed
                // render, a range of a split one) rebuilds the vertices iteration i - 1
                // left by re-tracing that iteration's light pass, so that it merges with
                // exactly what the uninterrupted render merges with.
                retrace_previous_light_pass::<C>(it)
            }));
        }
        let w = it.scene.camera.width as usize;
        let merge = if merging {
            self.previous.as_ref().and_then(C::source)
        } else {
            None
        };
        let rows: Vec<(Vec<C>, Vec<Splat>, u64)> =
            map_rows(mergers, pixels, w, &it.control, |y, row, merger| {
                let mut compact = Vec::new();
                let mut splats = Vec::new();
                let mut vertices = Vec::new();
                let mut history = Vec::new();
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
                                .map(C::of),
                        );
                    }
                    *px = if it.techniques.traces_camera_paths() {
                        trace_camera_path(it, &vertices, None, merge, index, merger, obs)
                    } else {
                        Rgb::ZERO
                    };
                }
                if let Some(source) = merge {
                    merger.end_row(it, source, (y * w) as u32, row, obs);
                }
                // The row's camera sub-paths' estimates, merges included.
                let dropped =
                    crate::film::admit_all(row, it.scene.camera.filter.has_negative_lobes());
                (compact, splats, dropped)
            });
        let mut next = Vec::with_capacity(rows.len());
        let lists: Vec<&[Splat]> = rows.iter().map(|(_, s, _)| &s[..]).collect();
        let dropped =
            add_splats(&it.scene.camera, pixels, &lists) + rows.iter().map(|r| r.2).sum::<u64>();
        drop(lists);
        for (compact, _, _) in rows {
            next.push(compact);
        }
        // The previous iteration's vertices are done with: free them before the next grid
        // is built from this iteration's, row by row, so that at most two sets live at once.
        self.previous = None;
        if merging {
            // This iteration's vertices serve the next iteration, whose radius is smaller:
            // their MIS quantities are radius-independent [tech. rep. 6.1].
            let next_radius = it.radii.max(it.iteration.saturating_add(1));
            self.previous = Some(C::keep(HashGrid::from_chunks(next, next_radius)));
        }
        dropped
    }
}

/// The restart rule of the memory-efficient variant: the range search over the compact
/// light vertices of iteration `it.iteration - 1`, as that iteration built it for `it`
/// (the same light sub-paths, from the same streams, in the same rows and order, with the
/// same build radius). Nothing is observed: the contributions of iteration i - 1 belong
/// to it, not to `it`.
fn retrace_previous_light_pass<C: Compacted>(it: &Iteration) -> HashGrid<C> {
    let previous = it.at(it.iteration - 1);
    let w = it.scene.camera.width as usize;
    let h = it.scene.camera.height as usize;
    let rows: Vec<Vec<C>> = (0..h)
        .into_par_iter()
        .with_max_len(1)
        .map(|y| {
            let mut compact = Vec::new();
            let mut vertices = Vec::new();
            let mut history = Vec::new();
            for x in 0..w {
                vertices.clear();
                history.clear();
                trace_light_path(
                    &previous,
                    (y * w + x) as u32,
                    streams::LIGHT,
                    &mut vertices,
                    None,
                    &mut history,
                    &crate::transport::observer::NoObserver,
                );
                compact.extend(
                    vertices
                        .iter()
                        .filter(|v| v.length <= MAX_COMPACT_LENGTH)
                        .map(C::of),
                );
            }
            compact
        })
        .collect();
    HashGrid::from_chunks(rows, previous.radii.max(it.iteration))
}

/// The initial light pass of the memory-efficient variant: light sub-paths used for
/// merging only.
fn trace_compact_light_paths<C: Compacted, O: Observer>(it: &Iteration, obs: &O) -> Vec<Vec<C>> {
    let chunks: Vec<u32> = (0..it.n_light.div_ceil(LIGHT_CHUNK)).collect();
    let parts: Vec<Vec<C>> = chunks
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
                        .map(C::of),
                );
            }
            out
        })
        .collect();
    parts
}
