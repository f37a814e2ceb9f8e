//! The BVH against brute force over all shapes, on random, degenerate and large scenes.

use super::build::{tight_bounds, MAX_LEAF};
use super::*;
use crate::geometry::flat::FLAT_MAX;
use crate::geometry::Hit;
use crate::math::rng::Rng;
use crate::math::sampling::uniform_sphere;

fn brute_intersect(shapes: &[Shape], ray: &Ray, t_max: f32) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut closest = t_max;
    for (i, s) in shapes.iter().enumerate() {
        if let Some(t) = s.intersect(ray, closest) {
            closest = t;
            best = Some(Hit { t, prim: i as u32 });
        }
    }
    best
}

fn brute_occluded(shapes: &[Shape], ray: &Ray, t_max: f32) -> bool {
    shapes.iter().any(|s| s.intersect(ray, t_max).is_some())
}

fn range(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.next_f32()
}

fn in_box(rng: &mut Rng, half: f32) -> Vec3 {
    (rng.next_vec3() * 2.0 - Vec3::ONE) * half
}

/// Mixed triangles, spheres and disks from tiny to large, plus axis-aligned "room" quads with
/// exactly representable coordinates.
fn random_scene(rng: &mut Rng, n: usize) -> Vec<Shape> {
    let mut shapes = Vec::with_capacity(n + 12);
    for _ in 0..n {
        let center = in_box(rng, 10.0);
        let size = 10f32.powf(range(rng, -4.0, 1.0));
        if rng.next_f32() < 0.7 {
            let mut v = || center + uniform_sphere(rng.next_vec2()).0 * size;
            shapes.push(Shape::Triangle {
                a: v(),
                b: v(),
                c: v(),
            });
        } else if rng.next_f32() < 0.6 {
            shapes.push(Shape::Sphere {
                center,
                radius: size,
            });
        } else if rng.next_f32() < 0.5 {
            shapes.push(Shape::Disk {
                center,
                normal: uniform_sphere(rng.next_vec2()).0,
                radius: size,
            });
        } else {
            shapes.push(Shape::Cylinder {
                base: center,
                axis: uniform_sphere(rng.next_vec2()).0,
                radius: size,
                length: 2.0 * size,
                inward: false,
            });
        }
    }
    let quad = |shapes: &mut Vec<Shape>, o: Vec3, u: Vec3, v: Vec3| {
        shapes.push(Shape::Triangle {
            a: o,
            b: o + u,
            c: o + u + v,
        });
        shapes.push(Shape::Triangle {
            a: o,
            b: o + u + v,
            c: o + v,
        });
    };
    // Floor, a wall and a small tile at 0.
    quad(
        &mut shapes,
        Vec3::new(-8.0, -8.0, -8.0),
        Vec3::X * 16.0,
        Vec3::Z * 16.0,
    );
    quad(
        &mut shapes,
        Vec3::new(-8.0, -8.0, -8.0),
        Vec3::Y * 16.0,
        Vec3::Z * 16.0,
    );
    quad(&mut shapes, Vec3::new(0.0, 0.0, 0.0), Vec3::X, Vec3::Y);
    shapes
}

const AXES: [Vec3; 6] = [
    Vec3::X,
    Vec3::NEG_X,
    Vec3::Y,
    Vec3::NEG_Y,
    Vec3::Z,
    Vec3::NEG_Z,
];

fn random_ray(rng: &mut Rng, shapes: &[Shape]) -> Ray {
    let pick = |rng: &mut Rng| shapes[(rng.next_u32() as usize) % shapes.len()];
    let origin = match rng.next_u32() % 5 {
        0 | 1 => in_box(rng, 12.0),
        // Inside (or right at) a primitive's box.
        2 => {
            let b = pick(rng).bounds();
            b.min + (b.max - b.min) * rng.next_vec3()
        }
        // Far outside.
        3 => in_box(rng, 60.0),
        // On a vertex of a triangle / a sphere's box corner: coordinates equal to bounds.
        _ => match pick(rng) {
            Shape::Triangle { a, .. } => a,
            Shape::Sphere { center, radius } => center + Vec3::splat(radius),
            Shape::Disk { center, .. } => center,
            Shape::Cylinder { base, .. } => base,
        },
    };
    let dir = match rng.next_u32() % 3 {
        0 => uniform_sphere(rng.next_vec2()).0,
        1 => AXES[(rng.next_u32() % 6) as usize],
        _ => {
            // One exactly-zero component (+0.0 or -0.0).
            let d = uniform_sphere(rng.next_vec2()).0;
            let zero = if rng.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
            let mut a = d.to_array();
            a[(rng.next_u32() % 3) as usize] = zero;
            let d = Vec3::from(a);
            if d.length() > 1e-3 {
                d.normalize()
            } else {
                Vec3::Y
            }
        }
    };
    Ray::new(origin, dir)
}

fn check_ray(bvh: &Bvh, shapes: &[Shape], ray: &Ray, t_max: f32) {
    let expect = brute_intersect(shapes, ray, t_max);
    let got = bvh.intersect(ray, t_max);
    match (expect, got) {
        (None, None) => {}
        (Some(e), Some(g)) => {
            assert!(g.t > 0.0 && g.t < t_max, "t out of range: {g:?} {ray:?}");
            if e.prim == g.prim {
                assert_eq!(e.t, g.t, "same prim, different t: {ray:?}");
            } else {
                let rel = (e.t - g.t).abs() / e.t.abs().max(1e-30);
                assert!(
                    rel <= 1e-5,
                    "different prims: expected {e:?} got {g:?} ray {ray:?} t_max {t_max}"
                );
            }
        }
        (e, g) => panic!("mismatch: expected {e:?} got {g:?} ray {ray:?} t_max {t_max}"),
    }
    let occ_t = match expect {
        Some(h) if ray.dir.x > 0.5 => h.t, // boundary: strictly less must not count it
        _ => t_max,
    };
    assert_eq!(
        bvh.occluded(ray, occ_t),
        brute_occluded(shapes, ray, occ_t),
        "occluded mismatch: ray {ray:?} t_max {occ_t}"
    );
}

fn random_t_max(rng: &mut Rng) -> f32 {
    match rng.next_u32() % 4 {
        0 => f32::INFINITY,
        1 => f32::MAX,
        _ => 10f32.powf(range(rng, -3.0, 2.0)),
    }
}

/// Checks the structural invariants of the 4-wide tree built over `shapes`; returns
/// its depth (root: 0; a leaf lane counts one level below its node).
fn validate(bvh: &Bvh, shapes: &[Shape]) -> usize {
    if bvh.prims.is_empty() {
        assert!(bvh.nodes.is_empty() && bvh.orig.is_empty());
        return 0;
    }
    assert_eq!(bvh.prims.len(), bvh.orig.len());
    for (p, &o) in bvh.prims.iter().zip(&bvh.orig) {
        assert_eq!(*p, Prim::new(&shapes[o as usize]), "prim data");
    }
    let mut covered = vec![0u32; bvh.prims.len()];
    let mut node_refs = vec![0u32; bvh.nodes.len()];
    node_refs[0] = 1;
    let mut max_depth = 0;
    // (node, depth, parent box)
    let mut todo = vec![(0usize, 0usize, None::<([f32; 3], [f32; 3])>)];
    while let Some((ni, depth, parent)) = todo.pop() {
        max_depth = max_depth.max(depth + 1);
        let n = &bvh.nodes[ni];
        let mut used = 0;
        for lane in 0..4 {
            let min: [f32; 3] = std::array::from_fn(|a| n.bounds[a][0][lane]);
            let max: [f32; 3] = std::array::from_fn(|a| n.bounds[a][1][lane]);
            let count = n.count[lane];
            if count == 0 {
                // An empty lane: inverted box.
                assert!((0..3).all(|a| min[a] == f32::INFINITY && max[a] == -f32::INFINITY));
                continue;
            }
            used += 1;
            for a in 0..3 {
                assert!(min[a].is_finite() && max[a].is_finite() && min[a] <= max[a]);
                if let Some((pmin, pmax)) = parent {
                    assert!(
                        pmin[a] <= min[a] && max[a] <= pmax[a],
                        "child outside parent"
                    );
                }
            }
            if count == INTERIOR {
                let c = n.child[lane] as usize;
                assert!(c > ni, "children after their parent");
                node_refs[c] += 1;
                todo.push((c, depth + 1, Some((min, max))));
            } else {
                let count = count as usize;
                assert!(count <= MAX_LEAF, "leaf with {count} prims");
                let range = n.child[lane] as usize..n.child[lane] as usize + count;
                for (c, &o) in covered[range.clone()].iter_mut().zip(&bvh.orig[range]) {
                    *c += 1;
                    let b = tight_bounds(&shapes[o as usize]);
                    for a in 0..3 {
                        assert!(
                            min[a] <= b.min[a] && b.max[a] <= max[a],
                            "prim outside leaf"
                        );
                    }
                }
            }
        }
        // Only a root that is a single leaf has one child.
        assert!(used >= 2 || (ni == 0 && bvh.nodes.len() == 1 && used == 1));
    }
    assert!(
        covered.iter().all(|&c| c == 1),
        "prims not covered exactly once"
    );
    assert!(
        node_refs.iter().all(|&c| c == 1),
        "nodes not used exactly once"
    );
    let mut seen = bvh.orig.clone();
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen.len(), bvh.orig.len(), "duplicate original indices");
    assert!(max_depth < STACK_SIZE, "depth {max_depth}");
    max_depth
}

#[test]
fn matches_brute_force_on_random_scenes() {
    let mut rng = Rng::new(17, 1, 2);
    let sizes = [1usize, 2, 3, 5, 9, 40, 300, 2000, 5000];
    let mut rays = 0;
    for &n in &sizes {
        let shapes = random_scene(&mut rng, n);
        let bvh = Bvh::build(&shapes);
        assert_eq!(bvh.len(), shapes.len());
        validate(&bvh, &shapes);
        let count = if n >= 2000 { 6000 } else { 1500 };
        for k in 0..count {
            let ray = random_ray(&mut rng, &shapes);
            let t_max = if k % 2 == 0 {
                f32::INFINITY
            } else {
                random_t_max(&mut rng)
            };
            check_ray(&bvh, &shapes, &ray, t_max);
            rays += 1;
        }
    }
    assert!(rays >= 20_000);
}

#[test]
fn wide_nodes_match_brute_force_on_small_scenes() {
    // Every size from 1 to 200 primitives: 4-wide roots with 1 to 4 lanes used, leaf
    // and interior lanes mixed, partly empty nodes; both queries are checked.
    let mut rng = Rng::new(47, 5, 6);
    for n in 1..=200 {
        let mut shapes = random_scene(&mut rng, n);
        // Without the room quads too, so that the smallest trees occur.
        shapes.truncate(n);
        let bvh = Bvh::build(&shapes);
        validate(&bvh, &shapes);
        // Small scenes are tested flat by default; the tree is checked for them too.
        assert_eq!(bvh.flat.is_some(), bvh.orig.len() <= FLAT_MAX, "n {n}");
        let tree = Bvh::build_tree(&shapes);
        assert!(tree.flat.is_none());
        for k in 0..400 {
            let ray = random_ray(&mut rng, &shapes);
            let t_max = if k % 3 == 0 {
                f32::INFINITY
            } else {
                random_t_max(&mut rng)
            };
            for b in [&bvh, &tree] {
                check_ray(b, &shapes, &ray, t_max);
                assert_eq!(
                    b.occluded(&ray, t_max),
                    brute_occluded(&shapes, &ray, t_max),
                    "occluded mismatch: n {n} ray {ray:?} t_max {t_max}"
                );
            }
        }
    }
}

#[test]
fn hits_are_found_in_dense_scenes() {
    // Guards against a vacuous brute-force comparison: most rays must hit something.
    let mut rng = Rng::new(5, 0, 0);
    let shapes = random_scene(&mut rng, 3000);
    let bvh = Bvh::build(&shapes);
    let mut hits = 0;
    for _ in 0..2000 {
        let ray = Ray::new(in_box(&mut rng, 5.0), uniform_sphere(rng.next_vec2()).0);
        let h = bvh.intersect(&ray, f32::INFINITY);
        assert_eq!(h.is_some(), bvh.occluded(&ray, f32::INFINITY));
        check_ray(&bvh, &shapes, &ray, f32::INFINITY);
        hits += h.is_some() as u32;
    }
    assert!(hits > 1500, "only {hits} hits");
}

#[test]
fn empty_bvh() {
    let bvh = Bvh::build(&[]);
    assert!(bvh.is_empty());
    assert_eq!(bvh.len(), 0);
    assert_eq!(bvh.bounds(), Aabb::EMPTY);
    let ray = Ray::new(Vec3::ZERO, Vec3::Z);
    assert!(bvh.intersect(&ray, f32::INFINITY).is_none());
    assert!(!bvh.occluded(&ray, f32::INFINITY));
}

#[test]
fn single_primitive() {
    let tri = Shape::Triangle {
        a: Vec3::ZERO,
        b: Vec3::X,
        c: Vec3::Y,
    };
    let bvh = Bvh::build(&[tri]);
    assert_eq!(bvh.len(), 1);
    assert!(!bvh.is_empty());
    assert_eq!(bvh.bounds(), tri.bounds());
    let down = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z);
    let h = bvh.intersect(&down, f32::INFINITY).expect("hit");
    assert_eq!(h.prim, 0);
    assert!((h.t - 1.0).abs() < 1e-6);
    assert!(bvh.intersect(&down, 0.5).is_none());
    assert!(bvh.occluded(&down, 2.0));
    assert!(!bvh.occluded(&down, 1.0 - 1e-4));
    let miss = Ray::new(Vec3::new(0.8, 0.8, 1.0), -Vec3::Z);
    assert!(bvh.intersect(&miss, f32::INFINITY).is_none());
    assert!(!bvh.occluded(&miss, f32::INFINITY));
    // A flat box (z = 0) hit straight on and a ray travelling in its plane.
    let along = Ray::new(Vec3::new(-1.0, 0.25, 0.0), Vec3::X);
    assert!(bvh.intersect(&along, f32::INFINITY).is_none());

    let sphere = Shape::Sphere {
        center: Vec3::new(0.0, 0.0, 5.0),
        radius: 1.0,
    };
    let bvh = Bvh::build(&[sphere]);
    let h = bvh
        .intersect(&Ray::new(Vec3::ZERO, Vec3::Z), f32::INFINITY)
        .expect("hit");
    assert_eq!(h.prim, 0);
    assert!((h.t - 4.0).abs() < 1e-5);
    // From inside: the far side.
    let h = bvh
        .intersect(
            &Ray::new(sphere_center(&sphere), Vec3::NEG_Y),
            f32::INFINITY,
        )
        .expect("hit from inside");
    assert!((h.t - 1.0).abs() < 1e-5);
}

fn sphere_center(s: &Shape) -> Vec3 {
    match *s {
        Shape::Sphere { center, .. } | Shape::Disk { center, .. } => center,
        Shape::Cylinder { base, .. } => base,
        Shape::Triangle { a, b, c } => (a + b + c) / 3.0,
    }
}

fn check_many(shapes: &[Shape], seed: u64, n_rays: usize) {
    let bvh = Bvh::build(shapes);
    validate(&bvh, shapes);
    let mut rng = Rng::new(seed, 3, 4);
    for _ in 0..n_rays {
        let ray = random_ray(&mut rng, shapes);
        let t_max = random_t_max(&mut rng);
        check_ray(&bvh, shapes, &ray, t_max);
    }
}

#[test]
fn identical_triangles() {
    let tri = Shape::Triangle {
        a: Vec3::new(-1.0, -1.0, 2.0),
        b: Vec3::new(1.0, -1.0, 2.0),
        c: Vec3::new(0.0, 1.0, 2.5),
    };
    let shapes = vec![tri; 1000];
    let bvh = Bvh::build(&shapes);
    let depth = validate(&bvh, &shapes);
    assert!(depth <= 10, "depth {depth} for 1000 identical prims");
    let up = Ray::new(Vec3::ZERO, Vec3::Z);
    let h = bvh.intersect(&up, f32::INFINITY).expect("hit");
    assert!((h.t - 2.25).abs() < 1e-5 && (h.prim as usize) < 1000);
    assert!(bvh.occluded(&up, 3.0) && !bvh.occluded(&up, 2.0));
    check_many(&shapes, 11, 2000);
}

#[test]
fn triangles_sharing_a_centroid() {
    let mut rng = Rng::new(23, 0, 0);
    let c = Vec3::new(0.5, -0.25, 1.0);
    let shapes: Vec<Shape> = (0..1000)
        .map(|_| {
            let s = 10f32.powf(range(&mut rng, -3.0, 0.5));
            let u = uniform_sphere(rng.next_vec2()).0 * s;
            let v = uniform_sphere(rng.next_vec2()).0 * s;
            // Centroid (a + b + c) / 3 = c exactly up to rounding.
            Shape::Triangle {
                a: c + u,
                b: c + v,
                c: c - u - v,
            }
        })
        .collect();
    check_many(&shapes, 12, 4000);
}

#[test]
fn degenerate_and_non_finite_shapes() {
    let mut rng = Rng::new(29, 0, 0);
    let mut shapes = random_scene(&mut rng, 500);
    let p = Vec3::new(1.0, 2.0, 3.0);
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    shapes.extend([
        // Zero-area triangles: a point and a segment.
        Shape::Triangle { a: p, b: p, c: p },
        Shape::Triangle {
            a: p,
            b: p + Vec3::X,
            c: p + Vec3::X * 2.0,
        },
        // Zero and negative radii.
        Shape::Sphere {
            center: p,
            radius: 0.0,
        },
        Shape::Sphere {
            center: -p,
            radius: -0.75,
        },
        // Non-finite coordinates.
        Shape::Triangle {
            a: Vec3::splat(nan),
            b: p,
            c: Vec3::ZERO,
        },
        Shape::Triangle {
            a: Vec3::new(inf, 0.0, 0.0),
            b: Vec3::Y,
            c: Vec3::Z,
        },
        Shape::Sphere {
            center: Vec3::new(0.0, nan, 0.0),
            radius: 1.0,
        },
        Shape::Sphere {
            center: Vec3::ZERO,
            radius: inf,
        },
        Shape::Sphere {
            center: Vec3::ZERO,
            radius: nan,
        },
        // Huge but finite.
        Shape::Sphere {
            center: Vec3::new(3e38, 0.0, 0.0),
            radius: 1e38,
        },
        Shape::Triangle {
            a: Vec3::splat(-f32::MAX),
            b: Vec3::new(f32::MAX, -f32::MAX, 0.0),
            c: Vec3::new(0.0, f32::MAX, f32::MAX),
        },
    ]);
    check_many(&shapes, 13, 5000);
    // Only non-finite shapes: nothing in the tree, nothing hit, no panic.
    let bad = [
        Shape::Sphere {
            center: Vec3::splat(nan),
            radius: nan,
        },
        Shape::Triangle {
            a: Vec3::splat(inf),
            b: Vec3::splat(-inf),
            c: Vec3::splat(nan),
        },
    ];
    let bvh = Bvh::build(&bad);
    assert_eq!(bvh.len(), 2);
    assert_eq!(bvh.bounds(), Aabb::EMPTY);
    assert!(bvh
        .intersect(&Ray::new(Vec3::ZERO, Vec3::X), f32::INFINITY)
        .is_none());
    // Non-finite rays and t_max must not panic either.
    let bvh = Bvh::build(&shapes);
    for ray in [
        Ray::new(Vec3::splat(nan), Vec3::X),
        Ray::new(Vec3::ZERO, Vec3::splat(nan)),
        Ray::new(Vec3::splat(inf), Vec3::NEG_X),
        Ray::new(Vec3::ZERO, Vec3::ZERO),
    ] {
        assert_eq!(
            bvh.intersect(&ray, f32::INFINITY).map(|h| h.prim),
            brute_intersect(&shapes, &ray, f32::INFINITY).map(|h| h.prim)
        );
        bvh.occluded(&ray, f32::INFINITY);
    }
    assert!(bvh.intersect(&Ray::new(Vec3::ZERO, Vec3::X), nan).is_none());
    assert!(!bvh.occluded(&Ray::new(Vec3::ZERO, Vec3::X), nan));
}

#[test]
fn rays_lying_in_slab_planes() {
    // Zero-radius spheres have boxes that are flat in the axes where their centre is
    // 0 (no relative padding there); an axis ray through them lies in those slab
    // planes, where the slab test computes 0 * inf = NaN and must not cull.
    let mut shapes = Vec::new();
    for i in 0..64 {
        let x = i as f32 * 0.5 - 16.0;
        let point = |center| Shape::Sphere {
            center,
            radius: 0.0,
        };
        shapes.push(point(Vec3::new(x, 0.0, 0.0)));
        shapes.push(point(Vec3::new(0.0, x, 0.0)));
        shapes.push(point(Vec3::new(x, 1.0, -2.0)));
    }
    let bvh = Bvh::build(&shapes);
    validate(&bvh, &shapes);
    let mut rng = Rng::new(43, 0, 0);
    let mut hits = 0;
    for _ in 0..4000 {
        let along = rng.next_u32() % 3;
        let s = if rng.next_u32() % 2 == 0 { 1.0 } else { -1.0 };
        let z = if rng.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
        let start = range(&mut rng, -20.0, 20.0);
        let (origin, dir) = match along {
            0 => (Vec3::new(start, 0.0, z), Vec3::new(s, z, z)),
            1 => (Vec3::new(z, start, 0.0), Vec3::new(z, s, -z)),
            _ => (Vec3::new(start, 1.0, -2.0), Vec3::new(s, z, z)),
        };
        let ray = Ray::new(origin, dir);
        check_ray(&bvh, &shapes, &ray, f32::INFINITY);
        hits += bvh.intersect(&ray, f32::INFINITY).is_some() as u32;
    }
    assert!(hits > 2500, "only {hits} hits");
}

#[test]
fn exponential_spacing_stays_within_stack_depth() {
    // SAH peels a few primitives off per level here; the depth limit must kick in.
    let shapes: Vec<Shape> = (0..400)
        .map(|i| {
            let x = 1.25f32.powi(i - 200);
            Shape::Sphere {
                center: Vec3::new(x, 0.0, 0.0),
                radius: x * 0.01,
            }
        })
        .collect();
    let bvh = Bvh::build(&shapes);
    let depth = validate(&bvh, &shapes);
    assert!(depth < STACK_SIZE);
    let mut rng = Rng::new(31, 0, 0);
    for _ in 0..2000 {
        let i = (rng.next_u32() % 400) as usize;
        let target = sphere_center(&shapes[i]);
        let origin = Vec3::new(target.x, -1.0, 0.0);
        let ray = Ray::new(origin, Vec3::Y);
        check_ray(&bvh, &shapes, &ray, f32::INFINITY);
        let ray = Ray::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::X);
        check_ray(&bvh, &shapes, &ray, random_t_max(&mut rng));
    }
}

#[test]
fn large_build_is_deterministic_and_correct() {
    let mut rng = Rng::new(37, 0, 0);
    let shapes = random_scene(&mut rng, 60_000);
    let build_with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool")
            .install(|| Bvh::build(&shapes))
    };
    let a = build_with(1);
    let b = build_with(4);
    assert_eq!(a.nodes, b.nodes);
    assert_eq!(a.prims, b.prims);
    assert_eq!(a.orig, b.orig);
    validate(&a, &shapes);
    for _ in 0..300 {
        let ray = random_ray(&mut rng, &shapes);
        check_ray(&a, &shapes, &ray, random_t_max(&mut rng));
    }
}

/// Timing of a 1M-triangle build: `cargo test --release --lib bvh -- --ignored --nocapture`.
#[test]
#[ignore]
fn build_one_million_triangles() {
    let mut rng = Rng::new(41, 0, 0);
    let shapes: Vec<Shape> = (0..1_000_000)
        .map(|_| {
            let c = in_box(&mut rng, 100.0);
            let mut v = || c + uniform_sphere(rng.next_vec2()).0 * 0.3;
            Shape::Triangle {
                a: v(),
                b: v(),
                c: v(),
            }
        })
        .collect();
    let start = std::time::Instant::now();
    let bvh = Bvh::build(&shapes);
    let build = start.elapsed();
    let depth = validate(&bvh, &shapes);
    let start = std::time::Instant::now();
    let mut hits = 0u32;
    let n_rays = 1_000_000;
    for _ in 0..n_rays {
        let ray = Ray::new(in_box(&mut rng, 100.0), uniform_sphere(rng.next_vec2()).0);
        hits += bvh.intersect(&ray, f32::INFINITY).is_some() as u32;
    }
    let trace = start.elapsed();
    println!(
        "1M triangles: build {build:?}, {} nodes, depth {depth}; {n_rays} rays in {trace:?} ({hits} hits)",
        bvh.nodes.len()
    );
}
