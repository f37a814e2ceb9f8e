//! Light transport: the algorithms, their technique sets, the MIS weights and the walks.
//!
//! - [`Algorithm`]: the names `-a` accepts;
//! - [`techniques`]: which path sampling techniques each algorithm uses (data, read in
//!   one place);
//! - [`mis`]: every MIS formula of the technical report, one function each;
//! - [`eye_light`], [`path_tracer`]: the unidirectional previews;
//! - [`vcm`]: the VCM family (lt, ppm, bpm, bpt, vcm) from one light pass and one camera
//!   pass;
//! - [`technique_images`]: the image split by technique (VC/VM, s, t).

pub mod eye_light;
pub mod mis;
pub mod mix;
pub mod observer;
#[cfg(test)]
mod oracle;
pub mod path_tracer;
pub mod scatter;
pub mod segment;
pub mod technique_images;
pub mod techniques;
pub mod vcm;

use crate::error::{Error, Result};
use crate::light::{EmissionSamplerKind, LightSamplerKind};
use crate::scene::SceneKind;

pub use mix::{MixPlan, VcmMix};

/// A rendering algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Algorithm {
    /// Eye light: |cos| between the eye ray and the normal (preview).
    EyeLight,
    /// Path tracing with next event estimation and MIS.
    PathTracing,
    /// Light tracing: light sub-paths connected to the camera.
    LightTracing,
    /// Progressive photon mapping.
    Ppm,
    /// Bidirectional photon mapping.
    Bpm,
    /// Bidirectional path tracing.
    Bpt,
    /// Vertex connection and merging.
    Vcm,
}

impl Algorithm {
    pub const ALL: [Algorithm; 7] = [
        Algorithm::EyeLight,
        Algorithm::PathTracing,
        Algorithm::LightTracing,
        Algorithm::Ppm,
        Algorithm::Bpm,
        Algorithm::Bpt,
        Algorithm::Vcm,
    ];

    /// The short name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::EyeLight => "el",
            Algorithm::PathTracing => "pt",
            Algorithm::LightTracing => "lt",
            Algorithm::Ppm => "ppm",
            Algorithm::Bpm => "bpm",
            Algorithm::Bpt => "bpt",
            Algorithm::Vcm => "vcm",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Algorithm::EyeLight => "eye light (preview)",
            Algorithm::PathTracing => "path tracing",
            Algorithm::LightTracing => "light tracing",
            Algorithm::Ppm => "progressive photon mapping",
            Algorithm::Bpm => "bidirectional photon mapping",
            Algorithm::Bpt => "bidirectional path tracing",
            Algorithm::Vcm => "vertex connection and merging",
        }
    }

    pub fn parse(s: &str) -> Result<Algorithm> {
        Algorithm::ALL
            .iter()
            .copied()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Algorithm::ALL.iter().map(|a| a.name()).collect();
                Error::usage(format!(
                    "unknown algorithm '{}' (one of: {})",
                    crate::error::quote(s),
                    names.join(" ")
                ))
            })
    }
}

/// Settings shared by all algorithms. Defaults follow the spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Longest path, in segments (default 10).
    pub max_path_length: u32,
    /// Shortest path, in segments (default 0).
    pub min_path_length: u32,
    /// Scene and pixel radius modes: the merging radius at the first iteration, relative
    /// to the scene radius (default 0.003).
    pub radius_factor: f32,
    /// Radius reduction exponent alpha (default 0.75).
    pub radius_alpha: f32,
    /// Seed of every random stream (default 1234).
    pub seed: u64,
    /// Light sub-paths per iteration (default: the number of pixels).
    pub light_paths: Option<u32>,
    /// Exponent of the power heuristic (default 1: the balance heuristic).
    pub mis_power: f32,
    /// Where merging radii come from (default: [`RadiusMode::Scene`], what the built-in
    /// presets use; scene files default to [`RadiusMode::Camera`], see
    /// [`Settings::defaults_for`]).
    pub radius_mode: RadiusMode,
    /// Camera and pixel radius modes: the radius in pixel footprints (default 1).
    pub radius_scale: f32,
    /// The single-stage memory-efficient VCM of [tech. rep. 6.2] (default off).
    pub memory_efficient: bool,
    /// How next event estimation chooses a light (default [`LightSamplerKind::Power`],
    /// SmallVCM's rule, what the built-in presets use; scene files default to
    /// [`LightSamplerKind::Bvh`], see [`Settings::defaults_for`]).
    pub light_sampler: LightSamplerKind,
    /// How light sub-paths choose their light (default [`EmissionSamplerKind::Power`]:
    /// photons of equal power).
    pub emission_sampler: EmissionSamplerKind,
    /// Russian roulette (default [`Roulette::SmallVcm`], for scene files too: see
    /// [`Settings::defaults_for`]).
    pub roulette: Roulette,
    /// `vcm`'s technique mix (default [`VcmMix::Full`], what the built-in presets use;
    /// scene files default to [`VcmMix::Adaptive`], see [`Settings::defaults_for`]).
    pub vcm_mix: VcmMix,
    /// The adaptive mix's decision for this render ([`mix::pilot::plan`]), once made:
    /// `vcm` renders it, and merging in the VCM family follows its mask.
    pub mix_plan: Option<std::sync::Arc<MixPlan>>,
}

/// Russian roulette: the probability with which a walk continues at a vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Roulette {
    /// SmallVCM's: the BSDF's albedo (largest channel, at most 1), from the first vertex
    /// on. It depends only on the vertex and the two directions, so every reverse pdf
    /// carries it exactly.
    SmallVcm,
    /// Mitsuba's: from the `start`-th scattering vertex of a sub-path on (vertex index
    /// counted from 1), the largest channel of the sub-path's throughput relative to its
    /// start, at most 0.95; 1 before. See `transport::mis` for how the weights carry it.
    Throughput { start: u32 },
}

impl Roulette {
    /// The depth from which the throughput-driven roulette plays (Mitsuba's `rr_depth`).
    pub const THROUGHPUT_START: u32 = 5;

    /// The roulette `--rr` names.
    pub fn parse(s: &str) -> Result<Roulette> {
        match s {
            "smallvcm" => Ok(Roulette::SmallVcm),
            "throughput" => Ok(Roulette::Throughput {
                start: Roulette::THROUGHPUT_START,
            }),
            _ => Err(Error::usage(format!(
                "--rr: unknown roulette '{}' (one of: smallvcm throughput)",
                crate::error::quote(s)
            ))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Roulette::SmallVcm => "smallvcm",
            Roulette::Throughput { .. } => "throughput",
        }
    }

    /// The probability of continuing at the `vertex`-th scattering vertex of a sub-path
    /// (1 = the first hit) whose throughput's largest channel relative to its start's is
    /// `relative`, given the BSDF's albedo-based `albedo_cont` (SmallVCM's).
    #[inline(always)]
    pub fn continuation(self, albedo_cont: f32, vertex: u32, relative: f32) -> f32 {
        match self {
            Roulette::SmallVcm => albedo_cont,
            Roulette::Throughput { start } => {
                if albedo_cont <= 0.0 {
                    0.0
                } else if vertex < start {
                    1.0
                } else {
                    if relative.is_finite() {
                        relative.clamp(0.0, 0.95)
                    } else {
                        0.0
                    }
                }
            }
        }
    }
}

/// How the merging radius is chosen [tech. rep. 6.1] (`transport::vcm::radius` has the
/// rules).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RadiusMode {
    /// One radius per iteration: `radius_factor` times the scene's bounding-sphere
    /// radius, shrinking with the iteration count (SmallVCM's rule; `--radius-mode scene`,
    /// or its alias `global`).
    Scene,
    /// Per camera sub-path: `radius_scale` times the pixel's footprint (a ray cone) at its
    /// first non-specular vertex, clamped to [r/2, 2r] around `radius_scale` times the
    /// median such footprint over the image, shrinking with the iteration count. Only
    /// what the camera sees sets it.
    Camera,
    /// Per camera sub-path as [`RadiusMode::Camera`], but clamped to [r/2, 2r] around the
    /// scene-bound radius r of [`RadiusMode::Scene`].
    Pixel,
}

impl RadiusMode {
    /// The mode as `--radius-mode` names it.
    pub fn parse(s: &str) -> Option<RadiusMode> {
        match s {
            "scene" | "global" => Some(RadiusMode::Scene),
            "camera" => Some(RadiusMode::Camera),
            "pixel" => Some(RadiusMode::Pixel),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            RadiusMode::Scene => "scene",
            RadiusMode::Camera => "camera",
            RadiusMode::Pixel => "pixel",
        }
    }
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            max_path_length: 10,
            min_path_length: 0,
            radius_factor: 0.003,
            radius_alpha: 0.75,
            seed: 1234,
            light_paths: None,
            mis_power: 1.0,
            radius_mode: RadiusMode::Scene,
            radius_scale: 1.0,
            memory_efficient: false,
            light_sampler: LightSamplerKind::Power,
            emission_sampler: EmissionSamplerKind::Power,
            roulette: Roulette::SmallVcm,
            vcm_mix: VcmMix::Full,
            mix_plan: None,
        }
    }
}

impl Settings {
    /// The defaults for a kind of scene, where they differ from [`Settings::default`]:
    /// the built-in presets keep SmallVCM's rules (the scene-bound radius, power light
    /// selection), so that they compare with SmallVCM; scene files take radii from the
    /// footprint the camera sees, choose lights with the light BVH and let `vcm` adapt
    /// its technique mix ([`mix`]; the presets keep the full mix). The Russian
    /// roulette is SmallVCM's for both: with the light BVH it measured the more efficient
    /// on scene files (docs/algorithms.md, "Light selection and Russian roulette").
    pub fn defaults_for(kind: SceneKind) -> Settings {
        let (radius_mode, light_sampler, vcm_mix) = match kind {
            SceneKind::Preset => (RadiusMode::Scene, LightSamplerKind::Power, VcmMix::Full),
            SceneKind::File => (RadiusMode::Camera, LightSamplerKind::Bvh, VcmMix::Adaptive),
        };
        Settings {
            radius_mode,
            light_sampler,
            vcm_mix,
            roulette: Roulette::SmallVcm,
            ..Settings::default()
        }
    }
}

/// Stream identifiers that keep the random numbers of different walks independent.
pub(crate) mod streams {
    pub const CAMERA: u64 = 0x0C;
    pub const LIGHT: u64 = 0x11;
    pub const LIGHT_INITIAL: u64 = 0x1F;
}
