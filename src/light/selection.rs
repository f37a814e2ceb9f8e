//! Which light a walk uses: the light-selection distributions of next event estimation
//! ([`LightSampler`], `--light-sampler`) and of light sub-paths ([`EmissionSampler`],
//! `--emission-sampler`).
//!
//! Next event estimation from a receiving point chooses a light with probability
//! P_sel(l | p, n); that probability is part of p_connect in the MIS weights, and with the
//! light BVH ([`super::bvh`]) it depends on the receiver (see `transport::mis` for where
//! it enters the recursive quantities). Light sub-paths choose their light with P_emit(l),
//! which does not depend on any receiver: it is part of p_trace.

use crate::error::{Error, Result};

/// How next event estimation chooses a light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightSampler {
    /// Every light with the same probability (Mitsuba 3's rule).
    Uniform,
    /// In proportion to the light's power (SmallVCM's rule; the built-in presets' default).
    Power,
    /// The light BVH of [`super::bvh`]: in proportion to an importance bound seen from the
    /// receiving point and its normal (the default for scene files).
    Bvh,
}

impl LightSampler {
    pub const ALL: [LightSampler; 3] = [
        LightSampler::Uniform,
        LightSampler::Power,
        LightSampler::Bvh,
    ];

    pub fn name(self) -> &'static str {
        match self {
            LightSampler::Uniform => "uniform",
            LightSampler::Power => "power",
            LightSampler::Bvh => "bvh",
        }
    }

    /// The sampler `--light-sampler` names.
    pub fn parse(s: &str) -> Result<LightSampler> {
        LightSampler::ALL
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
        self == LightSampler::Bvh
    }
}

/// How light sub-paths choose their light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmissionSampler {
    /// In proportion to power: every light sub-path starts with the same power (photons of
    /// equal power), the default.
    Power,
    /// Every light with the same probability.
    Uniform,
}

impl EmissionSampler {
    pub const ALL: [EmissionSampler; 2] = [EmissionSampler::Power, EmissionSampler::Uniform];

    pub fn name(self) -> &'static str {
        match self {
            EmissionSampler::Power => "power",
            EmissionSampler::Uniform => "uniform",
        }
    }

    /// The sampler `--emission-sampler` names.
    pub fn parse(s: &str) -> Result<EmissionSampler> {
        EmissionSampler::ALL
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
