//! Materials and their BSDFs: Lambert, energy-normalised Phong, mirror, Fresnel glass, thin
//! dielectric sheets and mixtures of them (as `../shared/specs/cornell-box.md` defines
//! them), plus microfacet BSDFs (rough conductor, rough plastic, rough dielectric; see
//! [`Microfacet`]).
//!
//! A [`Bsdf`] is a material seen at one surface point from one fixed direction. The
//! *fixed* direction is the one the walk arrived from (towards the camera on camera
//! sub-paths, towards the light on light sub-paths); the *generated* direction is the
//! one sampled or evaluated. Contract of every query:
//! - values `f` exclude the cosine at the generated direction (callers multiply it in),
//! - `pdf_fwd_w` (`_w`: per unit solid angle; the integrators convert to area measure,
//!   `_a`) is the pdf of generating the generated direction from the
//!   fixed one, `pdf_rev_w` the pdf of the reverse (generating the fixed direction from
//!   the generated one); both include the component-selection probability, not the
//!   Russian-roulette probability,
//! - delta (specular) lobes are never returned by `evaluate`/`pdf`; `sample` returns
//!   them with pdf = selection probability and `f` pre-divided by the cosine, so that
//!   `f * cos / pdf` is the lobe's weight;
//! - `None` (from [`Bsdf::at`], `evaluate`, `sample`) means "nothing scatters": a grazing
//!   fixed or generated direction, a pair on the wrong sides, a zero value or a zero pdf;
//!   an evaluation's value is never all zero and a non-delta sample's pdf is positive. A
//!   pdf of 0 from [`Bsdf::pdf`] means the same;
//! - `cos_gen` and [`Bsdf::cos_theta_fix`] are cosines to the *geometric* normal (see
//!   [`Bsdf`] for shading normals).
//!
//! Lobe selection probabilities depend on the fixed direction (through Fresnel terms);
//! `pdf_rev_w` uses the probabilities of the BSDF seen from the generated direction, so
//! that `pdf_rev_w(a -> b)` equals `pdf_fwd_w(b -> a)` exactly as MIS needs.
//!
//! # Layout
//! - this file: the contract above, the [`Bsdf`] type, its set-up and the dispatch of
//!   evaluation and sampling over the lobes;
//! - [`material`]: [`Material`], its textures;
//! - [`shading`]: [`ShadingGeometry`] and the shading-normal (adjoint) correction;
//! - one file per lobe: [`lambert`] (with the plain diffuse wall's fast path), [`phong`],
//!   [`specular`] (the delta lobes: mirror, smooth and thin dielectric), [`microfacet`]
//!   (with [`anisotropic`], its distributions where `alpha_u != alpha_v`);
//! - [`combine`]: materials built from materials (Mitsuba's `mask` and `blendbsdf`);
//! - [`perturb`]: perturbed shading normals (Mitsuba's `normalmap` and `bumpmap`);
//! - [`fresnel`]: the Fresnel reflectances;
//! - [`exact`]: Mitsuba 3's conductor, plastic coats and transmittance ([`Exact`]);
//! - [`terms`]: the cached lobe-selection and roulette terms the fast paths use.

mod anisotropic;
pub mod combine;
mod exact;
mod fresnel;
mod lambert;
mod material;
mod microfacet;
pub mod perturb;
mod phong;
mod shading;
mod specular;
mod terms;
#[cfg(test)]
mod test_support;

#[cfg(test)]
pub(crate) use anisotropic::WRONG_ANISOTROPIC_REVERSE;
pub use exact::fresnel_diffuse_reflectance;
pub use fresnel::{fresnel_conductor, fresnel_dielectric, thin_reflectance};
pub use material::{
    BlendWeight, Coat, Conductor, Distribution, Exact, Material, MaterialTextures, Microfacet,
    MicrofacetKind, RoughCoat,
};
pub use perturb::{NormalPerturbation, PerturbationKind, TangentSpace};
pub use shading::ShadingGeometry;
pub use terms::MaterialTerms;

use material::Tint;
use shading::cos_g;
use terms::{DirTerms, LobeProbs, NonDelta};

use crate::math::sampling::cos_hemisphere;
use crate::math::{Frame, Rgb, Vec3, EPS_COSINE};

/// The scattering components of a material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    Diffuse,
    Phong,
    /// The microfacet lobe (reflection, and refraction for rough dielectrics).
    Glossy,
    Reflect,
    Refract,
}

impl Lobe {
    /// True for lobes defined by a delta distribution.
    #[inline]
    pub fn is_delta(self) -> bool {
        match self {
            Lobe::Diffuse | Lobe::Phong | Lobe::Glossy => false,
            Lobe::Reflect | Lobe::Refract => true,
        }
    }
}

/// Which quantity a sub-path carries: radiance (camera sub-paths) or importance (light
/// sub-paths). Only refraction differs: radiance is scaled by the squared ratio of the
/// indices of refraction, importance is not (the adjoint BSDF).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    Radiance,
    Importance,
}

/// A BSDF evaluated for a generated direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfEval {
    pub f: Rgb,
    /// |cos| between the generated direction and the normal.
    pub cos_gen: f32,
    pub pdf_fwd_w: f32,
    pub pdf_rev_w: f32,
    /// Russian-roulette continuation probability of the BSDF seen from the generated
    /// direction: the reverse walk's, to multiply `pdf_rev_w` with (it differs from
    /// [`Bsdf::continuation_prob`] where the continuation depends on the direction).
    pub continuation_rev: f32,
}

/// The sums of the non-delta lobes while [`Bsdf::eval_non_delta`] adds them up.
#[derive(Clone, Copy, Debug, Default)]
struct Lobes {
    f: Rgb,
    pdf_fwd_w: f32,
    pdf_rev_w: f32,
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub f: Rgb,
    pub dir: Vec3,
    pub cos_gen: f32,
    pub pdf_fwd_w: f32,
    pub pdf_rev_w: f32,
    /// As [`BsdfEval::continuation_rev`].
    pub continuation_rev: f32,
    pub lobe: Lobe,
}

/// A material at a surface point, seen from a fixed direction.
///
/// # Shading normals and the adjoint correction
/// The lobes are evaluated in the frame of the shading normal n_s; the geometric normal n_g
/// decides the sides (a pair of directions is a reflection or a transmission by n_g, and
/// one-sided lobes need the fixed direction on n_g's front) and is what [`Bsdf::normal`]
/// returns for ray offsets. A pair on which n_s and n_g disagree (one calls it a
/// reflection, the other a transmission) scatters nothing: no light leaks through the
/// surface, at the price of black spots at grazing angles. `cos_gen` and
/// [`Bsdf::cos_theta_fix`] are *geometric* cosines (|gen . n_g|, fix . n_g), so that the
/// integrators' geometry terms and area-measure pdfs stay those of the path integral, and
/// every value `f` is the shading BSDF f_s (evaluated with n_s) times a factor that makes
/// `f |gen . n_g|` the correct throughput (Veach's thesis, section 5.3), in this code's
/// direction convention (fix: the direction the walk arrived from; gen: the generated
/// one):
/// - `Transport::Radiance` (camera sub-paths, fix = towards the camera):
///   `f = f_s |gen . n_s| / |gen . n_g|`;
/// - `Transport::Importance` (light sub-paths, fix = towards the light):
///   `f = f_s |fix . n_s| / |fix . n_g|`, i.e. the radiance form times
///   `|fix . n_s| |gen . n_g| / (|fix . n_g| |gen . n_s|)` (Veach's factor with
///   w_o = fix, w_i = gen).
///
/// So the Importance BSDF of (fix a, gen b) equals the Radiance BSDF of (fix b, gen a) for
/// a reciprocal f_s: both light and camera sub-paths produce the same path throughput, and
/// merging (which evaluates the camera vertex's Radiance BSDF towards the photon) needs no
/// correction of its own. Delta lobes get the same factors. When n_s equals n_g the
/// factors are not applied at all (the results are bit-identical to a flat surface).
#[derive(Clone, Copy, Debug)]
pub struct Bsdf<'m> {
    material: &'m Material,
    /// The shading normal n_s (on the side of `normal_g`): the z axis of the shading frame
    /// (see [`Bsdf::frame`]).
    shading_normal: Vec3,
    /// [`Frame::quotient`] of `shading_normal`: the frame's other axes without a division;
    /// with an anisotropic lobe ([`NonDelta::Anisotropic`]) the tangent's angle instead
    /// (see [`Bsdf::frame`]), with a mask's textured opacity ([`NonDelta::Masked`]) the
    /// hit's opacity alpha (see [`Bsdf::opacity`]; the frame's quotient is recomputed).
    quotient: f32,
    local_fix: Vec3,
    /// The geometric normal (flipped with two-sided materials as the frame is).
    normal_g: Vec3,
    /// `normal_g` differs from `shading_normal` (in the padding: costs no space).
    shaded: bool,
    /// What [`Bsdf::evaluate`] has to sum (in the padding too).
    non_delta: NonDelta,
    /// The material's texture values at the hit.
    tint: Tint,
    probs: LobeProbs,
    /// Rough plastic coat transmission at the fixed direction (1 otherwise).
    coat: f32,
    continuation: f32,
    transport: Transport,
}

impl<'m> Bsdf<'m> {
    /// The BSDF at a point with geometric normal `normal`, reached along `ray_dir` (so the
    /// fixed direction is `-ray_dir`). `None` when the direction grazes the surface.
    pub fn new(
        material: &'m Material,
        ray_dir: Vec3,
        normal: Vec3,
        transport: Transport,
    ) -> Option<Bsdf<'m>> {
        Bsdf::at(material, ray_dir, &ShadingGeometry::flat(normal), transport)
    }

    /// The BSDF at a surface point described by `geo` (normals and texture coordinates;
    /// the material's textures are evaluated here), reached along `ray_dir`. `None` when
    /// the direction grazes the surface (geometric or shading normal).
    #[inline(always)]
    pub fn at(
        material: &'m Material,
        ray_dir: Vec3,
        geo: &ShadingGeometry,
        transport: Transport,
    ) -> Option<Bsdf<'m>> {
        Bsdf::at_with(
            material,
            &MaterialTerms::of(material),
            ray_dir,
            geo,
            transport,
        )
    }

    /// [`Bsdf::at`] with the material's [`MaterialTerms`] computed beforehand (the
    /// integrators compute them once per iteration): the same BSDF, bit for bit.
    #[inline(always)]
    pub fn at_with(
        material: &'m Material,
        terms: &MaterialTerms,
        ray_dir: Vec3,
        geo: &ShadingGeometry,
        transport: Transport,
    ) -> Option<Bsdf<'m>> {
        let (mut normal, mut shading) = (geo.normal, geo.shading_normal);
        // Compared once (flat geometry, the usual case, skips the rest of the set-up for
        // shading normals); negating both below keeps the answer.
        let mut shaded = shading != normal;
        if shaded && !(shading.dot(normal) > 0.0) {
            shading = normal;
            shaded = shading != normal; // false unless the normal is not a number
        }
        // Flat shading: the frame's quotient as the scene keeps it (a division less on
        // the critical path from one hit to the next).
        let mut quotient = geo.normal_quotient;
        if !shaded {
            shading = normal; // equal already, but for the signs of zeros
        }
        // Two-sided materials see the side the walk arrives from as the front.
        if material.two_sided && normal.dot(ray_dir) > 0.0 {
            normal = -normal;
            shading = -shading;
            // Exactly `Frame::quotient(-n)`: a sum's and a quotient's rounding are
            // symmetric in sign (and `copysign` maps -0 to -1 as it maps +0 to +1).
            quotient = -quotient;
        }
        if shaded {
            quotient = Frame::quotient(shading);
        }
        let mut frame = Frame::from_z_quotient(shading, quotient);
        let anisotropic = material.anisotropic();
        if anisotropic {
            // Mitsuba's shading frame: x the tangent dp/du made orthogonal to n_s, kept as
            // its angle from `Frame::from_z(n_s)`'s x axis (0 where dp/du is unknown or
            // along n_s).
            let t = Frame::from_z(shading).to_local(geo.dp_du);
            let angle = t.y.atan2(t.x);
            quotient = if angle.is_finite() { angle } else { 0.0 };
            frame = turned_frame(shading, quotient);
        }
        let local_fix = frame.to_local(-ray_dir);
        if local_fix.z.abs() < EPS_COSINE {
            return None;
        }
        if shaded && local_fix.dot(frame.to_local(normal)).abs() < EPS_COSINE {
            return None;
        }
        let (tint, t, lambert, opacity) = match terms.fixed {
            Some(t) => (Tint::ONE, t, terms.lambert, material.opacity),
            None => {
                let tint = if material.textures == MaterialTextures::default() {
                    Tint::ONE
                } else {
                    Tint::at(&material.textures, geo.uv)
                };
                let opacity = material.opacity_at(geo.uv);
                let tint = Material::masked_tint(tint, opacity);
                let t = DirTerms::new(material, &tint, opacity, local_fix.z);
                (tint, t, MaterialTerms::lambert(material, &t), opacity)
            }
        };
        // A textured opacity (never with an anisotropic part): the hit's alpha is kept in
        // the quotient's place.
        let masked = material.textures.opacity.is_some() && !anisotropic;
        if masked {
            quotient = opacity.unwrap_or(1.0);
        }
        Some(Bsdf {
            non_delta: if lambert && !shaded {
                NonDelta::Lambert
            } else if anisotropic {
                NonDelta::Anisotropic
            } else if masked {
                NonDelta::Masked
            } else {
                NonDelta::General
            },
            material,
            shading_normal: shading,
            quotient,
            local_fix,
            normal_g: normal,
            shaded,
            tint,
            probs: t.probs,
            coat: t.coat,
            continuation: t.continuation,
            transport,
        })
    }

    /// True when the walk arrives at the geometric back of a one-sided, opaque surface whose
    /// lobes all reflect on the front side only (diffuse and Phong): no direction evaluates
    /// to anything and nothing can be sampled, so the vertex takes part in no connection.
    /// A photon stored there could only be merged with points of the front side (the
    /// other side of a zero-thickness wall, or the adjacent wall at an edge), where it
    /// would leak light through the surface: light sub-paths end here unstored.
    #[inline]
    pub fn is_opaque_back(&self) -> bool {
        (self.probs.glossy == 0.0) & (self.probs.reflect == 0.0) & (self.probs.refract == 0.0)
            && self.material.rough.is_none()
            && !self.material.transmits()
            && !(self.cos_theta_fix() > 0.0)
    }

    /// True when every lobe is a delta lobe: the vertex can be neither connected nor merged.
    #[inline]
    pub fn is_delta(&self) -> bool {
        // Non-short-circuiting `&`: one branch where it is used, not one per test (which
        // lobes a vertex has varies at random from one vertex to the next, so such
        // branches predict badly).
        (self.probs.diffuse == 0.0) & (self.probs.phong == 0.0) & (self.probs.glossy == 0.0)
    }

    /// Russian-roulette continuation probability.
    #[inline]
    pub fn continuation_prob(&self) -> f32 {
        self.continuation
    }

    /// Cosine between the fixed direction and the geometric normal (signed).
    #[inline]
    pub fn cos_theta_fix(&self) -> f32 {
        cos_g(self.local_fix, self.local_ng())
    }

    /// The shading frame (z = n_s), rebuilt from its stored normal and quotient: the same
    /// bits as `Frame::from_z(n_s)`; with an anisotropic lobe, that frame turned so that x
    /// is the tangent ([`turned_frame`]).
    #[inline]
    fn frame(&self) -> Frame {
        match self.non_delta {
            NonDelta::Anisotropic => turned_frame(self.shading_normal, self.quotient),
            NonDelta::Masked => Frame::from_z(self.shading_normal),
            NonDelta::Lambert | NonDelta::General => {
                Frame::from_z_quotient(self.shading_normal, self.quotient)
            }
        }
    }

    /// The mask's opacity alpha at this hit (`None`: opaque): the constant one of the
    /// material, or a textured one's value at the hit (kept in `quotient`).
    #[inline]
    fn opacity(&self) -> Option<f32> {
        if self.non_delta == NonDelta::Masked {
            Some(self.quotient)
        } else {
            self.material.opacity
        }
    }

    /// The fixed direction in world space.
    #[inline]
    pub fn world_dir_fix(&self) -> Vec3 {
        self.frame().to_world(self.local_fix)
    }

    /// The geometric normal (flipped to the arrival side for two-sided materials).
    #[inline]
    pub fn normal(&self) -> Vec3 {
        self.normal_g
    }

    /// Probability of choosing a delta lobe when sampling.
    #[inline]
    pub fn delta_probability(&self) -> f32 {
        self.probs.reflect + self.probs.refract
    }

    /// Value and pdfs of the non-delta lobes for `world_gen`; `None` when zero.
    #[inline]
    pub fn evaluate(&self, world_gen: Vec3) -> Option<BsdfEval> {
        match self.non_delta {
            NonDelta::Lambert => self.eval_lambert(world_gen),
            NonDelta::General | NonDelta::Anisotropic | NonDelta::Masked => {
                self.eval_general(world_gen)
            }
        }
    }

    /// [`Bsdf::evaluate`] for any BSDF.
    #[inline(always)]
    fn eval_general(&self, world_gen: Vec3) -> Option<BsdfEval> {
        let frame = self.frame();
        let gen = frame.to_local(world_gen);
        let ng = if self.shaded {
            Some(frame.to_local(self.normal_g))
        } else {
            None
        };
        self.eval_non_delta(gen, ng)
    }

    /// All non-delta lobes for local direction `gen` (shared by `evaluate` and `sample`,
    /// so that pdfs agree bit for bit whichever way they are computed: MIS needs that);
    /// `ng`: [`Bsdf::local_ng`].
    #[inline(always)]
    fn eval_non_delta(&self, gen: Vec3, ng: Option<Vec3>) -> Option<BsdfEval> {
        if gen.z * self.local_fix.z < 0.0 && !self.material.rough_transmits() {
            return None;
        }
        let factor = self.shading_factor(gen, ng)?;
        if ng.is_some() && !self.material.transmits() && !(cos_g(self.local_fix, ng) > 0.0) {
            return None; // one-sided lobes seen from the geometric back side
        }
        // The sums live in a local accumulator, the result is assembled once at the end:
        // building the returned value field by field in memory makes its copy-out miss
        // store forwarding.
        let mut e = Lobes::default();
        // The BSDF seen from the generated direction, for the reverse pdfs.
        let rev = if self.material.direction_dependent() {
            DirTerms::new(self.material, &self.tint, self.opacity(), gen.z)
        } else {
            DirTerms {
                probs: self.probs,
                coat: self.coat,
                continuation: self.continuation,
            }
        };
        // Diffuse and Phong reflect on the front side only.
        if !((self.local_fix.z < EPS_COSINE) | (gen.z < EPS_COSINE)) {
            if self.probs.diffuse != 0.0 {
                self.eval_diffuse(gen, &rev, &mut e);
            }
            if self.probs.phong != 0.0 {
                self.eval_phong(gen, &rev, &mut e);
            }
        }
        if self.material.rough.is_some() {
            if let Some(g) = self.eval_glossy(gen, &rev) {
                e.pdf_fwd_w += g.pdf_fwd_w;
                e.pdf_rev_w += g.pdf_rev_w;
                e.f += g.f;
            }
        }
        if zero(e.f) {
            return None;
        }
        if ng.is_some() {
            e.f *= factor;
        }
        Some(BsdfEval {
            f: e.f,
            cos_gen: cos_g(gen, ng).abs(),
            pdf_fwd_w: e.pdf_fwd_w,
            pdf_rev_w: e.pdf_rev_w,
            continuation_rev: rev.continuation,
        })
    }

    /// Forward (`reverse = false`) or reverse solid-angle pdf of the non-delta lobes.
    pub fn pdf(&self, world_gen: Vec3, reverse: bool) -> f32 {
        match self.evaluate(world_gen) {
            Some(e) if reverse => e.pdf_rev_w,
            Some(e) => e.pdf_fwd_w,
            None => 0.0,
        }
    }

    /// Samples a lobe by albedo, then a direction from it. `rnd.z` picks the lobe.
    /// Always inlined into the walks' scatter step, so that the inlining does not depend
    /// on the compiler's budget or a profile.
    #[inline(always)]
    pub fn sample(&self, rnd: Vec3) -> Option<BsdfSample> {
        let p = self.probs;
        if self.non_delta == NonDelta::Lambert && rnd.z < p.diffuse {
            return self.sample_lambert(glam::Vec2::new(rnd.x, rnd.y));
        }
        let lobe = if rnd.z < p.diffuse {
            Lobe::Diffuse
        } else if rnd.z < p.diffuse + p.phong {
            Lobe::Phong
        } else if rnd.z < p.diffuse + p.phong + p.glossy {
            Lobe::Glossy
        } else if rnd.z < p.diffuse + p.phong + p.glossy + p.reflect {
            Lobe::Reflect
        } else if p.refract > 0.0 {
            Lobe::Refract
        } else {
            return None;
        };
        let u = glam::Vec2::new(rnd.x, rnd.y);
        let fix = self.local_fix;
        // The frame is rebuilt where needed rather than kept across the evaluation.
        let ng = self.local_ng();
        let (gen, f, pdf_fwd_w, pdf_rev_w, continuation_rev) = match lobe {
            Lobe::Diffuse | Lobe::Phong => {
                if fix.z < EPS_COSINE {
                    return None;
                }
                let gen = if lobe == Lobe::Diffuse {
                    cos_hemisphere(u).0
                } else {
                    self.sample_phong_dir(u)
                };
                // Evaluate all non-delta lobes exactly as `evaluate` does.
                let e = self.eval_non_delta(gen, ng)?;
                if e.pdf_fwd_w <= 0.0 {
                    return None;
                }
                (gen, e.f, e.pdf_fwd_w, e.pdf_rev_w, e.continuation_rev)
            }
            Lobe::Glossy => return self.sample_glossy(rnd, ng),
            Lobe::Reflect => {
                let (gen, f) = self.sample_reflect(ng)?;
                (gen, f, p.reflect, p.reflect, self.continuation_from(gen))
            }
            Lobe::Refract
                if self.material.thin_ior.is_some() || self.material.opacity.is_some() =>
            {
                let (gen, f) = self.sample_thin_transmit(ng)?;
                (gen, f, p.refract, p.refract, self.continuation_from(gen))
            }
            Lobe::Refract => {
                let (gen, f) = self.sample_refract(ng)?;
                (gen, f, p.refract, p.refract, self.continuation_from(gen))
            }
        };
        let cos_gen = cos_g(gen, ng).abs();
        if cos_gen < EPS_COSINE {
            return None;
        }
        Some(BsdfSample {
            f,
            dir: self.frame().to_world(gen),
            cos_gen,
            pdf_fwd_w,
            pdf_rev_w,
            continuation_rev,
            lobe,
        })
    }

    /// Russian-roulette continuation of the BSDF seen from the local direction `gen`.
    fn continuation_from(&self, gen: Vec3) -> f32 {
        if self.material.direction_dependent() {
            DirTerms::new(self.material, &self.tint, self.opacity(), gen.z).continuation
        } else {
            self.continuation
        }
    }
}

/// `Frame::from_z(n)` turned about `n` by `angle` (radians, from its x axis towards its
/// y axis): the anisotropic lobes' shading frame, x the tangent.
#[inline(never)]
fn turned_frame(n: Vec3, angle: f32) -> Frame {
    let f = Frame::from_z(n);
    let (s, c) = angle.sin_cos();
    Frame {
        x: f.x * c + f.y * s,
        y: f.y * c - f.x * s,
        z: n,
    }
}

/// `c == Rgb::ZERO` without short-circuiting (glam's `==` branches on each channel; here
/// the channels are compared together and the caller branches once).
#[inline(always)]
fn zero(c: Rgb) -> bool {
    (c.x == 0.0) & (c.y == 0.0) & (c.z == 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::test_support::*;

    /// Monte Carlo directional albedo: mean and standard error of f cos / pdf over 100k
    /// samples per incidence angle (rejected samples count as 0). Every channel is
    /// <= 1 + 4 sigma; Lambert equals its reflectance within 4 sigma + 1e-5 (its weight is
    /// constant, so sigma ~ 0); at normal incidence the energy-normalised Phong lobe has
    /// albedo exactly rho (so a pure lobe of rho = 1 gives 1 and the glossy mixture 0.8)
    /// within 4 sigma; glass (Importance) weighs exactly 1 on average.
    #[test]
    fn albedo_at_most_one() {
        let normal = test_normal();
        let green = Rgb::new(0.156863, 0.803922, 0.172549);
        // (material, exact albedo at normal incidence)
        let cases = [
            (white(), Rgb::splat(WHITE)),
            (Material::lambert(green), green),
            (glossy(1.0), Rgb::splat(0.8)),
            (glossy(10.0), Rgb::splat(0.8)),
            (glossy(90.0), Rgb::splat(0.8)),
            (pure_phong(1.0, 1.0), Rgb::ONE),
            (pure_phong(1.0, 10.0), Rgb::ONE),
            (pure_phong(1.0, 90.0), Rgb::ONE),
            (Material::glass(GLASS_IOR), Rgb::ONE),
        ];
        let n = 100_000usize;
        for (ci, (m, at_normal)) in cases.iter().enumerate() {
            let is_lambert = m.phong == Rgb::ZERO && m.ior.is_none();
            for (k, &theta) in [0.0f32, 30.0, 60.0, 85.0].iter().enumerate() {
                let fix = dir_at(normal, theta, 0.3);
                let bsdf = bsdf_from(m, fix, normal, Transport::Importance);
                let mut rng = Rng::new(5, ci as u64, k as u64);
                let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
                for _ in 0..n {
                    if let Some(s) = bsdf.sample(rng.next_vec3()) {
                        let w = s.f * s.cos_gen / s.pdf_fwd_w;
                        for (c, wc) in [w.x, w.y, w.z].into_iter().enumerate() {
                            sum[c] += wc as f64;
                            sum2[c] += (wc as f64) * (wc as f64);
                        }
                    }
                }
                for c in 0..3 {
                    let mean = sum[c] / n as f64;
                    let sigma = ((sum2[c] / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
                    let tol = 4.0 * sigma + 1e-5;
                    assert!(mean <= 1.0 + tol, "{m:?} at {theta}: albedo {mean} > 1");
                    let exact = if is_lambert || theta == 0.0 || m.ior.is_some() {
                        Some(at_normal[c] as f64)
                    } else {
                        None
                    };
                    if let Some(x) = exact {
                        assert!(
                            (mean - x).abs() <= tol,
                            "{m:?} at {theta}: albedo {mean}, expected {x} +- {tol}"
                        );
                    }
                }
            }
        }
    }

    /// Diffuse and Phong reflect on the front side only: seen from the back side there is
    /// no value, no pdf and no sample; from the front, generated directions on the back
    /// evaluate to nothing; an exactly grazing fixed direction gives no BSDF.
    #[test]
    fn back_side_is_black_for_diffuse_and_phong() {
        let normal = test_normal();
        let mut rng = Rng::new(11, 0, 0);
        for m in [white(), glossy(90.0), glossy(1.0), pure_phong(0.7, 10.0)] {
            for theta in [100.0f32, 135.0, 180.0] {
                let bsdf = bsdf_from(&m, dir_at(normal, theta, 0.4), normal, Transport::Radiance);
                // What lets light sub-paths end unstored there (see `is_opaque_back`).
                assert!(bsdf.is_opaque_back());
                for _ in 0..500 {
                    assert!(bsdf.sample(rng.next_vec3()).is_none());
                    let d = uniform_sphere(rng.next_vec2()).0;
                    assert!(bsdf.evaluate(d).is_none());
                    assert_eq!(bsdf.pdf(d, false), 0.0);
                    assert_eq!(bsdf.pdf(d, true), 0.0);
                }
            }
            let bsdf = bsdf_from(&m, dir_at(normal, 30.0, 0.4), normal, Transport::Radiance);
            assert!(!bsdf.is_opaque_back());
            for theta in [95.0f32, 120.0, 180.0] {
                assert!(bsdf.evaluate(dir_at(normal, theta, 1.0)).is_none());
            }
            let tangent = Frame::from_z(normal).x;
            assert!(Bsdf::new(&m, -tangent, normal, Transport::Radiance).is_none());
            // Two-sided, the same material sees the back as its front.
            let two = Material {
                two_sided: true,
                ..m.clone()
            };
            let bsdf = bsdf_from(
                &two,
                dir_at(normal, 135.0, 0.4),
                normal,
                Transport::Radiance,
            );
            assert!(!bsdf.is_opaque_back());
        }
        // Lobes that work from the back keep the vertex (glass, rough dielectrics) or are
        // delta (mirror: never stored anyway).
        let rough_glass = Material::rough_dielectric(Distribution::Ggx, 0.3, GLASS_IOR);
        for m in [
            Material::glass(GLASS_IOR),
            Material::mirror(Rgb::ONE),
            rough_glass,
        ] {
            let bsdf = bsdf_from(&m, dir_at(normal, 135.0, 0.4), normal, Transport::Radiance);
            assert!(!bsdf.is_opaque_back());
        }
    }

    /// Every stored light vertex carries a `Bsdf`, so its size is memory bandwidth: at
    /// most 104 bytes (the shading frame kept as its normal and quotient, the local
    /// geometric normal and the fixed direction's Fresnel term recomputed where needed).
    #[test]
    fn bsdf_stays_small() {
        let size = std::mem::size_of::<Bsdf>();
        assert!(size <= 104, "Bsdf grew to {size} bytes");
    }

    /// Twin test: [`Bsdf::new`] (a flat surface), [`Bsdf::at`] and [`Bsdf::at_with`] with
    /// the material's [`MaterialTerms`] give the same BSDF in every bit, for random
    /// materials of every kind (some textured), random flat and shaded surfaces, fixed
    /// directions and both transports. (`new` and `at` only build `at_with`'s arguments:
    /// one code path; the test keeps a future shortcut in either from drifting.)
    #[test]
    fn new_at_and_at_with_give_the_same_bsdf() {
        let mut rng = Rng::new(2027, 4, 4);
        let mut compared = 0;
        for k in 0..20_000 {
            let mut m = random_material(&mut rng);
            if k % 4 == 0 {
                m = with_random_textures(&mut rng, m);
            }
            let shaded = k % 2 == 0;
            let geo = random_geometry(&mut rng, shaded);
            let ray = uniform_sphere(rng.next_vec2()).0;
            let transport = TRANSPORTS[k % 2];
            let at = Bsdf::at(&m, ray, &geo, transport).map(|b| bsdf_bits(&b));
            let with = Bsdf::at_with(&m, &MaterialTerms::of(&m), ray, &geo, transport);
            assert_eq!(at, with.map(|b| bsdf_bits(&b)), "{m:?}");
            if !shaded && m.textures == MaterialTextures::default() {
                let new = Bsdf::new(&m, ray, geo.normal, transport).map(|b| bsdf_bits(&b));
                assert_eq!(new, at, "{m:?}");
            }
            compared += at.is_some() as usize;
        }
        assert!(compared > 15_000, "{compared}");
    }

    /// Twin test: [`zero`] (the channels compared together) is `c == Rgb::ZERO` for
    /// random colours with zero, negative-zero, tiny and non-number channels.
    #[test]
    fn zero_is_equality_with_black() {
        let mut rng = Rng::new(2027, 5, 5);
        let pick = |rng: &mut Rng| match rng.next_u32() % 6 {
            0 | 1 => 0.0,
            2 => -0.0,
            3 => f32::MIN_POSITIVE * rng.next_f32(),
            4 => f32::NAN,
            _ => rng.next_f32() - 0.5,
        };
        for _ in 0..100_000 {
            let c = Rgb::new(pick(&mut rng), pick(&mut rng), pick(&mut rng));
            assert_eq!(zero(c), c == Rgb::ZERO, "{c}");
        }
    }
}
