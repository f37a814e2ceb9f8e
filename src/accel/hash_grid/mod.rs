//! Hashed uniform grid for fixed-radius range search (vertex merging).
//!
//! Points are binned into cubic cells of side `2r` (`c = floor(p / 2r)`, saturated to
//! `i32`), cells are hashed into a power-of-two number of buckets, and the points are
//! counting-sorted by bucket into one compact array of `(position, original index)`
//! entries. A query visits the buckets of the cells overlapping the query's box, each
//! bucket once (so two cells that hash to the same bucket never double-count), and tests
//! every candidate against the radius.
//!
//! # Exactness
//!
//! A query returns exactly the stored points with `(p - q).length_squared() <= r * r`,
//! evaluated in `f32` as written. There is no bounding box: queries far outside, on, or a
//! rounding error away from the points are handled the same way as any other.
//!
//! The candidate cells per axis are `cell(fl(q - reach))..=cell(fl(q + reach))`, where
//! `reach` is the successor of the largest float `t` with `fl(t * t) <= fl(r * r)`.
//! Using `reach` instead of `r` matters: because `fl(p - q)` rounds, a point whose exact
//! distance is slightly more than `r` can still pass the `f32` test (e.g. `r = 1`,
//! `q.x = 1`, `p.x = -2^-25`: `fl(q - r) = 0` lies in cell 0 but `p` lies in cell -1,
//! while `fl(q.x - p.x) = 1 = r`). The argument, per axis: if the test passes then
//! `fl(dx * dx) <= r2` (the other terms are non-negative and rounding is monotone), so
//! `|fl(dx)| <= t`, so the exact `|p.x - q.x| < reach`, so `fl(q.x - reach) <= p.x <=
//! fl(q.x + reach)`, and since `floor(x / 2r) as i32` is monotone, `p`'s cell is in the
//! candidate range. For ordinary radii `t == r` and `reach` is one ulp above `r`, so a
//! query touches 2 (rarely 3) cells per axis. Degenerate set-ups (`r * r` underflowing or
//! overflowing, coordinates so large that their ulp exceeds `r`) can need more cells; the
//! query then scans every stored point, which is slow but still exact.
//!
//! # Layout
//!
//! This file holds the structure, the exactness argument and the plain (scalar) query,
//! [`HashGrid::query_within`]. Beside it: [`build`] (the parallel counting sort that
//! builds the grid), [`staged`] (the same query split into stages that prefetch what the
//! next stage reads, for the merging pipeline), and [`simd`] (the vector kernels, each
//! beside the scalar function it must agree with bit for bit).

mod build;
mod simd;
mod staged;
#[cfg(test)]
mod tests;

use std::ops::Range;

use crate::math::Vec3;

/// Most candidate cells per axis handled by a query's fast path (3 x 3 x 3 cells).
const MAX_CELLS_PER_AXIS: i64 = 3;
/// Size of the fixed bucket-id array of the fast path.
const MAX_FAST_CELLS: usize = 27;
/// Most points within the radius that [`HashGrid::prefetch_hits`] records for
/// [`HashGrid::finish`] (a search with more scans its ranges again).
const MAX_HITS: usize = 16;
/// Most bucket ranges a query reads on the fast path (3 values of y times at most 2 pairs of
/// z-rows; 9 leaves room).
const MAX_ROWS: usize = 9;

/// Anything with a position can be stored in the grid.
pub trait GridPoint: Copy + Send + Sync {
    fn position(&self) -> Vec3;
}

/// A point stored as a compact copy of its position next to its original index.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct IndexedPoint {
    pub pos: Vec3,
    pub index: u32,
}

impl GridPoint for Vec3 {
    #[inline(always)]
    fn position(&self) -> Vec3 {
        *self
    }
}

impl GridPoint for IndexedPoint {
    #[inline(always)]
    fn position(&self) -> Vec3 {
        self.pos
    }
}

/// Hashed uniform grid over points, cell size 2r, so a query ball touches at most 2x2x2 cells.
///
/// (Up to rounding: see the module documentation for the exact candidate-cell rule, which
/// occasionally takes a third cell along an axis, and never misses a point.)
#[derive(Clone, Debug)]
pub struct HashGrid<T = IndexedPoint> {
    /// Radius the grid was built for, as given.
    radius: f32,
    /// `radius * radius`: the squared-distance threshold of queries.
    radius_sq: f32,
    /// Half-extent of the candidate box of a query (see the module documentation).
    reach: f32,
    /// Reciprocal of the cell side `2 * radius`.
    inv_cell: f32,
    /// Number of buckets minus one (the bucket count is a power of two).
    bucket_mask: u64,
    /// `starts[b]..starts[b + 1]` is bucket `b`'s range in `entries`; empty for an empty grid.
    starts: Vec<u32>,
    /// Stored points, sorted by bucket, then by original index.
    entries: Vec<T>,
    /// `positions[i]` is `entries[i].position()`: the distance tests read this dense
    /// array (12 bytes a point) and touch a full entry only for points within the radius.
    positions: Vec<Vec3>,
    /// Scratch space of the build: the bucket of every input point, ...
    ids: Vec<u32>,
    /// ... and the bucket of every stored point while the arrays are grouped by partition.
    keys: Vec<u32>,
}

/// Integer cell coordinates of `p`: `floor(p * inv_cell)` (`inv_cell` = 1 / cell side),
/// saturated to `i32` (NaN gives 0).
///
/// Monotone in each coordinate (rounded multiplication by a positive constant is), which
/// is all the exactness argument needs.
#[inline(always)]
fn cell_of(p: Vec3, inv_cell: f32) -> [i32; 3] {
    let c = (p * inv_cell).floor();
    [c.x as i32, c.y as i32, c.z as i32]
}

/// Bucket of cell `c`: a spatial hash of the pair of (y, z) rows the cell's row belongs to
/// (rows z = 2k and 2k + 1 of one y form pair (y, k); computed in `i64`, wrapping, mixed by
/// a Fibonacci multiply so that the masked bits depend on all bits), plus `2 x + (z & 1)`.
/// The cells of a pair thus land in consecutive buckets, x-neighbours two apart with the
/// other row's cell between them, and the counting sort lays them out contiguously: a
/// query whose two z-rows form one pair reads its four cells of that y as one range of
/// memory (fewer table and position lines per query than one range per cell).
#[inline(always)]
fn bucket_of(c: [i32; 3], mask: u64) -> u32 {
    let pair = c[2] >> 1; // floor(z / 2), also for negative z
    let h = i64::from(c[1]).wrapping_mul(19_349_663) ^ i64::from(pair).wrapping_mul(83_492_791);
    let h = (h as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32;
    let within = 2 * i64::from(c[0]) + i64::from(c[2] & 1);
    (h.wrapping_add(within as u64) & mask) as u32
}

/// Buckets for `n` points: a power of two, twice the points, so that on average a query's
/// eight cells pick up few points of other cells through hash collisions.
fn bucket_count(n: usize) -> usize {
    (2 * n.max(1)).next_power_of_two()
}

/// The query reach for a radius: the float just above the largest `t >= radius` with
/// `t * t <= radius_sq` (infinite if every float qualifies).
fn reach_for(radius: f32, radius_sq: f32) -> f32 {
    if radius_sq == f32::INFINITY {
        return f32::INFINITY;
    }
    // For non-negative floats the bit pattern is monotone in the value, and so is `t * t`.
    // Invariant: `lo` passes (radius * radius == radius_sq), `hi` fails (inf * inf = inf).
    let (mut lo, mut hi) = (radius.to_bits(), f32::INFINITY.to_bits());
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        let t = f32::from_bits(mid);
        if t * t <= radius_sq {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    f32::from_bits(hi)
}

/// The candidate cells of a query.
enum Cells {
    /// The grid is empty or the query is NaN.
    Nothing,
    /// Degenerate set-ups: every stored point is a candidate.
    Everything,
    /// The cells `lo..=hi` (at most [`MAX_CELLS_PER_AXIS`] per axis).
    Box([i32; 3], [i32; 3]),
    /// The usual query: the cells `lo..=lo + 1` along every axis.
    Pair([i32; 3]),
}

/// A range search in stages ([`HashGrid::plan`]): the query, and its candidate buckets
/// or, once resolved, entry ranges.
#[derive(Clone, Copy, Debug)]
pub struct Search {
    q: Vec3,
    /// The squared radius.
    r2: f32,
    /// Bucket runs `(first, last)` (inclusive) or entry ranges `(start, end)`, by `stage`.
    spans: [(u32, u32); MAX_FAST_CELLS],
    len: u8,
    stage: Stage,
    /// With `stage == Hits`: the entries within the radius, in the order of the scan, ...
    hits: [u32; MAX_HITS],
    n_hits: u8,
    /// ... and the number of candidates the scan examined.
    examined: u32,
}

/// What a [`Search`]'s spans hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    Buckets,
    Ranges,
    /// The ranges were scanned: `hits` lists what is within the radius.
    Hits,
}

impl Default for Search {
    /// A search that finds nothing.
    fn default() -> Search {
        Search {
            q: Vec3::ZERO,
            r2: 0.0,
            spans: [(0, 0); MAX_FAST_CELLS],
            len: 0,
            stage: Stage::Ranges,
            hits: [0; MAX_HITS],
            n_hits: 0,
            examined: 0,
        }
    }
}

impl HashGrid<IndexedPoint> {
    /// Builds over `positions` for queries of radius `radius` (> 0, finite; if not, or positions empty, build an
    /// empty grid whose queries find nothing — never panic). Points with non-finite coordinates are never returned.
    ///
    /// Number of hash buckets: next power of two >= `positions.len()` (at least 1). Points are
    /// counting-sorted by bucket (stable: within a bucket, increasing original index) into a
    /// compact array of positions next to their original indices, for cache-friendly queries.
    /// Cell hashes of large inputs are computed in parallel with rayon; the result is identical
    /// whatever the thread count.
    ///
    /// # Panics
    ///
    /// Only if `positions.len()` exceeds `u32::MAX` (indices are stored as `u32`).
    pub fn build(positions: &[Vec3], radius: f32) -> HashGrid {
        let buckets = positions.len().max(1).next_power_of_two();
        Self::build_with_buckets(positions, radius, buckets)
    }

    /// [`HashGrid::build`] with an explicit power-of-two bucket count.
    fn build_with_buckets(positions: &[Vec3], radius: f32, buckets: usize) -> HashGrid {
        assert!(
            u32::try_from(positions.len()).is_ok(),
            "HashGrid::build: more than u32::MAX points"
        );
        let points: Vec<IndexedPoint> = positions
            .iter()
            .enumerate()
            .map(|(i, &pos)| IndexedPoint {
                pos,
                index: i as u32,
            })
            .collect();
        HashGrid::from_points_with_buckets(&points, radius, buckets)
    }

    /// Calls `f(original_index)` exactly once for every stored point within `radius` of `q` (<= r^2, squared distance
    /// compared), in an order fixed by the grid and the query. Never calls it twice for one point even if
    /// several of the 8 candidate cells map to the same bucket (dedupe bucket ids). Returns the number of candidates
    /// examined (points whose distance was tested), for statistics.
    /// Does not allocate.
    pub fn query(&self, q: Vec3, mut f: impl FnMut(usize)) -> usize {
        self.query_within(q, self.radius, |e| f(e.index as usize))
    }
}

impl<T: GridPoint> HashGrid<T> {
    /// Builds over `points` (copied, sorted by bucket; stable) for queries of radius up to
    /// `radius`. Same contract as [`HashGrid::build`].
    pub fn from_points(points: &[T], radius: f32) -> HashGrid<T> {
        let buckets = bucket_count(points.len());
        Self::from_points_with_buckets(points, radius, buckets)
    }

    fn from_points_with_buckets(points: &[T], radius: f32, buckets: usize) -> HashGrid<T> {
        Self::from_chunks_with_buckets(vec![points], radius, buckets)
    }

    /// Builds over the concatenation of `chunks`, consuming them one by one, so that the
    /// peak memory is the sorted copy plus the chunks not yet moved (the memory-efficient
    /// VCM builds its grid from per-row vertex lists this way). Same order and contract
    /// as [`HashGrid::from_points`] over the concatenation.
    pub fn from_chunks<C: AsRef<[T]> + Send + Sync>(chunks: Vec<C>, radius: f32) -> HashGrid<T> {
        let n: usize = chunks.iter().map(|c| c.as_ref().len()).sum();
        Self::from_chunks_with_buckets(chunks, radius, bucket_count(n))
    }

    fn from_chunks_with_buckets<C: AsRef<[T]> + Send + Sync>(
        chunks: Vec<C>,
        radius: f32,
        buckets: usize,
    ) -> HashGrid<T> {
        let mut grid = Self::empty(radius);
        grid.fill(&chunks, radius, buckets, |p: &T, _| *p);
        grid
    }
}

impl<T: Copy + Send + Sync> Default for HashGrid<T> {
    /// A grid with no points.
    fn default() -> Self {
        Self::empty(0.0)
    }
}

impl<T: Copy + Send + Sync> HashGrid<T> {
    /// Rebuilds the grid in place over the concatenation of `chunks`, storing
    /// `convert(point, global_index)` for each point (`global_index` counts points across
    /// the chunks in order), for queries of radius up to `radius`. The grid's buffers are
    /// reused: rebuilding every iteration allocates nothing once they are large enough.
    /// Same order and contract as [`HashGrid::from_points`] over the concatenation.
    pub fn rebuild_from<S: GridPoint, C: AsRef<[S]> + Sync>(
        &mut self,
        chunks: &[C],
        radius: f32,
        convert: impl Fn(&S, u32) -> T + Sync,
    ) {
        let n: usize = chunks.iter().map(|c| c.as_ref().len()).sum();
        self.fill(chunks, radius, bucket_count(n), convert);
    }

    /// A grid with no points.
    fn empty(radius: f32) -> HashGrid<T> {
        HashGrid {
            radius,
            radius_sq: 0.0,
            reach: 0.0,
            inv_cell: 0.0,
            bucket_mask: 0,
            starts: Vec::new(),
            entries: Vec::new(),
            positions: Vec::new(),
            ids: Vec::new(),
            keys: Vec::new(),
        }
    }

    /// The query radius the grid was built for (as passed to [`HashGrid::build`]).
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// Number of stored points: those with finite coordinates (0 if the radius was invalid).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no point is stored, in which case every query finds nothing.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The cells a query at `q` must read (see the module documentation).
    #[inline(always)]
    fn candidate_cells(&self, q: Vec3) -> Cells {
        if self.entries.is_empty() || q.is_nan() {
            return Cells::Nothing;
        }
        if !self.reach.is_finite() {
            return Cells::Everything;
        }
        // `q` has no NaN and `reach` is finite, so no NaN arises below.
        let (lo, hi, pair) = simd::cell_box(q, self.reach, self.inv_cell);
        if pair {
            return Cells::Pair(lo);
        }
        let span = |a: usize| i64::from(hi[a]) - i64::from(lo[a]) + 1;
        if span(0) > MAX_CELLS_PER_AXIS
            || span(1) > MAX_CELLS_PER_AXIS
            || span(2) > MAX_CELLS_PER_AXIS
        {
            // Degenerate set-up (see the module documentation): scan everything, still exact.
            return Cells::Everything;
        }
        Cells::Box(lo, hi)
    }

    /// The fast path: the cells `lo..=hi` as bucket ranges `(first, last)`, one per y and
    /// pair of z-rows (see [`bucket_of`]), when no two ranges share a bucket and none wraps
    /// around the bucket table; `None` otherwise (then
    /// [`HashGrid::bucket_runs`] sorts the bucket ids to visit each bucket once).
    #[inline(always)]
    fn bucket_rows(
        &self,
        lo: [i32; 3],
        hi: [i32; 3],
        rows: &mut [(u32, u32); MAX_FAST_CELLS],
    ) -> Option<usize> {
        if hi[0] - lo[0] == 1 && hi[1] - lo[1] == 1 && hi[2] - lo[2] == 1 {
            return self.bucket_rows_2x2x2(lo, rows);
        }
        self.bucket_rows_general(lo, hi, rows)
    }

    /// [`HashGrid::bucket_rows`] for any box of up to 3 x 3 x 3 cells.
    #[inline(always)]
    fn bucket_rows_general(
        &self,
        lo: [i32; 3],
        hi: [i32; 3],
        rows: &mut [(u32, u32); MAX_FAST_CELLS],
    ) -> Option<usize> {
        let extra_x = 2 * (hi[0] - lo[0]) as u32;
        let mut m = 0;
        // The z-rows lo..=hi, grouped by row pair (see `bucket_of`): each (y, pair) is one
        // range from the first cell (lowest x and z) to the last (highest x and z). Where
        // only one row of a pair is needed, the range also covers the other row's cells
        // between them: extra candidates, never missed or repeated points.
        let mut z = lo[2];
        loop {
            let z_last = if z & 1 == 0 { (z + 1).min(hi[2]) } else { z };
            for y in lo[1]..=hi[1] {
                let first = bucket_of([lo[0], y, z], self.bucket_mask);
                let last = first + extra_x + (z_last - z) as u32;
                if u64::from(last) > self.bucket_mask {
                    return None;
                }
                for &(a, b) in &rows[..m] {
                    if first <= b && a <= last {
                        return None;
                    }
                }
                if m == MAX_ROWS {
                    return None;
                }
                rows[m] = (first, last);
                m += 1;
            }
            if z_last >= hi[2] {
                break;
            }
            z = z_last + 1;
        }
        Some(m)
    }

    /// [`HashGrid::bucket_rows`] for the usual query, two cells along every axis, without
    /// its loops: the same ranges in the same order (z-row pairs ascending, then y), from
    /// straight-line code whose only data-dependent choice (whether the two z-rows form one
    /// pair) selects values instead of branching.
    #[inline(always)]
    fn bucket_rows_2x2x2(
        &self,
        lo: [i32; 3],
        rows: &mut [(u32, u32); MAX_FAST_CELLS],
    ) -> Option<usize> {
        let [x, y, z] = lo;
        // z even: rows z and z + 1 are one pair, read as one range of 2 x-cells times 2
        // rows per y (last = first + 3). z odd: row z ends its pair and row z + 1 starts
        // the next, each a range of 2 x-cells with the other row's cell between (last =
        // first + 2), per y.
        let odd = (z & 1) as u32;
        let r0 = bucket_of([x, y, z], self.bucket_mask);
        let r1 = bucket_of([x, y + 1, z], self.bucket_mask);
        let r2 = bucket_of([x, y, z + 1], self.bucket_mask);
        let r3 = bucket_of([x, y + 1, z + 1], self.bucket_mask);
        let first = [r0, r1, r2, r3];
        let width = 3 - odd;
        let ranges: [(u32, u32); 4] = std::array::from_fn(|i| (first[i], first[i] + width));
        let bad = simd::overlapping_2x2x2(first, width, odd == 1);
        // The last bucket read (for z even the ranges 2 and 3 are not used).
        let used_last = ranges[2].1.max(ranges[3].1) & 0u32.wrapping_sub(odd);
        let worst = ranges[0].1.max(ranges[1].1).max(used_last);
        if bad | (u64::from(worst) > self.bucket_mask) {
            return None;
        }
        rows[..4].copy_from_slice(&ranges);
        Some(2 + 2 * odd as usize)
    }

    /// The buckets of the cells `lo..=hi` as runs of consecutive bucket ids `(first, last)`,
    /// each bucket in exactly one run.
    fn bucket_runs(
        &self,
        lo: [i32; 3],
        hi: [i32; 3],
        runs: &mut [(u32, u32); MAX_FAST_CELLS],
    ) -> usize {
        let mut ids = [0u32; MAX_FAST_CELLS];
        let mut n = 0;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    ids[n] = bucket_of([x, y, z], self.bucket_mask);
                    n += 1;
                }
            }
        }
        let ids = &mut ids[..n];
        ids.sort_unstable();
        let mut m = 0;
        let mut i = 0;
        while i < ids.len() {
            let first = ids[i];
            let mut last = first;
            i += 1;
            while i < ids.len() && ids[i] <= last + 1 {
                last = ids[i];
                i += 1;
            }
            runs[m] = (first, last);
            m += 1;
        }
        m
    }

    /// Calls `f(point)` exactly once for every stored point within `r` of `q` (<= r^2,
    /// squared distance compared), for any `r` up to the radius the grid was built for
    /// (larger values are clamped to it), in an order fixed by the grid and the query (row
    /// by row of candidate cells, each row in sorted order). Returns the number of
    /// candidates examined. Does not allocate.
    pub fn query_within(&self, q: Vec3, r: f32, f: impl FnMut(&T)) -> usize {
        let mut s = self.search(q, r);
        self.finish(&mut s, f)
    }

    /// The search [`HashGrid::query_within`] runs: [`HashGrid::finish`] on it calls back
    /// with the points within `r` of `q`. For callers that hold on to the search between
    /// finding the candidates and visiting them; none of the staged path's prefetches.
    #[inline(always)]
    pub fn search(&self, q: Vec3, r: f32) -> Search {
        let mut s = Search::default();
        self.plan_quietly(q, r, &mut s);
        s
    }

    /// [`HashGrid::plan_into`] without the prefetches. Only `spans[..len]` are meaningful
    /// afterwards; the rest keeps whatever it held.
    #[inline(always)]
    fn plan_quietly(&self, q: Vec3, r: f32, s: &mut Search) {
        s.q = q;
        s.r2 = if r >= self.radius {
            self.radius_sq
        } else {
            r * r
        };
        s.len = 0;
        s.stage = Stage::Ranges;
        s.n_hits = 0;
        s.examined = 0;
        match self.candidate_cells(q) {
            Cells::Nothing => {}
            Cells::Everything => {
                s.spans[0] = (0, self.entries.len() as u32);
                s.len = 1;
            }
            Cells::Pair(lo) => {
                s.stage = Stage::Buckets;
                let m = match self.bucket_rows_2x2x2(lo, &mut s.spans) {
                    Some(m) => m,
                    None => {
                        let hi = lo.map(|c| c + 1);
                        self.bucket_runs(lo, hi, &mut s.spans)
                    }
                };
                s.len = m as u8;
            }
            Cells::Box(lo, hi) => {
                s.stage = Stage::Buckets;
                let m = match self.bucket_rows(lo, hi, &mut s.spans) {
                    Some(m) => m,
                    None => self.bucket_runs(lo, hi, &mut s.spans),
                };
                s.len = m as u8;
            }
        }
    }

    /// [`HashGrid::resolve`] without the prefetches. Empty ranges are dropped (about half
    /// of them: points on a plane fill one row of a pair of cells), without a branch, so
    /// that the scans meet no empty range at random.
    #[inline(always)]
    fn resolve_quietly(&self, s: &mut Search) {
        if s.stage == Stage::Buckets {
            let n = s.len as usize;
            let mut m = 0;
            if n <= 4 {
                // Four fixed steps (no loop exit to mispredict: two or four runs come at
                // random), missing runs reading the first one's and counting nothing. The
                // runs are copied first: the ranges overwrite them as they go.
                let runs: [(u32, u32); 4] = [s.spans[0], s.spans[1], s.spans[2], s.spans[3]];
                for i in 0..4 {
                    let (first, last) = runs[if i < n { i } else { 0 }];
                    let range = (self.starts[first as usize], self.starts[last as usize + 1]);
                    s.spans[m] = range;
                    m += usize::from((i < n) & (range.0 < range.1));
                }
            } else {
                for i in 0..n {
                    let (first, last) = s.spans[i];
                    let range = (self.starts[first as usize], self.starts[last as usize + 1]);
                    s.spans[m] = range;
                    m += usize::from(range.0 < range.1);
                }
            }
            s.len = m as u8;
            s.stage = Stage::Ranges;
        }
    }

    /// Last stage: calls `f(point)` for every stored point within the radius, as
    /// [`HashGrid::query_within`] does; returns the number of candidates examined.
    #[inline]
    pub fn finish(&self, s: &mut Search, mut f: impl FnMut(&T)) -> usize {
        if s.stage == Stage::Hits {
            for &i in &s.hits[..s.n_hits as usize] {
                f(&self.entries[i as usize]);
            }
            return s.examined as usize;
        }
        self.resolve_quietly(s);
        let mut examined = 0;
        for &(a, b) in &s.spans[..s.len as usize] {
            examined += self.visit(a as usize..b as usize, s.q, s.r2, &mut f);
        }
        examined
    }

    /// Tests the entries in `range` against the query ball; returns how many were tested.
    #[inline(always)]
    fn visit(&self, range: Range<usize>, q: Vec3, r2: f32, f: &mut impl FnMut(&T)) -> usize {
        let start = range.start;
        let positions = &self.positions[range];
        for (k, p) in positions.iter().enumerate() {
            if (*p - q).length_squared() <= r2 {
                f(&self.entries[start + k]);
            }
        }
        positions.len()
    }
}
