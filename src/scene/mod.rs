//! A renderable scene: primitives and their BVH, materials, lights, camera.
//!
//! Built-in scenes live in [`cornell`]; [`SceneSpec`] names a scene the way the command
//! line does.

pub mod cornell;

use crate::bsdf::Material;
use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};
use crate::geometry::bvh::Bvh;
use crate::geometry::{offset_origin, offset_scale, Primitive, Ray, SurfacePoint};
use crate::light::{Light, SceneSphere};
use crate::math::Vec3;

/// A scene ready to render.
pub struct Scene {
    /// Name as given on the command line (used for default output names).
    pub name: String,
    pub primitives: Vec<Primitive>,
    pub bvh: Bvh,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// Index into `lights` of the environment light, if any.
    pub background: Option<u32>,
    pub camera: Camera,
    pub sphere: SceneSphere,
}

/// The closest surface a ray hits.
#[derive(Clone, Copy, Debug)]
pub struct Intersection {
    pub t: f32,
    pub point: SurfacePoint,
    pub material: u32,
    pub light: Option<u32>,
}

/// How the camera of a scene is set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSettings {
    pub width: u32,
    pub height: u32,
    pub projection: Projection,
}

impl Scene {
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
        let shapes: Vec<_> = primitives.iter().map(|p| p.shape).collect();
        let bvh = Bvh::build(&shapes);
        let bounds = bvh.bounds();
        let sphere = if bounds.is_empty() {
            SceneSphere {
                center: Vec3::ZERO,
                radius: 1.0,
            }
        } else {
            SceneSphere {
                center: bounds.centroid(),
                radius: ((bounds.max - bounds.min).length() * 0.5).max(1e-6),
            }
        };
        let background = lights
            .iter()
            .position(|l| matches!(l, Light::Background { .. }))
            .map(|i| i as u32);
        Ok(Scene {
            name,
            primitives,
            bvh,
            materials,
            lights,
            background,
            camera,
            sphere,
        })
    }

    /// Closest intersection along `ray` (whose origin is already offset off any surface).
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection> {
        let hit = self.bvh.intersect(ray, f32::INFINITY)?;
        let prim = &self.primitives[hit.prim as usize];
        Some(Intersection {
            t: hit.t,
            point: prim.shape.surface_point(ray, hit.t),
            material: prim.material,
            light: prim.light,
        })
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
        let origin = offset_origin(p, n, dir);
        let t_max = if distance.is_finite() {
            let far = p + dir * distance;
            let d = (far - origin).length();
            d * (1.0 - 1e-4) - offset_scale(far)
        } else {
            f32::INFINITY
        };
        if t_max <= 0.0 {
            return false;
        }
        self.bvh.occluded(&Ray::new(origin, dir), t_max)
    }

    /// Probability of picking one light for next event estimation or emission.
    #[inline]
    pub fn light_pick_prob(&self) -> f32 {
        1.0 / self.lights.len() as f32
    }

    /// Picks a light uniformly with `u` in [0, 1).
    #[inline]
    pub fn pick_light(&self, u: f32) -> u32 {
        ((u * self.lights.len() as f32) as usize).min(self.lights.len() - 1) as u32
    }
}

/// A scene as named on the command line: a built-in name or a file.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSpec {
    /// `smallvcm-0` ... `smallvcm-3`, `cornell`, `cornell:FLAG+FLAG`, `furnace`.
    Builtin(String),
}

impl SceneSpec {
    pub fn parse(s: &str) -> Result<SceneSpec> {
        cornell::parse_flags(s)?;
        Ok(SceneSpec::Builtin(s.to_string()))
    }

    /// Builds the scene for a camera set-up.
    pub fn build(&self, cam: CameraSettings) -> Result<Scene> {
        match self {
            SceneSpec::Builtin(name) => cornell::build(name, cam),
        }
    }

    /// A file-name-friendly form of the name.
    pub fn slug(&self) -> String {
        match self {
            SceneSpec::Builtin(name) => name.replace([':', '+'], "-"),
        }
    }
}
