//! BSDFs: Mitsuba's material plugins as Weld's materials (what each becomes is listed in
//! the parent module's documentation).

use std::rc::Rc;

use super::super::parser::Node;
use super::super::spectra;
use super::checks::{radiometric, single};
use super::props::{number, Props};
use super::texture::{split, ColorUse};
use super::Loader;
use crate::bsdf::{Distribution, Material};
use crate::error::{quote, Result};
use crate::math::Rgb;

impl Loader<'_> {
    /// A dielectric's `specular_transmittance` (absent or 1: `None`): a factor on the
    /// value of its transmissions, as Mitsuba's.
    pub(super) fn transmittance(&mut self, p: &Props) -> Result<Option<Rgb>> {
        Ok(self
            .color(p, "specular_transmittance", ColorUse::Reflectance)?
            .filter(|&t| t != Rgb::ONE))
    }

    /// An index of refraction: a number or a name from Mitsuba's list.
    pub(super) fn ior(&self, p: &Props, name: &str, default: f64) -> Result<f64> {
        let Some(par) = p.find(name) else {
            return Ok(default);
        };
        let v = match par.tag.as_str() {
            "float" | "integer" => number(par.attr("value").unwrap_or(""), par)?,
            "string" => {
                let s = par.attr("value").unwrap_or("");
                spectra::named_ior(s).ok_or_else(|| {
                    par.error(format!("unknown index of refraction '{}'", quote(s)))
                })?
            }
            _ => return Err(p.wrong_type(par, "a <float> or a <string> naming a material")),
        };
        if v <= 0.0 {
            return Err(par.error(format!(
                "the index of refraction must be positive, got {}",
                crate::error::number(v)
            )));
        }
        Ok(v)
    }

    /// The plastics' `nonlinear` (default false); refused with a textured
    /// `diffuse_reflectance` (its per-channel normalisation would need the texture's
    /// values).
    fn nonlinear(&mut self, p: &Props, node: &Node, textured: bool) -> Result<bool> {
        let nonlinear = p.boolean("nonlinear")? == Some(true);
        if nonlinear && textured {
            let par = p.find("nonlinear").unwrap_or(node);
            return Err(par.error("nonlinear with a textured diffuse_reflectance is not supported"));
        }
        Ok(nonlinear)
    }

    pub(super) fn default_material(&mut self) -> u32 {
        *self.default_material.get_or_insert_with(|| {
            self.materials.push(Material::lambert(Rgb::splat(0.5)));
            self.materials.len() as u32 - 1
        })
    }

    /// Mitsuba 3's BSDF for a shape with an emitter and no BSDF: diffuse with reflectance
    /// 0 (the emitter's surface reflects nothing).
    pub(super) fn emitter_material(&mut self) -> u32 {
        *self.emitter_material.get_or_insert_with(|| {
            self.materials.push(Material::lambert(Rgb::ZERO));
            self.materials.len() as u32 - 1
        })
    }

    /// The material index of a `<bsdf>` (shared by all references to it).
    pub(super) fn bsdf(&mut self, node: &Rc<Node>) -> Result<u32> {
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

    pub(super) fn stand_in(&mut self, node: &Node, what: &str) -> Result<Material> {
        let kind = quote(node.attr("type").unwrap_or(""));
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
    pub(super) fn conductor_ior(&mut self, p: &Props) -> Result<Option<([f64; 3], [f64; 3])>> {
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
                    let (eta, k) = spectra::named_conductor(name).ok_or_else(|| {
                        n.error(format!("unknown conductor material '{}'", quote(name)))
                    })?;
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
    /// or `ggx`) and the roughness along the tangent and the bitangent: the isotropic
    /// `alpha` (default 0.1) twice, or `alpha_u` and `alpha_v` (each defaulting to the
    /// other, then to 0.1). `anisotropic`: false where the plugin is isotropic only
    /// (Mitsuba's `roughplastic`): `alpha_u != alpha_v` is then an error (lenient: their
    /// mean, with a warning).
    pub(super) fn microfacet(
        &mut self,
        node: &Node,
        p: &Props,
        anisotropic: bool,
    ) -> Result<(Distribution, f32, f32)> {
        let distribution = match p.string("distribution")? {
            None => Distribution::Beckmann,
            Some(("beckmann", _)) => Distribution::Beckmann,
            Some(("ggx", _)) => Distribution::Ggx,
            Some((other, n)) => {
                self.approximate(
                    n,
                    node,
                    format!(
                        "microfacet distribution '{}' is not supported (ggx or beckmann; --lenient uses beckmann)",
                        quote(other)
                    ),
                    &format!(
                        "microfacet distribution '{}' is not supported: using beckmann",
                        quote(other)
                    ),
                )?;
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
            for (name, a) in [("alpha_u", u), ("alpha_v", v)] {
                if !(a > 0.0 && a.is_finite()) {
                    let par = p.find(name).unwrap_or(node);
                    return Err(par.error(format!(
                        "{name} must be positive, got {}",
                        crate::error::number(a)
                    )));
                }
            }
            if u != v && !anisotropic {
                self.approximate(
                    par,
                    node,
                    "anisotropic roughness (alpha_u != alpha_v) is not supported by this plugin (Mitsuba 3 refuses it too; --lenient uses their mean)",
                    "anisotropic roughness is not supported by this plugin: using the mean of alpha_u and alpha_v",
                )?;
                let mean = 0.5 * (u + v);
                (mean, mean)
            } else {
                (u, v)
            }
        } else {
            let a = p.float("alpha")?.unwrap_or(0.1);
            (a, a)
        };
        if !(alpha.0 > 0.0 && alpha.0.is_finite()) {
            let par = p.find("alpha").unwrap_or(node);
            return Err(par.error(format!(
                "alpha must be positive, got {}",
                crate::error::number(alpha.0)
            )));
        }
        // Below 1e-4 the distribution's f32 arithmetic breaks down.
        let clamp = |a: f64| (a as f32).max(1e-4);
        Ok((distribution, clamp(alpha.0), clamp(alpha.1)))
    }

    pub(super) fn bsdf_material(&mut self, node: &Rc<Node>) -> Result<Material> {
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
                    self.approximate(
                        node,
                        node,
                        "different BSDFs on the two sides are not supported (--lenient uses the first on both)",
                        "different BSDFs on the two sides: using the first on both",
                    )?;
                }
                let i = self.bsdf(&inner[0])?;
                let mut m = self.materials[i as usize].clone();
                m.two_sided = true;
                // `twosided` around a normal or bump map mirrors the perturbed normal on
                // the back (see `NormalPerturbation::mirrored_back`).
                if let Some(n) = &mut m.normal_map {
                    std::sync::Arc::make_mut(n).mirrored_back = true;
                }
                m
            }
            "conductor" => {
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, tex) = split(r, one);
                // material="none" (the default): a perfect mirror.
                let mut m = match self.conductor_ior(&p)? {
                    None => Material::mirror(spec),
                    Some((eta, k)) => {
                        let eta = radiometric(eta, node, "the relative index of refraction eta")?;
                        let k = radiometric(k, node, "the relative absorption k")?;
                        Material::conductor(spec, eta, k)
                    }
                };
                m.textures.specular = tex;
                m
            }
            "roughconductor" => {
                let (distribution, alpha, alpha_v) = self.microfacet(node, &p, true)?;
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, spec_tex) = split(r, one);
                // material="none": a perfect reflector (eta 0, k 1 gives F = 1).
                let (eta, k) = self.conductor_ior(&p)?.unwrap_or(([0.0; 3], [1.0; 3]));
                let eta = radiometric(eta, node, "the relative index of refraction eta")?;
                let k = radiometric(k, node, "the relative absorption k")?;
                let mut m = Material::rough_conductor(distribution, alpha, eta, k)
                    .with_roughness(alpha, alpha_v);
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
                let transmittance = self.transmittance(&p)?;
                let eta = relative_ior(int, ext, node)?;
                let mut m = if ty == "dielectric" {
                    Material::glass(eta)
                } else {
                    Material::thin_dielectric(eta)
                };
                m.mirror = spec;
                m.exact.transmittance = transmittance;
                m.textures.specular = tex;
                m
            }
            "roughdielectric" => {
                let (distribution, alpha, alpha_v) = self.microfacet(node, &p, true)?;
                let int = self.ior(&p, "int_ior", 1.5046)?;
                let ext = self.ior(&p, "ext_ior", 1.000277)?;
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, tex) = split(r, one);
                let transmittance = self.transmittance(&p)?;
                let mut m =
                    Material::rough_dielectric(distribution, alpha, relative_ior(int, ext, node)?)
                        .with_roughness(alpha, alpha_v);
                if let Some(r) = m.rough.as_mut() {
                    r.specular = spec;
                }
                m.exact.transmittance = transmittance;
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
                let eta = relative_ior(int, ext, node)?;
                let nonlinear = self.nonlinear(&p, node, diffuse_tex.is_some())?;
                let mut m = Material::plastic(diffuse, spec, eta, nonlinear, None);
                m.textures.diffuse = diffuse_tex;
                m.textures.specular = spec_tex;
                m
            }
            "roughplastic" => {
                let (distribution, alpha, _) = self.microfacet(node, &p, false)?;
                let r = self.reflectance(&p, "diffuse_reflectance")?;
                let (diffuse, diffuse_tex) = split(r, Rgb::splat(0.5));
                let r = self.reflectance(&p, "specular_reflectance")?;
                let (spec, spec_tex) = split(r, one);
                let int = self.ior(&p, "int_ior", 1.49)?;
                let ext = self.ior(&p, "ext_ior", 1.000277)?;
                let eta = relative_ior(int, ext, node)?;
                let nonlinear = self.nonlinear(&p, node, diffuse_tex.is_some())?;
                let rough = Some((distribution, alpha));
                let mut m = Material::plastic(diffuse, spec, eta, nonlinear, rough);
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
            _ if super::bsdf_wrappers::WRAPPERS.contains(&ty) => {
                self.wrapper_material(node, ty, &p)?
            }
            "roughcoating" => {
                return self.stand_in(
                    node,
                    "rough coatings are not yet supported by the renderer's materials",
                );
            }
            "principled" | "principledthin" | "measured" | "pplastic" | "hair" | "polarizer"
            | "retarder" | "circular" | "coating" | "difftrans" | "ward" | "irawan" | "dipole"
            | "mixturebsdf" => {
                return self.stand_in(node, "not supported by the renderer's materials");
            }
            _ => return self.stand_in(node, "unknown BSDF plugin"),
        };
        self.finish(&p);
        Ok(m)
    }
}

/// The relative index of refraction `int / ext` as the f32 the BSDF uses: refused unless
/// it is a positive normal number there (a ratio of extreme indices could overflow or
/// vanish).
fn relative_ior(int: f64, ext: f64, node: &Node) -> Result<f32> {
    let eta = single(
        int / ext,
        node,
        "the relative index of refraction int_ior / ext_ior",
    )?;
    if !eta.is_normal() {
        return Err(node.error(format!(
            "the relative index of refraction int_ior / ext_ior = {:e} is too small for single precision",
            int / ext
        )));
    }
    Ok(eta)
}
