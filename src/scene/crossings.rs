//! Queries for segments through media: the invisible boundaries a ray crosses before the
//! surface that stops it, in one traversal ([`crate::geometry::crossings`]).

use super::{Intersection, Scene};
use crate::geometry::crossings::Crossings;
use crate::geometry::instance::{InstanceHit, Instances};
use crate::geometry::{Hit, Ray, SurfacePoint};
use crate::math::Frame;

impl Scene {
    /// Per primitive, whether it is a boundary that segments cross: a `null` surface
    /// without emission that separates media. Empty when no primitive is one.
    pub(super) fn boundaries(&self) -> Vec<bool> {
        let marks: Vec<bool> = self
            .primitives
            .iter()
            .map(|p| {
                p.light.is_none()
                    && self
                        .materials
                        .get(p.material as usize)
                        .is_some_and(|m| m.is_null())
                    && self.transition(p.material).is_some()
            })
            .collect();
        if marks.contains(&true) {
            marks
        } else {
            Vec::new()
        }
    }

    /// Whether some primitive is a boundary that segments cross.
    #[inline]
    pub fn has_boundaries(&self) -> bool {
        !self.crossable.is_empty()
    }

    /// The closest hit along `ray` in `(0, t_max)` on a surface that stops it (anything
    /// but a boundary between media), with the boundaries hit before it in `out`, near to
    /// far, after those it handed out before. One traversal; [`Crossings::complete`] says
    /// whether `out` holds them all (else query the same ray again after
    /// [`Crossings::next_batch`]). Without boundaries, [`Scene::intersect`] limited to
    /// `t_max`, and `out` empty.
    pub fn intersect_crossing(
        &self,
        ray: &Ray,
        t_max: f32,
        out: &mut Crossings,
    ) -> Option<Intersection> {
        if !self.has_boundaries() {
            out.clear();
            return self.intersect(ray).filter(|h| h.t < t_max);
        }
        let hit = self
            .bvh
            .intersect_crossing(ray, t_max, &self.crossable, out);
        if let Some(instances) = &self.instances {
            // Instances hold no boundaries (media in shape groups are refused).
            let stop = hit.map_or(t_max, |h| h.t);
            if let Some(ih) = instances.intersect(ray, stop) {
                out.finish(ih.t);
                return instance_intersection(instances, ray, &ih);
            }
        }
        hit.map(|h| self.primitive_intersection(ray, h))
    }

    /// The surface point of a boundary hit that [`Scene::intersect_crossing`] reported.
    #[inline]
    pub fn crossing_point(&self, ray: &Ray, hit: Hit) -> Intersection {
        self.primitive_intersection(ray, hit)
    }
}

/// The intersection with an instance's shape.
pub(super) fn instance_intersection(
    instances: &Instances,
    ray: &Ray,
    ih: &InstanceHit,
) -> Option<Intersection> {
    let s = instances.surface(ray, ih)?;
    Some(Intersection {
        t: ih.t,
        point: SurfacePoint {
            position: s.position,
            normal: s.normal,
        },
        normal_quotient: Frame::quotient(s.normal),
        shading_normal: s.shading_normal,
        uv: s.uv,
        dp_du: crate::math::Vec3::ZERO,
        material: s.material,
        light: None,
    })
}
