//! Triangles on supporting planes of a scene: the walls of a room, which no segment
//! between two points of the room can cross.
//!
//! A triangle's plane *supports* a point set `S` when all of `S` lies in one closed
//! half-space of it. A segment between two points of that half-space stays in it, so it
//! can meet the plane only at an end or by lying in it: it never crosses the triangle. Shadow
//! segments between surface points, point lights and the camera (what
//! [`crate::scene::Scene::occluded`] tests for finite distances) therefore need not test
//! such triangles. Rays to lights at infinity leave the set and must test everything.
//!
//! The half-space test allows a tolerance of a few ulps of the scene's coordinates, so
//! that the walls of a transformed room (whose vertices are coplanar only up to rounding)
//! still qualify. A point that lies that little beyond a wall meets it, if at all, within
//! that distance of itself along a segment leaving it: a segment crossing such a sliver
//! does so at a grazing angle that carries no light; the far end of every shadow segment
//! and the offset origin are excluded anyway.

use rayon::prelude::*;

use super::{Aabb, Shape};
use crate::math::Vec3;

/// Shapes per chunk of the exact test (a chunk's box is tested before its shapes).
const CHUNK: usize = 64;
/// Most triangles (the largest) that get the exact test; the others are kept as occluders.
const MAX_CANDIDATES: usize = 256;
/// The tolerance in units of the largest coordinate magnitude (about 8 ulps).
const TOLERANCE: f32 = 8.0 * f32::EPSILON;
/// Directions of the quick rejection: the points of the set extreme along each (both
/// ways) are tested first; a plane with such points on both sides cannot support the set.
const DIRECTIONS: [[f32; 3]; 13] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [1.0, 1.0, -1.0],
    [1.0, -1.0, 1.0],
    [-1.0, 1.0, 1.0],
    [1.0, 1.0, 0.0],
    [1.0, -1.0, 0.0],
    [1.0, 0.0, 1.0],
    [1.0, 0.0, -1.0],
    [0.0, 1.0, 1.0],
    [0.0, 1.0, -1.0],
];

/// A triangle's plane: points `p` with `normal . p = offset`.
#[derive(Clone, Copy)]
struct Plane {
    normal: Vec3,
    offset: f32,
}

impl Plane {
    fn of(s: &Shape) -> Option<Plane> {
        let Shape::Triangle { a, b, c } = *s else {
            return None;
        };
        let normal = (b - a).cross(c - a).normalize_or_zero();
        (normal != Vec3::ZERO).then(|| Plane {
            normal,
            offset: normal.dot(a),
        })
    }

    #[inline]
    fn side(&self, p: Vec3) -> f32 {
        self.normal.dot(p) - self.offset
    }
}

/// The largest signed distance (times `sign`) of a shape's points from `plane`.
fn shape_extent(s: &Shape, plane: &Plane, sign: f32) -> f32 {
    match *s {
        Shape::Triangle { a, b, c } => (sign * plane.side(a))
            .max(sign * plane.side(b))
            .max(sign * plane.side(c)),
        Shape::Sphere { center, radius } => sign * plane.side(center) + radius.abs(),
        Shape::Disk {
            center,
            normal,
            radius,
        } => {
            // The rim reaches radius * sin(angle between the two normals) off the centre.
            let cos = plane.normal.dot(normal);
            sign * plane.side(center) + radius.abs() * (1.0 - cos * cos).max(0.0).sqrt()
        }
        Shape::Cylinder {
            base,
            axis,
            radius,
            length,
            ..
        } => {
            // The farther of its two end circles (each as a disk's rim).
            let cos = plane.normal.dot(axis);
            let rim = radius.abs() * (1.0 - cos * cos).max(0.0).sqrt();
            (sign * plane.side(base)).max(sign * plane.side(base + axis * length)) + rim
        }
    }
}

/// The largest signed distance (times `sign`) of a box's corners from `plane`.
fn box_extent(b: &Aabb, plane: &Plane, sign: f32) -> f32 {
    let n = plane.normal * sign;
    let corner = Vec3::select(n.cmpge(Vec3::ZERO), b.max, b.min);
    n.dot(corner) - sign * plane.offset
}

/// For every shape, whether it is a triangle whose plane supports the set made of all the
/// shapes and the points `extra` (the camera, point lights): see the module documentation.
/// Conservative: degenerate triangles, non-finite input and triangles beyond the
/// [`MAX_CANDIDATES`] largest candidates are reported as not supporting.
pub fn supporting_triangles(shapes: &[Shape], extra: &[Vec3]) -> Vec<bool> {
    let mut result = vec![false; shapes.len()];
    let chunks: Vec<Aabb> = shapes
        .chunks(CHUNK)
        .map(|c| c.iter().fold(Aabb::EMPTY, |b, s| b.union(s.bounds())))
        .collect();
    let all = extra.iter().fold(
        chunks.iter().fold(Aabb::EMPTY, |b, c| b.union(*c)),
        |b, &p| b.grow(p),
    );
    let finite = |s: &Shape| match *s {
        Shape::Triangle { a, b, c } => a.is_finite() && b.is_finite() && c.is_finite(),
        Shape::Sphere { center, radius } => center.is_finite() && radius.is_finite(),
        Shape::Disk {
            center,
            normal,
            radius,
        } => center.is_finite() && normal.is_finite() && radius.is_finite(),
        Shape::Cylinder {
            base,
            axis,
            radius,
            length,
            ..
        } => base.is_finite() && axis.is_finite() && radius.is_finite() && length.is_finite(),
    };
    if all.is_empty()
        || !all.min.is_finite()
        || !all.max.is_finite()
        || !shapes.par_iter().all(finite)
        || !extra.iter().all(|p| p.is_finite())
    {
        return result;
    }
    let tol = TOLERANCE * all.min.abs().max(all.max.abs()).max_element();

    // Points of the set extreme along each direction (both ways).
    let mut extremes: Vec<Vec3> = Vec::with_capacity(2 * DIRECTIONS.len());
    for d in DIRECTIONS {
        let d = Vec3::from(d);
        for sign in [1.0f32, -1.0] {
            let dir = d * sign;
            let support = |s: &Shape| -> (f32, Vec3) {
                match *s {
                    Shape::Triangle { a, b, c } => [a, b, c]
                        .into_iter()
                        .map(|p| (dir.dot(p), p))
                        .fold((f32::NEG_INFINITY, a), |m, x| if x.0 > m.0 { x } else { m }),
                    Shape::Sphere { center, radius } => {
                        let p = center + dir.normalize() * radius.abs();
                        (dir.dot(p), p)
                    }
                    Shape::Disk {
                        center,
                        normal,
                        radius,
                    } => {
                        // The rim point farthest along dir's part in the disk's plane.
                        let along = (dir - normal * dir.dot(normal)).normalize_or_zero();
                        let p = center + along * radius.abs();
                        (dir.dot(p), p)
                    }
                    Shape::Cylinder {
                        base,
                        axis,
                        radius,
                        length,
                        ..
                    } => {
                        // The rim point farthest along dir, on the end farther along it.
                        let along = (dir - axis * dir.dot(axis)).normalize_or_zero();
                        let end = if dir.dot(axis) > 0.0 {
                            base + axis * length
                        } else {
                            base
                        };
                        let p = end + along * radius.abs();
                        (dir.dot(p), p)
                    }
                }
            };
            let best = shapes
                .par_iter()
                .map(support)
                .chain(extra.par_iter().map(|&p| (dir.dot(p), p)))
                .reduce(
                    || (f32::NEG_INFINITY, Vec3::ZERO),
                    |m, x| if x.0 > m.0 { x } else { m },
                );
            if best.0 > f32::NEG_INFINITY {
                extremes.push(best.1);
            }
        }
    }

    // Quick rejection: the side of the plane every extreme point lies on (+1, -1), if any.
    let mut candidates: Vec<(usize, Plane, f32, f32)> = shapes
        .par_iter()
        .enumerate()
        .filter_map(|(i, s)| {
            let plane = Plane::of(s)?;
            let (mut above, mut below) = (false, false);
            for &e in &extremes {
                let d = plane.side(e);
                above |= d > tol;
                below |= d < -tol;
            }
            let sign = match (above, below) {
                (true, true) => return None,
                (true, false) => -1.0, // everything at or above: nothing may be below
                _ => 1.0,              // everything at or below: nothing may be above
            };
            let Shape::Triangle { a, b, c } = *s else {
                return None;
            };
            let area = (b - a).cross(c - a).length();
            Some((i, plane, sign, area))
        })
        .collect();
    candidates.sort_by(|x, y| y.3.total_cmp(&x.3).then(x.0.cmp(&y.0)));
    candidates.truncate(MAX_CANDIDATES);

    // The exact test: every shape and extra point within `tol` of the chosen side.
    let verdicts: Vec<(usize, bool)> = candidates
        .par_iter()
        .map(|&(i, plane, sign, _)| {
            let shapes_ok = chunks.iter().enumerate().all(|(k, b)| {
                box_extent(b, &plane, sign) <= tol
                    || shapes[k * CHUNK..((k + 1) * CHUNK).min(shapes.len())]
                        .iter()
                        .all(|s| shape_extent(s, &plane, sign) <= tol)
            });
            let extra_ok = extra.iter().all(|&p| sign * plane.side(p) <= tol);
            (i, shapes_ok && extra_ok)
        })
        .collect();
    for (i, ok) in verdicts {
        result[i] = ok;
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    fn quad(p: Vec3, e1: Vec3, e2: Vec3) -> [Shape; 2] {
        [
            Shape::Triangle {
                a: p,
                b: p + e1,
                c: p + e1 + e2,
            },
            Shape::Triangle {
                a: p,
                b: p + e1 + e2,
                c: p + e2,
            },
        ]
    }

    /// An open box (no front wall, at y = -1) with a sphere inside.
    fn open_box() -> Vec<Shape> {
        let (x, y, z) = (Vec3::X * 2.0, Vec3::Y * 2.0, Vec3::Z * 2.0);
        let o = Vec3::splat(-1.0);
        let mut s = Vec::new();
        s.extend(quad(o, x, y)); // floor
        s.extend(quad(o + z, y, x)); // ceiling
        s.extend(quad(o, y, z)); // left
        s.extend(quad(o + x, z, y)); // right
        s.extend(quad(o + y, z, x)); // back
        s.push(Shape::Sphere {
            center: Vec3::new(0.2, 0.1, -0.5),
            radius: 0.4,
        });
        s
    }

    #[test]
    fn the_walls_of_a_box_support_it_and_the_sphere_does_not() {
        let s = open_box();
        let camera = Vec3::new(0.0, -4.0, 0.0);
        let r = supporting_triangles(&s, &[camera]);
        assert_eq!(r, [vec![true; 10], vec![false]].concat());
    }

    #[test]
    fn a_point_outside_a_wall_keeps_that_wall() {
        let s = open_box();
        // A camera beyond the left wall (x < -1): the left wall's plane separates it.
        let r = supporting_triangles(&s, &[Vec3::new(-3.0, -4.0, 0.0)]);
        assert_eq!(&r[4..6], &[false, false]);
        assert_eq!(&r[..4], &[true; 4]);
        assert_eq!(&r[6..10], &[true; 4]);
    }

    #[test]
    fn inner_and_degenerate_triangles_are_kept() {
        let mut s = open_box();
        // A tilted inner triangle and a degenerate one.
        s.push(Shape::Triangle {
            a: Vec3::new(-0.5, 0.0, 0.0),
            b: Vec3::new(0.5, 0.2, 0.1),
            c: Vec3::new(0.0, 0.5, 0.6),
        });
        s.push(Shape::Triangle {
            a: Vec3::ZERO,
            b: Vec3::X * 0.5,
            c: Vec3::X * 0.9,
        });
        let r = supporting_triangles(&s, &[]);
        assert!(r[..10].iter().all(|&b| b));
        assert!(!r[10] && !r[11] && !r[12]);
    }

    #[test]
    fn non_finite_input_supports_nothing() {
        let mut s = open_box();
        s.push(Shape::Triangle {
            a: Vec3::splat(f32::NAN),
            b: Vec3::X,
            c: Vec3::Y,
        });
        assert!(supporting_triangles(&s, &[]).iter().all(|&b| !b));
        assert!(supporting_triangles(&[], &[]).is_empty());
    }

    /// A brute-force oracle: a segment between two random points of the box interior
    /// never crosses a triangle reported as supporting.
    #[test]
    fn no_segment_inside_crosses_a_supporting_triangle() {
        let mut s = open_box();
        // A rotated copy of the box's walls: still supporting, up to rounding.
        let rot = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1);
        for sh in &mut s {
            if let Shape::Triangle { a, b, c } = sh {
                *a = rot * *a;
                *b = rot * *b;
                *c = rot * *c;
            } else if let Shape::Sphere { center, .. } = sh {
                *center = rot * *center;
            }
        }
        let r = supporting_triangles(&s, &[]);
        assert!(r[..10].iter().all(|&b| b), "{r:?}");
        let mut rng = Rng::new(7, 0, 0);
        let mut point = || rot * (rng.next_vec3() * 1.98 - Vec3::splat(0.99));
        for _ in 0..20_000 {
            let (p, q) = (point(), point());
            let d = q - p;
            let ray = super::super::Ray::new(p, d.normalize());
            for (i, sh) in s.iter().enumerate() {
                if r[i] {
                    if let Some(t) = sh.intersect(&ray, d.length()) {
                        panic!("segment {p} -> {q} crosses supporting triangle {i} at {t}");
                    }
                }
            }
        }
    }
}
