//! Embree 3 as an optional second ray-casting backend (`--features embree`, needs Debian's
//! `libembree-dev`), used to state Weld's own BVH's ray rate next to Embree's on the same
//! rays and triangles (`weld bench SCENE --rays`). Rendering always uses Weld's BVH.
//!
//! The wrapper crate ties the device, the scene and its committed form together by
//! lifetimes, so the backend is lent to a closure ([`with_triangles`]) rather than kept.

use embree::{Device, Geometry, IntersectContext, RayHit, TriangleMesh};

use crate::geometry::Ray;
use crate::math::Vec3;

/// The committed Embree scene of a triangle list, with one-ray queries.
pub struct Embree<'a> {
    scene: embree::CommittedScene<'a>,
}

/// `embree`'s rays use `cgmath` vectors.
fn v(p: Vec3) -> cgmath::Vector3<f32> {
    cgmath::Vector3::new(p.x, p.y, p.z)
}

impl Embree<'_> {
    /// The closest hit with `t` in `(0, t_max)`: its distance and triangle index.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<(f32, u32)> {
        let mut ctx = IntersectContext::incoherent();
        let mut r = RayHit::new(embree::Ray::segment(v(ray.origin), v(ray.dir), 0.0, t_max));
        self.scene.intersect(&mut ctx, &mut r);
        r.hit.hit().then_some((r.ray.tfar, r.hit.primID))
    }

    /// Whether anything is hit with `t` in `(0, t_max)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let mut ctx = IntersectContext::incoherent();
        let mut r = embree::Ray::segment(v(ray.origin), v(ray.dir), 0.0, t_max);
        self.scene.occluded(&mut ctx, &mut r);
        // Embree sets `tfar` to -inf for an occluded ray.
        r.tfar == f32::NEG_INFINITY
    }
}

/// Builds an Embree scene of `triangles` (one mesh, triangle `i` = primitive `i`) and calls
/// `f` with it.
pub fn with_triangles<R>(triangles: &[[Vec3; 3]], f: impl FnOnce(&Embree) -> R) -> R {
    let device = Device::new();
    let mut mesh = TriangleMesh::unanimated(&device, triangles.len(), 3 * triangles.len());
    {
        let mut verts = mesh.vertex_buffer.map();
        for (i, t) in triangles.iter().enumerate() {
            for (k, p) in t.iter().enumerate() {
                verts[3 * i + k] = cgmath::Vector4::new(p.x, p.y, p.z, 0.0);
            }
        }
    }
    {
        let mut ids = mesh.index_buffer.map();
        for i in 0..triangles.len() {
            let b = 3 * i as u32;
            ids[i] = cgmath::Vector3::new(b, b + 1, b + 2);
        }
    }
    let mut geometry = Geometry::Triangle(mesh);
    geometry.commit();
    let mut scene = embree::Scene::new(&device);
    scene.attach_geometry(geometry);
    let committed = scene.commit();
    f(&Embree { scene: committed })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::bvh::Bvh;
    use crate::geometry::Shape;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    /// Embree and Weld's BVH agree on random rays through a random triangle soup: the same
    /// triangle (or both nothing) and distances within 1e-4 relative, except where two
    /// triangles are hit at nearly the same distance.
    #[test]
    fn agrees_with_the_bvh() {
        let mut rng = Rng::new(5, 0, 0);
        let tris: Vec<[Vec3; 3]> = (0..2000)
            .map(|_| {
                let c = (rng.next_vec3() - 0.5) * 4.0;
                let mut p = || c + (rng.next_vec3() - 0.5) * 0.5;
                [p(), p(), p()]
            })
            .collect();
        let shapes: Vec<Shape> = tris
            .iter()
            .map(|t| Shape::Triangle {
                a: t[0],
                b: t[1],
                c: t[2],
            })
            .collect();
        let bvh = Bvh::build(&shapes);
        with_triangles(&tris, |e| {
            let (mut hits, mut disagree) = (0, 0);
            for _ in 0..20_000 {
                let o = (rng.next_vec3() - 0.5) * 6.0;
                let ray = Ray::new(o, uniform_sphere(rng.next_vec2()).0);
                let ours = bvh.intersect(&ray, f32::INFINITY);
                let theirs = e.intersect(&ray, f32::INFINITY);
                match (ours, theirs) {
                    (Some(h), Some((t, prim))) => {
                        hits += 1;
                        if (h.t - t).abs() > 1e-4 * t.max(1.0) || h.prim != prim {
                            disagree += 1;
                        }
                    }
                    (None, None) => {}
                    _ => disagree += 1,
                }
                if bvh.occluded(&ray, 1.0) != e.occluded(&ray, 1.0) {
                    disagree += 1;
                }
            }
            assert!(hits > 5000, "{hits}");
            assert!(disagree <= 5, "{disagree} of {hits}");
        });
    }
}
