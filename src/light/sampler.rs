//! The light samplers: the objects that choose a light, in the manner of pbrt-v4's
//! `LightSampler` interface. Built once per render from a scene's lights (which kind is
//! [`super::selection`]'s choice) and held by the integrator that uses it.
//!
//! - [`LightSampler`]: next event estimation's choice of a light for a receiving point,
//!   with probability P_sel(l | p, n): uniform, in proportion to power, or the light BVH
//!   of [`super::bvh`] (which depends on the receiver).
//! - [`EmissionSampler`]: a light sub-path's choice of its light, with probability
//!   P_emit(l), which depends on no receiver (uniform or in proportion to power).
//!
//! Contract, for both: `sample(.., u)` with `u` in [0, 1) returns `(light, pmf)` with
//! `pmf` the probability of that choice, and `pmf(.., light)` is the probability that
//! `sample` returns `light`, bit for bit what `sample` reports with it. Only the BVH
//! sampler returns `None` (no light can reach the receiver); its pmfs then sum to less
//! than one ([`super::bvh`] says how that is handled).

use super::bvh::LightBvh;
use super::selection::{EmissionSamplerKind, LightSamplerKind};
use super::{Light, SceneSphere};
use crate::math::Vec3;

/// Where next event estimation chooses a light from: the receiving point and its
/// geometric normal (either orientation: the BVH uses |cos|; zero for a receiver without
/// a surface, and for the samplers that ignore the receiver).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSampleContext {
    pub p: Vec3,
    pub n: Vec3,
}

impl LightSampleContext {
    /// A context for the samplers that do not depend on the receiver.
    pub const NONE: LightSampleContext = LightSampleContext {
        p: Vec3::ZERO,
        n: Vec3::ZERO,
    };

    #[inline(always)]
    pub fn new(p: Vec3, n: Vec3) -> LightSampleContext {
        LightSampleContext { p, n }
    }
}

/// Every light with the same probability, 1 / count.
#[derive(Clone, Copy, Debug)]
pub struct UniformSampler {
    count: usize,
}

impl UniformSampler {
    pub fn new(lights: &[Light]) -> UniformSampler {
        UniformSampler {
            count: lights.len(),
        }
    }

    #[inline(always)]
    pub fn sample(&self, u: f32) -> (u32, f32) {
        let i = ((u * self.count as f32) as usize).min(self.count - 1);
        (i as u32, 1.0 / self.count as f32)
    }

    #[inline(always)]
    pub fn pmf(&self) -> f32 {
        1.0 / self.count as f32
    }
}

/// Every light in proportion to its power (uniformly when the powers are not all
/// positive and finite): a cumulative distribution searched with the random number.
#[derive(Clone, Debug)]
pub struct PowerSampler {
    cdf: Vec<f32>,
}

impl PowerSampler {
    pub fn new(lights: &[Light], sphere: &SceneSphere) -> PowerSampler {
        PowerSampler {
            cdf: power_cdf(lights, sphere),
        }
    }

    /// The probability of choosing light `id`.
    #[inline]
    pub fn pmf(&self, id: u32) -> f32 {
        let i = id as usize;
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        self.cdf[i] - lo
    }

    /// Chooses a light with `u` in [0, 1): the light and its probability.
    #[inline(always)]
    pub fn sample(&self, u: f32) -> (u32, f32) {
        let n = self.cdf.len();
        let i = if n <= 16 {
            self.cdf.iter().position(|&c| u < c).unwrap_or(n - 1)
        } else {
            self.cdf.partition_point(|&c| c <= u).min(n - 1)
        };
        let i = self.skip_empty(i);
        (i as u32, self.pmf(i as u32))
    }

    /// Moves past lights with zero probability (rounding at the distribution's end).
    fn skip_empty(&self, mut i: usize) -> usize {
        while i > 0 && self.pmf(i as u32) <= 0.0 {
            i -= 1;
        }
        i
    }
}

/// Cumulative distribution proportional to power (uniform when the powers are not all
/// positive and finite).
fn power_cdf(lights: &[Light], sphere: &SceneSphere) -> Vec<f32> {
    let powers: Vec<f64> = lights.iter().map(|l| l.power(sphere) as f64).collect();
    let total: f64 = powers.iter().sum();
    let uniform = !(total > 0.0 && total.is_finite()) || powers.iter().any(|p| !(*p >= 0.0));
    let mut acc = 0.0f64;
    let mut cdf: Vec<f32> = powers
        .iter()
        .map(|p| {
            acc += if uniform { 1.0 } else { *p };
            acc as f32
        })
        .collect();
    let last = acc as f32;
    for c in &mut cdf {
        *c /= last;
    }
    if let Some(c) = cdf.last_mut() {
        *c = 1.0;
    }
    cdf
}

/// Next event estimation's light sampler (module documentation).
#[derive(Clone, Debug)]
pub enum LightSampler {
    Uniform(UniformSampler),
    Power(PowerSampler),
    Bvh(LightBvh),
}

impl LightSampler {
    /// The sampler of `kind` over `lights` (at least one) of a scene bounded by `sphere`.
    pub fn new(kind: LightSamplerKind, lights: &[Light], sphere: &SceneSphere) -> LightSampler {
        match kind {
            LightSamplerKind::Uniform => LightSampler::Uniform(UniformSampler::new(lights)),
            LightSamplerKind::Power => LightSampler::Power(PowerSampler::new(lights, sphere)),
            LightSamplerKind::Bvh => LightSampler::Bvh(LightBvh::build(lights, sphere)),
        }
    }

    pub fn kind(&self) -> LightSamplerKind {
        match self {
            LightSampler::Uniform(_) => LightSamplerKind::Uniform,
            LightSampler::Power(_) => LightSamplerKind::Power,
            LightSampler::Bvh(_) => LightSamplerKind::Bvh,
        }
    }

    /// Chooses a light for `ctx` with `u` in [0, 1): the light and P_sel(l | p, n), or
    /// `None` when the sampler sees no light reaching `ctx.p`.
    #[inline(always)]
    pub fn sample(&self, ctx: LightSampleContext, u: f32) -> Option<(u32, f32)> {
        match self {
            LightSampler::Power(s) => Some(s.sample(u)),
            LightSampler::Uniform(s) => Some(s.sample(u)),
            LightSampler::Bvh(bvh) => bvh.sample(ctx.p, ctx.n, u),
        }
    }

    /// P_sel(light | p, n): the probability that [`LightSampler::sample`] returns `light`.
    #[inline(always)]
    pub fn pmf(&self, ctx: LightSampleContext, light: u32) -> f32 {
        match self {
            LightSampler::Power(s) => s.pmf(light),
            LightSampler::Uniform(s) => s.pmf(),
            LightSampler::Bvh(bvh) => bvh.pdf(light, ctx.p, ctx.n),
        }
    }

    /// Whether the probability of a light depends on the receiving point.
    #[inline]
    pub fn depends_on_receiver(&self) -> bool {
        matches!(self, LightSampler::Bvh(_))
    }
}

/// The light sub-paths' emitter sampler (module documentation).
#[derive(Clone, Debug)]
pub enum EmissionSampler {
    Power(PowerSampler),
    Uniform(UniformSampler),
}

impl EmissionSampler {
    /// The sampler of `kind` over `lights` (at least one) of a scene bounded by `sphere`.
    pub fn new(
        kind: EmissionSamplerKind,
        lights: &[Light],
        sphere: &SceneSphere,
    ) -> EmissionSampler {
        match kind {
            EmissionSamplerKind::Power => EmissionSampler::Power(PowerSampler::new(lights, sphere)),
            EmissionSamplerKind::Uniform => EmissionSampler::Uniform(UniformSampler::new(lights)),
        }
    }

    pub fn kind(&self) -> EmissionSamplerKind {
        match self {
            EmissionSampler::Power(_) => EmissionSamplerKind::Power,
            EmissionSampler::Uniform(_) => EmissionSamplerKind::Uniform,
        }
    }

    /// A light sub-path's choice of its light with `u` in [0, 1): the light and P_emit(l).
    #[inline(always)]
    pub fn sample(&self, u: f32) -> (u32, f32) {
        match self {
            EmissionSampler::Power(s) => s.sample(u),
            EmissionSampler::Uniform(s) => s.sample(u),
        }
    }

    /// P_emit(light): the probability that [`EmissionSampler::sample`] returns `light`.
    #[inline(always)]
    pub fn pmf(&self, light: u32) -> f32 {
        match self {
            EmissionSampler::Power(s) => s.pmf(light),
            EmissionSampler::Uniform(s) => s.pmf(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;

    fn lights() -> (Vec<Light>, SceneSphere) {
        let point = |x: f32, power: f32| Light::Point {
            position: Vec3::new(x, 0.0, 0.0),
            intensity: Rgb::splat(power),
        };
        let sphere = SceneSphere {
            center: Vec3::ZERO,
            radius: 10.0,
        };
        (
            vec![point(0.0, 1.0), point(1.0, 0.0), point(2.0, 3.0)],
            sphere,
        )
    }

    /// Every sampler reports with each light the probability its pmf gives it, and the
    /// power sampler never returns a light of zero power.
    #[test]
    fn sample_reports_the_pmf_of_its_choice() {
        let (lights, sphere) = lights();
        let ctx = LightSampleContext::new(Vec3::new(0.5, 1.0, 0.0), Vec3::new(0.0, -1.0, 0.0));
        for kind in LightSamplerKind::ALL {
            let s = LightSampler::new(kind, &lights, &sphere);
            assert_eq!(s.kind(), kind);
            for k in 0..64 {
                let u = k as f32 / 64.0;
                if let Some((l, pmf)) = s.sample(ctx, u) {
                    assert_eq!(pmf, s.pmf(ctx, l), "{kind:?} {u}");
                    assert!(pmf > 0.0);
                }
            }
        }
        for kind in EmissionSamplerKind::ALL {
            let s = EmissionSampler::new(kind, &lights, &sphere);
            assert_eq!(s.kind(), kind);
            for k in 0..64 {
                let (l, pmf) = s.sample(k as f32 / 64.0);
                assert_eq!(pmf, s.pmf(l));
                if kind == EmissionSamplerKind::Power {
                    assert_ne!(l, 1, "a light of zero power");
                }
            }
        }
        let power = PowerSampler::new(&lights, &sphere);
        assert!((power.pmf(0) - 0.25).abs() < 1e-6 && power.pmf(1) == 0.0);
    }
}
