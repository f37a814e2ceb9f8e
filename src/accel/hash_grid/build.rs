//! The grid's build: a stable, parallel counting sort of the points by bucket.

use rayon::prelude::*;

use super::{bucket_of, cell_of, reach_for, GridPoint, HashGrid};
use crate::math::Vec3;
use crate::platform::memory::reserve_huge;

/// Builds with at least this many points compute cell hashes in parallel.
pub(super) const PAR_THRESHOLD: usize = 1 << 13;
/// Partitions of the build's radix pass: at most this many, ...
const MAX_PARTITIONS: usize = 1 << 10;
/// ... of at least this many buckets each (a partition's bucket table, 32 KB, and its
/// points stay in L2). Fewer partitions mean fewer output runs for the first pass to
/// write at once, which made the build faster down to this size; larger partitions
/// gained nothing more.
const MIN_PARTITION_BUCKETS: usize = 1 << 13;
/// Partitions sorted per rayon task in the build's second pass.
const PARTS_PER_TASK: usize = 16;

/// Partitions for a table of `buckets` (a power of two): a power of two dividing it.
fn partitions(buckets: usize) -> usize {
    (buckets / MIN_PARTITION_BUCKETS).clamp(1, MAX_PARTITIONS)
}

/// Minimum number of points per rayon task when hashing in parallel.
const PAR_MIN_LEN: usize = 1 << 12;

impl<T: Copy + Send + Sync> HashGrid<T> {
    /// The counting sort behind every constructor (see [`HashGrid::rebuild_from`]).
    pub(super) fn fill<S: GridPoint, C: AsRef<[S]> + Sync>(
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
            // The keys of a run of points, in the copy for the selected instruction set
            // (the cell's `floor` is one instruction with SSE4.1, a call without).
            let keys = |c: &[S], out: &mut [u32]| {
                crate::platform::isa::dispatch(
                    #[inline(always)]
                    || {
                        for (p, o) in c.iter().zip(out.iter_mut()) {
                            *o = key(p);
                        }
                    },
                )
            };
            chunks.par_iter().zip(parts).for_each(|(c, out)| {
                let c = c.as_ref();
                if c.len() >= PAR_THRESHOLD {
                    c.par_chunks(PAR_MIN_LEN)
                        .zip(out.par_chunks_mut(PAR_MIN_LEN))
                        .for_each(|(c, out)| keys(c, out));
                } else {
                    keys(c, out);
                }
            });
        }
        let ids = &self.ids;

        // Radix partitioning, then a counting sort per partition, both stable (points in
        // global index order), so the result is that of a serial counting sort for any
        // thread count. A direct counting sort scatters every point to a random slot of
        // an output far larger than the caches (a cache miss per write); here the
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
}
