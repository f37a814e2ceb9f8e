//! The command line's options: clap's parse of the words, and their hand-over to the
//! library's [`Options`] (whose parser checks every value; its messages name the options
//! as they are spelt here).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use weld::error::Result;
use weld::request::Options;

pub use weld::request::parse::{parse_float, parse_resolution, parse_threads};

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
    /// vcm's technique mix: chosen for the scene from a short pilot (adaptive: merging
    /// only in the image tiles where it pays, or path tracing where that is the most
    /// efficient), or every technique everywhere (full) [default: adaptive for scene
    /// files, full for the built-in presets].
    #[arg(long, value_name = "adaptive|full", allow_hyphen_values = true)]
    pub vcm_mix: Option<String>,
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
    /// Replace a state file that exists (--checkpoint FILE, or a range's or part's
    /// OUTPUT.state) instead of refusing it; without this, a render refuses to write over
    /// a state other than the one it resumes.
    #[arg(long)]
    pub overwrite: bool,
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
    /// With --efficiency: every `vcm` of `-a` runs with both technique mixes, reported as
    /// `vcm-full` and `vcm-adaptive` (`weld render --vcm-mix`).
    #[arg(long, requires = "efficiency")]
    pub mix: bool,
    /// With --efficiency: render each for this many seconds (equal time) instead of `-i`
    /// iterations.
    #[arg(
        short = 't',
        long = "time",
        value_name = "SECONDS",
        requires = "efficiency"
    )]
    pub time: Option<String>,
}

/// clap's error as one line: its message (with the arguments it lists: the missing
/// required ones, the valid values) and its tips, without the usage block, every value it
/// echoes from the command line cut short ([`weld::error::quote`]).
pub fn clap_message(e: &clap::Error) -> String {
    use clap::error::ContextValue;
    let text = e.render().to_string();
    let mut message = String::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with("Usage:") || line.starts_with("For more information") {
            break;
        }
        let line = line.trim_start_matches("error: ");
        if line.is_empty() {
            continue;
        }
        let joint = if message.is_empty() {
            ""
        } else if message.ends_with(':') {
            " "
        } else if line.starts_with("tip:") {
            "; "
        } else {
            ", "
        };
        message.push_str(joint);
        message.push_str(line);
    }
    if message.is_empty() {
        message = format!("invalid arguments ({})", e.kind());
    }
    // The values clap quotes, cut where they are long.
    for (_, value) in e.context() {
        let values = match value {
            ContextValue::String(s) => vec![s.clone()],
            ContextValue::Strings(v) => v.clone(),
            _ => Vec::new(),
        };
        for v in values
            .iter()
            .filter(|v| v.chars().count() > weld::error::QUOTE_CHARS)
        {
            message = message.replace(v.as_str(), &weld::error::quote(v));
        }
    }
    message
}

impl RenderArgs {
    /// The library's options of these arguments, each value checked by
    /// [`Options::set`].
    pub fn options(&self) -> Result<Options> {
        let mut o = Options::new();
        let text: [(&str, &Option<String>); 23] = [
            ("scene", &self.scene),
            ("algorithm", &self.algorithm),
            ("iterations", &self.iterations),
            ("time", &self.time),
            ("resolution", &self.resolution),
            ("max-path-length", &self.max_path_length),
            ("min-path-length", &self.min_path_length),
            ("radius-alpha", &self.radius_alpha),
            ("seed", &self.seed),
            ("light-paths", &self.light_paths),
            ("mis-power", &self.mis_power),
            ("light-sampler", &self.light_sampler),
            ("emission-sampler", &self.emission_sampler),
            ("rr", &self.rr),
            ("vcm-mix", &self.vcm_mix),
            ("radius-mode", &self.radius_mode),
            ("radius-factor", &self.radius_factor),
            ("radius-scale", &self.radius_scale),
            ("threads", &self.threads),
            ("camera", &self.camera),
            ("rfilter", &self.rfilter),
            ("part", &self.part),
            ("parts", &self.parts),
        ];
        for (name, value) in text {
            if let Some(v) = value {
                o.set(name, v)?;
            }
        }
        for d in &self.define {
            o.set("define", d)?;
        }
        if let Some(v) = &self.checkpoint_every {
            o.set("checkpoint-every", v)?;
        }
        if let Some(v) = &self.aov {
            o.set("aov", v)?;
        }
        // Paths as given (not through text: they need not be UTF-8).
        o.output = self.output.clone();
        o.checkpoint = self.checkpoint.clone();
        o.resume = self.resume.clone();
        if let Some(dir) = &self.technique_images {
            if dir.as_os_str().is_empty() {
                o.set("technique-images", "")?;
            }
            o.technique_images = Some(dir.clone());
        }
        o.memory_efficient = self.memory_efficient;
        o.lenient = self.lenient;
        o.unweighted = self.unweighted;
        o.denoise = self.denoise;
        o.overwrite = self.overwrite;
        Ok(o)
    }
}
