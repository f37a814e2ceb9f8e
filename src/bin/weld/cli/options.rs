//! Command-line options and their validation into a render job.

use std::ops::Range;
use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand};

use weld::camera::Projection;
use weld::error::{quote, Error, Result};
use weld::filter::Filter;
use weld::render::Budget;
use weld::scene::mitsuba::FileOptions;
use weld::scene::{CameraSettings, SceneSpec};
use weld::state::{auto_part, part_range, PartSpec};
use weld::transport::{Algorithm, RadiusMode, Settings};

#[derive(Parser, Debug)]
#[command(
    name = "weld",
    version,
    about = "Weld: a physically based renderer built around vertex connection and merging"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene to an image file (the default command).
    Render(Box<RenderArgs>),
    /// List the built-in scenes.
    Scenes,
    /// Render every preset with every algorithm into an HTML page.
    Report(ReportArgs),
    /// Print throughput figures.
    Bench(BenchArgs),
    /// Add the states of parts of one render into its image (and state).
    Merge(MergeArgs),
    /// Render a scene with several algorithms at equal time into an HTML page with
    /// error maps and a plot of relMSE against time.
    Compare(CompareArgs),
}

/// Options of `weld compare`.
#[derive(Args, Debug, Default, Clone)]
pub struct CompareArgs {
    /// Built-in scene name or Mitsuba scene file [default: smallvcm-0].
    pub scene: Option<String>,
    /// Algorithms, comma-separated [default: pt,bpt,vcm].
    #[arg(short = 'a', long = "algorithms", value_name = "LIST")]
    pub algorithms: Option<String>,
    /// Seconds per algorithm [default: 10].
    #[arg(short = 't', long = "time", value_name = "SECONDS")]
    pub time: Option<String>,
    /// Reference image (.exr .pfm .hdr) [default: the run's most converged image].
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// Resolution WxH [default: 512x512, or the scene file's film].
    #[arg(short = 'r', long = "resolution", value_name = "WxH")]
    pub resolution: Option<String>,
    /// Output directory [default: compare].
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<String>,
}

/// Options of `weld render`. Numbers are parsed here, not by clap, so every error is one
/// line that names the option. Values may start with '-' (`-r -5x5`, `-i -3x`) so that
/// they reach that validation instead of being taken for unknown flags.
#[derive(Args, Debug, Default, Clone)]
#[command(allow_negative_numbers = true)]
pub struct RenderArgs {
    /// Built-in scene name (see `weld scenes`) or Mitsuba scene file (.xml)
    /// [default: smallvcm-0].
    pub scene: Option<String>,
    /// Algorithm: el pt lt ppm bpm bpt vcm [default: vcm].
    #[arg(
        short = 'a',
        long = "algorithm",
        value_name = "ALGO",
        allow_hyphen_values = true
    )]
    pub algorithm: Option<String>,
    /// Number of iterations (one sample per pixel each; `--spp` is an alias)
    /// [default: 1; `weld` alone renders the first image's count].
    #[arg(
        short = 'i',
        long = "iterations",
        visible_alias = "spp",
        value_name = "N",
        allow_hyphen_values = true
    )]
    pub iterations: Option<String>,
    /// Render for this many seconds instead (wins over -i).
    #[arg(
        short = 't',
        long = "time",
        value_name = "SECONDS",
        allow_hyphen_values = true
    )]
    pub time: Option<String>,
    /// Resolution WxH [default: 512x512, or the scene file's film].
    #[arg(
        short = 'r',
        long = "resolution",
        value_name = "WxH",
        allow_hyphen_values = true
    )]
    pub resolution: Option<String>,
    /// Output file; the extension picks the format: .exr .pfm .hdr .png
    /// [default: SCENE_ALGO.png].
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Longest path in segments [default: 10].
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub max_path_length: Option<String>,
    /// Shortest path in segments [default: 0].
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub min_path_length: Option<String>,
    /// Merging radius at the first iteration: with --radius-mode camera (scene files'
    /// default) in pixel footprints [default: 1]; with scene or pixel (the built-in
    /// presets' default: scene) relative to the scene's bounding-sphere radius
    /// [default: 0.003].
    #[arg(long, value_name = "F", allow_hyphen_values = true)]
    pub radius_factor: Option<String>,
    /// Radius reduction exponent alpha in [0, 1] [default: 0.75].
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    pub radius_alpha: Option<String>,
    /// Random seed [default: 1234].
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub seed: Option<String>,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub threads: Option<String>,
    /// Camera projection [default: perspective].
    #[arg(
        long,
        value_name = "perspective|orthographic",
        allow_hyphen_values = true
    )]
    pub camera: Option<String>,
    /// Reconstruction filter, with Mitsuba 3's parameters: box tent gaussian mitchell
    /// catmullrom lanczos [default: the scene file's rfilter; box for built-in scenes].
    #[arg(long, value_name = "NAME", allow_hyphen_values = true)]
    pub rfilter: Option<String>,
    /// Light sub-paths per iteration [default: the number of pixels].
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub light_paths: Option<String>,
    /// Power-heuristic exponent beta for MIS [default: 1, the balance heuristic].
    #[arg(long, value_name = "BETA", allow_hyphen_values = true)]
    pub mis_power: Option<String>,
    /// Merging radius: per camera sub-path from the pixel's footprint at its first
    /// non-specular vertex, clamped around the median footprint the camera sees (camera);
    /// one radius per iteration from the scene's bounding sphere (scene; `global` is an
    /// alias); or the footprint clamped around the scene radius (pixel) [default: camera
    /// for scene files, scene for the built-in presets].
    #[arg(long, value_name = "camera|scene|pixel", allow_hyphen_values = true)]
    pub radius_mode: Option<String>,
    /// With --radius-mode camera or pixel: the radius in pixel footprints [default: 1].
    #[arg(long, value_name = "F", allow_hyphen_values = true)]
    pub radius_scale: Option<String>,
    /// Single-stage VCM that stores light vertices without BSDFs and merges with the
    /// previous iteration's (much less memory; one light sub-path per pixel).
    #[arg(long)]
    pub memory_efficient: bool,
    // Light selection and roulette (issue 25).
    /// How next event estimation chooses a light: uniformly, in proportion to power, or
    /// by the light BVH's importance seen from the receiver [default: bvh for scene
    /// files, power for the built-in presets].
    #[arg(long, value_name = "uniform|power|bvh", allow_hyphen_values = true)]
    pub light_sampler: Option<String>,
    /// How light sub-paths choose their light [default: power, photons of equal power].
    #[arg(long, value_name = "power|uniform", allow_hyphen_values = true)]
    pub emission_sampler: Option<String>,
    /// Russian roulette: SmallVCM's (the albedo, from the first bounce) or Mitsuba's
    /// (the throughput, from the fifth vertex) [default: smallvcm].
    #[arg(long, value_name = "smallvcm|throughput", allow_hyphen_values = true)]
    pub rr: Option<String>,
    /// Scene files: set parameter NAME (replaces `$NAME`, wins over <default>); repeatable.
    #[arg(short = 'D', long = "define", value_name = "NAME=VALUE")]
    pub define: Vec<String>,
    /// Scene files: replace unsupported plugins by stand-ins (with warnings) instead of
    /// failing.
    #[arg(long)]
    pub lenient: bool,
    /// Also write one image per path sampling technique (vc/vm, s, t) into DIR, with
    /// DIR/index.html (needs -a lt ppm bpm bpt or vcm).
    #[arg(long, value_name = "DIR")]
    pub technique_images: Option<PathBuf>,
    /// With --technique-images: also write each technique's unweighted image
    /// (contributions divided by their MIS weight).
    #[arg(long)]
    pub unweighted: bool,
    /// Render the K-th (from 0) of N contiguous ranges of the -i budget, or `auto`: the
    /// part from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (Slurm job arrays) or
    /// JOB_COMPLETION_INDEX with --parts N (Kubernetes Indexed Jobs). The state goes to
    /// --checkpoint FILE [default: OUTPUT.state], for `weld merge`.
    #[arg(long, value_name = "K/N|auto")]
    pub part: Option<String>,
    /// With --part auto: the number of parts (needed with JOB_COMPLETION_INDEX).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub parts: Option<String>,
    /// Write the render's state (sums, iterations, fingerprint) to FILE atomically every
    /// --checkpoint-every seconds, at the end and at interruption [default with a range
    /// or part: OUTPUT.state; with --resume: the resumed file].
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints [default: 60].
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub checkpoint_every: Option<String>,
    /// Continue the render whose state FILE holds (the same scene and settings; -i counts
    /// its iterations too).
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
    /// Also write output variables, any of albedo,normal,depth,position,variance,samples
    /// (comma-separated): extra layers of an EXR output (albedo.R, normal.X, depth.Z,
    /// ...), sibling files (OUT.albedo.png, ...) for other formats.
    #[arg(long, value_name = "LIST")]
    pub aov: Option<String>,
    /// Also write a denoised image (OUT.denoised.EXT) with Intel Open Image Denoise, from
    /// the albedo and normal (needs a build with `--features oidn`).
    #[arg(long)]
    pub denoise: bool,
}

/// Options of `weld merge`.
#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// State files of parts of one render (`--part`, `-i FIRST..END`, `--checkpoint`).
    #[arg(required = true, value_name = "STATE")]
    pub states: Vec<PathBuf>,
    /// The merged image; the extension picks the format: .exr .pfm .hdr .png.
    #[arg(short = 'o', long = "output", value_name = "FILE", required = true)]
    pub output: PathBuf,
    /// Also write the merged state (it can be merged again or resumed).
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
}

#[derive(Args, Debug, Default, Clone)]
#[command(allow_negative_numbers = true)]
pub struct ReportArgs {
    /// Iterations per image [default: 4].
    #[arg(short = 'i', long = "iterations", value_name = "N")]
    pub iterations: Option<String>,
    /// Seconds per image instead (wins over -i).
    #[arg(short = 't', long = "time", value_name = "SECONDS")]
    pub time: Option<String>,
    /// Resolution WxH [default: 512x512].
    #[arg(short = 'r', long = "resolution", value_name = "WxH")]
    pub resolution: Option<String>,
    /// Output directory [default: report].
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Directory with reference images named PRESET-*.pfm (e.g. smallvcm-1-vcm.pfm).
    #[arg(long, value_name = "DIR")]
    pub reference_dir: Option<PathBuf>,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<String>,
}

#[derive(Args, Debug, Default, Clone)]
#[command(allow_negative_numbers = true)]
pub struct BenchArgs {
    /// Scene [default: smallvcm-0].
    pub scene: Option<String>,
    /// Algorithm [default: vcm].
    #[arg(short = 'a', long = "algorithm", value_name = "ALGO")]
    pub algorithm: Option<String>,
    /// Iterations [default: 8].
    #[arg(short = 'i', long = "iterations", value_name = "N")]
    pub iterations: Option<String>,
    /// Resolution WxH [default: 512x512].
    #[arg(short = 'r', long = "resolution", value_name = "WxH")]
    pub resolution: Option<String>,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<String>,
    /// Time ray casting alone on a fixed set of rays through the scene's triangles (Weld's
    /// BVH, and Embree 3 when built with `--features embree`) instead of rendering.
    #[arg(long)]
    pub rays: bool,
    /// Efficiency instead of throughput: render `-i` iterations of each algorithm of `-a`
    /// (a comma-separated list, e.g. `pt,bpt,vcm`) at the reference's resolution and
    /// print relMSE against `--reference`, the seconds, and their product.
    #[arg(long, requires = "reference")]
    pub efficiency: bool,
    /// With --efficiency: the reference image (PFM or EXR, linear).
    #[arg(long, value_name = "REF")]
    pub reference: Option<std::path::PathBuf>,
    /// With --efficiency: as `weld render --light-sampler` [default: the scene's].
    #[arg(long, value_name = "uniform|power|bvh")]
    pub light_sampler: Option<String>,
    /// With --efficiency: as `weld render --rr` [default: the scene's].
    #[arg(long, value_name = "smallvcm|throughput")]
    pub rr: Option<String>,
}

/// A validated render job.
#[derive(Clone, Debug)]
pub struct Job {
    pub scene: SceneSpec,
    pub algorithm: Algorithm,
    pub settings: Settings,
    pub budget: Budget,
    pub camera: CameraSettings,
    pub output: PathBuf,
    pub threads: usize,
    /// How to load a scene file (`-D`, `--lenient`).
    pub file_options: FileOptions,
    /// Directory for per-technique images (`--technique-images`).
    pub technique_images: Option<PathBuf>,
    /// Per-technique images also unweighted (`--unweighted`).
    pub unweighted: bool,
    /// The reconstruction filter replacing the scene's (`--rfilter`).
    pub filter: Option<Filter>,
    /// Iteration range, checkpoints, resume ([`super::farm`]).
    pub plan: Plan,
    /// Output variables to write (`--aov`; with `--denoise`, albedo and normal added).
    pub aovs: Vec<weld::aov::Aov>,
    /// Write a denoised image too (`--denoise`).
    pub denoise: bool,
}

/// Parses an unsigned integer option.
pub fn parse_count(name: &str, v: &str, min: u64) -> Result<u64> {
    let n: u64 = v.trim().parse().map_err(|_| {
        Error::usage(format!(
            "{name}: '{}' is not a non-negative integer",
            quote(v)
        ))
    })?;
    if n < min {
        return Err(Error::usage(format!(
            "{name}: must be at least {min}, got {n}"
        )));
    }
    Ok(n)
}

/// Parses a finite floating-point option within [lo, hi] (`lo_open`: excluding lo).
pub fn parse_float(name: &str, v: &str, lo: f64, hi: f64, lo_open: bool) -> Result<f64> {
    let x: f64 = v
        .trim()
        .parse()
        .map_err(|_| Error::usage(format!("{name}: '{}' is not a number", quote(v))))?;
    if !x.is_finite() {
        return Err(Error::usage(format!(
            "{name}: must be finite, got '{}'",
            quote(v)
        )));
    }
    if x < lo || (lo_open && x == lo) || x > hi {
        let range = if lo_open {
            format!("> {lo}")
        } else {
            format!(">= {lo}")
        };
        let hi_s = if hi.is_finite() {
            format!(" and <= {hi}")
        } else {
            String::new()
        };
        return Err(Error::usage(format!(
            "{name}: must be {range}{hi_s}, got {x}"
        )));
    }
    Ok(x)
}

/// Most pixels any image may have, whatever the memory (the render also needs about
/// 0.5 KB per pixel for light vertices and accumulation).
const MAX_PIXELS: u64 = 1 << 26;
/// Approximate bytes a render needs per pixel (accumulator, iteration buffer, light
/// vertices of the bidirectional algorithms).
const BYTES_PER_PIXEL: u64 = 512;

/// Parses `WxH`, refusing zero, malformed and too large resolutions.
pub fn parse_resolution(v: &str) -> Result<(u32, u32)> {
    let bad = || {
        Error::usage(format!(
            "-r: '{}' is not a resolution WxH (e.g. 512x512)",
            quote(v)
        ))
    };
    let (w, h) = v.trim().split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u64 = w.trim().parse().map_err(|_| bad())?;
    let h: u64 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(Error::usage(format!(
            "-r: resolution must be at least 1x1, got {}",
            quote(v)
        )));
    }
    let pixels = w.saturating_mul(h);
    check_memory(
        &format!("-r: {w}x{h}"),
        pixels > MAX_PIXELS,
        pixels.saturating_mul(BYTES_PER_PIXEL),
    )?;
    Ok((w as u32, h as u32))
}

/// Most light sub-paths an iteration may trace (as many as the largest image has pixels).
const MAX_LIGHT_PATHS: u64 = MAX_PIXELS;
/// Vertices the light pass makes room for per light sub-path, each with its BSDF and its
/// range-search record ([`weld::transport::vcm::bytes_per_stored_vertex`]).
const LIGHT_VERTICES_PER_PATH: u64 = 4;

/// Approximate bytes `n` light sub-paths an iteration need.
fn light_path_bytes(n: u64) -> u64 {
    let per_path = LIGHT_VERTICES_PER_PATH * weld::transport::vcm::bytes_per_stored_vertex() as u64;
    n.saturating_mul(per_path)
}

/// Refuses what `what` asks for when it is over its fixed limit (`over_limit`) or needs
/// more than the available memory, before anything is allocated: the error says both.
fn check_memory(what: &str, over_limit: bool, need: u64) -> Result<()> {
    let available = available_memory();
    if over_limit || available.is_some_and(|a| need > a) {
        return Err(Error::usage(format!(
            "{what} is too large: it needs about {} MiB{}",
            need / (1 << 20),
            available
                .map(|a| format!(", {} MiB are available", a / (1 << 20)))
                .unwrap_or_default()
        )));
    }
    Ok(())
}

/// Parses `--light-paths` and checks its memory as `-r`'s is (together with the image's:
/// both are allocated for the render).
fn parse_light_paths(v: &str, pixels: u64) -> Result<u32> {
    let n = parse_count("--light-paths", v, 1)?;
    check_memory(
        &format!("--light-paths {n}"),
        n > MAX_LIGHT_PATHS,
        light_path_bytes(n).saturating_add(pixels.saturating_mul(BYTES_PER_PIXEL)),
    )?;
    Ok(n as u32)
}

/// Available memory in bytes (Linux `MemAvailable`), if known.
fn available_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Parses `-D NAME=VALUE` options.
pub fn parse_defines(defs: &[String]) -> Result<Vec<(String, String)>> {
    defs.iter()
        .map(|d| {
            let (name, value) = d
                .split_once('=')
                .ok_or_else(|| Error::usage(format!("-D: '{}' is not NAME=VALUE", quote(d))))?;
            let name = name.trim();
            if name.is_empty() || name.contains(['$', ',']) || name.chars().any(char::is_whitespace)
            {
                return Err(Error::usage(format!(
                    "-D: '{}' is not a parameter name",
                    quote(name)
                )));
            }
            Ok((name.to_string(), value.to_string()))
        })
        .collect()
}

/// Parses `--threads`.
pub fn parse_threads(v: Option<&String>) -> Result<usize> {
    match v {
        None => Ok(std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)),
        Some(v) => Ok(parse_count("--threads", v, 1)?.min(4096) as usize),
    }
}

/// Parses `-i` / `-t` into a budget (time wins when both are given).
pub fn parse_budget(
    iterations: Option<&String>,
    time: Option<&String>,
    default_iterations: u64,
) -> Result<Budget> {
    let its = iterations.map(|v| parse_count("-i", v, 1)).transpose()?;
    let t = time
        .map(|v| parse_float("-t", v, 0.0, 1e9, true))
        .transpose()?;
    Ok(match (t, its) {
        (Some(t), _) => Budget::Time(t),
        (None, Some(n)) => Budget::Iterations(n),
        (None, None) => Budget::Iterations(default_iterations),
    })
}

impl RenderArgs {
    /// Validates every option into a job.
    pub fn resolve(&self) -> Result<Job> {
        let scene = SceneSpec::parse(self.scene.as_deref().unwrap_or("smallvcm-0"))?;
        let algorithm = Algorithm::parse(self.algorithm.as_deref().unwrap_or("vcm"))?;
        let file_options = FileOptions {
            defines: parse_defines(&self.define)?,
            lenient: self.lenient,
            quiet: false,
        };
        // A scene file supplies the defaults of -r, -i, --max-path-length and --camera.
        let file = scene.file_settings(&file_options)?;
        let default_iterations = file.map_or(1, |f| f.sample_count);
        // `-i FIRST..END` is a range of global iterations ([`super::farm`]).
        let range = self
            .iterations
            .as_deref()
            .map(parse_range)
            .transpose()?
            .flatten();
        let count = if range.is_some() {
            None
        } else {
            self.iterations.as_ref()
        };
        let budget = parse_budget(count, self.time.as_ref(), default_iterations)?;
        let (width, height) = match (&self.resolution, &file) {
            (None, Some(f)) => parse_resolution(&format!("{}x{}", f.width, f.height))?,
            (r, _) => parse_resolution(r.as_deref().unwrap_or("512x512"))?,
        };
        let projection = match self.camera.as_deref() {
            None => file.map_or(Projection::Perspective, |f| f.projection),
            Some("perspective") => Projection::Perspective,
            Some("orthographic") => Projection::Orthographic,
            Some(other) => {
                return Err(Error::usage(format!(
                    "--camera: '{}' is not a camera (perspective or orthographic)",
                    quote(other)
                )))
            }
        };
        let mut settings = Settings::defaults_for(scene.kind());
        if let Some(f) = &file {
            settings.max_path_length = f.max_path_length;
        }
        if let Some(v) = &self.max_path_length {
            settings.max_path_length = parse_count("--max-path-length", v, 1)?.min(1 << 20) as u32;
        }
        if let Some(v) = &self.min_path_length {
            settings.min_path_length = parse_count("--min-path-length", v, 0)?.min(1 << 20) as u32;
        }
        if settings.min_path_length > settings.max_path_length {
            return Err(Error::usage(format!(
                "--min-path-length {} is longer than --max-path-length {}",
                settings.min_path_length, settings.max_path_length
            )));
        }
        if let Some(v) = &self.radius_alpha {
            settings.radius_alpha = parse_float("--radius-alpha", v, 0.0, 1.0, false)? as f32;
        }
        if let Some(v) = &self.seed {
            settings.seed = parse_count("--seed", v, 0)?;
        }
        if let Some(v) = &self.light_paths {
            let pixels = u64::from(width) * u64::from(height);
            settings.light_paths = Some(parse_light_paths(v, pixels)?);
        }
        if let Some(v) = &self.mis_power {
            settings.mis_power = parse_float("--mis-power", v, 0.0, 100.0, true)? as f32;
        }
        if let Some(name) = self.light_sampler.as_deref() {
            settings.light_sampler = weld::light::LightSamplerKind::parse(name)?;
        }
        if let Some(name) = self.emission_sampler.as_deref() {
            settings.emission_sampler = weld::light::EmissionSamplerKind::parse(name)?;
        }
        if let Some(name) = self.rr.as_deref() {
            settings.roulette = weld::transport::Roulette::parse(name)?;
        }
        settings.radius_mode = match self.radius_mode.as_deref() {
            None => settings.radius_mode,
            Some(name) => RadiusMode::parse(name).ok_or_else(|| {
                Error::usage(format!(
                    "--radius-mode: '{}' is not a radius mode (camera, scene or pixel)",
                    weld::error::quote(name)
                ))
            })?,
        };
        if let Some(v) = &self.radius_factor {
            let f = parse_float("--radius-factor", v, 0.0, 1e6, true)? as f32;
            // Relative to the pixel footprint where radii follow the camera, to the
            // scene's radius otherwise.
            match settings.radius_mode {
                RadiusMode::Camera => settings.radius_scale = f,
                RadiusMode::Scene | RadiusMode::Pixel => settings.radius_factor = f,
            }
        }
        if let Some(v) = &self.radius_scale {
            if settings.radius_mode == RadiusMode::Scene {
                return Err(Error::usage(
                    "--radius-scale: only valid with --radius-mode camera or pixel",
                ));
            }
            if settings.radius_mode == RadiusMode::Camera && self.radius_factor.is_some() {
                return Err(Error::usage(
                    "--radius-scale and --radius-factor both set the camera radius mode's footprint multiple: give one",
                ));
            }
            settings.radius_scale = parse_float("--radius-scale", v, 0.0, 1e6, true)? as f32;
        }
        if self.memory_efficient {
            if self.light_paths.is_some() {
                return Err(Error::usage(
                    "--memory-efficient traces one light sub-path per pixel: --light-paths cannot be given",
                ));
            }
            if settings.max_path_length > weld::transport::photon::MAX_COMPACT_LENGTH + 1 {
                return Err(Error::usage(format!(
                    "--memory-efficient stores light vertices of at most {} segments: --max-path-length must be at most {}",
                    weld::transport::photon::MAX_COMPACT_LENGTH,
                    weld::transport::photon::MAX_COMPACT_LENGTH + 1
                )));
            }
            settings.memory_efficient = true;
        }
        let threads = parse_threads(self.threads.as_ref())?;
        if self.unweighted && self.technique_images.is_none() {
            return Err(Error::usage(
                "--unweighted: only valid together with --technique-images DIR",
            ));
        }
        if let Some(dir) = &self.technique_images {
            if dir.as_os_str().is_empty() {
                return Err(Error::usage(
                    "--technique-images: the directory name is empty",
                ));
            }
            if matches!(algorithm, Algorithm::EyeLight | Algorithm::PathTracing) {
                return Err(Error::usage(format!(
                    "--technique-images: per-technique images need one of lt ppm bpm bpt vcm, not -a {}",
                    algorithm.name()
                )));
            }
        }
        let filter = match self.rfilter.as_deref() {
            None => None,
            Some(name) => {
                Some(Filter::parse(name).map_err(|e| Error::usage(format!("--rfilter: {e}")))?)
            }
        };
        let output = match &self.output {
            Some(p) => p.clone(),
            None => PathBuf::from(format!("{}_{}.png", scene.slug(), algorithm.name())),
        };
        let plan = resolve_plan(self, range, budget, self.time.is_some(), &output)?;
        let mut aovs = match &self.aov {
            Some(list) => weld::aov::Aov::parse_list(list)?,
            None => Vec::new(),
        };
        if self.denoise {
            // (Whether this build can denoise is checked where it renders: this file
            // depends on the library only, for the Python extension that shares it.)
            for a in [weld::aov::Aov::Albedo, weld::aov::Aov::Normal] {
                if !aovs.contains(&a) {
                    aovs.push(a);
                }
            }
        }
        Ok(Job {
            plan,
            aovs,
            denoise: self.denoise,
            scene,
            algorithm,
            settings,
            budget,
            camera: CameraSettings {
                width,
                height,
                projection,
            },
            output,
            threads,
            file_options,
            technique_images: self.technique_images.clone(),
            unweighted: self.unweighted,
            filter,
        })
    }
}

// Iteration ranges and checkpoints (`-i FIRST..END`, `--part`, `--checkpoint`, `--resume`):
// what a render does and where its state goes (used by [`super::farm`]; kept here, with
// the rest of the options' validation, so that this file depends on the library only).

/// Seconds between checkpoints by default.
pub const DEFAULT_CHECKPOINT_EVERY: f64 = 60.0;

/// Which iterations a render does and where its state goes.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Global iterations to render; `None` with a time budget (from iteration 0).
    pub range: Option<Range<u64>>,
    /// Where the state is written (periodically, at the end and at interruption).
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    pub every: f64,
    /// The state to continue.
    pub resume: Option<PathBuf>,
}

impl Plan {
    /// The global index of the first iteration the state's sums hold.
    pub fn first(&self) -> u64 {
        self.range.as_ref().map_or(0, |r| r.start)
    }

    /// The budget of the library's job: the whole range (the count includes a resumed
    /// state's iterations), or the time.
    pub fn budget(&self, budget: Budget) -> Budget {
        match &self.range {
            Some(r) => Budget::Iterations(r.end - r.start),
            None => budget,
        }
    }
}

/// `FIRST..END` of `-i`, if it is one.
pub fn parse_range(v: &str) -> Result<Option<Range<u64>>> {
    let Some((a, b)) = v.trim().split_once("..") else {
        return Ok(None);
    };
    let first = parse_count("-i FIRST..END", a, 0)?;
    let end = parse_count("-i FIRST..END", b, 0)?;
    if end <= first {
        return Err(Error::usage(format!(
            "-i: the range '{}' is empty (END must be greater than FIRST)",
            quote(v)
        )));
    }
    Ok(Some(first..end))
}

/// The output path with `.state` appended: where a part's state goes by default.
pub fn default_state_path(output: &Path) -> PathBuf {
    let mut s = output.as_os_str().to_owned();
    s.push(".state");
    PathBuf::from(s)
}

/// Resolves the options of this module: `range` from `-i FIRST..END`, `budget` from `-i N`
/// / `-t`, `time_given` whether `-t` was.
pub fn resolve_plan(
    a: &RenderArgs,
    range: Option<Range<u64>>,
    budget: Budget,
    time_given: bool,
    output: &Path,
) -> Result<Plan> {
    if time_given && (range.is_some() || a.part.is_some()) {
        return Err(Error::usage(
            "-t: a time budget cannot be combined with -i FIRST..END or --part",
        ));
    }
    if a.parts.is_some() && a.part.as_deref().map(str::trim) != Some("auto") {
        return Err(Error::usage(
            "--parts: only valid together with --part auto",
        ));
    }
    let part = match a.part.as_deref() {
        None => None,
        Some(p) => {
            if range.is_some() {
                return Err(Error::usage(
                    "--part and -i FIRST..END both choose the iterations: give one",
                ));
            }
            let total = match budget {
                Budget::Iterations(n) => n,
                Budget::Time(_) => unreachable!("refused above"),
            };
            let (k, n) =
                match PartSpec::parse(p).map_err(|e| Error::usage(format!("--part: {e}")))? {
                    PartSpec::Index { k, n } => (k, n),
                    PartSpec::Auto => {
                        let parts = a
                            .parts
                            .as_ref()
                            .map(|v| parse_count("--parts", v, 1))
                            .transpose()?;
                        auto_part(&|name| std::env::var(name).ok(), parts)
                            .map_err(|e| Error::usage(format!("--part auto: {e}")))?
                    }
                };
            Some(part_range(total, k, n).map_err(|e| Error::usage(format!("--part: {e}")))?)
        }
    };
    let split = range.is_some() || part.is_some();
    let range = range.or(part).or(match budget {
        Budget::Iterations(n) => Some(0..n),
        Budget::Time(_) => None,
    });
    let every = match &a.checkpoint_every {
        None => DEFAULT_CHECKPOINT_EVERY,
        Some(v) => parse_float("--checkpoint-every", v, 0.0, 1e9, true)?,
    };
    let checkpoint = match (&a.checkpoint, &a.resume) {
        (Some(c), _) => Some(c.clone()),
        (None, Some(r)) => Some(r.clone()),
        (None, None) if split => Some(default_state_path(output)),
        (None, None) => None,
    };
    if a.checkpoint_every.is_some() && checkpoint.is_none() {
        return Err(Error::usage(
            "--checkpoint-every: only valid together with --checkpoint FILE (or a range, a part or --resume)",
        ));
    }
    let plan = Plan {
        range,
        checkpoint,
        every,
        resume: a.resume.clone(),
    };
    if a.technique_images.is_some() && (plan.checkpoint.is_some() || plan.resume.is_some()) {
        return Err(Error::usage(
            "--technique-images: per-technique images cannot be checkpointed, resumed or split into parts",
        ));
    }
    Ok(plan)
}
