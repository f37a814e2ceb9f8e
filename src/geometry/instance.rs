//! Geometry instancing: shape groups, each with its own bottom-level [`Bvh`] built once,
//! placed many times by instances (a world-from-object transform and its inverse) under
//! a top-level BVH over the instances' world boxes.
//!
//! A ray is tested against an instance in the group's object space: its origin and
//! direction go through the inverse transform, the direction is made unit again and the
//! distance limit scaled by the same factor, so the group's BVH and shape tests run
//! unchanged. A hit comes back to world space: the position (for triangles the world
//! ray at the world distance, as for a flattened copy; for spheres and disks the
//! re-projected object-space point through the transform), the geometric and shading
//! normals through the inverse transpose, texture coordinates unchanged (Mitsuba's
//! `instance` does the same).
//!
//! Instances cost nothing to scenes without them: the scene holds an `Option` of this
//! set and tests it after its own BVH only when it exists.
//!
//! Memory per instance: [`Instance`] is 100 bytes (two 3x4 single-precision transforms
//! and the group index), 4 bytes map it back to its placement, and the top-level tree
//! has about one 32-byte node per instance (leaves hold [`LEAF_SIZE`] instances; fewer
//! than two nodes an instance for any count): about 136 bytes an instance, at most 168.
//! The groups' geometry is stored once.

use glam::DMat4;

use super::bvh::Bvh;
use super::{Aabb, Primitive, Ray, Shape, SurfaceAttributes, FAR_SCALE};
use crate::error::{Error, Result};
use crate::math::{Vec2, Vec3};

/// Most instances a scene may hold (about 160 MB of instances and top-level nodes).
pub const MAX_INSTANCES: usize = 1 << 20;

/// Most instances in one top-level leaf.
const LEAF_SIZE: usize = 2;

/// Depth bound of the top-level tree: median splits of at most [`MAX_INSTANCES`]
/// instances are at most 21 levels deep.
const TOP_STACK: usize = 64;

/// An affine map in single precision: `p' = cols[0] p.x + cols[1] p.y + cols[2] p.z +
/// cols[3]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    cols: [Vec3; 4],
}

impl Affine {
    fn from_dmat4(m: &DMat4) -> Affine {
        let c = |i: usize| m.col(i).truncate().as_vec3();
        Affine {
            cols: [c(0), c(1), c(2), c(3)],
        }
    }

    #[inline(always)]
    pub fn point(&self, p: Vec3) -> Vec3 {
        self.cols[0] * p.x + self.cols[1] * p.y + self.cols[2] * p.z + self.cols[3]
    }

    #[inline(always)]
    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.cols[0] * v.x + self.cols[1] * v.y + self.cols[2] * v.z
    }

    /// The transpose of the linear part applied to `n`: for the inverse of a transform,
    /// the normal transform (inverse transpose) of that transform.
    #[inline(always)]
    fn transpose_vector(&self, n: Vec3) -> Vec3 {
        Vec3::new(
            self.cols[0].dot(n),
            self.cols[1].dot(n),
            self.cols[2].dot(n),
        )
    }
}

/// Shapes placed together by instances: their primitives (materials index the scene's
/// list; none emits), shading attributes and bottom-level BVH, in object space.
#[derive(Clone, Debug)]
pub struct Group {
    prims: Vec<Primitive>,
    /// Indexed like `prims`, or empty when no primitive has any.
    attributes: Vec<SurfaceAttributes>,
    bvh: Bvh,
}

impl Group {
    /// A group of `prims` with `attributes` (one per primitive, or none).
    ///
    /// # Errors
    /// When a primitive emits (Mitsuba refuses emitters in shape groups) or the
    /// attributes do not match the primitives.
    pub fn new(prims: Vec<Primitive>, attributes: Vec<SurfaceAttributes>) -> Result<Group> {
        if prims.iter().any(|p| p.light.is_some()) {
            return Err(Error::scene(
                "a shape group holds an emitter: instancing of emitters is not supported",
            ));
        }
        if !attributes.is_empty() && attributes.len() != prims.len() {
            return Err(Error::scene(format!(
                "a shape group has {} surface attributes for {} primitives",
                attributes.len(),
                prims.len()
            )));
        }
        let none = attributes.iter().all(|a| *a == SurfaceAttributes::None);
        let attributes = if none { Vec::new() } else { attributes };
        let shapes: Vec<Shape> = prims.iter().map(|p| p.shape).collect();
        let bvh = Bvh::build(&shapes);
        Ok(Group {
            prims,
            attributes,
            bvh,
        })
    }

    /// Object-space bounds of the hittable primitives.
    pub fn bounds(&self) -> Aabb {
        self.bvh.bounds()
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }
}

/// One placement of a group: world from object and its inverse (100 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    to_world: Affine,
    to_object: Affine,
    group: u32,
}

impl Instance {
    /// The ray in object space (unit direction) and the factor from world to object
    /// distances along it; `None` when the transform loses the direction.
    #[inline(always)]
    fn object_ray(&self, ray: &Ray) -> Option<(Ray, f32)> {
        let d = self.to_object.vector(ray.dir);
        let scale = d.length();
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        let origin = self.to_object.point(ray.origin);
        Some((Ray::new(origin, d * (1.0 / scale)), scale))
    }
}

/// A hit on an instance: its world distance, the instance (its index in the placements
/// given to [`Instances::new`]) and the primitive of its group, with the object-space ray
/// and distance the hit was found at.
#[derive(Clone, Copy, Debug)]
pub struct InstanceHit {
    pub t: f32,
    pub instance: u32,
    pub prim: u32,
    /// Index in `Instances::instances` (leaf order).
    slot: u32,
    object_ray: Ray,
    t_object: f32,
}

/// What shading needs of an instance hit, in world space.
#[derive(Clone, Copy, Debug)]
pub struct InstanceSurface {
    pub position: Vec3,
    /// Unit geometric normal (the object normal through the inverse transpose).
    pub normal: Vec3,
    /// Unit shading normal, on the side of `normal`.
    pub shading_normal: Vec3,
    pub uv: Vec2,
    pub material: u32,
}

/// A node of the top-level tree (32 bytes). Leaf (`count >= 1`): instances `offset ..
/// offset + count`. Interior (`count == 0`): the left child follows the node, `offset`
/// is the right child.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct TopNode {
    min: [f32; 3],
    offset: u32,
    max: [f32; 3],
    count: u32,
}

/// The groups, the instances placing them (in leaf order) and the top-level tree.
#[derive(Clone, Debug)]
pub struct Instances {
    groups: Vec<Group>,
    instances: Vec<Instance>,
    /// `placement[i]`: the index in the placements given to [`Instances::new`] of
    /// `instances[i]`.
    placement: Vec<u32>,
    nodes: Vec<TopNode>,
    bounds: Aabb,
}

/// An instance being built: its world box and centroid.
struct Pending {
    instance: Instance,
    placement: u32,
    bounds: Aabb,
    centroid: Vec3,
}

impl Instances {
    /// Places `groups` by `placements` (group index, world-from-object transform).
    ///
    /// # Errors
    /// More than [`MAX_INSTANCES`] placements, a group index out of range, a transform
    /// that is not affine, not invertible or not finite in single precision.
    pub fn new(groups: Vec<Group>, placements: &[(u32, DMat4)]) -> Result<Instances> {
        if placements.len() > MAX_INSTANCES {
            return Err(Error::scene(format!(
                "{} instances: at most {MAX_INSTANCES} are supported",
                placements.len()
            )));
        }
        let mut pending = Vec::with_capacity(placements.len());
        for (i, &(group, m)) in placements.iter().enumerate() {
            let Some(g) = groups.get(group as usize) else {
                return Err(Error::scene(format!(
                    "instance {i} names shape group {group} of {}",
                    groups.len()
                )));
            };
            let instance = placement(i, group, &m)?;
            let b = g.bounds();
            if b.is_empty() {
                continue;
            }
            let bounds = world_bounds(&m, b);
            pending.push(Pending {
                instance,
                placement: i as u32,
                bounds,
                centroid: bounds.centroid(),
            });
        }
        let bounds = pending.iter().fold(Aabb::EMPTY, |b, p| b.union(p.bounds));
        let mut nodes = Vec::with_capacity(2 * pending.len() / LEAF_SIZE + 1);
        if !pending.is_empty() {
            build(&mut pending, 0, &mut nodes);
        }
        Ok(Instances {
            groups,
            instances: pending.iter().map(|p| p.instance).collect(),
            placement: pending.iter().map(|p| p.placement).collect(),
            nodes,
            bounds,
        })
    }

    /// World bounds of all instances (padded by a few units of rounding).
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Number of instances with something hittable.
    pub fn len(&self) -> usize {
        self.instances.len()
    }

    pub fn is_empty(&self) -> bool {
        self.instances.is_empty()
    }

    /// Bytes of the instances and the top-level tree (the groups left out).
    pub fn instance_bytes(&self) -> usize {
        self.instances.len() * (std::mem::size_of::<Instance>() + 4)
            + self.nodes.len() * std::mem::size_of::<TopNode>()
    }

    /// Writes what the image depends on (groups' primitives and attributes, the
    /// transforms) in `Debug` form.
    pub fn write_content(&self, out: &mut dyn std::fmt::Write) -> std::fmt::Result {
        for g in &self.groups {
            write!(out, "{:?}{:?}", g.prims, g.attributes)?;
        }
        write!(out, "{:?}", self.instances)
    }

    /// The closest instance hit along `ray` in `(0, t_max)`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<InstanceHit> {
        let mut closest = t_max;
        let mut best = None;
        self.walk::<()>(ray, &mut closest, |k, inst, closest| {
            let (oray, scale) = inst.object_ray(ray)?;
            let group = self.groups.get(inst.group as usize)?;
            let h = group.bvh.intersect(&oray, *closest * scale)?;
            let t = h.t / scale;
            if !(t < *closest) {
                return None;
            }
            *closest = t;
            best = Some(InstanceHit {
                t,
                instance: self.placement.get(k).copied().unwrap_or(0),
                slot: k as u32,
                prim: h.prim,
                object_ray: oray,
                t_object: h.t,
            });
            None
        });
        best
    }

    /// Whether any instance is hit along `ray` in `(0, t_max)`.
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let mut closest = t_max;
        self.walk(ray, &mut closest, |_, inst, closest| {
            let (oray, scale) = inst.object_ray(ray)?;
            let group = self.groups.get(inst.group as usize)?;
            group.bvh.occluded(&oray, *closest * scale).then_some(())
        })
        .is_some()
    }

    /// Visits the instances whose boxes the ray enters before `closest` (which `leaf` may
    /// shrink), nearest box first; stops when `leaf` returns something.
    #[inline(always)]
    fn walk<T>(
        &self,
        ray: &Ray,
        closest: &mut f32,
        mut leaf: impl FnMut(usize, &Instance, &mut f32) -> Option<T>,
    ) -> Option<T> {
        let root = self.nodes.first()?;
        let inv = super::reciprocal(ray.dir);
        let mut stack = [(0u32, 0.0f32); TOP_STACK];
        let mut len = 0;
        let mut cur = (0u32, enter(root, ray, inv, *closest)?);
        loop {
            if cur.1 <= *closest * FAR_SCALE {
                let node = self.nodes.get(cur.0 as usize)?;
                if node.count > 0 {
                    let first = node.offset as usize;
                    let end = first + node.count as usize;
                    for (k, inst) in self.instances.get(first..end)?.iter().enumerate() {
                        if let Some(r) = leaf(first + k, inst, closest) {
                            return Some(r);
                        }
                    }
                } else {
                    let (l, r) = (cur.0 + 1, node.offset);
                    let tl = self
                        .nodes
                        .get(l as usize)
                        .and_then(|n| enter(n, ray, inv, *closest));
                    let tr = self
                        .nodes
                        .get(r as usize)
                        .and_then(|n| enter(n, ray, inv, *closest));
                    let next = match (tl, tr) {
                        (Some(a), Some(b)) => {
                            let (near, far) = if a <= b {
                                ((l, a), (r, b))
                            } else {
                                ((r, b), (l, a))
                            };
                            if len < TOP_STACK {
                                stack[len] = far;
                                len += 1;
                            }
                            Some(near)
                        }
                        (Some(a), None) => Some((l, a)),
                        (None, Some(b)) => Some((r, b)),
                        (None, None) => None,
                    };
                    if let Some(n) = next {
                        cur = n;
                        continue;
                    }
                }
            }
            if len == 0 {
                return None;
            }
            len -= 1;
            cur = stack[len];
        }
    }

    /// Everything shading needs of `hit`, found along the world `ray`.
    pub fn surface(&self, ray: &Ray, hit: &InstanceHit) -> Option<InstanceSurface> {
        let inst = self.instances.get(hit.slot as usize)?;
        let group = self.groups.get(inst.group as usize)?;
        let prim = group.prims.get(hit.prim as usize)?;
        let local = prim.shape.surface_point(&hit.object_ray, hit.t_object);
        let position = match prim.shape {
            Shape::Triangle { .. } => ray.at(hit.t),
            Shape::Sphere { .. } | Shape::Disk { .. } | Shape::Cylinder { .. } => {
                inst.to_world.point(local.position)
            }
        };
        let to_world_normal = |n: Vec3| inst.to_object.transpose_vector(n).normalize_or_zero();
        let normal = to_world_normal(local.normal);
        let (shading_normal, uv) = match group.attributes.get(hit.prim as usize) {
            None | Some(SurfaceAttributes::None) => (normal, Vec2::ZERO),
            Some(a) => {
                let (s, uv) = a.shading(&prim.shape, hit.object_ray.at(hit.t_object), local.normal);
                let s = if s == local.normal {
                    normal
                } else {
                    to_world_normal(s)
                };
                (if s.dot(normal) > 0.0 { s } else { normal }, uv)
            }
        };
        Some(InstanceSurface {
            position,
            normal,
            shading_normal,
            uv,
            material: prim.material,
        })
    }
}

/// The instance for placement `i` of `group` by `m`.
fn placement(i: usize, group: u32, m: &DMat4) -> Result<Instance> {
    let r = m.row(3);
    let affine = r.x == 0.0 && r.y == 0.0 && r.z == 0.0 && r.w == 1.0;
    let det = glam::DMat3::from_mat4(*m).determinant();
    let inv = m.inverse();
    let fits = |x: &DMat4| {
        x.to_cols_array()
            .iter()
            .all(|v| v.is_finite() && v.abs() <= f32::MAX as f64)
    };
    if !affine || !(det.abs() > 0.0) || !fits(m) || !fits(&inv) {
        return Err(Error::scene(format!(
            "instance {i}: its to_world is not an invertible affine transform in single precision"
        )));
    }
    let to_world = Affine::from_dmat4(m);
    let to_object = Affine::from_dmat4(&inv);
    let finite = |a: &Affine| a.cols.iter().all(|c| c.is_finite());
    if !finite(&to_world) || !finite(&to_object) {
        return Err(Error::scene(format!(
            "instance {i}: its to_world is not an invertible affine transform in single precision"
        )));
    }
    Ok(Instance {
        to_world,
        to_object,
        group,
    })
}

/// The world box of object box `b` placed by `m` (its eight corners, in double
/// precision, padded so that the single-precision object-space tests stay inside it).
fn world_bounds(m: &DMat4, b: Aabb) -> Aabb {
    let mut lo = glam::DVec3::splat(f64::INFINITY);
    let mut hi = glam::DVec3::splat(f64::NEG_INFINITY);
    for k in 0..8 {
        let c = glam::DVec3::new(
            if k & 1 == 0 { b.min.x } else { b.max.x } as f64,
            if k & 2 == 0 { b.min.y } else { b.max.y } as f64,
            if k & 4 == 0 { b.min.z } else { b.max.z } as f64,
        );
        let p = m.transform_point3(c);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let pad = (hi - lo).max_element() * 1e-5 + (lo.abs().max(hi.abs())).max_element() * 1e-6;
    Aabb {
        min: (lo - pad).as_vec3(),
        max: (hi + pad).as_vec3(),
    }
}

/// Entry distance of `ray` into `n`'s box if it overlaps `[0, t_max]`.
#[inline(always)]
fn enter(n: &TopNode, ray: &Ray, inv: Vec3, t_max: f32) -> Option<f32> {
    let (o, i) = (ray.origin.to_array(), inv.to_array());
    let mut t0 = 0.0f32;
    let mut t1 = t_max * FAR_SCALE;
    for a in 0..3 {
        let (mut near, mut far) = ((n.min[a] - o[a]) * i[a], (n.max[a] - o[a]) * i[a]);
        if i[a] < 0.0 {
            std::mem::swap(&mut near, &mut far);
        }
        let far = far * FAR_SCALE;
        // A NaN (the origin in a slab plane of a zero direction) leaves t0/t1 as they are.
        t0 = if near > t0 { near } else { t0 };
        t1 = if far < t1 { far } else { t1 };
    }
    (t0 <= t1).then_some(t0)
}

/// Builds the subtree over `items` (median split on the widest centroid axis) into
/// `nodes`; leaves index `items` from `first`.
fn build(items: &mut [Pending], first: usize, nodes: &mut Vec<TopNode>) {
    let bounds = items.iter().fold(Aabb::EMPTY, |b, p| b.union(p.bounds));
    let me = nodes.len();
    nodes.push(TopNode {
        min: bounds.min.to_array(),
        offset: first as u32,
        max: bounds.max.to_array(),
        count: items.len() as u32,
    });
    if items.len() <= LEAF_SIZE {
        return;
    }
    let cb = items.iter().fold(Aabb::EMPTY, |b, p| b.grow(p.centroid));
    let ext = cb.max - cb.min;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    // Half, rounded up to whole leaves, so that nearly every leaf is full.
    let mid = items.len().div_ceil(2 * LEAF_SIZE) * LEAF_SIZE;
    items.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
    let (left, right) = items.split_at_mut(mid);
    build(left, first, nodes);
    let r = nodes.len() as u32;
    build(right, first + mid, nodes);
    nodes[me].offset = r;
    nodes[me].count = 0;
}

#[cfg(test)]
mod tests;
