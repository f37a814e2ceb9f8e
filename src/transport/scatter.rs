//! What scatters at a path vertex: a surface's BSDF, or a medium's scattering
//! coefficient and phase function. The walks, connections and merging see both through
//! the same calls ([`Scatter::evaluate`], [`Scatter::sample`], ...), with the medium's
//! conventions: f = sigma_s p(fix, gen), no cosine (every `cos` is 1: volume measure), no
//! normal (rays leave a medium point without an offset), equal forward and reverse pdfs
//! (the phase functions are symmetric and sampled exactly).

use crate::bsdf::{Bsdf, BsdfEval, BsdfSample, Lobe};
use crate::math::{Rgb, Vec2, Vec3};
use crate::medium::{MediumPoint, Phase, Transition};
use crate::transport::mis::Site;

/// A medium vertex's scattering.
#[derive(Clone, Copy, Debug)]
pub struct MediumScatter {
    /// Unit direction back along the walk's arrival.
    pub fix: Vec3,
    pub sigma_s: Rgb,
    pub phase: Phase,
    /// SmallVCM-style roulette (the albedo's largest channel), the same from either
    /// direction.
    pub continuation: f32,
    /// The medium's index in the scene.
    pub medium: u32,
}

impl MediumScatter {
    /// The medium vertex a walk travelling along `ray_dir` found in medium `medium`.
    pub fn new(point: &MediumPoint, phase: Phase, ray_dir: Vec3, medium: u32) -> MediumScatter {
        MediumScatter {
            fix: -ray_dir,
            sigma_s: point.sigma_s,
            phase,
            continuation: point.continuation,
            medium,
        }
    }
}

/// A surface or a medium vertex.
#[derive(Clone, Copy, Debug)]
pub enum Scatter<'m> {
    Surface(Bsdf<'m>),
    Medium(MediumScatter),
}

impl<'m> Scatter<'m> {
    /// Which merging acceptance the vertex has (a disk or a ball).
    #[inline(always)]
    pub fn site(&self) -> Site {
        match self {
            Scatter::Surface(_) => Site::Surface,
            Scatter::Medium(_) => Site::Medium,
        }
    }

    /// The surface's BSDF, if this is a surface vertex.
    #[inline(always)]
    pub fn bsdf(&self) -> Option<&Bsdf<'m>> {
        match self {
            Scatter::Surface(b) => Some(b),
            Scatter::Medium(_) => None,
        }
    }

    #[inline(always)]
    pub fn evaluate(&self, gen: Vec3) -> Option<BsdfEval> {
        match self {
            Scatter::Surface(b) => b.evaluate(gen),
            Scatter::Medium(m) => {
                let p = m.phase.eval(m.fix, gen);
                if !(p > 0.0) {
                    return None;
                }
                Some(BsdfEval {
                    f: m.sigma_s * p,
                    cos_gen: 1.0,
                    pdf_fwd_w: p,
                    pdf_rev_w: p,
                    continuation_rev: m.continuation,
                })
            }
        }
    }

    /// Samples a direction; a phase function's sample reports as a non-delta lobe
    /// ([`Lobe::Diffuse`]), which is all the walks ask of it.
    #[inline(always)]
    pub fn sample(&self, rnd: Vec3) -> Option<BsdfSample> {
        match self {
            Scatter::Surface(b) => b.sample(rnd),
            Scatter::Medium(m) => {
                let (dir, p) = m.phase.sample(m.fix, Vec2::new(rnd.x, rnd.y));
                if !(p > 0.0) {
                    return None;
                }
                Some(BsdfSample {
                    f: m.sigma_s * p,
                    dir,
                    cos_gen: 1.0,
                    pdf_fwd_w: p,
                    pdf_rev_w: p,
                    continuation_rev: m.continuation,
                    lobe: Lobe::Diffuse,
                })
            }
        }
    }

    #[inline(always)]
    pub fn is_delta(&self) -> bool {
        match self {
            Scatter::Surface(b) => b.is_delta(),
            Scatter::Medium(_) => false,
        }
    }

    #[inline(always)]
    pub fn is_opaque_back(&self) -> bool {
        match self {
            Scatter::Surface(b) => b.is_opaque_back(),
            Scatter::Medium(_) => false,
        }
    }

    #[inline(always)]
    pub fn continuation_prob(&self) -> f32 {
        match self {
            Scatter::Surface(b) => b.continuation_prob(),
            Scatter::Medium(m) => m.continuation,
        }
    }

    /// The cosine at the fixed direction (1 at a medium vertex).
    #[inline(always)]
    pub fn cos_theta_fix(&self) -> f32 {
        match self {
            Scatter::Surface(b) => b.cos_theta_fix(),
            Scatter::Medium(_) => 1.0,
        }
    }

    /// The geometric normal for ray offsets (zero at a medium vertex: no offset).
    #[inline(always)]
    pub fn normal(&self) -> Vec3 {
        match self {
            Scatter::Surface(b) => b.normal(),
            Scatter::Medium(_) => Vec3::ZERO,
        }
    }

    #[inline(always)]
    pub fn world_dir_fix(&self) -> Vec3 {
        match self {
            Scatter::Surface(b) => b.world_dir_fix(),
            Scatter::Medium(m) => m.fix,
        }
    }

    #[inline(always)]
    pub fn delta_probability(&self) -> f32 {
        match self {
            Scatter::Surface(b) => b.delta_probability(),
            Scatter::Medium(_) => 0.0,
        }
    }
}

/// The media on the two sides of a vertex, relative to its [`Scatter::normal`]: `[0]`
/// where the normal points, `[1]` behind. Both are the walk's medium at a surface that
/// is no medium transition and at a medium vertex. [`NO_MEDIUM`] stands for vacuum.
pub type SideMedia = [u32; 2];

/// Vacuum in [`SideMedia`].
pub const NO_MEDIUM: u32 = u32::MAX;

/// [`SideMedia`] entry of an optional medium.
#[inline(always)]
pub fn medium_code(m: Option<u32>) -> u32 {
    m.unwrap_or(NO_MEDIUM)
}

/// The optional medium of a [`SideMedia`] entry.
#[inline(always)]
pub fn medium_of(code: u32) -> Option<u32> {
    (code != NO_MEDIUM).then_some(code)
}

/// The medium a ray leaving a vertex with side media `sides` and normal `n` along
/// `dir` travels in.
#[inline(always)]
pub fn medium_towards(sides: SideMedia, n: Vec3, dir: Vec3) -> Option<u32> {
    medium_of(if n.dot(dir) > 0.0 { sides[0] } else { sides[1] })
}

/// The side media of a surface vertex whose offset normal is `n` (the geometric normal
/// `n_geo`, perhaps turned to the arrival side), reached in `medium`: its transition's
/// media where it has one, the walk's on both sides otherwise.
#[inline(always)]
pub fn surface_sides(
    transition: Option<Transition>,
    n_geo: Vec3,
    n: Vec3,
    medium: Option<u32>,
) -> SideMedia {
    match transition {
        Some(t) => [
            medium_code(t.towards(n, n_geo)),
            medium_code(t.towards(-n, n_geo)),
        ],
        None => [medium_code(medium); 2],
    }
}
