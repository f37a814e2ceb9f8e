//! The render options as a typed struct, and the one parser of their text values
//! ([`Options::set`]) that the command line and the Python package share: the same names,
//! the same checks, the same messages.
//!
//! A field left `None` (or `false`) takes its default when the options become a
//! [`super::RenderRequest`]: the scene file's (film, sampler, integrator) where it has one,
//! else the value named on the field.

use std::ops::Range;
use std::path::PathBuf;

use crate::aov::Aov;
use crate::camera::Projection;
use crate::error::{quote, Error, Result};
use crate::filter::Filter;
use crate::light::{EmissionSamplerKind, LightSamplerKind};
use crate::state::PartSpec;
use crate::transport::{Algorithm, RadiusMode, Roulette};

use super::parse::{parse_count, parse_defines, parse_float, parse_range, parse_resolution};

/// What `-i` asks for: a count of iterations, or a range of global iterations (a part of a
/// larger render).
#[derive(Clone, Debug, PartialEq)]
pub enum Iterations {
    Count(u64),
    Range(Range<u64>),
}

/// Every option of a render. The defaults are those of `weld render --help`.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Built-in scene name or Mitsuba scene file [default: smallvcm-0].
    pub scene: Option<String>,
    /// [default: vcm].
    pub algorithm: Option<Algorithm>,
    /// Iterations, or a range of global iterations [default: the scene file's sample
    /// count; 1].
    pub iterations: Option<Iterations>,
    /// Seconds to render for (wins over `iterations`).
    pub time: Option<f64>,
    /// Width and height [default: the scene file's film; 512x512].
    pub resolution: Option<(u32, u32)>,
    /// The image file [default: SCENE_ALGO.png].
    pub output: Option<PathBuf>,
    /// Longest path in segments [default: the scene file's; 10].
    pub max_path_length: Option<u32>,
    /// Shortest path in segments [default: 0].
    pub min_path_length: Option<u32>,
    /// The first iteration's merging radius, in pixel footprints or relative to the
    /// scene's radius, by the radius mode.
    pub radius_factor: Option<f32>,
    /// Radius reduction exponent [default: 0.75].
    pub radius_alpha: Option<f32>,
    /// [default: 1234].
    pub seed: Option<u64>,
    /// Worker threads [default: all cores].
    pub threads: Option<usize>,
    /// [default: the scene file's; perspective].
    pub camera: Option<Projection>,
    /// Reconstruction filter replacing the scene's.
    pub rfilter: Option<Filter>,
    /// Light sub-paths per iteration [default: the number of pixels].
    pub light_paths: Option<u64>,
    /// Power-heuristic exponent [default: 1].
    pub mis_power: Option<f32>,
    /// [default: camera for scene files, scene for the built-in presets].
    pub radius_mode: Option<RadiusMode>,
    /// The radius in pixel footprints (radius modes camera and pixel) [default: 1].
    pub radius_scale: Option<f32>,
    /// Single-stage VCM with compact light vertices.
    pub memory_efficient: bool,
    /// [default: bvh for scene files, power for the built-in presets].
    pub light_sampler: Option<LightSamplerKind>,
    /// [default: power].
    pub emission_sampler: Option<EmissionSamplerKind>,
    /// Russian roulette [default: the scene's].
    pub rr: Option<Roulette>,
    /// vcm's technique mix [default: adaptive for scene files, full for the presets].
    pub vcm_mix: Option<crate::transport::VcmMix>,
    /// Scene-file parameters (`$NAME`), in the order given.
    pub defines: Vec<(String, String)>,
    /// Stand-ins for unsupported plugins, with warnings.
    pub lenient: bool,
    /// Directory of per-technique images.
    pub technique_images: Option<PathBuf>,
    /// Per-technique images also unweighted.
    pub unweighted: bool,
    /// The part of the iterations to render.
    pub part: Option<PartSpec>,
    /// With `part` auto: the number of parts.
    pub parts: Option<u64>,
    /// Where the state goes [default with a range or part: OUTPUT.state].
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints [default: 60].
    pub checkpoint_every: Option<f64>,
    /// The state to continue.
    pub resume: Option<PathBuf>,
    /// Replace a state file that exists (the checkpoint, or a range's or part's
    /// `OUTPUT.state`) instead of refusing it.
    pub overwrite: bool,
    /// Output variables.
    pub aov: Option<Vec<Aov>>,
    /// Also a denoised image (adds the albedo and normal to the output variables).
    pub denoise: bool,
}

/// One option as [`Options::set`] names it: its long name and, where it has one, the
/// command line's short name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptionName {
    pub long: &'static str,
    pub short: Option<char>,
    /// Takes `true` or `false` (a switch on the command line).
    pub flag: bool,
}

const fn value(long: &'static str) -> OptionName {
    OptionName {
        long,
        short: None,
        flag: false,
    }
}

const fn short(long: &'static str, c: char) -> OptionName {
    OptionName {
        long,
        short: Some(c),
        flag: false,
    }
}

const fn flag(long: &'static str) -> OptionName {
    OptionName {
        long,
        short: None,
        flag: true,
    }
}

/// Every name [`Options::set`] takes, in the order of `weld render --help`.
pub const OPTION_NAMES: &[OptionName] = &[
    value("scene"),
    short("algorithm", 'a'),
    short("iterations", 'i'),
    short("time", 't'),
    short("resolution", 'r'),
    short("output", 'o'),
    value("max-path-length"),
    value("min-path-length"),
    value("radius-factor"),
    value("radius-alpha"),
    value("seed"),
    value("threads"),
    value("camera"),
    value("rfilter"),
    value("light-paths"),
    value("mis-power"),
    value("radius-mode"),
    value("radius-scale"),
    flag("memory-efficient"),
    value("light-sampler"),
    value("emission-sampler"),
    value("rr"),
    value("vcm-mix"),
    short("define", 'D'),
    flag("lenient"),
    value("technique-images"),
    flag("unweighted"),
    value("part"),
    value("parts"),
    value("checkpoint"),
    value("checkpoint-every"),
    value("resume"),
    flag("overwrite"),
    value("aov"),
    flag("denoise"),
];

/// `true` or `false` for a switch.
fn parse_flag(name: &str, v: &str) -> Result<bool> {
    match v.trim() {
        "true" | "True" | "1" => Ok(true),
        "false" | "False" | "0" => Ok(false),
        _ => Err(Error::usage(format!(
            "--{name}: expected true or false, got '{}'",
            quote(v)
        ))),
    }
}

impl Options {
    /// Options with every field at its default.
    pub fn new() -> Options {
        Options::default()
    }

    /// Sets the option `name` (a long name of [`OPTION_NAMES`]; `spp` is `iterations`) from
    /// its text, checking the value alone; what depends on other options (the radius
    /// mode, the image's memory with the light sub-paths', ranges with parts) is checked
    /// by [`super::RenderRequest::new`]. `define` adds one `NAME=VALUE`.
    ///
    /// # Errors
    /// [`Error::Usage`] naming the option as the command line spells it.
    pub fn set(&mut self, name: &str, v: &str) -> Result<()> {
        let count = |min| parse_count(&format!("--{name}"), v, min);
        let float = |lo, hi, lo_open| parse_float(&format!("--{name}"), v, lo, hi, lo_open);
        let path = || {
            if v.is_empty() {
                Err(Error::usage(format!("--{name}: the file name is empty")))
            } else {
                Ok(PathBuf::from(v))
            }
        };
        match name {
            "scene" => self.scene = Some(v.to_string()),
            "algorithm" => self.algorithm = Some(Algorithm::parse(v)?),
            "iterations" | "spp" => {
                self.iterations = Some(match parse_range(v)? {
                    Some(r) => Iterations::Range(r),
                    None => Iterations::Count(parse_count("-i", v, 1)?),
                })
            }
            "time" => self.time = Some(parse_float("-t", v, 0.0, 1e9, true)?),
            "resolution" => self.resolution = Some(parse_resolution(v)?),
            "output" => self.output = Some(path()?),
            "max-path-length" => self.max_path_length = Some(count(1)?.min(1 << 20) as u32),
            "min-path-length" => self.min_path_length = Some(count(0)?.min(1 << 20) as u32),
            "radius-factor" => self.radius_factor = Some(float(0.0, 1e6, true)? as f32),
            "radius-alpha" => self.radius_alpha = Some(float(0.0, 1.0, false)? as f32),
            "seed" => self.seed = Some(count(0)?),
            "threads" => self.threads = Some(super::parse::check_threads(count(1)?)?),
            "camera" => {
                self.camera = Some(match v {
                    "perspective" => Projection::Perspective,
                    "orthographic" => Projection::Orthographic,
                    other => {
                        return Err(Error::usage(format!(
                            "--camera: '{}' is not a camera (perspective or orthographic)",
                            quote(other)
                        )))
                    }
                })
            }
            "rfilter" => {
                self.rfilter =
                    Some(Filter::parse(v).map_err(|e| Error::usage(format!("--rfilter: {e}")))?)
            }
            "light-paths" => self.light_paths = Some(count(1)?),
            "mis-power" => self.mis_power = Some(float(0.0, 100.0, true)? as f32),
            "radius-mode" => {
                self.radius_mode = Some(RadiusMode::parse(v).ok_or_else(|| {
                    Error::usage(format!(
                        "--radius-mode: '{}' is not a radius mode (camera, scene or pixel)",
                        quote(v)
                    ))
                })?)
            }
            "radius-scale" => self.radius_scale = Some(float(0.0, 1e6, true)? as f32),
            "memory-efficient" => self.memory_efficient = parse_flag(name, v)?,
            "light-sampler" => self.light_sampler = Some(LightSamplerKind::parse(v)?),
            "emission-sampler" => self.emission_sampler = Some(EmissionSamplerKind::parse(v)?),
            "rr" => self.rr = Some(Roulette::parse(v)?),
            "vcm-mix" => self.vcm_mix = Some(crate::transport::VcmMix::parse(v)?),
            "define" => {
                for (n, value) in parse_defines(std::slice::from_ref(&v.to_string()))? {
                    if self.defines.iter().any(|(m, _)| *m == n) {
                        return Err(Error::usage(format!(
                            "-D: parameter '{}' is given twice",
                            quote(&n)
                        )));
                    }
                    self.defines.push((n, value));
                }
            }
            "lenient" => self.lenient = parse_flag(name, v)?,
            "technique-images" => {
                if v.is_empty() {
                    return Err(Error::usage(
                        "--technique-images: the directory name is empty",
                    ));
                }
                self.technique_images = Some(PathBuf::from(v))
            }
            "unweighted" => self.unweighted = parse_flag(name, v)?,
            "part" => {
                self.part =
                    Some(PartSpec::parse(v).map_err(|e| Error::usage(format!("--part: {e}")))?)
            }
            "parts" => self.parts = Some(count(1)?),
            "checkpoint" => self.checkpoint = Some(path()?),
            "checkpoint-every" => self.checkpoint_every = Some(float(0.0, 1e9, true)?),
            "resume" => self.resume = Some(path()?),
            "overwrite" => self.overwrite = parse_flag(name, v)?,
            "aov" => self.aov = Some(Aov::parse_list(v)?),
            "denoise" => self.denoise = parse_flag(name, v)?,
            _ => {
                return Err(Error::usage(format!(
                    "unknown option '{}' (options: {})",
                    quote(name),
                    OPTION_NAMES
                        .iter()
                        .map(|o| o.long)
                        .collect::<Vec<_>>()
                        .join(", ")
                )))
            }
        }
        Ok(())
    }

    /// [`Options::set`] for each `(name, value)` in turn.
    pub fn with(mut self, pairs: &[(&str, &str)]) -> Result<Options> {
        for (name, v) in pairs {
            self.set(name, v)?;
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_is_taken_and_others_are_refused() {
        for o in OPTION_NAMES {
            // A wrong value is refused by the option's own check, not as an unknown name.
            if let Err(e) = Options::new().set(o.long, "\u{1}bad") {
                assert!(!e.to_string().contains("unknown option"), "{}: {e}", o.long);
            }
        }
        let e = Options::new().set("no-such", "1").unwrap_err().to_string();
        assert!(e.contains("unknown option 'no-such'"), "{e}");
    }

    #[test]
    fn values_are_checked_with_the_command_lines_names() {
        let msg = |name: &str, v: &str| Options::new().set(name, v).unwrap_err().to_string();
        assert_eq!(
            msg("max-path-length", "0"),
            "--max-path-length: must be at least 1, got 0"
        );
        assert!(msg("iterations", "0").starts_with("-i: "));
        assert!(msg("resolution", "5").starts_with("-r: "));
        assert!(msg("time", "x").starts_with("-t: "));
        assert!(msg("radius-alpha", "2").starts_with("--radius-alpha: "));
        assert!(msg("denoise", "yes").starts_with("--denoise: expected true or false"));
        let o = Options::new()
            .with(&[
                ("iterations", "3..9"),
                ("algorithm", "bpt"),
                ("define", "a=1"),
                ("define", "b=2"),
                ("memory-efficient", "true"),
            ])
            .unwrap();
        assert_eq!(o.iterations, Some(Iterations::Range(3..9)));
        assert_eq!(o.algorithm, Some(Algorithm::Bpt));
        assert_eq!(o.defines.len(), 2);
        assert!(o.memory_efficient);
    }
}
