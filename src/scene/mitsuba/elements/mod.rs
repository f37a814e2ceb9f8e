//! What the elements of a Mitsuba scene mean: sensors, films, samplers, integrators,
//! shapes, BSDFs, emitters and their parameters, turned into Weld's primitives, materials
//! and lights.
//!
//! Every parameter an element is given must be read by the code for its plugin (those
//! that change only the noise are consumed explicitly); what is left is an error, as in
//! Mitsuba 3, since Weld would render the image without it (with `lenient`: a warning,
//! "unused parameter"). The integrator's parameters are the exception: they choose an
//! estimator, and the few that change the image are read ([`integrator`]). Plugins Weld
//! cannot render are errors, or with `lenient` warnings with a stand-in (a grey diffuse
//! BSDF) or without the object.
//!
//! Materials (Weld's materials plus Mitsuba 3's exact models, `crate::bsdf::Exact`):
//! - `conductor`: a mirror of `specular_reflectance` times the unpolarised complex Fresnel
//!   reflectance per RGB channel (`eta`, `k` or a named `material`, relative to
//!   `ext_eta`), front side only (`Material::conductor`); `material="none"` (the
//!   default) is a perfect mirror.
//! - `plastic`: Mitsuba 3's smooth plastic (`Material::plastic`): a mirror
//!   `specular_reflectance F(cos_i)` and a diffuse part
//!   `d / (1 - fdr_int) (1 - F_i) (1 - F_o) / (eta^2 pi)` (per channel
//!   `d / (1 - d fdr_int)` with `nonlinear`, refused with a textured diffuse), eta
//!   `int_ior / ext_ior` (defaults 1.49 and air), fdr_int Mitsuba's fitted diffuse Fresnel
//!   reflectance, sampled with Mitsuba's `specular_sampling_weight`.
//! - `dielectric`: smooth glass with index `int_ior / ext_ior`; `specular_reflectance`
//!   scales the reflection, `specular_transmittance` the refraction.
//! - `phong` (Mitsuba 0.5): Lambert + normalised Phong.
//! - `roughconductor`, `roughplastic`, `roughdielectric`: Weld's microfacet BSDFs
//!   (`crate::bsdf::Microfacet`), `distribution` `beckmann` (default) or `ggx`, isotropic
//!   `alpha` (default 0.1) or `alpha_u`/`alpha_v`: anisotropic `roughconductor` and
//!   `roughdielectric` are Mitsuba 3's, oriented by the hit's dp/du (`crate::bsdf`'s
//!   `anisotropic` module); `roughplastic` is isotropic only, as in Mitsuba (`alpha_u` !=
//!   `alpha_v` an error; lenient: their mean). `roughplastic` is
//!   Mitsuba 3's: the microfacet coat over `d / (1 - R_int) T_i T_o / (eta^2 pi)`, its
//!   tables T and R_int integrated numerically at load time (`crate::bsdf::RoughCoat`);
//!   `roughdielectric`'s `specular_transmittance` scales its refraction;
//!   `sample_visible` is accepted and ignored (isotropic parts sample D(m) |m.n|,
//!   anisotropic ones the visible normals: the same image).
//! - `thindielectric`: Weld's thin sheet (`Material::thin_dielectric`, index
//!   `int_ior / ext_ior`); `specular_reflectance` scales the reflection,
//!   `specular_transmittance` the transmission.
//! - a missing BSDF: Mitsuba's default, diffuse with reflectance 0.5; a shape with an
//!   emitter and no BSDF gets Mitsuba 3's diffuse with reflectance 0 (black).
//! - `null`, `mask`, `blendbsdf`: see `bsdf_wrappers.rs` (a `null` shape without an
//!   emitter or a medium is left out of the geometry; with a medium it is an invisible
//!   boundary).
//!
//! Textures (`bitmap`, `checkerboard`; see [`crate::texture`]) can be given, nested or by
//! `<ref>`, for every reflectance a BSDF reads: `reflectance`, `diffuse_reflectance`
//! (diffuse, plastic, roughplastic, phong) and `specular_reflectance` (conductors,
//! dielectrics, plastics, phong); the material keeps its constant factors (e.g. the
//! plastic's 1 / (1 - fdr_int)) and the texture multiplies them at each hit. `to_uv` may be any
//! transform: its action on the (u, v, 0) plane is used. Texture coordinates: OBJ `vt`
//! (flipped, v -> 1 - v, unless `flip_tex_coords` is false, as Mitsuba does), PLY
//! `u, v` / `s, t` / `texture_u, texture_v`, and Mitsuba's parameterisations of the
//! rectangle ((x + 1) / 2, (y + 1) / 2), sphere (phi / 2 pi, theta / pi in its local frame),
//! disk (r, phi / 2 pi), cylinder (phi / 2 pi, height / length) and cube ([0, 1]^2 per
//! face).
//! Mesh vertex normals (OBJ `vn`, PLY `nx ny nz`, serialized normals; for a mesh without
//! them Mitsuba 3's angle-weighted smooth normals,
//! [`crate::scene::mesh::angle_weighted_normals`]; none with `face_normals`) become
//! shading normals (see [`crate::bsdf::Bsdf`] for the adjoint correction).
//!
//! Files by element: [`sensor`] (sensor, film, sampler), [`bsdf`] (materials),
//! [`emitter`] (lights), [`shape`] (geometry and tessellations), [`instance`] (shape
//! groups and their instances), [`texture`] (colours, spectra and textures), [`medium`]
//! (participating media, their volumes and phase functions, the media of shapes and of
//! the sensor); [`props`] reads an element's parameters, [`checks`] holds the
//! single-precision and world-coordinate checks every number passes, [`plugins`] the
//! known plugin names (an unknown one is an error wherever it stands). Each adds its part
//! of the one [`Loader`].

mod bsdf;
mod bsdf_wrappers;
mod checks;
mod clip;
mod emitter;
mod instance;
mod integrator;
mod medium;
mod plugins;
mod props;
mod sensor;
mod shape;
mod texture;

pub use integrator::IntegratorDesc;
pub use props::transform_of;
pub use sensor::{FovAxis, SensorDesc};

use std::collections::HashMap;
use std::rc::Rc;
use std::sync::Arc;

use self::props::Props;
use super::parser::{Document, Loc, Node, PROPERTY_TAGS};
use crate::bsdf::Material;
use crate::error::{quote, Result};
use crate::geometry::{Primitive, SurfaceAttributes};
use crate::light::Light;
use crate::math::Rgb;
use crate::texture::Texture;

/// Segments of tessellated disks; rings and segments of tessellated spheres.
pub const DISK_SEGMENTS: usize = 64;
pub const SPHERE_RINGS: usize = 24;
pub const SPHERE_SEGMENTS: usize = 48;

/// Mitsuba's default film size.
pub const DEFAULT_WIDTH: u32 = 768;
pub const DEFAULT_HEIGHT: u32 = 576;
/// Mitsuba's default samples per pixel.
pub const DEFAULT_SAMPLE_COUNT: u64 = 4;

/// Everything a scene file defines.
pub struct Loaded {
    pub primitives: Vec<Primitive>,
    /// Shading normals and texture coordinates, one per primitive.
    pub attributes: Vec<SurfaceAttributes>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// Shape groups placed by instances (`None` without instances).
    pub instances: Option<crate::geometry::instance::Instances>,
    pub sensor: Option<SensorDesc>,
    /// What the integrator says about the image.
    pub integrator: IntegratorDesc,
    /// Participating media, the transitions of the materials and the sensor's medium
    /// (empty without media).
    pub media: crate::medium::SceneMedia,
    pub warnings: Vec<String>,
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
    /// Mitsuba's BSDF for an emitting shape without one: diffuse with reflectance 0.
    emitter_material: Option<u32>,
    primitives: Vec<Primitive>,
    lights: Vec<Light>,
    background: Option<Rgb>,
    /// Elements being interpreted (reference cycle detection).
    active: Vec<*const Node>,
    sensor: Option<SensorDesc>,
    /// The first sensor's clipping planes.
    clip: Option<clip::ClipPlanes>,
    integrator: Option<IntegratorDesc>,
    degenerate: usize,
    /// The first parameter or object that nobody read (strict mode), reported once the
    /// top-level element holding it is interpreted.
    unread: Option<crate::Error>,
    /// Shape groups and instances ([`instance`]).
    instancing: instance::Instancing,
    /// Participating media ([`medium`]).
    media: medium::Media,
    /// Only the sensor and the integrator are read (no mesh, texture or medium file).
    settings_only: bool,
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
        emitter_material: None,
        primitives: Vec::new(),
        lights: Vec::new(),
        background: None,
        active: Vec::new(),
        sensor: None,
        clip: None,
        integrator: None,
        degenerate: 0,
        unread: None,
        instancing: Default::default(),
        media: Default::default(),
        settings_only,
    };
    let root = &doc.root;
    // Unknown plugins are errors wherever they stand (with `lenient`, the elements that
    // use them warn instead).
    if !lenient {
        plugins::check_known(root)?;
    }
    let scene_props = Props::new(root)?;
    for ch in &root.children {
        if PROPERTY_TAGS.contains(&ch.tag.as_str()) {
            continue;
        }
        let node = l.resolve(ch)?;
        match node.tag.as_str() {
            "integrator" => {
                if l.integrator.is_none() {
                    l.integrator = Some(l.integrator(&node)?);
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
            "bsdf" | "texture" | "medium" | "volume" | "phase" => {
                if ch.tag != "ref" && node.attr("id").is_none() && !settings_only {
                    l.warn(
                        &node.loc,
                        format!("unused {} (no id, not inside a shape)", node.describe()),
                    );
                }
            }
            "subsurface" => {
                if !settings_only {
                    l.unsupported(&node, "subsurface scattering is not supported", "skipped")?;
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
        if let Some(e) = l.unread.take() {
            return Err(e);
        }
    }
    if !settings_only {
        // Objects of the scene were dealt with above; only stray parameters are reported.
        scene_props.objects_used.iter().for_each(|u| u.set(true));
        l.finish(&scene_props);
        if let Some(e) = l.unread.take() {
            return Err(e);
        }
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
                "{}: {} degenerate triangles were dropped (zero area in single precision after to_world: tiny, or too small for their distance from the origin)",
                root.loc.file.display(),
                l.degenerate
            ));
        }
        if let (Some(c), Some(s)) = (&l.clip, &l.sensor) {
            let aspect = s.width as f64 / s.height as f64;
            let w = clip::clip_warnings(c, s, aspect, &l.primitives);
            l.warnings.extend(w);
        }
        if l.sensor.is_none() {
            l.warnings.push(format!(
                "{}: no <sensor>: placing a 45-degree perspective camera that sees the whole scene",
                root.loc.file.display()
            ));
        }
    }
    let instances = std::mem::take(&mut l.instancing).finish()?;
    let media = std::mem::take(&mut l.media).finish(l.materials.len());
    Ok(Loaded {
        media,
        instances,
        primitives: l.primitives,
        attributes: l.attributes,
        materials: l.materials,
        lights: l.lights,
        sensor: l.sensor,
        integrator: l.integrator.unwrap_or(IntegratorDesc::DEFAULT),
        warnings: l.warnings,
    })
}

impl Loader<'_> {
    fn warn(&mut self, loc: &Loc, msg: impl std::fmt::Display) {
        self.warnings.push(format!("{loc}: {msg}"));
    }

    /// Everything `p`'s element was given that nobody read: Weld does not render what it
    /// would change, so without `lenient` the first such parameter or object is an error
    /// (returned when the element's top-level object is done, see [`load`]), as in
    /// Mitsuba 3; with `lenient` each is a warning and the image is rendered without it.
    fn finish(&mut self, p: &Props) {
        for (i, par) in p.params.iter().enumerate() {
            if !p.used[i].get() {
                let name = quote(par.attr("name").unwrap_or(""));
                if self.lenient {
                    let msg = format!("unused parameter '{name}' in {}", p.owner.describe());
                    self.warn(&par.loc, msg);
                } else if self.unread.is_none() {
                    self.unread = Some(par.loc.error(format!(
                        "parameter '{name}' of {} is not supported: Weld cannot render what it changes (--lenient renders without it, warned)",
                        p.owner.describe()
                    )));
                }
            }
        }
        for (i, obj) in p.objects.iter().enumerate() {
            if !p.objects_used[i].get() {
                if self.lenient {
                    let msg = format!("unused {} in {}", obj.describe(), p.owner.describe());
                    self.warn(&obj.loc, msg);
                } else if self.unread.is_none() {
                    self.unread = Some(obj.loc.error(format!(
                        "{} in {} is not supported there: Weld cannot render what it changes (--lenient renders without it, warned)",
                        obj.describe(),
                        p.owner.describe()
                    )));
                }
            }
        }
    }

    /// An unsupported plugin or feature: an error, or with `lenient` a warning saying
    /// what is done instead (`action`).
    fn unsupported(&mut self, node: &Node, what: &str, action: &str) -> Result<()> {
        let kind = quote(node.attr("type").unwrap_or(&node.tag));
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

    /// Something Weld approximates: without `lenient` the error `error` at `at`, with it
    /// the warning "`node`: `warning`" at `at`'s position.
    fn approximate(
        &mut self,
        at: &Node,
        node: &Node,
        error: impl std::fmt::Display,
        warning: &str,
    ) -> Result<()> {
        if !self.lenient {
            return Err(at.error(error));
        }
        let msg = format!("{}: {warning}", node.describe());
        self.warn(&at.loc, msg);
        Ok(())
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
            .ok_or_else(|| node.error(format!("reference to unknown id '{}'", quote(id))))
    }

    fn enter(&mut self, node: &Rc<Node>) -> Result<()> {
        let key = Rc::as_ptr(node);
        if self.active.contains(&key) {
            return Err(node.error("reference cycle: the element refers to itself"));
        }
        self.active.push(key);
        Ok(())
    }
}
