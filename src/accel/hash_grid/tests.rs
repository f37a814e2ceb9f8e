//! The grid against brute force: exactness on random, clustered, planar, boundary and
//! degenerate inputs, determinism, and the fast paths against the general ones.

use super::build::PAR_THRESHOLD;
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

/// Timing of the grid build on a light pass's worth of points (prints only).
/// `cargo test --release --lib grid_build_timing -- --ignored --nocapture`.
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
