//! The grid's vector kernels, each beside its scalar twin, and the choice between them.
//!
//! Every kernel computes exactly what its twin computes, bit for bit (the tests below
//! compare the two on random and boundary inputs): the twin is the definition, the
//! kernel a faster way to the same answer. Both are compiled on x86_64 (the kernels as
//! `#[inline(always)]` intrinsics, which become single instructions in the walks'
//! x86-64-v3 copies, [`isa::dispatch`]); which one runs is decided in one function per kernel
//! ([`cell_box`], [`overlapping_2x2x2`], [`HashGrid::scan_hits`]), from the instruction
//! set chosen at run time ([`isa::has_x86_64_v3`]: a constant where the build enables
//! the extensions, one load of the cached choice otherwise).

use super::{cell_of, HashGrid, Search, Stage, MAX_HITS};
use crate::math::Vec3;
use crate::platform::isa;
use crate::platform::prefetch::prefetch;

/// The cells of `q - reach` and `q + reach` ([`cell_of`] of each), and whether the box
/// they span is two cells along every axis (the usual query): [`cell_box_sse41`] where
/// the processor runs x86-64-v3 (SSE4.1 is part of it), else [`cell_box_scalar`].
#[inline(always)]
pub(super) fn cell_box(q: Vec3, reach: f32, inv_cell: f32) -> ([i32; 3], [i32; 3], bool) {
    #[cfg(target_arch = "x86_64")]
    if isa::has_x86_64_v3() {
        // SAFETY: the processor has SSE4.1 (part of x86-64-v3).
        return unsafe { cell_box_sse41(q, reach, inv_cell) };
    }
    cell_box_scalar(q, reach, inv_cell)
}

/// [`cell_box`], a coordinate at a time.
#[inline(always)]
fn cell_box_scalar(q: Vec3, reach: f32, inv_cell: f32) -> ([i32; 3], [i32; 3], bool) {
    let reach = Vec3::splat(reach);
    let (lo, hi) = (cell_of(q - reach, inv_cell), cell_of(q + reach, inv_cell));
    let pair = (0..3).all(|a| i64::from(hi[a]) - i64::from(lo[a]) == 1);
    (lo, hi, pair)
}

/// [`cell_box_scalar`] with one vector floor and conversion for all six coordinates
/// instead of six scalar ones with their saturation tests. `q` must have no NaN and
/// `reach` must be finite (as in every query that gets this far).
///
/// # Safety
///
/// The processor must have SSE4.1.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn cell_box_sse41(q: Vec3, reach: f32, inv_cell: f32) -> ([i32; 3], [i32; 3], bool) {
    use std::arch::x86_64::*;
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

/// Whether two of the bucket ranges `(first[i], first[i] + width)` of
/// [`HashGrid::bucket_rows_2x2x2`] share a bucket: ranges 0 and 1, or with `odd` any two of
/// the four. [`overlapping_2x2x2_avx2`] where the build has AVX2, else
/// [`overlapping_2x2x2_scalar`].
#[inline(always)]
pub(super) fn overlapping_2x2x2(first: [u32; 4], width: u32, odd: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    if isa::has_x86_64_v3() {
        // SAFETY: the processor has AVX2 (part of x86-64-v3).
        return unsafe { overlapping_2x2x2_avx2(first, width, odd) };
    }
    overlapping_2x2x2_scalar(first, width, odd)
}

/// [`overlapping_2x2x2`], a pair at a time. Each pair, `(a.0 <= b.1) & (b.0 <= a.1)`, is
/// evaluated as written; non-short-circuiting `&` and `|` keep it free of branches.
#[inline(always)]
fn overlapping_2x2x2_scalar(first: [u32; 4], width: u32, odd: bool) -> bool {
    let overlap = |a: u32, b: u32| (a <= b + width) & (b <= a + width);
    let odd_bad = overlap(first[0], first[2])
        | overlap(first[0], first[3])
        | overlap(first[1], first[2])
        | overlap(first[1], first[3])
        | overlap(first[2], first[3]);
    overlap(first[0], first[1]) | (odd_bad & odd)
}

/// [`overlapping_2x2x2_scalar`] with the six pairs in one vector: each pair's test is
/// `|a.0 - b.0| <= width` (the ranges have one width and the table's ids leave room for
/// it below `u32::MAX`), six differences at once instead of twelve scalar comparisons.
///
/// # Safety
///
/// The processor must have AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn overlapping_2x2x2_avx2(first: [u32; 4], width: u32, odd: bool) -> bool {
    use std::arch::x86_64::*;
    // The permutes read lanes 0-3, the ones the cast defines.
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

impl<T: Copy + Send + Sync> HashGrid<T> {
    /// The scan of [`HashGrid::prefetch_hits`]: [`HashGrid::scan_hits_avx2`] for searches
    /// of up to four ranges (the usual ones) where the processor runs x86-64-v3 (AVX2 and
    /// BMI2), else
    /// [`HashGrid::scan_hits_scalar`].
    #[inline(always)]
    pub(super) fn scan_hits(&self, s: &mut Search) {
        #[cfg(target_arch = "x86_64")]
        if isa::has_x86_64_v3() && s.len <= 4 {
            // SAFETY: the processor has AVX2 and BMI2 (part of x86-64-v3).
            unsafe { self.scan_hits_avx2(s) };
            return;
        }
        self.scan_hits_scalar(s);
    }

    /// The scan of [`HashGrid::prefetch_hits`], a candidate at a time: tests the
    /// candidates of `s`'s ranges, starts loading the entries within the radius and notes
    /// them (up to [`MAX_HITS`]).
    #[inline(always)]
    pub(super) fn scan_hits_scalar(&self, s: &mut Search) {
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

    /// [`HashGrid::scan_hits_scalar`] for up to four ranges, eight candidates at a time: the
    /// same hits in the same order, from one vector test per eight candidates instead of
    /// a branch per candidate (the scalar scan's unpredictable branches, the distance test
    /// and the exit of each short range's loop, are a large share of a render's branch
    /// mispredictions).
    ///
    /// Per group of up to eight candidates: masked loads of their positions (lanes past
    /// the range read no memory), transposed to one vector per coordinate, the squared
    /// distance in the scalar test's operations (so the same bits), and the indices of
    /// those within the radius packed to the front (BMI2's `pext` builds the permutation)
    /// and appended. The entries of a group's first two hits are prefetched with
    /// addresses selected, not branched on (a group without hits prefetches a line of the
    /// stack); a group's further hits, rare, in a loop.
    ///
    /// # Safety
    ///
    /// The processor must have AVX2 and BMI2.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(super) unsafe fn scan_hits_avx2(&self, s: &mut Search) {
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
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    /// The vector cell box equals the scalar one (`cell_of` of both corners), also where the
    /// conversion saturates (infinite and huge coordinates, both signs) and at float
    /// boundaries.
    #[test]
    fn cell_box_kernel_equals_its_scalar_twin() {
        if !std::arch::is_x86_feature_detected!("sse4.1") {
            return;
        }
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
            let want = cell_box_scalar(q, reach, inv_cell);
            assert_eq!(
                // SAFETY: checked above that the processor has SSE4.1.
                unsafe { cell_box_sse41(q, reach, inv_cell) },
                want,
                "q {q:?} reach {reach} inv_cell {inv_cell}"
            );
        }
    }

    /// The vector overlap test of the 2 x 2 x 2 fast path equals the scalar one and the
    /// pairwise range comparison written out, for ids near each other (where ranges overlap
    /// or just miss) and far apart.
    #[test]
    fn overlap_kernel_equals_its_scalar_twin() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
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
            assert_eq!(overlapping_2x2x2_scalar(first, width, odd), want);
            assert_eq!(
                // SAFETY: checked above that the processor has AVX2.
                unsafe { overlapping_2x2x2_avx2(first, width, odd) },
                want,
                "{first:?} odd {odd}"
            );
        }
    }

    /// The vector scan finds the same hits, in the same order, and counts the same
    /// candidates as the scalar one, on random point sets (uniform, clustered on planes,
    /// some dense enough for more than [`MAX_HITS`] hits) and random queries and radii.
    #[test]
    fn scan_kernel_equals_its_scalar_twin() {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("bmi2"))
        {
            return;
        }
        let mut rng = Rng::new(31, 0, 0);
        let mut compared = [0usize; 2];
        for set in 0..24 {
            let n = [10usize, 200, 3000][set % 3];
            let planar = set % 2 == 1;
            let points: Vec<Vec3> = (0..n)
                .map(|_| {
                    let p = rng.next_vec3();
                    if planar {
                        Vec3::new(p.x, 0.25, p.z)
                    } else {
                        p
                    }
                })
                .collect();
            let radius = [0.01f32, 0.05, 0.2][(set / 3) % 3];
            let grid = HashGrid::build(&points, radius);
            for _ in 0..400 {
                let q = if rng.next_f32() < 0.5 {
                    points[(rng.next_u32() as usize) % n] + (rng.next_vec3() - 0.5) * radius
                } else {
                    rng.next_vec3() * 1.2 - 0.1
                };
                let r = radius * (0.25 + rng.next_f32());
                let mut base = Search::default();
                grid.plan_quietly(q, r, &mut base);
                grid.resolve_quietly(&mut base);
                if base.len > 4 {
                    continue; // the vector scan serves searches of up to four ranges
                }
                let (mut a, mut b) = (base, base);
                grid.scan_hits_scalar(&mut a);
                // SAFETY: checked above that the processor has AVX2 and BMI2.
                unsafe { grid.scan_hits_avx2(&mut b) };
                assert_eq!(a.stage, b.stage, "q {q:?} r {r}");
                if a.stage == Stage::Hits {
                    let k = a.n_hits as usize;
                    assert_eq!(a.n_hits, b.n_hits, "q {q:?} r {r}");
                    assert_eq!(a.hits[..k], b.hits[..k], "q {q:?} r {r}");
                    assert_eq!(a.examined, b.examined, "q {q:?} r {r}");
                }
                compared[usize::from(a.stage == Stage::Hits)] += 1;
            }
        }
        // Both outcomes occurred: searches with few hits and with more than MAX_HITS.
        assert!(compared[0] > 0 && compared[1] > 1000, "{compared:?}");
    }
}
