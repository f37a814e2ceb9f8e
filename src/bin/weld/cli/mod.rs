//! The `weld` command line: `render` (the default), `scenes`, `report`, `bench`.
//!
//! Every error is one line on stderr ([`one_line`]) and exit status 2; nothing is written
//! on error.

pub mod options;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;

use weld::error::{Error, Result};
use weld::image_io::{resolve_output, write_image, ImageFormat};
use weld::render::{render, render_observed, Budget, Progress, Rendered};
use weld::scene::cornell;
use weld::transport::technique_images::{self, PageInfo, TechniqueImages};

use crate::progress::Bar;

use options::{Cli, Command, RenderArgs};

/// Runs the command line with the process's arguments.
pub fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    run(&args)
}

/// Iterations of the first image: what `weld` renders with no arguments (the default
/// scene, converged to the eye; the README gives its time).
pub const FIRST_IMAGE_ITERATIONS: u64 = 40;

/// `args` with `render` inserted where the first argument is neither a subcommand nor a
/// top-level flag (`weld -a pt`, `weld cornell -i 4`), so that render's options work
/// without the word.
fn with_default_command(args: &[String]) -> Vec<String> {
    use clap::CommandFactory;
    let mut out = args.to_vec();
    let Some(first) = args.get(1) else {
        return out;
    };
    let cmd = Cli::command();
    let is_subcommand = first == "help"
        || cmd
            .get_subcommands()
            .any(|s| s.get_name() == first || s.get_all_aliases().any(|a| a == first));
    let top_level = matches!(first.as_str(), "-h" | "--help" | "-V" | "--version");
    if !is_subcommand && !top_level {
        out.insert(1, "render".to_string());
    }
    out
}

/// Runs the command line with `args` (the first is the program name).
pub fn run(args: &[String]) -> ExitCode {
    let args = with_default_command(args);
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            return match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
                    let _ = e.print();
                    ExitCode::SUCCESS
                }
                _ => {
                    // One line: clap's first line, without its usage block.
                    let text = e.render().to_string();
                    let line = text.lines().next().unwrap_or("invalid arguments");
                    eprintln!("weld: {}", one_line(line.trim_start_matches("error: ")));
                    ExitCode::from(2)
                }
            };
        }
    };
    let result = match cli.command {
        None => cmd_render(&RenderArgs {
            iterations: Some(FIRST_IMAGE_ITERATIONS.to_string()),
            ..RenderArgs::default()
        }),
        Some(Command::Render(a)) => cmd_render(&a),
        Some(Command::Compare(a)) => crate::compare::run(&a),
        Some(Command::Scenes) => cmd_scenes(),
        Some(Command::Report(a)) => crate::report::run(&a),
        Some(Command::Bench(a)) => crate::bench::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("weld: {}", one_line(&e.to_string()));
            ExitCode::from(2)
        }
    }
}

/// Most characters of an error message printed.
const MAX_ERROR_CHARS: usize = 400;

/// An error message as printed: one line (control characters, newlines included, shown as
/// escapes) and at most [`MAX_ERROR_CHARS`] characters, whatever text from files or the
/// command line it quotes (values are cut shorter where they are quoted, with
/// [`weld::error::quote`]; this is the last guard).
pub fn one_line(message: &str) -> String {
    let mut out = String::new();
    for (chars, c) in message.chars().enumerate() {
        if chars == MAX_ERROR_CHARS {
            out.push_str(&format!("... ({} bytes)", message.len()));
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

fn cmd_scenes() -> Result<()> {
    let mut out = std::io::stdout().lock();
    let w = |out: &mut std::io::StdoutLock, s: String| {
        writeln!(out, "{s}").map_err(|e| Error::io("<stdout>", e))
    };
    for (name, desc) in cornell::list() {
        w(&mut out, format!("{name:<14} {desc}"))?;
    }
    w(&mut out, String::new())?;
    w(
        &mut out,
        "cornell:FLAG+FLAG+... composes these flags:".into(),
    )?;
    for f in cornell::Flag::ALL {
        w(&mut out, format!("  {:<17} {}", f.name(), f.description()))?;
    }
    Ok(())
}

/// Checks that the directory of the file `path` names (itself, or the target of a
/// symbolic link, [`resolve_output`]) exists and can hold a new file, without leaving one.
pub fn check_writable(path: &Path) -> Result<()> {
    let target = resolve_output(path)?;
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(Error::io(path, "output directory does not exist"));
    }
    if target.is_dir() {
        return Err(Error::io(path, "output path is a directory"));
    }
    let probe = dir.join(format!(".weld-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Error::io(path, format!("cannot write output: {e}"))),
    }
}

fn cmd_render(a: &RenderArgs) -> Result<()> {
    let job = a.resolve()?;
    let output = job.output.clone();
    ImageFormat::from_path(&output)?;
    check_writable(&output)?;
    if let Some(dir) = &job.technique_images {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::io(dir, "--technique-images: not a directory"));
        }
    }
    let mut scene = job.scene.build_with(job.camera, &job.file_options)?;
    if let Some(filter) = job.filter {
        scene.camera.filter = weld::filter::ImageFilter::new(filter)?;
    }
    check_merging_radius(&job, &scene)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(job.threads)
        .build()
        .map_err(|e| Error::usage(format!("cannot start {} threads: {e}", job.threads)))?;
    let rendered = match &job.technique_images {
        None => {
            let mut bar = Bar::new(job.budget);
            let mut progress = |p: &Progress| bar.update(p);
            pool.install(|| {
                render(
                    &scene,
                    job.algorithm,
                    &job.settings,
                    job.budget,
                    &mut progress,
                )
            })
        }
        Some(dir) => render_technique_images(&pool, &job, &scene, dir)?,
    };
    let mut rendered = rendered;
    write_outputs(&pool, &job, &scene, &mut rendered)?;
    let dropped = match rendered.dropped {
        0 => String::new(),
        n => format!("; dropped {n} non-finite or negative samples"),
    };
    let convergence = match weld::aov::mean_relative_standard_error(&rendered.accumulator) {
        Some(e) => format!("; mean relative standard error {:.2} %", 100.0 * e),
        None => String::new(),
    };
    eprintln!(
        "{} {} {}x{}: {} in {:.2} s ({:.2} it/s) -> {}{dropped}{convergence}",
        job.algorithm.name(),
        scene.name,
        scene.camera.width,
        scene.camera.height,
        count(rendered.iterations, "iteration"),
        rendered.seconds,
        rendered.iterations as f64 / rendered.seconds.max(1e-9),
        output.display()
    );
    Ok(())
}

/// `n` and the noun, singular for one ("1 iteration", "2 iterations").
pub fn count(n: u64, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Writes the image, its AOVs (`--aov`) and its denoised version (`--denoise`): the AOV
/// pass runs here over the iterations the render did, adding its channels to the sums.
fn write_outputs(
    pool: &rayon::ThreadPool,
    job: &options::Job,
    scene: &weld::scene::Scene,
    rendered: &mut Rendered,
) -> Result<()> {
    use weld::aov;
    if job.aovs.is_empty() {
        return write_image(&job.output, &rendered.image);
    }
    let first = rendered.next_iteration - rendered.iterations;
    pool.install(|| {
        aov::accumulate(
            scene,
            job.settings.seed,
            first..rendered.next_iteration,
            &job.aovs,
            &mut rendered.accumulator,
        )
    });
    let layers = aov::layers(&rendered.accumulator, &job.aovs);
    let written = weld::image_io::write_image_with_layers(&job.output, &rendered.image, &layers)?;
    if job.denoise {
        let find = |a: aov::Aov| {
            layers
                .iter()
                .find(|l| l.name == a.name())
                .and_then(aov::layer_image)
                .ok_or_else(|| Error::usage("--denoise: the albedo and normal are missing"))
        };
        let denoised = crate::denoise::denoise(
            &rendered.image,
            &find(aov::Aov::Albedo)?,
            &find(aov::Aov::Normal)?,
        )?;
        let path = weld::image_io::sibling_path(&job.output, "denoised");
        write_image(&path, &denoised)?;
        eprintln!(
            "denoised -> {} (raw image kept in {})",
            path.display(),
            job.output.display()
        );
    }
    if written.len() > 1 {
        let names: Vec<String> = written[1..]
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        eprintln!("output variables -> {}", names.join(", "));
    } else {
        let names: Vec<&str> = job.aovs.iter().map(|a| a.name()).collect();
        eprintln!(
            "output variables in {}: {}",
            job.output.display(),
            names.join(", ")
        );
    }
    Ok(())
}

/// Refuses a merging radius that cannot give a finite image: the weights multiply the
/// disc's area by the number of light sub-paths (eta_VCM = pi r^2 n_VM, [tech. rep. (20)]),
/// which must stay finite in f32 for the largest radius a camera sub-path may use at the
/// first iteration (radii only shrink after it).
fn check_merging_radius(job: &options::Job, scene: &weld::scene::Scene) -> Result<()> {
    let merges = weld::transport::techniques::Techniques::of(job.algorithm)
        .is_some_and(|t| t.vertex_merging());
    if !merges {
        return Ok(());
    }
    let r = weld::transport::vcm::RadiusSchedule::new(scene, &job.settings, || {
        scene.typical_footprint()
    })
    .max(0);
    let n_light = job
        .settings
        .light_paths
        .unwrap_or(scene.camera.width * scene.camera.height) as f32;
    let eta = std::f32::consts::PI * r * r * n_light;
    if !eta.is_finite() {
        return Err(Error::usage(format!(
            "--radius-factor / --radius-scale: a merging radius of {r:e} in a scene of radius {:e} is too large: pi r^2 times {n_light} light sub-paths overflows",
            scene.sphere.radius
        )));
    }
    Ok(())
}

/// Renders `job` through a [`TechniqueImages`] observer and writes the per-technique
/// images into `dir` (before the main image, which the caller writes).
fn render_technique_images(
    pool: &rayon::ThreadPool,
    job: &options::Job,
    scene: &weld::scene::Scene,
    dir: &Path,
) -> Result<Rendered> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let obs = TechniqueImages::new(w, h, job.unweighted);
    let mut bar = Bar::new(job.budget);
    let mut progress = |p: &Progress| bar.update(p);
    let rendered = pool.install(|| {
        render_observed(
            scene,
            job.algorithm,
            &job.settings,
            job.budget,
            &mut progress,
            &obs,
        )
    });
    drop(bar);
    let images = obs.images(rendered.iterations);
    let info = PageInfo {
        description: format!(
            "{} {} {w}x{h}, {}",
            job.algorithm.name(),
            scene.name,
            count(rendered.iterations, "iteration")
        ),
        max_path_length: job.settings.max_path_length,
    };
    let files = technique_images::write_dir(dir, &rendered.image, &images, &info)?;
    eprintln!(
        "{} techniques, {files} images -> {}",
        images.len(),
        dir.join("index.html").display()
    );
    Ok(rendered)
}

/// The budget a job runs for (for reports and benches that reuse the render options).
pub fn describe_budget(b: Budget) -> String {
    match b {
        Budget::Iterations(n) => count(n, "iteration"),
        Budget::Time(t) => format!("{t} s"),
    }
}
