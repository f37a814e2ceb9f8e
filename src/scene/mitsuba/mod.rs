//! Mitsuba XML scene files (Mitsuba 3 semantics; 0.5/0.6 files are upgraded the way
//! Mitsuba 3 upgrades them).
//!
//! [`parser`] reads the XML (defaults, `$name` substitution, includes, ids), [`elements`]
//! turns the elements into primitives, materials, lights and a sensor, [`transform`] and
//! [`spectra`] hold the maths. [`load`] does both; [`SceneFile::into_scene`] makes the
//! renderable [`Scene`] for a resolution and projection.
//!
//! Mitsuba's camera looks along +z of its `to_world` with +y up and its local +x on the
//! *left* of the image; the Weld camera built here has the same view (the image is not
//! mirrored, also for `to_world` transforms with a reflection).

pub mod elements;
mod params;
pub mod parser;
mod positions;
pub mod spectra;
pub mod transform;

use std::path::{Path, PathBuf};

use glam::DVec3;

pub use self::elements::IntegratorDesc;
use self::elements::{FovAxis, SensorDesc};
use self::transform::Transform;
use super::{CameraSettings, Scene};
use crate::bsdf::Material;
use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};
use crate::geometry::{Aabb, Primitive, SurfaceAttributes};
use crate::light::Light;
use crate::math::Vec3;
use crate::medium::SceneMedia;

/// Path length used for Mitsuba's `max_depth = -1` (unlimited).
pub const UNLIMITED_PATH_LENGTH: u32 = 64;

/// How to load a scene file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FileOptions {
    /// Parameter values (`-D name=value`): they replace `$name` and win over `<default>`.
    pub defines: Vec<(String, String)>,
    /// Unsupported plugins become warnings and stand-ins instead of errors.
    pub lenient: bool,
    /// Do not print warnings on stderr (they are still in [`SceneFile::warnings`]).
    pub quiet: bool,
}

/// What a scene file says about rendering it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FileSettings {
    /// Film size.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel of the sampler (Weld: iterations).
    pub sample_count: u64,
    /// The integrator's `max_depth` as a path length in segments.
    pub max_path_length: u32,
    /// The shortest path in segments: 2 where the integrator hides directly visible
    /// emitters (`hide_emitters`), else `None` (Weld's default).
    pub min_path_length: Option<u32>,
    /// The integrator's `rr_depth` (the start of `--rr throughput`'s roulette).
    pub rr_depth: Option<u32>,
    pub projection: Projection,
}

/// Maps Mitsuba's `max_depth` (segments; -1 unlimited) to a path length. The loader
/// refuses 0 (no light at all in Mitsuba); here it gives the shortest path, 1.
pub fn max_path_length(max_depth: i64) -> u32 {
    match max_depth {
        d if d < 0 => UNLIMITED_PATH_LENGTH,
        d => d.clamp(1, 1 << 20) as u32,
    }
}

/// A loaded scene file.
#[derive(Debug)]
pub struct SceneFile {
    pub path: PathBuf,
    pub primitives: Vec<Primitive>,
    /// Shading normals and texture coordinates, one per primitive.
    pub attributes: Vec<SurfaceAttributes>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// Shape groups placed by instances (`None` without instances).
    pub instances: Option<crate::geometry::instance::Instances>,
    /// The first sensor; `None`: a default camera is placed.
    pub sensor: Option<SensorDesc>,
    /// What the integrator says about the image (`max_depth`, `hide_emitters`, ...).
    pub integrator: IntegratorDesc,
    /// Participating media, the materials' transitions and the sensor's medium (empty
    /// without media).
    pub media: SceneMedia,
    pub warnings: Vec<String>,
    /// Every file read ([`parser::Document::inputs`]).
    pub inputs: Vec<PathBuf>,
}

fn emit_warnings(warnings: &[String], opts: &FileOptions) {
    if !opts.quiet {
        for w in warnings {
            eprintln!("weld: warning: {w}");
        }
    }
}

/// Loads a scene file and everything it refers to.
pub fn load(path: &Path, opts: &FileOptions) -> Result<SceneFile> {
    let doc = parser::parse_file(path, &opts.defines)?;
    finish_load(path, &doc, opts)
}

/// Loads scene text as if read from `path` (relative names resolve against its directory).
pub fn load_str(text: &str, path: &Path, opts: &FileOptions) -> Result<SceneFile> {
    let doc = parser::parse_str(text, path, &opts.defines)?;
    finish_load(path, &doc, opts)
}

fn finish_load(path: &Path, doc: &parser::Document, opts: &FileOptions) -> Result<SceneFile> {
    let l = elements::load(doc, opts.lenient, false)?;
    emit_warnings(&l.warnings, opts);
    Ok(SceneFile {
        path: path.to_path_buf(),
        primitives: l.primitives,
        attributes: l.attributes,
        materials: l.materials,
        lights: l.lights,
        instances: l.instances,
        sensor: l.sensor,
        integrator: l.integrator,
        media: l.media,
        warnings: l.warnings,
        inputs: doc.inputs(),
    })
}

fn settings_of(sensor: Option<&SensorDesc>, integrator: &IntegratorDesc) -> FileSettings {
    FileSettings {
        width: sensor.map_or(elements::DEFAULT_WIDTH, |s| s.width),
        height: sensor.map_or(elements::DEFAULT_HEIGHT, |s| s.height),
        sample_count: sensor.map_or(elements::DEFAULT_SAMPLE_COUNT, |s| s.sample_count),
        max_path_length: max_path_length(integrator.max_depth),
        min_path_length: integrator.hide_emitters.then_some(2),
        rr_depth: integrator.rr_depth.map(|d| d.clamp(1, 1 << 20) as u32),
        projection: sensor.map_or(Projection::Perspective, |s| s.projection),
    }
}

/// Reads only the rendering settings of a scene file (film, sampler, integrator): no mesh
/// is loaded and no warning printed.
pub fn settings(path: &Path, opts: &FileOptions) -> Result<FileSettings> {
    let doc = parser::parse_file(path, &opts.defines)?;
    let l = elements::load(&doc, opts.lenient, true)?;
    Ok(settings_of(l.sensor.as_ref(), &l.integrator))
}

/// Orthonormal camera axes (forward, up, right) of a Mitsuba `to_world`: forward = +z,
/// up = +y, right = -x (Mitsuba's local x points to the left of the image).
fn camera_axes(t: &Transform) -> Option<(Vec3, Vec3, Vec3)> {
    let f = t.vector(DVec3::Z).try_normalize()?;
    let up = t.vector(DVec3::Y);
    let u = (up - f * up.dot(f)).try_normalize()?;
    let r = -t.vector(DVec3::X);
    let r = (r - f * r.dot(f) - u * r.dot(u)).try_normalize()?;
    Some((f.as_vec3(), u.as_vec3(), r.as_vec3()))
}

fn bounds(prims: &[Primitive]) -> Aabb {
    prims
        .iter()
        .fold(Aabb::EMPTY, |b, p| b.union(p.shape.bounds()))
}

/// Mitsuba's default sensor: 45 degrees across, looking along +z from in front of the
/// scene's bounding box so that all of it is seen.
fn default_sensor(prims: &[Primitive]) -> SensorDesc {
    let b = bounds(prims);
    let (center, extents) = if b.is_empty() {
        (DVec3::ZERO, DVec3::ONE)
    } else {
        (b.centroid().as_dvec3(), (b.max - b.min).as_dvec3())
    };
    let distance = extents.max_element() / (2.0 * 22.5f64.to_radians().tan());
    let min_z = if b.is_empty() { -0.5 } else { b.min.z as f64 };
    SensorDesc {
        projection: Projection::Perspective,
        aperture_radius: 0.0,
        focus_distance: 1e4, // Mitsuba's far_clip
        to_world: Transform::translate(DVec3::new(center.x, center.y, min_z - distance)),
        fov: 45.0,
        fov_axis: FovAxis::X,
        width: elements::DEFAULT_WIDTH,
        height: elements::DEFAULT_HEIGHT,
        sample_count: elements::DEFAULT_SAMPLE_COUNT,
        filter: crate::filter::Filter::MITSUBA_DEFAULT,
        loc: None,
    }
}

/// The Weld camera equivalent to a Mitsuba sensor, for an image of `cam.width` x
/// `cam.height` pixels. A perspective sensor rendered with an orthographic projection gets
/// the image plane as wide as the perspective view at the depth of `focus`.
pub fn make_camera(sensor: &SensorDesc, cam: CameraSettings, focus: Vec3) -> Result<Camera> {
    let bad = |msg: &str| match &sensor.loc {
        Some(loc) => loc.error(format!("<sensor>: {msg}")),
        None => Error::scene(msg.to_string()),
    };
    let t = &sensor.to_world;
    let (f, u, r) = camera_axes(t).ok_or_else(|| bad("degenerate to_world transform"))?;
    let pos = t.point(DVec3::ZERO).as_vec3();
    let (w, h) = (cam.width, cam.height);
    let aspect = w as f64 / h as f64;
    let mut c = match (sensor.projection, cam.projection) {
        (Projection::Perspective, Projection::Perspective) => {
            let fov = sensor.x_fov(aspect);
            if !(fov > 0.0 && fov < 180.0) {
                return Err(bad(&format!("the horizontal field of view must be in (0, 180) degrees, got {}", crate::error::number(fov))));
            }
            Camera::perspective(pos, f, u, w, h, fov as f32)
        }
        (Projection::Orthographic, Projection::Orthographic) => {
            // Mitsuba maps [-1, 1] across the image width to the to_world scale.
            let width = 2.0 * t.vector(DVec3::X).length();
            if !(width > 0.0 && width.is_finite()) {
                return Err(bad("degenerate to_world scale"));
            }
            Camera::orthographic(pos, f, u, w, h, width as f32)
        }
        (Projection::Perspective, Projection::Orthographic) => {
            let fov = sensor.x_fov(aspect);
            let depth = ((focus - pos).dot(f)).max(1e-3) as f64;
            let width = 2.0 * (0.5 * fov).to_radians().tan() * depth;
            Camera::orthographic(pos, f, u, w, h, width as f32)
        }
        (Projection::Orthographic, Projection::Perspective) => {
            return Err(Error::usage(
                "--camera perspective: the scene file's sensor is orthographic (no field of view to use)",
            ))
        }
    };
    c.right = r;
    c.up = u;
    if sensor.aperture_radius > 0.0 {
        c = c.with_thin_lens(sensor.aperture_radius as f32, sensor.focus_distance as f32);
    }
    let filter = crate::filter::ImageFilter::new(sensor.filter).map_err(|e| bad(&e.to_string()))?;
    Ok(c.with_filter(filter))
}

impl SceneFile {
    /// The file's rendering settings.
    pub fn settings(&self) -> FileSettings {
        settings_of(self.sensor.as_ref(), &self.integrator)
    }

    /// The camera for `cam` (the file's sensor, or the default one).
    pub fn camera(&self, cam: CameraSettings) -> Result<Camera> {
        let sensor = match &self.sensor {
            Some(s) => s.clone(),
            None => default_sensor(&self.primitives),
        };
        let b = bounds(&self.primitives);
        let focus = if b.is_empty() {
            Vec3::ZERO
        } else {
            b.centroid()
        };
        make_camera(&sensor, cam, focus)
    }

    /// The renderable scene.
    pub fn into_scene(self, name: String, cam: CameraSettings) -> Result<Scene> {
        let camera = self.camera(cam)?;
        if self.lights.is_empty() {
            return Err(Error::scene(format!(
                "{}: the scene has no emitter (Weld needs at least one light)",
                self.path.display()
            )));
        }
        let mut scene = Scene::new(name, self.primitives, self.materials, self.lights, camera)?
            .with_attributes(self.attributes)?;
        if let Some(instances) = self.instances {
            scene = scene.with_instances(instances)?;
        }
        scene = scene.with_media(self.media)?;
        scene.inputs = self.inputs;
        Ok(scene)
    }
}
