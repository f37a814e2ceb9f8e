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

use std::ops::Range;

use rayon::prelude::*;

use crate::math::Vec3;
use crate::memory::reserve_huge;

/// Builds with at least this many points compute cell hashes in parallel.
const PAR_THRESHOLD: usize = 1 << 13;
/// Partitions of the build's radix pass: at most this many, ...
const MAX_PARTITIONS: usize = 1 << 10;
/// ... of at least this many buckets each (a partition's bucket table, 32 KB, and its
/// points stay in L2). Fewer partitions mean fewer output runs for the first pass to
/// write at once: 4096 buckets (512 partitions on smallvcm-2, 1536 runs a task) took the
/// two passes 15.2 ms an iteration at two threads, 8192 13.2 ms (smallvcm-1: 16.0 and
/// 14.8 ms), measured; 16384 about the same.
const MIN_PARTITION_BUCKETS: usize = 1 << 13;
/// Partitions sorted per rayon task in the build's second pass.
const PARTS_PER_TASK: usize = 16;

/// Partitions for a table of `buckets` (a power of two): a power of two dividing it.
fn partitions(buckets: usize) -> usize {
    (buckets / MIN_PARTITION_BUCKETS).clamp(1, MAX_PARTITIONS)
}

/// Minimum number of points per rayon task when hashing in parallel.
const PAR_MIN_LEN: usize = 1 << 12;
/// [`HashGrid::resolve`] prefetches the positions of each range at its first candidate,
/// at every `RANGE_PREFETCH_STEP`-th from it (5 positions are 60 bytes: less than a line,
/// so no line is skipped) up to [`RANGE_PREFETCHES`] of them, and at its last candidate:
/// every line of a range of up to 20 candidates. Ranges hold 6-7 candidates on average on
/// smallvcm-2 (2.1-2.2 lines), one in eight more than 10; prefetching only the first and
/// the last candidate's lines left the scan waiting for the others: the camera pass took
/// 184 ms an iteration at two threads, 169 ms with these (181 ms with two prefetches
/// fewer, the same with more), measured.
const RANGE_PREFETCH_STEP: usize = 5;
/// See [`RANGE_PREFETCH_STEP`].
const RANGE_PREFETCHES: usize = 4;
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

/// The cells of `q - reach` and `q + reach` ([`cell_of`] of each, the same values), and
/// whether the box they span is two cells along every axis (the usual query), with
/// SSE4.1 where the build has it: one vector floor and conversion for all six
/// coordinates instead of six scalar ones with their saturation tests.
#[inline(always)]
fn cell_box(q: Vec3, reach: f32, inv_cell: f32) -> ([i32; 3], [i32; 3], bool) {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse4.1"))]
    {
        use std::arch::x86_64::*;
        // SAFETY: the build enables SSE4.1 (the `cfg` above); the operations only compute.
        unsafe {
            let q4 = _mm_set_ps(0.0, q.z, q.y, q.x);
            let (r4, inv4) = (_mm_set1_ps(reach), _mm_set1_ps(inv_cell));
            // floor(v * inv) per lane, then `as i32`: cvttps2dq gives i32::MIN for anything
            // out of range, which is `as`'s answer below the range; at or above 2^31 `as`
            // gives i32::MAX, the bitwise complement, which the comparison's all-ones mask
            // makes with an exclusive or. (NaN, which `as` turns into 0, cannot occur: `q`
            // has none and `reach` is finite.)
            let cells = |v: __m128| {
                let c = _mm_floor_ps(_mm_mul_ps(v, inv4));
                let big = _mm_castps_si128(_mm_cmpge_ps(c, _mm_set1_ps(2_147_483_648.0)));
                _mm_xor_si128(_mm_cvttps_epi32(c), big)
            };
            let (lo, hi) = (cells(_mm_sub_ps(q4, r4)), cells(_mm_add_ps(q4, r4)));
            // hi - lo wraps in i32 but equals 1 only where the exact difference does (hi >=
            // lo); lane 3 (0 - 0) never does.
            let ones = _mm_cmpeq_epi32(_mm_sub_epi32(hi, lo), _mm_set1_epi32(1));
            let pair = _mm_movemask_ps(_mm_castsi128_ps(ones)) & 7 == 7;
            let (mut l, mut h) = ([0i32; 4], [0i32; 4]);
            _mm_storeu_si128(l.as_mut_ptr().cast(), lo);
            _mm_storeu_si128(h.as_mut_ptr().cast(), hi);
            ([l[0], l[1], l[2]], [h[0], h[1], h[2]], pair)
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse4.1")))]
    {
        let reach = Vec3::splat(reach);
        let (lo, hi) = (cell_of(q - reach, inv_cell), cell_of(q + reach, inv_cell));
        let pair = (0..3).all(|a| i64::from(hi[a]) - i64::from(lo[a]) == 1);
        (lo, hi, pair)
    }
}

/// Whether two of the bucket ranges `(first[i], first[i] + width)` of
/// [`HashGrid::bucket_rows_2x2x2`] share a bucket: ranges 0 and 1, or with `odd` any two of
/// the four. Each pair, `(a.0 <= b.1) & (b.0 <= a.1)`, is `|a.0 - b.0| <= width` (the
/// ranges have one width and the table's ids leave room for it below `u32::MAX`): with
/// AVX2 the six differences in one vector instead of twelve scalar comparisons.
#[inline(always)]
fn overlapping_2x2x2(first: [u32; 4], width: u32, odd: bool) -> bool {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        use std::arch::x86_64::*;
        // SAFETY: the build enables AVX2 (the `cfg` above); the operations only compute
        // (the permutes read lanes 0-3, the ones the cast defines).
        unsafe {
            let [r0, r1, r2, r3] = first.map(|r| r as i32);
            let x = _mm256_castsi128_si256(_mm_setr_epi32(r0, r1, r2, r3));
            // Pairs (0,1) (0,2) (0,3) (1,2) (1,3) (2,3), and (1,3) (2,3) again as filler.
            let a = _mm256_permutevar8x32_epi32(x, _mm256_setr_epi32(0, 0, 0, 1, 1, 2, 1, 2));
            let b = _mm256_permutevar8x32_epi32(x, _mm256_setr_epi32(1, 2, 3, 2, 3, 3, 3, 3));
            let d = _mm256_sub_epi32(_mm256_max_epu32(a, b), _mm256_min_epu32(a, b));
            let near = _mm256_cmpeq_epi32(_mm256_min_epu32(d, _mm256_set1_epi32(width as i32)), d);
            let bits = _mm256_movemask_ps(_mm256_castsi256_ps(near)) as u32;
            // Non-short-circuiting `&` and `|`: flags, not branches.
            (bits & 1 != 0) | ((bits & 0x3e != 0) & odd)
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    {
        let overlap = |a: u32, b: u32| (a <= b + width) & (b <= a + width);
        let odd_bad = overlap(first[0], first[2])
            | overlap(first[0], first[3])
            | overlap(first[1], first[2])
            | overlap(first[1], first[3])
            | overlap(first[2], first[3]);
        overlap(first[0], first[1]) | (odd_bad & odd)
    }
}

/// Bucket of cell `c`: a spatial hash of the pair of (y, z) rows the cell's row belongs to
/// (rows z = 2k and 2k + 1 of one y form pair (y, k); computed in `i64`, wrapping, mixed by
/// a Fibonacci multiply so that the masked bits depend on all bits), plus `2 x + (z & 1)`.
/// The cells of a pair thus land in consecutive buckets, x-neighbours two apart with the
/// other row's cell between them, and the counting sort lays them out contiguously: a
/// query whose two z-rows form one pair reads its four cells of that y as one range of
/// memory (three table and position lines per query on average instead of four).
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

/// Hints the processor to load the cache line holding `p` (never faults, whatever `p`).
#[inline(always)]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint; it never faults, whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Prefetches the first `max_lines` cache lines of `items` (for callers outside the grid
/// that know what they will read soon).
#[inline(always)]
pub(crate) fn prefetch_slice<T>(items: &[T], max_lines: usize) {
    prefetch_range(items, 0, items.len(), max_lines);
}

/// Prefetches the cache lines of `items[a..b]`, at most `max_lines` of them.
#[inline(always)]
fn prefetch_range<T>(items: &[T], a: usize, b: usize, max_lines: usize) {
    if a >= b {
        return;
    }
    prefetch_lines(items.as_ptr().wrapping_add(a), b - a, max_lines);
}

/// Prefetches the first `max_lines` cache lines holding `count` items from `p`, counting
/// the partial lines at both ends (an item may straddle two lines).
#[inline(always)]
fn prefetch_lines<T>(p: *const T, count: usize, max_lines: usize) {
    let start = p as usize;
    let bytes = count * std::mem::size_of::<T>();
    if bytes == 0 {
        return;
    }
    let first = start & !63;
    let lines = (((start + bytes - 1) & !63) - first) / 64 + 1;
    for line in 0..lines.min(max_lines) {
        prefetch(p.cast::<u8>().wrapping_add(first + line * 64 - start));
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

    /// The counting sort behind every constructor (see [`HashGrid::rebuild_from`]).
    fn fill<S: GridPoint, C: AsRef<[S]> + Sync>(
        &mut self,
        chunks: &[C],
        radius: f32,
        buckets: usize,
        convert: impl Fn(&S, u32) -> T + Sync,
    ) {
        debug_assert!(buckets.is_power_of_two());
        let n: usize = chunks.iter().map(|c| c.as_ref().len()).sum();
        self.entries.clear();
        self.positions.clear();
        self.starts.clear();
        self.radius = radius;
        if !(radius > 0.0 && radius.is_finite()) || n == 0 || u32::try_from(n).is_err() {
            self.radius_sq = 0.0;
            self.reach = 0.0;
            self.inv_cell = 0.0;
            self.bucket_mask = 0;
            return;
        }
        let inv_cell = 1.0 / (2.0 * radius);
        let radius_sq = radius * radius;
        let mask = (buckets - 1) as u64;
        // Bucket of every finite point, u32::MAX for the others.
        let key = |p: &S| {
            let p = p.position();
            if p.is_finite() {
                bucket_of(cell_of(p, inv_cell), mask)
            } else {
                u32::MAX
            }
        };
        // Global index of each chunk's first point.
        let mut first = Vec::with_capacity(chunks.len());
        let mut total = 0u32;
        for c in chunks {
            first.push(total);
            total += c.as_ref().len() as u32;
        }
        self.ids.clear();
        reserve_huge(&mut self.ids, n);
        self.ids.resize(n, 0);
        {
            let mut parts: Vec<&mut [u32]> = Vec::with_capacity(chunks.len());
            let mut rest = &mut self.ids[..];
            for c in chunks {
                let (head, tail) = rest.split_at_mut(c.as_ref().len());
                parts.push(head);
                rest = tail;
            }
            chunks.par_iter().zip(parts).for_each(|(c, out)| {
                let c = c.as_ref();
                if c.len() >= PAR_THRESHOLD {
                    c.par_iter()
                        .with_min_len(PAR_MIN_LEN)
                        .zip(out.par_iter_mut())
                        .for_each(|(p, o)| *o = key(p));
                } else {
                    for (p, o) in c.iter().zip(out.iter_mut()) {
                        *o = key(p);
                    }
                }
            });
        }
        let ids = &self.ids;

        // Radix partitioning, then a counting sort per partition, both stable (points in
        // global index order), so the result is that of a serial counting sort for any
        // thread count. A direct counting sort scatters every point to a random slot of
        // the ~60 MB output (a cache miss per write on the machines we measure); here the
        // first pass streams into one sequential run per partition, and each partition's
        // output (a few hundred points) and bucket table (a few thousand buckets) stay in
        // cache while it is sorted.
        let parts = partitions(buckets);
        let shift = (buckets / parts).trailing_zeros();
        let tasks = if n >= PAR_THRESHOLD {
            rayon::current_num_threads().clamp(1, 64)
        } else {
            1
        };
        // Each task takes a contiguous range of the points (by global index).
        let per_task = n.div_ceil(tasks);
        // Histogram per (task, partition).
        let mut hist: Vec<Vec<u32>> = ids
            .par_chunks(per_task)
            .map(|range| {
                let mut h = vec![0u32; parts];
                for &b in range {
                    if b != u32::MAX {
                        h[(b >> shift) as usize] += 1;
                    }
                }
                h
            })
            .collect();
        // Exclusive offsets, partition-major then task: stable across tasks.
        let mut part_start = vec![0u32; parts + 1];
        let mut acc = 0u32;
        for p in 0..parts {
            part_start[p] = acc;
            for h in hist.iter_mut() {
                let c = h[p];
                h[p] = acc;
                acc += c;
            }
        }
        part_start[parts] = acc;
        let stored = acc as usize;
        // Pass 1: every stored point's entry, position and bucket, written to its
        // partition's part of the output arrays (the input is read in order; each
        // (task, partition) run is written in order).
        reserve_huge(&mut self.entries, stored);
        reserve_huge(&mut self.positions, stored);
        self.keys.clear();
        reserve_huge(&mut self.keys, stored);
        let (first, convert) = (&first, &convert);
        {
            /// An output array, written by several tasks at disjoint slots.
            struct Out<U>(*mut std::mem::MaybeUninit<U>);
            // SAFETY: tasks write disjoint slots (the offsets give every (task, partition)
            // pair its own run).
            unsafe impl<U> Send for Out<U> {}
            unsafe impl<U> Sync for Out<U> {}
            let out = Out(self.entries.spare_capacity_mut().as_mut_ptr());
            let out_pos = Out(self.positions.spare_capacity_mut().as_mut_ptr());
            let out_key = Out(self.keys.spare_capacity_mut().as_mut_ptr());
            let (out, out_pos, out_key) = (&out, &out_pos, &out_key);
            hist.par_iter_mut().enumerate().for_each(|(t, cursor)| {
                let (lo, hi) = (t * per_task, ((t + 1) * per_task).min(n));
                // The chunks overlapping the task's range of global indices.
                for (c, &base) in chunks.iter().zip(first) {
                    let c = c.as_ref();
                    let (a, b) = (base as usize, base as usize + c.len());
                    if b <= lo || a >= hi {
                        continue;
                    }
                    let from = lo.max(a);
                    for (g, point) in (from..hi.min(b)).zip(&c[from - a..]) {
                        let bucket = ids[g];
                        if bucket != u32::MAX {
                            let slot = &mut cursor[(bucket >> shift) as usize];
                            let k = *slot as usize;
                            // SAFETY: k < stored, and only this task writes its runs.
                            unsafe {
                                (*out.0.add(k)).write(convert(point, g as u32));
                                (*out_pos.0.add(k)).write(point.position());
                                (*out_key.0.add(k)).write(bucket);
                            }
                            *slot += 1;
                        }
                    }
                }
            });
            // SAFETY: pass 1 wrote every slot 0..stored of the three arrays exactly once.
            unsafe {
                self.entries.set_len(stored);
                self.positions.set_len(stored);
                self.keys.set_len(stored);
            }
        }
        // Pass 2: per partition, a stable counting sort of its part of the arrays (through
        // a small copy, in cache), and its buckets' starts.
        reserve_huge(&mut self.starts, buckets + 1);
        self.starts.resize(buckets + 1, 0);
        {
            let per_part = buckets / parts;
            let bounds = &part_start;
            let keys = &self.keys;
            // Each partition's slice of the starts, entries and positions, side by side.
            let mut pieces = Vec::with_capacity(parts);
            let (mut entries, mut positions) = (&mut self.entries[..], &mut self.positions[..]);
            for (p, starts) in self.starts[..buckets].chunks_mut(per_part).enumerate() {
                let len = (bounds[p + 1] - bounds[p]) as usize;
                let (e, e_rest) = std::mem::take(&mut entries).split_at_mut(len);
                let (q, q_rest) = std::mem::take(&mut positions).split_at_mut(len);
                (entries, positions) = (e_rest, q_rest);
                pieces.push((p, starts, e, q));
            }
            pieces
                .into_par_iter()
                .with_min_len(PARTS_PER_TASK)
                .for_each_init(
                    || (Vec::new(), Vec::new()),
                    |(cursor, copy): &mut (Vec<u32>, Vec<(T, Vec3)>), (p, starts, e, q)| {
                        let lo = bounds[p];
                        let part_keys = &keys[lo as usize..bounds[p + 1] as usize];
                        let first_bucket = (p * per_part) as u32;
                        // Counts, then exclusive prefix sums from the partition's start.
                        starts.fill(0);
                        for &b in part_keys {
                            starts[(b - first_bucket) as usize] += 1;
                        }
                        let mut acc = lo;
                        for x in starts.iter_mut() {
                            let c = *x;
                            *x = acc;
                            acc += c;
                        }
                        cursor.clear();
                        cursor.extend(starts.iter().map(|&x| x - lo));
                        copy.clear();
                        copy.extend(e.iter().copied().zip(q.iter().copied()));
                        for (&b, &(entry, position)) in part_keys.iter().zip(copy.iter()) {
                            let c = &mut cursor[(b - first_bucket) as usize];
                            e[*c as usize] = entry;
                            q[*c as usize] = position;
                            *c += 1;
                        }
                    },
                );
        }
        self.starts[buckets] = stored as u32;
        self.radius_sq = radius_sq;
        self.reach = reach_for(radius, radius_sq);
        self.inv_cell = inv_cell;
        self.bucket_mask = mask;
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
        let (lo, hi, pair) = cell_box(q, self.reach, self.inv_cell);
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
        let bad = overlapping_2x2x2(first, width, odd == 1);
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
        let mut s = Search::default();
        self.plan_quietly(q, r, &mut s);
        self.finish(&mut s, f)
    }

    /// Stage 1 of a range search in stages (the same points, in the same order, as
    /// [`HashGrid::query_within`]): finds the candidate buckets of a search at `q` with
    /// radius `r` and starts loading their bucket-table entries. Then, each a while after
    /// the previous one so that its cache misses overlap other work,
    /// [`HashGrid::resolve`], optionally [`HashGrid::prefetch_hits`], and
    /// [`HashGrid::finish`].
    #[inline]
    pub fn plan(&self, q: Vec3, r: f32) -> Search {
        let mut s = Search::default();
        self.plan_into(q, r, &mut s);
        s
    }

    /// [`HashGrid::plan`] into an existing search (whatever it held before), which saves
    /// building and copying a fresh one (a few hundred bytes) per query.
    #[inline]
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

    /// Stage 2: looks the buckets up in the table (loaded by now if [`HashGrid::plan`] ran
    /// a while ago) and starts loading the candidates' positions.
    #[inline]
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

    /// Optional stage 3 (after [`HashGrid::resolve`]): tests the candidates' positions,
    /// starts loading the entries within the radius and notes them (up to [`MAX_HITS`]),
    /// so that [`HashGrid::finish`] reads only those instead of testing every candidate
    /// again.
    #[inline]
    pub fn prefetch_hits(&self, s: &mut Search) {
        if s.stage != Stage::Ranges {
            return;
        }
        #[cfg(all(
            target_arch = "x86_64",
            target_feature = "avx2",
            target_feature = "bmi2"
        ))]
        if s.len <= 4 {
            // SAFETY: the build enables AVX2 and BMI2 (the `cfg` above).
            unsafe { self.prefetch_hits_avx2(s) };
            return;
        }
        self.prefetch_hits_scalar(s);
    }

    /// [`HashGrid::prefetch_hits`], a candidate at a time.
    #[inline(always)]
    fn prefetch_hits_scalar(&self, s: &mut Search) {
        let mut n = 0usize;
        let mut examined = 0u32;
        // The query in registers (the stores to `hits` would otherwise make it reload them
        // for every candidate), and the entries prefetched after the scan, so that the scan
        // carries no address arithmetic for them.
        let (q, r2) = (s.q, s.r2);
        let mut hits = [0u32; MAX_HITS];
        for &(a, b) in &s.spans[..s.len as usize] {
            // A slice per range: one bounds check a range instead of one a candidate.
            let candidates = self.positions.get(a as usize..b as usize).unwrap_or(&[]);
            for (k, p) in candidates.iter().enumerate() {
                if (*p - q).length_squared() <= r2 {
                    let i = a + k as u32;
                    // The first and the last byte of the entry: both lines of one that
                    // straddles two.
                    let e = self.entries.as_ptr().wrapping_add(i as usize);
                    prefetch(e);
                    prefetch(e.cast::<u8>().wrapping_add(std::mem::size_of::<T>() - 1));
                    if n < MAX_HITS {
                        hits[n] = i;
                    }
                    n += 1;
                }
            }
            examined += b - a;
        }
        s.hits = hits;
        if n <= MAX_HITS {
            s.n_hits = n as u8;
            s.examined = examined;
            s.stage = Stage::Hits;
        }
    }

    /// [`HashGrid::prefetch_hits`] for up to four ranges, eight candidates at a time: the
    /// same hits in the same order, from one vector test per eight candidates instead of
    /// a branch per candidate (the scalar scan's unpredictable branches, the distance test
    /// and the exit of each short range's loop, were a third of all mispredictions).
    ///
    /// Per group of up to eight candidates: masked loads of their positions (lanes past
    /// the range read no memory), transposed to one vector per coordinate, the squared
    /// distance in the scalar test's operations (so the same bits), and the indices of
    /// those within the radius packed to the front (BMI2's `pext` builds the permutation)
    /// and appended. The entries of a group's first two hits are prefetched with
    /// addresses selected, not branched on (a group without hits prefetches a line of the
    /// stack); a group's further hits, rare, in a loop.
    #[cfg(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "bmi2"
    ))]
    #[inline(always)]
    unsafe fn prefetch_hits_avx2(&self, s: &mut Search) {
        use std::arch::x86_64::*;
        let (q, r2) = (s.q, _mm256_set1_ps(s.r2));
        let (qx, qy, qz) = (
            _mm256_set1_ps(q.x),
            _mm256_set1_ps(q.y),
            _mm256_set1_ps(q.z),
        );
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        // Positions as 24 floats x0 y0 z0 x1 ... z7 in three registers; each coordinate's
        // lanes gathered from the three by a permute each and two blends.
        let ix = [
            _mm256_setr_epi32(0, 3, 6, 0, 0, 0, 0, 0),
            _mm256_setr_epi32(0, 0, 0, 1, 4, 7, 0, 0),
            _mm256_setr_epi32(0, 0, 0, 0, 0, 0, 2, 5),
        ];
        let iy = [
            _mm256_setr_epi32(1, 4, 7, 0, 0, 0, 0, 0),
            _mm256_setr_epi32(0, 0, 0, 2, 5, 0, 0, 0),
            _mm256_setr_epi32(0, 0, 0, 0, 0, 0, 3, 6),
        ];
        let iz = [
            _mm256_setr_epi32(2, 5, 0, 0, 0, 0, 0, 0),
            _mm256_setr_epi32(0, 0, 0, 3, 6, 0, 0, 0),
            _mm256_setr_epi32(0, 0, 0, 0, 0, 1, 4, 7),
        ];
        let mut hits = [0u32; MAX_HITS + 8];
        let mut n = 0usize;
        let mut examined = 0u32;
        let positions = self.positions.as_ptr().cast::<f32>();
        let entries = self.entries.as_ptr();
        let last_byte = std::mem::size_of::<T>() - 1;
        for &(a, b) in &s.spans[..s.len as usize] {
            examined = examined.wrapping_add(b.wrapping_sub(a));
            let mut start = a;
            while start < b {
                let len = (b - start).min(8) as i32;
                // Lane j of register k holds float 8 k + j: it belongs to a candidate of
                // this group if it is one of the first 3 len floats.
                let floats = _mm256_set1_epi32(3 * len);
                let base = positions.wrapping_add(3 * start as usize);
                let m = [0, 1, 2].map(|k| {
                    let mask = _mm256_cmpgt_epi32(
                        floats,
                        _mm256_add_epi32(lane, _mm256_set1_epi32(8 * k)),
                    );
                    _mm256_maskload_ps(base.wrapping_add(8 * k as usize), mask)
                });
                let x = _mm256_blend_ps::<0b1100_0000>(
                    _mm256_blend_ps::<0b0011_1000>(
                        _mm256_permutevar8x32_ps(m[0], ix[0]),
                        _mm256_permutevar8x32_ps(m[1], ix[1]),
                    ),
                    _mm256_permutevar8x32_ps(m[2], ix[2]),
                );
                let y = _mm256_blend_ps::<0b1110_0000>(
                    _mm256_blend_ps::<0b0001_1000>(
                        _mm256_permutevar8x32_ps(m[0], iy[0]),
                        _mm256_permutevar8x32_ps(m[1], iy[1]),
                    ),
                    _mm256_permutevar8x32_ps(m[2], iy[2]),
                );
                let z = _mm256_blend_ps::<0b1110_0000>(
                    _mm256_blend_ps::<0b0001_1100>(
                        _mm256_permutevar8x32_ps(m[0], iz[0]),
                        _mm256_permutevar8x32_ps(m[1], iz[1]),
                    ),
                    _mm256_permutevar8x32_ps(m[2], iz[2]),
                );
                // `(p - q).length_squared()`: (dx dx + dy dy) + dz dz, no fused operations.
                let (dx, dy, dz) = (
                    _mm256_sub_ps(x, qx),
                    _mm256_sub_ps(y, qy),
                    _mm256_sub_ps(z, qz),
                );
                let d2 = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                    _mm256_mul_ps(dz, dz),
                );
                let inside = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(d2, r2)) as u32;
                let bits = inside & ((1u32 << len) - 1);
                // The lane numbers of the set bits, packed to the front, as bytes.
                let spread = _pdep_u64(u64::from(bits), 0x0101_0101_0101_0101) * 0xff;
                let order = _pext_u64(0x0706_0504_0302_0100, spread);
                let perm = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(order as i64));
                let ids = _mm256_add_epi32(perm, _mm256_set1_epi32(start as i32));
                let count = bits.count_ones() as usize;
                // Written at most MAX_HITS in: past it the search is rescanned by `finish`.
                let at = n.min(MAX_HITS);
                _mm256_storeu_si256(hits.as_mut_ptr().add(at).cast(), ids);
                let first = _mm256_cvtsi256_si32(ids) as u32 as usize;
                let second = _mm256_extract_epi32::<1>(ids) as u32 as usize;
                let idle = hits.as_ptr().cast::<u8>();
                let e0 = if count >= 1 {
                    entries.wrapping_add(first).cast::<u8>()
                } else {
                    idle
                };
                let e1 = if count >= 2 {
                    entries.wrapping_add(second).cast::<u8>()
                } else {
                    idle
                };
                prefetch(e0);
                prefetch(e0.wrapping_add(last_byte));
                prefetch(e1);
                prefetch(e1.wrapping_add(last_byte));
                if count > 2 {
                    for &i in &hits[at + 2..(at + count).min(MAX_HITS + 8)] {
                        let e = entries.wrapping_add(i as usize).cast::<u8>();
                        prefetch(e);
                        prefetch(e.wrapping_add(last_byte));
                    }
                }
                n += count;
                start = start.saturating_add(8);
            }
        }
        s.hits.copy_from_slice(&hits[..MAX_HITS]);
        if n <= MAX_HITS {
            s.n_hits = n as u8;
            s.examined = examined;
            s.stage = Stage::Hits;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    /// The next float up (towards +inf).
    fn next_up(x: f32) -> f32 {
        if x.is_nan() || x == f32::INFINITY {
            return x;
        }
        if x == 0.0 {
            return f32::from_bits(1);
        }
        let b = x.to_bits();
        f32::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
    }

    /// The next float down (towards -inf).
    fn next_down(x: f32) -> f32 {
        -next_up(-x)
    }

    fn brute(points: &[Vec3], q: Vec3, r: f32) -> Vec<usize> {
        let r2 = r * r;
        points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.is_finite() && (**p - q).length_squared() <= r2)
            .map(|(i, _)| i)
            .collect()
    }

    /// Compares a grid against brute force and checks the documented callback order.
    struct Checker<'a> {
        grid: &'a HashGrid,
        points: &'a [Vec3],
    }

    impl<'a> Checker<'a> {
        fn new(grid: &'a HashGrid, points: &'a [Vec3]) -> Self {
            let mut sorted_pos = vec![usize::MAX; points.len()];
            for (k, e) in grid.entries.iter().enumerate() {
                assert_eq!(
                    sorted_pos[e.index as usize],
                    usize::MAX,
                    "point stored twice"
                );
                sorted_pos[e.index as usize] = k;
            }
            Checker { grid, points }
        }

        /// Returns the number of hits.
        fn check(&self, q: Vec3) -> usize {
            let mut got = Vec::new();
            let examined = self.grid.query(q, |i| got.push(i));
            assert!(
                examined >= got.len(),
                "examined {examined} < hits {}",
                got.len()
            );
            // Callback order: fixed for a given grid and query.
            let mut again = Vec::new();
            self.grid.query(q, |i| again.push(i));
            assert_eq!(got, again, "query order is not deterministic at q={q:?}");
            // The staged search (with every prefetch stage) finds the same, in the same
            // order, with the same count.
            let mut staged = Vec::new();
            let r = self.grid.radius();
            let mut s = self.grid.plan(q, r);
            self.grid.resolve(&mut s);
            self.grid.prefetch_hits(&mut s);
            let examined_staged = self.grid.finish(&mut s, |e| staged.push(e.index as usize));
            assert_eq!(got, staged, "staged search differs at q={q:?}");
            assert_eq!(examined, examined_staged);
            // A search planned into one that held another (finished) search finds the
            // same.
            let mut reused = self.grid.plan(q + Vec3::splat(r * 3.0), r);
            self.grid.resolve(&mut reused);
            self.grid.prefetch_hits(&mut reused);
            self.grid.finish(&mut reused, |_| {});
            self.grid.plan_into(q, r, &mut reused);
            self.grid.resolve(&mut reused);
            self.grid.prefetch_hits(&mut reused);
            staged.clear();
            assert_eq!(
                self.grid
                    .finish(&mut reused, |e| staged.push(e.index as usize)),
                examined
            );
            assert_eq!(
                got, staged,
                "search planned into a used one differs at q={q:?}"
            );
            // Skipping the optional stages changes nothing either.
            let mut s = self.grid.plan(q, r);
            staged.clear();
            self.grid.finish(&mut s, |e| staged.push(e.index as usize));
            assert_eq!(
                got, staged,
                "staged search (plan, finish) differs at q={q:?}"
            );
            let n = got.len();
            got.sort_unstable();
            got.dedup();
            assert_eq!(got.len(), n, "index returned twice, q={q:?}");
            let want = brute(self.points, q, self.grid.radius());
            assert_eq!(
                got,
                want,
                "q={q:?} r={} (grid found {}, brute {})",
                self.grid.radius(),
                got.len(),
                want.len()
            );
            n
        }
    }

    fn bbox(points: &[Vec3]) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in points.iter().filter(|p| p.is_finite()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        (lo, hi)
    }

    fn pick(rng: &mut Rng, n: usize) -> usize {
        ((rng.next_f32() * n as f32) as usize).min(n - 1)
    }

    fn unit_dir(rng: &mut Rng) -> Vec3 {
        loop {
            let v = rng.next_vec3() * 2.0 - Vec3::ONE;
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }

    /// Queries inside the box, near stored points (at about distance r), on the box's
    /// corners and faces, 1 ulp and 1e-6 outside them, and far outside.
    fn queries(points: &[Vec3], r: f32, rng: &mut Rng, n_random: usize) -> Vec<Vec3> {
        let (lo, hi) = bbox(points);
        let ext = hi - lo;
        let center = (lo + hi) * 0.5;
        let finite: Vec<Vec3> = points.iter().copied().filter(|p| p.is_finite()).collect();
        let mut qs = Vec::new();
        for _ in 0..n_random {
            qs.push(lo + ext * rng.next_vec3());
            let p = finite[pick(rng, finite.len())];
            qs.push(p + unit_dir(rng) * r * (0.5 + rng.next_f32()));
            // Exactly r away along an axis (exact when the addition is).
            let axis = pick(rng, 3);
            let mut q = p;
            q[axis] += if rng.next_f32() < 0.5 { r } else { -r };
            qs.push(q);
            qs.push(p);
        }
        let nudges = |x: f32, outward: f32| -> Vec<f32> {
            let ulp_out = if outward > 0.0 {
                next_up(x)
            } else {
                next_down(x)
            };
            vec![
                x,
                ulp_out,
                x + outward * 1e-6,
                x + outward * 1e-6 * x.abs().max(1.0),
                x + outward * r,
                x + outward * 2.0 * r,
                x + outward * (1000.0 * ext.max_element() + 10.0),
                outward * 1e30,
            ]
        };
        // Corners, perturbed outwards along each subset of axes.
        for c in 0..8 {
            let corner = Vec3::new(
                if c & 1 == 0 { lo.x } else { hi.x },
                if c & 2 == 0 { lo.y } else { hi.y },
                if c & 4 == 0 { lo.z } else { hi.z },
            );
            let out = (corner - center).signum();
            for k in 0..8 {
                for m in 1..8u32 {
                    let mut q = corner;
                    for a in 0..3 {
                        if m & (1 << a) != 0 {
                            q[a] = nudges(corner[a], out[a])[k];
                        }
                    }
                    qs.push(q);
                }
            }
        }
        // Faces: a random point of each face, pushed out along the face normal.
        for axis in 0..3 {
            for side in 0..2 {
                for _ in 0..4 {
                    let base = lo + ext * rng.next_vec3();
                    let (x, out) = if side == 0 {
                        (lo[axis], -1.0)
                    } else {
                        (hi[axis], 1.0)
                    };
                    for v in nudges(x, out) {
                        let mut q = base;
                        q[axis] = v;
                        qs.push(q);
                    }
                }
            }
        }
        // Far away in random directions, and non-finite queries.
        for _ in 0..16 {
            let d = unit_dir(rng);
            qs.push(center + d * (ext.max_element() * 10.0 + 1.0));
            qs.push(center + d * 1e20);
        }
        qs.push(Vec3::splat(f32::INFINITY));
        qs.push(Vec3::new(f32::NEG_INFINITY, center.y, center.z));
        qs.push(Vec3::new(f32::NAN, center.y, center.z));
        qs
    }

    /// Checks several bucket counts (default and collision-heavy) against brute force.
    fn check_set(points: &[Vec3], radii: &[f32], seed: u64) {
        for (ri, &r) in radii.iter().enumerate() {
            let mut rng = Rng::new(seed, ri as u64, 7);
            let qs = queries(points, r, &mut rng, 150);
            let default = HashGrid::build(points, r);
            assert_eq!(
                default.starts.len(),
                points.len().next_power_of_two() + 1,
                "bucket count"
            );
            let mut hits = 0;
            for grid in [
                default,
                HashGrid::build_with_buckets(points, r, 1),
                HashGrid::build_with_buckets(points, r, 4),
            ] {
                let checker = Checker::new(&grid, points);
                for &q in &qs {
                    hits += checker.check(q);
                }
            }
            assert!(hits > 0, "test set found nothing for r={r}");
        }
    }

    const RADII: [f32; 7] = [0.01, 0.05, 0.1, 0.25, 0.3, 1.0, 4.0];

    #[test]
    fn uniform_box_matches_brute_force() {
        let mut rng = Rng::new(1, 0, 0);
        let lo = Vec3::new(-1.5, 0.25, 3.0);
        let size = Vec3::new(3.0, 2.0, 1.0);
        let points: Vec<Vec3> = (0..1500).map(|_| lo + size * rng.next_vec3()).collect();
        check_set(&points, &RADII, 10);
    }

    #[test]
    fn clustered_points_match_brute_force() {
        let mut rng = Rng::new(2, 0, 0);
        let centers: Vec<Vec3> = (0..8)
            .map(|_| rng.next_vec3() * 4.0 - Vec3::splat(2.0))
            .collect();
        let points: Vec<Vec3> = (0..1500)
            .map(|_| {
                let c = centers[pick(&mut rng, centers.len())];
                // Roughly Gaussian, sigma ~ 0.03.
                let g = (rng.next_vec3() + rng.next_vec3() + rng.next_vec3()) - Vec3::splat(1.5);
                c + g * 0.06
            })
            .collect();
        check_set(&points, &RADII, 20);
    }

    #[test]
    fn planar_points_match_brute_force() {
        // Walls of a Cornell-like box: each point has one coordinate pinned to a wall.
        let mut rng = Rng::new(3, 0, 0);
        let walls = [(0, -1.0f32), (0, 1.0), (1, 0.0), (1, 1.99), (2, -0.3)];
        let points: Vec<Vec3> = (0..1500)
            .map(|_| {
                let (axis, v) = walls[pick(&mut rng, walls.len())];
                let mut p = rng.next_vec3() * 2.0 - Vec3::ONE;
                p.y = (p.y + 1.0) * 0.995;
                p[axis] = v;
                p
            })
            .collect();
        check_set(&points, &RADII, 30);
    }

    #[test]
    fn points_on_cell_boundaries_match_brute_force() {
        let mut rng = Rng::new(4, 0, 0);
        for &r in &[0.25f32, 0.125, 0.1, 0.3, 1.0] {
            let cell = 2.0 * r;
            // Lattice points at multiples of r (cell boundaries and cell centres), tiny
            // offsets around zero, and a few random ones.
            let mut points = Vec::new();
            for i in -3..=3 {
                for j in -3..=3 {
                    for k in -2..=2 {
                        points.push(Vec3::new(i as f32, j as f32, k as f32) * r);
                        points.push(Vec3::new(i as f32 * cell, j as f32 * cell, k as f32 * cell));
                    }
                }
            }
            let tiny = r * (-26f32).exp2();
            for &t in &[
                tiny,
                -tiny,
                1e-9,
                -1e-9,
                f32::from_bits(1),
                -f32::from_bits(1),
            ] {
                points.push(Vec3::new(t, 0.0, 0.0));
                points.push(Vec3::new(t, t, -t));
                points.push(Vec3::new(0.0, t, cell));
            }
            for _ in 0..300 {
                points.push((rng.next_vec3() * 6.0 - Vec3::splat(3.0)) * r);
            }
            let grid = HashGrid::build(&points, r);
            let checker = Checker::new(&grid, &points);
            let mut qs = queries(&points, r, &mut rng, 100);
            // Queries on lattice points and on boundaries +- r, +- 1 ulp.
            for i in -4..=4 {
                for j in -2..=2 {
                    let b = i as f32 * cell;
                    for x in [
                        b,
                        b + r,
                        b - r,
                        next_up(b + r),
                        next_down(b - r),
                        b + 0.5 * r,
                    ] {
                        qs.push(Vec3::new(x, j as f32 * r, 0.0));
                        qs.push(Vec3::new(x, x, j as f32 * cell));
                    }
                }
            }
            let mut hits = 0;
            for &q in &qs {
                hits += checker.check(q);
            }
            assert!(hits > 0);
        }
    }

    #[test]
    fn rounding_edge_case_is_found() {
        // |q - p| is 1 + 2^-25 exactly, but fl(q.x - p.x) = 1 = r, so the f32 test passes;
        // the point lies in cell -1 while fl(q.x - r) = 0 lies in cell 0. Searching only
        // floor((q -+ r) / 2r) would miss it.
        let p = Vec3::new(-(-25f32).exp2(), 0.0, 0.0);
        let q = Vec3::new(1.0, 0.0, 0.0);
        assert!((p - q).length_squared() <= 1.0);
        assert_eq!(cell_of(p, 0.5)[0], -1);
        assert_eq!(cell_of(q - Vec3::ONE, 0.5)[0], 0);
        let points = [p, Vec3::new(5.0, 5.0, 5.0)];
        // Many buckets, so that a hash collision cannot hide a missed cell.
        for grid in [
            HashGrid::build(&points, 1.0),
            HashGrid::build_with_buckets(&points, 1.0, 1 << 16),
        ] {
            let mut got = Vec::new();
            grid.query(q, |i| got.push(i));
            assert_eq!(got, vec![0]);
        }
    }

    #[test]
    fn degenerate_radii_and_coordinates_match_brute_force() {
        let mut rng = Rng::new(5, 0, 0);
        // r * r underflows to zero: the f32 test accepts points well beyond r.
        let r = 1e-23f32;
        assert_eq!(r * r, 0.0);
        let points: Vec<Vec3> = (0..400).map(|_| rng.next_vec3() * 2e-22).collect();
        let grid = HashGrid::build(&points, r);
        let checker = Checker::new(&grid, &points);
        let mut hits = 0;
        for q in queries(&points, r, &mut rng, 50) {
            hits += checker.check(q);
        }
        assert!(hits > 0);

        // r * r overflows: every finite point matches, even from an infinite query.
        let r = 1e20f32;
        let points: Vec<Vec3> = (0..300).map(|_| rng.next_vec3() * 1e30).collect();
        let grid = HashGrid::build(&points, r);
        let checker = Checker::new(&grid, &points);
        for q in queries(&points, r, &mut rng, 20) {
            checker.check(q);
        }
        assert_eq!(checker.check(Vec3::splat(f32::INFINITY)), points.len());

        // Coordinates whose ulp exceeds the radius.
        let r = 0.1f32;
        let points: Vec<Vec3> = (0..400)
            .map(|_| Vec3::splat(1e7) + rng.next_vec3() * 64.0)
            .collect();
        let grid = HashGrid::build(&points, r);
        let checker = Checker::new(&grid, &points);
        let mut hits = 0;
        for q in queries(&points, r, &mut rng, 100) {
            hits += checker.check(q);
        }
        assert!(hits > 0);
    }

    /// The vector cell box equals `cell_of` of both corners, also where the conversion
    /// saturates (infinite and huge coordinates, both signs) and at float boundaries.
    #[test]
    fn cell_box_equals_the_scalar_cells() {
        let mut rng = Rng::new(11, 0, 0);
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            2_147_483_520.0,
            2_147_483_648.0,
            -2_147_483_648.0,
            -2_147_483_904.0,
            1e30,
            -1e30,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
        ];
        for i in 0..20_000 {
            let pick = |rng: &mut Rng| {
                if rng.next_f32() < 0.3 {
                    special[(rng.next_u32() as usize) % special.len()]
                } else {
                    (rng.next_f32() - 0.5) * 10f32.powi((rng.next_u32() % 24) as i32 - 6)
                }
            };
            let q = Vec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng));
            let reach = [0.0, 1e-3, 0.5, 3.0, 1e20][i % 5];
            let inv_cell = [1.0, 0.25, 1e3, 1e-20, 7.3][(i / 5) % 5];
            let r = Vec3::splat(reach);
            let (lo, hi) = (cell_of(q - r, inv_cell), cell_of(q + r, inv_cell));
            let pair = (0..3).all(|a| i64::from(hi[a]) - i64::from(lo[a]) == 1);
            assert_eq!(
                cell_box(q, reach, inv_cell),
                (lo, hi, pair),
                "q {q:?} reach {reach} inv_cell {inv_cell}"
            );
        }
    }

    /// The overlap test of the 2 x 2 x 2 fast path equals the pairwise range comparison,
    /// for ids near each other (where ranges overlap or just miss) and far apart.
    #[test]
    fn range_overlaps_equal_the_pairwise_test() {
        let mut rng = Rng::new(12, 0, 0);
        for i in 0..100_000 {
            let base = [0, 1 << 20, u32::MAX >> 1, u32::MAX - 64][i % 4];
            let spread = [4u32, 8, 1 << 16][(i / 4) % 3];
            let first: [u32; 4] = std::array::from_fn(|_| base + rng.next_u32() % spread);
            let odd = i % 2 == 1;
            let width = 3 - odd as u32;
            let overlap = |a: u32, b: u32| a <= b + width && b <= a + width;
            let mut want = overlap(first[0], first[1]);
            for (x, y) in [(0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
                want |= odd && overlap(first[x], first[y]);
            }
            assert_eq!(
                overlapping_2x2x2(first, width, odd),
                want,
                "{first:?} odd {odd}"
            );
        }
    }

    #[test]
    fn straight_line_rows_equal_the_general_loop() {
        // Every parity of the lowest cell, negative and saturated coordinates, and bucket
        // tables small enough that ranges overlap or run off the end of the table (both
        // must give up, so that the sorted runs are used instead).
        let mut rng = Rng::new(11, 0, 0);
        let mut given_up = [0usize; 2];
        for buckets in [1usize << 2, 1 << 3, 1 << 5, 1 << 10, 1 << 20] {
            let grid = HashGrid::build_with_buckets(&[Vec3::ZERO], 0.5, buckets);
            for k in 0..4000 {
                let lo = if k < 8 {
                    [
                        i32::MAX - 1 - (k & 1),
                        i32::MIN + (k >> 1 & 1),
                        -(k >> 2 & 1),
                    ]
                } else {
                    std::array::from_fn(|_| (rng.next_f32() * 64.0) as i32 - 32)
                };
                let hi = lo.map(|c| c + 1);
                let mut fast = [(7, 7); MAX_FAST_CELLS];
                let mut general = [(7, 7); MAX_FAST_CELLS];
                let a = grid.bucket_rows_2x2x2(lo, &mut fast);
                let b = grid.bucket_rows_general(lo, hi, &mut general);
                assert_eq!(a, b, "lo {lo:?}, {buckets} buckets");
                match a {
                    Some(m) => assert_eq!(fast[..m], general[..m], "lo {lo:?}"),
                    None => given_up[usize::from(buckets > 64)] += 1,
                }
            }
        }
        // The small tables exercised the giving up; the large ones hardly ever give up.
        assert!(given_up[0] > 1000, "{given_up:?}");
        assert!(given_up[1] < 100, "{given_up:?}");
    }

    #[test]
    fn staged_search_with_more_hits_than_it_notes() {
        // Queries within the radius of 0..=3 * MAX_HITS points: the staged search notes at
        // most MAX_HITS of them in `prefetch_hits` and scans again beyond; both ways it
        // must find exactly the brute-force set, in the plain query's order.
        let mut rng = Rng::new(21, 0, 0);
        let r = 0.1f32;
        for count in [0, 1, MAX_HITS - 1, MAX_HITS, MAX_HITS + 1, 3 * MAX_HITS] {
            let centre = Vec3::new(0.5, 0.5, 0.5);
            let mut points: Vec<Vec3> = (0..count)
                .map(|_| centre + (rng.next_vec3() - Vec3::splat(0.5)) * (r * 0.5))
                .collect();
            // Points just outside the radius, examined but never returned.
            points.extend((0..40).map(|k| centre + Vec3::new(r * 1.5 + k as f32 * 1e-3, 0.0, 0.0)));
            let grid = HashGrid::build(&points, r);
            let checker = Checker::new(&grid, &points);
            assert_eq!(checker.check(centre), count, "count {count}");
            let mut s = grid.plan(centre, r);
            grid.resolve(&mut s);
            grid.prefetch_hits(&mut s);
            assert_eq!(s.stage == Stage::Hits, count <= MAX_HITS, "count {count}");
        }
    }

    #[test]
    fn collisions_are_deduplicated() {
        let mut rng = Rng::new(6, 0, 0);
        let points: Vec<Vec3> = (0..200).map(|_| rng.next_vec3()).collect();
        let r = 0.05;
        // One bucket: every candidate cell maps to it, so a query must examine every point
        // exactly once.
        let grid = HashGrid::build_with_buckets(&points, r, 1);
        assert_eq!(grid.starts, vec![0, 200]);
        let checker = Checker::new(&grid, &points);
        for _ in 0..200 {
            let q = rng.next_vec3() * 1.2 - Vec3::splat(0.1);
            let mut calls = 0;
            assert_eq!(grid.query(q, |_| calls += 1), points.len());
            assert_eq!(calls, brute(&points, q, r).len());
            checker.check(q);
        }
        // Few points, many queries: the default grid has 2 buckets.
        let few = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.1, 0.0, 0.0)];
        let grid = HashGrid::build(&few, 0.1);
        assert_eq!(grid.starts.len(), 3);
        let checker = Checker::new(&grid, &few);
        for _ in 0..2000 {
            checker.check(rng.next_vec3() * 0.6 - Vec3::splat(0.3));
        }
        for buckets in [2, 8, 16] {
            let grid = HashGrid::build_with_buckets(&points, r, buckets);
            let checker = Checker::new(&grid, &points);
            for _ in 0..500 {
                checker.check(rng.next_vec3());
            }
        }
    }

    #[test]
    fn structure_is_a_stable_counting_sort() {
        let mut rng = Rng::new(7, 0, 0);
        let mut points: Vec<Vec3> = (0..1000).map(|_| rng.next_vec3() * 3.0).collect();
        points[10] = Vec3::new(f32::NAN, 0.0, 0.0);
        points[500] = Vec3::new(0.0, f32::INFINITY, 0.0);
        let r = 0.2;
        let grid = HashGrid::build(&points, r);
        assert_eq!(grid.len(), 998);
        assert_eq!(grid.starts.len(), 1025);
        assert_eq!(grid.starts[0], 0);
        assert_eq!(*grid.starts.last().unwrap(), 998);
        for b in 0..1024 {
            let (s, e) = (grid.starts[b] as usize, grid.starts[b + 1] as usize);
            assert!(s <= e);
            for w in grid.entries[s..e].windows(2) {
                assert!(w[0].index < w[1].index, "not stable within bucket {b}");
            }
            for en in &grid.entries[s..e] {
                assert_eq!(en.pos, points[en.index as usize]);
                assert_eq!(
                    bucket_of(cell_of(en.pos, 1.0 / (2.0 * r)), grid.bucket_mask) as usize,
                    b
                );
            }
        }
    }

    #[test]
    fn non_finite_points_are_never_returned() {
        let mut rng = Rng::new(8, 0, 0);
        let mut points: Vec<Vec3> = (0..300).map(|_| rng.next_vec3()).collect();
        let bad = [
            Vec3::new(f32::NAN, 0.5, 0.5),
            Vec3::new(0.5, f32::INFINITY, 0.5),
            Vec3::new(0.5, 0.5, f32::NEG_INFINITY),
            Vec3::splat(f32::NAN),
            Vec3::splat(f32::INFINITY),
        ];
        for (k, b) in bad.iter().enumerate() {
            points[k * 50] = *b;
        }
        for r in [0.1, 10.0, 1e20] {
            let grid = HashGrid::build(&points, r);
            assert_eq!(grid.len(), points.len() - bad.len());
            let checker = Checker::new(&grid, &points);
            for q in [
                Vec3::splat(0.5),
                Vec3::new(0.5, 0.5, 1e30),
                Vec3::splat(f32::INFINITY),
            ] {
                let mut got = Vec::new();
                grid.query(q, |i| got.push(i));
                assert!(got.iter().all(|&i| points[i].is_finite()), "r={r} q={q:?}");
                checker.check(q);
            }
        }
    }

    #[test]
    fn empty_and_invalid_inputs_find_nothing() {
        let mut rng = Rng::new(9, 0, 0);
        let points: Vec<Vec3> = (0..100).map(|_| rng.next_vec3()).collect();
        let mut grids = vec![HashGrid::build(&[], 0.1), HashGrid::build(&[], f32::NAN)];
        for r in [0.0, -0.0, -1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            grids.push(HashGrid::build(&points, r));
        }
        for grid in &grids {
            assert!(grid.is_empty());
            assert_eq!(grid.len(), 0);
            for q in [Vec3::splat(0.5), Vec3::ZERO, Vec3::splat(f32::INFINITY)] {
                let mut calls = 0;
                assert_eq!(grid.query(q, |_| calls += 1), 0);
                assert_eq!(calls, 0);
            }
        }
        assert_eq!(grids[0].radius(), 0.1);
        let ok = HashGrid::build(&points, 0.1);
        assert!(!ok.is_empty());
        assert_eq!(ok.len(), 100);
        assert_eq!(ok.radius(), 0.1);
    }

    #[test]
    fn build_is_deterministic_across_thread_counts() {
        let mut rng = Rng::new(10, 0, 0);
        let n = 3 * PAR_THRESHOLD;
        let points: Vec<Vec3> = (0..n).map(|_| rng.next_vec3() * 2.0).collect();
        let r = 0.03;
        let build_in = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| HashGrid::build(&points, r))
        };
        let g1 = build_in(1);
        let g2 = build_in(2);
        assert_eq!(g1.starts, g2.starts);
        assert_eq!(g1.entries, g2.entries);
        let qs: Vec<Vec3> = (0..300).map(|_| rng.next_vec3() * 2.0).collect();
        let mut total = 0;
        for &q in &qs {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            let ea = g1.query(q, |i| a.push(i));
            let eb = g2.query(q, |i| b.push(i));
            assert_eq!(a, b);
            assert_eq!(ea, eb);
            total += a.len();
        }
        assert!(total > 0);
        let checker = Checker::new(&g2, &points);
        for &q in qs.iter().take(50) {
            checker.check(q);
        }
    }

    #[test]
    fn rebuilding_in_place_equals_a_fresh_build() {
        let mut rng = Rng::new(11, 0, 0);
        let mut grid: HashGrid<IndexedPoint> = HashGrid::default();
        // Large, small, empty, invalid radius, large again: leftovers of a previous build
        // must never leak into the next.
        for (n, r) in [
            (3 * PAR_THRESHOLD, 0.03),
            (50, 0.2),
            (0, 0.1),
            (100, f32::NAN),
            (20_000, 0.05),
        ] {
            let points: Vec<Vec3> = (0..n).map(|_| rng.next_vec3() * 2.0).collect();
            let chunks: Vec<Vec<Vec3>> = points.chunks(777).map(|c| c.to_vec()).collect();
            grid.rebuild_from(&chunks, r, |&p, i| IndexedPoint { pos: p, index: i });
            let fresh = HashGrid::build(&points, r);
            assert_eq!(grid.len(), fresh.len());
            if fresh.is_empty() {
                assert!(grid.is_empty());
                continue;
            }
            let checker = Checker::new(&grid, &points);
            for _ in 0..200 {
                let q = rng.next_vec3() * 2.0;
                checker.check(q);
                let (mut a, mut b) = (Vec::new(), Vec::new());
                grid.query(q, |i| a.push(i));
                fresh.query(q, |i| b.push(i));
                a.sort_unstable();
                b.sort_unstable();
                assert_eq!(a, b);
            }
        }
    }
}

/// Timing of the grid build on a light pass's worth of points (prints only).
/// `cargo test --release --lib grid_build_timing -- --ignored --nocapture`.
#[cfg(test)]
mod timing {
    use super::*;
    use crate::math::rng::Rng;

    #[derive(Clone, Copy)]
    #[allow(dead_code)]
    struct Input {
        p: Vec3,
        payload: [f32; 12],
    }

    impl GridPoint for Input {
        fn position(&self) -> Vec3 {
            self.p
        }
    }

    #[test]
    #[ignore]
    fn grid_build_timing() {
        // 600 k points on the five walls of a unit box, in 1024 chunks (as the light pass).
        let mut rng = Rng::new(9, 0, 0);
        let chunks: Vec<Vec<Input>> = (0..1024)
            .map(|_| {
                (0..586)
                    .map(|_| {
                        let (u, v) = (rng.next_f32(), rng.next_f32());
                        let p = match rng.next_u32() % 5 {
                            0 => Vec3::new(u, v, 0.0),
                            1 => Vec3::new(u, v, 1.0),
                            2 => Vec3::new(0.0, u, v),
                            3 => Vec3::new(1.0, u, v),
                            _ => Vec3::new(u, 1.0, v),
                        };
                        Input {
                            p,
                            payload: [u; 12],
                        }
                    })
                    .collect()
            })
            .collect();
        let mut grid: HashGrid<Input> = HashGrid::default();
        let mut best = f64::INFINITY;
        for _ in 0..9 {
            let t = std::time::Instant::now();
            grid.rebuild_from(&chunks, 0.003, |p: &Input, _| *p);
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("grid build: {:.1} ms for {} points", best * 1e3, grid.len());
    }
}
