//! Which light-selection distributions a render uses, as the options name them: next event
//! estimation's ([`LightSamplerKind`], `--light-sampler`) and the light sub-paths'
//! ([`EmissionSamplerKind`], `--emission-sampler`). The samplers themselves, built from a
//! kind and a scene's lights, are [`super::sampler`]'s.
//!
//! Next event estimation from a receiving point chooses a light with probability
//! P_sel(l | p, n); that probability is part of p_connect in the MIS weights, and with the
//! light BVH ([`super::bvh`]) it depends on the receiver (see `transport::mis` for where
//! it enters the recursive quantities). Light sub-paths choose their light with P_emit(l),
//! which does not depend on any receiver: it is part of p_trace.

use crate::error::{Error, Result};

/// How next event estimation chooses a light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightSamplerKind {
    /// Every light with the same probability (Mitsuba 3's rule).
    Uniform,
    /// In proportion to the light's power (SmallVCM's rule; the built-in presets' default).
    Power,
    /// The light BVH of [`super::bvh`]: in proportion to an importance bound seen from the
    /// receiving point and its normal (the default for scene files).
    Bvh,
}

impl LightSamplerKind {
    pub const ALL: [LightSamplerKind; 3] = [
        LightSamplerKind::Uniform,
        LightSamplerKind::Power,
        LightSamplerKind::Bvh,
    ];

    pub fn name(self) -> &'static str {
        match self {
            LightSamplerKind::Uniform => "uniform",
            LightSamplerKind::Power => "power",
            LightSamplerKind::Bvh => "bvh",
        }
    }

    /// The sampler `--light-sampler` names.
    pub fn parse(s: &str) -> Result<LightSamplerKind> {
        LightSamplerKind::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| {
                Error::usage(format!(
                    "--light-sampler: unknown sampler '{}' (one of: uniform power bvh)",
                    crate::error::quote(s)
                ))
            })
    }

    /// Whether the probability of a light depends on the receiving point.
    #[inline]
    pub fn depends_on_receiver(self) -> bool {
        self == LightSamplerKind::Bvh
    }
}

/// How light sub-paths choose their light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmissionSamplerKind {
    /// In proportion to power: every light sub-path starts with the same power (photons of
    /// equal power), the default.
    Power,
    /// Every light with the same probability.
    Uniform,
}

impl EmissionSamplerKind {
    pub const ALL: [EmissionSamplerKind; 2] =
        [EmissionSamplerKind::Power, EmissionSamplerKind::Uniform];

    pub fn name(self) -> &'static str {
        match self {
            EmissionSamplerKind::Power => "power",
            EmissionSamplerKind::Uniform => "uniform",
        }
    }

    /// The sampler `--emission-sampler` names.
    pub fn parse(s: &str) -> Result<EmissionSamplerKind> {
        EmissionSamplerKind::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| {
                Error::usage(format!(
                    "--emission-sampler: unknown sampler '{}' (one of: power uniform)",
                    crate::error::quote(s)
                ))
            })
    }
}
