//! Mitsuba's BSDFs that wrap or combine other BSDFs: `null` (invisible), `mask` (an
//! opacity over a nested BSDF), `blendbsdf` (a weighted sum of two nested BSDFs, its
//! weight a constant or a texture read per hit), `normalmap` and `bumpmap` (a perturbed
//! shading normal over a nested BSDF). The
//! materials are built by [`crate::bsdf::combine`] and [`crate::bsdf::perturb`]; this
//! file reads the parameters and decides which shapes with an invisible material are
//! left out of the geometry ([`Loader::leaves_out`]).

use std::rc::Rc;
use std::sync::Arc;

use super::super::parser::Node;
use super::props::Props;
use super::texture::Reflectance;
use super::Loader;
use crate::bsdf::{combine, Material, NormalPerturbation, PerturbationKind};
use crate::error::{quote, Result};
use crate::math::{luminance, Rgb};
use crate::texture::{Texture, UvTransform};

/// The plugins this file interprets.
pub(super) const WRAPPERS: &[&str] = &["null", "mask", "blendbsdf", "normalmap", "bumpmap"];

impl Loader<'_> {
    /// The material of a wrapper BSDF of type `ty` (one of [`WRAPPERS`]).
    pub(super) fn wrapper_material(
        &mut self,
        node: &Rc<Node>,
        ty: &str,
        p: &Props,
    ) -> Result<Material> {
        match ty {
            "null" => Ok(Material::null()),
            "mask" => {
                // A textured opacity is evaluated per hit; a constant one scales the parts.
                let textured = match self.reflectance(p, "opacity")? {
                    Some(Reflectance::Textured(t)) => Some(t),
                    _ => None,
                };
                let alpha = match textured {
                    Some(_) => 0.5,
                    None => self.scalar(node, p, "opacity", 0.5)?,
                };
                let nested = self.nested_bsdfs(node, p, 1)?;
                let inner = self.materials[nested[0] as usize].clone();
                match textured {
                    Some(t) => combine::mask_textured(&inner, t).map_err(|why| node.error(why)),
                    None => combine::mask(&inner, alpha).map_err(|why| node.error(why)),
                }
            }
            "blendbsdf" => {
                // A textured weight is evaluated per hit; a constant one blends the parts.
                let textured = match self.reflectance(p, "weight")? {
                    Some(Reflectance::Textured(t)) => Some(t),
                    _ => None,
                };
                let w = match textured {
                    Some(_) => 0.5,
                    None => self.scalar(node, p, "weight", 0.5)?,
                };
                let nested = self.nested_bsdfs(node, p, 2)?;
                let a = self.materials[nested[0] as usize].clone();
                let b = self.materials[nested[1] as usize].clone();
                let at = p.find("weight").unwrap_or(node);
                match textured {
                    Some(t) => combine::blend_textured(&a, &b, t).map_err(|why| at.error(why)),
                    None => combine::blend(&a, &b, w).map_err(|why| node.error(why)),
                }
            }
            "normalmap" => {
                let texture = match self.reflectance(p, "normalmap")? {
                    None => return Err(node.error("missing texture 'normalmap'")),
                    Some(Reflectance::Textured(t)) => t,
                    // A constant normal: a texture of one colour.
                    Some(Reflectance::Constant(c)) => Arc::new(Texture::Checkerboard {
                        color0: c,
                        color1: c,
                        to_uv: UvTransform::IDENTITY,
                    }),
                };
                self.perturbed(node, p, PerturbationKind::NormalMap(texture))
            }
            "bumpmap" => {
                let height = self.height_texture(node, p)?;
                let scale = match p.float("scale")? {
                    None => 1.0,
                    Some(s) => s as f32,
                };
                self.perturbed(node, p, PerturbationKind::BumpMap { height, scale })
            }
            _ => self.stand_in(node, "unknown BSDF plugin"),
        }
    }

    /// The nested BSDF of a `normalmap` or `bumpmap` with the perturbation `kind`.
    fn perturbed(
        &mut self,
        node: &Rc<Node>,
        p: &Props,
        kind: PerturbationKind,
    ) -> Result<Material> {
        let nested = self.nested_bsdfs(node, p, 1)?;
        let mut m = self.materials[nested[0] as usize].clone();
        if m.normal_map.is_some() {
            return Err(
                node.error("a normal or bump map over another normal or bump map is not supported")
            );
        }
        m.normal_map = Some(Arc::new(NormalPerturbation {
            kind,
            mirrored_back: false,
        }));
        Ok(m)
    }

    /// The one nested `<texture>` of a `bumpmap` (any name), a `bitmap`: the heights.
    fn height_texture(&mut self, node: &Rc<Node>, p: &Props) -> Result<Arc<Texture>> {
        let mut found = Vec::new();
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            if t.tag == "texture" {
                p.objects_used[i].set(true);
                found.push(t);
            }
        }
        let [t] = found.as_slice() else {
            return Err(node.error(format!(
                "needs exactly 1 nested <texture> (the heights), found {}",
                found.len()
            )));
        };
        if t.attr("type") != Some("bitmap") {
            return Err(t.error(format!(
                "a bump map's heights must be a 'bitmap' texture, not '{}'",
                quote(t.attr("type").unwrap_or(""))
            )));
        }
        self.texture(t)
    }

    /// A constant scalar parameter in [0, 1] (`<float>`, a grey colour's luminance as
    /// Mitsuba's `eval_1` takes it); a texture is refused.
    fn scalar(&mut self, node: &Node, p: &Props, name: &str, default: f32) -> Result<f32> {
        let at = p.find(name).unwrap_or(node);
        let v = match self.reflectance(p, name)? {
            None => default,
            Some(Reflectance::Constant(c)) => luminance(c.clamp(Rgb::ZERO, Rgb::ONE)),
            Some(Reflectance::Textured(_)) => {
                return Err(at.error(format!(
                    "a textured '{name}' is not supported (give a constant)"
                )));
            }
        };
        if !v.is_finite() {
            return Err(at.error(format!("'{name}' must be a number in [0, 1]")));
        }
        Ok(v.clamp(0.0, 1.0))
    }

    /// The `count` nested `<bsdf>` elements of a wrapper (marked used), as material indices.
    fn nested_bsdfs(&mut self, node: &Node, p: &Props, count: usize) -> Result<Vec<u32>> {
        let mut found = Vec::new();
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            if t.tag == "bsdf" {
                p.objects_used[i].set(true);
                found.push(t);
            }
        }
        if found.len() != count {
            return Err(node.error(format!(
                "needs exactly {count} nested <bsdf>, found {}",
                found.len()
            )));
        }
        found.iter().map(|t| self.bsdf(t)).collect()
    }

    /// True when a shape with material `material` and no emission is left out of the
    /// geometry: an invisible surface ([`Material::is_null`]) without a medium changes
    /// no path, so leaving it out is exact (and faster than passing through it). A null
    /// shape that emits is kept: its emission is seen and light passes straight through
    /// it; so is one that separates media (a boundary: the walk's medium changes there).
    /// The one place that decides it.
    pub(super) fn leaves_out(&self, material: u32, emits: bool) -> bool {
        !emits
            && self.materials[material as usize].is_null()
            && !self.media.has_transition(material)
    }
}
