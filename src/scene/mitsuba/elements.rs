//! What the elements of a Mitsuba scene mean: sensors, films, samplers, integrators,
//! shapes, BSDFs, emitters and their parameters, turned into Weld's primitives, materials
//! and lights.
//!
//! Every parameter an element is given must be read by the code for its plugin; what is
//! left is reported as a warning ("unused parameter"), as Mitsuba reports it (Mitsuba
//! stops; Weld goes on). Plugins Weld cannot render are errors, or with `lenient` warnings
//! with a stand-in (a grey diffuse BSDF) or without the object.
//!
//! Material approximations (Weld's materials are Lambert + Phong + mirror + smooth glass):
//! - `conductor`: a perfect mirror whose reflectance is the conductor's unpolarised Fresnel
//!   reflectance at normal incidence per RGB channel (F0 from `eta`, `k` or a named
//!   `material`), times `specular_reflectance`; `material="none"` (the default) is a
//!   perfect mirror. The angular dependence of the Fresnel term is dropped.
//! - `plastic`: Lambert with `diffuse_reflectance * (1 - F0)` plus a mirror with
//!   `specular_reflectance * F0`, F0 the dielectric Fresnel reflectance at normal incidence
//!   for `int_ior / ext_ior` (defaults 1.49 and air). The angular Fresnel and the internal
//!   scattering (`nonlinear`) are dropped.
//! - `dielectric`: smooth glass with index `int_ior / ext_ior`; `specular_reflectance`
//!   scales the reflection, `specular_transmittance` must be 1.
//! - `phong` (Mitsuba 0.5): Lambert + normalised Phong.
//! - `roughconductor`, `roughplastic`, `roughdielectric`: Weld's microfacet BSDFs
//!   (`crate::bsdf::Microfacet`), `distribution` `beckmann` (default) or `ggx`, isotropic
//!   `alpha` (default 0.1); anisotropic `alpha_u`/`alpha_v` are errors (lenient: their
//!   mean). `roughplastic`'s base is weighted by the smooth Fresnel transmission of both
//!   directions, without Mitsuba's internal-reflection normalisation and 1/eta^2;
//!   `sample_visible` is accepted and ignored (Weld samples D(m) |m.n|).
//! - `thindielectric`: Weld's thin sheet (`Material::thin_dielectric`, index
//!   `int_ior / ext_ior`); `specular_reflectance` scales the reflection,
//!   `specular_transmittance` must be 1.
//! - `null` and a missing BSDF: Mitsuba's default, diffuse with reflectance 0.5.
//!
//! Textures (`bitmap`, `checkerboard`; see [`crate::texture`]) can be given, nested or by
//! `<ref>`, for every reflectance a BSDF reads: `reflectance`, `diffuse_reflectance`
//! (diffuse, plastic, roughplastic, phong) and `specular_reflectance` (conductors,
//! dielectrics, plastics, phong); the material keeps its constant factors (e.g. the
//! plastic's 1 - F0) and the texture multiplies them at each hit. `to_uv` may be any
//! transform: its action on the (u, v, 0) plane is used. Texture coordinates: OBJ `vt`
//! (flipped, v -> 1 - v, unless `flip_tex_coords` is false, as Mitsuba does), PLY
//! `u, v` / `s, t` / `texture_u, texture_v`, and Mitsuba's parameterisations of the
//! rectangle ((x + 1) / 2, (y + 1) / 2), sphere (phi / 2 pi, theta / pi in its local frame),
//! disk (r, phi / 2 pi; interpolated over the tessellation) and cube ([0, 1]^2 per face).
//! Mesh vertex normals (OBJ `vn`, PLY `nx ny nz`; not with `face_normals`) become shading
//! normals (see [`crate::bsdf::Bsdf`] for the adjoint correction).

use std::cell::Cell;
use std::collections::HashMap;
use std::rc::Rc;
use std::sync::Arc;

use glam::DVec3;

use super::parser::{Document, Loc, Node, PROPERTY_TAGS};
use super::spectra::{self, SpectrumKind};
use super::transform::Transform;
use crate::bsdf::{Distribution, Material};
use crate::camera::Projection;
use crate::error::Result;
use crate::geometry::{Primitive, Shape, SurfaceAttributes};
use crate::light::Light;
use crate::math::{Rgb, Vec2, Vec3};
use crate::scene::mesh::{self, TriMesh};
use crate::texture::{self, Bitmap, Filter, Texture, UvTransform, Wrap};

/// Segments of tessellated disks; rings and segments of tessellated spheres.
pub const DISK_SEGMENTS: usize = 64;
pub const SPHERE_RINGS: usize = 24;
pub const SPHERE_SEGMENTS: usize = 48;

/// Mitsuba's default film size.
pub const DEFAULT_WIDTH: u32 = 768;
pub const DEFAULT_HEIGHT: u32 = 576;
/// Mitsuba's default samples per pixel.
pub const DEFAULT_SAMPLE_COUNT: u64 = 4;
/// Largest film side accepted.
const MAX_FILM_SIDE: i64 = 1 << 16;

/// Which axis a perspective sensor's field of view spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Diagonal,
    Smaller,
    Larger,
}

/// A sensor as the file describes it.
#[derive(Clone, Debug)]
pub struct SensorDesc {
    pub projection: Projection,
    pub to_world: Transform,
    /// Perspective: field of view in degrees along `fov_axis`.
    pub fov: f64,
    pub fov_axis: FovAxis,
    pub width: u32,
    pub height: u32,
    pub sample_count: u64,
    pub loc: Option<Loc>,
}

impl SensorDesc {
    /// Mitsuba's perspective camera conversion of `fov` to the field of view across the
    /// image width for an image of aspect `width / height`.
    pub fn x_fov(&self, aspect: f64) -> f64 {
        let axis = match self.fov_axis {
            FovAxis::Smaller if aspect > 1.0 => FovAxis::Y,
            FovAxis::Smaller => FovAxis::X,
            FovAxis::Larger if aspect > 1.0 => FovAxis::X,
            FovAxis::Larger => FovAxis::Y,
            a => a,
        };
        let half = (0.5 * self.fov).to_radians();
        match axis {
            FovAxis::Y => (2.0 * (half.tan() * aspect).atan()).to_degrees(),
            FovAxis::Diagonal => {
                let diagonal = 2.0 * half.tan();
                let width = diagonal / (1.0 + 1.0 / (aspect * aspect)).sqrt();
                (2.0 * (0.5 * width).atan()).to_degrees()
            }
            _ => self.fov,
        }
    }
}

/// Everything a scene file defines.
pub struct Loaded {
    pub primitives: Vec<Primitive>,
    /// Shading normals and texture coordinates, one per primitive.
    pub attributes: Vec<SurfaceAttributes>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub sensor: Option<SensorDesc>,
    /// Mitsuba's `max_depth` of the integrator (-1: unlimited).
    pub max_depth: i64,
    pub warnings: Vec<String>,
}

/// A reflectance parameter: a constant or a texture.
enum Reflectance {
    Constant(Rgb),
    Textured(Arc<Texture>),
}

/// The constant part (`default` when absent, 1 when textured) and the texture of a
/// reflectance.
fn split(r: Option<Reflectance>, default: Rgb) -> (Rgb, Option<Arc<Texture>>) {
    match r {
        None => (default, None),
        Some(Reflectance::Constant(c)) => (c, None),
        Some(Reflectance::Textured(t)) => (Rgb::ONE, Some(t)),
    }
}

/// The action of a transform on the (u, v, 0) plane.
fn uv_transform(t: &Transform) -> UvTransform {
    let o = t.point(DVec3::ZERO);
    let (ex, ey) = (t.point(DVec3::X) - o, t.point(DVec3::Y) - o);
    UvTransform {
        m: [
            [ex.x as f32, ey.x as f32, o.x as f32],
            [ex.y as f32, ey.y as f32, o.y as f32],
        ],
    }
}

/// How a colour parameter is used (decides the spectrum conversion).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ColorUse {
    Reflectance,
    Emission,
    /// Indices of refraction (`eta`, `k`): not clamped to 1.
    Unbounded,
}

/// The parameters and nested objects of one element, with the record of what was read.
struct Props<'n> {
    owner: &'n Node,
    params: Vec<&'n Node>,
    used: Vec<Cell<bool>>,
    objects: Vec<&'n Rc<Node>>,
    objects_used: Vec<Cell<bool>>,
}

/// Splits a list of numbers (separated by white space, commas or semicolons).
fn tokens(s: &str) -> Vec<&str> {
    s.split(|c: char| c.is_whitespace() || c == ',' || c == ';')
        .filter(|t| !t.is_empty())
        .collect()
}

/// Parses a finite number; `node` names the element in the error.
fn number(s: &str, node: &Node) -> Result<f64> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(node.error(format!("'{s}' is not a (finite) number"))),
    }
}

fn numbers(s: &str, node: &Node) -> Result<Vec<f64>> {
    tokens(s).into_iter().map(|t| number(t, node)).collect()
}

/// A 3-vector from `value` (1 or 3 numbers) or `x`, `y`, `z` attributes (default `d`).
fn xyz(node: &Node, d: f64) -> Result<DVec3> {
    if let Some(v) = node.attr("value") {
        if node.attr("x").is_some() || node.attr("y").is_some() || node.attr("z").is_some() {
            return Err(node.error("cannot mix 'value' with 'x', 'y', 'z'"));
        }
        return match numbers(v, node)?.as_slice() {
            [a] => Ok(DVec3::splat(*a)),
            [a, b, c] => Ok(DVec3::new(*a, *b, *c)),
            _ => Err(node.error(format!("'value' must have 1 or 3 numbers, not \"{v}\""))),
        };
    }
    let c = |n: &str| node.attr(n).map(|v| number(v, node)).unwrap_or(Ok(d));
    Ok(DVec3::new(c("x")?, c("y")?, c("z")?))
}

/// A 3-vector attribute with exactly 3 numbers.
fn vec3_attr(node: &Node, name: &str) -> Result<DVec3> {
    let v = node.attr(name).unwrap_or("");
    match numbers(v, node)?.as_slice() {
        [a, b, c] => Ok(DVec3::new(*a, *b, *c)),
        _ => Err(node.error(format!("'{name}' must have 3 numbers, not \"{v}\""))),
    }
}

/// The transform a `<transform>` element describes (operations applied in order).
pub fn transform_of(node: &Node) -> Result<Transform> {
    let mut t = Transform::IDENTITY;
    for op in &node.children {
        let m = match op.tag.as_str() {
            "translate" => Transform::translate(xyz(op, 0.0)?),
            "scale" => Transform::scale(xyz(op, 1.0)?),
            "rotate" => {
                let axis = xyz(op, 0.0)?;
                let angle = number(op.attr("angle").unwrap_or(""), op)?;
                Transform::rotate(axis, angle)
                    .ok_or_else(|| op.error("the rotation axis must not be zero"))?
            }
            "matrix" => {
                let v = numbers(op.attr("value").unwrap_or(""), op)?;
                match v.len() {
                    16 => Transform::from_rows(&v.try_into().unwrap_or([0.0; 16])),
                    9 => Transform::from_rows3(&v.try_into().unwrap_or([0.0; 9])),
                    n => return Err(op.error(format!("expected 16 or 9 numbers, found {n}"))),
                }
            }
            "lookat" => {
                let origin = vec3_attr(op, "origin")?;
                let target = vec3_attr(op, "target")?;
                let up = match op.attr("up") {
                    Some(_) => vec3_attr(op, "up")?,
                    None => DVec3::ZERO,
                };
                Transform::look_at(origin, target, up).ok_or_else(|| {
                    op.error("invalid lookat transformation (origin = target, or up parallel to the view)")
                })?
            }
            _ => return Err(op.error("not a transform operation")),
        };
        t = t.then(m);
    }
    if !t.is_finite() {
        return Err(node.error("the transform is not finite"));
    }
    Ok(t)
}

impl<'n> Props<'n> {
    fn new(owner: &'n Node) -> Result<Props<'n>> {
        let mut params: Vec<&Node> = Vec::new();
        let mut objects = Vec::new();
        for ch in &owner.children {
            if PROPERTY_TAGS.contains(&ch.tag.as_str()) {
                let name = ch.attr("name").unwrap_or("");
                if let Some(prev) = params.iter().find(|p| p.attr("name") == Some(name)) {
                    return Err(ch.error(format!(
                        "parameter '{name}' of {} is given twice (first at {})",
                        owner.describe(),
                        prev.loc
                    )));
                }
                params.push(ch);
            } else {
                objects.push(ch);
            }
        }
        Ok(Props {
            owner,
            used: params.iter().map(|_| Cell::new(false)).collect(),
            params,
            objects_used: objects.iter().map(|_| Cell::new(false)).collect(),
            objects,
        })
    }

    fn find(&self, name: &str) -> Option<&'n Node> {
        let i = self
            .params
            .iter()
            .position(|p| p.attr("name") == Some(name))?;
        self.used[i].set(true);
        Some(self.params[i])
    }

    fn has(&self, name: &str) -> bool {
        self.params.iter().any(|p| p.attr("name") == Some(name))
            || self.objects.iter().any(|o| o.attr("name") == Some(name))
    }

    /// Marks parameters as read that Weld accepts but does not need.
    fn consume(&self, names: &[&str]) {
        for n in names {
            self.find(n);
        }
    }

    fn wrong_type(&self, p: &Node, expected: &str) -> crate::Error {
        p.loc.error(format!(
            "parameter '{}' of {} must be {expected}, not <{}>",
            p.attr("name").unwrap_or(""),
            self.owner.describe(),
            p.tag
        ))
    }

    fn float(&self, name: &str) -> Result<Option<f64>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match p.tag.as_str() {
            "float" | "integer" => number(p.attr("value").unwrap_or(""), p).map(Some),
            _ => Err(self.wrong_type(p, "a <float>")),
        }
    }

    fn int(&self, name: &str) -> Result<Option<i64>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "integer" {
            return Err(self.wrong_type(p, "an <integer>"));
        }
        let v = p.attr("value").unwrap_or("");
        v.trim()
            .parse::<i64>()
            .map(Some)
            .map_err(|_| p.error(format!("'{v}' is not an integer")))
    }

    fn boolean(&self, name: &str) -> Result<Option<bool>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "boolean" {
            return Err(self.wrong_type(p, "a <boolean>"));
        }
        let v = p.attr("value").unwrap_or("");
        match v.trim().to_ascii_lowercase().as_str() {
            "true" => Ok(Some(true)),
            "false" => Ok(Some(false)),
            _ => Err(p.error(format!("'{v}' is not a boolean (true or false)"))),
        }
    }

    fn string(&self, name: &str) -> Result<Option<(&'n str, &'n Node)>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "string" {
            return Err(self.wrong_type(p, "a <string>"));
        }
        Ok(Some((p.attr("value").unwrap_or(""), p)))
    }

    fn vector(&self, name: &str) -> Result<Option<DVec3>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match p.tag.as_str() {
            "point" | "vector" => xyz(p, 0.0).map(Some),
            _ => Err(self.wrong_type(p, "a <point> or <vector>")),
        }
    }

    fn transform(&self, name: &str) -> Result<Option<Transform>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "transform" {
            return Err(self.wrong_type(p, "a <transform>"));
        }
        transform_of(p).map(Some)
    }
}

/// Builds Weld objects from a parsed document.
pub struct Loader<'d> {
    doc: &'d Document,
    lenient: bool,
    warnings: Vec<String>,
    materials: Vec<Material>,
    bsdf_cache: HashMap<*const Node, u32>,
    texture_cache: HashMap<*const Node, Arc<Texture>>,
    attributes: Vec<SurfaceAttributes>,
    default_material: Option<u32>,
    primitives: Vec<Primitive>,
    lights: Vec<Light>,
    background: Option<Rgb>,
    /// Elements being interpreted (reference cycle detection).
    active: Vec<*const Node>,
    sensor: Option<SensorDesc>,
    max_depth: Option<i64>,
    degenerate: usize,
}

/// Interprets `doc`; with `settings_only` only the sensor and the integrator are read
/// (no mesh is loaded).
pub fn load(doc: &Document, lenient: bool, settings_only: bool) -> Result<Loaded> {
    let mut l = Loader {
        doc,
        lenient,
        warnings: doc.warnings.clone(),
        materials: Vec::new(),
        bsdf_cache: HashMap::new(),
        texture_cache: HashMap::new(),
        attributes: Vec::new(),
        default_material: None,
        primitives: Vec::new(),
        lights: Vec::new(),
        background: None,
        active: Vec::new(),
        sensor: None,
        max_depth: None,
        degenerate: 0,
    };
    let root = &doc.root;
    let scene_props = Props::new(root)?;
    for ch in &root.children {
        if PROPERTY_TAGS.contains(&ch.tag.as_str()) {
            continue;
        }
        let node = l.resolve(ch)?;
        match node.tag.as_str() {
            "integrator" => {
                if l.max_depth.is_none() {
                    l.max_depth = Some(l.integrator(&node)?);
                } else {
                    l.warn(
                        &node.loc,
                        format!(
                            "only the first <integrator> is used: {} ignored",
                            node.describe()
                        ),
                    );
                }
            }
            "sensor" => {
                if l.sensor.is_none() {
                    l.sensor = l.sensor(&node)?;
                } else {
                    l.warn(
                        &node.loc,
                        format!(
                            "only the first <sensor> is used: {} ignored",
                            node.describe()
                        ),
                    );
                }
            }
            "shape" if !settings_only => l.shape(&node)?,
            "emitter" if !settings_only => l.scene_emitter(&node)?,
            "shape" | "emitter" => {}
            "bsdf" | "texture" => {
                if ch.tag != "ref" && node.attr("id").is_none() && !settings_only {
                    l.warn(
                        &node.loc,
                        format!("unused {} (no id, not inside a shape)", node.describe()),
                    );
                }
            }
            "medium" | "volume" | "phase" | "subsurface" => {
                if !settings_only {
                    l.unsupported(
                        &node,
                        "participating media and subsurface scattering are not supported",
                        "skipped",
                    )?;
                }
            }
            _ => {
                if !settings_only {
                    l.warn(
                        &node.loc,
                        format!(
                            "{} outside a plugin that uses it is ignored",
                            node.describe()
                        ),
                    );
                }
            }
        }
    }
    if !settings_only {
        // Objects of the scene were dealt with above; only stray parameters are reported.
        scene_props.objects_used.iter().for_each(|u| u.set(true));
        l.finish(&scene_props);
        if let Some(bg) = l.background {
            if l.lights.iter().any(|x| matches!(x, Light::EnvMap(_))) {
                return Err(crate::Error::scene(format!(
                    "{}: a constant and an envmap emitter cannot be combined",
                    root.loc.file.display()
                )));
            }
            l.lights.push(Light::Background { radiance: bg });
        }
        if l.degenerate > 0 {
            l.warnings.push(format!(
                "{}: {} degenerate (zero-area) triangles were dropped",
                root.loc.file.display(),
                l.degenerate
            ));
        }
        if l.sensor.is_none() {
            l.warnings.push(format!(
                "{}: no <sensor>: placing a 45-degree perspective camera that sees the whole scene",
                root.loc.file.display()
            ));
        }
    }
    Ok(Loaded {
        primitives: l.primitives,
        attributes: l.attributes,
        materials: l.materials,
        lights: l.lights,
        sensor: l.sensor,
        max_depth: l.max_depth.unwrap_or(-1),
        warnings: l.warnings,
    })
}

impl Loader<'_> {
    fn warn(&mut self, loc: &Loc, msg: impl std::fmt::Display) {
        self.warnings.push(format!("{loc}: {msg}"));
    }

    /// Warnings for everything `p`'s element was given that nobody read.
    fn finish(&mut self, p: &Props) {
        for (i, par) in p.params.iter().enumerate() {
            if !p.used[i].get() {
                let msg = format!(
                    "unused parameter '{}' in {}",
                    par.attr("name").unwrap_or(""),
                    p.owner.describe()
                );
                self.warn(&par.loc, msg);
            }
        }
        for (i, obj) in p.objects.iter().enumerate() {
            if !p.objects_used[i].get() {
                let msg = format!("unused {} in {}", obj.describe(), p.owner.describe());
                self.warn(&obj.loc, msg);
            }
        }
    }

    /// An unsupported plugin or feature: an error, or with `lenient` a warning saying
    /// what is done instead (`action`).
    fn unsupported(&mut self, node: &Node, what: &str, action: &str) -> Result<()> {
        let kind = node.attr("type").unwrap_or(&node.tag);
        if self.lenient {
            let msg = format!(
                "{}: unsupported plugin '{kind}' ({what}): {action}",
                node.describe()
            );
            self.warn(&node.loc, msg);
            Ok(())
        } else {
            Err(node.error(format!(
                "unsupported plugin '{kind}': {what} (with --lenient: {action})"
            )))
        }
    }

    /// Follows a `<ref>` to the object it names.
    fn resolve(&self, node: &Rc<Node>) -> Result<Rc<Node>> {
        if node.tag != "ref" {
            return Ok(node.clone());
        }
        let id = node.attr("id").unwrap_or("");
        self.doc
            .ids
            .get(id)
            .cloned()
            .ok_or_else(|| node.error(format!("reference to unknown id '{id}'")))
    }

    fn enter(&mut self, node: &Rc<Node>) -> Result<()> {
        let key = Rc::as_ptr(node);
        if self.active.contains(&key) {
            return Err(node.error("reference cycle: the element refers to itself"));
        }
        self.active.push(key);
        Ok(())
    }

    fn integrator(&mut self, node: &Rc<Node>) -> Result<i64> {
        let p = Props::new(node)?;
        let d = p.int("max_depth")?.unwrap_or(-1);
        if d < -1 {
            let par = p.find("max_depth").unwrap_or(node);
            return Err(par.error(format!(
                "max_depth must be -1 (unlimited) or at least 0, got {d}"
            )));
        }
        self.finish(&p);
        Ok(d)
    }

    fn sensor(&mut self, node: &Rc<Node>) -> Result<Option<SensorDesc>> {
        let p = Props::new(node)?;
        let ty = node.attr("type").unwrap_or("");
        let projection = match ty {
            "perspective" => Projection::Perspective,
            "orthographic" => Projection::Orthographic,
            "thinlens" | "telecentric" => {
                self.unsupported(
                    node,
                    "depth of field is not supported",
                    "rendered without it",
                )?;
                p.consume(&["aperture_radius", "focus_distance"]);
                if ty == "thinlens" {
                    Projection::Perspective
                } else {
                    Projection::Orthographic
                }
            }
            _ => {
                self.unsupported(
                    node,
                    "only perspective and orthographic sensors are supported",
                    "a default camera is placed",
                )?;
                return Ok(None);
            }
        };
        let to_world = p.transform("to_world")?.unwrap_or_default();
        p.consume(&[
            "near_clip",
            "far_clip",
            "focus_distance",
            "shutter_open",
            "shutter_close",
        ]);
        let (mut fov, mut fov_axis) = (45.0, FovAxis::X);
        if projection == Projection::Perspective {
            let f = p.float("fov")?;
            let focal = p.string("focal_length")?;
            match (f, focal) {
                (Some(_), Some((_, n))) => {
                    return Err(n.error("give either 'fov' or 'focal_length', not both"));
                }
                (Some(v), None) => {
                    fov = v;
                    fov_axis = match p.string("fov_axis")? {
                        None => FovAxis::X,
                        Some((a, n)) => match a.to_ascii_lowercase().as_str() {
                            "x" => FovAxis::X,
                            "y" => FovAxis::Y,
                            "diagonal" => FovAxis::Diagonal,
                            "smaller" => FovAxis::Smaller,
                            "larger" => FovAxis::Larger,
                            _ => {
                                return Err(n.error(format!(
                                    "fov_axis '{a}' is not one of x, y, diagonal, smaller, larger"
                                )))
                            }
                        },
                    };
                }
                (None, focal) => {
                    let (s, n) = focal.unwrap_or(("50mm", node));
                    let v = number(s.trim().trim_end_matches("mm"), n)?;
                    if v <= 0.0 {
                        return Err(n.error(format!("focal_length must be positive, got {s}")));
                    }
                    fov = 2.0
                        * ((36.0f64 * 36.0 + 24.0 * 24.0).sqrt() / (2.0 * v))
                            .atan()
                            .to_degrees();
                    fov_axis = FovAxis::Diagonal;
                }
            }
            if !(fov > 0.0 && fov < 180.0) {
                let par = p.find("fov").unwrap_or(node);
                return Err(par.error(format!(
                    "the field of view must be in (0, 180) degrees, got {fov}"
                )));
            }
        }
        let (mut width, mut height, mut sample_count) =
            (DEFAULT_WIDTH, DEFAULT_HEIGHT, DEFAULT_SAMPLE_COUNT);
        let (mut have_film, mut have_sampler) = (false, false);
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            match t.tag.as_str() {
                "film" if !have_film => {
                    p.objects_used[i].set(true);
                    have_film = true;
                    (width, height) = self.film(&t)?;
                }
                "sampler" if !have_sampler => {
                    p.objects_used[i].set(true);
                    have_sampler = true;
                    sample_count = self.sampler(&t)?;
                }
                _ => {}
            }
        }
        self.finish(&p);
        Ok(Some(SensorDesc {
            projection,
            to_world,
            fov,
            fov_axis,
            width,
            height,
            sample_count,
            loc: Some(node.loc.clone()),
        }))
    }

    fn film(&mut self, node: &Rc<Node>) -> Result<(u32, u32)> {
        let p = Props::new(node)?;
        let ty = node.attr("type").unwrap_or("");
        if !matches!(ty, "hdrfilm" | "specfilm" | "ldrfilm") {
            self.warn(
                &node.loc,
                format!(
                    "{}: film type '{ty}' is treated as hdrfilm",
                    node.describe()
                ),
            );
        }
        let side = |v: Option<i64>, name: &str, d: u32| -> Result<u32> {
            match v {
                None => Ok(d),
                Some(x) if (1..=MAX_FILM_SIDE).contains(&x) => Ok(x as u32),
                Some(x) => {
                    let par = p.find(name).unwrap_or(node);
                    Err(par.error(format!("{name} must be in 1..={MAX_FILM_SIDE}, got {x}")))
                }
            }
        };
        let w = side(p.int("width")?, "width", DEFAULT_WIDTH)?;
        let h = side(p.int("height")?, "height", DEFAULT_HEIGHT)?;
        // Output-format options that do not change the rendered values.
        p.consume(&[
            "pixel_format",
            "component_format",
            "file_format",
            "banner",
            "attach_log",
            "high_quality_edges",
        ]);
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            if t.tag == "rfilter" {
                p.objects_used[i].set(true);
                let fty = t.attr("type").unwrap_or("");
                if fty != "box" {
                    self.warn(
                        &t.loc,
                        format!("{}: reconstruction filter '{fty}' is not supported: using a box filter", t.describe()),
                    );
                } else {
                    let fp = Props::new(&t)?;
                    self.finish(&fp);
                }
            }
        }
        self.finish(&p);
        Ok((w, h))
    }

    fn sampler(&mut self, node: &Rc<Node>) -> Result<u64> {
        let p = Props::new(node)?;
        let n = p
            .int("sample_count")?
            .unwrap_or(DEFAULT_SAMPLE_COUNT as i64);
        if n < 1 {
            let par = p.find("sample_count").unwrap_or(node);
            return Err(par.error(format!("sample_count must be at least 1, got {n}")));
        }
        self.finish(&p);
        Ok(n as u64)
    }

    // ----- colours -----

    /// A colour parameter: `<rgb>`, `<srgb>`, `<spectrum>`, `<float>`, or a nested (or
    /// referenced) constant `<texture>` with that name.
    fn color(&mut self, p: &Props, name: &str, usage: ColorUse) -> Result<Option<Rgb>> {
        if let Some(par) = p.find(name) {
            return self.color_value(p, par, usage).map(Some);
        }
        for (i, obj) in p.objects.iter().enumerate() {
            if obj.attr("name") == Some(name) {
                p.objects_used[i].set(true);
                let t = self.resolve(obj)?;
                if t.tag != "texture" {
                    return Err(obj.error(format!(
                        "parameter '{name}' of {} must be a colour or a texture, not {}",
                        p.owner.describe(),
                        t.describe()
                    )));
                }
                return self.texture_color(&t, usage).map(Some);
            }
        }
        Ok(None)
    }

    fn texture_color(&mut self, t: &Rc<Node>, usage: ColorUse) -> Result<Rgb> {
        self.enter(t)?;
        let r = (|| {
            let p = Props::new(t)?;
            let c = match t.attr("type").unwrap_or("") {
                "uniform" => {
                    let v = p.float("value")?.unwrap_or(1.0);
                    Rgb::splat(v as f32)
                }
                "srgb" => self.color(&p, "color", usage)?.unwrap_or(Rgb::ONE),
                "bitmap" | "checkerboard" => {
                    self.unsupported(
                        t,
                        "textures vary only BSDF reflectances, not this parameter",
                        "using a constant 0.5",
                    )?;
                    return Ok(Rgb::splat(0.5));
                }
                _ => {
                    self.unsupported(t, "unknown texture plugin", "using a constant 0.5")?;
                    return Ok(Rgb::splat(0.5));
                }
            };
            self.finish(&p);
            Ok(c)
        })();
        self.active.pop();
        r
    }

    /// A reflectance parameter of a BSDF: a colour (as [`Self::color`]) or a nested or
    /// referenced `bitmap` / `checkerboard` texture with that name.
    fn reflectance(&mut self, p: &Props, name: &str) -> Result<Option<Reflectance>> {
        if p.find(name).is_none() {
            for (i, obj) in p.objects.iter().enumerate() {
                if obj.attr("name") != Some(name) {
                    continue;
                }
                let t = self.resolve(obj)?;
                if t.tag == "texture" && matches!(t.attr("type"), Some("bitmap" | "checkerboard")) {
                    p.objects_used[i].set(true);
                    return Ok(Some(Reflectance::Textured(self.texture(&t)?)));
                }
            }
        }
        Ok(self
            .color(p, name, ColorUse::Reflectance)?
            .map(Reflectance::Constant))
    }

    /// A `bitmap` or `checkerboard` texture (shared by all references to it).
    fn texture(&mut self, node: &Rc<Node>) -> Result<Arc<Texture>> {
        let key = Rc::as_ptr(node);
        if let Some(t) = self.texture_cache.get(&key) {
            return Ok(t.clone());
        }
        self.enter(node)?;
        let t = self.texture_of(node);
        self.active.pop();
        let t = Arc::new(t?);
        self.texture_cache.insert(key, t.clone());
        Ok(t)
    }

    fn texture_of(&mut self, node: &Rc<Node>) -> Result<Texture> {
        let p = Props::new(node)?;
        let to_uv = p
            .transform("to_uv")?
            .map_or(UvTransform::IDENTITY, |t| uv_transform(&t));
        let t = match node.attr("type").unwrap_or("") {
            "bitmap" => {
                let (name, fnode) = p
                    .string("filename")?
                    .ok_or_else(|| node.error("missing parameter 'filename'"))?;
                let filter = match p.string("filter_type")? {
                    None | Some(("bilinear", _)) => Filter::Bilinear,
                    Some(("nearest", _)) => Filter::Nearest,
                    Some((other, n)) => {
                        return Err(n.error(format!(
                            "filter_type '{other}' is not one of bilinear, nearest"
                        )))
                    }
                };
                let wrap = match p.string("wrap_mode")? {
                    None | Some(("repeat", _)) => Wrap::Repeat,
                    Some(("mirror", _)) => Wrap::Mirror,
                    Some(("clamp", _)) => Wrap::Clamp,
                    Some((other, n)) => {
                        return Err(n.error(format!(
                            "wrap_mode '{other}' is not one of repeat, mirror, clamp"
                        )))
                    }
                };
                let raw = p.boolean("raw")?.unwrap_or(false);
                // Storage options that do not change the values.
                p.consume(&["format", "accel"]);
                let path = self.doc.resolve_path(fnode, name);
                let image = texture::read_texture_image(&path, raw).map_err(|e| {
                    fnode.loc.error(format!(
                        "{}: cannot load texture '{name}' ({}): {e}",
                        node.describe(),
                        path.display()
                    ))
                })?;
                Texture::Bitmap(Bitmap {
                    image,
                    filter,
                    wrap,
                    to_uv,
                })
            }
            _ => Texture::Checkerboard {
                color0: self
                    .color(&p, "color0", ColorUse::Reflectance)?
                    .unwrap_or(Rgb::splat(0.4)),
                color1: self
                    .color(&p, "color1", ColorUse::Reflectance)?
                    .unwrap_or(Rgb::splat(0.2)),
                to_uv,
            },
        };
        self.finish(&p);
        Ok(t)
    }

    /// Checks that `specular_transmittance` is absent or 1 (Weld's dielectrics transmit
    /// everything the interface does not reflect); lenient: ignored with a warning.
    fn unit_transmittance(&mut self, node: &Node, p: &Props) -> Result<()> {
        if let Some(t) = self.color(p, "specular_transmittance", ColorUse::Reflectance)? {
            if t != Rgb::ONE {
                let par = p.find("specular_transmittance").unwrap_or(node);
                if !self.lenient {
                    return Err(par.error(
                        "specular_transmittance other than 1 is not supported (--lenient ignores it)",
                    ));
                }
                self.warn(
                    &par.loc,
                    "specular_transmittance other than 1 is not supported: ignored",
                );
            }
        }
        Ok(())
    }

    fn color_value(&mut self, p: &Props, par: &Node, usage: ColorUse) -> Result<Rgb> {
        let value = par.attr("value").unwrap_or("");
        let rgb = match par.tag.as_str() {
            "float" | "integer" => {
                let v = number(value, par)?;
                [v; 3]
            }
            "rgb" => match numbers(value, par)?.as_slice() {
                [v] => [*v; 3],
                [r, g, b] => [*r, *g, *b],
                _ => return Err(par.error(format!("expected 1 or 3 numbers, not \"{value}\""))),
            },
            "srgb" => {
                let enc: [f64; 3] = if let Some(hex) = value.trim().strip_prefix('#') {
                    let ok = hex.len() == 6 && hex.chars().all(|c| c.is_ascii_hexdigit());
                    if !ok {
                        return Err(par.error(format!("'{value}' is not a colour #rrggbb")));
                    }
                    let byte = |i: usize| {
                        u8::from_str_radix(&hex[i..i + 2], 16).unwrap_or(0) as f64 / 255.0
                    };
                    [byte(0), byte(2), byte(4)]
                } else {
                    match numbers(value, par)?.as_slice() {
                        [v] => [*v; 3],
                        [r, g, b] => [*r, *g, *b],
                        _ => {
                            return Err(
                                par.error(format!("expected 1 or 3 numbers, not \"{value}\""))
                            )
                        }
                    }
                };
                enc.map(spectra::srgb_to_linear)
            }
            "spectrum" => self.spectrum(par, usage)?,
            "blackbody" => {
                self.unsupported(par, "blackbody spectra are not supported", "using 1")?;
                [1.0; 3]
            }
            _ => return Err(p.wrong_type(par, "a colour (<rgb>, <srgb>, <spectrum> or <float>)")),
        };
        let mut rgb = rgb;
        if rgb.iter().any(|c| !c.is_finite()) {
            return Err(par.error("the colour is not finite"));
        }
        if usage == ColorUse::Reflectance && rgb.iter().any(|c| !(0.0..=1.0).contains(c)) {
            let msg = format!(
                "{}: reflectance {:?} is outside [0, 1]: clamped",
                par.describe(),
                rgb
            );
            self.warn(&par.loc, msg);
            rgb = rgb.map(|c| c.clamp(0.0, 1.0));
        } else if rgb.iter().any(|c| *c < 0.0) {
            let msg = format!(
                "{}: negative colour {:?}: clamped to 0",
                par.describe(),
                rgb
            );
            self.warn(&par.loc, msg);
            rgb = rgb.map(|c| c.max(0.0));
        }
        Ok(Rgb::new(rgb[0] as f32, rgb[1] as f32, rgb[2] as f32))
    }

    /// `<spectrum value="400:0.1, 500:0.2"/>`, `value="0.5"` (constant) or `filename=".spd"`.
    fn spectrum(&mut self, par: &Node, usage: ColorUse) -> Result<[f64; 3]> {
        let (value, file) = (par.attr("value"), par.attr("filename"));
        let text: String = match (value, file) {
            (Some(v), None) => v.to_string(),
            (None, Some(f)) => {
                let path = self.doc.resolve_path(par, f);
                let meta = std::fs::metadata(&path).map_err(|e| {
                    par.error(format!(
                        "cannot open spectrum file '{}': {e}",
                        path.display()
                    ))
                })?;
                if meta.len() > 1 << 20 {
                    return Err(
                        par.error(format!("spectrum file '{}' is too large", path.display()))
                    );
                }
                let s = std::fs::read_to_string(&path).map_err(|e| {
                    par.error(format!(
                        "cannot read spectrum file '{}': {e}",
                        path.display()
                    ))
                })?;
                // "wavelength value" per line, '#' comments.
                let mut pairs = Vec::new();
                for line in s.lines() {
                    let line = line.trim();
                    if line.is_empty() || line.starts_with('#') {
                        continue;
                    }
                    let t: Vec<&str> = line.split_whitespace().collect();
                    if t.len() != 2 {
                        return Err(
                            par.error(format!("malformed line in '{}': '{line}'", path.display()))
                        );
                    }
                    pairs.push(format!("{}:{}", t[0], t[1]));
                }
                pairs.join(",")
            }
            _ => return Err(par.error("give exactly one of 'value' and 'filename'")),
        };
        let toks = tokens(&text);
        if toks.len() == 1 && !toks[0].contains(':') {
            let v = number(toks[0], par)?;
            return Ok(match usage {
                ColorUse::Emission => spectra::uniform_emission_rgb(v),
                _ => [v; 3],
            });
        }
        let (mut wl, mut vals) = (Vec::new(), Vec::new());
        for t in toks {
            let (w, v) = t
                .split_once(':')
                .ok_or_else(|| par.error(format!("'{t}' is not a wavelength:value pair")))?;
            let (w, v) = (number(w, par)?, number(v, par)?);
            if wl.last().is_some_and(|&last| w < last) {
                return Err(par.error("wavelengths must be given in increasing order"));
            }
            wl.push(w);
            vals.push(v);
        }
        if wl.is_empty() {
            return Err(par.error("empty spectrum"));
        }
        let kind = match usage {
            ColorUse::Reflectance => SpectrumKind::Reflectance,
            _ => SpectrumKind::Unbounded,
        };
        let (rgb, clamped) = spectra::spectrum_to_rgb(&wl, &vals, kind);
        if clamped {
            let msg = format!(
                "{}: spectrum outside the sRGB gamut: clamped",
                par.describe()
            );
            self.warn(&par.loc, msg);
        }
        Ok(rgb)
    }

    /// An index of refraction: a number or a name from Mitsuba's list.
    fn ior(&self, p: &Props, name: &str, default: f64) -> Result<f64> {
        let Some(par) = p.find(name) else {
            return Ok(default);
        };
        let v = match par.tag.as_str() {
            "float" | "integer" => number(par.attr("value").unwrap_or(""), par)?,
            "string" => {
                let s = par.attr("value").unwrap_or("");
                spectra::named_ior(s)
                    .ok_or_else(|| par.error(format!("unknown index of refraction '{s}'")))?
            }
            _ => return Err(p.wrong_type(par, "a <float> or a <string> naming a material")),
        };
        if v <= 0.0 {
            return Err(par.error(format!("the index of refraction must be positive, got {v}")));
        }
        Ok(v)
    }

    // ----- BSDFs -----

    fn default_material(&mut self) -> u32 {
        *self.default_material.get_or_insert_with(|| {
            self.materials.push(Material::lambert(Rgb::splat(0.5)));
            self.materials.len() as u32 - 1
        })
    }

    /// The material index of a `<bsdf>` (shared by all references to it).
    fn bsdf(&mut self, node: &Rc<Node>) -> Result<u32> {
        let key = Rc::as_ptr(node);
        if let Some(&i) = self.bsdf_cache.get(&key) {
            return Ok(i);
        }
        self.enter(node)?;
        let m = self.bsdf_material(node);
        self.active.pop();
        let m = m?;
        self.materials.push(m);
        let i = self.materials.len() as u32 - 1;
        self.bsdf_cache.insert(key, i);
        Ok(i)
    }

    fn stand_in(&mut self, node: &Node, what: &str) -> Result<Material> {
        let kind = node.attr("type").unwrap_or("");
        if self.lenient {
            let msg = format!(
                "{}: unsupported BSDF '{kind}' ({what}): using a grey diffuse stand-in (reflectance 0.5)",
                node.describe()
            );
            self.warn(&node.loc, msg);
            Ok(Material::lambert(Rgb::splat(0.5)))
        } else {
            Err(node.error(format!(
                "unsupported BSDF '{kind}': {what} (--lenient uses a grey diffuse stand-in)"
            )))
        }
    }

    /// A conductor's complex index of refraction (eta, k) relative to `ext_eta`, from
    /// `material` or `eta`/`k`; `None` for `material="none"` and the default (a perfect
    /// reflector).
    fn conductor_ior(&mut self, p: &Props) -> Result<Option<([f64; 3], [f64; 3])>> {
        let named = p.string("material")?;
        let has_eta = p.has("eta") || p.has("k");
        Ok(match (named, has_eta) {
            (Some((_, n)), true) => {
                return Err(n.error("give either 'material' or 'eta' and 'k', not both"));
            }
            (None, false) => None,
            (Some((name, n)), false) => {
                if name == "none" {
                    None
                } else {
                    let (eta, k) = spectra::named_conductor(name)
                        .ok_or_else(|| n.error(format!("unknown conductor material '{name}'")))?;
                    let ext = self.ior(p, "ext_eta", 1.0)?;
                    Some((eta.map(|e| e / ext), k.map(|k| k / ext)))
                }
            }
            (None, true) => {
                let eta = self
                    .color(p, "eta", ColorUse::Unbounded)?
                    .unwrap_or(Rgb::ZERO);
                let k = self.color(p, "k", ColorUse::Unbounded)?.unwrap_or(Rgb::ONE);
                let ext = self.ior(p, "ext_eta", 1.0)?;
                let v = |c: Rgb| [c.x as f64 / ext, c.y as f64 / ext, c.z as f64 / ext];
                Some((v(eta), v(k)))
            }
        })
    }

    /// The microfacet parameters of a rough BSDF: `distribution` (`beckmann`, the default,
    /// or `ggx`) and the isotropic `alpha` (default 0.1). Anisotropic `alpha_u`/`alpha_v`
    /// are errors (lenient: their mean, with a warning).
    fn microfacet(&mut self, node: &Node, p: &Props) -> Result<(Distribution, f32)> {
        let distribution = match p.string("distribution")? {
            None => Distribution::Beckmann,
            Some(("beckmann", _)) => Distribution::Beckmann,
            Some(("ggx", _)) => Distribution::Ggx,
            Some((other, n)) => {
                if !self.lenient {
                    return Err(n.error(format!(
                        "microfacet distribution '{other}' is not supported (ggx or beckmann; --lenient uses beckmann)"
                    )));
                }
                let msg = format!(
                    "{}: microfacet distribution '{other}' is not supported: using beckmann",
                    node.describe()
                );
                self.warn(&n.loc, msg);
                Distribution::Beckmann
            }
        };
        p.consume(&["sample_visible"]);
        let alpha = if p.has("alpha_u") || p.has("alpha_v") {
            let u = p.float("alpha_u")?;
            let v = p.float("alpha_v")?;
            let par = p
                .find("alpha_u")
                .or_else(|| p.find("alpha_v"))
                .unwrap_or(node);
            let (u, v) = (u.or(v).unwrap_or(0.1), v.or(u).unwrap_or(0.1));
            if p.has("alpha") {
                return Err(par.error("give either 'alpha' or 'alpha_u' and 'alpha_v', not both"));
            }
            if u != v {
                if !self.lenient {
                    return Err(par.error(
                        "anisotropic roughness (alpha_u != alpha_v) is not supported (--lenient uses their mean)",
                    ));
                }
                let msg = format!(
                    "{}: anisotropic roughness is not supported: using the mean of alpha_u and alpha_v",
                    node.describe()
                );
                self.warn(&par.loc, msg);
            }
            0.5 * (u + v)
        } else {
            p.float("alpha")?.unwrap_or(0.1)
        };
        if !(alpha > 0.0 && alpha.is_finite()) {
            let par = p.find("alpha").unwrap_or(node);
            return Err(par.error(format!("alpha must be positive, got {alpha}")));
        }
        // Below 1e-4 the distribution's f32 arithmetic breaks down.
        Ok((distribution, (alpha as f32).max(1e-4)))
    }

    fn bsdf_material(&mut self, node: &Rc<Node>) -> Result<Material> {
        let ty = node.attr("type").unwrap_or("");
        let p = Props::new(node)?;
        let one = Rgb::ONE;
        let m = match ty {
            "diffuse" => {
                let r = self.reflectance(&p, "reflectance")?;
                let (c, tex) = split(r, Rgb::splat(0.5));
                let mut m = Material::lambert(c);
                m.textures.diffuse = tex;
                m
            }
            "twosided" => {
                let mut inner = Vec::new();
                for (i, obj) in p.objects.iter().enumerate() {
                    let t = self.resolve(obj)?;
                    if t.tag == "bsdf" {
                        p.objects_used[i].set(true);
                        inner.push(t);
                    }
                }
                if inner.is_empty() {
                    return Err(node.error("needs a nested <bsdf>"));
                }
                if inner.len() > 1 {
                    if !self.lenient {
                        return Err(node.error(
                            "different BSDFs on the two sides are not supported (--lenient uses the first on both)",
                        ));
                    }
                    let msg = format!(
                        "{}: different BSDFs on the two sides: using the first on both",
                        node.describe()
                    );
                    self.warn(&node.loc, msg);
                }
                let i = self.bsdf(&inner[0])?;
                let mut m = self.materials[i as usize].clone();
                m.two_sided = true;
                m
            }
            "conductor" => {
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, tex) = split(r, one);
                let f0 = match self.conductor_ior(&p)? {
                    None => [1.0; 3],
                    Some((eta, k)) => spectra::conductor_f0(eta, k),
                };
                let f0 = Rgb::new(f0[0] as f32, f0[1] as f32, f0[2] as f32);
                let mut m = Material::mirror(spec * f0);
                m.textures.specular = tex;
                m
            }
            "roughconductor" => {
                let (distribution, alpha) = self.microfacet(node, &p)?;
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, spec_tex) = split(r, one);
                // material="none": a perfect reflector (eta 0, k 1 gives F = 1).
                let (eta, k) = self.conductor_ior(&p)?.unwrap_or(([0.0; 3], [1.0; 3]));
                let rgb = |c: [f64; 3]| Rgb::new(c[0] as f32, c[1] as f32, c[2] as f32);
                let mut m = Material::rough_conductor(distribution, alpha, rgb(eta), rgb(k));
                if let Some(r) = m.rough.as_mut() {
                    r.specular = spec;
                }
                m.textures.specular = spec_tex;
                m
            }
            "dielectric" | "thindielectric" => {
                let int = self.ior(&p, "int_ior", 1.5046)?;
                let ext = self.ior(&p, "ext_ior", 1.000277)?;
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, tex) = split(r, one);
                self.unit_transmittance(node, &p)?;
                let eta = (int / ext) as f32;
                let mut m = if ty == "dielectric" {
                    Material::glass(eta)
                } else {
                    Material::thin_dielectric(eta)
                };
                m.mirror = spec;
                m.textures.specular = tex;
                m
            }
            "roughdielectric" => {
                let (distribution, alpha) = self.microfacet(node, &p)?;
                let int = self.ior(&p, "int_ior", 1.5046)?;
                let ext = self.ior(&p, "ext_ior", 1.000277)?;
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, tex) = split(r, one);
                self.unit_transmittance(node, &p)?;
                let mut m = Material::rough_dielectric(distribution, alpha, (int / ext) as f32);
                if let Some(r) = m.rough.as_mut() {
                    r.specular = spec;
                }
                m.textures.specular = tex;
                m
            }
            "plastic" => {
                let r = self.reflectance(&p, "diffuse_reflectance")?;
                let (diffuse, diffuse_tex) = split(r, Rgb::splat(0.5));
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, spec_tex) = split(r, one);
                let int = self.ior(&p, "int_ior", 1.49)?;
                let ext = self.ior(&p, "ext_ior", 1.000277)?;
                p.consume(&["nonlinear"]);
                let f0 = spectra::dielectric_f0(int / ext) as f32;
                let mut m = Material {
                    mirror: spec * f0,
                    ..Material::lambert(diffuse * (1.0 - f0))
                };
                m.textures.diffuse = diffuse_tex;
                m.textures.specular = spec_tex;
                m
            }
            "roughplastic" => {
                let (distribution, alpha) = self.microfacet(node, &p)?;
                let r = self.reflectance(&p, "diffuse_reflectance")?;
                let (diffuse, diffuse_tex) = split(r, Rgb::splat(0.5));
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, spec_tex) = split(r, one);
                let int = self.ior(&p, "int_ior", 1.49)?;
                let ext = self.ior(&p, "ext_ior", 1.000277)?;
                p.consume(&["nonlinear"]);
                let mut m =
                    Material::rough_plastic(distribution, alpha, (int / ext) as f32, diffuse);
                if let Some(r) = m.rough.as_mut() {
                    r.specular = spec;
                }
                m.textures.diffuse = diffuse_tex;
                m.textures.specular = spec_tex;
                m
            }
            "phong" => {
                let r = self.reflectance(&p, "diffuse_reflectance")?;
                let (diffuse, diffuse_tex) = split(r, Rgb::splat(0.5));
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, spec_tex) = split(r, Rgb::splat(0.2));
                let e = p.float("exponent")?.unwrap_or(30.0);
                if e <= 0.0 {
                    return Err(p
                        .find("exponent")
                        .unwrap_or(node)
                        .error("exponent must be positive"));
                }
                let mut m = Material::glossy(diffuse, spec, e as f32);
                m.textures.diffuse = diffuse_tex;
                m.textures.specular = spec_tex;
                m
            }
            "null" => {
                let msg = format!(
                    "{}: the null BSDF is replaced by Mitsuba's default (diffuse 0.5)",
                    node.describe()
                );
                self.warn(&node.loc, msg);
                Material::lambert(Rgb::splat(0.5))
            }
            "roughcoating" => {
                return self.stand_in(
                    node,
                    "rough coatings are not yet supported by the renderer's materials",
                );
            }
            "bumpmap" | "normalmap" | "mask" | "blendbsdf" | "principled" | "principledthin"
            | "measured" | "pplastic" | "hair" | "polarizer" | "retarder" | "circular"
            | "coating" | "difftrans" | "ward" | "irawan" | "dipole" | "mixturebsdf" => {
                return self.stand_in(node, "not supported by the renderer's materials");
            }
            _ => return self.stand_in(node, "unknown BSDF plugin"),
        };
        self.finish(&p);
        Ok(m)
    }

    // ----- emitters -----

    fn scene_emitter(&mut self, node: &Rc<Node>) -> Result<()> {
        let p = Props::new(node)?;
        match node.attr("type").unwrap_or("") {
            "point" => {
                let intensity = self
                    .color(&p, "intensity", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let pos = p.vector("position")?;
                let tw = p.transform("to_world")?;
                let position = match (pos, tw) {
                    (Some(_), Some(_)) => {
                        return Err(node.error("give either 'position' or 'to_world', not both"))
                    }
                    (Some(v), None) => v,
                    (None, Some(t)) => t.point(DVec3::ZERO),
                    (None, None) => DVec3::ZERO,
                };
                self.lights.push(Light::Point {
                    position: position.as_vec3(),
                    intensity,
                });
            }
            "directional" => {
                let irradiance = self
                    .color(&p, "irradiance", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let dir = p.vector("direction")?;
                let tw = p.transform("to_world")?;
                let d = match (dir, tw) {
                    (Some(_), Some(_)) => {
                        return Err(node.error("give either 'direction' or 'to_world', not both"))
                    }
                    (Some(v), None) => v,
                    (None, Some(t)) => t.vector(DVec3::Z),
                    (None, None) => DVec3::Z,
                };
                let d = d
                    .try_normalize()
                    .ok_or_else(|| node.error("the direction must not be zero"))?;
                self.lights
                    .push(Light::directional(d.as_vec3(), irradiance));
            }
            "constant" => {
                let radiance = self
                    .color(&p, "radiance", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                *self.background.get_or_insert(Rgb::ZERO) += radiance;
            }
            "area" => return Err(node.error("an area emitter must be nested in a <shape>")),
            "spot" => {
                let intensity = self
                    .color(&p, "intensity", ColorUse::Emission)?
                    .unwrap_or(Rgb::ONE);
                let cutoff = p.float("cutoff_angle")?.unwrap_or(20.0);
                let beam = p.float("beam_width")?.unwrap_or(cutoff * 0.75);
                if !(cutoff > 0.0 && cutoff <= 180.0) {
                    return Err(node.error("'cutoff_angle' must be in (0, 180] degrees"));
                }
                if !(beam >= 0.0) {
                    return Err(node.error("'beam_width' must not be negative"));
                }
                let beam = if beam > cutoff {
                    self.warn(
                        &node.loc,
                        format!("{}: beam_width > cutoff_angle, clamped", node.describe()),
                    );
                    cutoff
                } else {
                    beam
                };
                let t = p.transform("to_world")?.unwrap_or(Transform::IDENTITY);
                let d = t
                    .vector(DVec3::Z)
                    .try_normalize()
                    .ok_or_else(|| node.error("the spot direction (to_world z axis) is zero"))?;
                self.lights.push(Light::spot(
                    t.point(DVec3::ZERO).as_vec3(),
                    d.as_vec3(),
                    intensity,
                    cutoff as f32,
                    beam as f32,
                ));
            }
            "envmap" => {
                let (name, fnode) = p
                    .string("filename")?
                    .ok_or_else(|| node.error("missing parameter 'filename'"))?;
                let path = self.doc.resolve_path(fnode, name);
                let img = crate::image_io::read_image(&path).map_err(|e| {
                    fnode.loc.error(format!(
                        "{}: cannot load environment map '{name}' ({}): {e}",
                        node.describe(),
                        path.display()
                    ))
                })?;
                let scale = p.float("scale")?.unwrap_or(1.0);
                let t = p.transform("to_world")?.unwrap_or(Transform::IDENTITY);
                // The rotation part of to_world (Gram-Schmidt; a mirroring is kept).
                let z = t.vector(DVec3::Z).try_normalize();
                let y = z.and_then(|z| {
                    let y = t.vector(DVec3::Y);
                    (y - z * y.dot(z)).try_normalize()
                });
                let x = z.zip(y).and_then(|(z, y)| {
                    let x = t.vector(DVec3::X);
                    (x - z * x.dot(z) - y * x.dot(y)).try_normalize()
                });
                let (Some(x), Some(y), Some(z)) = (x, y, z) else {
                    return Err(node.error("'to_world' of an envmap must be invertible"));
                };
                let frame = crate::math::Frame {
                    x: x.as_vec3(),
                    y: y.as_vec3(),
                    z: z.as_vec3(),
                };
                let map =
                    crate::light::EnvMap::new(img.width, img.height, img.data, scale as f32, frame)
                        .ok_or_else(|| node.error(format!("environment map '{name}' is empty")))?;
                if self.lights.iter().any(|l| matches!(l, Light::EnvMap(_))) {
                    return Err(node.error("only one envmap emitter is supported"));
                }
                p.consume(&["filter_type", "wrap_mode", "raw", "mis_compensation"]);
                self.lights.push(Light::EnvMap(std::sync::Arc::new(map)));
            }
            "sunsky" | "sky" | "sun" | "projector" | "collimated" => {
                return self.unsupported(
                    node,
                    "only point, directional, spot, constant, envmap and area emitters are supported",
                    "skipped",
                );
            }
            _ => return self.unsupported(node, "unknown emitter plugin", "skipped"),
        }
        self.finish(&p);
        Ok(())
    }

    /// The radiance of an emitter nested in a shape (`None`: skipped in lenient mode).
    fn area_emitter(&mut self, node: &Rc<Node>) -> Result<Option<Rgb>> {
        if node.attr("type") != Some("area") {
            self.unsupported(
                node,
                "only area emitters can be attached to shapes",
                "skipped",
            )?;
            return Ok(None);
        }
        let p = Props::new(node)?;
        let r = self
            .color(&p, "radiance", ColorUse::Emission)?
            .unwrap_or(Rgb::ONE);
        p.consume(&["sampling_weight"]);
        self.finish(&p);
        Ok(Some(r))
    }

    // ----- shapes -----

    fn shape(&mut self, node: &Rc<Node>) -> Result<()> {
        let ty = node.attr("type").unwrap_or("");
        if !matches!(ty, "obj" | "ply" | "rectangle" | "cube" | "sphere" | "disk") {
            let what = match ty {
                "serialized" | "cylinder" | "shapegroup" | "instance" | "heightfield" | "hair"
                | "bsplinecurve" | "linearcurve" | "sdfgrid" | "ellipsoids" | "ellipsoidsmesh" => {
                    "not supported by Weld's shapes"
                }
                _ => "unknown shape plugin",
            };
            return self.unsupported(node, what, "the shape is skipped");
        }
        let p = Props::new(node)?;
        let to_world = p.transform("to_world")?.unwrap_or_default();
        if !to_world.is_affine() {
            self.warn(
                &node.loc,
                format!(
                    "{}: the projective part of to_world is ignored",
                    node.describe()
                ),
            );
        }
        let flip = p.boolean("flip_normals")?.unwrap_or(false);
        let mut material = None;
        let mut radiance = None;
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            match t.tag.as_str() {
                "bsdf" => {
                    if material.is_some() {
                        return Err(
                            obj.error(format!("{} has more than one <bsdf>", node.describe()))
                        );
                    }
                    p.objects_used[i].set(true);
                    material = Some(self.bsdf(&t)?);
                }
                "emitter" => {
                    if radiance.is_some() {
                        return Err(
                            obj.error(format!("{} has more than one <emitter>", node.describe()))
                        );
                    }
                    p.objects_used[i].set(true);
                    radiance = self.area_emitter(&t)?;
                }
                "medium" => {
                    p.objects_used[i].set(true);
                    self.unsupported(&t, "participating media are not supported", "ignored")?;
                }
                _ => {}
            }
        }
        let material = match material {
            Some(m) => m,
            None => self.default_material(),
        };
        let emits = radiance.is_some_and(|r| r.max_element() > 0.0);
        let analytic_flip = flip ^ (to_world.det3() < 0.0);
        let tris: Vec<([DVec3; 3], SurfaceAttributes)> = match ty {
            "obj" | "ply" => {
                let (name, fnode) = p
                    .string("filename")?
                    .ok_or_else(|| node.error("missing parameter 'filename'"))?;
                let face_normals = p.boolean("face_normals")?.unwrap_or(false);
                // Mitsuba flips OBJ texture coordinates by default (v = 0 at the top).
                let flip_uv = p.boolean("flip_tex_coords")?.unwrap_or(true) && ty == "obj";
                p.consume(&["collapse"]);
                let path = self.doc.resolve_path(fnode, name);
                let m = if ty == "obj" {
                    mesh::load_obj(&path)
                } else {
                    mesh::load_ply(&path)
                }
                .map_err(|e| {
                    fnode.loc.error(format!(
                        "{}: cannot load mesh '{name}' ({}): {e}",
                        node.describe(),
                        path.display()
                    ))
                })?;
                if m.triangles.is_empty() {
                    self.warn(
                        &fnode.loc,
                        format!("{}: mesh '{name}' has no triangles", node.describe()),
                    );
                }
                mesh_triangles(&m, &to_world, face_normals, flip, flip_uv)
            }
            "rectangle" => {
                let c = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .map(|(x, y)| DVec3::new(x, y, 0.0));
                // Mitsuba's parameterisation: uv = ((x + 1) / 2, (y + 1) / 2).
                let uv = c.map(|p| Vec2::new(0.5 * (p.x as f32 + 1.0), 0.5 * (p.y as f32 + 1.0)));
                place(
                    &[
                        ([c[0], c[1], c[2]], [uv[0], uv[1], uv[2]]),
                        ([c[0], c[2], c[3]], [uv[0], uv[2], uv[3]]),
                    ],
                    &to_world,
                    analytic_flip,
                )
            }
            "disk" => {
                // Mitsuba's parameterisation uv = (r, phi / 2 pi), at the vertices.
                let pt = |i: usize| {
                    let a = std::f64::consts::TAU * i as f64 / DISK_SEGMENTS as f64;
                    DVec3::new(a.cos(), a.sin(), 0.0)
                };
                let v = |i: f32| i / DISK_SEGMENTS as f32;
                let local: Vec<_> = (0..DISK_SEGMENTS)
                    .map(|i| {
                        let f = i as f32;
                        (
                            [DVec3::ZERO, pt(i), pt(i + 1)],
                            [
                                Vec2::new(0.0, v(f + 0.5)),
                                Vec2::new(1.0, v(f)),
                                Vec2::new(1.0, v(f + 1.0)),
                            ],
                        )
                    })
                    .collect();
                place(&local, &to_world, analytic_flip)
            }
            "cube" => place(&cube(), &to_world, analytic_flip),
            "sphere" => {
                let center = p.vector("center")?.unwrap_or(DVec3::ZERO);
                let radius = p.float("radius")?.unwrap_or(1.0);
                if radius <= 0.0 {
                    return Err(p
                        .find("radius")
                        .unwrap_or(node)
                        .error("the radius must be positive"));
                }
                let t = to_world
                    .then_before(Transform::translate(center))
                    .then_before(Transform::scale(DVec3::splat(radius)));
                if !emits && !flip {
                    let c = t.point(DVec3::ZERO);
                    let axes = [DVec3::X, DVec3::Y, DVec3::Z].map(|a| t.vector(a).length());
                    let r = axes[0];
                    if (axes[1] - r).abs() > 1e-6 * r || (axes[2] - r).abs() > 1e-6 * r {
                        self.warn(
                            &node.loc,
                            format!("{}: non-uniform scale: using radius {r}", node.describe()),
                        );
                    }
                    self.finish(&p);
                    self.primitives.push(Primitive {
                        shape: Shape::Sphere {
                            center: c.as_vec3(),
                            radius: r as f32,
                        },
                        material,
                        light: None,
                    });
                    let axis = |a: DVec3| t.vector(a).normalize_or_zero().as_vec3();
                    self.attributes.push(SurfaceAttributes::Sphere {
                        center: c.as_vec3(),
                        axes: [axis(DVec3::X), axis(DVec3::Y), axis(DVec3::Z)],
                    });
                    return Ok(());
                }
                place(&sphere(), &t, analytic_flip)
            }
            _ => Vec::new(),
        };
        self.finish(&p);
        for ([a, b, c], attributes) in tris {
            let (a, b, c) = (a.as_vec3(), b.as_vec3(), c.as_vec3());
            let area = 0.5 * (b - a).cross(c - a).length();
            if !(area > 0.0 && (1.0 / area).is_finite()) {
                self.degenerate += 1;
                continue;
            }
            let light = if emits {
                let id = self.lights.len() as u32;
                self.lights
                    .push(Light::area(a, b, c, radiance.unwrap_or(Rgb::ZERO)));
                Some(id)
            } else {
                None
            };
            self.primitives.push(Primitive {
                shape: Shape::Triangle { a, b, c },
                material,
                light,
            });
            self.attributes.push(attributes);
        }
        Ok(())
    }
}

/// World-space triangles of a mesh, wound so that their geometric normal is the normal
/// Mitsuba shades with: the vertex normals' side when the mesh has them and
/// `face_normals` is off, the winding otherwise; `flip` reverses (and negates the shading
/// normals). With their attributes: the world-space unit vertex normals (unless
/// `face_normals`) and the texture coordinates (v -> 1 - v with `flip_uv`).
fn mesh_triangles(
    m: &TriMesh,
    t: &Transform,
    face_normals: bool,
    flip: bool,
    flip_uv: bool,
) -> Vec<([DVec3; 3], SurfaceAttributes)> {
    let pts: Vec<DVec3> = m.positions.iter().map(|p| t.point(p.as_dvec3())).collect();
    let normals: Option<Vec<DVec3>> = if face_normals {
        None
    } else {
        m.normals
            .as_ref()
            .map(|ns| ns.iter().map(|n| t.normal(n.as_dvec3())).collect())
    };
    let unit: Option<Vec<Vec3>> = normals.as_ref().map(|ns| {
        ns.iter()
            .map(|n| {
                let n = n.normalize_or_zero().as_vec3();
                if flip {
                    -n
                } else {
                    n
                }
            })
            .collect()
    });
    let uvs: Option<Vec<Vec2>> = m.uvs.as_ref().map(|ts| {
        ts.iter()
            .map(|t| {
                if flip_uv {
                    Vec2::new(t.x, 1.0 - t.y)
                } else {
                    *t
                }
            })
            .collect()
    });
    m.triangles
        .iter()
        .map(|&[i, j, k]| {
            let (a, b, c) = (pts[i as usize], pts[j as usize], pts[k as usize]);
            let mut swap = flip;
            if let Some(ns) = &normals {
                let s = ns[i as usize] + ns[j as usize] + ns[k as usize];
                if s.dot((b - a).cross(c - a)) < 0.0 {
                    swap = !swap;
                }
            }
            let order = if swap { [i, k, j] } else { [i, j, k] };
            let attributes = if unit.is_none() && uvs.is_none() {
                SurfaceAttributes::None
            } else {
                SurfaceAttributes::Triangle {
                    normals: unit.as_ref().map(|n| order.map(|v| n[v as usize])),
                    uvs: uvs.as_ref().map(|u| order.map(|v| u[v as usize])),
                }
            };
            (order.map(|v| pts[v as usize]), attributes)
        })
        .collect()
}

/// A local triangle with its vertex texture coordinates.
type UvTriangle = ([DVec3; 3], [Vec2; 3]);

/// Transforms local triangles to world space, reversing the winding when `flip`.
fn place(local: &[UvTriangle], t: &Transform, flip: bool) -> Vec<([DVec3; 3], SurfaceAttributes)> {
    local
        .iter()
        .map(|&([a, b, c], [ta, tb, tc])| {
            let (a, b, c) = (t.point(a), t.point(b), t.point(c));
            let (tri, uvs) = if flip {
                ([a, c, b], [ta, tc, tb])
            } else {
                ([a, b, c], [ta, tb, tc])
            };
            (
                tri,
                SurfaceAttributes::Triangle {
                    normals: None,
                    uvs: Some(uvs),
                },
            )
        })
        .collect()
}

/// Winds (a, b, c) so that its normal points along `out`.
fn outward(tri: [DVec3; 3], uv: [Vec2; 3], out: DVec3) -> UvTriangle {
    let [a, b, c] = tri;
    if (b - a).cross(c - a).dot(out) < 0.0 {
        ([a, c, b], [uv[0], uv[2], uv[1]])
    } else {
        (tri, uv)
    }
}

/// The cube [-1, 1]^3, normals outwards, each face covering [0, 1]^2 in uv.
fn cube() -> Vec<UvTriangle> {
    let mut v = Vec::with_capacity(12);
    let t = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    for axis in 0..3 {
        for s in [-1.0, 1.0] {
            let mut n = DVec3::ZERO;
            n[axis] = s;
            let mut u = DVec3::ZERO;
            u[(axis + 1) % 3] = 1.0;
            let mut w = DVec3::ZERO;
            w[(axis + 2) % 3] = 1.0;
            let q = [n - u - w, n + u - w, n + u + w, n - u + w];
            v.push(outward([q[0], q[1], q[2]], [t[0], t[1], t[2]], n));
            v.push(outward([q[0], q[2], q[3]], [t[0], t[2], t[3]], n));
        }
    }
    v
}

/// The unit sphere as a UV grid, normals outwards (pole triangles of zero area are left
/// out), with Mitsuba's parameterisation (phi / 2 pi, theta / pi) at the vertices.
fn sphere() -> Vec<UvTriangle> {
    let p = |i: usize, j: usize| {
        let th = std::f64::consts::PI * i as f64 / SPHERE_RINGS as f64;
        let ph = std::f64::consts::TAU * j as f64 / SPHERE_SEGMENTS as f64;
        DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
    };
    let uv = |i: usize, j: usize| {
        Vec2::new(
            j as f32 / SPHERE_SEGMENTS as f32,
            i as f32 / SPHERE_RINGS as f32,
        )
    };
    let mut v = Vec::new();
    for i in 0..SPHERE_RINGS {
        for j in 0..SPHERE_SEGMENTS {
            let q = [p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)];
            let t = [uv(i, j), uv(i + 1, j), uv(i + 1, j + 1), uv(i, j + 1)];
            if i > 0 {
                v.push(outward(
                    [q[0], q[1], q[3]],
                    [t[0], t[1], t[3]],
                    q[0] + q[1] + q[3],
                ));
            }
            if i + 1 < SPHERE_RINGS {
                v.push(outward(
                    [q[1], q[2], q[3]],
                    [t[1], t[2], t[3]],
                    q[1] + q[2] + q[3],
                ));
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analytic_tessellations_face_outwards() {
        for (t, _) in cube() {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0);
        }
        let s = sphere();
        assert_eq!(s.len(), SPHERE_SEGMENTS * (2 * SPHERE_RINGS - 2));
        for (t, _) in &s {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(n.length() > 0.0);
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0);
        }
    }

    #[test]
    fn fov_axis_conversion() {
        let s = |fov, axis| SensorDesc {
            projection: Projection::Perspective,
            to_world: Transform::IDENTITY,
            fov,
            fov_axis: axis,
            width: 1,
            height: 1,
            sample_count: 1,
            loc: None,
        };
        assert_eq!(s(40.0, FovAxis::X).x_fov(2.0), 40.0);
        // tan(x/2) = 2 tan(20 deg)
        let y = s(40.0, FovAxis::Y).x_fov(2.0);
        assert!((y - 2.0 * (2.0 * 20f64.to_radians().tan()).atan().to_degrees()).abs() < 1e-9);
        assert_eq!(s(40.0, FovAxis::Smaller).x_fov(2.0), y);
        assert_eq!(s(40.0, FovAxis::Larger).x_fov(2.0), 40.0);
        assert_eq!(s(40.0, FovAxis::Smaller).x_fov(0.5), 40.0);
        // square image: diagonal half-tangent = sqrt(2) x half-tangent
        let d = s(60.0, FovAxis::Diagonal).x_fov(1.0);
        let expect = 2.0 * (30f64.to_radians().tan() / 2f64.sqrt()).atan().to_degrees();
        assert!((d - expect).abs() < 1e-9);
    }
}
