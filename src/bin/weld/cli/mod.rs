//! The `weld` command line: `render` (the default), `scenes`, `report`, `bench`, `merge`.
//!
//! Every error is one line on stderr ([`one_line`]) and exit status 2; nothing is written
//! on error.

pub mod farm;
pub mod options;

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use clap::Parser;

use weld::error::{Error, Result};
use weld::image_io::{write_image, ImageFormat};
use weld::render::{Control, Progress, Rendered};
use weld::request::outputs::check_all_writable;
use weld::request::{Hooks, RenderRequest};
use weld::scene::cornell;
use weld::transport::observer::NoObserver;
use weld::transport::technique_images::TechniqueImages;

use crate::pages::technique_images::{self, PageInfo};
use crate::progress::Bar;
use crate::text::count;

use farm::signals::Interrupts;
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
                    eprintln!("weld: {}", one_line(&options::clap_message(&e)));
                    ExitCode::from(2)
                }
            };
        }
    };
    let done = |r: Result<()>| r.map(|()| ExitCode::SUCCESS);
    let result = match cli.command {
        None => cmd_render(&RenderArgs {
            iterations: Some(FIRST_IMAGE_ITERATIONS.to_string()),
            ..RenderArgs::default()
        }),
        Some(Command::Render(a)) => cmd_render(&a),
        Some(Command::Scenes) => done(cmd_scenes()),
        Some(Command::Report(a)) => done(crate::report::run(&a)),
        Some(Command::Bench(a)) => done(crate::bench::run(&a)),
        Some(Command::Merge(a)) => done(farm::merge::run(&a)),
        Some(Command::Compare(a)) => done(crate::compare::run(&a)),
    };
    match result {
        Ok(code) => code,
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

/// Renders; the exit status is 0, or 128 + the signal's number after an interruption
/// whose finished iterations were written.
fn cmd_render(a: &RenderArgs) -> Result<ExitCode> {
    let request = RenderRequest::new(&a.options()?)?;
    if request.denoise {
        crate::denoise::check_available()?;
    }
    let output = request.output.clone();
    ImageFormat::from_path(&output)?;
    check_all_writable(&request.outputs())?;
    if let Some(dir) = &request.technique_images {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::io(dir, "--technique-images: not a directory"));
        }
    }
    let scene = request.load_scene()?;
    request.check_outputs(&scene)?;
    // Signals stop the render gracefully where its finished iterations can be written
    // (not the per-technique images, which a signal still ends at once).
    let control = Control::new();
    let interrupts = match request.technique_images {
        None => Some(Interrupts::install(control.clone())?),
        Some(_) => None,
    };
    let mut bar = Bar::new(request.plan.budget(request.budget));
    let mut progress = |p: &Progress| bar.update(p);
    let rendered = match &request.technique_images {
        None => {
            let hooks = Hooks {
                control,
                progress: Some(&mut progress),
                observer: &NoObserver,
            };
            let rendered = request.run(&scene, hooks)?;
            drop(bar);
            rendered.check_dropped()?;
            write_outputs(&request, &rendered)?;
            rendered
        }
        Some(dir) => {
            let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
            let obs = TechniqueImages::new(w, h, request.unweighted);
            let hooks = Hooks {
                control,
                progress: Some(&mut progress),
                observer: &obs,
            };
            let rendered = request.run(&scene, hooks)?;
            drop(bar);
            rendered.check_dropped()?;
            write_technique_images(&request, &scene, &obs, &rendered, dir)?;
            write_outputs(&request, &rendered)?;
            rendered
        }
    };
    let dropped = match rendered.dropped {
        0 => String::new(),
        n => format!("; dropped {n} non-finite or negative samples"),
    };
    let state = request
        .plan
        .checkpoint
        .as_ref()
        .map(|c| format!(", state {}", c.display()))
        .unwrap_or_default();
    if let Some(signal) = interrupts.as_ref().and_then(Interrupts::received) {
        eprintln!(
            "weld: interrupted by {}: wrote the {} finished (up to iteration {}) to {}{state}",
            farm::signals::name(signal),
            count(rendered.iterations, "iteration"),
            rendered.next_iteration,
            output.display()
        );
        return Ok(ExitCode::from((128 + signal) as u8));
    }
    let convergence = match weld::aov::mean_relative_standard_error(&rendered.accumulator) {
        Some(e) => format!(
            "; mean relative standard error {} %",
            crate::text::bounded(100.0 * e)
        ),
        None => String::new(),
    };
    let mix = rendered
        .mix
        .as_ref()
        .map(|p| format!("; {}", p.describe()))
        .unwrap_or_default();
    eprintln!(
        "{} {} {}x{}: {} in {:.2} s ({:.2} it/s) -> {}{state}{dropped}{convergence}{mix}",
        request.algorithm.name(),
        scene.name,
        scene.camera.width,
        scene.camera.height,
        count(rendered.iterations, "iteration"),
        rendered.seconds,
        rendered.iterations as f64 / rendered.seconds.max(1e-9),
        output.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes the image, its AOVs (`--aov`, summed in the accumulator's channels) and its
/// denoised version (`--denoise`).
fn write_outputs(job: &RenderRequest, rendered: &Rendered) -> Result<()> {
    use weld::aov;
    if job.aovs.is_empty() {
        return write_image(&job.output, &rendered.image);
    }
    let layers = aov::layers(&rendered.accumulator, &job.aovs);
    if let Some(w) = aov::clamped_variance_warning(&rendered.accumulator, &job.aovs) {
        eprintln!("weld: warning: {w}");
    }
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

/// Writes the per-technique images `obs` recorded into `dir` (before the main image,
/// which the caller writes).
fn write_technique_images(
    request: &RenderRequest,
    scene: &weld::scene::Scene,
    obs: &TechniqueImages,
    rendered: &Rendered,
    dir: &Path,
) -> Result<()> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let images = obs.images(rendered.iterations);
    let info = PageInfo {
        description: format!(
            "{} {} {w}x{h}, {}",
            request.algorithm.name(),
            scene.name,
            count(rendered.iterations, "iteration")
        ),
        max_path_length: request.settings.max_path_length,
    };
    let files = technique_images::write_dir(dir, &rendered.image, &images, &info)?;
    eprintln!(
        "{} techniques, {files} images -> {}",
        images.len(),
        dir.join("index.html").display()
    );
    Ok(())
}
