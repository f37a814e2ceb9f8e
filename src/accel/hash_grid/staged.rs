//! The range search in stages, for callers that run many searches at once (the merging
//! pipeline): [`HashGrid::plan`], [`HashGrid::resolve`], [`HashGrid::prefetch_hits`],
//! [`HashGrid::finish`]. Each stage starts loading what the next one reads, so that a
//! caller that interleaves the stages of several searches overlaps their cache misses.
//! The stages find the same points in the same order as [`HashGrid::query_within`].

use super::{HashGrid, Search, Stage};
use crate::math::Vec3;
use crate::platform::prefetch::prefetch;

/// [`HashGrid::resolve`] prefetches the positions of each range at its first candidate,
/// at every `RANGE_PREFETCH_STEP`-th from it (5 positions are 60 bytes: less than a line,
/// so no line is skipped) up to [`RANGE_PREFETCHES`] of them, and at its last candidate:
/// every line of a range of up to 20 candidates. Typical ranges span two or three lines
/// and some many more; prefetching only the first and the last candidate's lines left
/// the scan waiting for the lines between them. Fewer prefetches a range were slower,
/// more gained nothing.
const RANGE_PREFETCH_STEP: usize = 5;
/// See [`RANGE_PREFETCH_STEP`].
const RANGE_PREFETCHES: usize = 4;

impl<T: Copy + Send + Sync> HashGrid<T> {
    /// Stage 1 of a range search in stages (the same points, in the same order, as
    /// [`HashGrid::query_within`]): finds the candidate buckets of a search at `q` with
    /// radius `r` and starts loading their bucket-table entries. Then, each a while after
    /// the previous one so that its cache misses overlap other work,
    /// [`HashGrid::resolve`], optionally [`HashGrid::prefetch_hits`], and
    /// [`HashGrid::finish`].
    #[inline(always)]
    pub fn plan(&self, q: Vec3, r: f32) -> Search {
        let mut s = Search::default();
        self.plan_into(q, r, &mut s);
        s
    }

    /// [`HashGrid::plan`] into an existing search (whatever it held before), which saves
    /// building and copying a fresh one (a few hundred bytes) per query.
    #[inline(always)]
    pub fn plan_into(&self, q: Vec3, r: f32, s: &mut Search) {
        self.plan_quietly(q, r, s);
        if s.stage == Stage::Buckets {
            // Both ends of every run, unconditionally: a second prefetch of a line already
            // on its way costs less than the unpredictable branch that would skip it.
            let starts = self.starts.as_ptr();
            let n = s.len as usize;
            if n <= 4 {
                // The usual query's two or four runs (at random) as four, the first run
                // standing in for missing ones: straight-line code, no loop exit to
                // mispredict.
                for i in 0..4 {
                    let (first, last) = s.spans[if i < n { i } else { 0 }];
                    prefetch(starts.wrapping_add(first as usize));
                    prefetch(starts.wrapping_add(last as usize + 1));
                }
            } else {
                for &(first, last) in &s.spans[..n] {
                    prefetch(starts.wrapping_add(first as usize));
                    prefetch(starts.wrapping_add(last as usize + 1));
                }
            }
        }
    }

    /// Stage 2: looks the buckets up in the table (loaded by now if [`HashGrid::plan`] ran
    /// a while ago) and starts loading the candidates' positions.
    #[inline(always)]
    pub fn resolve(&self, s: &mut Search) {
        self.resolve_quietly(s);
        // Every line of every range, without branches: the candidates at the range's
        // start, every RANGE_PREFETCH_STEP on from it, and its last one.
        let p = self.positions.as_ptr();
        let n = s.len as usize;
        let lines = |(a, b): (u32, u32)| {
            for k in 0..RANGE_PREFETCHES {
                prefetch(p.wrapping_add(a as usize + k * RANGE_PREFETCH_STEP));
            }
            prefetch(p.wrapping_add((b as usize).max(1) - 1));
        };
        if n <= 4 {
            // Four, the first range standing in for missing ones (as in `plan_into`).
            for i in 0..4 {
                lines(s.spans[if i < n { i } else { 0 }]);
            }
        } else {
            for &span in &s.spans[..n] {
                lines(span);
            }
        }
    }

    /// Optional stage 3 (after [`HashGrid::resolve`]): tests the candidates' positions,
    /// starts loading the entries within the radius and notes them (up to [`MAX_HITS`]),
    /// so that [`HashGrid::finish`] reads only those instead of testing every candidate
    /// again.
    #[inline(always)]
    pub fn prefetch_hits(&self, s: &mut Search) {
        if s.stage != Stage::Ranges {
            return;
        }
        self.scan_hits(s);
    }
}
