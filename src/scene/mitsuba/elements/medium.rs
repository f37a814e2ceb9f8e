//! Mitsuba 3's participating media: the `homogeneous` and `heterogeneous` media, their
//! volumes (`constvolume`, `gridvolume`) and phase functions (`isotropic`, `hg`), the
//! `interior` and `exterior` media of shapes and the sensor's medium.
//!
//! - `homogeneous`: `sigma_t` (default 1) and `albedo` (default 0.75) as a float, an
//!   `<rgb>`, a `<spectrum>` or a nested (or referenced) `constvolume`; `scale` (default 1)
//!   multiplies `sigma_t`; `sample_emitters` is read and changes only the noise (Weld
//!   samples emitters from every medium vertex).
//! - `heterogeneous`: the same, where `sigma_t` and `albedo` may also be `gridvolume`s
//!   (Mitsuba's binary `.vol` files, [`crate::medium::grid`]) with `to_world` and
//!   `use_grid_bbox`, trilinear (`filter_type` `nearest` is refused) and clamped
//!   (`wrap_mode` `repeat` and `mirror` are refused); `raw` and `accel` do not change an
//!   RGB image and are consumed.
//! - one nested `<phase>`: `isotropic` (the default) or `hg` with `g` (default 0.8, as in
//!   Mitsuba 3).
//!
//! Coefficients are refused where they are negative, not finite (NaN, or beyond single
//! precision after `scale`) or where the albedo exceeds 1, with the file position of the
//! parameter. Each distinct combination of a BSDF and a shape's media gets a material of
//! its own, so that the scene's transitions are per material ([`Media::finish`]).

use std::collections::HashMap;
use std::rc::Rc;
use std::sync::Arc;

use glam::{DMat4, DVec3};

use super::super::parser::{quote_path, Node};
use super::super::transform::Transform;
use super::props::Props;
use super::texture::ColorUse;
use super::Loader;
use crate::error::{quote, Result};
use crate::math::{Rgb, Vec3};
use crate::medium::grid::{GridMedium, GridVolume, Volume};
use crate::medium::{Homogeneous, Medium, Phase, SceneMedia, Transition};

/// Mitsuba 3's defaults: `sigma_t` 1, `albedo` 0.75, `hg`'s `g` 0.8.
const DEFAULT_SIGMA_T: f32 = 1.0;
const DEFAULT_ALBEDO: f32 = 0.75;
const DEFAULT_HG_G: f64 = 0.8;

/// The media read so far, the materials made for shapes with media, and the sensor's
/// medium.
#[derive(Default)]
pub(super) struct Media {
    media: Vec<Medium>,
    /// Index in `media` of each medium element read (`None`: skipped with `lenient`).
    by_node: HashMap<*const Node, Option<u32>>,
    /// The material made for each (material, interior, exterior).
    variants: HashMap<(u32, Option<u32>, Option<u32>), u32>,
    /// The transition of each material made for a shape with media.
    transitions: HashMap<u32, Transition>,
    /// The sensor's medium.
    pub(super) camera: Option<u32>,
}

impl Media {
    /// Whether surfaces of `material` separate media (such a surface is a boundary, kept
    /// in the geometry even when invisible).
    pub(super) fn has_transition(&self, material: u32) -> bool {
        self.transitions.contains_key(&material)
    }

    /// The scene's media for `materials` materials (empty without media).
    pub(super) fn finish(self, materials: usize) -> SceneMedia {
        if self.media.is_empty() {
            return SceneMedia::default();
        }
        let transitions = if self.transitions.is_empty() {
            Vec::new()
        } else {
            let mut t = vec![None; materials];
            for (m, tr) in self.transitions {
                if let Some(slot) = t.get_mut(m as usize) {
                    *slot = Some(tr);
                }
            }
            t
        };
        SceneMedia {
            media: self.media,
            transitions,
            camera: self.camera,
            // Found by `Scene::with_media` from where the camera stands.
            ambient: None,
            lights: Vec::new(),
        }
    }
}

/// A volume parameter as read, with the element to blame for its values.
struct VolumeParam<'n> {
    volume: Volume,
    at: &'n Node,
}

/// Which colour conversion a volume's values get.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Quantity {
    Extinction,
    Albedo,
}

impl Quantity {
    fn color_use(self) -> ColorUse {
        match self {
            Quantity::Extinction => ColorUse::Extinction,
            Quantity::Albedo => ColorUse::Albedo,
        }
    }
}

impl Loader<'_> {
    /// The medium `node` (a `<medium>` element, resolved) as an index into the scene's
    /// media, read once; `None` where `lenient` skipped it.
    pub(super) fn medium(&mut self, node: &Rc<Node>) -> Result<Option<u32>> {
        let key = Rc::as_ptr(node);
        if let Some(&m) = self.media.by_node.get(&key) {
            return Ok(m);
        }
        if node.tag != "medium" {
            return Err(node.error("expected a <medium>"));
        }
        self.enter(node)?;
        let m = self.medium_of(node);
        self.active.pop();
        let index = m?.map(|m| {
            self.media.media.push(m);
            (self.media.media.len() - 1) as u32
        });
        self.media.by_node.insert(key, index);
        Ok(index)
    }

    fn medium_of(&mut self, node: &Rc<Node>) -> Result<Option<Medium>> {
        let ty = node.attr("type").unwrap_or("");
        if !matches!(ty, "homogeneous" | "heterogeneous") {
            self.unsupported(
                node,
                "Weld's media are 'homogeneous' and 'heterogeneous'",
                "the medium is left out (vacuum)",
            )?;
            return Ok(None);
        }
        let p = Props::new(node)?;
        let scale = p.float("scale")?.unwrap_or(1.0);
        if scale < 0.0 {
            let at = p.find("scale").unwrap_or(node);
            return Err(at.error(format!(
                "scale {} is negative: extinction cannot be negative",
                crate::error::number(scale)
            )));
        }
        // Weld samples emitters from every medium vertex whatever this says: `false`
        // changes the noise, not the expected image.
        p.boolean("sample_emitters")?;
        let phase = self.phase_of(node, &p)?;
        let grids = ty == "heterogeneous";
        let sigma_t = self.volume_param(node, &p, "sigma_t", Quantity::Extinction, grids)?;
        let albedo = self.volume_param(node, &p, "albedo", Quantity::Albedo, grids)?;
        self.finish(&p);
        let medium = if grids {
            let sigma_t =
                sigma_t.map_or(Volume::Constant(Rgb::splat(DEFAULT_SIGMA_T)), |v| v.volume);
            let albedo = albedo.map_or(Volume::Constant(Rgb::splat(DEFAULT_ALBEDO)), |v| v.volume);
            if let Volume::Constant(c) = &sigma_t {
                check_scaled(*c, scale, node)?;
            }
            let g =
                GridMedium::new(sigma_t, albedo, scale as f32, phase).map_err(|e| node.error(e))?;
            Medium::Grid(Box::new(g))
        } else {
            let (s, s_at) = constant(&sigma_t, DEFAULT_SIGMA_T, node);
            let (a, a_at) = constant(&albedo, DEFAULT_ALBEDO, node);
            let s = check_scaled(s, scale, s_at)?;
            // The location of the value Homogeneous::new refuses.
            let bad = |c: Rgb| !(c.is_finite() && c.min_element() >= 0.0);
            let at = if bad(s) {
                s_at
            } else if bad(a) || a.max_element() > 1.0 {
                a_at
            } else {
                node
            };
            Medium::Homogeneous(Homogeneous::new(s, a, phase).map_err(|e| at.error(e))?)
        };
        Ok(Some(medium))
    }

    /// The medium's one nested `<phase>` (isotropic without one).
    fn phase_of(&mut self, node: &Node, p: &Props) -> Result<Phase> {
        let mut phase = None;
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            if t.tag != "phase" {
                continue;
            }
            p.objects_used[i].set(true);
            if phase.is_some() {
                return Err(obj.error(format!("{} has more than one <phase>", node.describe())));
            }
            phase = Some(self.phase(&t)?);
        }
        Ok(phase.unwrap_or(Phase::Isotropic))
    }

    fn phase(&mut self, node: &Rc<Node>) -> Result<Phase> {
        let p = Props::new(node)?;
        let phase = match node.attr("type").unwrap_or("") {
            "isotropic" => Phase::Isotropic,
            "hg" => {
                let g = p.float("g")?.unwrap_or(DEFAULT_HG_G);
                if !(g.abs() < 1.0) {
                    let at = p.find("g").unwrap_or(node);
                    return Err(at.error(format!(
                        "hg: g must lie in (-1, 1) (got {})",
                        crate::error::number(g)
                    )));
                }
                Phase::HenyeyGreenstein { g: g as f32 }
            }
            _ => {
                self.unsupported(
                    node,
                    "Weld's phase functions are 'isotropic' and 'hg'",
                    "isotropic",
                )?;
                return Ok(Phase::Isotropic);
            }
        };
        self.finish(&p);
        Ok(phase)
    }

    /// A volume parameter `name` of medium `node`: a colour or a nested or referenced
    /// `<volume>` (`gridvolume` only where `grids`).
    fn volume_param<'n>(
        &mut self,
        node: &Node,
        p: &Props<'n>,
        name: &str,
        quantity: Quantity,
        grids: bool,
    ) -> Result<Option<VolumeParam<'n>>> {
        if let Some(par) = p.find(name) {
            let c = self.color_value(p, par, quantity.color_use())?;
            return Ok(Some(VolumeParam {
                volume: Volume::Constant(c),
                at: par,
            }));
        }
        for (i, obj) in p.objects.iter().enumerate() {
            if obj.attr("name") != Some(name) {
                continue;
            }
            p.objects_used[i].set(true);
            let t = self.resolve(obj)?;
            if t.tag != "volume" {
                return Err(obj.error(format!(
                    "parameter '{}' of {} must be a colour or a <volume>, not {}",
                    quote(name),
                    node.describe(),
                    t.describe()
                )));
            }
            self.enter(&t)?;
            let v = self.volume(node, &t, quantity, grids);
            self.active.pop();
            return Ok(Some(VolumeParam {
                volume: v?,
                at: obj,
            }));
        }
        Ok(None)
    }

    fn volume(
        &mut self,
        medium: &Node,
        node: &Rc<Node>,
        quantity: Quantity,
        grids: bool,
    ) -> Result<Volume> {
        let p = Props::new(node)?;
        let v = match node.attr("type").unwrap_or("") {
            "constvolume" => {
                let c = self.color(&p, "value", quantity.color_use())?;
                Volume::Constant(c.unwrap_or(Rgb::ONE))
            }
            "gridvolume" if !grids => {
                return Err(node.error(format!(
                    "a grid in {} is not supported: its sigma_t and albedo must be constant (use a 'heterogeneous' medium for grids)",
                    medium.describe()
                )));
            }
            "gridvolume" => self.grid_volume(node, &p)?,
            other => {
                return Err(node.error(format!(
                    "volume plugin '{}' is not supported: Weld reads 'constvolume' and 'gridvolume'",
                    quote(other)
                )));
            }
        };
        self.finish(&p);
        Ok(v)
    }

    /// A `gridvolume`: its `.vol` file and its placement.
    fn grid_volume(&mut self, node: &Rc<Node>, p: &Props) -> Result<Volume> {
        let (name, fnode) = p
            .string("filename")?
            .ok_or_else(|| node.error("missing parameter 'filename'"))?;
        match p.string("filter_type")? {
            None | Some(("trilinear", _)) => {}
            Some(("nearest", n)) => {
                return Err(n.error(
                    "filter_type 'nearest' is not supported: Weld interpolates grids trilinearly",
                ))
            }
            Some((other, n)) => {
                return Err(n.error(format!(
                    "filter_type '{}' is not one of trilinear, nearest",
                    quote(other)
                )))
            }
        }
        match p.string("wrap_mode")? {
            None | Some(("clamp", _)) => {}
            Some((w @ ("repeat" | "mirror"), n)) => {
                return Err(n.error(format!(
                    "wrap_mode '{w}' is not supported: Weld clamps lookups to the grid's edge"
                )))
            }
            Some((other, n)) => {
                return Err(n.error(format!(
                    "wrap_mode '{}' is not one of clamp, repeat, mirror",
                    quote(other)
                )))
            }
        }
        // Spectral upsampling (`raw`) and hardware lookups (`accel`) do not change an RGB
        // image.
        p.boolean("raw")?;
        p.boolean("accel")?;
        let use_grid_bbox = p.boolean("use_grid_bbox")?.unwrap_or(false);
        let to_world = p.transform("to_world")?.unwrap_or_default();
        let at = p.find("to_world").unwrap_or(node);
        let path = self.doc.resolve_path(fnode, name);
        let grid = GridVolume::read(&path).map_err(|e| {
            fnode.loc.error(format!(
                "{}: cannot load volume '{}' ({}): {e}",
                node.describe(),
                quote(name),
                quote_path(&path)
            ))
        })?;
        let bbox = use_grid_bbox.then_some((grid.bbox_min, grid.bbox_max));
        let to_unit = to_unit(&to_world, bbox).map_err(|why| at.error(why))?;
        Ok(Volume::Grid {
            grid: Arc::new(grid),
            to_unit,
        })
    }

    /// Reads a shape's medium `t` (its element `obj`, nested or `<ref>`, names the side)
    /// into `interior` or `exterior`.
    pub(super) fn shape_medium(
        &mut self,
        shape: &Node,
        obj: &Node,
        t: &Rc<Node>,
        sides: &mut [Option<Option<u32>>; 2],
    ) -> Result<()> {
        let side = match obj.attr("name") {
            Some("interior") => 0,
            Some("exterior") => 1,
            other => {
                return Err(obj.error(format!(
                    "a shape's medium must be named 'interior' or 'exterior', not '{}'",
                    quote(other.unwrap_or(""))
                )))
            }
        };
        if sides[side].is_some() {
            return Err(obj.error(format!(
                "{} has more than one {} medium",
                shape.describe(),
                ["interior", "exterior"][side]
            )));
        }
        sides[side] = Some(self.medium(t)?);
        Ok(())
    }

    /// The material of a shape with `material` and the media `sides` (interior,
    /// exterior; `Some(None)`: a medium `lenient` skipped): `material` itself without
    /// media, else a copy made once per combination, which carries the transition.
    pub(super) fn material_with_media(
        &mut self,
        material: u32,
        sides: [Option<Option<u32>>; 2],
    ) -> u32 {
        // A medium `lenient` skipped counts as none (vacuum).
        let [interior, exterior] = sides.map(Option::flatten);
        if interior.is_none() && exterior.is_none() {
            return material;
        }
        if let Some(&m) = self.media.variants.get(&(material, interior, exterior)) {
            return m;
        }
        let copy = self.materials[material as usize].clone();
        let index = self.materials.len() as u32;
        self.materials.push(copy);
        self.media
            .variants
            .insert((material, interior, exterior), index);
        self.media
            .transitions
            .insert(index, Transition { interior, exterior });
        index
    }
}

/// A homogeneous medium's constant (`default` where not given) with the element to blame
/// for it (the medium's `node` for a default). Grids never reach here: they are refused
/// while the volume is read.
fn constant<'n>(v: &Option<VolumeParam<'n>>, default: f32, node: &'n Node) -> (Rgb, &'n Node) {
    match v {
        Some(VolumeParam {
            volume: Volume::Constant(c),
            at,
        }) => (*c, at),
        _ => (Rgb::splat(default), node),
    }
}

/// A constant extinction times `scale`, refused at `at` where the product is beyond
/// single precision.
fn check_scaled(c: Rgb, scale: f64, at: &Node) -> Result<Rgb> {
    let s = c.as_dvec3() * scale;
    if s.is_finite() && s.abs().max_element() <= f32::MAX as f64 {
        return Ok(s.as_vec3());
    }
    Err(at.error(format!(
        "sigma_t times scale ({:e}, {:e}, {:e}) is not finite in single precision (at most 3.4e38 per channel)",
        s.x, s.y, s.z
    )))
}

/// The world-to-unit-cube transform of a grid (row-major): the inverse of `to_world`, and
/// with `bbox` (Mitsuba's `use_grid_bbox`) the file's bounding box mapped to [0, 1]^3
/// after it, as Mitsuba places grids.
fn to_unit(
    to_world: &Transform,
    bbox: Option<(Vec3, Vec3)>,
) -> std::result::Result<[[f64; 4]; 4], String> {
    let det = to_world.m.determinant();
    if !(det.abs() > 0.0 && det.is_finite()) {
        return Err("the volume's to_world must be invertible".into());
    }
    let mut m = to_world.m.inverse();
    if let Some((lo, hi)) = bbox {
        let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
        let extent = hi - lo;
        if !(extent.min_element() > 0.0 && extent.is_finite() && lo.is_finite()) {
            return Err(format!(
                "use_grid_bbox: the file's bounding box ({:e}, {:e}, {:e}) .. ({:e}, {:e}, {:e}) is empty or not finite",
                lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
            ));
        }
        m = DMat4::from_scale(DVec3::ONE / extent) * DMat4::from_translation(-lo) * m;
    }
    if !m.is_finite() {
        return Err("the volume's to_world is not invertible in double precision".into());
    }
    Ok(std::array::from_fn(|r| {
        std::array::from_fn(|c| m.col(c)[r])
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apply(m: &[[f64; 4]; 4], p: DVec3) -> DVec3 {
        let v = [p.x, p.y, p.z, 1.0];
        let row = |r: usize| (0..4).map(|c| m[r][c] * v[c]).sum::<f64>();
        DVec3::new(row(0), row(1), row(2))
    }

    /// Mitsuba places a grid by the inverse of `to_world`, and with `use_grid_bbox` maps
    /// the file's box to the unit cube after it.
    #[test]
    fn grids_are_placed_as_in_mitsuba() {
        let t = Transform::translate(DVec3::new(1.0, 2.0, 3.0))
            .then_before(Transform::scale(DVec3::new(2.0, 4.0, 8.0)));
        let m = to_unit(&t, None).unwrap();
        let p = apply(&m, DVec3::new(2.0, 4.0, 7.0));
        assert!((p - DVec3::new(0.5, 0.5, 0.5)).length() < 1e-12, "{p:?}");
        let bbox = (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 3.0, 1.0));
        let m = to_unit(&Transform::IDENTITY, Some(bbox)).unwrap();
        let p = apply(&m, DVec3::new(0.0, 1.0, 1.0));
        assert!((p - DVec3::new(0.5, 0.5, 1.0)).length() < 1e-12, "{p:?}");
        assert!(to_unit(&Transform::scale(DVec3::new(1.0, 0.0, 1.0)), None).is_err());
        let flat = (Vec3::ZERO, Vec3::new(1.0, 0.0, 1.0));
        assert!(to_unit(&Transform::IDENTITY, Some(flat)).is_err());
    }
}
