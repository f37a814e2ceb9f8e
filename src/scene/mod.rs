//! A renderable scene: primitives and their BVH, materials, lights, camera.
//!
//! Built-in scenes live in [`cornell`]; Mitsuba scene files are read by [`mitsuba`] (meshes
//! by [`mesh`]); [`SceneSpec`] names a scene the way the command line does.

pub mod cornell;
mod crossings;
pub mod mesh;
pub mod mitsuba;
pub mod serialized;

use std::path::PathBuf;

use crate::bsdf::{Material, ShadingGeometry, TangentSpace};
use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};
use crate::geometry::bvh::Bvh;
use crate::geometry::instance::Instances;
use crate::geometry::{
    offset_origin, offset_scale, Primitive, Ray, Shape, SurfaceAttributes, SurfacePoint,
};
use crate::light::{Light, SceneSphere};
use crate::math::{Frame, Vec2, Vec3};
use crate::medium::{SceneMedia, Transition};
use crossings::instance_intersection;

/// A scene ready to render.
pub struct Scene {
    /// Name as given on the command line (used for default output names).
    pub name: String,
    pub primitives: Vec<Primitive>,
    /// Shading normals and texture coordinates per primitive (indexed like `primitives`),
    /// or empty when no primitive has any.
    pub attributes: Vec<SurfaceAttributes>,
    pub bvh: Bvh,
    /// What can block a finite shadow segment when that is fewer primitives than `bvh`
    /// holds: everything but the triangles on supporting planes of the scene (the walls of
    /// a room; see [`crate::geometry::supporting`]).
    segment_bvh: Option<Bvh>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// Index into `lights` of the environment light, if any.
    pub background: Option<u32>,
    pub camera: Camera,
    pub sphere: SceneSphere,
    /// Unit geometric normal of every triangle and disk, as [`Shape::surface_point`]
    /// computes it, with its frame's quotient: one load instead of a cross product, a
    /// square root and two divisions on the walks' critical path from one hit to the next.
    /// For spheres, `normal` is zero and `quotient` the orientation: 1 for the outward
    /// normal, -1 for a sphere light that emits inwards, whose geometric normal is turned
    /// to its emitting side (the inside) as Mitsuba's `flip_normals` does.
    normals: Vec<FlatNormal>,
    /// Shape groups placed by instances, tested after `bvh` (`None` without instances,
    /// which then cost one test of this field a query).
    instances: Option<Instances>,
    /// Every file the scene was loaded from (the scene file, its includes, meshes,
    /// textures, environment maps, spectra), canonical: outputs never overwrite them.
    pub inputs: Vec<PathBuf>,
    /// Participating media (empty: none, and the walks never look at media).
    pub media: SceneMedia,
    /// Per primitive: whether it is an invisible boundary between media, which segments
    /// cross (empty when there is none; see [`Scene::intersect_crossing`]).
    crossable: Vec<bool>,
}

/// A triangle's unit normal and [`Frame::quotient`] of it (16 bytes: one load a hit).
#[derive(Clone, Copy, Debug)]
struct FlatNormal {
    normal: Vec3,
    quotient: f32,
}

/// Scenes of at most this many primitives get a segment BVH when they have walls; larger
/// ones test everything (in a large mesh the tree already prunes the few walls, and a
/// second tree would cost build time and memory; the search for walls is skipped too).
const SEGMENT_BVH_SMALL: usize = 4096;

/// The BVH of the primitives that can block a finite shadow segment: all but the triangles
/// whose planes support the scene's shapes, its camera (the pinhole, the corners of the
/// square holding a thin lens or of the orthographic image plane) and its point-like
/// lights. `None` when that leaves out nothing or the scene is large (see
/// [`SEGMENT_BVH_SMALL`]). `points` are more points the planes must support (the corners
/// of the instances' box).
fn segment_bvh(
    shapes: &[Shape],
    camera: &Camera,
    lights: &[Light],
    points: &[Vec3],
) -> Option<Bvh> {
    if shapes.len() > SEGMENT_BVH_SMALL {
        return None;
    }
    let mut extra = match camera.projection {
        // A thin lens: the corners of the square that holds its disk.
        Projection::Perspective => match camera.lens {
            Some(l) => [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
                .map(|(a, b)| camera.position + (camera.right * a + camera.up * b) * l.radius)
                .to_vec(),
            None => vec![camera.position],
        },
        Projection::Orthographic => {
            let half_w = camera.right * (0.5 * camera.width as f32 * camera.pixel_size);
            let half_h = camera.up * (0.5 * camera.height as f32 * camera.pixel_size);
            let c = camera.position;
            vec![
                c - half_w - half_h,
                c + half_w - half_h,
                c - half_w + half_h,
                c + half_w + half_h,
            ]
        }
    };
    extra.extend_from_slice(points);
    for l in lights {
        match *l {
            Light::Area { p0, e1, e2, .. } => extra.extend([p0, p0 + e1, p0 + e2]),
            Light::TexturedArea(ref t) => extra.extend([t.p0, t.p0 + t.e1, t.p0 + t.e2]),
            Light::Point { position, .. } | Light::Spot { position, .. } => extra.push(position),
            Light::Projector(ref p) => extra.push(p.position),
            // Spheres and disks are shapes of the scene: the walls already support them.
            Light::Sphere { .. }
            | Light::Disk { .. }
            | Light::Directional { .. }
            | Light::Background { .. }
            | Light::EnvMap(_) => {}
        }
    }
    let walls = crate::geometry::supporting::supporting_triangles(shapes, &extra);
    let culled = walls.iter().filter(|&&w| w).count();
    if culled == 0 {
        return None;
    }
    let rest: Vec<Shape> = shapes
        .iter()
        .zip(&walls)
        .filter(|&(_, &w)| !w)
        .map(|(s, _)| *s)
        .collect();
    Some(Bvh::build(&rest))
}

/// The closest surface a ray hits.
#[derive(Clone, Copy, Debug)]
pub struct Intersection {
    pub t: f32,
    pub point: SurfacePoint,
    /// [`Frame::quotient`] of `point.normal`.
    pub normal_quotient: f32,
    /// Unit shading normal (the geometric `point.normal` unless the primitive has vertex
    /// normals or its material a normal or bump map; always on its side).
    pub shading_normal: Vec3,
    /// Texture coordinates ((0, 0) without any).
    pub uv: Vec2,
    /// dp/du where the material is anisotropic (it orients the lobe), else zero.
    pub dp_du: Vec3,
    pub material: u32,
    pub light: Option<u32>,
}

impl Intersection {
    /// What the BSDF at this hit is evaluated on.
    #[inline]
    pub fn shading(&self) -> ShadingGeometry {
        ShadingGeometry {
            normal: self.point.normal,
            normal_quotient: self.normal_quotient,
            shading_normal: self.shading_normal,
            uv: self.uv,
            dp_du: self.dp_du,
        }
    }
}

/// Largest magnitude of a world-space coordinate (of a vertex, a sphere, a light or the
/// camera) a scene may have. Two points within it are at most 2e18 apart in each
/// coordinate, so squared distances (3 * 4e36) stay well below f32's largest value
/// (3.4e38) and the pdf conversions between solid angle and area stay finite; at 1e20 a
/// squared distance overflows and the weights become NaN.
pub const MAX_COORDINATE: f32 = 1e18;

/// How the camera of a scene is set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSettings {
    pub width: u32,
    pub height: u32,
    pub projection: Projection,
}

impl Scene {
    /// Writes everything the image of this scene depends on (every primitive with its
    /// shading attributes, material, texture and light, the camera with its
    /// reconstruction filter, and the media with the transitions and the camera's medium
    /// where there are media) in `Debug` form: what [`crate::state::Fingerprint`] hashes.
    /// What is derived from these (the BVHs, the normals) is left out.
    pub fn write_content(&self, out: &mut dyn std::fmt::Write) -> std::fmt::Result {
        write!(
            out,
            "{:?}{:?}{:?}{:?}{:?}{:?}{:?}",
            self.primitives,
            self.attributes,
            self.materials,
            self.lights,
            self.background,
            self.camera,
            self.sphere
        )?;
        // Only a scene with media writes them: the fingerprints of others stay the same.
        if self.has_media() {
            write!(out, "media{:?}", self.media)?;
        }
        match &self.instances {
            Some(i) => i.write_content(out),
            None => Ok(()),
        }
    }

    /// Assembles a scene; builds the BVH and the bounding sphere.
    pub fn new(
        name: String,
        primitives: Vec<Primitive>,
        materials: Vec<Material>,
        lights: Vec<Light>,
        camera: Camera,
    ) -> Result<Scene> {
        if lights.is_empty() {
            return Err(Error::scene(format!("scene '{name}' has no light source")));
        }
        check_coordinates(&name, &primitives, &lights, &camera)?;
        let shapes: Vec<_> = primitives.iter().map(|p| p.shape).collect();
        let bvh = Bvh::build(&shapes);
        let sphere = bounding_sphere(bvh.bounds());
        check_powers(&name, &lights, &sphere)?;
        let segment_bvh = segment_bvh(&shapes, &camera, &lights, &[]);
        let normals = primitives
            .iter()
            .map(|p| match p.shape {
                Shape::Triangle { a, b, c } => {
                    let normal = (b - a).cross(c - a).normalize();
                    FlatNormal {
                        normal,
                        quotient: Frame::quotient(normal),
                    }
                }
                Shape::Disk { normal, .. } => FlatNormal {
                    normal,
                    quotient: Frame::quotient(normal),
                },
                // Cylinders carry their side in the shape.
                Shape::Cylinder { .. } => FlatNormal {
                    normal: Vec3::ZERO,
                    quotient: 1.0,
                },
                Shape::Sphere { .. } => {
                    let light = p.light.and_then(|l| lights.get(l as usize));
                    let inward = matches!(light, Some(Light::Sphere { inward: true, .. }));
                    FlatNormal {
                        normal: Vec3::ZERO,
                        quotient: if inward { -1.0 } else { 1.0 },
                    }
                }
            })
            .collect();
        let background = lights
            .iter()
            .position(|l| matches!(l, Light::Background { .. } | Light::EnvMap(_)))
            .map(|i| i as u32);
        Ok(Scene {
            name,
            primitives,
            attributes: Vec::new(),
            bvh,
            segment_bvh,
            materials,
            lights,
            background,
            camera,
            sphere,
            normals,
            instances: None,
            inputs: Vec::new(),
            media: SceneMedia::default(),
            crossable: Vec::new(),
        })
    }

    /// Adds participating media (none: the scene is unchanged).
    ///
    /// # Errors
    /// When the transitions are neither empty nor one per material, or refer to a medium
    /// that does not exist.
    pub fn with_media(mut self, media: SceneMedia) -> Result<Scene> {
        let n = media.media.len() as u32;
        if !media.transitions.is_empty() && media.transitions.len() != self.materials.len() {
            return Err(Error::scene(format!(
                "scene '{}': {} medium transitions for {} materials",
                self.name,
                media.transitions.len(),
                self.materials.len()
            )));
        }
        let refs = media
            .transitions
            .iter()
            .flatten()
            .flat_map(|t| [t.interior, t.exterior])
            .chain([media.camera]);
        if refs.flatten().any(|m| m >= n) {
            return Err(Error::scene(format!(
                "scene '{}': a surface or the camera refers to a medium that does not exist",
                self.name
            )));
        }
        self.media = media;
        // A camera that no transition encloses shares its medium with everything else
        // outside them all.
        let cam = (self.camera.position, self.camera.forward);
        let enclosed = self.enclosing_transition(cam.0, Vec3::ZERO, cam.1);
        self.media.ambient = match enclosed {
            None => self.media.camera,
            Some(_) => None,
        };
        let mut lights = vec![None; self.lights.len()];
        for p in &self.primitives {
            if let (Some(l), Some(t)) = (p.light, self.transition(p.material)) {
                if let Some(slot) = lights.get_mut(l as usize) {
                    *slot = Some(t);
                }
            }
        }
        self.media.lights = lights;
        self.crossable = self.boundaries();
        Ok(self)
    }

    /// The side facing `p` (on a surface of normal `n`, or zero) of the first medium
    /// transition along `dir` (`None`: no transition ahead).
    pub fn enclosing_transition(&self, p: Vec3, n: Vec3, dir: Vec3) -> Option<Option<u32>> {
        let mut ray = Scene::spawn_ray(p, n, dir);
        for _ in 0..=crate::medium::MAX_CROSSINGS {
            let h = self.intersect(&ray)?;
            if let Some(t) = self.transition(h.material) {
                return Some(t.towards(-ray.dir, h.point.normal));
            }
            ray = Scene::spawn_ray(h.point.position, h.point.normal, ray.dir);
        }
        None
    }

    /// Whether the scene has participating media.
    #[inline]
    pub fn has_media(&self) -> bool {
        !self.media.media.is_empty()
    }

    /// The media on the two sides of material `material`'s surfaces, if they differ
    /// from the walk's.
    #[inline]
    pub fn transition(&self, material: u32) -> Option<Transition> {
        self.media
            .transitions
            .get(material as usize)
            .copied()
            .flatten()
    }

    /// Adds shape groups placed by instances (none: the scene is unchanged). The bounding
    /// sphere grows to hold them and the walls left out of shadow segments must support
    /// them too.
    ///
    /// # Errors
    /// When an instance reaches beyond [`MAX_COORDINATE`], or a light's power overflows
    /// in the grown bounding sphere.
    pub fn with_instances(mut self, instances: Instances) -> Result<Scene> {
        if instances.is_empty() {
            return Ok(self);
        }
        let b = instances.bounds();
        for v in [b.min, b.max] {
            if !(v.is_finite() && v.abs().max_element() <= MAX_COORDINATE) {
                return Err(Error::scene(format!(
                    "scene '{}': an instance reaches a coordinate that is not finite or beyond {MAX_COORDINATE:e} ({:e}, {:e}, {:e}), so its image could not be finite",
                    self.name, v.x, v.y, v.z
                )));
            }
        }
        self.sphere = bounding_sphere(self.bvh.bounds().union(b));
        check_powers(&self.name, &self.lights, &self.sphere)?;
        let corners: Vec<Vec3> = (0..8)
            .map(|k| {
                let pick = |bit: usize, lo: f32, hi: f32| if k & bit == 0 { lo } else { hi };
                Vec3::new(
                    pick(1, b.min.x, b.max.x),
                    pick(2, b.min.y, b.max.y),
                    pick(4, b.min.z, b.max.z),
                )
            })
            .collect();
        let shapes: Vec<_> = self.primitives.iter().map(|p| p.shape).collect();
        self.segment_bvh = segment_bvh(&shapes, &self.camera, &self.lights, &corners);
        self.instances = Some(instances);
        Ok(self)
    }

    /// The shape groups and instances, if the scene has any.
    pub fn instances(&self) -> Option<&Instances> {
        self.instances.as_ref()
    }

    /// Adds shading normals and texture coordinates: one entry per primitive (or none).
    ///
    /// # Errors
    /// When `attributes` is neither empty nor as long as the primitive list.
    pub fn with_attributes(mut self, attributes: Vec<SurfaceAttributes>) -> Result<Scene> {
        if !attributes.is_empty() && attributes.len() != self.primitives.len() {
            return Err(Error::scene(format!(
                "scene '{}': {} surface attributes for {} primitives",
                self.name,
                attributes.len(),
                self.primitives.len()
            )));
        }
        let none = attributes.iter().all(|a| *a == SurfaceAttributes::None);
        self.attributes = if none { Vec::new() } else { attributes };
        Ok(self)
    }

    /// Closest intersection along `ray` (whose origin is already offset off any surface).
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection> {
        if let Some(instances) = &self.instances {
            return self.intersect_with(instances, ray);
        }
        let hit = self.bvh.intersect(ray, f32::INFINITY)?;
        Some(self.primitive_intersection(ray, hit))
    }

    /// [`Scene::intersect`] in a scene with instances: the closer of the primitives' hit
    /// and the instances' (out of line: scenes without instances never come here).
    #[inline(never)]
    fn intersect_with(&self, instances: &Instances, ray: &Ray) -> Option<Intersection> {
        let hit = self.bvh.intersect(ray, f32::INFINITY);
        let t_max = hit.map_or(f32::INFINITY, |h| h.t);
        match instances.intersect(ray, t_max) {
            None => hit.map(|h| self.primitive_intersection(ray, h)),
            Some(ih) => instance_intersection(instances, ray, &ih),
        }
    }

    /// The intersection with primitive `hit.prim` of the scene's own list.
    #[inline(always)]
    pub(crate) fn primitive_intersection(
        &self,
        ray: &Ray,
        hit: crate::geometry::Hit,
    ) -> Intersection {
        let prim = &self.primitives[hit.prim as usize];
        let (point, normal_quotient) = match prim.shape {
            Shape::Triangle { .. } => {
                let flat = self.normals[hit.prim as usize];
                let point = SurfacePoint {
                    position: ray.at(hit.t),
                    normal: flat.normal,
                };
                (point, flat.quotient)
            }
            Shape::Sphere { .. } => {
                let mut point = prim.shape.surface_point(ray, hit.t);
                if self.normals[hit.prim as usize].quotient < 0.0 {
                    point.normal = -point.normal;
                }
                (point, Frame::quotient(point.normal))
            }
            Shape::Disk { .. } => {
                let flat = self.normals[hit.prim as usize];
                (prim.shape.surface_point(ray, hit.t), flat.quotient)
            }
            Shape::Cylinder { .. } => {
                let point = prim.shape.surface_point(ray, hit.t);
                (point, Frame::quotient(point.normal))
            }
        };
        let attributes = self.attributes.get(hit.prim as usize);
        let (mut shading_normal, uv) = match attributes {
            None | Some(SurfaceAttributes::None) => (point.normal, Vec2::ZERO),
            Some(a) => a.shading(&prim.shape, point.position, point.normal),
        };
        // Normal and bump maps, anisotropic lobes: one check of the material's options on
        // the common path.
        let mut tangent = Vec3::ZERO;
        if let Some(m) = self.materials.get(prim.material as usize) {
            if m.anisotropic() && m.normal_map.is_none() {
                let a = attributes.unwrap_or(&SurfaceAttributes::None);
                tangent = a.tangents(&prim.shape, point.position, point.normal).0;
            }
            if let Some(perturbation) = &m.normal_map {
                let a = attributes.unwrap_or(&SurfaceAttributes::None);
                let (dp_du, dp_dv) = a.tangents(&prim.shape, point.position, point.normal);
                tangent = dp_du;
                let space = TangentSpace {
                    normal: point.normal,
                    shading_normal,
                    uv,
                    dp_du,
                    dp_dv,
                };
                let back = m.two_sided && point.normal.dot(ray.dir) > 0.0;
                shading_normal = perturbation.perturb(&space, back);
            }
        }
        Intersection {
            t: hit.t,
            point,
            normal_quotient,
            shading_normal,
            uv,
            dp_du: tangent,
            material: prim.material,
            light: prim.light,
        }
    }

    /// A ray leaving surface point `p` (geometric normal `n`) along `dir`.
    #[inline]
    pub fn spawn_ray(p: Vec3, n: Vec3, dir: Vec3) -> Ray {
        Ray::new(offset_origin(p, n, dir), dir)
    }

    /// True when something blocks the segment from surface point `p` (normal `n`) along
    /// unit `dir` for `distance` (`f32::INFINITY` for lights at infinity). The far end
    /// is assumed to lie on a surface, or on the camera, and is excluded.
    #[inline]
    pub fn occluded(&self, p: Vec3, n: Vec3, dir: Vec3, distance: f32) -> bool {
        // Both ends of a finite segment lie in the set the supporting planes were found for
        // (surface points, point lights, the camera): the walls cannot block it.
        let segments = self.segment_bvh.as_ref().unwrap_or(&self.bvh);
        self.occluded_in(segments, p, n, dir, distance)
    }

    /// [`Scene::occluded`] testing finite segments against `segments`.
    #[inline(always)]
    fn occluded_in(&self, segments: &Bvh, p: Vec3, n: Vec3, dir: Vec3, distance: f32) -> bool {
        let origin = offset_origin(p, n, dir);
        if !distance.is_finite() {
            let ray = Ray::new(origin, dir);
            return self.bvh.occluded(&ray, f32::INFINITY)
                || self.instances_occlude(&ray, f32::INFINITY);
        }
        // The ray is re-aimed from the offset origin at the target: a ray parallel to `dir`
        // would pass the target at the offset's distance and, where the target's surface
        // is seen at a grazing angle (two parallel planes, as a ceiling and a light facing
        // it), reach that surface well before the target, which would look like occlusion.
        let far = p + dir * distance;
        let to_far = far - origin;
        let d = to_far.length();
        let t_max = d * (1.0 - 1e-4) - offset_scale(far);
        if !(t_max > 0.0) {
            return false;
        }
        // One division, not one a coordinate.
        let ray = Ray::new(origin, to_far * (1.0 / d));
        segments.occluded(&ray, t_max) || self.instances_occlude(&ray, t_max)
    }

    /// Whether an instance blocks `ray` before `t_max` (false without instances).
    #[inline(always)]
    fn instances_occlude(&self, ray: &Ray, t_max: f32) -> bool {
        match &self.instances {
            None => false,
            Some(i) => i.occluded(ray, t_max),
        }
    }

    /// How many primitives finite shadow segments leave out (the walls found by
    /// [`crate::geometry::supporting`]; 0 when they test everything).
    pub fn segment_culled(&self) -> usize {
        self.segment_bvh
            .as_ref()
            .map_or(0, |b| self.primitives.len() - b.len())
    }
}

/// The sphere around `bounds` (the unit sphere at the origin when it is empty).
fn bounding_sphere(bounds: crate::geometry::Aabb) -> SceneSphere {
    if bounds.is_empty() {
        SceneSphere {
            center: Vec3::ZERO,
            radius: 1.0,
        }
    } else {
        SceneSphere {
            center: bounds.centroid(),
            radius: ((bounds.max - bounds.min).length() * 0.5).max(1e-6),
        }
    }
}

/// Refuses a scene with a world-space coordinate that is not finite or beyond
/// [`MAX_COORDINATE`]: its image could not be finite. The error names the scene (a scene
/// file's path) and the first offending primitive, light or the camera.
/// Refuses a light whose power (what light selection and the light BVH weigh it by) is
/// not finite in single precision: an emission too strong for its size, whose estimates
/// would overflow too, so that it never turns into a black or infinite image.
fn check_powers(name: &str, lights: &[Light], sphere: &SceneSphere) -> Result<()> {
    for light in lights {
        let power = light.power(sphere);
        if !power.is_finite() {
            let what = match light {
                Light::Area { .. } | Light::TexturedArea(_) => "an area light",
                Light::Projector(_) => "a projector",
                Light::Sphere { .. } => "a sphere light",
                Light::Disk { .. } => "a disk light",
                Light::Point { .. } => "a point light",
                Light::Directional { .. } => "a directional light",
                Light::Background { .. } => "a constant background",
                Light::Spot { .. } => "a spot light",
                Light::EnvMap(_) => "an environment map",
            };
            return Err(Error::scene(format!(
                "scene '{name}': the power of {what} overflows single precision (its emission is too strong for its size)"
            )));
        }
    }
    Ok(())
}

fn check_coordinates(
    name: &str,
    primitives: &[Primitive],
    lights: &[Light],
    camera: &Camera,
) -> Result<()> {
    let ok = |v: Vec3| v.is_finite() && v.abs().max_element() <= MAX_COORDINATE;
    let fail = |what: String, v: Vec3| {
        Err(Error::scene(format!(
            "scene '{name}': {what} has a coordinate that is not finite or beyond {MAX_COORDINATE:e} ({:e}, {:e}, {:e}), so its image could not be finite",
            v.x,
            v.y,
            v.z
        )))
    };
    for (i, p) in primitives.iter().enumerate() {
        match p.shape {
            Shape::Triangle { a, b, c } => {
                for v in [a, b, c] {
                    if !ok(v) {
                        return fail(format!("triangle {i}"), v);
                    }
                }
            }
            Shape::Sphere { center, radius } | Shape::Disk { center, radius, .. } => {
                let extent = Vec3::splat(radius);
                for v in [center, center + extent, center - extent] {
                    if !ok(v) {
                        return fail(format!("sphere or disk {i}"), v);
                    }
                }
            }
            Shape::Cylinder { .. } => {
                let b = p.shape.bounds();
                for v in [b.min, b.max] {
                    if !ok(v) {
                        return fail(format!("cylinder {i}"), v);
                    }
                }
            }
        }
    }
    for (i, l) in lights.iter().enumerate() {
        let points = match *l {
            Light::Area { p0, e1, e2, .. } => vec![p0, p0 + e1, p0 + e2],
            Light::TexturedArea(ref t) => vec![t.p0, t.p0 + t.e1, t.p0 + t.e2],
            Light::Point { position, .. } | Light::Spot { position, .. } => vec![position],
            Light::Projector(ref p) => vec![p.position],
            Light::Sphere { center, radius, .. } | Light::Disk { center, radius, .. } => {
                vec![
                    center,
                    center + Vec3::splat(radius),
                    center - Vec3::splat(radius),
                ]
            }
            Light::Directional { .. } | Light::Background { .. } | Light::EnvMap(_) => vec![],
        };
        for v in points {
            if !ok(v) {
                return fail(format!("light {i}"), v);
            }
        }
    }
    for v in [camera.position, camera.forward, camera.right, camera.up] {
        if !ok(v) {
            return fail("the camera".into(), v);
        }
    }
    Ok(())
}

/// What kind of scene a [`SceneSpec`] names: the options' defaults differ between the
/// two (the built-in presets keep SmallVCM's rules, so that they compare with SmallVCM;
/// `transport::Settings::defaults_for` has them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// A built-in scene ([`cornell`]).
    Preset,
    /// A Mitsuba scene file ([`mitsuba`]).
    File,
}

/// A scene as named on the command line: a built-in name or a file.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSpec {
    /// `smallvcm-0` ... `smallvcm-3`, `cornell`, `cornell:FLAG+FLAG`, `furnace`.
    Builtin(String),
    /// A Mitsuba XML scene file (a name ending in `.xml`, or containing a `/`).
    File(PathBuf),
}

/// True when a scene name denotes a file rather than a built-in scene.
fn is_file_name(s: &str) -> bool {
    s.to_ascii_lowercase().ends_with(".xml") || s.contains('/') || s.contains('\\')
}

impl SceneSpec {
    pub fn parse(s: &str) -> Result<SceneSpec> {
        if is_file_name(s) {
            return Ok(SceneSpec::File(PathBuf::from(s)));
        }
        cornell::parse_flags(s)?;
        Ok(SceneSpec::Builtin(s.to_string()))
    }

    /// Builds the scene for a camera set-up (files with default [`mitsuba::FileOptions`]).
    pub fn build(&self, cam: CameraSettings) -> Result<Scene> {
        self.build_with(cam, &mitsuba::FileOptions::default())
    }

    /// Builds the scene; `opts` says how to load a scene file.
    pub fn build_with(&self, cam: CameraSettings, opts: &mitsuba::FileOptions) -> Result<Scene> {
        match self {
            SceneSpec::Builtin(name) => cornell::build(name, cam),
            SceneSpec::File(path) => {
                mitsuba::load(path, opts)?.into_scene(path.display().to_string(), cam)
            }
        }
    }

    /// For a file: its film size, samples per pixel, path length and projection (read
    /// without loading meshes). `None` for built-in scenes.
    pub fn file_settings(
        &self,
        opts: &mitsuba::FileOptions,
    ) -> Result<Option<mitsuba::FileSettings>> {
        match self {
            SceneSpec::Builtin(_) => Ok(None),
            SceneSpec::File(path) => mitsuba::settings(path, opts).map(Some),
        }
    }

    /// Whether the spec names a built-in scene or a file.
    pub fn kind(&self) -> SceneKind {
        match self {
            SceneSpec::Builtin(_) => SceneKind::Preset,
            SceneSpec::File(_) => SceneKind::File,
        }
    }

    /// A file-name-friendly form of the name.
    pub fn slug(&self) -> String {
        match self {
            SceneSpec::Builtin(name) => name.replace([':', '+'], "-"),
            SceneSpec::File(path) => path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| "scene".into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    /// Shadow segments between surface points (found by random rays from inside the box)
    /// and to the lights and the camera: leaving the walls out changes no answer, up to
    /// the rounding slivers at the box's edges (see `geometry::supporting`).
    #[test]
    fn leaving_the_walls_out_of_shadow_segments_changes_nothing() {
        let cam = CameraSettings {
            width: 64,
            height: 64,
            projection: Projection::Perspective,
        };
        for name in ["smallvcm-0", "smallvcm-1", "smallvcm-2", "cornell"] {
            let scene = SceneSpec::parse(name).unwrap().build(cam).unwrap();
            assert_eq!(scene.segment_culled(), 10, "{name}: the box's walls");
            let mut rng = Rng::new(11, 0, 0);
            let surface_point = |rng: &mut Rng| loop {
                let o = scene.sphere.center + (rng.next_vec3() - 0.5) * 1.5;
                let d = uniform_sphere(rng.next_vec2()).0;
                if let Some(h) = scene.intersect(&Ray::new(o, d)) {
                    return (h.point.position, h.point.normal);
                }
            };
            let (mut blocked, mut differ, mut tested, n) = (0, 0, 0, 20_000);
            for i in 0..n {
                let (p, np) = surface_point(&mut rng);
                let (q, nq) = match i % 4 {
                    0 => (scene.camera.position, Vec3::ZERO),
                    1 => (Vec3::new(0.0, -0.5, 1.0), Vec3::ZERO), // smallvcm-2's point light
                    _ => surface_point(&mut rng),
                };
                let v = q - p;
                let dist = v.length();
                // Connections at grazing angles carry nothing and are not traced.
                if np.dot(v).abs() < 1e-3 * dist
                    || (nq != Vec3::ZERO && nq.dot(v).abs() < 1e-3 * dist)
                {
                    continue;
                }
                let full = scene.occluded_in(&scene.bvh, p, np, v / dist, dist);
                blocked += usize::from(full);
                tested += 1;
                let culled = scene.occluded(p, np, v / dist, dist);
                differ += usize::from(full != culled);
            }
            assert!(
                tested > n / 2 && blocked > tested / 10,
                "{name}: {blocked} of {tested} blocked"
            );
            assert!(
                differ <= tested / 2000,
                "{name}: {differ} of {tested} answers differ"
            );
        }
    }
}
