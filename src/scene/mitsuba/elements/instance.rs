//! Mitsuba's `shapegroup` and `instance`: a shape group's shapes are loaded once, in its
//! object space, into a [`Group`] with its own BVH; each instance places a group by its
//! `to_world` (see [`crate::geometry::instance`]).
//!
//! As Mitsuba does, a shape group may hold shapes only: no emitter (on a shape or
//! alone), no nested `shapegroup` or `instance`; Weld refuses media on its shapes too; an instance holds exactly one shape
//! group (by `<ref>` or nested) and `to_world`. Materials are the group's shapes' own.
//! A group stands for nothing by itself. At most
//! [`MAX_INSTANCES`](crate::geometry::instance::MAX_INSTANCES) instances are placed.

use std::collections::HashMap;
use std::rc::Rc;

use glam::{DMat4, DVec3};

use super::super::parser::Node;
use super::checks::world_point;
use super::props::Props;
use super::Loader;
use crate::error::Result;
use crate::geometry::instance::{Group, Instances, MAX_INSTANCES};

/// The shape groups read so far and the instances placing them.
#[derive(Default)]
pub(super) struct Instancing {
    groups: Vec<Group>,
    /// Index in `groups` of each shape group element read.
    by_node: HashMap<*const Node, u32>,
    placements: Vec<(u32, DMat4)>,
}

impl Instancing {
    /// The instances (`None` when there are none).
    pub(super) fn finish(self) -> Result<Option<Instances>> {
        if self.placements.is_empty() {
            return Ok(None);
        }
        Instances::new(self.groups, &self.placements).map(Some)
    }
}

impl Loader<'_> {
    /// Reads a `shapegroup` (once; again it returns the same group index).
    pub(super) fn shapegroup(&mut self, node: &Rc<Node>) -> Result<u32> {
        let key = Rc::as_ptr(node);
        if let Some(&g) = self.instancing.by_node.get(&key) {
            return Ok(g);
        }
        let p = Props::new(node)?;
        // The group's shapes go to lists of their own.
        let prims = std::mem::take(&mut self.primitives);
        let attributes = std::mem::take(&mut self.attributes);
        let lights = self.lights.len();
        let loaded = self.group_shapes(node, &p);
        let group_prims = std::mem::replace(&mut self.primitives, prims);
        let group_attributes = std::mem::replace(&mut self.attributes, attributes);
        loaded?;
        // The perturbed normals and the tangents of anisotropic lobes are set up in the
        // scene's own hit path only.
        let mapped = |q: &crate::geometry::Primitive| {
            self.materials
                .get(q.material as usize)
                .is_some_and(|m| m.normal_map.is_some() || m.anisotropic())
        };
        if group_prims.iter().any(mapped) {
            return Err(node.error(
                "normal and bump maps and anisotropic roughness on the shapes of a shape group are not supported",
            ));
        }
        if self.lights.len() != lights {
            return Err(node.error("instancing of emitters is not supported (Mitsuba refuses emitters in a shape group)"));
        }
        self.finish(&p);
        let group =
            Group::new(group_prims, group_attributes).map_err(|e| node.error(e.to_string()))?;
        let index = self.instancing.groups.len() as u32;
        self.instancing.groups.push(group);
        self.instancing.by_node.insert(key, index);
        Ok(index)
    }

    /// Loads the shapes of shape group `node` (into `self.primitives`).
    fn group_shapes(&mut self, node: &Rc<Node>, p: &Props) -> Result<()> {
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            let ty = t.attr("type").unwrap_or("");
            if t.tag != "shape" {
                return Err(obj.error(format!(
                    "{} in {}: a shape group holds shapes only (Mitsuba refuses other objects; instancing of emitters is not supported)",
                    t.describe(),
                    node.describe()
                )));
            }
            if ty == "shapegroup" || ty == "instance" {
                return Err(obj.error(format!(
                    "{} in {}: nested instancing is not permitted (as in Mitsuba)",
                    t.describe(),
                    node.describe()
                )));
            }
            let sp = Props::new(&t)?;
            for o in &sp.objects {
                match self.resolve(o)?.tag.as_str() {
                    "emitter" => {
                        return Err(o.error(format!(
                            "{} in {}: instancing of emitters is not supported (as in Mitsuba)",
                            t.describe(),
                            node.describe()
                        )))
                    }
                    "medium" => {
                        return Err(o.error(format!(
                            "{} in {}: media on the shapes of a shape group are not supported (give the shapes their media outside the group)",
                            t.describe(),
                            node.describe()
                        )))
                    }
                    _ => {}
                }
            }
            p.objects_used[i].set(true);
            self.shape(&t)?;
        }
        Ok(())
    }

    /// Reads an `instance`: its shape group and `to_world`.
    pub(super) fn instance(&mut self, node: &Rc<Node>) -> Result<()> {
        if self.instancing.placements.len() >= MAX_INSTANCES {
            return Err(node.error(format!(
                "more than {MAX_INSTANCES} instances: Weld places at most that many"
            )));
        }
        let p = Props::new(node)?;
        let to_world = p.transform("to_world")?.unwrap_or_default();
        let at = p.find("to_world").unwrap_or(node);
        if !to_world.is_affine() || !(to_world.det3().abs() > 0.0) {
            return Err(at.error("an instance's to_world must be an invertible affine transform"));
        }
        let mut group = None;
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            if t.tag != "shape" || t.attr("type") != Some("shapegroup") {
                return Err(obj.error(format!(
                    "{} in {}: only a shapegroup can be placed by an instance",
                    t.describe(),
                    node.describe()
                )));
            }
            if group.is_some() {
                return Err(obj.error(format!(
                    "{} has more than one shapegroup (Mitsuba allows one per instance)",
                    node.describe()
                )));
            }
            p.objects_used[i].set(true);
            group = Some(self.shapegroup(&t)?);
        }
        let Some(group) = group else {
            return Err(node.error(
                "an instance needs a shapegroup: <ref id=\"...\"/> naming one, or one nested",
            ));
        };
        self.finish(&p);
        // The placed group's box stays within the world's coordinates.
        if let Some(g) = self.instancing.groups.get(group as usize) {
            let b = g.bounds();
            if !b.is_empty() {
                for k in 0..8 {
                    let pick = |bit: usize, lo: f32, hi: f32| {
                        f64::from(if k & bit == 0 { lo } else { hi })
                    };
                    let c = DVec3::new(
                        pick(1, b.min.x, b.max.x),
                        pick(2, b.min.y, b.max.y),
                        pick(4, b.min.z, b.max.z),
                    );
                    world_point(to_world.point(c), node, "the placed shape group's extent")?;
                }
            }
        }
        self.instancing.placements.push((group, to_world.m));
        Ok(())
    }
}
