//! Instanced against flattened geometry: random rays find the same hits (distance,
//! position, normals, texture coordinates, material) within rounding, and the same
//! occlusion; the bounds on what an instance costs and on the instance count.

use glam::{DMat4, DQuat, DVec3};

use super::*;
use crate::math::rng::Rng;

/// A group: two triangles with vertex normals and texture coordinates (material 1), a
/// flat triangle (material 2) and a sphere with Mitsuba's parameterisation (material 3).
fn group() -> Group {
    let tri = |a: [f32; 3], b: [f32; 3], c: [f32; 3], m: u32| Primitive {
        shape: Shape::Triangle {
            a: Vec3::from(a),
            b: Vec3::from(b),
            c: Vec3::from(c),
        },
        material: m,
        light: None,
    };
    let prims = vec![
        tri([-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.2], 1),
        tri([-1.0, -1.0, 0.0], [1.0, 1.0, 0.2], [-1.0, 1.0, 0.0], 1),
        tri([0.0, -0.5, 0.5], [0.6, 0.0, 0.9], [0.0, 0.7, 0.6], 2),
        Primitive {
            shape: Shape::Sphere {
                center: Vec3::new(0.3, 0.2, 1.2),
                radius: 0.4,
            },
            material: 3,
            light: None,
        },
    ];
    let n = |x: f32, y: f32| Vec3::new(x, y, 1.0).normalize();
    let uv = |u: f32, v: f32| Vec2::new(u, v);
    let attributes = vec![
        SurfaceAttributes::Triangle {
            normals: Some([n(0.1, 0.0), n(0.0, 0.1), n(-0.1, 0.1)]),
            uvs: Some([uv(0.0, 0.0), uv(1.0, 0.0), uv(1.0, 1.0)]),
        },
        SurfaceAttributes::Triangle {
            normals: Some([n(0.1, 0.0), n(-0.1, 0.1), n(0.0, -0.1)]),
            uvs: Some([uv(0.0, 0.0), uv(1.0, 1.0), uv(0.0, 1.0)]),
        },
        SurfaceAttributes::None,
        SurfaceAttributes::Sphere {
            center: Vec3::new(0.3, 0.2, 1.2),
            axes: [Vec3::X, Vec3::Y, Vec3::Z],
        },
    ];
    Group::new(prims, attributes).unwrap()
}

/// Placements: similarities (rotations, uniform scales, translations), one mirrored.
fn placements(n: usize, rng: &mut Rng) -> Vec<(u32, DMat4)> {
    (0..n)
        .map(|i| {
            let axis = DVec3::new(rng.next_f32() as f64 - 0.5, 1.0, 0.3).normalize();
            let rot = DQuat::from_axis_angle(axis, 6.0 * rng.next_f32() as f64);
            let s = 0.5 + rng.next_f32() as f64;
            let t = DVec3::new(
                (i % 4) as f64 * 3.0,
                (i / 4 % 4) as f64 * 3.0,
                (i / 16) as f64 * 3.0,
            );
            let mirror = if i % 5 == 3 {
                DVec3::new(-s, s, s)
            } else {
                DVec3::splat(s)
            };
            (0, DMat4::from_scale_rotation_translation(mirror, rot, t))
        })
        .collect()
}

/// A flattened copy: each instance's primitives in world space, with the attributes the
/// loader would give them (a mirroring transform reverses the winding, as the loader's
/// placement of analytic shapes does, so that the normals keep their side).
fn flatten(g: &Group, placements: &[(u32, DMat4)]) -> (Vec<Primitive>, Vec<SurfaceAttributes>) {
    let (mut prims, mut attrs) = (Vec::new(), Vec::new());
    for (_, m) in placements {
        let p = |v: Vec3| m.transform_point3(v.as_dvec3()).as_vec3();
        let nrm = |v: Vec3| {
            let lin = glam::DMat3::from_mat4(*m);
            (lin.inverse().transpose() * v.as_dvec3())
                .normalize()
                .as_vec3()
        };
        let det = glam::DMat3::from_mat4(*m).determinant();
        for (prim, a) in g.prims.iter().zip(&g.attributes) {
            let mirror = det < 0.0;
            let shape = match prim.shape {
                Shape::Triangle { a, b, c } if mirror => Shape::Triangle {
                    a: p(a),
                    b: p(c),
                    c: p(b),
                },
                Shape::Triangle { a, b, c } => Shape::Triangle {
                    a: p(a),
                    b: p(b),
                    c: p(c),
                },
                Shape::Sphere { center, radius } => Shape::Sphere {
                    center: p(center),
                    radius: radius * det.abs().cbrt() as f32,
                },
                Shape::Disk { .. } | Shape::Cylinder { .. } => unreachable!(),
            };
            let attr = match *a {
                SurfaceAttributes::Triangle { normals, uvs } => SurfaceAttributes::Triangle {
                    normals: normals.map(|ns| reorder(ns.map(nrm), mirror)),
                    uvs: uvs.map(|t| reorder(t, mirror)),
                },
                SurfaceAttributes::Sphere { center, axes } => SurfaceAttributes::Sphere {
                    center: p(center),
                    axes: axes.map(|x| m.transform_vector3(x.as_dvec3()).normalize().as_vec3()),
                },
                other => other,
            };
            prims.push(Primitive { shape, ..*prim });
            attrs.push(attr);
        }
    }
    (prims, attrs)
}

/// `[x, y, z]`, or `[x, z, y]` when `swap`.
fn reorder<T: Copy>([x, y, z]: [T; 3], swap: bool) -> [T; 3] {
    if swap {
        [x, z, y]
    } else {
        [x, y, z]
    }
}

#[test]
fn random_rays_hit_instanced_as_flattened_geometry() {
    let mut rng = Rng::new(36, 1, 0);
    let g = group();
    let place = placements(40, &mut rng);
    let (flat, attrs) = flatten(&g, &place);
    let inst = Instances::new(vec![g], &place).unwrap();
    let shapes: Vec<Shape> = flat.iter().map(|p| p.shape).collect();
    let bvh = Bvh::build(&shapes);
    let (mut hits, mut differ, n) = (0, 0, 20_000);
    for _ in 0..n {
        // Aimed near a random instance from anywhere around the grid.
        let o = Vec3::new(4.5, 4.5, 4.5) + (rng.next_vec3() - 0.5) * 14.0;
        let at = place[rng.next_u32() as usize % place.len()]
            .1
            .w_axis
            .truncate()
            .as_vec3();
        let d = (at + (rng.next_vec3() - 0.5) * 3.0 - o).normalize();
        let ray = Ray::new(o, d);
        let a = inst.intersect(&ray, f32::INFINITY);
        let b = bvh.intersect(&ray, f32::INFINITY);
        assert_eq!(
            inst.occluded(&ray, f32::INFINITY),
            a.is_some(),
            "occluded agrees with intersect"
        );
        let (a, b) = match (a, b) {
            (Some(a), Some(b)) => (a, b),
            (None, None) => continue,
            _ => {
                differ += 1;
                continue;
            }
        };
        let k = b.prim as usize;
        let same = a.instance as usize * 4 + a.prim as usize == k;
        if !same {
            // Two surfaces within rounding of each other along the ray.
            assert!(
                (a.t - b.t).abs() <= 1e-4 * (1.0 + b.t),
                "{} vs {}",
                a.t,
                b.t
            );
            differ += 1;
            continue;
        }
        hits += 1;
        // A sphere's distance near a tangent ray is ill-conditioned (its error grows as the
        // square root of the rounding): the position and normal are compared there.
        let tol = match flat[k].shape {
            Shape::Sphere { .. } => 1e-3,
            _ => 2e-5,
        };
        assert!(
            (a.t - b.t).abs() <= tol * (1.0 + b.t),
            "t {} vs {}",
            a.t,
            b.t
        );
        let s = inst.surface(&ray, &a).unwrap();
        let fp = flat[k].shape.surface_point(&ray, b.t);
        let fnormal = fp.normal;
        let tol = tol.max(1e-4);
        assert!((s.position - fp.position).length() <= tol * (1.0 + fp.position.length()));
        assert!(
            (s.normal - fnormal).length() < tol,
            "{} vs {}",
            s.normal,
            fnormal
        );
        let (fs, fuv) = attrs[k].shading(&flat[k].shape, fp.position, fp.normal);
        let fs = if fs == fp.normal { fnormal } else { fs };
        assert!(
            (s.shading_normal - fs).length() < 10.0 * tol,
            "{} vs {}",
            s.shading_normal,
            fs
        );
        assert!((s.uv - fuv).length() < 10.0 * tol, "{} vs {}", s.uv, fuv);
        assert_eq!(s.material, flat[k].material);
    }
    assert!(hits > n / 10, "{hits} hits, {differ} differ");
    assert!(differ <= n / 1000, "{differ} of {n} rays differ");
}

/// Bounded segments: an instance blocks one exactly when the flattened copy does.
#[test]
fn bounded_segments_are_occluded_as_by_flattened_geometry() {
    let mut rng = Rng::new(36, 2, 0);
    let g = group();
    let place = placements(20, &mut rng);
    let (flat, _) = flatten(&g, &place);
    let inst = Instances::new(vec![g], &place).unwrap();
    let shapes: Vec<Shape> = flat.iter().map(|p| p.shape).collect();
    let bvh = Bvh::build(&shapes);
    let (mut blocked, mut differ, n) = (0, 0, 20_000);
    for _ in 0..n {
        let o = Vec3::new(4.5, 4.5, 1.5) + (rng.next_vec3() - 0.5) * 12.0;
        let at = place[rng.next_u32() as usize % place.len()]
            .1
            .w_axis
            .truncate()
            .as_vec3();
        let to = at + (rng.next_vec3() - 0.5) * 3.0 - o;
        let d = to.normalize();
        let t = to.length() * 1.5 * rng.next_f32();
        let ray = Ray::new(o, d);
        let a = inst.occluded(&ray, t);
        blocked += usize::from(a);
        differ += usize::from(a != bvh.occluded(&ray, t));
    }
    assert!(blocked > n / 20, "{blocked} blocked");
    assert!(differ <= n / 1000, "{differ} of {n} differ");
}

/// The memory stated in the module docs: 100 bytes an instance, 4 for its placement
/// index, about one (fewer than two) 32-byte top-level nodes an instance.
#[test]
fn memory_per_instance_is_as_documented() {
    assert_eq!(std::mem::size_of::<Instance>(), 100);
    assert_eq!(std::mem::size_of::<TopNode>(), 32);
    for n in [1usize, 2, 3, 7, 100, 1000, 4097] {
        let mut rng = Rng::new(36, 3, n as u64);
        let inst = Instances::new(vec![group()], &placements(n, &mut rng)).unwrap();
        assert_eq!(inst.len(), n);
        let per = inst.instance_bytes() as f64 / n as f64;
        assert!(per <= 168.0, "{n}: {per} bytes an instance");
        if n >= 100 {
            assert!(per <= 137.0, "{n}: {per} bytes an instance");
        }
    }
}

/// Refusals: too many instances (before any allocation for them), emitters in groups,
/// singular and projective transforms, an unknown group.
#[test]
fn refuses_what_cannot_be_instanced() {
    let too_many = vec![(0u32, DMat4::IDENTITY); MAX_INSTANCES + 1];
    let e = Instances::new(vec![group()], &too_many).unwrap_err();
    assert!(e.to_string().contains("at most"), "{e}");
    let emitting = vec![Primitive {
        shape: Shape::Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        },
        material: 0,
        light: Some(0),
    }];
    let e = Group::new(emitting, Vec::new()).unwrap_err();
    assert!(e.to_string().contains("emitters"), "{e}");
    let singular = DMat4::from_scale(DVec3::new(1.0, 0.0, 1.0));
    assert!(Instances::new(vec![group()], &[(0, singular)]).is_err());
    let mut projective = DMat4::IDENTITY;
    projective.w_axis.x = 0.5;
    projective = projective.transpose();
    assert!(Instances::new(vec![group()], &[(0, projective)]).is_err());
    assert!(Instances::new(vec![group()], &[(1, DMat4::IDENTITY)]).is_err());
}
